#!/usr/bin/python3
"""Benchmark scene: one skin with N small nested parts in the same bounding box.

Writes, into OUT_DIR, an icosphere skin (`skin.obj`, radius 1), one small icosphere per part
(`part-K.obj`, radius --part-radius) on a jittered grid inside radius 0.8 of the skin, and two
scenes: `skin.json` (the skin alone) and `parts.json` (the skin and its N parts, each part a
constant colour; parts outrank the skin). The two scenes have the same bounding box, so
`metamer print` of each at one --size compares the cost of the parts alone.

Usage: bench/many_parts.py OUT_DIR [--parts 600] [--part-radius 0.04] [--seed 1]
Then, alternating:
    metamer print OUT_DIR/skin.json  --size 60 -o /tmp/skin.gcvf  --report skin.json
    metamer print OUT_DIR/parts.json --size 60 -o /tmp/parts.gcvf --report parts.json
"""
import argparse
import json
import math
import os
import random


def icosphere(subdivisions):
    """Unit icosphere: (vertices, triangles), outward winding."""
    t = (1.0 + math.sqrt(5.0)) / 2.0
    verts = [(-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t),
             (0, -1, -t), (0, 1, -t), (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)]
    verts = [tuple(c / math.sqrt(sum(x * x for x in v)) for c in v) for v in verts]
    faces = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4),
             (11, 10, 2), (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8),
             (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    for _ in range(subdivisions):
        cache = {}

        def mid(a, b):
            key = (min(a, b), max(a, b))
            if key not in cache:
                m = [(verts[a][k] + verts[b][k]) / 2 for k in range(3)]
                n = math.sqrt(sum(x * x for x in m))
                verts.append(tuple(x / n for x in m))
                cache[key] = len(verts) - 1
            return cache[key]

        new = []
        for a, b, c in faces:
            ab, bc, ca = mid(a, b), mid(b, c), mid(c, a)
            new += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        faces = new
    return verts, faces


def write_obj(path, verts, faces, centre, radius):
    with open(path, "w") as f:
        for v in verts:
            f.write("v %.6f %.6f %.6f\n" % tuple(centre[k] + radius * v[k] for k in range(3)))
        for a, b, c in faces:
            f.write("f %d %d %d\n" % (a + 1, b + 1, c + 1))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out")
    ap.add_argument("--parts", type=int, default=600)
    ap.add_argument("--part-radius", type=float, default=0.04)
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    rng = random.Random(a.seed)
    skin_v, skin_f = icosphere(5)
    write_obj(os.path.join(a.out, "skin.obj"), skin_v, skin_f, (0, 0, 0), 1.0)
    part_v, part_f = icosphere(2)
    # Grid cells inside radius 0.8, enough of them for the parts, in a seeded order.
    step = (4.0 / 3.0 * math.pi * 0.8 ** 3 / (a.parts * 1.3)) ** (1.0 / 3.0)
    cells = []
    n = int(0.8 / step) + 1
    for i in range(-n, n + 1):
        for j in range(-n, n + 1):
            for k in range(-n, n + 1):
                c = (i * step, j * step, k * step)
                if math.sqrt(sum(x * x for x in c)) + a.part_radius < 0.8:
                    cells.append(c)
    if len(cells) < a.parts:
        raise SystemExit("only %d cells for %d parts" % (len(cells), a.parts))
    rng.shuffle(cells)
    jitter = max(0.0, step / 2 - a.part_radius) * 0.5
    skin = {"mesh": "skin.obj", "name": "skin", "priority": 0, "rgba": [0.9, 0.75, 0.65, 0.3]}
    objects = [skin]
    for p in range(a.parts):
        c = tuple(x + rng.uniform(-jitter, jitter) for x in cells[p])
        name = "part-%d.obj" % p
        write_obj(os.path.join(a.out, name), part_v, part_f, c, a.part_radius)
        colour = [round(rng.uniform(0.1, 0.9), 3) for _ in range(3)] + [1.0]
        objects.append({"mesh": name, "name": "part-%d" % p, "priority": 1, "rgba": colour})
    with open(os.path.join(a.out, "skin.json"), "w") as f:
        json.dump({"objects": [skin]}, f, indent=1)
    with open(os.path.join(a.out, "parts.json"), "w") as f:
        json.dump({"objects": objects}, f, indent=1)
    print("%s: skin.json (1 object), parts.json (%d objects)" % (a.out, len(objects)))


if __name__ == "__main__":
    main()
