//! The lock on an output folder: an advisory lock (`flock`, through `fs4`) on the file
//! `NAME.lock` beside the folder `NAME`. The operating system drops the lock when its
//! process ends in any way (a crash or SIGKILL included), so a dead holder never wedges
//! the folder; the file itself holds a line naming the holder (pid, host, command,
//! start time) for the message a second process gets, and is removed on release.

use crate::error::{Error, Result};
use std::fs::File;
use std::io::{Read as _, Seek as _, Write as _};
use std::path::{Path, PathBuf};

/// A held lock on an output folder; released (and its file removed) when dropped.
#[derive(Debug)]
pub struct OutLock {
    path: PathBuf,
    file: File,
}

/// Opens `path` for the lock, never following a symbolic link planted there.
fn open_lock_file(path: &Path) -> std::io::Result<File> {
    let mut o = std::fs::OpenOptions::new();
    o.read(true).write(true).create(true).truncate(false);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt as _;
        o.custom_flags(libc::O_NOFOLLOW | libc::O_CLOEXEC);
    }
    o.open(path)
}

/// Whether the open `file` is still the one at `path` (not unlinked or replaced by a
/// releasing holder between our open and our lock).
fn same_file(file: &File, path: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt as _;
        match (file.metadata(), std::fs::symlink_metadata(path)) {
            (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
            _ => false,
        }
    }
    #[cfg(not(unix))]
    {
        let _ = (file, path);
        true
    }
}

impl OutLock {
    /// Takes the lock file `path` at once, or fails naming the holder: a busy folder is
    /// a failure (exit 1), not an input error, since the same command succeeds once the
    /// holder is done. `command` is what the holder line says this process is doing.
    pub fn acquire(path: &Path, command: &str) -> Result<Self> {
        for _ in 0..16 {
            let file = open_lock_file(path).map_err(|e| lock_open_error(path, e))?;
            match fs4::FileExt::try_lock(&file) {
                Ok(()) => {}
                Err(fs4::TryLockError::WouldBlock) => return Err(busy(path, &file)),
                Err(fs4::TryLockError::Error(e)) => return Err(Error::io(path, e)),
            }
            if !same_file(&file, path) {
                continue; // the previous holder removed the file as we opened it
            }
            let mut lock = Self {
                path: path.to_path_buf(),
                file,
            };
            lock.write_holder(command)
                .map_err(|e| Error::io(&lock.path, e))?;
            return Ok(lock);
        }
        Err(Error::Failed(format!(
            "{}: could not take the lock (the file kept being replaced)",
            path.display()
        )))
    }

    /// The lock file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    fn write_holder(&mut self, command: &str) -> std::io::Result<()> {
        let line = format!(
            "pid {} on host {}, started {}: {}\n",
            std::process::id(),
            host_name(),
            utc_now(),
            command
        );
        self.file.set_len(0)?;
        self.file.rewind()?;
        self.file.write_all(line.as_bytes())?;
        self.file.flush()
    }
}

impl Drop for OutLock {
    fn drop(&mut self) {
        // Removed while still locked, so that a process waiting on the old file sees
        // it replaced (see `same_file`); the lock goes with the descriptor.
        let _ = std::fs::remove_file(&self.path);
        let _ = fs4::FileExt::unlock(&self.file);
    }
}

fn lock_open_error(path: &Path, e: std::io::Error) -> Error {
    let link = std::fs::symlink_metadata(path).is_ok_and(|m| m.file_type().is_symlink());
    if link {
        Error::Failed(format!(
            "{}: the lock file is a symbolic link; it is not followed (remove it)",
            path.display()
        ))
    } else {
        Error::io(path, e)
    }
}

/// The refusal of a second process, naming the holder from the lock file.
fn busy(path: &Path, mut file: &File) -> Error {
    let mut text = String::new();
    let _ = file.read_to_string(&mut text);
    let holder = text.lines().next().unwrap_or("").trim();
    let holder = if holder.is_empty() {
        "another process (it has not written its name yet)".to_string()
    } else {
        format!("ppsmc {holder}")
    };
    Error::Failed(format!(
        "the output folder is in use: {} is held by {holder}; wait for it to finish or \
         give another --out",
        path.display()
    ))
}

/// This machine's name (Linux: the kernel's; else `HOSTNAME`; else `unknown`).
fn host_name() -> String {
    ["/proc/sys/kernel/hostname", "/etc/hostname"]
        .iter()
        .find_map(|p| std::fs::read_to_string(p).ok())
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .or_else(|| std::env::var("HOSTNAME").ok())
        .unwrap_or_else(|| "unknown".into())
}

/// The current time as `YYYY-MM-DD HH:MM:SS UTC`.
pub(crate) fn utc_now() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let (days, rem) = (secs / 86_400, secs % 86_400);
    let (y, m, d) = civil_from_days(days as i64);
    format!(
        "{y:04}-{m:02}-{d:02} {:02}:{:02}:{:02} UTC",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

/// The proleptic Gregorian date of a day count since 1970-01-01 (H. Hinnant's
/// `civil_from_days`).
fn civil_from_days(z: i64) -> (i64, u32, u32) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    (yoe + era * 400 + i64::from(m <= 2), m, d)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dates_of_known_days() {
        assert_eq!(civil_from_days(0), (1970, 1, 1));
        assert_eq!(civil_from_days(11_016), (2000, 2, 29));
        assert_eq!(civil_from_days(20_819), (2027, 1, 1));
    }

    #[test]
    fn a_second_lock_is_refused_naming_the_holder_and_freed_on_drop() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("out.lock");
        let a = OutLock::acquire(&p, "sweep x.toml").unwrap();
        let e = OutLock::acquire(&p, "run y").unwrap_err().to_string();
        assert!(e.contains(&format!("pid {}", std::process::id())), "{e}");
        assert!(e.contains("sweep x.toml"), "{e}");
        drop(a);
        assert!(!p.exists());
        let _b = OutLock::acquire(&p, "run y").unwrap();
    }
}
