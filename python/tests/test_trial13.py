"""Trial 13 (18 Dec): a new user's trial of the Python bindings' refusals, changed today
(python/README.md "Errors": "every error ... in the call's own terms: an argument is named as
its keyword ... and the same conflicts the CLI refuses"), and of one colliding run's tables
against the command line's files. The findings (first as ``xfail(strict=True)``) were fixed
the same day (session 15), and their tests assert the fixed behaviour; the other tests check
behaviour that held up. Each test says what was done, what was
expected (and from which line) and what was seen."""

import json
import math

import pytest

import saltation

from conftest import run_cli


# --------------------------------------------------------------------------------------------
# Findings
# --------------------------------------------------------------------------------------------

@pytest.mark.parametrize("kwargs", [
    dict(shear_velocity=0.04, flume_width=0.3, depth=0.05, slope=0.005),
    dict(flume_width=0.3, depth=0.05),
], ids=["u*-and-flume", "flume-without-slope"])
def test_numbers_conflicts_name_the_keywords(kwargs):
    """python/README.md "Errors": an argument is named as its keyword, not as the command
    line's flag. Seen: the flags' names (`--shear-velocity`, `--flume-width`)."""
    with pytest.raises(saltation.ArgumentError) as e:
        saltation.numbers(0.006, 1080.0, **kwargs)
    msg = str(e.value)
    assert "--" not in msg, msg
    assert "flume_width" in msg, msg


def test_reproduce_refuses_seeds_that_wrap_as_the_cli_does(cli, tmp_path):
    """The CLI refuses `reproduce --seed 18446744073709551615` with the default 6 seeds
    (src/main.rs `seed_range`: "they would wrap round to 0, 1, … and repeat other seeds'
    runs"); python/README.md: the same conflicts the CLI refuses are refused in Python.
    Seen: `reproduce(quick=True, seed=2**64-1)` returns a report with seed 18446744073709551615
    and 6 seeds (src/studies/reproduce.rs: `opts.seed.wrapping_add(k)`)."""
    r = subprocess_run(cli, "reproduce", "--quick", "--out", str(tmp_path / "o"),
                       "--seed", str(2**64 - 1))
    assert r.returncode == 1 and "the last seed would pass" in r.stderr, r.stderr
    with pytest.raises(saltation.ArgumentError) as e:
        saltation.reproduce(quick=True, seed=2**64 - 1)
    assert "seed" in str(e.value)


@pytest.mark.parametrize("key, value, allowed", [
    ("grains.count", -1, "must be an integer in [1, 1000000]"),
    ("grains.count", 1.5, "must be an integer in [1, 1000000]"),
    ("output.trajectories", 3, "must be true or false"),
    ("bed.model", 5, "must be one of stochastic, geometric"),
], ids=["count-negative", "count-fraction", "trajectories-int", "bed-model-int"])
def test_with_a_wrong_typed_key_names_its_field(root, key, value, allowed):
    """python/README.md "Errors": `.field` is `None` when the TOML does not parse or has an
    unknown key, "while a wrong type on an integer, boolean or choice key, `grains.count = -1`,
    names its field". Held for `Scene.from_toml` (the same key in TOML text); seen for
    `with_`: `.field` None, no range (and for `bed.model`, "invalid type: unit variant,
    expected string only")."""
    with pytest.raises(saltation.SceneError) as e:
        saltation.Scene.from_toml(root / "scenes/C-3.toml").with_({key: value})
    assert e.value.field == key, str(e.value)
    assert allowed in str(e.value), str(e.value)


def test_sweep_bad_shard_is_an_argument_error(root, tmp_path):
    """python/README.md: `ArgumentError`: a function's argument out of range, `.field` naming
    it (`threads=100000` is one: "threads = 100000: must be in [1, 1024]", field "threads").
    Seen for `shard="3/2"`: `SaltationError`, no `.field`."""
    with pytest.raises(saltation.ArgumentError) as e:
        saltation.sweep(root / "scenes/sweeps/t-star.toml", tmp_path / "sw", shard="3/2")
    assert e.value.field == "shard"
    assert not (tmp_path / "sw").exists()


def test_numbers_echoes_the_value_as_given():
    with pytest.raises(saltation.ArgumentError) as e:
        saltation.numbers(diameter=-1, density=1080.0, shear_velocity=0.04)
    assert "diameter = -1:" in str(e.value) and "[1e-5, 0.5]" in str(e.value), str(e.value)


def test_with_accepts_every_seed_the_scene_accepts(root):
    """The scene's `seed` is "an integer in [0, 18446744073709551615]" (its refusal), and the
    TOML text `seed = 18446744073709551615` parses (so "TOML's integers" is not the limit
    here); `run(scene, seed=2**64 - 1)` runs. python/README.md documents `with_`'s [-2^63,
    2^63) for scene integers; for `seed` it refuses a value every other path takes."""
    sc = saltation.Scene.from_toml(root / "scenes/C-3.toml").with_(duration=0.2)
    text = sc.to_toml().replace("seed = 1\n", "seed = 18446744073709551615\n")
    assert "18446744073709551615" in saltation.Scene.from_toml(text).filled().to_toml()
    assert saltation.run(sc, seed=2**64 - 1).seed == 2**64 - 1
    assert "18446744073709551615" in sc.with_(seed=2**64 - 1).to_toml()


def test_calibrate_dataframe_nan_cell_is_echoed_as_nan(tmp_path):
    """python/README.md: "rows that cannot be used are warnings naming their line (for a
    DataFrame, their index label: "row 5")"; the CLI echoes a NaN cell as `NaN`. Seen from a
    DataFrame: the cell is echoed as ``` `` ``` (empty), as if it had been left blank."""
    pd = pytest.importorskip("pandas")
    m = tmp_path / "m.csv"
    m.write_text(subprocess_run_text(["synth-collisions", "--n", "200", "--seed", "4"]))
    df = pd.read_csv(m)
    df.loc[5, "uai"] = float("nan")
    with pytest.warns(UserWarning) as w:
        saltation.calibrate(df, resamples=0)
    msgs = [str(x.message) for x in w if "row 5" in str(x.message)]
    assert msgs, [str(x.message) for x in w]
    assert "NaN" in msgs[0] and "``" not in msgs[0], msgs[0]


# --------------------------------------------------------------------------------------------
# Held up
# --------------------------------------------------------------------------------------------

def subprocess_run_text(args):
    import os
    import subprocess
    from conftest import ROOT
    b = os.environ.get("SALTATION_BIN") or str(ROOT / "target" / "release" / "saltation")
    r = subprocess.run([b, *args], capture_output=True, text=True, check=True)
    return r.stdout


def subprocess_run(cli, *args):
    import subprocess
    return subprocess.run([str(cli), *args], capture_output=True, text=True)


@pytest.mark.parametrize("preset", ["beta-cap-1", "beta-constant", "explicit-capped",
                                    "density-capped", "deep-capped"])
def test_reproduce_preset_that_sets_beta_refuses_beta_max(preset, tmp_path):
    """python/README.md: `reproduce(preset="beta-cap-1", beta_max=2)` is refused (the preset
    sets β), `.field` None, in the call's terms. Held: 'preset = "beta-cap-1" sets β itself;
    leave out beta_max ...', nothing written."""
    with pytest.raises(saltation.ArgumentError) as e:
        saltation.reproduce(out=tmp_path / "o", quick=True, preset=preset, beta_max=2.0)
    msg = str(e.value)
    assert e.value.field is None
    assert "beta_max" in msg and "--beta-max" not in msg and preset in msg, msg
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("call, text, field", [
    (lambda: saltation.calibrate("/nonexistent.csv", k_threshold=-1),
     "k_threshold = -1: must be a finite number > 0", "k_threshold"),
    (lambda: saltation.calibrate("/nonexistent.csv", resamples=50),
     "resamples = 50: must be 0 (no intervals) or in [100, 100000]", "resamples"),
    (lambda: saltation.calibrate("/nonexistent.csv", resamples=10**30),
     "resamples = 1000000000000000000000000000000: must be 0", "resamples"),
    (lambda: saltation.reproduce(quick=True, beta_max=float("nan")),
     "beta_max = NaN: must be in [1e-6, 1e6], or inf", "beta_max"),
    (lambda: saltation.reproduce(quick=True, seeds=0), "seeds = 0: must be in [1, 1000]", "seeds"),
    (lambda: saltation.run("scenes/C-3.toml", seed=-1),
     "seed = -1: must be an integer in [0, 2^64)", "seed"),
    (lambda: saltation.numbers(0.006, 1080.0, shear_velocity=float("nan")),
     "shear_velocity = NaN: must be in", "shear_velocity"),
], ids=["k_threshold", "resamples", "resamples-huge", "beta_max-nan", "seeds", "seed",
        "shear_velocity"])
def test_argument_errors_name_the_keyword(root, monkeypatch, call, text, field):
    monkeypatch.chdir(root)
    with pytest.raises(saltation.ArgumentError) as e:
        call()
    assert text in str(e.value), str(e.value)
    assert "--" not in str(e.value), str(e.value)
    assert e.value.field == field


def test_readme_scene_error_and_wrong_type_in_toml(root):
    """README.md's snippet: `e.field, e.value, e.allowed` → `bed.friction -1 must be in [0,
    10]`; `Scene.from_toml` of a wrong-typed integer names its field."""
    scene = saltation.Scene.from_toml(root / "scenes/C-3.toml")
    with pytest.raises(saltation.SceneError) as e:
        saltation.run(scene.with_({"bed.friction": -1.0}))
    assert (e.value.field, e.value.value, e.value.allowed) == ("bed.friction", "-1",
                                                              "must be in [0, 10]")
    with pytest.raises(saltation.SceneError) as e:
        saltation.Scene.from_toml("[flow]\nshear_velocity = 0.04\n[grains]\ncount = -1\n")
    assert e.value.field == "grains.count"
    assert "must be an integer in [1, 1000000]" in str(e.value)


def test_merge_and_sweep_refusals_name_fit_and_out(tmp_path, root, cli):
    """python/README.md: a merge or sweep refusal names `fit` and the `out` directory rather
    than the flags."""
    out = tmp_path / "sw"
    sweep = tmp_path / "s.toml"
    sweep.write_text((root / "scenes/sweeps/t-star.toml").read_text()
                     .replace("duration = 3.0", "duration = 0.2").replace("seeds = 4", "seeds = 2"))
    saltation.sweep(sweep, out)
    with pytest.raises(saltation.SaltationError) as e:
        saltation.merge(out, fit=["stats.bogus"])
    assert 'fit "stats.bogus"' in str(e.value) and "--fit" not in str(e.value), str(e.value)
    other = tmp_path / "other.toml"
    other.write_text(sweep.read_text().replace("seeds = 2", "seeds = 3"))
    with pytest.raises(saltation.SaltationError) as e:
        saltation.sweep(other, out)
    assert "out directory" in str(e.value) and "--out" not in str(e.value), str(e.value)


DOZEN = """seed = 3
duration = 4.0
[flow]
shear_velocity = 0.0429
critical_shear_velocity = 0.0168
depth = 0.05
slope = 0.005
[grains]
diameter = 0.006
density = 1080.0
count = 12
[grains.release]
schedule = "paper"
heights = [0.5, 2.0, 3.5]
interval = 0.1
jitter = 0.1
[collision]
model = "{model}"
beta_max = 1.0
[output]
trajectories = true
dt_out = 1e-3
"""


@pytest.mark.parametrize("model", ["paper", "geometric"])
def test_a_colliding_dozen_from_python_equals_the_cli(cli, tmp_path, model):
    """python/README.md: "for the same scene and seed, the tables equal `saltation run`'s CSV
    files value for value and `summary` equals its `summary.json` (apart from
    `wall_seconds`)". Held for a dozen colliding grains under both responses; the table
    lengths equal the summary's counts."""
    p = tmp_path / "s.toml"
    p.write_text(DOZEN.format(model=model))
    run_cli(cli, "run", str(p), "--out", str(tmp_path / "o"), cwd=tmp_path)
    ref = json.loads((tmp_path / "o/summary.json").read_text())
    saltation.DATAFRAMES = False
    try:
        r = saltation.run(saltation.Scene.from_toml(p))
    finally:
        saltation.DATAFRAMES = True
    got = dict(r.summary)
    for d in (got, ref):
        d["counters"] = {k: v for k, v in d["counters"].items() if k != "wall_seconds"}
    assert got == ref
    assert len(r.hops["particle"]) == ref["counters"]["hops"]
    assert int(r.hops["counted"].sum()) == ref["counters"]["hops_counted"]
    assert len(r.collisions["t"]) == ref["collisions"]["count"] > 0
    assert int(r.hops["pair_collisions"].sum()) <= 2 * ref["collisions"]["count"]
    phi = r.collisions["Phi"]
    assert all(math.isnan(x) for x in phi) == (model == "geometric")


def test_template_defaults_are_the_scenes_own(root):
    """docs/model.md §4 / the template's header: "the values shown are the defaults (or, where
    marked "C-3", the paper's Table 1 run C-3)". Held: the filled template equals the filled
    scene of the C-3 values alone."""
    t = saltation.Scene.from_toml(saltation.TEMPLATE).filled().to_toml()
    m = saltation.Scene.from_toml(
        "[flow]\nshear_velocity = 0.0429\ndepth = 0.05\nslope = 0.005\n"
        "critical_shear_velocity = 0.0168\n[grains]\ndiameter = 0.006\ndensity = 1080.0\n"
    ).filled().to_toml()
    assert t == m


def test_reproduce_out_writes_the_six_files_and_returns_report_json(tmp_path, cli):
    """python/README.md: `reproduce(...)` returns `report.json`; with `out`, writes the six
    files there. Held, and the report equals the CLI's `reproduce --quick` (apart from the
    wall time)."""
    r = saltation.reproduce(out=tmp_path / "py", quick=True)
    assert sorted(p.name for p in (tmp_path / "py").iterdir()) == [
        "fig11.png", "fig12.png", "fig13.png", "fig_published.png", "report.json", "report.md"]
    on_disk = json.loads((tmp_path / "py/report.json").read_text())
    run_cli(cli, "reproduce", "--quick", "--out", str(tmp_path / "cli"))
    from_cli = json.loads((tmp_path / "cli/report.json").read_text())
    for d in (r, on_disk, from_cli):
        d.pop("wall_seconds", None)
    assert r == on_disk == from_cli
