//! The 3D page and its API, served by `trislide serve` and by `trislide drive --view`.
//!
//! The page (`web/index.html`) draws the machine with three.js (vendored from npm into
//! `web/vendor/three/` by `web/vendor.sh` and embedded in the binary: no CDN). Routes (JSON in
//! and out, mm and degrees, home-relative poses):
//! - `GET /` — the page; `GET /vendor/three/NAME` — three.js's files.
//! - `GET /api/machine` — the geometry to draw: slideway segments, platform joints in `{P}`,
//!   home height, leg range, the single-axis workspace extremes, whether the description has
//!   a mass model (`dynamics`) and a `[turntable]` (`turntable`), whether the page is
//!   following a live drive (`live`) and whether that drive plays a profile (`profile`).
//! - `POST /api/ik` with `{"x_mm", "y_mm", "z_mm", "roll_deg", "pitch_deg", "yaw_deg"}` —
//!   the joints, each leg's carriage point, spherical joint, tilt, cone angle and margin to its
//!   limits, reachability and the violated limits.
//! - `POST /api/trajectory` with a trajectory CSV as the body (`t_s` and the six pose
//!   columns) — the samples as JSON, each with its actuator forces (`efforts_N`: slide 1-3,
//!   leg 1-3, by the inverse dynamics with rates and accelerations estimated from the poses)
//!   when the description has `[mass]`; or the first bad row's line and reason.
//! - `GET /api/live` (with `drive --view`) — a WebSocket: the loop's latest state as a JSON
//!   text message at most every 33 ms ([`live_frame`]).
//! - `GET /api/profile` (with `drive --view --profile`) — the profile being played: `name`,
//!   `description`, `duration_s` and `phases`, each with `name`, `start_s`, `duration_s`,
//!   `expect` and `feel` (the page's timeline); 404 when no profile is playing.
//!
//! Bad requests get a 4xx answer with `{"error": "..."}`: malformed JSON (400), a missing or
//! unknown field (422), a body that is not JSON where JSON is asked for (415), a non-finite or
//! absurd value (422: positions beyond ±10 m, angles beyond ±720°), a body over 1 MiB (413),
//! a trajectory over 200 000 rows (422), a wrong method (405), an unknown path (404), more
//! than [`PER_CLIENT`] connections open from one client address (429), more than
//! [`LIVE_VIEWERS`] live pages at once (503). The server keeps serving.
//!
//! [`Api`] answers requests (the routes above, a plain function of the request); the server
//! under it is [`crate::shared::http`]'s, on the standard library's sockets: a thread for each
//! connection, no async runtime.

use std::sync::atomic::AtomicUsize;
use std::sync::{Arc, Condvar, Mutex, PoisonError};
use std::time::{Duration, Instant};

use anyhow::Result;
use serde::Deserialize;
use serde_json::{Value, json};
use trislide::drive::{SetPoint, status};
use trislide::dynamics::{DynamicModel, inverse_dynamics};
use trislide::motion::{PoseSample, estimate_derivatives};
use trislide::{Machine, Platform, Pose, inverse_kinematics};

use crate::shared::http::{self, Handled, Request, Response};

/// The page, embedded.
pub const PAGE: &str = include_str!("../../web/index.html");

/// three.js's files the page imports, `(name, bytes)`, embedded from `web/vendor/three/`.
pub const VENDOR: [(&str, &[u8]); 4] = [
    (
        "three.module.min.js",
        include_bytes!("../../web/vendor/three/three.module.min.js"),
    ),
    (
        "three.core.min.js",
        include_bytes!("../../web/vendor/three/three.core.min.js"),
    ),
    (
        "OrbitControls.js",
        include_bytes!("../../web/vendor/three/OrbitControls.js"),
    ),
    ("LICENSE", include_bytes!("../../web/vendor/three/LICENSE")),
];

/// Largest request body, bytes.
pub const BODY_LIMIT: usize = 1 << 20;

/// Most connections one client address may have open at once (each a request in flight, or
/// kept alive for the next).
pub const PER_CLIENT: usize = 128;

/// Most live pages (`/api/live` WebSockets) at once.
pub const LIVE_VIEWERS: usize = 16;

/// Most connections open at once, from every client.
pub const CONNECTIONS: usize = 1024;

/// How long a connection may stay silent before it is closed.
pub const IDLE: Duration = Duration::from_secs(30);

/// The interval between two frames of `/api/live`.
pub const FRAME_INTERVAL: Duration = Duration::from_millis(33);

/// The latest frame of a live drive, as the pages read it.
struct Latest {
    /// Counts the frames put (0: none yet).
    version: u64,
    frame: Arc<str>,
    /// The drive ended: no frame comes after this one.
    closed: bool,
}

/// Where the live pages read a drive's latest frame ([`live_frames`]).
#[derive(Clone)]
pub struct Frames(Arc<(Mutex<Latest>, Condvar)>);

/// Where a drive puts its latest frame; the pages see the drive end when it is dropped.
pub struct FrameSender(Frames);

/// A drive's frames: the sender for the drive, the reader for the server.
#[must_use]
pub fn live_frames() -> (FrameSender, Frames) {
    let frames = Frames(Arc::new((
        Mutex::new(Latest {
            version: 0,
            frame: Arc::from(""),
            closed: false,
        }),
        Condvar::new(),
    )));
    (FrameSender(frames.clone()), frames)
}

impl FrameSender {
    /// Replaces the latest frame (the lock is held for a pointer's swap: no page can hold the
    /// drive up).
    pub fn send_replace(&self, frame: String) {
        let frame: Arc<str> = Arc::from(frame);
        let (lock, changed) = &*self.0.0;
        {
            let mut latest = lock.lock().unwrap_or_else(PoisonError::into_inner);
            latest.frame = frame;
            latest.version += 1;
        }
        changed.notify_all();
    }
}

impl Drop for FrameSender {
    fn drop(&mut self) {
        let (lock, changed) = &*self.0.0;
        lock.lock().unwrap_or_else(PoisonError::into_inner).closed = true;
        changed.notify_all();
    }
}

impl Frames {
    /// Waits for a frame newer than the `seen`-th: its number and text, or none once the
    /// drive has ended with no newer frame.
    fn newer_than(&self, seen: u64) -> Option<(u64, Arc<str>)> {
        let (lock, changed) = &*self.0;
        let latest = changed
            .wait_while(lock.lock().unwrap_or_else(PoisonError::into_inner), |l| {
                l.version <= seen && !l.closed
            })
            .unwrap_or_else(PoisonError::into_inner);
        (latest.version > seen).then(|| (latest.version, latest.frame.clone()))
    }
}

/// The page's API: the machine it draws, and the live frames of a drive. [`Api::handle`]
/// answers one request.
pub struct Api {
    platform: Platform,
    dynamics: Option<DynamicModel>,
    machine: Value,
    live: Option<Frames>,
    /// The profile a live drive plays, as `/api/profile` answers it.
    profile: Option<Value>,
    /// Live pages open.
    viewers: Arc<AtomicUsize>,
}

fn error(status: u16, message: impl Into<String>) -> Handled {
    Handled::Reply(Response::error(status, message))
}

fn answer_json(value: &Value) -> Handled {
    Handled::Reply(Response::json(200, value))
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PoseRequest {
    x_mm: f64,
    y_mm: f64,
    z_mm: f64,
    roll_deg: f64,
    pitch_deg: f64,
    yaw_deg: f64,
}

impl PoseRequest {
    fn validate(&self) -> Result<Pose, String> {
        let v = [
            ("x_mm", self.x_mm, 10_000.0),
            ("y_mm", self.y_mm, 10_000.0),
            ("z_mm", self.z_mm, 10_000.0),
            ("roll_deg", self.roll_deg, 720.0),
            ("pitch_deg", self.pitch_deg, 720.0),
            ("yaw_deg", self.yaw_deg, 720.0),
        ];
        for (name, value, limit) in v {
            if !value.is_finite() {
                return Err(format!("{name} is not a finite number"));
            }
            if value.abs() > limit {
                return Err(format!("{name} = {value} is beyond ±{limit}"));
            }
        }
        Ok(Pose::from_mm_deg(v.map(|(_, x, _)| x)))
    }
}

fn mm(v: &trislide::math::Vector3) -> [f64; 3] {
    [v.x * 1e3, v.y * 1e3, v.z * 1e3]
}

/// The answer of `/api/ik` for a pose.
///
/// # Errors
/// When the IK itself fails (a non-finite pose).
pub fn ik_answer(platform: &Platform, pose: &Pose) -> trislide::Result<Value> {
    let ik = inverse_kinematics(platform, pose)?;
    let [l_min, l_max] = platform.leg_length_range();
    let legs: Vec<Value> = ik
        .legs
        .iter()
        .enumerate()
        .map(|(i, l)| {
            let travel = platform.slideways()[i].length;
            let margin_d = l.slide.min(travel - l.slide);
            let margin_l = (l.length - l_min).min(l_max - l.length);
            // 1 at mid-travel, 0 at a limit, negative beyond: for the colour.
            let closeness = (margin_d / (travel / 2.0)).min(margin_l / ((l_max - l_min) / 2.0));
            json!({
                "d_mm": l.slide * 1e3,
                "l_mm": l.length * 1e3,
                "carriage_mm": mm(&l.carriage),
                "joint_mm": mm(&l.joint),
                "tilt_deg": l.tilt().to_degrees(),
                "cone_deg": l.cone_angle().to_degrees(),
                "slide_margin_mm": margin_d * 1e3,
                "leg_margin_mm": margin_l * 1e3,
                "margin": closeness,
            })
        })
        .collect();
    let mut value = crate::shared::report::ik_json(platform, &pose.to_mm_deg(), &ik);
    value["legs_3d"] = legs.into();
    value["violation_text"] = ik
        .violations
        .iter()
        .map(|v| Value::from(v.to_string()))
        .collect();
    Ok(value)
}

fn machine_json(machine: &Machine, live: bool) -> Value {
    let platform = &machine.platform;
    let slideways: Vec<Value> = platform
        .slideways()
        .iter()
        .map(|s| json!({"start_mm": mm(&s.start), "end_mm": mm(&s.end()), "length_mm": s.length * 1e3}))
        .collect();
    let joints: Vec<[f64; 3]> = platform.platform_joints().iter().map(mm).collect();
    let ranges = trislide::workspace::single_axis_ranges(platform);
    let extremes: Vec<Value> = ranges
        .axes
        .iter()
        .map(|r| {
            let unit = if r.axis.is_angle() { r.axis.name().to_owned() + "_deg" } else { r.axis.name().to_owned() + "_mm" };
            let k = if r.axis.is_angle() { 180.0 / std::f64::consts::PI } else { 1000.0 };
            json!({"axis": r.axis.name(), "key": unit, "plus": r.plus.extent * k, "minus": r.minus.extent * k})
        })
        .collect();
    let [l_min, l_max] = platform.leg_length_range();
    json!({
        "name": platform.name(),
        "home_height_mm": platform.home_height() * 1e3,
        "slideways": slideways,
        "platform_joints_mm": joints,
        "leg_range_mm": [l_min * 1e3, l_max * 1e3],
        "extremes": extremes,
        "dynamics": machine.dynamics.is_some(),
        "turntable": machine.turntable.is_some(),
        "live": live,
    })
}

/// The `Content-Type`'s media type, lower case, without its parameters.
fn media_type(request: &Request) -> Option<String> {
    request.header("Content-Type").map(|t| {
        t.split(';')
            .next()
            .unwrap_or("")
            .trim()
            .to_ascii_lowercase()
    })
}

/// Whether a header's comma-separated tokens hold `token` (case ignored).
fn has_token(request: &Request, header: &str, token: &str) -> bool {
    request
        .header(header)
        .is_some_and(|v| v.split(',').any(|t| t.trim().eq_ignore_ascii_case(token)))
}

impl Api {
    /// The API of `description`'s machine, following a drive's frames where there is one.
    #[must_use]
    pub fn new(description: &Machine, feed: Option<Live>) -> Self {
        let (live, profile) = match feed {
            Some(l) => (Some(l.frames), l.profile),
            None => (None, None),
        };
        let mut machine = machine_json(description, live.is_some());
        machine["profile"] = json!(profile.is_some());
        Self {
            platform: description.platform.clone(),
            dynamics: description.dynamics,
            machine,
            live,
            profile,
            viewers: Arc::new(AtomicUsize::new(0)),
        }
    }

    /// Answers one request (the routes of this module's documentation).
    #[must_use]
    pub fn handle(&self, request: &Request) -> Handled {
        if request.body.len() > BODY_LIMIT {
            return error(
                413,
                format!(
                    "a request body of {} bytes is over the limit of {BODY_LIMIT} bytes",
                    request.body.len()
                ),
            );
        }
        let get = matches!(request.method.as_str(), "GET" | "HEAD");
        let post = request.method == "POST";
        let path = request.path.as_str();
        match path {
            "/" | "/index.html" if get => Handled::Reply(Response {
                status: 200,
                headers: vec![("Content-Type", "text/html; charset=utf-8".into())],
                body: PAGE.as_bytes().into(),
            }),
            "/api/machine" if get => answer_json(&self.machine),
            "/api/ik" if post => self.ik(request),
            "/api/trajectory" if post => self.trajectory(request),
            "/api/live" if get => self.live(request),
            "/api/profile" if get => self.profile(),
            "/" | "/index.html" | "/api/machine" | "/api/ik" | "/api/trajectory" | "/api/live"
            | "/api/profile" => method_not_allowed(),
            _ => match path.strip_prefix("/vendor/three/") {
                Some(name) if !name.is_empty() && !name.contains('/') => {
                    if get {
                        vendor(name)
                    } else {
                        method_not_allowed()
                    }
                }
                _ => not_found(),
            },
        }
    }

    fn ik(&self, request: &Request) -> Handled {
        let json_body = media_type(request).is_some_and(|t| {
            t == "application/json" || (t.starts_with("application/") && t.ends_with("+json"))
        });
        if !json_body {
            return error(
                415,
                "Expected request with `Content-Type: application/json`",
            );
        }
        let pose: PoseRequest = match serde_json::from_slice(&request.body) {
            Ok(r) => r,
            Err(e) => {
                return match e.classify() {
                    serde_json::error::Category::Data => error(
                        422,
                        format!("Failed to deserialize the JSON body into the target type: {e}"),
                    ),
                    _ => error(
                        400,
                        format!("Failed to parse the request body as JSON: {e}"),
                    ),
                };
            }
        };
        let pose = match pose.validate() {
            Ok(p) => p,
            Err(message) => return error(422, message),
        };
        match ik_answer(&self.platform, &pose) {
            Ok(v) => answer_json(&v),
            Err(e) => error(422, e.to_string()),
        }
    }

    fn trajectory(&self, request: &Request) -> Handled {
        let text = match std::str::from_utf8(&request.body) {
            Ok(t) => t,
            Err(e) => return error(400, format!("the request body is not UTF-8 text: {e}")),
        };
        let mut rows = match parse_trajectory(text) {
            Ok(rows) => rows,
            Err(message) => return error(422, message),
        };
        if let Some(model) = &self.dynamics
            && rows.len() >= 3
            && let Err(message) = add_efforts(&self.platform, model, &mut rows)
        {
            return error(422, message);
        }
        answer_json(&json!({"samples": rows}))
    }

    /// `/api/live`: the WebSocket handshake's checks, then the stream of frames.
    fn live(&self, request: &Request) -> Handled {
        let key = request.header("Sec-WebSocket-Key");
        let refusal = if !has_token(request, "Connection", "upgrade") {
            Some("Connection header did not include 'upgrade'")
        } else if !has_token(request, "Upgrade", "websocket") {
            Some("`Upgrade` header did not include 'websocket'")
        } else if request.header("Sec-WebSocket-Version") != Some("13") {
            Some("`Sec-WebSocket-Version` header did not include '13'")
        } else if key.is_none() {
            Some("`Sec-WebSocket-Key` header missing")
        } else {
            None
        };
        if let Some(why) = refusal {
            return error(400, format!("/api/live is a WebSocket: {why}"));
        }
        let Some(frames) = &self.live else {
            return error(404, "no live drive here: run trislide drive --view ADDR");
        };
        let Some(viewer) = http::Slot::take(&self.viewers, LIVE_VIEWERS) else {
            return error(503, format!("{LIVE_VIEWERS} live pages are open already"));
        };
        let accept = tungstenite::handshake::derive_accept_key(key.unwrap_or("").as_bytes());
        let frames = frames.clone();
        Handled::Upgrade(
            Response {
                status: 101,
                headers: vec![
                    ("Upgrade", "websocket".into()),
                    ("Connection", "Upgrade".into()),
                    ("Sec-WebSocket-Accept", accept.into()),
                ],
                body: (&[][..]).into(),
            },
            Box::new(move |stream, leftover| {
                let _viewer = viewer;
                stream_live(stream, leftover, &frames);
            }),
        )
    }

    fn profile(&self) -> Handled {
        match (&self.profile, &self.live) {
            (Some(p), _) => answer_json(p),
            (None, Some(_)) => error(
                404,
                "no profile is playing: this drive follows its input (trislide drive --profile NAME plays one)",
            ),
            (None, None) => error(
                404,
                "no live drive here: run trislide drive --profile NAME --view ADDR",
            ),
        }
    }
}

fn vendor(name: &str) -> Handled {
    match VENDOR.iter().find(|(n, _)| *n == name) {
        Some((n, bytes)) => {
            let kind = if n.ends_with(".js") {
                "text/javascript; charset=utf-8"
            } else {
                "text/plain; charset=utf-8"
            };
            Handled::Reply(Response {
                status: 200,
                headers: vec![
                    ("Content-Type", kind.into()),
                    ("Cache-Control", "max-age=86400".into()),
                ],
                body: (*bytes).into(),
            })
        }
        None => error(404, format!("no vendored file {name}")),
    }
}

/// Parses a trajectory CSV body into `[{"t_s", "x_mm", ..}]`.
///
/// # Errors
/// The first bad line and its reason.
pub fn parse_trajectory(text: &str) -> Result<Vec<Value>, String> {
    let mut reader = crate::shared::batch::csv_reader().from_reader(text.as_bytes());
    let headers = reader
        .headers()
        .map_err(|e| format!("header: {e}"))?
        .clone();
    let mut names = vec!["t_s"];
    names.extend(crate::shared::batch::POSE_COLUMNS);
    let columns = crate::shared::batch::header_columns(&headers, &names)?;
    let mut out = Vec::new();
    let mut last_t = f64::NEG_INFINITY;
    for record in reader.records() {
        let record = record.map_err(|e| e.to_string())?;
        let line = record.position().map_or(0, |p| p.line());
        let mut row = serde_json::Map::new();
        for (name, &c) in names.iter().zip(&columns) {
            let text = record.get(c).unwrap_or("");
            let v: f64 = text
                .parse()
                .ok()
                .filter(|v: &f64| v.is_finite())
                .ok_or(format!(
                    "line {line}: {name}: '{text}' is not a finite number"
                ))?;
            row.insert((*name).to_owned(), v.into());
        }
        let t = row["t_s"].as_f64().unwrap_or(0.0);
        if t <= last_t {
            return Err(format!("line {line}: t_s {t} does not increase"));
        }
        last_t = t;
        out.push(Value::Object(row));
        if out.len() > 200_000 {
            return Err("more than 200000 rows".into());
        }
    }
    if out.is_empty() {
        return Err("no rows".into());
    }
    Ok(out)
}

/// Adds each sample's actuator forces (`efforts_N`, N: slide 1-3, leg 1-3) to trajectory rows,
/// rates and accelerations estimated from the poses as `trislide dynamics` does; `null` for a
/// sample the inverse dynamics cannot solve (an unreachable pose).
///
/// # Errors
/// When the rows are too few to estimate the derivatives.
pub fn add_efforts(
    platform: &Platform,
    model: &DynamicModel,
    rows: &mut [Value],
) -> Result<(), String> {
    let key = |row: &Value, k: &str| row[k].as_f64().unwrap_or(0.0);
    let mut samples: Vec<PoseSample> = rows
        .iter()
        .map(|row| PoseSample {
            t: key(row, "t_s"),
            pose: Pose::from_mm_deg(crate::shared::batch::POSE_COLUMNS.map(|c| key(row, c))),
            rates: [0.0; 6],
            accelerations: [0.0; 6],
        })
        .collect();
    estimate_derivatives(&mut samples, false, false).map_err(|e| e.to_string())?;
    for (row, sample) in rows.iter_mut().zip(&samples) {
        row["efforts_N"] = match inverse_dynamics(platform, model, &sample.state()) {
            Ok(id) => id.efforts().to_vec().into(),
            Err(_) => Value::Null,
        };
    }
    Ok(())
}

/// What a live drive gives the server: its frames, and the profile it plays.
pub struct Live {
    /// The latest [`live_frame`], replaced as the drive goes.
    pub frames: Frames,
    /// The profile being played, as `/api/profile` answers it.
    pub profile: Option<Value>,
}

/// The running phase of a profile, for a live frame.
pub struct PhaseNow<'a> {
    /// Its index among the profile's phases (from 0).
    pub index: usize,
    /// Its name.
    pub name: &'a str,
    /// Time since it began, s.
    pub t: f64,
    /// What the rider should feel, as `/api/profile` gives it.
    pub expect: &'a Value,
    /// What the rider should feel, in words.
    pub feel: Option<&'a str>,
}

/// The rider's head, for a live frame: its motion and what the vestibular model makes of it.
#[derive(Debug, Clone, Copy)]
pub struct HeadNow {
    /// Specific force (m/s²) and angular velocity (rad/s) at the head, in the head's frame.
    pub motion: ([f64; 3], [f64; 3]),
    /// What the rider perceives.
    pub perceived: trislide::drive::perception::Perceived,
    /// The perception thresholds: specific force (m/s²) and angular velocity (rad/s).
    pub thresholds: ([f64; 3], [f64; 3]),
}

/// What `drive --view` streams each frame: the set-point, its legs in 3D, what came in.
pub struct LiveState<'a> {
    /// The tick's set-point.
    pub point: &'a SetPoint,
    /// The last input: `("vehicle", [fx, fy, fz m/s², wx, wy, wz deg/s])`,
    /// `("pose", [x, y, z mm, roll, pitch, yaw deg])`, `("park", ..)`, or none yet.
    pub input: Option<(&'static str, [f64; 6])>,
    /// Where input comes from (`trislide-v1`, a game's name, a profile).
    pub source: &'a str,
    /// Packets received, accepted, rejected.
    pub packets: [usize; 3],
    /// The profile's running phase (none outside a profile, or once it was stopped).
    pub phase: Option<PhaseNow<'a>>,
    /// The rider's head, once there are set-points to differentiate.
    pub head: Option<HeadNow>,
    /// The stop under way, as the summary gives it (`cause`, `at_s`, `turntable`,
    /// `turntable_deg_s2`), if any.
    pub stop: Option<&'a Value>,
}

/// One frame of `/api/live`, JSON text: `t_s`, `pose` (mm, deg), `joints_mm`, `rates_mm_s`,
/// `turntable_deg` and `turntable_deg_s`, `status` (the word) and `status_names`, `legs_3d`
/// (as `/api/ik`'s), `input`, `source`, `packets` (`received`, `accepted`, `rejected`); the
/// running phase of a profile: `phase` (its name), `phase_index` (from 0), `phase_t_s` (time
/// since it began), `expect` and `feel` (each null outside a profile's phase); `head`: the
/// rider's `angular_velocity_deg_s` and `specific_force_mps2` at the head, their `perceived_`
/// twins, the channels `felt` and the thresholds (`angular_velocity_threshold_deg_s`,
/// `specific_force_threshold_mps2`), or null; `stop`: the stop under way, or null.
#[must_use]
pub fn live_frame(platform: &Platform, live: &LiveState) -> String {
    let p = live.point;
    let legs = ik_answer(platform, &p.pose)
        .map(|v| v["legs_3d"].clone())
        .unwrap_or(Value::Null);
    let input = live
        .input
        .map(|(kind, values)| json!({"kind": kind, "values": values}));
    json!({
        "t_s": p.t,
        "pose": p.pose.to_mm_deg(),
        "joints_mm": p.joints.to_array().map(|q| q * 1e3),
        "rates_mm_s": p.rates.to_array().map(|v| v * 1e3),
        "turntable_deg": p.turntable[0].to_degrees(),
        "turntable_deg_s": p.turntable[1].to_degrees(),
        "phase": live.phase.as_ref().map(|ph| ph.name),
        "phase_index": live.phase.as_ref().map(|ph| ph.index),
        "phase_t_s": live.phase.as_ref().map(|ph| ph.t),
        "expect": live.phase.as_ref().map(|ph| ph.expect.clone()),
        "feel": live.phase.as_ref().and_then(|ph| ph.feel),
        "head": live.head.as_ref().map(|h| {
            let deg = |w: [f64; 3]| w.map(f64::to_degrees);
            json!({
                "angular_velocity_deg_s": deg(h.motion.1),
                "perceived_angular_velocity_deg_s": deg(h.perceived.angular_velocity),
                "specific_force_mps2": h.motion.0,
                "perceived_specific_force_mps2": h.perceived.specific_force,
                "felt": trislide::drive::perception::CHANNELS
                    .iter()
                    .zip(h.perceived.felt)
                    .filter(|(_, f)| *f)
                    .map(|(c, _)| *c)
                    .collect::<Vec<_>>(),
                "angular_velocity_threshold_deg_s": deg(h.thresholds.1),
                "specific_force_threshold_mps2": h.thresholds.0,
            })
        }),
        "stop": live.stop,
        "status": p.status,
        "status_names": status::describe(p.status),
        "legs_3d": legs,
        "input": input,
        "source": live.source,
        "packets": {
            "received": live.packets[0],
            "accepted": live.packets[1],
            "rejected": live.packets[2],
        },
    })
    .to_string()
}

/// Sends the latest frame whenever it changes, at most every [`FRAME_INTERVAL`], until the
/// page goes or the drive ends (then a close frame).
fn stream_live(stream: std::net::TcpStream, leftover: Vec<u8>, frames: &Frames) {
    use tungstenite::protocol::{Message, Role, WebSocket};
    let mut socket = WebSocket::from_partially_read(stream, leftover, Role::Server, None);
    let mut seen = 0;
    loop {
        let next = Instant::now() + FRAME_INTERVAL;
        let Some((version, frame)) = frames.newer_than(seen) else {
            let _ = socket.close(None);
            let _ = socket.flush();
            return;
        };
        seen = version;
        if socket.send(Message::text(frame.as_ref())).is_err() {
            return;
        }
        std::thread::sleep(next.saturating_duration_since(Instant::now()));
    }
}

fn method_not_allowed() -> Handled {
    error(
        405,
        "method not allowed: GET /, /api/machine, /api/live and /api/profile; POST /api/ik and /api/trajectory",
    )
}

fn not_found() -> Handled {
    error(404, "no such page: try / or /api/machine")
}

/// Serves on an already bound listener until the process ends (`feed`: a drive's frames).
///
/// # Errors
/// When the listener fails.
pub fn serve_on(
    listener: std::net::TcpListener,
    machine: &Machine,
    feed: Option<Live>,
) -> Result<()> {
    let api = Api::new(machine, feed);
    let limits = http::Limits {
        body: BODY_LIMIT,
        head: 64 << 10,
        per_client: PER_CLIENT,
        connections: CONNECTIONS,
        idle: IDLE,
    };
    http::serve(
        listener,
        limits,
        Arc::new(move |request: &Request| api.handle(request)),
    )?;
    Ok(())
}
