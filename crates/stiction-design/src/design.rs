//! The top-level entry point: choose the defaults ([`crate::defaults`]), tune the structure
//! ([`crate::tuning`]) and check its exact discrete loop ([`crate::closed_loop`]).

use crate::error::DesignError;
use crate::optimum::{DampingOptimum, LoopMode};
use crate::plant::Drive;
use crate::request::{DEFAULT_MIN_DAMPING, DesignRequest, Structure, check_options};
use crate::tuning::Design;

/// Designs one structure: defaults, `TS`, Table I, discretization, and the exact-loop check.
///
/// Errors: invalid or inapplicable options (naming the field), `km < 0`, and, unless explicit gains
/// were given, [`DesignError::Unstable`] / [`DesignError::PoorlyDamped`] when the exact discrete
/// loop fails the acceptance rule.
pub fn design(req: &DesignRequest) -> Result<Design, DesignError> {
    let d = evaluate(req)?;
    if !d.forced {
        d.check.require(&req.structure.name())?;
    }
    Ok(d)
}

/// Like [`design`] but returns a design whose exact loop failed the acceptance rule instead of an
/// error; it is flagged (`check.accepted == false`). For reports and explorations: never put a
/// design into service without looking at [`Design::accepted`].
pub fn evaluate(req: &DesignRequest) -> Result<Design, DesignError> {
    check_options(req)?;
    let optimum = req.optimum.unwrap_or(DampingOptimum::for_mode(req.mode));
    DampingOptimum::try_new(optimum.d2, optimum.d3, optimum.d4)?;
    let min_damping = req.min_damping.unwrap_or(DEFAULT_MIN_DAMPING);
    let (filters, free) = crate::defaults::resolve(req, &optimum, min_damping)?;
    crate::tuning::tune(req, optimum, filters, free, min_damping)
}

/// The default design of every structure and estimator ([`Structure::ALL`]) for one drive and loop
/// mode, in that order; a structure whose default is refused keeps its error.
pub fn design_all(drive: &Drive, mode: LoopMode) -> Vec<(Structure, Result<Design, DesignError>)> {
    Structure::ALL
        .iter()
        .map(|&s| (s, design(&DesignRequest::new(*drive, mode, s))))
        .collect()
}
