"""The Python package against the command line it wraps: the same numbers bit for bit, the
command line's messages as exceptions, Ctrl-C then resume equal to an uninterrupted campaign.

Run by scripts/test.sh (the README's test command) after `pip install ./python`; the command
line is target/release/ascentmc (or $ASCENTMC_BIN).
"""

import _thread
import json
import os
import subprocess
import signal
import threading
import time
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

import ascentmc

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(os.environ.get("ASCENTMC_BIN", ROOT / "target" / "release" / "ascentmc"))

# A small spec: every kind of dispersion, chunks of 100 runs.
SMALL = """
name = "py_small"
runs = 300
seed = 7
chunk = 100
alpha_constraint = true

[success]
perigee_tol_km = 2.0
apogee_tol_km = 2.0

[dispersions]
h0_m = { dist = "normal", sigma = 20.0 }
v0_mps = { dist = "normal", sigma = 1.0 }
m0_kg = { dist = "normal", sigma = 1500.0 }
iyy_scale = { dist = "truncated_normal", sigma = 0.05, lo = -0.15, hi = 0.15 }
cd_scale = { dist = "uniform", lo = -0.05, hi = 0.05 }
"""

SMALL_DICT = {
    "name": "py_small",
    "runs": 300,
    "seed": 7,
    "chunk": 100,
    "alpha_constraint": True,
    "success": {"perigee_tol_km": 2.0, "apogee_tol_km": 2.0},
    "dispersions": {
        "h0_m": {"dist": "normal", "sigma": 20.0},
        "v0_mps": {"dist": "normal", "sigma": 1.0},
        "m0_kg": {"dist": "normal", "sigma": 1500.0},
        "iyy_scale": {"dist": "truncated_normal", "sigma": 0.05, "lo": -0.15, "hi": 0.15},
        "cd_scale": {"dist": "uniform", "lo": -0.05, "hi": 0.05},
    },
}


def cli(*args, check=True):
    r = subprocess.run([str(BIN), *map(str, args)], capture_output=True, text=True)
    if check and r.returncode != 0:
        raise AssertionError(f"ascentmc {' '.join(map(str, args))}: {r.stderr}")
    return r


def parts(folder):
    """A folder's runs as the command line wrote them, read by pyarrow, in run order."""
    t = pq.read_table(Path(folder) / "runs").replace_schema_metadata(None)
    return t.sort_by("run_id")


def same_rows(a: pa.Table, b: pa.Table):
    a, b = a.replace_schema_metadata(None), b.replace_schema_metadata(None)
    assert a.column_names == b.column_names
    assert a.num_rows == b.num_rows
    for name in a.column_names:
        assert a.column(name).equals(b.column(name)), f"column {name} differs"


@pytest.fixture(scope="session", autouse=True)
def private_cache(tmp_path_factory):
    """One schedule cache for the session (the first campaign solves, the rest read it)."""
    os.environ["ASCENTMC_CACHE_DIR"] = str(tmp_path_factory.mktemp("cache"))


def test_simulate_equals_the_command_line():
    inputs = dict(iyy_scale=1.3, cd_scale=1.05, thrust_scale=0.99, alpha0_deg=0.4)
    py = ascentmc.simulate(alpha_constraint=True, **inputs)
    flags = [f"--{k.replace('_', '-')}={v}" for k, v in inputs.items()]
    ours = json.loads(cli("simulate", "--json", "--alpha-constraint", *flags).stdout)
    assert py == ours
    assert py["status"] == "ok"


def test_simulate_history_is_the_command_lines_file(tmp_path):
    py = ascentmc.simulate(history=True, dt=0.5)
    cli("simulate", "--dt", "0.5", "--history", tmp_path / "h.parquet")
    same_rows(py["history"], pq.read_table(tmp_path / "h.parquet"))
    assert py["history"].num_rows > 100


def test_simulate_refuses_what_the_command_line_refuses():
    with pytest.raises(ValueError, match="no input named \"h0_km\""):
        ascentmc.simulate(h0_km=1.0)
    with pytest.raises(ValueError, match="gains-iyy-scale must be a factor within 1e-6 to 1000"):
        ascentmc.simulate(gains_iyy_scale=0.0)
    with pytest.raises(ValueError, match='step_mode = "sometimes"'):
        ascentmc.simulate(step_mode="sometimes")
    with pytest.raises(ValueError, match="not a number"):
        ascentmc.simulate(m0_kg="heavy")
    names = [n for n, _, _ in ascentmc.inputs()]
    assert "alpha0_deg" in names and "m0_kg" in names


def test_reference_gives_summary_trajectory_and_schedule(tmp_path):
    summary, traj, sched = ascentmc.reference()
    cli("reference", "--out", tmp_path, "--no-plots")
    on_disk = json.loads((tmp_path / "summary.json").read_text())
    for k in ("m_f_kg", "t_f_s", "perigee_km", "apogee_km", "k_btheta_t0", "vehicle_hash"):
        assert summary[k] == on_disk[k], k
    same_rows(traj, pq.read_table(tmp_path / "reference.parquet"))
    same_rows(sched, pq.read_table(tmp_path / "schedule.parquet"))
    with pytest.raises(ValueError, match="variant"):
        ascentmc.reference(variant="mine")


def test_a_2000_run_campaign_equals_the_command_lines(tmp_path):
    spec = ROOT / "dispersions" / "baseline.toml"
    c = ascentmc.campaign(spec, runs=2000, out=tmp_path / "py", backend="cpu", progress=False)
    cli("campaign", spec, "--runs", 2000, "--out", tmp_path / "cli", "--backend", "cpu")
    assert c.runs.num_rows == 2000
    same_rows(c.runs, parts(tmp_path / "cli"))
    assert c.complete
    assert c.verdict.met == json.loads((tmp_path / "cli" / "summary.json").read_text())[
        "verdict.perigee_miss.met"
    ]
    assert c.summary["runs"] == 2000
    assert set(c.verdict.requirements) >= {"perigee_miss", "apogee_miss", "reached_orbit"}
    assert str(c.verdict).startswith(("met", "not met"))
    # Read back as the folder it is.
    o = ascentmc.open(tmp_path / "cli")
    same_rows(o.runs, c.runs)
    written = o.report()
    assert tmp_path / "cli" / "report.md" in written
    worst = c.summary["perigee_km.worst_run"]
    again = c.rerun(worst)
    assert again["bit_for_bit"], again["differences"]
    assert again["row"]["run_id"] == worst and again["history"].num_rows > 100
    recorded = c.runs.slice(worst, 1).to_pylist()[0]
    for k, v in again["row"].items():
        assert v is None or v == recorded[k], k
    with pytest.raises(ValueError, match="has runs 0 to 1999 \\(2000 runs\\)"):
        c.rerun(2000)
    cmp = ascentmc.compare(c, o, out=tmp_path / "cmp")
    assert (tmp_path / "cmp" / "compare.md").exists() and "Comparison" in cmp.markdown


def test_a_dict_spec_equals_the_same_spec_as_a_file_and_as_text(tmp_path):
    f = tmp_path / "small.toml"
    f.write_text(SMALL)
    a = ascentmc.campaign(f, out=tmp_path / "file", backend="cpu", progress=False)
    b = ascentmc.campaign(SMALL_DICT, out=tmp_path / "dict", backend="cpu", progress=False)
    c = ascentmc.campaign(SMALL, out=tmp_path / "text", backend="cpu", progress=False)
    same_rows(a.runs, b.runs)
    same_rows(a.runs, c.runs)
    # The same campaign: the dict's folder resumes from the file.
    d = ascentmc.campaign(f, out=tmp_path / "dict", resume=True, backend="cpu", progress=False)
    assert d.outcome["chunks_run"] == 0 and d.outcome["chunks_skipped"] == 3


def test_keyboard_interrupt_stops_and_resume_finishes_bit_for_bit(tmp_path):
    spec = dict(SMALL_DICT, name="py_interrupt", runs=6000, chunk=200)
    out = tmp_path / "stopped"
    seen = {}

    def interrupt_at_first_part():
        runs = out / "runs"
        while not (runs.exists() and any(p.suffix == ".parquet" for p in runs.iterdir())):
            time.sleep(0.005)
        seen["at"] = time.monotonic()
        _thread.interrupt_main()

    t = threading.Thread(target=interrupt_at_first_part, daemon=True)
    # A process started in the background inherits SIGINT ignored, and Python then installs
    # no handler, so interrupt_main would do nothing: Ctrl-C's default handler, as in a shell.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        t.start()
        with pytest.raises(KeyboardInterrupt):
            ascentmc.campaign(spec, out=out, backend="cpu", progress=False)
    finally:
        signal.signal(signal.SIGINT, previous)
    stopped_after = time.monotonic() - seen["at"]
    print(f"KeyboardInterrupt raised {stopped_after:.3f} s after the interrupt")
    partial = ascentmc.open(out)
    assert not partial.complete and 0 < partial.done_runs() < 6000
    with pytest.raises(ValueError, match="already holds this campaign"):
        ascentmc.campaign(spec, out=out, backend="cpu", progress=False)
    done = ascentmc.campaign(spec, out=out, resume=True, backend="cpu", progress=False)
    assert done.complete and done.outcome["chunks_skipped"] > 0
    whole = ascentmc.campaign(spec, out=tmp_path / "whole", backend="cpu", progress=False)
    same_rows(done.runs, whole.runs)


def test_an_unsolvable_vehicle_is_refused_with_the_command_lines_message(tmp_path):
    text = (ROOT / "vehicles" / "small_two_stage.toml").read_text()
    for a, b in [
        ('name = "small_two_stage"', 'name = "hopeless"'),
        ("perigee_altitude_m = 180000.0", "perigee_altitude_m = 35786000.0"),
        ("apogee_altitude_m = 500000.0", "apogee_altitude_m = 35786000.0"),
    ]:
        assert a in text
        text = text.replace(a, b)
    v = tmp_path / "hopeless.toml"
    v.write_text(text)
    r = cli("reference", "--vehicle", v, "--no-plots", "--out", tmp_path / "r", check=False)
    assert r.returncode == 1
    said = r.stderr.strip().removeprefix("error: ")
    assert said.startswith(f"solving the reference trajectory of hopeless ({v})"), said
    with pytest.raises(RuntimeError) as e:
        ascentmc.reference(vehicle=v)
    assert str(e.value) == said
    with pytest.raises(RuntimeError, match=f"of hopeless \\({v}\\)"):
        ascentmc.simulate(vehicle=v)
    spec = SMALL.replace('name = "py_small"', f'name = "hopeless_c"\nvehicle = "{v}"')
    with pytest.raises(RuntimeError, match=f"of hopeless \\({v}\\)"):
        ascentmc.campaign(spec, out=tmp_path / "c", progress=False)


def test_a_bad_spec_raises_value_error_naming_the_location(tmp_path):
    bad = SMALL.replace("sigma = 1.0 }", "sigma = -1.0 }")
    with pytest.raises(ValueError, match=r"<string>:\d+:\d+: dispersions\.v0_mps"):
        ascentmc.campaign(bad, out=tmp_path / "bad", progress=False)
    f = tmp_path / "bad.toml"
    f.write_text(SMALL.replace('seed = 7', 'seed = 7\nsedd = 8'))
    with pytest.raises(ValueError, match=r"bad\.toml:\d+:\d+"):
        ascentmc.campaign(f, out=tmp_path / "bad2", progress=False)
    with pytest.raises(ValueError, match="runs = -1"):
        ascentmc.campaign(SMALL, runs=-1, out=tmp_path / "bad3", progress=False)
    with pytest.raises(ValueError, match="backend"):
        ascentmc.campaign(SMALL, backend="abacus", out=tmp_path / "bad4", progress=False)
    with pytest.raises(ValueError):
        ascentmc.open(tmp_path)
    assert not (tmp_path / "bad").exists()


def test_runs_go_to_pandas_and_polars(tmp_path):
    c = ascentmc.campaign(SMALL, out=tmp_path / "frames", backend="cpu", progress=False)
    pd = pytest.importorskip("pandas")
    df = c.runs.to_pandas()
    assert isinstance(df, pd.DataFrame) and len(df) == 300
    pl = pytest.importorskip("polars")
    assert pl.from_arrow(c.runs).height == 300


def test_duckdb_and_pyarrow_read_runs_star_as_it_is(tmp_path):
    """runs/ holds the parts and nothing else (their records are in records/): DuckDB's
    read_parquet('DIR/runs/*') and pyarrow's dataset of runs/ read the folder as it is."""
    out = tmp_path / "dataset"
    c = ascentmc.campaign(SMALL, out=out, backend="cpu", progress=False)
    assert sorted(p.name for p in (out / "runs").iterdir()) == [
        "part-00000.parquet",
        "part-00001.parquet",
        "part-00002.parquet",
    ]
    import pyarrow.dataset as ds

    t = ds.dataset(out / "runs", format="parquet").to_table()
    assert t.num_rows == 300
    same_rows(t.sort_by("run_id"), c.runs)
    duckdb = pytest.importorskip("duckdb")
    con = duckdb.connect()
    n, ok, mean_mf = con.execute(
        f"select count(*), sum(success::int), avg(m_f_kg) from read_parquet('{out}/runs/*')"
    ).fetchone()
    assert n == 300
    assert ok == sum(c.runs.column("success").to_pylist())
    assert abs(mean_mf - sum(c.runs.column("m_f_kg").to_pylist()) / 300) < 1e-6


def test_a_sweep_point_run_flies_again(tmp_path):
    spec = dict(SMALL_DICT, name="py_sweep", runs=40, chunk=20, sweep={"iyy_scale": [0.5, 2.0]})
    c = ascentmc.campaign(spec, out=tmp_path / "sweep", backend="cpu", progress=False)
    runs = c.runs
    assert runs.num_rows == 80
    assert sorted(set(runs.column("sweep_iyy_scale").to_pylist())) == [0.5, 2.0]
    again = c.rerun(7, point=2.0, history=False)
    assert again["bit_for_bit"] and again["row"]["sweep_iyy_scale"] == 2.0
    with pytest.raises(ValueError, match="epsilon sweep"):
        c.rerun(7)
    with pytest.raises(ValueError, match="the sweep points are"):
        c.rerun(7, point=3.0)
    v = c.verdict
    assert set(v.requirements) >= {"iyy_scale=0.5/perigee_miss", "iyy_scale=2/perigee_miss"}
    # 40 runs cannot demonstrate 99.865% at 90%: said so, with the runs it would take.
    r = v["iyy_scale=2/perigee_miss"]
    assert r.verdict == "not demonstrated" and r.allowed_failures is None
    assert r.runs_needed_without_failure == 1705 and not v.met
    assert str(v).startswith("not demonstrated")


def test_a_study_returns_its_points_and_fits(tmp_path):
    spec = dict(
        SMALL_DICT,
        name="py_study",
        runs=20,
        chunk=20,
        alpha_constraint=True,
        study={"epsilon": {"from": 0.25, "to": 4.0, "points": 5}},
    )
    s = ascentmc.study(spec, out=tmp_path / "study", backend="cpu", progress=False)
    assert isinstance(s.table, pa.Table) and s.table.num_rows == 5
    eps = s.table.column("eps").to_pylist()
    assert eps == [0.25, 0.5, 1.0, 2.0, 4.0]
    summary = json.loads((s.campaign.path / "summary.json").read_text())
    assert s.fits == summary["fits"]
    penalty = s.fits["nominal_penalty_kg"]
    lo, hi = penalty["order_ci95"]
    assert lo <= penalty["order"] <= hi
    # The table's nominal penalty is the point-mass optimum's m_f less the nominal loop's.
    pt = json.loads((s.campaign.path / "iyy_1" / "campaign.json").read_text())
    want = pt["m_f_point_mass_kg"] - pt["nominal_closed_loop"]["m_f_kg"]
    assert s.table.column("nominal_penalty_kg")[2].as_py() == want
    with pytest.raises(ValueError, match=r"no \[study\] table"):
        ascentmc.study(dict(SMALL_DICT, name="no_study"), out=tmp_path / "no", progress=False)
    assert not (tmp_path / "no").exists(), "nothing flown for a spec that is no study"
