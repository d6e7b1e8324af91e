"""Runs: for the same scene and seed the tables equal the CLI's CSV files value for value and
the summary equals summary.json apart from wall_seconds; with the numpy-dict path too."""

import csv
import json
import math

import numpy as np
import pytest

import saltation
from saltation import Scene

from conftest import run_cli


def _scenes(root):
    c3 = Scene.from_toml(root / "scenes/C-3.toml").with_({"output.trajectories": True})
    multi = Scene.from_toml(root / "scenes/paper-multi.toml").with_(duration=2.0)
    return {"c3": (c3, 3), "multi": (multi, 1)}


def _no_wall(summary):
    s = json.loads(json.dumps(summary))
    del s["counters"]["wall_seconds"]
    return s


def _columns(table):
    if isinstance(table, dict):
        return list(table), {k: np.asarray(v) for k, v in table.items()}
    return list(table.columns), {k: table[k].to_numpy() for k in table.columns}


def _equal_to_csv(table, path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    names, cols = _columns(table)
    if not rows:
        assert all(len(c) == 0 for c in cols.values())
        return 0
    assert names == rows[0]
    body = rows[1:]
    for j, name in enumerate(names):
        col = cols[name]
        assert len(col) == len(body), name
        for i, row in enumerate(body):
            s, v = row[j], col[i]
            if col.dtype == np.bool_:
                assert s == ("true" if v else "false"), (name, i)
            elif np.issubdtype(col.dtype, np.integer):
                assert int(s) == int(v), (name, i)
            elif np.issubdtype(col.dtype, np.floating):
                x = float(s) if s else math.nan
                assert x == v or (math.isnan(x) and math.isnan(v)), (name, i, s, v)
            else:
                assert s == v, (name, i)
    return len(body)


@pytest.mark.parametrize("name", ["c3", "multi"])
@pytest.mark.parametrize("frames", [True, False])
def test_tables_and_summary_equal_the_cli_files(root, cli, tmp_path, monkeypatch, name, frames):
    if frames:
        pytest.importorskip("pandas")
    monkeypatch.setattr(saltation, "DATAFRAMES", frames)
    scene, seed = _scenes(root)[name]
    p = tmp_path / "scene.toml"
    scene.write(p)
    out = tmp_path / "cli"
    run_cli(cli, "run", str(p), "--out", str(out), "--seed", str(seed))
    r = saltation.run(scene, seed=seed)
    assert isinstance(r.hops, dict) != frames
    summary = json.loads((out / "summary.json").read_text())
    assert _no_wall(r.summary) == _no_wall(summary)
    assert _equal_to_csv(r.hops, out / "hops.csv") > 0
    if name == "c3":
        assert r.collisions is None and not (out / "collisions.csv").exists()
        assert _equal_to_csv(r.trajectories, out / "trajectories.csv") > 1000
    else:
        assert r.trajectories is None
        assert _equal_to_csv(r.collisions, out / "collisions.csv") > 0
    assert r.wall_seconds > 0 and r.seed == seed


def test_out_writes_the_cli_files(root, cli, tmp_path):
    scene, seed = _scenes(root)["multi"]
    p = tmp_path / "scene.toml"
    scene.write(p)
    run_cli(cli, "run", str(p), "--out", str(tmp_path / "cli"), "--seed", str(seed))
    saltation.run(scene, seed=seed, out=tmp_path / "py")
    names = sorted(f.name for f in (tmp_path / "cli").iterdir())
    assert sorted(f.name for f in (tmp_path / "py").iterdir()) == names
    for n in names:
        a, b = (tmp_path / "cli" / n).read_bytes(), (tmp_path / "py" / n).read_bytes()
        if n == "summary.json":
            assert _no_wall(json.loads(a)) == _no_wall(json.loads(b))
        else:
            assert a == b, n


def test_out_refuses_a_foreign_directory(root, tmp_path):
    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(saltation.OutputError):
        saltation.run(Scene.template().with_(duration=0.1), out=tmp_path)
    assert (tmp_path / "notes.txt").read_text() == "mine"


def test_empty_tables_have_the_columns_of_full_ones(root, monkeypatch):
    # The fallback column lists (used when a CSV file would be empty) match real tables.
    monkeypatch.setattr(saltation, "DATAFRAMES", False)
    scene, seed = _scenes(root)["multi"]
    full = saltation.run(scene.with_({"output.trajectories": True}), seed=seed)
    for name in ["hops", "collisions", "trajectories"]:
        assert list(getattr(full, name)) == list(saltation._COLUMNS[name]), name
    # One grain with collisions on: no collision, an empty table with its columns.
    lone = saltation.run(Scene.template().with_({"duration": 1.0, "collision.model": "paper"}))
    assert list(lone.collisions) == list(saltation._COLUMNS["collisions"])
    assert all(len(v) == 0 for v in lone.collisions.values())


def test_same_seed_same_values_and_seed_matters(root):
    scene, _ = _scenes(root)["c3"]
    a = saltation.run(scene.with_(duration=3.0), seed=5)
    b = saltation.run(scene.with_(duration=3.0), seed=5)
    c = saltation.run(scene.with_(duration=3.0), seed=6)
    assert _no_wall(a.summary) == _no_wall(b.summary)
    assert _no_wall(a.summary) != _no_wall(c.summary)


def _dense_geometric():
    # tests/pair_collisions.rs, dense_geometric(""): 200 grains, the paper's uncapped
    # lognormal beta; at seed 1 the run must stop with the runaway error.
    t = saltation.TEMPLATE
    for old, new in [
        ("count = 1 ", "count = 200 "),
        ('schedule = "uniform"', 'schedule = "paper"'),
        ("height = 0.5              # bottom", "heights = [0.5, 2.0, 3.5, 5.0]  # bottom"),
        ("interval = 0.0 ", "interval = 0.04 "),
        ("w = 0.0                   # m/s", ""),
        ('model = "none"', 'model = "geometric"'),
        ("duration = 10.0", "duration = 1.5"),
    ]:
        assert old in t, old
        t = t.replace(old, new)
    return Scene.from_toml(t)


def test_runaway_and_integration_errors():
    with pytest.raises(saltation.RunawayError) as e:
        saltation.run(_dense_geometric(), seed=1)
    assert e.value.speed > 42.9 and e.value.beta > 1.0 and "beta_max" in str(e.value)
    # RK4 at dt = 5 ms, above the stability limit of a 50 um grain (tests/extremes.rs).
    tiny = Scene.from_toml(
        "duration = 0.3\n[flow]\nshear_velocity = 0.02\n[grains]\ndiameter = 50e-6\n"
        'density = 2650.0\n[integrator]\nmethod = "rk4"\ndt = 5e-3\n')
    with pytest.raises(saltation.IntegrationError) as e:
        saltation.run(tiny)
    assert e.value.particle == 0 and isinstance(e.value, saltation.SaltationError)


def test_bad_seed():
    with pytest.raises(saltation.ArgumentError):
        saltation.run(Scene.template(), seed=-1)
