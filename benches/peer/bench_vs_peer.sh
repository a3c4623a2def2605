#!/usr/bin/env bash
# ascentmc's CPU engine against the numba peer of the same work (benches/peer/peer.py: the
# same 7-state model transcribed on its own, ascentmc's gain schedule as the law, RK4 at 0.2 s
# landing on staging, the end by secant; ascentmc bench's built-in runs), alternating K pairs
# on the same machine: one JSON line per pair and the median ratio. From the project's root:
#   benches/peer/bench_vs_peer.sh [RUNS] [K]      (default 8192 runs, 3 pairs)
# It builds ascentmc (release) if needed, writes the schedule with `ascentmc reference`, and
# makes a virtual environment with numpy, numba and pyarrow in $PEER_VENV (default
# /tmp/ascentmc_peer_venv) the first time. Only ratios measured in one run mean anything on a
# shared machine; the script prints the CPU it ran on.
set -euo pipefail
RUNS=${1:-8192}; K=${2:-3}
cd "$(dirname "$0")/../.."
BIN=${BIN:-target/release/ascentmc}
VENV=${PEER_VENV:-/tmp/ascentmc_peer_venv}
[[ -x $BIN ]] || cargo build --release
if [[ ! -x $VENV/bin/python ]]; then
  python3 -m venv "$VENV"
  "$VENV/bin/pip" install -q --disable-pip-version-check numpy numba pyarrow >&2
fi
export NUMBA_CACHE_DIR=${NUMBA_CACHE_DIR:-$VENV/numba_cache}
export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-$(mktemp -d)}
REF=$(mktemp -d)
trap 'rm -rf "$REF"' EXIT
"$BIN" reference --out "$REF" --no-plots >/dev/null
cpu=$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)
isa=sse2
grep -qw avx2 /proc/cpuinfo && isa=avx2
grep -qw avx512f /proc/cpuinfo && isa=avx512f
echo "{\"cpu\": \"$cpu\", \"cores\": $(nproc), \"widest_simd\": \"$isa\", \"runs\": $RUNS}"
ratios=()
for k in $(seq 1 "$K"); do
  # --fixed-dt 0.2: exactly the peer's steps, whatever the step control's default.
  ours=$("$BIN" bench --backend cpu --runs "$RUNS" --fixed-dt 0.2 --json 2>/dev/null |
    python3 -c 'import json,sys; print(json.load(sys.stdin)["trajectories_per_second"])')
  peer=$("$VENV/bin/python" benches/peer/peer.py "$REF/schedule.parquet" "$RUNS" --dt 0.2 |
    python3 -c 'import json,sys; print(json.load(sys.stdin)["trajectories_per_second"])')
  r=$(python3 -c "print(round($ours / $peer, 3))")
  ratios+=("$r")
  echo "{\"pair\": $k, \"ascentmc_traj_per_s\": $ours, \"numba_peer_traj_per_s\": $peer, \"ratio\": $r}"
done
python3 -c "import statistics,sys; r=[float(x) for x in sys.argv[1:]]; print('{\"median_ratio\": %.3f, \"pairs\": %d}' % (statistics.median(r), len(r)))" "${ratios[@]}"
