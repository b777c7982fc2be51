//! `ppsmc merge` checks content: the corruption matrix of a 3-shard `c-line` sweep
//! (each corruption refused with exit 2, naming what is wrong) and the harmless
//! variations (row order, CRLF, final newline) merged byte-identically.

mod common;

use common::bin;
use std::path::{Path, PathBuf};
use std::process::Output;
use std::sync::OnceLock;

const SWEEP: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../scenarios/sweeps/c-line.toml"
);

/// The three shards of c-line (seed 1), shard 1 of the same sweep with seed 2, and
/// the merge of the three, made once.
struct Shards {
    _dir: tempfile::TempDir,
    root: PathBuf,
    merged: PathBuf,
}

fn run_ok(args: &[&std::ffi::OsStr]) {
    let o = bin().args(args).output().expect("runs");
    common::succeeded(&o);
}

fn shards() -> &'static Shards {
    static S: OnceLock<Shards> = OnceLock::new();
    S.get_or_init(|| {
        let dir = tempfile::tempdir().expect("temp dir");
        let root = dir.path().to_path_buf();
        for k in 0..3 {
            let out = root.join(format!("s{k}"));
            run_ok(&[
                "sweep".as_ref(),
                SWEEP.as_ref(),
                "--shard".as_ref(),
                format!("{k}/3").as_ref(),
                "--out".as_ref(),
                out.as_os_str(),
                "--quiet".as_ref(),
            ]);
        }
        let text = std::fs::read_to_string(SWEEP).expect("sweep file");
        let seed2 = root.join("sweeps").join("c-line-seed2.toml");
        std::fs::create_dir_all(seed2.parent().expect("parent")).expect("dir");
        let base = Path::new(SWEEP)
            .parent()
            .expect("dir")
            .join("../paper-second-order.toml");
        let edited = text.replace("seed = 1", "seed = 2").replace(
            "base = \"../paper-second-order.toml\"",
            &format!("base = {:?}", base.display().to_string()),
        );
        std::fs::write(&seed2, edited).expect("write");
        let out = root.join("seed2-s1");
        run_ok(&[
            "sweep".as_ref(),
            seed2.as_os_str(),
            "--shard".as_ref(),
            "1/3".as_ref(),
            "--out".as_ref(),
            out.as_os_str(),
            "--quiet".as_ref(),
        ]);
        let merged = root.join("merged");
        let o = merge_dirs(&root, &merged, &[]);
        common::succeeded(&o);
        Shards {
            _dir: dir,
            root,
            merged,
        }
    })
}

fn merge_dirs(root: &Path, out: &Path, extra: &[&str]) -> Output {
    bin()
        .arg("merge")
        .args((0..3).map(|k| root.join(format!("s{k}"))))
        .arg("--out")
        .arg(out)
        .args(extra)
        .output()
        .expect("runs")
}

/// A fresh copy of the three shards in a new temp folder.
fn copy() -> (tempfile::TempDir, PathBuf) {
    let s = shards();
    let dir = tempfile::tempdir().expect("temp dir");
    for k in 0..3 {
        let from = s.root.join(format!("s{k}"));
        let to = dir.path().join(format!("s{k}"));
        std::fs::create_dir_all(&to).expect("dir");
        for e in std::fs::read_dir(&from).expect("read") {
            let e = e.expect("entry");
            std::fs::copy(e.path(), to.join(e.file_name())).expect("copy");
        }
    }
    let root = dir.path().to_path_buf();
    (dir, root)
}

/// Applies `edit` to the text of `file` in shard `k`.
fn edit(root: &Path, k: usize, file: &str, edit: impl Fn(&str) -> String) {
    let p = root.join(format!("s{k}")).join(file);
    let t = std::fs::read_to_string(&p).expect("read");
    let new = edit(&t);
    assert_ne!(new, t, "the corruption changed nothing in {}", p.display());
    std::fs::write(&p, new).expect("write");
}

/// Sets column `col` of data row `row` (0-based, after the header) with `f(old)`.
fn cell(text: &str, row: usize, col: &str, f: impl Fn(&str) -> String) -> String {
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let head: Vec<&str> = lines[0].split(',').collect();
    let c = head.iter().position(|h| *h == col).expect("column");
    let mut cells: Vec<String> = lines[row + 1].split(',').map(String::from).collect();
    cells[c] = f(&cells[c]);
    lines[row + 1] = cells.join(",");
    lines.join("\n") + "\n"
}

/// The first digit 1-8 of a cell changed to the next digit.
fn flip(s: &str) -> String {
    let i = s
        .char_indices()
        .skip(1)
        .find(|(_, c)| ('1'..='8').contains(c))
        .map(|(i, _)| i)
        .expect("a digit");
    let d = s.as_bytes()[i] + 1;
    format!("{}{}{}", &s[..i], d as char, &s[i + 1..])
}

/// A number's text with a digit flipped, written as ppsmc writes a number (the shortest
/// text that reads back to it), so that only the hash or a re-simulation can tell.
fn flip_number(s: &str) -> String {
    format!("{}", flip(s).parse::<f64>().expect("a number"))
}

type Corruption = (&'static str, fn(&Path), &'static str);

/// A harmless change of a runs.csv text.
type Variation = fn(&str) -> String;

fn swapped_seed2(root: &Path) {
    let s = shards();
    for f in ["runs.csv", "sweep.json", "shard.json"] {
        std::fs::copy(s.root.join("seed2-s1").join(f), root.join("s1").join(f)).expect("copy");
    }
}

fn seed2_rows_only(root: &Path) {
    let s = shards();
    let f = "runs.csv";
    std::fs::copy(s.root.join("seed2-s1").join(f), root.join("s1").join(f)).expect("copy");
}

fn swap_ju_iae(text: &str) -> String {
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let head: Vec<&str> = lines[0].split(',').collect();
    let (a, b) = (
        head.iter().position(|h| *h == "J_u").expect("J_u"),
        head.iter().position(|h| *h == "IAE").expect("IAE"),
    );
    for l in lines.iter_mut().skip(1) {
        let mut c: Vec<&str> = l.split(',').collect();
        c.swap(a, b);
        *l = c.join(",");
    }
    lines.join("\n") + "\n"
}

const MATRIX: &[Corruption] = &[
    (
        "shard of the same sweep with seed 2",
        swapped_seed2,
        "fingerprint",
    ),
    (
        "rows of the seed-2 sweep under seed 1",
        seed2_rows_only,
        "column seed",
    ),
    (
        "flipped digit in J_u",
        |r| edit(r, 0, "runs.csv", |t| cell(t, 2, "J_u", flip_number)),
        "SHA-256",
    ),
    (
        "flipped digit in J_viol",
        |r| edit(r, 0, "runs.csv", |t| cell(t, 0, "J_viol", flip)),
        "SHA-256",
    ),
    (
        "flipped digit in seed",
        |r| edit(r, 1, "runs.csv", |t| cell(t, 3, "seed", flip)),
        "column seed",
    ),
    (
        "flipped digit in d_phase",
        |r| edit(r, 2, "runs.csv", |t| cell(t, 4, "d_phase", flip)),
        "column d_phase",
    ),
    (
        "flipped digit in e1_0",
        |r| edit(r, 0, "runs.csv", |t| cell(t, 5, "e1_0", |_| "2.1".into())),
        "column e1_0",
    ),
    (
        "J_viol set to 0",
        |r| edit(r, 0, "runs.csv", |t| cell(t, 0, "J_viol", |_| "0.0".into())),
        "J_viol, violation_intervals",
    ),
    (
        "negative J_peak",
        |r| {
            edit(r, 1, "runs.csv", |t| {
                cell(t, 1, "J_peak", |v| format!("-{v}"))
            })
        },
        "column J_peak",
    ),
    (
        "stop horizon -> envelope_left",
        |r| {
            edit(r, 2, "runs.csv", |t| {
                cell(t, 6, "stop", |_| "envelope_left".into())
            })
        },
        "stop, stop_t",
    ),
    (
        "J_u and IAE swapped under the header",
        |r| edit(r, 1, "runs.csv", swap_ju_iae),
        "SHA-256",
    ),
    (
        "emptied metric cell",
        |r| edit(r, 0, "runs.csv", |t| cell(t, 7, "IAE", |_| String::new())),
        "column IAE: empty",
    ),
    (
        "emptied metric cells",
        |r| {
            edit(r, 2, "runs.csv", |t| {
                let t = cell(t, 0, "J_u", |_| String::new());
                cell(&t, 0, "J_peak", |_| String::new())
            });
        },
        "empty",
    ),
    (
        "an axis value edited in every sweep.json",
        |r| {
            for k in 0..3 {
                edit(r, k, "sweep.json", |t| t.replacen("0.5,", "0.6,", 1));
            }
        },
        "fingerprint",
    ),
    (
        "the fingerprint edited",
        |r| edit(r, 1, "sweep.json", flip_fingerprint),
        "fingerprint",
    ),
    (
        "shard.json missing",
        |r| std::fs::remove_file(r.join("s2").join("shard.json")).expect("rm"),
        "shard.json",
    ),
    (
        "a row duplicated over another",
        |r| {
            edit(r, 0, "runs.csv", |t| {
                let mut l: Vec<&str> = t.lines().collect();
                l[2] = l[1];
                l.join("\n") + "\n"
            });
        },
        "run",
    ),
];

fn flip_fingerprint(t: &str) -> String {
    let i = t.find("\"fingerprint\": \"").expect("field") + 16;
    let c = if &t[i..i + 1] == "0" { "1" } else { "0" };
    format!("{}{c}{}", &t[..i], &t[i + 1..])
}

#[test]
fn every_corruption_of_the_matrix_is_refused_with_exit_2() {
    let mut failures = Vec::new();
    for (name, corrupt, says) in MATRIX {
        let (_d, root) = copy();
        corrupt(&root);
        let o = merge_dirs(&root, &root.join("out"), &[]);
        let err = String::from_utf8_lossy(&o.stderr);
        if o.status.code() != Some(2) || !err.contains(says) {
            failures.push(format!("{name}: exit {:?}, stderr: {err}", o.status.code()));
        }
        assert!(!root.join("out").join("summary.json").exists() || o.status.code() == Some(0));
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn harmless_variations_merge_byte_identically() {
    let s = shards();
    let variations: [(&str, Variation); 3] = [
        ("rows reversed", |t| {
            let mut l: Vec<&str> = t.lines().collect();
            l[1..].reverse();
            l.join("\n") + "\n"
        }),
        ("CRLF line ends", |t| t.replace('\n', "\r\n")),
        ("no final newline", |t| t.trim_end().to_string()),
    ];
    for (name, v) in variations {
        let (_d, root) = copy();
        for k in 0..3 {
            edit(&root, k, "runs.csv", v);
        }
        let out = root.join("out");
        let o = merge_dirs(&root, &out, &[]);
        assert_eq!(
            o.status.code(),
            Some(0),
            "{name}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        for f in ["runs.csv", "summary.json", "sweep.json", "shard.json"] {
            assert_eq!(
                std::fs::read(out.join(f)).ok(),
                std::fs::read(s.merged.join(f)).ok(),
                "{name}: {f} differs"
            );
        }
    }
}

#[test]
fn an_edit_that_keeps_the_hash_is_caught_only_by_re_simulation() {
    // A J_u edited together with the rows hash of shard.json: every row check passes
    // (no relation ties J_u to the other cells), re-simulating the run finds it.
    let (_d, root) = copy();
    edit(&root, 0, "runs.csv", |t| cell(t, 2, "J_u", flip_number));
    let csv = std::fs::read_to_string(root.join("s0").join("runs.csv")).expect("read");
    let rows: Vec<&str> = csv.lines().collect();
    let sha = sha256_hex(&(rows.join("\n") + "\n"));
    edit(&root, 0, "shard.json", |t| {
        let i = t.find("\"rows_sha256\": \"").expect("field") + 16;
        format!("{}{sha}{}", &t[..i], &t[i + 64..])
    });
    let o = merge_dirs(&root, &root.join("a"), &["--verify", "0"]);
    common::succeeded(&o);
    let o = merge_dirs(&root, &root.join("b"), &["--verify", "160"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("run 6: re-simulated (--verify), column J_u"),
        "{err}"
    );
}

/// SHA-256 through the binary's own dependency is not reachable from a test; `sha256sum`.
fn sha256_hex(text: &str) -> String {
    use std::io::Write;
    let mut child = std::process::Command::new("sha256sum")
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .expect("sha256sum");
    child
        .stdin
        .take()
        .expect("stdin")
        .write_all(text.as_bytes())
        .expect("write");
    let out = child.wait_with_output().expect("sha256sum");
    String::from_utf8_lossy(&out.stdout)[..64].to_string()
}

#[test]
fn traces_come_only_from_the_shard_that_owns_the_run() {
    let dir = tempfile::tempdir().expect("temp dir");
    let f = dir.path().join("t.toml");
    std::fs::write(
        &f,
        "base = \"paper-second-order\"\ncontroller = \"ppf\"\ntraces = [1]\n\
         [grid]\n\"sim.t_end\" = [0.05, 0.1]\n",
    )
    .expect("write");
    for k in 0..2 {
        run_ok(&[
            "sweep".as_ref(),
            f.as_os_str(),
            "--shard".as_ref(),
            format!("{k}/2").as_ref(),
            "--out".as_ref(),
            dir.path().join(format!("s{k}")).as_os_str(),
            "--quiet".as_ref(),
        ]);
    }
    let owner = std::fs::read(dir.path().join("s1/trace_1.csv")).expect("trace of run 1");
    // A stale trace_1.csv in shard 0 (which does not own run 1) is not taken.
    std::fs::write(dir.path().join("s0/trace_1.csv"), "stale\n").expect("write");
    let out = dir.path().join("m");
    let o = bin()
        .arg("merge")
        .args([dir.path().join("s0"), dir.path().join("s1")])
        .arg("--out")
        .arg(&out)
        .output()
        .expect("runs");
    common::succeeded(&o);
    assert_eq!(std::fs::read(out.join("trace_1.csv")).ok(), Some(owner));
}
