"""saltation: sediment grains saltating (hopping) along a river bed in a log-law flow, one grain
or many, colliding with the bed and with each other, after Lee, You & Lin (2002),
*Continuous Saltating Process of Multiple Sediment Particles*, J. Hydraul. Eng. 128(4).

The library itself (Rust), not a wrapper of the command line: the same scenes, the same
numbers, the same bytes. All units SI (m, s, kg, m/s) unless a name says otherwise.

>>> import saltation
>>> scene = saltation.Scene.from_toml("scenes/C-3.toml").with_({"duration": 3.0})
>>> r = saltation.run(scene, seed=2)
>>> r.summary["stats"]["sh_over_d"]["mean"]      # mean saltation height / D  # doctest: +SKIP
>>> r.hops                                       # a pandas DataFrame, one row per hop

- :class:`Scene`: a scene (TOML), :meth:`Scene.with_` sets dotted keys;
- :func:`run` -> :class:`Run` (``summary``, ``hops``, ``collisions``, ``trajectories``);
- :func:`numbers`, :func:`reproduce`, :func:`calibrate`, :func:`sweep`, :func:`merge`: the
  command line's ``numbers``, ``reproduce``, ``calibrate``, ``sweep`` and ``merge``.

Errors are :class:`SaltationError` and its subclasses :class:`SceneError` (``.field``,
``.value``, ``.allowed``), :class:`ArgumentError`, :class:`IntegrationError`,
:class:`RunawayError`, :class:`OutputError`. Long calls release the GIL; Ctrl-C stops a run
within a fraction of a second, raises ``KeyboardInterrupt`` and leaves no output.
"""

from __future__ import annotations

import json
import numbers as _numbers
import os
import re
import tempfile
import warnings
from pathlib import Path
from typing import Any, Dict, Iterable, Mapping, Optional, Sequence, Union

import numpy as np

from . import _native
from ._errors import (
    ArgumentError,
    IntegrationError,
    OutputError,
    RunawayError,
    SaltationError,
    SceneError,
)

__version__: str = _native.__version__

__all__ = [
    "Scene",
    "Run",
    "run",
    "numbers",
    "reproduce",
    "calibrate",
    "sweep",
    "merge",
    "TEMPLATE",
    "DATAFRAMES",
    "SaltationError",
    "SceneError",
    "ArgumentError",
    "IntegrationError",
    "RunawayError",
    "OutputError",
]

#: The commented default scene (``saltation scene --template``): every option with its unit,
#: default and source.
TEMPLATE: str = _native.template()

#: Tables are pandas DataFrames when this is true and pandas imports; otherwise dicts of numpy
#: arrays. Set it to ``False`` to get the dicts even with pandas installed.
DATAFRAMES: bool = True

PathLike = Union[str, "os.PathLike[str]"]

# The columns of each table when it has no rows (the CSV file is then empty); checked against
# the columns of a run by tests/test_run.py.
_COLUMNS: Dict[str, Sequence[str]] = {
    "hops": (
        "particle", "hop", "t_takeoff", "t_impact", "duration", "x_takeoff", "x_impact",
        "sl", "sh", "sv", "u_takeoff", "w_takeoff", "u_impact", "w_impact",
        "takeoff_angle_deg", "impact_angle_deg", "relaunched", "cut", "pair_collisions",
        "surface_hits", "counted",
    ),
    "collisions": (
        "t", "a", "b", "m_a", "m_b", "ua_before", "wa_before", "ub_before", "wb_before",
        "ua_after", "wa_after", "ub_after", "wb_after", "phi", "Phi", "beta", "ke_before",
        "ke_after",
    ),
    "trajectories": ("particle", "t", "x", "z", "u", "w"),
}


def _looks_like_text(s: str) -> bool:
    return "\n" in s or "=" in s or "[" in s or not s.strip()


class Scene:
    """A scene: what to simulate, as a TOML document (the schema of ``saltation run``; every key
    is listed, with unit, default and source, in :data:`TEMPLATE`). Immutable: :meth:`with_`
    returns a new scene. Every scene is validated when it is made, so a bad one raises
    :class:`SceneError` naming the field at once.
    """

    __slots__ = ("_toml",)

    def __init__(self, _toml: str) -> None:
        # Use Scene.from_toml or Scene.template.
        self._toml = _toml

    @classmethod
    def from_toml(cls, path_or_text: Union[PathLike, str]) -> "Scene":
        """A scene from a TOML file (a path: ``str`` or ``pathlib.Path``) or from TOML text (a
        string holding a newline, ``=`` or ``[``; an empty string is the default scene).
        Raises :class:`SceneError` for a bad scene, ``FileNotFoundError`` for a missing file.
        A relative ``grains.release.file`` (a CSV list of grains) is read from the scene file's
        directory when a path is given, else from the working directory."""
        if isinstance(path_or_text, str) and _looks_like_text(path_or_text):
            return cls(_native.scene_normalize(path_or_text))
        path = Path(os.fspath(path_or_text))
        text = path.read_text(encoding="utf-8")
        return cls(_native.scene_normalize(text, str(path.parent)))

    @classmethod
    def template(cls) -> "Scene":
        """The default scene (:data:`TEMPLATE`): the paper's run C-3 for one grain, 10 s,
        Dopri5 at rtol 1e-6."""
        return cls(_native.scene_normalize(TEMPLATE))

    def with_(self, keys: Optional[Mapping[str, Any]] = None, /, **more: Any) -> "Scene":
        """This scene with dotted keys set, as a sweep's axes set them:
        ``scene.with_({"grains.diameter": 0.004, "flow.shear_velocity": 0.05})`` or
        ``scene.with_(duration=3.0)``. A key may set a whole section (``{"collision": {}}``
        switches grain–grain collisions off) and ``t_star`` sets u* = u*c √(1 + T*) from the
        grain's own critical shear velocity. Values in SI units. Raises :class:`SceneError`
        naming the field for a bad value (nothing is changed)."""
        if keys is not None and not isinstance(keys, Mapping):
            raise TypeError("with_ takes a mapping of dotted keys to values (or keyword "
                            f"arguments), not {type(keys).__name__}")
        items = [(k, _plain(v)) for k, v in list((keys or {}).items()) + list(more.items())]
        for k, v in items:
            if not isinstance(k, str):
                raise TypeError(f"scene keys are dotted strings, not {type(k).__name__}")
            try:
                _scene_ints(k, v)
            except SceneError as e:
                # An integer key's own range, if it has one: what the scene says of -1 there
                # (trial 14: `collision.max_collisions = 2**64` was told TOML's range).
                if isinstance(v, int) and e.field == k:
                    try:
                        _native.scene_with(self._toml, [(k, -1)])
                    except SceneError as probe:
                        if probe.field == k and probe.allowed:
                            # The range without the probe's own value (trial 16: "(invalid
                            # value: integer `-1`, expected usize)" named a value not given).
                            allowed = re.sub(r"\s*\(invalid [^)]*\)$", "", probe.allowed)
                            raise SceneError(f"scene field `{k}` = {v}: {allowed}", k,
                                             str(v), allowed) from None
                raise
        return Scene(_native.scene_with(self._toml, items))

    def to_toml(self) -> str:
        """The scene as TOML text, as written (defaults not filled in): ``saltation run`` of
        this text runs this scene."""
        return self._toml

    def filled(self) -> "Scene":
        """The scene with every applicable default written out (what ``summary.json`` echoes
        as its ``scene``)."""
        return Scene(_native.scene_filled(self._toml))

    def numbers(self) -> Dict[str, Any]:
        """The scene's dimensionless numbers (``summary.json``'s ``numbers``): ``d_star``,
        ``theta``, ``t_star``, ``re_star``, ``critical_shear_velocity`` (m/s) and its source,
        ``shear_velocity`` (m/s), ``z0`` (m), ``settling_velocity`` (m/s), …"""
        return json.loads(_native.scene_numbers(self._toml))

    def write(self, path: PathLike) -> None:
        """Writes :meth:`to_toml` to ``path``. Raises :class:`OutputError` if it cannot be
        written (a directory, a missing folder, a path under a file)."""
        try:
            Path(os.fspath(path)).write_text(self._toml, encoding="utf-8")
        except OSError as e:
            raise OutputError(f"{os.fspath(path)}: cannot write the scene: {e.strerror or e}") \
                from e

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Scene) and other._toml == self._toml

    def __hash__(self) -> int:
        return hash(self._toml)

    def __repr__(self) -> str:
        return f"Scene.from_toml({self._toml!r})"


def _pandas() -> Any:
    if not DATAFRAMES:
        return None
    try:
        import pandas
    except ImportError:
        return None
    return pandas


# The integer and flag columns of the tables (every other column is a number, float64): an
# empty table's columns get these dtypes, as a table with rows has them (trial 17: a run with no
# hop had every column int64, read from the header alone, and the README's
# `hops[hops.counted]` then selected columns, raising KeyError).
_INTEGERS = frozenset({"particle", "hop", "pair_collisions", "surface_hits", "a", "b"})
_FLAGS = frozenset({"relaunched", "cut", "counted"})


def _empty(column: str) -> Any:
    if column in _FLAGS:
        return np.empty(0, dtype=np.bool_)
    return np.empty(0, dtype=np.int64 if column in _INTEGERS else np.float64)


def _table(name: str, cols: Sequence[Any]) -> Any:
    data: Dict[str, Any] = {}
    if cols:
        for c, v in cols:
            if len(v) == 0:
                data[c] = _empty(c)
            else:
                data[c] = v if isinstance(v, np.ndarray) else np.asarray(v, dtype=object)
    else:
        data = {c: _empty(c) for c in _COLUMNS[name]}
    pd = _pandas()
    return pd.DataFrame(data) if pd is not None else data


class Run:
    """One run of a scene (:func:`run`).

    - ``summary``: ``summary.json`` as a dict: the filled-in scene, seed, integrator,
      ``numbers``, ``stats`` (``sh_over_d``, ``sl_over_d``, ``sv_over_ustar``: each ``mean``,
      ``std``, ``median``, ``p95``, ``max``, ``n``), ``stats_physical`` (m, m, m/s, s),
      ``counters`` (``hops``, ``rhs_evals``, ``wall_seconds``, …) and, with collisions,
      ``collisions`` (``count``, …, ``lasting_contacts``, ``hops_in_lasting_contacts`` and
      ``lasting_contact_list``: pairs that met 100 times in a row, whose grains' hops in
      that time are not counted; docs/model.md §5.2);
    - ``hops``: one row per hop (``hops.csv``: ``particle``, ``hop``, ``t_takeoff`` (s),
      ``sl``, ``sh`` (m), ``sv`` (m/s), …, ``counted``);
    - ``collisions``: one row per grain–grain collision (``collisions.csv``), or ``None`` when
      the scene has no collision model;
    - ``trajectories``: samples every ``output.dt_out`` s (``trajectories.csv``: ``particle``,
      ``t``, ``x``, ``z`` (m), ``u``, ``w`` (m/s)), or ``None`` unless the scene sets
      ``output.trajectories = true``.

    Tables are pandas DataFrames when pandas is installed (and :data:`DATAFRAMES` is true),
    otherwise dicts of numpy arrays; their columns and values are those of the CSV files.
    """

    __slots__ = ("scene", "seed", "summary", "hops", "collisions", "trajectories")

    def __init__(self, scene: Scene, summary: Dict[str, Any], tables: Dict[str, Any]) -> None:
        self.scene = scene
        self.summary = summary
        self.seed: int = summary["seed"]
        self.hops = tables.get("hops")
        self.collisions = tables.get("collisions")
        self.trajectories = tables.get("trajectories")

    @property
    def wall_seconds(self) -> float:
        """Wall time of the simulation (s): the only value that differs between two runs of the
        same scene and seed."""
        return float(self.summary["counters"]["wall_seconds"])

    def __repr__(self) -> str:
        c = self.summary["counters"]
        return (
            f"<saltation.Run seed={self.seed} hops={c['hops']} "
            f"counted={c['hops_counted']} wall_seconds={c['wall_seconds']:.3f}>"
        )


def run(scene: Union[Scene, PathLike, str], seed: Optional[int] = None,
        out: Optional[PathLike] = None) -> Run:
    """Runs a scene (a :class:`Scene`, or a path or TOML text for :meth:`Scene.from_toml`):
    ``saltation run SCENE [--seed N] [--out DIR]``. ``seed`` overrides the scene's. With
    ``out``, also writes the command's files (``summary.json``, ``hops.csv``, …) into that
    directory as one set (missing, empty or holding only those files; anything else is refused
    with :class:`OutputError` before the run starts).

    The simulation runs with the GIL released; Ctrl-C stops it within a fraction of a second,
    raises ``KeyboardInterrupt`` and leaves ``out`` as it was. Raises :class:`SceneError`,
    :class:`IntegrationError`, :class:`RunawayError`."""
    if not isinstance(scene, Scene):
        scene = Scene.from_toml(scene)
    _uint("seed", seed, optional=True)
    summary, tables = _native.run(scene.to_toml(), seed,
                                  None if out is None else os.fspath(out))
    return Run(scene, json.loads(summary), {name: _table(name, cols) for name, cols in tables})


def numbers(diameter: float, density: float, shear_velocity: Optional[float] = None,
            critical_shear_velocity: Optional[float] = None,
            flume_width: Optional[float] = None, depth: Optional[float] = None,
            slope: Optional[float] = None) -> Dict[str, Any]:
    """The dimensionless numbers of a grain in a flow (``saltation numbers``; van Rijn 1984,
    water at 20 °C): ``d_star``, ``theta``, ``theta_c`` (the Shields number of the u*c used,
    so ``t_star = theta/theta_c − 1``), ``theta_c_van_rijn``, ``critical_shear_velocity`` (m/s)
    and its ``critical_shear_velocity_source`` (``given`` or ``van_rijn_1984``), ``t_star``,
    ``settling_velocity`` (m/s, Clift–Gauvin drag), ``shear_velocity`` (m/s).

    ``diameter`` D (m), ``density`` ρs (kg/m³); u* from ``shear_velocity`` (m/s) or from the
    flume (``flume_width`` B (m), ``depth`` H (m) and ``slope`` S0 together:
    u* = √(g R_h S0)); without u*, ``theta`` and ``t_star`` are ``None``.
    ``critical_shear_velocity`` (m/s) defaults to van Rijn's Shields curve. Raises
    :class:`ArgumentError` naming the argument."""
    return json.loads(_native.numbers(_num("diameter", diameter), _num("density", density),
                                      _opt(shear_velocity, "shear_velocity"),
                                      _opt(critical_shear_velocity, "critical_shear_velocity"),
                                      _opt(flume_width, "flume_width"), _opt(depth, "depth"),
                                      _opt(slope, "slope")))


def _num(name: str, x: Any) -> float:
    """``x`` as a number argument: :class:`ArgumentError` naming it otherwise (trial 14:
    ``shear_velocity="x"`` raised a bare ``ValueError`` from ``float``)."""
    # A bool is refused as itself (trial 18: it was echoed as None), not taken as 0 or 1.
    try:
        if isinstance(x, (bool, np.bool_)):
            raise TypeError
        return float(x)
    except (TypeError, ValueError):
        raise ArgumentError(f"{name} = {x!r}: must be a number", name, repr(x),
                            "must be a number") from None


def _opt(x: Optional[float], name: str = "value") -> Optional[float]:
    return None if x is None else _num(name, x)


def _plain(value: Any) -> Any:
    """``value`` with numpy's scalars made Python's own, in nested mappings and sequences too:
    ``np.int64(2)`` an ``int``, ``np.bool_`` a ``bool``, other real scalars (``np.float64``
    too, a ``float`` subclass echoed as its repr) ``float`` (trial 15:
    ``with_({"grains.count": np.int64(2)})`` reached the scene as 2.0 and was refused)."""
    if type(value) in (bool, int, float, str) or value is None:
        return value
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, _numbers.Integral):
        return int(value)
    if isinstance(value, _numbers.Real):
        return float(value)
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        # (A 0-d array is its scalar: trial 16, `np.array(0.2)` was "not iterable".)
        return _plain(value.tolist())
    return value


def _uint(name: str, value: Any, optional: bool = False, lo: int = 0,
          hi: Optional[int] = None) -> Any:
    """``value`` checked as an unsigned 64-bit integer argument, in ``[lo, hi]`` when a range
    is given: :class:`ArgumentError` naming it otherwise (a negative or too large int reached
    the native layer as a bare ``OverflowError``: trial 10; trial 14: an argument with its own
    range is refused naming that range, not the type's)."""
    if optional and value is None:
        return None
    # numpy's integers are integers (trial 15: `seed=np.int64(5)`, as a loop over
    # `np.arange` gives it, was refused as "must be an integer").
    if isinstance(value, _numbers.Integral) and not isinstance(value, (bool, np.bool_)):
        value = int(value)
    allowed = "must be an integer in [0, 2^64)" if hi is None else f"must be in [{lo}, {hi}]"
    top = 2**64 - 1 if hi is None else hi
    if not isinstance(value, int) or isinstance(value, bool) or not lo <= value <= top:
        raise ArgumentError(f"{name} = {value!r}: {allowed}", name, repr(value), allowed)
    return value


def _scene_ints(key: str, value: Any) -> None:
    """A scene value's integers (nested in tables and arrays too) within TOML's 64-bit
    range, else :class:`SceneError` naming the key (trial 10: ``2**70`` raised a bare
    ``OverflowError``)."""
    if isinstance(value, bool):
        return
    if isinstance(value, int):
        # The seed is a 64-bit unsigned integer, which the scene's TOML takes whole (trial 13:
        # `with_(seed=2**63)` was refused though `seed = 18446744073709551615` parses).
        if key == "seed":
            if not 0 <= value < 2**64:
                raise SceneError(f"scene field `seed` = {value}: must be an integer in "
                                 "[0, 18446744073709551615]", "seed", str(value),
                                 "must be an integer in [0, 18446744073709551615]")
            return
        if not -2**63 <= value < 2**63:
            raise SceneError(f"scene field `{key}` = {value}: an integer must be in "
                             "[-2^63, 2^63) (TOML's integers)", key, str(value),
                             "must be an integer in [-2^63, 2^63)")
    elif isinstance(value, Mapping):
        for k, v in value.items():
            _scene_ints(f"{key}.{k}", v)
    elif isinstance(value, (list, tuple)):
        for v in value:
            _scene_ints(key, v)


def reproduce(out: Optional[PathLike] = None, quick: bool = False, seed: int = 1,
              seeds: int = 6, beta_max: Optional[float] = None,
              preset: Optional[str] = None) -> Dict[str, Any]:
    """Reproduces the paper (``saltation reproduce``): 30 conditions (8 with ``quick``), each
    the paper's 30-grain scene with collisions on and off, over ``seeds`` seeds from ``seed``;
    the fits of Eqs. 15–16 with bootstrap intervals. Returns ``report.json`` as a dict. With
    ``out``, writes ``fig11.png``, ``fig12.png``, ``fig13.png``, ``fig_published.png``,
    ``report.json`` and ``report.md`` there (replacing only those six); without, writes
    nothing. ``beta_max`` caps β (``None`` or ``inf``: the paper's uncapped lognormal).
    ``preset`` runs a named reading of the paper's text instead of the default model (the
    readings of ``saltation study readings``, ``docs/model.md`` §5.4).

    Seconds of work; Ctrl-C takes effect when it ends (then ``KeyboardInterrupt``, and
    ``out`` is left as it was)."""
    _uint("seed", seed)
    _uint("seeds", seeds, lo=1, hi=1000)
    if seed + seeds - 1 >= 2**64:
        # As the CLI refuses it: seeds past 2^64 - 1 would wrap round to 0, 1, … and repeat
        # other seeds' runs (trial 13).
        last = 2**64 - seeds
        raise ArgumentError(f"seed = {seed} with seeds = {seeds}: the last seed would pass "
                            f"2^64 - 1; seed must be at most {last}", "seed", str(seed),
                            f"must be at most {last} with seeds = {seeds}")
    if out is None:
        with tempfile.TemporaryDirectory(prefix="saltation-reproduce-") as d:
            return json.loads(_native.reproduce(os.path.join(d, "out"), seed, quick,
                                                _opt(beta_max, "beta_max"), seeds, preset))
    return json.loads(_native.reproduce(os.fspath(out), seed, quick, _opt(beta_max, "beta_max"), seeds,
                                        preset))


def calibrate(path_or_dataframe: Any, out: Optional[PathLike] = None, k_threshold: float = 0.5,
              method: str = "corrected", noise: Optional[float] = None,
              resamples: int = 1000, seed: int = 1) -> Dict[str, Any]:
    """Calibrates the collision law from measured collisions (``saltation calibrate --json``;
    the paper's Eqs. 4–10, corrected for measurement noise). ``path_or_dataframe``: a CSV file
    or a pandas DataFrame with its columns (``id, dt, m, d, rho_s, rho_f, xa, za, xb, zb, uai,
    wai, ubi, wbi, uaf, waf, ubf, wbf``; SI; ``docs/model.md`` §8).

    Returns the command's JSON as a dict: ``n_rows``, ``n_kept``, ``noise`` (``sigma``, the
    velocity noise as a fraction), ``beta`` (the noise-corrected lognormal: ``mu_ln``,
    ``sigma_ln``, standard errors, 95 % bootstrap intervals), ``beta_naive``, ``angle`` (χ²
    test of F(φ) = sin²φ). With ``out``, writes the command's files there. ``method`` is
    ``"corrected"`` or ``"naive"``; ``noise`` a known noise (fraction, in [0, 0.5]);
    ``resamples`` of the bootstrap (0: none). Rows that cannot be used are reported as
    warnings by line number."""
    resamples = _plain(resamples)
    if not isinstance(resamples, int) or isinstance(resamples, bool) \
            or not (resamples == 0 or 100 <= resamples <= 100_000):
        allowed = "must be 0 (no intervals) or in [100, 100000]"
        raise ArgumentError(f"resamples = {resamples!r}: {allowed}", "resamples",
                            repr(resamples), allowed)
    _uint("seed", seed)
    if hasattr(path_or_dataframe, "to_csv") and not hasattr(path_or_dataframe, "columns"):
        # A Series (`calibrate(df["xa"])`, a slip) is neither a table nor a path (trial 18:
        # it raised AttributeError from inside the wrapper).
        raise TypeError(f"calibrate: expected a path or a DataFrame, got a "
                        f"{type(path_or_dataframe).__name__} (a single column?)")
    if hasattr(path_or_dataframe, "to_csv"):
        frame = path_or_dataframe
        if "id" in frame.columns and frame["id"].dtype.kind == "f":
            # A NaN in `id` makes pandas hold the column as floats, written `0.0`, which the
            # reader refuses as not a whole number in every row (trial 14): written as the
            # integers they are, the NaN row alone is refused.
            ids = frame["id"]
            if ((ids.dropna() % 1) == 0).all():
                frame = frame.copy()
                frame["id"] = ids.astype("Int64")
        with tempfile.TemporaryDirectory(prefix="saltation-calibrate-") as d:
            p = os.path.join(d, "measurements.csv")
            frame.to_csv(p, index=False)
            # A DataFrame has rows, not lines: line L of the CSV written from it (its header
            # line 1) is the row of label `index[L - 2]` (trial 10: the warning said "line 7"
            # for the row labelled 5).
            index = list(path_or_dataframe.index)

            def where(line: int) -> str:
                k = line - 2
                return f"row {index[k]!r}" if 0 <= k < len(index) else f"line {line}"
            # A DataFrame's missing value (NaN) is written as an empty cell, which the reader
            # takes as absent (the optional `m`) or refuses as "``": said as the NaN it was
            # (trial 13).
            def reason(r: str) -> str:
                return r.replace("= `` is not", "= NaN (a missing value) is not")
            try:
                return _calibrate(p, "the DataFrame", out, k_threshold, method, noise,
                                  resamples, seed, where, reason)
            except SaltationError as e:
                # The refusal of the whole frame, in the frame's terms: not the temporary
                # file's path and lines (trial 14).
                msg = reason(str(e).replace(p, "the DataFrame"))
                msg = re.sub(r"\bline (\d+)", lambda m: where(int(m.group(1))), msg)
                raise type(e)(msg) from None
    p = os.fspath(path_or_dataframe)
    return _calibrate(p, p, out, k_threshold, method, noise, resamples, seed,
                      lambda line: f"line {line}", lambda r: r)


def _calibrate(path: str, name: str, out: Optional[PathLike], k_threshold: float, method: str,
               noise: Optional[float], resamples: int, seed: int,
               where: Any, reason_of: Any) -> Dict[str, Any]:
    text, bad = _native.calibrate(path, None if out is None else os.fspath(out),
                                  _num("k_threshold", k_threshold), method, _opt(noise, "noise"),
                                  resamples, seed)
    for line, reason in bad:
        warnings.warn(f"{name}: {where(line)}: {reason_of(reason)} (row not used)",
                      stacklevel=3)
    return json.loads(text)


def sweep(file: PathLike, out: PathLike, shard: Optional[str] = None,
          threads: Optional[int] = None) -> Dict[str, Any]:
    """Runs a sweep file (``saltation sweep FILE --out DIR``): a base scene over dotted scene
    keys, each point with several seeds; every run written into ``out/runs/<id>/``. A run
    already there is skipped (a sweep resumes). ``shard`` ``"K/N"`` runs the runs whose index
    is K mod N; ``threads`` the worker threads (default one per core). Returns the report
    (``runs``, ``skipped``, ``done``, ``failed``). Ctrl-C stops it (``KeyboardInterrupt``);
    the runs completed are kept."""
    _uint("threads", threads, optional=True)
    return json.loads(_native.sweep(os.fspath(file), os.fspath(out), shard, threads))


def merge(dir: PathLike, fit: Iterable[str] = (), resamples: Optional[int] = None,
          bootstrap_seed: Optional[int] = None) -> Dict[str, Any]:
    """Merges a sweep's directory (``saltation merge DIR [--fit STAT]...``): writes
    ``runs.csv``, ``points.csv`` (means over seeds with 95 % bootstrap intervals) and, with
    ``fit`` (e.g. ``["stats.sh_over_d.mean"]``), ``fits.json`` (STAT = a D*^b T*^c). Returns
    what was merged (``runs``, ``failed``, ``points``, ``fits``)."""
    _uint("resamples", resamples, optional=True)
    _uint("bootstrap_seed", bootstrap_seed, optional=True)
    # One statistic given as a string is that statistic, not its letters (trial 14).
    fits = [fit] if isinstance(fit, str) else list(fit)
    return json.loads(_native.merge(os.fspath(dir), fits, resamples, bootstrap_seed))
