#!/usr/bin/env python
"""Bake diffuse light (B - E) with Blender Cycles on a grouprad OBJ export.

usage: cycles_bake.py SAMPLES N OUT.json --obj SCENE.obj [--check-import] [--seed S]

  SAMPLES  scene.cycles.samples (paths per bake point)
  N        split every quad patch N x N (bilinear) before baking; N = 1 keeps the patch
  OUT      JSON: {"b_minus_e": [[r,g,b] x patches], "bake_seconds": .., ...}

Per original patch the value is the area-weighted mean over its N*N sub-faces of the
mean of each sub-face's 4 baked corner values.  The bake mesh is one object whose faces
are the OBJ faces in file order, each replaced by its N*N sub-faces (consecutive), with
unshared vertices (so every corner gets its own bake point and its own noise seed).

Run single-threaded:  OMP_NUM_THREADS=1 taskset -c 1 venv/bin/python cycles_bake.py 16 2 out.json --obj plant.obj
"""
import argparse
import json
import os
import sys
import time

T_START = time.perf_counter()

import numpy as np  # noqa: E402
from exported import Exported  # noqa: E402
import bpy  # noqa: E402


def parse_obj(path):
    """The exported scene (`exported.py`) as arrays: vertices, faces (0-based), per-face object
    index and material name, the objects' names, the materials' Kd and Ke."""
    scene = Exported(path)
    return (np.array(scene.vertices, dtype=np.float64), scene.faces, np.array(scene.face_object),
            scene.face_material, scene.objects, scene.materials)


def quad_area(p):
    """p: (..., 4, 3) -> area of the (planar) quad = |d02 x d13| / 2."""
    return 0.5 * np.linalg.norm(np.cross(p[..., 2, :] - p[..., 0, :],
                                         p[..., 3, :] - p[..., 1, :]), axis=-1)


def subdivide(P, n):
    """P: (F, 4, 3) quads -> (F*n*n, 4, 3) bilinear sub-quads, same winding, sub-faces of
    face f are rows f*n*n .. f*n*n + n*n - 1."""
    if n == 1:
        return P.copy()
    p0, p1, p2, p3 = (P[:, k, None, :] for k in range(4))

    def at(u, v):  # u, v: (m,) -> (F, m, 3)
        u = u[None, :, None]
        v = v[None, :, None]
        return (1 - u) * (1 - v) * p0 + u * (1 - v) * p1 + u * v * p2 + (1 - u) * v * p3

    ii, jj = np.meshgrid(np.arange(n), np.arange(n), indexing='ij')
    i = ii.ravel().astype(np.float64)
    j = jj.ravel().astype(np.float64)
    c = np.stack([at(i / n, j / n), at((i + 1) / n, j / n),
                  at((i + 1) / n, (j + 1) / n), at(i / n, (j + 1) / n)], axis=2)
    return c.reshape(-1, 4, 3)  # (F, n*n, 4, 3) -> (F*n*n, 4, 3)


def build_material(name, kd, ke):
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    nt = mat.node_tree
    for node in list(nt.nodes):
        nt.nodes.remove(node)
    out = nt.nodes.new('ShaderNodeOutputMaterial')
    out.target = 'CYCLES'
    emit = any(x > 0 for x in ke)
    has_kd = any(x > 0 for x in kd)
    diff = None
    if has_kd or not emit:
        diff = nt.nodes.new('ShaderNodeBsdfDiffuse')
        diff.inputs['Color'].default_value = (*kd, 1.0)
        diff.inputs['Roughness'].default_value = 0.0  # Lambert
    front = diff
    if emit:
        em = nt.nodes.new('ShaderNodeEmission')
        em.inputs['Color'].default_value = (*ke, 1.0)
        em.inputs['Strength'].default_value = 1.0
        if diff is not None:
            add = nt.nodes.new('ShaderNodeAddShader')
            nt.links.new(diff.outputs[0], add.inputs[0])
            nt.links.new(em.outputs[0], add.inputs[1])
            front = add
        else:
            front = em
    # one-sided: the back of every face is black (absorbs, emits nothing)
    geo = nt.nodes.new('ShaderNodeNewGeometry')
    black = nt.nodes.new('ShaderNodeBsdfDiffuse')
    black.inputs['Color'].default_value = (0.0, 0.0, 0.0, 1.0)
    mix = nt.nodes.new('ShaderNodeMixShader')
    nt.links.new(geo.outputs['Backfacing'], mix.inputs['Fac'])
    nt.links.new(front.outputs[0], mix.inputs[1])   # Fac = 0: front
    nt.links.new(black.outputs[0], mix.inputs[2])   # Fac = 1: back
    nt.links.new(mix.outputs[0], out.inputs['Surface'])
    mat.cycles.emission_sampling = 'FRONT' if emit else 'NONE'
    return mat


def check_import(obj_path, V, faces, face_obj, objects):
    """Cross-check: Blender's OBJ importer sees the same faces in the same order."""
    bpy.ops.wm.obj_import(filepath=obj_path, forward_axis='Y', up_axis='Z',
                          use_split_objects=True, use_split_groups=False,
                          validate_meshes=False)
    imported = {o.name: o for o in bpy.context.scene.objects if o.type == 'MESH'}
    ok = True
    total = 0
    for k, name in enumerate(objects):
        ob = imported.get(name)
        idx = np.nonzero(face_obj == k)[0]
        if ob is None:
            print(f'check-import: object {name} missing'); ok = False; continue
        me = ob.data
        nf = len(me.polygons)
        total += nf
        co = np.empty(len(me.vertices) * 3); me.vertices.foreach_get('co', co)
        co = co.reshape(-1, 3)
        mw = np.array(ob.matrix_world)
        co = co @ mw[:3, :3].T + mw[:3, 3]
        ls = np.empty(nf, dtype=np.int32); me.polygons.foreach_get('loop_start', ls)
        lt = np.empty(nf, dtype=np.int32); me.polygons.foreach_get('loop_total', lt)
        lv = np.empty(len(me.loops), dtype=np.int32); me.loops.foreach_get('vertex_index', lv)
        if nf != len(idx) or np.any(lt != 4):
            print(f'check-import: {name}: {nf} faces vs {len(idx)}'); ok = False; continue
        got = co[lv[(ls[:, None] + np.arange(4)[None, :])]]
        want = V[np.array([faces[i] for i in idx])]
        err = np.abs(got - want).max()
        print(f'check-import: {name:8s} {nf:6d} faces, max |dx| {err:.2e}')
        ok &= err < 1e-5
    print(f'check-import: {total} faces total, {"OK" if ok else "MISMATCH"}')
    for ob in list(imported.values()):
        bpy.data.objects.remove(ob, do_unlink=True)
    return ok


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('samples', type=int)
    ap.add_argument('n', type=int)
    ap.add_argument('out')
    ap.add_argument('--obj', required=True, help='the scene as `grouprad export SCENE FILE.obj` wrote it')
    ap.add_argument('--seed', type=int, default=0)
    ap.add_argument('--check-import', action='store_true',
                    help='also import with bpy.ops.wm.obj_import and compare face order')
    ap.add_argument('--threads', type=int, default=1)

    args = ap.parse_args(sys.argv[sys.argv.index('--') + 1:] if '--' in sys.argv else None)
    n = args.n

    V, faces, face_obj, face_mtl, objects, mats = parse_obj(args.obj)
    F = len(faces)
    if any(len(f) != 4 for f in faces):
        sys.exit('only quad patches are supported')
    P = V[np.array(faces)]                     # (F, 4, 3)
    print(f'{args.obj}: {F} faces, {len(V)} vertices, objects {objects}')

    bpy.ops.wm.read_factory_settings(use_empty=True)
    if args.check_import and not check_import(args.obj, V, faces, face_obj, objects):
        sys.exit('OBJ import mismatch')

    # --- bake mesh: one object, OBJ face order, N*N consecutive sub-faces per patch
    S = subdivide(P, n)                        # (F*n*n, 4, 3)
    nsub = len(S)
    assert nsub == F * n * n
    sub_area = quad_area(S).reshape(F, n * n)
    me = bpy.data.meshes.new('plant_bake')
    me.vertices.add(nsub * 4)
    me.vertices.foreach_set('co', S.reshape(-1).astype(np.float32))
    me.loops.add(nsub * 4)
    me.loops.foreach_set('vertex_index', np.arange(nsub * 4, dtype=np.int32))
    me.polygons.add(nsub)
    me.polygons.foreach_set('loop_start', np.arange(0, nsub * 4, 4, dtype=np.int32))
    mat_names = sorted(set(face_mtl))
    mat_index = np.array([mat_names.index(m) for m in face_mtl], dtype=np.int32)
    me.polygons.foreach_set('material_index', np.repeat(mat_index, n * n))
    me.polygons.foreach_set('use_smooth', np.zeros(nsub, dtype=bool))
    me.update(calc_edges=True)
    bad = me.validate(verbose=False)
    assert not bad, 'mesh.validate() changed the mesh'
    assert len(me.polygons) == nsub and len(me.loops) == 4 * nsub
    for m in mat_names:
        me.materials.append(build_material(m, mats[m]['Kd'], mats[m]['Ke']))
    attr = me.color_attributes.new('bake', 'FLOAT_COLOR', 'CORNER')
    me.color_attributes.active_color = attr
    me.attributes.active_color = attr
    ob = bpy.data.objects.new('plant_bake', me)
    scene = bpy.context.scene
    scene.collection.objects.link(ob)
    bpy.context.view_layer.objects.active = ob
    ob.select_set(True)

    # --- black world
    world = bpy.data.worlds.new('black')
    world.use_nodes = True
    bg = world.node_tree.nodes.get('Background')
    if bg is not None:
        bg.inputs['Color'].default_value = (0, 0, 0, 1)
        bg.inputs['Strength'].default_value = 0.0
    world.color = (0, 0, 0)
    scene.world = world

    # --- Cycles settings
    scene.render.engine = 'CYCLES'
    try:
        bpy.context.preferences.addons['cycles'].preferences.compute_device_type = 'NONE'
    except Exception:
        pass
    c = scene.cycles
    c.device = 'CPU'
    c.samples = args.samples
    c.use_adaptive_sampling = False
    c.use_denoising = False
    c.max_bounces = 256
    c.diffuse_bounces = 256
    c.glossy_bounces = 0
    c.transmission_bounces = 0
    c.volume_bounces = 0
    c.transparent_max_bounces = 0
    c.sample_clamp_direct = 0.0
    c.sample_clamp_indirect = 0.0
    c.seed = args.seed
    c.use_animated_seed = False
    scene.render.threads_mode = 'FIXED'
    scene.render.threads = args.threads
    bk = scene.render.bake
    bk.target = 'VERTEX_COLORS'
    bk.use_clear = True
    bk.use_selected_to_active = False

    t0 = time.perf_counter()
    res = bpy.ops.object.bake(type='DIFFUSE', pass_filter={'DIRECT', 'INDIRECT', 'COLOR'},
                              target='VERTEX_COLORS', use_clear=True)
    bake_s = time.perf_counter() - t0
    if res != {'FINISHED'}:
        sys.exit(f'bake failed: {res}')
    print(f'bake: {args.samples} samples, n={n}, {nsub} faces, {4 * nsub} corners, '
          f'{bake_s:.3f} s')

    col = np.empty(4 * nsub * 4, dtype=np.float32)
    me.color_attributes['bake'].data.foreach_get('color', col)
    col = col.reshape(nsub, 4, 4)[:, :, :3].astype(np.float64)
    sub_mean = col.mean(axis=1).reshape(F, n * n, 3)        # mean of corners per sub-face
    w = sub_area / sub_area.sum(axis=1, keepdims=True)
    patch = (sub_mean * w[:, :, None]).sum(axis=1)           # (F, 3)
    total_s = time.perf_counter() - T_START
    out = {
        'format': 'cycles-bake-1',
        'obj': os.path.abspath(args.obj),
        'patches': F,
        'samples': args.samples,
        'n': n,
        'seed': args.seed,
        'threads': args.threads,
        'blender': bpy.app.version_string,
        'bake_points': int(4 * nsub),
        'bake_seconds': bake_s,
        'total_seconds': total_s,
        'quantity': 'B - E (reflected radiosity, W/m^2) per patch, OBJ face order',
        'b_minus_e': np.round(patch, 9).tolist(),
    }
    with open(args.out, 'w') as fh:
        json.dump(out, fh)
    print(f'wrote {args.out}: {F} patches, bake {bake_s:.3f} s, total {total_s:.3f} s '
          f'(incl. writing: {time.perf_counter() - T_START:.3f} s)')


if __name__ == '__main__':
    main()
