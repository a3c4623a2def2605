#!/usr/bin/env bash
# The Python package's tests: build the wheel from python/ (maturin, the workspace's target/,
# so the engine compiled for cargo test is reused) into a fresh virtual environment, run the
# pytest suite (python/tests) and the quickstart example (examples/python/quickstart.py).
#
# Needs python3 with venv and pip, and PyPI for maturin, pytest and the optional packages the
# tests use where installed (tqdm, pandas, polars, matplotlib, duckdb: DuckDB reads runs/*).
# Where no virtual environment can be made the suite is skipped with a message, unless
# ASCENTMC_REQUIRE_PYTHON=1 (CI): then it fails.
set -euo pipefail
cd "$(dirname "$0")/.."

venv="target/python-venv"
rm -rf "$venv"
# --system-site-packages: a pyarrow already installed is used, not fetched again.
if ! python3 -m venv --system-site-packages "$venv" >/dev/null 2>&1; then
    if [ "${ASCENTMC_REQUIRE_PYTHON:-}" = 1 ]; then
        echo "python tests: python3 -m venv failed (ASCENTMC_REQUIRE_PYTHON=1)" >&2
        exit 1
    fi
    echo "python tests: SKIPPED (python3 -m venv failed; on Debian: apt-get install python3-venv)" >&2
    exit 0
fi
py="$PWD/$venv/bin/python"
# The build backend runs `maturin` by name: the environment's own, on PATH as if activated.
export PATH="$PWD/$venv/bin:$PATH"
pip=("$py" -m pip install -q --disable-pip-version-check)
"${pip[@]}" "maturin>=1.5,<2" pytest "pyarrow>=14" tqdm pandas polars matplotlib duckdb
# The README's install command, without build isolation: the maturin just installed builds it.
"${pip[@]}" --no-build-isolation ./python
# Outside the source tree, so that `import ascentmc` is the installed package.
(cd python/tests && "$py" -m pytest -q -rs --durations=5)
"$py" examples/python/quickstart.py 2000
