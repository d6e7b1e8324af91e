'''Trial 17 (18 Dec): today's changes through the Python bindings: `beta_gt_1_fraction` is
`None` when a run with collisions on resolved none (README: "`beta_gt_1_fraction`, the share of
collisions with β > 1, is `null` when no collision was resolved (and `merge` leaves such runs
out of its mean)"); the quoted echo of a misspelt choice in `SceneError`; the tables of a run
with no hop or no collision. Findings were ``xfail(strict=True)``; all were fixed the same
day and their tests pass. The other tests check what held up. Each test says what was done, what was expected (and from which line) and what was
seen.

Findings:
- a run with no hop (or no collision) returns `hops` (`collisions`) as a dict of empty arrays
  that are all int64, the flags `counted`, `relaunched`, `cut` and the numbers `sh`, `t`,
  `beta` included (python/README.md: "dicts of numpy arrays (integers int64, numbers float64,
  flags bool)"); with hops, `sh` is float64 and `counted` bool. With pandas the README's own
  `hops[hops.counted][["t_takeoff", "sh", "sl", "sv"]]` then raises KeyError on a run with no
  hop (an int64 `counted` selects columns, not rows);
- `with_({"bed.on_stop": "pa\\npr"})` raises a SceneError whose `.value` is `'""" pa pr"""'`
  (the scene's TOML rendering with its newlines as spaces: not the value given), where
  `collision.model` with the same string gives `.value` `'"pa\\npr"'`; and `.allowed` carries
  the deserialiser's "(unknown variant `pa pr`, expected `relaunch` or `rest`)".
'''

import csv
import json
import subprocess

import pytest

import saltation

from conftest import ROOT

np = pytest.importorskip("numpy")

ONE = """duration = 0.5
[flow]
shear_velocity = 0.0429
depth = 0.05
[grains]
diameter = 0.006
density = 1080.0
count = 1
[collision]
model = "paper"
"""

PAPER = (ROOT / "scenes/paper-multi.toml").read_text()


@pytest.fixture
def dicts(monkeypatch):
    """Tables as dicts of numpy arrays (python/README.md: `saltation.DATAFRAMES = False`)."""
    monkeypatch.setattr(saltation, "DATAFRAMES", False)


def _plain_summary(s):
    s = json.loads(json.dumps(s))
    s["counters"].pop("wall_seconds", None)
    return s


# --------------------------------------------------------------------------------------------
# What held up
# --------------------------------------------------------------------------------------------

def test_a_run_without_collisions_says_none_and_equals_the_command_line(cli, tmp_path):
    """Done: one grain with `collision.model = "paper"` through `saltation.run` and through
    `saltation run`. Expected (README, above): `None` in Python, `null` in summary.json, the
    two summaries equal apart from `wall_seconds` (README "Python": "`summary` its
    `summary.json`"). Seen: so; `json.dumps` of the summary writes `null`."""
    r = saltation.run(saltation.Scene.from_toml(ONE))
    assert r.summary["collisions"]["count"] == 0
    assert r.summary["collisions"]["beta_gt_1_fraction"] is None
    assert '"beta_gt_1_fraction": null' in json.dumps(r.summary)
    p = tmp_path / "one.toml"
    p.write_text(ONE)
    out = tmp_path / "o"
    subprocess.run([str(cli), "run", str(p), "--out", str(out)], check=True, capture_output=True)
    b = json.loads((out / "summary.json").read_text())
    assert _plain_summary(r.summary) == _plain_summary(b)


def test_a_run_with_collisions_gives_the_share_of_its_rows(dicts):
    """Done: the 30-grain scene for 1 s. Expected: the share of `collisions` rows with β > 1.
    Seen: equal."""
    r = saltation.run(saltation.Scene.from_toml(PAPER).with_({"duration": 1.0}))
    beta = np.asarray(r.collisions["beta"], dtype=float)
    assert len(beta) == r.summary["collisions"]["count"] > 0
    assert r.summary["collisions"]["beta_gt_1_fraction"] == float(np.mean(beta > 1.0))


def test_sweep_and_merge_in_python_leave_null_runs_out(tmp_path):
    """Done: `saltation.sweep` + `saltation.merge` of the 30-grain scene, 6 grains, 0.3 s, β
    uncapped, seeds 1–8 (3 runs resolve collisions). Expected (README, above): runs.csv's cell
    empty for the runs without, points.csv's mean over the others, `.n` their number. Seen:
    so."""
    sw = tmp_path / "sw.toml"
    sw.write_text(f'base = "{ROOT / "scenes/paper-multi.toml"}"\nseeds = 8\n[axes]\n'
                  'duration = [0.3]\n"grains.count" = [6]\n"collision.beta_max" = [inf]\n')
    out = tmp_path / "out"
    saltation.sweep(sw, out)
    saltation.merge(out)
    key = "collisions.beta_gt_1_fraction"
    runs = list(csv.DictReader(open(out / "runs.csv")))
    have = [float(r[key]) for r in runs if r[key] != ""]
    assert all((r[key] == "") == (r["collisions.count"] == "0") for r in runs)
    assert 0 < len(have) < len(runs)
    pt = list(csv.DictReader(open(out / "points.csv")))[0]
    assert pt[f"{key}.n"] == str(len(have))
    assert abs(float(pt[key]) - sum(have) / len(have)) < 1e-15


@pytest.mark.parametrize("text", [ONE, PAPER.replace("duration = 10.0", "duration = 1.0")
                                  .replace('model = "paper"', 'model = "geometric"')])
def test_tables_equal_the_command_lines_files(cli, tmp_path, dicts, text):
    """Done: one colliding-on grain (no collision) and the 30-grain scene with geometric
    collisions for 1 s, through `saltation.run` and `saltation run`. Expected (README "Python":
    "For the same scene and seed the tables equal `saltation run`'s CSV files value for
    value"). Seen: equal, column for column (the geometric model's `Phi` NaN in both)."""
    r = saltation.run(saltation.Scene.from_toml(text))
    p = tmp_path / "s.toml"
    p.write_text(text)
    out = tmp_path / "o"
    subprocess.run([str(cli), "run", str(p), "--out", str(out)], check=True, capture_output=True)
    for name, table in [("hops", r.hops), ("collisions", r.collisions)]:
        rows = list(csv.DictReader(open(out / f"{name}.csv")))
        assert list(table.keys()) == list(csv.DictReader(open(out / f"{name}.csv")).fieldnames)
        for c, v in table.items():
            assert len(v) == len(rows), (name, c)
            for a, b in zip(v, (row[c] for row in rows)):
                if b in ("true", "false"):
                    assert bool(a) == (b == "true")
                elif b.lower() == "nan":
                    assert np.isnan(a)
                else:
                    assert float(a) == float(b), (name, c, a, b)


@pytest.mark.parametrize("key", ["collision.model", "forces.drag", "integrator.method",
                                 "flow.surface", "grains.release.schedule"])
@pytest.mark.parametrize("value,echo", [("papr", '"papr"'), ("pa\npr", '"pa\\npr"'),
                                        ('a"b', '"a\\"b"'), ("héllo", '"héllo"')])
def test_choice_errors_echo_the_value_quoted(key, value, echo):
    """Done: `with_({key: value})` for five choice keys and four odd strings. Expected
    (python/README.md: "`.value` (as echoed), `.allowed`"; commit 0dbe4ea: "echoes it through
    Quoted: Debug-escaped"): `.field` the key, `.value` the escaped quoted string, `.allowed`
    "must be one of …", one line. Seen: so."""
    with pytest.raises(saltation.SceneError) as e:
        saltation.run(saltation.Scene.from_toml(ONE).with_({key: value}))
    assert e.value.field == key
    assert e.value.value == echo
    assert e.value.allowed.startswith("must be one of ")
    assert "\n" not in str(e.value)


# --------------------------------------------------------------------------------------------
# Findings
# --------------------------------------------------------------------------------------------

def test_empty_tables_have_the_documented_dtypes(dicts):
    """Done: a flow below the threshold (u* = 1e-3 m/s: no hop) with collisions on, tables as
    dicts. Expected (python/README.md: "dicts of numpy arrays (integers int64, numbers float64,
    flags bool)"; the same dtypes as a run with hops). Seen: every column int64, e.g. `sh`,
    `counted`, `beta`."""
    sc = saltation.Scene.from_toml(ONE).with_({"flow.shear_velocity": 1e-3, "duration": 0.05})
    r = saltation.run(sc)
    assert r.summary["counters"]["hops"] == 0
    full = saltation.run(saltation.Scene.from_toml(ONE))
    want = {k: v.dtype for k, v in full.hops.items()}
    assert want["sh"] == np.float64 and want["counted"] == np.bool_
    assert {k: v.dtype for k, v in r.hops.items()} == want
    assert r.collisions["beta"].dtype == np.float64
    assert r.collisions["a"].dtype == np.int64


def test_bed_choice_errors_echo_the_value_as_the_others_do():
    '''Done: `with_({"bed.on_stop": "pa\\npr"})` and `with_({"bed.model": "papr"})`. Expected:
    as `collision.model` (above): `.value` `'"pa\\npr"'`, `.allowed` "must be one of relaunch,
    rest". Seen: `.value` `'""" pa pr"""'`, `.allowed` "must be one of relaunch, rest (unknown
    variant `pa pr`, expected `relaunch` or `rest`)".'''
    base = saltation.Scene.from_toml(ONE)
    with pytest.raises(saltation.SceneError) as e:
        saltation.run(base.with_({"bed.on_stop": "pa\npr"}))
    assert e.value.field == "bed.on_stop"
    assert (e.value.value, e.value.allowed) == ('"pa\\npr"', "must be one of relaunch, rest")
    with pytest.raises(saltation.SceneError) as e:
        saltation.run(base.with_({"bed.model": "papr"}))
    assert (e.value.value, e.value.allowed) == ('"papr"', "must be one of stochastic, geometric")


def test_the_readme_snippet_prints_what_it_says():
    """Done: README "Python"'s snippet without pandas. Expected: a finite mean SH/D and the
    comment's "bed.friction -1 must be in [0, 10]". Seen: so."""
    scene = saltation.Scene.from_toml(str(ROOT / "scenes/C-3.toml")).with_({"grains.diameter": 0.004})
    run = saltation.run(scene, seed=2)
    assert np.isfinite(run.summary["stats"]["sh_over_d"]["mean"])
    with pytest.raises(saltation.SceneError) as e:
        saltation.run(scene.with_({"bed.friction": -1.0}))
    assert f"{e.value.field} {e.value.value} {e.value.allowed}" == "bed.friction -1 must be in [0, 10]"


def test_the_readme_selection_of_counted_hops_works_on_a_run_with_no_hop():
    """Done: README "Python"'s `hops[hops.counted][["t_takeoff", "sh", "sl", "sv"]].describe()`
    with pandas, on a run with no hop (u* = 1e-3 m/s, below the threshold, 0.05 s; README: such
    a flow "runs"). Expected: an empty selection. Seen: KeyError "None of [Index(['t_takeoff',
    'sh', 'sl', 'sv'] ...)] are in the [columns]": the empty `counted` column is int64, so
    `hops[hops.counted]` selects columns, not rows."""
    pd = pytest.importorskip("pandas")
    sc = saltation.Scene.from_toml(ONE).with_({"flow.shear_velocity": 1e-3, "duration": 0.05})
    hops = saltation.run(sc).hops
    assert isinstance(hops, pd.DataFrame)
    sel = hops[hops.counted][["t_takeoff", "sh", "sl", "sv"]]
    assert len(sel) == 0
