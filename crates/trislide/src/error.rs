//! The crate's one error type, and the limit violations it reports ([`Violation`],
//! [`LimitKind`]).

use std::fmt;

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
    /// A description file (a machine, a plan, a motion) is not valid TOML, has unknown or
    /// missing keys, or a value that fails validation. `reason` names the key where there is
    /// one (`key mass.rod_kg: ...`).
    #[error("{origin}: {reason}")]
    InvalidDescription {
        /// Where the text came from: a file's path, or `built-in paper-optimum`.
        origin: String,
        /// What is wrong, and where.
        reason: String,
    },
    /// A file could not be read.
    #[error("cannot read {what} {path}: {reason}")]
    Unreadable {
        /// What the file was to hold, such as `platform description`.
        what: String,
        /// The file's path.
        path: String,
        /// The operating system's reason.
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
    /// them (see [`crate::kinematics::assembly_modes::assembly_modes`]).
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

/// The kinds of limit a pose can violate (SPEC.md "Inverse kinematics", reachability).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum LimitKind {
    /// `d_i < 0`: the carriage is before the start of its slideway.
    SlideMin,
    /// `d_i > S_i`: the carriage is past the end of its slideway.
    SlideMax,
    /// `l_i < l_min`.
    LegMin,
    /// `l_i > l_max`.
    LegMax,
    /// A spherical joint is bent beyond its cone angle.
    SphericalCone,
    /// A leg tilts below the tilt range.
    TiltMin,
    /// A leg tilts above the tilt range.
    TiltMax,
    /// Two legs come closer than the minimum clearance.
    Clearance,
}

impl LimitKind {
    /// Whether the limit is one of the optional `[limits]` of a description.
    #[must_use]
    pub fn is_optional(self) -> bool {
        matches!(
            self,
            Self::SphericalCone | Self::TiltMin | Self::TiltMax | Self::Clearance
        )
    }

    /// Whether the limit is a slideway travel limit.
    #[must_use]
    pub fn is_slide(self) -> bool {
        matches!(self, Self::SlideMin | Self::SlideMax)
    }

    /// Whether the limit's values are angles (radians) rather than lengths (metres).
    #[must_use]
    pub fn is_angle(self) -> bool {
        matches!(self, Self::SphericalCone | Self::TiltMin | Self::TiltMax)
    }

    /// The platform-description key that sets this limit.
    #[must_use]
    pub fn description_key(self) -> &'static str {
        match self {
            Self::SlideMin | Self::SlideMax => "slide_range_mm",
            Self::LegMin => "leg_min_length_mm",
            Self::LegMax => "leg_stroke_mm",
            Self::SphericalCone => "spherical_joint_cone_deg",
            Self::TiltMin | Self::TiltMax => "leg_tilt_range_deg",
            Self::Clearance => "leg_clearance_mm",
        }
    }
}

/// One violated limit: which, where, the value and the bound it crosses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Violation {
    /// Which limit.
    pub limit: LimitKind,
    /// The leg (1-based) it concerns.
    pub leg: usize,
    /// For [`LimitKind::Clearance`], the other leg (1-based).
    pub other_leg: Option<usize>,
    /// The value reached: metres, or radians when [`LimitKind::is_angle`].
    pub value: Real,
    /// The bound crossed, in the same unit.
    pub bound: Real,
}

impl Violation {
    /// By how much the bound is crossed (positive), metres or radians.
    #[must_use]
    pub fn excess(&self) -> Real {
        (self.value - self.bound).abs()
    }

    /// A short machine-readable name: `d1_min`, `l2_max`, `cone3`, `tilt1_min`,
    /// `clearance12`, ...
    #[must_use]
    pub fn code(&self) -> String {
        let (prefix, suffix) = self.code_affixes();
        match self.code_other_leg() {
            Some(other) => format!("{prefix}{}{other}{suffix}", self.leg),
            None => format!("{prefix}{}{suffix}", self.leg),
        }
    }

    /// The second leg number in [`Violation::code`]: the other leg of a clearance (0 if
    /// unknown), `None` for every other limit.
    #[must_use]
    pub fn code_other_leg(&self) -> Option<usize> {
        (self.limit == LimitKind::Clearance).then(|| self.other_leg.unwrap_or(0))
    }

    /// The pieces of [`Violation::code`] around the leg numbers: a prefix (`d`, `l`, `cone`,
    /// `tilt`, `clearance`) and a suffix (`_min`, `_max` or nothing). The code is the prefix,
    /// the leg, [`Violation::code_other_leg`] if any, and the suffix: for writing it without
    /// allocating.
    #[must_use]
    pub fn code_affixes(&self) -> (&'static str, &'static str) {
        match self.limit {
            LimitKind::SlideMin => ("d", "_min"),
            LimitKind::SlideMax => ("d", "_max"),
            LimitKind::LegMin => ("l", "_min"),
            LimitKind::LegMax => ("l", "_max"),
            LimitKind::SphericalCone => ("cone", ""),
            LimitKind::TiltMin => ("tilt", "_min"),
            LimitKind::TiltMax => ("tilt", "_max"),
            LimitKind::Clearance => ("clearance", ""),
        }
    }

    /// The value, bound and excess in display units (mm or degrees), and the unit's name.
    #[must_use]
    pub fn in_display_units(&self) -> (Real, Real, Real, &'static str) {
        if self.limit.is_angle() {
            (
                self.value.to_degrees(),
                self.bound.to_degrees(),
                self.excess().to_degrees(),
                "deg",
            )
        } else {
            (
                self.value * 1000.0,
                self.bound * 1000.0,
                self.excess() * 1000.0,
                "mm",
            )
        }
    }
}

impl Violation {
    /// Appends the sentence that [`Display`](fmt::Display) writes (`leg 1 length l1 = 764.853
    /// mm is above its maximum 735.088 mm by 29.765 mm`) to `out`, without the formatting
    /// machinery: the batch writes it for every violated limit of a million rows.
    pub fn write_message(&self, out: &mut String) {
        let (value, bound, excess, unit) = self.in_display_units();
        let i = self.leg;
        let (before, middle, after, side) = match self.limit {
            LimitKind::SlideMin => ("carriage ", " d", "", "below its minimum"),
            LimitKind::SlideMax => ("carriage ", " d", "", "above its maximum"),
            LimitKind::LegMin => ("leg ", " length l", "", "below its minimum"),
            LimitKind::LegMax => ("leg ", " length l", "", "above its maximum"),
            LimitKind::SphericalCone => ("spherical joint ", "", " angle", "beyond its cone"),
            LimitKind::TiltMin => ("leg ", "", " tilt", "below its minimum"),
            LimitKind::TiltMax => ("leg ", "", " tilt", "above its maximum"),
            LimitKind::Clearance => (
                "distance between legs ",
                " and ",
                "",
                "below the minimum clearance",
            ),
        };
        out.push_str(before);
        push_integer(out, i);
        match self.limit {
            LimitKind::SphericalCone | LimitKind::TiltMin | LimitKind::TiltMax => {}
            LimitKind::Clearance => {
                out.push_str(middle);
                push_integer(out, self.other_leg.unwrap_or(0));
            }
            _ => {
                out.push_str(middle);
                push_integer(out, i);
            }
        }
        out.push_str(after);
        out.push_str(" = ");
        push_fixed3(out, value);
        out.push(' ');
        out.push_str(unit);
        out.push_str(" is ");
        out.push_str(side);
        out.push(' ');
        push_fixed3(out, bound);
        out.push(' ');
        out.push_str(unit);
        out.push_str(" by ");
        push_fixed3(out, excess);
        out.push(' ');
        out.push_str(unit);
    }
}

impl fmt::Display for Violation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut message = String::with_capacity(96);
        self.write_message(&mut message);
        f.write_str(&message)
    }
}

fn push_integer(out: &mut String, n: usize) {
    push_decimal(out, n as u128);
}

/// Appends `n` in decimal.
fn push_decimal(out: &mut String, mut n: u128) {
    let mut digits = [0u8; 40];
    let mut k = digits.len();
    loop {
        k -= 1;
        digits[k] = b'0' + (n % 10) as u8;
        n /= 10;
        if n == 0 {
            break;
        }
    }
    out.extend(digits[k..].iter().map(|&d| char::from(d)));
}

/// Appends `v` as `format!("{v:.3}")` writes it: the exact binary value rounded to three
/// decimals, ties to even, the sign kept (`-0.000`). Exactly, in integers, for magnitudes
/// below 1e15; by the formatter beyond, and for what is not finite.
fn push_fixed3(out: &mut String, v: f64) {
    let magnitude = v.abs();
    if !v.is_finite() || magnitude >= 1e15 {
        use fmt::Write as _;
        let _ = write!(out, "{v:.3}");
        return;
    }
    // |v| = m · 2^e exactly, so 1000 |v| = (1000 m) · 2^e.
    let bits = magnitude.to_bits();
    let exponent = ((bits >> 52) & 0x7ff) as i32;
    let fraction = u128::from(bits & ((1u64 << 52) - 1));
    let (m, e) = if exponent == 0 {
        (fraction, -1074)
    } else {
        (fraction | (1u128 << 52), exponent - 1075)
    };
    let scaled = m * 1000;
    let thousandths: u128 = if e >= 0 {
        scaled << e
    } else {
        let shift = e.unsigned_abs();
        if shift >= 127 {
            0
        } else {
            let q = scaled >> shift;
            let r = scaled & ((1u128 << shift) - 1);
            let half = 1u128 << (shift - 1);
            if r > half || (r == half && q % 2 == 1) {
                q + 1
            } else {
                q
            }
        }
    };
    if v.is_sign_negative() {
        out.push('-');
    }
    push_decimal(out, thousandths / 1000);
    let frac = (thousandths % 1000) as u32;
    out.push('.');
    out.push(char::from(b'0' + (frac / 100) as u8));
    out.push(char::from(b'0' + (frac / 10 % 10) as u8));
    out.push(char::from(b'0' + (frac % 10) as u8));
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Three decimals written in integers are the formatter's `{:.3}`: ties (values that end
    /// in a 5 exactly), negative zero, tiny and huge values, subnormals.
    #[test]
    fn three_decimals_are_the_formatters() {
        let mut values = vec![0.0, -0.0, 0.0005, 0.0015, 0.0025, -0.0625, 1.0625, 2.5e-4];
        values.extend([
            5e-324,
            1e-300,
            999.9995,
            1e14 + 0.5,
            9.99e14,
            1e15,
            1e300,
            -7.25,
        ]);
        let mut state = 0x853c_49e6_748f_ea9bu64;
        for k in 0..400_000u32 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            values.push(match k % 4 {
                0 => f64::from_bits(state),
                1 => (state % 2_000_000) as f64 / 16.0 - 62_500.0,
                2 => (state >> 11) as f64 / (1u64 << 53) as f64 * 1000.0 - 500.0,
                _ => (state % 100_000) as f64 / 1000.0 + 0.0005,
            });
        }
        for v in values.into_iter().filter(|v| v.is_finite()) {
            let mut out = String::new();
            push_fixed3(&mut out, v);
            assert_eq!(out, format!("{v:.3}"), "{v:e}");
        }
    }
}
