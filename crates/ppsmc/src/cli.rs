//! Command-line parsing and dispatch.

use clap::{Parser, Subcommand};
use std::path::PathBuf;

use crate::{reproduce, scenario};

/// Prescribed-performance sliding-mode control: the PPF-aware HG-FTSMC of Shivam,
/// Kumari and Fontes, reproduced, checked and tuned.
#[derive(Parser, Debug)]
#[command(name = "ppsmc", version, about, long_about = None)]
pub struct Cli {
    /// The subcommand.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Subcommand, Debug)]
pub enum Command {
    /// Evaluate every sufficient condition and bound of the paper's theory for a
    /// scenario, next to a simulation of it. Exit code 0 when every condition holds and
    /// no bound is broken, 1 when a condition fails or the simulation exceeds a bound
    /// whose premises all hold (a bound whose premises fail is n/a and never counts),
    /// 2 for invalid input. A robot scenario gets the per-joint check (docs/robots.md).
    Check {
        /// Scenario: a built-in name (paper-first-order, paper-second-order,
        /// paper-second-order-certified) or the path of a scenario TOML file.
        scenario: String,
        /// Print the report as JSON: {"conditions": [...], "bounds": [...], "runs": [...]}.
        #[arg(long)]
        json: bool,
    },
    /// Find gains that satisfy the theory's conditions and keep the envelope in
    /// simulation (J_viol = 0) at |u| <= u_max, minimising IAE or J_u; print the design,
    /// its conditions, metrics and robustness, and write it as a scenario file.
    Tune {
        /// Scenario: a built-in name (e.g. paper-second-order) or a scenario TOML file;
        /// its plant, PPF, disturbance and first PPF-aware controller are the template.
        scenario: String,
        /// What to minimise: iae (int |e1| dt) or ju (int u^2 dt), summed over the
        /// scenario's initial conditions.
        #[arg(long, value_enum, default_value_t = crate::tune_cmd::ObjectiveArg::Iae)]
        objective: crate::tune_cmd::ObjectiveArg,
        /// Actuator limit |u| <= U_MAX (default: the template controller's u_max).
        #[arg(long, value_name = "U_MAX", allow_negative_numbers = true)]
        u_max: Option<f64>,
        /// Write the tuned scenario (one controller, `certified`) to this TOML file.
        #[arg(long, value_name = "FILE")]
        out: Option<PathBuf>,
        /// Search effort: quick (seconds in debug builds), normal, or thorough.
        #[arg(long, value_enum, default_value_t = crate::tune_cmd::BudgetArg::Normal)]
        budget: crate::tune_cmd::BudgetArg,
        /// Runs of the robustness check of the chosen design (0: skip it).
        #[arg(long, default_value_t = 1000)]
        robust_runs: usize,
        /// Seed of the search and the robustness checks (same seed, same result).
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Accept designs whose nominal command saturates at u_max (by default the
        /// nominal runs must never ask for more than u_max).
        #[arg(long)]
        allow_saturation: bool,
    },
    /// Search for the worst case of "always |e1| < rho": maximise J_peak over initial
    /// conditions in a box inside the envelope and disturbances |d| <= d_max
    /// (multi-sines, bang-bang, and +-d_max sgn(s) aligned with the sliding variable) by
    /// CMA-ES with restarts, and spend the same budget on uniform Monte Carlo. Exit code
    /// 1 when the worst case leaves the envelope, 0 otherwise, 2 for invalid input.
    Falsify {
        /// Scenario: a built-in name or a scenario TOML file.
        scenario: String,
        /// The controller's key (default: the scenario's first controller).
        #[arg(long)]
        controller: Option<String>,
        /// Simulations of the search (Monte Carlo gets as many).
        #[arg(long, default_value_t = 2000)]
        budget: usize,
        /// Seed of the search and of Monte Carlo (same seed, same result).
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Write falsify.json, trace.csv, worst.png/svg and worst.toml (a scenario that
        /// reproduces the worst case with `ppsmc run`) into this folder.
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
    },
    /// Measure ns per simulation step and runs per second on this machine for the
    /// paper's second-order scenario and each second-order law (Euler and RK4, one
    /// thread and all threads; medians of repeated runs).
    Bench {
        /// Print JSON: {"cases": [{"name", "law", "threads", "ns_per_step", "runs_per_s"}]}.
        #[arg(long)]
        json: bool,
        /// A quick look (5 repeats of single runs, under a second): noisier figures.
        #[arg(long)]
        quick: bool,
    },
    /// Run the paper's experiments (Fig. 1, Fig. 2, Table I) and write a report.
    Reproduce {
        /// Output folder (a result folder of its own, beside those of `run` and `sweep`
        /// under results/).
        #[arg(long, default_value = "results/paper")]
        out: PathBuf,
    },
    /// Run every controller of a scenario on every feasible initial condition and
    /// compare them (metrics.json, trace_NAME.csv, figure.png/.svg, a table).
    Run {
        /// Scenario file, or a built-in name (paper-first-order, paper-second-order,
        /// paper-second-order-certified).
        scenario: String,
        /// Output folder [default: results/<scenario name>].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Resource limits.
        #[command(flatten)]
        limits: LimitArgs,
    },
    /// Run a parameter grid and/or Monte Carlo sweep of one controller (runs.csv,
    /// summary.json, sweep.json, summary.png/.svg).
    Sweep {
        /// Sweep file (TOML: base, controller, [grid], [monte_carlo], [plot]).
        file: PathBuf,
        /// Output folder [default: results/<sweep name>, or
        /// results/<sweep name>/shard-K-of-N with --shard].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Run only the runs i with i % N == K (0 <= K < N), for a cluster's job array;
        /// join the shard folders with `ppsmc merge`.
        #[arg(long, value_name = "K/N")]
        shard: Option<ppsmc_engine::sweep::Shard>,
        /// Worker threads [default: one per core]. The results do not depend on it.
        #[arg(long, value_name = "N", value_parser = clap::value_parser!(u16).range(1..))]
        threads: Option<u16>,
        /// Never show the progress bar (it is shown only when stderr is a terminal).
        #[arg(long)]
        quiet: bool,
        /// Resource limits.
        #[command(flatten)]
        limits: LimitArgs,
        /// Continue an interrupted sweep from the chunks saved in OUT.partial/ (the
        /// result is byte-identical to an uninterrupted run).
        #[arg(long)]
        resume: bool,
    },
    /// List the built-in scenarios and the shipped scenario and sweep files.
    List,
    /// Print the JSON Schema of scenario files (for editors), or with --markdown the
    /// scenario reference (docs/scenario-reference.md).
    Schema {
        /// Print the Markdown reference instead of the JSON Schema.
        #[arg(long)]
        markdown: bool,
    },
    /// Join the shard folders of one sweep into the runs.csv, summary.json and figure
    /// that the unsharded sweep gives.
    Merge {
        /// The shard folders (each with sweep.json and runs.csv), all N of them.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// Re-simulate N runs chosen at random (seeded by the sweep's fingerprint) and
        /// refuse the merge on any bit difference (0: only the checks of every row).
        #[arg(long, value_name = "N", default_value_t = ppsmc_engine::sweep::DEFAULT_VERIFY)]
        verify: u64,
    },
}

/// `--max-memory` and `--max-disk`: a command whose estimated peak memory or disk use
/// is above them is refused before it runs (exit code 2; see ppsmc_engine::budget).
#[derive(clap::Args, Debug, Clone, Copy)]
pub struct LimitArgs {
    /// Refuse to start when the estimated peak memory is above SIZE (e.g. 16GiB).
    #[arg(long, value_name = "SIZE", default_value = "4GiB",
          value_parser = ppsmc_engine::budget::parse_size)]
    pub max_memory: u64,
    /// Refuse to start when the estimated disk space written is above SIZE.
    #[arg(long, value_name = "SIZE", default_value = "10GiB",
          value_parser = ppsmc_engine::budget::parse_size)]
    pub max_disk: u64,
}

impl LimitArgs {
    fn limits(self) -> ppsmc_engine::budget::Limits {
        ppsmc_engine::budget::Limits {
            memory: self.max_memory,
            disk: self.max_disk,
        }
    }
}

/// An error with the exit code it maps to: 2 for invalid input, 1 otherwise.
#[derive(Debug)]
pub struct Failure {
    /// Exit code.
    pub code: u8,
    /// What went wrong.
    pub error: anyhow::Error,
}

impl<E: Into<anyhow::Error>> From<E> for Failure {
    fn from(e: E) -> Self {
        let error = e.into();
        // The one mapping from typed errors to exit codes: invalid input is 2.
        let input = error.chain().any(|c| {
            c.downcast_ref::<scenario::ScenarioError>().is_some()
                || c.downcast_ref::<ppsmc_engine::Error>()
                    .is_some_and(ppsmc_engine::Error::is_input)
        });
        let stopped = error
            .downcast_ref::<crate::interrupt::Stopped>()
            .map(|s| s.code);
        let code = stopped.unwrap_or(if input { 2 } else { 1 });
        Self { code, error }
    }
}

/// `--u-max` on a robot scenario: refused (its limit is in the file).
fn robot_u_max_refused(scenario: &str) -> Failure {
    scenario::ScenarioError {
        source_name: scenario.to_string(),
        key: Some("u_max".into()),
        line: None,
        message: "--u-max is for scalar scenarios; a robot's torque limit is `u_max` of its controller in the file".into(),
    }
    .into()
}

/// `ppsmc falsify`: the robot search for a robot file, else the scalar one.
fn falsify(
    scenario: &str,
    controller: Option<String>,
    budget: usize,
    seed: u64,
    out: Option<&std::path::Path>,
) -> Result<u8, Failure> {
    if crate::robot_cmd::is_robot(scenario) {
        let o = ppsmc_engine::robot::RobotFalsifyOptions {
            controller,
            budget,
            seed,
            ..Default::default()
        };
        return crate::robot_analysis_cmd::falsify(scenario, &o, out);
    }
    let opts = ppsmc_engine::falsify::FalsifyOptions {
        controller,
        budget,
        seed,
        ..Default::default()
    };
    Ok(crate::falsify_cmd::run(scenario, &opts, out)?)
}

/// Runs a parsed command line; the error carries the exit code.
pub fn run(cli: Cli) -> Result<u8, Failure> {
    warn_if_shadowed(&cli.command);
    match cli.command {
        // Robot scenarios (a top-level `[robot]` table) have their own check, tune and
        // falsify (docs/robots.md, "Checking, tuning and falsifying a robot").
        Command::Check { scenario, json } if crate::robot_cmd::is_robot(&scenario) => {
            crate::robot_analysis_cmd::check(&scenario, json)
        }
        Command::Check { scenario, json } => crate::check_cmd::run(&scenario, json),
        Command::Tune {
            scenario,
            objective,
            u_max,
            out,
            budget,
            robust_runs,
            seed,
            allow_saturation,
        } => {
            let mut o =
                ppsmc_engine::tune::TuneOptions::with_budget(budget.into(), objective.into());
            o.u_max = u_max;
            o.robust_runs = robust_runs;
            o.seed = seed;
            o.allow_saturation = allow_saturation;
            if !crate::robot_cmd::is_robot(&scenario) {
                crate::tune_cmd::run(&scenario, &o, out.as_deref())
            } else if u_max.is_some() {
                Err(robot_u_max_refused(&scenario))
            } else {
                crate::robot_analysis_cmd::tune(&scenario, &o, out.as_deref())
            }
        }
        Command::Falsify {
            scenario,
            controller,
            budget,
            seed,
            out,
        } => falsify(&scenario, controller, budget, seed, out.as_deref()),
        Command::Bench { json, quick } => {
            crate::bench::run(json, quick)?;
            Ok(0)
        }
        Command::Reproduce { out } => {
            reproduce::run(&out)?;
            Ok(0)
        }
        Command::Run {
            scenario,
            out,
            limits,
        } => {
            // Robot scenarios (a top-level `[robot]` table) have their own runner.
            if crate::robot_cmd::is_robot(&scenario) {
                crate::robot_cmd::run(&scenario, out.as_deref())?;
                return Ok(0);
            }
            let scn = ppsmc_engine::run::load(&scenario)?;
            ppsmc_engine::budget::estimate_run(&scn).check(&limits.limits(), &scenario)?;
            crate::run_cmd::run(&scenario, out.as_deref())?;
            Ok(0)
        }
        Command::Sweep {
            file,
            out,
            shard,
            threads,
            quiet,
            limits,
            resume,
        } => {
            let opts = crate::sweep_cmd::SweepOptions {
                out,
                shard,
                threads: threads.map(usize::from),
                quiet,
                resume,
                file: Some(file.clone()),
            };
            if crate::robot_cmd::is_robot_sweep(&file) {
                crate::robot_cmd::sweep(&file, &opts)?;
                return Ok(0);
            }
            let sweep = ppsmc_engine::sweep::Sweep::load(&file)?;
            let workers = opts.threads.unwrap_or_else(rayon::current_num_threads);
            let est = sweep.estimate(shard.unwrap_or(ppsmc_engine::sweep::Shard::ALL), workers);
            est.check(&limits.limits(), &file.display().to_string())?;
            let r = crate::sweep_cmd::run_sweep(&sweep, &opts)?;
            let timing = Some((r.runs, r.seconds, r.threads));
            crate::sweep_cmd::print_report(&r.summary, &r.out, timing);
            Ok(0)
        }
        Command::List => {
            print!("{}", crate::list::listing(std::path::Path::new("")));
            Ok(0)
        }
        Command::Schema { markdown } => {
            if markdown {
                print!("{}", crate::reference::scenario_reference());
            } else {
                print!("{}", crate::reference::schema_json());
            }
            Ok(0)
        }
        Command::Merge { dirs, out, verify } => {
            let s = crate::sweep_cmd::merge(&dirs, &out, verify)?;
            crate::sweep_cmd::print_report(&s, &out, None);
            Ok(0)
        }
    }
}

/// A built-in scenario name always means the copy compiled into this build; say so when
/// the current folder holds an edited `scenarios/NAME.toml`.
fn warn_if_shadowed(command: &Command) {
    let name = match command {
        Command::Check { scenario, .. }
        | Command::Tune { scenario, .. }
        | Command::Falsify { scenario, .. }
        | Command::Run { scenario, .. } => scenario,
        _ => return,
    };
    if let Some(path) = scenario::builtin_shadow(name) {
        eprintln!(
            "warning: `{name}` is the built-in copy compiled into this ppsmc; {} differs from it. \
             To use the file, pass its path: {}",
            path.display(),
            path.display()
        );
    }
}
