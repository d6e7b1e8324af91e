#!/usr/bin/env python3
"""SciPy's peers on the canonical problems "hop" and "flight" (force model "ref-2002",
/work/shared/BENCHMARK.md, tools/reference_ref2002.py): RK45, DOP853 and LSODA of
scipy.integrate.solve_ivp at a ladder of tolerances (atol = rtol * 1e-3, the project's rule),
each timed as the median of 7 solves (the whole ladder is run `--rounds` times, default 3,
and each row keeps the smallest of its medians, so a burst of load on a shared machine does
not set a row; the load average before and after is printed in the header), with the error against the reference (SciPy's
DOP853 at rtol 1e-13): hop, the relative error of the landing (event) time; flight, the
largest relative error of the state at t = 0.25 s.

Not a build dependency and not run in CI. Run:
    python3 -m venv /tmp/sp && /tmp/sp/bin/pip install scipy
    /tmp/sp/bin/python tools/scipy_peer.py > figures/scipy_peer.csv (not in figures/accuracy/, which `saltation accuracy` owns as one set)

The work-precision table of the README (figures/work_precision_peers.csv) joins three runs:
    cargo build --release && cargo bench --bench hop_peers > hop_peers.csv
    python3 tools/scipy_peer.py --work-precision figures/scipy_peer.csv hop_peers.csv \
        > figures/work_precision_peers.csv
which runs `target/release/saltation bench-problem --repeat N --json` for our methods on both
problems over the same ladder, and takes the `ode_solvers` rows (hop) from the bench's CSV.
"""
import datetime
import os
import platform
import statistics
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import scipy  # noqa: E402
from scipy.integrate import solve_ivp  # noqa: E402

import reference_ref2002 as ref  # noqa: E402

# Tenths of decades, 1e-4 … 1e-12 (81 tolerances, 10^(−4 − k/10) to three digits), as
# benches/hop_peers.rs: each solver's cost at a given error is read from the points around it
# (tools/peer_table.py: a least-squares line through them, or the loosest tolerance from which
# on every tighter one reaches the error: the error is not monotone in rtol). Until 18 Dec a
# ladder of half decades (1 and 3 of each), on which our Dopri5's rtol 3e-6 happened to land
# at 6.8e-9 while 2.5e-6 lands at 1.5e-7: the threshold reading on it depended on the ladder.
RTOLS = [float(f"{10 ** (-4 - k / 10):.2e}") for k in range(81)]
METHODS = ["RK45", "DOP853", "LSODA"]


def hop(method, rtol):
    zc = ref.Delta + ref.D / 2

    def bed(t, y):
        return y[1] - zc

    bed.terminal, bed.direction = True, -1
    sol = solve_ivp(ref.rhs, (0, 10), [0, zc, 0.15, 0.10], method=method, rtol=rtol,
                    atol=rtol * 1e-3, events=[bed])
    return sol.t_events[0][0], sol.nfev


def flight(method, rtol):
    sol = solve_ivp(ref.rhs, (0, 0.25), [0, 0.012, 0.10, 0.10], method=method, rtol=rtol,
                    atol=rtol * 1e-3)
    return sol.y[:, -1], sol.nfev


def timed(f, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = f()
        times.append(time.perf_counter() - t0)
    return out, statistics.median(times)


def main():
    rounds = 3
    if "--rounds" in sys.argv:
        rounds = int(sys.argv[sys.argv.index("--rounds") + 1])
    te_ref = ref.hop(1e-13)[0]
    y_ref = ref.flight(1e-13)
    load0 = os.getloadavg()
    best = {}
    for _ in range(rounds):
        for method in METHODS:
            for rtol in RTOLS:
                (te, nfev), sec = timed(lambda: hop(method, rtol), 7)
                key = ("hop", method, rtol)
                err = abs(te - te_ref) / te_ref
                best[key] = (err, nfev, min(sec, best.get(key, (0, 0, sec))[2]))
                (y, nfev), sec = timed(lambda: flight(method, rtol), 7)
                err = max(abs(a - b) / abs(b) for a, b in zip(y, y_ref))
                key = ("flight", method, rtol)
                best[key] = (err, nfev, min(sec, best.get(key, (0, 0, sec))[2]))
    # The Python right-hand side alone, per call, at the hop's start (the floor of SciPy's
    # cost per evaluation; solve_ivp adds its own per-step overhead on top).
    y0 = [0.0, ref.Delta + ref.D / 2, 0.15, 0.10]
    rhs_best = float("inf")
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(20000):
            ref.rhs(0.1, y0)
        rhs_best = min(rhs_best, (time.perf_counter() - t0) / 20000)
    load1 = os.getloadavg()
    print(f"# scipy {scipy.__version__}, python {platform.python_version()}, "
          f"{platform.machine()} {platform.processor() or platform.platform()}, "
          f"{datetime.datetime.now(datetime.timezone.utc).strftime('%Y-%m-%d %H:%M UTC')}; "
          f"seconds: smallest over {rounds} rounds of the median of 7 solves; load average "
          f"(1 min) {load0[0]:.2f} before, {load1[0]:.2f} after; the Python RHS alone: "
          f"{rhs_best * 1e6:.2f} us per call (best of 5 x 20000)")
    print("problem,method,rtol,error,nfev,seconds")
    for (problem, method, rtol), (err, nfev, sec) in best.items():
        print(f"{problem},{method},{rtol:.2e},{err:.3e},{nfev},{sec:.4e}")


OURS = ["dopri5", "dop853", "rodas", "auto"]


def work_precision(scipy_csv, peers_csv):
    """Our methods (bench-problem), the ode_solvers rows of `peers_csv` and SciPy's rows of
    `scipy_csv`, as one CSV on stdout."""
    import json
    import subprocess

    te_ref = ref.hop(1e-13)[0]
    y_ref = ref.flight(1e-13)
    exe = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "target", "release",
                       "saltation")
    load0 = os.getloadavg()
    rows = []
    for problem in ["hop", "flight"]:
        for m in OURS:
            for rtol in RTOLS:
                if m == "rodas" and rtol < 1e-10:
                    continue  # order 4: tens of thousands of steps, nothing to learn
                repeat = 200 if m == "rodas" else 2000
                out = subprocess.run([exe, "bench-problem", "--problem", problem,
                                      "--integrator", m, "--rtol", f"{rtol:.2e}", "--repeat",
                                      str(repeat), "--json"], check=True, capture_output=True,
                                     text=True).stdout
                o = json.loads(out)
                if problem == "hop":
                    err = abs(o["event_time"] - te_ref) / te_ref
                else:
                    err = max(abs(a - b) / abs(b) for a, b in zip(o["state"], y_ref))
                rows.append(f"{problem},saltation {m},{rtol:.2e},{err:.3e},{o['rhs_evals']},"
                            f"{o['seconds_per_solve']:.3e}")
    load1 = os.getloadavg()
    with open(peers_csv) as f:
        peers = [l.strip() for l in f if l.startswith("hop,ode_solvers")]
    with open(scipy_csv) as f:
        lines = f.read().splitlines()
    scipy_head = lines[0].lstrip("# ")
    scipy_rows = []
    for l in lines[2:]:
        pr, meth, rtol, err, nfev, sec = l.split(",")
        scipy_rows.append(f"{pr},scipy {meth},{rtol},{err},{nfev},{float(sec):.3e}")
    print(f"# saltation: bench-problem --repeat 2000 (rodas 200) --json, load average (1 min) "
          f"{load0[0]:.2f} before, {load1[0]:.2f} after, "
          f"{datetime.datetime.now(datetime.timezone.utc).strftime('%Y-%m-%d %H:%M UTC')}; "
          f"ode_solvers: cargo bench --bench hop_peers ({os.path.basename(peers_csv)}); scipy: "
          f"tools/scipy_peer.py ({scipy_head}); error: hop relative landing-time error, "
          "flight largest relative state error, vs SciPy DOP853 at rtol 1e-13; 2 cores shared "
          "with other work: compare work (rhs_evals) first")
    print("problem,solver,rtol,error,rhs_evals,seconds")
    for r in rows + peers + scipy_rows:
        print(r)


if __name__ == "__main__":
    if "--work-precision" in sys.argv:
        i = sys.argv.index("--work-precision")
        work_precision(sys.argv[i + 1], sys.argv[i + 2])
    else:
        main()
