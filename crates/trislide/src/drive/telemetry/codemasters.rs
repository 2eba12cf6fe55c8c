//! The legacy Codemasters UDP array (`extradata="3"` in `hardware_settings_config.xml`):
//! DiRT Rally, DiRT Rally 2.0, DiRT 4, GRID. 66 f32 (264 bytes), field `i` at byte `4 i`: 0 run
//! time (s), 4-6 world position, 7 speed, 8-10 world velocity, 11-13 the car's unit right
//! axis ("roll vector") and 14-16 its unit forward axis ("pitch vector") in the world, ...,
//! 25-28 the wheels' speeds (rear left, rear right, front left, front right), ..., 34 lateral
//! and 35 longitudinal g-force (g), ...
//!
//! No official layout exists; the fields are the community loggers'. Their senses are taken
//! from a recorded stage (`tests/fixtures/games`, DiRT Rally 2.0): the world is right-handed
//! and Y-up, X to the left and Z forward at heading 0 (read as (Z, X, Y): forward, left, up),
//! for in it the forward axis turns towards +X exactly when the right wheels run faster than
//! the left, the outer wheels of a left turn; the roll vector is then the car's right axis
//! (forward × roll vector points down), and the car's up axis is forward × left. The lateral
//! g-force is the acceleration to the car's left (it follows the speed times that yaw rate),
//! the longitudinal positive accelerating (it follows the speed's rate of change), as
//! Codemasters' F1 games give them. The array has no vertical g-force and no angular
//! velocity: the vertical specific force is gravity's share on the car's up axis, and the
//! angular velocity the rotation between the last two packets' attitudes over their run-time
//! difference (zero for the first packet or after a gap over 0.2 s).
//!
//! Which packets are the array: 264 bytes, the run time advancing (a restarted stage is taken
//! once the stream stops), the right and forward axes unit directions at right angles
//! (within 0.05), and the angular velocity they give within range. The specific force:
//! `f = (g long, g lat, g u_z)`.

use super::{Header, Rejection, f32_at, vehicle};
use crate::drive::Input;
use crate::math::{Matrix3, Real, Rotation3, Vector3};

/// The packet's size, bytes.
pub const SIZE: usize = 264;

/// What the decoder keeps between packets: the last packet's run time (s) and attitude
/// (columns the car's forward, left and up axes in the right-handed world).
#[derive(Debug, Clone, Copy, Default)]
pub struct State {
    last: Option<(Real, Matrix3)>,
}

fn world(bytes: &[u8], field: usize) -> Vector3 {
    // The world's X left, Y up, Z forward at heading 0, as (forward, left, up).
    let (x, y, z) = (
        f32_at(bytes, 4 * field),
        f32_at(bytes, 4 * field + 4),
        f32_at(bytes, 4 * field + 8),
    );
    Vector3::new(z, x, y)
}

/// The attitude from the right and forward axes, made orthonormal (Gram-Schmidt on the
/// forward axis first), or `None` when they are degenerate.
fn attitude(right: Vector3, forward: Vector3) -> Option<Matrix3> {
    let forward = forward.try_normalize(1e-6)?;
    let left = (-right - forward * forward.dot(&-right)).try_normalize(1e-6)?;
    let up = forward.cross(&left);
    Some(Matrix3::from_columns(&[forward, left, up]))
}

/// The packet's layout (one) and run time (s), or why it is not the array.
pub(crate) fn header(bytes: &[u8]) -> Result<Header, Rejection> {
    if bytes.len() != SIZE {
        return Err(Rejection::Size);
    }
    let time = f32_at(bytes, 0);
    if !time.is_finite() {
        return Err(Rejection::NotFinite);
    }
    Ok(Header::fixed(0, Some(time)))
}

/// Decodes one packet (`gravity` in m/s², the size of the g-forces' g).
///
/// # Errors
/// [`Rejection::Size`], [`Rejection::NotFinite`], [`Rejection::OutOfRange`] (also for axes
/// that are not unit directions at right angles).
pub fn decode(state: &mut State, bytes: &[u8], gravity: Real) -> Result<Option<Input>, Rejection> {
    if bytes.len() != SIZE {
        return Err(Rejection::Size);
    }
    let time = f32_at(bytes, 0);
    let (right, forward) = (world(bytes, 11), world(bytes, 14));
    if !time.is_finite() || right.iter().chain(forward.iter()).any(|v| !v.is_finite()) {
        return Err(Rejection::NotFinite);
    }
    let unit = |v: Vector3| (v.norm() - 1.0).abs() <= 0.05;
    if !unit(right) || !unit(forward) || right.dot(&forward).abs() > 0.05 {
        return Err(Rejection::OutOfRange);
    }
    let r = attitude(right, forward).ok_or(Rejection::OutOfRange)?;
    let omega = match state.last {
        Some((t0, r0)) if time > t0 && time - t0 <= 0.2 => {
            let step = Rotation3::from_matrix_unchecked(r0.transpose() * r);
            step.scaled_axis() / (time - t0)
        }
        _ => Vector3::zeros(),
    };
    let (lateral, longitudinal) = (f32_at(bytes, 4 * 34), f32_at(bytes, 4 * 35));
    let f = Vector3::new(
        longitudinal * gravity,
        lateral * gravity,
        r[(2, 2)] * gravity,
    );
    let input = vehicle(f, omega)?;
    state.last = Some((time, r));
    Ok(Some(input))
}
