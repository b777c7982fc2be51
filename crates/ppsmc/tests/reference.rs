//! `docs/scenario-reference.md` and `docs/scenario.schema.json` are generated from the
//! types that parse scenario files; this test fails when either is out of date.

use std::path::Path;

fn doc(name: &str) -> String {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../docs")
        .join(name);
    std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn the_scenario_reference_is_up_to_date() {
    assert!(
        doc("scenario-reference.md") == ppsmc::reference::scenario_reference(),
        "docs/scenario-reference.md is out of date: run \
         `cargo run -p ppsmc -- schema --markdown > docs/scenario-reference.md`"
    );
    assert!(
        doc("scenario.schema.json") == ppsmc::reference::schema_json(),
        "docs/scenario.schema.json is out of date: run \
         `cargo run -p ppsmc -- schema > docs/scenario.schema.json`"
    );
}

#[test]
fn the_reference_names_every_trace_column_metric_and_key() {
    let r = ppsmc::reference::scenario_reference();
    for col in ppsmc_sim::trace::Trace::CSV_HEADER {
        assert!(r.contains(&format!("| `{col}` |")), "trace column {col}");
    }
    let m: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(
            Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("tests/golden/run/paper-second-order.metrics.json"),
        )
        .unwrap(),
    )
    .unwrap();
    let run = m["controllers"]
        .as_object()
        .unwrap()
        .values()
        .next()
        .unwrap();
    for key in run.as_object().unwrap().keys() {
        if ["label", "x0", "k0", "stop_description"].contains(&key.as_str()) {
            continue;
        }
        assert!(r.contains(&format!("| `{key}` |")), "metric {key}");
    }
    for key in [
        "k0", "k1", "gamma", "eps0", "eps", "rho0", "rho_inf", "lambda", "t_end", "dt", "u_max",
        "delta", "g_min", "tau",
    ] {
        assert!(r.contains(&format!("| `{key}` |")), "key {key}");
    }
}
