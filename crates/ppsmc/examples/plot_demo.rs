//! Renders every figure of the plotting module from synthetic traces into a folder
//! (default `/tmp/plotdemo`), to look at the layout without running a simulation:
//! `cargo run -p ppsmc --example plot_demo -- /tmp/plotdemo`.

use ppsmc::plots;

use ppsmc_sim::trace::Trace;
use std::path::PathBuf;

/// A synthetic second-order run: a damped oscillation inside (or leaving) the paper's PPF.
fn synthetic(amp: f64, decay: f64, omega: f64, bias: f64, dt: f64, t_end: f64) -> Trace {
    let mut tr = Trace::default();
    let n = (t_end / dt).round() as usize;
    for k in 0..=n {
        let t = k as f64 * dt;
        let env = (-decay * t).exp();
        let e1 = amp * env * (omega * t).cos() + bias * (1.0 - env);
        let e2 = amp * env * (-decay * (omega * t).cos() - omega * (omega * t).sin())
            + bias * decay * env;
        let rho = (2.5 - 0.35) * (-1.4 * t).exp() + 0.35;
        tr.t.push(t);
        tr.e1.push(e1);
        tr.e2.push(e2);
        tr.u.push(-4.0 * e1 - 1.5 * e2 + 0.25 * (10.0 * t).sin());
        tr.u_unsat.push(tr.u[k]);
        tr.s.push(e2 + 0.8 * e1);
        tr.xi.push(None);
        tr.rho.push(rho);
        tr.gain.push(1.0);
        tr.region.push(1);
        tr.saturated.push(false);
        tr.d.push(0.25 * (10.0 * t).sin());
    }
    tr
}

/// A synthetic first-order run: x decays like exp(-3t) inside rho = 3.95 e^{-4t} + 0.05.
fn first_order(x0: f64) -> Trace {
    let mut tr = Trace::default();
    let dt = 1e-3;
    for k in 0..=10_000 {
        let t = k as f64 * dt;
        let rho = 3.95 * (-4.0 * t).exp() + 0.05;
        let x = x0 * (-3.0 * t).exp() * (1.0 + 0.3 * (5.0 * t).sin() * (-t).exp())
            + 0.01 * (10.0 * t).sin();
        tr.t.push(t);
        tr.e1.push(x.clamp(-0.99 * rho, 0.99 * rho));
        tr.e2.push(0.0);
        tr.u.push(-3.0 * x0 * (-3.0 * t).exp() * 3.0 - 0.25 * (10.0 * t).sin());
        tr.u_unsat.push(tr.u[k]);
        tr.s.push(0.0);
        tr.xi.push(None);
        tr.rho.push(rho);
        tr.gain.push(1.0);
        tr.region.push(0);
        tr.saturated.push(false);
        tr.d.push(0.25 * (10.0 * t).sin());
    }
    tr
}

fn main() -> anyhow::Result<()> {
    let dir = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("/tmp/plotdemo"));
    std::fs::create_dir_all(&dir)?;

    let ppf = synthetic(2.0, 0.9, 2.0, 0.0, 1e-3, 10.0);
    let mut base = synthetic(2.0, 0.35, 2.0, 0.1, 1e-3, 10.0);
    base.e1[4000] = f64::NAN; // a gap: non-finite samples are skipped
    let barrier = synthetic(2.0, 1.6, 1.2, 0.0, 1e-3, 10.0);
    let series = [
        plots::Series::new("PPF-aware SMC (paper)", &ppf, 0),
        plots::Series::new("HG-FTSMC baseline (linear surface)", &base, 1),
        plots::Series::new("barrier surface s = e2 + c xi", &barrier, 2),
    ];
    plots::second_order_figure(
        &dir.join("fig2"),
        &plots::Meta::new(
            "Fig. 2: second-order plant, wn = 2, zeta = 0.15, e(0) = [2, -0.3], |u| <= 6.097",
        ),
        &series,
    )?;
    plots::second_order_figure(
        &dir.join("fig2_single"),
        &plots::Meta::new("Fig. 2 (one run)"),
        &series[..1],
    )?;

    let x3 = first_order(3.0);
    let xm = first_order(-2.0);
    let fo = [
        plots::Series::new("x0 = 3.0", &x3, 3),
        plots::Series::new("x0 = -2.0 (extra)", &xm, 4),
    ];
    let notes = vec![
        "x0 = 4.0 not simulated: |x0| >= rho0 = 4 (outside the envelope at t = 0)".to_string(),
        "x0 = 4.5 not simulated: |x0| >= rho0 = 4 (outside the envelope at t = 0)".to_string(),
        "Inner-tube condition fails with the paper's numbers: a eps^g + b eps^alpha = 0.1095 < dbar_xi(eps) = 4.612, so the residual radius exceeds eps (contrary to lemma 1); this long note is wrapped onto a second line.".to_string(),
    ];
    plots::first_order_figure(
        &dir.join("fig1"),
        &plots::Meta::new("Fig. 1: first-order plant x' = u + d, rho = (4 - 0.05) e^{-4t} + 0.05"),
        &fo,
        &notes,
    )?;

    let cs: Vec<f64> = (0..15).map(|k| 0.4 + 0.25 * k as f64).collect();
    let med: Vec<f64> = cs.iter().map(|c| 1.6 / (1.0 + c) + 0.2).collect();
    let lo: Vec<f64> = med
        .iter()
        .zip(&cs)
        .map(|(m, c)| m - 0.05 - 0.02 * c)
        .collect();
    let hi: Vec<f64> = med
        .iter()
        .zip(&cs)
        .map(|(m, c)| m + 0.1 + 0.04 * c)
        .collect();
    plots::sweep_line(
        &dir.join("sweep_line"),
        "J_peak vs surface slope c (median over 32 disturbance seeds)",
        "surface slope c [1/s]",
        "J_peak = max |e1|/rho [-]",
        &cs,
        &med,
        &lo,
        &hi,
    )?;

    let k0s = [0.4, 0.6, 0.8, 1.0, 1.2, 1.6];
    let cs2 = [0.5, 0.8, 1.0, 1.5, 2.0, 3.0, 4.0];
    let grid: Vec<Vec<f64>> = k0s
        .iter()
        .map(|k0| {
            cs2.iter()
                .map(|c| {
                    if *k0 == 0.4 && *c == 4.0 {
                        f64::NAN
                    } else {
                        1.8 / (1.0 + k0 * c)
                    }
                })
                .collect()
        })
        .collect();
    plots::sweep_heatmap(
        &dir.join("sweep_heatmap"),
        "J_peak over (k0, c)",
        "switching gain k0 [unit/s^2]",
        "surface slope c [1/s]",
        "J_peak [-]",
        &k0s,
        &cs2,
        &grid,
    )?;

    let xs: Vec<f64> = (0..40).map(|k| 10f64.powf(-3.0 + 0.1 * k as f64)).collect();
    let ys: Vec<f64> = (0..30).map(|k| k as f64 * 0.1).collect();
    let big: Vec<Vec<f64>> = xs
        .iter()
        .map(|x| ys.iter().map(|y| (x.log10() + 3.0) * y).collect())
        .collect();
    plots::sweep_heatmap(
        &dir.join("sweep_heatmap_big"),
        "J_u over (dt, c) (40 x 30 grid)",
        "step dt [s]",
        "surface slope c [1/s]",
        "J_u [unit^2/s]",
        &xs,
        &ys,
        &big,
    )?;
    println!("wrote figures to {}", dir.display());
    Ok(())
}
