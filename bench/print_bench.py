#!/usr/bin/python3
"""Benchmark: `metamer print` end to end (voxelize → distance → separate → halftone → export).

Runs the print of one scene or mesh at several sizes (longest side in mm, J750 voxels) and
prints a Markdown table: bounding-box voxels, wall seconds, ns per bounding-box voxel, each
stage's share, time to the first layer, peak RSS (the run report's) and output size.

Usage: bench/print_bench.py [--metamer PATH] [--sizes 20,40,60] [--threads N] SCENE|MESH [--out DIR]
"""
import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time


def run_print(metamer, scene, size, out_dir, threads):
    job = os.path.join(out_dir, "job-%g.gcvf" % size)
    report = os.path.join(out_dir, "report-%g.json" % size)
    cmd = [metamer, "print", scene, "--size", str(size), "-o", job, "--report", report, "-q"]
    if threads:
        cmd += ["--threads", str(threads)]
    start = time.monotonic()
    proc = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    wall = time.monotonic() - start
    if proc.returncode != 0:
        sys.exit("failed: %s\n%s" % (" ".join(cmd), proc.stdout))
    with open(report) as f:
        r = json.load(f)
    r["wall"] = wall
    r["output_bytes"] = os.path.getsize(job)
    os.remove(job)
    return r


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("scene")
    ap.add_argument("--metamer", default="build/vdbtools/metamer")
    ap.add_argument("--sizes", default="20,40,60")
    ap.add_argument("--threads", type=int, default=0)
    ap.add_argument("--out", default="")
    a = ap.parse_args()
    out_dir = a.out or tempfile.mkdtemp(prefix="metamer-print-bench-")
    rows = []
    for size in [float(s) for s in a.sizes.split(",")]:
        r = run_print(a.metamer, a.scene, size, out_dir, a.threads)
        stages = r["stage_seconds"]  # pipelined stages overlap: shares may sum past 100 %
        box = r["counts"]["bounding_box_voxels"]
        total = r["wall"]
        share = ", ".join("%s %.0f%%" % (k, 100.0 * v / total) for k, v in stages.items()
                          if v / total >= 0.01)
        rows.append((size, box, total, 1e9 * total / box, share,
                     r.get("values", {}).get("seconds_to_first_slice", float("nan")),
                     r["peak_rss_bytes"] / 1e6, r["output_bytes"] / 1e6))
    print("| size mm | bbox voxels | wall s | ns/bbox voxel | stage shares | first layer s |"
          " peak RSS MB | output MB |")
    print("|---|---|---|---|---|---|---|---|")
    for row in rows:
        print("| %g | %.3g | %.1f | %.1f | %s | %.1f | %.0f | %.1f |" % row)
    if not a.out:
        shutil.rmtree(out_dir, ignore_errors=True)


if __name__ == "__main__":
    main()
