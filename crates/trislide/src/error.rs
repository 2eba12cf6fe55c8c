//! The crate's one error type.

use crate::kinematics::Violation;
use crate::math::Real;

/// Everything that can go wrong in a trislide computation.
///
/// Each variant carries what a user needs to see what is wrong and where. Lengths are in
/// metres and angles in radians, as everywhere in the library; `Display` speaks millimetres
/// and degrees for people.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A platform description is inconsistent. `field` is the key of the platform
    /// description file that is wrong (for example `geometry.leg_stroke_mm`).
    #[error("invalid platform: {field}: {reason}")]
    InvalidPlatform {
        /// The description key at fault.
        field: String,
        /// Why it is wrong.
        reason: String,
    },
    /// An input value (a pose, a joint vector, a guess) is not usable, such as NaN.
    #[error("invalid input: {what}: {reason}")]
    InvalidInput {
        /// Which input, such as `pose.roll`.
        what: String,
        /// Why it is wrong.
        reason: String,
    },
    /// The joint vector has no forward-kinematics solution at all, or not a finite set of
    /// them (see [`crate::assembly_modes::assembly_modes`]).
    #[error("no assembly: {reason}")]
    NoAssembly {
        /// Why, in words.
        reason: String,
    },
    /// The pose or joint vector is outside the machine's limits.
    #[error("unreachable: {}", format_violations(.violations))]
    Unreachable {
        /// Every limit that is violated, with its margin.
        violations: Vec<Violation>,
    },
    /// An iterative solver stopped before meeting its tolerance.
    #[error(
        "not converged after {iterations} iterations: residual {:.3e} mm (the joint vector may have no \
         assembly near the guess; try another guess)",
        .residual * 1000.0
    )]
    NotConverged {
        /// Iterations done.
        iterations: usize,
        /// Largest constraint error left, metres.
        residual: Real,
    },
    /// A matrix that had to be inverted is singular or nearly so (the machine is at or near a
    /// singular configuration).
    #[error(
        "singular configuration: Jacobian condition number {condition:.3e} (the platform has an \
         uncontrolled motion or a leg has lost its direction here)"
    )]
    Singular {
        /// Condition number of the matrix (infinite when exactly singular).
        condition: Real,
    },
}

fn format_violations(violations: &[Violation]) -> String {
    violations
        .iter()
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join("; ")
}

/// The crate's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;
