#!/usr/bin/env bash
# The tests (the README's test command; .ci/run calls it): the engine's, then the Python
# package's. Arguments go to cargo test's harness (e.g. a name filter).
set -euo pipefail
cd "$(dirname "$0")/.."
# --workspace: the engine is built with the features the Python package's build also asks for,
# so the wheel below reuses it instead of compiling the engine a second time.
cargo test --release --workspace -- --show-output "$@"
scripts/python_tests.sh
