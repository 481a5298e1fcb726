#!/usr/bin/python3
"""Benchmark: `metamer distance` against scipy.ndimage.distance_transform_edt on the same volume.

The mesh is voxelized once with `metamer voxelize` (J750 voxel, 0.0423 x 0.0847 x 0.027 mm).
Then:
  * `metamer distance` runs twice, writing volume.vdb and an EXR slice stack; the figures come
    from its run report (distance-stage seconds, peak RSS) and the process wall time.
  * In a child process (so its peak RSS is its own), surface.vdb's `surface` grid is copied into a
    dense array indexed [x, y, z], the input is 0 on surface voxels and 1 elsewhere, and
    distance_transform_edt(input, sampling=(vx, vy, vz), return_indices=True) is timed.
  * On a random sample of owned voxels (active voxels of volume.vdb's `distance` grid, whose count
    must equal the owned-voxel counts of both run reports), metamer's distance must equal
    scipy's within 1e-4 mm. The sample also checks scipy's nearest index: it must be a surface
    voxel at scipy's distance. Its colour in surface.vdb is compared with the colour metamer gave
    the voxel (equidistant surface voxels of different colours may legitimately differ, so that
    figure is informational).

This compares the single-object case only: there metamer's distance of an owned voxel is the
Euclidean distance in mm to the nearest surface voxel. scipy runs on one core; metamer uses its
default thread count unless --threads is given. Prints a Markdown table for docs/benchmarks.md.

Run with Debian's python (it has numpy, scipy and pyopenvdb):
  /usr/bin/python3 bench/distance_vs_scipy.py [--size MM] [--metamer PATH] [MESH]
"""
import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time

import numpy as np

REPO = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
DEFAULT_MESH = os.path.join(REPO, "tests", "data", "meshes", "textured", "spot",
                            "spot_triangulated.obj")
TOLERANCE_MM = 1e-4


def run_metamer(cmd):
    """Runs a metamer command; returns its process wall time in seconds."""
    start = time.monotonic()
    proc = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    seconds = time.monotonic() - start
    if proc.returncode != 0:
        sys.exit("failed: %s\n%s" % (" ".join(cmd), proc.stdout))
    return seconds


def read_surface_header(path):
    """Returns (dims (W, H, D), voxel size (vx, vy, vz) in mm) from surface.vdb's metadata."""
    import pyopenvdb as vdb
    meta = vdb.readMetadata(path)
    dims = tuple(int(v) for v in meta["metamer:dims"])
    voxel = tuple(float(v) for v in meta["metamer:voxel_size_mm"])
    return dims, voxel


def sample_owned(volume_path, dims, count, seed):
    """Draws `count` distinct owned voxels uniformly from the bounding box (rejection sampling on
    the active state of volume.vdb's `distance` grid; pyopenvdb cannot read the Int32 `object`
    grid, so ownership is checked as a count instead). Returns (ijk int64 array (n, 3), metamer
    distances float64 (n,), metamer colours float64 (n, 3), the grid's active voxel count)."""
    import pyopenvdb as vdb
    dist_grid = vdb.read(volume_path, "distance")
    dist = dist_grid.getConstAccessor()
    color = vdb.read(volume_path, "color").getConstAccessor()
    rng = np.random.default_rng(seed)
    total = dims[0] * dims[1] * dims[2]
    seen = set()
    ijk, d, c = [], [], []
    tries = 0
    while len(ijk) < count and tries < 200 * count:
        for flat in rng.integers(0, total, size=count).tolist():
            tries += 1
            if flat in seen:
                continue
            seen.add(flat)
            x, rest = divmod(flat, dims[1] * dims[2])
            y, z = divmod(rest, dims[2])
            value, on = dist.probeValue((x, y, z))
            if not on:
                continue
            ijk.append((x, y, z))
            d.append(value)
            c.append(color.getValue((x, y, z)))
            if len(ijk) == count:
                break
    if len(ijk) < count:
        sys.exit("only %d owned voxels found after %d tries" % (len(ijk), tries))
    return (np.array(ijk, dtype=np.int64), np.array(d, dtype=np.float64), np.array(c),
            int(dist_grid.activeVoxelCount()))


def scipy_child(surface_path, samples_path, result_path):
    """The scipy side, run in its own process. Writes an .npz with the EDT's wall time, the
    process's peak RSS before the EDT and at the end, and scipy's distances and nearest indices at
    the sample voxels, plus checks of those indices against surface.vdb."""
    import pyopenvdb as vdb
    from scipy import ndimage
    dims, voxel = read_surface_header(surface_path)
    surface = np.zeros(dims, dtype=bool)  # axes x, y, z: index (0, 0, 0) is the minimum corner
    read_start = time.monotonic()
    vdb.read(surface_path, "surface").copyToArray(surface, ijk=(0, 0, 0))
    read_seconds = time.monotonic() - read_start
    surface_count = int(np.count_nonzero(surface))
    edt_input = np.logical_not(surface)  # 0 on surface voxels, 1 elsewhere
    rss_before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    start = time.monotonic()
    distances, indices = ndimage.distance_transform_edt(edt_input, sampling=voxel,
                                                        return_indices=True)
    edt_seconds = time.monotonic() - start
    rss_after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    ijk = np.load(samples_path)
    x, y, z = ijk[:, 0], ijk[:, 1], ijk[:, 2]
    dist_s = distances[x, y, z]
    near = indices[:, x, y, z].T.astype(np.int64)  # (n, 3) nearest surface voxel per sample
    del distances, indices
    # The nearest index must be a surface voxel at exactly scipy's distance from the sample.
    near_is_surface = surface[near[:, 0], near[:, 1], near[:, 2]]
    near_dist = np.sqrt((((near - ijk) * np.array(voxel)) ** 2).sum(axis=1))
    color = vdb.read(surface_path, "color").getConstAccessor()
    near_color = np.array([color.getValue(tuple(p)) for p in near.tolist()])
    np.savez(result_path, edt_seconds=edt_seconds, read_seconds=read_seconds,
             rss_before=rss_before, rss_after=rss_after, surface_count=surface_count,
             dist=dist_s, near_is_surface=near_is_surface,
             near_dist_err=np.abs(near_dist - dist_s), near_color=near_color)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("mesh", nargs="?", default=DEFAULT_MESH)
    ap.add_argument("--size", type=float, default=26.0,
                    help="longest side of the print in mm (26 gives Spot ~1e8 bbox voxels)")
    ap.add_argument("--metamer", default=os.path.join(REPO, "build", "vdbtools", "metamer"))
    ap.add_argument("--samples", type=int, default=100000, help="owned voxels to compare")
    ap.add_argument("--threads", type=int, help="passed to metamer distance --threads")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--keep", help="folder to keep surface.vdb, volume.vdb and the reports in")
    ap.add_argument("--scipy-child", nargs=3, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.scipy_child:
        scipy_child(*args.scipy_child)
        return

    with tempfile.TemporaryDirectory() as tmp:
        work = args.keep or tmp
        os.makedirs(work, exist_ok=True)
        surface = os.path.join(work, "surface.vdb")
        volume = os.path.join(work, "volume.vdb")
        stack = os.path.join(work, "stack") + os.sep
        print("voxelize %s --size %g" % (args.mesh, args.size), flush=True)
        run_metamer([args.metamer, "voxelize", args.mesh, "--size", str(args.size), "-o", surface,
                     "--report", os.path.join(work, "voxelize.json"), "-q"])
        dims, voxel = read_surface_header(surface)
        bbox = dims[0] * dims[1] * dims[2]
        print("bounding box %d x %d x %d = %d voxels (%.3g)" % (dims + (bbox, bbox)), flush=True)

        extra = ["--threads", str(args.threads)] if args.threads else []
        runs = {}
        for label, out in (("vdb", volume), ("stack", stack)):
            report = os.path.join(work, "distance_%s.json" % label)
            wall = run_metamer([args.metamer, "distance", surface, "-o", out, "--report", report,
                                "-q"] + extra)
            rep = json.load(open(report))
            runs[label] = (wall, rep)
            print("metamer distance -> %s: %.2f s wall, stages %s" % (
                label, wall, ", ".join("%s %.2f" % kv for kv in rep["stage_seconds"].items())),
                flush=True)
        counts = runs["vdb"][1]["counts"]
        if counts["bounding_box_voxels"] != bbox:
            sys.exit("run report bbox %d != metamer:dims product %d"
                     % (counts["bounding_box_voxels"], bbox))

        ijk, dist_m, color_m, active = sample_owned(volume, dims, args.samples, args.seed)
        owned_voxelize = json.load(open(os.path.join(work, "voxelize.json")))["counts"][
            "owned_voxels"]
        samples = os.path.join(work, "samples.npy")
        np.save(samples, ijk)
        result = os.path.join(work, "scipy.npz")
        print("scipy distance_transform_edt on %d voxels (child process)" % bbox, flush=True)
        child_start = time.monotonic()
        proc = subprocess.run([sys.executable, os.path.abspath(__file__), "--scipy-child",
                               surface, samples, result])
        child_wall = time.monotonic() - child_start
        if proc.returncode != 0:
            sys.exit("scipy child failed (exit %d)" % proc.returncode)
        sc = np.load(result)
        diff = np.abs(dist_m - sc["dist"])
        max_diff = float(diff.max())
        worst = int(diff.argmax())
        color_match = float(np.mean(np.all(np.abs(color_m - sc["near_color"]) < 1e-6, axis=1)))
        if int(sc["surface_count"]) != counts["surface_voxels"]:
            sys.exit("surface grid has %d voxels, run report says %d"
                     % (int(sc["surface_count"]), counts["surface_voxels"]))

    d_vdb = runs["vdb"][1]["stage_seconds"]["distance"]
    d_stack = runs["stack"][1]["stage_seconds"]["distance"]
    edt = float(sc["edt_seconds"])
    mb = 1e6
    print()
    print("| bbox voxels | surface voxels | owned voxels | metamer distance stage s (VDB / stack) "
          "| metamer ns/bbox voxel (VDB / stack) | metamer whole process s (VDB / stack) "
          "| metamer peak RSS MB (VDB / stack) | scipy EDT s | scipy ns/bbox voxel "
          "| scipy peak RSS MB | speed-up (scipy / metamer distance) | max abs difference mm |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    print("| %.3g | %.3g | %.3g | %.2f / %.2f | %.1f / %.1f | %.2f / %.2f | %.0f / %.0f | %.2f "
          "| %.1f | %.0f | %.1f | %.2g |" % (
              bbox, counts["surface_voxels"], counts["owned_voxels"], d_vdb, d_stack,
              1e9 * d_vdb / bbox, 1e9 * d_stack / bbox, runs["vdb"][0], runs["stack"][0],
              runs["vdb"][1]["peak_rss_bytes"] / mb, runs["stack"][1]["peak_rss_bytes"] / mb,
              edt, 1e9 * edt / bbox, int(sc["rss_after"]) / mb, edt / d_vdb, max_diff))
    print()
    print("scipy child: %.2f s wall in all (surface.vdb to dense %.2f s); peak RSS %.0f MB "
          "before the EDT, %.0f MB after" % (child_wall, float(sc["read_seconds"]),
                                             int(sc["rss_before"]) / mb,
                                             int(sc["rss_after"]) / mb))
    print("%d owned voxels compared: max |metamer - scipy| = %.3g mm at voxel %s "
          "(metamer %.6f, scipy %.6f); tolerance %g mm"
          % (len(ijk), max_diff, tuple(ijk[worst].tolist()), dist_m[worst], sc["dist"][worst],
             TOLERANCE_MM))
    print("owned voxels: voxelize report %d, distance report %d, volume.vdb distance grid active %d"
          % (owned_voxelize, counts["owned_voxels"], active))
    print("scipy nearest index is a surface voxel: %d / %d; its distance matches scipy's within "
          "%.2g mm" % (int(np.sum(sc["near_is_surface"])), len(ijk),
                       float(sc["near_dist_err"].max())))
    print("colour of scipy's nearest surface voxel = metamer's colour: %.2f%% "
          "(differences can be equidistant ties)" % (100.0 * color_match))
    ok = (max_diff <= TOLERANCE_MM and active == counts["owned_voxels"] == owned_voxelize
          and bool(np.all(sc["near_is_surface"]))
          and float(sc["near_dist_err"].max()) <= TOLERANCE_MM)
    print("VERIFY:", "PASS" if ok else "FAIL")
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
