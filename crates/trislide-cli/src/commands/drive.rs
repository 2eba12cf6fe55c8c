//! `trislide drive`: the real-time loop, vehicle motion or poses in over UDP, set-points out
//! over UDP at a fixed rate, with its log and jitter figures.

use std::io::{self, Write};
use std::net::{SocketAddr, UdpSocket};
use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{Context, Result, anyhow};
use clap::Args;
use serde_json::json;
use trislide::Machine;
use trislide::drive::telemetry::{Decoder, Game, xplane};
use trislide::drive::{Driver, Input, status};

use crate::shared::Sender;
use crate::shared::controllers::{OutputArgs, SetPointFormat};
use crate::shared::packets::{INPUT_SIZE, InputPacket, OUTPUT_SIZE, OutputPacket, VERSION};
use crate::shared::realtime::Realtime;
use crate::shared::timing::Jitter;
use crate::shared::vehicle::{CUE_HEADER, DriveSettings, set_point_row};

/// Examples shown after `--help`.
pub const EXAMPLES: &str = "Examples:
  trislide drive --listen 127.0.0.1:9000 --send 127.0.0.1:9001 --log drive.csv
  trislide drive --duration 60 --watchdog 0.2 --json
  trislide drive --profile graveyard-spin --send 192.168.1.20:9001 --log run.csv
  trislide drive --game lfs --listen 127.0.0.1:30000 --send 192.168.1.20:9001
  trislide drive --game beamng --listen 127.0.0.1:4444 --view 127.0.0.1:8080
  sudo trislide drive --realtime 80 --cpu 1 --send 192.168.1.20:9001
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
    /// Address to receive input packets on (loopback unless --allow-remote).
    #[arg(long, default_value = "127.0.0.1:9000", value_name = "ADDR")]
    pub listen: SocketAddr,
    /// Take input packets only from this sender (`IP`, or `IP:PORT`); others are counted
    /// (`wrong_sender`) and ignored.
    #[arg(long, value_name = "ADDR", value_parser = Sender::parse)]
    pub from: Option<Sender>,
    /// Let --listen and --view bind an address other than loopback (another machine then
    /// reaches the loop or the page: use --from to take packets from one sender only).
    #[arg(long)]
    pub allow_remote: bool,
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
    /// Play a training profile (a built-in name, see `trislide profile --list`, or a file)
    /// instead of following input packets: it starts at once, the turntable on; a park
    /// packet, Ctrl-C or --duration parks the machine (turntable too) smoothly, and it parks
    /// at the profile's end.
    #[arg(long, value_name = "NAME|FILE", conflicts_with = "game")]
    pub profile: Option<String>,
    /// Read a game's own telemetry packets instead of trislide's: `lfs` (Live for Speed
    /// OutSim), `forza` (Forza Data Out), `beamng` (BeamNG.drive MotionSim), `f1` (F1 23, 24,
    /// 25), `codemasters` (DiRT Rally, DiRT 4, GRID with extradata=3) or `xplane` (X-Plane DATA
    /// output, or RREF with --sim); see the README for the game-side settings.
    #[arg(long, value_name = "NAME")]
    pub game: Option<String>,
    /// X-Plane's address (its UDP port is 49000): with `--game xplane`, subscribe to its
    /// g-load and body-rate datarefs (RREF) from the --listen socket, so that nothing needs
    /// setting in the sim; unsubscribed at the end.
    #[arg(long, value_name = "ADDR")]
    pub sim: Option<SocketAddr>,
    /// Also serve the 3D page on this address (e.g. 127.0.0.1:8080): it follows the set-points
    /// live over a WebSocket, with the incoming cues, the status bits and the packet counters.
    #[arg(long, value_name = "ADDR")]
    pub view: Option<SocketAddr>,
    /// Run the loop under the real-time scheduler (SCHED_FIFO) at this priority, 1 to 99, with
    /// the process's memory locked in RAM, so that other work on the machine does not preempt
    /// a tick (Linux; needs root, CAP_SYS_NICE and CAP_IPC_LOCK, or rtprio and memlock limits;
    /// refused with the reason otherwise). The log and view threads keep the ordinary
    /// scheduler.
    #[arg(long, value_name = "PRIORITY", value_parser = clap::value_parser!(u8).range(1..=99))]
    pub realtime: Option<u8>,
    /// Run the loop on this CPU only (from 0; Linux), e.g. one kept free of other work with
    /// the kernel's `isolcpus`.
    #[arg(long, value_name = "CPU")]
    pub cpu: Option<usize>,
    /// Tick rate, ramps, watchdog, turntable.
    #[command(flatten)]
    pub settings: DriveSettings,
    /// Where set-points go and in what format.
    #[command(flatten)]
    pub outputs: OutputArgs,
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

/// `trislide drive`: the real-time loop.
///
/// # Errors
/// When the sockets cannot be opened or the log written.
pub fn run(machine: &Machine, args: &DriveArgs) -> Result<u8> {
    let mut options = args.settings.options(machine)?;
    let game =
        match &args.game {
            Some(name) => Some(Game::parse(name).ok_or_else(|| {
                anyhow!("--game: '{name}' is not one of {}", Game::NAMES.join(", "))
            })?),
            None => None,
        };
    let mut decoder = game.map(|g| Decoder::new(g, machine.cueing.gravity));
    if args.sim.is_some() && game != Some(Game::XPlane) {
        return Err(anyhow!(
            "--sim is X-Plane's address: it needs --game xplane"
        ));
    }
    let mut rejected_by: std::collections::BTreeMap<&'static str, usize> = Default::default();
    let references = match &args.profile {
        Some(name) => {
            let profile = trislide::description::profile_file::load_profile(name)?;
            options.turntable = true;
            let references = profile.references(options.period);
            eprintln!(
                "trislide drive: playing profile {} ({:.1} s, {} phases); Ctrl-C parks",
                profile.name,
                profile.duration(),
                profile.phases.len()
            );
            Some(references)
        }
        None => None,
    };
    crate::shared::check_loopback("--listen", args.listen, args.allow_remote)?;
    if let Some(view) = args.view {
        crate::shared::check_loopback("--view", view, args.allow_remote)?;
    }
    let mut outputs = args.outputs.open(args.send, options.period)?;
    let socket = UdpSocket::bind(args.listen)
        .with_context(|| format!("cannot listen on {}", args.listen))?;
    socket.set_nonblocking(true)?;
    let local = socket.local_addr()?;
    let frame_rate = 1.0 / outputs.period.unwrap_or(options.period);
    match &outputs.format {
        SetPointFormat::TrislideV1 => eprintln!(
            "trislide drive: listening on {local}, sending to {} at {} Hz (packets v{VERSION}: {INPUT_SIZE} bytes in, {OUTPUT_SIZE} out)",
            outputs.names.join(", "),
            frame_rate
        ),
        SetPointFormat::Controller(f) => eprintln!(
            "trislide drive: listening on {local}, ticking at {} Hz, sending {} frames to {} at {frame_rate} Hz",
            1.0 / options.period,
            f.name(),
            outputs.names.join(", ")
        ),
    }
    // X-Plane: subscribe to its datarefs, again every 2 s while none answer.
    let subscribe = |rate: i32| {
        if let Some(sim) = args.sim {
            for k in 0..xplane::DATAREFS.len() {
                let _ = socket.send_to(&xplane::subscription(k, rate), sim);
            }
        }
    };
    let subscription_rate = (1.0 / options.period).clamp(1.0, 100.0) as i32;
    subscribe(subscription_rate);
    let mut last_accepted = Instant::now();
    let mut last_subscribed = Instant::now();
    // The live view: a server thread, fed the latest frame every 33 ms.
    let live = match args.view {
        Some(addr) => {
            let listener = std::net::TcpListener::bind(addr)
                .with_context(|| format!("--view: cannot listen on {addr}"))?;
            let (sender, receiver) = tokio::sync::watch::channel(String::new());
            let served = machine.clone();
            eprintln!(
                "trislide drive: the live view is on http://{}/",
                listener.local_addr()?
            );
            std::thread::spawn(move || {
                if let Err(e) = crate::shared::web::serve_on(listener, &served, Some(receiver)) {
                    eprintln!("trislide drive: the live view stopped: {e:#}");
                }
            });
            Some(sender)
        }
        None => None,
    };
    let source = match (&game, &args.profile) {
        (Some(g), _) => g.name().to_owned(),
        (None, Some(p)) => format!("profile {p}"),
        (None, None) => "trislide-v1".to_owned(),
    };
    let mut last_input: Option<(&'static str, [f64; 6])> = None;
    let mut next_view = 0.0f64;
    let mut driver = Driver::new(&machine.platform, options).map_err(|e| anyhow!("{e}"))?;
    let mut log = match &args.log {
        Some(path) => {
            let turntable = if options.turntable {
                ",turntable_deg,turntable_deg_s"
            } else {
                ""
            };
            Some(LogThread::spawn(
                path,
                format!("{CUE_HEADER}{turntable},received,in_kind,in_sequence,in_values"),
            )?)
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
    // Last, so that the log and view threads started above keep the ordinary scheduler.
    let realtime = Realtime {
        priority: args.realtime,
        cpu: args.cpu,
    };
    realtime.apply()?;
    if let Some(words) = realtime.describe() {
        eprintln!("trislide drive: the loop runs {words}");
    }
    let period = Duration::from_secs_f64(options.period);
    let start = Instant::now();
    let mut stop_at: Option<f64> = args.duration;
    let mut buffer = [0u8; 2048];
    let mut ryu_buffer = ryu::Buffer::new();
    let mut sequence: u32 = 0;
    let mut last_tick: Option<Instant> = None;
    let mut jitter = Jitter::new();
    // Ticks that began more than a period after their deadline: their set-point missed its slot.
    let (mut deadline_misses, mut worst_late_us) = (0u64, 0.0f64);
    let (mut received, mut accepted, mut rejected, mut sent) = (0usize, 0usize, 0usize, 0usize);
    let mut output_errors = 0usize;
    let mut next_frame = 0.0f64;
    // Whether the start string went out and the stop string is owed.
    let mut started = false;
    let (start_bytes, stop_bytes) = (outputs.start.clone(), outputs.stop.clone());
    let mut parking_requested = false;
    loop {
        let deadline = start + period * sequence;
        wait_until(deadline);
        let now = Instant::now();
        if let Some(last) = last_tick {
            jitter.add(((now - last).as_secs_f64() - options.period).abs() * 1e6);
        }
        let late = now.saturating_duration_since(deadline).as_secs_f64();
        worst_late_us = worst_late_us.max(late * 1e6);
        if late > options.period {
            deadline_misses += 1;
        }
        last_tick = Some(now);
        let t = (now - start).as_secs_f64();
        // The newest valid packet since the last tick.
        let mut newest: Option<InputPacket> = None;
        let mut from_game: Option<Input> = None;
        let mut count = 0;
        loop {
            match socket.recv_from(&mut buffer) {
                Ok((_, from)) if args.from.is_some_and(|s| !s.matches(from)) => {
                    received += 1;
                    rejected += 1;
                    *rejected_by.entry("wrong_sender").or_default() += 1;
                }
                Ok((n, _)) => match &mut decoder {
                    Some(d) => {
                        received += 1;
                        match d.decode(&buffer[..n]) {
                            Ok(input) => {
                                accepted += 1;
                                count += 1;
                                last_accepted = Instant::now();
                                if input.is_some() {
                                    from_game = input;
                                }
                            }
                            Err(why) => {
                                rejected += 1;
                                *rejected_by.entry(why.name()).or_default() += 1;
                            }
                        }
                    }
                    None => match InputPacket::decode(&buffer[..n]) {
                        Some(p) => {
                            received += 1;
                            accepted += 1;
                            count += 1;
                            newest = Some(p);
                        }
                        None => {
                            received += 1;
                            rejected += 1;
                            *rejected_by.entry("not_trislide_v1").or_default() += 1;
                        }
                    },
                },
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => break,
                Err(_) => break,
            }
        }
        if args.sim.is_some()
            && now - last_accepted > Duration::from_secs(2)
            && now - last_subscribed > Duration::from_secs(2)
        {
            subscribe(subscription_rate);
            last_subscribed = now;
        }
        if stop_at.is_none() && interrupted.load(std::sync::atomic::Ordering::SeqCst) {
            eprintln!("trislide drive: interrupted: parking");
            stop_at = Some(t);
        }
        // A profile: its references, one per tick, until a park packet or its end.
        if let Some(r) = &references {
            let parked_by_packet = newest.is_some_and(|p| matches!(p.to_input(), Input::Park));
            if stop_at.is_none() && (parked_by_packet || sequence as usize >= r.len()) {
                stop_at = Some(t);
            }
        }
        let finishing = stop_at.is_some_and(|d| t >= d);
        let input = if finishing && !parking_requested {
            parking_requested = true;
            Some(Input::Park)
        } else if finishing {
            None
        } else if let Some(r) = &references {
            r.get(sequence as usize).map(|r| Input::Motion {
                pose: r.pose,
                turntable: r.turntable,
            })
        } else if game.is_some() {
            from_game
        } else {
            newest.map(|p| p.to_input())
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
        if let Some(sender) = &live
            && t >= next_view
        {
            next_view = t + 0.033;
            let frame = crate::shared::web::live_frame(
                &machine.platform,
                &crate::shared::web::LiveState {
                    point: &point,
                    input: last_input,
                    source: &source,
                    packets: [received, accepted, rejected],
                },
            );
            sender.send_replace(frame);
        }
        let moving = point.status & status::PARKED == 0;
        if moving && !started {
            started = true;
            output_errors += send_all(&mut outputs, &socket, |_| &start_bytes[..]);
        }
        if outputs.period.is_none_or(|_| t + 1e-9 >= next_frame) {
            if let Some(p) = outputs.period {
                next_frame = (next_frame + p).max(t);
            }
            let frames: Vec<Vec<u8>> = match &outputs.format {
                SetPointFormat::TrislideV1 => {
                    vec![
                        OutputPacket::from_set_point(sequence, &point)
                            .encode()
                            .to_vec(),
                    ]
                }
                SetPointFormat::Controller(f) => {
                    f.frames(&machine.platform, &point, outputs.sinks.len())
                }
            };
            let errors = send_all(&mut outputs, &socket, |k| {
                frames
                    .get(k)
                    .or(frames.first())
                    .map_or(&[][..], Vec::as_slice)
            });
            output_errors += errors;
            if errors == 0 {
                sent += 1;
            }
        }
        if !moving && started {
            started = false;
            output_errors += send_all(&mut outputs, &socket, |_| &stop_bytes[..]);
        }
        if let Some(w) = &mut log {
            let mut line = set_point_row(&point, options.turntable, &mut ryu_buffer);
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
                None => line.push_str(&format!(",{count},,,")),
            }
            w.send(line);
        }
        sequence = sequence.wrapping_add(1);
        if finishing && point.status & status::PARKED != 0 && point.turntable[1] == 0.0 {
            break;
        }
        if let Some(d) = stop_at
            && t > d + 2.0 * options.ramp + 5.0
        {
            break;
        }
    }
    subscribe(0);
    if started {
        output_errors += send_all(&mut outputs, &socket, |_| &stop_bytes[..]);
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
    let (median, p99, p999, worst) = (
        jitter.quantile(0.5),
        jitter.quantile(0.99),
        jitter.quantile(0.999),
        jitter.max_us,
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
                "format": outputs.format.name(),
                "outputs": outputs.names,
                "output_errors": output_errors,
                "accepted": accepted,
                "rejected_by_reason": rejected_by,
                "period_jitter_us": {"median": median, "p99": p99, "p999": p999, "max": worst},
                "deadline_misses": deadline_misses,
                "latest_tick_us": worst_late_us,
                "log_lines_dropped": log_dropped,
                "realtime": {
                    "sched_fifo_priority": realtime.priority,
                    "memory_locked": realtime.priority.is_some(),
                    "cpu": realtime.cpu,
                },
            })
        )?;
    } else {
        eprintln!(
            "trislide drive: {sequence} ticks, {received} packets received ({accepted} accepted, {rejected} rejected), {sent} frames sent ({output_errors} output errors); period jitter median {median:.1} µs, p99 {p99:.1} µs, p99.9 {p999:.1} µs, max {worst:.1} µs; {deadline_misses} deadline misses"
        );
    }
    Ok(0)
}

/// Sends `frame(k)` to output `k` of every output; the number that failed.
fn send_all<'a>(
    outputs: &mut crate::shared::controllers::Outputs,
    socket: &UdpSocket,
    frame: impl Fn(usize) -> &'a [u8],
) -> usize {
    let mut errors = 0;
    for (k, sink) in outputs.sinks.iter_mut().enumerate() {
        let bytes = frame(k);
        if !bytes.is_empty() && sink.send(socket, bytes).is_err() {
            errors += 1;
        }
    }
    errors
}
