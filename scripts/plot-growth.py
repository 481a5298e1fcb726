#!/usr/bin/python3
"""Draws docs/img/growth.png: time per bounding-box voxel and peak memory of `metamer print`
against the bounding box's voxel count.

Every point is a figure already in docs/benchmarks-log.md (nothing is measured here); the
comment beside each gives the section it comes from. Needs Debian's matplotlib:
    apt-get install python3-matplotlib
Run from the repository root:  /usr/bin/python3 scripts/plot-growth.py
"""
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

# (bbox voxels, ns per bbox voxel, peak RSS in GB)
# "metamer print end to end" → "Final figures (2026-12-18 …)", commit a33204f: the growth line
# "31.1 / 13.5 / 11.0 / 7.9 ns per bbox voxel at 4.5·10⁷ / 3.6·10⁸ / 1.2·10⁹ / 1.0·10¹⁰,
# peak 247 / 410 / 642 / 2090 MB" (print_bench.py --sizes 20,40,60 and the 123 mm run).
DEFAULT = [(4.5e7, 31.1, 0.247), (3.6e8, 13.5, 0.410), (1.21e9, 11.0, 0.642),
           (1.04e10, 7.9, 2.09)]
# Same section's table: anatomy 60 mm 6.89·10⁸, 16.9–18.9 ns, 0.90–0.92 GB (the middle of
# each range); 147 mm 1.01·10¹⁰, 15.2 ns, 4.70 GB.
ANATOMY = [(6.89e8, 17.9, 0.91), (1.01e10, 15.2, 4.70)]
# "Every object in bands … (issue 18, 2026-12-22, second round)", re-check on 31756d5:
# 126.8 s = 12.5 ns, peak 2.76 GB.
ANATOMY_BANDED = [(1.01e10, 12.5, 2.76)]
# Same section: the default scene at 123 mm (1.04·10¹⁰) in bands peaks at 1.77 GB; its time
# was not taken (loaded machine), so it is drawn on the memory panel only.
DEFAULT_BANDED_MEMORY = [(1.04e10, 1.77)]


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    out = os.path.join(here, "..", "docs", "img", "growth.png")
    fig, (ax_t, ax_m) = plt.subplots(1, 2, figsize=(8.0, 3.2), dpi=100)
    series = [
        (DEFAULT, "default scene (2 objects), 2026-12-18", "o-", "tab:blue"),
        (ANATOMY, "anatomy (41 objects), 2026-12-18", "s-", "tab:orange"),
        (ANATOMY_BANDED, "anatomy in bands, 2026-12-22", "D", "tab:green"),
    ]
    for points, label, style, colour in series:
        n = [p[0] for p in points]
        ax_t.plot(n, [p[1] for p in points], style, color=colour, label=label)
        ax_m.plot(n, [p[2] for p in points], style, color=colour, label=label)
    ax_m.plot([p[0] for p in DEFAULT_BANDED_MEMORY], [p[1] for p in DEFAULT_BANDED_MEMORY], "^",
              color="tab:purple", label="default in bands, 2026-12-22")
    for ax in (ax_t, ax_m):
        ax.set_xscale("log")
        ax.set_xlabel("bounding-box voxels")
        ax.grid(True, which="both", alpha=0.3)
    ax_t.set_ylabel("wall ns per bbox voxel")
    ax_t.set_ylim(0, 35)
    ax_t.set_title("time (2 cores)", fontsize=10)
    ax_m.set_yscale("log")
    ticks = [0.25, 0.5, 1, 2, 4]
    ax_m.set_yticks(ticks)
    ax_m.set_yticklabels([str(t) for t in ticks])
    ax_m.minorticks_off()
    ax_m.set_ylabel("peak RSS, GB")
    ax_m.set_title("memory", fontsize=10)
    ax_m.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    fig.savefig(out)
    print(out)


if __name__ == "__main__":
    main()
