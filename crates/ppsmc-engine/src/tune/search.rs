//! The search strategy of `tune`: seeded random points of the unit cube, then a bounded
//! pattern search from the best distinct feasible ones (see [`crate::tune`]).

use super::problem::{Eval, Reject, Space};
use super::{LawSummary, TuneOptions};
use ppsmc_core::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

/// A feasible point of the search.
#[derive(Debug, Clone)]
pub struct Cand {
    /// The law.
    pub law: LawKind,
    /// The point of the law's unit cube.
    pub x: Vec<f64>,
    /// Its nominal result.
    pub eval: Eval,
}

/// What a search found.
#[derive(Debug, Clone)]
pub struct SearchResult {
    /// Every feasible candidate, best first.
    pub cands: Vec<Cand>,
    /// Simulations run (candidates evaluated).
    pub evaluations: usize,
    /// Per law: its best objective and why candidates were rejected.
    pub per_law: Vec<LawSummary>,
}

/// The largest coordinate difference of two points of a cube.
pub fn dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(p, q)| (p - q).abs())
        .fold(0.0, f64::max)
}

/// The search of `sp` with the budget of `o`: per law, stage 1 evaluates `o.samples`
/// seeded random points of the cube (the first is its centre) in parallel; stage 2
/// refines the best `o.starts` distinct feasible points by [`pattern_search`].
pub fn search(sp: &Space<'_>, o: &TuneOptions) -> SearchResult {
    let mut cands = Vec::new();
    let mut evaluations = 0;
    let mut per_law = Vec::new();
    for (li, law) in sp.laws().into_iter().enumerate() {
        let d = sp.dims(law);
        // Stage 1: seeded random points of the cube (and its centre).
        let pts: Vec<Vec<f64>> = (0..o.samples.max(1))
            .map(|i| {
                if i == 0 {
                    return vec![0.5; d];
                }
                let mut rng = ChaCha8Rng::seed_from_u64(
                    o.seed
                        .wrapping_mul(0x9E37_79B9_7F4A_7C15)
                        .wrapping_add((li as u64) << 40)
                        .wrapping_add(i as u64),
                );
                (0..d).map(|_| rng.random::<f64>()).collect()
            })
            .collect();
        let evals: Vec<Result<Eval, Reject>> =
            pts.par_iter().map(|x| sp.eval_why(law, x)).collect();
        evaluations += pts.len();
        let sampled = pts.len();
        let rejected_conditions = evals
            .iter()
            .filter(|e| matches!(e, Err(Reject::Conditions)))
            .count();
        let rejected_simulation = evals
            .iter()
            .filter(|e| matches!(e, Err(Reject::Simulation)))
            .count();
        let mut found: Vec<Cand> = pts
            .into_iter()
            .zip(evals)
            .filter_map(|(x, e)| e.ok().map(|eval| Cand { law, x, eval }))
            .collect();
        found.sort_by(|a, b| a.eval.obj.total_cmp(&b.eval.obj));
        // Stage 2: pattern search from the best distinct points, in parallel.
        let mut starts: Vec<Cand> = Vec::new();
        for c in &found {
            if starts.len() >= o.starts {
                break;
            }
            if starts.iter().all(|s| dist(&s.x, &c.x) > 0.15) {
                starts.push(c.clone());
            }
        }
        let refined: Vec<(Vec<Cand>, usize)> = starts
            .into_par_iter()
            .map(|s| pattern_search(sp, law, s, o.iters))
            .collect();
        for (cs, n) in refined {
            evaluations += n;
            found.extend(cs);
        }
        found.sort_by(|a, b| a.eval.obj.total_cmp(&b.eval.obj));
        per_law.push(LawSummary {
            law: law.name().to_string(),
            best: found.first().map(|c| c.eval.obj),
            sampled,
            rejected_conditions,
            rejected_simulation,
        });
        cands.extend(found);
    }
    cands.sort_by(|a, b| a.eval.obj.total_cmp(&b.eval.obj));
    SearchResult {
        cands,
        evaluations,
        per_law,
    }
}

/// Bounded pattern search from `start`; returns every feasible point it accepted and
/// the number of simulations.
pub fn pattern_search(
    sp: &Space<'_>,
    law: LawKind,
    start: Cand,
    iters: usize,
) -> (Vec<Cand>, usize) {
    let mut cur = start;
    let mut h = 0.1;
    let mut n = 0;
    let mut path = Vec::new();
    for _ in 0..iters {
        if h < 1e-3 {
            break;
        }
        let nbrs: Vec<Vec<f64>> = (0..cur.x.len())
            .flat_map(|i| {
                [h, -h].into_iter().filter_map({
                    let x = cur.x.clone();
                    move |step| {
                        let mut y = x.clone();
                        let v = y.get_mut(i)?;
                        let nv = (*v + step).clamp(0.0, 1.0);
                        if nv == *v {
                            return None;
                        }
                        *v = nv;
                        Some(y)
                    }
                })
            })
            .collect();
        n += nbrs.len();
        let best = nbrs
            .into_par_iter()
            .filter_map(|y| sp.eval(law, &y).map(|e| (y, e)))
            .min_by(|a, b| a.1.obj.total_cmp(&b.1.obj));
        match best {
            Some((y, e)) if e.obj < cur.eval.obj * (1.0 - 1e-9) => {
                cur = Cand { law, x: y, eval: e };
                path.push(cur.clone());
            }
            _ => h *= 0.5,
        }
    }
    (path, n)
}
