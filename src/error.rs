//! The kernel's one error type. Every variant names what is at fault, so a host can tell a user which field,
//! ball or contact to look at.

use thiserror::Error;

#[derive(Debug, Clone, PartialEq, Error)]
pub enum Error {
    /// A user-supplied value is out of range, not finite, or inconsistent.
    #[error("invalid {field}: {reason}")]
    InvalidArgument { field: String, reason: String },

    /// A ball, wall or bond id that the world does not hold.
    #[error("unknown {what} id {id}")]
    NotFound { what: &'static str, id: u64 },

    /// The cycle could not advance without producing garbage; the state before `step` is kept.
    #[error("unstable at step {step}: {what}")]
    Unstable { step: u64, what: String },
}

impl Error {
    pub fn invalid(field: impl Into<String>, reason: impl Into<String>) -> Self {
        Error::InvalidArgument {
            field: field.into(),
            reason: reason.into(),
        }
    }

    /// The name of the offending input field, where there is one.
    pub fn field(&self) -> Option<&str> {
        match self {
            Error::InvalidArgument { field, .. } => Some(field),
            _ => None,
        }
    }
}

/// A rejected micro-parameter file keeps its message and the field it names.
impl From<crate::micro::MicroError> for Error {
    fn from(e: crate::micro::MicroError) -> Self {
        Error::invalid(e.field().unwrap_or("micro file"), e.to_string())
    }
}

impl From<crate::fit::FitError> for Error {
    fn from(e: crate::fit::FitError) -> Self {
        Error::invalid("fit", e.to_string())
    }
}

pub type Result<T> = std::result::Result<T, Error>;

/// Refuses NaN and infinities and, where asked, values that are not strictly positive.
pub fn finite(field: &str, x: f64) -> Result<f64> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(Error::invalid(field, format!("{x} is not a finite number")))
    }
}

pub fn positive(field: &str, x: f64) -> Result<f64> {
    if finite(field, x)? > 0.0 {
        Ok(x)
    } else {
        Err(Error::invalid(
            field,
            format!("{x} must be greater than zero"),
        ))
    }
}

/// A quantile: a number in [0, 1].
pub fn quantile(field: &str, q: f64) -> Result<f64> {
    if (0.0..=1.0).contains(&q) {
        Ok(q)
    } else {
        Err(Error::invalid(
            field,
            format!("{q} is not a quantile (in [0, 1])"),
        ))
    }
}

pub fn non_negative(field: &str, x: f64) -> Result<f64> {
    if finite(field, x)? >= 0.0 {
        Ok(x)
    } else {
        Err(Error::invalid(field, format!("{x} must not be negative")))
    }
}

pub fn finite_vector<V: crate::space::Vector>(field: &str, v: V) -> Result<V> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(Error::invalid(
            field,
            format!("{v:?} has a component that is not a finite number"),
        ))
    }
}
