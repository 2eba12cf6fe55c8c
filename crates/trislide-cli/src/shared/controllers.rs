//! Where `drive` sends its set-points and in what format: `--output udp:HOST:PORT` or
//! `serial:PATH[@BAUD]` (repeated for a format with several boards), `--format trislide-v1`
//! (the default), `template`, `smc3` or `odrive`; or a rig file's `[[output]]` tables, each
//! an output with its own format, rate, channels and counts ([`OutputSpec`]).

use std::io::Write;
use std::net::{SocketAddr, UdpSocket};
use std::time::Duration;

use anyhow::{Context, Result, anyhow, bail};
use clap::Args;
use trislide::drive::output::{Channel, Encoding, Format, Template, literal};

/// The options of `drive`'s outputs.
#[derive(Debug, Args)]
pub struct OutputArgs {
    /// Where set-points go: `udp:HOST:PORT` or `serial:PATH[@BAUD]` (500000 baud for smc3,
    /// 115200 otherwise). Repeat it for a format with several boards: smc3 takes two (the
    /// carriages' board, then the legs'), odrive one (axes 0 to 5) or three (two axes each).
    /// Default: trislide-v1 packets to --send.
    #[arg(long, value_name = "SPEC")]
    pub output: Vec<String>,
    /// The set-points' format: `trislide-v1` (trislide's own packets), `template` (an
    /// interface string, see --template), `smc3` (the SMC3 firmware's frames) or `odrive`
    /// (ODrive ASCII `p` commands, see --mm-per-turn).
    #[arg(long, default_value = "trislide-v1", value_name = "NAME")]
    pub format: String,
    /// The interface string of `--format template`: `<Axis1a>`..`<Axis6a>` for d1, d2, d3,
    /// l1, l2, l3 scaled to their travel, `<N>` for the byte N, other text as it is; e.g.
    /// `A<Axis1a>B<Axis2a><13>`.
    #[arg(long, value_name = "STRING")]
    pub template: Option<String>,
    /// The template's count bits, 8 to 32.
    #[arg(long, default_value_t = 16, value_name = "N")]
    pub bits: u32,
    /// How the template writes a count: `binary` (most significant byte first), `decimal` or
    /// `hex` (upper case, zero-padded).
    #[arg(long, default_value = "binary", value_name = "NAME")]
    pub encoding: String,
    /// Sent to every output when the machine engages (text and `<N>` bytes).
    #[arg(long, value_name = "STRING")]
    pub start: Option<String>,
    /// Sent to every output when the machine has parked, and at the end if it was engaged.
    #[arg(long, value_name = "STRING")]
    pub stop: Option<String>,
    /// Frames a second (default: one a tick).
    #[arg(long, value_name = "HZ")]
    pub output_rate: Option<f64>,
    /// `--format odrive`: the actuators' travel per motor turn, mm.
    #[arg(long, value_name = "MM")]
    pub mm_per_turn: Option<f64>,
}

/// The set-points' format.
#[derive(Debug, Clone)]
pub enum SetPointFormat {
    /// trislide's own output packet.
    TrislideV1,
    /// A controller's frames.
    Controller(Format),
}

impl SetPointFormat {
    /// Its name.
    pub fn name(&self) -> &'static str {
        match self {
            Self::TrislideV1 => "trislide-v1",
            Self::Controller(f) => f.name(),
        }
    }
}

/// One output.
pub enum Sink {
    /// A UDP destination (sent from `drive`'s socket).
    Udp(SocketAddr),
    /// A serial port and its speed, baud.
    Serial(Box<dyn serialport::SerialPort>, u32),
}

impl Sink {
    /// Writes one frame.
    ///
    /// # Errors
    /// When the socket or the port refuses it, or the port takes too long.
    pub fn send(&mut self, socket: &UdpSocket, bytes: &[u8]) -> std::io::Result<()> {
        match self {
            Self::Udp(addr) => socket.send_to(bytes, *addr).map(|_| ()),
            Self::Serial(port, _) => port.write_all(bytes),
        }
    }
}

/// One output as a rig file describes it (every field as the flags of today give it).
#[derive(Debug, Clone, Default)]
pub struct OutputSpec {
    /// `udp:HOST:PORT` or `serial:PATH[@BAUD]`.
    pub to: String,
    /// The format's name (`trislide-v1`, `template`, `smc3`, `odrive`).
    pub format: String,
    /// Frames a second, `None` for one a tick.
    pub rate_hz: Option<f64>,
    /// The actuator of each channel and its counts; `None` for the format's default wiring.
    pub channels: Option<Vec<Channel>>,
    /// The interface string of a template.
    pub template: Option<String>,
    /// A template's count bits.
    pub bits: Option<u32>,
    /// A template's encoding name.
    pub encoding: Option<String>,
    /// Sent when the machine engages.
    pub start: Option<String>,
    /// Sent when the machine has parked.
    pub stop: Option<String>,
    /// ODrive: the travel per motor turn, mm.
    pub mm_per_turn: Option<f64>,
}

/// One output: where, in what format, which actuator on each channel, its frame period and
/// its start and stop bytes.
pub struct Output {
    /// Where frames go.
    pub sink: Sink,
    /// What it is, for messages (`serial:/dev/ttyUSB0`).
    pub name: String,
    /// The format.
    pub format: SetPointFormat,
    /// The channels, in order (empty for trislide-v1).
    pub channels: Vec<Channel>,
    /// Seconds between frames, `None` for one a tick.
    pub period: Option<f64>,
    /// Bytes sent on engage.
    pub start: Vec<u8>,
    /// Bytes sent on park.
    pub stop: Vec<u8>,
    /// When its next frame is due, s of the loop's clock.
    pub next_frame: f64,
}

/// A `--output-rate` or `rate_hz`, as a frame period (s): positive, and not above the tick
/// rate (`tick_period`, s), whose set-points it sends.
///
/// # Errors
/// For a rate that is not a positive number of Hz or is above the tick rate, naming `what`.
pub fn frame_period(rate: Option<f64>, tick_period: f64, what: &str) -> Result<Option<f64>> {
    match rate {
        None => Ok(None),
        Some(r) if r.is_finite() && r > 0.0 => {
            let tick_rate = 1.0 / tick_period;
            if r > tick_rate * (1.0 + 1e-9) {
                bail!(
                    "{what} {r}: more frames a second than the loop's {tick_rate} ticks (each frame is a tick's set-point): set it to {tick_rate} or less, or raise --rate"
                );
            }
            Ok(Some(1.0 / r))
        }
        Some(r) => bail!("{what}: must be a positive number of Hz, got {r}"),
    }
}

/// The format of a name with what it needs; `what` names the option or key in messages.
///
/// # Errors
/// An unknown format or encoding, a template's missing string or bad placeholder, ODrive
/// without its distance per turn.
pub fn parse_format(
    name: &str,
    template: Option<&str>,
    bits: u32,
    encoding: &str,
    mm_per_turn: Option<f64>,
    what: &str,
) -> Result<SetPointFormat> {
    Ok(match name {
        "trislide-v1" => SetPointFormat::TrislideV1,
        "template" => {
            let text = template
                .ok_or_else(|| anyhow!("{what}: format template needs a template STRING"))?;
            let encoding = Encoding::parse(encoding).ok_or_else(|| {
                anyhow!(
                    "{what}: encoding '{encoding}' is not one of {}",
                    Encoding::NAMES.join(", ")
                )
            })?;
            SetPointFormat::Controller(Format::Template(
                Template::parse(text, bits, encoding).map_err(|e| anyhow!("{what}: {e}"))?,
            ))
        }
        "smc3" => SetPointFormat::Controller(Format::Smc3),
        "odrive" => {
            let mm = mm_per_turn.ok_or_else(|| {
                anyhow!("{what}: format odrive needs mm_per_turn (--mm-per-turn MM)")
            })?;
            SetPointFormat::Controller(Format::odrive(mm).map_err(|e| anyhow!("{what}: {e}"))?)
        }
        other => {
            bail!("{what}: format '{other}' is not one of trislide-v1, template, smc3, odrive")
        }
    })
}

impl OutputSpec {
    /// Checks the output (`what` names it in messages: `rig.toml [[output]] 1`): its format,
    /// its rate and its channels against its format; nothing is opened.
    ///
    /// # Errors
    /// As [`parse_format`] and [`frame_period`], and channels the format does not take.
    pub fn prepare(&self, tick_period: f64, what: &str) -> Result<PreparedOutput> {
        let format = parse_format(
            &self.format,
            self.template.as_deref(),
            self.bits.unwrap_or(16),
            self.encoding.as_deref().unwrap_or("binary"),
            self.mm_per_turn,
            what,
        )?;
        let period = frame_period(self.rate_hz, tick_period, &format!("{what}: rate_hz"))?;
        let channels = match (&format, &self.channels) {
            (SetPointFormat::TrislideV1, None) => Vec::new(),
            (SetPointFormat::TrislideV1, Some(_)) => {
                bail!("{what}: channels are for a controller format, not trislide-v1")
            }
            (SetPointFormat::Controller(f), None) => match f {
                Format::Smc3 => bail!(
                    "{what}: an smc3 output is one board of three channels: give channels = [\"d1\", \"d2\", \"d3\"] (the actuator on A, B, C)"
                ),
                _ => f.default_channels(0, 1),
            },
            (SetPointFormat::Controller(f), Some(c)) => {
                if !f.channels_allowed().contains(&c.len()) {
                    bail!(
                        "{what}: channels: {} given; {} takes {}",
                        c.len(),
                        f.name(),
                        match f {
                            Format::Smc3 => "three (A, B, C)".to_owned(),
                            Format::ODrive { .. } => "two or six".to_owned(),
                            Format::Template(t) =>
                                format!("as many as its <AxisNa>: {}", t.channels()),
                        }
                    );
                }
                if let Format::Template(t) = f
                    && c.len() != t.channels()
                {
                    bail!(
                        "{what}: channels: {} given; the template writes <Axis1a>..<Axis{}a>",
                        c.len(),
                        t.channels()
                    );
                }
                c.clone()
            }
        };
        Ok(PreparedOutput {
            spec: self.clone(),
            what: what.to_owned(),
            format,
            channels,
            period,
            start: literal(self.start.as_deref().unwrap_or(""))
                .map_err(|e| anyhow!("{what}: start: {e}"))?,
            stop: literal(self.stop.as_deref().unwrap_or(""))
                .map_err(|e| anyhow!("{what}: stop: {e}"))?,
        })
    }
}

/// An output checked and ready to open.
#[derive(Debug, Clone)]
pub struct PreparedOutput {
    /// What it was made from.
    pub spec: OutputSpec,
    /// What names it in messages.
    pub what: String,
    /// The format.
    pub format: SetPointFormat,
    /// The channels, in order.
    pub channels: Vec<Channel>,
    /// Seconds between frames, `None` for one a tick.
    pub period: Option<f64>,
    /// Bytes sent on engage.
    pub start: Vec<u8>,
    /// Bytes sent on park.
    pub stop: Vec<u8>,
}

impl PreparedOutput {
    /// Opens it, checking that a serial port carries its frames.
    ///
    /// # Errors
    /// A destination that is not `udp:HOST:PORT` or `serial:PATH[@BAUD]`, a port that does
    /// not open, or one too slow for the frames.
    pub fn open(self, tick_period: f64) -> Result<Output> {
        self.check_bandwidth(tick_period)?;
        let sink = parse_sink(&self.spec.to, self.default_baud()).map_err(|e| {
            if self.what.starts_with("--output") {
                e
            } else {
                anyhow!("{}: {e:#}", self.what)
            }
        })?;
        let output = Output {
            sink,
            name: self.spec.to.clone(),
            format: self.format,
            channels: self.channels,
            period: self.period,
            start: self.start,
            stop: self.stop,
            next_frame: 0.0,
        };
        Ok(output)
    }

    /// The baud rate of a serial port given without one.
    fn default_baud(&self) -> u32 {
        match self.format {
            SetPointFormat::Controller(Format::Smc3) => Format::SMC3_BAUD,
            _ => 115_200,
        }
    }

    /// The largest frame it gets, bytes: every channel at full scale, at its longest.
    fn largest_frame(&self) -> usize {
        match &self.format {
            SetPointFormat::TrislideV1 => crate::shared::packets::OUTPUT_SIZE,
            SetPointFormat::Controller(Format::Template(t)) => {
                t.frame_of(&[t.full_scale(); 6]).len()
            }
            SetPointFormat::Controller(Format::Smc3) => 15,
            // Lines of "p 5 -123.45678 -123.45678 0\n" at most, for plausible turns.
            SetPointFormat::Controller(Format::ODrive { .. }) => self.channels.len().max(1) * 29,
        }
    }

    /// Checks, without opening anything, that a serial port carries a frame a period (10
    /// bits a byte on the line), so that `drive --check` refuses what a run would.
    ///
    /// # Errors
    /// A serial port too slow for the frames, or a baud rate that is not one.
    pub fn check_bandwidth(&self, tick_period: f64) -> Result<()> {
        let Some(rest) = self.spec.to.strip_prefix("serial:") else {
            return Ok(());
        };
        let (_, baud) = serial_path_and_baud(&self.spec.to, rest, self.default_baud())?;
        let period = self.period.unwrap_or(tick_period);
        let bytes = self.largest_frame();
        let needed = bytes as f64 * 10.0 / period;
        if needed > f64::from(baud) {
            bail!(
                "--output {}: {bytes}-byte {} frames at {:.0} Hz need {needed:.0} baud, more than the port's {baud}: set --output-rate",
                self.spec.to,
                self.format.name(),
                1.0 / period
            );
        }
        Ok(())
    }
}

/// `PATH[@BAUD]` of `serial:PATH[@BAUD]` (`spec`, for messages): the path and the baud rate.
fn serial_path_and_baud<'a>(
    spec: &str,
    rest: &'a str,
    default_baud: u32,
) -> Result<(&'a str, u32)> {
    let (path, baud) = match rest.rsplit_once('@') {
        Some((path, baud)) => (
            path,
            baud.parse::<u32>()
                .ok()
                .filter(|b| *b > 0)
                .ok_or_else(|| anyhow!("--output {spec}: '{baud}' is not a baud rate"))?,
        ),
        None => (rest, default_baud),
    };
    if path.is_empty() {
        bail!("--output {spec}: no serial port path");
    }
    Ok((path, baud))
}

fn parse_sink(spec: &str, default_baud: u32) -> Result<Sink> {
    if let Some(rest) = spec.strip_prefix("udp:") {
        let addr = crate::shared::rig::parse_address(rest, &format!("--output {spec}:"))?;
        return Ok(Sink::Udp(addr));
    }
    if let Some(rest) = spec.strip_prefix("serial:") {
        let (path, baud) = serial_path_and_baud(spec, rest, default_baud)?;
        let port = serialport::new(path, baud)
            .timeout(Duration::from_millis(5))
            .open()
            .with_context(|| format!("--output {spec}: cannot open the serial port {path}"))?;
        return Ok(Sink::Serial(port, baud));
    }
    bail!("--output {spec}: must be udp:HOST:PORT or serial:PATH[@BAUD]")
}

impl OutputArgs {
    /// The outputs these options describe (checked, not opened), `send` the trislide-v1
    /// destination when no `--output` is given; `tick_period` (s) to check the frame rate.
    ///
    /// # Errors
    /// For an unknown format or encoding, a bad template, a format without what it needs, a
    /// number of outputs its boards do not fit, a rate above the tick rate.
    pub fn prepare_all(&self, send: SocketAddr, tick_period: f64) -> Result<Vec<PreparedOutput>> {
        let format = parse_format(
            &self.format,
            self.template.as_deref(),
            self.bits,
            &self.encoding,
            self.mm_per_turn,
            "--format",
        )?;
        if self.template.is_some() && !matches!(self.format.as_str(), "template") {
            bail!("--template is for --format template");
        }
        frame_period(self.output_rate, tick_period, "--output-rate")?;
        let targets: Vec<String> = if self.output.is_empty() {
            if matches!(format, SetPointFormat::Controller(_)) {
                bail!(
                    "--format {} needs --output udp:HOST:PORT or serial:PATH[@BAUD]",
                    format.name()
                );
            }
            vec![format!("udp:{send}")]
        } else {
            self.output.clone()
        };
        for t in &targets {
            if !(t.starts_with("udp:") || t.starts_with("serial:")) {
                bail!("--output {t}: must be udp:HOST:PORT or serial:PATH[@BAUD]");
            }
        }
        if let SetPointFormat::Controller(f) = &format {
            f.check_outputs(targets.len())?;
        }
        let n = targets.len();
        targets
            .into_iter()
            .enumerate()
            .map(|(k, to)| {
                let spec = OutputSpec {
                    to: to.clone(),
                    format: self.format.clone(),
                    rate_hz: self.output_rate,
                    channels: match &format {
                        SetPointFormat::Controller(f) => Some(f.default_channels(k, n)),
                        SetPointFormat::TrislideV1 => None,
                    },
                    template: self.template.clone(),
                    bits: Some(self.bits),
                    encoding: Some(self.encoding.clone()),
                    start: self.start.clone(),
                    stop: self.stop.clone(),
                    mm_per_turn: self.mm_per_turn,
                };
                let mut p = spec.prepare(tick_period, "--format")?;
                p.what = format!("--output {to}");
                Ok(p)
            })
            .collect()
    }

    /// [`OutputArgs::prepare_all`], each output opened.
    ///
    /// # Errors
    /// As [`OutputArgs::prepare_all`] and [`PreparedOutput::open`].
    pub fn open_all(&self, send: SocketAddr, tick_period: f64) -> Result<Vec<Output>> {
        self.prepare_all(send, tick_period)?
            .into_iter()
            .map(|p| p.open(tick_period))
            .collect()
    }
}
