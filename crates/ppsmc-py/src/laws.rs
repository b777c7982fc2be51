//! `ppsmc.laws`: the control laws for the user's own loops (`Barrier`, `AsWritten`,
//! `NonPpf`, `FirstOrder`), each with `step`, `step_many` and `reset`.

use crate::convert::{array, from_python};
use numpy::PyReadonlyArray1;
use ppsmc_core::prelude::*;
use ppsmc_engine::api::{LawSpec, step_many};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

/// Adds the law classes to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Output>()?;
    m.add_class::<Barrier>()?;
    m.add_class::<AsWritten>()?;
    m.add_class::<NonPpf>()?;
    m.add_class::<FirstOrder>()?;
    Ok(())
}

/// One step's command and diagnostics.
#[pyclass(module = "ppsmc.laws", frozen, get_all)]
pub struct Output {
    /// The command applied (after saturation).
    u: f64,
    /// The command before saturation.
    u_unsat: f64,
    /// The sliding variable (xi for the first-order law, s otherwise).
    s: f64,
    /// xi, or None for the laws that do not compute it.
    xi: Option<f64>,
    /// rho(t).
    rho: f64,
    /// G_hyb.
    gain: f64,
    /// Gain region: 0 inner (|s| <= eps), 1 outer.
    region: u8,
    /// Whether |u_unsat| exceeded u_max.
    saturated: bool,
}

#[pymethods]
impl Output {
    fn __repr__(&self) -> String {
        format!(
            "Output(u={}, u_unsat={}, s={}, xi={:?}, rho={}, gain={}, region={}, saturated={})",
            self.u, self.u_unsat, self.s, self.xi, self.rho, self.gain, self.region, self.saturated
        )
    }
}

/// A built law and its running state.
struct LawObj {
    spec: LawSpec,
    law: Law<f64, ExpPpf<f64>>,
    state: LawState<f64>,
}

/// The constructor's keywords (see the stubs: `ppsmc/laws.pyi`).
struct Args<'py> {
    rho0: f64,
    rho_inf: f64,
    lambda: Option<f64>,
    c: Option<f64>,
    gain: [f64; 5],
    inner: Option<Bound<'py, PyAny>>,
    inner_lambda: Option<f64>,
    sign: Option<Bound<'py, PyAny>>,
    u_max: Option<f64>,
}

fn step_error(e: ppsmc_core::StepError, index: Option<usize>) -> PyErr {
    let err = crate::StepError::new_err(match index {
        Some(i) => format!("step {i}: {e}"),
        None => e.to_string(),
    });
    Python::attach(|py| {
        let _ = err.value(py).setattr("index", index);
    });
    err
}

impl LawObj {
    fn new(kind: LawKind, a: Args<'_>) -> PyResult<Self> {
        let lambda = a.lambda.ok_or_else(|| {
            PyValueError::new_err("give the envelope's rate as lambda_= (or lam=)")
        })?;
        let c = match (a.c, kind.second_order()) {
            (Some(c), _) => c,
            (None, false) => 1.0,
            (None, true) => {
                return Err(PyValueError::new_err(format!(
                    "{} needs the surface slope c=",
                    kind.name()
                )));
            }
        };
        let inner = match (a.inner, a.inner_lambda) {
            (Some(d), None) => from_python(&d, "inner")?,
            (None, Some(lambda)) => InnerLaw::Gaussian { lambda },
            _ => {
                return Err(PyValueError::new_err(
                    "give the inner law as inner={\"kind\": \"gaussian\", \"lambda\": ...} \
                     (or {\"kind\": \"mixed_power\", \"a\": ..., \"b\": ..., \"alpha\": ...}) \
                     or as inner_lambda= (Gaussian), not both",
                ));
            }
        };
        let sign = match a.sign {
            None => SignFn::Hard,
            Some(s) if s.extract::<String>().is_ok_and(|s| s == "hard") => SignFn::Hard,
            Some(s) => from_python(&s, "sign")?,
        };
        let [k0, k1, gamma, eps0, eps] = a.gain;
        let spec = LawSpec {
            kind,
            ppf: ExpPpfConfig {
                rho0: a.rho0,
                rho_inf: a.rho_inf,
                lambda,
            },
            c,
            gain: HybridGainConfig {
                k0,
                k1,
                gamma,
                eps0,
                eps,
                inner,
            },
            sign,
            u_max: a.u_max,
        };
        let law = spec
            .build()
            .map_err(|e| PyValueError::new_err(format!("invalid law parameters: {e}")))?;
        Ok(Self {
            spec,
            law,
            state: LawState::default(),
        })
    }

    fn step(&mut self, m: Measurement<f64>) -> PyResult<Output> {
        let o = self
            .law
            .step(&mut self.state, &m)
            .map_err(|e| step_error(e, None))?;
        Ok(Output {
            u: o.u,
            u_unsat: o.u_unsat,
            s: o.s,
            xi: o.xi,
            rho: o.rho,
            gain: o.gain,
            region: o.region.code(),
            saturated: o.saturated,
        })
    }

    fn step_many<'py>(
        &mut self,
        py: Python<'py>,
        inputs: [&Bound<'py, PyAny>; 5],
    ) -> PyResult<Bound<'py, PyDict>> {
        let np = py.import("numpy")?;
        let atleast: Vec<Bound<'py, PyAny>> = inputs
            .iter()
            .map(|a| np.call_method1("atleast_1d", (a,)))
            .collect::<PyResult<_>>()?;
        let arrays = np.call_method1("broadcast_arrays", PyTuple::new(py, atleast)?)?;
        let mut cols: Vec<PyReadonlyArray1<'py, f64>> = Vec::with_capacity(5);
        for a in arrays.try_iter()? {
            let a = np.call_method1("ascontiguousarray", (a?, "float64"))?;
            cols.push(a.extract().map_err(|_| {
                PyValueError::new_err("step_many takes 1-d arrays (or scalars) of numbers")
            })?);
        }
        let s: Vec<&[f64]> = cols
            .iter()
            .map(|c| c.as_slice())
            .collect::<Result<_, _>>()
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        let n = s[0].len();
        let ms = (0..n).map(|k| Measurement {
            t: s[0][k],
            e1: s[1][k],
            e2: s[2][k],
            f: s[3][k],
            g: s[4][k],
        });
        let out = step_many(&self.law, &mut self.state, ms)
            .map_err(|e| step_error(e.error, Some(e.index)))?;
        let d = PyDict::new(py);
        d.set_item("u", array(py, out.u))?;
        d.set_item("u_unsat", array(py, out.u_unsat))?;
        d.set_item("s", array(py, out.s))?;
        d.set_item("xi", array(py, out.xi))?;
        d.set_item("rho", array(py, out.rho))?;
        d.set_item("gain", array(py, out.gain))?;
        d.set_item("region", array(py, out.region))?;
        d.set_item("saturated", array(py, out.saturated))?;
        Ok(d)
    }

    fn repr(&self, class: &str) -> String {
        let s = &self.spec;
        let json = |v: serde_json::Result<String>| v.unwrap_or_default();
        let u_max = s.u_max.map_or("None".to_string(), |u| u.to_string());
        format!(
            "{class}(rho0={}, rho_inf={}, lambda_={}, c={}, k0={}, k1={}, gamma={}, eps0={}, eps={}, inner={}, sign={}, u_max={u_max}; steps={})",
            s.ppf.rho0,
            s.ppf.rho_inf,
            s.ppf.lambda,
            s.c,
            s.gain.k0,
            s.gain.k1,
            s.gain.gamma,
            s.gain.eps0,
            s.gain.eps,
            json(serde_json::to_string(&s.gain.inner)),
            json(serde_json::to_string(&s.sign)),
            self.state.steps
        )
    }
}

/// One Python class per law: the same keywords and methods, a different `LawKind`.
macro_rules! law_class {
    ($name:ident, $kind:expr, $doc:literal) => {
        #[doc = $doc]
        #[pyclass(module = "ppsmc.laws")]
        pub struct $name(LawObj);

        #[pymethods]
        impl $name {
            #[new]
            #[pyo3(signature = (*, rho0, rho_inf, k0, k1, gamma, eps0, eps, lambda_ = None, lam = None, c = None, inner = None, inner_lambda = None, sign = None, u_max = None))]
            #[allow(clippy::too_many_arguments)]
            fn new<'py>(
                rho0: f64,
                rho_inf: f64,
                k0: f64,
                k1: f64,
                gamma: f64,
                eps0: f64,
                eps: f64,
                lambda_: Option<f64>,
                lam: Option<f64>,
                c: Option<f64>,
                inner: Option<Bound<'py, PyAny>>,
                inner_lambda: Option<f64>,
                sign: Option<Bound<'py, PyAny>>,
                u_max: Option<f64>,
            ) -> PyResult<Self> {
                if lambda_.is_some() && lam.is_some() {
                    return Err(PyValueError::new_err("give lambda_= or lam=, not both"));
                }
                let args = Args {
                    rho0,
                    rho_inf,
                    lambda: lambda_.or(lam),
                    c,
                    gain: [k0, k1, gamma, eps0, eps],
                    inner,
                    inner_lambda,
                    sign,
                    u_max,
                };
                LawObj::new($kind, args).map(Self)
            }

            /// One step from the running state: the command for (t, e1, e2) with the
            /// known model part f and input gain g.
            #[pyo3(signature = (t, e1, e2 = 0.0, f = 0.0, g = 1.0))]
            fn step(&mut self, t: f64, e1: f64, e2: f64, f: f64, g: f64) -> PyResult<Output> {
                self.0.step(Measurement { t, e1, e2, f, g })
            }

            /// Steps over arrays (scalars broadcast) in order, continuing the running
            /// state: the same as a loop of `step`. Returns a dict of arrays.
            #[pyo3(signature = (t, e1, e2 = None, f = None, g = None))]
            fn step_many<'py>(
                &mut self,
                py: Python<'py>,
                t: &Bound<'py, PyAny>,
                e1: &Bound<'py, PyAny>,
                e2: Option<&Bound<'py, PyAny>>,
                f: Option<&Bound<'py, PyAny>>,
                g: Option<&Bound<'py, PyAny>>,
            ) -> PyResult<Bound<'py, PyDict>> {
                let zero = 0.0_f64.into_pyobject(py)?.into_any();
                let one = 1.0_f64.into_pyobject(py)?.into_any();
                let e2 = e2.unwrap_or(&zero);
                self.0.step_many(py, [t, e1, e2, f.unwrap_or(&zero), g.unwrap_or(&one)])
            }

            /// Forgets the running state (steps taken, tube entry, the envelope's memo).
            fn reset(&mut self) {
                self.0.state = LawState::default();
            }

            /// Steps taken since construction or `reset()`.
            #[getter]
            fn steps(&self) -> u64 {
                self.0.state.steps
            }

            /// Time of the first step with |s| <= eps, or None.
            #[getter]
            fn tube_entry(&self) -> Option<f64> {
                self.0.state.tube_entry
            }

            fn __repr__(&self) -> String {
                self.0.repr(stringify!($name))
            }
        }
    };
}

law_class!(
    Barrier,
    LawKind::PpfBarrier,
    "The barrier-surface PPF-aware law (s = e2 + c xi, xi = erfinv(e1 / rho))."
);
law_class!(
    AsWritten,
    LawKind::PpfAsWritten,
    "The second-order PPF-aware law as the paper writes it (s = e2 + c e1 / rho)."
);
law_class!(
    NonPpf,
    LawKind::NonPpf,
    "The non-PPF HG-FTSMC baseline (s = e2 + c e1)."
);
law_class!(
    FirstOrder,
    LawKind::FirstOrderPpf,
    "The first-order PPF-aware law on xi = erfinv(x / rho) (e2 and c are ignored)."
);
