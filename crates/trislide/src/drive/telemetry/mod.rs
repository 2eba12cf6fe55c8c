//! Games' and flight simulators' telemetry packets to the vehicle motion the cueing takes: the
//! specific force `a − g` (m/s²) and the angular velocity (rad/s) at the driver, in the vehicle
//! frame (x forward, y left, z up; `fz = +g` at rest).
//!
//! One module a game, each with the packet's layout, its axes and the conversion in its docs:
//! [`lfs`] (Live for Speed OutSim), [`forza`] (Forza Data Out), [`beamng`] (BeamNG.drive
//! MotionSim), [`f1`] (EA/Codemasters F1 23, 24 and 25), [`codemasters`] (the legacy
//! `extradata="3"` array of DiRT Rally, DiRT 4 and GRID), [`xplane`] (X-Plane `DATA` output and
//! `RREF` answers). A [`Decoder`] reads one game's packets in arrival order; it keeps what a
//! game spreads over several packets (F1's angular velocity, X-Plane's groups) or leaves out
//! (the Codemasters array's angular velocity, taken from successive attitudes).
//!
//! **Only the named game.** A decoder takes only its own game's packets: the sizes, magic and
//! options layout the game sends ([`Rejection::Size`], [`Rejection::Magic`]); finite numbers
//! ([`Rejection::NotFinite`]); a specific force within [`MAX_SPECIFIC_FORCE_G`] g and an
//! angular velocity within [`MAX_ANGULAR_VELOCITY`] rad/s ([`Rejection::OutOfRange`]: no car
//! does more, a misread packet usually does); the game's time or frame counter advancing
//! where it has one ([`Rejection::Clock`]); and once a packet is accepted, the same layout
//! (size, options, packet format) until the stream stops ([`Rejection::Layout`]). The stream
//! stops when no packet was accepted for [`STREAM_GAP`] s ([`Decoder::decode_at`]) or when the
//! caller says so ([`Decoder::restart`]); the next packet may then start a new layout and
//! clock (a game restarted, a session reloaded). A trislide-v1 packet (`TSIN`) is no game's.
//! Nothing in a packet can make the loop fail.

pub mod beamng;
pub mod codemasters;
pub mod f1;
pub mod forza;
pub mod lfs;
pub mod xplane;

use crate::drive::Input;
use crate::dynamics::STANDARD_GRAVITY;
use crate::math::{Matrix3, Real, Vector3};

/// The largest specific force a packet may carry, g (standard gravity): a car's hardest
/// braking or cornering is some 5 g, a crash's spike is cut off by the washout's limits anyway.
pub const MAX_SPECIFIC_FORCE_G: Real = 10.0;
/// The largest angular velocity a packet may carry, rad/s (about 1150°/s).
pub const MAX_ANGULAR_VELOCITY: Real = 20.0;
/// Seconds without an accepted packet after which [`Decoder::decode_at`] takes the stream as
/// stopped: the next packet may start a new layout and clock.
pub const STREAM_GAP: Real = 1.0;

/// A game whose telemetry a [`Decoder`] reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Game {
    /// Live for Speed OutSim.
    Lfs,
    /// Forza Motorsport and Forza Horizon Data Out.
    Forza,
    /// BeamNG.drive MotionSim.
    BeamNg,
    /// EA/Codemasters F1 23, 24 and 25.
    F1,
    /// DiRT Rally, DiRT Rally 2.0, DiRT 4, GRID: the legacy `extradata="3"` array.
    Codemasters,
    /// X-Plane 11 and 12: `DATA` output or `RREF` answers.
    XPlane,
}

impl Game {
    /// The names `--game` takes, in the order of [`Game::ALL`].
    pub const NAMES: [&'static str; 6] = ["lfs", "forza", "beamng", "f1", "codemasters", "xplane"];

    /// Every game.
    pub const ALL: [Self; 6] = [
        Self::Lfs,
        Self::Forza,
        Self::BeamNg,
        Self::F1,
        Self::Codemasters,
        Self::XPlane,
    ];

    /// The game of a name, in any case (`lfs`, `LFS`, `Lfs`).
    #[must_use]
    pub fn parse(name: &str) -> Option<Self> {
        Self::NAMES
            .iter()
            .position(|n| n.eq_ignore_ascii_case(name.trim()))
            .map(|k| Self::ALL[k])
    }

    /// Its name in words (`Live for Speed`).
    #[must_use]
    pub fn title(self) -> &'static str {
        match self {
            Self::Lfs => "Live for Speed",
            Self::Forza => "Forza Data Out",
            Self::BeamNg => "BeamNG.drive MotionSim",
            Self::F1 => "F1 23/24/25",
            Self::Codemasters => "Codemasters extradata=3",
            Self::XPlane => "X-Plane",
        }
    }

    /// The packet sizes it sends, in words (`64 or 68, or its OutSimPack2 sizes with LFST`).
    #[must_use]
    pub fn sizes(self) -> &'static str {
        match self {
            Self::Lfs => "64 or 68, or its OutSimPack2 sizes (with the LFST header)",
            Self::Forza => "232, 311 or 324",
            Self::BeamNg => "88",
            Self::F1 => "1349 (motion) and 217, 237 or 273 (motion ex), among its other packets",
            Self::Codemasters => "264",
            Self::XPlane => "5 + 36 n (DATA) or 5 + 8 n (RREF)",
        }
    }

    /// Whether a packet of `size` bytes is one this game sends (OutSimPack2's sizes for Live
    /// for Speed; any size of 29 bytes or more for F1, whose other packets are counted unused).
    #[must_use]
    pub fn sends_size(self, size: usize) -> bool {
        match self {
            Self::Lfs => matches!(size, 64 | 68) || lfs::outsim2_sizes().contains(&size),
            Self::Forza => matches!(size, 232 | 311 | 324),
            Self::BeamNg => size == beamng::SIZE,
            Self::F1 => {
                size == f1::MOTION_SIZE || f1::MOTION_EX_SIZES.iter().any(|(_, s)| *s == size)
            }
            Self::Codemasters => size == codemasters::SIZE,
            Self::XPlane => {
                (size >= 41 && (size - 5).is_multiple_of(36))
                    || (size >= 13 && (size - 5).is_multiple_of(8))
            }
        }
    }

    /// What else sends packets of `size` bytes, in words (`Forza Data Out sends 232, 311 or
    /// 324`), the games' motion packets and trislide-v1's; `None` when nothing known does.
    #[must_use]
    pub fn who_else_sends(self, size: usize) -> Option<String> {
        let mut others: Vec<String> = Self::ALL
            .iter()
            .filter(|g| **g != self && **g != Self::XPlane && g.sends_size(size))
            .map(|g| format!("{} sends {}", g.title(), g.sizes()))
            .collect();
        if size == 68 && self != Self::Lfs {
            others.push("trislide-v1 input packets are 68 (TSIN)".to_owned());
        }
        (!others.is_empty()).then(|| others.join("; "))
    }

    /// Its name, as `--game` takes it.
    #[must_use]
    pub fn name(self) -> &'static str {
        Self::NAMES[Self::ALL
            .iter()
            .position(|g| *g == self)
            .expect("every game is in ALL")]
    }
}

/// Why a packet was rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Rejection {
    /// Not a size the game sends.
    Size,
    /// A magic or header that is not the game's.
    Magic,
    /// A value that is not a finite number.
    NotFinite,
    /// A specific force over [`MAX_SPECIFIC_FORCE_G`] g or an angular velocity over
    /// [`MAX_ANGULAR_VELOCITY`] rad/s (or, for the Codemasters array, axes that are not unit
    /// directions at right angles).
    OutOfRange,
    /// The game's time or frame counter did not advance from the last accepted packet's.
    Clock,
    /// A layout (size, options, packet format) other than the stream's, before it stopped.
    Layout,
    /// One of the game's own packets that carries no motion (F1's lap data, an X-Plane
    /// `DATA` packet without the groups read here, ...).
    Unused,
}

impl Rejection {
    /// Its name in reports.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Size => "size",
            Self::Magic => "magic",
            Self::NotFinite => "not_finite",
            Self::OutOfRange => "out_of_range",
            Self::Clock => "clock",
            Self::Layout => "layout",
            Self::Unused => "unused",
        }
    }

    /// Every reason, in the order of [`Rejection::name`]'s match.
    pub const ALL: [Self; 7] = [
        Self::Size,
        Self::Magic,
        Self::NotFinite,
        Self::OutOfRange,
        Self::Clock,
        Self::Layout,
        Self::Unused,
    ];

    /// The reason of a name.
    #[must_use]
    pub fn parse(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|r| r.name() == name)
    }

    /// What `game` expects instead, in words: the summary's parenthesis (`Live for Speed
    /// sends 64 or 68, or its OutSimPack2 sizes (with the LFST header)`).
    #[must_use]
    pub fn expected(self, game: Game) -> String {
        let title = game.title();
        match self {
            Self::Size => format!("{title} sends {}", game.sizes()),
            Self::Magic => match game {
                Game::Lfs => "Live for Speed's OutSimPack2 starts LFST; OutSimPack has no header, and a trislide-v1 packet (TSIN) is not one".to_owned(),
                Game::Forza => "Forza Data Out starts with IsRaceOn, 0 or 1".to_owned(),
                Game::BeamNg => "BeamNG.drive MotionSim starts BNG1".to_owned(),
                Game::F1 => "F1 packets start with the packet format 2023, 2024 or 2025, its game year and a player car index under 22".to_owned(),
                Game::Codemasters => "the Codemasters array has no header".to_owned(),
                Game::XPlane => "X-Plane packets start DATA or RREF".to_owned(),
            },
            Self::NotFinite => format!("{title}'s numbers are finite"),
            Self::OutOfRange => format!(
                "a car's specific force within {MAX_SPECIFIC_FORCE_G} g and angular velocity within {MAX_ANGULAR_VELOCITY} rad/s"
            ),
            Self::Clock => format!("{title}'s time or frame counter advances from packet to packet"),
            Self::Layout => format!("{title} keeps the layout of the stream's first packet until it stops"),
            Self::Unused => format!("{title} packets without motion are counted, not used"),
        }
    }
}

/// What a game's packet says before its values are read: its layout (size, options, packet
/// format: a game's own key), the epoch its clock counts in (F1's session; 0 for the others)
/// and its clock (a channel, for games with several packets, and a count that must advance).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Header {
    pub(crate) layout: u32,
    pub(crate) epoch: u64,
    pub(crate) clock: Option<(usize, Real)>,
}

impl Header {
    pub(crate) fn fixed(layout: u32, clock: Option<Real>) -> Self {
        Self {
            layout,
            epoch: 0,
            clock: clock.map(|c| (0, c)),
        }
    }
}

/// Reads one game's packets, in arrival order, into cueing inputs.
#[derive(Debug, Clone)]
pub struct Decoder {
    game: Game,
    gravity: Real,
    f1: f1::State,
    codemasters: codemasters::State,
    xplane: xplane::State,
    /// The stream's layout, epoch and clocks (by channel), once a packet was accepted.
    layout: Option<u32>,
    epoch: Option<u64>,
    clocks: [Option<Real>; 2],
    /// When the last packet was accepted ([`Decoder::decode_at`]'s time, s).
    last_accepted: Option<Real>,
}

impl Decoder {
    /// A decoder of `game`'s packets (`gravity` in m/s², added where a game leaves it out).
    #[must_use]
    pub fn new(game: Game, gravity: Real) -> Self {
        Self {
            game,
            gravity,
            f1: f1::State::default(),
            codemasters: codemasters::State::default(),
            xplane: xplane::State::default(),
            layout: None,
            epoch: None,
            clocks: [None; 2],
            last_accepted: None,
        }
    }

    /// The game it reads.
    #[must_use]
    pub fn game(&self) -> Game {
        self.game
    }

    /// The stream stopped: forgets its layout, its clock and what the game spreads over
    /// packets, so that the next packet may start another (a restarted game).
    pub fn restart(&mut self) {
        *self = Self::new(self.game, self.gravity);
    }

    /// [`Decoder::decode`] at time `t` (s, any steady clock): first takes the stream as
    /// stopped ([`Decoder::restart`]) when no packet was accepted for [`STREAM_GAP`] s.
    ///
    /// # Errors
    /// As [`Decoder::decode`].
    pub fn decode_at(&mut self, t: Real, bytes: &[u8]) -> Result<Option<Input>, Rejection> {
        if self.last_accepted.is_some_and(|last| t - last > STREAM_GAP) {
            self.restart();
        }
        let result = self.decode(bytes);
        if result.is_ok() {
            self.last_accepted = Some(t);
        }
        result
    }

    /// Decodes the next packet into a cueing input, or `None` for a packet that only
    /// updates what the decoder keeps (F1's motion ex, an X-Plane packet before its g-loads).
    ///
    /// # Errors
    /// The [`Rejection`] of a packet that is not the game's, is of another layout than the
    /// stream's, does not advance the game's clock, carries non-finite or out-of-range values,
    /// or carries no motion.
    pub fn decode(&mut self, bytes: &[u8]) -> Result<Option<Input>, Rejection> {
        let header = match self.game {
            Game::Lfs => lfs::header(bytes)?,
            Game::Forza => forza::header(bytes)?,
            Game::BeamNg => beamng::header(bytes)?,
            Game::F1 => f1::header(bytes)?,
            Game::Codemasters => codemasters::header(bytes)?,
            Game::XPlane => xplane::header(bytes)?,
        };
        if self.layout.is_some_and(|l| l != header.layout) {
            return Err(Rejection::Layout);
        }
        let same_epoch = self.epoch == Some(header.epoch);
        if let Some((channel, count)) = header.clock
            && same_epoch
            && self.clocks[channel].is_some_and(|last| count <= last)
        {
            return Err(Rejection::Clock);
        }
        let g = self.gravity;
        let input = match self.game {
            Game::Lfs => lfs::decode(bytes, g).map(Some),
            Game::Forza => forza::decode(bytes, g).map(Some),
            Game::BeamNg => beamng::decode(bytes, g).map(Some),
            Game::F1 => f1::decode(&mut self.f1, bytes, g),
            Game::Codemasters => codemasters::decode(&mut self.codemasters, bytes, g),
            Game::XPlane => xplane::decode(&mut self.xplane, bytes, g),
        }?;
        self.layout = Some(header.layout);
        if !same_epoch {
            self.clocks = [None; 2];
            self.epoch = Some(header.epoch);
        }
        if let Some((channel, count)) = header.clock {
            self.clocks[channel] = Some(count);
        }
        Ok(input)
    }
}

pub(crate) fn f32_at(bytes: &[u8], offset: usize) -> Real {
    let mut b = [0u8; 4];
    b.copy_from_slice(&bytes[offset..offset + 4]);
    Real::from(f32::from_le_bytes(b))
}

pub(crate) fn u32_at(bytes: &[u8], offset: usize) -> u32 {
    let mut b = [0u8; 4];
    b.copy_from_slice(&bytes[offset..offset + 4]);
    u32::from_le_bytes(b)
}

pub(crate) fn i32_at(bytes: &[u8], offset: usize) -> i32 {
    let mut b = [0u8; 4];
    b.copy_from_slice(&bytes[offset..offset + 4]);
    i32::from_le_bytes(b)
}

pub(crate) fn vector_at(bytes: &[u8], offset: usize) -> Vector3 {
    Vector3::new(
        f32_at(bytes, offset),
        f32_at(bytes, offset + 4),
        f32_at(bytes, offset + 8),
    )
}

pub(crate) fn rx(a: Real) -> Matrix3 {
    let (s, c) = a.sin_cos();
    Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)
}
pub(crate) fn ry(a: Real) -> Matrix3 {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
}
pub(crate) fn rz(a: Real) -> Matrix3 {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

/// Gravity's specific force (`+g` along the world's up) in the vehicle frame of a vehicle
/// pitched nose up by `pitch` and rolled right side down by `roll` (rad): along x
/// `g sin pitch`, along y `g cos pitch sin roll`, along z `g cos pitch cos roll`.
pub(crate) fn gravity_felt(pitch: Real, roll: Real, gravity: Real) -> Vector3 {
    let (sp, cp) = pitch.sin_cos();
    let (sr, cr) = roll.sin_cos();
    Vector3::new(sp, cp * sr, cp * cr) * gravity
}

/// A vehicle input from its specific force and angular velocity (vehicle frame), or
/// [`Rejection::NotFinite`], or [`Rejection::OutOfRange`] beyond [`MAX_SPECIFIC_FORCE_G`] g
/// or [`MAX_ANGULAR_VELOCITY`] rad/s.
pub(crate) fn vehicle(
    specific_force: Vector3,
    angular_velocity: Vector3,
) -> Result<Input, Rejection> {
    if !specific_force
        .iter()
        .chain(angular_velocity.iter())
        .all(|v| v.is_finite())
    {
        return Err(Rejection::NotFinite);
    }
    if specific_force.norm() > MAX_SPECIFIC_FORCE_G * STANDARD_GRAVITY
        || angular_velocity.norm() > MAX_ANGULAR_VELOCITY
    {
        return Err(Rejection::OutOfRange);
    }
    Ok(Input::Vehicle {
        specific_force: specific_force.into(),
        angular_velocity: angular_velocity.into(),
    })
}

/// Every value finite, or [`Rejection::NotFinite`].
pub(crate) fn finite(values: &[Real]) -> Result<(), Rejection> {
    if values.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(Rejection::NotFinite)
    }
}
