"""Type stubs of the ascentmc package (the implementation and its docstrings: __init__.py)."""

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Dict, List, Mapping, Optional, Tuple, Union

import pyarrow as pa

PathLike = Union[str, os.PathLike[str]]

__version__: str

def reference(
    vehicle: Optional[PathLike] = ...,
    variant: str = ...,
    *,
    dt: Optional[float] = ...,
    arcs1: Optional[int] = ...,
    arcs2: Optional[int] = ...,
    iyy_scale: float = ...,
) -> Tuple[Dict[str, Any], pa.Table, pa.Table]: ...
def inputs() -> List[Tuple[str, str, str]]: ...
def simulate(
    *,
    history: bool = ...,
    vehicle: Optional[PathLike] = ...,
    gains_iyy_scale: float = ...,
    alpha_constraint: bool = ...,
    pitch_rate_reference: bool = ...,
    no_outer_loop: bool = ...,
    unlimited_attitude: bool = ...,
    alpha_switch_fraction: Optional[float] = ...,
    dt: Optional[float] = ...,
    step_mode: str = ...,
    max_steps: Optional[int] = ...,
    gimbal_limit_deg: Union[float, str, None] = ...,
    variant: str = ...,
    **inputs: float,
) -> Dict[str, Any]: ...
@dataclass(frozen=True)
class Requirement:
    name: str
    verdict: str
    met: bool
    failures: int
    allowed_failures: Optional[int]
    bound: Optional[float]
    margin: Optional[float]
    runs_needed_without_failure: Optional[int]

class Verdict:
    requirements: Dict[str, Requirement]
    def __init__(self, requirements: Mapping[str, Requirement]) -> None: ...
    @property
    def met(self) -> bool: ...
    def __bool__(self) -> bool: ...
    def __getitem__(self, name: str) -> Requirement: ...

class Campaign:
    path: Path
    manifest: Dict[str, Any]
    outcome: Optional[Dict[str, Any]]
    def __init__(self, path: PathLike, outcome: Optional[Dict[str, Any]] = ...) -> None: ...
    @property
    def name(self) -> str: ...
    @property
    def complete(self) -> bool: ...
    def done_runs(self) -> int: ...
    def read_runs(self, partial: bool = ...) -> pa.Table: ...
    @property
    def runs(self) -> pa.Table: ...
    @property
    def summary(self) -> Dict[str, Any]: ...
    @property
    def verdict(self) -> Verdict: ...
    def rerun(
        self,
        run_id: int,
        history: bool = ...,
        backend: str = ...,
        point: Optional[float] = ...,
    ) -> Dict[str, Any]: ...
    def report(self, partial: bool = ...) -> List[Path]: ...

def campaign(
    spec: Union[PathLike, str, Mapping[str, Any]],
    out: Optional[PathLike] = ...,
    runs: Optional[int] = ...,
    backend: str = ...,
    resume: bool = ...,
    progress: bool = ...,
) -> Campaign: ...
@dataclass(frozen=True)
class Study:
    table: pa.Table
    fits: Dict[str, Optional[Dict[str, Any]]]
    breaking: Optional[Dict[str, Any]]
    campaign: Campaign

def study(
    spec: Union[PathLike, str, Mapping[str, Any]],
    out: Optional[PathLike] = ...,
    runs: Optional[int] = ...,
    backend: str = ...,
    resume: bool = ...,
    progress: bool = ...,
) -> Study: ...
def open(path: PathLike) -> Campaign: ...
@dataclass(frozen=True)
class Comparison:
    out: Path
    markdown: str

def compare(
    a: Union[PathLike, Campaign], b: Union[PathLike, Campaign], out: Optional[PathLike] = ...
) -> Comparison: ...
