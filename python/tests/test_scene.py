"""Scenes: from a path or text, the template, the dotted-key setter, and bad scenes raising
SceneError naming the field (a sample of the Rust tests' cases: tests/scenes.rs,
tests/scene_limits.rs)."""

from pathlib import Path

import pytest

import saltation
from saltation import Scene, SceneError

C3 = "scenes/C-3.toml"


def test_from_path_and_text_are_the_same_scene(root):
    p = root / C3
    a = Scene.from_toml(p)
    b = Scene.from_toml(str(p))
    c = Scene.from_toml(p.read_text())
    assert a == b == c
    # to_toml round-trips.
    assert Scene.from_toml(a.to_toml()) == a


def test_missing_file():
    with pytest.raises(FileNotFoundError):
        Scene.from_toml("no/such/scene.toml")


def test_template_is_c3_for_one_grain():
    t = Scene.template()
    n = t.numbers()
    assert n["shear_velocity"] == 0.0429
    assert "seed" in saltation.TEMPLATE and "#" in saltation.TEMPLATE
    assert "diameter = 0.006" in t.filled().to_toml()


def test_with_sets_dotted_keys_both_ways(root):
    s = Scene.from_toml(root / C3)
    a = s.with_({"grains.diameter": 0.004})
    b = s.with_(**{"grains.diameter": 0.004})
    assert a == b != s
    assert "diameter = 0.004" in a.to_toml()
    # The original is unchanged (scenes are immutable).
    assert "diameter = 0.006" in s.to_toml()
    # Top-level keys as keyword arguments; a whole section; integers for floats.
    c = s.with_(duration=3, seed=7).with_({"collision": {"model": "paper"}, "grains.count": 3,
                                           "grains.release.interval": 0.1})
    assert "duration = 3.0" in c.to_toml() and "seed = 7" in c.to_toml()
    assert "model = \"paper\"" in c.to_toml()
    # A method change needs no stale keys removed: defaults are not filled in.
    d = s.with_({"integrator": {"method": "rk4", "dt": 1e-4}})
    assert "rk4" in d.to_toml()


def test_with_t_star_sets_the_shear_velocity(root):
    s = Scene.from_toml(root / C3).with_(t_star=4.0)
    n = s.numbers()
    assert n["t_star"] == pytest.approx(4.0, rel=1e-12)
    assert n["shear_velocity"] == pytest.approx(0.0168 * 5 ** 0.5, rel=1e-12)
    with pytest.raises(SceneError) as e:
        Scene.from_toml(root / C3).with_({"t_star": 4.0, "flow.shear_velocity": 0.05})
    assert "overlap" in str(e.value)


def _field(text):
    with pytest.raises(SceneError) as e:
        Scene.from_toml(text)
    return e.value


def _c3_with(root, old, new):
    text = (root / C3).read_text()
    assert old in text
    return text.replace(old, new, 1)


@pytest.mark.parametrize(
    "old,new,field",
    [
        ("diameter = 0.006", "diameter = -0.006", "grains.diameter"),
        ("diameter = 0.006", "diameter = 0.0", "grains.diameter"),
        ("shear_velocity = 0.0429", "shear_velocity = inf", "flow.shear_velocity"),
        ("shear_velocity = 0.0429", "shear_velocity = -0.01", "flow.shear_velocity"),
        ("density = 1080.0", "density = 1000.0", "grains.density"),
        ("depth = 0.05", "depth = 0.004", "flow.depth"),
        ("rtol = 1e-6", "rtol = 1e-6\ndt = 1e-4", "integrator.dt, integrator.method"),
        ('method = "dopri5"', 'method = "rk4"', "integrator.rtol/atol, integrator.method"),
    ],
)
def test_bad_scene_names_the_field(root, old, new, field):
    e = _field(_c3_with(root, old, new))
    assert e.field == field
    assert field in str(e)
    assert isinstance(e, saltation.SaltationError) and isinstance(e, ValueError)


def test_invalid_has_value_and_allowed(root):
    e = _field(_c3_with(root, "diameter = 0.006", "diameter = -0.006"))
    assert e.value == "-0.006"
    assert e.allowed.startswith("must be in")
    # scene_limits.rs: a release height above the water surface, and x beyond 6 km.
    flow = "[flow]\nshear_velocity = 0.0429\ndepth = 0.05\n"
    e = _field(flow + "[grains.release]\nheight = 20\n")
    assert e.field == "grains.release.height" and e.value == "20"
    e = _field(flow + "[grains.release]\nx = 1e16\n")
    assert e.field == "grains.release.x" and "6e3 m" in e.allowed
    e = _field("")
    assert e.field == "flow.shear_velocity, flow.flume_width"


def test_unknown_key_is_a_parse_error(root):
    e = _field(_c3_with(root, "diameter = 0.006", "diamter = 0.006"))
    assert e.field is None and "diamter" in str(e)


def test_with_refuses_a_bad_value_naming_the_field(root):
    s = Scene.from_toml(root / C3)
    with pytest.raises(SceneError) as e:
        s.with_({"bed.friction": -1.0})
    assert e.value.field == "bed.friction"
    with pytest.raises(SceneError) as e:
        s.with_({"grains.diameter": float("nan")})
    assert e.value.field == "grains.diameter"
    with pytest.raises(TypeError):
        s.with_({"grains.diameter": object()})


def test_a_csv_release_is_read_beside_its_scene_file(tmp_path, monkeypatch):
    # grains.release.file is relative to the scene file when the scene is read from a path
    # (as `saltation run` reads it), whatever the working directory; from text, to the
    # working directory.
    sub = tmp_path / "scenes"
    sub.mkdir()
    (sub / "grains.csv").write_text("t,x,height,diameter\n0,0,0.5,\n0,0.02,1.0,0.004\n")
    (sub / "s.toml").write_text(
        'duration = 0.2\n[flow]\nshear_velocity = 0.0429\n'
        '[grains.release]\nschedule = "list"\nfile = "grains.csv"\n')
    monkeypatch.chdir(tmp_path)
    s = Scene.from_toml(sub / "s.toml")
    release = s.filled().to_toml()
    assert str(sub / "grains.csv") in release
    r = saltation.run(s)
    assert r.summary["scene"]["grains"]["count"] == 2
    with pytest.raises(SceneError, match="grains.release.file"):
        Scene.from_toml((sub / "s.toml").read_text())
