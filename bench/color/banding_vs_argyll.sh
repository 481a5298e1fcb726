#!/bin/bash
# The opaque slice of the lookup table against ArgyllCMS (issue 4, "no banding"): how smooth
# another, established inversion of the same printer is on the same node pairs. ArgyllCMS's
# colprof builds an ordinary CMYK profile from the virtual printer's γ = 0 patches (zero-black
# generation, as Metamer's default least K); bench_link reads its B2A table at this table's
# L, a, b nodes and measures both tables' jumps and halfway colours, through the profile's
# model at γ = 0 and through ArgyllCMS's own A2B.
# Usage: bench/color/banding_vs_argyll.sh [BUILD] [PROFILE.icc] [WORKDIR]
# BUILD defaults to build, PROFILE to the shipped default (built from the default chart).
set -euo pipefail
BUILD=$(realpath "${1:-build}")
PROFILE=$(realpath "${2:-pipeline/color/data/default.icc}")
WORK=${3:-$(mktemp -d)}
mkdir -p "$WORK"
cd "$WORK"
"$BUILD/vdbtools/metamer" chart -o chart.ti1 > /dev/null
"$BUILD/vdbtools/metamer" simulate chart.ti1 -o measured.ti3 > /dev/null
python3 - <<'PY'
# The γ = 0 patches as a CMYK characterisation file (no GAMMA, ALPHA columns) for colprof.
lines = open("measured.ti3").read().splitlines()
fmt = lines.index("BEGIN_DATA_FORMAT")
fields = lines[fmt + 1].split()
begin, end = lines.index("BEGIN_DATA"), lines.index("END_DATA")
keep = [i for i, f in enumerate(fields) if f not in ("GAMMA", "ALPHA")]
gamma = fields.index("GAMMA")
rows = [r.split() for r in lines[begin + 1:end]]
rows = [r for r in rows if float(r[gamma]) == 0.0]
out = []
for l in lines[:fmt]:
    if l.startswith("METAMER_"):
        continue
    if l.startswith("NUMBER_OF_FIELDS"):
        l = f"NUMBER_OF_FIELDS\t{len(keep)}"
    if l.startswith("NUMBER_OF_SETS"):
        l = f"NUMBER_OF_SETS\t{len(rows)}"
    out.append(l)
out += ["BEGIN_DATA_FORMAT", " " + "\t".join(fields[i] for i in keep), "END_DATA_FORMAT",
        "BEGIN_DATA"]
for k, r in enumerate(rows):
    out.append(" " + "\t".join([str(k + 1)] + [r[i] for i in keep[1:]]))
out.append("END_DATA")
open("opaque.ti3", "w").write("\n".join(out) + "\n")
print(f"opaque.ti3: {len(rows)} patches at gamma = 0")
PY
/usr/bin/time -f "colprof -qm -kz: %e s, %M KiB" colprof -qm -kz -D opaque opaque > colprof.log
"$BUILD/bench/color/bench_link" "$PROFILE" --opaque-icc opaque.icc --values 1000 |
    awk '/^[^ ]/ { show = /^alpha = 1 slice/ || /^opaque.icc/ } show' 
