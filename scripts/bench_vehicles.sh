#!/bin/bash
# Reference plus gain schedule of every shipped vehicle, from its file alone: the solve, the
# schedule build and the whole command's wall time (median of 3), one line per vehicle; then
# the same for the generated family (`ascentmc family`, seed 20261224, FAMILY vehicles,
# default 200, no campaigns): the median and worst reference-plus-gains time.
#   scripts/bench_vehicles.sh [path/to/ascentmc]
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${1:-target/release/ascentmc}
[ -x "$BIN" ] || cargo build --release
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
printf "%-20s %10s %12s %10s\n" vehicle solve_s schedule_s wall_s
for f in vehicles/*.toml; do
  v=$(basename "$f" .toml)
  walls=()
  for i in 1 2 3; do
    t0=$EPOCHREALTIME
    "$BIN" reference --vehicle "$f" --out "$TMP/$v" --no-plots --json > "$TMP/$v.json"
    t1=$EPOCHREALTIME
    walls+=("$(python3 -c "print($t1 - $t0)")")
  done
  wall=$(printf "%s\n" "${walls[@]}" | sort -n | sed -n 2p)
  python3 - "$TMP/$v.json" "$v" "$wall" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
print("%-20s %10.3f %12.3f %10.3f" % (sys.argv[2], d["solve_seconds"], d["schedule_build_seconds"], float(sys.argv[3])))
PY
done
COUNT=${FAMILY:-200}
if [ "$COUNT" -gt 0 ]; then
  "$BIN" family --count "$COUNT" --runs 0 --out "$TMP/family" > "$TMP/family.log" 2>&1
  python3 - "$TMP/family/family.jsonl" <<'PY'
import json, sys
rows = [json.loads(l) for l in open(sys.argv[1])]
t = sorted(r["solve_s"] for r in rows if r["solve_s"] is not None)
n = len(t)
median = t[n // 2] if n % 2 else 0.5 * (t[n // 2 - 1] + t[n // 2])
print("family: %d vehicles, %d solved; reference plus gains median %.2f s, worst %.2f s"
      % (len(rows), n, median, t[-1]))
PY
fi
