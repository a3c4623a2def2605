"""Quickstart: a baseline dispersion campaign from Python, its verdict, and one figure.

    pip install ./python          # once, from the repository's root
    python examples/python/quickstart.py [RUNS]

Writes results/quickstart/ afresh (the campaign folder, as `ascentmc campaign` writes it) and,
where matplotlib is installed, results/quickstart/perigee_vs_m0.png.
"""

import shutil
import sys
from pathlib import Path

import ascentmc

runs = int(sys.argv[1]) if len(sys.argv) > 1 else 2000
out = Path("results") / "quickstart"
shutil.rmtree(out, ignore_errors=True)  # the example's own folder, flown afresh each time
c = ascentmc.campaign("dispersions/baseline.toml", runs=runs, out=out)
print(f"{c.runs.num_rows} runs in {c.path}: {c.verdict}")
for name, r in c.verdict.requirements.items():
    print(f"  {name:<14} {r.verdict:<17} failures {r.failures} (allowed {r.allowed_failures})")

try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    print("matplotlib is not installed: no figure")
    sys.exit(0)

t = c.runs
ok = [s == "ok" for s in t.column("status").to_pylist()]
m0 = [x / 1e3 for x, k in zip(t.column("m0_kg").to_pylist(), ok) if k]
hp = [x for x, k in zip(t.column("perigee_km").to_pylist(), ok) if k]
fig, ax = plt.subplots(figsize=(6, 4))
ax.scatter(m0, hp, s=4, alpha=0.5)
ax.set_xlabel("lift-off mass m0 [t]")
ax.set_ylabel("perigee altitude [km]")
ax.set_title(f"{c.name}: {len(hp)} runs that reached orbit")
fig.tight_layout()
png = out / "perigee_vs_m0.png"
fig.savefig(png, dpi=120)
print(f"figure: {png}")
