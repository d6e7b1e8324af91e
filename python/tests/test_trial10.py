"""Trial 10 (18 Dec): a new user's trial of the Python bindings. Its findings
were ``xfail(strict=True)`` with the finding as the reason; all five were fixed the same day
(the Python layer checks integer arguments and scene integers, `with_` takes only a mapping,
`Scene.write` raises `OutputError`, a DataFrame's bad rows are named by their label), and
their tests now assert the fixed behaviour. The other tests check behaviour that held up.
Each test says what was done, what was expected (and from which reference) and what was
seen."""

import json
import signal
import subprocess
import sys
import time

import pytest

import saltation

from conftest import run_cli


def _scene(root):
    return saltation.Scene.from_toml(root / "scenes/C-3.toml").with_(duration=0.5)


# --------------------------------------------------------------------------------------------
# Findings
# --------------------------------------------------------------------------------------------

@pytest.mark.parametrize("call, field", [
    (lambda root, tmp: saltation.reproduce(quick=True, seed=-1), "seed"),
    (lambda root, tmp: saltation.reproduce(quick=True, seeds=2**70), "seeds"),
    (lambda root, tmp: saltation.calibrate(tmp / "m.csv", seed=-1), "seed"),
    (lambda root, tmp: saltation.calibrate(tmp / "m.csv", resamples=-1), "resamples"),
    (lambda root, tmp: saltation.merge(tmp / "nowhere", resamples=-1), "resamples"),
    (lambda root, tmp: saltation.merge(tmp / "nowhere", bootstrap_seed=-1), "bootstrap_seed"),
    (lambda root, tmp: saltation.sweep(root / "scenes/sweeps/t-star.toml", tmp / "sw",
                                       threads=-1), "threads"),
], ids=["reproduce-seed", "reproduce-seeds", "calibrate-seed", "calibrate-resamples",
        "merge-resamples", "merge-bootstrap_seed", "sweep-threads"])
def test_negative_or_huge_integer_arguments_raise_argument_error_naming_them(
        root, tmp_path, cli, call, field):
    """Python README, Errors: "`ArgumentError` (also a `ValueError`): a function's argument
    out of range, `.field` naming it". `run(seed=-1)` does so ("seed = -1: must be an integer
    in [0, 2^64)", field "seed"), and so do `sweep(threads=0)` and `calibrate(noise=-1)`.
    Seen: `reproduce(seed=-1)`, `calibrate(seed=-1)`, `calibrate(resamples=-1)`,
    `merge(resamples=-1)`, `merge(bootstrap_seed=-1)`, `sweep(threads=-1)` raise PyO3's
    `OverflowError: can't convert negative int to unsigned` (and `seeds=2**70` "int too big
    to convert"), which is not a `SaltationError` nor a `ValueError`; only a PEP 678 note
    ("while processing 'seed'") hints at the argument, and `except saltation.SaltationError`
    does not catch it."""
    m = subprocess.run([str(cli), "synth-collisions", "--n", "50", "--seed", "4"],
                       capture_output=True, text=True, check=True).stdout
    (tmp_path / "m.csv").write_text(m)
    with pytest.raises(saltation.ArgumentError) as e:
        call(root, tmp_path)
    assert e.value.field == field


def test_an_integer_too_large_for_a_scene_key_is_a_scene_error_naming_it(root):
    """Python README, Scenes: "Validated at once: a bad scene raises `SceneError`", with
    `.field`; `grains.count = -1` names its field, `grains.count = 10**12` gives "scene field
    `grains.count` = 1000000000000: must be in [1, 1000000]". Seen: `2**70` raises
    `OverflowError: Python int too large to convert to C long`, naming no key."""
    with pytest.raises(saltation.SceneError) as e:
        _scene(root).with_({"grains.count": 2**70})
    assert e.value.field == "grains.count"


def test_with_given_a_list_is_a_type_error(root):
    """`with_` takes a mapping of dotted keys (or keyword arguments). A list is a caller's
    type mistake: Python's convention (and the bindings' own `with_({1: 2})`: "TypeError:
    scene keys are dotted strings, not int", `run(42)`: TypeError) is a TypeError. Seen:
    `AttributeError: 'list' object has no attribute 'items'`, an internal detail."""
    with pytest.raises(TypeError):
        _scene(root).with_([("duration", 1.0)])


CHILD = r"""
import signal, sys, time, saltation
signal.signal(signal.SIGINT, signal.default_int_handler)
print("running", flush=True)
try:
    if sys.argv[1] == "reproduce":
        saltation.reproduce(out=sys.argv[2], quick=True, seeds=60)
    else:
        scene = saltation.Scene.from_toml(sys.argv[3]).with_(
            {"duration": 10000.0, "collision.beta_max": 1.0})
        saltation.run(scene, out=sys.argv[2])
except KeyboardInterrupt:
    print("interrupted", flush=True)
    sys.exit(130)
print("finished", flush=True)
"""


def _interrupt(args, after=0.8):
    p = subprocess.Popen([sys.executable, "-c", CHILD, *args], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    try:
        assert p.stdout.readline().strip() == "running"
        time.sleep(after)
        assert p.poll() is None
        p.send_signal(signal.SIGINT)
        out, err = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            p.kill()
    return p.returncode, out, err


def test_an_interrupted_reproduce_writes_nothing(tmp_path):
    """Python README, Ctrl-C: "`reproduce` then writes nothing". Done: `reproduce(out=DIR,
    quick=True, seeds=60)` with DIR missing, SIGINT after 0.8 s. Seen: KeyboardInterrupt,
    exit 130, and DIR exists, empty (the CLI does the same while printing "the output
    directory was left as it was")."""
    out = tmp_path / "new" / "figures"
    code, stdout, err = _interrupt(["reproduce", str(out)])
    assert code == 130, err
    assert stdout.split()[-1] == "interrupted"
    assert not out.exists()


# --------------------------------------------------------------------------------------------
# Held up
# --------------------------------------------------------------------------------------------

def test_an_interrupted_run_leaves_a_previous_set_byte_for_byte(root, tmp_path, cli):
    """`run(scene, out=DIR)` where DIR holds a previous `saltation run`'s files, SIGINT 0.8 s
    into a long 30-grain run: KeyboardInterrupt, and DIR's files are byte for byte the
    previous run's (the README: "a run's `out` is left as it was"); nothing else beside it.
    (`test_interrupt.py` checks only a missing DIR.) Held up."""
    out = tmp_path / "out"
    run_cli(cli, "run", str(root / "scenes/C-3.toml"), "--out", str(out))
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    code, stdout, err = _interrupt(["run", str(out), str(root / "scenes/paper-multi.toml")])
    assert code == 130, err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


@pytest.mark.parametrize("name, keys, seed", [
    ("rk4", {"duration": 2.0, "integrator": {"method": "rk4", "dt": 1e-4}}, 7),
    ("verlet-geometric", {"duration": 2.0, "integrator": {"method": "verlet", "dt": 1e-4},
                          "collision.model": "geometric"}, 7),
    ("rodas-trajectories", {"duration": 1.0, "integrator": {"method": "rodas", "rtol": 1e-6},
                            "output.trajectories": True}, 3),
])
def test_many_grain_runs_equal_the_cli_for_other_methods(root, tmp_path, cli, name, keys, seed):
    """The paper's 30-grain scene under RK4, Verlet (geometric response) and Rodas (with
    trajectories), from Python (`with_`, `seed=`) and with `saltation run` of
    `scene.write(...)` and `--seed`: every table equals the CLI's CSV value for value (NaN
    where NaN), in the same columns, and `summary` equals `summary.json` apart from
    `wall_seconds`. Held up (also for C-3 with `grains.diameter`, the README snippet, and
    `t_star`)."""
    saltation.DATAFRAMES = False
    try:
        scene = saltation.Scene.from_toml(root / "scenes/paper-multi.toml").with_(keys)
        r = saltation.run(scene, seed=seed)
    finally:
        saltation.DATAFRAMES = True
    path = tmp_path / f"{name}.toml"
    scene.write(path)
    out = tmp_path / "cli"
    run_cli(cli, "run", str(path), "--out", str(out), "--seed", str(seed))
    import csv
    import math
    for table in ["hops", "collisions", "trajectories"]:
        t = getattr(r, table)
        f = out / f"{table}.csv"
        if not f.exists():
            assert t is None, table
            continue
        with open(f) as fh:
            rd = csv.reader(fh)
            head = next(rd)
            body = list(rd)
        assert list(t.keys()) == head, table
        for j, col in enumerate(head):
            got = t[col]
            assert len(got) == len(body), (table, col)
            for i, row in enumerate(body):
                cell = row[j]
                v = got[i]
                if cell in ("true", "false"):
                    assert bool(v) == (cell == "true"), (table, col, i)
                else:
                    x = float(cell)
                    assert (math.isnan(x) and math.isnan(float(v))) or float(v) == x, \
                        (table, col, i, v, cell)
    summary = json.loads((out / "summary.json").read_text())

    def strip(d):
        if isinstance(d, dict):
            return {k: strip(v) for k, v in d.items() if k != "wall_seconds"}
        return d
    assert strip(r.summary) == strip(summary)


def test_calibrate_from_a_dataframe_names_the_bad_rows_index(cli, tmp_path):
    """Python README: `calibrate(path_or_dataframe, ...)`: "rows that cannot be used are
    warnings naming their line". Done: the synthetic films as a DataFrame (default RangeIndex),
    row 5 given `dt = -1` and row 9 `uai = NaN`. Seen: "the DataFrame: line 7: dt = -1 must be
    > 0" and "the DataFrame: line 11: column `uai` = `` is not a number": the numbers of the
    lines of a CSV file the user never wrote (index + 2), and the NaN echoed as ``. Expected:
    the DataFrame's own row label (`df.loc[5]`), as a DataFrame has no lines."""
    pd = pytest.importorskip("pandas")
    m = subprocess.run([str(cli), "synth-collisions", "--n", "60", "--seed", "4"],
                       capture_output=True, text=True, check=True).stdout
    (tmp_path / "m.csv").write_text(m)
    df = pd.read_csv(tmp_path / "m.csv")
    df.loc[5, "dt"] = -1.0
    df.loc[9, "uai"] = float("nan")
    with pytest.warns(UserWarning) as w:
        saltation.calibrate(df, resamples=100)
    msgs = [str(x.message) for x in w]
    assert any("dt = -1" in m_ for m_ in msgs), msgs
    bad = [m_ for m_ in msgs if "dt = -1" in m_][0]
    assert "row 5" in bad or "index 5" in bad, bad


@pytest.mark.parametrize("where", ["dir", "missing", "under-a-file"])
def test_scene_write_failures_are_output_errors(tmp_path, where):
    """Python README, Errors: "Every error is a `saltation.SaltationError`", and
    "`OutputError` (also an `OSError`): an output directory refused or a file not written".
    Done: `Scene.template().write(p)` with p a directory, a path in a missing folder and a
    path under a file. Seen: `IsADirectoryError`, `FileNotFoundError`, `NotADirectoryError`
    straight from Python's `open`, which `except saltation.SaltationError` does not catch
    (`run(out=...)` in the same situations raises `OutputError`)."""
    (tmp_path / "afile").write_text("x")
    p = {"dir": tmp_path, "missing": tmp_path / "no" / "x.toml",
         "under-a-file": tmp_path / "afile" / "x.toml"}[where]
    with pytest.raises(saltation.OutputError):
        saltation.Scene.template().write(p)
