//! Games' telemetry packets to the vehicle motion the cueing takes: the specific force `a − g`
//! (m/s²) and the angular velocity (rad/s) at the driver, in the vehicle frame (x forward,
//! y left, z up; `fz = +g` at rest).
//!
//! - **Live for Speed OutSim** ([`Game::Lfs`]): `OutSimPack`, 64 bytes (68 with an `OutSim
//!   ID`), or `OutSimPack2` (`OutSim Opts` ≠ 0) with its main block. Heading, pitch and roll
//!   place the car in LFS's world frame (X right, Y forward, Z up at heading 0, heading
//!   anticlockwise from above): `R = Rz(heading) Rx(pitch) Ry(roll)` from the car's axes
//!   (right, forward, up). The acceleration and the angular velocity are world-frame; the
//!   acceleration leaves gravity out, so the specific force is `Rᵀ (a + g Z)`.
//! - **Forza "Data Out"** ([`Game::Forza`]): Sled (232 bytes), Motorsport Car Dash (311) or
//!   Horizon Car Dash (324); the Sled part is the same in all three. Acceleration and angular
//!   velocity are in the car's frame (X right, Y up, Z forward; angular X pitch, Y yaw, Z roll);
//!   the acceleration is taken without gravity (Turn 10 leaves it unstated; a car at rest reads
//!   about zero in recorded packets), which is added from the car's pitch and roll
//!   (`R = Ry(yaw) Rx(pitch) Rz(roll)`). `IsRaceOn = 0` (menus, pause) parks.
//!
//! A packet of another size, with a wrong magic, or with a value that is not finite is
//! rejected with its [`Rejection`]; nothing in a packet can make the loop fail.

use crate::drive::Input;
use crate::math::{Matrix3, Real, Vector3};

/// A game whose telemetry [`decode`] reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Game {
    /// Live for Speed OutSim.
    Lfs,
    /// Forza Motorsport and Forza Horizon Data Out.
    Forza,
}

impl Game {
    /// The names `--game` takes.
    pub const NAMES: [&'static str; 2] = ["lfs", "forza"];

    /// The game of a name.
    #[must_use]
    pub fn parse(name: &str) -> Option<Self> {
        match name {
            "lfs" => Some(Self::Lfs),
            "forza" => Some(Self::Forza),
            _ => None,
        }
    }
}

/// Why a packet was rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Rejection {
    /// Not a size the game sends.
    Size,
    /// A magic or header that is not the game's.
    Magic,
    /// A value that is not a finite number.
    NotFinite,
}

impl Rejection {
    /// Its name in reports.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Size => "size",
            Self::Magic => "magic",
            Self::NotFinite => "not_finite",
        }
    }
}

fn f32_at(bytes: &[u8], offset: usize) -> Real {
    let mut b = [0u8; 4];
    b.copy_from_slice(&bytes[offset..offset + 4]);
    Real::from(f32::from_le_bytes(b))
}

fn u32_at(bytes: &[u8], offset: usize) -> u32 {
    let mut b = [0u8; 4];
    b.copy_from_slice(&bytes[offset..offset + 4]);
    u32::from_le_bytes(b)
}

fn vector_at(bytes: &[u8], offset: usize) -> Vector3 {
    Vector3::new(
        f32_at(bytes, offset),
        f32_at(bytes, offset + 4),
        f32_at(bytes, offset + 8),
    )
}

fn rx(a: Real) -> Matrix3 {
    let (s, c) = a.sin_cos();
    Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)
}
fn ry(a: Real) -> Matrix3 {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
}
fn rz(a: Real) -> Matrix3 {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

fn vehicle(specific_force: [Real; 3], angular_velocity: [Real; 3]) -> Result<Input, Rejection> {
    if specific_force
        .iter()
        .chain(&angular_velocity)
        .all(|v| v.is_finite())
    {
        Ok(Input::Vehicle {
            specific_force,
            angular_velocity,
        })
    } else {
        Err(Rejection::NotFinite)
    }
}

/// The size of OutSimPack2's blocks before the main block, and the main block's, by the
/// `OutSim Opts` bits: 0x1 `LFST` (4), 0x2 ID (4), 0x4 time (4), 0x8 main (60), 0x10 inputs
/// (20), 0x20 drive (12), 0x40 distance (8), 0x80 wheels (160), 0x100 extra (8).
const OUTSIM2_BLOCKS: [(u32, usize); 9] = [
    (0x1, 4),
    (0x2, 4),
    (0x4, 4),
    (0x8, 60),
    (0x10, 20),
    (0x20, 12),
    (0x40, 8),
    (0x80, 160),
    (0x100, 8),
];

/// The offset of the OutSim main block (angular velocity first) in a packet, or why not.
fn lfs_main(bytes: &[u8]) -> Result<usize, Rejection> {
    match bytes.len() {
        64 | 68 => return Ok(4),
        _ => {}
    }
    // OutSimPack2: which options give this size, with `LFST` first when its bit is set.
    let tagged = bytes.len() >= 4 && &bytes[0..4] == b"LFST";
    for options in 0u32..0x200 {
        if options & 0x8 == 0 || (options & 0x1 != 0) != tagged {
            continue;
        }
        let size: usize = OUTSIM2_BLOCKS
            .iter()
            .filter(|(bit, _)| options & bit != 0)
            .map(|(_, s)| s)
            .sum();
        if size == bytes.len() {
            return Ok(OUTSIM2_BLOCKS
                .iter()
                .take_while(|(bit, _)| *bit != 0x8)
                .filter(|(bit, _)| options & bit != 0)
                .map(|(_, s)| s)
                .sum());
        }
    }
    if tagged {
        Err(Rejection::Size)
    } else if bytes.len() > 68 {
        Err(Rejection::Magic)
    } else {
        Err(Rejection::Size)
    }
}

/// Decodes one packet of `game` into a cueing input (`gravity` in m/s²).
///
/// # Errors
/// The [`Rejection`] of a packet that is not the game's or carries non-finite values.
pub fn decode(game: Game, bytes: &[u8], gravity: Real) -> Result<Input, Rejection> {
    match game {
        Game::Lfs => {
            let main = lfs_main(bytes)?;
            let omega = vector_at(bytes, main);
            let (heading, pitch, roll) = (
                f32_at(bytes, main + 12),
                f32_at(bytes, main + 16),
                f32_at(bytes, main + 20),
            );
            let accel = vector_at(bytes, main + 24);
            let r = rz(heading) * rx(pitch) * ry(roll);
            // Car axes (right, forward, up) to the vehicle frame (forward, left, up).
            let f = r.transpose() * (accel + Vector3::z() * gravity);
            let w = r.transpose() * omega;
            vehicle([f.y, -f.x, f.z], [w.y, -w.x, w.z])
        }
        Game::Forza => {
            if !matches!(bytes.len(), 232 | 311 | 324) {
                return Err(Rejection::Size);
            }
            if u32_at(bytes, 0) == 0 {
                return Ok(Input::Park);
            }
            let accel = vector_at(bytes, 20);
            let omega = vector_at(bytes, 44);
            let (yaw, pitch, roll) = (f32_at(bytes, 56), f32_at(bytes, 60), f32_at(bytes, 64));
            let r = ry(yaw) * rx(pitch) * rz(roll);
            // Gravity's specific force (up, along Y of the world) seen from the car.
            let up = r.transpose() * Vector3::y() * gravity;
            let f = accel + up;
            // Car axes (X right, Y up, Z forward) to the vehicle frame (forward, left, up).
            vehicle([f.z, -f.x, f.y], [omega.z, -omega.x, omega.y])
        }
    }
}
