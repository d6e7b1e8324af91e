'''Trial 20 (18 Dec): a hydraulic engineer tries today's lasting contacts from the bindings.
`saltation.run` of trial 19's pinned scene (a 2 cm grain descending on a 0.5 mm grain near the
bed, geometric response, beta <= 1) ended mid-chatter (7.4575e-4 s), against the command line's
files for the same scene (`tests/trial20.rs` checks those files against each other).

Expected (python/README.md:61-72: `summary` is "summary.json as a dict", `hops` is "hops.csv";
README.md:192-197 and docs/model.md:1308-1319 for the keys and the rule) and seen: the summary
has `collisions.lasting_contacts` (1), `hops_in_lasting_contacts` and `lasting_contact_list`
(the pair 0-1) and equals the command line's summary.json apart from `wall_seconds`; `hops.counted`
equals hops.csv's and the rule recomputed from the rows and the listed span; no counted hop is
in the span. Findings: none here (the note's wording is `tests/trial20.rs`'s finding; the
bindings print no note, which python/README.md does not promise).
'''

import json
import subprocess

import pytest

import saltation

np = pytest.importorskip("numpy")
pd = pytest.importorskip("pandas")

PINNED = """seed = 5
duration = 7.4575e-4
[flow]
shear_velocity = 0.15
depth = 0.2
[grains]
diameter = 0.006
density = 1080.0
[grains.release]
schedule = "list"
[[grains.release.grain]]
t = 0.0
x = 0.0
height = 0.0435
u = 1.554497
w = -0.496535
diameter = 0.02
density = 2650.0
[[grains.release.grain]]
t = 0.0
x = 0.000368
height = 0.018
u = 0.899758
w = 0.260493
diameter = 0.0005
density = 1080.0
[bed]
diameter = 0.006
[collision]
model = "geometric"
beta_max = 1.0
"""


@pytest.fixture(scope="module")
def both(tmp_path_factory, cli):
    d = tmp_path_factory.mktemp("pinned")
    scene = d / "pin.toml"
    scene.write_text(PINNED)
    out = d / "cli"
    r = subprocess.run([str(cli), "run", str(scene), "--out", str(out)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return saltation.run(str(scene)), out, r.stderr


def test_summary_has_the_lasting_contact_keys_as_the_command_line(both):
    run, out, _ = both
    c = run.summary["collisions"]
    for k in ("lasting_contacts", "hops_in_lasting_contacts", "lasting_contact_list"):
        assert k in c, list(c)
    assert c["lasting_contacts"] == 1
    (l,) = c["lasting_contact_list"]
    assert (l["a"], l["b"]) == (0, 1)
    assert l["contacts"] >= 1000 and l["collisions"] == l["contacts"]
    cli = json.loads((out / "summary.json").read_text())
    a, b = dict(run.summary), cli
    a["counters"] = {k: v for k, v in a["counters"].items() if k != "wall_seconds"}
    b["counters"] = {k: v for k, v in b["counters"].items() if k != "wall_seconds"}
    assert a == b


def test_hops_counted_follow_the_rule_and_the_span(both):
    run, out, _ = both
    h = run.hops
    cli = pd.read_csv(out / "hops.csv")
    assert len(h) == len(cli)
    assert (h["counted"].to_numpy() == cli["counted"].to_numpy()).all()
    (l,) = run.summary["collisions"]["lasting_contact_list"]
    # Contact hops (docs/model.md §3.5, since trial 21): a collision in a hop shorter than
    # 1e-4 sqrt(D/g), D each grain's own (grain 0: 2 cm, grain 1: 0.5 mm), are not counted.
    d = np.where(h["particle"] == 0, 0.02, 0.0005)
    contact = (h["pair_collisions"] > 0) & (h["duration"] < 1e-4 * np.sqrt(d / 9.81))
    rule = (h["hop"] >= 3) & ~h["relaunched"] & ~h["cut"] & ~contact
    over = (h["particle"].isin([l["a"], l["b"]]) & (h["t_impact"] > l["t_first"])
            & (h["t_takeoff"] <= l["t_last"] + 1e-3))
    assert (h["counted"] == (rule & ~over)).all()
    taken = int((rule & over).sum())
    assert taken == run.summary["collisions"]["hops_in_lasting_contacts"] == l["hops_not_counted"]
    # the chatter's bounces (under 1 ns), none counted
    assert int((over & (h["duration"] < 1e-9) & ~h["counted"]).sum()) > 30000
    assert int(h["counted"].sum()) == run.summary["stats"]["sh_over_d"]["n"]
    assert len(run.collisions) == run.summary["collisions"]["count"]
