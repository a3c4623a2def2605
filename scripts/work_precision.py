#!/usr/bin/env python3
"""Work-precision diagram of the closed loop's step control (docs/performance.md, "Step
economy"): right-hand-side evaluations per run against the worst error, over the runs, in
m_f, perigee, t_f and max qbar |alpha| relative to the step-converged answer, as a fraction of
issue 23's bound on it (m_f 0.01 kg, perigee 1 m, t_f 1 ms, max qbar |alpha| 0.05%), for fixed
steps, the step control before issue 23 and the default one, each at several largest steps.

    scripts/work_precision.py [SPEC] [RUNS] [OUT.svg]
        (default dispersions/baseline.toml, 200, docs/work_precision_<spec name>.svg)
    scripts/work_precision.py --grid [OUT.svg]
        (the stiff Iyy grid; default docs/work_precision_stiff_grid.svg)

Every point of a spec is one `ascentmc bench --backend cpu --accuracy --json` of the first
RUNS runs of SPEC with its [integration] table replaced (a hidden file beside SPEC, removed
afterwards); the binary is BIN or target/release/ascentmc. The grid's points are the 36 runs
of tests/step_control.rs (Iyy x 0.01..100, the nominal's and rebuilt gains, with and without
the alpha constraint), flown at every table by its ignored test
`work_against_precision_on_the_grid` (cargo test --release) against the step-converged answer
of each run; a point whose runs' statuses differ from that answer's is drawn hollow, with the
count. Python's standard library only (3.11: tomllib).
"""

import json
import math
import os
import subprocess
import sys
import tomllib

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BIN = os.environ.get("BIN", os.path.join(ROOT, "target", "release", "ascentmc"))

# (label, colour, [integration] table for a largest step dt)
FAMILIES = [
    # (fixed 0.2 s steps break the error bound somewhere in every run: step_unresolved)
    ("fixed steps", "#7f7f7f", 'mode = "fixed"\ndt = {dt}\n', [0.1, 0.05, 0.02]),
    (
        "step control before issue 23",
        "#d62728",
        "dt = {dt}\nland_on_nodes = false\ngimbal_kinks = false\ndense_peaks = false\n",
        [0.1, 0.2, 0.5, 1.0, 2.0],
    ),
    ("default step control", "#1f77b4", "dt = {dt}\n", [0.25, 0.5, 1.0, 2.0]),
]
# The stiff grid: fixed steps down to the stiffest runs' pitch mode (coarser ones are unstable
# there), the other families as above.
GRID_FAMILIES = [
    ("fixed steps", "#7f7f7f", 'mode = "fixed"\ndt = {dt}\n', [0.05, 0.02, 0.01, 0.005]),
    FAMILIES[1],
    ("default step control", "#1f77b4", "dt = {dt}\n", [0.25, 0.5, 1.0, 1.5, 2.0]),
    # The default with steps that end on the schedule's nodes (the law's kinks).
    ("default, land_on_nodes", "#9467bd", "dt = {dt}\nland_on_nodes = true\n",
     [0.25, 0.5, 1.0, 1.5, 2.0]),
]
# (bench quantity, panel title, issue 23's bound)
PANELS = [
    ("m_f_kg", "m_f", "0.01 kg"),
    ("perigee_m", "perigee", "1 m"),
    ("t_f_s", "t_f", "1 ms"),
    ("max_qbar_alpha_pa_deg", "max qbar |alpha|", "0.05%"),
]
# Ratios below this are drawn at it (a difference of exactly 0).
FLOOR = 1e-5


def without_integration(text):
    """The spec without its [integration] table."""
    out, skip = [], False
    for line in text.splitlines():
        s = line.strip()
        if s.startswith("["):
            skip = s == "[integration]"
        if not skip:
            out.append(line)
    return "\n".join(out) + "\n"


def measure(spec, runs, table):
    base = without_integration(open(spec).read())
    path = os.path.join(os.path.dirname(spec) or ".", ".work_precision.toml")
    with open(path, "w") as f:
        f.write(base + "\n[integration]\n" + table)
    try:
        out = subprocess.run(
            [BIN, "bench", "--backend", "cpu", "--spec", path, "--runs", str(runs),
             "--accuracy", "--json"],
            check=True, capture_output=True, text=True, cwd=ROOT,
        ).stdout
    finally:
        os.remove(path)
    v = json.loads(out)
    worst = {w["quantity"]: w for w in v["against_converged"]["worst"]}
    return v, worst


def measure_grid():
    """Every family's points on the stiff grid, from one run of the ignored test."""
    tables = [
        {"label": label, "integration": tomllib.loads(table.format(dt=dt))}
        for label, _, table, dts in GRID_FAMILIES
        for dt in dts
    ]
    env = dict(os.environ, ASCENTMC_WORK_PRECISION=json.dumps(tables))
    out = subprocess.run(
        ["cargo", "test", "--release", "--test", "step_control",
         "work_against_precision_on_the_grid", "--", "--ignored", "--nocapture"],
        check=True, capture_output=True, text=True, cwd=ROOT, env=env,
    ).stdout
    lines = [json.loads(l.split(" ", 1)[1]) for l in out.splitlines()
             if l.startswith("WORK_PRECISION ")]
    if len(lines) != len(tables):
        sys.exit(f"work_precision.py: {len(lines)} of {len(tables)} points came back:\n{out}")
    results = []
    for label, colour, _, dts in GRID_FAMILIES:
        pts = []
        for v in [v for v in lines if v["label"] == label]:
            worst = {w["quantity"]: w for w in v["against_converged"]["worst"]}
            err = {q: worst[q]["max_ratio"] for q, _, _ in PANELS}
            differ = len(v["against_converged"]["status_differs"])
            pts.append({"dt": v["dt"], "rhs": v["rhs_evaluations_per_run"], "err": err,
                        "differ": differ})
            print(f"{label}, dt {v['dt']} s: {v['rhs_evaluations_per_run']:.0f} rhs per run "
                  f"(median {v['rhs_evaluations_median']:.0f}); "
                  + ", ".join(f"{q} {worst[q]['max_abs_diff']:.3g} ({err[q]:.3f} of its bound, "
                              f"{v['worst_run'].get(q, 'no run')})" for q, _, _ in PANELS)
                  + f"; statuses differ: {v['status_differs']}", flush=True)
            top = max(v["against_converged"]["worst"], key=lambda w: w["max_ratio"])
            print(f"    worst of every quantity: {top['quantity']} at {top['max_ratio']:.3f} of "
                  f"its bound ({v['worst_run'].get(top['quantity'], 'no run')})", flush=True)
        results.append((label, colour, pts))
    print(f"left out (fixed steps never settle): {lines[0]['never_settle']}")
    return results


def svg(title, results, out):
    w, h, pad = 980, 760, 70
    pw, ph = (w - 3 * pad) / 2, (h - 3 * pad - 30) / 2
    xs = [r["rhs"] for fam in results for r in fam[2]]
    x0, x1 = math.log10(min(xs) / 1.5), math.log10(max(xs) * 1.5)
    parts = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" '
        f'font-family="sans-serif" font-size="12">',
        f'<rect width="{w}" height="{h}" fill="white"/>',
        f'<text x="{w / 2}" y="22" text-anchor="middle" font-size="15">{title}</text>',
    ]
    for k, (q, name, bound) in enumerate(PANELS):
        ox = pad + (k % 2) * (pw + pad)
        oy = 40 + pad / 2 + (k // 2) * (ph + pad)
        ys = [max(r["err"][q], FLOOR) for fam in results for r in fam[2]] + [1.0]
        y0 = math.floor(math.log10(min(ys)))
        y1 = math.ceil(math.log10(max(ys)))
        y1 = max(y1, 1)

        def px(x):
            return ox + (math.log10(x) - x0) / (x1 - x0) * pw

        def py(y):
            return oy + ph - (math.log10(max(y, FLOOR)) - y0) / (y1 - y0) * ph

        parts.append(f'<rect x="{ox}" y="{oy}" width="{pw}" height="{ph}" fill="none" '
                     'stroke="#333"/>')
        for e in range(y0, y1 + 1):
            y = oy + ph - (e - y0) / (y1 - y0) * ph
            parts.append(f'<line x1="{ox}" x2="{ox + pw}" y1="{y}" y2="{y}" stroke="#eee"/>')
            parts.append(f'<text x="{ox - 6}" y="{y + 4}" text-anchor="end">1e{e}</text>')
        for e in range(math.ceil(x0), math.floor(x1) + 1):
            x = px(10 ** e)
            parts.append(f'<line x1="{x}" x2="{x}" y1="{oy}" y2="{oy + ph}" stroke="#eee"/>')
            parts.append(f'<text x="{x}" y="{oy + ph + 16}" text-anchor="middle">1e{e}</text>')
        parts.append(f'<line x1="{ox}" x2="{ox + pw}" y1="{py(1.0)}" y2="{py(1.0)}" '
                     'stroke="#2ca02c" stroke-dasharray="6,4"/>')
        parts.append(f'<text x="{ox + pw - 4}" y="{py(1.0) + 14}" text-anchor="end" '
                     f'fill="#2ca02c">the bound, {bound}</text>')
        parts.append(f'<text x="{ox + pw / 2}" y="{oy - 8}" text-anchor="middle" '
                     f'font-size="13">worst |error| in {name} / its bound</text>')
        parts.append(f'<text x="{ox + pw / 2}" y="{oy + ph + 34}" text-anchor="middle">'
                     'right-hand sides per run</text>')
        for label, colour, pts in results:
            path = " ".join(f"{px(r['rhs']):.1f},{py(r['err'][q]):.1f}" for r in pts)
            parts.append(f'<polyline points="{path}" fill="none" stroke="{colour}" '
                         'stroke-width="1.5"/>')
            for r in pts:
                differ = r.get("differ", 0)
                fill = "white" if differ else colour
                note = f" ({differ} statuses differ)" if differ else ""
                parts.append(f'<circle cx="{px(r["rhs"]):.1f}" cy="{py(r["err"][q]):.1f}" '
                             f'r="3.5" fill="{fill}" stroke="{colour}"><title>{label}, dt '
                             f'{r["dt"]} s: {r["rhs"]:.0f} rhs, {r["err"][q]:.3g} of the bound'
                             f'{note}</title></circle>')
                tag = f'{r["dt"]:g}' + (f" ({differ}x)" if differ else "")
                parts.append(f'<text x="{px(r["rhs"]) + 5:.1f}" y="{py(r["err"][q]) - 5:.1f}" '
                             f'font-size="9" fill="{colour}">{tag}</text>')
    # Four families or hollow points: the notes go on a line of their own.
    hollow = any(r.get("differ") for _, _, pts in results for r in pts)
    crowded = hollow or len(results) > 3
    ly = h - (28 if crowded else 18)
    for i, (label, colour, _) in enumerate(results):
        lx = pad + i * (250 if len(results) <= 3 else 210)
        parts.append(f'<rect x="{lx}" y="{ly - 9}" width="14" height="3" fill="{colour}"/>')
        parts.append(f'<text x="{lx + 20}" y="{ly - 4}">{label}</text>')
    note = "point labels: the largest step [s]"
    if hollow:
        note += "; hollow, (nx): n runs whose status differs from the converged answer's"
    parts.append(f'<text x="{w - pad}" y="{ly + 12 if crowded else ly - 4}" '
                 f'text-anchor="end">{note}</text>')
    parts.append("</svg>")
    with open(out, "w") as f:
        f.write("\n".join(parts) + "\n")


def main():
    if len(sys.argv) > 1 and sys.argv[1] == "--grid":
        out = sys.argv[2] if len(sys.argv) > 2 else "docs/work_precision_stiff_grid.svg"
        svg("Work against precision: the stiff Iyy grid (36 runs) against their step-converged "
            "answer", measure_grid(), out)
        print(f"wrote {out}")
        return
    spec = sys.argv[1] if len(sys.argv) > 1 else "dispersions/baseline.toml"
    runs = int(sys.argv[2]) if len(sys.argv) > 2 else 200
    name = os.path.splitext(os.path.basename(spec))[0]
    out = sys.argv[3] if len(sys.argv) > 3 else f"docs/work_precision_{name}.svg"
    spec = os.path.join(ROOT, spec) if not os.path.isabs(spec) else spec
    results = []
    for label, colour, table, dts in FAMILIES:
        pts = []
        for dt in dts:
            v, worst = measure(spec, runs, table.format(dt=dt))
            err = {q: worst[q]["max_ratio"] for q, _, _ in PANELS}
            pts.append({"dt": dt, "rhs": v["rhs_evaluations_per_run"], "err": err})
            print(f"{label}, dt {dt} s: {v['rhs_evaluations_per_run']:.0f} rhs per run; "
                  + ", ".join(f"{q} {worst[q]['max_abs_diff']:.3g} ({err[q]:.3f} of its bound)"
                              for q, _, _ in PANELS), flush=True)
        results.append((label, colour, pts))
    svg(f"Work against precision: the first {runs} runs of {name} against their "
        "step-converged answer", results, out)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
