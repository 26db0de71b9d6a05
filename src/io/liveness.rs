//! Which staging directories and temporary files still belong to a running
//! writer.
//!
//! Each staging directory and each temporary file of an atomic write holds
//! an advisory lock (`flock`, [`File::lock`]) on itself, taken right after
//! it is created and held, through an open handle, for as long as its
//! writer has it. The kernel drops the lock when the last handle closes, so
//! a writer that is killed outright (SIGKILL, a crash) releases it, and a
//! reused PID changes nothing. A sweep ([`sweep`]) removes the entries of a
//! directory that carry this crate's names and whose lock it can take;
//! entries still locked, by this process or another, are left alone. The
//! PID in the names is for people reading a directory listing only.
//!
//! Between the creation of an entry and its lock, a sweeper could take the
//! lock and remove it: [`lock_new`] checks, once it holds the lock, that
//! the path still names what it locked, and the creator makes another
//! entry when it does not.
//!
//! On systems or file systems without `flock` the lock is not taken and no
//! sweeper can take it either, so nothing is swept there. Linux's NFS client
//! emulates `flock` with POSIX record locks, which belong to a process, not
//! to an open file: there a sweep in the same process as a live run could
//! take that run's lock; output directories on NFS are not tested.

use std::fs::File;
use std::path::Path;

use crate::io::journal;

/// The name prefix of staging directories: `.alhazen-staging-PID-XXXXXX`.
pub(crate) const STAGING_PREFIX: &str = ".alhazen-staging-";

/// The part of a temporary file's name that marks it as this crate's:
/// `.NAME.TAGalhazen-tmp-PID-XXXXXX.tmp` for the output `NAME`.
pub(crate) const TEMP_MARKER: &str = "alhazen-tmp-";

/// The suffix of temporary files.
pub(crate) const TEMP_SUFFIX: &str = ".tmp";

/// How many fresh names a creator tries when a sweeper removed each one
/// before it was locked.
pub(crate) const CREATE_TRIES: usize = 8;

/// True for the name of a staging directory.
pub(crate) fn is_staging_name(name: &str) -> bool {
    name.starts_with(STAGING_PREFIX)
}

/// True for the name of a temporary file of an atomic write.
pub(crate) fn is_temp_name(name: &str) -> bool {
    name.starts_with('.')
        && name.ends_with(TEMP_SUFFIX)
        && name.contains(&format!(".{TEMP_MARKER}"))
}

/// The name prefix of a temporary file for `name` (tagged `tag`), written
/// by this process.
pub(crate) fn temp_prefix(name: &str, tag: &str) -> String {
    format!(".{name}.{tag}{TEMP_MARKER}{}-", std::process::id())
}

/// A handle on the directory `path` to hold its lock, on systems where a
/// directory can be opened as a file (Unix); `None` elsewhere, where
/// staging directories are never swept.
pub(crate) fn open_dir(path: &Path) -> std::io::Result<Option<File>> {
    if cfg!(unix) {
        File::open(path).map(Some)
    } else {
        Ok(None)
    }
}

/// Locks `file`, just created at `path`, for as long as it (or a handle
/// cloned from it) stays open, and returns whether `path` still names it:
/// false when a sweeper removed it before the lock was taken.
pub(crate) fn lock_new(path: &Path, file: &File) -> std::io::Result<bool> {
    if file.lock().is_err() {
        // No flock here: no sweeper can take a lock either.
        return Ok(true);
    }
    still_names(path, file)
}

#[cfg(unix)]
fn still_names(path: &Path, file: &File) -> std::io::Result<bool> {
    use std::os::unix::fs::MetadataExt;
    let held = file.metadata()?;
    match std::fs::symlink_metadata(path) {
        Ok(m) => Ok(m.dev() == held.dev() && m.ino() == held.ino()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(false),
        Err(e) => Err(e),
    }
}

#[cfg(not(unix))]
fn still_names(path: &Path, _file: &File) -> std::io::Result<bool> {
    Ok(path.exists())
}

/// The lock of `path` if it can be taken now: its writer is gone.
fn take(path: &Path) -> Option<File> {
    let file = File::open(path).ok()?;
    file.try_lock().ok()?;
    Some(file)
}

/// Removes from `dir` the staging directories and temporary files whose
/// writers are gone (their lock can be taken). A staging directory whose
/// commit was cut off is committed first, or rolled back
/// ([`journal::recover`]). Best effort: what cannot be removed is left.
pub(crate) fn sweep(dir: &Path) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let name = entry.file_name();
        let Some(name) = name.to_str() else {
            continue;
        };
        let Ok(kind) = entry.file_type() else {
            continue;
        };
        let path = entry.path();
        if kind.is_dir() && is_staging_name(name) {
            if let Some(_held) = take(&path) {
                journal::recover(dir, &path);
                let _ = std::fs::remove_dir_all(&path);
            }
        } else if kind.is_file()
            && is_temp_name(name)
            && let Some(_held) = take(&path)
        {
            let _ = std::fs::remove_file(&path);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_recognised() {
        let temp = format!("{}abc123{TEMP_SUFFIX}", temp_prefix("out.npz", ""));
        assert!(is_temp_name(&temp), "{temp}");
        let array = format!("{}abc123{TEMP_SUFFIX}", temp_prefix("a.npz", "normal.npy."));
        assert!(is_temp_name(&array), "{array}");
        assert!(!is_temp_name(".out.npz.abc123.tmp"));
        assert!(!is_temp_name("notes.tmp"));
        assert!(is_staging_name(".alhazen-staging-12-abcdef"));
        assert!(!is_staging_name("summary.json"));
    }

    #[test]
    fn a_held_lock_keeps_a_temporary_file_and_a_released_one_is_swept() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir
            .path()
            .join(format!(".a.npz.{TEMP_MARKER}1-x{TEMP_SUFFIX}"));
        let writer = File::create(&path).unwrap();
        assert!(lock_new(&path, &writer).unwrap());
        let user = dir.path().join("notes.tmp");
        std::fs::write(&user, b"mine").unwrap();
        // A second handle is a second open file description: it cannot
        // take the lock while the writer holds it, in this process too.
        sweep(dir.path());
        assert!(path.exists());
        drop(writer);
        sweep(dir.path());
        assert!(!path.exists());
        assert!(user.exists());
    }

    #[test]
    fn a_held_lock_keeps_a_staging_directory_and_a_released_one_is_swept() {
        let dir = tempfile::tempdir().unwrap();
        let staging = dir.path().join(format!("{STAGING_PREFIX}1-abcdef"));
        std::fs::create_dir(&staging).unwrap();
        std::fs::write(staging.join("a.png"), b"partial").unwrap();
        let held = File::open(&staging).unwrap();
        assert!(lock_new(&staging, &held).unwrap());
        sweep(dir.path());
        assert!(staging.join("a.png").exists());
        drop(held);
        sweep(dir.path());
        assert!(!staging.exists());
    }

    #[test]
    fn a_lock_taken_after_a_sweep_removed_the_entry_says_so() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("swept");
        let file = File::create(&path).unwrap();
        std::fs::remove_file(&path).unwrap();
        assert!(!lock_new(&path, &file).unwrap());
        // Another file at the same path is not the one locked.
        std::fs::write(&path, b"other").unwrap();
        assert!(!lock_new(&path, &file).unwrap());
    }
}
