"""Trial 15 (18 Dec): a sediment-transport researcher who will publish with saltation uses the
Python bindings as python/README.md documents them: a colliding run against the command line's
files, the errors a run can raise, `reproduce`, and the numbers a script takes from numpy.
Findings were ``xfail(strict=True)``; all were fixed the same day and their tests run. The
other tests check what held up. Each test says what
was done, what was expected (and from which line) and what was seen.

Findings:
- `saltation.run(scene, seed=np.int64(5))` raises ArgumentError "seed = np.int64(5): must be
  an integer in [0, 2^64)", an integer in that range (README "Errors": ArgumentError for "an
  integer argument such as `seed` ... outside [0, 2^64)"); a loop over `np.arange(1, 9)`
  cannot pass its seeds;
- `scene.with_({"grains.count": np.int64(2)})` raises SceneError "scene field `grains.count`
  = 2.0: must be an integer in [1, 1000000] (invalid type: floating point `2.0`, expected
  usize)": the numpy integer became a float on its way into the scene;
- `saltation.calibrate(films, noise=0.0)` of noise-free films (a run with `beta_sigma_ln =
  0.001`) gives the corrected σ_ln 0.0015625 beside the naive 8.5e-4 (docs/model.md §8:
  "without noise ... the corrected fit then equals the naive one (tested to 1e-9)"; the same
  as the command line, tests/trial15.rs).
"""

import csv
import json
import math

import pytest

import saltation

from conftest import ROOT, run_cli

np = pytest.importorskip("numpy")

PAPER_MULTI = """seed = 3
duration = 2.0
[flow]
shear_velocity = 0.0429
critical_shear_velocity = 0.0168
depth = 0.05
slope = 0.005
[grains]
diameter = 0.006
density = 1080.0
count = 30
[grains.release]
schedule = "paper"
heights = [0.5, 2.0, 3.5]
interval = 0.1
jitter = 0.1
[collision]
model = "paper"
beta_max = 1.0
[output]
trajectories = true
dt_out = 1e-3
"""


@pytest.fixture(autouse=True)
def _dicts():
    old = saltation.DATAFRAMES
    saltation.DATAFRAMES = False
    yield
    saltation.DATAFRAMES = old


def _equal_to_csv(table, path):
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert list(table.keys()) == list(rows[0].keys())
    for col in rows[0]:
        got = table[col]
        assert len(got) == len(rows), col
        for i, r in enumerate(rows):
            v = r[col]
            if v in ("true", "false"):
                assert bool(got[i]) == (v == "true"), (col, i)
            else:
                a, b = float(got[i]), float(v)
                assert a == b or (math.isnan(a) and math.isnan(b)), (col, i, a, b)


# --------------------------------------------------------------------------------------------
# What held up
# --------------------------------------------------------------------------------------------

def test_colliding_run_equals_the_command_lines_files(cli, tmp_path):
    """python/README.md: "for the same scene and seed, the tables equal `saltation run`'s CSV
    files value for value and `summary` equals its `summary.json` (apart from `wall_seconds`)".
    Done: the paper's 30-grain scene, 2 s, β ≤ 1, with trajectories. Seen: so (135 hops, 54
    collisions, 60 030 samples)."""
    scene = tmp_path / "pm.toml"
    scene.write_text(PAPER_MULTI)
    r = saltation.run(saltation.Scene.from_toml(scene))
    out = tmp_path / "cli"
    run_cli(cli, "run", str(scene), "--out", str(out))
    _equal_to_csv(r.hops, out / "hops.csv")
    _equal_to_csv(r.collisions, out / "collisions.csv")
    _equal_to_csv(r.trajectories, out / "trajectories.csv")
    a = json.loads(json.dumps(r.summary))
    b = json.loads((out / "summary.json").read_text())
    a["counters"].pop("wall_seconds")
    b["counters"].pop("wall_seconds")
    assert a == b
    assert r.summary["collisions"]["count"] == len(r.collisions["t"]) > 0


def test_readme_scene_error_and_runaway_error_carry_their_fields():
    """README "Python": `saltation.run(scene.with_({"bed.friction": -1.0}))` prints
    "bed.friction -1 must be in [0, 10]"; RunawayError has `.particle`, `.t`, `.speed`,
    `.beta`. Done: the README's lines, and 1 500 grains released together with the paper's
    uncapped β. Seen: so (grain 871 at 195 m/s after β = 31)."""
    scene = saltation.Scene.from_toml(ROOT / "scenes/C-3.toml").with_({"grains.diameter": 0.004})
    with pytest.raises(saltation.SceneError) as e:
        saltation.run(scene.with_({"bed.friction": -1.0}))
    assert (e.value.field, e.value.value, e.value.allowed) == (
        "bed.friction", "-1", "must be in [0, 10]")
    d = 0.002
    grains = "".join(
        f"[[grains.release.grain]]\nt = 0\nx = {(i // 3) * 3 * d + (i % 3) * d}\n"
        f"height = {[0.5, 2.0, 3.5][i % 3]}\n" for i in range(1500))
    text = ("duration = 0.2\n[flow]\nshear_velocity = 0.05\ndepth = 0.05\n[grains]\n"
            f"diameter = {d}\ndensity = 2650\n[grains.release]\nschedule = \"list\"\n{grains}"
            "[collision]\nmodel = \"paper\"\n")
    with pytest.raises(saltation.RunawayError) as e:
        saltation.run(text)
    err = e.value
    assert isinstance(err.particle, int) and err.t > 0 and err.speed > 50 and err.beta > 1


def test_reproduce_quick_returns_the_command_lines_report(cli, tmp_path):
    """python/README.md: `reproduce(...)` "returns `report.json`; with `out`, writes the six
    files there". Done: `reproduce(out=..., quick=True, seeds=1)` against `saltation reproduce
    --quick --seeds 1 --out`. Seen: the dict equal to report.json apart from its wall time,
    the same six files, report.md the same bytes."""
    r = saltation.reproduce(out=str(tmp_path / "py"), quick=True, seeds=1)
    run_cli(cli, "reproduce", "--quick", "--seeds", "1", "--out", str(tmp_path / "cli"))
    c = json.loads((tmp_path / "cli" / "report.json").read_text())
    r.pop("wall_seconds", None)
    c.pop("wall_seconds", None)
    assert r == c
    names = sorted(p.name for p in (tmp_path / "py").iterdir())
    assert names == ["fig11.png", "fig12.png", "fig13.png", "fig_published.png",
                     "report.json", "report.md"]


# --------------------------------------------------------------------------------------------
# Findings
# --------------------------------------------------------------------------------------------

def test_a_numpy_integer_seed_is_an_integer():
    """python/README.md "Errors": ArgumentError for "an integer argument such as `seed` ...
    outside [0, 2^64)". Done: `saltation.run(C-3 for 1 s, seed=np.int64(5))`, as a loop over
    `np.arange(1, 9)` would. Seen: ArgumentError "seed = np.int64(5): must be an integer in
    [0, 2^64)"."""
    scene = saltation.Scene.from_toml(ROOT / "scenes/C-3.toml").with_(duration=1.0)
    assert saltation.run(scene, seed=np.int64(5)).seed == 5


def test_a_numpy_integer_count_stays_an_integer():
    """python/README.md "Scenes": `scene.with_({...})` sets dotted keys "exactly as a sweep's
    axes set them". Done: `with_({"grains.count": np.int64(2)})`. Seen: SceneError "scene
    field `grains.count` = 2.0: must be an integer in [1, 1000000] (invalid type: floating
    point `2.0`, expected usize)"."""
    scene = saltation.Scene.from_toml(ROOT / "scenes/C-3.toml").with_(duration=1.0)
    r = saltation.run(scene.with_({"grains.count": np.int64(2)}))
    assert r.summary["scene"]["grains"]["count"] == 2


def test_calibrate_without_noise_returns_the_naive_fit(cli, tmp_path):
    """docs/model.md §8: "without noise, exactly the identity: the corrected fit then equals
    the naive one (tested to 1e-9)". Done: the paper's 30-grain scene with `beta_mu_ln = -0.3`,
    `beta_sigma_ln = 0.001` (2 s), filmed by `saltation synth-collisions --from-run` (noise
    0), `saltation.calibrate(path, noise=0.0)`. Seen: beta.sigma_ln 0.0015625, beta_naive
    8.506e-4."""
    text = (PAPER_MULTI.replace("beta_max = 1.0", "beta_mu_ln = -0.3\nbeta_sigma_ln = 0.001")
            .replace("[output]\ntrajectories = true\ndt_out = 1e-3\n", ""))
    scene = tmp_path / "b.toml"
    scene.write_text(text)
    saltation.run(saltation.Scene.from_toml(scene), out=str(tmp_path / "run"))
    films = tmp_path / "m.csv"
    films.write_text(run_cli(cli, "synth-collisions", "--from-run", str(tmp_path / "run")).stdout)
    r = saltation.calibrate(str(films), noise=0.0, resamples=0)
    assert abs(r["beta"]["sigma_ln"] - r["beta_naive"]["sigma_ln"]) < 1e-9, (
        r["beta"]["sigma_ln"], r["beta_naive"]["sigma_ln"])
