//! Set-points to the bytes motion controllers take: the actuators' positions scaled to their
//! travel, in a SimTools/FlyPT-style interface string ([`Template`]), in the SMC3 firmware's
//! frames ([`Format::Smc3`]) or in ODrive's ASCII protocol ([`Format::ODrive`]).
//!
//! **Scaling.** Axis `k` of 6 is `d1, d2, d3, l1, l2, l3`; its travel fraction is `d / S` for a
//! carriage (0 at `d = 0`, 1 at the slideway's end `S`) and `(l − l_min) / (l_max − l_min)`
//! for a leg, clamped to [0, 1]; with `bits` bits it is sent as the nearest whole count of
//! `x (2^bits − 1)`. (SimTools' own axes run from −1 to 1 around a centre; here the count
//! runs over the actuator's whole travel, so the home pose is wherever home puts each
//! actuator.)
//!
//! **Boards.** SMC3 drives three motors a board (`A`, `B`, `C`): six actuators take two
//! boards, the first the carriages (`d1, d2, d3` on `A, B, C`), the second the legs (`l1, l2,
//! l3`). ODrive drives two axes a board: three boards take `d1, d2`, then `d3, l1`, then `l2,
//! l3`, each on its axes 0 and 1; a single output takes all six as axes 0 to 5.
//!
//! **Channel maps** ([`Channel`], [`Format::board_frame`]): a rig wired otherwise gives each
//! output its channels in order, each the actuator it drives and the counts at that
//! actuator's travel start and end (given high to low, the channel runs the other way: an
//! inverted motor). The count of a channel is `start + x (end − start)`, rounded, for the
//! actuator's travel fraction `x`.

use crate::drive::SetPoint;
use crate::geometry::Platform;
use crate::math::Real;

/// What is wrong with an output's description.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OutputError {
    /// A `<...>` in a template that is neither `<Axis1a>`..`<Axis6a>` nor a byte `<0>`..`<255>`.
    #[error(
        "template: '<{0}>' at character {1} is neither <Axis1a>..<Axis6a> nor a byte <0>..<255>"
    )]
    Placeholder(String, usize),
    /// A `<` with no `>` after it.
    #[error("template: '<' at character {0} is not closed by '>'")]
    Unclosed(usize),
    /// A bit count outside 8..=32.
    #[error("--bits {0}: must be 8 to 32")]
    Bits(u32),
    /// A number of outputs a format cannot spread its boards over.
    #[error("{format} takes {expected} (one for each board); {given} given")]
    Boards {
        /// The format's name.
        format: &'static str,
        /// What it takes, in words.
        expected: &'static str,
        /// How many outputs were given.
        given: usize,
    },
    /// A distance per turn that is not a positive number.
    #[error("--mm-per-turn {0}: must be a positive number of mm")]
    MmPerTurn(Real),
}

/// How a template writes an axis' count.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Encoding {
    /// Most significant byte first, in the fewest whole bytes that hold the bits.
    Binary,
    /// ASCII decimal digits, no padding.
    Decimal,
    /// ASCII upper-case hexadecimal digits, zero-padded to the digits that hold the bits.
    Hex,
}

impl Encoding {
    /// The names `--encoding` takes.
    pub const NAMES: [&'static str; 3] = ["binary", "decimal", "hex"];

    /// The encoding of a name.
    #[must_use]
    pub fn parse(name: &str) -> Option<Self> {
        match name {
            "binary" => Some(Self::Binary),
            "decimal" => Some(Self::Decimal),
            "hex" => Some(Self::Hex),
            _ => None,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Eq)]
enum Part {
    Bytes(Vec<u8>),
    Axis(usize),
}

/// A SimTools/FlyPT-style interface string: `<Axis1a>`..`<Axis6a>` stand for the counts of
/// `d1, d2, d3, l1, l2, l3`, `<N>` for the byte N (0 to 255), every other character for its
/// own UTF-8 bytes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Template {
    parts: Vec<Part>,
    bits: u32,
    encoding: Encoding,
}

impl Template {
    /// Parses an interface string with counts of `bits` bits (8 to 32).
    ///
    /// # Errors
    /// An [`OutputError`] naming the placeholder and where it is, or the bits.
    pub fn parse(text: &str, bits: u32, encoding: Encoding) -> Result<Self, OutputError> {
        if !(8..=32).contains(&bits) {
            return Err(OutputError::Bits(bits));
        }
        Ok(Self {
            parts: parse_parts(text, true)?,
            bits,
            encoding,
        })
    }

    /// The bits of a count.
    #[must_use]
    pub fn bits(&self) -> u32 {
        self.bits
    }

    /// The frame for six axes' counts.
    #[must_use]
    pub fn frame(&self, counts: &[u32; 6]) -> Vec<u8> {
        self.frame_of(counts)
    }

    /// The frame for the counts of an output's channels: `<AxisNa>` is channel `N`'s count
    /// (0 for a channel the slice lacks).
    #[must_use]
    pub fn frame_of(&self, counts: &[u32]) -> Vec<u8> {
        let mut out = Vec::new();
        for part in &self.parts {
            match part {
                Part::Bytes(b) => out.extend_from_slice(b),
                Part::Axis(k) => self.write(counts.get(*k).copied().unwrap_or(0), &mut out),
            }
        }
        out
    }

    /// How many channels it writes: its largest `<AxisNa>`'s `N` (0 without one).
    #[must_use]
    pub fn channels(&self) -> usize {
        self.parts
            .iter()
            .filter_map(|p| match p {
                Part::Axis(k) => Some(k + 1),
                Part::Bytes(_) => None,
            })
            .max()
            .unwrap_or(0)
    }

    /// The largest count of its bits.
    #[must_use]
    pub fn full_scale(&self) -> u32 {
        u32::MAX >> (32 - self.bits)
    }

    fn write(&self, count: u32, out: &mut Vec<u8>) {
        match self.encoding {
            Encoding::Binary => {
                let bytes = self.bits.div_ceil(8) as usize;
                out.extend_from_slice(&count.to_be_bytes()[4 - bytes..]);
            }
            Encoding::Decimal => out.extend_from_slice(count.to_string().as_bytes()),
            Encoding::Hex => {
                let digits = self.bits.div_ceil(4) as usize;
                out.extend_from_slice(format!("{count:0digits$X}").as_bytes());
            }
        }
    }
}

/// The bytes of a start or stop string: literal text and `<N>` bytes, no axes.
///
/// # Errors
/// An [`OutputError`] for an axis or an unknown placeholder.
pub fn literal(text: &str) -> Result<Vec<u8>, OutputError> {
    Ok(parse_parts(text, false)?
        .into_iter()
        .flat_map(|p| match p {
            Part::Bytes(b) => b,
            Part::Axis(_) => Vec::new(),
        })
        .collect())
}

fn parse_parts(text: &str, axes: bool) -> Result<Vec<Part>, OutputError> {
    let mut parts = Vec::new();
    let mut bytes = Vec::new();
    let mut rest = text.char_indices().peekable();
    while let Some((i, c)) = rest.next() {
        if c != '<' {
            let mut b = [0u8; 4];
            bytes.extend_from_slice(c.encode_utf8(&mut b).as_bytes());
            continue;
        }
        let Some(end) = text[i..].find('>') else {
            return Err(OutputError::Unclosed(text[..i].chars().count()));
        };
        let inner = &text[i + 1..i + end];
        let axis = inner
            .strip_prefix("Axis")
            .and_then(|s| s.strip_suffix('a'))
            .and_then(|s| s.parse::<usize>().ok())
            .filter(|k| (1..=6).contains(k) && axes);
        if let Some(k) = axis {
            if !bytes.is_empty() {
                parts.push(Part::Bytes(std::mem::take(&mut bytes)));
            }
            parts.push(Part::Axis(k - 1));
        } else if let Ok(b) = inner.parse::<u8>() {
            bytes.push(b);
        } else {
            return Err(OutputError::Placeholder(
                inner.to_owned(),
                text[..i].chars().count(),
            ));
        }
        while rest.peek().is_some_and(|(j, _)| *j <= i + end) {
            rest.next();
        }
    }
    if !bytes.is_empty() {
        parts.push(Part::Bytes(bytes));
    }
    Ok(parts)
}

/// The six axes' travel fractions (0 to 1) of a set-point on `platform`: `d / S` for the
/// carriages, `(l − l_min) / (l_max − l_min)` for the legs.
#[must_use]
pub fn travel(platform: &Platform, point: &SetPoint) -> [Real; 6] {
    let q = point.joints.to_array();
    let [l_min, l_max] = platform.leg_length_range();
    std::array::from_fn(|k| {
        let x = if k < 3 {
            q[k] / platform.slideways()[k].length
        } else {
            (q[k] - l_min) / (l_max - l_min)
        };
        if x.is_finite() {
            x.clamp(0.0, 1.0)
        } else {
            0.0
        }
    })
}

/// The six axes' counts with `bits` bits (8 to 32): the nearest whole count of
/// `x (2^bits − 1)` for each travel fraction `x`.
#[must_use]
pub fn counts(platform: &Platform, point: &SetPoint, bits: u32) -> [u32; 6] {
    let full = ((1u64 << bits.clamp(1, 32)) - 1) as Real;
    travel(platform, point).map(|x| (x * full).round() as u32)
}

/// The names of the six actuators, in axis order.
pub const ACTUATORS: [&str; 6] = ["d1", "d2", "d3", "l1", "l2", "l3"];

/// One channel of an output: the actuator it drives (0 to 5: `d1, d2, d3, l1, l2, l3`) and
/// its counts at the actuator's travel start and end.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Channel {
    /// The actuator, 0 to 5.
    pub actuator: usize,
    /// The count at the travel start (`d = 0`, `l = l_min`) and at its end.
    pub counts: [u32; 2],
}

impl Channel {
    /// The count for a travel fraction `x` (0 to 1).
    #[must_use]
    pub fn count(&self, x: Real) -> u32 {
        let [a, b] = self.counts.map(Real::from);
        (a + x.clamp(0.0, 1.0) * (b - a)).round() as u32
    }

    /// The count of this channel's actuator for a set-point.
    #[must_use]
    pub fn count_of(&self, platform: &Platform, point: &SetPoint) -> u32 {
        self.count(travel(platform, point)[self.actuator.min(5)])
    }
}

/// A controller format.
#[derive(Debug, Clone, PartialEq)]
pub enum Format {
    /// An interface string, one frame a tick.
    Template(Template),
    /// The SMC3 firmware: 10-bit counts in 5-byte frames `[`, `A`|`B`|`C`, high byte, low
    /// byte, `]`; two boards (carriages, legs).
    Smc3,
    /// ODrive's ASCII protocol: `p <axis> <turns> <turns/s> 0` lines, the position and speed
    /// of the actuator's travel from its zero over `mm_per_turn`.
    ODrive {
        /// The actuator's travel per motor turn, mm.
        mm_per_turn: Real,
    },
}

impl Format {
    /// The SMC3 firmware's serial speed, baud.
    pub const SMC3_BAUD: u32 = 500_000;

    /// A check of an ODrive format's distance per turn.
    ///
    /// # Errors
    /// [`OutputError::MmPerTurn`] when it is not a positive finite number.
    pub fn odrive(mm_per_turn: Real) -> Result<Self, OutputError> {
        if mm_per_turn.is_finite() && mm_per_turn > 0.0 {
            Ok(Self::ODrive { mm_per_turn })
        } else {
            Err(OutputError::MmPerTurn(mm_per_turn))
        }
    }

    /// Its name.
    #[must_use]
    pub fn name(&self) -> &'static str {
        match self {
            Self::Template(_) => "template",
            Self::Smc3 => "smc3",
            Self::ODrive { .. } => "odrive",
        }
    }

    /// Checks that `outputs` outputs can carry its boards.
    ///
    /// # Errors
    /// [`OutputError::Boards`] with what the format takes.
    pub fn check_outputs(&self, outputs: usize) -> Result<(), OutputError> {
        let (ok, expected) = match self {
            Self::Template(_) => (outputs >= 1, "at least one output"),
            Self::Smc3 => (
                outputs == 2,
                "two outputs: the carriages' board, then the legs'",
            ),
            Self::ODrive { .. } => (
                outputs == 1 || outputs == 3,
                "one output (axes 0 to 5) or three (two axes each)",
            ),
        };
        if ok {
            Ok(())
        } else {
            Err(OutputError::Boards {
                format: self.name(),
                expected,
                given: outputs,
            })
        }
    }

    /// The largest count a channel of this format takes (SMC3 1023, a template its bits' full
    /// scale), or `None` for a format without counts (ODrive's turns).
    #[must_use]
    pub fn full_scale(&self) -> Option<u32> {
        match self {
            Self::Template(t) => Some(t.full_scale()),
            Self::Smc3 => Some(1023),
            Self::ODrive { .. } => None,
        }
    }

    /// The channel counts one output of this format takes (a template: its channels; SMC3:
    /// three; ODrive: two or six).
    #[must_use]
    pub fn channels_allowed(&self) -> &'static [usize] {
        match self {
            Self::Template(_) => &[1, 2, 3, 4, 5, 6],
            Self::Smc3 => &[3],
            Self::ODrive { .. } => &[2, 6],
        }
    }

    /// The default channels of output `k` of `outputs` (as [`Format::frames`] wires them),
    /// each over the format's whole count range.
    #[must_use]
    pub fn default_channels(&self, k: usize, outputs: usize) -> Vec<Channel> {
        let full = self.full_scale().unwrap_or(0);
        let ch = |actuator: usize| Channel {
            actuator,
            counts: [0, full],
        };
        match self {
            Self::Template(t) => (0..t.channels().clamp(1, 6)).map(ch).collect(),
            Self::Smc3 => (3 * k.min(1)..3 * k.min(1) + 3).map(ch).collect(),
            Self::ODrive { .. } if outputs == 3 => {
                (2 * k.min(2)..2 * k.min(2) + 2).map(ch).collect()
            }
            Self::ODrive { .. } => (0..6).map(ch).collect(),
        }
    }

    /// The frame of one output with these channels for a set-point: SMC3 `[A..]`, `[B..]`,
    /// `[C..]` for its channels in order; a template with `<AxisNa>` the count of channel `N`;
    /// ODrive a `p` line a channel, axis numbers in channel order.
    #[must_use]
    pub fn board_frame(
        &self,
        platform: &Platform,
        point: &SetPoint,
        channels: &[Channel],
    ) -> Vec<u8> {
        match self {
            Self::Template(t) => {
                let counts: Vec<u32> = channels
                    .iter()
                    .map(|c| c.count_of(platform, point))
                    .collect();
                t.frame_of(&counts)
            }
            Self::Smc3 => channels
                .iter()
                .take(3)
                .enumerate()
                .flat_map(|(m, c)| {
                    let v = c.count_of(platform, point).min(1023);
                    [b'[', b'A' + m as u8, (v >> 8) as u8, (v & 0xFF) as u8, b']']
                })
                .collect(),
            Self::ODrive { mm_per_turn } => {
                let q = point.joints.to_array();
                let v = point.rates.to_array();
                let [l_min, _] = platform.leg_length_range();
                let mut frame = Vec::new();
                for (axis, c) in channels.iter().enumerate() {
                    let k = c.actuator.min(5);
                    let zero = if k < 3 { 0.0 } else { l_min };
                    // (+ 0.0 writes a negative zero as 0.)
                    let turns = (q[k] - zero) * 1e3 / mm_per_turn + 0.0;
                    let speed = v[k] * 1e3 / mm_per_turn + 0.0;
                    frame.extend_from_slice(
                        format!("p {axis} {turns:.5} {speed:.5} 0\n").as_bytes(),
                    );
                }
                frame
            }
        }
    }

    /// The frames of a set-point, one for each of `outputs` outputs (as [`Format::check_outputs`]
    /// allows; a template's frame goes to every output).
    #[must_use]
    pub fn frames(&self, platform: &Platform, point: &SetPoint, outputs: usize) -> Vec<Vec<u8>> {
        match self {
            Self::Template(t) => {
                let frame = t.frame(&counts(platform, point, t.bits()));
                vec![frame; outputs.max(1)]
            }
            Self::Smc3 => {
                let c = counts(platform, point, 10);
                (0..2)
                    .map(|board| {
                        (0..3)
                            .flat_map(|m| {
                                let v = c[3 * board + m];
                                [b'[', b'A' + m as u8, (v >> 8) as u8, (v & 0xFF) as u8, b']']
                            })
                            .collect()
                    })
                    .collect()
            }
            Self::ODrive { mm_per_turn } => {
                let q = point.joints.to_array();
                let v = point.rates.to_array();
                let [l_min, _] = platform.leg_length_range();
                let per_board = if outputs == 3 { 2 } else { 6 };
                let mut frames = vec![Vec::new(); 6 / per_board];
                for k in 0..6 {
                    let zero = if k < 3 { 0.0 } else { l_min };
                    // (+ 0.0 writes a negative zero as 0.)
                    let turns = (q[k] - zero) * 1e3 / mm_per_turn + 0.0;
                    let speed = v[k] * 1e3 / mm_per_turn + 0.0;
                    let line = format!("p {} {turns:.5} {speed:.5} 0\n", k % per_board);
                    frames[k / per_board].extend_from_slice(line.as_bytes());
                }
                frames
            }
        }
    }
}
