#!/bin/bash
# Reference plus gain schedule of every shipped vehicle, from its file alone: the solve, the
# schedule build and the whole command's wall time (median of 3), one line per vehicle.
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
