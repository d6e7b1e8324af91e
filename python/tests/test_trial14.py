"""Trial 14 (18 Dec): a sediment-transport researcher's trial of the Python bindings' changes
of today: messages in Python's terms, `reproduce`'s seed range, `Scene.with_(seed=2**64-1)`,
`calibrate(DataFrame)` echoing NaN, and wrong-typed keys from `with_`. Findings are
``xfail(strict=True)`` at first, fixed the same day (session 15) and asserted as fixed; the other tests check what held up. Each test says what was done,
what was expected (and from which line) and what was seen."""

import math
import warnings

import pytest

import saltation

from conftest import ROOT, run_cli

pd = pytest.importorskip("pandas")
np = pytest.importorskip("numpy")


@pytest.fixture(scope="module")
def measurements(cli, tmp_path_factory):
    """30 synthetic collisions (`saltation synth-collisions --n 30`, seed 1) as a DataFrame."""
    p = tmp_path_factory.mktemp("m") / "m.csv"
    p.write_text(run_cli(cli, "synth-collisions", "--n", "30").stdout)
    return pd.read_csv(p)


def _calibrate(df):
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        r = saltation.calibrate(df, resamples=0)
    return r, [str(x.message) for x in w]


# --------------------------------------------------------------------------------------------
# Findings
# --------------------------------------------------------------------------------------------

def test_calibrate_dataframe_without_a_usable_row_speaks_of_the_dataframe(measurements):
    """python/README.md "The studies": rows that cannot be used are named "for a DataFrame,
    their index label: 'row 5'"; today's change: NaN cells are echoed as NaN. Done: every
    `uaf` NaN. Seen: "/tmp/saltation-calibrate-…/measurements.csv: no usable collision (30 bad
    rows; first: line 2: column `uaf` = `` is not a number)"."""
    d = measurements.copy()
    d["uaf"] = np.nan
    with pytest.raises(saltation.SaltationError) as e:
        saltation.calibrate(d, resamples=0)
    msg = str(e.value)
    assert "measurements.csv" not in msg and "line 2" not in msg, msg
    assert "row 0" in msg and "NaN" in msg, msg


def test_calibrate_dataframe_with_one_missing_id_drops_that_row(measurements):
    """A NaN in any other column drops that row with a warning ("row 3: column `uaf` = NaN (a
    missing value) is not a number (row not used)"). Done: `id` NaN in row 3. Seen:
    SaltationError "…/measurements.csv: no usable collision (30 bad rows; first: line 2:
    column `id` = `0.0` is not a whole number)"."""
    d = measurements.copy()
    d.loc[3, "id"] = np.nan
    r, w = _calibrate(d)
    assert len(w) == 1 and "row 3" in w[0] and "NaN" in w[0], w


def test_with_seed_past_u64_names_the_seeds_range():
    """Today: `with_(seed=2**64-1)` works (it does, and runs with seed 18446744073709551615),
    and 2**63 too. So the refusal of 2**64 should name the seed's range [0,
    18446744073709551615] (what `seed = -1` gets). Seen: "scene field `seed` =
    18446744073709551616: an integer must be in [-2^63, 2^63) (TOML's integers)"."""
    with pytest.raises(saltation.SceneError) as e:
        saltation.Scene.template().with_(seed=2**64)
    assert e.value.field == "seed"
    assert "18446744073709551615" in str(e.value), str(e.value)


def test_with_two_wrong_typed_keys_names_a_field():
    """python/README.md "Errors": a wrong type names its field (`.field`, `.allowed`). Done:
    `with_({"duration": "10", "grains.count": "3"})`. Seen: field None, "scene does not parse:
    scene field `duration` = \"10\": invalid type: string \"10\", expected f64"."""
    with pytest.raises(saltation.SceneError) as e:
        saltation.Scene.template().with_({"duration": "10", "grains.count": "3"})
    assert e.value.field in ("duration", "grains.count"), str(e.value)
    assert "must be" in str(e.value)


def test_reproduce_seeds_out_of_type_names_its_range():
    """`reproduce(seeds=0)` says "seeds = 0: must be in [1, 1000]"; `seeds=2**64` and
    `seeds=1.5` say "must be an integer in [0, 2^64)", a range that admits 5000."""
    for v in (2**64, 1.5):
        with pytest.raises(saltation.ArgumentError) as e:
            saltation.reproduce(quick=True, seeds=v)
        assert e.value.field == "seeds"
        assert "[1, 1000]" in str(e.value), str(e.value)


def test_with_list_grain_wrong_type_as_in_a_file(tmp_path):
    """Held up (not a finding: a first probe without `schedule = "list"` met the schedule's own
    conflict). In a file, `[[grains.release.grain]] t = "0"` reads "scene field
    `grains.release.grain.t` = \"0\": grain 0: must be in [0, 1000000] (got a string)"; python/
    README.md: `with_` sets keys "exactly as a sweep's axes set them". Seen from `with_`: the
    same field and range."""
    text = ('[flow]\nshear_velocity = 0.0429\n[grains.release]\nschedule = "list"\n'
            '[[grains.release.grain]]\nt = "0"\nx = 0.0\nheight = 1.0\n')
    with pytest.raises(saltation.SceneError) as e:
        saltation.Scene.from_toml(text)
    assert e.value.field == "grains.release.grain.t" and "[0, 1000000]" in str(e.value)
    with pytest.raises(saltation.SceneError) as e:
        saltation.Scene.template().with_({"grains.release": {
            "schedule": "list", "grain": [{"t": "0", "x": 0.0, "height": 1.0}]}})
    assert e.value.field == "grains.release.grain.t", str(e.value)
    assert "[0, 1000000]" in str(e.value), str(e.value)


def test_with_t_star_wrong_type_names_its_range():
    with pytest.raises(saltation.SceneError) as e:
        saltation.Scene.template().with_(t_star="3")
    assert e.value.field == "t_star" and "(-1, 10000]" in str(e.value), str(e.value)


def test_with_huge_max_collisions_names_its_range():
    with pytest.raises(saltation.SceneError) as e:
        saltation.Scene.template().with_({"collision.max_collisions": 2**64})
    assert e.value.field == "collision.max_collisions"
    assert "[1, 1000000000]" in str(e.value), str(e.value)


def test_merge_fit_given_one_name_as_a_string(cli, tmp_path):
    """python/README.md: `merge(dir, fit=(), ...)`. A single statistic passed as a string (the
    command line's `--fit stats.sh_over_d.mean`) is read character by character. Expected: that
    statistic fitted, or a TypeError/ArgumentError naming `fit` and asking for a sequence.
    Seen: SaltationError 'fit "s": not a statistic of the runs (a column of runs.csv, e.g.
    "stats.sh_over_d.mean")'."""
    sweep = tmp_path / "sw.toml"
    sweep.write_text(f'base = "{ROOT / "scenes/C-3.toml"}"\nseeds = 4\n[axes]\n'
                     '"grains.diameter" = [0.004, 0.006]\nduration = [1.0]\n')
    out = tmp_path / "o"
    saltation.sweep(sweep, out)
    try:
        saltation.merge(out, fit="stats.sh_over_d.mean")
    except (TypeError, saltation.ArgumentError) as e:
        assert "fit" in str(e)
    except saltation.SaltationError as e:
        # Read as the one statistic it names (fixed): with two points no power law fits,
        # and the refusal says so of that statistic, not of "s".
        assert str(e).startswith('fit "stats.sh_over_d.mean": a power-law fit needs'), str(e)


def test_a_string_for_a_number_argument_names_the_keyword():
    """python/README.md "Errors": every error is a `saltation.SaltationError`, an argument named
    as its keyword. Seen: `ValueError: could not convert string to float: 'x'` (also
    `calibrate(path, noise="x")`)."""
    with pytest.raises(saltation.ArgumentError) as e:
        saltation.numbers(0.006, 1080.0, shear_velocity="x")
    assert e.value.field == "shear_velocity"


# --------------------------------------------------------------------------------------------
# What held up
# --------------------------------------------------------------------------------------------

def test_with_seed_at_u64_max_runs():
    run = saltation.run(saltation.Scene.template().with_(seed=2**64 - 1, duration=0.5))
    assert run.seed == 2**64 - 1
    assert run.summary["seed"] == 2**64 - 1


def test_reproduce_refuses_only_seeds_that_wrap():
    with pytest.raises(saltation.ArgumentError) as e:
        saltation.reproduce(quick=True, seed=2**64 - 6, seeds=7)
    assert e.value.field == "seed"
    assert "seed must be at most 18446744073709551609" in str(e.value)
    with pytest.raises(saltation.ArgumentError) as e:
        saltation.reproduce(quick=True, seed=-1)
    assert e.value.field == "seed" and "--" not in str(e.value)


@pytest.mark.parametrize("col,val,echo", [
    ("uaf", float("nan"), "column `uaf` = NaN (a missing value)"),
    ("d", float("inf"), "column `d` = inf is not finite"),
    ("rho_s", -float("inf"), "column `rho_s` = -inf is not finite"),
])
def test_calibrate_dataframe_echoes_nan_and_inf(measurements, col, val, echo):
    d = measurements.copy()
    d.index = d.index + 100
    d.loc[103, col] = val
    r, w = _calibrate(d)
    assert len(w) == 1 and w[0].startswith("the DataFrame: row 103: ") and echo in w[0], w


@pytest.mark.parametrize("call,field", [
    (lambda: saltation.calibrate("x.csv", k_threshold=-1), "k_threshold"),
    (lambda: saltation.calibrate("x.csv", resamples=5), "resamples"),
    (lambda: saltation.numbers(0.006, 1080, shear_velocity=0.04, critical_shear_velocity=-1),
     "critical_shear_velocity"),
    (lambda: saltation.sweep(ROOT / "scenes/sweeps/beta-cap.toml", "/tmp/trial14-none", threads=0), "threads"),
    (lambda: saltation.merge("/tmp/trial14-none", bootstrap_seed=-1), "bootstrap_seed"),
], ids=["k_threshold", "resamples", "u*c", "threads", "bootstrap_seed"])
def test_arguments_are_named_as_keywords(call, field):
    with pytest.raises(saltation.ArgumentError) as e:
        call()
    assert e.value.field == field
    assert str(e.value).startswith(field + " = ") and "--" not in str(e.value), str(e.value)


@pytest.mark.parametrize("key,value,allowed", [
    ("grains.count", "3", "must be an integer in [1, 1000000]"),
    ("bed.model", 5, "must be one of stochastic, geometric"),
    ("flow.roughness", 5, "must be one of rough, van_rijn, fitted, given"),
    ("duration", "10", "must be in [1e-6, 1000000]"),
    ("bed.stokes_damping", 1, "must be true or false"),
    ("integrator.rtol", True, "must be in [1e-14, 0.1]"),
])
def test_with_wrong_type_names_field_and_range(key, value, allowed):
    with pytest.raises(saltation.SceneError) as e:
        saltation.Scene.template().with_({key: value})
    assert e.value.field == key, str(e.value)
    assert allowed in str(e.value), str(e.value)
