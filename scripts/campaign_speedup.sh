#!/usr/bin/env bash
# End-to-end campaign wall time of the default step control against the step control before
# it (steps <= 0.2 s, no kink events, peaks at step ends) in the same build, alternating runs
# (docs/performance.md, "Step economy").
#
#   scripts/campaign_speedup.sh [SPEC] [REPEATS] [BACKEND]   (default dispersions/baseline.toml, 5, cpu)
#
# The old setting is SPEC with its [integration] table replaced, written beside SPEC (its
# relative paths hold) and removed on exit; each campaign writes to a fresh temporary folder.
set -euo pipefail
cd "$(dirname "$0")/.."
SPEC=${1:-dispersions/baseline.toml}
REPEATS=${2:-5}
BACKEND=${3:-cpu}
BIN=${BIN:-target/release/ascentmc}
[ -x "$BIN" ] || cargo build --release
dir=$(dirname "$SPEC")
name=$(basename "$SPEC" .toml)
old="$dir/.${name}_dt0.2_before.toml"
work=$(mktemp -d)
trap 'rm -rf "$old" "$work"' EXIT
awk '/^\[integration\]/ {skip = 1; next} /^\[/ {skip = 0} !skip' "$SPEC" > "$old"
printf '\n[integration]\ndt = 0.2\nland_on_nodes = false\ngimbal_kinks = false\ndense_peaks = false\n' >> "$old"
# One campaign's wall time in seconds.
wall() {
    local out="$work/c$RANDOM$RANDOM"
    local t0 t1
    t0=$(date +%s.%N)
    "$BIN" campaign "$1" --backend "$BACKEND" --out "$out" > /dev/null 2>&1
    t1=$(date +%s.%N)
    rm -rf "$out"
    awk -v a="$t0" -v b="$t1" 'BEGIN {print b - a}'
}
# Warm the schedule cache first (both settings share it).
"$BIN" campaign "$SPEC" --backend "$BACKEND" --runs 10 --out "$work/warm" > /dev/null 2>&1
new_t=()
old_t=()
for i in $(seq "$REPEATS"); do
    n=$(wall "$SPEC")
    o=$(wall "$old")
    new_t+=("$n")
    old_t+=("$o")
    printf 'repeat %d: default %.2f s, dt 0.2 before %.2f s\n' "$i" "$n" "$o"
done
median() { printf '%s\n' "$@" | sort -g | awk '{a[NR] = $1} END {print (NR % 2) ? a[(NR + 1) / 2] : (a[NR / 2] + a[NR / 2 + 1]) / 2}'; }
mn=$(median "${new_t[@]}")
mo=$(median "${old_t[@]}")
printf 'median: default %.2f s, dt 0.2 before %.2f s: %.2fx faster (%s, backend %s)\n' \
    "$mn" "$mo" "$(awk -v a="$mo" -v b="$mn" 'BEGIN {print a / b}')" "$SPEC" "$BACKEND"
