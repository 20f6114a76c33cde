//! The one error type of the core.
//!
//! Every fallible function of the core returns [`Result`]. Variants that are a
//! consequence of what the caller asked for (a parameter out of range, a load that
//! lifts the tread off the road or bottoms it out, a contact that outgrows the
//! solution window) carry the name of the parameter to change and its allowed range;
//! the binding crate maps all of them to `tirering.ParameterError`. A failed
//! iteration carries its iteration count and final residual and becomes
//! `tirering.ConvergenceError`.

/// Errors of the tirering core.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// A parameter is NaN, infinite or outside its allowed range.
    #[error("parameter `{name}` = {value} is invalid: allowed {allowed}")]
    InvalidParameter {
        /// Parameter name as in the public API.
        name: String,
        /// The value given.
        value: f64,
        /// Human-readable allowed range, e.g. "finite and > 0".
        allowed: String,
    },
    /// The requested load or loaded radius leaves no node in contact.
    #[error(
        "parameter `{name}` = {value}: the tread lifts off the road (no node in contact); allowed {allowed}"
    )]
    LiftOff {
        /// `load` or `loaded_radius`.
        name: String,
        /// The value given.
        value: f64,
        /// Allowed range.
        allowed: String,
    },
    /// The tread compression reaches the local tread thickness at some node.
    #[error(
        "parameter `{name}` = {value}: the tread bottoms out (compression reaches the tread thickness); allowed {allowed}"
    )]
    BottomOut {
        /// `load` or `loaded_radius`.
        name: String,
        /// The value given.
        value: f64,
        /// Allowed range.
        allowed: String,
    },
    /// The contact patch reaches the edge of the solution window.
    #[error(
        "parameter `{name}` = {value}: the contact reaches the edge of the solution window; allowed {allowed}"
    )]
    WindowEdge {
        /// `window` (or the load that caused it).
        name: String,
        /// The value given.
        value: f64,
        /// Allowed range.
        allowed: String,
    },
    /// A named option took a value outside its set of choices (a string option, or a
    /// combination of keywords).
    #[error("parameter `{name}` = {value:?} is invalid: allowed {allowed}")]
    InvalidChoice {
        /// Parameter name as in the public API.
        name: String,
        /// The value given, as text.
        value: String,
        /// The choices allowed.
        allowed: String,
    },
    /// The call was interrupted (Ctrl-C) at a safe point; see [`crate::interrupt`].
    #[error("interrupted")]
    Interrupted,
    /// An iteration did not converge.
    #[error("{what} did not converge after {iterations} iterations (residual {residual:e})")]
    NoConvergence {
        /// Which iteration failed.
        what: String,
        /// Iterations done.
        iterations: usize,
        /// Final residual (metres for contact iterations, newtons for load control).
        residual: f64,
    },
}

impl Error {
    /// Name of the parameter at fault, for the variants that have one.
    pub fn parameter(&self) -> Option<&str> {
        match self {
            Error::InvalidParameter { name, .. }
            | Error::LiftOff { name, .. }
            | Error::BottomOut { name, .. }
            | Error::WindowEdge { name, .. }
            | Error::InvalidChoice { name, .. } => Some(name),
            Error::NoConvergence { .. } | Error::Interrupted => None,
        }
    }

    /// The variant's name (as listed in [`Error::KINDS`]): kept with a failed
    /// Monte-Carlo sample so that the reason stays structured.
    pub fn kind(&self) -> &'static str {
        match self {
            Error::InvalidParameter { .. } => "InvalidParameter",
            Error::LiftOff { .. } => "LiftOff",
            Error::BottomOut { .. } => "BottomOut",
            Error::WindowEdge { .. } => "WindowEdge",
            Error::InvalidChoice { .. } => "InvalidChoice",
            Error::Interrupted => "Interrupted",
            Error::NoConvergence { .. } => "NoConvergence",
        }
    }

    /// Every variant name, in declaration order.
    pub const KINDS: [&'static str; 7] = [
        "InvalidParameter",
        "LiftOff",
        "BottomOut",
        "WindowEdge",
        "InvalidChoice",
        "Interrupted",
        "NoConvergence",
    ];

    /// Shorthand for [`Error::InvalidChoice`].
    pub fn choice(name: &str, value: impl Into<String>, allowed: impl Into<String>) -> Self {
        Error::InvalidChoice {
            name: name.to_string(),
            value: value.into(),
            allowed: allowed.into(),
        }
    }

    /// Shorthand for [`Error::InvalidParameter`].
    pub fn invalid(name: &str, value: f64, allowed: impl Into<String>) -> Self {
        Error::InvalidParameter {
            name: name.to_string(),
            value,
            allowed: allowed.into(),
        }
    }
}

/// Result alias of the core.
pub type Result<T> = std::result::Result<T, Error>;

/// Check that a size-like input lies in `lo..=hi` (before anything is allocated).
///
/// The message states the range as `lo <= name <= hi` (no Rust range syntax).
pub fn size_in(name: &str, value: usize, lo: usize, hi: usize) -> Result<()> {
    if (lo..=hi).contains(&value) {
        Ok(())
    } else {
        Err(Error::invalid(
            name,
            value as f64,
            format!("an integer with {lo} <= {name} <= {hi}"),
        ))
    }
}

/// Check that `value` is finite and strictly positive.
pub fn positive(name: &str, value: f64) -> Result<()> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(Error::invalid(name, value, "finite and > 0"))
    }
}

/// Check that `value` is finite and non-negative.
pub fn non_negative(name: &str, value: f64) -> Result<()> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(Error::invalid(name, value, "finite and >= 0"))
    }
}

/// Check that `value` is finite.
pub fn finite(name: &str, value: f64) -> Result<()> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(Error::invalid(name, value, "finite"))
    }
}
