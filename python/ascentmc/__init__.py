"""ascentmc: Monte Carlo dispersion campaigns for booster ascent guidance, from Python.

The engine is the Rust core of the ``ascentmc`` command line (the extension module
``ascentmc._native``); this layer gives it a Python shape. Tables come back as
``pyarrow.Table`` through the Arrow C stream interface (the engine's buffers are handed over,
not copied); ``.to_pandas()`` and ``polars.from_arrow`` take them from there.

    >>> import ascentmc
    >>> c = ascentmc.campaign("dispersions/baseline.toml", runs=2000, out="results/py2000")
    >>> c.runs.num_rows, c.verdict.met
    (2000, True)

Every function releases the GIL while the engine works. Errors are exceptions carrying the
command line's messages: ``ValueError`` for a bad spec, vehicle file or input (with
file:line:column and the key where there is one), ``OSError`` for a file, ``RuntimeError``
for a solver or backend that fails. Ctrl-C (``KeyboardInterrupt``) stops a campaign before
its next chunk and leaves a folder that ``resume=True`` finishes.
"""

from __future__ import annotations

import json
import os
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Dict, List, Mapping, Optional, Tuple, Union

import pyarrow as pa

from . import _native

__all__ = [
    "Campaign",
    "Comparison",
    "Requirement",
    "Study",
    "Verdict",
    "campaign",
    "compare",
    "inputs",
    "open",
    "reference",
    "simulate",
    "study",
    "__version__",
]

__version__, _REVISION, _FINGERPRINT = _native.build_info()

PathLike = Union[str, "os.PathLike[str]"]


def _table(capsule: Any) -> pa.Table:
    """A pyarrow Table from an Arrow C stream capsule (the buffers taken over, not copied)."""
    reader = pa.RecordBatchReader._import_from_c_capsule(capsule)
    return reader.read_all()


def _path(p: Optional[PathLike]) -> Optional[str]:
    return None if p is None else os.fspath(p)


def reference(
    vehicle: Optional[PathLike] = None,
    variant: str = "paper",
    *,
    dt: Optional[float] = None,
    arcs1: Optional[int] = None,
    arcs2: Optional[int] = None,
    iyy_scale: float = 1.0,
) -> Tuple[Dict[str, Any], pa.Table, pa.Table]:
    """Solve the reduced optimal ascent of ``vehicle`` from scratch and build its gain schedule.

    As ``ascentmc reference`` does (the paper's vehicle, vehicles/als.toml, without one).
    ``variant`` is the inner-gain variant (docs/model.md R6): ``"paper"`` (the printed
    B_beta) or ``"consistent"``; ``iyy_scale`` rebuilds the inner gains for a scaled Iyy;
    ``dt`` (the shooting arcs' RK4 step, s), ``arcs1`` and ``arcs2`` (arcs before and after
    staging) default to the command line's.

    Returns ``(summary, trajectory, schedule)``: summary.json as a dict, the reference
    trajectory (reference.parquet's columns) and the gain schedule (schedule.parquet's).
    """
    opt = lambda x, kind: None if x is None else kind(x)  # noqa: E731
    text, traj, sched = _native.reference(
        _path(vehicle), variant, opt(dt, float), opt(arcs1, int), opt(arcs2, int), float(iyy_scale)
    )
    return json.loads(text), _table(traj), _table(sched)


def inputs() -> List[Tuple[str, str, str]]:
    """The inputs ``simulate`` takes: (name, unit, meaning), named as the campaign's columns."""
    return list(_native.input_names())


def simulate(
    *,
    history: bool = False,
    vehicle: Optional[PathLike] = None,
    gains_iyy_scale: float = 1.0,
    alpha_constraint: bool = False,
    pitch_rate_reference: bool = False,
    no_outer_loop: bool = False,
    unlimited_attitude: bool = False,
    alpha_switch_fraction: Optional[float] = None,
    dt: Optional[float] = None,
    step_mode: str = "adaptive",
    max_steps: Optional[int] = None,
    gimbal_limit_deg: Union[float, str, None] = None,
    variant: str = "paper",
    **inputs: float,
) -> Dict[str, Any]:
    """Fly one closed-loop 7-state run, as ``ascentmc simulate --json`` does.

    The inputs are keyword arguments named as the campaign's Parquet columns, each the value
    flown in the column's unit (``ascentmc.inputs()`` lists them): the initial state as
    absolute values (``h0_m``, ``v0_mps``, ``gamma0_deg``, ``alpha0_deg``, ``q0_degps``,
    ``m0_kg``), the scales as factors (``iyy_scale=1.2``). Absent inputs fly the nominal run.
    The options are the command's flags (``dt``, ``step_mode``, ``gimbal_limit_deg`` as
    degrees or ``"none"``, ...).

    Returns a dict with the keys of ``simulate --json``; with ``history=True`` also
    ``"history"``, the time history as a ``pyarrow.Table`` (the columns of ``--history``).
    """
    flown = []
    for name, value in inputs.items():
        try:
            flown.append((name, float(value)))
        except (TypeError, ValueError):
            raise ValueError(f"simulate: {name} = {value!r} is not a number") from None
    gimbal = None if gimbal_limit_deg is None else str(gimbal_limit_deg)
    text, hist = _native.simulate(
        flown,
        _path(vehicle),
        float(gains_iyy_scale),
        bool(alpha_constraint),
        bool(pitch_rate_reference),
        bool(no_outer_loop),
        bool(unlimited_attitude),
        None if alpha_switch_fraction is None else float(alpha_switch_fraction),
        None if dt is None else float(dt),
        step_mode,
        None if max_steps is None else int(max_steps),
        gimbal,
        variant,
        bool(history),
    )
    out = json.loads(text)
    if hist is not None:
        out["history"] = _table(hist)
    return out


@dataclass(frozen=True)
class Requirement:
    """One requirement's verdict (report.md's table; summary.json's ``verdict.NAME.*``)."""

    name: str
    #: "met", "not met" or "not demonstrated" (too few runs to show it either way).
    verdict: str
    met: bool
    failures: int
    #: Failures the runs allow with the requirement still demonstrated (None: too few runs to
    #: demonstrate it even without a failure; ``runs_needed_without_failure`` says how many).
    allowed_failures: Optional[int]
    #: The order-statistics bound on the requirement's quantity, in its unit (None: none).
    bound: Optional[float]
    #: How far the bound is inside the requirement (negative: outside), in its unit.
    margin: Optional[float]
    runs_needed_without_failure: Optional[int]


class Verdict:
    """The verdicts of a campaign's requirements; true when every one is met (printed "met",
    "not met" where any is not met, else "not demonstrated": too few runs to show it).

    ``verdict.requirements`` maps each requirement's name to its ``Requirement``; for an
    epsilon sweep the names carry the point (``"iyy_scale=2/perigee_miss"``).
    """

    def __init__(self, requirements: Mapping[str, Requirement]):
        self.requirements: Dict[str, Requirement] = dict(requirements)

    @property
    def met(self) -> bool:
        return bool(self.requirements) and all(r.met for r in self.requirements.values())

    def __bool__(self) -> bool:
        return self.met

    def __getitem__(self, name: str) -> Requirement:
        return self.requirements[name]

    def __str__(self) -> str:
        words = [r.verdict for r in self.requirements.values()]
        head = "met" if self.met else "not met" if "not met" in words else "not demonstrated"
        parts = [f"{n}: {r.verdict}" for n, r in self.requirements.items()]
        return f"{head} ({'; '.join(parts)})"

    def __repr__(self) -> str:
        return f"Verdict({self})"


def _verdict_of(summary: Mapping[str, Any], prefix: str = "") -> Dict[str, Requirement]:
    names = sorted(
        {k.split(".")[1] for k in summary if k.startswith("verdict.") and k.count(".") == 2}
    )
    out = {}
    for n in names:
        g = lambda field: summary.get(f"verdict.{n}.{field}")  # noqa: E731
        out[prefix + n] = Requirement(
            name=n,
            verdict=g("verdict"),
            met=bool(g("met")),
            failures=int(g("failures")),
            allowed_failures=None if g("allowed_failures") is None else int(g("allowed_failures")),
            bound=g("bound"),
            margin=g("margin"),
            runs_needed_without_failure=g("runs_needed_without_failure"),
        )
    return out


class Campaign:
    """A campaign folder: its runs, verdict, summary and report.

    Made by ``ascentmc.campaign(...)`` (after flying) or ``ascentmc.open(path)`` (an existing
    folder, complete or not).
    """

    def __init__(self, path: PathLike, outcome: Optional[Dict[str, Any]] = None):
        self.path = Path(path)
        self.manifest: Dict[str, Any] = json.loads(_native.manifest(os.fspath(self.path)))
        #: What the flight did (chunks run, found, repaired; backend; seconds), where this
        #: object flew it.
        self.outcome = outcome
        self._runs: Optional[pa.Table] = None

    def __repr__(self) -> str:
        return f"Campaign({str(self.path)!r}, {self.manifest.get('runs')} runs)"

    @property
    def name(self) -> str:
        return str(self.manifest.get("spec_name", self.path.name))

    @property
    def complete(self) -> bool:
        """Every part of every point is there."""
        return self.done_runs() == int(self.manifest["runs"]) * len(self._points())

    def _points(self) -> List[Tuple[Optional[float], Path]]:
        """Each sweep point and its folder (one ``(None, path)`` without a sweep)."""
        return [(p, Path(d)) for p, d in _native.points(os.fspath(self.path))]

    def done_runs(self) -> int:
        """Runs whose parts are in the folder (verified)."""
        return sum(t.num_rows for _, t in self._tables(partial=True))

    def _tables(self, partial: bool) -> List[Tuple[Optional[float], pa.Table]]:
        return [(p, _table(c)) for p, c in _native.runs(os.fspath(self.path), partial)]

    def read_runs(self, partial: bool = False) -> pa.Table:
        """The runs, one row per run in run order (a sweep's points one after another): every
        part verified against its record. Missing parts raise ValueError unless ``partial``."""
        tables = [t for _, t in self._tables(partial)]
        if len(tables) == 1:
            return tables[0]
        return pa.concat_tables([t.replace_schema_metadata(None) for t in tables])

    @property
    def runs(self) -> pa.Table:
        """All runs as a ``pyarrow.Table`` (the Parquet parts' columns), read once."""
        if self._runs is None:
            self._runs = self.read_runs()
        return self._runs

    def _summaries(self) -> List[Tuple[str, Dict[str, Any]]]:
        out = []
        for p, folder in self._points():
            f = folder / "summary.json"
            if not f.exists():
                raise ValueError(
                    f"{folder}: no summary.json yet (the campaign is not complete, or its "
                    f"report was not written): Campaign.report(partial=True) reports what is "
                    f"there"
                )
            label = "" if p is None else f"iyy_scale={p:g}/"
            out.append((label, json.loads(f.read_text())))
        return out

    @property
    def summary(self) -> Dict[str, Any]:
        """summary.json: the statistics and verdicts as flat keys (``perigee_km.mean``,
        ``verdict.perigee_miss.met``, ...); for a sweep, the sweep's summary."""
        f = self.path / "summary.json"
        if not f.exists():
            self._summaries()  # raises with the reason
        return json.loads(f.read_text())

    @property
    def verdict(self) -> Verdict:
        """Each requirement's verdict (report.md's verdict table)."""
        reqs: Dict[str, Requirement] = {}
        for label, s in self._summaries():
            reqs.update(_verdict_of(s, label))
        return Verdict(reqs)

    def rerun(
        self,
        run_id: int,
        history: bool = True,
        backend: str = "recorded",
        point: Optional[float] = None,
    ) -> Dict[str, Any]:
        """Fly run ``run_id`` again from what the folder records, as ``ascentmc rerun`` does.

        Returns a dict: ``"row"`` (the run's columns, flown now), ``"bit_for_bit"`` (every
        column equal to the recorded row), ``"differences"``, ``"engine"``; with ``history``,
        ``"history"``: the time history as a ``pyarrow.Table`` (the scalar path's flight of the
        same inputs, the columns of ``simulate(history=True)``). ``backend="cpu"`` flies it on
        the CPU's lane engine whatever flew the campaign. For an epsilon sweep, ``point`` is the
        sweep point's Iyy scale (the run's ``sweep_iyy_scale``).
        """
        folder = self.path
        if point is not None:
            folders = {p: d for p, d in self._points() if p is not None}
            if float(point) not in folders:
                raise ValueError(
                    f"point = {point!r}: the sweep points are {sorted(folders) or 'none'}"
                )
            folder = folders[float(point)]
        text, hist = _native.rerun(os.fspath(folder), int(run_id), backend, bool(history))
        out = json.loads(text)
        if hist is not None:
            out["history"] = _table(hist)
        return out

    def report(self, partial: bool = False) -> List[Path]:
        """Write the report again (as ``ascentmc report``); the files written."""
        _native.report(os.fspath(self.path), bool(partial))
        self._runs = None
        folders = [d for _, d in self._points()]
        if len(folders) > 1:
            folders.append(self.path)  # the sweep's own page across its points
        written = []
        for folder in folders:
            written += [folder / n for n in ("report.md", "report.html", "summary.json")]
            written += sorted(folder.glob("*.svg"))
        return [w for w in written if w.exists()]


def _spec_source(spec: Union[PathLike, str, Mapping[str, Any]]) -> Tuple[Optional[str], Optional[str], str]:
    """(path, text, origin) of a spec given as a path, TOML text or a dict."""
    if isinstance(spec, Mapping):
        return None, _native.spec_toml(json.dumps(spec)), "<dict>"
    if isinstance(spec, os.PathLike):
        return os.fspath(spec), None, os.fspath(spec)
    if isinstance(spec, str):
        if "\n" in spec or "=" in spec:
            return None, spec, "<string>"
        return spec, None, spec
    raise TypeError(f"spec: a path, TOML text or a dict, not {type(spec).__name__}")


def _progress_bar(enabled: bool):
    """A tqdm bar's update function where tqdm is installed and progress is asked; else None."""
    if not enabled:
        return None, None
    try:
        from tqdm.auto import tqdm
    except ImportError:
        return None, None
    bar = tqdm(total=0, unit="runs", desc="campaign", file=sys.stderr)

    def update(done: int, total: int) -> None:
        if total and bar.total != total:
            bar.total = total
            bar.refresh()
        if done > bar.n:
            bar.update(done - bar.n)

    return update, bar


def campaign(
    spec: Union[PathLike, str, Mapping[str, Any]],
    out: Optional[PathLike] = None,
    runs: Optional[int] = None,
    backend: str = "auto",
    resume: bool = False,
    progress: bool = True,
) -> Campaign:
    """Run a dispersion campaign, as ``ascentmc campaign`` does, and return its folder.

    ``spec`` is a spec file's path, a spec as TOML text, or a dict of the same keys (a relative
    ``vehicle = "..."`` is relative to the file's folder, or to the working directory for text
    and dicts). ``out`` defaults to results/<spec name>; ``runs`` overrides the spec's;
    ``backend`` is ``"auto"``, ``"gpu"`` or ``"cpu"``; ``resume`` finishes or extends a folder
    (a changed spec is refused, naming what changed). ``progress``: a tqdm bar where tqdm is
    installed, else the command line's lines on stderr.
    """
    path, text, origin = _spec_source(spec)
    update, bar = _progress_bar(progress)
    try:
        outcome = json.loads(
            _native.campaign(
                path,
                text,
                origin,
                _path(out),
                None if runs is None else int(runs),
                backend,
                bool(resume),
                bool(progress) and update is None,
                update,
            )
        )
    finally:
        if bar is not None:
            bar.close()
    return Campaign(outcome["out"], outcome)


@dataclass(frozen=True)
class Study:
    """An epsilon study's results (a spec with ``[study]``): ``table``, one row per point as a
    ``pyarrow.Table`` (study.parquet: eps, the Iyy scale, the success rate with its Wilson
    interval, alpha at staging, the propellant penalty, the orbit miss, the time at the gimbal
    limit, max |q|, max qbar |alpha|, the nominal closed loop and the two comparisons);
    ``fits``, each fitted quantity's order in epsilon (column -> {limit, limit_ci95, order,
    order_ci95, coefficient, next_coefficient, points, eps_range, rms_residual, at_bound}, or
    None where too few points have a value); ``breaking``, the first epsilon whose point fails
    a requirement with what fails there (None where none does); ``campaign``, the folder."""

    table: pa.Table
    fits: Dict[str, Optional[Dict[str, Any]]]
    breaking: Optional[Dict[str, Any]]
    campaign: Campaign


def study(
    spec: Union[PathLike, str, Mapping[str, Any]],
    out: Optional[PathLike] = None,
    runs: Optional[int] = None,
    backend: str = "auto",
    resume: bool = False,
    progress: bool = True,
) -> Study:
    """Run an epsilon study (a spec with ``[study]``), as ``ascentmc campaign`` does, and
    return its per-point table and fits (``Study``). The arguments are ``campaign``'s; a spec
    without ``[study]`` raises ValueError before anything is flown."""
    path, text, origin = _spec_source(spec)
    no_study = ValueError(
        f"{origin}: no [study] table: an epsilon study's spec gives "
        "[study] epsilon = { from = ..., to = ..., points = ... }"
    )
    source = text
    if source is None and Path(path).is_file():
        source = Path(path).read_text()
    keys = None if source is None else _native.spec_keys(source)
    if keys is not None and "study" not in json.loads(keys):
        raise no_study
    c = campaign(spec, out=out, runs=runs, backend=backend, resume=resume, progress=progress)
    if "study" not in c.manifest:
        raise no_study
    import pyarrow.parquet as pq

    summary = json.loads((c.path / "summary.json").read_text())
    return Study(
        table=pq.read_table(c.path / "study.parquet"),
        fits=summary["fits"],
        breaking=summary.get("breaking"),
        campaign=c,
    )


def open(path: PathLike) -> Campaign:  # noqa: A001 (the package's verb for a folder)
    """An existing campaign folder (ValueError where it holds no campaign)."""
    return Campaign(path)


@dataclass(frozen=True)
class Comparison:
    """What ``compare`` wrote: the folder (compare.md, compare.html, figures) and compare.md."""

    out: Path
    markdown: str

    def __str__(self) -> str:
        return self.markdown


def compare(
    a: Union[PathLike, Campaign], b: Union[PathLike, Campaign], out: Optional[PathLike] = None
) -> Comparison:
    """Compare two campaign folders (B - A with 95% intervals), as ``ascentmc compare`` does;
    ``out`` defaults to results/compare-A-vs-B."""
    fa = a.path if isinstance(a, Campaign) else a
    fb = b.path if isinstance(b, Campaign) else b
    folder, md = _native.compare(os.fspath(fa), os.fspath(fb), _path(out))
    return Comparison(Path(folder), md)
