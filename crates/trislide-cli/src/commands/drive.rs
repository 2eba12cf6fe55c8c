//! `trislide drive`: the real-time loop, vehicle motion or poses in over UDP, set-points out
//! over UDP or serial at a fixed rate, with its log and jitter figures; set up from flags or a
//! rig file (`--rig`, `shared::rig`), with a wiring test (`--test`, `shared::wiring`).
//!
//! What the loop has to say while it runs (a kind of packet rejected for the first time, and
//! every 10 s while packets arrive and none are accepted, a stop) goes to a thread of its own
//! that writes it to standard error: the loop never waits for the terminal. The log has a
//! thread of its own too, and the live view a feeder thread (`shared::live`) that takes each
//! tick and works out the frames and the rider's perception: the loop only hands them over.
//!
//! Time: tick k is scheduled at `k / rate` s from the start; that is the set-point's time and
//! the log's `t_s`, and how late the tick ran is its `late_us`.
//!
//! The stop: Ctrl-C, `--duration` and, playing a profile, a park packet or the profile's end
//! park the machine (the platform over the ramp, the turntable at the gentle
//! `[turntable] park_deg_s2`); a second Ctrl-C, or a park packet 0.5 s or more after the
//! first, stops the turntable at the machine's maximum. The summary says which ran.

use std::io::{self, Write};
use std::net::{SocketAddr, UdpSocket};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, anyhow};
use clap::Args;
use serde_json::json;
use trislide::Machine;
use trislide::drive::effects::Effects;
use trislide::drive::output::ACTUATORS;
use trislide::drive::telemetry::{Decoder, Game, Rejection, xplane};
use trislide::drive::{Driver, Input, status};

use crate::shared::Sender;
use crate::shared::controllers::{Output, OutputArgs, SetPointFormat};
use crate::shared::live::StopNow;
use crate::shared::packets::{INPUT_SIZE, InputPacket, OUTPUT_SIZE, OutputPacket, VERSION};
use crate::shared::realtime::Realtime;
use crate::shared::rig::{RealtimeChoice, Rig, parse_address, parse_sender};
use crate::shared::timing::Jitter;
use crate::shared::vehicle::{
    CUE_HEADER, CueingArgs, CueingKind, DriveSettings, mpc_json, mpc_words, set_point_row,
};
use crate::shared::wiring::WiringTest;

/// Examples shown after `--help`.
pub const EXAMPLES: &str = "Examples:
  trislide drive --rig rigs/smc3-two-boards.toml --check
  trislide drive --rig rigs/smc3-two-boards.toml --test d2 --duration 6
  trislide drive --rig rigs/smc3-two-boards.toml --log run.csv
  trislide drive --listen 127.0.0.1:9000 --send 127.0.0.1:9001 --log drive.csv
  trislide drive --duration 60 --watchdog 0.2 --json
  trislide drive --profile graveyard-spin --send 192.168.1.20:9001 --log run.csv
  trislide drive --game lfs --listen 127.0.0.1:30000 --send 192.168.1.20:9001
  trislide drive --game beamng --listen 127.0.0.1:4444 --view 127.0.0.1:8080
  sudo trislide drive --realtime 80 --cpu 1 --send 192.168.1.20:9001
  trislide drive --game forza --listen localhost:5300 --no-realtime
  trislide drive --game f1 --listen 0.0.0.0:20777 --allow-remote --from 192.168.1.10 --format smc3 \
      --output serial:/dev/ttyUSB0 --output serial:/dev/ttyUSB1 --output-rate 200
  trislide drive --game xplane --sim 127.0.0.1:49000 --format template \
      --template '<Axis1a><Axis2a><Axis3a><Axis4a><Axis5a><Axis6a><13>' \
      --output udp:192.168.1.30:7000

Packets (version 1, little-endian) are documented byte by byte in the module docs of
crates/trislide-cli/src/shared/packets.rs and in README.md: 68-byte input (TSIN, kind 1 vehicle
motion, 2 pose, 3 park), 132-byte output (TSOU, status word, sequence, set-point positions
and speeds). The machine engages on the first valid packet and parks when input stops.";

/// Options of `trislide drive`.
#[derive(Debug, Args)]
pub struct DriveArgs {
    /// A rig file (TOML): the platform, the game, addresses, rates, real-time, the effects'
    /// gains, `[cueing]` (its `kind`: `washout` or `mpc`, as `--cueing`), `[mpc]` and every
    /// output with its channels and counts (see the README and `rigs/`). Each key is a
    /// flag's; a flag given overrides the file.
    #[arg(long, value_name = "FILE")]
    pub rig: Option<PathBuf>,
    /// Print the resolved rig (each output's channels with their counts at home and at the
    /// travel ends) and exit without moving anything.
    #[arg(long)]
    pub check: bool,
    /// The wiring test: move one actuator alone (`d1`..`l3`, or `all` each in turn) in a
    /// 0.2 Hz sine of up to ±10 mm about home through the outputs, the others held at home;
    /// engage, park and Ctrl-C as usual.
    #[arg(long, value_name = "AXIS", conflicts_with_all = ["game", "profile"])]
    pub test: Option<String>,
    /// Address to receive input packets on (loopback unless --allow-remote; `localhost`
    /// allowed). Default 127.0.0.1:9000.
    #[arg(long, value_name = "ADDR")]
    pub listen: Option<String>,
    /// Take input packets only from this sender (`IP`, `IP:PORT` or `localhost`); others are
    /// counted (`wrong_sender`) and ignored.
    #[arg(long, value_name = "ADDR")]
    pub from: Option<String>,
    /// Let --listen and --view bind an address other than loopback (another machine then
    /// reaches the loop or the page: use --from to take packets from one sender only).
    #[arg(long)]
    pub allow_remote: bool,
    /// Address to send trislide-v1 set-point packets to. Default 127.0.0.1:9001.
    #[arg(long, value_name = "ADDR")]
    pub send: Option<String>,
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
    /// Play a training profile (a built-in name, see `trislide profile --list`, or a file)
    /// instead of following input packets: it starts at once, the turntable on; a park
    /// packet, Ctrl-C or --duration parks the machine, the turntable stopping at
    /// `[turntable] park_deg_s2` (10 °/s²), and it parks at the profile's end; a second Ctrl-C
    /// or park packet stops the turntable at the machine's maximum.
    #[arg(long, value_name = "NAME|FILE", conflicts_with = "game")]
    pub profile: Option<String>,
    /// Play a profile the machine cannot give everything it asks (said by phase), as the
    /// machine can; without it such a profile is refused.
    #[arg(long, requires = "profile")]
    pub allow_limited: bool,
    /// Read a game's own telemetry packets instead of trislide's (any case): `lfs` (Live for
    /// Speed OutSim), `forza` (Forza Data Out), `beamng` (BeamNG.drive MotionSim), `f1` (F1 23,
    /// 24, 25), `codemasters` (DiRT Rally, DiRT 4, GRID with extradata=3) or `xplane` (X-Plane
    /// DATA output, or RREF with --sim); see the README for the game-side settings.
    #[arg(long, value_name = "NAME")]
    pub game: Option<String>,
    /// X-Plane's address (its UDP port is 49000): with `--game xplane`, subscribe to its
    /// g-load and body-rate datarefs (RREF) from the --listen socket, so that nothing needs
    /// setting in the sim; unsubscribed at the end.
    #[arg(long, value_name = "ADDR")]
    pub sim: Option<String>,
    /// Also serve the 3D page on this address (e.g. 127.0.0.1:8080): it follows the set-points
    /// live over a WebSocket, with the incoming cues, the status bits and the packet counters,
    /// the turntable, and with a profile its phases and the rider's perceived motion.
    #[arg(long, value_name = "ADDR")]
    pub view: Option<String>,
    /// Run the loop under the real-time scheduler (SCHED_FIFO) at this priority, 1 to 99, with
    /// the process's memory locked in RAM, or stop with the reason where the system refuses
    /// (Linux; needs root, CAP_SYS_NICE and CAP_IPC_LOCK, or rtprio and memlock limits).
    /// Without it the loop asks for priority 80 and, where refused, says so and runs at the
    /// ordinary priority. The log and view threads keep the ordinary scheduler.
    #[arg(long, value_name = "PRIORITY", value_parser = clap::value_parser!(u8).range(1..=99))]
    pub realtime: Option<u8>,
    /// Run the loop at the ordinary priority, without asking for the real-time scheduler.
    #[arg(long, conflicts_with = "realtime")]
    pub no_realtime: bool,
    /// Run the loop on this CPU only (from 0; Linux), e.g. one kept free of other work with
    /// the kernel's `isolcpus`.
    #[arg(long, value_name = "CPU")]
    pub cpu: Option<usize>,
    /// Tick rate, Hz. Default 1000.
    #[arg(long, value_name = "HZ")]
    pub rate: Option<f64>,
    /// Engage and park ramp, s. Default 2.
    #[arg(long, value_name = "S")]
    pub ramp: Option<f64>,
    /// Park when no valid input came for this long, s. Default 0.1.
    #[arg(long, value_name = "S")]
    pub watchdog: Option<f64>,
    /// Send yaw to a 360° turntable under the platform (continuous, no washout); implied by a
    /// `[turntable]` table in the description.
    #[arg(long)]
    pub turntable: bool,
    /// Where set-points go and in what format.
    #[command(flatten)]
    pub outputs: OutputArgs,

    /// The washout or the predictive cueing (`--cueing mpc`) of a game's motion.
    #[command(flatten)]
    pub cueing: CueingArgs,
}

/// The default real-time priority.
const DEFAULT_PRIORITY: u8 = 80;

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

/// The log, written by a thread of its own: the loop hands it each line without waiting (a
/// slow disk cannot stall a tick); a line the queue has no room for is counted and dropped.
struct LogThread {
    lines: std::sync::mpsc::SyncSender<String>,
    writer: std::thread::JoinHandle<io::Result<()>>,
    dropped: u64,
}

impl LogThread {
    /// Lines the queue holds (about a minute at 1 kHz).
    const QUEUE: usize = 1 << 16;

    /// Creates the file (`-` for standard output) and starts the writer with `header`.
    fn spawn(path: &std::path::Path, header: String) -> Result<Self> {
        let file = if path.as_os_str() == "-" {
            None
        } else {
            Some(
                std::fs::File::create(path)
                    .with_context(|| format!("cannot create {}", path.display()))?,
            )
        };
        let (lines, queue) = std::sync::mpsc::sync_channel::<String>(Self::QUEUE);
        let writer = std::thread::spawn(move || -> io::Result<()> {
            let mut w: Box<dyn Write> = match file {
                Some(f) => Box::new(io::BufWriter::with_capacity(1 << 20, f)),
                None => Box::new(io::BufWriter::new(io::stdout().lock())),
            };
            writeln!(w, "{header}")?;
            for line in queue {
                w.write_all(line.as_bytes())?;
                w.write_all(b"\n")?;
            }
            w.flush()
        });
        Ok(Self {
            lines,
            writer,
            dropped: 0,
        })
    }

    /// Queues a line, or counts it dropped.
    fn send(&mut self, line: String) {
        if self.lines.try_send(line).is_err() {
            self.dropped += 1;
        }
    }

    /// Waits for the writer to write everything queued; the lines dropped.
    fn finish(self) -> Result<u64> {
        let Self {
            lines,
            writer,
            dropped,
        } = self;
        drop(lines);
        writer
            .join()
            .map_err(|_| anyhow!("the log writer failed"))?
            .context("cannot write the log")?;
        Ok(dropped)
    }
}

/// Messages for standard error, written by a thread of its own: the loop hands each over
/// without waiting (a full queue drops it, counted).
struct Notices {
    lines: std::sync::mpsc::SyncSender<String>,
    dropped: u64,
}

impl Notices {
    fn spawn() -> Self {
        let (lines, queue) = std::sync::mpsc::sync_channel::<String>(256);
        std::thread::spawn(move || {
            for line in queue {
                eprintln!("trislide drive: {line}");
            }
        });
        Self { lines, dropped: 0 }
    }

    fn say(&mut self, line: String) {
        if self.lines.try_send(line).is_err() {
            self.dropped += 1;
        }
    }
}

/// Why a packet was turned away: a game's [`Rejection`], or the loop's own reasons.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Turned {
    Game(Rejection),
    WrongSender,
    NotTrislideV1,
}

impl Turned {
    /// Its name in `rejected_by_reason`.
    fn name(self) -> &'static str {
        match self {
            Self::Game(r) => r.name(),
            Self::WrongSender => "wrong_sender",
            Self::NotTrislideV1 => "not_trislide_v1",
        }
    }
}

/// What a packet's first bytes say it is, when another known format's: its name.
fn known_format(bytes: &[u8]) -> Option<&'static str> {
    match bytes.get(0..4)? {
        b"TSIN" => Some("trislide-v1 input (TSIN)"),
        b"TSOU" => Some("trislide-v1 output (TSOU)"),
        b"LFST" => Some("Live for Speed OutSimPack2 (LFST)"),
        b"BNG1" => Some("BeamNG.drive MotionSim (BNG1)"),
        b"DATA" | b"RREF" => Some("X-Plane (DATA or RREF)"),
        _ => match u16::from_le_bytes([bytes[0], bytes[1]]) {
            2023..=2025 => Some("F1 23/24/25"),
            _ => None,
        },
    }
}

/// A rejection said in words, for standard error: what came and what was expected.
fn said(
    game: Option<Game>,
    why: Turned,
    size: usize,
    sample: Option<&'static str>,
    from: &str,
) -> String {
    match (game, why) {
        (Some(g), Turned::Game(Rejection::Size)) => match g.who_else_sends(size) {
            Some(who) => format!(
                "{size}-byte packets are not {}'s: is another game sending here? {who}",
                g.title()
            ),
            None => format!(
                "{size}-byte packets are not {}'s ({} sends {})",
                g.title(),
                g.title(),
                g.sizes()
            ),
        },
        (Some(g), Turned::Game(Rejection::Magic)) => match sample {
            Some(f) => format!(
                "{f} packets are not {}'s: is another program sending here? ({})",
                g.title(),
                Rejection::Magic.expected(g)
            ),
            None => format!(
                "packets with a header that is not {}'s: is another program sending here? ({})",
                g.title(),
                Rejection::Magic.expected(g)
            ),
        },
        (Some(g), Turned::Game(r)) => format!(
            "packets rejected ({}): expected {}",
            r.name(),
            Rejection::expected(r, g)
        ),
        (_, Turned::WrongSender) => {
            format!("packets from {from} are not from the --from sender: ignored")
        }
        (_, _) => {
            let who: Vec<String> = Game::ALL
                .iter()
                .filter(|g| g.sends_size(size) && **g != Game::XPlane)
                .map(|g| format!("--game {}", g.name()))
                .collect();
            let hint = match sample {
                Some(f) => format!(": they look like {f}"),
                None if !who.is_empty() => {
                    format!(": is a game sending here? ({})", who.join(" or "))
                }
                None => String::new(),
            };
            format!(
                "{size}-byte packets are not trislide-v1 input ({INPUT_SIZE} bytes, TSIN, version {VERSION}, kind 1 to 3){hint}"
            )
        }
    }
}

/// A rejection in the text summary: its count, what it was and what was expected.
fn summarised(game: Option<Game>, why: Turned, size: usize, count: usize) -> String {
    match (game, why) {
        (Some(g), Turned::Game(Rejection::Size)) => format!(
            "{count} size {size} bytes ({} sends {})",
            g.title(),
            g.sizes()
        ),
        (Some(g), Turned::Game(r)) => format!("{count} {} ({})", r.name(), r.expected(g)),
        (_, Turned::WrongSender) => format!("{count} wrong_sender (not from --from)"),
        (_, _) => format!(
            "{count} not_trislide_v1 {size} bytes (trislide-v1 input is {INPUT_SIZE} bytes, TSIN)"
        ),
    }
}

/// The settings of a run: the flags over the rig file over the defaults.
struct Resolved {
    machine: Machine,
    /// `--cueing`, else the rig file's `[cueing] kind` (not for a profile or a wiring test,
    /// whose references are followed as they are), else the washout.
    cueing: CueingKind,
    game: Option<Game>,
    listen: SocketAddr,
    allow_remote: bool,
    from: Option<Sender>,
    send: SocketAddr,
    sim: Option<SocketAddr>,
    view: Option<SocketAddr>,
    realtime: RealtimeChoice,
    cpu: Option<usize>,
    log: Option<PathBuf>,
    settings: DriveSettings,
    effects: Effects,
    outputs: Vec<crate::shared::controllers::OutputSpec>,
    output_names: Vec<String>,
    rig: Option<PathBuf>,
}

fn resolve(machine: &Machine, platform_given: bool, args: &DriveArgs) -> Result<Resolved> {
    let rig = match &args.rig {
        Some(path) => Rig::load(path)?,
        None => Rig::default(),
    };
    let mut machine = match (&rig.platform, platform_given) {
        (Some(p), false) => crate::shared::machine::load_machine(Some(Path::new(p)))
            .with_context(|| format!("{}: platform", rig.path.display()))?,
        _ => machine.clone(),
    };
    rig.apply_cueing(&mut machine)?;
    let game = match &args.game {
        Some(name) => Some(crate::shared::vehicle::game_named(name)?),
        None if args.profile.is_some() || args.test.is_some() => None,
        None => rig.game,
    };
    let address = |flag: &Option<String>,
                   what: &str,
                   file: Option<SocketAddr>|
     -> Result<Option<SocketAddr>> {
        match flag {
            Some(text) => parse_address(text, what).map(Some),
            None => Ok(file),
        }
    };
    let listen = address(&args.listen, "--listen", rig.listen)?
        .unwrap_or_else(|| SocketAddr::from(([127, 0, 0, 1], 9000)));
    let send = address(&args.send, "--send", None)?
        .unwrap_or_else(|| SocketAddr::from(([127, 0, 0, 1], 9001)));
    let sim = address(&args.sim, "--sim", rig.sim)?;
    let view = address(&args.view, "--view", rig.view)?;
    let from = match &args.from {
        Some(text) => Some(parse_sender(text, "--from")?),
        None => rig.from,
    };
    let realtime = if args.no_realtime {
        RealtimeChoice::Off
    } else if let Some(p) = args.realtime {
        RealtimeChoice::Required(p)
    } else {
        rig.realtime
            .unwrap_or(RealtimeChoice::Auto(DEFAULT_PRIORITY))
    };
    let settings = DriveSettings {
        rate: args.rate.or(rig.rate_hz).unwrap_or(1000.0),
        ramp: args.ramp.or(rig.ramp_s).unwrap_or(2.0),
        watchdog: args.watchdog.or(rig.watchdog_s).unwrap_or(0.1),
        turntable: args.turntable,
    };
    // Outputs: the flags' when --output or --format is given, else the file's.
    let flags_give_outputs =
        !args.outputs.output.is_empty() || args.outputs.format != "trislide-v1";
    let (outputs, output_names) = if flags_give_outputs {
        (Vec::new(), Vec::new())
    } else {
        (rig.outputs.clone(), rig.output_names.clone())
    };
    let followed = args.profile.is_some() || args.test.is_some();
    Ok(Resolved {
        cueing: args
            .cueing
            .kind(if followed { None } else { rig.cueing_kind }),
        effects: rig.effects(game),
        game,
        listen,
        allow_remote: args.allow_remote || rig.allow_remote,
        from,
        send,
        sim,
        view,
        realtime,
        cpu: args.cpu.or(rig.cpu),
        log: args.log.clone().or(rig.log.clone()),
        settings,
        outputs,
        output_names,
        rig: args.rig.clone(),
        machine,
    })
}

/// Applies the loop's scheduling; what it got, and the words said at start.
fn apply_realtime(choice: RealtimeChoice, cpu: Option<usize>) -> Result<(Realtime, String)> {
    Realtime {
        priority: None,
        cpu,
    }
    .apply()?;
    let pinned = cpu.map(|c| format!(", on CPU {c}")).unwrap_or_default();
    match choice {
        RealtimeChoice::Off => Ok((
            Realtime {
                priority: None,
                cpu,
            },
            format!(
                "the loop runs at ordinary priority (--no-realtime){pinned}: other programs on this machine can delay its ticks"
            ),
        )),
        RealtimeChoice::Required(p) => {
            let r = Realtime {
                priority: Some(p),
                cpu,
            };
            r.apply()?;
            Ok((
                r,
                format!("the loop runs {}", r.describe().unwrap_or_default()),
            ))
        }
        RealtimeChoice::Auto(p) => {
            let r = Realtime {
                priority: Some(p),
                cpu,
            };
            match r.apply() {
                Ok(()) => Ok((
                    r,
                    format!(
                        "the loop runs {} (the default; --no-realtime opts out)",
                        r.describe().unwrap_or_default()
                    ),
                )),
                Err(e) => {
                    crate::shared::realtime::ordinary();
                    Ok((
                        Realtime {
                            priority: None,
                            cpu,
                        },
                        format!(
                            "the loop runs at ordinary priority{pinned}: the real-time scheduler was refused ({e:#}); other programs on this machine can then delay ticks, late set-points stall the motion and the watchdog may park the rig mid-drive"
                        ),
                    ))
                }
            }
        }
    }
}

/// `drive --check`: the resolved rig, in words.
fn check(r: &Resolved, outputs: &[crate::shared::controllers::PreparedOutput]) -> Result<String> {
    use std::fmt::Write as _;
    let m = &r.machine;
    let mut out = String::new();
    let home = trislide::inverse_kinematics(&m.platform, &trislide::Pose::HOME)
        .map_err(|e| anyhow!("home: {e}"))?
        .joints
        .to_array();
    let [l_min, l_max] = m.platform.leg_length_range();
    writeln!(
        out,
        "rig: {}",
        r.rig
            .as_ref()
            .map_or_else(|| "(flags only)".to_owned(), |p| p.display().to_string())
    )?;
    writeln!(out, "platform: {}", m.platform.name())?;
    writeln!(
        out,
        "input: {} on {}{}{}",
        r.game.map_or("trislide-v1", Game::name),
        r.listen,
        if r.allow_remote {
            " (remote allowed)"
        } else {
            ""
        },
        r.from
            .map(|f| format!(", only from {f:?}"))
            .unwrap_or_default()
    )?;
    writeln!(
        out,
        "loop: {} Hz, watchdog {} s, ramp {} s, realtime {}{}",
        r.settings.rate,
        r.settings.watchdog,
        r.settings.ramp,
        match r.realtime {
            RealtimeChoice::Auto(p) => format!("{p} where allowed"),
            RealtimeChoice::Required(p) => format!("{p} (required)"),
            RealtimeChoice::Off => "off".to_owned(),
        },
        r.cpu.map(|c| format!(", CPU {c}")).unwrap_or_default()
    )?;
    if let Some(l) = &r.log {
        writeln!(out, "log: {}", l.display())?;
    }
    if let Some(v) = r.view {
        writeln!(out, "view: http://{v}/")?;
    }
    writeln!(
        out,
        "effects{}: {}",
        r.game
            .map(|g| format!(" for {}", g.name()))
            .unwrap_or_default(),
        Effects::NAMES
            .iter()
            .zip(r.effects.gains())
            .map(|(n, g)| format!("{n} {g}"))
            .collect::<Vec<_>>()
            .join(", ")
    )?;
    let c = &m.cueing;
    writeln!(
        out,
        "cueing: {}; translational_scale {:?}, rotational_scale {:?}, translational_break_rad_s {}, tilt_max_deg {:.1}, tilt_rate_max_deg_s {:.1}, tilt_acceleration_max_deg_s2 {:.1}",
        match r.cueing {
            CueingKind::Washout => "washout",
            CueingKind::Mpc => "mpc",
        },
        c.translational_scale,
        c.rotational_scale,
        c.translational_break,
        c.tilt_max.to_degrees(),
        c.tilt_rate_max.to_degrees(),
        c.tilt_acceleration_max.to_degrees()
    )?;
    if r.cueing == CueingKind::Mpc {
        let p = &m.mpc;
        // To the file's precision: the radians' round trip leaves 1e-17s.
        let rounded = |v: f64| (v * 1e9).round() / 1e9;
        writeln!(
            out,
            "mpc: horizon_s {}, step_s {}, step_growth {} ({} steps), rate_hz {}, specific_force_weight {:?}, angular_velocity_weight {:?} per (°/s)², tilt_rate_max_deg_s [{}], rotation_pass_hz {}, reference_decay_s {:?}",
            p.horizon,
            p.step,
            p.step_growth,
            p.steps(),
            p.rate,
            p.specific_force_weight,
            p.angular_velocity_weight
                .map(|w| rounded(w * 1f64.to_radians().powi(2))),
            p.tilt_rate_max
                .map(|r| r.map_or_else(
                    || "none".to_owned(),
                    |r| rounded(r.to_degrees()).to_string()
                ))
                .join(", "),
            p.rotation_pass_hz,
            p.reference_decay
        )?;
    }
    let mut driven = [false; 6];
    for (k, o) in outputs.iter().enumerate() {
        writeln!(
            out,
            "output {}: {} {}, {}",
            k + 1,
            o.spec.to,
            o.format.name(),
            o.period.map_or_else(
                || "a frame a tick".to_owned(),
                |p| format!("{} Hz", 1.0 / p)
            )
        )?;
        for (n, ch) in o.channels.iter().enumerate() {
            driven[ch.actuator] = true;
            let (low, high) = if ch.actuator < 3 {
                (0.0, m.platform.slideways()[ch.actuator].length)
            } else {
                (l_min, l_max)
            };
            let x = (home[ch.actuator] - low) / (high - low);
            let label = match &o.format {
                SetPointFormat::Controller(trislide::drive::output::Format::Smc3) => {
                    char::from(b'A' + n as u8).to_string()
                }
                SetPointFormat::Controller(trislide::drive::output::Format::ODrive { .. }) => {
                    format!("axis {n}")
                }
                _ => format!("<Axis{}a>", n + 1),
            };
            match o.format {
                SetPointFormat::Controller(trislide::drive::output::Format::ODrive { .. }) => {
                    writeln!(
                        out,
                        "  {label}: {} (travel {:.1} to {:.1} mm, home {:.1} mm)",
                        ACTUATORS[ch.actuator],
                        low * 1e3,
                        high * 1e3,
                        home[ch.actuator] * 1e3
                    )?
                }
                _ => writeln!(
                    out,
                    "  {label}: {} counts {} at travel start ({:.1} mm), {} at home ({:.1} mm), {} at travel end ({:.1} mm){}",
                    ACTUATORS[ch.actuator],
                    ch.counts[0],
                    low * 1e3,
                    ch.count(x),
                    home[ch.actuator] * 1e3,
                    ch.counts[1],
                    high * 1e3,
                    if ch.counts[1] < ch.counts[0] {
                        ", inverted"
                    } else {
                        ""
                    }
                )?,
            }
        }
    }
    if outputs.iter().any(|o| !o.channels.is_empty()) {
        let missing: Vec<&str> = (0..6)
            .filter(|k| !driven[*k])
            .map(|k| ACTUATORS[k])
            .collect();
        if !missing.is_empty() {
            writeln!(out, "warning: no output drives {}", missing.join(", "))?;
        }
    }
    Ok(out)
}

/// `trislide drive`: the real-time loop (`platform_given`: whether `--platform` was, which
/// then goes over the rig file's `platform`).
///
/// # Errors
/// When the rig file, an address or an output is bad, the sockets cannot be opened or the
/// log written.
#[allow(clippy::too_many_lines)]
pub fn run(machine: &Machine, platform_given: bool, args: &DriveArgs) -> Result<u8> {
    let r = resolve(machine, platform_given, args)?;
    let machine = &r.machine;
    let mut options = r.settings.options(machine)?;
    if args.cueing.cueing == Some(CueingKind::Mpc)
        && (args.profile.is_some() || args.test.is_some())
    {
        return Err(anyhow!(
            "--cueing mpc cues a game's motion: a profile's and a wiring test's references are \
             followed as they are (leave --cueing out)"
        ));
    }
    // The predictive cueing solves on a thread of its own, started by `Driver::new` before the
    // loop's real-time scheduling, so that it keeps the ordinary priority.
    CueingArgs::apply(
        r.cueing,
        machine,
        &mut options,
        trislide::drive::mpc::Solving::Thread,
    );
    let game = r.game;
    let mut decoder = game.map(|g| Decoder::new(g, machine.cueing.gravity));
    if r.sim.is_some() && game != Some(Game::XPlane) {
        return Err(anyhow!(
            "--sim is X-Plane's address: it needs --game xplane"
        ));
    }
    // The outputs: the rig file's, or the flags'.
    let specs: Vec<crate::shared::controllers::PreparedOutput> = r
        .outputs
        .iter()
        .enumerate()
        .map(|(k, o)| o.prepare(options.period, &r.output_names[k]))
        .collect::<Result<_>>()?;
    if args.check {
        crate::shared::check_loopback("--listen", r.listen, r.allow_remote)?;
        let prepared = if specs.is_empty() {
            args.outputs.prepare_all(r.send, options.period)?
        } else {
            specs
        };
        for output in &prepared {
            output.check_bandwidth(options.period)?;
        }
        write!(io::stdout().lock(), "{}", check(&r, &prepared)?)?;
        return Ok(0);
    }
    let mut outputs: Vec<Output> = if specs.is_empty() {
        args.outputs.open_all(r.send, options.period)?
    } else {
        specs
            .into_iter()
            .map(|p| p.open(options.period))
            .collect::<Result<_>>()?
    };
    let wiring = match &args.test {
        Some(axis) => Some(WiringTest::new(&machine.platform, axis, options.period)?),
        None => None,
    };
    let mut rejected_by: std::collections::BTreeMap<&'static str, usize> = Default::default();
    let mut rejected_detail: std::collections::BTreeMap<(Turned, usize), usize> =
        Default::default();
    let profile = match &args.profile {
        Some(name) => {
            let profile = trislide::description::profile_file::load_profile(name)?;
            let profile =
                crate::shared::trainer::admit(machine, profile, &options, args.allow_limited)?;
            options.turntable = true;
            eprintln!(
                "trislide drive: playing profile {} ({:.1} s, {} phases); Ctrl-C parks, the turntable stopping at {} °/s² (a second Ctrl-C: at the machine's maximum, {} °/s²)",
                profile.name,
                profile.duration(),
                profile.phases.len(),
                round3(
                    options
                        .turntable_stop
                        .min(options.turntable_limits[1])
                        .to_degrees()
                ),
                round3(options.turntable_limits[1].to_degrees())
            );
            Some(profile)
        }
        None => None,
    };
    let references = profile.as_ref().map(|p| p.references(options.period));
    // The log's phase cells, CSV-quoted where a name needs it.
    let phase_cells: Vec<String> = profile.as_ref().map_or_else(Vec::new, |p| {
        p.phases.iter().map(|ph| csv_cell(&ph.name)).collect()
    });
    if let Some(w) = &wiring {
        eprintln!(
            "trislide drive: wiring test: {} at {} Hz, the others held at home; Ctrl-C parks",
            w.describe(),
            crate::shared::wiring::FREQUENCY_HZ
        );
    }
    crate::shared::check_loopback("--listen", r.listen, r.allow_remote)?;
    if let Some(view) = r.view {
        crate::shared::check_loopback("--view", view, r.allow_remote)?;
    }
    let socket = UdpSocket::bind(r.listen)
        .map_err(|e| crate::shared::bind_failure("--listen", r.listen, &e))?;
    socket.set_nonblocking(true)?;
    let local = socket.local_addr()?;
    let names: Vec<String> = outputs.iter().map(|o| o.name.clone()).collect();
    let mut formats: Vec<&'static str> = outputs.iter().map(|o| o.format.name()).collect();
    formats.dedup();
    let tick_rate = 1.0 / options.period;
    let frame_rates: Vec<String> = outputs
        .iter()
        .map(|o| format!("{}", o.period.map_or(tick_rate, |p| 1.0 / p)))
        .collect();
    let mut frame_rates_unique = frame_rates.clone();
    frame_rates_unique.dedup();
    let input_words = match game {
        Some(g) => format!("{} packets", g.title()),
        None if wiring.is_some() => "nothing (wiring test)".to_owned(),
        None => format!("trislide-v1 packets v{VERSION}, {INPUT_SIZE} bytes"),
    };
    if formats == ["trislide-v1"] {
        eprintln!(
            "trislide drive: listening on {local} for {input_words}, sending to {} at {} Hz ({OUTPUT_SIZE}-byte trislide-v1 packets)",
            names.join(", "),
            frame_rates_unique.join("/"),
        );
    } else {
        eprintln!(
            "trislide drive: listening on {local} for {input_words}, ticking at {tick_rate} Hz, sending {} frames to {} at {} Hz",
            formats.join("/"),
            names.join(", "),
            frame_rates_unique.join("/")
        );
    }
    if r.effects != Effects::ONE {
        eprintln!(
            "trislide drive: effects {}",
            Effects::NAMES
                .iter()
                .zip(r.effects.gains())
                .filter(|(_, g)| *g != 1.0)
                .map(|(n, g)| format!("{n} {g}"))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    // X-Plane: subscribe to its datarefs, again every 2 s while none answer.
    let subscribe = |rate: i32| {
        if let Some(sim) = r.sim {
            for k in 0..xplane::DATAREFS.len() {
                let _ = socket.send_to(&xplane::subscription(k, rate), sim);
            }
        }
    };
    let subscription_rate = (1.0 / options.period).clamp(1.0, 100.0) as i32;
    subscribe(subscription_rate);
    let mut last_accepted = Instant::now();
    let mut last_subscribed = Instant::now();
    let source = match (&game, &args.profile, &args.test) {
        (Some(g), _, _) => g.name().to_owned(),
        (None, Some(p), _) => format!("profile {p}"),
        (None, None, Some(t)) => format!("wiring test {t}"),
        (None, None, None) => "trislide-v1".to_owned(),
    };
    // The live view: a server thread, and a feeder thread that takes every tick from the loop
    // and puts a frame every 33 ms (`shared::live`).
    let mut live = match r.view {
        Some(addr) => {
            let listener = crate::shared::bind_tcp("--view", addr)?;
            let (sender, receiver) = crate::shared::web::live_frames();
            let served = machine.clone();
            eprintln!(
                "trislide drive: the live view is on http://{}/",
                listener.local_addr()?
            );
            let view = crate::shared::web::Live {
                frames: receiver,
                profile: profile.as_ref().map(crate::shared::live::profile_json),
            };
            std::thread::spawn(move || {
                if let Err(e) = crate::shared::web::serve_on(listener, &served, Some(view)) {
                    eprintln!("trislide drive: the live view stopped: {e:#}");
                }
            });
            Some(crate::shared::live::LiveFeed::spawn(
                machine,
                profile.as_ref(),
                source.clone(),
                sender,
            )?)
        }
        None => None,
    };
    let mut last_input: Option<(&'static str, [f64; 6])> = None;
    let mut driver = Driver::new(&machine.platform, options).map_err(|e| anyhow!("{e}"))?;
    let mut log = match &r.log {
        Some(path) => {
            let turntable = if options.turntable {
                ",turntable_deg,turntable_deg_s"
            } else {
                ""
            };
            let phase = if profile.is_some() { ",phase" } else { "" };
            Some(LogThread::spawn(
                path,
                format!(
                    "{CUE_HEADER}{turntable},received,in_kind,in_sequence,in_values,late_us{phase}"
                ),
            )?)
        }
        None => None,
    };
    let mut notices = Notices::spawn();
    // Ctrl-C (SIGINT) parks the machine before the loop ends, like --duration; a second one
    // stops the turntable at the machine's maximum. The handler counts them.
    let interrupted = std::sync::Arc::new(std::sync::atomic::AtomicUsize::new(0));
    {
        let count = interrupted.clone();
        if ctrlc::set_handler(move || {
            count.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
        })
        .is_err()
        {
            eprintln!("trislide drive: cannot catch Ctrl-C; it will stop the loop without parking");
        }
    }
    // Last, so that the log, notice and view threads started above keep the ordinary
    // scheduler.
    let (realtime, words) = apply_realtime(r.realtime, r.cpu)?;
    eprintln!("trislide drive: {words}");
    let period = Duration::from_secs_f64(options.period);
    let start = Instant::now();
    // The stop under way: why, when, and whether the turntable stops at the maximum.
    let mut stop: Option<StopNow> = None;
    let mut interrupts_at_stop = 0usize;
    // The loop gives up on a park that does not end by then (s of the drive's time).
    let mut give_up_at = f64::INFINITY;
    let mut tick: u64 = 0;
    let rate_hz = r.settings.rate;
    let mut buffer = [0u8; 2048];
    let mut ryu_buffer = ryu::Buffer::new();
    let mut sequence: u32 = 0;
    let mut last_tick: Option<Instant> = None;
    let mut jitter = Jitter::new();
    // Ticks that began more than a period after their deadline: their set-point missed its slot.
    let (mut deadline_misses, mut worst_late_us) = (0u64, 0.0f64);
    let (mut received, mut accepted, mut rejected, mut sent) = (0usize, 0usize, 0usize, 0usize);
    let mut output_errors = 0usize;
    // Whether the start string went out and the stop string is owed.
    let mut started = false;
    let mut parking_requested = false;
    // The turntable's rate at the last tick, rad/s.
    let mut driver_rate = 0.0f64;
    // The status word of the last tick.
    let mut last_status = status::PARKED;
    // Ticks on which the set-point generator's limiter acted (workspace, speed, acceleration).
    let mut limiter_ticks = 0u64;
    // The last rejection (its reason, size, what it looked like, its sender) and when the
    // silence was last said.
    let mut last_turned: Option<(Turned, usize, Option<&'static str>, SocketAddr)> = None;
    let (mut received_at_reminder, mut accepted_at_reminder, mut last_reminder) =
        (0usize, 0usize, 0.0f64);
    // The wiring test's joint range, per actuator (m).
    let mut joint_range = [[f64::MAX, f64::MIN]; 6];
    loop {
        let deadline = start + period * sequence;
        wait_until(deadline);
        let now = Instant::now();
        if let Some(last) = last_tick {
            jitter.add(((now - last).as_secs_f64() - options.period).abs() * 1e6);
        }
        let late = now.saturating_duration_since(deadline).as_secs_f64();
        // The tick's scheduled time (k / rate): what the set-point is for, and what the log
        // says; how late it ran goes in its own column.
        let t = tick as f64 / rate_hz;
        let wall = (now - start).as_secs_f64();
        worst_late_us = worst_late_us.max(late * 1e6);
        if late > options.period {
            deadline_misses += 1;
        }
        last_tick = Some(now);
        // The newest valid packet since the last tick.
        let mut newest: Option<InputPacket> = None;
        let mut from_game: Option<Input> = None;
        let mut count = 0;
        while let Ok((n, from)) = socket.recv_from(&mut buffer) {
            received += 1;
            let bytes = &buffer[..n];
            let turned = if r.from.is_some_and(|s| !s.matches(from)) {
                Some(Turned::WrongSender)
            } else {
                match &mut decoder {
                    Some(d) => match d.decode_at(wall, bytes) {
                        Ok(input) => {
                            if input.is_some() {
                                from_game = input;
                            }
                            None
                        }
                        Err(why) => Some(Turned::Game(why)),
                    },
                    None => match InputPacket::decode(bytes) {
                        Some(p) => {
                            newest = Some(p);
                            None
                        }
                        None => Some(Turned::NotTrislideV1),
                    },
                }
            };
            match turned {
                None => {
                    accepted += 1;
                    count += 1;
                    last_accepted = now;
                }
                Some(why) => {
                    rejected += 1;
                    *rejected_by.entry(why.name()).or_default() += 1;
                    let size =
                        if matches!(why, Turned::Game(Rejection::Size) | Turned::NotTrislideV1) {
                            n
                        } else {
                            0
                        };
                    let seen = rejected_detail.entry((why, size)).or_default();
                    *seen += 1;
                    let look = known_format(bytes);
                    if *seen == 1 && why != Turned::Game(Rejection::Unused) {
                        notices.say(said(game, why, n, look, &from.to_string()));
                    }
                    if why != Turned::Game(Rejection::Unused) {
                        last_turned = Some((why, n, look, from));
                    }
                }
            }
        }
        // Every 10 s while packets arrive and none are accepted: say why again.
        if t - last_reminder >= 10.0 {
            if received > received_at_reminder
                && accepted == accepted_at_reminder
                && let Some((why, n, look, from)) = last_turned
            {
                notices.say(format!(
                    "{} packets in {:.0} s, none accepted: {}",
                    received - received_at_reminder,
                    t - last_reminder,
                    said(game, why, n, look, &from.to_string())
                ));
            }
            last_reminder = t;
            received_at_reminder = received;
            accepted_at_reminder = accepted;
        }
        if r.sim.is_some()
            && now - last_accepted > Duration::from_secs(2)
            && now - last_subscribed > Duration::from_secs(2)
        {
            subscribe(subscription_rate);
            last_subscribed = now;
        }
        // The stop: Ctrl-C, --duration, and with a profile a park packet or its end; then a
        // second Ctrl-C, or with a profile a park packet 0.5 s or more after the first, stops
        // the turntable at the machine's maximum.
        let interrupts = interrupted.load(std::sync::atomic::Ordering::SeqCst);
        let park_packet =
            references.is_some() && newest.is_some_and(|p| matches!(p.to_input(), Input::Park));
        match &mut stop {
            None => {
                let cause = if interrupts > 0 {
                    Some("Ctrl-C")
                } else if park_packet {
                    Some("a park packet")
                } else if args.duration.is_some_and(|d| t >= d) {
                    Some("--duration")
                } else if references
                    .as_ref()
                    .is_some_and(|refs| tick as usize >= refs.len())
                {
                    Some("the profile's end")
                } else {
                    None
                };
                if let Some(cause) = cause {
                    interrupts_at_stop = interrupts;
                    let deceleration = driver.turntable_stop();
                    let spinning = driver_rate.abs() > 0.0;
                    notices.say(if spinning {
                        format!(
                            "{cause}: parking over the {} s ramp, the turntable stopping from {:.1} °/s at {} °/s²{}",
                            options.ramp,
                            driver_rate.to_degrees(),
                            round3(deceleration.to_degrees()),
                            if cause == "Ctrl-C" {
                                " (Ctrl-C again: at the machine's maximum)"
                            } else {
                                ""
                            }
                        )
                    } else if last_status & status::PARKED != 0 {
                        format!("{cause}: stopping (the machine is parked)")
                    } else {
                        format!("{cause}: parking over the {} s ramp", options.ramp)
                    });
                    stop = Some(StopNow {
                        cause,
                        at: t,
                        hard: None,
                        deceleration,
                    });
                    give_up_at = t
                        + 2.0 * options.ramp
                        + 5.0
                        + driver_rate.abs() / deceleration
                        + 2.0 * trislide::drive::setpoint::TURNTABLE_STOP_RAMP;
                }
            }
            Some(s) if s.hard.is_none() => {
                let again = if interrupts > interrupts_at_stop {
                    Some("a second Ctrl-C")
                } else if park_packet && t - s.at >= 0.5 {
                    Some("a second park packet")
                } else {
                    None
                };
                if let Some(cause) = again {
                    driver.stop_turntable_at_maximum();
                    s.hard = Some((cause, t));
                    s.deceleration = driver.turntable_stop();
                    notices.say(format!(
                        "{cause}: the turntable stops at the machine's maximum, {} °/s²",
                        round3(s.deceleration.to_degrees())
                    ));
                }
            }
            Some(_) => {}
        }
        let finishing = stop.is_some();
        let input = if finishing && !parking_requested {
            parking_requested = true;
            Some(Input::Park)
        } else if finishing {
            None
        } else if let Some(refs) = &references {
            refs.get(tick as usize).map(|r| Input::Motion {
                pose: r.pose,
                turntable: r.turntable,
            })
        } else if let Some(w) = &wiring {
            // Home while the machine engages, then the sine: no other joint moves during
            // the ramp's blend either.
            let n = sequence as usize;
            let begin = (options.ramp / options.period).ceil() as usize + 1;
            Some(Input::Pose(if n < begin {
                trislide::Pose::HOME
            } else {
                w.at(n - begin).0
            }))
        } else if game.is_some() {
            from_game.map(|i| r.effects.apply(i, machine.cueing.gravity))
        } else {
            newest.map(|p| r.effects.apply(p.to_input(), machine.cueing.gravity))
        };
        // What the live view shows as the input (only when there is a view).
        if let (Some(i), Some(_)) = (&input, &live) {
            last_input = Some(match i {
                Input::Vehicle {
                    specific_force: f,
                    angular_velocity: w,
                } => (
                    "vehicle",
                    [
                        f[0],
                        f[1],
                        f[2],
                        w[0].to_degrees(),
                        w[1].to_degrees(),
                        w[2].to_degrees(),
                    ],
                ),
                Input::Pose(p) | Input::Motion { pose: p, .. } => ("pose", p.to_mm_deg()),
                Input::Park => ("park", [0.0; 6]),
            });
        }
        let point = driver.tick(t, input);
        if point.status
            & (status::WORKSPACE_LIMIT | status::SPEED_LIMIT | status::ACCELERATION_LIMIT)
            != 0
        {
            limiter_ticks += 1;
        }
        driver_rate = point.turntable[1];
        last_status = point.status;
        // The profile's phase this tick played (none once stopped).
        let phase = match (&references, finishing) {
            (Some(refs), false) => refs.get(tick as usize).map(|r| r.phase),
            _ => None,
        };
        if wiring.is_some() {
            for (k, q) in point.joints.to_array().into_iter().enumerate() {
                joint_range[k] = [joint_range[k][0].min(q), joint_range[k][1].max(q)];
            }
        }
        if let Some(feed) = &mut live {
            feed.send(crate::shared::live::Sample {
                point,
                input: last_input,
                packets: [received, accepted, rejected],
                phase,
                stop,
            });
        }
        let moving = point.status & status::PARKED == 0;
        if moving && !started {
            started = true;
            output_errors += send_each(&mut outputs, &socket, |o| o.start.clone());
        }
        let mut frame_errors = 0;
        let mut frames_sent = false;
        for o in &mut outputs {
            if o.period.is_some_and(|_| t + 1e-9 < o.next_frame) {
                continue;
            }
            if let Some(p) = o.period {
                o.next_frame = (o.next_frame + p).max(t);
            }
            let frame = match &o.format {
                SetPointFormat::TrislideV1 => OutputPacket::from_set_point(sequence, &point)
                    .encode()
                    .to_vec(),
                SetPointFormat::Controller(f) => {
                    f.board_frame(&machine.platform, &point, &o.channels)
                }
            };
            frames_sent = true;
            if o.sink.send(&socket, &frame).is_err() {
                frame_errors += 1;
            }
        }
        output_errors += frame_errors;
        if frames_sent && frame_errors == 0 {
            sent += 1;
        }
        if !moving && started {
            started = false;
            output_errors += send_each(&mut outputs, &socket, |o| o.stop.clone());
        }
        if let Some(w) = &mut log {
            let mut line = set_point_row(&point, options.turntable, &mut ryu_buffer);
            match (newest, &from_game, game) {
                (Some(p), _, _) => {
                    line.push_str(&format!(",{count},{},{},", p.kind, p.sequence));
                    line.push_str(
                        &p.values
                            .iter()
                            .map(|v| ryu_buffer.format(*v).to_owned())
                            .collect::<Vec<_>>()
                            .join(" "),
                    );
                }
                (
                    None,
                    Some(Input::Vehicle {
                        specific_force: f,
                        angular_velocity: w,
                    }),
                    Some(g),
                ) => {
                    line.push_str(&format!(",{count},{},,", g.name()));
                    for (k, v) in f.iter().chain(w.iter()).enumerate() {
                        if k > 0 {
                            line.push(';');
                        }
                        line.push_str(ryu_buffer.format(*v));
                    }
                }
                (None, Some(Input::Park), Some(g)) => {
                    line.push_str(&format!(",{count},{},,park", g.name()))
                }
                _ => line.push_str(&format!(",{count},,,")),
            }
            line.push_str(&format!(",{:.0}", late * 1e6));
            if references.is_some() {
                line.push(',');
                if let Some(k) = phase {
                    line.push_str(&phase_cells[k]);
                }
            }
            w.send(line);
        }
        sequence = sequence.wrapping_add(1);
        tick += 1;
        if finishing && point.status & status::PARKED != 0 && point.turntable[1] == 0.0 {
            break;
        }
        if t > give_up_at {
            notices.say(format!(
                "the park did not end within {:.1} s: the loop stops here",
                give_up_at - stop.map_or(0.0, |s| s.at)
            ));
            break;
        }
    }
    let live_dropped = match live {
        Some(feed) => {
            let dropped = feed.dropped;
            feed.finish();
            dropped
        }
        None => 0,
    };
    subscribe(0);
    if started {
        output_errors += send_each(&mut outputs, &socket, |o| o.stop.clone());
    }
    let log_dropped = match log {
        Some(w) => w.finish()?,
        None => 0,
    };
    if log_dropped > 0 {
        eprintln!(
            "trislide drive: {log_dropped} log lines dropped: the disk did not keep up with the loop"
        );
    }
    // Let the notice thread write what is queued before the summary.
    drop(notices.lines);
    std::thread::sleep(Duration::from_millis(20));
    let (median, p99, p999, worst) = (
        jitter.quantile(0.5),
        jitter.quantile(0.99),
        jitter.quantile(0.999),
        jitter.max_us,
    );
    let wiring_summary = wiring.as_ref().map(|w| {
        let moved: Vec<serde_json::Value> = (0..6)
            .map(|k| {
                json!({
                    "axis": ACTUATORS[k],
                    "min_mm": joint_range[k][0] * 1e3,
                    "max_mm": joint_range[k][1] * 1e3,
                    "home_mm": w.home[k] * 1e3,
                    "tested": w.axes.iter().any(|a| a.actuator == k),
                })
            })
            .collect();
        moved
    });
    if args.json {
        let mut summary = json!({
            "ticks": sequence,
            "received": received,
            "rejected": rejected,
            "sent": sent,
            "format": formats.join(","),
            "outputs": names,
            "output_errors": output_errors,
            "accepted": accepted,
            "rejected_by_reason": rejected_by,
            "period_jitter_us": {"median": median, "p99": p99, "p999": p999, "max": worst},
            "deadline_misses": deadline_misses,
            "latest_tick_us": worst_late_us,
            "log_lines_dropped": log_dropped,
            "live_samples_dropped": live_dropped,
            "stop": stop.map(|s| s.to_json()),
            "cueing": if options.mpc.is_some() { "mpc" } else { "washout" },
            "limiter_ticks": limiter_ticks,
            "mpc": driver.mpc_stats().map(mpc_json),
            "notices_dropped": notices.dropped,
            "realtime": {
                "sched_fifo_priority": realtime.priority,
                "memory_locked": realtime.priority.is_some(),
                "cpu": realtime.cpu,
            },
            "effects": Effects::NAMES.iter().zip(r.effects.gains()).map(|(n, g)| ((*n).to_owned(), json!(g))).collect::<serde_json::Map<_, _>>(),
        });
        if let Some(w) = wiring_summary {
            summary["wiring_test"] = json!(w);
        }
        writeln!(io::stdout().lock(), "{summary:#}")?;
    } else {
        let reasons = if rejected_detail.is_empty() {
            String::new()
        } else {
            let mut list: Vec<String> = rejected_detail
                .iter()
                .map(|((why, size), count)| summarised(game, *why, *size, *count))
                .collect();
            list.sort();
            format!(": {}", list.join("; "))
        };
        eprintln!(
            "trislide drive: {sequence} ticks, {received} packets received ({accepted} accepted, {rejected} rejected{reasons}), {sent} frames sent ({output_errors} output errors); period jitter median {median:.1} µs, p99 {p99:.1} µs, p99.9 {p999:.1} µs, max {worst:.1} µs; {deadline_misses} deadline misses"
        );
        if let Some(s) = &stop {
            eprintln!(
                "trislide drive: {}",
                stop_words(s, options.ramp, options.turntable)
            );
        }
        if live_dropped > 0 {
            eprintln!(
                "trislide drive: {live_dropped} ticks did not reach the live view (its thread did not keep up)"
            );
        }
        if let Some(m) = driver.mpc_stats() {
            eprintln!("trislide drive: {}", mpc_words(m));
        }
        if limiter_ticks > 0 {
            eprintln!(
                "trislide drive: the limiter acted on {limiter_ticks} ticks (workspace, actuator speed or acceleration)"
            );
        }
        if let Some(w) = &wiring {
            for a in &w.axes {
                let [lo, hi] = joint_range[a.actuator];
                eprintln!(
                    "trislide drive: wiring test: {} moved from {:.1} to {:.1} mm ({:.1} mm range, home {:.1} mm)",
                    ACTUATORS[a.actuator],
                    lo * 1e3,
                    hi * 1e3,
                    (hi - lo) * 1e3,
                    w.home[a.actuator] * 1e3
                );
            }
            let still: Vec<String> = (0..6)
                .filter(|k| !w.axes.iter().any(|a| a.actuator == *k))
                .map(|k| {
                    format!(
                        "{} {:.3} mm",
                        ACTUATORS[k],
                        (joint_range[k][1] - joint_range[k][0]) * 1e3
                    )
                })
                .collect();
            if !still.is_empty() {
                eprintln!(
                    "trislide drive: wiring test: held at home (range): {}",
                    still.join(", ")
                );
            }
        }
    }
    Ok(0)
}

/// A CSV cell: the text as it is, or quoted (quotes doubled) when it holds a comma, a quote
/// or a line end.
fn csv_cell(text: &str) -> String {
    if text.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_owned()
    }
}

/// `x` to 0.001: what a degree figure means, without float noise.
fn round3(x: f64) -> f64 {
    (x * 1e3).round() / 1e3
}

/// The stop in words, for the text summary (`turntable`: whether the machine has one).
fn stop_words(stop: &StopNow, ramp: f64, turntable: bool) -> String {
    let platform = format!("the platform parked over the {ramp} s ramp");
    if !turntable {
        return format!("stopped by {} at {:.2} s: {platform}", stop.cause, stop.at);
    }
    match stop.hard {
        None => format!(
            "stopped by {} at {:.2} s: the gentle stop, the turntable at {} °/s², {platform}",
            stop.cause,
            stop.at,
            round3(stop.deceleration.to_degrees())
        ),
        Some((cause, at)) => format!(
            "stopped by {} at {:.2} s, then {cause} at {at:.2} s: the turntable stopped at the machine's maximum, {} °/s², {platform}",
            stop.cause,
            stop.at,
            round3(stop.deceleration.to_degrees())
        ),
    }
}

/// Sends `bytes(output)` to every output where it is not empty; the number that failed.
fn send_each(
    outputs: &mut [Output],
    socket: &UdpSocket,
    bytes: impl Fn(&Output) -> Vec<u8>,
) -> usize {
    let mut errors = 0;
    for o in outputs.iter_mut() {
        let b = bytes(o);
        if !b.is_empty() && o.sink.send(socket, &b).is_err() {
            errors += 1;
        }
    }
    errors
}
