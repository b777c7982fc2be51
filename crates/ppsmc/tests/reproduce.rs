//! `ppsmc reproduce` end to end: every file, the JSON layout, and the key figures.

use std::process::Command;

#[test]
fn reproduce_writes_every_file_and_reports_the_papers_failures() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("res");
    let status = Command::new(env!("CARGO_BIN_EXE_ppsmc"))
        .args(["reproduce", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        status.status.success(),
        "{}",
        String::from_utf8_lossy(&status.stderr)
    );
    for f in [
        "table1.md",
        "table1.json",
        "report.md",
        "fig1_first_order.png",
        "fig1_first_order.svg",
        "fig2_second_order.png",
        "fig2_second_order.svg",
        "traces/fig1_x0_3.csv",
        "traces/table1_non_ppf.csv",
        "traces/table1_ppf_as_written.csv",
        "traces/table1_ppf_xi_clamped.csv",
        "traces/table1_certified.csv",
    ] {
        let p = out.join(f);
        let len = std::fs::metadata(&p).map(|m| m.len()).unwrap_or(0);
        assert!(len > 100, "{f} missing or tiny ({len} bytes)");
    }
    // No temporary files are left behind.
    let leftovers: Vec<_> = walk(&out)
        .into_iter()
        .filter(|p| p.to_string_lossy().ends_with(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");

    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("table1.json")).unwrap()).unwrap();
    assert_eq!(json["paper"]["u_max"], 6.097);
    assert_eq!(json["paper"]["non_ppf"]["J_u"], 35.947);
    assert_eq!(json["paper"]["ppf"]["J_viol"], 0.0);
    let readings = json["readings"].as_array().unwrap();
    let names: Vec<&str> = readings
        .iter()
        .map(|r| r["name"].as_str().unwrap())
        .collect();
    for n in ["as_written", "xi_clamped", "certified"] {
        assert!(names.contains(&n), "reading {n} missing: {names:?}");
    }
    for r in readings {
        assert!(r["description"].as_str().unwrap().len() > 20);
        for side in ["non_ppf", "ppf"] {
            for k in ["J_u", "J_peak", "J_viol", "IAE", "ISE", "peak_u"] {
                let v = r[side][k].as_f64();
                assert!(
                    v.is_some_and(f64::is_finite),
                    "{} {side} {k}: {:?}",
                    r["name"],
                    r[side][k]
                );
            }
            assert!(r[side]["violation_intervals"].is_array());
        }
    }
    let get = |name: &str| readings.iter().find(|r| r["name"] == name).unwrap();
    let aw = get("as_written");
    // The non-PPF baseline's peak command is the paper's matched peak, 6.097.
    let pu = aw["non_ppf"]["peak_u"].as_f64().unwrap();
    assert!((pu - 6.097).abs() < 5e-4, "non-PPF peak |u| = {pu}");
    // The as-written PPF law leaves the envelope (docs/paper-notes.md#claim-6).
    let iv = aw["ppf"]["violation_intervals"].as_array().unwrap();
    assert!(!iv.is_empty(), "as-written PPF run shows no violation");
    assert!(aw["ppf"]["J_viol"].as_f64().unwrap() > 0.01);
    // The clamped reading reproduces the paper's PPF column shape.
    let xc = get("xi_clamped");
    assert_eq!(xc["ppf"]["J_viol"].as_f64().unwrap(), 0.0);
    assert!(xc["ppf"]["J_peak"].as_f64().unwrap() <= 0.999 + 1e-9);
    // The certified design holds the envelope on the physical state within the limit.
    let c = get("certified");
    assert_eq!(c["ppf"]["J_viol"].as_f64().unwrap(), 0.0);
    assert!(c["ppf"]["J_peak"].as_f64().unwrap() < 1.0);
    assert!(c["ppf"]["peak_u"].as_f64().unwrap() <= 6.097 + 1e-12);

    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert_eq!(
        report.matches("**The paper's claim fails**").count(),
        5,
        "{report}"
    );
    assert!(!report.contains(concat!("PAPER", "-NOTES")), "{report}");
    assert!(report.contains("x0 = 4 not simulated"));
    assert!(report.contains("x0 = 4.5 not simulated"));
    let csv = std::fs::read_to_string(out.join("traces/table1_non_ppf.csv")).unwrap();
    assert_eq!(csv.lines().count(), 10_002, "header + 10001 rows");
    assert!(!csv.contains("NaN") && !csv.contains("inf"));
}

fn walk(dir: &std::path::Path) -> Vec<std::path::PathBuf> {
    let mut v = Vec::new();
    if let Ok(rd) = std::fs::read_dir(dir) {
        for e in rd.flatten() {
            let p = e.path();
            if p.is_dir() {
                v.extend(walk(&p));
            } else {
                v.push(p);
            }
        }
    }
    v
}
