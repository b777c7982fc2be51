#!/usr/bin/env python3
"""The two-link arm of scenarios/robots/two-link-regulation.toml (barrier law on both
joints, computed torque on the exact model, from q(0) = 0, RK4, dt = 1e-3, T = 5 s)
written as a plain Python loop (math module only), timed side by side with ppsmc's
loop (crates/ppsmc-sim/examples/robot_runs.rs, one thread), with each joint's metrics
(J_u, J_peak, IAE, ISE, peak |tau|) checked against ppsmc's.

Arm: Spong, Hutchinson & Vidyasagar, "Robot Modeling and Control" (2006), Ch. 7, two
uniform 1 kg, 1 m links, g = 9.81. Law per joint: s = e' + c erfinv(e/rho),
u = -c chi (e' - rho' e/rho) - G_hyb(s) s/(|s| + delta), v = q_d'' + u,
tau = clip(M v + C q' + G). Metrics by the trapezoid rule on the grid.

python-control is not used: the robot loop has no linear part to hand it, and its
nonlinear simulation of this loop would be the same Python right-hand side called by
SciPy (see bench/compare/compare.py for the scalar comparison).

Usage: python3 bench/compare/robot_compare.py [--quick] [--integrator rk4|euler]
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

M1 = M2 = L1 = 1.0
LC1 = LC2 = 0.5
I1 = I2 = 1.0 / 12.0
GRAV = 9.81
RHO0, RHO_INF, LAM = 1.2, 0.02, 1.5
C = 3.0
K0 = (5.0, 14.0)
K1, GAMMA, EPS0, EPS, GLAMBDA = 4.0, 0.7, 0.3, 0.01, 2.0
DELTA = 0.002
U_MAX = (80.0, 40.0)
Q_REF = (0.8, -0.5)
D_AMP, D_OMEGA = (1.0, 0.5), (6.0, 9.0)
T_END, DT = 5.0, 1e-3

A0 = M1 * LC1 * LC1 + M2 * (L1 * L1 + LC2 * LC2) + I1 + I2
A1 = M2 * L1 * LC2
A2 = M2 * LC2 * LC2 + I2
W0, W1 = (M1 * LC1 + M2 * L1) * GRAV, M2 * LC2 * GRAV
_N = statistics.NormalDist()


def erfinv(x: float) -> float:
    """erfinv via the normal quantile, with erfc^-1 near +-1 (as ppsmc's xi_from_x)."""
    ax = abs(x)
    if ax < 0.5:
        return _N.inv_cdf((x + 1.0) / 2.0) / math.sqrt(2.0)
    m = 1.0 - ax
    mag = -_N.inv_cdf(m / 2.0) / math.sqrt(2.0)
    return mag if x > 0 else -mag


def mass(q2: float):
    c2 = math.cos(q2)
    m12 = A2 + A1 * c2
    return A0 + 2.0 * A1 * c2, m12, A2


def bias(q1: float, q2: float, w1: float, w2: float):
    h = -A1 * math.sin(q2)
    c12 = math.cos(q1 + q2)
    return (
        h * (2.0 * w1 * w2 + w2 * w2) + W0 * math.cos(q1) + W1 * c12,
        -h * w1 * w1 + W1 * c12,
    )


def accel(x, tau, d):
    q1, q2, w1, w2 = x
    m11, m12, m22 = mass(q2)
    b1, b2 = bias(q1, q2, w1, w2)
    f1, f2 = tau[0] + d[0] - b1, tau[1] + d[1] - b2
    det = m11 * m22 - m12 * m12
    return (w1, w2, (m22 * f1 - m12 * f2) / det, (m11 * f2 - m12 * f1) / det)


def gain(s: float, k0: float) -> float:
    r = abs(s)
    if r > EPS:
        rg = r**GAMMA
        return k0 + K1 * rg / (EPS0**GAMMA + rg)
    return GLAMBDA * math.sqrt(math.pi / 2.0) * math.exp(-r * r / 2.0)


def control(t: float, x):
    w = (RHO0 - RHO_INF) * math.exp(-LAM * t)
    rho, rho_dot = w + RHO_INF, -LAM * w
    v = []
    rows = []
    for i in range(2):
        e, de = x[i] - Q_REF[i], x[2 + i]
        xi = erfinv(e / rho)
        chi = math.sqrt(math.pi) / 2.0 * math.exp(xi * xi) / rho
        s = de + C * xi
        u = -C * chi * (de - rho_dot * e / rho) - gain(s, K0[i]) * s / (abs(s) + DELTA)
        v.append(u)
        rows.append((e, rho))
    m11, m12, m22 = mass(x[1])
    b1, b2 = bias(*x)
    tau = [m11 * v[0] + m12 * v[1] + b1, m12 * v[0] + m22 * v[1] + b2]
    tau = [max(-U_MAX[i], min(U_MAX[i], tau[i])) for i in range(2)]
    return tau, rows


def dist(t: float):
    return (D_AMP[0] * math.sin(D_OMEGA[0] * t), D_AMP[1] * math.sin(D_OMEGA[1] * t))


def run(rk4: bool):
    n = round(T_END / DT)
    x = (0.0, 0.0, 0.0, 0.0)
    acc = [dict(J_u=0.0, J_peak=0.0, IAE=0.0, ISE=0.0, peak_u=0.0) for _ in range(2)]
    prev = None
    for k in range(n + 1):
        t = k * DT
        tau, rows = control(t, x)
        for i, (e, rho) in enumerate(rows):
            a = acc[i]
            a["J_peak"] = max(a["J_peak"], abs(e) / rho)
            a["peak_u"] = max(a["peak_u"], abs(tau[i]))
            if prev is not None:
                pe, pu = prev[i]
                a["J_u"] += 0.5 * DT * (pu * pu + tau[i] * tau[i])
                a["IAE"] += 0.5 * DT * (abs(pe) + abs(e))
                a["ISE"] += 0.5 * DT * (pe * pe + e * e)
        prev = [(rows[i][0], tau[i]) for i in range(2)]
        if k == n:
            break
        if rk4:
            h2 = 0.5 * DT
            dm = dist(t + h2)
            k1 = accel(x, tau, dist(t))
            k2 = accel(tuple(a + h2 * b for a, b in zip(x, k1)), tau, dm)
            k3 = accel(tuple(a + h2 * b for a, b in zip(x, k2)), tau, dm)
            k4 = accel(tuple(a + DT * b for a, b in zip(x, k3)), tau, dist(t + DT))
            x = tuple(
                a + DT / 6.0 * (p + 2.0 * q + 2.0 * r + s)
                for a, p, q, r, s in zip(x, k1, k2, k3, k4)
            )
        else:
            x = tuple(a + DT * b for a, b in zip(x, accel(x, tau, dist(t))))
    return acc


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--integrator", choices=["rk4", "euler"], default="rk4")
    args = ap.parse_args()
    rk4 = args.integrator == "rk4"
    reps_py, reps_rs = (1, 20) if args.quick else (5, 200)
    subprocess.run(
        ["cargo", "build", "--release", "-q", "-p", "ppsmc-sim", "--example", "robot_runs"],
        cwd=ROOT,
        check=True,
    )
    exe = ROOT / "target/release/examples/robot_runs"
    rust = json.loads(
        subprocess.run([exe, args.integrator, str(reps_rs)], capture_output=True, text=True, check=True).stdout
    )
    times = []
    for _ in range(reps_py):
        t0 = time.perf_counter()
        py = run(rk4)
        times.append(time.perf_counter() - t0)
    t_py = statistics.median(times)
    steps = round(T_END / DT)
    worst = 0.0
    for i, (p, r) in enumerate(zip(py, rust["joints"])):
        for k in ("J_u", "J_peak", "IAE", "ISE", "peak_u"):
            rel = abs(p[k] - r[k]) / max(abs(r[k]), 1e-300)
            worst = max(worst, rel)
            print(f"joint q{i + 1} {k:>7}: python {p[k]:.10g}  ppsmc {r[k]:.10g}  rel diff {rel:.2e}")
    print(f"\n{args.integrator}, {steps} steps: python {t_py * 1e9 / steps:.0f} ns/step, "
          f"ppsmc {rust['ns_per_step']:.0f} ns/step, ratio {t_py / rust['seconds_per_run']:.0f}x "
          f"(medians of {reps_py} and {rust['reps']} runs, measured in this one invocation)")
    tol = 1e-9
    print(f"worst relative metric difference {worst:.2e} (tolerance {tol:g})")
    return 0 if worst < tol else 1


if __name__ == "__main__":
    sys.exit(main())
