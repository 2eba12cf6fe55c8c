//! `trislide cue` (offline motion cueing) and `trislide drive` (the real-time UDP loop), the
//! UDP packet formats, the built-in vehicle scenarios, and the replay client the tests use.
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

use std::io::{self, Write};
use std::net::{SocketAddr, UdpSocket};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, anyhow, bail};
use clap::Args;
use serde_json::json;
use trislide::Pose;
use trislide::drive::{DriveOptions, Driver, Input, SetPoint, status};

use crate::description::Machine;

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

/// One vehicle sample: time (s), specific force (m/s²), angular velocity (deg/s).
pub type VehicleSample = (f64, [f64; 3], [f64; 3]);

/// The built-in scenarios' names.
pub const SCENARIOS: [&str; 5] = [
    "braking",
    "accelerating",
    "cornering",
    "sustained-turn",
    "drive",
];

/// A built-in vehicle scenario at 100 Hz: `braking` (a stop from 100 km/h at 0.8 g with a
/// 0.3 s onset), `accelerating` (0.3 g for 6 s), `cornering` (a 0.5 g left turn with its yaw
/// rate), `sustained-turn` (a 30°/s turn for 20 s: the disorientation profile; the canals
/// stop signalling it after some 10-20 s), or `drive` (all of them in a row).
///
/// # Errors
/// For an unknown name.
pub fn scenario(name: &str) -> Result<Vec<VehicleSample>> {
    let g = trislide::dynamics::STANDARD_GRAVITY;
    let ramp = |t: f64, start: f64, end: f64, rise: f64| -> f64 {
        let up = ((t - start) / rise).clamp(0.0, 1.0);
        let down = ((end - t) / rise).clamp(0.0, 1.0);
        let s = up.min(down);
        s * s * (3.0 - 2.0 * s)
    };
    type Profile = (f64, Box<dyn Fn(f64) -> VehicleSample>);
    let profile = |name: &str| -> Option<Profile> {
        Some(match name {
            "braking" => (
                8.0,
                Box::new(move |t| (t, [-0.8 * g * ramp(t, 1.0, 4.54, 0.3), 0.0, g], [0.0; 3])),
            ),
            "accelerating" => (
                9.0,
                Box::new(move |t| (t, [0.3 * g * ramp(t, 1.0, 7.0, 0.5), 0.0, g], [0.0; 3])),
            ),
            "cornering" => (10.0, {
                Box::new(move |t| {
                    let s = ramp(t, 1.0, 7.0, 1.0);
                    // 0.5 g at 25 m/s: yaw rate a/v.
                    (
                        t,
                        [0.0, 0.5 * g * s, g],
                        [0.0, 0.0, (0.5 * g / 25.0 * s).to_degrees()],
                    )
                })
            }),
            "sustained-turn" => (
                26.0,
                Box::new(move |t| (t, [0.0, 0.0, g], [0.0, 0.0, 30.0 * ramp(t, 1.0, 21.0, 1.0)])),
            ),
            _ => return None,
        })
    };
    let names: Vec<&str> = if name == "drive" {
        SCENARIOS[..4].to_vec()
    } else {
        vec![name]
    };
    let mut out = Vec::new();
    let mut offset = 0.0;
    for n in names {
        let (length, f) = profile(n)
            .ok_or_else(|| anyhow!("--scenario: '{n}' is not one of {}", SCENARIOS.join(", ")))?;
        let count = (length * 100.0) as usize;
        for k in 0..count {
            let (t, fs, w) = f(k as f64 / 100.0);
            out.push((offset + t, fs, w));
        }
        offset += length;
    }
    Ok(out)
}

/// Reads a vehicle CSV (`t_s,fx_mps2,fy_mps2,fz_mps2,wx_deg_s,wy_deg_s,wz_deg_s`); bad rows
/// are reported through `diagnostics` with their line and left out.
///
/// # Errors
/// When the file cannot be read, a column is missing, or no good row remains.
pub fn read_vehicle(
    path: &Path,
    diagnostics: &mut dyn FnMut(String),
) -> Result<(Vec<VehicleSample>, usize)> {
    let origin = path.display().to_string();
    let mut reader = crate::batch::csv_reader()
        .from_path(path)
        .with_context(|| format!("cannot read vehicle motion {origin}"))?;
    let headers = reader.headers()?.clone();
    let names = [
        "t_s", "fx_mps2", "fy_mps2", "fz_mps2", "wx_deg_s", "wy_deg_s", "wz_deg_s",
    ];
    let columns =
        crate::batch::header_columns(&headers, &names).map_err(|e| anyhow!("{origin}: {e}"))?;
    let mut out: Vec<VehicleSample> = Vec::new();
    let mut bad = 0;
    for record in reader.records() {
        let Ok(record) = record else {
            bad += 1;
            diagnostics(format!("{origin}: an unreadable row"));
            continue;
        };
        let line = record.position().map_or(0, |p| p.line());
        let mut v = [0.0; 7];
        let mut error = None;
        for (k, &c) in columns.iter().enumerate() {
            let text = record.get(c).unwrap_or("");
            match text.parse::<f64>() {
                Ok(x) if x.is_finite() => v[k] = x,
                _ => {
                    error = Some(format!("{}: '{text}' is not a finite number", names[k]));
                    break;
                }
            }
        }
        if error.is_none()
            && let Some(last) = out.last()
            && v[0] <= last.0
        {
            error = Some(format!("t_s {} does not increase from {}", v[0], last.0));
        }
        match error {
            Some(e) => {
                bad += 1;
                diagnostics(format!("{origin} line {line}: {e}; row skipped"));
            }
            None => out.push((v[0], [v[1], v[2], v[3]], [v[4], v[5], v[6]])),
        }
    }
    if out.is_empty() {
        bail!("{origin}: no usable row");
    }
    Ok((out, bad))
}

/// The vehicle sample at time `t`, linear between samples and held at the ends.
fn vehicle_at(samples: &[VehicleSample], t: f64) -> ([f64; 3], [f64; 3]) {
    let k = samples.partition_point(|s| s.0 <= t);
    if k == 0 {
        return (samples[0].1, samples[0].2);
    }
    if k >= samples.len() {
        let last = samples[samples.len() - 1];
        return (last.1, last.2);
    }
    let (a, b) = (samples[k - 1], samples[k]);
    let f = (t - a.0) / (b.0 - a.0);
    (
        std::array::from_fn(|i| a.1[i] + (b.1[i] - a.1[i]) * f),
        std::array::from_fn(|i| a.2[i] + (b.2[i] - a.2[i]) * f),
    )
}

/// Options shared by `cue` and `drive`.
#[derive(Debug, Args)]
pub struct DriveSettings {
    /// Tick rate, Hz.
    #[arg(long, default_value_t = 1000.0, value_name = "HZ")]
    pub rate: f64,
    /// Engage and park ramp, s.
    #[arg(long, default_value_t = 2.0, value_name = "S")]
    pub ramp: f64,
    /// Park when no valid input came for this long, s.
    #[arg(long, default_value_t = 0.1, value_name = "S")]
    pub watchdog: f64,
    /// Send yaw to a 360° turntable under the platform (continuous, no washout); implied by a
    /// `[turntable]` table in the description.
    #[arg(long)]
    pub turntable: bool,
}

impl DriveSettings {
    fn options(&self, machine: &Machine) -> Result<DriveOptions> {
        if !(self.rate.is_finite() && self.rate > 0.0 && self.rate <= 20_000.0) {
            bail!(
                "--rate: must be a positive number of Hz up to 20000, got {}",
                self.rate
            );
        }
        let mut o = DriveOptions::with_ratings(machine.ratings);
        o.period = 1.0 / self.rate;
        o.ramp = self.ramp;
        o.watchdog = self.watchdog;
        o.turntable = self.turntable || machine.turntable.is_some();
        if let Some(t) = machine.turntable {
            o.turntable_limits = t.limits;
        }
        o.cueing = machine.cueing;
        Ok(o)
    }
}

/// Options of `trislide cue`.
#[derive(Debug, Args)]
pub struct CueArgs {
    /// Vehicle motion CSV: t_s,fx_mps2,fy_mps2,fz_mps2,wx_deg_s,wy_deg_s,wz_deg_s.
    #[arg(long, short = 'i', value_name = "CSV", conflicts_with = "scenario")]
    pub input: Option<PathBuf>,
    /// A built-in scenario instead: braking, accelerating, cornering, sustained-turn, drive.
    #[arg(long, value_name = "NAME")]
    pub scenario: Option<String>,
    /// Write the set-points to this CSV file ('-' for standard output). Without it they go to
    /// standard output (the summary to standard error), unless --json.
    #[arg(long, short = 'o', value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// Plot the vehicle's cues beside the platform's motion (`.svg` or `.png`).
    #[arg(long, value_name = "FILE")]
    pub plot: Option<PathBuf>,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
    /// Tick rate, ramps, watchdog, turntable.
    #[command(flatten)]
    pub settings: DriveSettings,
}

/// Header of `trislide cue --output` (and of `drive --log`'s sent part).
pub const CUE_HEADER: &str = "t_s,x_mm,y_mm,z_mm,roll_deg,pitch_deg,yaw_deg,d1_mm,d2_mm,d3_mm,l1_mm,l2_mm,l3_mm,d1_mm_s,d2_mm_s,d3_mm_s,l1_mm_s,l2_mm_s,l3_mm_s,status";

fn set_point_row(p: &SetPoint, turntable: bool, buffer: &mut ryu::Buffer) -> String {
    let mut line = String::from(buffer.format(p.t));
    for v in p
        .pose
        .to_mm_deg()
        .into_iter()
        .chain(p.joints.to_mm())
        .chain(p.rates.to_mm())
    {
        line.push(',');
        line.push_str(buffer.format(v));
    }
    line.push(',');
    line.push_str(&status::describe(p.status));
    if turntable {
        for v in p.turntable {
            line.push(',');
            line.push_str(buffer.format(v.to_degrees()));
        }
    }
    line
}

/// The turntable's torque at each tick (N·m), when the description has `[turntable]` and
/// `[mass]`: the rate of change of the vertical angular momentum of the turntable
/// (`I Ω`) and of the whole mechanism on it
/// ([`trislide::dynamics::vertical_angular_momentum`], the platform's twist from the
/// set-point's joint rates), by central differences over the ticks (one-sided at the ends).
fn turntable_torque(machine: &Machine, points: &[SetPoint], period: f64) -> Option<Vec<f64>> {
    let table = machine.turntable?;
    let model = machine.dynamics.as_ref()?;
    let platform = &machine.platform;
    let momentum: Vec<f64> = points
        .iter()
        .map(|p| {
            let twist = trislide::forward_velocity(platform, &p.pose, &p.rates).unwrap_or(
                trislide::Twist {
                    linear: Default::default(),
                    angular: Default::default(),
                },
            );
            let state = trislide::dynamics::MotionState {
                twist,
                ..trislide::dynamics::MotionState::at_rest(p.pose)
            };
            table.inertia * p.turntable[1]
                + trislide::dynamics::vertical_angular_momentum(
                    platform,
                    &model.mass,
                    &state,
                    p.turntable[1],
                )
                .unwrap_or(0.0)
        })
        .collect();
    let n = momentum.len();
    if n < 2 {
        return Some(vec![0.0; n]);
    }
    Some(
        (0..n)
            .map(|k| {
                let (a, b) = (k.saturating_sub(1), (k + 1).min(n - 1));
                (momentum[b] - momentum[a]) / ((b - a) as f64 * period)
            })
            .collect(),
    )
}

/// `trislide cue`.
///
/// # Errors
/// On bad input or when writing fails.
pub fn run_cue(machine: &Machine, args: &CueArgs) -> Result<u8> {
    let options = args.settings.options(machine)?;
    let mut diagnostics = |m: String| eprintln!("trislide: {m}");
    let (samples, bad) = match (&args.input, &args.scenario) {
        (Some(path), _) => read_vehicle(path, &mut diagnostics)?,
        (None, Some(name)) => (scenario(name)?, 0),
        (None, None) => (scenario("drive")?, 0),
    };
    let mut driver = Driver::new(&machine.platform, options).map_err(|e| anyhow!("{e}"))?;
    let start = samples[0].0;
    let end = samples[samples.len() - 1].0;
    let ticks = ((end - start) / options.period).floor() as usize + 1;
    let mut points = Vec::with_capacity(ticks);
    for k in 0..ticks {
        let t = start + k as f64 * options.period;
        let (f, w) = vehicle_at(&samples, t);
        points.push(driver.tick(
            t - start,
            Some(Input::Vehicle {
                specific_force: f,
                angular_velocity: w.map(f64::to_radians),
            }),
        ));
    }
    let torque = turntable_torque(machine, &points, options.period);
    let destination = crate::dynamics::rows_destination(args.output.as_deref(), args.json);
    if let Some(path) = &destination {
        let mut out = crate::report::open_output(Some(path))?;
        let mut header = CUE_HEADER.to_owned();
        if options.turntable {
            header.push_str(",turntable_deg,turntable_deg_s");
        }
        if torque.is_some() {
            header.push_str(",turntable_Nm");
        }
        writeln!(out, "{header}")?;
        let mut buffer = ryu::Buffer::new();
        for (k, p) in points.iter().enumerate() {
            let mut line = set_point_row(p, options.turntable, &mut buffer);
            if let Some(t) = &torque {
                line.push(',');
                line.push_str(buffer.format(t[k]));
            }
            writeln!(out, "{line}")?;
        }
        out.flush()?;
    }
    if let Some(path) = &args.plot {
        plot(path, machine, &samples, &points, start)?;
    }
    let limited = |bit: u16| points.iter().filter(|p| p.status & bit != 0).count();
    let peak = |k: usize| {
        points
            .iter()
            .map(|p| p.pose.to_mm_deg()[k].abs())
            .fold(0.0, f64::max)
    };
    let peak_speed = points
        .iter()
        .flat_map(|p| p.rates.to_mm())
        .fold(0.0f64, |m, v| m.max(v.abs()));
    if args.json {
        writeln!(
            io::stdout().lock(),
            "{:#}",
            json!({
                "machine": machine.platform.name(),
                "ticks": points.len(),
                "rate_hz": 1.0 / options.period,
                "bad_rows": bad,
                "peak_pose": {"x_mm": peak(0), "y_mm": peak(1), "z_mm": peak(2), "roll_deg": peak(3), "pitch_deg": peak(4), "yaw_deg": peak(5)},
                "peak_joint_speed_mm_s": peak_speed,
                "ticks_workspace_limited": limited(status::WORKSPACE_LIMIT),
                "ticks_speed_limited": limited(status::SPEED_LIMIT),
                "ticks_acceleration_limited": limited(status::ACCELERATION_LIMIT),
            })
        )?;
    } else {
        eprintln!(
            "cued {} ticks at {} Hz on {}: peak x {:.1} y {:.1} z {:.1} mm, roll {:.2} pitch {:.2} yaw {:.2}°; workspace-limited {} ticks, speed {} , acceleration {}",
            points.len(),
            1.0 / options.period,
            machine.platform.name(),
            peak(0),
            peak(1),
            peak(2),
            peak(3),
            peak(4),
            peak(5),
            limited(status::WORKSPACE_LIMIT),
            limited(status::SPEED_LIMIT),
            limited(status::ACCELERATION_LIMIT)
        );
    }
    Ok(if bad > 0 { 2 } else { 0 })
}

fn plot(
    path: &Path,
    machine: &Machine,
    samples: &[VehicleSample],
    points: &[SetPoint],
    start: f64,
) -> Result<()> {
    use crate::plot::{SeriesPanel, TimeSeries};
    let stride = (points.len() / 4000).max(1);
    let vehicle = |f: &dyn Fn(&VehicleSample) -> f64| {
        samples
            .iter()
            .map(|s| (s.0 - start, f(s)))
            .collect::<Vec<_>>()
    };
    let platform = |f: &dyn Fn(&SetPoint) -> f64| {
        points
            .iter()
            .step_by(stride)
            .map(|p| (p.t, f(p)))
            .collect::<Vec<_>>()
    };
    let figure = TimeSeries {
        title: format!("Motion cueing on {}", machine.platform.name()),
        panels: vec![
            SeriesPanel {
                title: "vehicle specific force".into(),
                y_label: "m/s²".into(),
                series: vec![
                    ("fx".into(), vehicle(&|s| s.1[0])),
                    ("fy".into(), vehicle(&|s| s.1[1])),
                    (
                        "fz - g".into(),
                        vehicle(&|s| s.1[2] - machine.cueing.gravity),
                    ),
                ],
            },
            SeriesPanel {
                title: "vehicle angular velocity".into(),
                y_label: "deg/s".into(),
                series: vec![
                    ("wx".into(), vehicle(&|s| s.2[0])),
                    ("wy".into(), vehicle(&|s| s.2[1])),
                    ("wz".into(), vehicle(&|s| s.2[2])),
                ],
            },
            SeriesPanel {
                title: "platform position".into(),
                y_label: "mm".into(),
                series: vec![
                    ("x".into(), platform(&|p| p.pose.x * 1e3)),
                    ("y".into(), platform(&|p| p.pose.y * 1e3)),
                    ("z".into(), platform(&|p| p.pose.z * 1e3)),
                ],
            },
            SeriesPanel {
                title: "platform orientation".into(),
                y_label: "deg".into(),
                series: vec![
                    ("roll".into(), platform(&|p| p.pose.roll.to_degrees())),
                    ("pitch".into(), platform(&|p| p.pose.pitch.to_degrees())),
                    ("yaw".into(), platform(&|p| p.pose.yaw.to_degrees())),
                ],
            },
        ],
    };
    crate::plot::render(path, (1100, 1300), &figure)
}

/// Options of `trislide drive`.
#[derive(Debug, Args)]
pub struct DriveArgs {
    /// Address to receive input packets on.
    #[arg(long, default_value = "127.0.0.1:9000", value_name = "ADDR")]
    pub listen: SocketAddr,
    /// Address to send set-point packets to.
    #[arg(long, default_value = "127.0.0.1:9001", value_name = "ADDR")]
    pub send: SocketAddr,
    /// Stop after this many seconds (parking first); default: run until Ctrl-C, which parks the
    /// machine too before the loop ends.
    #[arg(long, value_name = "S")]
    pub duration: Option<f64>,
    /// CSV log of every tick: what was received and what was sent.
    #[arg(long, value_name = "FILE")]
    pub log: Option<PathBuf>,
    /// Print the end-of-run summary as JSON.
    #[arg(long)]
    pub json: bool,
    /// Tick rate, ramps, watchdog, turntable.
    #[command(flatten)]
    pub settings: DriveSettings,
}

/// Waits until `deadline`: the OS sleep to within 200 µs of it, then spinning. (Spinning the
/// whole period measured worse on a shared 2-core machine: the spinning loop gets preempted
/// for whole milliseconds.)
fn wait_until(deadline: Instant) {
    let now = Instant::now();
    if deadline > now {
        let left = deadline - now;
        if left > Duration::from_micros(300) {
            std::thread::sleep(left - Duration::from_micros(200));
        }
        while Instant::now() < deadline {
            std::hint::spin_loop();
        }
    }
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    let k = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted[k]
}

/// `trislide drive`: the real-time loop.
///
/// # Errors
/// When the sockets cannot be opened or the log written.
pub fn run_drive(machine: &Machine, args: &DriveArgs) -> Result<u8> {
    let options = args.settings.options(machine)?;
    let socket = UdpSocket::bind(args.listen)
        .with_context(|| format!("cannot listen on {}", args.listen))?;
    socket.set_nonblocking(true)?;
    let local = socket.local_addr()?;
    eprintln!(
        "trislide drive: listening on {local}, sending to {} at {} Hz (packets v{VERSION}: {INPUT_SIZE} bytes in, {OUTPUT_SIZE} out)",
        args.send,
        1.0 / options.period
    );
    let mut driver = Driver::new(&machine.platform, options).map_err(|e| anyhow!("{e}"))?;
    let mut log = match &args.log {
        Some(path) => {
            let mut w = crate::report::open_output(Some(path))?;
            writeln!(w, "{CUE_HEADER},received,in_kind,in_sequence,in_values")?;
            Some(w)
        }
        None => None,
    };
    // Ctrl-C (SIGINT) parks the machine before the loop ends, like --duration.
    let interrupted = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    {
        let flag = interrupted.clone();
        if ctrlc::set_handler(move || flag.store(true, std::sync::atomic::Ordering::SeqCst))
            .is_err()
        {
            eprintln!("trislide drive: cannot catch Ctrl-C; it will stop the loop without parking");
        }
    }
    let period = Duration::from_secs_f64(options.period);
    let start = Instant::now();
    let mut stop_at: Option<f64> = args.duration;
    let mut buffer = [0u8; 2048];
    let mut ryu_buffer = ryu::Buffer::new();
    let mut sequence: u32 = 0;
    let mut last_tick: Option<Instant> = None;
    let mut jitter: Vec<f64> = Vec::new();
    let (mut received, mut rejected, mut sent) = (0usize, 0usize, 0usize);
    let mut parking_requested = false;
    loop {
        let deadline = start + period * sequence;
        wait_until(deadline);
        let now = Instant::now();
        if let Some(last) = last_tick {
            jitter.push((now - last).as_secs_f64() - options.period);
        }
        last_tick = Some(now);
        let t = (now - start).as_secs_f64();
        // The newest valid packet since the last tick.
        let mut newest: Option<InputPacket> = None;
        let mut count = 0;
        loop {
            match socket.recv_from(&mut buffer) {
                Ok((n, _)) => match InputPacket::decode(&buffer[..n]) {
                    Some(p) => {
                        received += 1;
                        count += 1;
                        newest = Some(p);
                    }
                    None => rejected += 1,
                },
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => break,
                Err(_) => break,
            }
        }
        if stop_at.is_none() && interrupted.load(std::sync::atomic::Ordering::SeqCst) {
            eprintln!("trislide drive: interrupted: parking");
            stop_at = Some(t);
        }
        let finishing = stop_at.is_some_and(|d| t >= d);
        let input = if finishing && !parking_requested {
            parking_requested = true;
            Some(Input::Park)
        } else if finishing {
            None
        } else {
            newest.map(|p| p.to_input())
        };
        let point = driver.tick(t, input);
        let packet = OutputPacket::from_set_point(sequence, &point).encode();
        if socket.send_to(&packet, args.send).is_ok() {
            sent += 1;
        }
        if let Some(w) = &mut log {
            let mut line = set_point_row(&point, false, &mut ryu_buffer);
            match newest {
                Some(p) => {
                    line.push_str(&format!(",{count},{},{},", p.kind, p.sequence));
                    line.push_str(
                        &p.values
                            .iter()
                            .map(|v| ryu_buffer.format(*v).to_owned())
                            .collect::<Vec<_>>()
                            .join(" "),
                    );
                }
                None => line.push_str(",0,,,"),
            }
            writeln!(w, "{line}")?;
        }
        sequence = sequence.wrapping_add(1);
        if finishing && point.status & status::PARKED != 0 {
            break;
        }
        if let Some(d) = stop_at
            && t > d + 2.0 * options.ramp + 5.0
        {
            break;
        }
    }
    if let Some(w) = &mut log {
        w.flush()?;
    }
    let mut magnitude: Vec<f64> = jitter.iter().map(|j| j.abs() * 1e6).collect();
    magnitude.sort_by(f64::total_cmp);
    let (median, p99, worst) = (
        percentile(&magnitude, 0.5),
        percentile(&magnitude, 0.99),
        magnitude.last().copied().unwrap_or(0.0),
    );
    if args.json {
        writeln!(
            io::stdout().lock(),
            "{:#}",
            json!({
                "ticks": sequence,
                "received": received,
                "rejected": rejected,
                "sent": sent,
                "period_jitter_us": {"median": median, "p99": p99, "max": worst},
            })
        )?;
    } else {
        eprintln!(
            "trislide drive: {sequence} ticks, {received} packets received ({rejected} rejected), {sent} sent; period jitter median {median:.1} µs, p99 {p99:.1} µs, max {worst:.1} µs"
        );
    }
    Ok(0)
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
