//! Plants: x' = f(x) + g(x) u + d (first order) and e1' = e2, e2' = f + g u + d
//! (second order), behind the small [`Plant`] trait.

use ppsmc_core::ConfigError;
use ppsmc_core::law::Oscillator;

/// The plant state: `[x, 0]` for first-order plants, `[e1, e2]` for second-order ones.
pub type State = [f64; 2];

/// The order of a plant.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Order {
    /// x' = f(x, t) + g(x, t) u + d.
    First,
    /// e1' = e2, e2' = f(e1, e2, t) + g(e1, e2, t) u + d.
    Second,
}

/// A plant in input-affine form with a matched disturbance. One required method: the
/// known model part (f, g) at a state; the dynamics follow from [`Plant::order`].
/// The controllers are given the same (f, g), so they cancel the model exactly as the
/// paper's laws do for its oscillator.
pub trait Plant {
    /// First or second order.
    fn order(&self) -> Order;
    /// The drift f and the input gain g at time t and state x.
    fn model(&self, t: f64, x: &State) -> (f64, f64);
    /// The state derivative for input u and disturbance d: (f + d) + g u, the command
    /// added last (it is the last value of a step to be known, so the next state waits
    /// for one addition after it, not two).
    #[inline]
    fn deriv(&self, t: f64, x: &State, u: f64, d: f64) -> State {
        self.deriv_of(x, self.model(t, x), u, d)
    }
    /// [`Plant::deriv`] from the model (f, g) = [`Plant::model`] at x, already known
    /// (the simulation loop evaluates the model once per step, for the law and for the
    /// step). The dynamics follow from the model: override none of these methods.
    #[inline(always)]
    fn deriv_of(&self, x: &State, (f, g): (f64, f64), u: f64, d: f64) -> State {
        match self.order() {
            Order::First => [(f + d) + g * u, 0.0],
            Order::Second => [x[1], (f + d) + g * u],
        }
    }
    /// One forward-Euler step of length dt from x with u and d held, the model (f, g)
    /// at x known: x + dt ((f + d) + g u), rounded as (x + dt (f + d)) + (dt g) u in the
    /// component u drives. The command is the last value of a step to be known, so the
    /// next state waits for one product and one sum after it, not a sum, a product and a
    /// sum (the loop's dependency chain e2 -> s -> u -> e2 is what bounds one run's
    /// speed). Mathematically x + dt x'; only the last bits of the rounding differ.
    #[inline(always)]
    fn euler_of(&self, x: &State, (f, g): (f64, f64), u: f64, d: f64, dt: f64) -> State {
        match self.order() {
            Order::First => [(x[0] + dt * (f + d)) + (dt * g) * u, 0.0],
            Order::Second => [x[0] + dt * x[1], (x[1] + dt * (f + d)) + (dt * g) * u],
        }
    }
}

/// The paper's first-order plant x' = u + d (`eq: first order`): f = 0, g = 1.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Integrator1;

impl Plant for Integrator1 {
    fn order(&self) -> Order {
        Order::First
    }
    #[inline]
    fn model(&self, _t: f64, _x: &State) -> (f64, f64) {
        (0.0, 1.0)
    }
}

/// The paper's second-order oscillator (`eq:so_sys`):
/// e2' = -2 zeta wn e2 - wn^2 e1 + u + d.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OscillatorPlant(pub Oscillator<f64>);

impl OscillatorPlant {
    /// Validates wn > 0 (rad/s) and zeta >= 0.
    pub fn new(wn: f64, zeta: f64) -> Result<Self, ConfigError> {
        Ok(Self(Oscillator::new(wn, zeta)?))
    }
}

impl Plant for OscillatorPlant {
    fn order(&self) -> Order {
        Order::Second
    }
    #[inline]
    fn model(&self, _t: f64, x: &State) -> (f64, f64) {
        (self.0.f(x[0], x[1]), 1.0)
    }
}

/// A plant given by two functions (f, g), of either order: the building block for
/// user-defined plants (expressions in scenario files, closures in code).
pub struct FnPlant<F> {
    order: Order,
    model: F,
}

impl<F: Fn(f64, &State) -> (f64, f64)> FnPlant<F> {
    /// A plant of `order` whose model (f, g) at (t, x) is `model(t, x)`.
    pub fn new(order: Order, model: F) -> Self {
        Self { order, model }
    }
}

impl<F: Fn(f64, &State) -> (f64, f64)> Plant for FnPlant<F> {
    fn order(&self) -> Order {
        self.order
    }
    #[inline]
    fn model(&self, t: f64, x: &State) -> (f64, f64) {
        (self.model)(t, x)
    }
}

impl<P: Plant + ?Sized> Plant for &P {
    fn order(&self) -> Order {
        (**self).order()
    }
    #[inline]
    fn model(&self, t: f64, x: &State) -> (f64, f64) {
        (**self).model(t, x)
    }
}
