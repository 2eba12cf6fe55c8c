//! The feeder of `drive --view`'s live page: a thread of its own that takes each tick's
//! set-point from the loop (the loop never waits for it: a sample the queue has no room for is
//! counted and dropped), works out the rider's motion at the head from the set-points (rates
//! and accelerations by three-point differences, one tick behind) and what the vestibular model
//! makes of it ([`trislide::drive::perception::Perceiver`], one sample at a time), and every
//! 33 ms of the drive's time replaces the frame `/api/live` sends ([`web::live_frame`]).

use std::collections::VecDeque;
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};

use anyhow::{Result, anyhow};
use serde_json::{Value, json};
use trislide::Machine;
use trislide::drive::SetPoint;
use trislide::drive::perception::{CHANNELS, Perceiver, head_motion};
use trislide::drive::profile::{Expectation, Profile};
use trislide::dynamics::MotionState;
use trislide::math::Vector3;

use crate::shared::web::{self, HeadNow, PhaseNow};

/// The drive's time between two frames, s.
pub const FRAME_PERIOD: f64 = 0.033;

/// The stop under way, for the frames and the summary.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StopNow {
    /// What asked for it: `Ctrl-C`, `a park packet`, `--duration` or `the profile's end`.
    pub cause: &'static str,
    /// When, s (the drive's time).
    pub at: f64,
    /// What asked for the stop at the machine's maximum, and when, if anything did.
    pub hard: Option<(&'static str, f64)>,
    /// The turntable's stop deceleration now, rad/s².
    pub deceleration: f64,
}

impl StopNow {
    /// As JSON: `cause`, `at_s`, `turntable` (`gentle` or `maximum`), `turntable_deg_s2`, and
    /// for a stop at the maximum `hard_cause` and `hard_at_s`.
    #[must_use]
    pub fn to_json(&self) -> Value {
        let mut v = json!({
            "cause": self.cause,
            "at_s": self.at,
            "turntable": if self.hard.is_some() { "maximum" } else { "gentle" },
            "turntable_deg_s2": (self.deceleration.to_degrees() * 1e3).round() / 1e3,
        });
        if let Some((cause, at)) = self.hard {
            v["hard_cause"] = json!(cause);
            v["hard_at_s"] = json!(at);
        }
        v
    }
}

/// One tick, as the loop hands it over.
#[derive(Debug, Clone, Copy)]
pub struct Sample {
    /// The set-point sent.
    pub point: SetPoint,
    /// The last input (see [`web::LiveState::input`]).
    pub input: Option<(&'static str, [f64; 6])>,
    /// Packets received, accepted, rejected.
    pub packets: [usize; 3],
    /// The profile's phase this tick played (index), if any.
    pub phase: Option<usize>,
    /// The stop under way, if any.
    pub stop: Option<StopNow>,
}

/// An expectation as JSON: `{"felt": bool, "channels": ["wz", ...]}`.
fn expectation_json(e: &Expectation) -> Value {
    json!({
        "felt": e.felt,
        "channels": CHANNELS
            .iter()
            .zip(e.channels)
            .filter(|(_, on)| *on)
            .map(|(c, _)| *c)
            .collect::<Vec<_>>(),
    })
}

/// The profile as `/api/profile` answers it: `name`, `description`, `duration_s`, and
/// `phases`, each with `name`, `start_s`, `duration_s`, `expect` (a list of `{felt, channels}`)
/// and `feel`.
#[must_use]
pub fn profile_json(profile: &Profile) -> Value {
    let mut start = 0.0;
    let phases: Vec<Value> = profile
        .phases
        .iter()
        .map(|p| {
            let v = json!({
                "name": p.name,
                "start_s": start,
                "duration_s": p.duration,
                "expect": p.expect.iter().map(expectation_json).collect::<Vec<_>>(),
                "feel": p.feel,
            });
            start += p.duration;
            v
        })
        .collect();
    json!({
        "name": profile.name,
        "description": profile.description,
        "duration_s": profile.duration(),
        "phases": phases,
    })
}

/// The rider's head from the set-points, one at a time.
struct Head {
    perceiver: Perceiver,
    home_height: f64,
    head: Vector3,
    gravity: f64,
    thresholds: ([f64; 3], [f64; 3]),
    /// The last three set-points: time (s), pose components (SI), turntable rate (rad/s).
    window: VecDeque<(f64, [f64; 6], f64)>,
}

impl Head {
    fn new(machine: &Machine) -> Result<Self> {
        let p = &machine.perception;
        Ok(Self {
            perceiver: Perceiver::new(p, machine.cueing.gravity).map_err(|e| anyhow!("{e}"))?,
            home_height: machine.platform.home_height(),
            head: p.head,
            gravity: machine.gravity(),
            thresholds: (p.specific_force_threshold, p.angular_velocity_threshold),
            window: VecDeque::with_capacity(3),
        })
    }

    /// Takes a set-point in; the head at the one before it, once there are three.
    fn push(&mut self, point: &SetPoint) -> Option<HeadNow> {
        if self.window.back().is_some_and(|last| point.t <= last.0) {
            return None;
        }
        if self.window.len() == 3 {
            self.window.pop_front();
        }
        self.window
            .push_back((point.t, point.pose.to_array(), point.turntable[1]));
        if self.window.len() < 3 {
            return None;
        }
        let (t0, p0, r0) = self.window[0];
        let (t1, p1, r1) = self.window[1];
        let (t2, p2, r2) = self.window[2];
        let (h1, h2) = (t1 - t0, t2 - t1);
        let rates: [f64; 6] = std::array::from_fn(|k| (p2[k] - p0[k]) / (h1 + h2));
        let accelerations: [f64; 6] = std::array::from_fn(|k| {
            2.0 * ((p2[k] - p1[k]) / h2 - (p1[k] - p0[k]) / h1) / (h1 + h2)
        });
        let state = MotionState::from_pose_derivatives(
            trislide::Pose::from_array(p1),
            &rates,
            &accelerations,
        );
        let spin = [r1, (r2 - r0) / (h1 + h2)];
        let motion = head_motion(&state, self.home_height, &self.head, spin, self.gravity);
        let perceived = self.perceiver.step(t1, motion.0, motion.1);
        Some(HeadNow {
            motion,
            perceived,
            thresholds: self.thresholds,
        })
    }
}

/// The feeder thread and the loop's end of its queue.
pub struct LiveFeed {
    samples: SyncSender<Sample>,
    thread: std::thread::JoinHandle<()>,
    /// Samples the queue had no room for.
    pub dropped: u64,
}

/// The profile's phases as the frames need them: name, start (s), expectations, words.
type Phases = Vec<(String, f64, Value, Option<String>)>;

impl LiveFeed {
    /// Samples the queue holds (16 s at 1 kHz).
    const QUEUE: usize = 1 << 14;

    /// Starts the feeder: it replaces `frames`' value with each new frame.
    ///
    /// # Errors
    /// For perception parameters the model refuses.
    pub fn spawn(
        machine: &Machine,
        profile: Option<&Profile>,
        source: String,
        frames: web::FrameSender,
    ) -> Result<Self> {
        let head = Head::new(machine)?;
        let phases: Phases = profile.map_or_else(Vec::new, |p| {
            let mut start = 0.0;
            p.phases
                .iter()
                .map(|ph| {
                    let v = (
                        ph.name.clone(),
                        start,
                        Value::Array(ph.expect.iter().map(expectation_json).collect()),
                        ph.feel.clone(),
                    );
                    start += ph.duration;
                    v
                })
                .collect()
        });
        let platform = machine.platform.clone();
        let (samples, queue) = sync_channel::<Sample>(Self::QUEUE);
        let thread = std::thread::spawn(move || {
            feed(&platform, head, &phases, &source, &queue, &frames);
        });
        Ok(Self {
            samples,
            thread,
            dropped: 0,
        })
    }

    /// Hands a tick over, or counts it dropped.
    pub fn send(&mut self, sample: Sample) {
        if self.samples.try_send(sample).is_err() {
            self.dropped += 1;
        }
    }

    /// Lets the feeder take what is queued and put the last frame.
    pub fn finish(self) {
        drop(self.samples);
        let _ = self.thread.join();
    }
}

fn feed(
    platform: &trislide::Platform,
    mut head: Head,
    phases: &Phases,
    source: &str,
    queue: &Receiver<Sample>,
    frames: &web::FrameSender,
) {
    let mut next_frame = f64::NEG_INFINITY;
    let mut latest: Option<HeadNow> = None;
    let mut unsent: Option<Sample> = None;
    let frame = |s: &Sample, h: &Option<HeadNow>| {
        let phase = s.phase.and_then(|k| {
            phases.get(k).map(|(name, start, expect, feel)| PhaseNow {
                index: k,
                name,
                // To the microsecond: the phase's clock, without float noise.
                t: ((s.point.t - start) * 1e6).round() / 1e6,
                expect,
                feel: feel.as_deref(),
            })
        });
        let stop = s.stop.map(|x| x.to_json());
        web::live_frame(
            platform,
            &web::LiveState {
                point: &s.point,
                input: s.input,
                source,
                packets: s.packets,
                phase,
                head: *h,
                stop: stop.as_ref(),
            },
        )
    };
    for s in queue {
        if let Some(h) = head.push(&s.point) {
            latest = Some(h);
        }
        if s.point.t >= next_frame {
            next_frame = s.point.t + FRAME_PERIOD;
            frames.send_replace(frame(&s, &latest));
            unsent = None;
        } else {
            unsent = Some(s);
        }
    }
    // The last tick's state, so that the page shows where the drive ended.
    if let Some(s) = unsent {
        frames.send_replace(frame(&s, &latest));
    }
}
