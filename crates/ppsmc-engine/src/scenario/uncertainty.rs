//! `[uncertainty]`: the box of plant parameters and controller periods a design must
//! hold over. The plant as written is one point of the box (its nominal values must lie
//! inside); the controller keeps its model (`[model]`, else the plant as written).
//!
//! - `check` computes the effective disturbance d_eff over the box's grid (docs/
//!   deployment.md) and checks the sample-period condition at the box's largest period;
//! - `tune`'s robustness check draws parameters and periods uniformly from the box with
//!   the one shared sampler;
//! - `falsify` searches over it.

use super::{PlantSpec, SimConfig};
use indexmap::IndexMap;
use serde::{Deserialize, Serialize};

/// `[uncertainty]` as written.
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct UncertaintySpec {
    /// Ranges `[lo, hi]` of parameters of `[plant.params]` (expression plants only),
    /// e.g. `params = { M = [1.0, 1.5] }`: the plant's true parameter may be anywhere in
    /// the range; the value in `[plant.params]` must lie inside it.
    #[serde(default, skip_serializing_if = "IndexMap::is_empty")]
    pub params: IndexMap<String, [f64; 2]>,
    /// Range `[lo, hi]` of the controller period ts, s (`sim.dt <= lo <= hi`); periods
    /// are rounded to whole multiples of `sim.dt`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ts: Option<[f64; 2]>,
}

/// The validated box.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Uncertainty {
    /// (name, [lo, hi]) of plant parameters, in file order.
    pub params: Vec<(String, [f64; 2])>,
    /// The controller period's range in whole steps of dt, [lo, hi].
    pub hold: Option<[usize; 2]>,
}

impl Uncertainty {
    /// No range given.
    pub fn is_empty(&self) -> bool {
        self.params.is_empty() && self.hold.is_none()
    }

    /// The grid of parameter points the analysis takes the sup over: every combination
    /// of lo, mid and hi of each parameter (3^n points; vertices included), or one empty
    /// point when there is no parameter range.
    pub fn grid(&self) -> Vec<Vec<(String, f64)>> {
        let mut pts: Vec<Vec<(String, f64)>> = vec![Vec::new()];
        for (name, [lo, hi]) in &self.params {
            let vals = [*lo, 0.5 * (lo + hi), *hi];
            pts = pts
                .into_iter()
                .flat_map(|p| {
                    vals.iter().map(move |v| {
                        let mut q = p.clone();
                        q.push((name.clone(), *v));
                        q
                    })
                })
                .collect();
        }
        pts
    }

    /// A uniform draw of the box from `unit`, a source of numbers in [0, 1): the
    /// parameters in file order, then the period (in whole steps, uniform over
    /// [lo, hi]). Consumes one number per parameter and one for the period.
    pub fn draw(&self, mut unit: impl FnMut() -> f64) -> (Vec<(String, f64)>, Option<usize>) {
        let params = self
            .params
            .iter()
            .map(|(n, [lo, hi])| (n.clone(), lo + (hi - lo) * unit()))
            .collect();
        let hold = self.hold.map(|[lo, hi]| {
            let k = ((hi - lo + 1) as f64 * unit()).floor() as usize;
            (lo + k).min(hi)
        });
        (params, hold)
    }
}

/// Parameters of a plant spec (empty for built-in kinds).
fn plant_params(plant: &PlantSpec) -> Option<&IndexMap<String, f64>> {
    match plant {
        PlantSpec::FirstOrder { params, .. } | PlantSpec::SecondOrder { params, .. } => {
            Some(params)
        }
        PlantSpec::Integrator | PlantSpec::Oscillator { .. } => None,
    }
}

/// Validates `[uncertainty]` against the plant and the grid.
pub(crate) fn build(
    spec: Option<&UncertaintySpec>,
    plant: &PlantSpec,
    sim: &SimConfig,
) -> Result<Uncertainty, (String, String)> {
    let Some(spec) = spec else {
        return Ok(Uncertainty::default());
    };
    let mut out = Uncertainty::default();
    for (name, &[lo, hi]) in &spec.params {
        let key = format!("uncertainty.params.{name}");
        let nominal = plant_params(plant)
            .ok_or_else(|| {
                (
                    key.clone(),
                    "only expression plants (first_order, second_order) have named parameters"
                        .to_string(),
                )
            })?
            .get(name)
            .copied()
            .ok_or_else(|| {
                (
                    key.clone(),
                    format!("the plant has no parameter `{name}` in [plant.params]"),
                )
            })?;
        if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
            return Err((
                key,
                format!("a range [lo, hi] needs finite lo <= hi, got [{lo}, {hi}]"),
            ));
        }
        if !(lo <= nominal && nominal <= hi) {
            return Err((
                key,
                format!(
                    "the plant's value {nominal} ([plant.params]) must lie in the range [{lo}, {hi}]"
                ),
            ));
        }
        out.params.push((name.clone(), [lo, hi]));
    }
    if let Some([lo, hi]) = spec.ts {
        let key = "uncertainty.ts".to_string();
        let dt = sim.dt;
        if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
            return Err((
                key,
                format!("a range [lo, hi] needs finite lo <= hi, got [{lo}, {hi}]"),
            ));
        }
        if lo < dt * (1.0 - 1e-9) || hi > 0.1 * sim.t_end {
            return Err((
                key,
                format!(
                    "the period range must lie in [sim.dt, t_end / 10] = [{dt}, {}], got [{lo}, {hi}]",
                    0.1 * sim.t_end
                ),
            ));
        }
        let steps = |v: f64| ((v / dt).round() as usize).max(1);
        out.hold = Some([steps(lo), steps(hi)]);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plant() -> PlantSpec {
        let mut params = IndexMap::new();
        params.insert("M".to_string(), 1.2);
        PlantSpec::SecondOrder {
            f: "-e1/M".into(),
            g: "1/M".into(),
            params,
            g_min: 1e-6,
        }
    }

    fn sim() -> SimConfig {
        SimConfig {
            t_end: 10.0,
            dt: 1e-3,
            integrator: ppsmc_sim::simulate::Integrator::Euler,
        }
    }

    #[test]
    fn ranges_are_validated_with_the_key() {
        let mut spec = UncertaintySpec::default();
        spec.params.insert("M".into(), [1.0, 1.1]);
        let (k, m) = build(Some(&spec), &plant(), &sim()).unwrap_err();
        assert_eq!(k, "uncertainty.params.M");
        assert!(m.contains("1.2") && m.contains("[1, 1.1]"), "{m}");
        spec.params.insert("M".into(), [1.0, 1.5]);
        spec.params.insert("J".into(), [1.0, 1.5]);
        let (k, _) = build(Some(&spec), &plant(), &sim()).unwrap_err();
        assert_eq!(k, "uncertainty.params.J");
        spec.params.shift_remove("J");
        spec.ts = Some([1e-4, 1e-2]);
        let (k, m) = build(Some(&spec), &plant(), &sim()).unwrap_err();
        assert_eq!(k, "uncertainty.ts");
        assert!(m.contains("sim.dt"), "{m}");
        spec.ts = Some([1e-3, 1.0e-2]);
        let u = build(Some(&spec), &plant(), &sim()).unwrap();
        assert_eq!(u.hold, Some([1, 10]));
        assert_eq!(u.grid().len(), 3);
    }

    #[test]
    fn draws_cover_the_box_and_grid_has_the_vertices() {
        let u = Uncertainty {
            params: vec![("a".into(), [0.0, 1.0]), ("b".into(), [2.0, 4.0])],
            hold: Some([3, 5]),
        };
        let g = u.grid();
        assert_eq!(g.len(), 9);
        assert!(g.iter().any(|p| p[0].1 == 0.0 && p[1].1 == 4.0));
        let mut xs = [0.0, 0.999_999, 0.5, 0.25].into_iter().cycle();
        let (p, h) = u.draw(|| xs.next().unwrap());
        assert_eq!(p[0].1, 0.0);
        assert!((p[1].1 - 3.999_998).abs() < 1e-9);
        assert_eq!(h, Some(4)); // 3 + floor(3 * 0.5)
        let (_, h) = u.draw(|| 0.999_999);
        assert_eq!(h, Some(5));
    }
}
