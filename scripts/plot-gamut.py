#!/usr/bin/python3
"""Draws docs/img/gamut.png: the virtual J750's colour gamut at several γ, as `metamer simulate`
measures it.

For each γ in GAMMAS, writes a CGATS target of the tone cube's cusp path at K = 0 — the six
edges from each primary to the next secondary (cyan → blue → magenta → red → yellow → green →
cyan: one of C, M, Y at 1, one at 0, the third stepping through 33 levels; the usual outline
of a CMY gamut, not a hull: at γ 0.5 and 0.75 a few tones inside the cube's faces reach a few
units more chroma than the path) at that γ, has `metamer simulate` (the default virtual
printer, j750-synthetic) print and measure it, and draws the measured a*, b* in path order
(CIELAB D50, absolute, as the .ti3 gives it). Nothing is modelled here; every point is a
simulated measurement.

Needs Debian's matplotlib:  apt-get install python3-matplotlib
Run from the repository root after building:
    /usr/bin/python3 scripts/plot-gamut.py [build/vdbtools/metamer]
"""
import itertools
import os
import subprocess
import sys
import tempfile

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

GAMMAS = [0.0, 0.25, 0.5, 0.75, 1.0]
STEPS = 32


def cusp_path():
    corners = [(1, 0, 0), (1, 1, 0), (0, 1, 0), (0, 1, 1), (0, 0, 1), (1, 0, 1), (1, 0, 0)]
    for start, end in zip(corners, corners[1:]):
        for i in range(STEPS):
            u = i / STEPS
            yield tuple(s + (e - s) * u for s, e in zip(start, end)) + (0.0,)
    yield (1.0, 0.0, 0.0, 0.0)


def write_target(path):
    rows = []
    for g in GAMMAS:
        rows.append((0.0, 0.0, 0.0, 0.0, g))  # the white, for the legend
        for c, m, y, k in cusp_path():
            rows.append((c, m, y, k, g))
    with open(path, "w") as f:
        f.write("CTI1\nDESCRIPTOR\t\"CMYK surface at several gamma (scripts/plot-gamut.py)\"\n")
        f.write("NUMBER_OF_FIELDS\t6\nBEGIN_DATA_FORMAT\n")
        f.write("SAMPLE_ID\tCMYK_C\tCMYK_M\tCMYK_Y\tCMYK_K\tGAMMA\nEND_DATA_FORMAT\n")
        f.write("NUMBER_OF_SETS\t%d\nBEGIN_DATA\n" % len(rows))
        for i, r in enumerate(rows, 1):
            f.write("%d\t%s\n" % (i, "\t".join("%g" % (100 * v) for v in r)))
        f.write("END_DATA\n")


def read_measurements(path):
    fields, rows, in_data = None, [], False
    with open(path) as f:
        lines = [line.split() for line in f]
    for i, words in enumerate(lines):
        if words[:1] == ["BEGIN_DATA_FORMAT"]:
            fields = lines[i + 1]
        elif words[:1] == ["BEGIN_DATA"]:
            in_data = True
        elif words[:1] == ["END_DATA"]:
            in_data = False
        elif in_data and words:
            rows.append(dict(zip(fields, map(float, words))))
    return rows


def main():
    root = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
    metamer = sys.argv[1] if len(sys.argv) > 1 else os.path.join(root, "build/vdbtools/metamer")
    out = os.path.join(root, "docs", "img", "gamut.png")
    with tempfile.TemporaryDirectory() as tmp:
        target, measured = os.path.join(tmp, "t.ti1"), os.path.join(tmp, "t.ti3")
        write_target(target)
        subprocess.run([metamer, "simulate", target, "-o", measured, "-q"], check=True)
        rows = read_measurements(measured)
    fig, ax = plt.subplots(figsize=(5.2, 4.8), dpi=100)
    colours = plt.cm.viridis([i / (len(GAMMAS) - 1) for i in range(len(GAMMAS))])
    for g, colour in zip(GAMMAS, colours):
        level = [r for r in rows if abs(r["GAMMA"] - 100 * g) < 1e-6]
        white = next(r for r in level if r["CMYK_C"] == r["CMYK_M"] == r["CMYK_Y"] ==
                     r["CMYK_K"] == 0)
        path = sorted((r for r in level if r is not white), key=lambda r: r["SAMPLE_ID"])
        pts = [(r["LAB_A"], r["LAB_B"]) for r in path]
        ax.plot([p[0] for p in pts], [p[1] for p in pts], "-", color=colour,
                label="γ = %.2g (white L* %.0f, α %.2f)" % (g, white["LAB_L"], white["ALPHA"]))
    ax.axhline(0, color="0.8", lw=0.5)
    ax.axvline(0, color="0.8", lw=0.5)
    ax.set_aspect("equal")
    ax.set_xlabel("a*")
    ax.set_ylabel("b*")
    ax.set_title("virtual J750 (j750-synthetic): the cusp path C–B–M–R–Y–G per γ", fontsize=9)
    ax.legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    fig.savefig(out)
    print(out)


if __name__ == "__main__":
    main()
