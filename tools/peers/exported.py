"""A scene as `grouprad export SCENE FILE.obj` writes it (OBJ with its MTL beside it), read the
one way every peer script here reads it, and grouprad's error measure
(`src/analysis/metrics.rs`, `patch_error`), so that a peer's per-patch result is scored as
grouprad scores its own. Plain Python: no package needed.
"""
import math
import os
import struct

LUMINANCE = (0.2126, 0.7152, 0.0722)


def luminance(c):
    return sum(w * x for w, x in zip(LUMINANCE, c))


def f32(x):
    """`x` rounded to single precision, as grouprad keeps areas and emission."""
    return struct.unpack('f', struct.pack('f', x))[0]


class Exported:
    """Vertices, faces (0-based vertex indices, in file order: grouprad's patch order), each
    face's object (an index into `objects`) and material name, and the materials' Kd and Ke."""

    def __init__(self, path):
        self.vertices, self.faces, self.face_object, self.face_material = [], [], [], []
        self.objects, mtllib, material = [], None, None
        with open(path) as fh:
            for line in fh:
                t = line.split()
                if not t:
                    continue
                if t[0] == 'v':
                    self.vertices.append([float(x) for x in t[1:4]])
                elif t[0] == 'f':
                    idx = [int(w.split('/')[0]) for w in t[1:]]
                    self.faces.append([i - 1 if i > 0 else len(self.vertices) + i for i in idx])
                    self.face_object.append(len(self.objects) - 1)
                    self.face_material.append(material)
                elif t[0] == 'o':
                    self.objects.append(line.split(None, 1)[1].strip())
                elif t[0] == 'usemtl':
                    material = line.split(None, 1)[1].strip()
                elif t[0] == 'mtllib':
                    mtllib = line.split(None, 1)[1].strip()
        self.materials = {}
        if mtllib:
            current = None
            with open(os.path.join(os.path.dirname(os.path.abspath(path)), mtllib)) as fh:
                for line in fh:
                    t = line.split()
                    if not t:
                        continue
                    if t[0] == 'newmtl':
                        current = t[1]
                        self.materials[current] = {'Kd': (0.0, 0.0, 0.0), 'Ke': (0.0, 0.0, 0.0)}
                    elif t[0] in ('Kd', 'Ke') and current is not None:
                        self.materials[current][t[0]] = tuple(float(x) for x in t[1:4])

    def area(self, face):
        """A planar face's area, by a fan of triangles from its first corner."""
        p = [self.vertices[i] for i in self.faces[face]]
        c = [0.0, 0.0, 0.0]
        for i in range(1, len(p) - 1):
            a = [p[i][k] - p[0][k] for k in range(3)]
            b = [p[i + 1][k] - p[0][k] for k in range(3)]
            c[0] += a[1] * b[2] - a[2] * b[1]
            c[1] += a[2] * b[0] - a[0] * b[2]
            c[2] += a[0] * b[1] - a[1] * b[0]
        return 0.5 * math.sqrt(sum(x * x for x in c))

    def emission(self, face):
        return self.materials[self.face_material[face]]['Ke']


class Measure:
    """grouprad's error of reflected radiosities (`B - E`, per patch) against a reference:
    relative RMS of their luminance over the patches the reference measures (finite), area
    weighted, and the power's relative difference; per object too, the worst object being the
    first of the largest."""

    def __init__(self, scene, reference):
        n = len(scene.faces)
        if reference['patches'] != n or len(reference['patch_radiosity']) != n:
            raise SystemExit(f"the reference has {reference['patches']} patches, the scene {n}")
        self.scene = scene
        self.area = [f32(scene.area(p)) for p in range(n)]
        emission = [[f32(x) for x in scene.emission(p)] for p in range(n)]
        self.emission = emission
        self.truth = [
            luminance([b - e for b, e in zip(ref, emission[p])])
            if all(x is not None and math.isfinite(x) for x in ref) else None
            for p, ref in enumerate(reference['patch_radiosity'])
        ]

    def error(self, reflected, patches):
        diff = total = power = reference_power = 0.0
        for p in patches:
            truth = self.truth[p]
            if truth is None:
                continue
            value = luminance(reflected[p])
            a = self.area[p]
            diff += a * (value - truth) ** 2
            total += a * truth * truth
            power += a * value
            reference_power += a * truth
        relative = math.sqrt(diff) / math.sqrt(total) if total > 0 else 0.0
        return relative, (power - reference_power) / reference_power if reference_power > 0 else 0.0

    def errors(self, reflected):
        """(scene error, scene power difference, {object: error}, worst object)."""
        if len(reflected) != len(self.truth):
            raise SystemExit(f'{len(reflected)} values for {len(self.truth)} patches')
        scene_error, power = self.error(reflected, range(len(reflected)))
        members = {}
        for p, o in enumerate(self.scene.face_object):
            members.setdefault(o, []).append(p)
        objects = {self.scene.objects[o]: self.error(reflected, ps)[0] for o, ps in sorted(members.items())}
        worst = max(objects, key=objects.get)
        return scene_error, power, objects, worst

    def reflected(self, radiosity):
        """`B - E` of radiosities `B` that include the emission."""
        return [[b - e for b, e in zip(bp, ep)] for bp, ep in zip(radiosity, self.emission)]
