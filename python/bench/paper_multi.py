"""Times the paper's 30-grain scene (scenes/paper-multi.toml, 10 s, seed 1) from Python and
with the command line, interleaved, and prints the medians and their ratio. Not a test: the
machine's load moves both; the ratio of medians of interleaved repeats is what to read.

    python python/bench/paper_multi.py [--repeats 7] [--bin target/release/saltation]
                                       [--duration S]

Python: the wall time of `saltation.run(scene)` (simulation, the summary and the tables as
DataFrames or numpy arrays). CLI: the wall time of the `saltation run SCENE --out DIR`
process (start-up, simulation, the files). Both also report the simulation's own
`wall_seconds` (summary.json), the same code in both.
"""

import argparse
import json
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

import saltation

ROOT = Path(__file__).resolve().parents[2]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--bin", default=str(ROOT / "target" / "release" / "saltation"))
    ap.add_argument("--scene", default=str(ROOT / "scenes" / "paper-multi.toml"))
    ap.add_argument("--duration", type=float, default=None,
                    help="simulated time per grain (s); default the scene's (10 s)")
    a = ap.parse_args()
    scene = saltation.Scene.from_toml(a.scene)
    tmp = tempfile.TemporaryDirectory()
    if a.duration is not None:
        scene = scene.with_(duration=a.duration)
        a.scene = str(Path(tmp.name) / "scene.toml")
        scene.write(a.scene)
    py, py_sim, cli, cli_sim = [], [], [], []
    saltation.run(scene)  # warm-up (page cache, first import)
    with tempfile.TemporaryDirectory() as d:
        for i in range(a.repeats):
            t = time.perf_counter()
            r = saltation.run(scene)
            py.append(time.perf_counter() - t)
            py_sim.append(r.wall_seconds)
            out = Path(d) / f"cli{i}"
            t = time.perf_counter()
            subprocess.run([a.bin, "run", a.scene, "--out", str(out)], check=True,
                           capture_output=True)
            cli.append(time.perf_counter() - t)
            cli_sim.append(json.loads((out / "summary.json").read_text())["counters"]["wall_seconds"])
    m = statistics.median
    tmp.cleanup()
    print(f"{Path(a.scene).name}, {a.repeats} interleaved repeats, medians:")
    print(f"  Python saltation.run: {m(py):.3f} s (simulation {m(py_sim):.3f} s)")
    print(f"  CLI saltation run:    {m(cli):.3f} s (simulation {m(cli_sim):.3f} s)")
    print(f"  ratio Python/CLI: {m(py) / m(cli):.3f} (simulation alone {m(py_sim) / m(cli_sim):.3f})")


if __name__ == "__main__":
    main()
