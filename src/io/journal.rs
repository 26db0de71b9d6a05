//! The commit of a staging directory: every staged file replaces its
//! output, or none does.
//!
//! The output directory may hold the user's own files, so it is never
//! swapped as a whole; the files are renamed one by one, under a journal:
//!
//! 1. Once every staged file is complete, the list of their names, in
//!    order, is written into the staging directory as `.commit` (written
//!    to a temporary name and renamed, so that it is whole or absent).
//! 2. For each name, the earlier output of that name, if any, is kept in
//!    the staging directory's `.earlier/` (a hard link, or a rename where
//!    the file system has no hard links), then the staged file is renamed
//!    over the output.
//! 3. If a rename fails (the output is a directory, say), the names done
//!    so far are put back: each earlier output is renamed back over the
//!    new one, and a new output that had no earlier one is removed. The
//!    error is returned.
//! 4. The staging directory, journal and kept outputs with it, is removed.
//!
//! A run killed in step 2 leaves its staging directory with its journal.
//! The next sweep of that output directory
//! ([`crate::io::liveness::sweep`], in the next run's
//! [`crate::io::Staging::create`]) finds it unlocked and finishes the
//! commit from the journal: a name still in the staging directory has not
//! been moved yet. If that fails, it puts the earlier outputs back as in
//! step 3. Either way the directory ends with the whole earlier set or the
//! whole new one.

use std::path::{Component, Path, PathBuf};

use crate::error::{Error, Result};

/// The journal's name in a staging directory.
pub(crate) const JOURNAL: &str = ".commit";

/// Where the earlier outputs are kept during a commit, in the staging
/// directory.
const EARLIER: &str = ".earlier";

/// Commits the files `names` of `staging` into `out_dir`, in order (see
/// the module docs). On an error, the earlier outputs are back in place.
pub(crate) fn commit(out_dir: &Path, staging: &Path, names: &[&Path]) -> Result<()> {
    write_journal(staging, names).map_err(|error| Error::Write {
        path: out_dir.to_path_buf(),
        error,
    })?;
    apply(out_dir, staging, names).inspect_err(|_| roll_back(out_dir, staging, names))
}

/// Writes the journal of `names` into `staging`: whole, or not at all.
pub(crate) fn write_journal(staging: &Path, names: &[&Path]) -> std::io::Result<()> {
    let list = names
        .iter()
        .map(|n| {
            n.to_str()
                .filter(|_| is_plain_name(n))
                .ok_or_else(|| std::io::Error::other(format!("not a file name: {}", n.display())))
        })
        .collect::<std::io::Result<Vec<&str>>>()?;
    let text = serde_json::to_vec(&list).map_err(std::io::Error::other)?;
    let partial = staging.join(format!("{JOURNAL}.partial"));
    let file = std::fs::File::create(&partial)?;
    std::io::Write::write_all(&mut &file, &text)?;
    file.sync_all()?;
    std::fs::rename(&partial, staging.join(JOURNAL))
}

/// A single normal path component: what a journal may name.
fn is_plain_name(name: &Path) -> bool {
    let mut parts = name.components();
    matches!(parts.next(), Some(Component::Normal(_))) && parts.next().is_none()
}

/// True when `path` names anything, even a dangling symbolic link.
fn exists(path: &Path) -> bool {
    std::fs::symlink_metadata(path).is_ok()
}

/// Moves every staged file of `names` still in `staging` over its output,
/// keeping the earlier output first. Names already moved are skipped, so
/// that a commit cut off halfway can be finished.
pub(crate) fn apply(out_dir: &Path, staging: &Path, names: &[&Path]) -> Result<()> {
    let earlier = staging.join(EARLIER);
    let at = |path: &Path| {
        let path = path.to_path_buf();
        move |error| Error::Write { path, error }
    };
    match std::fs::create_dir(&earlier) {
        Err(e) if e.kind() != std::io::ErrorKind::AlreadyExists => Err(at(out_dir)(e))?,
        _ => {}
    }
    for name in names {
        let staged = staging.join(name);
        if !exists(&staged) {
            continue;
        }
        let target = out_dir.join(name);
        keep_earlier(&target, &earlier.join(name)).map_err(at(&target))?;
        std::fs::rename(&staged, &target).map_err(at(&target))?;
    }
    Ok(())
}

/// Keeps the output `target`, if there is one, as `kept`.
fn keep_earlier(target: &Path, kept: &Path) -> std::io::Result<()> {
    if exists(kept) {
        return Ok(());
    }
    match std::fs::symlink_metadata(target) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(e),
        // Not replaceable by a file: the rename that follows says why.
        Ok(m) if m.is_dir() => Ok(()),
        Ok(_) => std::fs::hard_link(target, kept).or_else(|_| std::fs::rename(target, kept)),
    }
}

/// Puts the earlier outputs of `names` back, last name first. Best effort.
fn roll_back(out_dir: &Path, staging: &Path, names: &[&Path]) {
    let earlier = staging.join(EARLIER);
    for name in names.iter().rev() {
        let target = out_dir.join(name);
        let kept = earlier.join(name);
        let moved = !exists(&staging.join(name));
        if exists(&kept) {
            // Over the new output, or where the earlier one was moved from.
            if moved || !exists(&target) {
                let _ = std::fs::rename(&kept, &target);
            }
        } else if moved {
            let _ = std::fs::remove_file(&target);
        }
    }
}

/// Finishes the commit that a run cut off left in `staging` (an output
/// directory's dead staging directory), or, if that fails, puts the
/// earlier outputs back. Nothing happens without a journal: that run never
/// began to commit.
pub(crate) fn recover(out_dir: &Path, staging: &Path) {
    let Ok(text) = std::fs::read(staging.join(JOURNAL)) else {
        return;
    };
    let Ok(list) = serde_json::from_slice::<Vec<String>>(&text) else {
        return;
    };
    let names: Vec<PathBuf> = list.iter().map(PathBuf::from).collect();
    if !names.iter().all(|n| is_plain_name(n)) {
        return;
    }
    let names: Vec<&Path> = names.iter().map(PathBuf::as_path).collect();
    if apply(out_dir, staging, &names).is_err() {
        roll_back(out_dir, staging, &names);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An output directory with an earlier set (a, summary) and a user's
    /// file, and a staging directory with a new set (a, b, summary).
    fn setup() -> (tempfile::TempDir, PathBuf, PathBuf) {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("out");
        let staging = out.join(".alhazen-staging-1-test");
        std::fs::create_dir_all(&staging).unwrap();
        for (name, text) in [("a.png", "old a"), ("summary.json", "old"), ("mine", "m")] {
            std::fs::write(out.join(name), text).unwrap();
        }
        for (name, text) in [
            ("a.png", "new a"),
            ("b.png", "new b"),
            ("summary.json", "new"),
        ] {
            std::fs::write(staging.join(name), text).unwrap();
        }
        (dir, out, staging)
    }

    const NAMES: [&str; 3] = ["a.png", "b.png", "summary.json"];

    fn names() -> Vec<&'static Path> {
        NAMES.iter().map(Path::new).collect()
    }

    fn read(out: &Path, name: &str) -> Option<String> {
        std::fs::read_to_string(out.join(name)).ok()
    }

    #[test]
    fn a_commit_moves_every_file_and_keeps_the_users() {
        let (_dir, out, staging) = setup();
        commit(&out, &staging, &names()).unwrap();
        assert_eq!(read(&out, "a.png").as_deref(), Some("new a"));
        assert_eq!(read(&out, "b.png").as_deref(), Some("new b"));
        assert_eq!(read(&out, "summary.json").as_deref(), Some("new"));
        assert_eq!(read(&out, "mine").as_deref(), Some("m"));
    }

    #[test]
    fn a_commit_that_fails_halfway_leaves_the_earlier_set() {
        let (_dir, out, staging) = setup();
        // b.png cannot be replaced: a non-empty directory of that name.
        std::fs::create_dir(out.join("b.png")).unwrap();
        std::fs::write(out.join("b.png").join("x"), b"x").unwrap();
        let e = commit(&out, &staging, &names()).unwrap_err();
        assert!(e.to_string().contains("b.png"), "{e}");
        assert_eq!(read(&out, "a.png").as_deref(), Some("old a"));
        assert_eq!(read(&out, "summary.json").as_deref(), Some("old"));
        assert!(out.join("b.png").join("x").exists());
        assert_eq!(read(&out, "mine").as_deref(), Some("m"));
    }

    #[test]
    fn a_commit_cut_off_halfway_is_finished_from_its_journal() {
        let (_dir, out, staging) = setup();
        write_journal(&staging, &names()).unwrap();
        // The run died after its first rename.
        apply(&out, &staging, &names()[..1]).unwrap();
        assert_eq!(read(&out, "a.png").as_deref(), Some("new a"));
        assert_eq!(read(&out, "summary.json").as_deref(), Some("old"));
        recover(&out, &staging);
        assert_eq!(read(&out, "b.png").as_deref(), Some("new b"));
        assert_eq!(read(&out, "summary.json").as_deref(), Some("new"));
    }

    #[test]
    fn a_cut_off_commit_that_cannot_be_finished_is_rolled_back() {
        let (_dir, out, staging) = setup();
        write_journal(&staging, &names()).unwrap();
        apply(&out, &staging, &names()[..1]).unwrap();
        std::fs::create_dir(out.join("b.png")).unwrap();
        std::fs::write(out.join("b.png").join("x"), b"x").unwrap();
        recover(&out, &staging);
        assert_eq!(read(&out, "a.png").as_deref(), Some("old a"));
        assert_eq!(read(&out, "summary.json").as_deref(), Some("old"));
    }

    #[test]
    fn a_journal_names_only_plain_file_names() {
        let dir = tempfile::tempdir().unwrap();
        for bad in ["../x", "a/b", "/etc/passwd", ".."] {
            assert!(
                write_journal(dir.path(), &[Path::new(bad)]).is_err(),
                "{bad}"
            );
        }
        assert!(!dir.path().join(JOURNAL).exists());
    }
}
