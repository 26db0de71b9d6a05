//! Runs that are all or nothing.
//!
//! A render writes every file into a staging directory inside its output
//! directory ([`Staging`], `.alhazen-staging-PID-XXXXXX`), and moves the
//! files into place only when all of them are complete, `summary.json`
//! last. On an error the staging directory is removed when dropped.
//!
//! A signal handler cannot run destructors, so every staging directory and
//! every temporary file of an atomic write is also listed, while it lives,
//! in the [`LiveFiles`] it was created with. A program that exits on a
//! signal owns one, passes it to every writer, and calls
//! [`LiveFiles::remove_all`] from its handler before it exits (the
//! `alhazen` binary does). A run killed outright (SIGKILL) leaves its
//! staging directory behind; the next [`Staging::create`] in that
//! directory recognises it by the dead PID in its name and removes it.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, MutexGuard};

use crate::error::{Error, Result};

/// The staging directories and temporary files that writers have on disk
/// and have not yet committed or removed, for a signal handler to remove.
///
/// Every writer of this module lists what it creates in the `LiveFiles` it
/// is given and takes it off when it commits or drops it. Once
/// [`LiveFiles::remove_all`] has run, no writer creates or commits
/// anything through it.
///
/// ```
/// use std::sync::Arc;
/// use alhazen::io::{LiveFiles, Staging};
/// let dir = tempfile::tempdir().unwrap();
/// let live = Arc::new(LiveFiles::new());
/// let staging = Staging::create(dir.path(), &live)?;
/// std::fs::write(staging.path().join("a.png"), b"partial")?;
/// // What a SIGINT handler does before it exits the process:
/// let stopped = live.remove_all();
/// assert!(!staging.path().exists());
/// drop(stopped);
/// assert!(live.is_stopped());
/// assert!(Staging::create(dir.path(), &live).is_err());
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Default)]
pub struct LiveFiles {
    state: Mutex<LiveState>,
}

#[derive(Debug, Default)]
struct LiveState {
    paths: BTreeSet<PathBuf>,
    /// Set by [`LiveFiles::remove_all`]: from then on nothing is created or
    /// committed.
    stopped: bool,
}

/// What [`LiveFiles::remove_all`] returns: while it lives, the list stays
/// locked, so that no other thread creates, lists or commits an output.
/// A signal handler holds it until the process exits.
#[derive(Debug)]
#[must_use = "dropping it lets other threads see the list again"]
pub struct Stopped<'a>(
    #[expect(dead_code, reason = "held for its lock, never read")] MutexGuard<'a, LiveState>,
);

impl LiveFiles {
    /// An empty list.
    pub const fn new() -> LiveFiles {
        LiveFiles {
            state: Mutex::new(LiveState {
                paths: BTreeSet::new(),
                stopped: false,
            }),
        }
    }

    fn lock(&self) -> MutexGuard<'_, LiveState> {
        self.state
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner())
    }

    /// Removes every listed staging directory and temporary file and
    /// refuses every later create and commit. Best effort: what cannot be
    /// removed is left. The list stays locked while the result lives.
    pub fn remove_all(&self) -> Stopped<'_> {
        let mut state = self.lock();
        state.stopped = true;
        for p in &state.paths {
            let _ = if p.is_dir() {
                std::fs::remove_dir_all(p)
            } else {
                std::fs::remove_file(p)
            };
        }
        Stopped(state)
    }

    /// True once [`LiveFiles::remove_all`] has begun: errors of the writes
    /// it broke are not worth reporting.
    pub fn is_stopped(&self) -> bool {
        self.lock().stopped
    }

    /// Runs `commit` (renames into place) unless [`LiveFiles::remove_all`]
    /// has run or is running: the two exclude each other, so that a signal
    /// never lands in the middle of a commit.
    pub(crate) fn commit_unless_stopped<T>(
        &self,
        path: &Path,
        commit: impl FnOnce() -> Result<T>,
    ) -> Result<T> {
        let state = self.lock();
        if state.stopped {
            return Err(interrupted(path));
        }
        commit()
    }
}

/// Lists a path in its [`LiveFiles`] while the guard lives.
#[derive(Debug)]
pub(crate) struct LiveGuard {
    path: PathBuf,
    live: Arc<LiveFiles>,
}

impl LiveGuard {
    /// Creates a file or directory with `create` and lists it (its path
    /// given by `path_of`), both under the list's lock, so that a signal
    /// handler never misses one that exists. Refused once
    /// [`LiveFiles::remove_all`] has run.
    pub(crate) fn create<T>(
        live: &Arc<LiveFiles>,
        target: &Path,
        create: impl FnOnce() -> Result<T>,
        path_of: impl FnOnce(&T) -> &Path,
    ) -> Result<(T, LiveGuard)> {
        let mut state = live.lock();
        if state.stopped {
            return Err(interrupted(target));
        }
        let made = create()?;
        let path = path_of(&made).to_path_buf();
        state.paths.insert(path.clone());
        Ok((
            made,
            LiveGuard {
                path,
                live: Arc::clone(live),
            },
        ))
    }

    /// The list this guard is in.
    pub(crate) fn live(&self) -> &LiveFiles {
        &self.live
    }
}

impl Drop for LiveGuard {
    fn drop(&mut self) {
        self.live.lock().paths.remove(&self.path);
    }
}

fn interrupted(path: &Path) -> Error {
    Error::Write {
        path: path.to_path_buf(),
        error: std::io::Error::new(std::io::ErrorKind::Interrupted, "interrupted"),
    }
}

/// The name prefix of staging directories.
const STAGING_PREFIX: &str = ".alhazen-staging-";

/// A staging directory inside an output directory.
///
/// ```
/// let dir = tempfile::tempdir().unwrap();
/// let live = std::sync::Arc::new(alhazen::io::LiveFiles::new());
/// std::fs::write(dir.path().join("a.png"), b"old")?;
/// let staging = alhazen::io::Staging::create(dir.path(), &live)?;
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
    live: LiveGuard,
}

impl Staging {
    /// Creates `out_dir` if needed, removes the staging directories that
    /// runs no longer alive left there, and creates a new one.
    /// It is listed in `live` until committed or dropped.
    pub fn create(out_dir: &Path, live: &Arc<LiveFiles>) -> Result<Staging> {
        let err = |error| Error::Write {
            path: out_dir.to_path_buf(),
            error,
        };
        std::fs::create_dir_all(out_dir).map_err(err)?;
        sweep(out_dir);
        let (dir, live) = LiveGuard::create(
            live,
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
            live,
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
        self.live.live().commit_unless_stopped(&self.out_dir, || {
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
        let live = Arc::new(LiveFiles::new());
        let first = Staging::create(dir.path(), &live).unwrap();
        assert!(!dead.exists());
        assert!(other.exists());
        // A second run beside a live one leaves it alone.
        let second = Staging::create(dir.path(), &live).unwrap();
        assert!(first.path().exists());
        drop((first, second));
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }
}
