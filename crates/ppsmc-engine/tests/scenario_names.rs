//! Built-in scenario names: "did you mean" hints, and the warning case of a shipped file
//! edited after the build.

use ppsmc_engine::scenario::{self, BUILTIN};

fn names() -> impl Iterator<Item = &'static str> {
    BUILTIN.iter().map(|(n, _)| *n)
}

#[test]
fn misspelled_builtin_names_get_the_closest_name() {
    for (typo, want) in [
        ("paper-second-ordr", "paper-second-order"),
        ("paper-first", "paper-first-order"),
        (
            "papr-second-order-certified",
            "paper-second-order-certified",
        ),
        ("scenarios/paper-second-order.tml", "paper-second-order"),
    ] {
        assert_eq!(scenario::did_you_mean(typo, names()), Some(want), "{typo}");
    }
    assert_eq!(scenario::did_you_mean("pendulum.toml", names()), None);
    let Err(e) = scenario::read_text("paper-secnd-order") else {
        panic!("a misspelled name loads");
    };
    assert!(
        e.message.contains("did you mean `paper-second-order`?"),
        "{e}"
    );
}

#[test]
fn an_edited_shipped_file_is_reported_and_an_unedited_one_is_not() {
    let dir = tempfile::tempdir().unwrap();
    let scn = dir.path().join("scenarios");
    std::fs::create_dir(&scn).unwrap();
    let name = "paper-second-order";
    let text = scenario::builtin(name).unwrap();
    assert_eq!(
        scenario::builtin_shadow_in(dir.path(), name),
        None,
        "no file"
    );
    std::fs::write(scn.join(format!("{name}.toml")), text).unwrap();
    assert_eq!(
        scenario::builtin_shadow_in(dir.path(), name),
        None,
        "same text"
    );
    std::fs::write(
        scn.join(format!("{name}.toml")),
        text.replace("c = 0.8", "c = 3.1"),
    )
    .unwrap();
    assert_eq!(
        scenario::builtin_shadow_in(dir.path(), name),
        Some(scn.join(format!("{name}.toml")))
    );
    assert_eq!(
        scenario::builtin_shadow_in(dir.path(), "not-built-in"),
        None
    );
}

#[test]
fn the_compiled_in_copies_are_the_shipped_files() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    for (name, text) in BUILTIN {
        let file = std::fs::read_to_string(root.join(format!("scenarios/{name}.toml"))).unwrap();
        assert_eq!(&file, text, "{name}");
    }
}

#[test]
fn only_regular_files_of_bounded_size_are_read() {
    let dir = tempfile::tempdir().unwrap();
    let big = dir.path().join("big.toml");
    std::fs::write(&big, vec![b'#'; (scenario::MAX_INPUT_BYTES + 1) as usize]).unwrap();
    for (path, want) in [
        (big.to_str().unwrap().to_string(), "larger than"),
        (
            dir.path().to_str().unwrap().to_string(),
            "not a regular file",
        ),
        ("/dev/zero".to_string(), "not a regular file"),
    ] {
        let Err(e) = scenario::read_text(&path) else {
            panic!("{path} was read");
        };
        assert!(e.message.contains(want), "{path}: {e}");
    }
}

#[cfg(unix)]
#[test]
fn atomic_writes_leave_no_temporary_and_respect_the_umask() {
    use std::os::unix::fs::PermissionsExt as _;
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("out.json");
    ppsmc_engine::output::write_atomic(&p, b"{}\n").unwrap();
    ppsmc_engine::output::write_atomic(&p, b"[]\n").unwrap();
    assert_eq!(std::fs::read(&p).unwrap(), b"[]\n");
    let files: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
    assert_eq!(files.len(), 1, "no temporary left behind");
    // The same mode as a file written the ordinary way (0o666 less the umask).
    let plain = dir.path().join("plain");
    std::fs::write(&plain, b"").unwrap();
    let mode = |p: &std::path::Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
    assert_eq!(mode(&p), mode(&plain));
}
