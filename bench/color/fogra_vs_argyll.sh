#!/bin/bash
# FOGRA39 side by side (issue 4): fit on the 184 patches whose CMYK all lie in {0, 40, 100} plus
# the single-colorant ramps, predict the other 1433, with Metamer's model and with ArgyllCMS
# (colprof -qh, profcheck). Usage: bench/color/fogra_vs_argyll.sh [METAMER] [WORKDIR]
# Needs icc-profiles-free (FOGRA39L.ti3) and argyll. colprof -qh takes minutes and GBs.
set -euo pipefail
METAMER=$(realpath "${1:-build/vdbtools/metamer}")
WORK=${2:-$(mktemp -d)}
SRC=/usr/share/color/icc/FOGRA39L.ti3
python3 - "$SRC" "$WORK" <<'PY'
import sys, pathlib
src, work = sys.argv[1], pathlib.Path(sys.argv[2])
lines = pathlib.Path(src).read_text(errors="replace").splitlines()
fmt_i = next(i for i, l in enumerate(lines) if l.strip() == "BEGIN_DATA_FORMAT")
fields = lines[fmt_i + 1].split()
b = next(i for i, l in enumerate(lines) if l.strip() == "BEGIN_DATA")
e = next(i for i, l in enumerate(lines) if l.strip() == "END_DATA")
cols = [fields.index(f"CMYK_{c}") for c in "CMYK"]
fit, check = [], []
for row in lines[b + 1:e]:
    v = [float(row.split()[c]) for c in cols]
    grid = all(abs(x) < 1e-6 or abs(x - 40) < 1e-6 or abs(x - 100) < 1e-6 for x in v)
    ramp = sum(abs(x) > 1e-6 for x in v) <= 1
    (fit if grid or ramp else check).append(row)
for name, rows in (("fit", fit), ("check", check)):
    out = []
    for i, l in enumerate(lines):
        if b < i < e: continue
        if l.startswith("NUMBER_OF_SETS"): l = f"NUMBER_OF_SETS {len(rows)}"
        out.append(l)
        if i == b: out.extend(rows)
    (work / f"{name}.ti3").write_text("\n".join(out) + "\n")
    print(name, len(rows), file=sys.stderr)
PY
cd "$WORK"
echo "== Metamer"
/usr/bin/time -f "metamer profile: %e s, %M KiB" "$METAMER" profile -q fit.ti3 -o metamer.icc
"$METAMER" profile check metamer.icc check.ti3
echo "== ArgyllCMS colprof -qh"
/usr/bin/time -f "colprof -qh: %e s, %M KiB" colprof -qh -D fit fit > colprof.log
profcheck -k check.ti3 fit.icc | tail -3
