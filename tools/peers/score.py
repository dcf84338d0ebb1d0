#!/usr/bin/env python3
"""Error of a peer's per-patch result (rpkCpp's) against a grouprad reference, computed as grouprad's
analysis::metrics::patch_error does (scene relative RMS of the luminance of reflected
radiosity B - E, area weighted, over the patches with a finite reference).

usage: score.py RESULT --obj SCENE.obj --ref REF.json [--mesh-hash HASH]
RESULT: out-N.json ({"patch_radiosity": [[r,g,b],...], ...}) or a JSON-lines dump
(RPK_DUMP: one {"iteration":k,"seconds":t,"B":[...]} per line; every line is scored).
"""
import argparse, json, math, os

ap = argparse.ArgumentParser()
ap.add_argument('result')
ap.add_argument('--obj', required=True, help='the scene as `grouprad export SCENE FILE.obj` wrote it')
ap.add_argument('--ref', required=True, help='the reference (`grouprad reference SCENE --out FILE.json`)')
ap.add_argument('--mesh-hash', help="what `grouprad info SCENE` prints, checked against the reference's")
args = ap.parse_args()

# OBJ: faces (area from the vertices), object of each face, material emission Ke
V, faces, mtllib, obj, mat = [], [], None, None, None
for l in open(args.obj):
    t = l.split()
    if not t: continue
    if t[0] == 'v': V.append([float(x) for x in t[1:4]])
    elif t[0] == 'o': obj = t[1]
    elif t[0] == 'usemtl': mat = t[1]
    elif t[0] == 'mtllib': mtllib = t[1]
    elif t[0] == 'f': faces.append(([int(w.split('/')[0]) - 1 for w in t[1:]], obj, mat))
Ke, m = {}, None
for l in open(os.path.join(os.path.dirname(os.path.abspath(args.obj)), mtllib)):
    t = l.split()
    if not t: continue
    if t[0] == 'newmtl': m = t[1]; Ke[m] = [0.0, 0.0, 0.0]
    elif t[0] == 'Ke': Ke[m] = [float(x) for x in t[1:4]]

def area(idx):
    p = [V[i] for i in idx]; c = [0.0, 0.0, 0.0]
    for i in range(1, len(p) - 1):
        a = [p[i][k] - p[0][k] for k in range(3)]; b = [p[i+1][k] - p[0][k] for k in range(3)]
        c[0] += a[1]*b[2] - a[2]*b[1]; c[1] += a[2]*b[0] - a[0]*b[2]; c[2] += a[0]*b[1] - a[1]*b[0]
    return 0.5 * math.sqrt(sum(x*x for x in c))
A = [area(f) for f, _, _ in faces]
E = [Ke[mm] for _, _, mm in faces]
OBJ = [o for _, o, _ in faces]

ref = json.load(open(args.ref))
assert ref['patches'] == len(faces) == len(ref['patch_radiosity']), (ref['patches'], len(faces))
assert args.mesh_hash is None or ref['mesh_hash'] == args.mesh_hash, ref['mesh_hash']
R = ref['patch_radiosity']

def lum(c): return 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]
def finite(c): return c is not None and all(x is not None and math.isfinite(x) for x in c)

def patch_error(B, patches):
    diff = total = pw = rpw = 0.0
    for p in patches:
        if not finite(R[p]): continue
        e = E[p]
        value = lum([B[p][k] - e[k] for k in range(3)]); truth = lum([R[p][k] - e[k] for k in range(3)])
        diff += A[p] * (value - truth) ** 2; total += A[p] * truth * truth
        pw += A[p] * value; rpw += A[p] * truth
    rel = math.sqrt(diff) / math.sqrt(total) if total > 0 else 0.0
    return rel, (pw - rpw) / rpw if rpw > 0 else 0.0

def score(B):
    assert len(B) == len(faces), len(B)
    rel, power = patch_error(B, range(len(B)))
    objs = {}
    for p, o in enumerate(OBJ): objs.setdefault(o, []).append(p)
    worst = max(((patch_error(B, ps)[0], o) for o, ps in objs.items()))
    return rel, power, worst

first = open(args.result).read(1)
if args.result.endswith('.jsonl'):
    rows = [json.loads(l) for l in open(args.result) if l.strip()]
else:
    d = json.load(open(args.result))
    rows = [{'iteration': d.get('iterations'), 'seconds': d.get('solve_seconds'), 'B': d['patch_radiosity'],
             'wall': d.get('wall_seconds')}]
print('%9s %10s %12s %10s  %s' % ('iteration', 'solve_s', 'rel_rms_%', 'power_%', 'worst object'))
for r in rows:
    rel, power, (wrel, wobj) = score(r['B'])
    print('%9s %10s %12.4f %10.3f  %s %.3f%%' % (r.get('iteration'), '%.4f' % r['seconds'] if r.get('seconds') is not None else '-',
                                              100 * rel, 100 * power, wobj, 100 * wrel))
