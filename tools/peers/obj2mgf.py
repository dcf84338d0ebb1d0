#!/usr/bin/env python3
"""Convert grouprad's exported OBJ+MTL to MGF for rpkCpp.

usage: obj2mgf.py cornell.obj cornell.mgf [scale]

* one MGF face per OBJ face, same order (rpkCpp numbers patches in face order);
* geometry scaled by `scale` (default 1000, metres -> millimetres): rpkCpp drops
  faces whose |normal| (= 2*area) < 1e-6 (Numeric::EPSILON) and the cornell mesh
  has faces of 2.5e-7 m^2. Radiosity (W/m^2 per unit area) is scale invariant in a
  diffuse scene; only areas change, and the error uses the OBJ's own areas;
* colours: rpkCpp's MGF reader (src/io/mgf/mgfHandlerMaterial.cpp, mgfGetColor)
  builds XYZ = (cx/cy*I, I, (1-cx-cy)/cy*I) from (cxy, intensity I) and converts it
  with its XYZ->RGB matrix built from the tone-mapping monitor primaries
  (defaults in src/tonemap/ToneMappingContext.cpp: r .64 .33, g .29 .60,
  b .15 .06, white 1/3 1/3; src/common/cie.cpp). So for a wanted RGB we take
  XYZ = M_rgb2xyz * RGB (the same matrix, cie.cpp) and write cxy = (X,Y)/(X+Y+Z),
  rd = Y.  Emission: rpkCpp divides `ed` by WHITE_EFFICACY = 183.07 (lm -> W) and
  stores the result as the EDF's Kd = emittance = radiant exitance [W/m^2]; the
  solver's self-emitted radiance is Kd/pi. grouprad's Ke is exitance (radiosity),
  so ed = 183.07 * Y(Ke).  => rpkCpp Rd = Kd, rpkCpp emittance = Ke, radiance Ke/pi.
* `sides 1`: one-sided (rpkCpp's default -force-onesided does that anyway).
"""
import sys

from exported import Exported

WHITE_EFFICACY = 183.07

# monitor primaries (rpkCpp defaults)
xr, yr, xg, yg, xb, yb, xw, yw = 0.640, 0.330, 0.290, 0.600, 0.150, 0.060, 1 / 3, 1 / 3
D = xr * (yg - yb) + xg * (yb - yr) + xb * (yr - yg)
CrD = (1 / yw) * (xw * (yg - yb) - yw * (xg - xb) + xg * yb - xb * yg)
CgD = (1 / yw) * (xw * (yb - yr) - yw * (xb - xr) - xr * yb + xb * yr)
CbD = (1 / yw) * (xw * (yr - yg) - yw * (xr - xg) + xr * yg - xg * yr)
RGB2XYZ = [
    [xr * CrD / D, xg * CgD / D, xb * CbD / D],
    [yr * CrD / D, yg * CgD / D, yb * CbD / D],
    [(1 - xr - yr) * CrD / D, (1 - xg - yg) * CgD / D, (1 - xb - yb) * CbD / D],
]


def rgb_to_cxy_Y(rgb):
    X, Y, Z = (sum(RGB2XYZ[i][j] * rgb[j] for j in range(3)) for i in range(3))
    s = X + Y + Z
    if s <= 0:
        return 1 / 3, 1 / 3, 0.0  # black (an emitter's reflectance): any chromaticity
    return X / s, Y / s, Y


def main():
    obj, out = sys.argv[1], sys.argv[2]
    scale = float(sys.argv[3]) if len(sys.argv) > 3 else 1000.0
    scene = Exported(obj)
    verts, mats = scene.vertices, scene.materials
    faces = [(scene.objects[o], m, idx) for o, m, idx in zip(scene.face_object, scene.face_material, scene.faces)]
    with open(out, 'w') as f:
        f.write('# converted from %s: %d faces, %d vertices, scale %g\n' % (obj, len(faces), len(verts), scale))
        for name, m in mats.items():
            cx, cy, Y = rgb_to_cxy_Y(m['Kd'])
            f.write('m %s =\n\tsides 1\n\tc\n\t\tcxy %.9f %.9f\n\trd %.9f\n' % (name, cx, cy, Y))
            if any(m['Ke']):
                cx, cy, Y = rgb_to_cxy_Y(m['Ke'])
                f.write('\tc\n\t\tcxy %.9f %.9f\n\ted %.9g\n' % (cx, cy, Y * WHITE_EFFICACY))
        f.write('c\n')
        for i, v in enumerate(verts):
            f.write('v v%d =\n\tp %.9g %.9g %.9g\n' % (i + 1, v[0] * scale, v[1] * scale, v[2] * scale))
        cur_obj, cur_mat = None, None
        for name, m, idx in faces:
            if name != cur_obj:
                if cur_obj is not None:
                    f.write('o\n')
                f.write('o %s\n' % name)
                cur_obj = name
            if m != cur_mat:
                f.write('m %s\n' % m)
                cur_mat = m
            f.write('f ' + ' '.join('v%d' % (i + 1) for i in idx) + '\n')
        if cur_obj is not None:
            f.write('o\n')
    print('wrote %s: %d faces, %d vertices, %d materials' % (out, len(faces), len(verts), len(mats)))


if __name__ == '__main__':
    main()
