//! Runs that are all or nothing.
//!
//! A render writes every file into a staging directory inside its output
//! directory ([`Staging`], `.alhazen-staging-PID-XXXXXX`), and moves the
//! files into place only when all of them are complete, `summary.json`
//! last. On an error the staging directory is removed when dropped.
//!
//! A signal handler cannot run destructors, so every staging directory and
//! every temporary file of an atomic write is also listed while it lives;
//! [`remove_live_files_and_exit`] removes them all and exits, and is what
//! the CLI's SIGINT and SIGTERM handler calls. A run killed outright (SIGKILL)
//! leaves its staging directory behind; the next [`Staging::create`] in that
//! directory recognises it by the dead PID in its name and removes it.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};

use crate::error::{Error, Result};

/// Staging directories and temporary files alive in this process.
static LIVE: Mutex<BTreeSet<PathBuf>> = Mutex::new(BTreeSet::new());

/// Set by [`remove_live_files_and_exit`]: from then on no output is committed.
static STOPPING: AtomicBool = AtomicBool::new(false);

/// Runs `commit` (renames into place) unless [`remove_live_files_and_exit`] has
/// run or is running: the two exclude each other, so that a signal never
/// lands in the middle of a commit.
pub(crate) fn commit_unless_stopping<T>(
    path: &Path,
    commit: impl FnOnce() -> Result<T>,
) -> Result<T> {
    let _live = LIVE.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    if STOPPING.load(Ordering::SeqCst) {
        return Err(Error::Write {
            path: path.to_path_buf(),
            error: std::io::Error::new(std::io::ErrorKind::Interrupted, "interrupted"),
        });
    }
    commit()
}

/// Lists `path` for [`remove_live_files_and_exit`] while the guard lives.
#[derive(Debug)]
pub(crate) struct LiveGuard(PathBuf);

impl LiveGuard {
    /// Creates a file or directory with `create` and lists it (its path
    /// given by `path_of`), both under the list's lock, so that a signal
    /// handler never misses one that exists. Refused once a handler has run.
    pub(crate) fn create<T>(
        target: &Path,
        create: impl FnOnce() -> Result<T>,
        path_of: impl FnOnce(&T) -> &Path,
    ) -> Result<(T, LiveGuard)> {
        let mut live = lock_live();
        if STOPPING.load(Ordering::SeqCst) {
            return Err(interrupted(target));
        }
        let made = create()?;
        let path = path_of(&made).to_path_buf();
        live.insert(path.clone());
        Ok((made, LiveGuard(path)))
    }
}

fn lock_live() -> std::sync::MutexGuard<'static, BTreeSet<PathBuf>> {
    LIVE.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

fn interrupted(path: &Path) -> Error {
    Error::Write {
        path: path.to_path_buf(),
        error: std::io::Error::new(std::io::ErrorKind::Interrupted, "interrupted"),
    }
}

/// True once [`remove_live_files_and_exit`] has begun: the process is about
/// to exit, and errors of writes it broke are not worth reporting.
pub fn stopping() -> bool {
    STOPPING.load(Ordering::SeqCst)
}

impl Drop for LiveGuard {
    fn drop(&mut self) {
        lock_live().remove(&self.0);
    }
}

/// Removes every staging directory and temporary file this process has
/// open, for a signal handler, and exits with `code`. The list stays locked
/// until the exit, so no other thread creates, lists or commits an output
/// in between.
pub fn remove_live_files_and_exit(code: i32) -> ! {
    let live = lock_live();
    STOPPING.store(true, Ordering::SeqCst);
    for p in live.iter() {
        let _ = if p.is_dir() {
            std::fs::remove_dir_all(p)
        } else {
            std::fs::remove_file(p)
        };
    }
    std::process::exit(code)
}

/// The name prefix of staging directories.
const STAGING_PREFIX: &str = ".alhazen-staging-";

/// A staging directory inside an output directory.
///
/// ```
/// let dir = tempfile::tempdir().unwrap();
/// std::fs::write(dir.path().join("a.png"), b"old")?;
/// let staging = alhazen::io::Staging::create(dir.path())?;
/// std::fs::write(staging.path().join("a.png"), b"new")?;
/// staging.commit(&["a.png".as_ref()])?;
/// assert_eq!(std::fs::read(dir.path().join("a.png"))?, b"new");
/// // Only a.png is left.
/// assert_eq!(std::fs::read_dir(dir.path())?.count(), 1);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug)]
pub struct Staging {
    out_dir: PathBuf,
    dir: tempfile::TempDir,
    _live: LiveGuard,
}

impl Staging {
    /// Creates `out_dir` if needed, removes the staging directories that
    /// runs no longer alive left there, and creates a new one.
    pub fn create(out_dir: &Path) -> Result<Staging> {
        let err = |error| Error::Write {
            path: out_dir.to_path_buf(),
            error,
        };
        std::fs::create_dir_all(out_dir).map_err(err)?;
        sweep(out_dir);
        let (dir, live) = LiveGuard::create(
            out_dir,
            || {
                tempfile::Builder::new()
                    .prefix(&format!("{STAGING_PREFIX}{}-", std::process::id()))
                    .tempdir_in(out_dir)
                    .map_err(err)
            },
            |d| d.path(),
        )?;
        Ok(Staging {
            out_dir: out_dir.to_path_buf(),
            dir,
            _live: live,
        })
    }

    /// The staging directory.
    pub fn path(&self) -> &Path {
        self.dir.path()
    }

    /// Where the output `name` is written until the commit.
    pub fn staged(&self, name: &Path) -> PathBuf {
        self.dir.path().join(name)
    }

    /// Moves the staged files `names` into the output directory, in order
    /// (put `summary.json` last), and removes the staging directory.
    pub fn commit(self, names: &[&Path]) -> Result<()> {
        commit_unless_stopping(&self.out_dir, || {
            for name in names {
                let target = self.out_dir.join(name);
                std::fs::rename(self.staged(name), &target).map_err(|error| Error::Write {
                    path: target.clone(),
                    error,
                })?;
            }
            Ok(())
        })?;
        let path = self.dir.path().to_path_buf();
        self.dir
            .close()
            .map_err(|error| Error::Write { path, error })
    }
}

/// The PID in a staging directory's name, if it is one.
fn staging_pid(name: &str) -> Option<u32> {
    name.strip_prefix(STAGING_PREFIX)?
        .split('-')
        .next()?
        .parse()
        .ok()
}

/// True unless `pid` is known to be no running process.
fn may_be_alive(pid: u32) -> bool {
    if pid == std::process::id() {
        return true;
    }
    if cfg!(target_os = "linux") {
        Path::new("/proc").join(pid.to_string()).exists()
    } else {
        // Without /proc, only this process's own directories are known.
        true
    }
}

/// Removes the staging directories in `dir` whose run is no longer alive.
/// Best effort: what cannot be removed is left.
fn sweep(dir: &Path) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let name = entry.file_name();
        let Some(pid) = name.to_str().and_then(staging_pid) else {
            continue;
        };
        if !may_be_alive(pid) && entry.file_type().is_ok_and(|t| t.is_dir()) {
            let _ = std::fs::remove_dir_all(entry.path());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_give_their_pid() {
        assert_eq!(staging_pid(".alhazen-staging-1234-abcDEF"), Some(1234));
        assert_eq!(staging_pid(".alhazen-staging-x-abc"), None);
        assert_eq!(staging_pid("summary.json"), None);
    }

    #[test]
    fn a_dead_runs_staging_is_swept_and_a_live_ones_is_kept() {
        let dir = tempfile::tempdir().unwrap();
        // PIDs above the kernel's pid_max (4194304 at most) are never alive.
        let dead = dir.path().join(".alhazen-staging-99999999-old");
        std::fs::create_dir(&dead).unwrap();
        std::fs::write(dead.join("a.png"), b"partial").unwrap();
        let other = dir.path().join("keep.png");
        std::fs::write(&other, b"kept").unwrap();
        let first = Staging::create(dir.path()).unwrap();
        assert!(!dead.exists());
        assert!(other.exists());
        // A second run beside a live one leaves it alone.
        let second = Staging::create(dir.path()).unwrap();
        assert!(first.path().exists());
        drop((first, second));
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }
}
