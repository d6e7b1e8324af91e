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

# Every decade, so that SciPy's cost at a given error is read at the loosest tolerance that
# reaches it, not two decades tighter (the error is not monotone in rtol).
RTOLS = [1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11, 1e-12]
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
        print(f"{problem},{method},{rtol:.0e},{err:.3e},{nfev},{sec:.4e}")


if __name__ == "__main__":
    main()
