#!/usr/bin/env bash
# Work against accuracy of the closed loop's step control (docs/performance.md, "Step
# economy"): for each setting below, the first RUNS runs of SPEC flown under it against their
# step-converged answer (`ascentmc bench --accuracy`: fixed steps from 0.02 s halved until two
# agree within a tenth of every bound), printing right-hand sides per run and the worst
# difference per quantity.
#
#   scripts/step_economy.sh [SPEC] [RUNS]      (default dispersions/baseline.toml, 400)
#
# Each setting is SPEC with its [integration] table replaced by "dt land_on_nodes
# gimbal_kinks dense_peaks", written beside SPEC (its relative paths hold) and removed on exit.
set -euo pipefail
cd "$(dirname "$0")/.."
SPEC=${1:-dispersions/baseline.toml}
RUNS=${2:-400}
BIN=${BIN:-target/release/ascentmc}
[ -x "$BIN" ] || cargo build --release
dir=$(dirname "$SPEC")
name=$(basename "$SPEC" .toml)
made=()
trap 'rm -f "${made[@]}"' EXIT
SETTINGS=${SETTINGS:-"0.2,false,false,false 0.2,false,true,false 0.2,false,true,true \
1.0,false,true,true 1.0,true,true,true 2.0,false,true,true 2.0,true,true,true"}
for setting in $SETTINGS; do
    IFS=, read -r -a v <<< "$setting"
    set -- "${v[@]}"
    f="$dir/.${name}_dt$1_nodes$2_kinks$3_peaks$4.toml"
    made+=("$f")
    # The spec without its [integration] table (the last table of the shipped specs, or
    # absent), then this setting's.
    awk '/^\[integration\]/ {skip = 1; next} /^\[/ {skip = 0} !skip' "$SPEC" > "$f"
    printf '\n[integration]\ndt = %s\nland_on_nodes = %s\ngimbal_kinks = %s\ndense_peaks = %s\n' \
        "$1" "$2" "$3" "$4" >> "$f"
    echo "== dt $1 s, land_on_nodes $2, gimbal_kinks $3, dense_peaks $4"
    "$BIN" bench --backend cpu --spec "$f" --runs "$RUNS" --accuracy 2>/dev/null |
        sed 's/^.*steps <= /steps <= /'
done
