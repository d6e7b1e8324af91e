#!/usr/bin/env python3
"""The README's work-precision tables from figures/work_precision_peers.csv (the CSV that
`tools/scipy_peer.py --work-precision` writes; a ladder of tenths of decades): for each
problem and goal error, each solver's cost at the goal, fastest first, then the ratios of the
best peer's time to our best. Two readings (`--rule`):

- `fit` (the default): least-squares lines of ln(RHS evaluations) and ln(seconds) against
  ln(error) through the solver's points within a decade of the goal (at least five, with
  points on both sides of it), evaluated at the goal, as `method: RHS evaluations, µs per
  solve` (the cost a tolerance that lands at the goal takes, typically: the error is not
  monotone in rtol, and the line averages over where the points happen to land);
- `threshold`: the point at the loosest tolerance of the ladder from which on every tighter
  one reaches the goal (what a user who picks any tighter tolerance is sure to get), as
  `method rtol: RHS evaluations, µs per solve`. On a ladder of half decades this reading
  depended on which tolerances the ladder held (until 18 Dec: our Dopri5's rtol 3e-6 lands at
  6.8e-9, its 2.5e-6 at 1.5e-7).

Several CSVs (runs of the same ladder) are merged, each point keeping its fastest time;
`--write-merged OUT` writes the merged CSV (its header the runs' headers).

With `--slack F` the threshold rule reads "reaches F × the goal": `--slack 1.1` forgives a tighter point
that misses by up to 10 % (the README quotes both readings where they differ).

Only the standard library. Run:
    python3 tools/peer_table.py figures/work_precision_peers.csv [--rule threshold [--slack 1.1]]
    python3 tools/peer_table.py run1.csv run2.csv --write-merged figures/work_precision_peers.csv
"""
import csv
import math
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


FIT_SPAN = 10.0  # the fit's points: errors within this factor of the goal
FIT_MIN = 5


def fitted(points, goal):
    """`(rtol, goal, RHS evaluations, seconds)` at the goal by the least-squares lines
    through the points near it (`rtol` None: a reading between tolerances), or None."""
    near = [p for p in points if p[1] > 0 and goal / FIT_SPAN <= p[1] <= goal * FIT_SPAN]
    if len(near) < FIT_MIN or all(p[1] > goal for p in near) or all(p[1] <= goal for p in near):
        return None
    xs = [math.log(p[1]) for p in near]
    mx = sum(xs) / len(xs)
    sxx = sum((x - mx) ** 2 for x in xs)

    def at_goal(ys):
        my = sum(ys) / len(ys)
        slope = sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sxx
        return math.exp(my + slope * (math.log(goal) - mx))

    return (None, goal, at_goal([math.log(p[2]) for p in near]),
            at_goal([math.log(p[3]) for p in near]))


def fmt_rtol(r):
    """`1e-6`, `1.26e-6`, as the README writes tolerances (Python writes `1e-06`)."""
    mant, exp = f"{r:.2e}".split("e")
    mant = mant.rstrip("0").rstrip(".")
    return f"{mant}e{int(exp)}"


def fmt_us(seconds):
    """Microseconds: one decimal below 1000, else whole with a thin space (`1 744`)."""
    us = seconds * 1e6
    return f"{us:.1f}" if us < 1000 else f"{us:,.0f}".replace(",", " ")


def main():
    args, slack, merged, rule = sys.argv[1:], 1.0, None, "fit"
    if "--rule" in args:
        i = args.index("--rule")
        rule = args[i + 1]
        del args[i:i + 2]
        if rule not in ("fit", "threshold"):
            sys.exit(f"--rule {rule}: not one of fit, threshold")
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
                    if rule == "fit":
                        p = fitted(points, goal)
                    else:
                        p = at_goal(points, goal * slack)
                    if p is not None:
                        pts.append((p[3], solver[len(fam) + 1:], p))
                pts.sort()
                if pts:
                    best[fam] = pts[0][0]
                cells.append("; ".join(
                    f"{m}: {p[2]:.0f}, {fmt_us(p[3])}" if p[0] is None else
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
