//! One step of N second-order laws of the same shape (the same law kind, sign-function
//! kind, inner law and saturation; any gains, c, PPF per lane) on N measurements at
//! the same time t.
//!
//! The scalar laws keep branches (the hybrid gain's regions, erfinv's ranges, the
//! envelope test, saturation); here each is computed with the scalar law's operations
//! in the same order and chosen by a mask: the hot branches (the surface, the Gaussian
//! inner gain's polynomial, erfinv's central range, the barrier law's exponential, the
//! smoothed sign, saturation, the outer gain's power, erfinv's outer ranges) in lanes,
//! through the kernels shared with the scalar code (`kernels::estrin`,
//! `kernels::erf_inv_central`, `kernels::erf_inv_far_lanes`, `kernels::exp_near`,
//! `kernels::pow_lanes`); the cold ones (the mixed-power inner law, tanh, the errors,
//! the kernels' rare far arguments) per lane by calling the scalar code itself. Each lane therefore gives
//! the bits of [`Controller::step`](crate::law::Controller::step) on its own law
//! (tests/lanes.rs checks it bit for bit).

use super::ppf::LanePpf;
use super::{F64x, Mask};
use crate::StepError;
use crate::gain::{HybridGain, InnerLaw};
use crate::kernels::{erf_inv_central, erf_inv_far_lanes, exp_lanes, pow_lanes};
use crate::law::{Law, LawCore};
use crate::ppf::ExpPpf;
use crate::sign::SignFn;
use core::ops::Not;
use num_traits::Float;

/// Which second-order law the lanes run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LaneKind {
    /// [`crate::law::PpfAsWritten`].
    PpfAsWritten,
    /// [`crate::law::NonPpf`].
    NonPpf,
    /// [`crate::law::PpfBarrier`].
    PpfBarrier,
}

/// The sign function of every lane (one kind, delta per lane).
#[derive(Debug, Clone, Copy)]
enum LaneSign<const N: usize> {
    Hard,
    Smooth(F64x<N>),
    Saturation(F64x<N>),
    /// tanh per lane (the library's), through the scalar [`SignFn`].
    Tanh([SignFn<f64>; N]),
}

/// What N laws are given at one step (the same t).
#[derive(Debug, Clone, Copy)]
pub struct LaneMeasurement<const N: usize> {
    /// Time t, s.
    pub t: f64,
    /// e1 per lane.
    pub e1: F64x<N>,
    /// e2 per lane.
    pub e2: F64x<N>,
    /// The known drift f per lane.
    pub f: F64x<N>,
    /// The input gain g per lane.
    pub g: F64x<N>,
}

/// The commands and diagnostics of N lanes (the fields of
/// [`ControlOutput`](crate::law::ControlOutput) per lane), and which lanes failed.
#[derive(Debug, Clone, Copy)]
pub struct LaneOutput<const N: usize> {
    /// Applied command.
    pub u: F64x<N>,
    /// Command before saturation.
    pub u_unsat: F64x<N>,
    /// Sliding variable s.
    pub s: F64x<N>,
    /// xi (the barrier law; 0 for the others).
    pub xi: F64x<N>,
    /// rho(t).
    pub rho: F64x<N>,
    /// rho'(t).
    pub rho_dot: F64x<N>,
    /// G_hyb(s).
    pub gain: F64x<N>,
    /// Lanes in the inner region |s| <= eps.
    pub inner: Mask<N>,
    /// Lanes whose command was saturated.
    pub saturated: Mask<N>,
    /// Lanes whose step failed (see [`LaneLaw::error`]).
    pub fail: Mask<N>,
}

/// N validated second-order laws of one shape, ready to step together.
#[derive(Debug, Clone)]
pub struct LaneLaw<const N: usize> {
    kind: LaneKind,
    c: F64x<N>,
    /// c sqrt(pi) / 2 (the barrier law's chi factor before the division by rho).
    c_spi: F64x<N>,
    eps: F64x<N>,
    g_min: F64x<N>,
    gains: [HybridGain<f64>; N],
    /// The outer law's k0, k1, gamma and eps0^gamma per lane.
    outer: [F64x<N>; 4],
    gauss: Option<[F64x<N>; 5]>,
    sign: LaneSign<N>,
    u_max: Option<F64x<N>>,
}

fn lane_kind(law: &Law<f64, ExpPpf<f64>>) -> Option<(LaneKind, f64, &LawCore<f64>, ExpPpf<f64>)> {
    Some(match law {
        Law::PpfAsWritten(l) => (LaneKind::PpfAsWritten, l.c(), l.core(), *l.ppf()),
        Law::NonPpf(l) => (LaneKind::NonPpf, l.c(), l.core(), *l.ppf()),
        Law::PpfBarrier(l) => (LaneKind::PpfBarrier, l.c(), l.core(), *l.ppf()),
        Law::FirstOrderPpf(_) => return None,
    })
}

/// One key per shape: laws with equal keys can share lanes.
fn shape_key(law: &Law<f64, ExpPpf<f64>>) -> Option<(LaneKind, u8, bool, bool)> {
    let (kind, _, core, _) = lane_kind(law)?;
    let sign = match core.sign() {
        SignFn::Hard => 0,
        SignFn::Smooth { .. } => 1,
        SignFn::Saturation { .. } => 2,
        SignFn::Tanh { .. } => 3,
    };
    let gauss = matches!(core.gain().config().inner, InnerLaw::Gaussian { .. });
    Some((kind, sign, gauss, core.u_max().is_some()))
}

/// Whether two laws can share lanes (the same law kind, sign-function kind, inner law
/// kind and saturation); `false` for the first-order law.
pub fn same_shape(a: &Law<f64, ExpPpf<f64>>, b: &Law<f64, ExpPpf<f64>>) -> bool {
    matches!((shape_key(a), shape_key(b)), (Some(x), Some(y)) if x == y)
}

impl<const N: usize> LaneLaw<N> {
    /// The laws of N lanes and their performance functions (memo empty); `None` unless
    /// all have one shape ([`same_shape`]).
    pub fn new(laws: &[Law<f64, ExpPpf<f64>>; N]) -> Option<(Self, LanePpf<N>)> {
        let first = laws.first()?;
        if !laws.iter().all(|l| same_shape(first, l)) {
            return None;
        }
        let parts = laws.each_ref().map(lane_kind);
        let mut ok = true;
        let part = |l: usize| parts.get(l).copied().flatten();
        let lanes = |f: &dyn Fn(f64, &LawCore<f64>) -> f64| {
            let mut v = [0.0; N];
            for (l, x) in v.iter_mut().enumerate() {
                if let Some((_, c, core, _)) = part(l) {
                    *x = f(c, core);
                }
            }
            F64x(v)
        };
        let (kind, _, core0, ppf0) = part(0)?;
        let delta = lanes(&|_, core| match core.sign() {
            SignFn::Smooth { delta } | SignFn::Saturation { delta } | SignFn::Tanh { delta } => {
                delta
            }
            SignFn::Hard => 0.0,
        });
        let sign = match core0.sign() {
            SignFn::Hard => LaneSign::Hard,
            SignFn::Smooth { .. } => LaneSign::Smooth(delta),
            SignFn::Saturation { .. } => LaneSign::Saturation(delta),
            SignFn::Tanh { .. } => LaneSign::Tanh(core::array::from_fn(|l| {
                part(l).map_or(SignFn::Hard, |p| p.2.sign())
            })),
        };
        let gains = core::array::from_fn(|l| part(l).map_or(*core0.gain(), |p| *p.2.gain()));
        let gauss = matches!(core0.gain().config().inner, InnerLaw::Gaussian { .. }).then(|| {
            core::array::from_fn(|i| {
                lanes(&|_, core| core.gain().gauss_poly().get(i).copied().unwrap_or(0.0))
            })
        });
        let ppf = core::array::from_fn(|l| part(l).map_or(ppf0, |p| p.3));
        let spi = Float::sqrt(core::f64::consts::PI) / 2.0;
        ok &= parts.iter().all(Option::is_some);
        let law = Self {
            kind,
            c: lanes(&|c, _| c),
            c_spi: lanes(&|c, _| c * spi),
            eps: lanes(&|_, core| core.gain().config().eps),
            g_min: lanes(&|_, core| core.g_min()),
            gains,
            outer: [
                lanes(&|_, core| core.gain().config().k0),
                lanes(&|_, core| core.gain().config().k1),
                lanes(&|_, core| core.gain().config().gamma),
                lanes(&|_, core| core.gain().eps0_pow_gamma()),
            ],
            gauss,
            sign,
            u_max: core0
                .u_max()
                .map(|_| lanes(&|_, core| core.u_max().unwrap_or(f64::INFINITY))),
        };
        ok.then(|| (law, LanePpf::new(ppf)))
    }

    /// The law kind of the lanes.
    pub fn kind(&self) -> LaneKind {
        self.kind
    }

    /// G_hyb(z) per lane and the lanes in the inner region.
    #[inline(always)]
    fn gain(&self, z: F64x<N>) -> (F64x<N>, Mask<N>) {
        let r = z.abs();
        let outer = r.gt(self.eps);
        let (mut g, slow) = match &self.gauss {
            Some([c0, c1, c2, c3, c4]) => {
                let r = r.abs();
                let z = r * r;
                let z2 = z * z;
                let poly = (*c0 - *c1 * z) + z2 * ((*c2 - *c3 * z) + *c4 * z2);
                (poly, z.lt(F64x::splat(1.0 / 512.0)).not())
            }
            None => (F64x::splat(0.0), Mask::splat(true)),
        };
        if outer.any() {
            // HybridGain::outer's operations in lanes (r^gamma by the shared kernel).
            let [k0, k1, gamma, e0g] = self.outer;
            let rg = pow_lanes(F64x::select(outer, r, F64x::splat(1.0)).abs(), gamma);
            g = F64x::select(outer, k0 + k1 * rg / (e0g + rg), g);
        }
        let slow = slow.and(outer.not());
        if slow.any() {
            for (l, gain) in self.gains.iter().enumerate() {
                if slow.test(l) {
                    g.set(l, gain.inner(r.lane(l)));
                }
            }
        }
        (g, outer.not())
    }

    /// The sign function per lane.
    #[inline(always)]
    fn sign(&self, s: F64x<N>) -> F64x<N> {
        let (zero, one) = (F64x::splat(0.0), F64x::splat(1.0));
        match &self.sign {
            LaneSign::Hard => F64x::select(s.gt(zero), one, F64x::select(s.lt(zero), -one, zero)),
            LaneSign::Smooth(delta) => s / (s.abs() + *delta),
            LaneSign::Saturation(delta) => (s / *delta).max(-one).min(one),
            LaneSign::Tanh(f) => {
                let mut r = s;
                for (l, f) in f.iter().enumerate() {
                    r.set(l, f.eval(s.lane(l)));
                }
                r
            }
        }
    }

    /// One step of every lane at m.t (the lanes' PPF memo in `ppf`). Lanes whose step
    /// fails are flagged in `fail`; [`LaneLaw::error`] gives the scalar law's error.
    #[inline(always)]
    pub fn step(&self, ppf: &mut LanePpf<N>, m: &LaneMeasurement<N>) -> LaneOutput<N> {
        let zero = F64x::splat(0.0);
        let mut fail = input_ok(m, self.g_min).not();
        let (rho, rho_dot) = ppf.eval_seq(m.t);
        let (s, xi, psi) = match self.kind {
            LaneKind::PpfAsWritten => {
                let psi = m.e1 / rho;
                (m.e2 + self.c * psi, zero, psi)
            }
            LaneKind::NonPpf => (m.e2 + self.c * m.e1, zero, zero),
            LaneKind::PpfBarrier => {
                let (xi, outside) = xi_lanes(m.e1, rho);
                fail = fail.or(outside);
                (m.e2 + self.c * xi, xi, m.e1 / rho)
            }
        };
        let (g, inner) = self.gain(s);
        let sg = self.sign(s);
        let num = match self.kind {
            LaneKind::PpfAsWritten => -m.f - (self.c / rho) * (m.e2 - rho_dot * psi) - g * sg,
            LaneKind::NonPpf => -m.f - self.c * m.e2 - g * sg,
            LaneKind::PpfBarrier => {
                let c_chi = (self.c_spi / rho) * exp_lanes(xi * xi);
                -m.f - c_chi * (m.e2 - rho_dot * psi) - g * sg
            }
        };
        let u_unsat = num / m.g;
        fail = fail.or(u_unsat.finite().not());
        let (u, saturated) = match self.u_max {
            Some(lim) => {
                let sat = u_unsat.abs().gt(lim);
                (F64x::select(sat, lim.copysign(u_unsat), u_unsat), sat)
            }
            None => (u_unsat, Mask::splat(false)),
        };
        LaneOutput {
            u,
            u_unsat,
            s,
            xi,
            rho,
            rho_dot,
            gain: g,
            inner,
            saturated,
            fail,
        }
    }

    /// The error of lane l's step (`None` if it did not fail): the scalar law's checks
    /// in its order (inputs, |g|, the envelope, the command).
    pub fn error(
        &self,
        m: &LaneMeasurement<N>,
        out: &LaneOutput<N>,
        l: usize,
    ) -> Option<StepError> {
        if !out.fail.test(l) {
            return None;
        }
        let (e1, e2, f, g) = (m.e1.lane(l), m.e2.lane(l), m.f.lane(l), m.g.lane(l));
        if !(m.t.is_finite() && e1.is_finite() && e2.is_finite() && f.is_finite() && g.is_finite())
        {
            return Some(StepError::NonFiniteInput);
        }
        if !(g.abs() >= self.g_min.lane(l)) {
            return Some(StepError::InputGainTooSmall { g });
        }
        let rho = out.rho.lane(l);
        if self.kind == LaneKind::PpfBarrier {
            if let Err(e) = crate::transform::xi_from_x(e1, rho) {
                return Some(StepError::OutsideEnvelope {
                    ratio: e.ratio,
                    rho,
                });
            }
        }
        Some(StepError::NonFiniteOutput)
    }
}

/// The scalar law's input test per lane: every field finite and |g| >= g_min.
#[inline(always)]
fn input_ok<const N: usize>(m: &LaneMeasurement<N>, g_min: F64x<N>) -> Mask<N> {
    let z = F64x::splat(0.0);
    let t = F64x::splat(m.t);
    let sum = ((t * z + m.e1 * z) + (m.e2 * z + m.f * z)) + m.g * z;
    sum.eq(z).and(m.g.abs().ge(g_min))
}

/// xi = erfinv(x / rho) per lane as `transform::xi_from_x` computes it in f64 (the
/// central range in lanes, the others per lane through the scalar kernel), and the
/// lanes on or outside the envelope (xi 0 there).
#[inline(always)]
fn xi_lanes<const N: usize>(x: F64x<N>, rho: F64x<N>) -> (F64x<N>, Mask<N>) {
    let (zero, one) = (F64x::splat(0.0), F64x::splat(1.0));
    let ax = x.abs();
    let gap = rho - ax;
    let bad = gap
        .gt(zero)
        .not()
        .or(rho.finite().not())
        .or(x.finite().not());
    let margin = ax.lt(rho / F64x::splat(2.0)).not();
    let m = gap / rho;
    let y = ax / rho;
    let p = F64x::select(bad, zero, F64x::select(margin, one - m, y));
    let q = F64x::select(bad, one, F64x::select(margin, m, one - y));
    let central = p.le(F64x::splat(0.5));
    let mut mag = erf_inv_central(p);
    let far = central.not();
    if far.any() {
        mag = erf_inv_far_lanes(q, far, mag);
    }
    // erf_inv_impl's factor s = 1 (exact).
    let mag = one * mag;
    let bad = bad.or(margin.and(mag.finite().not()));
    let xi = F64x::select(x.lt(zero), -mag, mag);
    (F64x::select(bad, zero, xi), bad)
}
