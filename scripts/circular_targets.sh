#!/bin/bash
# Every shipped vehicle to 150, 200 and 400 km circular orbits: its file with the [target]
# replaced, its own campaign spec (dispersions/<name>.toml; the paper's vehicle the baseline)
# at RUNS runs (default 2000) against that file. One line per vehicle and orbit: whether the
# reference solved (or the refusal), and the campaign's ok runs.
#   scripts/circular_targets.sh [path/to/ascentmc]     (VEHICLES="a b": only those vehicles)
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=$(realpath "${1:-target/release/ascentmc}")
[ -x "$BIN" ] || cargo build --release
RUNS=${RUNS:-2000}
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
printf "%-18s %8s %8s %s\n" vehicle orbit_km ok runs
for f in vehicles/*.toml; do
  v=$(basename "$f" .toml)
  if [ -n "${VEHICLES:-}" ] && ! [[ " $VEHICLES " == *" $v "* ]]; then continue; fi
  spec=dispersions/$v.toml
  [ "$v" = als ] && spec=dispersions/baseline.toml
  for km in 150 200 400; do
    m=$((km * 1000))
    veh="$TMP/${v}_$km.toml"
    sed -e "s/^perigee_altitude_m = .*/perigee_altitude_m = $m.0/" \
        -e "s/^apogee_altitude_m = .*/apogee_altitude_m = $m.0/" \
        -e '/^insertion/d' -e '/^insertion_altitude_m/d' "$f" > "$veh"
    grep -q "^perigee_altitude_m = $m.0" "$veh" || { echo "$f: no target lines to replace" >&2; exit 1; }
    # The spec with its vehicle key pointing at the copy (the paper's baseline has none).
    grep -v '^vehicle = ' "$spec" | awk -v veh="$veh" 'NR == 1 || !done && /^name = / { print; if (/^name = /) { print "vehicle = \"" veh "\""; done = 1 }; next } { print }' > "$TMP/spec.toml"
    out="$TMP/run_${v}_$km"
    if "$BIN" campaign "$TMP/spec.toml" --runs "$RUNS" --out "$out" --no-report > "$TMP/log" 2>&1; then
      python3 - "$out" "$v" "$km" <<'PY'
import glob, sys
import pyarrow.parquet as pq
status, success = [], []
for part in sorted(glob.glob(sys.argv[1] + "/runs/*.parquet")):
    t = pq.read_table(part, columns=["status", "success"])
    status += t.column("status").to_pylist()
    success += t.column("success").to_pylist()
n, ok = len(status), status.count("ok")
failed = sorted({s for s in status if s != "ok"})
print("%-18s %8s %8s %s" % (sys.argv[2], sys.argv[3], "%.2f%%" % (100 * ok / n),
      "%d of %d ok, %d meet the spec's requirements%s" % (ok, n, sum(bool(x) for x in success),
      "; " + ", ".join("%s %d" % (f, status.count(f)) for f in failed) if failed else "")))
PY
    else
      printf "%-18s %8s %8s %s\n" "$v" "$km" - "$(grep -m1 -i 'error' "$TMP/log" | cut -c1-160)"
    fi
  done
done
