"""Refusals name the Python call's own keywords and functions, not the command line's flags
(review of trial 12: `calibrate(k_threshold=-1)` said "--k-threshold = -1", `merge(fit=[...])`
said "--fit ...", `sweep` said "use an empty or new --out"), and numbers are echoed short
(`beta_max=1e300` printed 301 digits)."""

import re

import pytest

import saltation

SWEEP = """
seeds = 1
[scene]
duration = 0.2
[scene.flow]
shear_velocity = 0.0429
[scene.grains]
diameter = 0.006
density = 2650.0
"""


def no_flag(msg: str) -> None:
    assert not re.search(r"(^|\s|`)--[a-z]", msg), msg


def test_argument_errors_name_the_keyword(tmp_path):
    cases = [
        (lambda: saltation.calibrate(tmp_path / "x.csv", k_threshold=-1), "k_threshold = -1:"),
        (lambda: saltation.calibrate(tmp_path / "x.csv", noise=0.9), "noise = 0.9:"),
        (lambda: saltation.calibrate(tmp_path / "x.csv", method="bogus"), "method = bogus:"),
        (lambda: saltation.reproduce(tmp_path / "r", seeds=0), "seeds = 0:"),
        (lambda: saltation.reproduce(tmp_path / "r", beta_max=-1.0), "beta_max = -1:"),
        (lambda: saltation.reproduce(tmp_path / "r", beta_max=1e300), "beta_max = 1e300:"),
        (lambda: saltation.reproduce(tmp_path / "r", preset="nope"), "preset = nope:"),
        (lambda: saltation.numbers(-0.001, 1080.0), "diameter = -0.001:"),
    ]
    for call, start in cases:
        with pytest.raises(saltation.ArgumentError) as e:
            call()
        msg = str(e.value)
        assert msg.startswith(start), msg
        no_flag(msg)
        assert len(msg) < 300, msg
    assert not (tmp_path / "r").exists()


def test_a_preset_that_sets_beta_refuses_beta_max_as_the_cli_does(tmp_path):
    """The CLI refuses `--preset beta-cap-1 --beta-max 2` before it runs; Python ran into a
    sweep-point error about `collision.beta_max` set twice."""
    with pytest.raises(saltation.ArgumentError) as e:
        saltation.reproduce(tmp_path / "r", beta_max=2.0, preset="beta-cap-1")
    msg = str(e.value)
    assert "sets β itself" in msg and "beta_max" in msg, msg
    no_flag(msg)
    assert not (tmp_path / "r").exists()


def test_sweep_and_merge_refusals_name_the_python_arguments(tmp_path):
    sw = tmp_path / "sw.toml"
    sw.write_text(SWEEP)
    junk = tmp_path / "junk"
    junk.mkdir()
    (junk / "x").write_text("")
    with pytest.raises(saltation.SaltationError) as e:
        saltation.sweep(sw, junk)
    assert "empty or new out directory" in str(e.value)
    no_flag(str(e.value))
    out = tmp_path / "out"
    saltation.sweep(sw, out)
    other = tmp_path / "sw2.toml"
    other.write_text(SWEEP.replace("duration = 0.2", "duration = 0.3"))
    with pytest.raises(saltation.SaltationError) as e:
        saltation.sweep(other, out)
    assert "another out directory" in str(e.value)
    no_flag(str(e.value))
    with pytest.raises(saltation.SaltationError) as e:
        saltation.merge(out, fit=["stats.nosuch"])
    assert str(e.value).startswith('fit "stats.nosuch": not a statistic'), str(e.value)
    with pytest.raises(saltation.SaltationError) as e:
        saltation.merge(out, fit=["stats.sh_over_d.mean"])
    assert str(e.value).startswith('fit "stats.sh_over_d.mean": '), str(e.value)
    assert "at least 4 points" in str(e.value)
    with pytest.raises(saltation.SaltationError) as e:
        saltation.merge(junk)
    assert "saltation.sweep(file, out) makes one" in str(e.value)
    for msg in [str(e.value)]:
        no_flag(msg)
