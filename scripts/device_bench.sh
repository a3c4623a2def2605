#!/usr/bin/env bash
# One prepared run for a machine with a real GPU (the device tool), under 5 minutes: the
# adapter and its limits, closed-loop throughput at N = 10^4, 10^5, 10^6 runs for each shader
# precision (f64 state where the adapter has SHADER_F64, and the f32 deviation form) and each
# workgroup size (64, 128, 256), the CPU baseline on the same machine, then the GPU/CPU parity
# test's figures. Build here first (cargo build --release && cargo test --release --no-run),
# carry target/release/ascentmc, the gpu_parity test binary and the Vulkan loaders.
# Output: JSON lines on stdout (one per measurement), the parity test's lines after them.
set -uo pipefail
cd "$(dirname "$0")/.."
BIN=${BIN:-target/release/ascentmc}
PARITY=${PARITY:-$(ls -t target/release/deps/gpu_parity-* 2>/dev/null | grep -v '\.d$' | head -1)}
export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-$(mktemp -d)}
"$BIN" adapter --json || { echo "no GPU adapter" >&2; exit 2; }
for precision in f64 f32; do
  for wg in 64 128 256; do
    for n in 10000 100000 1000000; do
      ASCENTMC_GPU_PRECISION=$precision ASCENTMC_GPU_WORKGROUP=$wg \
        timeout 120 "$BIN" bench --backend gpu --runs "$n" --json | tr -d '\n '; echo
    done
  done
done
"$BIN" bench --backend cpu --runs 10000 --json | tr -d '\n '; echo
if [ -n "$PARITY" ]; then ASCENTMC_REQUIRE_GPU=1 timeout 120 "$PARITY" --nocapture --test-threads 1; fi
