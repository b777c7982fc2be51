//! `ppsmc check|tune|falsify ROBOT.toml` for robot scenarios (docs/robots.md,
//! "Checking, tuning and falsifying a robot"): the per-joint analysis of
//! [`ppsmc_engine::robot`] after computed-torque decoupling, rendered as text or JSON.
//!
//! Exit codes as for scalar scenarios: 0 when every condition holds and no bound is
//! broken by the simulation, 1 otherwise, 2 for invalid input.

use crate::cli::Failure;
use crate::format::num;
use anyhow::Context;
use ppsmc_engine::robot::{self, ControllerCheck, RobotCheck};
use ppsmc_report::check::Condition;
use serde_json::{Value, json};
use std::fmt::Write as _;

/// Loads a robot scenario (errors are invalid input, exit 2).
pub fn load(scenario: &str) -> Result<robot::RobotScenario, Failure> {
    Ok(robot::load(scenario).map_err(ppsmc_engine::Error::from)?)
}

/// `ppsmc check ROBOT.toml [--json]`.
pub fn check(scenario: &str, json: bool) -> Result<u8, Failure> {
    let scn = load(scenario)?;
    let chk = {
        let _spinner = crate::progress::Spinner::new("checking: per-joint bounds and simulations");
        robot::check_robot(&scn)?
    };
    if json {
        let text = serde_json::to_string_pretty(&check_json(&chk)).context("serialising")?;
        println!("{text}");
    } else {
        print!("{}", render_check(&chk));
    }
    Ok(chk.exit_code())
}

/// The report as JSON: `{"scenario", "robot", "joints", "exact_model", "assumptions",
/// "controllers": [{"key", "law", "delta", "joints": [{"joint", "delta_bound", "v",
/// "certs", "conditions"}], "torque"}], "measured", "exit_code"}` (non-finite numbers
/// are null).
pub fn check_json(chk: &RobotCheck) -> Value {
    let controllers: Vec<Value> = chk
        .controllers
        .iter()
        .map(|c| {
            let joints: Vec<Value> = c
                .joints
                .iter()
                .map(|j| {
                    json!({
                        "joint": j.joint,
                        "delta_bound": j.delta_bound,
                        "v": j.v,
                        "certs": j.certs,
                        "conditions": j.conditions.iter().map(Condition::of).collect::<Vec<_>>(),
                    })
                })
                .collect();
            json!({
                "key": c.key,
                "law": c.law.name(),
                "delta": c.delta,
                "joints": joints,
                "torque": c.torque.iter().map(Condition::of).collect::<Vec<_>>(),
            })
        })
        .collect();
    json!({
        "scenario": chk.scenario,
        "robot": chk.robot,
        "joints": chk.joints,
        "exact_model": chk.exact_model,
        "assumptions": chk.assumptions,
        "controllers": controllers,
        "measured": chk.measured,
        "exit_code": chk.exit_code(),
    })
}

fn mark(holds: bool) -> &'static str {
    if holds { "ok  " } else { "FAIL" }
}

fn fin(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

fn render_controller(out: &mut String, c: &ControllerCheck) {
    let d = &c.delta;
    let _ = writeln!(
        out,
        "\nController `{}` ({}): bound on delta by {}{}",
        c.key,
        c.law.name(),
        d.method,
        if d.method == "interval" {
            format!(
                " ({} iteration(s) of the fixed point, {})",
                d.iterations,
                if d.closed {
                    "closed"
                } else {
                    "NOT closed: D unbounded"
                }
            )
        } else {
            String::new()
        }
    );
    for (k, step) in d.history.iter().enumerate() {
        let ds: Vec<String> = step.d.iter().map(|x| num(fin(*x))).collect();
        let sup = step.sup_delta.as_ref().map_or_else(
            || "no certified box".to_string(),
            |v| {
                let s: Vec<String> = v.iter().map(|x| num(fin(*x))).collect();
                format!("sup |delta| over the certified box = [{}]", s.join(", "))
            },
        );
        let _ = writeln!(
            out,
            "  iteration {}: D = [{}] -> {sup}",
            k + 1,
            ds.join(", ")
        );
    }
    for j in &c.joints {
        let _ = writeln!(
            out,
            "  joint {}: D = {} (bound on |delta|), sup |v| <= {}",
            j.joint,
            num(fin(j.delta_bound)),
            num(fin(j.v))
        );
        for cond in &j.conditions {
            let r = Condition::of(cond);
            let at =
                r.x0.as_ref()
                    .map(|x| {
                        format!(
                            " e(0) = [{}]",
                            x.iter()
                                .map(|v| num(Some(*v)))
                                .collect::<Vec<_>>()
                                .join(", ")
                        )
                    })
                    .unwrap_or_default();
            let _ = writeln!(
                out,
                "    [{}] {}{at}: {}",
                mark(r.holds),
                r.name,
                r.statement(true)
            );
        }
        for cert in &j.certs {
            let _ = writeln!(
                out,
                "    certificate from initial #{}: S = {}, Xi = {}, P = {}, sup|e| = {}, sup|e'| = {}, U = {}",
                cert.initial,
                num(fin(cert.s)),
                num(fin(cert.xi)),
                num(fin(cert.peak)),
                num(fin(cert.e1)),
                num(fin(cert.e2)),
                num(fin(cert.u))
            );
        }
    }
    for cond in &c.torque {
        let r = Condition::of(cond);
        let who = r.controller.clone().unwrap_or_default();
        let _ = writeln!(
            out,
            "  [{}] torque limit {who}: {}",
            mark(r.holds),
            r.statement(true)
        );
    }
    if c.torque.is_empty() && c.law == ppsmc_core::prelude::LawKind::NonPpf {
        let _ = writeln!(
            out,
            "  torque limit: no command bound for the non-PPF baseline (verified by simulation only)"
        );
    }
}

/// The text report.
pub fn render_check(chk: &RobotCheck) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "Robot check: {} ({}, {}; joints {})",
        chk.scenario,
        chk.robot,
        if chk.exact_model {
            "exact model"
        } else {
            "model mismatch"
        },
        chk.joints.join(", ")
    );
    let _ = writeln!(out, "Assumptions:");
    for a in &chk.assumptions {
        let _ = writeln!(out, "  - {a}");
    }
    for c in &chk.controllers {
        render_controller(&mut out, c);
    }
    let _ = writeln!(out, "\nBounds next to the simulation (grid values):");
    for m in &chk.measured {
        let status = if m.broken {
            "BROKEN"
        } else if m.bound.is_none() {
            "no bound"
        } else if m.not_applicable {
            "n/a (the torque limit acted)"
        } else {
            "ok"
        };
        let _ = writeln!(
            out,
            "  {} initial #{} {} {}: bound {}, simulated {} [{status}]",
            m.controller,
            m.initial,
            m.joint,
            m.quantity,
            num(m.bound),
            num(Some(m.simulated))
        );
    }
    let total = chk.conditions().count();
    let failing: Vec<String> = chk
        .conditions()
        .filter(|c| !c.holds)
        .map(|c| {
            format!(
                "{} [{}]",
                c.name(),
                c.controller.clone().unwrap_or_default()
            )
        })
        .collect();
    let broken = chk.measured.iter().filter(|m| m.broken).count();
    let _ = writeln!(
        out,
        "\nSummary: {} of {total} conditions hold, {broken} bound(s) broken{}",
        total - failing.len(),
        if failing.is_empty() {
            String::new()
        } else {
            format!("; failing: {}", failing.join(", "))
        }
    );
    out
}

/// `ppsmc tune ROBOT.toml`: tunes the first PPF-aware controller per joint, prints the
/// joints and the check of the tuned file, writes it to `out`. Exit code 0 when every
/// joint met its command budget, 1 otherwise, 2 for invalid input.
pub fn tune(
    scenario: &str,
    o: &ppsmc_engine::tune::TuneOptions,
    out: Option<&std::path::Path>,
) -> Result<u8, Failure> {
    let scn = load(scenario)?;
    let res = {
        let _spinner = crate::progress::Spinner::new("tuning the joints");
        robot::tune_robot(&scn, o)?
    };
    println!(
        "ppsmc tune {}: controller `{}` per joint, objective {}, {} round(s)",
        scn.name,
        res.template,
        o.objective.name(),
        res.rounds
    );
    for j in &res.joints {
        println!(
            "  joint {}: D = {}, |u| budget {}: {}; c = {}, k0 = {}, k1 = {}, eps = {}, inner {:?}",
            j.joint,
            num(fin(j.d_bound)),
            num(j.u_budget),
            if j.met_limit {
                format!("tuned, {} = {}", o.objective.name(), num(fin(j.objective)))
            } else {
                "no design at the budget: the template's gains are kept".into()
            },
            num(Some(j.c)),
            num(Some(j.gain.k0)),
            num(Some(j.gain.k1)),
            num(Some(j.gain.eps)),
            j.gain.inner
        );
    }
    println!("\nconditions of the tuned file (ppsmc check):");
    for c in res.check.conditions() {
        let r = Condition::of(c);
        let at = r.controller.clone().unwrap_or_default();
        println!(
            "  [{}] {} {at}: {}",
            mark(r.holds),
            r.name,
            r.statement(true)
        );
    }
    println!(
        "  {}",
        if res.check.exit_code() == 0 {
            "every condition holds: `ppsmc check` exits 0 on the tuned file (it also compares the bounds with simulations)"
        } else {
            "some condition fails: see above (the envelope is then verified by simulation only)"
        }
    );
    let text = toml::to_string(&res.file).context("serialising the tuned file")?;
    match out {
        Some(p) => {
            crate::output::write_atomic(p, text.as_bytes())?;
            println!("\nwrote {}", p.display());
        }
        None => println!("\n(no --out: the tuned scenario was not written)\n\n{text}"),
    }
    Ok(u8::from(!res.joints.iter().all(|j| j.met_limit)))
}

fn case_line(names: &[String], c: &robot::RobotCase) -> String {
    let j: Vec<String> = names
        .iter()
        .zip(&c.j_peak)
        .map(|(n, v)| format!("{n} {}", num(Some(*v))))
        .collect();
    format!(
        "severity {} ({}), J_peak [{}], q(0) = [{}], q'(0) = [{}]{}",
        num(Some(c.severity)),
        c.family.name(),
        j.join(", "),
        c.q0.iter()
            .map(|v| num(Some(*v)))
            .collect::<Vec<_>>()
            .join(", "),
        c.qd0
            .iter()
            .map(|v| num(Some(*v)))
            .collect::<Vec<_>>()
            .join(", "),
        match c.exit_t {
            Some(t) => format!(", left the envelope at t = {}", num(Some(t))),
            None if c.left_envelope => ", left the envelope (J_peak >= 1)".into(),
            None => String::new(),
        }
    )
}

/// `ppsmc falsify ROBOT.toml`: the search, Monte Carlo at the same budget, and with
/// `out` the folder `falsify.json`, `worst.toml` (reproduces the worst case with `ppsmc
/// run`) and the run of worst.toml (`metrics.json`, `trace_KEY.csv`, `figure.png/.svg`).
/// Exit code 1 when the worst case leaves an envelope, 0 otherwise, 2 for bad input.
pub fn falsify(
    scenario: &str,
    o: &robot::RobotFalsifyOptions,
    out: Option<&std::path::Path>,
) -> Result<u8, Failure> {
    let scn = load(scenario)?;
    let start = std::time::Instant::now();
    let rep = {
        let _spinner = crate::progress::Spinner::new("falsifying: CMA-ES and Monte Carlo");
        robot::falsify_robot(&scn, o)?
    };
    let secs = start.elapsed().as_secs_f64();
    let names = &rep.joints;
    println!(
        "ppsmc falsify {} (controller `{}`): {} simulations of search + {} of Monte Carlo in {secs:.2} s",
        rep.scenario, rep.controller, rep.evaluations, rep.monte_carlo.runs
    );
    for (n, (e, de)) in names.iter().zip(rep.e_box.iter().zip(&rep.de_box)) {
        println!(
            "  box {n}: e(0) in [{}, {}], e'(0) in [{}, {}]",
            num(Some(e[0])),
            num(Some(e[1])),
            num(Some(de[0])),
            num(Some(de[1]))
        );
    }
    for c in &rep.families {
        println!("  {}: {}", c.family.name(), case_line(names, c));
    }
    println!("  worst: {}", case_line(names, &rep.worst));
    println!(
        "  Monte Carlo: {} of {} runs left an envelope; worst {}",
        rep.monte_carlo.exits,
        rep.monte_carlo.runs,
        case_line(names, &rep.monte_carlo.worst)
    );
    if let Some(out) = out {
        let folder = ppsmc_engine::output::ResultFolder::create(
            out,
            "falsify",
            &crate::interrupt::command_line(),
        )?;
        let dir = folder.path();
        crate::output::write_json(&dir.join("falsify.json"), &rep)?;
        let worst = robot::reproducing_robot_file(&scn.file, &rep);
        let text = toml::to_string(&worst).context("writing worst.toml")?;
        crate::output::write_atomic(&dir.join("worst.toml"), text.as_bytes())?;
        let wscn = robot::RobotScenario::from_text(&text, "worst.toml")
            .map_err(ppsmc_engine::Error::from)?;
        crate::robot_cmd::run_scenario(&wscn, dir)?;
        let src = ppsmc_engine::scenario::read_text(scenario)?;
        folder.commit(Some(&ppsmc_engine::output::sha256_hex(src.as_bytes())))?;
        println!("  wrote {}", out.display());
    }
    Ok(u8::from(rep.worst.left_envelope))
}
