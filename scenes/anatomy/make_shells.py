#!/usr/bin/env python3
"""Makes the three enclosing shells of the anatomy scene: torso.obj, pericardium.obj and
renal_fascia.obj, closed ellipsoids in millimetres of the HuBMAP body frame (the glTF files'
metres x 1000, the frame the scene puts the organs in).

These shells are made for this scene, not anatomy data: each is the smallest ellipsoid, with
axes along x, y, z, of (nearly) least volume (enclosing_ellipsoid's search) that holds every
vertex of what it encloses at a normalised radius of at most 1 / (1 + MARGIN). pericardium encloses the heart's 14 parts, renal_fascia the right
kidney's 24 parts, torso both shells (so the nesting is torso > fascia/pericardium > organ).
Each ellipsoid is an icosphere subdivided SUBDIVISIONS times (20 * 4^n triangles), counter-
clockwise outward, so the voxelizer sees a closed, manifold solid.

Usage: python3 make_shells.py   (run in scenes/anatomy; reads the two .glb files there)
"""
import json
import math
import struct

MARGIN = 0.06        # clearance, as a fraction of each semi-axis
TORSO_MARGIN = 0.10
SUBDIVISIONS = 4
SHELL_EXPONENT = 3   # superellipsoid exponents: 2 is an ellipsoid, larger is boxier (tighter)
TORSO_EXPONENT = 4


def glb_positions(path):
    """Every POSITION of every mesh a node of the default scene uses, in metres. The HuBMAP files
    have no node transforms; a file with one is refused rather than read wrongly."""
    data = open(path, "rb").read()
    json_len = struct.unpack_from("<I", data, 12)[0]
    doc = json.loads(data[20:20 + json_len])
    bin_start = 20 + json_len + 8
    points = []

    def walk(index):
        node = doc["nodes"][index]
        if any(k in node for k in ("matrix", "translation", "rotation", "scale")):
            raise SystemExit(path + ": node " + str(index) + " has a transform")
        if "mesh" in node:
            for prim in doc["meshes"][node["mesh"]]["primitives"]:
                acc = doc["accessors"][prim["attributes"]["POSITION"]]
                view = doc["bufferViews"][acc["bufferView"]]
                stride = view.get("byteStride", 12)
                base = bin_start + view.get("byteOffset", 0) + acc.get("byteOffset", 0)
                for k in range(acc["count"]):
                    points.append(struct.unpack_from("<3f", data, base + k * stride))
        for child in node.get("children", []):
            walk(child)

    for root in doc["scenes"][doc.get("scene", 0)]["nodes"]:
        walk(root)
    return [tuple(1000.0 * c for c in p) for p in points]


def enclosing_ellipsoid(points, margin, n):
    """Axis-aligned ellipsoid of (nearly) least volume holding the points: a coordinate search
    over the centre and the log axis ratios; for each candidate the axes are scaled so the
    farthest point lies on the surface, then all grow by the margin."""
    lo = [min(p[a] for p in points) for a in range(3)]
    hi = [max(p[a] for p in points) for a in range(3)]
    # The extreme points decide the fit; keep every 7th point plus each axis's extremes.
    sample = points[::7] + [max(points, key=lambda p: s * p[a]) for a in range(3) for s in (1, -1)]

    def fit(centre, half):
        r = max(sum(abs((p[a] - centre[a]) / half[a]) ** n for a in range(3)) for p in sample)
        return [h * r ** (1 / n) for h in half]

    centre = [(l + h) / 2 for l, h in zip(lo, hi)]
    half = [(h - l) / 2 for l, h in zip(lo, hi)]
    axes = fit(centre, half)
    volume = axes[0] * axes[1] * axes[2]
    step = 0.2
    while step > 0.002:
        improved = False
        for k in range(6):
            for sign in (1, -1):
                c, h = list(centre), list(half)
                if k < 3:
                    c[k] += sign * step * half[k]
                else:
                    h[k - 3] *= math.exp(sign * step)
                a = fit(c, h)
                if a[0] * a[1] * a[2] < volume:
                    centre, half, axes, volume, improved = c, h, a, a[0] * a[1] * a[2], True
        if not improved:
            step /= 2
    # The sample may miss a point just outside: rescale against every point before the margin.
    r = max(sum(abs((p[a] - centre[a]) / axes[a]) ** n for a in range(3)) for p in points)
    return centre, [x * r ** (1 / n) * (1 + margin) for x in axes], n


def icosphere(level):
    t = (1 + math.sqrt(5)) / 2
    v = [(-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t), (0, -1, -t),
         (0, 1, -t), (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)]
    norm = lambda p: tuple(c / math.sqrt(sum(x * x for x in p)) for c in p)
    v = [norm(p) for p in v]
    f = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4),
         (11, 10, 2), (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8),
         (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    for _ in range(level):
        mid = {}

        def midpoint(a, b):
            key = (min(a, b), max(a, b))
            if key not in mid:
                v.append(norm(tuple(x + y for x, y in zip(v[a], v[b]))))
                mid[key] = len(v) - 1
            return mid[key]

        g = []
        for a, b, c in f:
            ab, bc, ca = midpoint(a, b), midpoint(b, c), midpoint(c, a)
            g += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        f = g
    return v, f


def superball_points(n):
    """The icosphere's vertices pushed onto the unit superball |x|^n + |y|^n + |z|^n = 1 (along
    rays from the centre, so the surface stays star-shaped, closed and outward)."""
    v, f = icosphere(SUBDIVISIONS)
    return [tuple(c / sum(abs(x) ** n for x in p) ** (1 / n) for c in p) for p in v], f


def shell_points(centre, axes, n):
    v, _ = superball_points(n)
    return [tuple(c + a * x for c, a, x in zip(centre, axes, p)) for p in v]


def write_shell(path, shell, what):
    centre, axes, n = shell
    _, f = superball_points(n)
    with open(path, "w") as out:
        out.write("# %s: made by make_shells.py (not anatomy data), mm\n" % what)
        out.write("# |x-cx|^n/ax^n + ... = 1 with centre %.3f %.3f %.3f, semi-axes %.3f %.3f %.3f, "
                  "n %g\n" % (*centre, *axes, n))
        for p in shell_points(centre, axes, n):
            out.write("v %.4f %.4f %.4f\n" % p)
        for a, b, c in f:
            out.write("f %d %d %d\n" % (a + 1, b + 1, c + 1))
    print(path, "centre", [round(x, 2) for x in centre], "semi-axes",
          [round(x, 2) for x in axes], "n", n)


def main():
    heart = glb_positions("VH_M_Heart.glb")
    kidney = glb_positions("VH_M_Kidney_R.glb")
    peri = enclosing_ellipsoid(heart, MARGIN, SHELL_EXPONENT)
    fascia = enclosing_ellipsoid(kidney, MARGIN, SHELL_EXPONENT)
    torso = enclosing_ellipsoid(shell_points(*peri) + shell_points(*fascia), TORSO_MARGIN,
                                TORSO_EXPONENT)
    write_shell("pericardium.obj", peri, "pericardium-like shell around VH_M_Heart.glb")
    write_shell("renal_fascia.obj", fascia, "renal-fascia-like shell around VH_M_Kidney_R.glb")
    write_shell("torso.obj", torso, "torso-like shell around both")


if __name__ == "__main__":
    main()
