//! Every validation rule rejects its bad value with the right `Param` and `Constraint`,
//! table-driven, in f32 and f64; and the step-time checks on measurements.
// Reference values are quoted with the digits mpmath gave, beyond f64's precision.
#![allow(clippy::excessive_precision)]

#[macro_use]
mod common;

use ppsmc_core::prelude::*;

/// A valid PPF (the paper's second-order one).
fn ppf_cfg<T: Real>() -> ExpPpfConfig<T> {
    ExpPpfConfig {
        rho0: T::lit(2.5),
        rho_inf: T::lit(0.35),
        lambda: T::lit(1.4),
    }
}

/// A valid gain with the Gaussian inner law (the paper's second-order one).
fn gauss_cfg<T: Real>() -> HybridGainConfig<T> {
    HybridGainConfig {
        k0: T::lit(0.8),
        k1: T::lit(1.6),
        gamma: T::lit(0.7),
        eps0: T::lit(0.3),
        eps: T::lit(0.01),
        inner: InnerLaw::Gaussian {
            lambda: T::lit(0.9),
        },
    }
}

/// A valid gain with the mixed-power inner law (the paper's first-order one).
fn mixed_cfg<T: Real>() -> HybridGainConfig<T> {
    ppsmc_core::paper::first_order_gain(T::lit(9.0))
}

/// Which builder a table row exercises, with the one field it sets.
type Setter<T> = fn(T) -> Result<(), ConfigError>;

fn set_rho0<T: Real>(v: T) -> Result<(), ConfigError> {
    ExpPpf::new(ExpPpfConfig {
        rho0: v,
        ..ppf_cfg()
    })
    .map(drop)
}
fn set_rho_inf<T: Real>(v: T) -> Result<(), ConfigError> {
    ExpPpf::new(ExpPpfConfig {
        rho_inf: v,
        ..ppf_cfg()
    })
    .map(drop)
}
fn set_lambda<T: Real>(v: T) -> Result<(), ConfigError> {
    ExpPpfConfig {
        lambda: v,
        ..ppf_cfg()
    }
    .build()
    .map(drop)
}
fn set_k0<T: Real>(v: T) -> Result<(), ConfigError> {
    HybridGainConfig {
        k0: v,
        ..gauss_cfg()
    }
    .build()
    .map(drop)
}
fn set_k1<T: Real>(v: T) -> Result<(), ConfigError> {
    HybridGainConfig {
        k1: v,
        ..gauss_cfg()
    }
    .build()
    .map(drop)
}
fn set_gamma<T: Real>(v: T) -> Result<(), ConfigError> {
    HybridGainConfig {
        gamma: v,
        ..mixed_cfg()
    }
    .build()
    .map(drop)
}
fn set_eps0<T: Real>(v: T) -> Result<(), ConfigError> {
    // eps = 0.01 so that eps <= eps0 holds for every valid eps0 tried.
    HybridGainConfig {
        eps0: v,
        ..gauss_cfg()
    }
    .build()
    .map(drop)
}
fn set_eps<T: Real>(v: T) -> Result<(), ConfigError> {
    HybridGainConfig {
        eps: v,
        ..gauss_cfg()
    }
    .build()
    .map(drop)
}
fn with_mixed<T: Real>(a: T, b: T, alpha: T) -> Result<(), ConfigError> {
    HybridGainConfig {
        inner: InnerLaw::MixedPower { a, b, alpha },
        ..mixed_cfg()
    }
    .build()
    .map(drop)
}
fn set_a<T: Real>(v: T) -> Result<(), ConfigError> {
    with_mixed(v, T::lit(0.5), T::lit(1.5))
}
fn set_b<T: Real>(v: T) -> Result<(), ConfigError> {
    with_mixed(T::lit(0.2), v, T::lit(1.5))
}
/// a = b = v: both zero breaks a + b > 0 (reported on `a`).
fn set_a_and_b<T: Real>(v: T) -> Result<(), ConfigError> {
    with_mixed(v, v, T::lit(1.5))
}
fn set_alpha<T: Real>(v: T) -> Result<(), ConfigError> {
    with_mixed(T::lit(0.2), T::lit(0.5), v)
}
fn set_gauss_lambda<T: Real>(v: T) -> Result<(), ConfigError> {
    HybridGainConfig {
        inner: InnerLaw::Gaussian { lambda: v },
        ..gauss_cfg()
    }
    .build()
    .map(drop)
}
fn law_cfg<T: Real>() -> LawConfig<T> {
    LawConfig::new(gauss_cfg())
}
fn ppf<T: Real>() -> ExpPpf<T> {
    ppf_cfg().build().unwrap()
}
/// c through every law that takes one, also via `Law::new`; all must agree.
fn set_c<T: Real>(v: T) -> Result<(), ConfigError> {
    let a = PpfAsWritten::new(ppf(), v, law_cfg()).map(drop);
    let b = NonPpf::new(ppf(), v, law_cfg()).map(drop);
    let c = PpfBarrier::new(ppf(), v, law_cfg()).map(drop);
    assert_eq!(a, b);
    assert_eq!(a, c);
    for kind in [LawKind::PpfAsWritten, LawKind::NonPpf, LawKind::PpfBarrier] {
        assert_eq!(Law::new(kind, ppf(), v, law_cfg()).map(drop), a, "{kind:?}");
    }
    // The first-order law ignores c.
    assert!(Law::new(LawKind::FirstOrderPpf, ppf(), v, law_cfg()).is_ok());
    a
}
/// delta through every smoothed sign function, checked both by `SignFn::validate` and
/// by building a law; all must agree.
fn set_delta<T: Real>(v: T) -> Result<(), ConfigError> {
    let fs = [
        SignFn::Smooth { delta: v },
        SignFn::Saturation { delta: v },
        SignFn::Tanh { delta: v },
    ];
    let first = fs[0].validate().map(drop);
    for f in fs {
        assert_eq!(f.validate().map(drop), first);
        let law = FirstOrderPpf::new(ppf(), law_cfg().with_sign(f)).map(drop);
        assert_eq!(law, first);
    }
    first
}
fn set_u_max<T: Real>(v: T) -> Result<(), ConfigError> {
    FirstOrderPpf::new(ppf(), law_cfg().with_u_max(Some(v))).map(drop)
}
fn set_g_min<T: Real>(v: T) -> Result<(), ConfigError> {
    let mut c = law_cfg();
    c.g_min = v;
    LawCore::new(c).map(drop)
}
fn set_wn<T: Real>(v: T) -> Result<(), ConfigError> {
    Oscillator::new(v, T::lit(0.15)).map(drop)
}
fn set_zeta<T: Real>(v: T) -> Result<(), ConfigError> {
    Oscillator::new(T::lit(2.0), v).map(drop)
}

/// One row: the setter, the parameter named, values that must be accepted, and
/// (bad value, expected constraint) pairs. NaN, +inf and -inf are added for every row.
struct Row<T: Real> {
    name: &'static str,
    set: Setter<T>,
    param: Param,
    ok: Vec<f64>,
    bad: Vec<(f64, Constraint)>,
}

// A table with one row per validated parameter: long, but flat data.
#[allow(clippy::too_many_lines)]
fn rows<T: Real>() -> Vec<Row<T>> {
    use Constraint::*;
    vec![
        Row {
            name: "rho0",
            set: set_rho0::<T>,
            param: Param::Rho0,
            ok: vec![2.5, 0.36, 1e6],
            bad: vec![
                (0.35, GreaterThanRhoInf),
                (0.2, GreaterThanRhoInf),
                (0.0, Positive),
                (-1.0, Positive),
            ],
        },
        Row {
            name: "rho_inf",
            set: set_rho_inf::<T>,
            param: Param::RhoInf,
            ok: vec![0.35, 1e-6, 2.4],
            bad: vec![(0.0, Positive), (-0.1, Positive)],
        },
        Row {
            name: "lambda",
            set: set_lambda::<T>,
            param: Param::Lambda,
            ok: vec![1.4, 1e-6, 1e3],
            bad: vec![(0.0, Positive), (-1.4, Positive)],
        },
        Row {
            name: "k0",
            set: set_k0::<T>,
            param: Param::K0,
            ok: vec![0.8, 1e-9, 1e6],
            bad: vec![(0.0, Positive), (-0.8, Positive)],
        },
        Row {
            name: "k1",
            set: set_k1::<T>,
            param: Param::K1,
            ok: vec![0.0, 1.6, 1e6],
            bad: vec![(-1e-6, NonNegative), (-1.6, NonNegative)],
        },
        Row {
            name: "gamma",
            set: set_gamma::<T>,
            param: Param::Gamma,
            ok: vec![0.7, 1e-6, 0.999],
            // gamma <= 0 breaks "> 0" first; gamma >= 1 breaks the open interval.
            bad: vec![
                (0.0, Positive),
                (-0.5, Positive),
                (1.0, OpenUnitInterval),
                (1.5, OpenUnitInterval),
            ],
        },
        Row {
            name: "eps0",
            set: set_eps0::<T>,
            param: Param::Eps0,
            ok: vec![0.3, 0.01, 100.0],
            bad: vec![(0.0, Positive), (-0.3, Positive)],
        },
        Row {
            name: "eps",
            set: set_eps::<T>,
            param: Param::Eps,
            ok: vec![0.01, 0.3, 1e-9],
            bad: vec![
                (0.0, Positive),
                (-0.01, Positive),
                (0.31, AtMostEps0),
                (5.0, AtMostEps0),
            ],
        },
        Row {
            name: "a",
            set: set_a::<T>,
            param: Param::A,
            ok: vec![0.0, 0.2, 100.0],
            bad: vec![(-0.2, NonNegative)],
        },
        Row {
            name: "b",
            set: set_b::<T>,
            param: Param::B,
            ok: vec![0.0, 0.5, 100.0],
            bad: vec![(-0.5, NonNegative)],
        },
        Row {
            name: "a = b",
            set: set_a_and_b::<T>,
            param: Param::A,
            ok: vec![0.1, 1e-9],
            bad: vec![(0.0, SumPositive), (-1.0, NonNegative)],
        },
        Row {
            name: "alpha",
            set: set_alpha::<T>,
            param: Param::Alpha,
            ok: vec![1.5, 1.001, 10.0],
            // alpha <= 0 breaks "> 0" first; 0 < alpha <= 1 breaks "> 1".
            bad: vec![
                (1.0, GreaterThanOne),
                (0.5, GreaterThanOne),
                (0.0, Positive),
                (-2.0, Positive),
            ],
        },
        Row {
            name: "gauss_lambda",
            set: set_gauss_lambda::<T>,
            param: Param::GaussLambda,
            ok: vec![0.9, 1e-9, 1e3],
            bad: vec![(0.0, Positive), (-0.9, Positive)],
        },
        Row {
            name: "c",
            set: set_c::<T>,
            param: Param::C,
            ok: vec![0.8, 3.01, 1e-6],
            bad: vec![(0.0, Positive), (-0.8, Positive)],
        },
        Row {
            name: "delta",
            set: set_delta::<T>,
            param: Param::Delta,
            ok: vec![0.01, 1e-9, 10.0],
            bad: vec![(0.0, Positive), (-0.01, Positive)],
        },
        Row {
            name: "u_max",
            set: set_u_max::<T>,
            param: Param::UMax,
            ok: vec![6.097, 1e-9, 1e9],
            bad: vec![(0.0, Positive), (-6.097, Positive)],
        },
        Row {
            name: "g_min",
            set: set_g_min::<T>,
            param: Param::G,
            ok: vec![1e-9, 1.0],
            bad: vec![(0.0, Positive), (-1e-9, Positive)],
        },
        Row {
            name: "wn",
            set: set_wn::<T>,
            param: Param::Wn,
            ok: vec![2.0, 1e-6, 1e4],
            bad: vec![(0.0, Positive), (-2.0, Positive)],
        },
        Row {
            name: "zeta",
            set: set_zeta::<T>,
            param: Param::Zeta,
            ok: vec![0.0, 0.15, 1.0, 5.0],
            bad: vec![(-1e-6, NonNegative), (-0.15, NonNegative)],
        },
    ]
}

fn table<T: Real>() {
    let mut checked = 0;
    for row in rows::<T>() {
        for &v in &row.ok {
            assert_eq!(
                (row.set)(T::lit(v)),
                Ok(()),
                "{} = {v} must be accepted",
                row.name
            );
        }
        let mut bad = row.bad.clone();
        bad.extend([
            (f64::NAN, Constraint::Finite),
            (f64::INFINITY, Constraint::Finite),
            (f64::NEG_INFINITY, Constraint::Finite),
        ]);
        for (v, constraint) in bad {
            let want = ConfigError {
                param: row.param,
                constraint,
            };
            assert_eq!(
                (row.set)(T::lit(v)),
                Err(want),
                "{} = {v} must be rejected with {want:?}",
                row.name
            );
            checked += 1;
        }
    }
    assert!(checked >= 70);
}
both!(validation_table, table);

/// b = NaN or inf alone (a finite) is reported on b, and inf in a alone on a.
fn sum_rule_with_nonfinite<T: Real>() {
    let nan = T::nan();
    let inf = T::infinity();
    let e = with_mixed(T::zero(), nan, T::lit(1.5)).unwrap_err();
    assert_eq!((e.param, e.constraint), (Param::B, Constraint::Finite));
    let e = with_mixed(inf, T::zero(), T::lit(1.5)).unwrap_err();
    assert_eq!((e.param, e.constraint), (Param::A, Constraint::Finite));
    // a = 0 with b > 0, and b = 0 with a > 0, are valid.
    assert!(with_mixed(T::zero(), T::lit(0.5), T::lit(1.5)).is_ok());
    assert!(with_mixed(T::lit(0.2), T::zero(), T::lit(1.5)).is_ok());
}
both!(mixed_power_sum_rule, sum_rule_with_nonfinite);

/// The gain's own errors surface unchanged through every law constructor.
fn gain_errors_propagate<T: Real>() {
    let bad = LawConfig::new(HybridGainConfig {
        eps: T::lit(0.5),
        ..gauss_cfg()
    });
    let want = Err(ConfigError {
        param: Param::Eps,
        constraint: Constraint::AtMostEps0,
    });
    assert_eq!(FirstOrderPpf::new(ppf(), bad).map(drop), want);
    for kind in [
        LawKind::FirstOrderPpf,
        LawKind::PpfAsWritten,
        LawKind::NonPpf,
        LawKind::PpfBarrier,
    ] {
        assert_eq!(Law::new(kind, ppf(), T::lit(0.8), bad).map(drop), want);
    }
    // None for u_max means no limit and is valid.
    assert!(FirstOrderPpf::new(ppf(), law_cfg::<T>().with_u_max(None)).is_ok());
}
both!(
    law_constructors_propagate_gain_errors,
    gain_errors_propagate
);

/// Display names the parameter and the rule.
#[test]
fn error_messages() {
    let e = ExpPpf::new(ExpPpfConfig {
        rho0: 0.3,
        rho_inf: 0.35,
        lambda: 1.4,
    })
    .unwrap_err();
    assert_eq!(e.to_string(), "rho0 must be > rho_inf");
    let e = HybridGainConfig {
        gamma: 1.0,
        ..gauss_cfg::<f64>()
    }
    .build()
    .unwrap_err();
    assert_eq!(e.to_string(), "gamma must satisfy 0 < gamma < 1");
    let e = Oscillator::new(f64::NAN, 0.1).unwrap_err();
    assert_eq!(e.to_string(), "wn must be finite (not NaN or infinite)");
    assert_eq!(
        StepError::OutsideEnvelope {
            ratio: 1.5,
            rho: 2.0
        }
        .to_string(),
        "state outside the envelope (|x|/rho = 1.5, rho = 2)"
    );
}

/// Step-time checks: a NaN or infinite t, e1, e2, f or g is `NonFiniteInput` for every
/// law; |g| below g_min is `InputGainTooSmall`.
fn measurement_checks<T: Real>() {
    let laws = [
        LawKind::FirstOrderPpf,
        LawKind::PpfAsWritten,
        LawKind::NonPpf,
        LawKind::PpfBarrier,
    ]
    .map(|k| Law::new(k, ppf(), T::lit(0.8), law_cfg()).unwrap());
    let good = Measurement::second_order(T::lit(0.1), T::lit(1.0), T::lit(-0.3))
        .with_model(T::lit(-3.0), T::lit(1.0));
    for law in &laws {
        let mut st = LawState::default();
        assert!(law.step(&mut st, &good).is_ok(), "{:?}", law.kind());
        assert_eq!(st.steps, 1);
        for bad in [T::nan(), T::infinity(), -T::infinity()] {
            let cases = [
                Measurement { t: bad, ..good },
                Measurement { e1: bad, ..good },
                Measurement { e2: bad, ..good },
                Measurement { f: bad, ..good },
                Measurement { g: bad, ..good },
            ];
            for m in cases {
                assert_eq!(
                    law.step(&mut st, &m),
                    Err(StepError::NonFiniteInput),
                    "{:?} {m:?}",
                    law.kind()
                );
            }
        }
        // Finite fields whose sum overflows are finite input: the finiteness test must
        // look at each field, not at their sum (which is infinite here).
        let big = Measurement {
            f: T::max_value(),
            g: T::max_value(),
            ..good
        };
        assert_ne!(
            law.step(&mut LawState::default(), &big).map(|_| ()),
            Err(StepError::NonFiniteInput),
            "{:?}",
            law.kind()
        );
        for g in [0.0, 1e-12, -1e-10] {
            let m = Measurement {
                g: T::lit(g),
                ..good
            };
            assert_eq!(
                law.step(&mut st, &m),
                Err(StepError::InputGainTooSmall {
                    g: T::lit(g).to_f64_exact()
                })
            );
        }
        // A negative g of usable size is accepted.
        assert!(
            law.step(
                &mut st,
                &Measurement {
                    g: T::lit(-2.0),
                    ..good
                }
            )
            .is_ok()
        );
        // Failed steps are not counted.
        assert_eq!(st.steps, 2);
    }
}
both!(step_measurement_checks, measurement_checks);
