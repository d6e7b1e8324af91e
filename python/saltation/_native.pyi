"""Type stubs of the extension module ``saltation._native`` (Rust, PyO3). Use the package
``saltation``, which wraps it; these functions take and return TOML and JSON text."""

from typing import Any, List, Optional, Sequence, Tuple

__version__: str

def scene_normalize(text: str, base_dir: Optional[str] = None) -> str:
    """The scene in ``text`` parsed and validated, as TOML. Raises ``SceneError``."""

def scene_filled(text: str) -> str:
    """The scene with every default filled in, as TOML."""

def scene_with(text: str, items: Sequence[Tuple[str, Any]]) -> str:
    """The scene with dotted keys set, validated, as TOML."""

def scene_numbers(text: str) -> str:
    """The scene's dimensionless numbers as JSON."""

def template() -> str:
    """The commented default scene."""

def run(
    text: str, seed: Optional[int] = None, out: Optional[str] = None
) -> Tuple[str, List[Tuple[str, List[Tuple[str, Any]]]]]:
    """Runs a scene: ``(summary.json text, [(table, [(column, numpy array or list)])])``."""

def numbers(
    diameter: float,
    density: float,
    shear_velocity: Optional[float] = None,
    critical_shear_velocity: Optional[float] = None,
    flume_width: Optional[float] = None,
    depth: Optional[float] = None,
    slope: Optional[float] = None,
) -> str:
    """``saltation numbers`` as JSON text."""

def calibrate(
    path: str,
    out: Optional[str] = None,
    k_threshold: float = 0.5,
    method: str = "corrected",
    noise: Optional[float] = None,
    resamples: int = 1000,
    seed: int = 1,
) -> Tuple[str, List[Tuple[int, str]]]:
    """``saltation calibrate --json``: (JSON text, [(line, reason) of rows not used])."""

def reproduce(
    out: str, seed: int = 1, quick: bool = False, beta_max: Optional[float] = None, seeds: int = 6,
    preset: Optional[str] = None,
) -> str:
    """``saltation reproduce --out OUT [--preset NAME]``: report.json's text."""

def sweep(file: str, out: str, shard: Optional[str] = None, threads: Optional[int] = None) -> str:
    """``saltation sweep FILE --out OUT``: the report as JSON text."""

def merge(
    dir: str, fit: Sequence[str] = ..., resamples: Optional[int] = None, bootstrap_seed: Optional[int] = None
) -> str:
    """``saltation merge DIR``: what was merged, as JSON text."""
