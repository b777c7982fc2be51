//! Seeded mutation fuzzing of the shipped scenario and sweep files, in the normal test
//! run: every mutant is loaded and validated by the engine (a typed error or a valid
//! model, never a panic), the valid tiny ones are simulated, and a few hundred go
//! through the binary, which must exit 0, 1 or 2 and write nothing outside `--out`.

use ppsmc_engine::scenario::Scenario;
use ppsmc_engine::sweep::Sweep;
use std::path::{Path, PathBuf};

mod common;

const ROOT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");

/// SplitMix64: the test's own seeded generator.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

/// Values a hostile or unlucky user writes.
const VALUES: &[&str] = &[
    "0",
    "-1",
    "1e308",
    "-1e308",
    "1e-308",
    "nan",
    "inf",
    "-inf",
    "1e12",
    "1e-12",
    "0.5",
    "18446744073709551616",
    "-0.0",
    "\"x\"",
    "[]",
    "[1e308, -1e308]",
    "[-1e308, 1e308]",
    "{}",
    "true",
    "\"..\"",
    "\"/tmp\"",
    "[0, 1, 2]",
    "\"random\"",
    "\"sum\"",
];

/// One mutation of `text`.
fn mutate(text: &str, rng: &mut Rng) -> String {
    let lines: Vec<&str> = text.lines().collect();
    let mut out: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
    let n = out.len().max(1);
    match rng.below(8) {
        // A value replaced.
        0..=2 => {
            let i = rng.below(n);
            if let Some(l) = out.get_mut(i)
                && let Some((k, _)) = l.split_once('=')
            {
                *l = format!("{k}= {}", VALUES[rng.below(VALUES.len())]);
            }
        }
        // A line deleted, duplicated or two lines swapped.
        3 => {
            let i = rng.below(n);
            if i < out.len() {
                out.remove(i);
            }
        }
        4 => {
            let i = rng.below(n);
            if let Some(l) = out.get(i).cloned() {
                out.insert(i, l);
            }
        }
        5 => {
            let (i, j) = (rng.below(n), rng.below(n));
            if i < out.len() && j < out.len() {
                out.swap(i, j);
            }
        }
        // A digit changed inside a number.
        6 => {
            let i = rng.below(n);
            if let Some(l) = out.get_mut(i) {
                let digits: Vec<usize> = l
                    .char_indices()
                    .filter(|(_, c)| c.is_ascii_digit())
                    .map(|(k, _)| k)
                    .collect();
                if !digits.is_empty() {
                    let k = digits[rng.below(digits.len())];
                    let d = (b'0' + rng.below(10) as u8) as char;
                    l.replace_range(k..k + 1, &d.to_string());
                }
            }
        }
        // Cut short.
        _ => {
            let t = out.join("\n");
            let mut cut = rng.below(t.len() + 1);
            while !t.is_char_boundary(cut) {
                cut -= 1;
            }
            return t[..cut].to_string();
        }
    }
    out.join("\n") + "\n"
}

fn toml_files(dir: &str) -> Vec<(PathBuf, String)> {
    let mut v: Vec<(PathBuf, String)> = std::fs::read_dir(Path::new(ROOT).join(dir))
        .expect("dir")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .map(|p| {
            let t = std::fs::read_to_string(&p).expect("read");
            (p, t)
        })
        .collect();
    v.sort();
    v
}

/// A mutant scenario: loaded, and simulated end to end when tiny. Returns (valid,
/// simulated).
fn scenario_case(text: &str) -> (bool, bool) {
    let Ok(scn) = Scenario::from_text(text, "fuzz.toml") else {
        return (false, false);
    };
    let small = scn.sim.steps() <= 2_000 && scn.initial.len() * scn.controllers.len() <= 8;
    if small && ppsmc_engine::run::check_runnable("fuzz.toml", &scn).is_ok() {
        let r = ppsmc_engine::run::run_scenario(&scn);
        return (true, r.is_ok());
    }
    (true, false)
}

/// A mutant sweep: loaded (base resolved beside the shipped sweeps), a few runs
/// simulated when tiny. Returns (valid, simulated).
fn sweep_case(text: &str, dir: &Path) -> (bool, bool) {
    let Ok(sw) = Sweep::from_text(text, "fuzz.toml", Some(dir), "fuzz") else {
        return (false, false);
    };
    let _ = sw.estimate(ppsmc_engine::sweep::Shard::ALL, 2);
    let mut ran = false;
    if sw.steps() <= 2_000 {
        for i in 0..sw.runs_total().min(3) {
            ran |= sw.run_one(i, None).is_ok();
        }
    }
    (true, ran)
}

#[test]
fn mutated_scenarios_and_sweeps_load_or_fail_with_a_typed_error() {
    let mut rng = Rng(20_261_216);
    let scenarios: Vec<_> = ["scenarios", "scenarios/examples", "scenarios/deploy"]
        .iter()
        .flat_map(|d| toml_files(d))
        .collect();
    let sweeps = toml_files("scenarios/sweeps");
    let sweep_dir = Path::new(ROOT).join("scenarios/sweeps");
    let (mut cases, mut valid, mut simulated) = (0, 0, 0);
    for _ in 0..1_600 {
        let (_, t) = &scenarios[rng.below(scenarios.len())];
        let mut m = mutate(t, &mut rng);
        if rng.below(2) == 0 {
            m = mutate(&m, &mut rng);
        }
        // Most shipped horizons are seconds: make about half the mutants tiny runs.
        if rng.below(2) == 0 {
            m = m.replace("t_end = ", "t_end = 0.02 # ");
        }
        let (v, ran) = scenario_case(&m);
        (valid, simulated, cases) = (
            valid + usize::from(v),
            simulated + usize::from(ran),
            cases + 1,
        );
    }
    for _ in 0..500 {
        let (_, t) = &sweeps[rng.below(sweeps.len())];
        let m = mutate(t, &mut rng);
        let (v, ran) = sweep_case(&m, &sweep_dir);
        (valid, simulated, cases) = (
            valid + usize::from(v),
            simulated + usize::from(ran),
            cases + 1,
        );
    }
    assert!(cases >= 2_000);
    // The mutants are not all refused (the fuzzing reaches the simulations) nor all
    // accepted (it reaches the validation).
    assert!(
        valid > cases / 10 && valid < cases * 9 / 10,
        "{valid} of {cases} valid"
    );
}

/// Every file under `dir`, relative to it.
fn files_under(dir: &Path) -> Vec<PathBuf> {
    let mut v = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).into_iter().flatten().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p.clone());
            }
            v.push(p.strip_prefix(dir).map(Path::to_path_buf).unwrap_or(p));
        }
    }
    v.sort();
    v
}

#[test]
fn mutated_files_through_the_binary_exit_0_1_or_2_and_write_only_into_out() {
    let mut rng = Rng(7);
    let dir = tempfile::tempdir().expect("temp dir");
    let work = dir.path();
    let mut base =
        std::fs::read_to_string(Path::new(ROOT).join("scenarios/paper-second-order.toml"))
            .expect("base");
    base = base.replace("t_end = 10.0", "t_end = 0.02");
    std::fs::write(work.join("base.toml"), &base).expect("write");
    let sweeps = toml_files("scenarios/sweeps");
    let scenarios = toml_files("scenarios/examples");
    let mut codes = [0usize; 3];
    for case in 0..300 {
        let sweep = case % 2 == 1;
        let text = if sweep {
            let (_, t) = &sweeps[rng.below(sweeps.len())];
            let t = t
                .lines()
                .map(|l| {
                    if l.starts_with("base =") {
                        "base = \"base.toml\"".to_string()
                    } else if l.starts_with("runs =") {
                        "runs = 2".to_string()
                    } else {
                        l.to_string()
                    }
                })
                .collect::<Vec<_>>()
                .join("\n");
            mutate(&t, &mut rng)
        } else {
            let (_, t) = &scenarios[rng.below(scenarios.len())];
            mutate(t, &mut rng).replace("t_end = ", "t_end = 0.02 # ")
        };
        let input = work.join("in.toml");
        std::fs::write(&input, &text).expect("write");
        // Invalid ones (refused at once) and small valid ones go through the binary;
        // valid ones with long runs are skipped (they would only take time).
        let (invalid, large) = if sweep {
            let s = Sweep::from_text(&text, "in.toml", Some(work), "in");
            (
                s.is_err(),
                s.is_ok_and(|s| s.steps() > 2_000 || s.runs_total() > 40),
            )
        } else {
            let s = Scenario::from_text(&text, "in.toml");
            (
                s.is_err(),
                s.is_ok_and(|s| s.sim.steps() > 2_000 || s.initial.len() > 4),
            )
        };
        // The binary draws figures (about a second each in a debug build): eight
        // valid runs, the other cases are refused input.
        if large || (!invalid && codes[0] >= 8) {
            continue;
        }
        let out = work.join("out");
        let o = common::bin()
            .current_dir(work)
            .arg(if sweep { "sweep" } else { "run" })
            .arg(&input)
            .arg("--out")
            .arg(&out)
            .args(if sweep { &["--quiet"][..] } else { &[][..] })
            .output()
            .expect("runs");
        let code = o.status.code();
        assert!(
            matches!(code, Some(0..=2)),
            "case {case}: exit {code:?}\n{text}\n{}",
            String::from_utf8_lossy(&o.stderr)
        );
        if let Some(c) = code.and_then(|c| codes.get_mut(c as usize)) {
            *c += 1;
        }
        let outside: Vec<PathBuf> = files_under(work)
            .into_iter()
            .filter(|p| {
                !p.starts_with("out") && p != Path::new("in.toml") && p != Path::new("base.toml")
            })
            .collect();
        assert!(outside.is_empty(), "case {case} wrote {outside:?}\n{text}");
        let _ = std::fs::remove_dir_all(&out);
    }
    assert!(
        codes[0] >= 8 && codes[2] > 100,
        "exit codes 0/1/2: {codes:?}"
    );
}
