//! The library's one error type: every user-facing error names the file and the problem.
use std::path::PathBuf;

/// Result with the crate's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Everything that can go wrong, each variant carrying the file it concerns where there is one.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Reading or writing a file failed. The OS error is part of the message and deliberately
    /// not a `source()`: chain printers (anyhow's `{:#}`) would print it a second time.
    #[error("{}: {error}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        error: std::io::Error,
    },
    /// A scene file (glTF, OBJ, MTL, TOML sidecar) is malformed or unsupported.
    /// `location` is a line (`line 12`) or a glTF path (`meshes[3].primitives[0]`) where known.
    #[error("{}{}: {message}", path.display(), location.as_ref().map(|l| format!(" ({l})")).unwrap_or_default())]
    Scene {
        /// The file.
        path: PathBuf,
        /// Where in the file, if known.
        location: Option<String>,
        /// What is wrong.
        message: String,
    },
    /// An image file (EXR, PNG, texture) is malformed, or lacks what is needed.
    #[error("{}: {message}", path.display())]
    Image {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// Embree reported an error (device creation, geometry, commit).
    #[error("Embree error {code}: {message}")]
    Embree {
        /// Embree's `RTCError` code.
        code: i32,
        /// Embree's message.
        message: String,
    },
    /// A parameter or setting is out of range or inconsistent.
    #[error("{0}")]
    Config(String),
    /// A render produced NaN or infinite values, or a user limit was exceeded.
    #[error("{0}")]
    Render(String),
    /// The caller's [`Progress`](crate::render::Progress) asked the render to stop; nothing
    /// was produced.
    #[error("interrupted")]
    Interrupted,
}

impl Error {
    /// A scene error without a location.
    pub fn scene(path: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        Error::Scene {
            path: path.into(),
            location: None,
            message: message.into(),
        }
    }
    /// A scene error at a location (line or glTF path).
    pub fn scene_at(
        path: impl Into<PathBuf>,
        location: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        Error::Scene {
            path: path.into(),
            location: Some(location.into()),
            message: message.into(),
        }
    }
    /// An image error.
    pub fn image(path: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        Error::Image {
            path: path.into(),
            message: message.into(),
        }
    }
    /// An I/O error on a path.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            error: source,
        }
    }
}

/// Run `f`, turning a panic inside it into `Err` with the panic's message (or `unknown` when
/// the payload is not a string): the last-resort guard around third-party decoders, so that
/// malformed input gives an error naming the file rather than taking the program down.
pub(crate) fn catch_panic<T>(
    f: impl FnOnce() -> T,
    unknown: &str,
) -> std::result::Result<T, String> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).map_err(|panic| {
        panic
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| panic.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| unknown.into())
    })
}
