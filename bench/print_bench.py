#!/usr/bin/python3
"""Benchmark: `metamer print` end to end (voxelize → distance → separate → halftone → export).

Runs the print of one scene or mesh at several sizes (longest side in mm, J750 voxels) and
prints a Markdown table: bounding-box voxels, wall seconds, ns per bounding-box voxel, each
stage's share, time to the first layer, peak RSS (the run report's) and output size.

With --entries K1,K2,… (a scene file only), the rows are instead scenes made of the first Ki
entries of the scene's object list, at the first size: how time grows with the number of
sub-objects (a glTF entry may hold many) in the same bounding box, if the first entry is the
outermost part.

Usage: bench/print_bench.py [--metamer PATH] [--sizes 20,40,60] [--threads N]
                            [--entries K1,K2,…] SCENE|MESH [--out DIR]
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


def subset_scene(scene, k, out_dir):
    """A copy of scene with its first k object entries, mesh paths made absolute."""
    with open(scene) as f:
        s = json.load(f)
    if not 1 <= k <= len(s["objects"]):
        sys.exit("--entries: %s has %d object entries" % (scene, len(s["objects"])))
    base = os.path.dirname(os.path.abspath(scene))
    s["objects"] = s["objects"][:k]
    for o in s["objects"]:
        o["mesh"] = os.path.join(base, o["mesh"])
    path = os.path.join(out_dir, "scene-%d.json" % k)
    with open(path, "w") as f:
        json.dump(s, f)
    return path


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("scene")
    ap.add_argument("--metamer", default="build/vdbtools/metamer")
    ap.add_argument("--sizes", default="20,40,60")
    ap.add_argument("--threads", type=int, default=0)
    ap.add_argument("--entries", default="")
    ap.add_argument("--out", default="")
    a = ap.parse_args()
    out_dir = a.out or tempfile.mkdtemp(prefix="metamer-print-bench-")
    sizes = [float(s) for s in a.sizes.split(",")]
    runs = [(size, a.scene) for size in sizes]
    if a.entries:
        runs = [(sizes[0], subset_scene(a.scene, int(k), out_dir)) for k in a.entries.split(",")]
    rows = []
    for size, scene in runs:
        r = run_print(a.metamer, scene, size, out_dir, a.threads)
        stages = r["stage_seconds"]  # pipelined stages overlap: shares may sum past 100 %
        box = r["counts"]["bounding_box_voxels"]
        total = r["wall"]
        share = ", ".join("%s %.0f%%" % (k, 100.0 * v / total) for k, v in stages.items()
                          if v / total >= 0.01)
        rows.append((size, r["counts"]["objects"], box, total, 1e9 * total / box, share,
                     r.get("values", {}).get("seconds_to_first_slice", float("nan")),
                     r["peak_rss_bytes"] / 1e6, r["output_bytes"] / 1e6))
    print("| size mm | objects | bbox voxels | wall s | ns/bbox voxel | stage shares |"
          " first layer s | peak RSS MB | output MB |")
    print("|---|---|---|---|---|---|---|---|---|")
    for row in rows:
        print("| %g | %d | %.3g | %.1f | %.1f | %s | %.1f | %.0f | %.1f |" % row)
    if not a.out:
        shutil.rmtree(out_dir, ignore_errors=True)


if __name__ == "__main__":
    main()
