//! `ppsmc list`: the built-in scenarios and the shipped scenario and sweep files, each
//! with its description, so a newcomer sees what can be run.

use ppsmc_engine::scenario::{self, BUILTIN};
use std::fmt::Write as _;
use std::path::Path;

/// The listing for a repository checkout at `root` (the current folder: `""`).
pub fn listing(root: &Path) -> String {
    let mut out = String::from("Built-in scenarios (a name works from any folder):\n");
    for (name, text) in BUILTIN {
        let _ = writeln!(out, "  {name:<30} {}", description(text));
    }
    for (title, dir, cmd) in [
        ("Example scenarios", "scenarios/examples", "ppsmc run"),
        ("Deployed loops", "scenarios/deploy", "ppsmc run"),
        ("Robots (multi-DOF)", "scenarios/robots", "ppsmc run"),
        ("Sweeps", "scenarios/sweeps", "ppsmc sweep"),
        ("Robot sweeps", "scenarios/robots/sweeps", "ppsmc sweep"),
    ] {
        let files = toml_files(&root.join(dir));
        if files.is_empty() {
            continue;
        }
        let _ = writeln!(out, "\n{title} (`{cmd} {dir}/NAME.toml`):");
        for (name, text) in files {
            let _ = writeln!(out, "  {name:<30} {}", description(&text));
        }
    }
    if toml_files(&root.join("scenarios/examples")).is_empty() {
        out.push_str(
            "\n(Run from the repository's folder to list the example scenarios and sweeps in scenarios/.)\n",
        );
    }
    out
}

fn toml_files(dir: &Path) -> Vec<(String, String)> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut v: Vec<(String, String)> = entries
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .filter_map(|p| {
            let name = p.file_stem()?.to_str()?.to_string();
            let text = scenario::read_input_file(&p, &name).ok()?;
            Some((name, text))
        })
        .collect();
    v.sort();
    v
}

/// The `description = "..."` line of a scenario or sweep file (no full parse: a broken
/// file still lists).
fn description(text: &str) -> String {
    text.lines()
        .find_map(|l| {
            let rest = l.trim().strip_prefix("description")?.trim_start();
            let v = rest.strip_prefix('=')?.trim();
            Some(v.trim_matches('"').to_string())
        })
        .unwrap_or_default()
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_repository_listing_names_every_shipped_file() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        let text = super::listing(&root);
        for name in [
            "paper-first-order",
            "paper-second-order-certified",
            "pendulum",
            "cart-pole",
            "c-line",
            "scale-100k",
            "two-link-regulation",
            "quadrotor-attitude",
        ] {
            assert!(text.contains(name), "{name} missing:\n{text}");
        }
        assert!(text.contains("Fig. 2 / Table I"), "{text}");
    }
}
