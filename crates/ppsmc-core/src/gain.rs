//! The hybrid gain G_hyb (`eq: Ghyb`) with the mixed-power or the Gaussian
//! (`eq:Gin_gauss`) inner law.

use crate::Real;
use crate::error::{ConfigError, Constraint, Param, err, non_negative, positive};

/// The inner-tube law G_in, used where |z| <= eps.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)
)]
pub enum InnerLaw<T> {
    /// G_in(z) = a |z|^gamma + b |z|^alpha (`eq: Ghyb`), a, b >= 0, a + b > 0, alpha > 1.
    MixedPower {
        /// Coefficient of |z|^gamma.
        a: T,
        /// Coefficient of |z|^alpha.
        b: T,
        /// Power alpha > 1.
        alpha: T,
    },
    /// G_in(z) = Lambda sqrt(pi/2) e^{-z^2/2} (`eq:Gin_gauss`), Lambda > 0.
    Gaussian {
        /// Lambda > 0.
        lambda: T,
    },
}

/// Parameters of the hybrid gain (`eq: Ghyb`).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(deny_unknown_fields)
)]
pub struct HybridGainConfig<T> {
    /// Constant outer gain k0 > 0.
    pub k0: T,
    /// Saturating outer gain k1 >= 0.
    pub k1: T,
    /// Power 0 < gamma < 1 (outer law and mixed-power inner law).
    pub gamma: T,
    /// Outer-law knee eps0 > 0.
    pub eps0: T,
    /// Tube half-width 0 < eps <= eps0 separating the inner and outer laws.
    pub eps: T,
    /// The inner law.
    pub inner: InnerLaw<T>,
}

/// Which branch of `eq: Ghyb` produced the gain.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Region {
    /// |z| <= eps: G_in.
    #[default]
    Inner,
    /// |z| > eps: G_out.
    Outer,
}

impl Region {
    /// 0 for inner, 1 for outer (trace column encoding).
    pub const fn code(self) -> u8 {
        match self {
            Region::Inner => 0,
            Region::Outer => 1,
        }
    }
}

/// A gain value and the region it came from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GainEval<T> {
    /// G_hyb(z) >= 0.
    pub gain: T,
    /// The branch used.
    pub region: Region,
}

/// The validated hybrid gain G_hyb (`eq: Ghyb`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HybridGain<T> {
    cfg: HybridGainConfig<T>,
    eps0_pow_gamma: T,
    /// Lambda sqrt(pi/2) for the Gaussian law (0 for the mixed-power law).
    gauss_scale: T,
    /// The Taylor coefficients of Lambda sqrt(pi/2) e^{-z/2} in z = r^2 (degree 4),
    /// scale included: [1, 1/2, 1/8, 1/48, 1/384] times `gauss_scale`.
    gauss_poly: [T; 5],
}

impl<T: Real> HybridGainConfig<T> {
    /// Validates: k0 > 0, k1 >= 0, 0 < gamma < 1, 0 < eps <= eps0, and the inner law's
    /// rules (a, b >= 0 with a + b > 0 and alpha > 1; or Lambda > 0); all finite.
    pub fn build(self) -> Result<HybridGain<T>, ConfigError> {
        HybridGain::new(self)
    }
}

impl<T: Real> HybridGain<T> {
    /// See [`HybridGainConfig::build`].
    pub fn new(c: HybridGainConfig<T>) -> Result<Self, ConfigError> {
        positive(Param::K0, c.k0)?;
        non_negative(Param::K1, c.k1)?;
        positive(Param::Gamma, c.gamma)?;
        if c.gamma >= T::one() {
            return Err(err(Param::Gamma, Constraint::OpenUnitInterval));
        }
        positive(Param::Eps0, c.eps0)?;
        positive(Param::Eps, c.eps)?;
        if c.eps > c.eps0 {
            return Err(err(Param::Eps, Constraint::AtMostEps0));
        }
        match c.inner {
            InnerLaw::MixedPower { a, b, alpha } => {
                non_negative(Param::A, a)?;
                non_negative(Param::B, b)?;
                if !(a + b > T::zero()) {
                    return Err(err(Param::A, Constraint::SumPositive));
                }
                positive(Param::Alpha, alpha)?;
                if alpha <= T::one() {
                    return Err(err(Param::Alpha, Constraint::GreaterThanOne));
                }
            }
            InnerLaw::Gaussian { lambda } => {
                positive(Param::GaussLambda, lambda)?;
            }
        }
        let gauss_scale = match c.inner {
            InnerLaw::Gaussian { lambda } => lambda * (T::PI() / T::lit(2.0)).sqrt(),
            InnerLaw::MixedPower { .. } => T::zero(),
        };
        let k = |d: f64| gauss_scale / T::lit(d);
        Ok(Self {
            cfg: c,
            eps0_pow_gamma: c.eps0.pow_kernel(c.gamma),
            gauss_scale,
            gauss_poly: [gauss_scale, k(2.0), k(8.0), k(48.0), k(384.0)],
        })
    }

    /// eps0^gamma (the outer law's constant).
    pub(crate) fn eps0_pow_gamma(&self) -> T {
        self.eps0_pow_gamma
    }

    /// The Taylor coefficients of the Gaussian inner law (see [`HybridGain::inner`]).
    pub(crate) fn gauss_poly(&self) -> [T; 5] {
        self.gauss_poly
    }

    /// The configuration this gain was built from.
    pub fn config(&self) -> &HybridGainConfig<T> {
        &self.cfg
    }

    /// G_out(r) = k0 + k1 r^gamma / (eps0^gamma + r^gamma), r = |z|.
    #[inline]
    pub fn outer(&self, r: T) -> T {
        let rg = r.abs().pow_kernel(self.cfg.gamma);
        self.cfg.k0 + self.cfg.k1 * rg / (self.eps0_pow_gamma + rg)
    }

    /// G_in(r) for the configured inner law, r = |z|.
    #[inline(always)]
    pub fn inner(&self, r: T) -> T {
        let r = r.abs();
        match self.cfg.inner {
            InnerLaw::MixedPower { a, b, alpha } => self.mixed_power(a, b, alpha, r),
            InnerLaw::Gaussian { .. } => self.gaussian(r * r),
        }
    }

    /// a r^gamma + b r^alpha (out of line: two power kernels).
    #[inline(never)]
    fn mixed_power(&self, a: T, b: T, alpha: T, r: T) -> T {
        a * r.pow_kernel(self.cfg.gamma) + b * r.pow_kernel(alpha)
    }

    /// Lambda sqrt(pi/2) e^{-z/2} for z = r^2 >= 0. Inside a thin tube (z < 2^-9) the
    /// degree-4 Taylor polynomial in z (truncation z^5 / 3840 < 2^-57 relative),
    /// evaluated in Estrin's form (the scale folded into the coefficients, two levels
    /// of independent products instead of a chain of eight operations: it sits on the
    /// loop's critical path, s -> G -> u); elsewhere `exp` itself.
    #[inline(always)]
    fn gaussian(&self, z: T) -> T {
        if z < T::lit(1.0 / 512.0) {
            let [c0, c1, c2, c3, c4] = self.gauss_poly;
            let z2 = z * z;
            (c0 - c1 * z) + z2 * ((c2 - c3 * z) + c4 * z2)
        } else {
            self.gaussian_exp(z)
        }
    }

    /// The Gaussian inner law by the exponential (out of line: outside the thin tube).
    #[inline(never)]
    fn gaussian_exp(&self, z: T) -> T {
        self.gauss_scale * (-(z / T::lit(2.0))).exp_kernel()
    }

    /// [`HybridGain::outer`] out of line: the loop's steps are mostly in the tube, so
    /// the power's kernel stays out of the hot code (and its registers).
    #[inline(never)]
    fn outer_call(&self, r: T) -> T {
        self.outer(r)
    }

    /// G_hyb(z): the outer law for |z| > eps, the inner law for |z| <= eps.
    #[inline(always)]
    pub fn eval(&self, z: T) -> GainEval<T> {
        let r = z.abs();
        if r > self.cfg.eps {
            GainEval {
                gain: self.outer_call(r),
                region: Region::Outer,
            }
        } else {
            GainEval {
                gain: self.inner(r),
                region: Region::Inner,
            }
        }
    }
}
