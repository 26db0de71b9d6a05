//! Runs that are all or nothing.
//!
//! A render writes every file into a staging directory inside its output
//! directory ([`Staging`], `.alhazen-staging-PID-XXXXXX`), and moves the
//! files into place only when all of them are complete, `summary.json`
//! last, under a journal: all of them replace the earlier outputs or none
//! does, even if the run is killed halfway (`src/io/journal.rs`). On an
//! error the staging directory is removed when dropped.
//!
//! A signal handler cannot run destructors, so every staging directory and
//! every temporary file of an atomic write is also listed, while it lives,
//! in the [`LiveFiles`] it was created with. Every file and directory that
//! a writer creates in an output or staging directory is created under the
//! list's lock. A program that exits on a signal owns one, passes it to
//! every writer, and calls [`LiveFiles::remove_all`] from its handler
//! before it exits (the `alhazen` binary does): from the moment it takes
//! the lock, no writer creates, renames or lists anything, so what it
//! removes stays removed.
//!
//! A run killed outright (SIGKILL) leaves its staging directory and
//! temporary files behind. Each holds an advisory lock on itself while its
//! run lives (`src/io/liveness.rs`); the next [`Staging::create`] in that
//! directory, and the first atomic write into a directory in a process,
//! remove those whose lock they can take.

use std::collections::BTreeSet;
use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, MutexGuard};

use crate::error::{Error, Result};
use crate::io::journal;
use crate::io::liveness::{self, CREATE_TRIES, STAGING_PREFIX};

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
    /// The directories swept of dead runs' leftovers already.
    swept: BTreeSet<PathBuf>,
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
                swept: BTreeSet::new(),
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
            if p.is_dir() {
                // Nothing is created in it any more; a second try covers
                // a writer's own removal of an entry racing this one.
                if std::fs::remove_dir_all(p).is_err() {
                    let _ = std::fs::remove_dir_all(p);
                }
            } else {
                let _ = std::fs::remove_file(p);
            }
        }
        Stopped(state)
    }

    /// True once [`LiveFiles::remove_all`] has begun: errors of the writes
    /// it broke are not worth reporting.
    pub fn is_stopped(&self) -> bool {
        self.lock().stopped
    }

    /// Runs `f` (a commit's renames, or the creation of a file that is
    /// not listed, such as an anonymous one) unless
    /// [`LiveFiles::remove_all`] has run or is running: the two exclude
    /// each other, so that a signal never lands in the middle of a commit
    /// and nothing is created once the clean-up has begun.
    pub(crate) fn unless_stopped<T>(
        &self,
        path: &Path,
        f: impl FnOnce() -> Result<T>,
    ) -> Result<T> {
        let state = self.lock();
        if state.stopped {
            return Err(interrupted(path));
        }
        f()
    }

    /// Notes that `dir` is being swept; false if it was already.
    fn mark_swept(&self, dir: &Path) -> bool {
        self.lock().swept.insert(dir.to_path_buf())
    }

    /// Removes, the first time it is asked about `dir`, the staging
    /// directories and temporary files that finished or killed runs left
    /// there.
    pub(crate) fn sweep_once(&self, dir: &Path) {
        if self.mark_swept(dir) {
            liveness::sweep(dir);
        }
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

/// A staging directory inside an output directory, locked (see
/// [`crate::io`]'s module docs) while it lives.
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
    /// Removed when dropped, before the lock is released.
    dir: tempfile::TempDir,
    /// The directory itself, open and locked: this run's claim on it
    /// (`None` where directories cannot be opened as files).
    #[expect(dead_code, reason = "held for its lock, never read")]
    lock: Option<File>,
    live: LiveGuard,
}

impl Staging {
    /// Creates `out_dir` if needed, removes the staging directories and
    /// temporary files that finished or killed runs left there (finishing
    /// or rolling back a commit that was cut off), and creates a new
    /// staging directory, locked for as long as it lives. It is listed in
    /// `live` until committed or dropped.
    pub fn create(out_dir: &Path, live: &Arc<LiveFiles>) -> Result<Staging> {
        let err = |error| Error::Write {
            path: out_dir.to_path_buf(),
            error,
        };
        std::fs::create_dir_all(out_dir).map_err(err)?;
        live.mark_swept(out_dir);
        liveness::sweep(out_dir);
        let ((dir, lock), live) = LiveGuard::create(
            live,
            out_dir,
            || {
                for _ in 0..CREATE_TRIES {
                    let dir = tempfile::Builder::new()
                        .prefix(&format!("{STAGING_PREFIX}{}-", std::process::id()))
                        .tempdir_in(out_dir)
                        .map_err(err)?;
                    let lock = liveness::open_dir(dir.path()).map_err(err)?;
                    let locked = match &lock {
                        Some(file) => liveness::lock_new(dir.path(), file).map_err(err)?,
                        None => true,
                    };
                    if locked {
                        return Ok((dir, lock));
                    }
                }
                Err(err(std::io::Error::other(
                    "every new staging directory was removed by another run",
                )))
            },
            |(d, _)| d.path(),
        )?;
        Ok(Staging {
            out_dir: out_dir.to_path_buf(),
            dir,
            lock,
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

    /// Moves the staged files `names` into the output directory, all of
    /// them or, on an error, none (see [`crate::io`]'s module docs), in
    /// order (put `summary.json` last), and removes the staging directory.
    pub fn commit(self, names: &[&Path]) -> Result<()> {
        self.live.live().unless_stopped(&self.out_dir, || {
            journal::commit(&self.out_dir, self.dir.path(), names)
        })?;
        let path = self.dir.path().to_path_buf();
        self.dir
            .close()
            .map_err(|error| Error::Write { path, error })
    }

    /// What a run killed outright leaves: the directory, unlocked.
    #[cfg(test)]
    fn abandon(self) -> PathBuf {
        self.dir.keep()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_dead_runs_staging_is_swept_and_a_live_ones_is_kept() {
        let dir = tempfile::tempdir().unwrap();
        let live = Arc::new(LiveFiles::new());
        let dead = Staging::create(dir.path(), &live).unwrap();
        std::fs::write(dead.path().join("a.png"), b"partial").unwrap();
        let dead = dead.abandon();
        assert!(dead.exists());
        let other = dir.path().join("keep.png");
        std::fs::write(&other, b"kept").unwrap();
        let first = Staging::create(dir.path(), &live).unwrap();
        assert!(!dead.exists());
        assert!(other.exists());
        // A second run beside a live one (here in the same process: its
        // lock is on another open file) leaves it alone.
        let second = Staging::create(dir.path(), &live).unwrap();
        assert!(first.path().exists());
        drop((first, second));
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn a_commit_cut_off_by_a_kill_is_finished_by_the_next_run() {
        let dir = tempfile::tempdir().unwrap();
        let live = Arc::new(LiveFiles::new());
        std::fs::write(dir.path().join("a.png"), b"old a").unwrap();
        std::fs::write(dir.path().join("summary.json"), b"old").unwrap();
        let staging = Staging::create(dir.path(), &live).unwrap();
        std::fs::write(staging.staged("a.png".as_ref()), b"new a").unwrap();
        std::fs::write(staging.staged("summary.json".as_ref()), b"new").unwrap();
        let names: [&Path; 2] = ["a.png".as_ref(), "summary.json".as_ref()];
        journal::write_journal(staging.path(), &names).unwrap();
        journal::apply(dir.path(), staging.path(), &names[..1]).unwrap();
        let dead = staging.abandon();
        drop(Staging::create(dir.path(), &live).unwrap());
        assert!(!dead.exists());
        assert_eq!(std::fs::read(dir.path().join("a.png")).unwrap(), b"new a");
        assert_eq!(
            std::fs::read(dir.path().join("summary.json")).unwrap(),
            b"new"
        );
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);
    }

    #[test]
    fn nothing_is_created_once_the_clean_up_has_begun() {
        let dir = tempfile::tempdir().unwrap();
        let live = Arc::new(LiveFiles::new());
        let staging = Staging::create(dir.path(), &live).unwrap();
        let stopped = live.remove_all();
        assert!(!staging.path().exists());
        drop(stopped);
        let made = live.unless_stopped(dir.path(), || -> Result<()> {
            panic!("ran after the clean-up began")
        });
        assert!(made.is_err());
        assert!(staging.commit(&[]).is_err());
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }
}
