//! Live for Speed OutSim: `OutSimPack`, 64 bytes (68 with an `OutSim ID`), or `OutSimPack2`
//! (`OutSim Opts` ≠ 0) with its `LFST` header (Opts bit 0x1) and its main block (bit 0x8).
//!
//! Which packets are Live for Speed's: OutSimPack by its size, with its time (ms, the first
//! u32) advancing; OutSimPack2 by `LFST` and a size some Opts with the main block gives (when
//! several do, the smallest Opts value: without the header a size cannot tell the blocks'
//! order, so OutSimPack2 without `LFST` is refused), its time advancing when the time block
//! (0x4) is on. A trislide-v1 packet (`TSIN`, 68 bytes) is refused by its magic.
//!
//! Heading, pitch and roll place the car in LFS's world frame (X right, Y forward, Z up at
//! heading 0; heading anticlockwise from above, pitch anticlockwise from the right about X,
//! roll anticlockwise from the front about Y, after LFS's `InSim.txt`):
//! `R = Rz(heading) Rx(pitch) Ry(roll)` from the car's axes (right, forward, up). The
//! acceleration and the angular velocity are world-frame; the acceleration leaves gravity
//! out, so the specific force is `Rᵀ (a + g Z)`, then (right, forward, up) to (forward, left,
//! up).

use super::{Header, Rejection, f32_at, rx, ry, rz, u32_at, vector_at, vehicle};
use crate::drive::Input;
use crate::math::{Real, Vector3};

/// The size of OutSimPack2's blocks, by the `OutSim Opts` bits: 0x1 `LFST` (4), 0x2 ID (4),
/// 0x4 time (4), 0x8 main (60), 0x10 inputs (20), 0x20 drive (12), 0x40 distance (8), 0x80
/// wheels (160), 0x100 extra (8).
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

/// The block sizes of `options`, bytes.
fn outsim2_size(options: u32) -> usize {
    OUTSIM2_BLOCKS
        .iter()
        .filter(|(bit, _)| options & bit != 0)
        .map(|(_, s)| s)
        .sum()
}

/// The offset of `bit`'s block under `options`.
fn block_offset(options: u32, bit: u32) -> usize {
    OUTSIM2_BLOCKS
        .iter()
        .take_while(|(b, _)| *b != bit)
        .filter(|(b, _)| options & b != 0)
        .map(|(_, s)| s)
        .sum()
}

/// The `OutSim Opts` of a tagged OutSimPack2 packet of `size` bytes (with `LFST` and the main
/// block; the smallest such value), if any gives it.
fn options_of(size: usize) -> Option<u32> {
    (0u32..0x200).find(|o| o & 0x9 == 0x9 && outsim2_size(*o) == size)
}

/// Every size a tagged OutSimPack2 packet with the main block has, bytes.
pub(crate) fn outsim2_sizes() -> Vec<usize> {
    let mut sizes: Vec<usize> = (0u32..0x200)
        .filter(|o| o & 0x9 == 0x9)
        .map(outsim2_size)
        .collect();
    sizes.sort_unstable();
    sizes.dedup();
    sizes
}

/// The offset of the OutSim main block (angular velocity first) in a packet, its layout
/// (the size for OutSimPack, `0x10000 | Opts` for OutSimPack2) and the offset of its time,
/// or why not.
fn layout(bytes: &[u8]) -> Result<(usize, u32, Option<usize>), Rejection> {
    let head = bytes.get(0..4);
    if head == Some(&b"TSIN"[..]) {
        return Err(Rejection::Magic);
    }
    if matches!(bytes.len(), 64 | 68) && head != Some(&b"LFST"[..]) {
        return Ok((4, bytes.len() as u32, Some(0)));
    }
    if head != Some(&b"LFST"[..]) {
        return Err(Rejection::Size);
    }
    let options = options_of(bytes.len()).ok_or(Rejection::Size)?;
    let time = (options & 0x4 != 0).then(|| block_offset(options, 0x4));
    Ok((block_offset(options, 0x8), 0x10000 | options, time))
}

/// The packet's layout and time (ms), or why it is not Live for Speed's.
pub(crate) fn header(bytes: &[u8]) -> Result<Header, Rejection> {
    let (_, layout, time) = layout(bytes)?;
    Ok(Header::fixed(
        layout,
        time.map(|t| f64::from(u32_at(bytes, t))),
    ))
}

/// Decodes one OutSim packet (`gravity` in m/s²).
///
/// # Errors
/// [`Rejection::Size`] or [`Rejection::Magic`] for a packet no `OutSim Opts` gives,
/// [`Rejection::NotFinite`].
pub fn decode(bytes: &[u8], gravity: Real) -> Result<Input, Rejection> {
    let (main, _, _) = layout(bytes)?;
    let omega = vector_at(bytes, main);
    let (heading, pitch, roll) = (
        f32_at(bytes, main + 12),
        f32_at(bytes, main + 16),
        f32_at(bytes, main + 20),
    );
    let accel = vector_at(bytes, main + 24);
    let r = rz(heading) * rx(pitch) * ry(roll);
    let f = r.transpose() * (accel + Vector3::z() * gravity);
    let w = r.transpose() * omega;
    vehicle(Vector3::new(f.y, -f.x, f.z), Vector3::new(w.y, -w.x, w.z))
}
