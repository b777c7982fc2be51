//! The control laws: first-order PPF-aware (`eq: control law fos`), second-order
//! PPF-aware as written (`eq:u_law sos`), the non-PPF HG-FTSMC baseline, and a
//! barrier-surface PPF law.
//!
//! Every law is an immutable value built once from validated parameters; its running
//! state is a separate small [`LawState`]. One step takes a [`Measurement`] and returns
//! the command with its diagnostics ([`ControlOutput`]).
//!
//! The plant is x' = f + g u + d (first order) or e1' = e2, e2' = f + g u + d (second
//! order). The caller passes the known model part f and the input gain g evaluated at
//! the measured state; every law cancels f and divides by g, which for the paper's
//! plants (f = 0, g = 1, and f = -2 zeta wn e2 - wn^2 e1, g = 1) gives the paper's laws.

use crate::Real;
use crate::error::{ConfigError, Param, StepError, finite, positive};
use crate::gain::{HybridGain, HybridGainConfig, Region};
use crate::ppf::{PerformanceFunction, PpfMemo};
use crate::sign::SignFn;
use crate::transform::{chi_scale, exp_sq, inv_chi, xi_from_x};

/// What a law is given at each step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement<T> {
    /// Time t, s.
    pub t: T,
    /// The constrained error: x (first order) or e1 (second order).
    pub e1: T,
    /// e2 = e1' (second order; ignored by the first-order law).
    pub e2: T,
    /// Known model drift f at the measured state (0 for the paper's first-order plant).
    pub f: T,
    /// Known input gain g at the measured state (1 for the paper's plants).
    pub g: T,
}

impl<T: Real> Measurement<T> {
    /// A first-order measurement x at t with f = 0, g = 1.
    pub fn first_order(t: T, x: T) -> Self {
        Self {
            t,
            e1: x,
            e2: T::zero(),
            f: T::zero(),
            g: T::one(),
        }
    }
    /// A second-order measurement (e1, e2) at t with f = 0, g = 1 (set f with
    /// [`Measurement::with_model`]).
    pub fn second_order(t: T, e1: T, e2: T) -> Self {
        Self {
            t,
            e1,
            e2,
            f: T::zero(),
            g: T::one(),
        }
    }
    /// Sets the known model part f and input gain g.
    #[must_use]
    pub fn with_model(mut self, f: T, g: T) -> Self {
        self.f = f;
        self.g = g;
        self
    }
    /// Whether every field is finite: v 0 is 0 for a finite v and NaN for an infinite
    /// or NaN one, so one comparison of the sum tests all five (one branch, no
    /// per-field tests in the loop).
    #[inline(always)]
    fn all_finite(&self) -> bool {
        let z = T::zero();
        ((self.t * z + self.e1 * z) + (self.e2 * z + self.f * z)) + self.g * z == z
    }
}

/// The command of one step and what each part of the law did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ControlOutput<T> {
    /// The command applied (after saturation).
    pub u: T,
    /// The command before saturation.
    pub u_unsat: T,
    /// The sliding variable: xi for the first-order law, s for the second-order laws.
    pub s: T,
    /// xi = erfinv(e1 / rho) for the laws that use it (first-order and barrier laws);
    /// `None` for the laws that do not need it (as-written and baseline laws, which use
    /// e1 / rho directly and stay defined outside the envelope).
    pub xi: Option<T>,
    /// rho(t).
    pub rho: T,
    /// rho'(t).
    pub rho_dot: T,
    /// G_hyb(s) (`eq: Ghyb`).
    pub gain: T,
    /// Which branch of G_hyb was used.
    pub region: Region,
    /// Whether |u_unsat| exceeded u_max.
    pub saturated: bool,
}

/// The running state of a law: none of the laws needs memory for its command, so this
/// records when the tube |s| <= eps was first entered, and keeps the performance
/// function's [`PpfMemo`] (which lets rho(t) advance by one multiplication when the law
/// is stepped at a fixed rate). Use one state per run, stepped forward in time; a state
/// stepped backwards or irregularly still gives exact values (it re-anchors).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LawState<T> {
    /// Steps taken.
    pub steps: u64,
    /// Time of the first step with |s| <= eps, if any.
    pub tube_entry: Option<T>,
    /// The performance function's memo.
    pub ppf: PpfMemo<T>,
}

impl<T: Real> LawState<T> {
    #[inline]
    fn record(&mut self, t: T, region: Region) {
        self.steps += 1;
        if self.tube_entry.is_none() && region == Region::Inner {
            self.tube_entry = Some(t);
        }
    }
}

/// A control law: one required method.
pub trait Controller<T: Real> {
    /// Whether [`step`](Self::step) refuses every measurement with a non-finite field
    /// (an error, the state untouched) before anything else. A loop can then leave the
    /// finiteness test of the state to the next step and look at the state only when
    /// the step fails. The laws of this module do; the default is `false`.
    const REJECTS_NON_FINITE: bool = false;

    /// One step: the command for measurement `m`, with diagnostics.
    fn step(
        &self,
        state: &mut LawState<T>,
        m: &Measurement<T>,
    ) -> Result<ControlOutput<T>, StepError>;

    /// Calls `v` with the concrete law behind this controller: the controller itself,
    /// or for [`Law`] the law of its variant. A loop written as a [`LawVisitor`] is then
    /// compiled once per law, without a match on the variant at every step.
    #[inline]
    fn visit<V: LawVisitor<T>>(&self, v: V) -> V::Output
    where
        Self: Sized,
    {
        v.visit(self)
    }
}

/// Code to run with a concrete law (see [`Controller::visit`]).
pub trait LawVisitor<T: Real> {
    /// What the code returns.
    type Output;
    /// Runs with `law`.
    fn visit<C: Controller<T>>(self, law: &C) -> Self::Output;
}

/// Parameters shared by every law: the hybrid gain, the sign function and the actuator
/// limit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LawConfig<T> {
    /// The hybrid gain (`eq: Ghyb`).
    pub gain: HybridGainConfig<T>,
    /// The sign function in G sgn(s).
    pub sign: SignFn<T>,
    /// Optional actuator limit |u| <= u_max (u_max > 0).
    pub u_max: Option<T>,
    /// Smallest |g| accepted (default 1e-9); below it a step fails with
    /// [`StepError::InputGainTooSmall`].
    pub g_min: T,
}

impl<T: Real> LawConfig<T> {
    /// A configuration with the hard sign, no saturation and g_min = 1e-9.
    pub fn new(gain: HybridGainConfig<T>) -> Self {
        Self {
            gain,
            sign: SignFn::Hard,
            u_max: None,
            g_min: T::lit(1e-9),
        }
    }
    /// Sets the sign function.
    #[must_use]
    pub fn with_sign(mut self, sign: SignFn<T>) -> Self {
        self.sign = sign;
        self
    }
    /// Sets the actuator limit.
    #[must_use]
    pub fn with_u_max(mut self, u_max: Option<T>) -> Self {
        self.u_max = u_max;
        self
    }
}

/// The validated shared part of a law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LawCore<T> {
    gain: HybridGain<T>,
    sign: SignFn<T>,
    u_max: Option<T>,
    g_min: T,
}

impl<T: Real> LawCore<T> {
    /// Validates the gain, the sign function, u_max > 0 and g_min > 0.
    pub fn new(c: LawConfig<T>) -> Result<Self, ConfigError> {
        let gain = c.gain.build()?;
        let sign = c.sign.validate()?;
        if let Some(u) = c.u_max {
            positive(Param::UMax, u)?;
        }
        positive(Param::G, c.g_min)?;
        Ok(Self {
            gain,
            sign,
            u_max: c.u_max,
            g_min: c.g_min,
        })
    }
    /// The hybrid gain.
    pub fn gain(&self) -> &HybridGain<T> {
        &self.gain
    }
    /// The sign function.
    pub fn sign(&self) -> SignFn<T> {
        self.sign
    }
    /// The actuator limit.
    pub fn u_max(&self) -> Option<T> {
        self.u_max
    }
    /// The smallest |g| accepted.
    pub fn g_min(&self) -> T {
        self.g_min
    }

    #[inline(always)]
    fn check(&self, m: &Measurement<T>) -> Result<(), StepError> {
        if !m.all_finite() {
            return Err(StepError::NonFiniteInput);
        }
        if !(m.g.abs() >= self.g_min) {
            return Err(StepError::InputGainTooSmall {
                g: m.g.to_f64_exact(),
            });
        }
        Ok(())
    }

    /// Finishes a step: `num` is g u before division by g; saturates and packs the
    /// diagnostics.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn finish(
        &self,
        state: &mut LawState<T>,
        m: &Measurement<T>,
        num: T,
        s: T,
        xi: Option<T>,
        rho: (T, T),
        g: crate::gain::GainEval<T>,
    ) -> Result<ControlOutput<T>, StepError> {
        let u_unsat = num / m.g;
        if !u_unsat.is_finite() {
            return Err(StepError::NonFiniteOutput);
        }
        let (u, saturated) = match self.u_max {
            Some(lim) if u_unsat.abs() > lim => (lim.copysign(u_unsat), true),
            _ => (u_unsat, false),
        };
        state.record(m.t, g.region);
        Ok(ControlOutput {
            u,
            u_unsat,
            s,
            xi,
            rho: rho.0,
            rho_dot: rho.1,
            gain: g.gain,
            region: g.region,
            saturated,
        })
    }
}

/// The start of every step of a law that needs xi: the shared checks, rho(t) and
/// rho'(t), xi = erfinv(e1/rho) (an error outside the envelope) and Psi = e1/rho.
#[inline(always)]
fn on_envelope<T: Real, P: PerformanceFunction<T>>(
    core: &LawCore<T>,
    ppf: &P,
    state: &mut LawState<T>,
    m: &Measurement<T>,
) -> Result<(T, T, T, T), StepError> {
    core.check(m)?;
    let (rho, rho_dot) = ppf.eval_seq(&mut state.ppf, m.t);
    let xi = xi_from_x(m.e1, rho).map_err(|e| outside(e, rho))?;
    Ok((rho, rho_dot, xi, m.e1 / rho))
}

fn outside<T: Real>(e: crate::transform::OutsideEnvelope, rho: T) -> StepError {
    StepError::OutsideEnvelope {
        ratio: e.ratio,
        rho: rho.to_f64_exact(),
    }
}

/// The first-order PPF-aware law (`eq: control law fos`), generalised to
/// x' = f(x) + g(x) u + d:
///
/// u = (rho' Psi(xi) - G_hyb(xi) sgn(xi) / chi - f) / g,
///
/// which gives the closed loop xi' = -G_hyb(xi) sgn(xi) + chi d (`eq:xi_cl`). Psi(xi) is
/// computed as x / rho, its exact value, and 1/chi directly ([`inv_chi`]). The law
/// needs xi, so a state on or outside the envelope is a [`StepError::OutsideEnvelope`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FirstOrderPpf<T, P> {
    ppf: P,
    core: LawCore<T>,
}

impl<T: Real, P: PerformanceFunction<T>> FirstOrderPpf<T, P> {
    /// Validates the law's parameters.
    pub fn new(ppf: P, law: LawConfig<T>) -> Result<Self, ConfigError> {
        Ok(Self {
            ppf,
            core: LawCore::new(law)?,
        })
    }
    /// The performance function.
    pub fn ppf(&self) -> &P {
        &self.ppf
    }
    /// The shared parameters.
    pub fn core(&self) -> &LawCore<T> {
        &self.core
    }
}

impl<T: Real, P: PerformanceFunction<T>> Controller<T> for FirstOrderPpf<T, P> {
    const REJECTS_NON_FINITE: bool = true;
    #[inline(always)]
    fn step(
        &self,
        state: &mut LawState<T>,
        m: &Measurement<T>,
    ) -> Result<ControlOutput<T>, StepError> {
        let (rho, rho_dot, xi, psi) = on_envelope(&self.core, &self.ppf, state, m)?;
        let g = self.core.gain.eval(xi);
        let sw = g.gain * self.core.sign.eval(xi) * inv_chi(xi, rho);
        let num = rho_dot * psi - sw - m.f;
        self.core
            .finish(state, m, num, xi, Some(xi), (rho, rho_dot), g)
    }
}

/// The constructor and accessors every law with a surface slope c shares (the three
/// second-order laws hold the same parts: a PPF, c and the [`LawCore`]).
macro_rules! surface_law_parts {
    ($law:ident) => {
        impl<T: Real, P: PerformanceFunction<T>> $law<T, P> {
            /// Validates c > 0 and the shared parameters (for [`NonPpf`] the PPF is used
            /// only for diagnostics: rho and xi in the output).
            pub fn new(ppf: P, c: T, law: LawConfig<T>) -> Result<Self, ConfigError> {
                Ok(Self {
                    ppf,
                    c: slope(c)?,
                    core: LawCore::new(law)?,
                })
            }
            /// The surface slope c.
            pub fn c(&self) -> T {
                self.c
            }
            /// The performance function.
            pub fn ppf(&self) -> &P {
                &self.ppf
            }
            /// The shared parameters.
            pub fn core(&self) -> &LawCore<T> {
                &self.core
            }
        }
    };
}

/// Surface slope c > 0 shared by the second-order laws.
fn slope<T: Real>(c: T) -> Result<T, ConfigError> {
    positive(Param::C, c)
}

/// The second-order PPF-aware law exactly as written (`eq:s_def sos`, `eq:u_law sos`):
///
/// s = e2 + c Psi(xi),  u = (-f - (c / rho)(e2 - rho' Psi) - G_hyb(s) sgn(s)) / g,
///
/// which for the paper's oscillator (f = -2 zeta wn e2 - wn^2 e1, g = 1, e1 = rho Psi)
/// is u = wn^2 rho Psi + (2 zeta wn - c/rho) e2 + c rho'/rho Psi - G sgn(s) and gives
/// s' = -G sgn(s) + d (`eq:sdot_closed`).
///
/// Psi(xi) = erf(erfinv(e1/rho)) = e1/rho, and the law uses that identity, so it stays
/// defined when |e1| >= rho: the surface is linear time-varying, not a barrier, and the
/// envelope can be left (docs/paper-notes.md#claim-6); the violation is then measurable.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PpfAsWritten<T, P> {
    ppf: P,
    c: T,
    core: LawCore<T>,
}

surface_law_parts!(PpfAsWritten);

impl<T: Real, P: PerformanceFunction<T>> Controller<T> for PpfAsWritten<T, P> {
    const REJECTS_NON_FINITE: bool = true;
    #[inline(always)]
    fn step(
        &self,
        state: &mut LawState<T>,
        m: &Measurement<T>,
    ) -> Result<ControlOutput<T>, StepError> {
        self.core.check(m)?;
        let (rho, rho_dot) = self.ppf.eval_seq(&mut state.ppf, m.t);
        let psi = m.e1 / rho;
        let s = m.e2 + self.c * psi;
        let g = self.core.gain.eval(s);
        let num = -m.f - (self.c / rho) * (m.e2 - rho_dot * psi) - g.gain * self.core.sign.eval(s);
        self.core.finish(state, m, num, s, None, (rho, rho_dot), g)
    }
}

/// The non-PPF HG-FTSMC baseline (the paper's comparator, docs/paper-notes.md#default-baseline):
///
/// s = e2 + c e1,  u = (-f - c e2 - G_hyb(s) sgn(s)) / g,
///
/// for the oscillator u = wn^2 e1 + (2 zeta wn - c) e2 - G sgn(s); s' = -G sgn(s) + d.
/// It has no envelope; the reported rho is that of the PPF it is compared against.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NonPpf<T, P> {
    ppf: P,
    c: T,
    core: LawCore<T>,
}

surface_law_parts!(NonPpf);

impl<T: Real, P: PerformanceFunction<T>> Controller<T> for NonPpf<T, P> {
    const REJECTS_NON_FINITE: bool = true;
    #[inline(always)]
    fn step(
        &self,
        state: &mut LawState<T>,
        m: &Measurement<T>,
    ) -> Result<ControlOutput<T>, StepError> {
        self.core.check(m)?;
        let (rho, rho_dot) = self.ppf.eval_seq(&mut state.ppf, m.t);
        let s = m.e2 + self.c * m.e1;
        let g = self.core.gain.eval(s);
        let num = -m.f - self.c * m.e2 - g.gain * self.core.sign.eval(s);
        self.core.finish(state, m, num, s, None, (rho, rho_dot), g)
    }
}

/// A barrier-surface PPF-aware law: s = e2 + c xi, xi = erfinv(e1 / rho).
///
/// Derivation. From e1 = rho Psi(xi), xi' = chi (e2 - rho' Psi) (`eq:xi_dyn sos`), so
///
/// s' = e2' + c xi' = f + g u + d + c chi (e2 - rho' Psi).
///
/// Choosing
///
/// u = (-f - c chi (e2 - rho' Psi) - G_hyb(s) sgn(s)) / g
///
/// gives s' = -G_hyb(s) sgn(s) + d exactly, the same sliding dynamics as
/// `eq:sdot_closed`. Because c xi grows without bound as |e1| -> rho, a bounded s keeps xi
/// bounded: from xi' = chi (s - c xi - rho' Psi) and chi > 0, |xi| cannot grow past
/// (sup|s| + sup(-rho')) / c, which certifies |e1| < rho (docs/paper-notes.md#barrier-surface). The law needs xi,
/// so a state on or outside the envelope is a [`StepError::OutsideEnvelope`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PpfBarrier<T, P> {
    ppf: P,
    c: T,
    core: LawCore<T>,
}

surface_law_parts!(PpfBarrier);

impl<T: Real, P: PerformanceFunction<T>> Controller<T> for PpfBarrier<T, P> {
    const REJECTS_NON_FINITE: bool = true;
    #[inline(always)]
    fn step(
        &self,
        state: &mut LawState<T>,
        m: &Measurement<T>,
    ) -> Result<ControlOutput<T>, StepError> {
        let (rho, rho_dot, xi, psi) = on_envelope(&self.core, &self.ppf, state, m)?;
        let s = m.e2 + self.c * xi;
        let g = self.core.gain.eval(s);
        // c chi = (c sqrt(pi) / (2 rho)) e^{xi^2}: the factor of rho is formed from rho
        // alone, so the step waits for xi -> e^{xi^2} -> one product, not a division.
        let c_chi = chi_scale(self.c, rho) * exp_sq(xi);
        let num = -m.f - c_chi * (m.e2 - rho_dot * psi) - g.gain * self.core.sign.eval(s);
        self.core
            .finish(state, m, num, s, Some(xi), (rho, rho_dot), g)
    }
}

/// Which law a [`Law`] holds (`law = ...` in scenario files).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "snake_case")
)]
pub enum LawKind {
    /// `first_order_ppf`: the first-order PPF-aware law (`eq: control law fos`) on
    /// xi = erfinv(x/rho), [`FirstOrderPpf`]; needs a first-order plant.
    FirstOrderPpf,
    /// `ppf_as_written`: the second-order PPF-aware law as the paper writes it
    /// (`eq:u_law sos`, s = e2 + c e1/rho), [`PpfAsWritten`].
    PpfAsWritten,
    /// `non_ppf`: the non-PPF HG-FTSMC baseline (s = e2 + c e1), [`NonPpf`].
    NonPpf,
    /// `ppf_barrier`: the barrier-surface PPF-aware law (s = e2 + c xi), [`PpfBarrier`].
    PpfBarrier,
}

impl LawKind {
    /// The name used in scenario files.
    pub const fn name(self) -> &'static str {
        match self {
            LawKind::FirstOrderPpf => "first_order_ppf",
            LawKind::PpfAsWritten => "ppf_as_written",
            LawKind::NonPpf => "non_ppf",
            LawKind::PpfBarrier => "ppf_barrier",
        }
    }
    /// Whether the law needs a second-order plant.
    pub const fn second_order(self) -> bool {
        !matches!(self, LawKind::FirstOrderPpf)
    }
}

/// Any of the laws, for code that picks one at run time (match dispatch, no allocation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Law<T, P> {
    /// [`FirstOrderPpf`].
    FirstOrderPpf(FirstOrderPpf<T, P>),
    /// [`PpfAsWritten`].
    PpfAsWritten(PpfAsWritten<T, P>),
    /// [`NonPpf`].
    NonPpf(NonPpf<T, P>),
    /// [`PpfBarrier`].
    PpfBarrier(PpfBarrier<T, P>),
}

impl<T: Real, P: PerformanceFunction<T>> Law<T, P> {
    /// Builds the law of `kind`; `c` is ignored by the first-order law.
    pub fn new(kind: LawKind, ppf: P, c: T, law: LawConfig<T>) -> Result<Self, ConfigError> {
        Ok(match kind {
            LawKind::FirstOrderPpf => Law::FirstOrderPpf(FirstOrderPpf::new(ppf, law)?),
            LawKind::PpfAsWritten => Law::PpfAsWritten(PpfAsWritten::new(ppf, c, law)?),
            LawKind::NonPpf => Law::NonPpf(NonPpf::new(ppf, c, law)?),
            LawKind::PpfBarrier => Law::PpfBarrier(PpfBarrier::new(ppf, c, law)?),
        })
    }
    /// Which law this is.
    pub fn kind(&self) -> LawKind {
        match self {
            Law::FirstOrderPpf(_) => LawKind::FirstOrderPpf,
            Law::PpfAsWritten(_) => LawKind::PpfAsWritten,
            Law::NonPpf(_) => LawKind::NonPpf,
            Law::PpfBarrier(_) => LawKind::PpfBarrier,
        }
    }
    /// The shared parameters.
    pub fn core(&self) -> &LawCore<T> {
        match self {
            Law::FirstOrderPpf(l) => l.core(),
            Law::PpfAsWritten(l) => l.core(),
            Law::NonPpf(l) => l.core(),
            Law::PpfBarrier(l) => l.core(),
        }
    }
}

impl<T: Real, P: PerformanceFunction<T>> Controller<T> for Law<T, P> {
    const REJECTS_NON_FINITE: bool = true;
    #[inline(always)]
    fn step(
        &self,
        state: &mut LawState<T>,
        m: &Measurement<T>,
    ) -> Result<ControlOutput<T>, StepError> {
        match self {
            Law::FirstOrderPpf(l) => l.step(state, m),
            Law::PpfAsWritten(l) => l.step(state, m),
            Law::NonPpf(l) => l.step(state, m),
            Law::PpfBarrier(l) => l.step(state, m),
        }
    }
    #[inline]
    fn visit<V: LawVisitor<T>>(&self, v: V) -> V::Output {
        match self {
            Law::FirstOrderPpf(l) => v.visit(l),
            Law::PpfAsWritten(l) => v.visit(l),
            Law::NonPpf(l) => v.visit(l),
            Law::PpfBarrier(l) => v.visit(l),
        }
    }
}

/// The paper's second-order plant model (`eq:so_sys`): f(e1, e2) = -2 zeta wn e2 - wn^2 e1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Oscillator<T> {
    wn: T,
    zeta: T,
}

impl<T: Real> Oscillator<T> {
    /// Validates wn > 0 (rad/s) and zeta >= 0.
    pub fn new(wn: T, zeta: T) -> Result<Self, ConfigError> {
        positive(Param::Wn, wn)?;
        finite(Param::Zeta, zeta)?;
        crate::error::non_negative(Param::Zeta, zeta)?;
        Ok(Self { wn, zeta })
    }
    /// Natural frequency wn, rad/s.
    pub fn wn(&self) -> T {
        self.wn
    }
    /// Damping ratio zeta.
    pub fn zeta(&self) -> T {
        self.zeta
    }
    /// f(e1, e2) = -2 zeta wn e2 - wn^2 e1.
    #[inline]
    pub fn f(&self, e1: T, e2: T) -> T {
        -T::lit(2.0) * self.zeta * self.wn * e2 - self.wn * self.wn * e1
    }
}
