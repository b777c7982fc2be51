//! `ppsmc reproduce`: the paper's Fig. 1, Fig. 2 and Table I as the equations give
//! them, next to what the paper printed, with five of the paper's claims
//! (docs/paper-notes.md) checked by the numbers of this run. The experiments are
//! [`ppsmc_engine::reproduce`]'s; this command writes `table1.md`, `table1.json`,
//! `report.md`, the figures and the traces, and prints the tables.

use crate::format::{self, fmt3};
use crate::output::{write_atomic, write_json, write_trace};
use crate::plots::{self, Series};
use anyhow::Result;
use ppsmc_engine::output::ResultFolder;
use ppsmc_engine::reproduce::{
    Claim, Finding, FirstOrderCase, GaussianTin, METRIC_NAMES, Reading, Reproduction, TubeRun,
    gain_pct, gap_pct, table_values,
};
use std::fmt::Write as _;
use std::path::Path;

pub use ppsmc_engine::reproduce::{
    PAPER_GAIN, PAPER_NON_PPF, PAPER_PPF, PAPER_U_MAX, ROBUSTNESS_RUNS, ROBUSTNESS_SEED,
};

/// The first lines of `table1.md` (left out where the report includes the table).
const TABLE1_HEAD: &str = "# Table I: performance metrics under matched peak control\n\n";

/// Runs everything and writes the files into a new folder that replaces `out` as one
/// unit (see [`ResultFolder`]).
pub fn run(out: &Path) -> Result<()> {
    let folder = ResultFolder::create(out, "reproduce", &crate::interrupt::command_line())?;
    let dir = folder.path();
    crate::output::create_out_dir(&dir.join("traces"))?;
    let r = ppsmc_engine::reproduce::reproduce()?;
    let md = write_table1(dir, &r)?;
    write_traces(dir, &r)?;
    write_figures(dir, &r)?;
    write_atomic(&dir.join("report.md"), report_text(&r, &md).as_bytes())?;
    folder.commit(None)?;
    println!("\nThe paper's claims checked by this run (docs/paper-notes.md):");
    for (i, c) in r.claims.iter().enumerate() {
        println!(
            "  {}. claim {}: {}",
            i + 1,
            c.finding.paper_notes_claim(),
            verdict(c)
        );
    }
    println!(
        "\nWrote {} (report.md, table1.md, table1.json, fig1/fig2 .png/.svg, traces/)",
        out.display()
    );
    Ok(())
}

/// Writes `table1.md` and `table1.json` and prints the tables; returns the markdown.
fn write_table1(out: &Path, r: &Reproduction) -> Result<String> {
    let mut md = String::from(TABLE1_HEAD);
    md.push_str("Paper numbers next to what the equations give. Gain % = (non-PPF - PPF) / non-PPF; the paper gives none for J_peak and J_viol (it reports no violation for its PPF column), and ours there only compares two runs, which may both violate. The paper's peak |u| = 6.097 is the matched peak stated in its text, not a Table I entry.\n\n");
    for reading in &r.readings {
        md.push_str(&table_md(reading));
        print_table(reading);
    }
    let robust_text = crate::tune::robustness_text(&r.robustness);
    let _ = writeln!(
        md,
        "### Robustness of the `certified` design\n\n```\n{robust_text}```\n"
    );
    println!("\nCertified design, {robust_text}");
    write_atomic(&out.join("table1.md"), md.as_bytes())?;
    // Through a JSON value: its keys are sorted, as table1.json has always had them.
    write_json(&out.join("table1.json"), &serde_json::to_value(r.table1())?)?;
    Ok(md)
}

/// The traces of every run into `traces/`.
fn write_traces(out: &Path, r: &Reproduction) -> Result<()> {
    let t = out.join("traces");
    write_trace(&t.join("table1_non_ppf.csv"), &r.non_ppf.trace)?;
    write_trace(&t.join("table1_ppf_as_written.csv"), &r.ppf.trace)?;
    write_trace(&t.join("table1_ppf_xi_clamped.csv"), &r.clamped.trace)?;
    write_trace(&t.join("table1_certified.csv"), &r.certified_run.trace)?;
    for case in &r.first_order_cases {
        if let FirstOrderCase::Simulated { x0, run, .. } = case {
            write_trace(&t.join(format!("fig1_x0_{x0}.csv")), &run.trace)?;
        }
    }
    Ok(())
}

/// Fig. 2 (the three second-order runs) and Fig. 1 (the first-order runs, with the
/// initial conditions not simulated as notes).
fn write_figures(out: &Path, r: &Reproduction) -> Result<()> {
    let c = r.certified.spec.c.unwrap_or(f64::NAN);
    let labels = plots::Labels::default();
    let runs = [
        ("non-PPF HG-FTSMC".to_string(), &r.non_ppf),
        ("PPF-aware as written (c = 0.8)".to_string(), &r.ppf),
        (
            format!("PPF-aware barrier, certified (c = {c})"),
            &r.certified_run,
        ),
    ];
    let series: Vec<Series<'_>> = runs
        .iter()
        .enumerate()
        .map(|(k, (label, run))| Series::new(label.clone(), &run.trace, k).stopped(run.stop))
        .collect();
    let meta = plots::Meta {
        title: "Fig. 2: oscillator wn = 2, zeta = 0.15, e(0) = [2, -0.3], |u| <= 6.097",
        labels: &labels,
        t_end: None,
    };
    plots::second_order_figure(&out.join("fig2_second_order"), &meta, &series)?;
    let mut series = Vec::new();
    let mut notes = Vec::new();
    for case in &r.first_order_cases {
        match case {
            FirstOrderCase::Simulated { x0, k0, run } => {
                let k = series.len();
                let label = format!("x0 = {x0} (k0 = {k0:.3})");
                series.push(Series::new(label, &run.trace, k).stopped(run.stop));
            }
            FirstOrderCase::NotSimulated { .. } => notes.push(first_order_line(case)),
        }
    }
    let meta = plots::Meta {
        title: "Fig. 1: first-order PPF-aware law, x' = u + d, rho = (4 - 0.05) exp(-4 t) + 0.05",
        labels: &labels,
        t_end: None,
    };
    plots::first_order_figure(&out.join("fig1_first_order"), &meta, &series, &notes)?;
    Ok(())
}

/// One reading of Table I as markdown.
fn table_md(r: &Reading) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "### Reading `{}`\n\n{}\n", r.name, r.description);
    let _ = writeln!(
        s,
        "| metric | paper non-PPF | paper PPF | paper gain % | ours non-PPF | ours PPF | ours gain % |"
    );
    let _ = writeln!(s, "|---|---:|---:|---:|---:|---:|---:|");
    let ours_n = table_values(&r.non_ppf);
    let ours_p = table_values(&r.ppf);
    for i in 0..5 {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} |",
            METRIC_NAMES[i],
            fmt3(PAPER_NON_PPF[i]),
            fmt3(PAPER_PPF[i]),
            format::fixed_or(PAPER_GAIN[i], 1, "-"),
            fmt3(ours_n[i]),
            fmt3(ours_p[i]),
            format::fixed_or(gain_pct(ours_n[i], ours_p[i]), 1, "-")
        );
    }
    let _ = writeln!(
        s,
        "| peak \\|u\\| | {PAPER_U_MAX} | {PAPER_U_MAX} | - | {} | {} | - |",
        fmt3(r.non_ppf.peak_u),
        fmt3(r.ppf.peak_u)
    );
    let iv = |iv: &[[f64; 2]]| {
        if iv.is_empty() {
            "none".to_string()
        } else {
            format::intervals(iv)
        }
    };
    let _ = writeln!(
        s,
        "\n|e1| > rho: non-PPF {}; PPF {}. PPF run: {}.\n",
        iv(&r.non_ppf.violation_intervals),
        iv(&r.ppf.violation_intervals),
        r.ppf_stop.describe()
    );
    s
}

/// Prints one reading of Table I.
fn print_table(r: &Reading) {
    println!("\nTable I, reading `{}`", r.name);
    println!(
        "  {:<8} {:>12} {:>12} {:>12} {:>12}",
        "metric", "paper nonPPF", "paper PPF", "ours nonPPF", "ours PPF"
    );
    let n = table_values(&r.non_ppf);
    let p = table_values(&r.ppf);
    for i in 0..5 {
        println!(
            "  {:<8} {:>12} {:>12} {:>12} {:>12}",
            METRIC_NAMES[i],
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

/// One initial condition of Fig. 1 in words.
fn first_order_line(case: &FirstOrderCase) -> String {
    match case {
        FirstOrderCase::Simulated { x0, k0, run } => format!(
            "x0 = {}: simulated with k0 = {:.4} (1.001 dbar_xi(xi0)); {}; J_peak = {:.4}, peak |u| = {:.3}, tube |xi| <= eps first reached at {}",
            x0,
            k0,
            run.stop.describe(),
            run.metrics.j_peak,
            run.metrics.peak_u,
            run.metrics
                .reaching_time
                .map(|t| format!("t = {t:.3} s"))
                .unwrap_or("never".into())
        ),
        FirstOrderCase::NotSimulated {
            x0,
            rho0,
            on_boundary,
        } => format!(
            "x0 = {x0} not simulated: |x0| >= rho0 = {rho0} (outside the envelope at t = 0; xi0 = erfinv(x0/rho0) is {})",
            if *on_boundary {
                "infinite"
            } else {
                "undefined"
            }
        ),
    }
}

/// `report.md`: settings, Table I (`md` without its heading), the figures, the
/// paper's claims checked by this run and how our numbers compare.
fn report_text(r: &Reproduction, md: &str) -> String {
    let mut report = String::new();
    let so = &r.second_order;
    let _ = writeln!(
        report,
        "# ppsmc reproduce: the paper's experiments as the equations give them\n"
    );
    let _ = writeln!(
        report,
        "Generated by `ppsmc reproduce` (ppsmc {}). Settings come from the built-in scenario files `scenarios/paper-first-order.toml`, `scenarios/paper-second-order.toml` and `scenarios/paper-second-order-certified.toml`; every setting the paper leaves open takes the default stated in `docs/paper-notes.md#defaults`; each claim below is discussed there under its number.\n",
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
    report.push_str(&md.replace(TABLE1_HEAD, ""));
    let _ = writeln!(report, "## Fig. 2\n\n![Fig. 2](fig2_second_order.png)\n");
    let _ = writeln!(report, "## Fig. 1\n\n![Fig. 1](fig1_first_order.png)\n");
    for case in &r.first_order_cases {
        let _ = writeln!(report, "- {}", first_order_line(case));
    }
    let _ = writeln!(report);
    let _ = writeln!(
        report,
        "## Where the paper's claims do not hold: each item checked by this run\n"
    );
    for (i, c) in r.claims.iter().enumerate() {
        let n = c.finding.paper_notes_claim();
        let _ = writeln!(
            report,
            "{}. **{}** (claim {n} of `docs/paper-notes.md`, `#claim-{n}`). {}\n",
            i + 1,
            verdict(c),
            claim_text(c)
        );
    }
    report.push_str(&report_comparison(r));
    report
}

/// The report's closing sections: our numbers next to the paper's, and the files.
fn report_comparison(r: &Reproduction) -> String {
    let mut report = String::new();
    let _ = writeln!(report, "## Our numbers next to the paper's\n");
    let nn = table_values(&r.non_ppf.metrics);
    let diffs: Vec<String> = (0..5)
        .map(|i| {
            format!(
                "{} {} (paper {}, {:+.1} %)",
                METRIC_NAMES[i],
                fmt3(nn[i]),
                fmt3(PAPER_NON_PPF[i]),
                gap_pct(nn[i], PAPER_NON_PPF[i])
            )
        })
        .collect();
    let _ = writeln!(
        report,
        "No number here is fitted to the paper. Even the non-PPF baseline, whose u(0) = 6.097 matches the paper's matched peak exactly, does not give the paper's column: {}. The paper does not state its integration method, its inner-tube width for the second-order case or how its baseline is saturated, so the defaults of `docs/paper-notes.md#defaults` are used and the gap is reported, not closed. The PPF-aware column of the paper is reproduced in shape only by the `xi_clamped` reading (item 4 above), which is not a valid simulation of the plant.\n",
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
    report
}

/// What this run says of the paper's claim.
fn verdict(c: &Claim) -> &'static str {
    if c.fails {
        "The paper's claim fails"
    } else {
        "The paper's claim holds in this run"
    }
}

/// A checked claim in words, with its numbers.
fn claim_text(c: &Claim) -> String {
    match &c.finding {
        Finding::InfeasibleInitial {
            infeasible,
            rho0,
            xi0,
            dbar_xi0,
        } => format!(
            "Infeasible first-order initial conditions: x0 in {infeasible:?} have |x0| >= rho0 = {rho0}, so xi0 is infinite or undefined; they are not simulated. For x0 = 3, xi0 = erfinv(0.75) = {xi0:.4} and the guideline needs k0 > dbar_xi(xi0) = {dbar_xi0:.4}."
        ),
        Finding::InnerTube {
            g_in,
            dbar_eps,
            residual,
            eps,
            tube,
        } => format!(
            "First-order inner-tube condition: a eps^gamma + b eps^alpha = {g_in:.4} while dbar_xi(eps) = {dbar_eps:.4}, so G_in(eps) >= dbar_xi(eps) + eta fails; the residual radius solving a r^gamma + b r^alpha = dbar_xi(eps) is r = {residual:.4} > eps = {eps}, contrary to Lemma 1. {}",
            match tube {
                TubeRun::Left(e) => format!(
                    "In the x0 = 3 run, |xi| entered the tube at t = {:.3} s, first left it at t = {:.3} s and reached {:.4} afterwards: the tube is not invariant.",
                    e.entered, e.left, e.max_after
                ),
                TubeRun::Stayed => "In the x0 = 3 run, |xi| did not leave the tube after first entering it (the disturbance bound used by the lemma is conservative).".into(),
                TubeRun::NoRun => String::new(),
            }
        ),
        Finding::LinearSurface {
            sup_neg_rho_dot,
            c,
            j_peak,
            j_viol,
            violation_intervals,
            baseline_j_peak,
            baseline_j_viol,
        } => format!(
            "The second-order PPF-aware law as written does not enforce the envelope: Psi(xi) = e1/rho makes s = e2 + (c/rho) e1 a linear time-varying surface; invariance on s = 0 needs c >= sup(-rho') = lambda (rho0 - rho_inf) = {sup_neg_rho_dot:.4}, but c = {c}. Simulated on the physical state: J_peak = {j_peak:.4}, J_viol = {j_viol:.4}, |e1| > rho on {} (the non-PPF baseline: J_peak = {baseline_j_peak:.4}, J_viol = {baseline_j_viol:.4}).",
            format::intervals(violation_intervals)
        ),
        Finding::ClampHides {
            clamped_j_peak,
            clamped_j_viol,
            j_peak,
            j_viol,
        } => format!(
            "Table I's PPF column (J_peak = 0.999, J_viol = 0) is what the xi-clamped simulation reports: J_peak = {clamped_j_peak:.4}, J_viol = {}, while the physical state of the same law has J_peak = {j_peak:.4} and J_viol = {j_viol:.4}. The clamp hides a real violation.",
            fmt3(*clamped_j_viol)
        ),
        Finding::TInBound {
            t_in,
            horizon,
            gaussian,
        } => format!(
            "The mixed-power T_in bound 1/(a(1-gamma)) + 1/(b(alpha-1)) = {t_in:.2} s exceeds the horizon T = {horizon} s and ignores the disturbance. {}",
            gaussian.as_ref().map(gaussian_text).unwrap_or_default()
        ),
    }
}

/// Item 5's sentence on the Gaussian inner gain's printed bound.
fn gaussian_text(g: &GaussianTin) -> String {
    format!(
        "For the second-order Gaussian inner gain, the printed bound eps0/(Lambda sqrt(pi/2) - d_max) = {} uses eps0 = {} where the tube width eps = {} belongs (with eps: {}).",
        g.printed
            .map(fmt3)
            .unwrap_or("no bound (Lambda sqrt(pi/2) <= d_max)".into()),
        g.eps0,
        g.eps,
        g.corrected.map(fmt3).unwrap_or("no bound".into())
    )
}
