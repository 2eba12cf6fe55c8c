//! Per-effect gains on the vehicle's motion before the cueing, as a rig builder sets them in
//! SimTools or FlyPT Mover: `surge` scales the specific force's x (so its tilt coordination
//! too), `sway` its y, `heave` its part beyond gravity along z (`f_z = g + heave (f_z − g)`:
//! at 0 the seat feels no bump, at rest it still reads `g`), `roll`, `pitch` and `yaw` the
//! angular velocity about x, y and z (vehicle frame: x forward, y left, z up).

use crate::drive::Input;
use crate::math::Real;

/// The six gains, each 0 to [`Effects::MAX`] (1: the motion as the game sends it, 0: none).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Effects {
    /// Gain of the specific force along x (forward).
    pub surge: Real,
    /// Gain of the specific force along y (left).
    pub sway: Real,
    /// Gain of the specific force along z (up) beyond gravity.
    pub heave: Real,
    /// Gain of the angular velocity about x.
    pub roll: Real,
    /// Gain of the angular velocity about y.
    pub pitch: Real,
    /// Gain of the angular velocity about z.
    pub yaw: Real,
}

impl Default for Effects {
    fn default() -> Self {
        Self::ONE
    }
}

impl Effects {
    /// Every gain 1: the vehicle's motion unchanged.
    pub const ONE: Self = Self {
        surge: 1.0,
        sway: 1.0,
        heave: 1.0,
        roll: 1.0,
        pitch: 1.0,
        yaw: 1.0,
    };

    /// The largest gain.
    pub const MAX: Real = 2.0;

    /// The names of the gains, in the order of [`Effects::gains`].
    pub const NAMES: [&'static str; 6] = ["surge", "sway", "heave", "roll", "pitch", "yaw"];

    /// The gains in the order of [`Effects::NAMES`].
    #[must_use]
    pub fn gains(&self) -> [Real; 6] {
        [
            self.surge, self.sway, self.heave, self.roll, self.pitch, self.yaw,
        ]
    }

    /// Effects from gains in the order of [`Effects::NAMES`].
    #[must_use]
    pub fn from_gains(g: [Real; 6]) -> Self {
        Self {
            surge: g[0],
            sway: g[1],
            heave: g[2],
            roll: g[3],
            pitch: g[4],
            yaw: g[5],
        }
    }

    /// The first gain outside 0 to [`Effects::MAX`] (or not finite), by name.
    #[must_use]
    pub fn invalid(&self) -> Option<(&'static str, Real)> {
        Self::NAMES
            .into_iter()
            .zip(self.gains())
            .find(|(_, g)| !(g.is_finite() && (0.0..=Self::MAX).contains(g)))
    }

    /// The input with the gains applied (`gravity` in m/s², the part of `f_z` heave leaves
    /// alone); inputs other than vehicle motion pass unchanged.
    #[must_use]
    pub fn apply(&self, input: Input, gravity: Real) -> Input {
        match input {
            Input::Vehicle {
                specific_force: [fx, fy, fz],
                angular_velocity: [wx, wy, wz],
            } => Input::Vehicle {
                specific_force: [
                    self.surge * fx,
                    self.sway * fy,
                    gravity + self.heave * (fz - gravity),
                ],
                angular_velocity: [self.roll * wx, self.pitch * wy, self.yaw * wz],
            },
            other => other,
        }
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn gains_scale_their_own_channel_and_heave_keeps_gravity() {
        let e = Effects {
            surge: 0.0,
            heave: 0.5,
            yaw: 2.0,
            ..Effects::ONE
        };
        let out = e.apply(
            Input::Vehicle {
                specific_force: [-7.0, 3.0, 11.0],
                angular_velocity: [0.1, 0.2, 0.3],
            },
            9.0,
        );
        assert_eq!(
            out,
            Input::Vehicle {
                specific_force: [0.0, 3.0, 10.0],
                angular_velocity: [0.1, 0.2, 0.6],
            }
        );
        assert_eq!(e.apply(Input::Park, 9.0), Input::Park);
        assert_eq!(e.invalid(), None);
        assert_eq!(
            Effects {
                pitch: 2.5,
                ..Effects::ONE
            }
            .invalid(),
            Some(("pitch", 2.5))
        );
    }
}
