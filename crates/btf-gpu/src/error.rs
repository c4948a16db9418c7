//! The crate's typed error.

/// Errors of the GPU decoder, the CPU reference and their inputs.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    /// No wgpu adapter could be opened.
    #[error(
        "no GPU adapter found ({0}); on a machine without a GPU install the Vulkan software \
         rasterizer lavapipe: `apt-get install -y mesa-vulkan-drivers`"
    )]
    NoAdapter(String),
    /// The device request failed.
    #[error("could not open the GPU device: {0}")]
    Device(String),
    /// A parameter outside its allowed range.
    #[error("invalid {name} {value} (expected {expected})")]
    Parameter {
        /// The parameter.
        name: &'static str,
        /// The value given.
        value: String,
        /// What is allowed.
        expected: &'static str,
    },
    /// An array of the wrong length.
    #[error("{what} has {found} entries (expected {expected})")]
    Length {
        /// What the array holds.
        what: &'static str,
        /// Its length.
        found: usize,
        /// The length expected.
        expected: usize,
    },
    /// A non-finite value in an input.
    #[error("{what} #{index} is not finite ({value})")]
    NonFinite {
        /// Which input.
        what: &'static str,
        /// Index of the entry.
        index: usize,
        /// The value, printed.
        value: String,
    },
    /// An adapter feature the request needs is missing.
    #[error("the adapter lacks {0}")]
    MissingFeature(&'static str),
    /// Reading back a GPU buffer failed.
    #[error("GPU readback failed: {0}")]
    Readback(String),
    /// Writing an image failed.
    #[error("could not write image {path}: {message}")]
    Image {
        /// The file.
        path: String,
        /// The cause.
        message: String,
    },
    /// A filesystem error.
    #[error("{path}: {source}")]
    Io {
        /// The file or folder.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
}

/// Result with [`GpuError`].
pub type Result<T, E = GpuError> = std::result::Result<T, E>;

pub(crate) fn param(name: &'static str, value: impl ToString, expected: &'static str) -> GpuError {
    GpuError::Parameter {
        name,
        value: value.to_string(),
        expected,
    }
}
