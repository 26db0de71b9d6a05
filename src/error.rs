//! The library's error type: every fallible public function returns [`Error`].
//!
//! Variants name what was wrong with the input, so that a caller can print
//! one clear line; [`Error::category`] sorts them into the input's fault,
//! a missing GPU, and the rest, which is what a CLI's exit code or a
//! binding's exception class is chosen from.

use std::path::PathBuf;

/// Everything that can go wrong in the library.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A scene, sphere, light or receiver value is invalid; the message names the field.
    #[error("invalid input: {0}")]
    InvalidInput(String),

    /// The light is inside or on the sphere, where no reflection is defined.
    #[error(
        "the light is inside or on the sphere (distance from the centre {} radii, must be > 1)",
        short_f64(*.distance)
    )]
    LightInsideSphere {
        /// Distance of the light from the sphere centre, in radii.
        distance: f64,
    },

    /// A receiver row of an input file is not finite.
    #[error("{path}: row {row} is not finite: {values:?}")]
    NonFiniteReceiver {
        /// File the row came from.
        path: PathBuf,
        /// Zero-based row index.
        row: usize,
        /// The offending row.
        values: [f64; 3],
    },

    /// An input file could not be read or parsed.
    #[error("{path}: {message}")]
    BadFile {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        message: String,
    },

    /// A scene file has an invalid value; `field` names it as a TOML path
    /// (e.g. `lights[0].position`).
    #[error("{scene}: {field}: {message}")]
    Scene {
        /// The scene's file name (or `built-in default`).
        scene: String,
        /// The offending field.
        field: String,
        /// What is wrong with it.
        message: String,
    },

    /// An output could not be written.
    #[error("cannot write {path}: {}", innermost(.error))]
    Write {
        /// The output file.
        path: PathBuf,
        /// The underlying I/O error (in the message, so not also a source).
        error: std::io::Error,
    },

    /// An I/O error not yet tied to a file; [`Error::with_path`] names it.
    #[error("{0}")]
    Io(#[from] std::io::Error),

    /// The output path is also an input of this run.
    #[error("refusing to overwrite the input file {0}")]
    OverwritesInput(PathBuf),

    /// No GPU adapter of the requested backend could be found.
    #[error("no {backend} GPU adapter found")]
    NoAdapter {
        /// The backends that were asked for.
        backend: String,
    },

    /// [`Backend::Gpu`](crate::Backend::Gpu) was asked for, and no
    /// [`GpuSolver`](crate::GpuSolver) was given to run it on.
    #[error("the GPU backend was asked for, and no GPU solver was given")]
    NoGpuGiven,

    /// The adapter refused to create a device.
    #[error("cannot create a GPU device: {0}")]
    RequestDevice(#[from] wgpu::RequestDeviceError),

    /// The adapter lacks a feature that the requested kernel needs.
    #[error("the GPU adapter lacks {0}")]
    MissingFeature(String),

    /// The GPU did not finish in time, or the device was lost.
    #[error("GPU wait failed: {0}")]
    Poll(#[from] wgpu::PollError),

    /// Reading a result buffer back from the GPU failed.
    #[error("GPU readback failed: {0}")]
    Readback(String),

    /// wgpu reported a validation or out-of-memory error.
    #[error("GPU error: {0}")]
    Gpu(String),

    /// The kernel wrote a status code that is none of 0, 1, 2 (a bug, or a
    /// buffer that the kernel did not write).
    #[error("the kernel wrote status code {0}, which is none of 0 (lit), 1 (shadowed), 2 (inside)")]
    BadStatus(u32),

    /// A generated shader variant failed to parse or validate (a bug in the crate).
    #[error("shader variant {variant}: {message}")]
    Shader {
        /// Name of the variant.
        variant: String,
        /// The naga diagnostic.
        message: String,
    },
}

impl Error {
    /// An [`Error::Io`] as an [`Error::Write`] of the output `path`; any
    /// other error unchanged.
    ///
    /// ```
    /// use alhazen::Error;
    /// let e = Error::from(std::io::Error::other("disk full")).with_path("out.npz".as_ref());
    /// assert_eq!(e.to_string(), "cannot write out.npz: disk full");
    /// ```
    pub fn with_path(self, path: &std::path::Path) -> Error {
        match self {
            Error::Io(error) => Error::Write {
                path: path.to_path_buf(),
                error: io_error_once(error),
            },
            e => e,
        }
    }

    /// [`Error::BadFile`] for the file at `path`.
    pub fn bad_file(path: &std::path::Path, message: impl Into<String>) -> Error {
        Error::BadFile {
            path: path.to_path_buf(),
            message: message.into(),
        }
    }

    /// Whose fault the error is: the input's, the machine's GPU's, or
    /// neither.
    ///
    /// ```
    /// use alhazen::{Error, ErrorCategory};
    /// let bad = Error::InvalidInput("radius -1 is not > 0".into());
    /// assert_eq!(bad.category(), ErrorCategory::Input);
    /// let none = Error::NoAdapter { backend: "vulkan".into() };
    /// assert_eq!(none.category(), ErrorCategory::NoGpu);
    /// ```
    pub fn category(&self) -> ErrorCategory {
        match self {
            Error::InvalidInput(_)
            | Error::LightInsideSphere { .. }
            | Error::NonFiniteReceiver { .. }
            | Error::BadFile { .. }
            | Error::Scene { .. }
            | Error::OverwritesInput(_) => ErrorCategory::Input,
            Error::NoAdapter { .. }
            | Error::NoGpuGiven
            | Error::RequestDevice(_)
            | Error::MissingFeature(_) => ErrorCategory::NoGpu,
            _ => ErrorCategory::Other,
        }
    }
}

/// What [`Error::category`] sorts an error into.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum ErrorCategory {
    /// The input is wrong: a value, a file, a scene field, an output that
    /// is also an input. Running again with the same input fails again.
    Input,
    /// No usable GPU: no adapter, no device, or an adapter without a
    /// feature the request needs.
    NoGpu,
    /// Anything else: an I/O failure, a GPU error during a run, a bug.
    Other,
}

/// The innermost I/O error's message: `tempfile` wraps each error of a
/// temporary file with "at path .NAME.XXXXXX.tmp", zip and npyz wrap theirs
/// again; the user's message names the output instead.
fn innermost(e: &std::io::Error) -> String {
    let mut message = e.to_string();
    let mut cause: Option<&(dyn std::error::Error + 'static)> = e.get_ref().map(|r| r as _);
    while let Some(c) = cause {
        if let Some(io) = c.downcast_ref::<std::io::Error>() {
            message = io.to_string();
        }
        cause = c.source();
    }
    message
}

/// An I/O error whose message says its cause once: one that wraps another
/// error (as zip and npyz wrap `std::io::Error`) is replaced by the inner one.
fn io_error_once(e: std::io::Error) -> std::io::Error {
    match e
        .get_ref()
        .and_then(|inner| inner.downcast_ref::<std::io::Error>())
    {
        Some(inner) => std::io::Error::new(inner.kind(), inner.to_string()),
        None => e,
    }
}

/// An I/O error of reading an input, said once and in words: for the kinds
/// a user meets, without the "(os error N)" that `std::io::Error` appends.
#[cfg(feature = "render")]
pub(crate) fn io_message(e: &std::io::Error) -> String {
    match e.kind() {
        std::io::ErrorKind::UnexpectedEof => "truncated: the data ends early".into(),
        std::io::ErrorKind::NotFound => "no such file".into(),
        std::io::ErrorKind::PermissionDenied => "permission denied".into(),
        std::io::ErrorKind::IsADirectory => "is a directory".into(),
        _ => e.to_string(),
    }
}

/// One number for a message: the shortest round-trip form (at most 17
/// significant digits), in exponent notation when that is shorter, so that
/// 1e-200 prints as `1e-200`, not as 200 digits.
pub(crate) fn short_f64(x: f64) -> String {
    let plain = format!("{x}");
    let exp = format!("{x:e}");
    if plain.len() <= exp.len() { plain } else { exp }
}

/// Shorthand for results of this crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_print_numbers_in_short_form() {
        let e = Error::LightInsideSphere { distance: 3e-300 };
        assert_eq!(
            e.to_string(),
            "the light is inside or on the sphere (distance from the centre 3e-300 radii, must be > 1)"
        );
        assert_eq!(short_f64(0.5), "0.5");
        assert_eq!(short_f64(1e300), "1e300");
        assert_eq!(short_f64(-1.0), "-1");
    }
}
