"""numbers, calibrate, sweep/merge and reproduce give what the command line gives, and
examples/notebook.py runs headless."""

import json
import os
import subprocess
import sys

import pytest

import saltation

from conftest import run_cli


def test_numbers_equal_the_cli(cli):
    args = dict(diameter=0.006, density=1080.0, flume_width=0.30, depth=0.05, slope=0.005)
    r = run_cli(cli, "numbers", "--diameter", "0.006", "--density", "1080", "--flume-width",
                "0.30", "--depth", "0.05", "--slope", "0.005", "--json")
    assert saltation.numbers(**args) == json.loads(r.stdout)
    n = saltation.numbers(0.006, 1080.0)
    assert n["theta"] is None and n["d_star"] > 0
    with pytest.raises(saltation.ArgumentError) as e:
        saltation.numbers(-0.001, 1080.0)
    assert e.value.field == "diameter" and "must be in" in e.value.allowed
    with pytest.raises(saltation.ArgumentError) as e:
        saltation.numbers(0.006, 1080.0, shear_velocity=0.04, flume_width=0.3, depth=0.05,
                          slope=0.005)
    assert "give one of them" in str(e.value)


def test_calibrate_equals_the_cli_from_a_path_and_a_dataframe(cli, tmp_path):
    m = tmp_path / "m.csv"
    m.write_text(run_cli(cli, "synth-collisions", "--n", "300", "--seed", "4",
                         "--noise", "0.01").stdout)
    want = json.loads(run_cli(cli, "calibrate", str(m), "--json", "--resamples", "100").stdout)
    assert saltation.calibrate(m, resamples=100) == want
    assert saltation.calibrate(str(m), resamples=100, out=tmp_path / "cal") == want
    assert (tmp_path / "cal" / "collision.toml").is_file()
    pd = pytest.importorskip("pandas")
    # Exact float parsing: pandas 3's default, an option before (deprecated in 3).
    exact = {} if int(pd.__version__.split(".")[0]) >= 3 else {"float_precision": "round_trip"}
    df = pd.read_csv(m, **exact)
    assert saltation.calibrate(df, resamples=100) == want
    with pytest.raises(saltation.ArgumentError) as e:
        saltation.calibrate(m, k_threshold=-1)
    assert e.value.field == "k_threshold"


SWEEP = """
seeds = 2
[scene]
duration = 1.0
[scene.flow]
shear_velocity = 0.0429
critical_shear_velocity = 0.0168
depth = 0.05
[scene.grains]
density = 1080.0
[axes]
"grains.diameter" = [0.004, 0.006]
"""


def test_sweep_and_merge_equal_the_cli(cli, tmp_path):
    f = tmp_path / "sweep.toml"
    f.write_text(SWEEP)
    rep = saltation.sweep(f, tmp_path / "py")
    assert rep == {"runs": 4, "skipped": 0, "done": 4, "failed": 0}
    assert saltation.sweep(f, tmp_path / "py")["skipped"] == 4  # resumes
    m = saltation.merge(tmp_path / "py", fit=[])
    assert (m["runs"], m["failed"], m["points"]) == (4, 0, 2)
    run_cli(cli, "sweep", str(f), "--out", str(tmp_path / "cli"))
    run_cli(cli, "merge", str(tmp_path / "cli"))
    for name in ["runs.csv", "points.csv"]:
        assert (tmp_path / "py" / name).read_bytes() == (tmp_path / "cli" / name).read_bytes()
    bad = tmp_path / "bad.toml"
    bad.write_text(SWEEP.replace("[0.004, 0.006]", "[0.004, -0.001]"))
    with pytest.raises(saltation.SceneError) as e:
        saltation.sweep(bad, tmp_path / "bad")
    assert e.value.field == "grains.diameter"


def test_reproduce_quick_writes_its_files_or_nothing(tmp_path):
    out = tmp_path / "fig"
    r = saltation.reproduce(out=out, quick=True, seeds=1)
    assert sorted(p.name for p in out.iterdir()) == sorted(
        ["fig11.png", "fig12.png", "fig13.png", "fig_published.png", "report.json", "report.md"])
    assert r == json.loads((out / "report.json").read_text())
    assert len(r["runs"]) > 0
    with pytest.raises(saltation.ArgumentError):
        saltation.reproduce(seeds=0)


def test_notebook_example_runs_headless(root, tmp_path):
    env = dict(os.environ, MPLBACKEND="Agg")
    r = subprocess.run([sys.executable, str(root / "examples" / "notebook.py")], cwd=tmp_path,
                       env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "mean SH/D" in r.stdout
