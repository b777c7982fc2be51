//! Complete-or-absent result folders: a [`ResultFolder`] transaction.
//!
//! ```no_run
//! # fn main() -> Result<(), ppsmc_engine::Error> {
//! use ppsmc_engine::output::{ResultFolder, write_atomic};
//! let folder = ResultFolder::create("results/x".as_ref(), "run", "ppsmc run x")?;
//! write_atomic(&folder.path().join("metrics.json"), b"{}\n")?;
//! folder.commit(None)?; // manifest.json last, then the swap
//! # Ok(()) }
//! ```
//!
//! [`ResultFolder::create`] takes the lock `NAME.lock` beside the target `NAME`
//! ([`OutLock`]), tidies what a killed process left (below), checks that the target may
//! be replaced (absent, an empty folder, or a ppsmc result folder: one with a
//! `manifest.json` of format [`FOLDER_FORMAT`]) and creates, exclusively and with a
//! random name, the empty folder `.NAME.ppsmc-tmp-XXXXXX` beside it (same parent, so
//! the final rename stays on one file system). Everything is written into
//! [`ResultFolder::path`]; nothing is ever written into the target itself or through a
//! name that exists there, so a link planted in the old folder is never followed.
//!
//! [`ResultFolder::commit`] writes `manifest.json` last (every other file with its size
//! and sha256, the ppsmc version, the command, the scenario or sweep fingerprint), then
//! swaps: (1) the old target, if any, is renamed to `.NAME.ppsmc-old-XXXXXX`; (2) the
//! new folder is renamed to `NAME`; (3) the old one is removed; (4) the paths given to
//! [`ResultFolder::remove_on_commit`] (a sweep's saved chunks) are removed; (5) the lock
//! is released. What each failure point leaves:
//!
//! - an error or interrupt before (1): the old folder untouched, the new one removed
//!   (on drop, or by the binary's signal handler through [`abort_pending`]);
//! - (2) fails: the old folder is renamed back, the new one removed, an error returned;
//! - killed (SIGKILL, power loss) between (1) and (2): `NAME` is missing and
//!   `.NAME.ppsmc-old-*` holds the old folder; the next command on `NAME` renames it back
//!   before anything else (and removes any `.NAME.ppsmc-tmp-*`), under the lock;
//! - (3) or (4) fails or is killed: the new folder is in place; the leftover is removed
//!   by the next command on `NAME`.
//!
//! Other writers (the lead's `merge`, say) use the same three calls: `create` on the
//! `--out` folder, write every file under `path()`, `commit(fingerprint)`.

use super::lock::OutLock;
use super::{json_text, write_atomic};
use crate::error::{Error, Result};
use crate::scenario::ScenarioError;
use serde::{Deserialize, Serialize};
use sha2::{Digest as _, Sha256};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// Format tag of `manifest.json`.
pub const FOLDER_FORMAT: &str = "ppsmc-result-1";
/// The name of the manifest in every result folder.
pub const MANIFEST: &str = "manifest.json";

/// Paths to remove if the process is interrupted (temporary folders, lock files).
static PENDING: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn pending() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    PENDING
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

fn register(p: &Path) {
    pending().push(p.to_path_buf());
}

fn deregister(list: &mut Vec<PathBuf>, p: &Path) {
    list.retain(|q| q != p);
}

/// Removes every temporary folder and lock file of the result folders still open, and
/// keeps the list locked so that no commit can start afterwards: for a signal handler
/// that exits the process right after (a commit in progress finishes its renames
/// first, as it holds the same lock).
pub fn abort_pending() {
    let g = pending();
    for p in g.iter() {
        remove_any(p);
    }
    std::mem::forget(g);
}

/// Removes the file or folder `p` (a link itself, never what it points to); errors are
/// left to the next command on the folder, which tidies leftovers.
fn remove_any(p: &Path) {
    let dir = std::fs::symlink_metadata(p).is_ok_and(|m| m.is_dir());
    let _ = if dir {
        std::fs::remove_dir_all(p)
    } else {
        std::fs::remove_file(p)
    };
}

/// One file of a result folder in `manifest.json`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct FileEntry {
    /// Path relative to the folder, `/`-separated.
    pub path: String,
    /// Size in bytes.
    pub bytes: u64,
    /// SHA-256 of the content, lower-case hex.
    pub sha256: String,
}

/// `manifest.json`: what a complete result folder holds. Deterministic (no time
/// stamps), so a rerun or a resumed sweep gives the same bytes.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct FolderManifest {
    /// [`FOLDER_FORMAT`].
    pub format: String,
    /// The ppsmc version that wrote the folder.
    pub ppsmc_version: String,
    /// The command that wrote it (`run`, `sweep`, ...).
    pub command: String,
    /// The scenario's or sweep's fingerprint, where there is one.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub fingerprint: Option<String>,
    /// Every other file, sorted by path.
    pub files: Vec<FileEntry>,
}

/// A result folder being built (see the module docs).
#[derive(Debug)]
pub struct ResultFolder {
    target: PathBuf,
    tmp: PathBuf,
    command: String,
    remove_after: Vec<PathBuf>,
    lock: Option<OutLock>,
}

/// An input error about `--out`.
fn out_err(message: String) -> Error {
    ScenarioError {
        source_name: "--out".into(),
        key: None,
        line: None,
        message,
    }
    .into()
}

/// `parent/prefix`: the parent folder of `target` and its last component.
fn split(target: &Path) -> Result<(PathBuf, String)> {
    let name = match target.file_name() {
        Some(n)
            if target
                .components()
                .next_back()
                .is_some_and(|c| matches!(c, std::path::Component::Normal(_))) =>
        {
            n.to_string_lossy().into_owned()
        }
        _ => {
            return Err(out_err(format!(
                "`{}` does not name a folder (it ends in `.`, `..` or `/`); give a named \
                 folder such as results/x",
                target.display()
            )));
        }
    };
    let parent = match target.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    Ok((parent, name))
}

/// `NAME` + `suffix` beside the target `parent/NAME` (the lock, a sweep's chunks).
pub fn beside(target: &Path, suffix: &str) -> Result<PathBuf> {
    let (parent, name) = split(target)?;
    Ok(parent.join(format!("{name}{suffix}")))
}

impl ResultFolder {
    /// Locks `target`, tidies leftovers of a killed process, checks that `target` may
    /// be replaced and creates the temporary folder (module docs). `command` (`run`,
    /// `sweep`, ...) is the manifest's; `holder` names this process in the lock file
    /// (the binary gives its command line).
    pub fn create(target: &Path, command: &str, holder: &str) -> Result<Self> {
        let (parent, name) = split(target)?;
        std::fs::create_dir_all(&parent).map_err(|e| Error::io(&parent, e))?;
        let lock_path = parent.join(format!("{name}.lock"));
        let lock = OutLock::acquire(&lock_path, holder)?;
        register(&lock_path);
        let mut me = Self {
            target: target.to_path_buf(),
            tmp: PathBuf::new(),
            command: command.to_string(),
            remove_after: Vec::new(),
            lock: Some(lock),
        };
        recover(&parent, &name, target)?;
        check_replaceable(target)?;
        let tmp = make_dir(&parent, &format!(".{name}.ppsmc-tmp-"))?;
        register(&tmp);
        me.tmp = tmp;
        Ok(me)
    }

    /// The folder to write every result file into.
    pub fn path(&self) -> &Path {
        &self.tmp
    }

    /// The final folder (`--out`).
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Removes `p` (a file or folder) once the commit has swapped the new folder in.
    pub fn remove_on_commit(&mut self, p: PathBuf) {
        self.remove_after.push(p);
    }

    /// Writes `manifest.json` (with `fingerprint`) and swaps the folder in (module
    /// docs); returns the manifest.
    pub fn commit(mut self, fingerprint: Option<&str>) -> Result<FolderManifest> {
        let manifest = FolderManifest {
            format: FOLDER_FORMAT.into(),
            ppsmc_version: env!("CARGO_PKG_VERSION").into(),
            command: self.command.clone(),
            fingerprint: fingerprint.map(str::to_string),
            files: list_files(&self.tmp)?,
        };
        write_atomic(&self.tmp.join(MANIFEST), json_text(&manifest)?.as_bytes())?;
        let (parent, name) = split(&self.target)?;
        let old = {
            let mut list = pending();
            let old = swap_in(&self.tmp, &self.target, &parent, &name)?;
            deregister(&mut list, &self.tmp);
            if let Some(o) = &old {
                list.push(o.clone());
            }
            old
        };
        self.tmp = PathBuf::new();
        if let Some(o) = old {
            let _ = std::fs::remove_dir_all(&o);
            deregister(&mut pending(), &o);
        }
        for p in std::mem::take(&mut self.remove_after) {
            remove_any(&p);
        }
        Ok(manifest)
    }
}

impl Drop for ResultFolder {
    fn drop(&mut self) {
        let mut list = pending();
        if !self.tmp.as_os_str().is_empty() {
            let _ = std::fs::remove_dir_all(&self.tmp);
            deregister(&mut list, &self.tmp);
        }
        if let Some(lock) = self.lock.take() {
            deregister(&mut list, lock.path());
            drop(lock);
        }
    }
}

/// Steps (1) and (2) of the commit: returns the old folder's aside name, if any.
fn swap_in(tmp: &Path, target: &Path, parent: &Path, name: &str) -> Result<Option<PathBuf>> {
    let old = if std::fs::symlink_metadata(target).is_ok() {
        let aside = make_dir(parent, &format!(".{name}.ppsmc-old-"))?;
        // An empty folder is replaced by rename (POSIX).
        std::fs::rename(target, &aside).map_err(|e| Error::io(target, e))?;
        Some(aside)
    } else {
        None
    };
    if let Err(e) = std::fs::rename(tmp, target) {
        if let Some(a) = &old {
            let _ = std::fs::rename(a, target);
        }
        return Err(Error::io(target, e));
    }
    Ok(old)
}

/// An exclusively created, empty folder `parent/prefixXXXXXX` (random), with the
/// umask's permissions like any folder.
fn make_dir(parent: &Path, prefix: &str) -> Result<PathBuf> {
    let mut b = tempfile::Builder::new();
    b.prefix(prefix).rand_bytes(8);
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt as _;
        b.permissions(std::fs::Permissions::from_mode(0o777));
    }
    let d = b.tempdir_in(parent).map_err(|e| Error::io(parent, e))?;
    Ok(d.keep())
}

/// Under the lock: renames back an old folder that a killed commit left aside while the
/// target is missing, and removes every other leftover of `NAME`.
fn recover(parent: &Path, name: &str, target: &Path) -> Result<()> {
    let Ok(entries) = std::fs::read_dir(parent) else {
        return Ok(());
    };
    let (tmp_p, old_p) = (format!(".{name}.ppsmc-tmp-"), format!(".{name}.ppsmc-old-"));
    let mut leftovers: Vec<PathBuf> = Vec::new();
    for e in entries.flatten() {
        let n = e.file_name().to_string_lossy().into_owned();
        let is_ours = |p: &str| n.strip_prefix(p).is_some_and(|r| r.len() == 8);
        if is_ours(&old_p) && std::fs::symlink_metadata(target).is_err() {
            std::fs::rename(e.path(), target).map_err(|err| Error::io(target, err))?;
        } else if is_ours(&tmp_p) || is_ours(&old_p) {
            leftovers.push(e.path());
        }
    }
    for p in leftovers {
        let _ = std::fs::remove_dir_all(&p);
    }
    Ok(())
}

/// The target must be absent, an empty folder, or a ppsmc result folder: a swap
/// replaces the whole folder, so a folder of other files is never given as `--out`.
fn check_replaceable(target: &Path) -> Result<()> {
    let Ok(meta) = std::fs::symlink_metadata(target) else {
        return Ok(());
    };
    if meta.file_type().is_symlink() {
        return Err(out_err(format!(
            "{} is a symbolic link; give the folder itself (results replace the whole \
             folder, and a link is not followed)",
            target.display()
        )));
    }
    if !meta.is_dir() {
        return Err(out_err(format!(
            "{} exists and is not a folder; give a folder (it is created if missing)",
            target.display()
        )));
    }
    let mut entries = std::fs::read_dir(target).map_err(|e| Error::io(target, e))?;
    if entries.next().is_none() || is_result_folder(target) {
        return Ok(());
    }
    Err(out_err(format!(
        "{} is a folder with files and no ppsmc {MANIFEST}; the results replace the \
         whole folder, so give a new or empty folder (or remove this one; a folder \
         written by a ppsmc older than {FOLDER_FORMAT} has no manifest)",
        target.display()
    )))
}

/// Whether `dir` holds a `manifest.json` of [`FOLDER_FORMAT`].
pub fn is_result_folder(dir: &Path) -> bool {
    let p = dir.join(MANIFEST);
    let regular = std::fs::symlink_metadata(&p).is_ok_and(|m| m.is_file());
    regular
        && std::fs::read_to_string(&p)
            .ok()
            .and_then(|t| serde_json::from_str::<FolderManifest>(&t).ok())
            .is_some_and(|m| m.format == FOLDER_FORMAT)
}

/// Every regular file under `dir` (sorted, `/`-separated), with its size and hash.
fn list_files(dir: &Path) -> Result<Vec<FileEntry>> {
    let mut out = Vec::new();
    let mut stack = vec![(dir.to_path_buf(), String::new())];
    while let Some((d, rel)) = stack.pop() {
        for e in std::fs::read_dir(&d).map_err(|e| Error::io(&d, e))? {
            let e = e.map_err(|e| Error::io(&d, e))?;
            let n = e.file_name().to_string_lossy().into_owned();
            let r = if rel.is_empty() {
                n.clone()
            } else {
                format!("{rel}/{n}")
            };
            let ft = e.file_type().map_err(|err| Error::io(e.path(), err))?;
            if ft.is_dir() {
                stack.push((e.path(), r));
            } else if ft.is_file() && r != MANIFEST {
                let (bytes, sha256) = hash_file(&e.path())?;
                out.push(FileEntry {
                    path: r,
                    bytes,
                    sha256,
                });
            }
        }
    }
    out.sort_by(|a, b| a.path.cmp(&b.path));
    Ok(out)
}

/// The size and SHA-256 of the file `p`, read in pieces.
fn hash_file(p: &Path) -> Result<(u64, String)> {
    let mut f = std::fs::File::open(p).map_err(|e| Error::io(p, e))?;
    let mut h = Sha256::new();
    let n = std::io::copy(&mut f, &mut h).map_err(|e| Error::io(p, e))?;
    Ok((n, hex(&h.finalize())))
}

/// SHA-256 of `bytes`, lower-case hex.
pub fn sha256_hex(bytes: &[u8]) -> String {
    hex(&Sha256::digest(bytes))
}

fn hex(digest: &[u8]) -> String {
    use std::fmt::Write as _;
    digest.iter().fold(String::with_capacity(64), |mut s, b| {
        let _ = write!(s, "{b:02x}");
        s
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn a_commit_replaces_the_folder_whole_and_a_drop_leaves_it_untouched() {
        let d = tempfile::tempdir().unwrap();
        let t = d.path().join("out");
        let f = ResultFolder::create(&t, "run", "test").unwrap();
        write_atomic(&f.path().join("a.txt"), b"first\n").unwrap();
        let m = f.commit(Some("fp")).unwrap();
        assert_eq!(m.files.len(), 1);
        assert_eq!(m.files[0].bytes, 6);
        // SHA-256 of "first\n", computed independently (coreutils sha256sum).
        assert_eq!(
            m.files[0].sha256,
            "b640e840b19d378660b32fb51ae18d67dccb4a8596a29e7bd72c1b2ae5928f41"
        );
        assert_eq!(names(&t), ["a.txt", "manifest.json"]);
        // An abandoned second run: the folder is as it was, nothing beside it.
        let g = ResultFolder::create(&t, "run", "test").unwrap();
        write_atomic(&g.path().join("b.txt"), b"second\n").unwrap();
        drop(g);
        assert_eq!(names(&t), ["a.txt", "manifest.json"]);
        assert_eq!(names(d.path()), ["out"]);
        // A committed second run: only its files.
        let h = ResultFolder::create(&t, "run", "test").unwrap();
        write_atomic(&h.path().join("b.txt"), b"second\n").unwrap();
        h.commit(None).unwrap();
        assert_eq!(names(&t), ["b.txt", "manifest.json"]);
        assert_eq!(names(d.path()), ["out"]);
        assert!(is_result_folder(&t));
    }

    #[test]
    fn a_commit_killed_between_its_renames_is_undone_by_the_next_command() {
        let d = tempfile::tempdir().unwrap();
        let t = d.path().join("out");
        let f = ResultFolder::create(&t, "run", "test").unwrap();
        write_atomic(&f.path().join("a.txt"), b"old\n").unwrap();
        f.commit(None).unwrap();
        // What a SIGKILL after step 1 leaves: the old folder aside, the new one built.
        let aside = make_dir(d.path(), ".out.ppsmc-old-").unwrap();
        std::fs::rename(&t, &aside).unwrap();
        let tmp = make_dir(d.path(), ".out.ppsmc-tmp-").unwrap();
        std::fs::write(tmp.join("b.txt"), "new\n").unwrap();
        let g = ResultFolder::create(&t, "run", "test").unwrap();
        assert_eq!(std::fs::read_to_string(t.join("a.txt")).unwrap(), "old\n");
        let mut beside = names(d.path());
        beside.retain(|n| n != "out" && n != "out.lock" && !g.path().ends_with(n));
        assert!(beside.is_empty(), "{beside:?}");
        drop(g);
        assert_eq!(names(d.path()), ["out"]);
    }

    /// As `api::sweep_table` does: the target is an existing empty `TempDir`.
    #[test]
    fn an_empty_folder_is_replaced_and_the_lock_and_temporaries_go() {
        let parent = tempfile::tempdir().unwrap();
        let t = tempfile::tempdir_in(parent.path()).unwrap();
        let f = ResultFolder::create(t.path(), "sweep", "test").unwrap();
        write_atomic(&f.path().join("runs.csv"), b"index\n").unwrap();
        f.commit(None).unwrap();
        assert_eq!(names(t.path()), ["manifest.json", "runs.csv"]);
        let name = t.path().file_name().unwrap().to_string_lossy().into_owned();
        assert_eq!(names(parent.path()), [name]);
        drop(t);
        assert!(names(parent.path()).is_empty());
    }

    #[test]
    fn targets_that_are_not_result_folders_are_refused() {
        let d = tempfile::tempdir().unwrap();
        let mine = d.path().join("mine");
        std::fs::create_dir(&mine).unwrap();
        std::fs::write(mine.join("notes.txt"), "x").unwrap();
        let e = ResultFolder::create(&mine, "run", "test").unwrap_err();
        assert!(e.is_input(), "{e}");
        for bad in [".", "..", "a/.."] {
            assert!(
                ResultFolder::create(Path::new(bad), "run", "t")
                    .unwrap_err()
                    .is_input()
            );
        }
        assert_eq!(names(d.path()), ["mine"]);
        assert_eq!(names(&mine), ["notes.txt"]);
    }
}
