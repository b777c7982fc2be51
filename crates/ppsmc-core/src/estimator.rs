//! Velocity estimation from sampled positions: Levant's robust exact differentiator
//! (first and second order) in a discrete form suited to sampling, and a linear
//! high-gain observer. `no_std`, allocation-free, generic over `f32`/`f64`, so firmware
//! runs the code the simulator runs.
//!
//! A configuration is validated once ([`DifferentiatorConfig::build`]) into a
//! [`Differentiator`] that holds the precomputed coefficients; the state of one signal
//! is the small `Copy` struct [`DiffState`].
//!
//! # The discrete differentiator
//!
//! For a signal f sampled every tau with |f^(n+1)| <= L, the n-th order differentiator
//! in non-recursive form (Levant 2003, "Higher-order sliding modes, differentiation and
//! output-feedback control", Int. J. Control 76(9/10)) is, with e = z_0 - f,
//!
//! ```text
//! z_i' = -k_i L^((i+1)/(n+1)) |e|^((n-i)/(n+1)) sgn(e) + z_{i+1},  i = 0..n-1
//! z_n' = -k_n L sgn(e)
//! ```
//!
//! and is discretised with the Taylor terms of Livne & Levant (2014), "Proper
//! discretization of homogeneous differentiators", Automatica 50(8):
//!
//! ```text
//! z_i(t_{j+1}) = z_i + tau (-k_i L^((i+1)/(n+1)) |e|^((n-i)/(n+1)) sgn(e))
//!                + sum_{s=1}^{n-i} tau^s / s! z_{i+s}
//! ```
//!
//! (all on the right at t_j). Unlike plain Euler, the Taylor terms keep the
//! differentiator exact on polynomials of degree n between corrections, so the accuracy
//! asymptotics of the continuous differentiator hold for the sampled one:
//! |z_i - f^(i)| = O(L tau^(n+1-i)) without noise and O(L^(i/(n+1)) eps^((n+1-i)/(n+1)))
//! under noise bounded by eps.
//!
//! The gains are given as Levant's recursive-form lambdas (defaults Levant 2003:
//! n = 1: 1.5, 1.1; n = 2: 2, 1.5, 1.1) and converted once to the non-recursive k_i
//! above: n = 1: k = (lambda_1, lambda_0); n = 2: k = (lambda_2, lambda_1 sqrt(lambda_2),
//! lambda_0) = (2, 2.12, 1.1) by default, Levant's tabulated values.

use crate::Real;
use crate::error::{ConfigError, Param, positive};

/// The order n of a differentiator: how many derivatives it estimates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum DiffOrder {
    /// n = 1: f and f' (needs |f''| <= L).
    #[default]
    First,
    /// n = 2: f, f' and f'' (needs |f'''| <= L).
    Second,
}

/// A differentiator's configuration: order, Lipschitz bound L, Levant's lambdas and the
/// sampling period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DifferentiatorConfig<T> {
    /// The order n.
    pub order: DiffOrder,
    /// L > 0: the bound on |f^(n+1)|.
    pub lipschitz: T,
    /// Levant's recursive-form lambdas, highest first: n = 1 uses `[lambda_1, lambda_0]`
    /// (the first two entries), n = 2 uses `[lambda_2, lambda_1, lambda_0]`.
    pub lambda: [T; 3],
    /// Sampling period tau > 0, s.
    pub tau: T,
}

impl<T: Real> DifferentiatorConfig<T> {
    /// Levant's 2003 lambdas for `order` (n = 1: 1.5, 1.1; n = 2: 2, 1.5, 1.1).
    pub fn levant(order: DiffOrder, lipschitz: T, tau: T) -> Self {
        let lambda = match order {
            DiffOrder::First => [T::lit(1.5), T::lit(1.1), T::zero()],
            DiffOrder::Second => [T::lit(2.0), T::lit(1.5), T::lit(1.1)],
        };
        Self {
            order,
            lipschitz,
            lambda,
            tau,
        }
    }

    /// Validates L > 0, tau > 0 and the used lambdas > 0 (all finite) and precomputes the
    /// coefficients.
    pub fn build(&self) -> Result<Differentiator<T>, ConfigError> {
        let l = positive(Param::Lipschitz, self.lipschitz)?;
        let tau = positive(Param::Tau, self.tau)?;
        let n = match self.order {
            DiffOrder::First => 1,
            DiffOrder::Second => 2,
        };
        for lam in self.lambda.iter().take(n + 1) {
            positive(Param::DiffLambda, *lam)?;
        }
        let [l0, l1, l2] = self.lambda;
        let (k, p) = match self.order {
            // k_0 L^(1/2) |e|^(1/2), k_1 L.
            DiffOrder::First => (
                [l0 * l.sqrt(), l1 * l, T::zero()],
                [T::lit(0.5), T::zero(), T::zero()],
            ),
            // k_0 L^(1/3) |e|^(2/3), k_1 L^(2/3) |e|^(1/3), k_2 L.
            DiffOrder::Second => {
                let third = T::one() / T::lit(3.0);
                let l13 = l.pow_kernel(third);
                (
                    [l0 * l13, l1 * l0.sqrt() * l13 * l13, l2 * l],
                    [T::lit(2.0) * third, third, T::zero()],
                )
            }
        };
        Ok(Differentiator {
            order: self.order,
            k,
            p,
            tau,
        })
    }
}

/// A validated differentiator (coefficients precomputed).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Differentiator<T> {
    order: DiffOrder,
    /// k_i L^((i+1)/(n+1)).
    k: [T; 3],
    /// The powers (n-i)/(n+1).
    p: [T; 3],
    tau: T,
}

/// The state of one differentiated signal: the estimates z_0..z_n at the next sample.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DiffState<T> {
    /// z_0 (f), z_1 (f'), z_2 (f'', n = 2 only) at the next sample.
    pub z: [T; 3],
    /// Whether a sample has been taken.
    pub started: bool,
}

impl<T: Real> DiffState<T> {
    /// The estimates at the current sample, starting at (f, 0, 0) on the first.
    #[inline]
    fn current(&mut self, f: T) -> [T; 3] {
        if !self.started {
            self.z = [f, T::zero(), T::zero()];
            self.started = true;
        }
        self.z
    }
}

/// |e|^p sgn(e), with |e|^0 sgn(e) = sgn(e) and 0 at e = 0.
#[inline]
fn spow<T: Real>(e: T, p: T) -> T {
    if e == T::zero() {
        T::zero()
    } else if p == T::zero() {
        e.signum()
    } else {
        e.abs().pow_kernel(p) * e.signum()
    }
}

impl<T: Real> Differentiator<T> {
    /// The order.
    pub fn order(&self) -> DiffOrder {
        self.order
    }

    /// The sampling period tau.
    pub fn tau(&self) -> T {
        self.tau
    }

    /// Takes the sample f(t_j) and returns the estimates `[f, f', f'']` at t_j (f'' is 0
    /// for n = 1), then advances the state to t_{j+1}. The first sample starts the
    /// differentiator at z = (f, 0, 0); the estimate at t_j uses the samples up to
    /// t_{j-1} (z_0 is returned as predicted, not replaced by f).
    #[inline]
    pub fn step(&self, st: &mut DiffState<T>, f: T) -> [T; 3] {
        let z = st.current(f);
        let e = z[0] - f;
        let tau = self.tau;
        let [k0, k1, k2] = self.k;
        st.z = match self.order {
            DiffOrder::First => [
                z[0] - tau * k0 * spow(e, self.p[0]) + tau * z[1],
                z[1] - tau * k1 * e.signum() * nonzero(e),
                T::zero(),
            ],
            DiffOrder::Second => {
                let half = T::lit(0.5) * tau * tau;
                [
                    z[0] - tau * k0 * spow(e, self.p[0]) + tau * z[1] + half * z[2],
                    z[1] - tau * k1 * spow(e, self.p[1]) + tau * z[2],
                    z[2] - tau * k2 * e.signum() * nonzero(e),
                ]
            }
        };
        z
    }
}

/// 1 when e != 0, else 0 (sgn(0) = 0).
#[inline]
fn nonzero<T: Real>(e: T) -> T {
    if e == T::zero() { T::zero() } else { T::one() }
}

/// A linear high-gain observer of order 1 (f and f' from samples of f):
/// z_0' = z_1 + (a_1 / eps) (f - z_0), z_1' = (a_2 / eps^2) (f - z_0), discretised with
/// the exact zero-order-hold solution of this linear system over tau (the matrix
/// exponential, computed once), so it is stable for every tau > 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HighGainObserver<T> {
    /// z_{j+1} = phi z_j + gam f_j.
    phi: [[T; 2]; 2],
    gam: [T; 2],
}

impl<T: Real> HighGainObserver<T> {
    /// Observer with poles at -1/eps (double: a_1 = 2, a_2 = 1) for sampling period tau.
    /// Validates eps > 0, tau > 0.
    pub fn new(eps: T, tau: T) -> Result<Self, ConfigError> {
        positive(Param::ObserverEps, eps)?;
        positive(Param::Tau, tau)?;
        // A = [[-2w, 1], [-w^2, 0]] with w = 1/eps: a double pole at -w.
        // exp(A h) = e^{-wh} (I + (A + wI) h); A + wI = [[-w, 1], [-w^2, w]].
        let w = T::one() / eps;
        let h = tau;
        let ex = (-w * h).exp_kernel();
        let phi = [
            [ex * (T::one() - w * h), ex * h],
            [-ex * w * w * h, ex * (T::one() + w * h)],
        ];
        // gam = (I - phi) A^{-1} B-part: the steady state of a constant f is z = (f, 0),
        // so gam = (I - phi) (1, 0)^T restricted: gam = [1 - phi00, -phi10].
        let gam = [T::one() - phi[0][0], -phi[1][0]];
        Ok(Self { phi, gam })
    }

    /// Takes the sample f(t_j), returns `[f, f', 0]` estimated at t_j and advances the
    /// state (started at (f, 0) by the first sample).
    #[inline]
    pub fn step(&self, st: &mut DiffState<T>, f: T) -> [T; 3] {
        let z = st.current(f);
        let p = &self.phi;
        st.z = [
            p[0][0] * z[0] + p[0][1] * z[1] + self.gam[0] * f,
            p[1][0] * z[0] + p[1][1] * z[1] + self.gam[1] * f,
            T::zero(),
        ];
        z
    }
}

/// A velocity estimator: a differentiator or a high-gain observer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Estimator<T> {
    /// Levant's differentiator.
    Levant(Differentiator<T>),
    /// The linear high-gain observer.
    HighGain(HighGainObserver<T>),
}

impl<T: Real> Estimator<T> {
    /// Takes the sample f(t_j) and returns the estimates `[f, f', f'']` at t_j.
    #[inline]
    pub fn step(&self, st: &mut DiffState<T>, f: T) -> [T; 3] {
        match self {
            Estimator::Levant(d) => d.step(st, f),
            Estimator::HighGain(h) => h.step(st, f),
        }
    }
}
