//! Helpers shared by the CLI's integration tests.
#![allow(dead_code, unused_macros)]

use ppsmc::scenario::Scenario;
use std::process::Command;

/// The `ppsmc` binary under test.
pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_ppsmc"))
}

/// TOML text of the paper's second-order plant, PPF and disturbance (no controller),
/// as a literal: `paper_second_order!("name", "t_end")`.
macro_rules! paper_second_order {
    ($name:literal, $t_end:literal) => {
        concat!(
            "name = \"",
            $name,
            "\"\ninitial = [[2.0, -0.3]]\n\n[plant]\nkind = \"oscillator\"\nwn = 2.0\nzeta = 0.15\n\n",
            "[disturbance]\nkind = \"sine\"\namplitude = 0.25\nomega = 10.0\n\n",
            "[ppf]\nrho0 = 2.5\nrho_inf = 0.35\nlambda = 1.4\n\n",
            "[sim]\nt_end = ",
            $t_end,
            "\ndt = 0.001\n"
        )
    };
}

/// The paper's as-written PPF-aware controller `ppf` as TOML, a literal.
macro_rules! paper_ppf_controller {
    () => {
        concat!(
            "\n[controllers.ppf]\nlaw = \"ppf_as_written\"\nc = 0.8\nu_max = 6.097\n",
            "sign = { kind = \"smooth\", delta = 0.01 }\n",
            "gain = { k0 = 0.8, k1 = 1.6, gamma = 0.7, eps0 = 0.3, eps = 0.01, inner = { kind = \"gaussian\", lambda = 0.9 } }\n"
        )
    };
}

/// Asserts that a command exited 0, showing its stderr otherwise.
pub fn succeeded(o: &std::process::Output) {
    exited(o, 0);
}

/// Asserts that a command exited with `code`, showing its stderr otherwise.
pub fn exited(o: &std::process::Output, code: i32) {
    assert_eq!(
        o.status.code(),
        Some(code),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// The paper's second-order plant, PPF and disturbance with the given controllers.
pub fn second_order(controllers: &str, t_end: f64) -> Scenario {
    let text = format!(
        concat!(
            paper_second_order!("test-second-order", "{t_end}"),
            "{controllers}\n"
        ),
        t_end = t_end,
        controllers = controllers
    );
    Scenario::from_text(&text, "test").unwrap_or_else(|e| panic!("{e}"))
}

/// The paper's first-order plant and PPF from x0 = 3 with the given controllers.
pub fn first_order(controllers: &str, t_end: f64) -> Scenario {
    let text = format!(
        r#"
name = "test-first-order"
initial = [[3.0]]
[plant]
kind = "integrator"
[disturbance]
kind = "sine"
amplitude = 0.25
omega = 10.0
[ppf]
rho0 = 4.0
rho_inf = 0.05
lambda = 4.0
[sim]
t_end = {t_end}
dt = 0.001
{controllers}
"#
    );
    Scenario::from_text(&text, "test").unwrap_or_else(|e| panic!("{e}"))
}

/// A barrier controller `b` with the given gains as TOML.
pub fn barrier(k0: f64, k1: f64, lambda: f64, u_max: f64) -> String {
    format!(
        r#"[controllers.b]
law = "ppf_barrier"
c = 3.0
u_max = {u_max}
sign = {{ kind = "smooth", delta = 0.01 }}
gain = {{ k0 = {k0}, k1 = {k1}, gamma = 0.7, eps0 = 0.3, eps = 0.01, inner = {{ kind = "gaussian", lambda = {lambda} }} }}
"#
    )
}
