# Writes one UV sphere of 408,320 triangles as s.obj, s.3mf and s.wrl (same numbers, same
# order) into the current folder, for the reading-speed comparison in docs/benchmarks.md:
#   cd EMPTY_FOLDER && python3 REPO/bench/mesh_formats_gen.py &&
#   METAMER_BENCH_DIR=$PWD REPO/build/tests/metamer_tests --gtest_also_run_disabled_tests \
#     --gtest_filter=FormatVoxels.DISABLED_ReadTimesAgainstObj
import math, zipfile
N, M = 640, 320
v = []
for i in range(M + 1):
    phi = -math.pi / 2 + math.pi * i / M
    for j in range(N):
        th = 2 * math.pi * j / N
        v.append((50 * math.cos(phi) * math.cos(th), 50 * math.cos(phi) * math.sin(th), 50 * math.sin(phi)))
t = []
for i in range(M):
    for j in range(N):
        a = i * N + j; b = i * N + (j + 1) % N; c = a + N; d = b + N
        if i > 0: t.append((a, b, d))
        if i < M - 1: t.append((a, d, c))
fmt = lambda x: "%.6f" % x
with open("s.obj", "w") as f:
    for p in v: f.write("v %s %s %s\n" % tuple(map(fmt, p)))
    for a, b, c in t: f.write("f %d %d %d\n" % (a + 1, b + 1, c + 1))
model = ['<?xml version="1.0" encoding="UTF-8"?><model unit="millimeter" xmlns="http://schemas.microsoft.com/3dmanufacturing/core/2015/02"><resources><object id="1" type="model"><mesh><vertices>']
model += ['<vertex x="%s" y="%s" z="%s"/>' % tuple(map(fmt, p)) for p in v]
model.append('</vertices><triangles>')
model += ['<triangle v1="%d" v2="%d" v3="%d"/>' % tr for tr in t]
model.append('</triangles></mesh></object></resources><build><item objectid="1"/></build></model>')
with zipfile.ZipFile("s.3mf", "w", zipfile.ZIP_DEFLATED) as z:
    z.writestr("_rels/.rels", '<Relationships xmlns="http://schemas.openxmlformats.org/package/2006/relationships"><Relationship Target="/3D/3dmodel.model" Id="r" Type="http://schemas.microsoft.com/3dmanufacturing/2013/01/3dmodel"/></Relationships>')
    z.writestr("3D/3dmodel.model", "".join(model))
with open("s.wrl", "w") as f:
    f.write("#VRML V2.0 utf8\nShape { geometry IndexedFaceSet { coord Coordinate { point [\n")
    f.write(",\n".join("%s %s %s" % tuple(map(fmt, p)) for p in v))
    f.write("] }\ncoordIndex [\n")
    f.write("\n".join("%d %d %d -1" % tr for tr in t))
    f.write("] } }\n")
print(len(v), len(t))
