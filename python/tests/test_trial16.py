"""Trial 16 (18 Dec): numpy scalars and arrays where python/README.md says Python numbers go
(README "Errors": "an integer argument such as `seed`, `seeds`, `resamples` or `threads`
outside [0, 2^64): its name; numpy's integers are integers, here and as `with_` values"; "a
scene integer outside TOML's [-2^63, 2^63) given to `with_` is a `SceneError` naming its key").
Findings are ``xfail(strict=True)``; the other tests check what held up. Each test says what
was done, what was expected (and from which line) and what was seen.

Findings:
- `scene.with_({"duration": np.array(0.2)})` (a 0-d numpy array, what `np.mean`-style code
  and `arr[()]`-less indexing hand around) raises a bare `TypeError: 'float' object is not
  iterable` (and `np.array(6)` for `grains.count`: "'int' object is not iterable"), neither a
  value nor a `SceneError` naming the key;
- `scene.with_({"grains.count": np.uint64(2**63)})` (or the Python int `2**63`, or
  `2**64 - 1`) raises SceneError "scene field `grains.count` = 9223372036854775808: must be an
  integer in [1, 1000000] (invalid value: integer `-1`, expected usize)": the right class and
  field, but the parenthesis names `-1`, a value nobody gave.
"""

import json
import subprocess

import pytest

import saltation

from conftest import ROOT

np = pytest.importorskip("numpy")

PAPER = (ROOT / "scenes/paper-multi.toml").read_text()


def _scene(duration=0.3):
    return saltation.Scene.from_toml(PAPER).with_({"duration": duration})


def _summary(r):
    s = json.loads(json.dumps(r.summary))
    s["counters"].pop("wall_seconds", None)
    s.pop("wall_seconds", None)
    return s


# --------------------------------------------------------------------------------------------
# What held up
# --------------------------------------------------------------------------------------------

@pytest.mark.parametrize("seed", [np.int64(5), np.int32(5), np.uint8(5), np.uint64(5)])
def test_numpy_integer_seeds_are_seeds(seed):
    """README: "numpy's integers are integers". Done: `run(scene, seed=...)` with numpy
    integers of four dtypes. Seen: the run of seed 5, summary for summary."""
    assert _summary(saltation.run(_scene(), seed=seed)) == _summary(saltation.run(_scene(), seed=5))


def test_numpy_uint64_max_seed_equals_the_command_line(cli, tmp_path):
    """Done: `run(scene, seed=np.uint64(2**64 - 1))` against `saltation run --seed
    18446744073709551615`. Seen: equal summaries."""
    r = saltation.run(_scene(), seed=np.uint64(2**64 - 1))
    p = tmp_path / "s.toml"
    p.write_text(_scene().to_toml())
    out = tmp_path / "o"
    subprocess.run([str(cli), "run", str(p), "--seed", "18446744073709551615", "--out", str(out)],
                   check=True, capture_output=True)
    b = json.loads((out / "summary.json").read_text())
    b["counters"].pop("wall_seconds", None)
    assert _summary(r) == b
    assert r.summary["seed"] == 2**64 - 1


@pytest.mark.parametrize("bad", [np.int64(-1), np.float64(5.0), np.bool_(True)])
def test_numpy_seeds_out_of_range_or_not_integers_are_argument_errors(bad):
    """README: ArgumentError naming `seed`. Seen: so, as for -1, 5.0 and True."""
    with pytest.raises(saltation.ArgumentError) as e:
        saltation.run(_scene(), seed=bad)
    assert e.value.field == "seed"
    assert "[0, 2^64)" in str(e.value)


def test_numpy_values_in_with_are_their_python_values():
    """README: `with_` values as a sweep's axes; numpy integers are integers. Done: float64,
    float32, int32, uint64, bool_, numpy arrays (float and int) and lists of numpy scalars,
    and numpy scalars inside a whole-section table. Seen: the same TOML as the Python values
    (float32 0.2 as its exact double)."""
    base = _scene()
    pairs = [
        ({"duration": np.float64(0.2)}, {"duration": 0.2}),
        ({"grains.count": np.int32(6)}, {"grains.count": 6}),
        ({"grains.count": np.uint64(6)}, {"grains.count": 6}),
        ({"seed": np.uint64(2**64 - 1)}, {"seed": 2**64 - 1}),
        ({"output.trajectories": np.bool_(True)}, {"output.trajectories": True}),
        ({"grains.release.heights": np.array([0.5, 2.0, 3.5])},
         {"grains.release.heights": [0.5, 2.0, 3.5]}),
        ({"grains.release.heights": [np.float64(0.5), np.float64(2.0)], "grains.count": 30},
         {"grains.release.heights": [0.5, 2.0], "grains.count": 30}),
        ({"grains.release.heights": np.array([1, 3]), "grains.count": 30},
         {"grains.release.heights": [1.0, 3.0], "grains.count": 30}),
        ({"integrator": {"method": np.str_("rk4"), "dt": np.float64(1e-4)}},
         {"integrator": {"method": "rk4", "dt": 1e-4}}),
        ({"grains": {"diameter": np.float64(0.004), "density": np.int64(2650),
                     "count": np.int64(6), "release": {"schedule": "paper"}}},
         {"grains": {"diameter": 0.004, "density": 2650, "count": 6,
                     "release": {"schedule": "paper"}}}),
    ]
    for a, b in pairs:
        assert base.with_(a).to_toml() == base.with_(b).to_toml(), a
    t = base.with_({"duration": np.float32(0.2)}).to_toml()
    assert "duration = 0.20000000298023224" in t


@pytest.mark.parametrize("key,value", [
    ("grains.count", np.int64(-1)),
    ("duration", np.float64("nan")),
    ("grains.diameter", np.float64(-1.0)),
    ("output.trajectories", np.int64(1)),
    ("grains.count", np.bool_(True)),
    ("grains.release.heights", np.array([0.5, np.nan])),
])
def test_numpy_values_out_of_range_are_scene_errors_naming_the_key(key, value):
    """README: SceneError with `.field`. Seen: so for each."""
    with pytest.raises(saltation.SceneError) as e:
        _scene().with_({key: value})
    assert e.value.field == key


def test_calibrate_takes_numpy_arguments(tmp_path, cli):
    """Done: films of a 3 s paper-multi run (σ_ln 1e-2, β ≤ 1); `calibrate(films,
    resamples=np.int64(200), seed=np.int64(3), noise=np.float64(0.0), k_threshold=
    np.float64(0.5))`. Expected (README: numpy integers are integers): the result of the same
    Python numbers. Seen: equal; np.int64(50) and np.int64(-1) ArgumentError naming
    `resamples`; the corrected fit equals the naive one (noise 0, docs/model.md §8)."""
    scene = tmp_path / "s.toml"
    scene.write_text(PAPER.replace("duration = 10.0", "duration = 3.0").replace(
        'model = "paper"', 'model = "paper"\nbeta_max = 1.0\nbeta_sigma_ln = 0.01'))
    out = tmp_path / "r"
    subprocess.run([str(cli), "run", str(scene), "--out", str(out)], check=True,
                   capture_output=True)
    films = subprocess.run([str(cli), "synth-collisions", "--from-run", str(out)], check=True,
                           capture_output=True, text=True).stdout
    f = tmp_path / "films.csv"
    f.write_text(films)
    a = saltation.calibrate(f, resamples=200, seed=3, noise=0.0, k_threshold=0.5)
    b = saltation.calibrate(f, resamples=np.int64(200), seed=np.int64(3),
                            noise=np.float64(0.0), k_threshold=np.float64(0.5))
    assert a["beta"] == b["beta"] and a["beta_naive"] == b["beta_naive"]
    assert abs(b["beta"]["sigma_ln"] - b["beta_naive"]["sigma_ln"]) < 1e-9
    for bad in (np.int64(50), np.int64(-1)):
        with pytest.raises(saltation.ArgumentError) as e:
            saltation.calibrate(f, resamples=bad)
        assert e.value.field == "resamples"


# --------------------------------------------------------------------------------------------
# Findings
# --------------------------------------------------------------------------------------------

def test_zero_d_numpy_array_in_with_is_its_value_or_a_scene_error():
    """Done: `with_({"duration": np.array(0.2)})` and `with_({"grains.count": np.array(6)})`.
    Expected (README: numpy values as `with_` values; a bad one a SceneError naming its key):
    the value 0.2 (6), or a SceneError naming the key. Seen: TypeError "'float' object is not
    iterable" ("'int' object is not iterable")."""
    for key, value in (("duration", np.array(0.2)), ("grains.count", np.array(6))):
        try:
            _scene().with_({key: value})
        except saltation.SceneError as e:
            assert e.field == key
        # any other exception fails the test


def test_huge_numpy_count_refusal_names_the_value_given():
    """Done: `with_({"grains.count": np.uint64(2**63)})` and `np.uint64(2**64 - 1)`. Expected
    (README: a SceneError naming its key; `.value` as echoed): the message about the value
    given. Seen: SceneError "scene field `grains.count` = 9223372036854775808: must be an
    integer in [1, 1000000] (invalid value: integer `-1`, expected usize)"."""
    for v in (np.uint64(2**63), np.uint64(2**64 - 1)):
        with pytest.raises(saltation.SceneError) as e:
            _scene().with_({"grains.count": v})
        assert e.value.field == "grains.count"
        assert "`-1`" not in str(e.value), str(e.value)
