//! The UDP packets of `trislide drive` (version 1) and the replay client that sends vehicle
//! motion to a running loop.
//!
//! # Packets (version 1, little-endian, no padding)
//!
//! **Input** (to `drive`'s `--listen` address), 68 bytes:
//!
//! | offset | size | type | field |
//! | --- | --- | --- | --- |
//! | 0 | 4 | bytes | magic `TSIN` |
//! | 4 | 2 | u16 | version = 1 |
//! | 6 | 2 | u16 | kind: 1 vehicle motion, 2 direct pose, 3 park |
//! | 8 | 4 | u32 | sequence number (the sender's; echoed in the log) |
//! | 12 | 8 | f64 | the sender's time, s |
//! | 20 | 48 | 6 × f64 | kind 1: `fx, fy, fz` (m/s², specific force at the driver's head, vehicle frame x forward, y left, z up) and `wx, wy, wz` (deg/s); kind 2: `x, y, z` (mm) and `roll, pitch, yaw` (deg), home-relative; kind 3: ignored |
//!
//! **Output** (from `drive` to its `--send` address), one per tick, 132 bytes:
//!
//! | offset | size | type | field |
//! | --- | --- | --- | --- |
//! | 0 | 4 | bytes | magic `TSOUT`'s first four, `TSOU` |
//! | 4 | 2 | u16 | version = 1 |
//! | 6 | 2 | u16 | status word (bits of `trislide::drive::status`: 0 engaged, 1 engaging, 2 parking, 3 parked, 4 fault, 5 workspace limit, 6 speed limit, 7 acceleration limit, 8 watchdog, 9 input invalid, 10 pitch limit) |
//! | 8 | 4 | u32 | sequence number, from 0, one per tick |
//! | 12 | 8 | f64 | time since `drive` started, s |
//! | 20 | 48 | 6 × f64 | set-point positions `d1, d2, d3, l1, l2, l3`, mm |
//! | 68 | 48 | 6 × f64 | set-point speeds, mm/s |
//! | 116 | 8 | f64 | turntable angle, deg (continuous; 0 without a turntable) |
//! | 124 | 8 | f64 | turntable rate, deg/s |
//!
//! A packet of another size, magic, version or kind is ignored (and counted).

use std::net::{SocketAddr, UdpSocket};
use std::time::{Duration, Instant};

use anyhow::Result;
use trislide::Pose;
use trislide::drive::{Input, SetPoint};

use crate::shared::vehicle::{VehicleSample, vehicle_at};

/// Input packet size, bytes.
pub const INPUT_SIZE: usize = 68;
/// Output packet size, bytes.
pub const OUTPUT_SIZE: usize = 132;
/// The packet format version.
pub const VERSION: u16 = 1;

/// A decoded input packet.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InputPacket {
    /// 1 vehicle, 2 pose, 3 park.
    pub kind: u16,
    /// The sender's sequence number.
    pub sequence: u32,
    /// The sender's time, s.
    pub time: f64,
    /// The six values, in the packet's units.
    pub values: [f64; 6],
}

impl InputPacket {
    /// The bytes of the packet.
    #[must_use]
    pub fn encode(&self) -> [u8; INPUT_SIZE] {
        let mut b = [0u8; INPUT_SIZE];
        b[0..4].copy_from_slice(b"TSIN");
        b[4..6].copy_from_slice(&VERSION.to_le_bytes());
        b[6..8].copy_from_slice(&self.kind.to_le_bytes());
        b[8..12].copy_from_slice(&self.sequence.to_le_bytes());
        b[12..20].copy_from_slice(&self.time.to_le_bytes());
        for (k, v) in self.values.iter().enumerate() {
            b[20 + 8 * k..28 + 8 * k].copy_from_slice(&v.to_le_bytes());
        }
        b
    }

    /// Decodes a packet; `None` for a wrong size, magic, version or kind.
    #[must_use]
    pub fn decode(bytes: &[u8]) -> Option<Self> {
        if bytes.len() != INPUT_SIZE || &bytes[0..4] != b"TSIN" {
            return None;
        }
        let u16_at = |o: usize| u16::from_le_bytes([bytes[o], bytes[o + 1]]);
        let f64_at = |o: usize| {
            let mut a = [0u8; 8];
            a.copy_from_slice(&bytes[o..o + 8]);
            f64::from_le_bytes(a)
        };
        if u16_at(4) != VERSION {
            return None;
        }
        let kind = u16_at(6);
        if !(1..=3).contains(&kind) {
            return None;
        }
        Some(Self {
            kind,
            sequence: u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]),
            time: f64_at(12),
            values: std::array::from_fn(|k| f64_at(20 + 8 * k)),
        })
    }

    /// As the driver's input (SI).
    #[must_use]
    pub fn to_input(&self) -> Input {
        let v = self.values;
        match self.kind {
            1 => Input::Vehicle {
                specific_force: [v[0], v[1], v[2]],
                angular_velocity: [v[3], v[4], v[5]].map(f64::to_radians),
            },
            2 => Input::Pose(Pose::from_mm_deg(v)),
            _ => Input::Park,
        }
    }
}

/// A decoded output packet.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OutputPacket {
    /// Status word.
    pub status: u16,
    /// Tick number.
    pub sequence: u32,
    /// Time since `drive` started, s.
    pub time: f64,
    /// Positions, mm.
    pub positions: [f64; 6],
    /// Speeds, mm/s.
    pub speeds: [f64; 6],
    /// Turntable angle (deg) and rate (deg/s).
    pub turntable: [f64; 2],
}

impl OutputPacket {
    /// From a set-point.
    #[must_use]
    pub fn from_set_point(sequence: u32, p: &SetPoint) -> Self {
        Self {
            status: p.status,
            sequence,
            time: p.t,
            positions: p.joints.to_mm(),
            speeds: p.rates.to_mm(),
            turntable: p.turntable.map(f64::to_degrees),
        }
    }

    /// The bytes of the packet.
    #[must_use]
    pub fn encode(&self) -> [u8; OUTPUT_SIZE] {
        let mut b = [0u8; OUTPUT_SIZE];
        b[0..4].copy_from_slice(b"TSOU");
        b[4..6].copy_from_slice(&VERSION.to_le_bytes());
        b[6..8].copy_from_slice(&self.status.to_le_bytes());
        b[8..12].copy_from_slice(&self.sequence.to_le_bytes());
        b[12..20].copy_from_slice(&self.time.to_le_bytes());
        let values = self
            .positions
            .iter()
            .chain(&self.speeds)
            .chain(&self.turntable);
        for (k, v) in values.enumerate() {
            b[20 + 8 * k..28 + 8 * k].copy_from_slice(&v.to_le_bytes());
        }
        b
    }

    /// Decodes a packet; `None` for a wrong size, magic or version.
    #[must_use]
    pub fn decode(bytes: &[u8]) -> Option<Self> {
        if bytes.len() != OUTPUT_SIZE || &bytes[0..4] != b"TSOU" {
            return None;
        }
        if u16::from_le_bytes([bytes[4], bytes[5]]) != VERSION {
            return None;
        }
        let f64_at = |o: usize| {
            let mut a = [0u8; 8];
            a.copy_from_slice(&bytes[o..o + 8]);
            f64::from_le_bytes(a)
        };
        Some(Self {
            status: u16::from_le_bytes([bytes[6], bytes[7]]),
            sequence: u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]),
            time: f64_at(12),
            positions: std::array::from_fn(|k| f64_at(20 + 8 * k)),
            speeds: std::array::from_fn(|k| f64_at(68 + 8 * k)),
            turntable: [f64_at(116), f64_at(124)],
        })
    }
}

/// What [`replay`] got back: each output packet with its arrival time (s since the replay
/// started).
pub type Received = Vec<(f64, OutputPacket)>;

/// The replay client: sends `samples` (vehicle motion) as input packets at `rate` Hz to `to`
/// from `socket` for their duration, then keeps listening for `linger` seconds; returns every
/// output packet that came back.
///
/// # Errors
/// When the socket fails.
pub fn replay(
    socket: &UdpSocket,
    to: SocketAddr,
    samples: &[VehicleSample],
    rate: f64,
    linger: f64,
) -> Result<Received> {
    socket.set_nonblocking(true)?;
    let start = Instant::now();
    let begin = samples[0].0;
    let length = samples[samples.len() - 1].0 - begin;
    let mut received = Vec::new();
    let mut buffer = [0u8; 2048];
    let mut k: u32 = 0;
    let send_period = Duration::from_secs_f64(1.0 / rate);
    loop {
        let t = start.elapsed().as_secs_f64();
        if t > length + linger {
            break;
        }
        if t <= length && start + send_period * k <= Instant::now() {
            let (f, w) = vehicle_at(samples, begin + t);
            let packet = InputPacket {
                kind: 1,
                sequence: k,
                time: t,
                values: [f[0], f[1], f[2], w[0], w[1], w[2]],
            };
            let _ = socket.send_to(&packet.encode(), to);
            k += 1;
        }
        while let Ok((n, _)) = socket.recv_from(&mut buffer) {
            if let Some(p) = OutputPacket::decode(&buffer[..n]) {
                received.push((start.elapsed().as_secs_f64(), p));
            }
        }
        std::thread::sleep(Duration::from_micros(200));
    }
    Ok(received)
}
