"""Type stubs of the extension module (python/src/lib.rs); the public API is ascentmc."""

from typing import Any, Callable, List, Optional, Tuple

def build_info() -> Tuple[str, str, str]: ...
def reference(
    vehicle: Optional[str],
    variant: str,
    dt: Optional[float],
    arcs1: Optional[int],
    arcs2: Optional[int],
    iyy_scale: float,
) -> Tuple[str, Any, Any]: ...
def spec_keys(text: str) -> Optional[str]: ...
def input_names() -> List[Tuple[str, str, str]]: ...
def simulate(
    inputs: List[Tuple[str, float]],
    vehicle: Optional[str],
    gains_iyy_scale: float,
    alpha_constraint: bool,
    pitch_rate_reference: bool,
    no_outer_loop: bool,
    unlimited_attitude: bool,
    alpha_switch_fraction: Optional[float],
    dt: Optional[float],
    step_mode: str,
    max_steps: Optional[int],
    gimbal_limit_deg: Optional[str],
    variant: str,
    history: bool,
) -> Tuple[str, Optional[Any]]: ...
def spec_toml(json: str) -> str: ...
def campaign(
    path: Optional[str],
    text: Optional[str],
    origin: str,
    out: Optional[str],
    runs: Optional[int],
    backend: str,
    resume: bool,
    lines: bool,
    on_progress: Optional[Callable[[int, int], None]],
) -> str: ...
def manifest(dir: str) -> str: ...
def points(dir: str) -> List[Tuple[Optional[float], str]]: ...
def runs(dir: str, partial: bool) -> List[Tuple[Optional[float], Any]]: ...
def rerun(dir: str, run_id: int, backend: str, history: bool) -> Tuple[str, Optional[Any]]: ...
def report(dir: str, partial: bool) -> None: ...
def compare(a: str, b: str, out: Optional[str]) -> Tuple[str, str]: ...
