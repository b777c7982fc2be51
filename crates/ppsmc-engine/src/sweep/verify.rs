//! What `merge` checks of each row against the sweep's definition: the run's seed and
//! draws recomputed, the cells a run must (or must not) have, the exact relations
//! between its metrics, the canonical form of every cell, and the re-simulation of
//! chosen runs (`--verify N`).
//!
//! A metric cannot be recomputed without simulating the run, so an edited metric that
//! keeps every relation is caught by the rows hash of `shard.json` (and, for the runs
//! re-simulated, bit for bit by `--verify`).

use super::file::{E1Draw, McDisturbance};
use super::load::{DEFAULT_TAU, Point, Sweep};
use super::record::{Record, StopCode};
use super::runs_csv::{cells, header};
use crate::montecarlo::{DisturbanceDraw, Draw, Sampler, splitmix64};
use ppsmc_sim::prelude::State;

/// The random (and fixed) inputs of one run, as the sweep draws them.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct RunDraws {
    /// Initial state.
    pub(super) x0: State,
    /// The disturbance drawn (none: the base's).
    pub(super) dist: Option<DisturbanceDraw>,
    /// The run's generator seed (none without `[monte_carlo]`).
    pub(super) seed: Option<u64>,
    /// The plant parameters drawn (name, value), in `[monte_carlo.plant.params]` order.
    pub(super) params: Vec<(String, f64)>,
}

/// The draws of Monte Carlo draw `r` at grid point `p` (the order of
/// [`crate::montecarlo`]: disturbance, e1 (a fixed e1 takes no draw), e2, plant
/// parameters): the one definition, used by the sweep's runs and by merge's check.
pub(super) fn draws(sweep: &Sweep, p: &Point, r: u64) -> RunDraws {
    let Some(mc) = &sweep.manifest.monte_carlo else {
        return RunDraws {
            x0: p.x0,
            dist: None,
            seed: None,
            params: Vec::new(),
        };
    };
    let mut d = Sampler::new(mc.seed).run(r);
    let dist = mc.disturbance.map(|md| match md {
        McDisturbance::Sine {
            amplitude,
            omega,
            phase,
        } => d.sine(
            amplitude.unwrap_or(Draw::Uniform([0.0, p.scn.d_max])),
            omega.unwrap_or(Draw::Fixed(p.base_omega.unwrap_or(0.0))),
            phase.unwrap_or(Draw::Uniform([0.0, std::f64::consts::TAU])),
        ),
        McDisturbance::Random { bound, tau } => d.random(
            bound.unwrap_or(Draw::Fixed(p.scn.d_max)),
            tau.unwrap_or(Draw::Fixed(DEFAULT_TAU)),
        ),
    });
    let mut x0 = p.x0;
    if let Some(init) = mc.initial {
        x0[0] = match init.e1 {
            None => x0[0],
            Some(E1Draw::Fixed(v)) => v,
            Some(E1Draw::Uniform(range)) => d.uniform(range),
            Some(E1Draw::Envelope { envelope }) => d.envelope(envelope, p.scn.ppf.rho0()),
        };
        x0[1] = init.e2.map_or(x0[1], |e2| d.draw(e2));
    }
    let params = mc
        .plant
        .iter()
        .flat_map(|pl| pl.params.iter())
        .map(|(name, draw)| (name.clone(), d.draw(*draw)))
        .collect();
    RunDraws {
        x0,
        dist,
        seed: Some(d.seed()),
        params,
    }
}

/// The columns that hold the run's inputs (the seed, the draws, e1_0 and e2_0) and the
/// metrics (from J_u to stop_t), as indices into the header.
fn column_kinds(h: &[String]) -> (usize, usize) {
    let seed = h.iter().position(|c| c == "seed").unwrap_or(0);
    let metrics = h.iter().position(|c| c == "J_u").unwrap_or(h.len());
    (seed, metrics)
}

/// Checks run `rec` (parsed from `raw`) against sweep `sweep`; the error names the
/// column and the mismatch.
pub(super) fn check_row(
    sweep: &Sweep,
    rec: &Record,
    raw: &csv::StringRecord,
) -> Result<(), String> {
    let m = &sweep.manifest;
    let h = header(m);
    let want = cells(m, rec);
    let (seed_col, metric_col) = column_kinds(&h);
    let p = sweep
        .points
        .get(rec.grid as usize)
        .ok_or_else(|| format!("grid point {} does not exist", rec.grid))?;
    // The run's inputs, recomputed from the definition.
    let d = draws(sweep, p, rec.mc);
    let mut expect = rec.clone();
    expect.seed = d.seed;
    expect.dist = d.dist;
    expect.x0 = d.x0;
    expect.params = d.params.into_iter().map(|(_, v)| v).collect();
    let exp_cells = cells(m, &expect);
    for c in seed_col..metric_col {
        let (got, exp) = (raw.get(c).unwrap_or_default(), exp_cells.get(c));
        if Some(got) != exp.map(String::as_str) {
            return Err(format!(
                "column {}: `{got}`, but the sweep definition gives `{}` for this run \
                 (seed and draws are recomputed from sweep.json)",
                h.get(c).map_or("?", String::as_str),
                exp.map_or("", String::as_str)
            ));
        }
    }
    let infeasible = !p.scn.feasible(&d.x0);
    if infeasible != (rec.stop == StopCode::InfeasibleInitial) {
        return Err(format!(
            "column stop: `{}`, but e1(0) = {} is {} the envelope (rho0 = {})",
            rec.stop.name(),
            d.x0[0],
            if infeasible { "outside" } else { "inside" },
            p.scn.ppf.rho0()
        ));
    }
    for c in metric_col..h.len() {
        let got = raw.get(c).unwrap_or_default();
        let exp = want.get(c).map_or("", String::as_str);
        if got.is_empty() && !exp.is_empty() {
            return Err(format!(
                "column {}: empty, but run {} was simulated (stop {}): its metrics are all \
                 written (a non-finite one as inf, -inf or nan); only an \
                 infeasible_initial run has empty metrics",
                h.get(c).map_or("?", String::as_str),
                rec.index,
                rec.stop.name()
            ));
        }
        if got != exp {
            return Err(format!(
                "column {}: `{got}` is not as ppsmc writes it (`{exp}`)",
                h.get(c).map_or("?", String::as_str)
            ));
        }
    }
    relations(rec)
}

/// The exact relations between a simulated run's cells ([`ppsmc_sim::metrics`]).
fn relations(r: &Record) -> Result<(), String> {
    if r.stop == StopCode::InfeasibleInitial {
        return Ok(());
    }
    let nan_ok = r.stop == StopCode::NonFinite;
    for (name, v) in [
        ("J_u", r.j_u),
        ("J_peak", r.j_peak),
        ("J_viol", r.j_viol),
        ("IAE", r.iae),
        ("ISE", r.ise),
        ("peak_u", r.peak_u),
        ("chattering", r.chattering),
        ("time_outside", r.time_outside),
    ] {
        if v < 0.0 || (v.is_nan() && !nan_ok) {
            return Err(format!(
                "column {name}: {v} is impossible (a {name} is >= 0{})",
                if nan_ok {
                    ""
                } else {
                    ", and nan only for stop non_finite"
                }
            ));
        }
    }
    if !(0.0..=1.0).contains(&r.saturated_fraction) {
        return Err(format!(
            "column saturated_fraction: {} is not in [0, 1]",
            r.saturated_fraction
        ));
    }
    let viol = r.violations.unwrap_or(0);
    let exited = r.exited == Some(true);
    let checks = [
        (
            (r.stop == StopCode::Horizon) == r.stop_t.is_none(),
            "stop, stop_t: a run has stop_t exactly when it stopped before the horizon",
        ),
        (
            r.j_viol.is_nan() || (viol == 0) == (r.j_viol == 0.0),
            "J_viol, violation_intervals: J_viol = 0 exactly when there is no violation \
             interval (J_viol integrates max(0, |e1| - rho))",
        ),
        (
            (viol > 0) == r.first_violation.is_some(),
            "violation_intervals, first_violation_t: a first violation exactly when there \
             is a violation interval",
        ),
        (
            exited == r.left_envelope_at.is_some(),
            "exited, left_envelope_at: a time of leaving exactly when the run left",
        ),
        (
            exited || (viol == 0 && !(r.j_peak > 1.0)),
            "exited: a run that never left the envelope has no violation and J_peak <= 1",
        ),
        (
            r.stop != StopCode::EnvelopeLeft || exited,
            "stop, exited: a run stopped at the envelope left it",
        ),
    ];
    match checks.iter().find(|(ok, _)| !ok) {
        Some((_, why)) => Err(format!("impossible values in columns {why}")),
        None => Ok(()),
    }
}

/// `n` distinct runs of `total`, chosen by a generator seeded with the sweep's
/// fingerprint (the same runs on every merge of one sweep), in increasing order.
pub(super) fn chosen_runs(fingerprint: &str, total: u64, n: u64) -> Vec<u64> {
    if n >= total {
        return (0..total).collect();
    }
    let seed = splitmix64(u64::from_str_radix(fingerprint, 16).unwrap_or(0));
    let mut d = crate::montecarlo::Draws::from_seed(seed);
    let mut picked = std::collections::BTreeSet::new();
    while (picked.len() as u64) < n {
        picked.insert(d.bits() % total);
    }
    picked.into_iter().collect()
}

/// Re-simulates run `rec.index` and compares every cell of its row, bit for bit.
pub(super) fn resimulate(sweep: &Sweep, rec: &Record) -> Result<(), String> {
    let m = &sweep.manifest;
    let again = sweep
        .run_one(rec.index, None)
        .map_err(|e| format!("re-simulating it failed: {e}"))?;
    let (a, b) = (cells(m, rec), cells(m, &again));
    let h = header(m);
    for ((got, want), col) in a.iter().zip(&b).zip(&h) {
        if got != want {
            return Err(format!(
                "re-simulated (--verify), column {col} is `{want}`, the shard has `{got}` \
                 (the row was edited, or the shard was made by a different ppsmc build)"
            ));
        }
    }
    Ok(())
}
