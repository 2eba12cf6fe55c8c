//! Forza "Data Out": Sled (232 bytes), Motorsport Car Dash (311) or Horizon Car Dash (324);
//! the Sled part, read here, is the same in all three.
//!
//! From offset 0: s32 `IsRaceOn`, u32 timestamp (ms), three f32 engine speeds, then f32
//! triples in the car's frame (X right, Y up, Z forward): acceleration (20), velocity (32),
//! angular velocity (44; about X pitch, Y yaw, Z roll, rad/s), then f32 yaw, pitch, roll (56,
//! rad). The acceleration is taken without gravity (Turn 10 leaves it unstated; a car at rest
//! reads about zero in recorded packets), which is added from the car's attitude
//! (`R = Ry(yaw) Rx(pitch) Rz(roll)`); then (right, up, forward) to (forward, left, up).
//! `IsRaceOn = 0` (menus, pause) parks.
//!
//! Which packets are Forza's: one of the three sizes, `IsRaceOn` 0 or 1, and while racing the
//! timestamp (ms) advancing; the size stays the stream's.

use super::{Header, Rejection, f32_at, finite, rx, ry, rz, u32_at, vector_at, vehicle};
use crate::drive::Input;
use crate::math::{Real, Vector3};

/// The packet's layout (its size) and timestamp (ms, while racing), or why it is not Forza's.
pub(crate) fn header(bytes: &[u8]) -> Result<Header, Rejection> {
    if !matches!(bytes.len(), 232 | 311 | 324) {
        return Err(Rejection::Size);
    }
    let racing = match u32_at(bytes, 0) {
        0 => false,
        1 => true,
        _ => return Err(Rejection::Magic),
    };
    Ok(Header::fixed(
        bytes.len() as u32,
        racing.then(|| f64::from(u32_at(bytes, 4))),
    ))
}

/// Decodes one Data Out packet (`gravity` in m/s²).
///
/// # Errors
/// [`Rejection::Size`] for another size, [`Rejection::Magic`] for an `IsRaceOn` other than 0
/// or 1, [`Rejection::NotFinite`], [`Rejection::OutOfRange`].
pub fn decode(bytes: &[u8], gravity: Real) -> Result<Input, Rejection> {
    if !matches!(bytes.len(), 232 | 311 | 324) {
        return Err(Rejection::Size);
    }
    match u32_at(bytes, 0) {
        0 => return Ok(Input::Park),
        1 => {}
        _ => return Err(Rejection::Magic),
    }
    finite(&[f32_at(bytes, 8), f32_at(bytes, 12), f32_at(bytes, 16)])?;
    let accel = vector_at(bytes, 20);
    let omega = vector_at(bytes, 44);
    let (yaw, pitch, roll) = (f32_at(bytes, 56), f32_at(bytes, 60), f32_at(bytes, 64));
    let r = ry(yaw) * rx(pitch) * rz(roll);
    // Gravity's specific force (up, along Y of the world) seen from the car.
    let f = accel + r.transpose() * Vector3::y() * gravity;
    vehicle(
        Vector3::new(f.z, -f.x, f.y),
        Vector3::new(omega.z, -omega.x, omega.y),
    )
}
