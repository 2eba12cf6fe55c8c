//! BeamNG.drive MotionSim (`lua/vehicle/protocols/motionSim.lua`): 88 bytes, `BNG1`, then f32
//! triples (SI units): world position (4), world velocity (16), the car's acceleration
//! without gravity (28), the car's up vector in the world (40), roll, pitch and yaw (52, rad),
//! their rates (64, rad/s) and their accelerations (76).
//!
//! BeamNG's source negates its sensors' readings and the roll and yaw angles to match "the
//! standard for motion sims" without naming the axes. Taken here: the acceleration's x to the
//! car's right, y forward, z up (as motion-sim plugins read it: x sway, y surge, z heave); the
//! roll positive right side down, the pitch positive nose up; the rates in the same senses
//! (the yaw rate positive turning left). Gravity's specific force is added from the pitch and
//! the roll: `f = (a_y, −a_x, a_z) + g (sin θ, cos θ sin φ, cos θ cos φ)`, and
//! `ω = (roll rate, −pitch rate, yaw rate)`.

use super::{Header, Rejection, f32_at, gravity_felt, vector_at, vehicle};
use crate::drive::Input;
use crate::math::{Real, Vector3};

/// The packet's size, bytes.
pub const SIZE: usize = 88;

/// The packet's layout (one), or why it is not BeamNG's (MotionSim has no clock).
pub(crate) fn header(bytes: &[u8]) -> Result<Header, Rejection> {
    if bytes.len() != SIZE {
        return Err(Rejection::Size);
    }
    if &bytes[0..4] != b"BNG1" {
        return Err(Rejection::Magic);
    }
    Ok(Header::fixed(0, None))
}

/// Decodes one MotionSim packet (`gravity` in m/s²).
///
/// # Errors
/// [`Rejection::Size`], [`Rejection::Magic`] (not `BNG1`), [`Rejection::NotFinite`],
/// [`Rejection::OutOfRange`].
pub fn decode(bytes: &[u8], gravity: Real) -> Result<Input, Rejection> {
    if bytes.len() != SIZE {
        return Err(Rejection::Size);
    }
    if &bytes[0..4] != b"BNG1" {
        return Err(Rejection::Magic);
    }
    let a = vector_at(bytes, 28);
    let (roll, pitch) = (f32_at(bytes, 52), f32_at(bytes, 56));
    let rates = vector_at(bytes, 64);
    let f = Vector3::new(a.y, -a.x, a.z) + gravity_felt(pitch, roll, gravity);
    vehicle(f, Vector3::new(rates.x, -rates.y, rates.z))
}
