//! The error type of this crate: what went wrong, in the words a user reads, with the cause.

use std::fmt::Display;

/// Why a batch operation failed. Every variant displays as one sentence; the cause (an I/O
/// error, a parse error) is its [`std::error::Error::source`], so a caller that prints the
/// chain (`anyhow`'s `{:#}`) shows `what: cause`.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Bad input or an output directory that cannot be used: the message says which and why.
    #[error("{0}")]
    Invalid(String),
    /// A scenario that breaks a rule of the simulation: the key and the reason (a caller that
    /// knows the scenario's file can name the line).
    #[error("{0}")]
    Scenario(phaseswarm_core::scenario::ValidationError),
    /// An operation failed (a file that cannot be read, written or renamed, a worker pool that
    /// cannot start): `context` says which, `source` why.
    #[error("{context}")]
    Failed {
        /// What was being done.
        context: String,
        /// The cause.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync + 'static>,
    },
}

/// `Result` with this crate's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// An [`Error::Invalid`] with `msg`.
pub fn bad(msg: impl Into<String>) -> Error {
    Error::Invalid(msg.into())
}

/// Context for fallible results and options, as `anyhow::Context` gives it.
pub trait Context<T> {
    /// Wrap the error (or absence) with `context`.
    fn context(self, context: impl Display) -> Result<T>;
    /// Wrap the error (or absence) with the context `f` makes.
    fn with_context<C: Display>(self, f: impl FnOnce() -> C) -> Result<T>;
}

impl<T, E: std::error::Error + Send + Sync + 'static> Context<T> for std::result::Result<T, E> {
    fn context(self, context: impl Display) -> Result<T> {
        self.map_err(|source| failed(context, source))
    }
    fn with_context<C: Display>(self, f: impl FnOnce() -> C) -> Result<T> {
        self.map_err(|source| failed(f(), source))
    }
}

impl<T> Context<T> for Option<T> {
    fn context(self, context: impl Display) -> Result<T> {
        self.ok_or_else(|| Error::Invalid(context.to_string()))
    }
    fn with_context<C: Display>(self, f: impl FnOnce() -> C) -> Result<T> {
        self.ok_or_else(|| Error::Invalid(f().to_string()))
    }
}

/// An [`Error::Failed`]: `source` while doing `context`.
pub fn failed(
    context: impl Display,
    source: impl std::error::Error + Send + Sync + 'static,
) -> Error {
    Error::Failed {
        context: context.to_string(),
        source: Box::new(source),
    }
}

impl From<phaseswarm_scenario::ScenarioError> for Error {
    fn from(e: phaseswarm_scenario::ScenarioError) -> Self {
        Error::Invalid(e.to_string())
    }
}

impl From<String> for Error {
    fn from(msg: String) -> Self {
        Error::Invalid(msg)
    }
}

impl From<&str> for Error {
    fn from(msg: &str) -> Self {
        Error::Invalid(msg.to_string())
    }
}

/// `return Err(Error::Invalid(format!(…)))`, or `return Err(e.into())` for one expression.
macro_rules! bail {
    ($fmt:literal $($arg:tt)*) => {
        return Err($crate::Error::Invalid(format!($fmt $($arg)*)))
    };
    ($e:expr) => {
        return Err($crate::Error::from($e))
    };
}

/// `Error::Invalid(format!(…))`.
macro_rules! invalid {
    ($fmt:literal $($arg:tt)*) => {
        $crate::Error::Invalid(format!($fmt $($arg)*))
    };
}

pub(crate) use {bail, invalid};

#[cfg(feature = "parquet")]
impl From<parquet::errors::ParquetError> for Error {
    fn from(e: parquet::errors::ParquetError) -> Self {
        failed("cannot write a Parquet file", e)
    }
}
