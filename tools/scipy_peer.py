#!/usr/bin/env python3
"""SciPy's peers on the canonical problems "hop" and "flight" (force model "ref-2002",
/work/shared/BENCHMARK.md, tools/reference_ref2002.py): RK45, DOP853 and LSODA of
scipy.integrate.solve_ivp at a ladder of tolerances (atol = rtol * 1e-3, the project's rule),
each timed as the median of several solves, with the error against the reference (SciPy's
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

RTOLS = [1e-4, 1e-6, 1e-8, 1e-10, 1e-12]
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
    te_ref = ref.hop(1e-13)[0]
    y_ref = ref.flight(1e-13)
    print(f"# scipy {scipy.__version__}, python {platform.python_version()}, "
          f"{platform.machine()} {platform.processor() or platform.platform()}, "
          f"{datetime.datetime.now(datetime.timezone.utc).strftime('%Y-%m-%d %H:%M UTC')}; "
          "seconds: median of 7 solves")
    print("problem,method,rtol,error,nfev,seconds")
    for method in METHODS:
        for rtol in RTOLS:
            (te, nfev), sec = timed(lambda: hop(method, rtol), 7)
            print(f"hop,{method},{rtol:.0e},{abs(te - te_ref) / te_ref:.3e},{nfev},{sec:.4e}")
            (y, nfev), sec = timed(lambda: flight(method, rtol), 7)
            err = max(abs(a - b) / abs(b) for a, b in zip(y, y_ref))
            print(f"flight,{method},{rtol:.0e},{err:.3e},{nfev},{sec:.4e}")
            sys.stdout.flush()


if __name__ == "__main__":
    main()
