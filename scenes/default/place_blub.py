#!/usr/bin/env python3
"""Makes blub_inside.obj: Keenan Crane's Blub, uniformly scaled and moved into Spot's body.

The scene format has no per-object transform, so the nested fish is a transformed copy of the
mesh (Blub is public domain: derivatives are allowed). Only the `v` lines change,
v' = SCALE * v + OFFSET; every other line (vt, vn, f, comments) is copied byte for byte, so the
texture mapping and the topology are Crane's.

SCALE and OFFSET come from the search in fit(): the largest scale (step 0.005) for which every
5th Blub vertex lies inside Spot with a clearance of MARGIN Spot units in the 11 directions that
inside_with_margin() probes (about 1.2 mm once the scene is 40 mm long), the offset being the
centre of the feasible offsets on a 0.02 grid. Inside Spot is decided by ray parity along z in a
48 x 48 grid of (x, y) columns. `python3 place_blub.py --fit` reruns the search (about 20 s).

Usage: python3 place_blub.py [--fit] ORIGINAL_BLUB_OBJ SPOT_OBJ OUTPUT_OBJ
  e.g. python3 place_blub.py ../../../shared/data/meshes/textured/blub/blub_triangulated.obj \
           spot_triangulated.obj blub_inside.obj
"""
import bisect
import math
import sys

SCALE = 0.315
OFFSET = (0.0, -0.14, 0.45)
MARGIN = 0.05
COLUMNS = 48


def read_obj(path):
    vertices, triangles = [], []
    with open(path) as f:
        for line in f:
            s = line.split()
            if not s:
                continue
            if s[0] == "v":
                vertices.append(tuple(float(t) for t in s[1:4]))
            elif s[0] == "f":
                idx = [int(t.split("/")[0]) - 1 for t in s[1:]]
                for k in range(1, len(idx) - 1):
                    triangles.append((idx[0], idx[k], idx[k + 1]))
    return vertices, triangles


class Interior:
    """Inside test for a closed mesh: sorted z crossings of a ray along z per (x, y) column."""

    def __init__(self, vertices, triangles, n=COLUMNS):
        xs = [v[0] for v in vertices]
        ys = [v[1] for v in vertices]
        self.x0, self.x1, self.y0, self.y1, self.n = min(xs), max(xs), min(ys), max(ys), n
        self.cols = {}
        for a, b, c in triangles:
            self._add(vertices[a], vertices[b], vertices[c])
        for v in self.cols.values():
            v.sort()

    def _centre(self, i, j):
        return (self.x0 + (i + 0.5) / self.n * (self.x1 - self.x0),
                self.y0 + (j + 0.5) / self.n * (self.y1 - self.y0))

    def _add(self, p, q, r):
        n = self.n
        fx = lambda x: (x - self.x0) / (self.x1 - self.x0) * n - 0.5
        fy = lambda y: (y - self.y0) / (self.y1 - self.y0) * n - 0.5
        i0 = max(0, math.ceil(fx(min(p[0], q[0], r[0]))))
        i1 = min(n - 1, math.floor(fx(max(p[0], q[0], r[0]))))
        j0 = max(0, math.ceil(fy(min(p[1], q[1], r[1]))))
        j1 = min(n - 1, math.floor(fy(max(p[1], q[1], r[1]))))
        d = (q[1] - r[1]) * (p[0] - r[0]) + (r[0] - q[0]) * (p[1] - r[1])
        if d == 0:
            return
        for i in range(i0, i1 + 1):
            for j in range(j0, j1 + 1):
                x, y = self._centre(i, j)
                l1 = ((q[1] - r[1]) * (x - r[0]) + (r[0] - q[0]) * (y - r[1])) / d
                l2 = ((r[1] - p[1]) * (x - r[0]) + (p[0] - r[0]) * (y - r[1])) / d
                l3 = 1 - l1 - l2
                if min(l1, l2, l3) >= 0:
                    self.cols.setdefault((i, j), []).append(l1 * p[2] + l2 * q[2] + l3 * r[2])

    def inside(self, x, y, z):
        i = int((x - self.x0) / (self.x1 - self.x0) * self.n)
        j = int((y - self.y0) / (self.y1 - self.y0) * self.n)
        crossings = self.cols.get((i, j))
        return bool(crossings) and bisect.bisect(crossings, z) % 2 == 1

    def inside_with_margin(self, x, y, z, m):
        probes = ((0, 0, 0), (m, 0, 0), (-m, 0, 0), (0, m, 0), (0, -m, 0), (0, 0, m),
                  (0, 0, -m), (m, m, 0), (-m, m, 0), (m, -m, 0), (-m, -m, 0))
        return all(self.inside(x + a, y + b, z + c) for a, b, c in probes)


def fit(blub, spot):
    interior = Interior(*spot)
    sample = blub[::5]
    for s in [k / 1000 for k in range(400, 250, -5)]:
        ok = [(oy, oz) for oy in [k / 100 for k in range(-30, 51, 2)]
              for oz in [k / 100 for k in range(-60, 61, 2)]
              if all(interior.inside_with_margin(s * x, s * y + oy, s * z + oz, MARGIN)
                     for x, y, z in sample)]
        if ok:
            oy = round(sum(o[0] for o in ok) / len(ok), 3)
            oz = round(sum(o[1] for o in ok) / len(ok), 3)
            return s, (0.0, oy, oz)
    raise SystemExit("no placement found")


def main(argv):
    do_fit = "--fit" in argv
    args = [a for a in argv if a != "--fit"]
    if len(args) != 3:
        raise SystemExit(__doc__)
    blub_path, spot_path, out_path = args
    scale, offset = SCALE, OFFSET
    if do_fit:
        scale, offset = fit(read_obj(blub_path)[0], read_obj(spot_path))
        print("scale", scale, "offset", offset)
    with open(blub_path) as f, open(out_path, "w") as out:
        for line in f:
            s = line.split()
            if s and s[0] == "v":
                v = [scale * float(t) + o for t, o in zip(s[1:4], offset)]
                out.write("v %.6f %.6f %.6f\n" % tuple(v))
            else:
                out.write(line)


if __name__ == "__main__":
    main(sys.argv[1:])
