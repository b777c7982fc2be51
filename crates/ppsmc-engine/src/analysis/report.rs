//! The report of one scenario's evaluation, generic over its conditions and bounds
//! (typed, or rendered for humans), with the lookups and the exit code.

use super::types::{Bound, BoundStatus, Condition, RunSummary, Setup};
use serde::Serialize;

/// A condition or bound as a report's lookups see it: the engine's [`Condition`]
/// (verdict: whether it holds) and [`Bound`] (verdict: its status), or renderings of
/// them.
pub trait ReportItem {
    /// What it says: `bool` (holds) for a condition, [`BoundStatus`] for a bound.
    type Verdict: Copy + PartialEq;
    /// Its name, the controller it applies to, and its verdict.
    fn item(&self) -> (&str, Option<&str>, Self::Verdict);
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
    /// The deployed loop's part of the analysis, one per controller (empty for the
    /// ideal loop).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub deployed: Vec<super::deployed::DeployedFacts>,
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
            deployed: self.deployed.clone(),
        }
    }
}

impl<C, B> CheckReport<C, B>
where
    C: ReportItem<Verdict = bool>,
    B: ReportItem<Verdict = BoundStatus>,
{
    /// The conditions that fail.
    pub fn failed(&self) -> impl Iterator<Item = &C> {
        self.conditions.iter().filter(|c| !c.item().2)
    }
    /// The bounds the simulation broke (premises met and exceeded).
    pub fn broken(&self) -> impl Iterator<Item = &B> {
        self.bounds
            .iter()
            .filter(|b| b.item().2 == BoundStatus::Broken)
    }
    /// The bounds whose premises fail in their run (never a failure).
    pub fn not_applicable(&self) -> impl Iterator<Item = &B> {
        self.bounds
            .iter()
            .filter(|b| b.item().2 == BoundStatus::NotApplicable)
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
        let mut all = self
            .conditions
            .iter()
            .filter(|c| matches(*c, name, controller));
        let first = all.clone().next();
        all.find(|c| !c.item().2).or(first)
    }
    /// The bound with this name (and controller, when given).
    pub fn bound(&self, name: &str, controller: Option<&str>) -> Option<&B> {
        self.bounds.iter().find(|b| matches(*b, name, controller))
    }
}

/// Whether `item` has this name (and controller, when given).
fn matches<I: ReportItem>(item: &I, name: &str, controller: Option<&str>) -> bool {
    let (n, k, _) = item.item();
    n == name && controller.is_none_or(|c| k == Some(c))
}
