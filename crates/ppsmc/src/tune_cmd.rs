//! `ppsmc tune`: runs the tuning engine ([`ppsmc_engine::tune`]), prints the design, its
//! conditions, metrics and robustness, and writes the tuned scenario file.

use crate::check_cmd::{self, num};
use crate::cli::Failure;
use crate::output::write_atomic;
use crate::scenario::{self, ControllerSpec, K0Spec, Scenario};
use anyhow::{Context, anyhow};
use ppsmc_core::prelude::*;
use ppsmc_engine::analysis::x0_vec;
use ppsmc_engine::tune::{Budget, Objective, RobustnessReport, TuneOptions, TuneOutcome, tune};
use ppsmc_sim::prelude::*;
use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

/// What `tune` minimises (the command line's values).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ObjectiveArg {
    /// IAE = int |e1| dt, summed over the initial conditions.
    Iae,
    /// J_u = int u^2 dt, summed over the initial conditions.
    Ju,
}

impl From<ObjectiveArg> for Objective {
    fn from(o: ObjectiveArg) -> Self {
        match o {
            ObjectiveArg::Iae => Objective::Iae,
            ObjectiveArg::Ju => Objective::Ju,
        }
    }
}

/// Search budget of `tune` (the command line's values).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum BudgetArg {
    /// A few dozen simulations (tests, smoke runs).
    Quick,
    /// The default: a few thousand simulations (seconds in a release build).
    Normal,
    /// About four times `normal`.
    Thorough,
}

impl From<BudgetArg> for Budget {
    fn from(b: BudgetArg) -> Self {
        match b {
            BudgetArg::Quick => Budget::Quick,
            BudgetArg::Normal => Budget::Normal,
            BudgetArg::Thorough => Budget::Thorough,
        }
    }
}

/// The tuned scenario file's text: a comment header with the design, its nominal
/// metrics and robustness, then the TOML of [`TuneOutcome::file`].
pub fn tuned_text(scn: &Scenario, o: &TuneOptions, res: &TuneOutcome) -> anyhow::Result<String> {
    let mut h = String::new();
    let _ = writeln!(
        h,
        "# Written by `ppsmc tune {} --objective {}{}{}` (ppsmc {}, seed {}).",
        scn.name,
        o.objective.key(),
        o.u_max.map(|u| format!(" --u-max {u}")).unwrap_or_default(),
        if o.allow_saturation {
            " --allow-saturation"
        } else {
            ""
        },
        env!("CARGO_PKG_VERSION"),
        o.seed
    );
    let _ = writeln!(h, "# {}", gains_line(&res.spec));
    for (x0, m) in nominal(scn, res) {
        let _ = writeln!(h, "# nominal {}", nominal_text(scn, x0, m));
    }
    if let Some(r) = &res.robustness {
        let _ = writeln!(
            h,
            "# robustness (seed {}): J_viol = 0 in {} of {} runs, worst J_peak = {:.4}, worst peak |u| = {:.4}",
            r.seed, r.passed, r.runs, r.worst_j_peak, r.worst_peak_u
        );
    }
    let note = match &res.certificate {
        Some(st) if st.certified && st.saturated => {
            "# `ppsmc check` on this file certifies the envelope under the actuator limit, saturation included (saturated_envelope, exit 0)."
        }
        Some(st) if st.certified => {
            "# `ppsmc check` on this file certifies the envelope under the actuator limit (tube bound U <= u_max, exit 0)."
        }
        Some(_) => {
            "# `ppsmc check` on this file lists the theory's conditions; neither the tube bound on the command (U <= u_max) nor the saturated loop's certificate holds, so the envelope at the actuator limit rests on simulation."
        }
        None => {
            "# `ppsmc check` on this file lists the theory's conditions; its command bound is conservative, so the envelope at the actuator limit rests on simulation."
        }
    };
    let _ = writeln!(h, "{note}");
    let body = toml::to_string(&res.file).context("serialising the tuned scenario")?;
    Ok(format!("{h}{body}"))
}

/// The gains of a controller as one line.
pub fn gains_line(spec: &ControllerSpec) -> String {
    let g = &spec.gain;
    let k0 = match g.k0 {
        K0Spec::Value(v) => format!("{v}"),
        K0Spec::Guideline { guideline } => format!("{guideline} x guideline"),
    };
    let inner = match g.inner {
        InnerLaw::Gaussian { lambda } => format!("Gaussian Lambda = {lambda}"),
        InnerLaw::MixedPower { a, b, alpha } => {
            format!("mixed power a = {a}, b = {b}, alpha = {alpha}")
        }
    };
    format!(
        "law {}{}, k0 = {k0}, k1 = {}, gamma = {}, eps0 = {}, eps = {}, {inner}, sign {}, u_max = {}",
        spec.law.name(),
        spec.c.map(|c| format!(", c = {c}")).unwrap_or_default(),
        g.k1,
        g.gamma,
        g.eps0,
        g.eps,
        sign_text(spec.sign),
        spec.u_max.map(|u| u.to_string()).unwrap_or("none".into())
    )
}

fn sign_text(s: SignFn<f64>) -> String {
    match s {
        SignFn::Hard => "hard".into(),
        SignFn::Smooth { delta } => format!("s/(|s| + {delta})"),
        SignFn::Saturation { delta } => format!("sat(s/{delta})"),
        SignFn::Tanh { delta } => format!("tanh(s/{delta})"),
    }
}

/// ", M = 1.0123, ts = 0.002 s": a point of the uncertainty box (empty without).
pub fn drawn_text(params: &[(String, f64)], ts: Option<f64>) -> String {
    params
        .iter()
        .map(|(n, v)| format!(", {n} = {v:.5}"))
        .chain(ts.map(|t| format!(", ts = {t} s")))
        .collect()
}

/// The uncertainty box in words (`None` when empty).
pub fn uncertainty_text(
    u: &ppsmc_engine::scenario::uncertainty::Uncertainty,
    dt: f64,
) -> Option<String> {
    if u.is_empty() {
        return None;
    }
    let mut parts: Vec<String> = u
        .params
        .iter()
        .map(|(n, [lo, hi])| format!("{n} in [{lo}, {hi}]"))
        .collect();
    if let Some([lo, hi]) = u.hold {
        parts.push(format!("ts in [{}, {}] s", lo as f64 * dt, hi as f64 * dt));
    }
    Some(parts.join(", "))
}

/// The robustness report as text.
pub fn robustness_text(r: &RobustnessReport) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "robustness: {} runs (seed {}; e1(0) uniform in +-{:.3} rho0, e2(0) uniform in +-{}, |d| <= {}: sines with omega in [1, 20] rad/s and random phase, and seeded random signals)",
        r.runs, r.seed, r.e1_margin, r.e2_range, r.d_max
    );
    let _ = writeln!(
        s,
        "  J_viol = 0 in {} of {} runs ({:.1} %); worst J_peak = {:.4}; worst J_viol = {}; worst peak |u| = {:.4}{}; worst saturated fraction {:.1} %",
        r.passed,
        r.runs,
        100.0 * r.fraction_ok,
        r.worst_j_peak,
        num(Some(r.worst_j_viol)),
        r.worst_peak_u,
        r.u_max.map(|u| format!(" (limit {u})")).unwrap_or_default(),
        100.0 * r.worst_saturated_fraction
    );
    if let Some(b) = uncertainty_text(&r.uncertainty, r.dt) {
        let _ = writeln!(
            s,
            "  each run also draws the plant and period from the uncertainty box: {b}"
        );
    }
    if let Some(w) = &r.worst_run {
        let drawn = drawn_text(&w.params, w.ts);
        let _ = writeln!(
            s,
            "  worst run #{}{drawn}: x0 = [{:.4}, {:.4}], d = {}: J_peak = {:.4}, peak |u| = {:.4}, saturated {:.1} % of steps, {}",
            w.index,
            w.x0[0],
            w.x0[1],
            w.disturbance,
            w.j_peak,
            w.peak_u,
            100.0 * w.saturated_fraction,
            w.stop
        );
    }
    for f in r.failures.iter().take(5) {
        let _ = writeln!(
            s,
            "  failed run #{}: x0 = [{:.4}, {:.4}], d = {}: J_peak = {:.4}, J_viol = {}, {}",
            f.index,
            f.x0[0],
            f.x0[1],
            f.disturbance,
            f.j_peak,
            num(Some(f.j_viol)),
            f.stop
        );
    }
    s
}

/// `ppsmc tune`: searches, prints, writes `out`; exit code 0 when a design meeting the
/// limit was found, 1 when none was, 2 for invalid input.
pub fn run(scenario: &str, o: &TuneOptions, out: Option<&Path>) -> Result<u8, Failure> {
    if let Some(u) = o.u_max
        && !(u.is_finite() && u > 0.0)
    {
        return Err(Failure {
            code: 2,
            error: anyhow!("--u-max must be a finite number > 0, got {u}"),
        });
    }
    let (src, scn) = scenario::load_with_file(scenario)?;
    if !scn.initial.iter().any(|x| scn.feasible(x)) {
        return Err(Failure {
            code: 2,
            error: anyhow!(
                "scenario {} has no initial condition inside the envelope (|e1(0)| < rho0): nothing can be tuned",
                scn.name
            ),
        });
    }
    let t0 = Instant::now();
    let res = {
        let _spinner =
            crate::progress::Spinner::new("tuning: searching gains and simulating candidates");
        tune(&scn, &src, o)?
    };
    let elapsed = t0.elapsed().as_secs_f64();
    println!(
        "ppsmc tune {}: objective {}, u_max = {}, {} simulations in {:.2} s on {} threads",
        scn.name,
        o.objective.name(),
        res.u_max.map(|u| u.to_string()).unwrap_or("none".into()),
        res.evaluations,
        elapsed,
        rayon::current_num_threads()
    );
    print_per_law(&res, o);
    if !res.met_limit {
        print_no_design(&res, o);
        return Ok(1);
    }
    print_design(&scn, &res);
    let text = tuned_text(&scn, o, &res)?;
    // The written file must load as a scenario.
    let tuned = Scenario::from_text(&text, "tuned scenario")
        .map_err(|e| anyhow!("the tuned scenario does not load: {e}"))?;
    let rep = check_cmd::evaluate(&tuned)?;
    println!("\nconditions of the tuned design (ppsmc check):");
    for c in &rep.conditions {
        println!(
            "  {} {}: {}",
            if c.holds { "ok  " } else { "FAIL" },
            c.name,
            c.statement(true)
        );
    }
    if let Some(st) = &res.certificate {
        if st.certified {
            println!(
                "  certified: `ppsmc check` exits 0 on this design: envelope certified at the initial condition(s) under |u| <= u_max ({}; {} candidate(s) tried)",
                if st.saturated {
                    "U > u_max, so saturation may act: the saturated loop's certificate, saturated_envelope"
                } else {
                    "tube bound U <= u_max: saturation never acts"
                },
                st.tried
            );
        } else {
            println!(
                "  not certified: none of the {} best distinct candidates of the search has a tube bound U <= u_max = {} (the smallest found: U = {}) or a saturated loop's certificate, so no design in this search space passes `ppsmc check` at the limit; the envelope under saturation rests on simulation (nominal and robustness runs, `ppsmc falsify`).",
                st.tried,
                res.u_max.map_or("-".into(), crate::format::fmt3),
                crate::format::fmt3(st.best_u)
            );
        }
    } else if let Some(c) = rep.condition("u_bound_within_limit", None)
        && !c.holds
    {
        println!(
            "  note: the certified command bound exceeds u_max (conservative), so saturation cannot be excluded by the theory; the envelope under saturation is verified by simulation (nominal and robustness runs)."
        );
    }
    if let Some(r) = &res.robustness {
        println!();
        print!("{}", robustness_text(r));
        println!(
            "  ({} runs in {:.3} s on {} threads)",
            r.runs,
            res.robustness_seconds,
            rayon::current_num_threads()
        );
    }
    match out {
        Some(p) => {
            write_atomic(p, text.as_bytes())?;
            println!("\nwrote {}", p.display());
        }
        None => println!("\n(no --out: the tuned scenario was not written)\n\n{text}"),
    }
    Ok(0)
}

/// Per law searched: its best objective and why candidates were rejected.
fn print_per_law(res: &TuneOutcome, o: &TuneOptions) {
    for l in &res.per_law {
        println!(
            "  {}: best {} {}; of {} sampled candidates {} failed the theory's conditions{}, {} failed in simulation",
            l.law,
            o.objective.name(),
            l.best
                .map(|v| format!("{v:.6}"))
                .unwrap_or("none (no feasible design)".into()),
            l.sampled,
            l.rejected_conditions,
            if l.law == "ppf_as_written" {
                " (mostly envelope_certificate: it needs c - sup(-rho') > sup |s|)"
            } else {
                ""
            },
            l.rejected_simulation
        );
    }
}

/// Why no design meets the limit, and the smallest limit with one.
fn print_no_design(res: &TuneOutcome, o: &TuneOptions) {
    println!(
        "\nNo design meets the limit u_max = {}: no candidate kept J_viol = 0 with J_peak <= {} at |u| <= u_max{}.",
        res.u_max.map(|u| u.to_string()).unwrap_or("none".into()),
        o.peak_limit,
        if o.allow_saturation {
            ""
        } else {
            " with a nominal command that never saturates (--allow-saturation also accepts designs that saturate, checked by the same simulations)"
        }
    );
    match res.smallest_u_max {
        Some(u) => println!(
            "The smallest u_max for which a design was found: {} (searched upward by x 1.25, then bisected).",
            num(Some(u))
        ),
        None => println!(
            "None was found up to u_max = {} (1.25^16 = 35.5 x the limit) either.",
            res.u_max
                .map(|u| num(Some(u * 1.25_f64.powi(16))))
                .unwrap_or("-".into())
        ),
    }
}

/// The chosen design and its nominal runs.
fn print_design(scn: &Scenario, res: &TuneOutcome) {
    println!("\nchosen: {}", gains_line(&res.spec));
    if let Some((n, p)) = res.filter {
        println!(
            "  chosen among the best candidates by a {n}-run robustness check: {p} of {n} kept the envelope"
        );
    }
    for (x0, m) in nominal(scn, res) {
        println!(
            "  nominal run {}, reaching time {}",
            nominal_text(scn, x0, m),
            m.reaching_time
                .map(|t| format!("{t:.3} s"))
                .unwrap_or("never".into())
        );
    }
}

/// The nominal runs of the chosen design: each feasible initial condition with its
/// metrics.
fn nominal<'a>(
    scn: &'a Scenario,
    res: &'a TuneOutcome,
) -> impl Iterator<Item = (&'a State, &'a Metrics)> {
    scn.initial
        .iter()
        .filter(|x| scn.feasible(x))
        .zip(&res.metrics)
}

/// "from [x0]: J_u = ..., peak |u| = ..." of one nominal run.
fn nominal_text(scn: &Scenario, x0: &State, m: &Metrics) -> String {
    format!(
        "from {:?}: J_u = {:.4}, J_peak = {:.4}, J_viol = {}, IAE = {:.4}, ISE = {:.4}, peak |u| = {:.4}",
        x0_vec(scn, x0),
        m.j_u,
        m.j_peak,
        m.j_viol,
        m.iae,
        m.ise,
        m.peak_u
    )
}
