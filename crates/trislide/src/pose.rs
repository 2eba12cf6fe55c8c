//! Poses of the platform and joint vectors of the machine.

use crate::error::{Error, Result};
use crate::math::{Matrix3, Real, Vector3, Vector6, rotation_from_euler};

/// A platform pose relative to home (SPEC.md "Frames, angles, units"): metres and radians.
///
/// `(x, y, z)` is the platform origin's displacement from its home position in `{B}`
/// (surge, sway, heave); `(roll, pitch, yaw)` are the Euler angles of
/// `R = Rz(yaw) Ry(pitch) Rx(roll)` (paper eq. 2). The platform origin in `{B}` is
/// `T = (x, y, Z_h + z)`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Pose {
    /// Surge, metres along x of `{B}`.
    pub x: Real,
    /// Sway, metres along y of `{B}`.
    pub y: Real,
    /// Heave, metres along z of `{B}` from the home height.
    pub z: Real,
    /// Roll φ about x, radians.
    pub roll: Real,
    /// Pitch θ about y, radians.
    pub pitch: Real,
    /// Yaw ψ about z, radians.
    pub yaw: Real,
}

impl Pose {
    /// The home pose: level, centred, at the home height.
    pub const HOME: Self = Self {
        x: 0.0,
        y: 0.0,
        z: 0.0,
        roll: 0.0,
        pitch: 0.0,
        yaw: 0.0,
    };

    /// A pose from metres and radians.
    #[must_use]
    pub const fn new(x: Real, y: Real, z: Real, roll: Real, pitch: Real, yaw: Real) -> Self {
        Self {
            x,
            y,
            z,
            roll,
            pitch,
            yaw,
        }
    }

    /// A pose from `[x_mm, y_mm, z_mm, roll_deg, pitch_deg, yaw_deg]`, the units of files and
    /// the command line.
    #[inline]
    #[must_use]
    pub fn from_mm_deg(values: [Real; 6]) -> Self {
        Self::new(
            values[0] / 1000.0,
            values[1] / 1000.0,
            values[2] / 1000.0,
            values[3].to_radians(),
            values[4].to_radians(),
            values[5].to_radians(),
        )
    }

    /// `[x_mm, y_mm, z_mm, roll_deg, pitch_deg, yaw_deg]`.
    #[inline]
    #[must_use]
    pub fn to_mm_deg(&self) -> [Real; 6] {
        [
            self.x * 1000.0,
            self.y * 1000.0,
            self.z * 1000.0,
            self.roll.to_degrees(),
            self.pitch.to_degrees(),
            self.yaw.to_degrees(),
        ]
    }

    /// `[x, y, z, roll, pitch, yaw]` in metres and radians.
    #[inline]
    #[must_use]
    pub fn to_array(&self) -> [Real; 6] {
        [self.x, self.y, self.z, self.roll, self.pitch, self.yaw]
    }

    /// A pose from `[x, y, z, roll, pitch, yaw]` in metres and radians.
    #[inline]
    #[must_use]
    pub fn from_array(v: [Real; 6]) -> Self {
        Self::new(v[0], v[1], v[2], v[3], v[4], v[5])
    }

    /// The rotation `R` from `{P}` to `{B}` (paper eq. 2).
    #[must_use]
    pub fn rotation(&self) -> Matrix3 {
        rotation_from_euler(self.roll, self.pitch, self.yaw)
    }

    /// The platform origin `T = (x, y, home_height + z)` in `{B}`, metres.
    #[must_use]
    pub fn origin(&self, home_height: Real) -> Vector3 {
        Vector3::new(self.x, self.y, home_height + self.z)
    }

    /// [`Error::InvalidInput`] naming `what.component` for the first component that is not
    /// finite.
    ///
    /// # Errors
    /// As said.
    #[inline]
    pub fn ensure_finite(&self, what: &str) -> Result<()> {
        if self.to_array().iter().all(|v| v.is_finite()) {
            return Ok(());
        }
        non_finite_error(what, self.first_non_finite())
    }

    /// The name of the first component that is not finite, if any.
    #[must_use]
    pub fn first_non_finite(&self) -> Option<&'static str> {
        const NAMES: [&str; 6] = ["x", "y", "z", "roll", "pitch", "yaw"];
        self.to_array()
            .iter()
            .position(|v| !v.is_finite())
            .map(|i| NAMES[i])
    }
}

/// The actuated joint vector `q = (d1, d2, d3, l1, l2, l3)`, metres.
///
/// `d_i` is carriage `i`'s distance from the start of its slideway; `l_i` is leg `i`'s length
/// from the revolute axis to the spherical joint's centre.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct JointVector {
    /// Carriage positions `d_i`, metres.
    pub slide: [Real; 3],
    /// Leg lengths `l_i`, metres.
    pub leg: [Real; 3],
}

impl JointVector {
    /// The column names of a joint vector in files, in order.
    pub const COLUMNS: [&'static str; 6] = ["d1_mm", "d2_mm", "d3_mm", "l1_mm", "l2_mm", "l3_mm"];

    /// A joint vector from `[d1, d2, d3, l1, l2, l3]` in metres.
    #[inline]
    #[must_use]
    pub fn from_array(v: [Real; 6]) -> Self {
        Self {
            slide: [v[0], v[1], v[2]],
            leg: [v[3], v[4], v[5]],
        }
    }

    /// A joint vector from `[d1_mm, .., l3_mm]`, the units of files.
    #[inline]
    #[must_use]
    pub fn from_mm(v: [Real; 6]) -> Self {
        Self::from_array(v.map(|x| x / 1000.0))
    }

    /// `[d1, d2, d3, l1, l2, l3]`, metres.
    #[inline]
    #[must_use]
    pub fn to_array(&self) -> [Real; 6] {
        [
            self.slide[0],
            self.slide[1],
            self.slide[2],
            self.leg[0],
            self.leg[1],
            self.leg[2],
        ]
    }

    /// `[d1_mm, .., l3_mm]`.
    #[inline]
    #[must_use]
    pub fn to_mm(&self) -> [Real; 6] {
        self.to_array().map(|x| x * 1000.0)
    }

    /// As a nalgebra 6-vector, metres.
    #[must_use]
    pub fn to_vector(&self) -> Vector6 {
        Vector6::from_column_slice(&self.to_array())
    }

    /// From a nalgebra 6-vector, metres.
    #[must_use]
    pub fn from_vector(v: &Vector6) -> Self {
        Self::from_array([v[0], v[1], v[2], v[3], v[4], v[5]])
    }

    /// [`Error::InvalidInput`] naming `what.component` for the first component that is not
    /// finite.
    ///
    /// # Errors
    /// As said.
    pub fn ensure_finite(&self, what: &str) -> Result<()> {
        non_finite_error(what, self.first_non_finite())
    }

    /// The name (`d1`..`l3`) of the first component that is not finite, if any.
    #[must_use]
    pub fn first_non_finite(&self) -> Option<&'static str> {
        const NAMES: [&str; 6] = ["d1", "d2", "d3", "l1", "l2", "l3"];
        self.to_array()
            .iter()
            .position(|v| !v.is_finite())
            .map(|i| NAMES[i])
    }
}

fn non_finite_error(what: &str, name: Option<&'static str>) -> Result<()> {
    match name {
        Some(name) => Err(Error::InvalidInput {
            what: format!("{what}.{name}"),
            reason: "must be a finite number".into(),
        }),
        None => Ok(()),
    }
}
