//! `trislide cue`: motion cueing offline, from vehicle motion (a CSV, a built-in scenario, or a
//! game's telemetry recorded in a packet capture, `shared::capture`)
//! through the washout or the predictive cueing (`--cueing mpc`, with `--preview` the recorded
//! future as its reference), the limiter and the actuator limits to set-points; the summary
//! judges them by what the rider perceives (`trislide::drive::offline::judge`).

use std::io::{self, Write};
use std::path::{Path, PathBuf};

use anyhow::Result;
use clap::Args;
use serde_json::json;
use trislide::Machine;
use trislide::drive::{SetPoint, status};

use crate::shared::diagnostics::Verbosity;
use crate::shared::vehicle::{
    CUE_HEADER, CueingArgs, DriveSettings, VehicleSample, read_vehicle, scenario, set_point_row,
};

/// Examples shown after `--help`.
pub const EXAMPLES: &str = "Examples:
  trislide cue --scenario braking -o setpoints.csv --plot cues.svg
  trislide cue --input vehicle.csv -o setpoints.csv --turntable
  trislide cue --scenario sustained-turn --turntable --json
  trislide cue --scenario braking --cueing mpc --json
  trislide cue --scenario drive --cueing mpc --preview -o setpoints.csv
  trislide cue --packets stage.pcap --game codemasters --port 20777 --json

Input columns: t_s,fx_mps2,fy_mps2,fz_mps2,wx_deg_s,wy_deg_s,wz_deg_s (specific force at the
driver's head, vehicle frame x forward, y left, z up: fz = +9.81 at rest). Output columns:
t_s, x_mm..yaw_deg, d1_mm..l3_mm, d1_mm_s..l3_mm_s, status (then turntable_deg,
turntable_deg_s with a turntable, and turntable_Nm when the description has [turntable] and
[mass]). Scenarios: braking, accelerating, cornering,
sustained-turn, drive (all four).";

/// Options of `trislide cue`.
#[derive(Debug, Args)]
pub struct CueArgs {
    /// Vehicle motion CSV: t_s,fx_mps2,fy_mps2,fz_mps2,wx_deg_s,wy_deg_s,wz_deg_s.
    #[arg(long, short = 'i', value_name = "CSV", conflicts_with = "scenario")]
    pub input: Option<PathBuf>,
    /// A built-in scenario instead: braking, accelerating, cornering, sustained-turn, drive.
    #[arg(long, value_name = "NAME", conflicts_with = "packets")]
    pub scenario: Option<String>,
    /// Or a game's telemetry recorded in a packet capture (pcap or pcapng: `tcpdump -i any -w
    /// drive.pcap udp port 20777`, or Wireshark's), decoded as `drive --game` decodes it live;
    /// needs --game.
    #[arg(long, value_name = "FILE", conflicts_with = "input", requires = "game")]
    pub packets: Option<PathBuf>,
    /// The game whose packets --packets holds (any case): lfs, forza, beamng, f1,
    /// codemasters, xplane.
    #[arg(long, value_name = "NAME", requires = "packets")]
    pub game: Option<String>,
    /// With --packets: only the UDP datagrams sent to this port (the port the game sends to);
    /// the rest are counted.
    #[arg(long, value_name = "PORT", requires = "packets")]
    pub port: Option<u16>,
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
    /// With `--cueing mpc`: the recorded future as the reference over the horizon (a
    /// recorded drive or a scripted session), instead of the present motion held.
    #[arg(long)]
    pub preview: bool,
    /// `--verbose`: every skipped input row on standard error.
    #[command(flatten)]
    pub verbosity: Verbosity,
    /// Tick rate, ramps, watchdog, turntable.
    #[command(flatten)]
    pub settings: DriveSettings,
    /// The washout or the predictive cueing.
    #[command(flatten)]
    pub cueing: CueingArgs,
}

pub use trislide::drive::offline::cue_samples;

/// `trislide cue`.
///
/// # Errors
/// On bad input or when writing fails.
pub fn run(machine: &Machine, args: &CueArgs) -> Result<u8> {
    let mut options = args.settings.options(machine)?;
    CueingArgs::apply(
        args.cueing.kind(None),
        machine,
        &mut options,
        trislide::drive::mpc::Solving::Inline,
    );
    if args.preview && options.mpc.is_none() {
        anyhow::bail!("--preview: needs --cueing mpc (the washout has no horizon)");
    }
    let mut diagnostics = args.verbosity.diagnostics();
    let mut capture = None;
    let (samples, bad) = match (&args.input, &args.scenario, &args.packets) {
        (Some(path), _, _) => read_vehicle(path, &mut diagnostics)?,
        (None, _, Some(path)) => {
            let game =
                crate::shared::vehicle::game_named(args.game.as_deref().unwrap_or_default())?;
            let (samples, counts) = crate::shared::capture::read_capture(
                path,
                game,
                args.port,
                machine.cueing.gravity,
                &mut diagnostics,
            )?;
            capture = Some((game, counts));
            (samples, 0)
        }
        (None, Some(name), None) => (scenario(name)?, 0),
        (None, None, None) => (scenario("drive")?, 0),
    };
    diagnostics.note_hidden();
    let gap = largest_gap(&samples);
    if let Some((game, counts)) = &capture
        && !args.json
    {
        eprintln!(
            "read {} frames: {} {} datagrams taken, {} samples over {:.1} s (the largest gap {:.3} s{}); {} refused ({}); {} frames without a UDP datagram{}",
            counts.frames,
            counts.accepted,
            game.title(),
            samples.len(),
            samples.last().map_or(0.0, |s| s.0),
            gap,
            if gap > options.watchdog {
                ", longer than the watchdog: the machine parked there as it would live"
            } else {
                ""
            },
            counts.rejected_total(),
            counts.rejected_text(),
            counts.not_udp,
            args.port.map_or(String::new(), |p| format!(
                ", {} datagrams to a port other than {p}",
                counts.other_port
            )),
        );
    }
    if let Some((_, counts)) = &capture
        && let Some(why) = &counts.cut_short
    {
        eprintln!(
            "trislide: {}: the capture stops being readable {why}; cued what came before",
            args.packets.as_deref().unwrap_or(Path::new("")).display()
        );
    }
    let started = std::time::Instant::now();
    // A capture is a stream: fed as the live loop feeds its packets, so that its gaps meet
    // the watchdog as they would live.
    let run = if capture.is_some() {
        trislide::drive::offline::cue_arrivals(machine, &samples, &options, args.preview)?
    } else {
        trislide::drive::offline::cue_run(machine, &samples, &options, args.preview)?
    };
    let seconds = started.elapsed().as_secs_f64();
    let (points, torque) = (&run.points, &run.torque);
    let judged = trislide::drive::offline::judge(
        machine,
        &trislide::drive::perception::PerceptionParams::default(),
        points,
        &samples,
        options.period,
    )
    .ok();
    let start = samples[0].0;
    let destination = crate::shared::rows_destination(args.output.as_deref(), args.json);
    if let Some(path) = &destination {
        let mut out = crate::shared::report::open_output(Some(path))?;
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
        plot(path, machine, &samples, points, start)?;
    }
    let limited = |bit: u16| points.iter().filter(|p| p.status & bit != 0).count();
    let limiter_ticks =
        limited(status::WORKSPACE_LIMIT | status::SPEED_LIMIT | status::ACCELERATION_LIMIT);
    let perceived = judged.as_ref().map(|j| {
        let names = ["fx_mps2", "fy_mps2", "fz_mps2", "wx_deg_s", "wy_deg_s", "wz_deg_s"];
        let mut channels = serde_json::Map::new();
        for (k, name) in names.iter().enumerate() {
            let scale = if k < 3 { 1.0 } else { 1f64.to_degrees() };
            channels.insert(
                (*name).into(),
                json!({"rms": j.channels[k].rms * scale, "peak": j.channels[k].peak * scale}),
            );
        }
        json!({
            "specific_force_mps2": {"rms": j.specific_force.rms, "peak": j.specific_force.peak},
            "angular_velocity_deg_s": {"rms": j.angular_velocity.rms.to_degrees(), "peak": j.angular_velocity.peak.to_degrees()},
            "channels": channels,
        })
    });
    let travel = judged.as_ref().map(|j| {
        let names = ["d1", "d2", "d3", "l1", "l2", "l3"];
        let mut m = serde_json::Map::new();
        for (k, n) in names.iter().enumerate() {
            m.insert((*n).into(), json!(j.travel_used[k]));
        }
        m
    });
    let mpc = run.mpc.as_ref().map(|s| {
        let mut j = crate::shared::vehicle::mpc_json(s);
        j["preview"] = json!(args.preview);
        j
    });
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
                "limiter_ticks": limiter_ticks,
                "cueing": if options.mpc.is_some() { "mpc" } else { "washout" },
                "seconds": seconds,
                "perceived_error": perceived,
                "travel_used": travel,
                "unreachable_setpoints": judged.as_ref().map(|j| j.unreachable),
                "peak_tilt_deg": judged.as_ref().map(|j| j.peak_tilt.to_degrees()),
                "mpc": mpc,
                "packets": capture.as_ref().map(|(game, c)| json!({
                    "game": game.name(),
                    "frames": c.frames,
                    "accepted": c.accepted,
                    "samples": samples.len(),
                    "duration_s": samples.last().map_or(0.0, |s| s.0),
                    "largest_gap_s": gap,
                    "rejected": c.rejected,
                    "not_udp": c.not_udp,
                    "other_port": c.other_port,
                    "cut_short": c.cut_short,
                })),
            })
        )?;
    } else {
        eprintln!(
            "cued {} ticks at {} Hz on {}: peak x {:.1} y {:.1} z {:.1} mm, roll {:.2} pitch {:.2} yaw {:.2}°; workspace-limited {} ticks, speed {}, acceleration {}",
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
        if let Some(j) = &judged {
            eprintln!(
                "perceived error (RMS): specific force {:.3} m/s², angular velocity {:.3}°/s; rider's tilt at most {:.2}°; {} set-points unreachable",
                j.specific_force.rms,
                j.angular_velocity.rms.to_degrees(),
                j.peak_tilt.to_degrees(),
                j.unreachable
            );
        }
        if let Some(s) = &run.mpc {
            eprintln!("{}", crate::shared::vehicle::mpc_words(s));
        }
    }
    Ok(if bad > 0 { 2 } else { 0 })
}

/// The longest time between two successive samples, s.
fn largest_gap(samples: &[VehicleSample]) -> f64 {
    samples
        .windows(2)
        .map(|w| w[1].0 - w[0].0)
        .fold(0.0, f64::max)
}

fn plot(
    path: &Path,
    machine: &Machine,
    samples: &[VehicleSample],
    points: &[SetPoint],
    start: f64,
) -> Result<()> {
    use crate::shared::plot::{SeriesPanel, TimeSeries};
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
    crate::shared::plot::render(path, (1100, 1300), &figure)
}
