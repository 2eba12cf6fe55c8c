//! The rules both front ends' batches follow, so that `trislide ik|fk --input` and the Python
//! package's `ik` and `fk` give the same answers: when a forward-kinematics row continues the
//! previous one, how a row's violated limits are written, and the names of a trajectory's
//! rate and acceleration columns.

use crate::error::Violation;
use crate::pose::JointVector;

/// Joint distance (mm) under which a batch FK row continues from the previous row's pose.
pub const WARM_START_MM: f64 = 10.0;

/// Whether a batch FK row whose joints are `next` continues from the previous solved row's
/// `previous` (every joint within [`WARM_START_MM`]), rather than starting from the guess.
#[must_use]
pub fn continues(previous: &JointVector, next: &JointVector) -> bool {
    previous
        .to_mm()
        .iter()
        .zip(next.to_mm())
        .all(|(a, b)| (a - b).abs() <= WARM_START_MM)
}

/// The violations as one CSV cell: `code=excess unit` joined by `;` (for example
/// `d2_max=3.25mm;cone1=1.2deg`, the excess in mm or degrees rounded to 1e-6 and written as
/// `Display` writes it), empty when there are none.
#[must_use]
pub fn violations_cell(violations: &[Violation]) -> String {
    violations
        .iter()
        .map(|v| {
            let (_, _, excess, unit) = v.in_display_units();
            format!("{}={}{unit}", v.code(), (excess * 1e6).round() / 1e6)
        })
        .collect::<Vec<_>>()
        .join(";")
}

/// Pose rate columns of a trajectory, mm/s and deg/s.
pub const RATE_COLUMNS: [&str; 6] = [
    "vx_mm_s",
    "vy_mm_s",
    "vz_mm_s",
    "vroll_deg_s",
    "vpitch_deg_s",
    "vyaw_deg_s",
];

/// Pose acceleration columns of a trajectory, mm/s² and deg/s².
pub const ACCELERATION_COLUMNS: [&str; 6] = [
    "ax_mm_s2",
    "ay_mm_s2",
    "az_mm_s2",
    "aroll_deg_s2",
    "apitch_deg_s2",
    "ayaw_deg_s2",
];
