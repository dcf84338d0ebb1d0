#!/usr/bin/env python3
"""A peer's per-patch result scored against a grouprad reference as grouprad scores its own
(see `exported.py`).

usage: score.py RESULT... --obj SCENE.obj --ref REF.json [--mesh-hash HASH]

RESULT, per patch in the OBJ's face order, one of:
  - JSON with `patch_radiosity`: radiosities B, emission included (rpkCpp's dump, as run);
  - JSON with `b_minus_e`: reflected radiosities (a Cycles bake, `cycles_bake.py`);
  - JSON lines (`.jsonl`), each {"iteration", "seconds", "B"}: every line is scored (rpkCpp's
    dump after every iteration).
SCENE.obj is what `grouprad export SCENE` wrote; REF.json what `grouprad reference SCENE
--out REF.json` wrote; HASH what `grouprad info SCENE` prints, checked against the reference's.
"""
import argparse
import json

from exported import Exported, Measure


def rows(path, measure):
    """(label, seconds, reflected radiosities) of each result in `path`."""
    if path.endswith('.jsonl'):
        for line in open(path):
            if line.strip():
                r = json.loads(line)
                yield r.get('iteration'), r.get('seconds'), measure.reflected(r['B'])
        return
    d = json.load(open(path))
    if 'b_minus_e' in d:
        yield f"{d.get('samples')} samples, {d.get('n')}x{d.get('n')}", d.get('bake_seconds'), d['b_minus_e']
    else:
        yield d.get('iterations'), d.get('solve_seconds'), measure.reflected(d['patch_radiosity'])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('results', nargs='+')
    ap.add_argument('--obj', required=True, help='the scene as `grouprad export SCENE FILE.obj` wrote it')
    ap.add_argument('--ref', required=True, help='the reference (`grouprad reference SCENE --out FILE.json`)')
    ap.add_argument('--mesh-hash', help="what `grouprad info SCENE` prints, checked against the reference's")
    args = ap.parse_args()
    reference = json.load(open(args.ref))
    if args.mesh_hash is not None and reference['mesh_hash'] != args.mesh_hash:
        raise SystemExit(f"the reference is of mesh {reference['mesh_hash']}, not {args.mesh_hash}")
    measure = Measure(Exported(args.obj), reference)
    print('%-22s %10s %10s %9s  %s' % ('result', 'seconds', 'error %', 'power %', 'worst object; objects'))
    for path in args.results:
        for label, seconds, reflected in rows(path, measure):
            error, power, objects, worst = measure.errors(reflected)
            print('%-22s %10s %10.4f %9.3f  %s %.3f%%; %s' % (
                label, '-' if seconds is None else '%.4f' % seconds, 100 * error, 100 * power, worst,
                100 * objects[worst], ' '.join(f'{o} {100 * e:.2f}%' for o, e in objects.items())))


if __name__ == '__main__':
    main()
