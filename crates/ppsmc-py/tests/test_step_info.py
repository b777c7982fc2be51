"""ppsmc's step-response metrics against python-control's `step_info` on ppsmc's own
traces: the response is y = e1(0) - e1 with python-control's default final value (the
last sample), RiseTimeLimits = (0.1, 0.9), SettlingTimeThreshold = 0.02. Both take grid
times (no interpolation) and do the same floating-point operations, so the values agree
to 1e-12 relative (in practice exactly); a run that stops early is compared on 0..t_stop,
the part its trace and metrics cover."""

import glob
import math
import tomllib
from pathlib import Path

import control
import numpy as np
import pytest

import ppsmc

ROOT = Path(__file__).resolve().parents[3]
SCENARIOS = [ROOT / "scenarios" / "paper-first-order.toml"] + [
    ROOT / "scenarios" / n
    for n in ["paper-second-order.toml", "paper-second-order-certified.toml"]
] + sorted(Path(p) for p in glob.glob(str(ROOT / "scenarios" / "examples" / "*.toml")))

# A run of the barrier law that leaves the envelope and stops (crates/ppsmc/tests/
# same_metrics.rs): its trace ends with the exit sample.
EXIT = """name = "so-exit"
initial = [[2.3, 1.0]]
[plant]
kind = "oscillator"
wn = 2.0
zeta = 0.15
[disturbance]
kind = "sine"
amplitude = 0.25
omega = 10.0
[ppf]
rho0 = 2.5
rho_inf = 0.35
lambda = 1.4
[controllers.ppf]
law = "ppf_barrier"
c = 3.0
gain = { k0 = 1.2, k1 = 5.0, gamma = 0.7, eps0 = 0.3, eps = 0.03, inner = { kind = "gaussian", lambda = 1.3 } }
u_max = 1.0
"""


def close(a, b, what):
    assert a is not None and b is not None, what
    assert math.isclose(a, b, rel_tol=1e-12, abs_tol=1e-300), f"{what}: ppsmc {a} != {b}"


def settling_rho_inf(t, e1, rho_inf):
    """python-control's settling rule with the absolute band |e1| < rho_inf."""
    outside = np.nonzero(np.abs(e1) >= rho_inf)[0]
    settled = 0 if outside.size == 0 else outside[-1] + 1
    return float(t[settled]) if settled < len(t) else None


def compare(res, rho_inf):
    compared = 0
    for name in res.names:
        m = res.metrics[name]
        tr = res.trace(name)
        t, e1 = tr["t"], tr["e1"]
        y = e1[0] - e1
        assert m["steady_state_error"] == float(e1[-1]), name
        assert m["peak_time"] == float(t[np.abs(y).argmax()]), name
        assert m["settling_time_rho_inf"] == settling_rho_inf(t, e1, rho_inf), name
        if y[-1] == 0.0:
            # python-control's thresholds are fractions of yfinal: undefined at 0.
            assert m["rise_time"] is None and m["settling_time"] is None, name
            continue
        info = control.step_info(y, t)
        close(m["rise_time"], info["RiseTime"], f"{name} rise time")
        close(m["settling_time"], info["SettlingTime"], f"{name} settling time")
        close(m["overshoot"], info["Overshoot"], f"{name} overshoot")
        close(m["peak_time"], info["PeakTime"], f"{name} peak time")
        close(e1[0] - m["steady_state_error"], info["SteadyStateValue"], f"{name} yfinal")
        compared += 1
    return compared


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.stem)
def test_step_metrics_equal_python_controls_step_info(path):
    rho_inf = tomllib.loads(path.read_text())["ppf"]["rho_inf"]
    res = ppsmc.load(str(path)).run()
    assert compare(res, rho_inf) >= 1


def test_a_run_that_stops_early_is_compared_on_0_to_t_stop():
    res = ppsmc.Scenario.from_toml(EXIT, "so-exit").run()
    m = res.metrics["ppf"]
    assert m["stop"]["reason"] == "envelope_left"
    t_stop = m["stop"]["t"]
    assert res.trace("ppf")["t"][-1] == t_stop == m["duration"]
    assert m["exited"] is True and m["left_envelope_at"] == t_stop
    assert m["time_outside"] > 0.0
    assert compare(res, 0.35) == 1
