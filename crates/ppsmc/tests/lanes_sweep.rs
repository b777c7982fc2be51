//! `ppsmc sweep` with its runs stepped in lanes against the same sweep with the lanes
//! forced off (`PPSMC_ISA=scalar`) and on every other instruction-set path this CPU
//! runs: byte-identical `runs.csv`, `summary.json` and traces, for the as-written law
//! (sine and constant disturbances, a grid over c and lambda) and for the barrier law
//! with runs that leave the envelope; and a bad `PPSMC_ISA` is an input error (exit 2)
//! naming the variable.

#[macro_use]
mod common;
use common::bin;

use std::path::Path;

const BASE: &str = concat!(paper_second_order!("short", "0.6"), paper_ppf_controller!());

const BARRIER: &str = "\n[controllers.barrier]\nlaw = \"ppf_barrier\"\nc = 0.8\nu_max = 6.097\n\
    sign = { kind = \"smooth\", delta = 0.01 }\n\
    gain = { k0 = 0.8, k1 = 1.6, gamma = 0.7, eps0 = 0.3, eps = 0.01, inner = { kind = \"gaussian\", lambda = 0.9 } }\n";

const SWEEPS: [&str; 3] = [
    r#"name = "a"
base = "base.toml"
controller = "ppf"
traces = [3]
[grid]
"controllers.ppf.c" = [0.8, 3.0]
"ppf.lambda" = { linspace = [1.0, 2.0, 3] }
[monte_carlo]
runs = 13
seed = 11
disturbance = { kind = "sine", omega = [5.0, 20.0] }
initial = { e1 = { envelope = 0.95 }, e2 = [-1.0, 1.0] }
"#,
    r#"name = "b"
base = "constant.toml"
controller = "ppf"
[grid]
"disturbance.value" = [-0.3, 0.1, 0.2]
[monte_carlo]
runs = 9
seed = 3
initial = { e1 = { envelope = 0.9 }, e2 = [-0.5, 0.5] }
"#,
    r#"name = "c"
base = "base.toml"
controller = "barrier"
traces = [1]
[monte_carlo]
runs = 40
seed = 5
disturbance = { kind = "sine", amplitude = [0.0, 3.0], omega = [1.0, 30.0] }
initial = { e1 = { envelope = 0.99 }, e2 = [-3.0, 3.0] }
"#,
];

fn run(dir: &Path, sweep: &str, out: &str, isa: &str) -> std::process::Output {
    bin()
        .arg("sweep")
        .arg(dir.join(sweep))
        .arg("--out")
        .arg(dir.join(out))
        .env("PPSMC_ISA", isa)
        .output()
        .expect("runs")
}

#[test]
fn lanes_and_the_scalar_loop_write_the_same_bytes() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("base.toml"), format!("{BASE}{BARRIER}")).unwrap();
    let constant = BASE.replace(
        "kind = \"sine\"\namplitude = 0.25\nomega = 10.0",
        "kind = \"constant\"\nvalue = 0.2",
    );
    assert_ne!(constant, BASE);
    std::fs::write(dir.path().join("constant.toml"), constant).unwrap();
    let mut early = 0;
    for (k, text) in SWEEPS.iter().enumerate() {
        let name = format!("s{k}.toml");
        std::fs::write(dir.path().join(&name), text).unwrap();
        let want = run(dir.path(), &name, &format!("{k}-scalar"), "scalar");
        assert!(
            want.status.success(),
            "{}",
            String::from_utf8_lossy(&want.stderr)
        );
        let base = dir.path().join(format!("{k}-scalar"));
        let csv = std::fs::read_to_string(base.join("runs.csv")).unwrap();
        early += csv.matches("envelope_left").count();
        let mut paths = 0;
        for isa in ["", "sse2", "avx2", "avx512"] {
            let out = format!("{k}-{isa}");
            let o = run(dir.path(), &name, &out, isa);
            if !o.status.success() {
                // An instruction set this CPU lacks: refused, naming it.
                let err = String::from_utf8_lossy(&o.stderr);
                assert!(err.contains("does not support"), "{isa}: {err}");
                assert_eq!(o.status.code(), Some(2));
                continue;
            }
            paths += 1;
            let got = dir.path().join(&out);
            for f in std::fs::read_dir(&base).unwrap() {
                let f = f.unwrap().file_name();
                let f = f.to_string_lossy();
                if f == "manifest.json" || !(f.ends_with(".csv") || f.ends_with(".json")) {
                    continue;
                }
                let (a, b) = (
                    std::fs::read(base.join(&*f)).unwrap(),
                    std::fs::read(got.join(&*f)),
                );
                assert!(
                    b.as_ref().is_ok_and(|b| *b == a),
                    "sweep {k} {isa:?}: {f} differs"
                );
            }
        }
        assert!(paths >= 2, "the default and sse2 paths run everywhere");
    }
    assert!(early > 0, "some barrier runs leave the envelope");
}

#[test]
fn an_unknown_isa_is_an_input_error() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("base.toml"), BASE).unwrap();
    std::fs::write(dir.path().join("s.toml"), SWEEPS[0]).unwrap();
    let o = run(dir.path(), "s.toml", "x", "avx9");
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("PPSMC_ISA") && err.contains("avx9"), "{err}");
}
