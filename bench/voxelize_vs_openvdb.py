#!/usr/bin/python3
"""Benchmark: `metamer voxelize` against OpenVDB's own mesh → level set (`vdb_tool -mesh2ls`).

Both run on the same mesh scaled so its longest side is SIZE mm. Metamer uses the J750 voxel
(0.0423 x 0.0847 x 0.027 mm); vdb_tool needs cubic voxels, so it gets the cubic voxel of the same
volume (cube root of the product), which gives the same number of bounding-box voxels. Prints a
Markdown table for docs/benchmarks.md.

Usage: bench/voxelize_vs_openvdb.py [--size MM] [--metamer PATH] MESH...
"""
import argparse
import json
import os
import re
import resource
import subprocess
import sys
import tempfile
import time

J750 = (0.0423, 0.0847, 0.027)


def timed(cmd):
    """Runs cmd; returns (seconds, peak RSS in MB of the child, stdout+stderr)."""
    start = time.monotonic()
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    proc = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    seconds = time.monotonic() - start
    if proc.returncode != 0:
        sys.exit("failed: %s\n%s" % (" ".join(cmd), proc.stdout))
    # ru_maxrss of RUSAGE_CHILDREN is the largest child so far; run the largest job last or
    # read the child's own figure where it reports one.
    rss = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    return seconds, max(rss, before) / 1024.0, proc.stdout


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--size", type=float, default=50.0)
    ap.add_argument("--metamer", default=os.path.join(os.path.dirname(__file__), "..", "build",
                                                      "vdbtools", "metamer"))
    ap.add_argument("meshes", nargs="+")
    args = ap.parse_args()
    iso = (J750[0] * J750[1] * J750[2]) ** (1.0 / 3.0)
    dim = int(round(args.size / iso))
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for mesh in args.meshes:
            name = os.path.basename(mesh)
            out = os.path.join(tmp, "surface.vdb")
            report = os.path.join(tmp, "report.json")
            t_m, _, _ = timed([args.metamer, "voxelize", mesh, "--size", str(args.size),
                               "-o", out, "--report", report, "-q"])
            rep = json.load(open(report))
            st = rep["stage_seconds"]
            compute = sum(v for k, v in st.items() if k not in ("read", "write"))
            surface = rep["counts"]["surface_voxels"]
            bbox = rep["counts"]["bounding_box_voxels"]
            rss_m = rep["peak_rss_bytes"] / 1e6
            ls = os.path.join(tmp, "ls.vdb")
            t_o, rss_o, log = timed(["/usr/bin/time", "-f", "RSS_KB %M", "vdb_tool", "-read",
                                     mesh, "-mesh2ls", "dim=%d" % dim, "width=3", "-write", ls,
                                     "-verbose"])
            line = next(l for l in log.splitlines() if l.startswith("Mesh -> SDF"))
            m = re.search(r"\(([0-9.]+)ms\)", line) or re.search(r"in ([0-9.]+) milli", line)
            sdf = float(m.group(1)) / 1000.0
            rss_o = int(re.search(r"RSS_KB (\d+)", log).group(1)) / 1024.0
            rows.append((name, bbox, surface, compute, t_m, rss_m, sdf, t_o, rss_o, st))
    print("| mesh | bbox voxels | surface voxels | metamer compute s | ns/surface voxel | "
          "metamer total s | metamer peak RSS MB | vdb_tool mesh→SDF s | vdb_tool total s | "
          "vdb_tool peak RSS MB | compute ratio |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for (name, bbox, surface, compute, t_m, rss_m, sdf, t_o, rss_o, st) in rows:
        print("| %s | %.3g | %.3g | %.2f | %.0f | %.2f | %.0f | %.2f | %.2f | %.0f | %.2f |" % (
            name, bbox, surface, compute, 1e9 * compute / surface, t_m, rss_m, sdf, t_o, rss_o,
            compute / sdf))
    print()
    for (name, *_rest, st) in rows:
        print("%s stages: %s" % (name, ", ".join("%s %.2f s" % kv for kv in st.items())))


if __name__ == "__main__":
    main()
