"""The ppsmc Python module against the ppsmc command: metrics.json and the traces bit
for bit on every shipped scenario, the same error messages, the sweep's runs.csv and
summary.json, and the laws' step_many against a loop of step.

The CLI binary is `$PPSMC_BIN`, else `target/debug/ppsmc` (ci.sh builds it); the tests
that need it are skipped without it (the goldens still cover metrics and sweeps)."""

import csv
import glob
import json
import math
import os
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

import ppsmc

ROOT = Path(__file__).resolve().parents[3]
GOLDEN = ROOT / "crates" / "ppsmc" / "tests" / "golden"
SCENARIOS = sorted(
    glob.glob(str(ROOT / "scenarios" / "*.toml"))
    + glob.glob(str(ROOT / "scenarios" / "examples" / "*.toml"))
)
SWEEPS = ["c-lambda", "c-line", "certified-monte-carlo"]
TRACE_COLUMNS = ["t", "e1", "e2", "u", "u_unsat", "s", "xi", "rho", "gain", "region", "saturated", "d"]


def stem(path):
    return Path(path).stem


def cli():
    b = os.environ.get("PPSMC_BIN") or str(ROOT / "target" / "debug" / "ppsmc")
    if not os.access(b, os.X_OK):
        pytest.skip(f"no ppsmc binary at {b} (cargo build -p ppsmc)")
    return b


def test_scenarios_are_shipped():
    assert len(SCENARIOS) >= 8


@pytest.mark.parametrize("path", SCENARIOS, ids=stem)
def test_metrics_equal_the_golden_metrics_json(path):
    res = ppsmc.load(path).run()
    golden = (GOLDEN / "run" / f"{stem(path)}.metrics.json").read_text()
    assert res.metrics_json() == golden
    assert res.metrics == json.loads(golden)["controllers"]
    assert res.metrics_file == json.loads(golden)
    assert list(res.metrics) == res.names


def same_column(k, got, want):
    """A trace column against the CLI's CSV: bit for bit, except t, which the CSV prints as
    the grid's decimal (0.018, not 0.018000000000000002: within two ulps)."""
    if k == "t":
        return np.allclose(got, want, rtol=4.5e-16, atol=0.0)
    return np.array_equal(got, want, equal_nan=True)


def read_trace_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return {
        k: np.array([float(r[k]) if r[k] != "" else math.nan for r in rows])
        for k in rows[0].keys()
    }


@pytest.mark.parametrize("path", SCENARIOS, ids=stem)
def test_traces_equal_the_cli_trace_csvs(path, tmp_path):
    out = tmp_path / "out"
    subprocess.run([cli(), "run", path, "--out", str(out)], check=True, capture_output=True)
    res = ppsmc.load(path).run()
    assert (out / "metrics.json").read_text() == res.metrics_json()
    for name in res.names:
        tr = res.trace(name)
        assert sorted(tr) == sorted(TRACE_COLUMNS)
        assert tr["region"].dtype == np.uint8 and tr["saturated"].dtype == np.bool_
        want = read_trace_csv(out / f"trace_{name}.csv")  # shipped keys are file-safe
        for k in TRACE_COLUMNS:
            got = tr[k].astype(np.float64)
            assert same_column(k, got, want[k]), (name, k)


def bad_file(tmp_path):
    text = (ROOT / "scenarios" / "paper-second-order.toml").read_text()
    bad = text.replace("gamma = 0.7", "gamma = 1.5", 1)
    assert bad != text
    p = tmp_path / "bad.toml"
    p.write_text(bad)
    return p, bad


def test_bad_input_raises_scenario_error(tmp_path):
    p, bad = bad_file(tmp_path)
    with pytest.raises(ppsmc.ScenarioError) as e:
        ppsmc.load(str(p))
    assert isinstance(e.value, ValueError)
    msg = str(e.value)
    assert msg.startswith(f"{p}:")
    assert e.value.key == "controllers.non_ppf.gain.gamma"
    assert e.value.line == next(i for i, l in enumerate(bad.splitlines(), 1) if "gamma = 1.5" in l)
    assert msg == f"{p}:{e.value.line}: key `{e.value.key}`: {e.value.detail}"
    with pytest.raises(ppsmc.ScenarioError) as e2:
        ppsmc.Scenario.from_toml(bad, str(p))
    assert str(e2.value) == msg
    with pytest.raises(ppsmc.ScenarioError, match="no-such-scenario"):
        ppsmc.load("no-such-scenario")


def test_bad_input_has_the_cli_message(tmp_path):
    p, _ = bad_file(tmp_path)
    r = subprocess.run([cli(), "run", str(p), "--out", str(tmp_path / "o")], capture_output=True, text=True)
    assert r.returncode == 2
    with pytest.raises(ppsmc.ScenarioError) as e:
        ppsmc.load(str(p))
    assert str(e.value) in r.stderr


def tomllib():
    try:
        import tomllib as t  # Python >= 3.11
    except ImportError:
        t = pytest.importorskip("tomli")
    return t


@pytest.mark.parametrize("path", SCENARIOS, ids=stem)
def test_from_dict_round_trips(path):
    with open(path, "rb") as f:
        d = tomllib().load(f)
    res = ppsmc.Scenario.from_dict(d).run()
    assert res.metrics_json() == ppsmc.load(path).run().metrics_json()


def test_from_dict_errors_name_the_key():
    with open(ROOT / "scenarios" / "paper-second-order.toml", "rb") as f:
        d = tomllib().load(f)
    d["controllers"]["ppf"]["gain"]["eps"] = -1.0
    with pytest.raises(ppsmc.ScenarioError) as e:
        ppsmc.Scenario.from_dict(d)
    assert e.value.key == "controllers.ppf.gain.eps"
    assert str(e.value).startswith("<dict>:")
    with pytest.raises(TypeError):
        ppsmc.Scenario.from_dict({"name": object()})


def runs_csv_columns(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return rows


@pytest.mark.parametrize("name", SWEEPS)
def test_sweep_equals_the_golden_files(name):
    s = ppsmc.sweep(str(ROOT / "scenarios" / "sweeps" / f"{name}.toml"), threads=1, progress=False)
    gold = GOLDEN / "sweep" / name
    assert s["summary"] == json.loads((gold / "summary.json").read_text())
    assert s["sweep"]["fingerprint"] == json.loads((gold / "sweep.json").read_text())["fingerprint"]
    rows = runs_csv_columns(gold / "runs.csv")
    assert list(s["runs"]) == list(rows[0].keys())
    for col, arr in s["runs"].items():
        assert len(arr) == len(rows)
        want = [r[col] for r in rows]
        if arr.dtype == np.uint64:
            assert [int(v) for v in arr] == [int(w) for w in want], col
        elif arr.dtype.kind == "U":
            assert list(arr) == want, col
        else:
            w = np.array([float(v) if v != "" else math.nan for v in want])
            assert np.array_equal(arr, w, equal_nan=True), col


def test_sweep_on_two_threads_is_identical(capfd):
    path = str(ROOT / "scenarios" / "sweeps" / "certified-monte-carlo.toml")
    t0 = time.perf_counter()
    one = ppsmc.sweep(path, threads=1, progress=False)
    t1 = time.perf_counter()
    two = ppsmc.sweep(path, threads=2, progress=True)
    t2 = time.perf_counter()
    assert one["threads"] == 1 and two["threads"] == 2
    assert one["summary"] == two["summary"]
    assert list(one["runs"]) == list(two["runs"])
    for k, a in one["runs"].items():
        assert np.array_equal(a, two["runs"][k], equal_nan=a.dtype.kind == "f"), k
    err = capfd.readouterr().err
    assert "sweep: 2000/2000 runs" in err
    with capfd.disabled():
        print(f"\n[timing] sweep certified-monte-carlo (2000 runs): 1 thread {t1 - t0:.3f} s, "
              f"2 threads {t2 - t1:.3f} s, ratio {(t1 - t0) / (t2 - t1):.2f}")


def test_sweep_lanes_equal_the_scalar_loop(monkeypatch):
    # ppsmc.sweep runs the CLI's sweep, so its lane-able runs take the SIMD lanes (the
    # oscillator, sines and random signals here); PPSMC_ISA=scalar forces the scalar
    # loop and sse2 the baseline lanes: the arrays must be the same bits.
    path = str(ROOT / "scenarios" / "sweeps" / "certified-monte-carlo.toml")
    got = {}
    for isa in ["scalar", "sse2", None]:
        if isa is None:
            monkeypatch.delenv("PPSMC_ISA", raising=False)
        else:
            monkeypatch.setenv("PPSMC_ISA", isa)
        got[isa] = ppsmc.sweep(path, threads=1, progress=False)
    want = got["scalar"]
    assert len(want["runs"]["index"]) == 2000
    for isa in ["sse2", None]:
        assert got[isa]["summary"] == want["summary"], isa
        for k, a in want["runs"].items():
            b = got[isa]["runs"][k]
            if a.dtype.kind == "f":
                assert np.array_equal(a.view(np.uint64), b.view(np.uint64)), (isa, k)
            else:
                assert np.array_equal(a, b), (isa, k)
    monkeypatch.setenv("PPSMC_ISA", "avx9")
    with pytest.raises(Exception, match="PPSMC_ISA"):
        ppsmc.sweep(path, threads=1, progress=False)


def test_sweep_traces_equal_the_cli(tmp_path):
    base = ROOT / "scenarios" / "paper-second-order.toml"
    p = tmp_path / "small.toml"
    p.write_text(
        f'base = "{base}"\ncontroller = "ppf"\ntraces = [1, 3]\n'
        '[grid]\n"controllers.ppf.c" = [0.5, 1.0]\n'
        '[monte_carlo]\nruns = 2\nseed = 5\n'
        'disturbance = { kind = "sine", amplitude = [0.0, 0.25], omega = 10.0 }\n'
    )
    s = ppsmc.sweep(str(p), progress=False)
    assert sorted(s["traces"]) == [1, 3]
    out = tmp_path / "out"
    subprocess.run([cli(), "sweep", str(p), "--out", str(out), "--quiet"], check=True, capture_output=True)
    assert s["summary"] == json.loads((out / "summary.json").read_text())
    for i, tr in s["traces"].items():
        want = read_trace_csv(out / f"trace_{i}.csv")
        for k in TRACE_COLUMNS:
            assert same_column(k, tr[k].astype(np.float64), want[k]), (i, k)


def test_sweep_errors(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text('base = "paper-second-order"\ncontroller = "nope"\n')
    with pytest.raises(ppsmc.ScenarioError, match="no controller `nope`"):
        ppsmc.sweep(str(p), progress=False)


PAPER = dict(rho0=2.5, rho_inf=0.35, lambda_=1.4, c=0.8, k0=0.8, k1=1.6, gamma=0.7,
             eps0=0.3, eps=0.01, inner={"kind": "gaussian", "lambda": 0.9},
             sign={"kind": "smooth", "delta": 0.01}, u_max=6.097)


@pytest.mark.parametrize("cls", [ppsmc.laws.Barrier, ppsmc.laws.AsWritten, ppsmc.laws.NonPpf])
def test_step_many_equals_a_loop_of_step(cls):
    rng = np.random.default_rng(3)
    n = 500
    t = np.arange(n) * 0.01
    rho = (2.5 - 0.35) * np.exp(-1.4 * t) + 0.35
    e1 = rho * rng.uniform(-0.95, 0.95, n)
    e2 = rng.normal(size=n)
    f = rng.normal(size=n)
    g = rng.uniform(0.5, 2.0, n)
    a, b = cls(**PAPER), cls(**PAPER)
    many = a.step_many(t, e1, e2, f, g)
    for k in range(n):
        o = b.step(t[k], e1[k], e2[k], f[k], g[k])
        for name in ["u", "u_unsat", "s", "rho", "gain", "region", "saturated"]:
            assert many[name][k] == getattr(o, name), (k, name)
        assert (math.isnan(many["xi"][k]) and o.xi is None) or many["xi"][k] == o.xi
    assert a.steps == b.steps == n
    assert a.tube_entry == b.tube_entry
    a.reset()
    assert a.steps == 0
    again = a.step_many(t, e1, e2, f, g)
    assert all(np.array_equal(again[k], many[k], equal_nan=True) for k in many)


def test_law_matches_the_scenario_run():
    """The paper's PPF law in a plain Python Euler loop gives the engine's trace, bit for
    bit (with the disturbance samples taken from the trace)."""
    res = ppsmc.load("paper-second-order").run()
    tr = res.trace("ppf")
    kw = dict(PAPER)
    law = ppsmc.laws.AsWritten(**kw)
    wn, zeta, dt = 2.0, 0.15, 0.001
    e1, e2 = 2.0, -0.3
    for k in range(200):
        t = k * dt
        f = -2 * zeta * wn * e2 - wn * wn * e1
        o = law.step(t, e1, e2, f, 1.0)
        assert o.u == tr["u"][k] and e1 == tr["e1"][k]
        d = tr["d"][k]  # the engine's sine on the grid (0.25 sin(10 t), to the last bit)
        # The engine's Euler step adds the command last: (e2 + dt (f + d)) + (dt g) u.
        e1, e2 = e1 + dt * e2, (e2 + dt * (f + d)) + (dt * 1.0) * o.u


def test_law_errors():
    with pytest.raises(ValueError, match="gamma"):
        ppsmc.laws.Barrier(**{**PAPER, "gamma": 1.5})
    with pytest.raises(ValueError, match="c="):
        ppsmc.laws.Barrier(**{k: v for k, v in PAPER.items() if k != "c"})
    with pytest.raises(ValueError, match="lambda_"):
        ppsmc.laws.Barrier(**{**PAPER, "lam": 1.4})
    law = ppsmc.laws.Barrier(**PAPER)
    with pytest.raises(ppsmc.StepError) as e:
        law.step_many([0.0, 0.1, 0.2], [0.0, 0.0, 9.0], 0.0)
    assert e.value.index == 2
    assert law.steps == 2
    assert ppsmc.laws.Barrier(**{**PAPER, "inner": None, "inner_lambda": 0.9}).step(0, 1, 0).u == \
        ppsmc.laws.Barrier(**PAPER).step(0, 1, 0).u


def test_to_pandas():
    pd = pytest.importorskip("pandas")
    res = ppsmc.load("paper-second-order").run()
    df = res.to_pandas("ppf")
    assert isinstance(df, pd.DataFrame)
    assert list(df.columns) == TRACE_COLUMNS
    with pytest.raises(KeyError, match="non_ppf"):
        res.trace("nope")


@pytest.mark.parametrize("path", SCENARIOS, ids=stem)
def test_check_equals_the_cli_check_json(path):
    out = subprocess.run([cli(), "check", path, "--json"], capture_output=True)
    want = json.loads(out.stdout)
    got = ppsmc.check(ppsmc.load(path))
    assert got.pop("exit_code") == out.returncode
    assert got == want


def test_check_of_the_deployed_loop_names_d_eff():
    # Under a +-10 % inertia mismatch ([uncertainty]) every condition uses d_eff, and the
    # tuned design is certified (the same as `ppsmc check ... --json`).
    path = str(ROOT / "scenarios" / "deploy" / "mass-uncertain-certified.toml")
    rep = ppsmc.check(ppsmc.load(path))
    assert rep["exit_code"] == 0
    dep = rep["deployed"][0]
    assert dep["bound_used"] == "d_eff"
    m = dep["mismatch"]
    assert m["closed"] and m["d_eff"] == pytest.approx(m["d_max"] + m["sup_mismatch"], rel=1e-15)
    k0 = next(c for c in rep["conditions"] if c["name"] == "k0_outer")
    assert k0["rhs_name"] == "d_eff" and k0["rhs"] == m["d_eff"]
