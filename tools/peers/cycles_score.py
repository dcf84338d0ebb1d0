#!/usr/bin/env python
"""Score a per-patch B - E bake against grouprad's reference, grouprad's way.

usage: cycles_score.py BAKE.json [BAKE2.json ...] --obj SCENE.obj --reference REF.json
                [--scene NAME (default plant)] [--grouprad BIN | --no-hash-check] [--json]

For each patch p with a finite reference: value = L(bake_p) (bake_p is B - E),
truth = L(Bref_p - E_p), L = 0.2126 r + 0.7152 g + 0.0722 b, E_p = the face's Ke.
relative RMS = sqrt(sum A (value - truth)^2) / sqrt(sum A truth^2), over the scene and per
OBJ object (o group); worst object = largest relative RMS.
"""
import argparse
import json
import os
import re
import subprocess
import sys

import numpy as np

LUM = np.array([0.2126, 0.7152, 0.0722])


def parse_obj(path):
    verts, faces, face_obj, face_mtl, objects = [], [], [], [], []
    mtllib, cur_mtl = None, None
    with open(path) as fh:
        for line in fh:
            if line.startswith('v '):
                verts.append([float(x) for x in line.split()[1:4]])
            elif line.startswith('f '):
                faces.append([int(t.split('/')[0]) - 1 for t in line.split()[1:]])
                face_obj.append(len(objects) - 1)
                face_mtl.append(cur_mtl)
            elif line.startswith('o '):
                objects.append(line.split(None, 1)[1].strip())
            elif line.startswith('usemtl '):
                cur_mtl = line.split(None, 1)[1].strip()
            elif line.startswith('mtllib '):
                mtllib = line.split(None, 1)[1].strip()
    ke = {}
    cur = None
    with open(os.path.join(os.path.dirname(os.path.abspath(path)), mtllib)) as fh:
        for line in fh:
            t = line.split()
            if t and t[0] == 'newmtl':
                cur = t[1]
                ke[cur] = (0.0, 0.0, 0.0)
            elif t and t[0] == 'Ke':
                ke[cur] = tuple(float(x) for x in t[1:4])
    V = np.array(verts)
    area = np.zeros(len(faces))
    for k, f in enumerate(faces):  # fan triangulation: exact for planar polygons
        p = V[f]
        area[k] = 0.5 * np.linalg.norm(np.cross(p[1:-1] - p[0], p[2:] - p[0]), axis=1).sum() \
            if len(f) > 3 else 0.5 * np.linalg.norm(np.cross(p[1] - p[0], p[2] - p[0]))
    # grouprad keeps emission and area in f32 (its reference B of an emitter equals the f32
    # Ke exactly, so the emitter's B - E is 0 there)
    E = np.array([ke[m] for m in face_mtl], dtype=np.float32).astype(np.float64)
    area = area.astype(np.float32).astype(np.float64)
    return len(V), area, np.array(face_obj), objects, E


def rel_rms(value, truth, a):
    """grouprad's PatchError.relative_rms: 0 for a set the reference leaves dark."""
    total = np.sum(a * truth ** 2)
    return float(np.sqrt(np.sum(a * (value - truth) ** 2)) / np.sqrt(total)) if total > 0 else 0.0


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('bakes', nargs='+')
    ap.add_argument('--obj', required=True, help='the scene as `grouprad export SCENE FILE.obj` wrote it')
    ap.add_argument('--reference', required=True, help='the reference (`grouprad reference SCENE --out FILE.json`)')
    ap.add_argument('--grouprad', default='grouprad', help='the grouprad binary, to check the mesh hash')
    ap.add_argument('--scene', default='plant')
    ap.add_argument('--no-hash-check', action='store_true')
    ap.add_argument('--json', action='store_true', help='print one JSON line per bake')
    args = ap.parse_args()

    nverts, area, face_obj, objects, E = parse_obj(args.obj)
    F = len(area)
    ref = json.load(open(args.reference))
    B = np.array(ref['patch_radiosity'], dtype=np.float64)
    problems = []
    if ref['patches'] != F or len(B) != F:
        problems.append(f"reference has {ref['patches']}/{len(B)} patches, OBJ {F}")
    if ref.get('vertices') is not None and ref['vertices'] != nverts:
        problems.append(f"reference has {ref['vertices']} vertices, OBJ {nverts}")
    if not args.no_hash_check:
        info = subprocess.run([args.grouprad, 'info', args.scene], capture_output=True,
                              text=True, check=True).stdout
        m = re.search(r'mesh hash\s+(\S+)', info)
        if not m or m.group(1) != ref['mesh_hash']:
            problems.append(f"mesh hash: grouprad {m and m.group(1)} vs reference "
                            f"{ref['mesh_hash']}")
    if problems:
        sys.exit('; '.join(problems))

    finite = np.all(np.isfinite(B), axis=1)
    truth = (B - E) @ LUM
    if not args.json:
        print(f"reference {os.path.basename(args.reference)}: mesh hash {ref['mesh_hash']} "
              f"{'(checked)' if not args.no_hash_check else '(not checked)'}, "
              f"{F} patches, {int(finite.sum())} finite, rel. error bar "
              f"{ref.get('relative_error_bar', float('nan')) * 100:.2f}%")
    for path in args.bakes:
        bake = json.load(open(path))
        X = np.array(bake['b_minus_e'] if isinstance(bake, dict) else bake, dtype=np.float64)
        if X.shape != (F, 3):
            sys.exit(f'{path}: shape {X.shape}, expected ({F}, 3)')
        ok = finite & np.all(np.isfinite(X), axis=1)
        if (finite & ~ok).any():
            print(f'{path}: {int((finite & ~ok).sum())} non-finite bake values (dropped)')
        value = X @ LUM
        scene_err = rel_rms(value[ok], truth[ok], area[ok])
        per = {}
        for k, name in enumerate(objects):
            m = ok & (face_obj == k)
            per[name] = rel_rms(value[m], truth[m], area[m])
        worst = max(per, key=per.get)  # first of equals, as grouprad
        # area-weighted mean luminance ratio (bias indicator)
        bias = {name: float(np.sum(area[ok & (face_obj == k)] * value[ok & (face_obj == k)]) /
                            np.sum(area[ok & (face_obj == k)] * truth[ok & (face_obj == k)]))
                for k, name in enumerate(objects)
                if np.sum(area[ok & (face_obj == k)] * truth[ok & (face_obj == k)]) > 0}
        res = {'file': path, 'samples': bake.get('samples'), 'n': bake.get('n'),
               'bake_seconds': bake.get('bake_seconds'),
               'total_seconds': bake.get('total_seconds'),
               'scene_error': scene_err, 'worst_object': worst, 'worst_error': per[worst],
               'leaves_error': per.get('leaves'), 'objects': per, 'mean_ratio': bias}
        if args.json:
            print(json.dumps(res))
            continue
        print(f"\n{path}: samples {res['samples']}, n {res['n']}, bake "
              f"{res['bake_seconds']:.2f} s, total {res['total_seconds']:.2f} s")
        print(f"  scene error {scene_err * 100:.3f}%   worst object {worst} "
              f"{per[worst] * 100:.3f}%   leaves {per.get('leaves', float('nan')) * 100:.3f}%")
        print('  ' + '  '.join(f'{k} {v * 100:.2f}%' for k, v in per.items()))
        print('  mean ratio (area-weighted bake/ref luminance): ' +
              '  '.join(f'{k} {v:.4f}' for k, v in bias.items()))


if __name__ == '__main__':
    main()
