//! Interrupted sweeps: SIGINT, SIGTERM and SIGKILL at seeded random points of a sweep
//! into a used output folder, then `--resume`: the previous folder is untouched while
//! interrupted, no temporary is left behind, and the resumed folder is byte-identical,
//! file by file (manifest.json included), to an uninterrupted sweep's. Saved chunks
//! that are corrupt are simulated again; chunks of another sweep are refused.

#[macro_use]
mod common;
use common::{bin, succeeded};

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Output, Stdio};
use std::time::{Duration, Instant};

/// A short-horizon copy of the paper's second-order scenario (0.25 s: fast in debug).
const BASE: &str = concat!(
    paper_second_order!("short", "0.25"),
    paper_ppf_controller!()
);

/// 4 x 1000 runs: 32 chunks of 125 runs, about 1-3 s in a debug build.
const SWEEP: &str = r#"name = "k"
base = "base.toml"
controller = "ppf"
traces = [5]

[grid]
"controllers.ppf.c" = [0.8, 1.5, 3.0, 4.0]

[monte_carlo]
runs = 1000
seed = 7
disturbance = { kind = "sine", omega = [5.0, 20.0] }
initial = { e1 = { envelope = 0.9 }, e2 = [-0.5, 0.5] }
"#;

/// A smaller sweep whose finished folder is the "previous result" in `--out`.
const OLD: &str = r#"name = "old"
base = "base.toml"
controller = "ppf"
traces = [0]

[monte_carlo]
runs = 8
seed = 3
"#;

struct Setup {
    dir: tempfile::TempDir,
}

impl Setup {
    fn new() -> Self {
        let dir = tempfile::tempdir().expect("temp dir");
        for (n, t) in [
            ("base.toml", BASE),
            ("sweep.toml", SWEEP),
            ("old.toml", OLD),
        ] {
            std::fs::write(dir.path().join(n), t).expect("write");
        }
        Self { dir }
    }
    fn p(&self, rel: &str) -> PathBuf {
        self.dir.path().join(rel)
    }
    fn sweep(&self, file: &str, out: &str, extra: &[&str]) -> std::process::Command {
        let mut c = bin();
        c.arg("sweep")
            .arg(self.p(file))
            .arg("--out")
            .arg(self.p(out))
            .args(extra)
            .current_dir(self.dir.path());
        c
    }
    fn run(&self, file: &str, out: &str, extra: &[&str]) -> Output {
        self.sweep(file, out, extra).output().expect("runs")
    }
}

/// Every file under `dir` (relative path -> bytes).
fn files(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut m = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).expect("read_dir") {
            let p = e.expect("entry").path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let rel = p
                    .strip_prefix(dir)
                    .expect("prefix")
                    .to_string_lossy()
                    .into();
                m.insert(rel, std::fs::read(&p).expect("read"));
            }
        }
    }
    m
}

/// Asserts two folders hold the same files with the same bytes.
fn same_folder(a: &Path, b: &Path) {
    let (fa, fb) = (files(a), files(b));
    let (na, nb): (Vec<&String>, Vec<&String>) = (fa.keys().collect(), fb.keys().collect());
    assert_eq!(na, nb, "file names of {} and {}", a.display(), b.display());
    for (k, v) in &fa {
        assert!(
            v == &fb[k],
            "{k} differs between {} and {}",
            a.display(),
            b.display()
        );
    }
}

/// Names in the folder `parent` that start with `.NAME.ppsmc-` (temporaries) or are
/// `NAME.lock`.
fn leftovers(parent: &Path, name: &str) -> Vec<String> {
    std::fs::read_dir(parent)
        .expect("read_dir")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(&format!(".{name}.ppsmc-")) || *n == format!("{name}.lock"))
        .collect()
}

/// splitmix64: the seeded random delays.
fn splitmix(x: &mut u64) -> u64 {
    *x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *x;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Waits until the sweep into `out` has saved at least one chunk (or `limit` passes).
fn wait_for_chunk(partial: &Path, limit: Duration) {
    let t0 = Instant::now();
    while t0.elapsed() < limit {
        let n = std::fs::read_dir(partial).map_or(0, |d| {
            d.filter(|e| {
                e.as_ref()
                    .is_ok_and(|e| e.file_name().to_string_lossy().starts_with("chunk_"))
            })
            .count()
        });
        if n > 0 {
            return;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// The number `N` of "N of M runs saved" in an interrupted sweep's message.
fn saved_runs(stderr: &str) -> u64 {
    let before = stderr.split(" of 4000 runs saved").next().expect("message");
    before
        .rsplit(' ')
        .next()
        .and_then(|w| w.parse().ok())
        .unwrap_or_else(|| panic!("no saved count in {stderr}"))
}

fn signal(pid: u32, name: &str) {
    let st = std::process::Command::new("kill")
        .arg(format!("-{name}"))
        .arg(pid.to_string())
        .status()
        .expect("kill runs");
    assert!(st.success());
}

#[test]
fn sigint_sigterm_and_sigkill_then_resume_give_the_uninterrupted_folder() {
    let s = Setup::new();
    let t0 = Instant::now();
    succeeded(&s.run("sweep.toml", "ref", &["--quiet"]));
    let t_ref = t0.elapsed();
    let mut seed = 20_261_216_u64;
    for (sig, code) in [("INT", Some(130)), ("TERM", Some(143)), ("KILL", None)] {
        // The previous result: another sweep's finished folder.
        let _ = std::fs::remove_dir_all(s.p("out"));
        succeeded(&s.run("old.toml", "out", &["--quiet"]));
        let before = files(&s.p("out"));
        let mut child = s
            .sweep("sweep.toml", "out", &["--quiet"])
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("spawn");
        wait_for_chunk(&s.p("out.partial"), t_ref * 3);
        // A seeded random point in the first half of the runs.
        let frac = (splitmix(&mut seed) % 1000) as f64 / 1000.0;
        std::thread::sleep(t_ref.mul_f64(0.25 * frac));
        if sig == "KILL" {
            child.kill().expect("SIGKILL");
        } else {
            signal(child.id(), sig);
        }
        let o = child.wait_with_output().expect("wait");
        let err = String::from_utf8_lossy(&o.stderr).into_owned();
        assert_eq!(o.status.code(), code, "SIG{sig}: {err}");
        assert!(
            before == files(&s.p("out")),
            "SIG{sig}: previous folder changed"
        );
        assert!(
            s.p("out.partial/partial.json").is_file(),
            "SIG{sig}: chunks kept"
        );
        if code.is_some() {
            assert!(leftovers(s.dir.path(), "out").is_empty(), "SIG{sig}: {err}");
            assert!(err.contains("--resume"), "{err}");
            let cmd = err.split("resume with: ").nth(1).expect("resume command");
            assert!(
                cmd.contains("--out") && cmd.trim_end().ends_with("--resume"),
                "{cmd}"
            );
        }
        let saved = if code.is_some() {
            Some(saved_runs(&err))
        } else {
            None
        };
        eprintln!("SIG{sig} at {frac:.3} of 0.25 t_ref = {t_ref:?}: saved {saved:?} runs");
        let r = s.run("sweep.toml", "out", &["--quiet", "--resume"]);
        succeeded(&r);
        let note = String::from_utf8_lossy(&r.stderr).into_owned();
        if let Some(n) = saved.filter(|&n| n > 0) {
            assert!(
                note.contains(&format!("resumed {n} of 4000 runs")),
                "{note}"
            );
        }
        same_folder(&s.p("ref"), &s.p("out"));
        assert!(!s.p("out.partial").exists());
        assert!(leftovers(s.dir.path(), "out").is_empty(), "after resume");
    }
}

/// Interrupts a sweep once at least one chunk is saved; returns the stderr.
fn interrupt(s: &Setup, out: &str) -> String {
    let child = s
        .sweep("sweep.toml", out, &["--quiet"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    wait_for_chunk(&s.p(&format!("{out}.partial")), Duration::from_secs(60));
    signal(child.id(), "INT");
    let o = child.wait_with_output().expect("wait");
    assert_eq!(o.status.code(), Some(130));
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    let saved = saved_runs(&err);
    assert!((125..4000).contains(&saved), "stopped mid-way: {err}");
    err
}

#[test]
fn a_corrupt_saved_chunk_is_simulated_again_and_another_sweeps_chunks_are_refused() {
    let s = Setup::new();
    succeeded(&s.run("sweep.toml", "ref", &["--quiet"]));
    let saved = saved_runs(&interrupt(&s, "out"));
    // Flip one digit in the first saved chunk: it fails its hash.
    let chunk = s.p("out.partial/chunk_000000.csv");
    let text = std::fs::read_to_string(&chunk).expect("chunk 0 saved");
    let pos = text.rfind(|c: char| c.is_ascii_digit()).expect("a digit");
    let mut bytes = text.into_bytes();
    bytes[pos] = if bytes[pos] == b'1' { b'2' } else { b'1' };
    std::fs::write(&chunk, bytes).expect("write");
    // A sweep with another seed does not resume from these chunks: exit 2.
    let other = SWEEP.replace("seed = 7", "seed = 8");
    std::fs::write(s.p("other.toml"), other).expect("write");
    let o = s.run("other.toml", "out", &["--quiet", "--resume"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("another sweep") && err.contains("fingerprint"),
        "{err}"
    );
    assert!(
        s.p("out.partial/partial.json").is_file(),
        "refusal keeps the chunks"
    );
    let r = s.run("sweep.toml", "out", &["--quiet", "--resume"]);
    succeeded(&r);
    let note = String::from_utf8_lossy(&r.stderr);
    assert!(
        note.contains("1 saved chunk(s) failed their check"),
        "{note}"
    );
    assert!(
        note.contains(&format!("resumed {} of 4000 runs", saved - 125)),
        "{note}"
    );
    same_folder(&s.p("ref"), &s.p("out"));
}

#[test]
fn resume_without_saved_chunks_runs_everything_and_a_plain_rerun_discards_them() {
    let s = Setup::new();
    succeeded(&s.run("sweep.toml", "ref", &["--quiet"]));
    succeeded(&s.run("sweep.toml", "a", &["--quiet", "--resume"]));
    same_folder(&s.p("ref"), &s.p("a"));
    interrupt(&s, "b");
    // No --resume: the saved chunks are removed and every run is simulated.
    let r = s.run("sweep.toml", "b", &["--quiet"]);
    succeeded(&r);
    assert!(!String::from_utf8_lossy(&r.stderr).contains("resumed"));
    assert!(!s.p("b.partial").exists());
    same_folder(&s.p("ref"), &s.p("b"));
}
