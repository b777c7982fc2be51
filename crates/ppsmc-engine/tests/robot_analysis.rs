//! The robot check, tune and falsify (docs/robots.md, "Checking, tuning and falsifying
//! a robot").

use ppsmc_engine::robot::{self, RobotCheck, check_robot};

fn path(name: &str) -> String {
    format!(
        "{}/../../scenarios/robots/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    )
}

fn show(chk: &RobotCheck) {
    for c in chk.conditions() {
        eprintln!(
            "{:?} {} {:?} {:?} {:?} {:?} x0={:?}",
            c.controller,
            c.name(),
            c.holds,
            c.lhs,
            c.rhs,
            c.margin,
            c.x0
        );
    }
    for c in &chk.controllers {
        eprintln!("{} {:?}", c.key, c.delta);
        for j in &c.joints {
            eprintln!("  {} D={} v={} {:?}", j.joint, j.delta_bound, j.v, j.certs);
        }
    }
    for m in &chk.measured {
        eprintln!("{m:?}");
    }
}

#[test]
fn explore() {
    for n in [
        "two-link-regulation",
        "two-link-payload",
        "two-link-tracking",
    ] {
        let scn = robot::load(&path(n)).unwrap();
        let chk = check_robot(&scn).unwrap();
        eprintln!("==== {n} exit {}", chk.exit_code());
        show(&chk);
    }
}
