#!/usr/bin/env python3
"""Cross-check a grouprad solution against Radiance, an independent renderer.

Exports SCENE with `grouprad export`, builds the same scene for Radiance (diffuse `plastic`
for every face, `light` for emitters, and a black reversed copy of every face a hair behind
it, because grouprad's faces are one-sided and Radiance's reflect on both sides), samples
N x N points on every patch, a little in front of it, runs `rtrace -I` (irradiance, shadow
rays jittered over each piece of a light: unjittered, a penumbra comes out as a staircase) and
prints, per object, the mean irradiance of both and their difference, and the area-weighted
RMS difference of the patch means, against grouprad's irradiance `(B - E) / rho` of the
solution given (a reference file or the JSON of `grouprad solve --json`).

Needs Radiance's programs on PATH: `pip install pyradiance` puts them in its package's
`bin` folder (this script finds them there if pyradiance is importable). Not part of
`cargo test`: a run takes minutes.

    tools/crosscheck-radiance.py cornell --solution ~/.cache/grouprad/cornell-....reference.json

`--transport` gathers the solution's own light once with Radiance instead of solving: where a
solution disagrees with Radiance's, it tells whether the transport (form factors, visibility)
or the radiosities it gathers are wrong. `--against SECOND` compares two grouprad solutions of one mesh instead (the directed
reference against the gathered one, say), patch by patch, and needs no Radiance. `--fixed-mesh`
exports the mesh as built, for solutions made with `--fixed-mesh` (grouprad refines by default).
"""

import argparse
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile

LUMINANCE = (0.2126, 0.7152, 0.0722)


def radiance_path():
    """Puts pyradiance's bundled programs on PATH, if it is installed and rtrace is not."""
    if shutil.which("rtrace"):
        return
    try:
        import pyradiance  # noqa: F401 (only for its folder)
    except ImportError:
        sys.exit("error: rtrace not found: `pip install pyradiance`, or put Radiance on PATH")
    base = os.path.dirname(pyradiance.__file__)
    os.environ["PATH"] = os.path.join(base, "bin") + os.pathsep + os.environ["PATH"]
    os.environ["RAYPATH"] = "." + os.pathsep + os.path.join(base, "lib")


def read_obj(path):
    """The exported OBJ's faces in patch order: (object, material, corner positions)."""
    vertices, faces, obj, mtl = [], [], "", ""
    with open(path) as f:
        for number, line in enumerate(f, 1):
            parts = line.split()
            if not parts:
                continue
            if parts[0] == "v":
                vertices.append(tuple(float(x) for x in parts[1:4]))
            elif parts[0] in ("o", "g"):
                obj = parts[1] if len(parts) > 1 else ""
            elif parts[0] == "usemtl":
                mtl = parts[1]
            elif parts[0] == "f":
                try:
                    corners = [vertices[int(p.split("/")[0]) - 1] for p in parts[1:]]
                except (ValueError, IndexError):
                    sys.exit(f"error: {path}:{number}: a face this script cannot read: {line.strip()}")
                faces.append((obj, mtl, corners))
    return faces


def read_mtl(path):
    materials, name = {}, None
    with open(path) as f:
        for line in f:
            parts = line.split()
            if not parts:
                continue
            if parts[0] == "newmtl":
                name = parts[1]
                materials[name] = {"Kd": (0.5, 0.5, 0.5), "Ke": (0.0, 0.0, 0.0)}
            elif parts[0] in ("Kd", "Ke") and name:
                materials[name][parts[0]] = tuple(float(x) for x in parts[1:4])
    return materials


def sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def normalised(a):
    length = math.sqrt(a[0] ** 2 + a[1] ** 2 + a[2] ** 2)
    return (a[0] / length, a[1] / length, a[2] / length) if length > 0 else (0.0, 0.0, 0.0)


def newell(corners):
    """Area and unit normal of a polygon (Newell's method)."""
    n = [0.0, 0.0, 0.0]
    for i, a in enumerate(corners):
        b = corners[(i + 1) % len(corners)]
        n[0] += (a[1] - b[1]) * (a[2] + b[2])
        n[1] += (a[2] - b[2]) * (a[0] + b[0])
        n[2] += (a[0] - b[0]) * (a[1] + b[1])
    area = 0.5 * math.sqrt(n[0] ** 2 + n[1] ** 2 + n[2] ** 2)
    return area, normalised(tuple(n))


def sample_points(corners, n):
    """N x N points spread evenly over a quad (bilinearly) or a triangle (its sub-triangles'
    centroids, N^2 of equal area)."""
    if len(corners) == 4:
        a, b, c, d = corners
        points = []
        for j in range(n):
            for i in range(n):
                s, t = (i + 0.5) / n, (j + 0.5) / n
                ab = [a[k] + (b[k] - a[k]) * s for k in range(3)]
                dc = [d[k] + (c[k] - d[k]) * s for k in range(3)]
                points.append(tuple(ab[k] + (dc[k] - ab[k]) * t for k in range(3)))
        return points
    a, b, c = corners[:3]
    point = lambda i, j: tuple(a[k] + (b[k] - a[k]) * i / n + (c[k] - a[k]) * j / n for k in range(3))
    points = []
    for j in range(n):
        for i in range(n - j):
            tri = [point(i, j), point(i + 1, j), point(i, j + 1)]
            points.append(tuple(sum(p[k] for p in tri) / 3 for k in range(3)))
            if i + j + 1 < n:
                tri = [point(i + 1, j), point(i + 1, j + 1), point(i, j + 1)]
                points.append(tuple(sum(p[k] for p in tri) / 3 for k in range(3)))
    return points


def write_scene(faces, materials, folder, behind, glowing=None):
    """The Radiance scene: every face with its material, and a reversed black copy `behind`
    behind it so that its back absorbs, as grouprad's one-sided faces do. With `glowing` (a
    radiosity per face), every face that is not an emitter glows with its reflected radiosity
    instead of reflecting: one bounce then gathers that solution's light."""
    lines = ["void plastic black 0 0 5 0 0 0 0 0"]
    for name, m in materials.items():
        ke = m["Ke"]
        if max(ke) > 0:
            # A light's radiance is its radiosity over pi; it emits from its front only.
            lines.append(f"void light {name} 0 0 3 {ke[0] / math.pi} {ke[1] / math.pi} {ke[2] / math.pi}")
        else:
            kd = m["Kd"]
            lines.append(f"void plastic {name} 0 0 5 {kd[0]} {kd[1]} {kd[2]} 0 0")
    for i, (_, mtl, corners) in enumerate(faces):
        _, normal = newell(corners)
        flat = " ".join(f"{c[0]} {c[1]} {c[2]}" for c in corners)
        if glowing is not None and max(materials.get(mtl, {"Ke": (0, 0, 0)})["Ke"]) == 0:
            # A glow of radius 0 is no light source: only the ambient (indirect) rays see it.
            b = [x / math.pi for x in glowing[i]]
            lines.append(f"void glow g{i} 0 0 4 {b[0]} {b[1]} {b[2]} 0")
            mtl = f"g{i}"
        lines.append(f"{mtl} polygon f{i} 0 0 {3 * len(corners)} {flat}")
        back = [tuple(c[k] - normal[k] * behind for k in range(3)) for c in reversed(corners)]
        flat = " ".join(f"{c[0]} {c[1]} {c[2]}" for c in back)
        lines.append(f"black polygon b{i} 0 0 {3 * len(corners)} {flat}")
    rad = os.path.join(folder, "scene.rad")
    with open(rad, "w") as f:
        f.write("\n".join(lines) + "\n")
    octree = os.path.join(folder, "scene.oct")
    with open(octree, "wb") as f:
        made = subprocess.run(["oconv", rad], stdout=f, stderr=subprocess.PIPE, text=True)
    warnings = [line for line in made.stderr.splitlines() if "non-planar" in line]
    if made.returncode != 0:
        sys.exit(f"error: oconv {rad} failed:\n{made.stderr}")
    if warnings:
        # A bilinear cell of a non-planar quad (the Cornell box's tilted walls) is off its
        # plane by far less than a sample's lift; Radiance warns of each one.
        print(f"oconv: {len(warnings)} faces are not exactly planar (Radiance warns, and uses them)", file=sys.stderr)
    return octree


def selected(corners, normal, facing, box):
    """Whether a patch faces the way asked (up, down or side: its normal's y against the rest)
    and has its centre inside box (x0,y0,z0,x1,y1,z1)."""
    if facing:
        way = "up" if normal[1] > 0.5 else "down" if normal[1] < -0.5 else "side"
        if way != facing:
            return False
    if box:
        centre = [sum(c[k] for c in corners) / len(corners) for k in range(3)]
        if not all(box[k] <= centre[k] <= box[k + 3] for k in range(3)):
            return False
    return True


def read_solution(path):
    """Per patch radiosity of a reference file or of `solve --json` output."""
    with open(path) as f:
        solution = json.load(f)
    if "patch_radiosity" in solution:
        return solution["patch_radiosity"]
    if "patches" in solution:
        return [p["radiosity"] for p in solution["patches"]]
    sys.exit(f"error: {path}: neither a reference file nor `solve --json` output")


def luminance(rgb):
    return sum(w * c for w, c in zip(LUMINANCE, rgb))


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("scene", help="a built-in scene name or an OBJ file, as grouprad takes it")
    parser.add_argument("--solution", required=True, help="a grouprad reference file or `solve --json` output")
    parser.add_argument("--grouprad", default="target/release/grouprad", help="the grouprad binary")
    parser.add_argument("--points", type=int, default=4, help="N: N x N points a patch (default 4)")
    parser.add_argument("--ab", type=int, default=16, help="rtrace -ab: ambient bounces (default 16)")
    parser.add_argument("--ad", type=int, default=4096, help="rtrace -ad: ambient divisions (default 4096)")
    parser.add_argument("--dj", type=float, default=1.0,
                        help="rtrace -dj: shadow rays jittered over each piece of a light (default 1). 0 tests the "
                             "pieces' centres only, which draws a penumbra as a staircase")
    parser.add_argument("--objects", help="only these objects (comma-separated), to save time")
    parser.add_argument("--fixed-mesh", action="store_true",
                        help="export the mesh as built (`grouprad export --fixed-mesh`), for a solution made so")
    parser.add_argument("--keep", help="write the per-patch irradiances (JSON) here")
    parser.add_argument("--facing", choices=["up", "down", "side"], help="only patches facing this way")
    parser.add_argument("--box", help="only patches whose centre lies in x0,y0,z0,x1,y1,z1 (scene units)")
    parser.add_argument("--transport", action="store_true",
                        help="instead of Radiance's own solution, one bounce of the solution given: every face glows with "
                             "its radiosity, and Radiance gathers it (-ab 1). Differences then lie in the transport "
                             "(form factors, visibility, one-sidedness), not in the radiosities")
    parser.add_argument("--kept", help="instead of running Radiance, its values from an earlier run's --keep file "
                        "(of the same mesh), to report a part of the scene again")
    parser.add_argument("--against", help="instead of Radiance, this second grouprad solution of the same mesh: "
                        "the per-object table of two solutions, patch by patch (no sampling, no rtrace)")
    args = parser.parse_args()
    if not (args.against or args.kept):
        radiance_path()

    radiosity = read_solution(args.solution)

    folder = tempfile.mkdtemp(prefix="grouprad-crosscheck-")
    obj = os.path.join(folder, "scene.obj")
    export = [args.grouprad, "export", args.scene, obj] + (["--fixed-mesh"] if args.fixed_mesh else [])
    subprocess.run(export, check=True, stdout=subprocess.DEVNULL)
    faces = read_obj(obj)
    materials = read_mtl(os.path.join(folder, "scene.mtl"))
    if len(faces) != len(radiosity):
        sys.exit(f"error: {args.solution}: {len(radiosity)} patches, but {args.scene} has {len(faces)}")
    xs = [c[k] for _, _, corners in faces for c in corners for k in range(3)]
    diagonal = math.sqrt(sum((max(xs[k::3]) - min(xs[k::3])) ** 2 for k in range(3)))
    if args.transport:
        # The solution's own light gathered once: its transport (form factors, visibility) alone.
        args.ab = 1
    glowing = radiosity if args.transport else None
    octree = None if args.against or args.kept else write_scene(faces, materials, folder, 1e-5 * diagonal, glowing)

    wanted = set(args.objects.split(",")) if args.objects else None
    box = [float(x) for x in args.box.split(",")] if args.box else None
    patches, lines = [], []
    for i, (name, mtl, corners) in enumerate(faces):
        m = materials.get(mtl, {"Kd": (0.5, 0.5, 0.5), "Ke": (0, 0, 0)})
        if max(m["Ke"]) > 0 or (wanted and name not in wanted):
            continue
        area, normal = newell(corners)
        if not selected(corners, normal, args.facing, box):
            continue
        points = sample_points(corners, args.points)
        # A point is lifted off its face so that rtrace starts in front of it, but by little
        # against the patch: lifted 0.6 mm, a point on the floor of a 3.5 mm trench between
        # keys sees 9% more of the sky through it.
        lift = min(1e-4 * diagonal, 1e-3 * math.sqrt(area))
        for p in points:
            q = tuple(p[k] + normal[k] * lift for k in range(3))
            lines.append(f"{q[0]} {q[1]} {q[2]} {normal[0]} {normal[1]} {normal[2]}")
        patches.append((i, name, area, m["Kd"], len(points)))
    if args.kept:
        # Radiance's values of an earlier run, kept with --keep: report a part of the scene again.
        with open(args.kept) as f:
            kept = {row["patch"]: row["radiance"] for row in json.load(f)}
        missing = [i for i, *_ in patches if i not in kept]
        if missing:
            sys.exit(f"error: {args.kept}: no value for patch {missing[0]} (was it kept from this mesh?)")
        values = [tuple(kept[i]) for i, *_ in patches]
        patches = [(i, name, area, kd, 1) for i, name, area, kd, _ in patches]
        independent_name = "Radiance"
    elif args.against:
        # Two grouprad solutions of one mesh against each other: the second takes Radiance's place.
        other = read_solution(args.against)
        if len(other) != len(faces):
            sys.exit(f"error: {args.against}: {len(other)} patches, but {args.scene} has {len(faces)}")
        values = []
        for i, _, _, kd, _ in patches:
            e = materials_emission(faces, materials, i)
            values.append(tuple((other[i][k] - e[k]) / kd[k] if kd[k] > 0 else 0.0 for k in range(3)))
        patches = [(i, name, area, kd, 1) for i, name, area, kd, _ in patches]
        independent_name = "against"
    else:
        values = radiance(lines, len(patches), octree, args)
        independent_name = "Radiance"

    report(patches, values, radiosity, faces, materials, independent_name, args.keep)


def radiance(lines, patch_count, octree, args):
    """rtrace's irradiance at each point, the points shared among one rtrace a processor."""
    command = ["rtrace", "-h", "-I", "-ab", str(args.ab), "-ad", str(args.ad), "-as", "0", "-aa", "0",
               "-lw", "1e-9", "-lr", "-40", "-dj", str(args.dj), "-ds", "0.01", "-dt", "0", "-dc", "1", octree]
    print(f"rtrace: {len(lines)} points on {patch_count} patches ({' '.join(command[1:-1])})", file=sys.stderr)
    # Every worker takes every n-th point, so that slow places (gaps) are shared out evenly. Its
    # points and its answers go through files: pipes both ways could fill and wait on each other.
    workers = max(1, min(os.cpu_count() or 1, len(lines)))
    chunks = [lines[i::workers] for i in range(workers)]
    with tempfile.TemporaryDirectory(prefix="grouprad-rtrace-") as folder:
        runs = []
        for i, chunk in enumerate(chunks):
            points, answers = (os.path.join(folder, f"{i}.{end}") for end in ("in", "out"))
            with open(points, "w") as f:
                f.write("\n".join(chunk) + "\n")
            with open(points) as source, open(answers, "w") as sink:
                runs.append((subprocess.Popen(command, stdin=source, stdout=sink), answers))
        results = []
        for (run, answers), chunk in zip(runs, chunks):
            if run.wait() != 0:
                sys.exit(f"error: rtrace failed with status {run.returncode}")
            with open(answers) as f:
                got = [tuple(float(x) for x in line.split()[:3]) for line in f if line.strip()]
            if len(got) != len(chunk):
                sys.exit(f"error: rtrace returned {len(got)} values for {len(chunk)} points")
            results.append(got)
    return [results[i % workers][i // workers] for i in range(len(lines))]


def report(patches, values, radiosity, faces, materials, independent_name, keep):
    """Per object, the mean irradiance of both and their differences."""
    per_object, rows, at = {}, [], 0
    for i, name, area, kd, count in patches:
        independent = tuple(sum(v[k] for v in values[at:at + count]) / count for k in range(3))
        at += count
        ours = tuple((radiosity[i][k] - materials_emission(faces, materials, i)[k]) / kd[k] if kd[k] > 0 else 0.0
                     for k in range(3))
        rows.append({"patch": i, "object": name, "area": area, "radiance": independent, "grouprad": ours})
        o = per_object.setdefault(name, [0.0, 0.0, 0.0, 0.0, 0.0])
        a, b = luminance(independent), luminance(ours)
        o[0] += area
        o[1] += area * a
        o[2] += area * b
        o[3] += area * (b - a) ** 2
        o[4] += area * a * a

    print(f"{'object':<18} {independent_name:>10} {'grouprad':>10} {'mean diff':>10} {'RMS diff':>9}")
    total = [0.0, 0.0]
    for name, (area, a, b, d2, a2) in per_object.items():
        total[0] += d2
        total[1] += a2
        mean = (b - a) / a * 100 if a > 0 else 0.0
        rms = math.sqrt(d2 / a2) * 100 if a2 > 0 else 0.0
        print(f"{name:<18} {a / area:>10.4f} {b / area:>10.4f} {mean:>+9.2f}% {rms:>8.2f}%")
    print(f"{'all patches':<18} {'':>10} {'':>10} {'':>10} {math.sqrt(total[0] / total[1]) * 100:>8.2f}%")
    print("(irradiance W/m^2, area-weighted means of luminance; RMS of patch-mean differences over the RMS"
          f" of {independent_name}'s, area-weighted)")
    if keep:
        with open(keep, "w") as f:
            json.dump(rows, f)


def materials_emission(faces, materials, i):
    return materials.get(faces[i][1], {"Ke": (0.0, 0.0, 0.0)})["Ke"]


if __name__ == "__main__":
    main()
