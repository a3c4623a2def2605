"""The Python package's overhead: the same campaign from the command line and from Python.

    target/python-venv/bin/python scripts/bench_python.py [RUNS] [PAIRS]

Flies the baseline spec (default 10 000 runs, on the CPU) PAIRS times (default 3) each way,
alternated, every time into a fresh folder with the schedule cache warm: the command line as
a process (`target/release/ascentmc campaign ...`, wall time) and `ascentmc.campaign(...)` in
this process (the call's time; the interpreter and pyarrow already loaded). Prints each time
and the medians' ratio.
"""

import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import ascentmc

root = Path(__file__).resolve().parents[1]
runs = int(sys.argv[1]) if len(sys.argv) > 1 else 10_000
pairs = int(sys.argv[2]) if len(sys.argv) > 2 else 3
binary = root / "target" / "release" / "ascentmc"
spec = root / "dispersions" / "baseline.toml"

with tempfile.TemporaryDirectory() as work:
    work = Path(work)
    os.environ["ASCENTMC_CACHE_DIR"] = str(work / "cache")
    cli = lambda out, n: subprocess.run(  # noqa: E731
        [binary, "campaign", spec, "--runs", str(n), "--out", out, "--backend", "cpu"],
        check=True,
        capture_output=True,
    )
    cli(work / "warm", 1000)
    t_cli, t_py = [], []
    for i in range(pairs):
        a = time.perf_counter()
        cli(work / f"cli{i}", runs)
        b = time.perf_counter()
        ascentmc.campaign(spec, runs=runs, out=work / f"py{i}", backend="cpu", progress=False)
        c = time.perf_counter()
        t_cli.append(b - a)
        t_py.append(c - b)
        print(f"pair {i + 1}: command line {b - a:.3f} s, Python {c - b:.3f} s", flush=True)
    mc, mp = statistics.median(t_cli), statistics.median(t_py)
    print(f"median of {pairs}: command line {mc:.3f} s, Python {mp:.3f} s, Python / command line {mp / mc:.4f}")
