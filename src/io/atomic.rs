//! Atomic writes: the content goes to a uniquely named temporary file next to
//! its target (`.NAME.alhazen-tmp-PID-XXXXXX.tmp`), which is renamed over
//! the target only when it is complete and synced, and removed if dropped
//! before. Two writers of one target never share a temporary file. Each
//! temporary file holds an advisory lock on itself until it is renamed or
//! removed, so that the first atomic write into a directory can remove
//! those that killed runs left there (`src/io/liveness.rs`).
//!
//! A target that exists and is not a regular file (`/dev/null`, a FIFO, a
//! terminal) and `-` (stdout) are never renamed over: [`write_output`]
//! writes the complete content to them directly.

use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use tempfile::NamedTempFile;

use crate::error::{Error, Result};
use crate::io::liveness::{self, CREATE_TRIES, TEMP_SUFFIX};
use crate::io::staging::{LiveFiles, LiveGuard};

/// Writes `path` atomically: `write` fills a temporary file next to it,
/// which is renamed over `path` only if `write` succeeds. The temporary
/// file is listed in `live` while it exists.
///
/// ```
/// let dir = tempfile::tempdir().unwrap();
/// let path = dir.path().join("hello.txt");
/// let live = std::sync::Arc::new(alhazen::io::LiveFiles::new());
/// alhazen::io::write_atomic(&path, &live, |w| std::io::Write::write_all(w, b"hi")).unwrap();
/// assert_eq!(std::fs::read(&path).unwrap(), b"hi");
/// ```
pub fn write_atomic(
    path: &Path,
    live: &Arc<LiveFiles>,
    write: impl FnOnce(&mut TempWriter) -> std::io::Result<()>,
) -> Result<()> {
    let mut file = AtomicFile::create(path, live)?;
    write(file.writer()).map_err(|source| Error::Write {
        path: path.to_path_buf(),
        error: source,
    })?;
    file.commit()
}

/// A writer that can also seek: what a zip archive is written to.
pub trait WriteSeek: Write + Seek + Send {}
impl<T: Write + Seek + Send> WriteSeek for T {}

/// Where a single-file output goes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum OutputKind {
    /// A regular file, new or existing, written atomically: a temporary
    /// file beside this path (the link's target, for a symbolic link) is
    /// renamed over it, so a symbolic link stays one.
    Regular(PathBuf),
    /// Standard output: `-`, or a path to the file stdout is open on
    /// (`/dev/stdout`, `/proc/self/fd/1`, a redirect target).
    Stdout,
    /// An existing file that is not a regular file (a device, a FIFO):
    /// written directly, never replaced.
    Special,
}

/// What [`write_output`] does with `path`.
///
/// ```
/// use alhazen::io::{output_kind, OutputKind};
/// assert_eq!(output_kind("-".as_ref()), OutputKind::Stdout);
/// # #[cfg(unix)]
/// assert_eq!(output_kind("/dev/null".as_ref()), OutputKind::Special);
/// ```
pub fn output_kind(path: &Path) -> OutputKind {
    if path.as_os_str() == "-" {
        return OutputKind::Stdout;
    }
    // `metadata` follows symbolic links: their targets decide.
    match std::fs::metadata(path) {
        Ok(m) if is_stdout(&m) => OutputKind::Stdout,
        Ok(m) if !m.is_file() && !m.is_dir() => OutputKind::Special,
        Ok(m) if m.is_file() => {
            OutputKind::Regular(std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf()))
        }
        _ => OutputKind::Regular(path.to_path_buf()),
    }
}

/// True when `m` is the file this process's stdout is open on.
fn is_stdout(m: &std::fs::Metadata) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        ["/dev/fd/1", "/proc/self/fd/1"]
            .iter()
            .find_map(|p| std::fs::metadata(p).ok())
            .is_some_and(|out| out.dev() == m.dev() && out.ino() == m.ino())
    }
    #[cfg(not(unix))]
    {
        let _ = m;
        false
    }
}

/// Writes one output file, whatever `path` is: a regular file atomically
/// (as [`write_atomic`]); `-` to stdout; an existing device or FIFO
/// directly, never renamed over (see [`output_kind`]). `write` gets a
/// seekable writer: for stdout and special files that is an anonymous
/// temporary file in the system's temporary directory (`$TMPDIR`), which
/// holds the whole output and is copied to them when complete, since a zip
/// archive cannot be written to a pipe as it goes. Its errors come back as
/// they are; I/O errors of the output itself name `path`.
///
/// ```
/// let dir = tempfile::tempdir().unwrap();
/// let path = dir.path().join("a.txt");
/// let live = std::sync::Arc::new(alhazen::io::LiveFiles::new());
/// alhazen::io::write_output(&path, &live, |w| Ok(w.write_all(b"hi")?))?;
/// assert_eq!(std::fs::read(&path).unwrap(), b"hi");
/// // A device is written to, not replaced by a regular file.
/// # #[cfg(unix)] {
/// let null = std::path::Path::new("/dev/null");
/// alhazen::io::write_output(null, &live, |w| Ok(w.write_all(b"hi")?))?;
/// assert!(!std::fs::metadata("/dev/null").unwrap().is_file());
/// # }
/// # Ok::<(), alhazen::Error>(())
/// ```
pub fn write_output(
    path: &Path,
    live: &Arc<LiveFiles>,
    write: impl FnOnce(&mut dyn WriteSeek) -> Result<()>,
) -> Result<()> {
    let err = |source| Error::Write {
        path: path.to_path_buf(),
        error: source,
    };
    match output_kind(path) {
        OutputKind::Regular(target) => {
            let mut file = AtomicFile::create(&target, live)?;
            write(file.writer()).map_err(|e| e.with_path(path))?;
            file.commit()
        }
        kind => {
            let mut spool = BufWriter::new(tempfile::tempfile().map_err(err)?);
            write(&mut spool).map_err(|e| e.with_path(path))?;
            let mut spool = spool.into_inner().map_err(|e| err(e.into_error()))?;
            spool.rewind().map_err(err)?;
            let mut copy = |dest: &mut dyn Write| -> std::io::Result<()> {
                std::io::copy(&mut spool, dest)?;
                dest.flush()
            };
            if kind == OutputKind::Stdout {
                copy(&mut std::io::stdout().lock()).map_err(err)
            } else {
                copy(&mut File::options().write(true).open(path).map_err(err)?).map_err(err)
            }
        }
    }
}

/// The buffered writer of an atomic file's temporary file (`Write + Seek`).
/// (It writes to the plain `File`: `NamedTempFile`'s own `Write` adds the
/// temporary's path to every error, and the user's message names the output.)
pub type TempWriter = BufWriter<File>;

/// A file being written atomically: it lives under a temporary name next to
/// its target until [`AtomicFile::commit`] renames it over the target, and
/// it is removed if dropped uncommitted. [`write_atomic`] is this for a
/// single closure; outputs that are streamed piecewise alongside others
/// (the PNG maps of a grid, written band by band) hold one of these each.
#[derive(Debug)]
pub struct AtomicFile {
    path: PathBuf,
    writer: TempWriter,
    /// The temporary's name: removed when dropped unless persisted.
    temp: tempfile::TempPath,
    /// Lists the temporary file for a signal handler's cleanup.
    live: LiveGuard,
}

impl AtomicFile {
    /// Creates the temporary file for `path`, in its directory, and lists
    /// it in `live` until it is committed or dropped. The first time `live`
    /// writes into a directory, the temporary files and staging
    /// directories that killed runs left there are removed.
    pub fn create(path: &Path, live: &Arc<LiveFiles>) -> Result<AtomicFile> {
        live.sweep_once(parent_dir(path));
        let (temp, live) =
            LiveGuard::create(live, path, || temp_file_beside(path, ""), |t| t.path())?;
        let (file, temp) = temp.into_parts();
        Ok(AtomicFile {
            path: path.to_path_buf(),
            writer: BufWriter::new(file),
            temp,
            live,
        })
    }

    /// The target path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The temporary path the content is written to until commit.
    pub fn temp_path(&self) -> &Path {
        &self.temp
    }

    /// The writer of the temporary file.
    pub fn writer(&mut self) -> &mut TempWriter {
        &mut self.writer
    }

    /// Flushes and syncs the temporary file and renames it over the target.
    pub fn commit(self) -> Result<()> {
        let err = |source| Error::Write {
            path: self.path.clone(),
            error: source,
        };
        let file = self.writer.into_inner().map_err(|e| err(e.into_error()))?;
        file.sync_all().map_err(err)?;
        let temp = self.temp;
        self.live.live().unless_stopped(&self.path, || {
            temp.persist(&self.path).map_err(|e| err(e.error))?;
            Ok(())
        })?;
        // Its lock is released only now, once it is no temporary file.
        drop(file);
        Ok(())
    }
}

/// The directory of `path` (`.` for a bare name).
fn parent_dir(path: &Path) -> &Path {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    }
}

/// A new temporary file in the directory of `path`, named after it
/// (`.NAME.TAGalhazen-tmp-PID-XXXXXX.tmp`, unique), locked while its file
/// is open (see `src/io/liveness.rs`), removed when dropped unless
/// persisted, with the permissions of a newly created file (0666 less the
/// umask on Unix).
pub(crate) fn temp_file_beside(path: &Path, tag: &str) -> Result<NamedTempFile> {
    let err = |source| Error::Write {
        path: path.to_path_buf(),
        error: source,
    };
    let dir = parent_dir(path);
    let name = path
        .file_name()
        .ok_or_else(|| err(std::io::Error::other("not a file name")))?;
    let prefix = liveness::temp_prefix(&name.to_string_lossy(), tag);
    let mut builder = tempfile::Builder::new();
    builder.prefix(&prefix).suffix(TEMP_SUFFIX);
    // An output is a file like any other (0666 less the umask), not the
    // owner-only file that `tempfile` makes by default.
    #[cfg(unix)]
    builder.permissions(std::os::unix::fs::PermissionsExt::from_mode(0o666));
    for _ in 0..CREATE_TRIES {
        let temp = new_temp(&builder, dir).map_err(err)?;
        if liveness::lock_new(temp.path(), temp.as_file()).map_err(err)? {
            return Ok(temp);
        }
    }
    Err(err(std::io::Error::other(
        "every new temporary file was removed by another run",
    )))
}

/// A temporary file from `builder` in `dir`; its error names `dir` once.
fn new_temp(builder: &tempfile::Builder<'_, '_>, dir: &Path) -> std::io::Result<NamedTempFile> {
    builder.tempfile_in(dir).map_err(|e| {
        // Said once, naming the directory (tempfile adds the temporary's
        // path to the OS message).
        let message = match e.kind() {
            std::io::ErrorKind::NotFound => format!("no directory {}", dir.display()),
            std::io::ErrorKind::PermissionDenied => {
                format!("permission denied in {}", dir.display())
            }
            kind => format!("{kind} in {}", dir.display()),
        };
        std::io::Error::new(e.kind(), message)
    })
}

/// Fails if `output` names the same file as any of `inputs`.
pub fn refuse_overwrite(output: &Path, inputs: &[&Path]) -> Result<()> {
    let canonical_out = std::fs::canonicalize(output).ok();
    for input in inputs {
        let same = match (&canonical_out, std::fs::canonicalize(input)) {
            (Some(out), Ok(inp)) => *out == inp,
            _ => output == *input,
        };
        if same {
            return Err(Error::OverwritesInput(output.to_path_buf()));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    #[test]
    fn two_writers_of_one_target_do_not_share_a_temporary_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.txt");
        let live = Arc::new(LiveFiles::new());
        let mut a = AtomicFile::create(&path, &live).unwrap();
        let mut b = AtomicFile::create(&path, &live).unwrap();
        assert_ne!(a.temp_path(), b.temp_path());
        a.writer().write_all(b"first").unwrap();
        b.writer().write_all(b"second").unwrap();
        a.commit().unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"first");
        b.commit().unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"second");
        // Nothing else is left in the directory.
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
        // Readable by others where the umask allows it, as any new file.
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let umask_allows_read = {
                let probe = dir.path().join("probe");
                std::fs::write(&probe, b"").unwrap();
                std::fs::metadata(&probe).unwrap().permissions().mode() & 0o044
            };
            let mode = std::fs::metadata(&path).unwrap().permissions().mode();
            assert_eq!(mode & 0o044, umask_allows_read, "{mode:o}");
        }
    }

    #[test]
    fn a_dropped_or_failed_write_leaves_the_target_and_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.txt");
        std::fs::write(&path, b"old").unwrap();
        let live = Arc::new(LiveFiles::new());
        let mut dropped = AtomicFile::create(&path, &live).unwrap();
        dropped.writer().write_all(b"partial").unwrap();
        drop(dropped);
        let failed = write_atomic(&path, &live, |w| {
            w.write_all(b"partial")?;
            Err(std::io::Error::other("disk full"))
        });
        assert!(failed.is_err());
        assert_eq!(std::fs::read(&path).unwrap(), b"old");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }
}
