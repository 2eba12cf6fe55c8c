//! X-Plane 10, 11 and 12 over UDP, two ways (after X-Plane's "Exchanging Data with X-Plane"):
//! - **`DATA` output** (Settings › Data Output, "Network via UDP" ticked for the groups, sent
//!   to trislide's address): `DATA`, one byte, then blocks of 36 bytes, each an s32 group
//!   index and 8 f32. Read: group 4 (Mach, VVI, g-loads: the normal, axial and side g-load in
//!   values 4, 5 and 6) and group 16 (angular velocities Q, P, R in values 0, 1, 2, rad/s).
//! - **`RREF` answers**: trislide subscribes itself ([`subscription`] for each of
//!   [`DATAREFS`], sent to the sim's port 49000) and X-Plane answers with `RREF`, one byte,
//!   then pairs of an s32 index and an f32 value: the g-loads and the body rates P, Q, R
//!   (deg/s).
//!
//! X-Plane's body axes are the aircraft's (x forward, y right, z down): P is positive right
//! wing down, Q nose up, R nose right, so `ω = (P, −Q, −R)`. The g-loads are the load factors a
//! pilot's g-meter reads (normal about 1 in level flight); taken with the axial positive
//! forward (accelerating) and the side positive to the right: `f = g (axial, −side, normal)`.
//! An input comes once g-loads have; the rates are zero until they come.
//!
//! Which packets are X-Plane's: `DATA` or `RREF` (the stream keeps the first one's), whole
//! blocks or pairs, at least one group or dataref read here; X-Plane's packets carry no clock.

use super::{Header, Rejection, f32_at, finite, i32_at, vehicle};
use crate::drive::Input;
use crate::math::{Real, Vector3};

/// The datarefs trislide subscribes to, by their `RREF` index: the g-loads (g) and the body
/// rates (deg/s).
pub const DATAREFS: [&str; 6] = [
    "sim/flightmodel/forces/g_nrml",
    "sim/flightmodel/forces/g_axil",
    "sim/flightmodel/forces/g_side",
    "sim/flightmodel/position/P",
    "sim/flightmodel/position/Q",
    "sim/flightmodel/position/R",
];

/// The `RREF` request (413 bytes) subscribing to `DATAREFS[index]` at `rate_hz` answers a
/// second (0 stops it): `RREF\0`, s32 rate, s32 index, the dataref's name in 400 bytes.
#[must_use]
pub fn subscription(index: usize, rate_hz: i32) -> Vec<u8> {
    let mut packet = Vec::with_capacity(413);
    packet.extend_from_slice(b"RREF\0");
    packet.extend_from_slice(&rate_hz.to_le_bytes());
    packet.extend_from_slice(&i32::try_from(index).unwrap_or(0).to_le_bytes());
    let mut name = [0u8; 400];
    let path = DATAREFS.get(index).map_or(&b""[..], |d| d.as_bytes());
    name[..path.len()].copy_from_slice(path);
    packet.extend_from_slice(&name);
    packet
}

/// What the decoder keeps between packets: the latest g-loads (normal, axial, side; g) and
/// body rates (P, Q, R; rad/s).
#[derive(Debug, Clone, Copy, Default)]
pub struct State {
    g_load: Option<[Real; 3]>,
    rates: [Real; 3],
}

impl State {
    fn input(&self, gravity: Real) -> Result<Option<Input>, Rejection> {
        let Some([normal, axial, side]) = self.g_load else {
            return Ok(None);
        };
        let [p, q, r] = self.rates;
        vehicle(
            Vector3::new(axial, -side, normal) * gravity,
            Vector3::new(p, -q, -r),
        )
        .map(Some)
    }
}

/// The packet's layout (`DATA` 1, `RREF` 2), or why it is not X-Plane's.
pub(crate) fn header(bytes: &[u8]) -> Result<Header, Rejection> {
    match bytes.get(0..4) {
        Some(b"DATA") => Ok(Header::fixed(1, None)),
        Some(b"RREF") => Ok(Header::fixed(2, None)),
        Some(_) => Err(Rejection::Magic),
        None => Err(Rejection::Size),
    }
}

/// Decodes one `DATA` or `RREF` packet (`gravity` in m/s², the size of the g-loads' g).
///
/// # Errors
/// [`Rejection::Magic`] (neither), [`Rejection::Size`] (not whole blocks or pairs),
/// [`Rejection::Unused`] (none of the groups or datarefs read here), [`Rejection::NotFinite`],
/// [`Rejection::OutOfRange`].
pub fn decode(state: &mut State, bytes: &[u8], gravity: Real) -> Result<Option<Input>, Rejection> {
    if bytes.len() < 5 {
        return Err(Rejection::Size);
    }
    let mut next = *state;
    let mut used = false;
    match &bytes[0..4] {
        b"DATA" => {
            if bytes.len() < 41 || !(bytes.len() - 5).is_multiple_of(36) {
                return Err(Rejection::Size);
            }
            for block in bytes[5..].chunks_exact(36) {
                let value = |k: usize| f32_at(block, 4 + 4 * k);
                match i32_at(block, 0) {
                    4 => {
                        let g = [value(4), value(5), value(6)];
                        finite(&g)?;
                        next.g_load = Some(g);
                        used = true;
                    }
                    16 => {
                        let (q, p, r) = (value(0), value(1), value(2));
                        finite(&[p, q, r])?;
                        next.rates = [p, q, r];
                        used = true;
                    }
                    _ => {}
                }
            }
        }
        b"RREF" => {
            if bytes.len() < 13 || !(bytes.len() - 5).is_multiple_of(8) {
                return Err(Rejection::Size);
            }
            let mut g = next.g_load.unwrap_or([1.0, 0.0, 0.0]);
            let mut got_g = false;
            for pair in bytes[5..].chunks_exact(8) {
                let value = f32_at(pair, 4);
                let index = i32_at(pair, 0);
                if !(0..6).contains(&index) {
                    continue;
                }
                finite(&[value])?;
                used = true;
                match index {
                    0..=2 => {
                        g[index as usize] = value;
                        got_g = true;
                    }
                    _ => next.rates[index as usize - 3] = value.to_radians(),
                }
            }
            if got_g {
                next.g_load = Some(g);
            }
        }
        _ => return Err(Rejection::Magic),
    }
    if !used {
        return Err(Rejection::Unused);
    }
    let input = next.input(gravity)?;
    *state = next;
    Ok(input)
}
