'''Trial 18 (18 Dec): a sediment-transport researcher checks the bindings' `numbers` against
closed forms and the command line, `calibrate` from DataFrames and CSV files of odd but valid
dialects (extra columns, a string index, text cells, a BOM, CRLF, quoted cells, blank lines)
against the command line's `--json`, and the bindings' errors for bad and wrong-typed
arguments. Each test says what was done, what was expected (and from which line) and what was
seen. Findings were ``skip(reason="trial 18: ...")`` (they failed that day); all were fixed
the same day (session 18) and their tests run. The other tests check what held up.

Findings:
- a float argument given a bool is refused naming the value `None`: `numbers(True, 1080)`
  raises `ArgumentError("diameter = None: must be a number")` with `.value` `'None'` (also
  `shear_velocity=True`, `density=False`, `calibrate(k_threshold=True)`, `noise=False`,
  `reproduce(beta_max=True)`), where an integer argument echoes what it got (`seed=True`:
  "seed = True: must be an integer in [0, 2^64)"); python/README.md:101-102 "Every error is a
  `saltation.SaltationError`, with the command line's one-line message", which names the value
  given;
- `numbers(0.006, 1080, shear_velocity=0.0429, critical_shear_velocity=0.0168)` returns
  `theta_c` 0.04163 (van Rijn's) beside `critical_shear_velocity` 0.0168 and `t_star` 5.52 of
  the given u*c: θc disagrees with them (the given u*c's θc is 0.0599; `Scene.numbers()` calls
  van Rijn's value `theta_c_van_rijn`);
- `calibrate(df["xa"])` (a Series) raises `AttributeError: 'Series' object has no attribute
  'columns'` from inside the wrapper, where a list or an ndarray gets a `TypeError`;
- `calibrate` of a DataFrame with a column twice (`wbf`, the second 999 on every row) returns
  the fit of the first column, silently (the CSV path does the same, `tests/trial18.rs`).
'''

import json
import math
import subprocess

import pytest

import saltation

from conftest import run_cli

np = pytest.importorskip("numpy")
pd = pytest.importorskip("pandas")


@pytest.fixture(scope="module")
def films(tmp_path_factory, cli):
    """50 synthetic collisions (`synth-collisions --n 50 --seed 3`) as a CSV path."""
    d = tmp_path_factory.mktemp("films")
    r = run_cli(cli, "synth-collisions", "--n", "50", "--seed", "3")
    p = d / "m.csv"
    p.write_text(r.stdout)
    return p


def _cli_json(cli, *args):
    return json.loads(run_cli(cli, *args).stdout)


def test_numbers_match_closed_forms_and_the_command_line(cli):
    """python/README.md:86-87 `saltation.numbers(...)`: "`saltation numbers --json`". The
    README's flume example (README.md:141) against closed forms (ν = 1e-6, g = 9.81, van Rijn's
    θc = 0.013 D*^0.29) and the CLI's JSON: equal dicts, floats, and `None` without u*."""
    got = saltation.numbers(0.006, 1080, flume_width=0.30, depth=0.05, slope=0.005)
    want = _cli_json(cli, "numbers", "--diameter", "0.006", "--density", "1080",
                     "--flume-width", "0.30", "--depth", "0.05", "--slope", "0.005", "--json")
    assert got == want
    # (Since trial 18's fix, the u*c's source is named beside the numbers.)
    assert got.pop("critical_shear_velocity_source") == "van_rijn_1984"
    assert all(type(v) is float for v in got.values()), got
    assert got["theta_c_van_rijn"] == pytest.approx(got["theta_c"], rel=1e-12)
    us = math.sqrt(9.81 * (0.3 * 0.05 / 0.4) * 0.005)
    ds = 0.006 * (0.08 * 9.81 / 1e-12) ** (1 / 3)
    thc = 0.013 * ds ** 0.29
    th = us * us / (0.08 * 9.81 * 0.006)
    assert got["shear_velocity"] == pytest.approx(us, rel=1e-12)
    assert got["d_star"] == pytest.approx(ds, rel=1e-12)
    assert got["theta_c"] == pytest.approx(thc, rel=1e-12)
    assert got["t_star"] == pytest.approx(th / thc - 1, rel=1e-12)
    bare = saltation.numbers(np.float64(0.006), np.float32(1080))
    assert bare["t_star"] is None and bare["theta"] is None and bare["shear_velocity"] is None
    assert bare["d_star"] == got["d_star"]


@pytest.mark.parametrize("kw, field, text", [
    (dict(diameter=float("nan"), density=1080), "diameter", "diameter = NaN: must be in [1e-5, 0.5]"),
    (dict(diameter=0.006, density=1080, shear_velocity=-1), "shear_velocity", "shear_velocity = -1: must be in [1e-7, 10]"),
    (dict(diameter=0.006, density=1000), "density", "density = 1000: must exceed the water density"),
    (dict(diameter="abc", density=1080), "diameter", "diameter = 'abc': must be a number"),
    (dict(diameter=[0.006], density=1080), "diameter", "diameter = [0.006]: must be a number"),
    (dict(diameter=0.006, density=1080, depth=0.05), None, "flume_width, depth and slope go together"),
])
def test_numbers_bad_arguments_are_argument_errors_naming_them(kw, field, text):
    """python/README.md:111-112: `ArgumentError` (a `ValueError`) with `.field` naming the
    argument. Held up."""
    with pytest.raises(saltation.ArgumentError) as e:
        saltation.numbers(**kw)
    assert isinstance(e.value, ValueError)
    assert e.value.field == field
    assert text in str(e.value)


@pytest.mark.parametrize("call, name, given", [
    (lambda: saltation.numbers(True, 1080), "diameter", "True"),
    (lambda: saltation.numbers(0.006, False), "density", "False"),
    (lambda: saltation.numbers(0.006, 1080, shear_velocity=True), "shear_velocity", "True"),
    (lambda: saltation.reproduce(quick=True, beta_max=True), "beta_max", "True"),
])
def test_a_bool_for_a_float_argument_is_echoed_as_given(call, name, given):
    """A bool where a number is wanted. Expected the refusal to echo what was given, as the
    integer arguments do (`seed=True`: "seed = True: must be an integer in [0, 2^64)") and as
    every other wrong value is echoed (`diameter='abc'`: "diameter = 'abc': must be a
    number"). Seen: "diameter = None: must be a number", `.value` `'None'`."""
    with pytest.raises(saltation.ArgumentError) as e:
        call()
    assert e.value.field == name
    assert str(e.value).startswith(f"{name} = {given}:"), str(e.value)
    assert e.value.value == given


def test_an_integer_argument_given_a_bool_echoes_it(films):
    """The integer arguments echo a bool as given (held up; the contrast to the finding)."""
    with pytest.raises(saltation.ArgumentError) as e:
        saltation.calibrate(films, resamples=0, seed=True)
    assert str(e.value).startswith("seed = True:"), str(e.value)


def test_calibrate_from_dataframes_and_odd_csv_dialects_equals_the_cli(cli, films, tmp_path):
    """python/README.md:90-92 `calibrate(path_or_dataframe, ...)`: "`saltation calibrate
    --json`, from a CSV file or a DataFrame with its columns". The CLI's `--json` of the plain
    file against: the path; a DataFrame; one with an extra text column; one with a string
    index; one whose cells are all strings; CSV files with a BOM, CRLF, quoted cells, blank
    lines. Held up: all equal."""
    want = _cli_json(cli, "calibrate", str(films), "--json", "--resamples", "0")
    df = pd.read_csv(films)
    lines = films.read_text().splitlines()
    variants = {
        "path": str(films),
        "dataframe": df,
        "extra column": df.assign(note="film A"),
        "string index": df.set_axis([f"r{i}" for i in range(len(df))]),
        "text cells": df.astype(str),
    }
    for name, text in {
        "bom.csv": "\ufeff" + "\n".join(lines) + "\n",
        "crlf.csv": "\r\n".join(lines) + "\r\n",
        "quoted.csv": "\n".join(",".join(f'"{c}"' for c in l.split(",")) for l in lines) + "\n",
        "blank.csv": "\n\n".join(lines) + "\n",
    }.items():
        p = tmp_path / name
        p.write_bytes(text.encode())
        variants[name] = p
    for name, arg in variants.items():
        got = saltation.calibrate(arg, resamples=0)
        assert got == want, name


def test_calibrate_dataframe_bad_row_is_a_warning_naming_its_label(films):
    """python/README.md:92-93: "rows that cannot be used are warnings naming their line (for
    a DataFrame, their index label: "row 5")". A NaN in row 'r3' of a string-indexed frame.
    Held up: one warning naming 'r3' and `xa`, 49 kept."""
    df = pd.read_csv(films).set_axis([f"r{i}" for i in range(50)])
    df.loc["r3", "xa"] = np.nan
    with pytest.warns(UserWarning) as w:
        got = saltation.calibrate(df, resamples=0)
    msgs = [str(x.message) for x in w]
    assert len(msgs) == 1 and "row 'r3'" in msgs[0] and "`xa`" in msgs[0], msgs
    assert got["n_kept"] == 49


def test_calibrate_bad_frames_raise_saltation_errors(films):
    """A frame without `wbf`, and an empty frame: `SaltationError`s naming what is wrong, no
    crash (python/README.md:101). Held up."""
    df = pd.read_csv(films)
    with pytest.raises(saltation.SaltationError, match="missing column `wbf`"):
        saltation.calibrate(df.drop(columns=["wbf"]), resamples=0)
    with pytest.raises(saltation.SaltationError, match="no usable collision"):
        saltation.calibrate(df.iloc[:0], resamples=0)


def test_calibrate_refuses_a_frame_with_a_column_twice(films):
    """A frame whose `wbf` appears twice, the second 999 on every row (pandas allows it).
    Expected a refusal naming `wbf`, as the release-file CSV reader refuses a repeated column
    ("line 1: column `height` twice"). Seen: the fit of the first column, no warning."""
    df = pd.read_csv(films)
    dup = pd.concat([df, pd.DataFrame({"wbf": [999.0] * len(df)})], axis=1)
    assert list(dup.columns).count("wbf") == 2
    with pytest.raises(saltation.SaltationError, match="wbf"):
        saltation.calibrate(dup, resamples=0)


def test_numbers_theta_c_agrees_with_the_given_critical_velocity():
    """Run C-3 as Table 1 prints it. Expected `theta_c` = u*c²/((s − 1) g D) and `t_star` =
    theta/theta_c − 1, as without a given u*c. Seen: theta_c 0.041633 (van Rijn), t_star 5.52
    (given u*c), so theta/theta_c − 1 = 8.39."""
    n = saltation.numbers(0.006, 1080, shear_velocity=0.0429, critical_shear_velocity=0.0168)
    assert n["critical_shear_velocity"] == 0.0168
    assert n["theta_c"] == pytest.approx(0.0168 ** 2 / (0.08 * 9.81 * 0.006), rel=1e-9)
    assert n["t_star"] == pytest.approx(n["theta"] / n["theta_c"] - 1, rel=1e-9)


def test_scene_numbers_and_numbers_agree_on_c3():
    """`Scene.numbers()` of scenes/C-3.toml against `numbers(...)` with its D, ρs, u* and u*c:
    the same d_star, theta, t_star, settling velocity, and van Rijn's θc (held up)."""
    from conftest import ROOT
    sc = saltation.Scene.from_toml(ROOT / "scenes/C-3.toml").numbers()
    n = saltation.numbers(0.006, 1080, shear_velocity=0.0429, critical_shear_velocity=0.0168)
    for k in ["d_star", "theta", "t_star", "settling_velocity", "critical_shear_velocity", "shear_velocity"]:
        assert sc[k] == pytest.approx(n[k], rel=1e-12), k
    # (`numbers`' `theta_c` was van Rijn's until trial 18's fix; it is now the given u*c's, and
    # van Rijn's is `theta_c_van_rijn`, as in `Scene.numbers()`.)
    assert sc["theta_c_van_rijn"] == pytest.approx(n["theta_c_van_rijn"], rel=1e-12)


def test_reproduce_quick_returns_the_clis_report(cli, tmp_path):
    """python/README.md:88-89 `saltation.reproduce(...)`: "`saltation reproduce`; returns
    `report.json`". `reproduce(quick=True, seeds=4)` against `saltation reproduce --quick --seeds
    4 --out D`'s report.json: equal apart from `wall_seconds` (held up)."""
    run_cli(cli, "reproduce", "--quick", "--seeds", "4", "--out", str(tmp_path / "rq"))
    want = json.loads((tmp_path / "rq" / "report.json").read_text())
    got = saltation.reproduce(quick=True, seeds=4)
    got.pop("wall_seconds")
    want.pop("wall_seconds")
    assert got == want


def test_calibrate_of_a_series_is_a_type_error(films):
    """A Series where a DataFrame or path is wanted (`calibrate(df["xa"])`, a slip).
    python/README.md:101 "Every error is a `saltation.SaltationError`" and Python's convention
    for a wrong type (the README's `with_` "given anything but a mapping a `TypeError`"; a list
    or an ndarray here gets TypeError). Seen: `AttributeError: 'Series' object has no attribute
    'columns'` (the wrapper takes anything with `to_csv` for a DataFrame)."""
    df = pd.read_csv(films)
    with pytest.raises((TypeError, saltation.SaltationError)):
        saltation.calibrate(df["xa"], resamples=0)


def test_calibrate_wrong_cell_types_are_saltation_errors(films):
    """Datetime, bool and complex cells in `xa` on every row, and an infinite one: a
    `SaltationError` naming the first bad row, column and value ("no usable collision (50 bad
    rows; first: row 0: column `xa` = `True` is not a number)"), no crash. Held up."""
    df = pd.read_csv(films)
    for v, shown in [(pd.Timestamp("2020-01-01"), "`2020-01-01`"), (True, "`True`"), (1 + 2j, "`(1+2j)`"), (np.inf, "inf")]:
        with pytest.raises(saltation.SaltationError) as e:
            saltation.calibrate(df.assign(xa=v), resamples=0)
        assert "50 bad rows; first: row 0: column `xa` = " + shown in str(e.value), str(e.value)
