"""ppsmc from Python: the paper's scenario (Fig. 2 / Table I), its metrics, a figure of
e1 inside the envelope +-rho and of u(t), and scenario.run() timed against a plain
Python loop of the same laws (written in Python), and against a Python loop that steps
ppsmc's compiled laws.

    pip install ./crates/ppsmc-py      # the module (a wheel built with maturin)
    pip install matplotlib             # optional: the figure (skipped without it)
    python examples/python/quickstart.py [--out quickstart.png]
"""

import argparse
import math
import time

import ppsmc

# The controllers of scenarios/paper-second-order.toml, as law keywords.
GAIN = dict(k0=0.8, k1=1.6, gamma=0.7, eps0=0.3, eps=0.01, inner={"kind": "gaussian", "lambda": 0.9})
COMMON = dict(rho0=2.5, rho_inf=0.35, lambda_=1.4, c=0.8, sign={"kind": "smooth", "delta": 0.01},
              u_max=6.097, **GAIN)
WN, ZETA, DT, T_END = 2.0, 0.15, 0.001, 10.0


def law_py(as_written, t, e1, e2):
    """The paper's laws in plain Python (the same operations as ppsmc-core)."""
    c, k0, k1, gamma, eps0, eps, delta, u_max = 0.8, 0.8, 1.6, 0.7, 0.3, 0.01, 0.01, 6.097
    f = -2.0 * ZETA * WN * e2 - WN * WN * e1
    if as_written:
        w = (2.5 - 0.35) * math.exp(-1.4 * t)
        rho, rho_dot = w + 0.35, -1.4 * w
        psi = e1 / rho
        s = e2 + c * psi
    else:
        s = e2 + c * e1
    r = abs(s)
    if r > eps:
        rg = r**gamma
        g = k0 + k1 * rg / (eps0**gamma + rg)
    else:
        g = 0.9 * math.sqrt(math.pi / 2.0) * math.exp(-r * r / 2.0)
    sgn = s / (abs(s) + delta)
    if as_written:
        u = -f - (c / rho) * (e2 - rho_dot * psi) - g * sgn
    else:
        u = -f - c * e2 - g * sgn
    return max(-u_max, min(u_max, u))


def plain_python_loop(as_written):
    """Forward Euler with the law written in Python."""
    e1, e2 = 2.0, -0.3
    us = []
    for k in range(round(T_END / DT) + 1):
        t = k * DT
        u = law_py(as_written, t, e1, e2)
        us.append(u)
        f = -2.0 * ZETA * WN * e2 - WN * WN * e1
        d = 0.25 * math.sin(10.0 * t)
        e1, e2 = e1 + DT * e2, e2 + DT * (f + u + d)
    return us


def python_loop(law):
    """Forward Euler on e1' = e2, e2' = f + u + d, the law stepped from Python."""
    e1, e2 = 2.0, -0.3
    n = round(T_END / DT)
    us = []
    for k in range(n + 1):
        t = k * DT
        f = -2.0 * ZETA * WN * e2 - WN * WN * e1
        u = law.step(t, e1, e2, f, 1.0).u
        us.append(u)
        d = 0.25 * math.sin(10.0 * t)
        e1, e2 = e1 + DT * e2, e2 + DT * (f + u + d)
    return us


def best_of(n, fn):
    best = math.inf
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="quickstart.png", help="figure file (needs matplotlib)")
    args = ap.parse_args()

    scn = ppsmc.load("paper-second-order")
    res = scn.run()
    for key, m in res.metrics.items():
        print(f"{key:8s} {m['label']:26s} J_u={m['J_u']:.4f} J_viol={m['J_viol']:.4f} "
              f"peak_u={m['peak_u']:.3f} stop={m['stop']['reason']}")

    t_engine = best_of(5, scn.run)
    laws = [ppsmc.laws.NonPpf(**COMMON), ppsmc.laws.AsWritten(**COMMON)]

    def loops():
        for law in laws:
            law.reset()
            python_loop(law)

    t_stepped = best_of(3, loops)
    t_plain = best_of(3, lambda: (plain_python_loop(False), plain_python_loop(True)))
    diff = max(abs(a - b) for a, b in zip(plain_python_loop(True), res.trace("ppf")["u"]))
    print(f"the plain-Python law reproduces ppsmc's u(t): max |difference| = {diff:.1e}")
    print(f"scenario.run() (both laws, traces and metrics): {t_engine * 1e3:.1f} ms")
    print(f"  the same two laws in plain Python: {t_plain * 1e3:.1f} ms "
          f"({t_plain / t_engine:.0f}x slower)")
    print(f"  a Python loop stepping ppsmc.laws: {t_stepped * 1e3:.1f} ms "
          f"({t_stepped / t_engine:.1f}x slower)")

    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib is not installed (pip install matplotlib): no figure")
        return
    fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
    for key in res.names:
        tr = res.trace(key)
        ax1.plot(tr["t"], tr["e1"], label=res.metrics[key]["label"])
        ax2.plot(tr["t"], tr["u"], label=res.metrics[key]["label"])
    tr = res.trace(res.names[0])
    ax1.fill_between(tr["t"], -tr["rho"], tr["rho"], color="0.9", label="envelope +-rho")
    ax1.set_ylabel("e1")
    ax1.legend(fontsize=8)
    ax2.set_ylabel("u")
    ax2.set_xlabel("t [s]")
    fig.tight_layout()
    fig.savefig(args.out, dpi=120)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
