#!/usr/bin/env python3
"""Independent high-accuracy solutions of the canonical problems "flight" and "hop"
(force model "ref-2002", see docs/model.md) with SciPy's DOP853 — a different code and a
different (8th-order) method from anything in this crate.

The numbers this prints are pinned in tests/canonical_problems.rs. Re-run after any change to
the model specification:  python3 tools/reference_ref2002.py   (needs numpy and scipy).
Convergence check: the script solves at rtol 1e-12 and 1e-13 and prints the largest relative
difference, which bounds the reference's own error.
"""
import math
import numpy as np
from scipy.integrate import solve_ivp

g, rho, nu, kappa = 9.81, 1000.0, 1.0e-6, 0.41
D, s, ustar, S0, CL, Cm = 0.006, 1.08, 0.0429, 0.005, 0.2, 0.5
ks = D; z0 = ks / 30.0; Delta = 0.2 * D
V = math.pi * D**3 / 6.0; A = math.pi * D**2 / 4.0
rhos = s * rho; meff = (rhos + Cm * rho) * V; W = (rhos - rho) * V * g
sina = S0 / math.sqrt(1 + S0**2); cosa = 1 / math.sqrt(1 + S0**2)

def uf(z):
    return ustar / kappa * math.log(z / z0) if z > z0 else 0.0

def rhs(t, y):
    x, z, u, w = y
    ur, wr = uf(z) - u, -w
    vr = math.hypot(ur, wr)
    Re = vr * D / nu
    cdv = (24 * nu / D) * (1 + 0.15 * Re**0.687)
    if Re > 0:
        cdv += 0.42 * vr / (1 + 42500 * Re**-1.16)
    FDx, FDz = 0.5 * rho * A * cdv * ur, 0.5 * rho * A * cdv * wr
    uT, uB = uf(z + D / 2) - u, uf(z - D / 2) - u
    FL = 0.5 * rho * CL * A * (uT**2 - uB**2)
    return [u, w, (FDx + W * sina) / meff, (FDz + FL - W * cosa) / meff]

def flight(rtol):
    sol = solve_ivp(rhs, (0, 0.25), [0, 0.012, 0.10, 0.10], method="DOP853",
                    rtol=rtol, atol=rtol * 1e-3)
    return sol.y[:, -1]

def hop(rtol):
    zc = Delta + D / 2
    def bed(t, y): return y[1] - zc
    bed.terminal, bed.direction = True, -1
    def apex(t, y): return y[3]
    apex.direction = -1
    sol = solve_ivp(rhs, (0, 10), [0, zc, 0.15, 0.10], method="DOP853", rtol=rtol,
                    atol=rtol * 1e-3, events=[bed, apex], dense_output=True)
    te = sol.t_events[0][0]
    ta = sol.t_events[1][0]
    # solve_ivp locates events on DOP853's 7th-order dense output with brentq (xtol = rtol =
    # 4 eps), so no polishing is needed.
    return te, sol.sol(te), sol.sol(ta)[1]

if __name__ == "__main__":
    f12, f13 = flight(1e-12), flight(1e-13)
    print("flight state at t=0.25:", [float(v) for v in f13])
    print("  max rel diff rtol 1e-12 vs 1e-13:", max(abs(a - b) / abs(b) for a, b in zip(f12, f13)))
    h12, h13 = hop(1e-12), hop(1e-13)
    print("hop event_time:", float(h13[0]))
    print("hop state:", [float(v) for v in h13[1]])
    print("hop apex_z:", float(h13[2]))
    print("  rel diff event time:", abs(h12[0] - h13[0]) / h13[0], " apex:", abs(h12[2] - h13[2]) / h13[2])
