//! Result folders are one unit: a rerun into a used folder leaves no file of the earlier
//! run (the folder holds exactly its manifest's files), a planted symbolic link never
//! leads to a write outside `--out`, a second process on the same `--out` is refused
//! naming the holder, and names and options that would write elsewhere are refused
//! before anything runs.

#[macro_use]
mod common;
use common::{bin, succeeded};

use std::path::Path;
use std::process::{Output, Stdio};
use std::time::{Duration, Instant};

/// Two controllers (two traces).
const TWO: &str = concat!(
    paper_second_order!("two", "0.2"),
    paper_ppf_controller!(),
    "\n[controllers.other]\nlaw = \"non_ppf\"\nc = 0.8\nu_max = 6.097\n",
    "sign = { kind = \"smooth\", delta = 0.01 }\n",
    "gain = { k0 = 0.8, k1 = 1.6, gamma = 0.7, eps0 = 0.3, eps = 0.01, inner = { kind = \"gaussian\", lambda = 0.9 } }\n"
);
/// One controller.
const ONE: &str = concat!(paper_second_order!("one", "0.2"), paper_ppf_controller!());

const SWEEP: &str = r#"name = "s"
base = "one.toml"
controller = "ppf"
traces = [0, 1]

[monte_carlo]
runs = 4
seed = 5
"#;

/// Long enough to be caught running (about 1-3 s in a debug build).
const LONG: &str = r#"name = "long"
base = "one.toml"
controller = "ppf"

[monte_carlo]
runs = 6000
seed = 1
"#;

fn setup() -> tempfile::TempDir {
    let d = tempfile::tempdir().expect("temp dir");
    for (n, t) in [
        ("two.toml", TWO),
        ("one.toml", ONE),
        ("s.toml", SWEEP),
        ("long.toml", LONG),
    ] {
        std::fs::write(d.path().join(n), t).expect("write");
    }
    d
}

fn ppsmc(dir: &Path, args: &[&str]) -> Output {
    bin().args(args).current_dir(dir).output().expect("runs")
}

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .expect("read_dir")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// The files `manifest.json` lists, plus itself, sorted.
fn manifest_names(dir: &Path) -> Vec<String> {
    let m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("manifest.json")).expect("manifest"))
            .expect("JSON");
    let mut v: Vec<String> = m["files"]
        .as_array()
        .expect("files")
        .iter()
        .map(|f| f["path"].as_str().expect("path").to_string())
        .collect();
    v.push("manifest.json".into());
    v.sort();
    v
}

#[test]
fn a_rerun_into_a_used_folder_leaves_no_file_of_the_earlier_run() {
    let d = setup();
    succeeded(&ppsmc(d.path(), &["run", "two.toml", "--out", "o"]));
    let first = names(&d.path().join("o"));
    assert!(first.contains(&"trace_other.csv".to_string()), "{first:?}");
    succeeded(&ppsmc(d.path(), &["run", "one.toml", "--out", "o"]));
    let o = d.path().join("o");
    assert!(!o.join("trace_other.csv").exists());
    assert_eq!(names(&o), manifest_names(&o));
    // A sweep into the same folder: only the sweep's files.
    succeeded(&ppsmc(
        d.path(),
        &["sweep", "s.toml", "--out", "o", "--quiet"],
    ));
    assert!(!o.join("metrics.json").exists() && o.join("trace_1.csv").exists());
    assert_eq!(names(&o), manifest_names(&o));
    // And the sha256 and sizes in the manifest are the files'.
    let m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(o.join("manifest.json")).expect("read"))
            .expect("JSON");
    assert_eq!(m["command"], "sweep");
    for f in m["files"].as_array().expect("files") {
        let bytes = std::fs::read(o.join(f["path"].as_str().expect("path"))).expect("read");
        assert_eq!(f["bytes"].as_u64(), Some(bytes.len() as u64));
        assert_eq!(
            f["sha256"].as_str().map(str::len),
            Some(64),
            "a hex SHA-256"
        );
    }
    let names_beside = names(d.path());
    assert!(
        !names_beside
            .iter()
            .any(|n| n.starts_with(".o.") || n == "o.lock"),
        "{names_beside:?}"
    );
}

#[cfg(unix)]
#[test]
fn planted_links_never_lead_to_a_write_outside_out() {
    use std::os::unix::fs::symlink;
    let d = setup();
    let victim = tempfile::tempdir().expect("victim dir");
    let target = victim.path().join("precious.txt");
    std::fs::write(&target, "keep me\n").expect("write");
    succeeded(&ppsmc(d.path(), &["run", "one.toml", "--out", "o"]));
    let o = d.path().join("o");
    // Links at every name the commands write or used to write, inside the used folder.
    for n in [
        "metrics.json",
        "metrics.json.tmp",
        "trace_ppf.csv",
        "figure.png",
        "figure.svg",
        "runs.csv",
        ".runs.csv.tmp",
        "summary.json",
        "sweep.json",
        "trace_0.csv",
    ] {
        let p = o.join(n);
        let _ = std::fs::remove_file(&p);
        symlink(&target, &p).expect("symlink");
    }
    symlink(victim.path(), o.join("traces")).expect("symlink");
    succeeded(&ppsmc(d.path(), &["run", "one.toml", "--out", "o"]));
    succeeded(&ppsmc(
        d.path(),
        &["sweep", "s.toml", "--out", "o", "--quiet"],
    ));
    // Links beside it: the lock file and the saved chunks' folder are refused.
    symlink(&target, d.path().join("o.lock")).expect("symlink");
    let r = ppsmc(d.path(), &["run", "one.toml", "--out", "o"]);
    assert_eq!(r.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&r.stderr).contains("symbolic link"));
    std::fs::remove_file(d.path().join("o.lock")).expect("rm");
    symlink(victim.path(), d.path().join("o.partial")).expect("symlink");
    let r = ppsmc(d.path(), &["sweep", "s.toml", "--out", "o", "--quiet"]);
    assert_eq!(
        r.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&r.stderr)
    );
    std::fs::remove_file(d.path().join("o.partial")).expect("rm");
    // --out itself a link to the victim's folder: refused.
    symlink(victim.path(), d.path().join("l")).expect("symlink");
    let r = ppsmc(d.path(), &["run", "one.toml", "--out", "l"]);
    assert_eq!(r.status.code(), Some(2));
    assert_eq!(std::fs::read_to_string(&target).expect("read"), "keep me\n");
    assert_eq!(names(victim.path()), vec!["precious.txt".to_string()]);
}

#[test]
fn a_second_process_on_the_same_out_is_refused_naming_the_holder() {
    let d = setup();
    let mut first = bin()
        .args(["sweep", "long.toml", "--out", "o", "--quiet"])
        .current_dir(d.path())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn");
    let lock = d.path().join("o.lock");
    let t0 = Instant::now();
    while std::fs::read_to_string(&lock).map_or(true, |t| t.is_empty()) {
        assert!(t0.elapsed() < Duration::from_secs(30), "no lock file");
        std::thread::sleep(Duration::from_millis(5));
    }
    let t1 = Instant::now();
    let r = ppsmc(d.path(), &["run", "one.toml", "--out", "o"]);
    let refused_in = t1.elapsed();
    let err = String::from_utf8_lossy(&r.stderr);
    let still_running = first.try_wait().expect("try_wait").is_none();
    first.kill().expect("kill");
    let _ = first.wait();
    assert!(still_running, "the first sweep ended too soon for the test");
    assert_eq!(r.status.code(), Some(1), "{err}");
    assert!(err.contains("in use"), "{err}");
    assert!(err.contains(&format!("pid {}", first.id())), "{err}");
    assert!(
        err.contains("ppsmc sweep long.toml --out o --quiet"),
        "{err}"
    );
    assert!(err.contains("on host ") && err.contains(" UTC"), "{err}");
    assert!(refused_in < Duration::from_secs(5), "refused at once");
    assert!(
        !d.path().join("o").exists(),
        "the refused run wrote nothing"
    );
}

#[test]
fn names_options_and_folders_that_would_write_elsewhere_are_refused_first() {
    let d = setup();
    for name in ["..", ".", "a/b", "a\\\\b"] {
        let text = SWEEP.replace("name = \"s\"", &format!("name = \"{name}\""));
        std::fs::write(d.path().join("bad.toml"), text).expect("write");
        let r = ppsmc(d.path(), &["sweep", "bad.toml", "--quiet"]);
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "{name}: {err}");
        assert!(err.contains("name"), "{err}");
        assert!(
            !d.path().join("results").exists(),
            "{name}: nothing written"
        );
    }
    for t in ["0", "5000"] {
        let r = ppsmc(d.path(), &["sweep", "s.toml", "--threads", t, "--out", "x"]);
        assert_eq!(r.status.code(), Some(2), "--threads {t}");
        assert!(String::from_utf8_lossy(&r.stderr).contains("threads"));
    }
    // A folder of other files, or `.`, is never replaced.
    let mine = d.path().join("mine");
    std::fs::create_dir(&mine).expect("mkdir");
    std::fs::write(mine.join("thesis.tex"), "x").expect("write");
    for out in ["mine", ".", "mine/.."] {
        let r = ppsmc(d.path(), &["run", "one.toml", "--out", out]);
        assert_eq!(r.status.code(), Some(2), "--out {out}");
    }
    assert_eq!(names(&mine), vec!["thesis.tex".to_string()]);
    assert!(!d.path().join("x").exists());
}

/// Every file under `dir` with its bytes.
fn contents(dir: &Path) -> Vec<(String, Vec<u8>)> {
    names(dir)
        .into_iter()
        .map(|n| {
            let b = std::fs::read(dir.join(&n)).expect("read");
            (n, b)
        })
        .collect()
}

/// A write that fails half-way (a file size limit: EFBIG once a trace passes 8 KiB)
/// ends with exit 1 and leaves the previous folder as it was, with no temporary beside.
#[cfg(unix)]
#[test]
fn a_write_that_fails_half_way_leaves_the_previous_folder_untouched() {
    let d = setup();
    succeeded(&ppsmc(d.path(), &["run", "two.toml", "--out", "o"]));
    let before = contents(&d.path().join("o"));
    let r = std::process::Command::new("sh")
        .arg("-c")
        .arg("trap '' XFSZ; ulimit -f 16; exec \"$0\" run one.toml --out o")
        .arg(env!("CARGO_BIN_EXE_ppsmc"))
        .current_dir(d.path())
        .output()
        .expect("sh runs");
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(1), "{err}");
    assert!(
        err.contains("File too large") || err.contains("too large"),
        "{err}"
    );
    assert!(
        before == contents(&d.path().join("o")),
        "previous folder changed"
    );
    let beside = names(d.path());
    assert!(
        !beside.iter().any(|n| n.starts_with(".o.") || n == "o.lock"),
        "{beside:?}"
    );
}

/// SIGTERM and SIGINT during a command other than a sweep (`reproduce`, several seconds
/// in a debug build): exit 143 / 130, the previous folder untouched, no temporary folder
/// or lock file left.
#[cfg(unix)]
#[test]
fn a_signal_during_reproduce_leaves_the_previous_folder_and_no_temporary() {
    let d = setup();
    succeeded(&ppsmc(d.path(), &["run", "one.toml", "--out", "o"]));
    let before = contents(&d.path().join("o"));
    for (sig, code) in [("TERM", 143), ("INT", 130)] {
        let child = bin()
            .args(["reproduce", "--out", "o"])
            .current_dir(d.path())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("spawn");
        let t0 = Instant::now();
        while !names(d.path())
            .iter()
            .any(|n| n.starts_with(".o.ppsmc-tmp-"))
        {
            assert!(
                t0.elapsed() < Duration::from_secs(30),
                "no temporary folder"
            );
            std::thread::sleep(Duration::from_millis(5));
        }
        std::thread::sleep(Duration::from_millis(200));
        let st = std::process::Command::new("kill")
            .args([format!("-{sig}"), child.id().to_string()])
            .status()
            .expect("kill");
        assert!(st.success());
        let o = child.wait_with_output().expect("wait");
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(code), "SIG{sig}: {err}");
        assert!(
            before == contents(&d.path().join("o")),
            "SIG{sig}: folder changed"
        );
        let beside = names(d.path());
        assert!(
            !beside.iter().any(|n| n.starts_with(".o.") || n == "o.lock"),
            "SIG{sig}: {beside:?}"
        );
    }
}

/// The default folders of `run` and `reproduce` live side by side under results/: either
/// order works, and neither wipes the other's folder.
#[test]
fn run_and_reproduce_with_default_folders_coexist() {
    let d = tempfile::tempdir().expect("temp dir");
    let r = ppsmc(d.path(), &["run", "paper-second-order"]);
    assert_eq!(
        r.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&r.stderr)
    );
    let r = ppsmc(d.path(), &["reproduce"]);
    assert_eq!(
        r.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&r.stderr)
    );
    let r = ppsmc(d.path(), &["run", "paper-second-order"]);
    assert_eq!(
        r.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&r.stderr)
    );
    for f in [
        "paper/report.md",
        "paper/table1.json",
        "paper-second-order/metrics.json",
    ] {
        assert!(d.path().join("results").join(f).is_file(), "{f}");
    }
}
