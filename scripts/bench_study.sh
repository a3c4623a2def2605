#!/bin/bash
# The epsilon studies' wall time, gain rebuilds and report included: each shipped study spec
# flown from an empty schedule cache (the reference, its eight perturbed optima and every
# point's inner gains solved again), 3 times; the median, with the study's fitted orders.
#   scripts/bench_study.sh [path/to/ascentmc]
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${1:-target/release/ascentmc}
[ -x "$BIN" ] || cargo build --release
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
printf "%-40s %8s %10s\n" spec runs wall_s
for spec in dispersions/eps_study.toml dispersions/medium_two_stage_eps_study.toml; do
  walls=()
  for i in 1 2 3; do
    rm -rf "$TMP/cache" "$TMP/out"
    t0=$EPOCHREALTIME
    ASCENTMC_CACHE_DIR="$TMP/cache" "$BIN" campaign "$spec" --out "$TMP/out" --backend cpu > "$TMP/log" 2>&1
    t1=$EPOCHREALTIME
    walls+=("$(python3 -c "print($t1 - $t0)")")
  done
  wall=$(printf "%s\n" "${walls[@]}" | sort -n | sed -n 2p)
  python3 - "$TMP/out/summary.json" "$spec" "$wall" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
runs = sum(p["runs"] for p in d["points"])
print("%-40s %8d %10.1f" % (sys.argv[2], runs, float(sys.argv[3])))
for k, f in d["fits"].items():
    if f:
        lo, hi = f["order_ci95"] or (None, None)
        print("    %-36s limit %.6g  order %.3f (%s to %s)" % (k, f["limit"], f["order"], lo and round(lo, 3), hi and round(hi, 3)))
PY
done
