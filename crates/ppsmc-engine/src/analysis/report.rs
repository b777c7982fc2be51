//! The report of one scenario's evaluation, generic over its conditions and bounds
//! (typed, or rendered for humans), with the lookups and the exit code.

use super::types::{Bound, BoundStatus, Condition, RunSummary, Setup};
use serde::Serialize;

/// A condition as a report's lookups see it (the engine's [`Condition`], or a
/// rendering of it).
pub trait ConditionItem {
    /// The condition's name.
    fn item_name(&self) -> &str;
    /// Whether it holds.
    fn item_holds(&self) -> bool;
    /// The controller it applies to.
    fn item_controller(&self) -> Option<&str>;
}

/// A bound as a report's lookups see it (the engine's [`Bound`], or a rendering of it).
pub trait BoundItem {
    /// The bound's name.
    fn item_name(&self) -> &str;
    /// Its status.
    fn item_status(&self) -> BoundStatus;
    /// The controller it applies to.
    fn item_controller(&self) -> Option<&str>;
}

impl ConditionItem for Condition {
    fn item_name(&self) -> &str {
        self.name()
    }
    fn item_holds(&self) -> bool {
        self.holds
    }
    fn item_controller(&self) -> Option<&str> {
        self.controller.as_deref()
    }
}

impl BoundItem for Bound {
    fn item_name(&self) -> &str {
        self.name()
    }
    fn item_status(&self) -> BoundStatus {
        self.status
    }
    fn item_controller(&self) -> Option<&str> {
        self.controller.as_deref()
    }
}

/// The whole evaluation of one scenario: its conditions `C` and bounds `B` (the
/// engine's typed [`Condition`] and [`Bound`], or renderings of them, see
/// [`CheckReport::map`]).
#[derive(Debug, Clone, Serialize)]
pub struct CheckReport<C = Condition, B = Bound> {
    /// Scenario name.
    pub scenario: String,
    /// The scenario's numbers that the conditions use (the header of the text report).
    pub setup: Setup,
    /// Every condition.
    pub conditions: Vec<C>,
    /// Every bound.
    pub bounds: Vec<B>,
    /// The simulations behind the bounds.
    pub runs: Vec<RunSummary>,
}

impl<C, B> CheckReport<C, B> {
    /// The same report with each condition and bound mapped (e.g. rendered).
    pub fn map<C2, B2>(&self, fc: impl Fn(&C) -> C2, fb: impl Fn(&B) -> B2) -> CheckReport<C2, B2> {
        CheckReport {
            scenario: self.scenario.clone(),
            setup: self.setup.clone(),
            conditions: self.conditions.iter().map(fc).collect(),
            bounds: self.bounds.iter().map(fb).collect(),
            runs: self.runs.clone(),
        }
    }
}

impl<C: ConditionItem, B: BoundItem> CheckReport<C, B> {
    /// The conditions that fail.
    pub fn failed(&self) -> impl Iterator<Item = &C> {
        self.conditions.iter().filter(|c| !c.item_holds())
    }
    /// The bounds the simulation broke (premises met and exceeded).
    pub fn broken(&self) -> impl Iterator<Item = &B> {
        self.bounds
            .iter()
            .filter(|b| b.item_status() == BoundStatus::Broken)
    }
    /// The bounds whose premises fail in their run (never a failure).
    pub fn not_applicable(&self) -> impl Iterator<Item = &B> {
        self.bounds
            .iter()
            .filter(|b| b.item_status() == BoundStatus::NotApplicable)
    }
    /// 0 when every condition holds and no bound is broken (premises met and exceeded),
    /// 1 otherwise; bounds whose premises fail (`NotApplicable`) or that have no value
    /// (`NoBound`) do not count.
    pub fn exit_code(&self) -> u8 {
        u8::from(self.failed().next().is_some() || self.broken().next().is_some())
    }
    /// The condition with this name (and controller, when given) that fails first, or
    /// else the first one with that name.
    pub fn condition(&self, name: &str, controller: Option<&str>) -> Option<&C> {
        let m = |c: &&C| {
            c.item_name() == name && controller.is_none_or(|k| c.item_controller() == Some(k))
        };
        let mut all = self.conditions.iter().filter(m);
        let first = all.clone().next();
        all.find(|c| !c.item_holds()).or(first)
    }
    /// The bound with this name (and controller, when given).
    pub fn bound(&self, name: &str, controller: Option<&str>) -> Option<&B> {
        self.bounds.iter().find(|b| {
            b.item_name() == name && controller.is_none_or(|k| b.item_controller() == Some(k))
        })
    }
}
