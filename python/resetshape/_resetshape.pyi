"""Type stubs of the extension module ``resetshape._resetshape`` (the Rust side).

Use the Python API of ``resetshape`` instead; these functions take the configuration as
TOML text, its origin (for messages) and the folder relative paths resolve against, and
return what the CLI writes (JSON text, CSV text, f64 arrays as little-endian bytes).
"""

from typing import Any, Callable, List, Optional, Tuple

__version__: str

_Progress = Optional[Callable[[str, int, int], Any]]
_Block = Tuple[str, Optional[List[float]], Optional[List[float]]]
_Matrix = List[List[float]]

def defaults() -> str: ...
def example_toml(name: str) -> str: ...
def validate(toml: str, origin: str, base_dir: str) -> None: ...
def toml_to_json(toml: str, origin: str) -> str: ...
def json_to_toml(json: str, origin: str) -> str: ...
def blocks(toml: str, origin: str, base_dir: str) -> Tuple[List[_Block], List[_Block]]: ...
def cglp_parts(
    fr_hz: float, ff_hz: float, gamma: float, alpha: float
) -> Tuple[
    Tuple[_Matrix, List[float], List[float], float, _Matrix], Tuple[List[float], List[float]]
]: ...
def design(
    toml: str, origin: str, base_dir: str, tuned_comparison: bool, progress: _Progress = None
) -> Tuple[str, str]: ...
def simulate(
    toml: str, origin: str, base_dir: str, fs_hz: Optional[float] = None
) -> Tuple[str, str, List[Tuple[str, bytes, bytes, bytes, bytes, bytes, bytes, bytes]]]: ...
def analyze(
    toml: str,
    origin: str,
    base_dir: str,
    f_min_hz: Optional[float],
    f_max_hz: Optional[float],
    points: int,
    harmonics: int,
    samples_per_period: int,
    exact: bool,
) -> Tuple[List[Tuple[str, str]], float, float]: ...
def hosidf(
    element: str,
    fr_hz: float,
    gamma: float,
    zeta: float,
    harmonics: int,
    f_min_hz: float,
    f_max_hz: float,
    points: int,
) -> str: ...
def export(
    toml: str,
    origin: str,
    base_dir: str,
    out_dir: str,
    fs_hz: float,
    discretization: Optional[str],
    prewarp_hz: Optional[float],
    controller: str,
    formats: List[str],
    precision: str,
    prefix: str,
    reset_band: float,
    pm_tolerance_deg: float,
    progress: _Progress = None,
) -> Tuple[str, str, List[str]]: ...
def hysteresis_fit(loops_csv: str, model: str, out_model: Optional[str] = None) -> str: ...
def hysteresis_gain(
    model_json: str, amplitudes_v: List[float], offset_v: float, compensated: bool
) -> str: ...
def hysteresis_steps(
    model_json: str,
    toml: str,
    origin: str,
    base_dir: str,
    travels_v: List[float],
    compensated: bool,
) -> str: ...
def verify(
    model_json: str,
    toml: str,
    origin: str,
    base_dir: str,
    travels_v: Optional[List[float]] = None,
    compensated: bool = False,
    compensator: Optional[str] = None,
    sine_hz: Optional[float] = None,
    recommend: bool = True,
) -> str: ...
def _panic_for_tests() -> None: ...

class Designer:
    url: str
    running: bool
    def shutdown(self) -> None: ...

def serve(toml: str, origin: str, base_dir: str, port: int = 0) -> Designer: ...
