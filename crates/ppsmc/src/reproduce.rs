//! `ppsmc reproduce`: the paper's Fig. 1, Fig. 2 and Table I as the equations give
//! them, next to what the paper printed, with every discrepancy of PAPER-NOTES checked
//! by the numbers of this run.

use crate::output::{TableMetrics, fmt3, write_atomic, write_json, write_trace};
use crate::plots::{self, Series};
use crate::scenario::{self, RunResult, Scenario};
use anyhow::{Context, Result, anyhow};
use ppsmc_core::prelude::*;
use ppsmc_core::theory;
use ppsmc_sim::prelude::*;
use std::fmt::Write as _;
use std::path::Path;

/// The paper's Table I (non-PPF, PPF-aware): J_u, J_peak, J_viol, IAE, ISE.
pub const PAPER_NON_PPF: [f64; 5] = [35.947, 1.169, 0.159, 2.821, 3.106];
/// See [`PAPER_NON_PPF`].
pub const PAPER_PPF: [f64; 5] = [32.559, 0.999, 0.0, 2.559, 2.733];
/// The paper's matched peak control.
pub const PAPER_U_MAX: f64 = 6.097;
/// The paper's gain column (%), for J_u, IAE, ISE.
pub const PAPER_GAIN: [Option<f64>; 5] = [Some(9.4), None, None, Some(9.3), Some(12.0)];
/// Monte Carlo runs of the certified design's robustness check.
pub const ROBUSTNESS_RUNS: usize = 1000;
/// Seed of the robustness check.
pub const ROBUSTNESS_SEED: u64 = 1;
const NAMES: [&str; 5] = ["J_u", "J_peak", "J_viol", "IAE", "ISE"];

fn five(m: &Metrics) -> [f64; 5] {
    [m.j_u, m.j_peak, m.j_viol, m.iae, m.ise]
}

/// One reading of Table I.
pub struct Reading {
    /// Name.
    pub name: &'static str,
    /// What it is.
    pub description: String,
    /// The non-PPF run.
    pub non_ppf: Metrics,
    /// The PPF-aware run.
    pub ppf: Metrics,
    /// Why the PPF-aware run stopped.
    pub ppf_stop: Stop,
}

fn gain_pct(non: f64, ppf: f64) -> Option<f64> {
    if non.abs() > 0.0 {
        Some(100.0 * (non - ppf) / non)
    } else {
        None
    }
}

fn table_md(r: &Reading) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "### Reading `{}`\n\n{}\n", r.name, r.description);
    let _ = writeln!(
        s,
        "| metric | paper non-PPF | paper PPF | paper gain % | ours non-PPF | ours PPF | ours gain % |"
    );
    let _ = writeln!(s, "|---|---:|---:|---:|---:|---:|---:|");
    let ours_n = five(&r.non_ppf);
    let ours_p = five(&r.ppf);
    for i in 0..5 {
        let pg = PAPER_GAIN[i]
            .map(|g| format!("{g:.1}"))
            .unwrap_or("-".into());
        let og = gain_pct(ours_n[i], ours_p[i])
            .map(|g| format!("{g:.1}"))
            .unwrap_or("-".into());
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} |",
            NAMES[i],
            fmt3(PAPER_NON_PPF[i]),
            fmt3(PAPER_PPF[i]),
            pg,
            fmt3(ours_n[i]),
            fmt3(ours_p[i]),
            og
        );
    }
    let _ = writeln!(
        s,
        "| peak \\|u\\| | {PAPER_U_MAX} | {PAPER_U_MAX} | - | {} | {} | - |",
        fmt3(r.non_ppf.peak_u),
        fmt3(r.ppf.peak_u)
    );
    let iv = |m: &Metrics| {
        if m.violation_intervals.is_empty() {
            "none".to_string()
        } else {
            m.violation_intervals
                .iter()
                .map(|[a, b]| format!("[{a:.3}, {b:.3}] s"))
                .collect::<Vec<_>>()
                .join(", ")
        }
    };
    let _ = writeln!(
        s,
        "\n|e1| > rho: non-PPF {}; PPF {}. PPF run: {}.\n",
        iv(&r.non_ppf),
        iv(&r.ppf),
        r.ppf_stop.describe()
    );
    s
}

fn print_table(r: &Reading) {
    println!("\nTable I, reading `{}`", r.name);
    println!(
        "  {:<8} {:>12} {:>12} {:>12} {:>12}",
        "metric", "paper nonPPF", "paper PPF", "ours nonPPF", "ours PPF"
    );
    let n = five(&r.non_ppf);
    let p = five(&r.ppf);
    for i in 0..5 {
        println!(
            "  {:<8} {:>12} {:>12} {:>12} {:>12}",
            NAMES[i],
            fmt3(PAPER_NON_PPF[i]),
            fmt3(PAPER_PPF[i]),
            fmt3(n[i]),
            fmt3(p[i])
        );
    }
    println!(
        "  {:<8} {:>12} {:>12} {:>12} {:>12}",
        "peak|u|",
        fmt3(PAPER_U_MAX),
        fmt3(PAPER_U_MAX),
        fmt3(r.non_ppf.peak_u),
        fmt3(r.ppf.peak_u)
    );
}

fn run_named(scn: &Scenario, key: &str, x0: State) -> Result<RunResult> {
    let def = scn
        .controller(key)
        .ok_or_else(|| anyhow!("scenario {} has no controller `{key}`", scn.name))?;
    scn.run(def, x0)
        .with_context(|| format!("building controller `{key}` of {}", scn.name))
}

fn first_x0(scn: &Scenario) -> Result<State> {
    scn.initial
        .first()
        .copied()
        .ok_or_else(|| anyhow!("scenario {} has no initial condition", scn.name))
}

/// Runs everything and writes the files into `out`.
pub fn run(out: &Path) -> Result<()> {
    crate::output::create_out_dir(out)?;
    crate::output::create_out_dir(&out.join("traces"))?;
    let mut report = String::new();
    let so = scenario::load("paper-second-order")?;
    let cert = scenario::load("paper-second-order-certified")?;
    let fo = scenario::load("paper-first-order")?;
    let x0 = first_x0(&so)?;

    // --- Table I and Fig. 2 -----------------------------------------------------
    let non = run_named(&so, "non_ppf", x0)?;
    let ppf = run_named(&so, "ppf", x0)?;
    let ppf_def = so
        .controller("ppf")
        .ok_or_else(|| anyhow!("paper-second-order has no `ppf` controller"))?;
    let ppf_law = so.law(&ppf_def.spec, x0)?;
    let mut clamped = Trace::default();
    let clamp_stop = simulate_xi_clamped(
        &so.plant,
        &ppf_law,
        &so.ppf,
        &so.disturbance,
        x0,
        &so.sim,
        0.999,
        &mut clamped,
    );
    let clamped_m = metrics(&clamped, ppf_def.spec.gain.eps);
    let cdef = cert
        .controllers
        .first()
        .ok_or_else(|| anyhow!("certified scenario has no controller"))?;
    let certified = cert.run(cdef, first_x0(&cert)?)?;
    let robust = crate::tune::robustness(&cert, cdef, ROBUSTNESS_RUNS, ROBUSTNESS_SEED);

    let readings = [
        Reading {
            name: "as_written",
            description: "Both laws exactly as written (eq:u_law sos and the non-PPF baseline), the physical state (e1, e2) integrated by forward Euler, both saturated at |u| <= 6.097.".into(),
            non_ppf: non.metrics.clone(),
            ppf: ppf.metrics.clone(),
            ppf_stop: ppf.stop,
        },
        Reading {
            name: "xi_clamped",
            description: "The PPF-aware loop simulated in the xi coordinate with xi clamped at erfinv(0.999) and e1 reported as rho erf(xi) (PAPER-NOTES item 4). The clamp makes |e1|/rho <= 0.999 by construction: it HIDES the real violation of the physical state shown by `as_written`; it is not a valid simulation of the plant.".into(),
            non_ppf: non.metrics.clone(),
            ppf: clamped_m.clone(),
            ppf_stop: clamp_stop,
        },
        Reading {
            name: "certified",
            description: format!(
                "The tuned PPF-aware design (scenarios/paper-second-order-certified.toml, written by `ppsmc tune paper-second-order`) on the paper's plant, PPF and disturbance, physical state integrated, against the same non-PPF baseline. Gains: law {}, c = {}, {}, |u| <= {}.",
                cdef.spec.law.name(),
                cdef.spec.c.unwrap_or(f64::NAN),
                gains_text(&cdef.spec.gain),
                cdef.spec.u_max.map(|u| u.to_string()).unwrap_or("none".into())
            ),
            non_ppf: non.metrics.clone(),
            ppf: certified.metrics.clone(),
            ppf_stop: certified.stop,
        },
    ];

    let mut md = String::from(
        "# Table I: performance metrics under matched peak control\n\nPaper numbers next to what the equations give. Gain % = (non-PPF - PPF) / non-PPF; the paper gives none for J_peak and J_viol (it reports no violation for its PPF column), and ours there only compares two runs, which may both violate. The paper's peak |u| = 6.097 is the matched peak stated in its text, not a Table I entry.\n\n",
    );
    for r in &readings {
        md.push_str(&table_md(r));
        print_table(r);
    }
    let robust_text = crate::tune::robustness_text(&robust);
    let _ = writeln!(
        md,
        "### Robustness of the `certified` design\n\n```\n{}```\n",
        robust_text
    );
    println!("\nCertified design, {robust_text}");
    write_atomic(&out.join("table1.md"), md.as_bytes())?;
    let paper_m = |v: [f64; 5]| serde_json::json!({"J_u": v[0], "J_peak": v[1], "J_viol": v[2], "IAE": v[3], "ISE": v[4]});
    let json = serde_json::json!({
        "paper": {"non_ppf": paper_m(PAPER_NON_PPF), "ppf": paper_m(PAPER_PPF), "u_max": PAPER_U_MAX},
        "readings": readings.iter().map(|r| serde_json::json!({
            "name": r.name,
            "description": r.description,
            "non_ppf": TableMetrics::from(&r.non_ppf),
            "ppf": TableMetrics::from(&r.ppf),
        })).collect::<Vec<_>>(),
        "certified_gains": &cdef.spec,
        "certified_robustness": &robust,
    });
    write_json(&out.join("table1.json"), &json)?;

    write_trace(&out.join("traces/table1_non_ppf.csv"), &non.trace)?;
    write_trace(&out.join("traces/table1_ppf_as_written.csv"), &ppf.trace)?;
    write_trace(&out.join("traces/table1_ppf_xi_clamped.csv"), &clamped)?;
    write_trace(&out.join("traces/table1_certified.csv"), &certified.trace)?;

    plots::second_order_figure(
        &out.join("fig2_second_order"),
        "Fig. 2: oscillator wn = 2, zeta = 0.15, e(0) = [2, -0.3], |u| <= 6.097",
        &[
            Series {
                label: "non-PPF HG-FTSMC".into(),
                trace: &non.trace,
            },
            Series {
                label: "PPF-aware as written (c = 0.8)".into(),
                trace: &ppf.trace,
            },
            Series {
                label: format!(
                    "PPF-aware barrier, certified (c = {})",
                    cdef.spec.c.unwrap_or(f64::NAN)
                ),
                trace: &certified.trace,
            },
        ],
    )?;

    // --- Fig. 1 ---------------------------------------------------------------
    let fdef = fo
        .controllers
        .first()
        .ok_or_else(|| anyhow!("paper-first-order has no controller"))?;
    let mut fo_runs = Vec::new();
    let mut notes = Vec::new();
    let mut fo_lines = Vec::new();
    for x in &fo.initial {
        if fo.feasible(x) {
            let k0 = fo.k0(&fdef.spec, *x);
            let r = fo.run(fdef, *x)?;
            write_trace(&out.join(format!("traces/fig1_x0_{}.csv", x[0])), &r.trace)?;
            fo_lines.push(format!(
                "x0 = {}: simulated with k0 = {:.4} (1.001 dbar_xi(xi0)); {}; J_peak = {:.4}, peak |u| = {:.3}, tube |xi| <= eps first reached at {}",
                x[0],
                k0,
                r.stop.describe(),
                r.metrics.j_peak,
                r.metrics.peak_u,
                r.metrics
                    .reaching_time
                    .map(|t| format!("t = {t:.3} s"))
                    .unwrap_or("never".into())
            ));
            fo_runs.push((x[0], k0, r));
        } else {
            let why = format!(
                "x0 = {} not simulated: |x0| >= rho0 = {} (outside the envelope at t = 0; xi0 = erfinv(x0/rho0) is {})",
                x[0],
                fo.ppf.rho0(),
                if x[0].abs() == fo.ppf.rho0() {
                    "infinite"
                } else {
                    "undefined"
                }
            );
            notes.push(why.clone());
            fo_lines.push(why);
        }
    }
    let fo_series: Vec<Series<'_>> = fo_runs
        .iter()
        .map(|(x0, k0, r)| Series {
            label: format!("x0 = {x0} (k0 = {k0:.3})"),
            trace: &r.trace,
        })
        .collect();
    plots::first_order_figure(
        &out.join("fig1_first_order"),
        "Fig. 1: first-order PPF-aware law, x' = u + d, rho = (4 - 0.05) exp(-4 t) + 0.05",
        &fo_series,
        &notes,
    )?;

    // --- The report ------------------------------------------------------------
    let _ = writeln!(
        report,
        "# ppsmc reproduce: the paper's experiments as the equations give them\n"
    );
    let _ = writeln!(
        report,
        "Generated by `ppsmc reproduce` (ppsmc {}). Settings come from the built-in scenario files `scenarios/paper-first-order.toml`, `scenarios/paper-second-order.toml` and `scenarios/paper-second-order-certified.toml`; every setting the paper leaves open takes the PAPER-NOTES default.\n",
        env!("CARGO_PKG_VERSION")
    );
    let _ = writeln!(report, "## Settings\n");
    let _ = writeln!(
        report,
        "- Horizon T = {} s, dt = {} s, integrator {}, control held over each step (zero-order hold); metrics by the trapezoid rule on the grid.",
        so.sim.t_end,
        so.sim.dt,
        so.sim.integrator.name()
    );
    let _ = writeln!(
        report,
        "- Disturbance d(t) = 0.25 sin(10 t), d_max = {}.",
        so.d_max
    );
    let _ = writeln!(
        report,
        "- Second order: wn = 2, zeta = 0.15, e(0) = [2, -0.3], PPF (rho0, rho_inf, lambda) = (2.5, 0.35, 1.4); k0 = 0.8, k1 = 1.6, gamma = 0.7, eps0 = 0.3, eps = 0.01, Gaussian inner gain Lambda = 0.9, c = 0.8, smoothed sign s/(|s| + 0.01), both laws saturated at |u| <= 6.097."
    );
    let _ = writeln!(
        report,
        "- First order: PPF (4, 0.05, 4), k0 = 1.001 dbar_xi(xi0), k1 = 1.9, eps0 = 0.6, gamma = 0.7, eps = 0.2, a = 0.2, b = 0.5, alpha = 1.5, hard sign.\n"
    );
    let _ = writeln!(report, "## Table I\n");
    report.push_str(&md.replace(
        "# Table I: performance metrics under matched peak control\n\n",
        "",
    ));
    let _ = writeln!(report, "## Fig. 2\n\n![Fig. 2](fig2_second_order.png)\n");
    let _ = writeln!(report, "## Fig. 1\n\n![Fig. 1](fig1_first_order.png)\n");
    for l in &fo_lines {
        let _ = writeln!(report, "- {l}");
    }
    let _ = writeln!(report);

    // --- PAPER-NOTES items, checked -----------------------------------------------
    let _ = writeln!(
        report,
        "## Where the paper's claims do not hold: each item checked by this run\n"
    );
    let items = check_items(&so, &fo, &fo_runs, &non, &ppf, &clamped_m);
    for (i, (verdict, text)) in items.iter().enumerate() {
        let _ = writeln!(report, "{}. **{}**. {}\n", i + 1, verdict, text);
    }
    let _ = writeln!(report, "## Our numbers next to the paper's\n");
    let nn = five(&non.metrics);
    let diffs: Vec<String> = (0..5)
        .map(|i| {
            format!(
                "{} {} (paper {}, {:+.1} %)",
                NAMES[i],
                fmt3(nn[i]),
                fmt3(PAPER_NON_PPF[i]),
                if PAPER_NON_PPF[i] != 0.0 {
                    100.0 * (nn[i] - PAPER_NON_PPF[i]) / PAPER_NON_PPF[i]
                } else {
                    0.0
                }
            )
        })
        .collect();
    let _ = writeln!(
        report,
        "No number here is fitted to the paper. Even the non-PPF baseline, whose u(0) = 6.097 matches the paper's matched peak exactly, does not give the paper's column: {}. The paper does not state its integration method, its inner-tube width for the second-order case or how its baseline is saturated, so the defaults of PAPER-NOTES are used and the gap is reported, not closed. The PPF-aware column of the paper is reproduced in shape only by the `xi_clamped` reading (item 4 above), which is not a valid simulation of the plant.\n",
        diffs.join(", ")
    );
    let _ = writeln!(
        report,
        "The `certified` design is checked by simulation, not proven: `ppsmc check paper-second-order-certified` shows every sufficient condition holding except the bound on the command (the conservative bound is far above 6.097, so the saturated loop is outside the theory), and the robustness set above starts at |e1(0)| <= 0.8 rho0. From states closer to the boundary and moving outward the envelope can be lost under |u| <= 6.097: `ppsmc sweep scenarios/sweeps/certified-monte-carlo.toml` (|e1(0)| <= 0.9 rho0) shows it.\n"
    );
    let _ = writeln!(
        report,
        "## Files\n\n- `table1.md`, `table1.json`: Table I, paper and ours, per reading.\n- `fig2_second_order.png/.svg`, `fig1_first_order.png/.svg`: the figures.\n- `traces/*.csv`: every run, one row per step (t, e1, e2, u, u_unsat, s, xi, rho, e1_over_rho, gain, region, saturated, d).\n"
    );
    write_atomic(&out.join("report.md"), report.as_bytes())?;
    println!("\nPAPER-NOTES items:");
    for (i, (verdict, _)) in items.iter().enumerate() {
        println!("  {}. {}", i + 1, verdict);
    }
    println!(
        "\nWrote {} (report.md, table1.md, table1.json, fig1/fig2 .png/.svg, traces/)",
        out.display()
    );
    Ok(())
}

/// Checks PAPER-NOTES items 1-5 against this run's numbers; returns (verdict, detail).
fn check_items(
    so: &Scenario,
    fo: &Scenario,
    fo_runs: &[(f64, f64, RunResult)],
    non: &RunResult,
    ppf: &RunResult,
    clamped: &Metrics,
) -> Vec<(String, String)> {
    let mut items = Vec::new();
    let d_max = fo.d_max;
    let rho_inf = fo.ppf.rho_inf();
    // 1
    let infeasible: Vec<f64> = fo
        .initial
        .iter()
        .filter(|x| !fo.feasible(x))
        .map(|x| x[0])
        .collect();
    let xi0 = xi_from_x(3.0, fo.ppf.rho0()).unwrap_or(f64::NAN);
    let dbar0 = dbar_xi(xi0, d_max, rho_inf);
    items.push((
        if infeasible.len() == 2 { "Confirmed" } else { "Not confirmed" }.to_string(),
        format!(
            "Infeasible first-order initial conditions: x0 in {:?} have |x0| >= rho0 = {}, so xi0 is infinite or undefined; they are not simulated. For x0 = 3, xi0 = erfinv(0.75) = {:.4} and the guideline needs k0 > dbar_xi(xi0) = {:.4}.",
            infeasible,
            fo.ppf.rho0(),
            xi0,
            dbar0
        ),
    ));
    // 2
    let fdef = fo.controllers.first();
    if let Some(def) = fdef {
        let g = &def.spec.gain;
        if let InnerLaw::MixedPower { a, b, alpha } = g.inner {
            let gin = a * g.eps.powf(g.gamma) + b * g.eps.powf(alpha);
            let dbe = dbar_xi(g.eps, d_max, rho_inf);
            let r = theory::mixed_power_root(a, b, g.gamma, alpha, dbe).unwrap_or(f64::NAN);
            let escaped = fo_runs
                .first()
                .map(|(_, _, run)| tube_escape(&run.trace, g.eps));
            items.push((
                if gin < dbe && r > g.eps { "Confirmed" } else { "Not confirmed" }.to_string(),
                format!(
                    "First-order inner-tube condition: a eps^gamma + b eps^alpha = {:.4} while dbar_xi(eps) = {:.4}, so G_in(eps) >= dbar_xi(eps) + eta fails; the residual radius solving a r^gamma + b r^alpha = dbar_xi(eps) is r = {:.4} > eps = {}, contrary to Lemma 1. {}",
                    gin,
                    dbe,
                    r,
                    g.eps,
                    match escaped {
                        Some(Some((t_in, t_out, mx))) => format!("In the x0 = 3 run, |xi| entered the tube at t = {t_in:.3} s, first left it at t = {t_out:.3} s and reached {mx:.4} afterwards: the tube is not invariant."),
                        Some(None) => "In the x0 = 3 run, |xi| did not leave the tube after first entering it (the disturbance bound used by the lemma is conservative).".into(),
                        None => String::new(),
                    }
                ),
            ));
        }
    }
    // 3
    let sup = so.ppf.sup_neg_rho_dot();
    let c = so
        .controller("ppf")
        .and_then(|d| d.spec.c)
        .unwrap_or(f64::NAN);
    items.push((
        if ppf.metrics.j_viol > 0.0 { "Confirmed" } else { "Not confirmed" }.to_string(),
        format!(
            "The second-order PPF-aware law as written does not enforce the envelope: Psi(xi) = e1/rho makes s = e2 + (c/rho) e1 a linear time-varying surface; invariance on s = 0 needs c >= sup(-rho') = lambda (rho0 - rho_inf) = {:.4}, but c = {}. Simulated on the physical state: J_peak = {:.4}, J_viol = {:.4}, |e1| > rho on {} (the non-PPF baseline: J_peak = {:.4}, J_viol = {:.4}).",
            sup,
            c,
            ppf.metrics.j_peak,
            ppf.metrics.j_viol,
            ppf.metrics
                .violation_intervals
                .iter()
                .map(|[a, b]| format!("[{a:.3}, {b:.3}] s"))
                .collect::<Vec<_>>()
                .join(", "),
            non.metrics.j_peak,
            non.metrics.j_viol
        ),
    ));
    // 4
    items.push((
        if clamped.j_viol == 0.0 && clamped.j_peak <= 0.999 + 1e-9 && ppf.metrics.j_viol > 0.0 {
            "Confirmed"
        } else {
            "Not confirmed"
        }
        .to_string(),
        format!(
            "Table I's PPF column (J_peak = 0.999, J_viol = 0) is what the xi-clamped simulation reports: J_peak = {:.4}, J_viol = {}, while the physical state of the same law has J_peak = {:.4} and J_viol = {:.4}. The clamp hides a real violation.",
            clamped.j_peak,
            fmt3(clamped.j_viol),
            ppf.metrics.j_peak,
            ppf.metrics.j_viol
        ),
    ));
    // 5
    if let Some(def) = fdef {
        let g = &def.spec.gain;
        if let InnerLaw::MixedPower { a, b, alpha } = g.inner {
            let tin = theory::t_in_mixed(a, b, g.gamma, alpha).unwrap_or(f64::INFINITY);
            let sdef = so.controller("ppf");
            let gauss = sdef.and_then(|d| match d.spec.gain.inner {
                InnerLaw::Gaussian { lambda } => Some((lambda, d.spec.gain)),
                _ => None,
            });
            let gtxt = gauss
                .map(|(lam, gg)| {
                    let printed = theory::t_in_gauss(gg.eps0, lam, so.d_max);
                    let corrected = theory::t_in_gauss(gg.eps, lam, so.d_max);
                    format!(
                        "For the second-order Gaussian inner gain, the printed bound eps0/(Lambda sqrt(pi/2) - d_max) = {} uses eps0 = {} where the tube width eps = {} belongs (with eps: {}).",
                        printed.map(fmt3).unwrap_or("no bound (Lambda sqrt(pi/2) <= d_max)".into()),
                        gg.eps0,
                        gg.eps,
                        corrected.map(fmt3).unwrap_or("no bound".into())
                    )
                })
                .unwrap_or_default();
            items.push((
                if tin > so.sim.t_end { "Confirmed" } else { "Not confirmed" }.to_string(),
                format!(
                    "The mixed-power T_in bound 1/(a(1-gamma)) + 1/(b(alpha-1)) = {:.2} s exceeds the horizon T = {} s and ignores the disturbance. {}",
                    tin, fo.sim.t_end, gtxt
                ),
            ));
        }
    }
    items
}

/// After the first entry into |xi| <= eps, the first time |xi| left it and the largest
/// |xi| afterwards; `None` when it never left (or never entered).
/// (first entry into the tube, first exit after it, max |s| after entry), if it left.
fn tube_escape(trace: &Trace, eps: f64) -> Option<(f64, f64, f64)> {
    let first = trace.s.iter().position(|s| s.abs() <= eps)?;
    let rest = trace.s.get(first..)?;
    let k = rest.iter().position(|s| s.abs() > eps)?;
    let mx = rest.iter().fold(0.0_f64, |m, s| m.max(s.abs()));
    Some((*trace.t.get(first)?, *trace.t.get(first + k)?, mx))
}

fn gains_text(g: &crate::scenario::GainSpec) -> String {
    let k0 = match g.k0 {
        crate::scenario::K0Spec::Value(v) => format!("k0 = {v}"),
        crate::scenario::K0Spec::Guideline { guideline } => format!("k0 = {guideline} x guideline"),
    };
    let inner = match g.inner {
        InnerLaw::Gaussian { lambda } => {
            format!("Gaussian inner gain Lambda = {lambda}")
        }
        InnerLaw::MixedPower { a, b, alpha } => {
            format!("mixed-power inner gain a = {a}, b = {b}, alpha = {alpha}")
        }
    };
    format!(
        "{k0}, k1 = {}, gamma = {}, eps0 = {}, eps = {}, {inner}",
        g.k1, g.gamma, g.eps0, g.eps
    )
}
