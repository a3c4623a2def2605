#!/usr/bin/env bash
# One prepared run for a machine with a real GPU (the device tool): closed-loop throughput for
# N = 10^3 .. 10^6 on the GPU and the CPU baseline on the same machine, then the GPU/CPU parity
# test. Build here first (cargo build --release && cargo test --release --no-run), carry
# target/release/ascentmc, the gpu_parity test binary and the Vulkan loaders (.gl).
# Output: one JSON line per measurement on stdout, the parity lines after.
set -uo pipefail
cd "$(dirname "$0")/.."
BIN=${BIN:-target/release/ascentmc}
PARITY=${PARITY:-$(ls -t target/release/deps/gpu_parity-* 2>/dev/null | grep -v '\.d$' | head -1)}
export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-$(mktemp -d)}
"$BIN" adapter || { echo "no GPU adapter" >&2; exit 2; }
for n in 1000 10000 100000 1000000; do
  "$BIN" bench --backend gpu --runs "$n" --json | tr -d '\n '; echo
done
"$BIN" bench --backend cpu --runs 10000 --json | tr -d '\n '; echo
if [ -n "$PARITY" ]; then ASCENTMC_REQUIRE_GPU=1 "$PARITY" --nocapture --test-threads 1; fi
