#!/usr/bin/env python3
"""Would Verner's "most efficient" pairs reach the canonical hop's landing-time errors of 1e-8
and 1e-10 with fewer RHS evaluations than DOP853 (issue 15)? A pure-Python prototype (no
numpy), run once to decide before implementing; docs/model.md §1.6 has its result.

Every method runs in the same adaptive driver: Hairer's RMS norm over atol + rtol·max(|y0|,
|y1|) with atol = rtol·1e-3, HINIT with the method's order, the step-size control of dop853.f
(safety 0.9, no growth after a rejection; ratio limits 1/3…6 for DOP853, 0.2…10 for Verner's,
exponent 1/(q+1) with q the embedded order, DOP853's 1/8 on its combined 5/3 estimate), with or
without Gustafsson's predictive term (as src/integrators/dop853.rs and dopri5.rs, err_old
floored at 1e-2). The hop's RHS is tools/scipy_peer.py's (tools/reference_ref2002.py). The
landing (first downward crossing of z = Δ + D/2) is located by secant/Illinois iterations on
re-steps of the crossing step from its start (not counted: it measures the method's own
accuracy at the event; a continuous output adds its extra stages on the event steps: DOP853 3,
Vern7 6, Vern9 10). RHS counts are of the stepping alone: stages of accepted and rejected
attempts, the derivative at each new point, and HINIT's one.

"At an error" is the loosest rtol of the decade ladder 1e-4 … 1e-12 from which on every
tighter one reaches it (the README's rule).

Tableaux (not in this repository): DOP853 from src/integrators/dop853.rs (the Rust literals);
Vern7 ("RKV76.IIa.Efficient", J. Verner's SFU page) from a copy of jacobwilliams/rklib's
`rkv76e` (Fortran: a_i nodes, b_ij coupling, c_i 7th-order and d_i 6th-order weights); Vern9
("RKV98.IIa.Efficient", Verner 2010) from vlovero/PyODEPack's pyodepack/include/verner98e.h
(c_i, b_i, d_i = low − high, a_i_j; its first 16 stages). The order conditions are checked
numerically (row sums, quadrature to the order, a few non-quadrature trees) before use.

    python3 tools/vern_feasibility.py RKLIB_FILE_WITH_rkv76e VERNER98E_H
"""
import math
import os
import re
import sys

REF_TE = 0.4555812097629946  # SCIPY_HOP_EVENT_TIME, src/studies/accuracy.rs
g, rho, nu, kappa = 9.81, 1000.0, 1.0e-6, 0.41
D, s, ustar, S0, CL, Cm = 0.006, 1.08, 0.0429, 0.005, 0.2, 0.5
ks = D
z0 = ks / 30.0
Delta = 0.2 * D
V = math.pi * D**3 / 6.0
A = math.pi * D**2 / 4.0
rhos = s * rho
meff = (rhos + Cm * rho) * V
W = (rhos - rho) * V * g
sina = S0 / math.sqrt(1 + S0**2)
cosa = 1 / math.sqrt(1 + S0**2)
ZC = Delta + D / 2
NF = [0]


def uf(z):
    return ustar / kappa * math.log(z / z0) if z > z0 else 0.0


def rhs(t, y):
    NF[0] += 1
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


def parse_rklib_vern7(path):
    txt = open(path).read()
    i = txt.find("module procedure rkv76e\n")
    if i >= 0:
        txt = txt[i:txt.index("end procedure rkv76e", i)]
    vals = {m.group(1): float(m.group(2)) for m in
            re.finditer(r"::\s*(\w+)\s*=\s*([-+.\deE]+)_wp", txt)}
    s_ = 10
    Am = [[0.0] * s_ for _ in range(s_)]
    c = [0.0] + [1.0] * (s_ - 1)  # stages 9 and 10 are at t + h
    b, bl = [0.0] * s_, [0.0] * s_
    for k, v in vals.items():
        if k[0] == "a":
            c[int(k[1:]) - 1] = v
        elif k[0] == "b":
            ij = k[1:]
            i_, j_ = (int(ij[:2]), int(ij[2:])) if ij.startswith("10") else (int(ij[0]), int(ij[1:]))
            Am[i_ - 1][j_ - 1] = v
        elif k[0] == "c":
            b[int(k[1:]) - 1] = v
        elif k[0] == "d":
            bl[int(k[1:]) - 1] = v
    return Am, c, b, [b[i] - bl[i] for i in range(s_)]


def parse_pyodepack_vern9(path):
    txt = open(path).read()
    vals = {m.group(1): float(m.group(2)) for m in
            re.finditer(r"double\s+(\w+)\s*=\s*([-+.\deE]+);", txt)}
    s_ = 16
    Am = [[0.0] * s_ for _ in range(s_)]
    c = [vals[f"c{i + 1}"] for i in range(s_)]
    b = [vals[f"b{i + 1}"] for i in range(s_)]
    e = [-vals[f"d{i + 1}"] for i in range(s_)]  # d = low − high
    for k, v in vals.items():
        m = re.fullmatch(r"a(\d+)_(\d+)", k)
        if m and int(m.group(1)) <= s_:
            Am[int(m.group(1)) - 1][int(m.group(2)) - 1] = v
    return Am, c, b, e


def parse_dop853(path):
    v = {m.group(1): float(m.group(2)) for m in
         re.finditer(r"const (\w+): f64 = ([-+.\deE]+);", open(path).read())}
    s_ = 12
    Am = [[0.0] * s_ for _ in range(s_)]
    c = [0.0] * s_
    for i in range(2, 13):
        c[i - 1] = v.get(f"C{i}", 1.0 if i == 12 else 0.0)
        for j in range(1, i):
            Am[i - 1][j - 1] = v.get(f"A{i}{j}", 0.0)
    b = [v.get(f"B{i}", 0.0) for i in range(1, 13)]
    er = [v.get(f"ER{i}", 0.0) for i in range(1, 13)]
    return Am, c, b, (er, [v["BHH1"], v["BHH2"], v["BHH3"]])


def check_order(name, Am, c, b, p):
    s_ = len(b)
    Ac = lambda x: [sum(Am[i][j] * x[j] for j in range(s_)) for i in range(s_)]
    dot = lambda x: sum(bi * xi for bi, xi in zip(b, x))
    res = [max(abs(sum(Am[i]) - c[i]) for i in range(s_))]
    res += [abs(dot([ci ** (k - 1) for ci in c]) - 1 / k) for k in range(1, p + 1)]
    res += [abs(dot(Ac([cj ** k for cj in c])) - 1 / ((k + 1) * (k + 2))) for k in range(1, p - 1)]
    res += [abs(dot(Ac(Ac(c))) - 1 / 24)]
    worst = max(res)
    nxt = abs(dot([ci ** p for ci in c]) - 1 / (p + 1))
    print(f"# {name}: order conditions to {p}: worst residual {worst:.1e}; "
          f"order {p + 1} quadrature {nxt:.1e} (nonzero)")
    assert worst < 1e-13, name


def norm2(e, y0, y1, rtol, atol):
    return sum((ei / (atol + rtol * max(abs(a), abs(b)))) ** 2 for ei, a, b in zip(e, y0, y1))


class ERK:
    def __init__(self, Am, c, b, e, p, q, facmin, facmax):
        self.Am, self.c, self.b, self.e, self.p = Am, c, b, e, p
        self.expo = 1 / (q + 1)
        self.facmin, self.facmax = facmin, facmax
        self.s = len(b)

    def step(self, t, y, h, f0, rtol, atol):
        Am, c = self.Am, self.c
        k = [f0]
        for i in range(1, self.s):
            yi = [y[n] + h * sum(Am[i][j] * k[j][n] for j in range(i) if Am[i][j]) for n in range(4)]
            k.append(rhs(t + c[i] * h, yi))
        y1 = [y[n] + h * sum(bi * k[i][n] for i, bi in enumerate(self.b) if bi) for n in range(4)]
        if isinstance(self.e, tuple):  # DOP853: err5²/√(err5² + 0.01 err3²)
            er, bhh = self.e
            e5 = [sum(er[i] * k[i][n] for i in range(12)) for n in range(4)]
            e3 = [sum(self.b[i] * k[i][n] for i in range(12)) - bhh[0] * k[0][n]
                  - bhh[1] * k[8][n] - bhh[2] * k[11][n] for n in range(4)]
            err5, err3 = norm2(e5, y, y1, rtol, atol), norm2(e3, y, y1, rtol, atol)
            deno = err5 + 0.01 * err3
            err = abs(h) * err5 * math.sqrt(1.0 / (4 * (deno if deno > 0 else 1.0)))
        else:
            e = [h * sum(ei * k[i][n] for i, ei in enumerate(self.e) if ei) for n in range(4)]
            err = math.sqrt(norm2(e, y, y1, rtol, atol) / 4)
        return y1, err


def hinit(y, f0, rtol, atol, p):
    sc = [atol + rtol * abs(v) for v in y]
    dnf = sum((f / s_) ** 2 for f, s_ in zip(f0, sc)) / 4
    dny = sum((v / s_) ** 2 for v, s_ in zip(y, sc)) / 4
    h = 1e-6 if dnf <= 1e-10 or dny <= 1e-10 else 0.01 * math.sqrt(dny / dnf)
    f1 = rhs(h, [a + h * b for a, b in zip(y, f0)])
    der2 = math.sqrt(sum(((a - b) / s_) ** 2 for a, b, s_ in zip(f1, f0, sc)) / 4) / h
    der12 = max(abs(der2), math.sqrt(dnf))
    h1 = max(1e-6, abs(h) * 1e-3) if der12 <= 1e-15 else (0.01 / der12) ** (1.0 / p)
    return min(100 * h, h1)


def hop(m, rtol, predictive, safety=0.9):
    """Landing time, RHS evaluations, accepted and rejected steps."""
    atol = rtol * 1e-3
    t, y = 0.0, [0.0, ZC, 0.15, 0.10]
    NF[0] = 0
    f0 = rhs(t, y)
    h = hinit(y, f0, rtol, atol, m.p)
    acc = rej = 0
    rejected = False
    h_old = err_old = None
    while True:
        y1, e = m.step(t, y, h, f0, rtol, atol)
        fac11 = e ** m.expo if e > 0 else 0.0
        fac = max(1 / m.facmax, min(1 / m.facmin, fac11 / safety))
        if e <= 1.0:
            if predictive:
                if h_old is not None:
                    gus = (h_old / h) * (e * e / err_old) ** m.expo / safety
                    fac = max(fac, max(1 / m.facmax, min(1 / m.facmin, gus)))
                h_old, err_old = h, max(e, 1e-2)
            f1 = rhs(t + h, y1)
            acc += 1
            if y1[1] < ZC and y1[3] < 0:
                nf = NF[0]
                a, b, ga, gb, side = 0.0, h, y[1] - ZC, y1[1] - ZC, 0
                for _ in range(200):  # Illinois on re-steps from the step's start
                    tm = a - ga * (b - a) / (gb - ga)
                    gm = m.step(t, y, tm, f0, rtol, atol)[0][1] - ZC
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
                NF[0] = nf
                return t + tm, NF[0], acc, rej
            h_new = h / fac
            if rejected:
                h_new = min(h_new, h)
            t, y, f0, h, rejected = t + h, y1, f1, h_new, False
        else:
            rej += 1
            rejected = True
            h = h / min(1 / m.facmin, fac11 / safety)


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    here = os.path.dirname(os.path.abspath(__file__))
    Ad, cd, bd, ed = parse_dop853(os.path.join(here, "..", "src", "integrators", "dop853.rs"))
    A7, c7, b7, e7 = parse_rklib_vern7(sys.argv[1])
    A9, c9, b9, e9 = parse_pyodepack_vern9(sys.argv[2])
    check_order("DOP853", Ad, cd, bd, 8)
    check_order("Vern7", A7, c7, b7, 7)
    check_order("Vern7 embedded", A7, c7, [b7[i] - e7[i] for i in range(10)], 6)
    check_order("Vern9", A9, c9, b9, 9)
    check_order("Vern9 embedded", A9, c9, [b9[i] - e9[i] for i in range(16)], 8)
    methods = [("dop853", ERK(Ad, cd, bd, ed, 8, 7, 1 / 3, 6.0), 3),
               ("vern7", ERK(A7, c7, b7, e7, 7, 6, 0.2, 10.0), 6),
               ("vern9", ERK(A9, c9, b9, e9, 9, 8, 0.2, 10.0), 10)]
    print("method,controller,rtol,error,rhs_stepping,accepted,rejected")
    summary = []
    for name, m, extra in methods:
        for predictive in (False, True):
            ctl = "predictive" if predictive else "classical"
            rows = []
            for k in range(4, 13):
                rtol = 10.0 ** -k
                te, nf, acc, rej = hop(m, rtol, predictive)
                rows.append((rtol, abs(te - REF_TE) / REF_TE, nf, acc, rej))
                print(f"{name},{ctl},{rtol:.0e},{rows[-1][1]:.3e},{nf},{acc},{rej}")
            for goal in (1e-8, 1e-10):
                r = next((r for i, r in enumerate(rows) if all(x[1] <= goal for x in rows[i:])), None)
                summary.append(f"# {name} {ctl} at {goal:.0e}: rtol {r[0]:.0e}, {r[2]} RHS "
                               f"stepping ({r[3]} accepted, {r[4]} rejected), +{extra} per "
                               "dense-output step")
    print("\n".join(summary))


if __name__ == "__main__":
    main()
