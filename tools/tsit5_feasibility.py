#!/usr/bin/env python3
"""Would Tsitouras' 5(4) pair (Tsit5, DifferentialEquations.jl's default) reach the canonical
hop's landing-time errors with fewer RHS evaluations than Dormand–Prince 5(4) (issue 15)? A
pure-Python prototype (no numpy), run once to decide before implementing. It said yes (about
11 % fewer at 1e-8, fitted); the method built in Rust on Dopri5's code and measured with the
real driver said no (docs/model.md §1.6, 18 Dec 2026), so it was not kept.

Both methods run in the same adaptive driver: Hairer's RMS norm over atol + rtol·max(|y0|,
|y1|) with atol = rtol·1e-3, HINIT of order 5, exponent 1/5, safety 0.85, ratio limits 0.2…10,
no growth after a rejection, and Gustafsson's predictive term on accepted steps (as
src/integrators/dopri5.rs's default; err_old floored at 1e-4). The landing (first downward
crossing of z = Δ + D/2) is located by Illinois iterations on each method's own order-4
interpolant over the crossing step (Shampine's for Dormand–Prince, dopri5.f's CONTD5;
Tsitouras' b_i(θ)). RHS counts are of the stepping alone. The hop's RHS and the reference
landing time are tools/vern_feasibility.py's.

Tableaux: Dormand–Prince as src/integrators/dopri5.rs; Tsit5 from Tsitouras (2011), "Runge–
Kutta pairs of order 5(4) satisfying only the first column simplifying assumption", Comput.
Math. Appl. 62(2), 770–775, Table 1 (c, a, b, b − b̂) and its interpolant's coefficients
(b_i(θ) as polynomials in θ), in double precision; the order conditions are checked
numerically before use.

    python3 tools/tsit5_feasibility.py
"""
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import vern_feasibility as vf  # noqa: E402  (the hop's RHS, HINIT, the norm, check_order)

# Dormand–Prince 5(4): c, a, b (= the last row), b − b̂, and Shampine's dense coefficients.
DP_C = [0, 0.2, 0.3, 0.8, 8 / 9, 1, 1]
DP_A = [[0.0] * 7 for _ in range(7)]
DP_A[1][:1] = [0.2]
DP_A[2][:2] = [3 / 40, 9 / 40]
DP_A[3][:3] = [44 / 45, -56 / 15, 32 / 9]
DP_A[4][:4] = [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729]
DP_A[5][:5] = [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656]
DP_A[6][:6] = [35 / 384, 0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84]
DP_B = DP_A[6][:6] + [0.0]
DP_E = [71 / 57600, 0, -71 / 16695, 71 / 1920, -17253 / 339200, 22 / 525, -1 / 40]
DP_D = [-12715105075 / 11282082432, 0, 87487479700 / 32700410799,
        -10690763975 / 1880347072, 701980252875 / 199316789632, -1453857185 / 822651844,
        69997945 / 29380423]

# Tsitouras 5(4).
TS_C = [0, 0.161, 0.327, 0.9, 0.9800255409045097, 1, 1]
TS_A = [[0.0] * 7 for _ in range(7)]
TS_A[1][:1] = [0.161]
TS_A[2][:2] = [-0.008480655492356989, 0.335480655492357]
TS_A[3][:3] = [2.8971530571054935, -6.359448489975075, 4.3622954328695815]
TS_A[4][:4] = [5.325864828439257, -11.748883564062828, 7.4955393428898365,
               -0.09249506636175525]
TS_A[5][:5] = [5.86145544294642, -12.92096931784711, 8.159367898576159, -0.071584973281401,
               -0.028269050394068383]
TS_A[6][:6] = [0.09646076681806523, 0.01, 0.4798896504144996, 1.379008574103742,
               -3.290069515436081, 2.324710524099774]
TS_B = TS_A[6][:6] + [0.0]
TS_E = [-0.00178001105222577714, -0.0008164344596567469, 0.007880878010261995,
        -0.1447110071732629, 0.5823571654525552, -0.45808210592918697, 0.015151515151515152]
# b_i(θ) = Σ_j R[i][j] θ^(j+1), j = 0..3.
TS_R = [[1.0, -2.763706197274826, 2.9132554618219126, -1.0530884977290216],
        [0.0, 0.13169999999999998, -0.2234, 0.1017],
        [0.0, 3.9302962368947516, -5.941033872131505, 2.490627285651253],
        [0.0, -12.411077166933676, 30.33818863028232, -16.548102889244902],
        [0.0, 37.50931341651104, -88.1789048947664, 47.37952196281928],
        [0.0, -27.896526289197286, 65.09189467479366, -34.87065786149661],
        [0.0, 1.5, -4.0, 2.5]]


class Pair:
    def __init__(self, name, A, c, b, e):
        self.name, self.A, self.c, self.b, self.e = name, A, c, b, e

    def step(self, t, y, h, f0, rtol, atol):
        k = [f0]
        for i in range(1, 7):
            yi = [y[n] + h * sum(self.A[i][j] * k[j][n] for j in range(i)) for n in range(4)]
            k.append(vf.rhs(t + self.c[i] * h, yi))
        y1 = [y[n] + h * sum(self.b[i] * k[i][n] for i in range(7)) for n in range(4)]
        e = [h * sum(self.e[i] * k[i][n] for i in range(7)) for n in range(4)]
        return y1, math.sqrt(vf.norm2(e, y, y1, rtol, atol) / 4), k

    def dense(self, th, y0, y1, k, h, n):
        if self.name == "dopri5":
            yd = y1[n] - y0[n]
            bs = h * k[0][n] - yd
            r4 = yd - h * k[6][n] - bs
            r5 = h * sum(DP_D[i] * k[i][n] for i in range(7))
            th1 = 1 - th
            return y0[n] + th * (yd + th1 * (bs + th * (r4 + th1 * r5)))
        bt = [sum(TS_R[i][j] * th ** (j + 1) for j in range(4)) for i in range(7)]
        return y0[n] + h * sum(bt[i] * k[i][n] for i in range(7))


def hop(m, rtol, safety=0.85):
    """Landing time, RHS evaluations, accepted and rejected steps."""
    atol = rtol * 1e-3
    t, y = 0.0, [0.0, vf.ZC, 0.15, 0.10]
    vf.NF[0] = 0
    f0 = vf.rhs(t, y)
    h = vf.hinit(y, f0, rtol, atol, 5)
    acc = rej = 0
    rejected = False
    h_old = err_old = None
    while True:
        y1, e, k = m.step(t, y, h, f0, rtol, atol)
        fac11 = e ** 0.2 if e > 0 else 0.0
        fac = max(1 / 10, min(1 / 0.2, fac11 / safety))
        if e <= 1.0:
            if h_old is not None:
                gus = (h_old / h) * (e * e / err_old) ** 0.2 / safety
                fac = max(fac, max(1 / 10, min(1 / 0.2, gus)))
            h_old, err_old = h, max(e, 1e-4)
            acc += 1
            if y1[1] < vf.ZC and y1[3] < 0:
                a, b, ga, gb, side = 0.0, 1.0, y[1] - vf.ZC, y1[1] - vf.ZC, 0
                for _ in range(200):  # Illinois on the interpolant, θ ∈ [0, 1]
                    tm = a - ga * (b - a) / (gb - ga)
                    gm = m.dense(tm, y, y1, k, h, 1) - vf.ZC
                    if gm * gb > 0:
                        b, gb = tm, gm
                        if side == -1:
                            ga /= 2
                        side = -1
                    else:
                        a, ga = tm, gm
                        if side == 1:
                            gb /= 2
                        side = 1
                    if abs(b - a) < 1e-16 or gm == 0:
                        break
                return t + tm * h, vf.NF[0], acc, rej
            f0 = k[6]
            h_new = h / fac
            if rejected:
                h_new = min(h_new, h)
            t, y, h, rejected = t + h, y1, h_new, False
        else:
            rej += 1
            rejected = True
            h = h / min(1 / 0.2, fac11 / safety)


def main():
    vf.check_order("Dormand-Prince", DP_A, DP_C, DP_B, 5)
    vf.check_order("Tsit5", TS_A, TS_C, TS_B, 5)
    pairs = [Pair("dopri5", DP_A, DP_C, DP_B, DP_E), Pair("tsit5", TS_A, TS_C, TS_B, TS_E)]
    print("method,rtol,error,rhs_stepping,accepted,rejected")
    summary = []
    for m in pairs:
        rows = []
        for k in range(81):  # tenths of decades, 1e-3 … 1e-11
            rtol = 10.0 ** (-3 - k / 10)
            te, nf, acc, rej = hop(m, rtol)
            rows.append((rtol, abs(te - vf.REF_TE) / vf.REF_TE, nf, acc, rej))
            print(f"{m.name},{rtol:.2e},{rows[-1][1]:.3e},{nf},{acc},{rej}")
        for goal in (1e-8, 1e-10):
            r = next((r for i, r in enumerate(rows) if all(x[1] <= goal for x in rows[i:])))
            summary.append(f"# {m.name} at {goal:.0e} (threshold): rtol {r[0]:.2e}, error "
                           f"{r[1]:.2e}, {r[2]} RHS ({r[3]} accepted, {r[4]} rejected)")
    print("\n".join(summary))


if __name__ == "__main__":
    main()
