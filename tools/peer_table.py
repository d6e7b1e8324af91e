#!/usr/bin/env python3
"""The README's work-precision table from figures/work_precision_peers.csv (the CSV that
`tools/scipy_peer.py --work-precision` writes): for each problem and goal error, each solver's
point at the loosest tolerance of the ladder from which on every tighter one reaches the goal
(the error is not monotone in rtol, and a user cannot know which loose tolerance happens to
land close), as `method rtol: RHS evaluations, µs per solve`, fastest first, then the ratios
of the best peer's time to our best.

Several CSVs (runs of the same ladder) are merged, each point keeping its fastest time;
`--write-merged OUT` writes the merged CSV (its header the runs' headers).

With `--slack F` the rule reads "reaches F × the goal": `--slack 1.1` forgives a tighter point
that misses by up to 10 % (the README quotes both readings where they differ).

Only the standard library. Run:
    python3 tools/peer_table.py figures/work_precision_peers.csv [--slack 1.1]
    python3 tools/peer_table.py run1.csv run2.csv --write-merged figures/work_precision_peers.csv
"""
import csv
import sys

GOALS = {"hop": [1e-8, 1e-10], "flight": [1e-8, 1e-10]}
FAMILIES = [("saltation", "saltation"), ("ode_solvers", "`ode_solvers`"), ("scipy", "SciPy")]


def load(paths):
    """The rows of one or more such CSVs; a point measured in several keeps its smallest time
    (the work and the error must agree: the same solve)."""
    rows, header = {}, []
    for path in paths:
        with open(path) as f:
            lines = f.read().splitlines()
        header += [l for l in lines if l.startswith("#")]
        for r in csv.DictReader([l for l in lines if not l.startswith("#")]):
            key = (r["problem"], r["solver"], float(r["rtol"]))
            p = (float(r["error"]), int(r["rhs_evals"]), float(r["seconds"]))
            if key in rows:
                q = rows[key]
                if q[:2] != p[:2]:
                    sys.exit(f"{key}: error/work differ between files: {q[:2]} vs {p[:2]}")
                p = min(p, q, key=lambda x: x[2])
            rows[key] = p
    header = list(dict.fromkeys(header))
    by_solver = {}
    for (problem, solver, rtol), (err, n, sec) in rows.items():
        by_solver.setdefault((problem, solver), []).append((rtol, err, n, sec))
    for v in by_solver.values():
        v.sort(key=lambda p: -p[0])  # loose to tight
    return by_solver, header


def at_goal(points, goal):
    """The loosest point from which on every tighter one has error <= goal, or None."""
    chosen = None
    for p in points:
        if p[1] > goal:
            chosen = None
        elif chosen is None:
            chosen = p
    return chosen


def fmt_rtol(r):
    """`1e-6`, as the README writes tolerances (Python writes `1e-06`)."""
    mant, exp = f"{r:.0e}".split("e")
    return f"{mant}e{int(exp)}"


def fmt_us(seconds):
    """Microseconds: one decimal below 1000, else whole with a thin space (`1 744`)."""
    us = seconds * 1e6
    return f"{us:.1f}" if us < 1000 else f"{us:,.0f}".replace(",", " ")


def main():
    args, slack, merged = sys.argv[1:], 1.0, None
    if "--slack" in args:
        i = args.index("--slack")
        slack = float(args[i + 1])
        del args[i:i + 2]
    if "--write-merged" in args:
        i = args.index("--write-merged")
        merged = args[i + 1]
        del args[i:i + 2]
    rows, header = load(args)
    if merged:
        with open(merged, "w") as f:
            for h in header:
                f.write(h + "\n")
            f.write("problem,solver,rtol,error,rhs_evals,seconds\n")
            for (problem, solver), points in rows.items():
                for rtol, err, n, sec in points:
                    f.write(f"{problem},{solver},{fmt_rtol(rtol)},{err:.3e},{n},{sec:.3e}\n")
    print("| problem, error ≤ | " + " | ".join(name for _, name in FAMILIES) + " |")
    print("|---" * (len(FAMILIES) + 1) + "|")
    ratios = []
    for problem, goals in GOALS.items():
        for goal in goals:
            cells, best = [], {}
            for fam, _ in FAMILIES:
                pts = []
                for (pr, solver), points in rows.items():
                    if pr != problem or not solver.startswith(fam + " "):
                        continue
                    p = at_goal(points, goal * slack)
                    if p is not None:
                        pts.append((p[3], solver[len(fam) + 1:], p))
                pts.sort()
                if pts:
                    best[fam] = pts[0][0]
                cells.append("; ".join(
                    f"{m} {fmt_rtol(p[0])}: {p[2]}, {fmt_us(p[3])}" for _, m, p in pts) or "—")
            print(f"| {problem}, {fmt_rtol(goal)} | " + " | ".join(cells) + " |")
            if "saltation" in best:
                for fam in ("ode_solvers", "scipy"):
                    if fam in best:
                        ratios.append(f"{problem} {fmt_rtol(goal)}: {fam} / ours = "
                                      f"{best[fam] / best['saltation']:.2f}")
    print()
    for r in ratios:
        print(r)


if __name__ == "__main__":
    main()
