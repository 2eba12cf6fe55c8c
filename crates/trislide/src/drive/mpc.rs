//! Model-predictive motion cueing: at each solve, a quadratic programme over a horizon of a
//! few seconds chooses the platform's accelerations that make what the rider would feel
//! closest to what the vehicle's driver feels, within the machine's own limits.
//!
//! **The prediction model.** Each pose component (surge, sway, heave, roll, pitch, yaw, and
//! the turntable's angle where yaw goes to one) is a double integrator whose input is its
//! acceleration, held over each prediction step `h` (`[mpc] step_s`; where the steps grow by
//! `step_growth`, the first step's length: fine near the present, which the loop follows,
//! coarse far off, each step's terms in the cost in proportion to its length). The rider's
//! specific force and angular velocity at the head (`[perception] head_mm`, arm `r` in `{P}`)
//! are linear in that motion about the level pose: `f = a + α × r + g (-θ, φ, 0)`, `ω = (φ̇,
//! θ̇, ψ̇ + Ω)` (small angles; the turntable's Coriolis and centripetal terms left out). Both
//! the platform's and the vehicle's signals go through the same otolith and canal transfer
//! functions as [`crate::drive::perception`] (its [`PerceptionParams`]), discretised exactly
//! for a held input at each step's `h`; the model carries the filters' *difference* state, so
//! that the cost is the perceived error, per channel: `Σ w_f (f̂ − f̂_vehicle)² + w_ω (ω̂ −
//! ω̂_vehicle)²`, plus weights on the accelerations and on the pose's distance from home.
//!
//! **The constraints are the machine's.** At each step of the horizon: every actuator's
//! travel (and each leg's tilt and spherical-joint cone where the description limits them),
//! linearised by the joints' Jacobian (central differences of the exact IK) about the
//! predicted trajectory (the previous plan, shifted: a real-time iteration of sequential QP);
//! the actuators' rated speeds and accelerations through the same Jacobian; the set-point
//! generator's own pose-space slew limits; roll's and pitch's rates within `[mpc]
//! tilt_rate_max_deg_s` of the vehicle's own rate about that axis (the interval widened to
//! take in rest, so that it always meets the slew's: a tilt is rotation the vehicle does not
//! have, and pitch's is held to the washout's 3°/s by default, as the quadratic cost alone
//! would tilt into a held stop fast and come back fast; roll's is unbounded by default, the
//! held lateral force taken to die away instead); the
//! rider's tilt within `[cueing] tilt_max_deg` (an octagon inscribed in that circle of roll
//! and pitch); and the plan ends at rest. Each plan's poses are then checked exactly by the
//! IK: when one is not reachable the problem is
//! linearised again about the new plan and solved again, up to `[mpc] iterations`, after
//! which the solve counts as failed and the previous plan stays.
//!
//! **The solver** is Clarabel (an interior-point QP solver), kept between solves with the
//! problem's sparsity fixed, so that each solve only updates the constraint matrix and its
//! bounds (Clarabel's data updates, which keep the symbolic factorisation), and solves to a
//! duality gap of 1e-4 (absolute and relative) and a feasibility of 1e-6 without iterative
//! refinement, on the cost scaled by 1e-2 (its minimiser the same; unscaled, the Hessian's
//! entries in the thousands took five more iterations to meet the same tolerances): tighter,
//! or with refinement, changes no perceived error in its second decimal. An
//! interior-point method does not start from the previous iterate: the warm start is the
//! linearisation about the previous plan.
//!
//! **Real time** ([`MpcCueing`]): a solve is asked for every `1 / [mpc] rate_hz` seconds, for
//! a plan that starts one solve period later from the state the present plan predicts there;
//! the tick follows each plan from that start (its position, rate and acceleration, exact for
//! the held accelerations), so that pose and rates run on across the hand-over, and never
//! waits. A solve not back when the next is due counts as late, one
//! that fails as failed; the tick continues on the previous plan, and after
//! [`FALLBACK_SOLVES`] bad solves in a row (or at the end of a plan) it falls back to the
//! classical washout, which runs beside it all along, until the driver parks. Offline
//! ([`Solving::Inline`]) the solves run on the caller's thread at the same simulated times, so
//! a run is reproducible; live ([`Solving::Thread`]) on a thread of their own.
//!
//! The reference over the horizon is the vehicle's present motion held (no look-ahead), each
//! perceived channel (specific force along x, y, z, angular velocity about x, y, z) either
//! held for the whole horizon or, with `[mpc] reference_decay_s`, taken to die away to rest
//! from the plan's start, `e^(-t/τ)` at each step's middle (by default the lateral force in
//! 2 s and the roll and pitch rates in 0.3 s, the rest held);
//! or with [`MpcCueing::set_preview`] the recorded future.
//!
//! **The vehicle's fast rotation, passed beside the plan** (`[mpc] rotation_pass_hz`, 0.5 Hz
//! by default; 0: none). Plans made 50 times a second in steps of 0.2 s and longer cannot
//! follow a vehicle that rolls and pitches at 1 to 3 Hz (a rough road, a rally stage), where
//! the washout's 1 kHz high-pass does. So, tick by tick, the vehicle's roll and pitch rates are
//! smoothed (first order, [`PASS_SMOOTHING_HZ`]: the packets' steps), put through a
//! first-order high-pass at that corner and integrated into an angle that leaks back to level
//! at the same corner (in all, the vehicle's angle through `ωs/(s+ωs) · s²/(s+ωc)²`), held
//! within half of `tilt_max_deg`, its rates changing at most at half
//! the slew's roll and pitch acceleration (the set-point generator's slew, which follows
//! the command's rates, would otherwise fall behind a rally stage's jolts, catch up faster
//! than its command and run past it); the platform's roll and pitch are the plan's plus that
//! angle. Each solve predicts the passed angle over the horizon (from its state now, the
//! vehicle's rates as the reference has them: held, or dying away from the plan's start by
//! `reference_decay_s`; or the recorded future's) and makes the plan knowing it: what it makes
//! the rider feel is taken off the reference (so the plan does not cue it twice), the
//! machine's limits are linearised about the plan's pose plus the passed angle and the exact
//! check is of that pose, the speed and acceleration limits have the passed rotation's share
//! taken off, and the tilt-rate bound applies to the plan's own rotation. The rider's tilt is
//! the plan's within the octagon; at the tick, the passed angle is scaled down where the
//! two together would go beyond `tilt_max_deg` less the distance their outward rate needs to
//! stop at the pass's acceleration.

// Index loops over the parallel per-axis arrays read better than zipped iterators here.
#![allow(clippy::needless_range_loop)]
// Without the `mpc` feature only the parameters, plans and statistics are built.
#![cfg_attr(not(feature = "mpc"), allow(dead_code, unused_imports))]

use crate::drive::cueing::{Cue, CueingParams, Washout};
use crate::drive::perception::PerceptionParams;
use crate::error::{Error, Result};
use crate::geometry::Platform;
use crate::math::Real;
use crate::pose::Pose;

/// After this many late or failed solves in a row, the cueing falls back to the washout.
pub const FALLBACK_SOLVES: u32 = 10;

/// The `[mpc]` table: the predictive cueing's horizon, step, rate and weights (SI; the
/// description's keys in brackets). Every weight is on a squared quantity summed over the
/// horizon's steps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MpcParams {
    /// Prediction horizon, s (`horizon_s`, default 4).
    pub horizon: Real,
    /// Prediction step `h`, s (`step_s`, default 0.2): the accelerations are held over it;
    /// with `step_growth` above 1, the first step's length.
    pub step: Real,
    /// Each step's length over the one before (`step_growth`, default 1.35; 1: equal steps).
    /// Above 1 the steps grow geometrically from `step_s` and are scaled together so that they
    /// end at `horizon_s` exactly: fine near the present, which the loop follows, coarse far
    /// off (the defaults: 7 steps from 0.195 to 1.18 s; BENCHMARKS.md compares them with
    /// equal steps).
    pub step_growth: Real,
    /// Solves per second, Hz (`rate_hz`, default 50).
    pub rate: Real,
    /// Weight of the perceived specific-force error per axis x, y, z, per (m/s²)²
    /// (`specific_force_weight`, default 1, 1, 1).
    pub specific_force_weight: [Real; 3],
    /// Weight of the perceived angular-velocity error about x, y, z, per (rad/s)²
    /// (`angular_velocity_weight`, per (°/s)² in the file; default 0.2, 0.4, 1 per (°/s)²:
    /// the tilt's rate is bounded by `tilt_rate_max` instead).
    pub angular_velocity_weight: [Real; 3],
    /// Weight of each pose component's acceleration, per (m/s²)² or (rad/s²)²
    /// (`input_weight`, default 0.001 each).
    pub input_weight: [Real; 6],
    /// Weight of each pose component's distance from home, per m² or rad² (`home_weight`,
    /// default 10, 10, 10, 1, 350, 1: pitch's keeps a held longitudinal cue's tilt near the
    /// washout's, so that less of it is left to take back when the acceleration ends).
    pub home_weight: [Real; 6],
    /// Largest number of QP solves (linearisations) in one solve (`iterations`, default 3).
    pub iterations: u32,
    /// The largest tilt rate about x (roll) and y (pitch), rad/s: how fast the platform may
    /// rotate beyond the vehicle's own rate about that axis (`tilt_rate_max_deg_s = [roll,
    /// pitch]`, °/s in the file; `None` (`inf` in the file): no bound but the slew's; default
    /// none for roll and 3°/s for pitch, the washout's `[cueing] tilt_rate_max_deg_s`). A
    /// tilt is rotation the vehicle does not have, felt by the canals; under the held
    /// reference the quadratic cost alone tilts fast into a stop and comes back fast when it
    /// ends, and the bound keeps that tilt about as slow as the washout's. Roll needs none
    /// while the lateral force is taken to die away (`reference_decay`): a lane change is then
    /// not a turn the plan expects to last.
    pub tilt_rate_max: [Option<Real>; 2],
    /// The corner of the first-order high-pass through which the vehicle's own roll and
    /// pitch rates go to the platform beside the plan, Hz (`rotation_pass_hz`, default 0.5;
    /// 0: none). The plans, at 50 Hz in steps of 0.2 s and longer, do not follow a vehicle
    /// that rolls and pitches at 1 to 3 Hz (a rough road, a rally stage); the passed rotation
    /// does, as the washout's rotational channel does, and each plan is made knowing it (its
    /// perceived motion in the reference, its angle in the limits).
    pub rotation_pass_hz: Real,
    /// In real time, the time constants with which the vehicle's present motion, the
    /// reference over the horizon, is taken to die away to rest, s, per perceived channel:
    /// specific force along x, y, z, angular velocity about x, y, z (`reference_decay_s`;
    /// `inf`: held for the whole horizon; default inf, 2, inf, 0.3, 0.3, inf: the lateral
    /// force dies away in 2 s, the roll and pitch rates in 0.3 s, the rest held). A held stop
    /// or turn is one the plan expects to last, a decaying one one it expects to end: held,
    /// a long acceleration is tilted into; decaying in 2 s, a lane change's or a slalom's
    /// lateral force is not rolled into as if it were a long turn's; a rough road's roll and
    /// pitch rates, held over the horizon, would be chased by the plans (BENCHMARKS.md). The
    /// recorded future of `--preview` is not decayed.
    pub reference_decay: [Real; 6],
}

impl Default for MpcParams {
    fn default() -> Self {
        let per_deg2 = (1.0f64.to_radians()).powi(2);
        Self {
            horizon: 4.0,
            step: 0.2,
            step_growth: 1.35,
            rate: 50.0,
            specific_force_weight: [1.0; 3],
            angular_velocity_weight: [0.2 / per_deg2, 0.4 / per_deg2, 1.0 / per_deg2],
            input_weight: [1e-3; 6],
            home_weight: [10.0, 10.0, 10.0, 1.0, 350.0, 1.0],
            iterations: 3,
            tilt_rate_max: [None, Some(3f64.to_radians())],
            rotation_pass_hz: 0.5,
            reference_decay: [
                Real::INFINITY,
                2.0,
                Real::INFINITY,
                0.3,
                0.3,
                Real::INFINITY,
            ],
        }
    }
}

impl MpcParams {
    /// The number of prediction steps: `round(horizon / step)` for equal steps; with a
    /// growth `g`, the count whose geometric lengths `step · gᵏ` add up nearest the horizon.
    #[must_use]
    pub fn steps(&self) -> usize {
        if self.step_growth == 1.0 {
            (self.horizon / self.step).round() as usize
        } else {
            let g = self.step_growth;
            ((1.0 + self.horizon * (g - 1.0) / self.step).ln() / g.ln())
                .round()
                .max(1.0) as usize
        }
    }

    /// The prediction steps' lengths, s: [`steps`](Self::steps) of `step` each, or growing by
    /// `step_growth` and scaled to end at the horizon.
    #[must_use]
    pub fn step_lengths(&self) -> Vec<Real> {
        let n = self.steps();
        if self.step_growth == 1.0 {
            return vec![self.step; n];
        }
        let lengths: Vec<Real> = (0..n)
            .map(|k| self.step * self.step_growth.powi(k as i32))
            .collect();
        let scale = self.horizon / lengths.iter().sum::<Real>();
        lengths.into_iter().map(|h| h * scale).collect()
    }

    /// Checks every value: a positive step, a horizon of 2 to 400 steps, a rate of 1 to
    /// 1000 Hz whose period is not longer than the step, weights finite and not negative
    /// (the perceived ones not all zero), iterations 1 to 20.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] naming the `mpc.` key.
    pub fn validate(&self) -> Result<()> {
        let bad = |key: &str, reason: String| {
            Err(Error::InvalidInput {
                what: format!("mpc.{key}"),
                reason,
            })
        };
        if !(self.step.is_finite() && self.step > 0.0) {
            return bad(
                "step_s",
                format!("must be a positive number of seconds, got {}", self.step),
            );
        }
        if !(self.step_growth.is_finite() && (1.0..=3.0).contains(&self.step_growth)) {
            return bad(
                "step_growth",
                format!("must be 1 (equal steps) to 3, got {}", self.step_growth),
            );
        }
        if !(self.horizon.is_finite() && self.horizon >= 2.0 * self.step) {
            return bad(
                "horizon_s",
                format!(
                    "must be at least two steps ({} s with step_s {}), got {}",
                    2.0 * self.step,
                    self.step,
                    self.horizon
                ),
            );
        }
        if self.steps() > 400 {
            return bad(
                "horizon_s",
                format!(
                    "is {} steps of step_s {}: at most 400",
                    self.steps(),
                    self.step
                ),
            );
        }
        if !(self.rate.is_finite() && (1.0..=1000.0).contains(&self.rate)) {
            return bad(
                "rate_hz",
                format!("must be 1 to 1000 Hz, got {}", self.rate),
            );
        }
        if self.steps() < 2 {
            return bad(
                "horizon_s",
                format!(
                    "is one step of step_s {} growing by {}: at least two",
                    self.step, self.step_growth
                ),
            );
        }
        let first = self.step_lengths()[0];
        if 1.0 / self.rate > first + 1e-12 {
            return bad(
                "rate_hz",
                format!(
                    "a solve every {} s is longer than the first step, {first} s: at least {} Hz",
                    1.0 / self.rate,
                    1.0 / first
                ),
            );
        }
        for (key, values) in [
            ("specific_force_weight", &self.specific_force_weight[..]),
            ("angular_velocity_weight", &self.angular_velocity_weight[..]),
            ("input_weight", &self.input_weight[..]),
            ("home_weight", &self.home_weight[..]),
        ] {
            if let Some(v) = values.iter().find(|v| !(v.is_finite() && **v >= 0.0)) {
                return bad(
                    key,
                    format!("must be finite numbers, zero or more, got {v}"),
                );
            }
        }
        if self
            .specific_force_weight
            .iter()
            .chain(&self.angular_velocity_weight)
            .all(|v| *v == 0.0)
        {
            return bad(
                "specific_force_weight",
                "and angular_velocity_weight are all zero: nothing to cue".into(),
            );
        }
        if let Some(v) = self
            .tilt_rate_max
            .iter()
            .flatten()
            .find(|v| !(v.is_finite() && **v > 0.0))
        {
            return bad(
                "tilt_rate_max_deg_s",
                format!("must be positive numbers of °/s, got {}", v.to_degrees()),
            );
        }
        if !(self.rotation_pass_hz.is_finite() && (0.0..=20.0).contains(&self.rotation_pass_hz)) {
            return bad(
                "rotation_pass_hz",
                format!("must be 0 (none) to 20 Hz, got {}", self.rotation_pass_hz),
            );
        }
        if let Some(v) = self
            .reference_decay
            .iter()
            .find(|v| v.is_nan() || **v <= 0.0)
        {
            return bad(
                "reference_decay_s",
                format!("must be positive numbers of seconds (inf: held), got {v}"),
            );
        }
        if !(1..=20).contains(&self.iterations) {
            return bad(
                "iterations",
                format!("must be 1 to 20, got {}", self.iterations),
            );
        }
        Ok(())
    }
}

/// What a [`Planner`] needs besides the machine: its weights, the rider's perception, the
/// limits of each actuator and of the set-point generator's slew, the rider's largest tilt.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlannerConfig {
    /// The `[mpc]` table.
    pub params: MpcParams,
    /// The vestibular model and the head (`[perception]`).
    pub perception: PerceptionParams,
    /// Per actuator `[speed, acceleration]` limits, m/s and m/s².
    pub actuators: [[Real; 2]; 6],
    /// Per pose component `[speed, acceleration]` limits of the set-point generator's slew
    /// (m/s, m/s², rad/s, rad/s²).
    pub slew: [[Real; 2]; 6],
    /// The turntable's `[speed, acceleration]` limits (rad/s, rad/s²) when yaw goes to one.
    pub turntable: Option<[Real; 2]>,
    /// The rider's largest tilt, rad (`[cueing] tilt_max_deg`).
    pub tilt_max: Real,
    /// Gravity, m/s².
    pub gravity: Real,
}

/// One plan: the platform's motion over the horizon, from `t0` in steps of `steps`, with the
/// acceleration of each pose component (and the turntable's, index 6) held over each step.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// Start time, s (the driver's clock).
    pub t0: Real,
    /// The step boundaries' times from `t0` (N + 1, from 0), s.
    pub boundaries: Vec<Real>,
    /// Positions at the step boundaries (N + 1), m and rad.
    pub position: Vec<[Real; 7]>,
    /// Rates at the step boundaries (N + 1), m/s and rad/s.
    pub rate: Vec<[Real; 7]>,
    /// Accelerations over each step (N), m/s² and rad/s².
    pub acceleration: Vec<[Real; 7]>,
}

/// The boundaries of steps of these lengths, from 0 (one more than the steps), s.
fn boundaries(lengths: &[Real]) -> Vec<Real> {
    std::iter::once(0.0)
        .chain(lengths.iter().scan(0.0, |t, h| {
            *t += h;
            Some(*t)
        }))
        .collect()
}

impl Plan {
    /// A plan at rest at `position` over steps of these lengths (s).
    #[must_use]
    pub fn at_rest(t0: Real, steps: &[Real], position: [Real; 7]) -> Self {
        let n = steps.len();
        Self {
            t0,
            boundaries: boundaries(steps),
            position: vec![position; n + 1],
            rate: vec![[0.0; 7]; n + 1],
            acceleration: vec![[0.0; 7]; n],
        }
    }

    /// The end of the plan, s.
    #[must_use]
    pub fn end(&self) -> Real {
        self.t0 + self.boundaries.last().copied().unwrap_or(0.0)
    }

    /// Position, rate and acceleration at time `t` (exact for the held accelerations; held
    /// at rest at the ends: before `t0` the start, after the end the last position).
    #[must_use]
    pub fn at(&self, t: Real) -> ([Real; 7], [Real; 7], [Real; 7]) {
        let n = self.acceleration.len();
        let s = (t - self.t0).max(0.0);
        if n == 0 || s >= self.boundaries[n] {
            let last = self.position.len() - 1;
            return (self.position[last], self.rate[last], [0.0; 7]);
        }
        // The step holding `s`: the last boundary at or before it.
        let k = (self.boundaries.partition_point(|b| *b <= s).max(1) - 1).min(n - 1);
        let tau = (s - self.boundaries[k]).max(0.0);
        let (p, v, a) = (self.position[k], self.rate[k], self.acceleration[k]);
        (
            std::array::from_fn(|i| p[i] + v[i] * tau + 0.5 * a[i] * tau * tau),
            std::array::from_fn(|i| v[i] + a[i] * tau),
            a,
        )
    }
}

/// A solve's question: the state at the plan's start and the vehicle's motion over the
/// horizon.
#[derive(Debug, Clone, PartialEq)]
pub struct Request {
    /// The plan's start time, s.
    pub t0: Real,
    /// Position and rate of each pose component (and the turntable, index 6) at `t0`.
    pub position: [Real; 7],
    /// Rates at `t0`.
    pub rate: [Real; 7],
    /// The perception filters' difference state (platform minus vehicle) at `t0`.
    pub error: [Real; ERROR_STATES],
    /// Per step, the vehicle's specific force off rest (`f − (0, 0, g)`, m/s²) and angular
    /// velocity (rad/s), in the head's frame.
    pub reference: Vec<[Real; 6]>,
    /// The trajectory to linearise about (N + 1 poses): the previous plan, shifted.
    pub linearise_about: Vec<[Real; 6]>,
    /// The vehicle's rotation passed beside the plan, predicted at each step boundary (N +
    /// 1): roll and pitch (rad), then their rates (rad/s); the platform's pose is the plan's
    /// plus these. Empty: none.
    pub passed: Vec<[Real; 4]>,
    /// The passed rotation's roll and pitch accelerations over each step (N), rad/s². Empty:
    /// none.
    pub passed_acceleration: Vec<[Real; 2]>,
    /// How far the passed roll and pitch stray from their values at each step boundary over
    /// the steps on either side (N + 1), rad: the limits at the boundary are kept by that
    /// much more, as the plan's limits hold only at its boundaries. Empty: none.
    pub passed_spread: Vec<[Real; 2]>,
}

/// What one solve gave.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// The plan, or `None` when the solve failed.
    pub plan: Option<Plan>,
    /// QP solves (linearisations) used.
    pub linearisations: u32,
    /// Interior-point iterations over them.
    pub iterations: u32,
    /// Wall time of the solve, s.
    pub seconds: Real,
}

/// The number of states of the perception filters' difference: three otoliths of order 2
/// and three canals of order 3.
pub const ERROR_STATES: usize = 15;

/// A perception filter, continuous (controllable canonical form) and discretised for a held
/// input at one step.
#[derive(Debug, Clone)]
struct ChannelFilter {
    n: usize,
    a: nalgebra::DMatrix<Real>,
    b: nalgebra::DVector<Real>,
    c: Vec<Real>,
}

impl ChannelFilter {
    fn new(num: &[Real], den: &[Real]) -> Self {
        let n = den.len() - 1;
        let lead = den[0];
        let mut a = nalgebra::DMatrix::zeros(n, n);
        for k in 0..n {
            a[(0, k)] = -den[k + 1] / lead;
        }
        for k in 1..n {
            a[(k, k - 1)] = 1.0;
        }
        let mut b = nalgebra::DVector::zeros(n);
        b[0] = 1.0;
        let mut c = vec![0.0; n];
        for (k, v) in num.iter().rev().enumerate() {
            c[n - 1 - k] = v / lead;
        }
        Self { n, a, b, c }
    }

    /// `(Φ, Γ)` of `x ← Φ x + Γ u` for `u` held over `h`.
    fn held(&self, h: Real) -> (Vec<Vec<Real>>, Vec<Real>) {
        let n = self.n;
        let mut m = nalgebra::DMatrix::zeros(n + 1, n + 1);
        m.view_mut((0, 0), (n, n)).copy_from(&(&self.a * h));
        m.view_mut((0, n), (n, 1)).copy_from(&(&self.b * h));
        let e = m.exp();
        (
            (0..n)
                .map(|r| (0..n).map(|c| e[(r, c)]).collect())
                .collect(),
            (0..n).map(|r| e[(r, n)]).collect(),
        )
    }
}

/// The six perception channels (otoliths x, y, z, canals x, y, z) discretised at one step:
/// each channel's offset in the error state, `Φ`, `Γ`, `C`.
#[derive(Debug, Clone)]
struct Channels {
    offset: [usize; 6],
    phi: Vec<Vec<Vec<Real>>>,
    gamma: Vec<Vec<Real>>,
    c: Vec<Vec<Real>>,
}

impl Channels {
    fn new(perception: &PerceptionParams, h: Real) -> Self {
        let (on, od) = perception.otolith();
        let (cn, cd) = perception.canal();
        let otolith = ChannelFilter::new(&on, &od);
        let canal = ChannelFilter::new(&cn, &cd);
        let mut offset = [0; 6];
        let (mut phi, mut gamma, mut c) = (Vec::new(), Vec::new(), Vec::new());
        let mut at = 0;
        for ch in 0..6 {
            let f = if ch < 3 { &otolith } else { &canal };
            let (p, g) = f.held(h);
            offset[ch] = at;
            at += f.n;
            phi.push(p);
            gamma.push(g);
            c.push(f.c.clone());
        }
        Self {
            offset,
            phi,
            gamma,
            c,
        }
    }

    /// Advances the error state by one step with the channels' inputs `u` held.
    fn advance(&self, e: &mut [Real; ERROR_STATES], u: &[Real; 6]) {
        let old = *e;
        for ch in 0..6 {
            let (o, n) = (self.offset[ch], self.c[ch].len());
            for j in 0..n {
                let mut v = self.gamma[ch][j] * u[ch];
                for m in 0..n {
                    v += self.phi[ch][j][m] * old[o + m];
                }
                e[o + j] = v;
            }
        }
    }

    /// The perceived error of each channel at state `e`.
    fn output(&self, e: &[Real; ERROR_STATES]) -> [Real; 6] {
        std::array::from_fn(|ch| {
            let o = self.offset[ch];
            self.c[ch]
                .iter()
                .enumerate()
                .map(|(m, c)| c * e[o + m])
                .sum()
        })
    }
}

/// The platform's perception inputs (specific force off rest, angular velocity; the linear
/// model of the module docs) for a motion's position, rate and acceleration.
fn platform_signals(
    head: &[Real; 3],
    g: Real,
    p: &[Real; 7],
    v: &[Real; 7],
    a: &[Real; 7],
) -> [Real; 6] {
    let [hx, hy, hz] = *head;
    [
        a[0] + hz * a[4] - hy * a[5] - g * p[4],
        a[1] + hx * a[5] - hz * a[3] + g * p[3],
        a[2] + hy * a[3] - hx * a[4],
        v[3],
        v[4],
        v[5] + v[6],
    ]
}

/// The vehicle's perception inputs: specific force off rest (m/s²) and angular velocity
/// (rad/s).
fn vehicle_signals(specific_force: &[Real; 3], angular_velocity: &[Real; 3], g: Real) -> [Real; 6] {
    [
        specific_force[0],
        specific_force[1],
        specific_force[2] - g,
        angular_velocity[0],
        angular_velocity[1],
        angular_velocity[2],
    ]
}

/// A vehicle sample at time `t`, linear between samples and held at the ends (rest with
/// none).
fn sample_at(samples: &[Sample], t: Real) -> ([Real; 3], [Real; 3]) {
    let k = samples.partition_point(|s| s.0 <= t);
    match (k, samples.len()) {
        (_, 0) => ([0.0; 3], [0.0; 3]),
        (0, _) => (samples[0].1, samples[0].2),
        (k, n) if k >= n => (samples[n - 1].1, samples[n - 1].2),
        (k, _) => {
            let (a, b) = (samples[k - 1], samples[k]);
            let f = (t - a.0) / (b.0 - a.0);
            (
                std::array::from_fn(|i| a.1[i] + (b.1[i] - a.1[i]) * f),
                std::array::from_fn(|i| a.2[i] + (b.2[i] - a.2[i]) * f),
            )
        }
    }
}

/// A sparse matrix's entries in a fixed order, so that every solve has the same sparsity.
#[cfg(feature = "mpc")]
#[derive(Debug, Default, Clone)]
struct Triplets {
    rows: Vec<usize>,
    cols: Vec<usize>,
    values: Vec<Real>,
}

#[cfg(feature = "mpc")]
impl Triplets {
    fn push(&mut self, r: usize, c: usize, v: Real) {
        self.rows.push(r);
        self.cols.push(c);
        self.values.push(v);
    }
}

/// One step's value of a state: a variable of the QP, or a constant (the initial state).
#[cfg(feature = "mpc")]
#[derive(Debug, Clone, Copy)]
enum Term {
    Var(usize),
    Const(Real),
}

/// The predictive planner: the QP and its solver, kept between solves.
#[cfg(feature = "mpc")]
pub struct Planner {
    platform: Platform,
    config: PlannerConfig,
    dof: usize,
    /// The steps' lengths, s.
    lengths: Vec<Real>,
    /// The perception channels discretised at each step's length.
    channels: Vec<Channels>,
    range: [[Real; 2]; 6],
    solver: Option<clarabel::solver::DefaultSolver<Real>>,
    pattern: Option<(usize, usize)>,
}

#[cfg(feature = "mpc")]
impl std::fmt::Debug for Planner {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Planner")
            .field("config", &self.config)
            .field("steps", &self.lengths.len())
            .finish_non_exhaustive()
    }
}

/// A limited quantity's value and its `[lo, hi]` bounds.
type Limited = (Real, [Real; 2]);

/// A vehicle sample: time (s), specific force (m/s²), angular velocity (rad/s).
pub type Sample = (Real, [Real; 3], [Real; 3]);

/// The passed rotation predicted over a horizon: per boundary `[roll, pitch, roll rate, pitch
/// rate]`, per step the accelerations, per boundary the stray ([`Request::passed_spread`]).
type PassPrediction = (Vec<[Real; 4]>, Vec<[Real; 2]>, Vec<[Real; 2]>);

/// The rider's tilt at a pose (roll and pitch composed), rad.
fn tilt_of(pose: &[Real; 6]) -> Real {
    (pose[3].cos() * pose[4].cos()).clamp(-1.0, 1.0).acos()
}

/// What is left at `t` s after the plan's start (none before it) of a present motion that
/// dies away with time constant `tau`, s (`inf`: held): `e^(-t/τ)`.
fn left_of(tau: Real, t: Real) -> Real {
    if tau.is_finite() {
        (-t.max(0.0) / tau).exp()
    } else {
        1.0
    }
}

/// A plan's pose with the passed rotation (roll, pitch, rad: `passed[0..2]`) added.
fn with_passed(pose: &[Real; 6], passed: Option<&[Real; 4]>) -> [Real; 6] {
    let mut total = *pose;
    if let Some(o) = passed {
        total[3] += o[0];
        total[4] += o[1];
    }
    total
}

/// Travel margin kept inside each actuator's range by the linearised constraints, m.
const TRAVEL_MARGIN: Real = 2e-3;
/// Angle margin kept inside the leg tilt and cone limits, rad.
const ANGLE_MARGIN: Real = 0.01;
/// Shares of the actuators' rated speed and acceleration, and of the slew's limits, that
/// the plans use (the linearisation leaves out the Jacobian's rate of change).
const SPEED_SHARE: Real = 0.9;
const ACCELERATION_SHARE: Real = 0.8;
const SLEW_SHARE: Real = 0.95;
/// The QP's cost is solved scaled by this (its minimiser the same): the angular weights per
/// (rad/s)² put the Hessian's entries in the thousands, where the solver's feasibility
/// tolerance (of residuals relative to the data's norms, at least 1) took five more
/// interior-point iterations a solve (12 against 7 at the default horizon) for no change in
/// the perceived errors' third decimal on any built-in scenario.
const COST_SCALE: Real = 1e-2;

#[cfg(feature = "mpc")]
impl Planner {
    /// A planner for `platform`.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] for invalid `[mpc]` or `[perception]` parameters, or limits
    /// that are not positive.
    pub fn new(platform: Platform, config: PlannerConfig) -> Result<Self> {
        config.params.validate()?;
        config.perception.validate()?;
        let limits = config
            .actuators
            .iter()
            .chain(&config.slew)
            .chain(config.turntable.iter());
        if limits.flatten().any(|v| !(v.is_finite() && *v > 0.0))
            || !(config.tilt_max.is_finite() && config.tilt_max > 0.0)
        {
            return Err(Error::InvalidInput {
                what: "mpc limits".into(),
                reason: "every speed, acceleration and the tilt must be positive and finite".into(),
            });
        }
        let lengths = config.params.step_lengths();
        let channels = lengths
            .iter()
            .map(|h| Channels::new(&config.perception, *h))
            .collect();
        let range = platform.reading_ranges();
        Ok(Self {
            dof: if config.turntable.is_some() { 7 } else { 6 },
            platform,
            config,
            lengths,
            channels,
            range,
            solver: None,
            pattern: None,
        })
    }

    /// The configuration.
    #[must_use]
    pub fn config(&self) -> &PlannerConfig {
        &self.config
    }

    /// The number of prediction steps.
    #[must_use]
    pub fn steps(&self) -> usize {
        self.lengths.len()
    }

    /// The limited quantities at a pose: the six joints, then each leg's tilt and cone angle
    /// where limited, with their `[lo, hi]` bounds (margins inside). `None` when the IK has
    /// no value (a non-finite pose).
    fn limited(&self, pose: &[Real; 6]) -> Option<Vec<Limited>> {
        let pose = Pose::from_array(*pose);
        let q = crate::kinematics::joint_vector(&self.platform, &pose)
            .ok()?
            .to_array();
        let mut out: Vec<Limited> = (0..6)
            .map(|k| {
                let [lo, hi] = self.range[k];
                (q[k], [lo + TRAVEL_MARGIN, hi - TRAVEL_MARGIN])
            })
            .collect();
        let limits = self.platform.limits();
        if limits.leg_tilt_range.is_some() || limits.spherical_joint_cone.is_some() {
            let placement =
                crate::kinematics::Placement::from_pose(&pose, self.platform.home_height());
            let legs = crate::kinematics::legs_at(&self.platform, &placement);
            if let Some([lo, hi]) = limits.leg_tilt_range {
                for leg in &legs {
                    out.push((leg.tilt(), [lo + ANGLE_MARGIN, hi - ANGLE_MARGIN]));
                }
            }
            if let Some(cone) = limits.spherical_joint_cone {
                for leg in &legs {
                    out.push((leg.cone_angle(), [-1e3, cone - ANGLE_MARGIN]));
                }
            }
        }
        Some(out)
    }

    /// The limited quantities and their gradients by the pose's components (central
    /// differences of the exact IK).
    fn linearised(&self, pose: &[Real; 6]) -> Option<(Vec<Limited>, Vec<[Real; 6]>)> {
        let at = self.limited(pose)?;
        let mut gradient = vec![[0.0; 6]; at.len()];
        let eps = 1e-6;
        for j in 0..6 {
            let (mut up, mut down) = (*pose, *pose);
            up[j] += eps;
            down[j] -= eps;
            let (u, d) = (self.limited(&up)?, self.limited(&down)?);
            for m in 0..at.len() {
                gradient[m][j] = (u[m].0 - d[m].0) / (2.0 * eps);
            }
        }
        Some((at, gradient))
    }

    /// Whether a plan's pose is within the rider's tilt and the platform's pose there (the
    /// plan's with the passed rotation) reachable (every limit, exactly).
    fn acceptable(&self, plan: &[Real; 6], pose: &[Real; 6]) -> bool {
        tilt_of(plan) <= self.config.tilt_max + 1e-9
            && crate::kinematics::is_reachable(&self.platform, &Pose::from_array(*pose))
    }

    /// One solve: up to `[mpc] iterations` QPs, each linearised about the last plan, until
    /// every pose of the plan is reachable.
    pub fn solve(&mut self, request: &Request) -> Outcome {
        let start = std::time::Instant::now();
        let mut about = request.linearise_about.clone();
        let (mut linearisations, mut iterations) = (0, 0);
        let mut plan = None;
        for _ in 0..self.config.params.iterations {
            linearisations += 1;
            let Some((x, its)) = self.qp(request, &about) else {
                break;
            };
            iterations += its;
            let candidate = self.plan_of(request, &x);
            if candidate.position.iter().enumerate().all(|(k, p)| {
                let pose: [Real; 6] = std::array::from_fn(|i| p[i]);
                self.acceptable(&pose, &with_passed(&pose, request.passed.get(k)))
            }) {
                plan = Some(candidate);
                break;
            }
            about = candidate
                .position
                .iter()
                .map(|p| std::array::from_fn(|i| p[i]))
                .collect();
        }
        Outcome {
            plan,
            linearisations,
            iterations,
            seconds: start.elapsed().as_secs_f64(),
        }
    }

    /// The plan in the QP's solution.
    fn plan_of(&self, request: &Request, x: &[Real]) -> Plan {
        let (d, n) = (self.dof, self.lengths.len());
        let s = 3 * d + ERROR_STATES;
        let mut plan = Plan::at_rest(request.t0, &self.lengths, request.position);
        plan.rate[0] = request.rate;
        for k in 0..n {
            for i in 0..d {
                plan.acceleration[k][i] = x[k * s + i];
                plan.position[k + 1][i] = x[k * s + d + i];
                plan.rate[k + 1][i] = x[k * s + 2 * d + i];
            }
        }
        plan
    }

    /// Builds and solves one QP; its solution and interior-point iterations, or `None`.
    fn qp(&mut self, request: &Request, about: &[[Real; 6]]) -> Option<(Vec<Real>, u32)> {
        use clarabel::algebra::CscMatrix;
        use clarabel::solver::{
            DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
        };
        let (d, n) = (self.dof, self.lengths.len());
        let p = self.config.params;
        let lengths = &self.lengths;
        let g = self.config.gravity;
        let head = [
            self.config.perception.head.x,
            self.config.perception.head.y,
            self.config.perception.head.z,
        ];
        let s = 3 * d + ERROR_STATES;
        let vars = n * s;
        let acc = |k: usize, i: usize| k * s + i;
        let pos = |k: usize, i: usize| {
            if k == 0 {
                Term::Const(request.position[i])
            } else {
                Term::Var((k - 1) * s + d + i)
            }
        };
        let vel = |k: usize, i: usize| {
            if k == 0 {
                Term::Const(request.rate[i])
            } else {
                Term::Var((k - 1) * s + 2 * d + i)
            }
        };
        let err = |k: usize, j: usize| {
            if k == 0 {
                Term::Const(request.error[j])
            } else {
                Term::Var((k - 1) * s + 3 * d + j)
            }
        };
        // Cost: ½ xᵀ P x (upper triangle).
        let mut cost = Triplets::default();
        let weights: [Real; 6] = [
            p.specific_force_weight[0],
            p.specific_force_weight[1],
            p.specific_force_weight[2],
            p.angular_velocity_weight[0],
            p.angular_velocity_weight[1],
            p.angular_velocity_weight[2],
        ];
        for k in 0..n {
            // Each step's terms in proportion to its length (1 for equal steps).
            let share = lengths[k] / p.step;
            let ch = &self.channels[k];
            for i in 0..d {
                let wu = if i < 6 {
                    p.input_weight[i]
                } else {
                    p.input_weight[5]
                };
                cost.push(acc(k, i), acc(k, i), 2.0 * share * wu + 1e-9);
            }
            for i in 0..d {
                let wh = if i < 6 { p.home_weight[i] } else { 0.0 };
                cost.push(k * s + d + i, k * s + d + i, 2.0 * share * wh + 1e-9);
                cost.push(k * s + 2 * d + i, k * s + 2 * d + i, 1e-9);
            }
            for c in 0..6 {
                let (o, m) = (ch.offset[c], ch.c[c].len());
                for a in 0..m {
                    for b in a..m {
                        let v = 2.0 * share * weights[c] * ch.c[c][a] * ch.c[c][b]
                            + if a == b { 1e-9 } else { 0.0 };
                        let base = k * s + 3 * d + o;
                        cost.push(base + a, base + b, v);
                    }
                }
            }
        }
        // Constraints A x + s = b: equalities (the model) first, then inequalities A x ≤ b.
        let mut a = Triplets::default();
        let mut b: Vec<Real> = Vec::new();
        // A row: Σ coefficient · term = rhs, constants moved to the right.
        fn add_row(a: &mut Triplets, b: &mut Vec<Real>, terms: &[(Term, Real)], rhs: Real) {
            let row = b.len();
            let mut r = rhs;
            for (t, c) in terms {
                match t {
                    Term::Var(j) => a.push(row, *j, *c),
                    Term::Const(v) => r -= c * v,
                }
            }
            b.push(r);
        }
        for k in 0..n {
            let h = lengths[k];
            let ch = &self.channels[k];
            for i in 0..d {
                add_row(
                    &mut a,
                    &mut b,
                    &[
                        (pos(k + 1, i), 1.0),
                        (pos(k, i), -1.0),
                        (vel(k, i), -h),
                        (Term::Var(acc(k, i)), -0.5 * h * h),
                    ],
                    0.0,
                );
                add_row(
                    &mut a,
                    &mut b,
                    &[
                        (vel(k + 1, i), 1.0),
                        (vel(k, i), -1.0),
                        (Term::Var(acc(k, i)), -h),
                    ],
                    0.0,
                );
            }
            // The channels' inputs over the step (states averaged over it).
            let av = |i: usize| [(Term::Var(acc(k, i)), 1.0)];
            let mid_p = |i: usize, c: Real| [(pos(k, i), 0.5 * c), (pos(k + 1, i), 0.5 * c)];
            let mid_v = |i: usize, c: Real| [(vel(k, i), 0.5 * c), (vel(k + 1, i), 0.5 * c)];
            let [hx, hy, hz] = head;
            let mut inputs: Vec<Vec<(Term, Real)>> = vec![
                [
                    av(0)[0],
                    (Term::Var(acc(k, 4)), hz),
                    (Term::Var(acc(k, 5)), -hy),
                ]
                .into_iter()
                .chain(mid_p(4, -g))
                .collect(),
                [
                    av(1)[0],
                    (Term::Var(acc(k, 5)), hx),
                    (Term::Var(acc(k, 3)), -hz),
                ]
                .into_iter()
                .chain(mid_p(3, g))
                .collect(),
                vec![
                    av(2)[0],
                    (Term::Var(acc(k, 3)), hy),
                    (Term::Var(acc(k, 4)), -hx),
                ],
                mid_v(3, 1.0).to_vec(),
                mid_v(4, 1.0).to_vec(),
                mid_v(5, 1.0).to_vec(),
            ];
            if d == 7 {
                inputs[5].extend(mid_v(6, 1.0));
            }
            let reference = request.reference[k.min(request.reference.len() - 1)];
            for c in 0..6 {
                let (o, m) = (ch.offset[c], ch.c[c].len());
                for j in 0..m {
                    let mut terms = vec![(err(k + 1, o + j), 1.0)];
                    for q in 0..m {
                        terms.push((err(k, o + q), -ch.phi[c][j][q]));
                    }
                    for (t, coefficient) in &inputs[c] {
                        terms.push((*t, -ch.gamma[c][j] * coefficient));
                    }
                    add_row(&mut a, &mut b, &terms, -ch.gamma[c][j] * reference[c]);
                }
            }
        }
        // The plan ends at rest (the turntable may keep turning).
        for i in 0..6 {
            add_row(&mut a, &mut b, &[(vel(n, i), 1.0)], 0.0);
        }
        let equalities = b.len();
        let cfg = self.config;
        let both =
            |a: &mut Triplets, b: &mut Vec<Real>, terms: &[(Term, Real)], lo: Real, hi: Real| {
                add_row(a, b, terms, hi);
                let negated: Vec<(Term, Real)> = terms.iter().map(|(t, c)| (*t, -c)).collect();
                add_row(a, b, &negated, -lo);
            };
        // Within ±limit of what the passed rotation takes (`shift`), widened to take in rest.
        let shifted = |a: &mut Triplets,
                       b: &mut Vec<Real>,
                       terms: &[(Term, Real)],
                       limit: Real,
                       shift: Real| {
            both(
                a,
                b,
                terms,
                (-limit - shift).min(0.0),
                (limit - shift).max(0.0),
            );
        };
        let tilt_face = cfg.tilt_max * (std::f64::consts::PI / 8.0).cos();
        // The share of the slew's (or the turntable's) speed (0) or acceleration (1) limit
        // a plan may use on pose component `i`.
        let slew = |i: usize, which: usize| {
            let limit = if i < 6 {
                cfg.slew[i][which]
            } else {
                cfg.turntable.map_or(1.0, |t| t[which])
            };
            limit * SLEW_SHARE
        };
        for k in 0..=n {
            // Linearised about the platform's pose: the plan's and the passed rotation.
            let centre = about[k.min(about.len() - 1)];
            let passed = request.passed.get(k).copied().unwrap_or([0.0; 4]);
            let (values, gradient) = self.linearised(&with_passed(&centre, Some(&passed)))?;
            if k >= 1 {
                // Limits at the pose, linearised: g(p̄) + G (p − p̄) within [lo, hi].
                // The passed rotation's stray between boundaries kept off too (where the two
                // bounds leave room for it).
                let spread = request.passed_spread.get(k).copied().unwrap_or([0.0; 2]);
                for (m, (value, [lo, hi])) in values.iter().enumerate() {
                    let gp: Real = (0..6).map(|j| gradient[m][j] * centre[j]).sum();
                    let terms: Vec<(Term, Real)> =
                        (0..6).map(|j| (pos(k, j), gradient[m][j])).collect();
                    let stray =
                        (gradient[m][3] * spread[0]).abs() + (gradient[m][4] * spread[1]).abs();
                    let stray = stray.min(0.5 * (hi - lo).max(0.0));
                    both(
                        &mut a,
                        &mut b,
                        &terms,
                        lo + stray - value + gp,
                        hi - stray - value + gp,
                    );
                }
                // Actuator speeds, the passed rotation's rate's share taken off (the interval
                // widened to take in rest, so that it stays feasible).
                for m in 0..6 {
                    let terms: Vec<(Term, Real)> =
                        (0..6).map(|j| (vel(k, j), gradient[m][j])).collect();
                    let v = cfg.actuators[m][0] * SPEED_SHARE;
                    let shift = gradient[m][3] * passed[2] + gradient[m][4] * passed[3];
                    shifted(&mut a, &mut b, &terms, v, shift);
                }
                // The slew's speeds, and the turntable's; roll's and pitch's also within the
                // tilt rate of the vehicle's own rate over the step that ends here (widened to
                // take in rest, so that the bounds always hold together).
                let vehicle = request.reference[(k - 1).min(request.reference.len() - 1)];
                for i in 0..d {
                    let v = slew(i, 0);
                    let (tilt, pass) = if matches!(i, 3 | 4) {
                        (p.tilt_rate_max[i - 3], passed[i - 1])
                    } else {
                        (None, 0.0)
                    };
                    let [lo, hi] = tilt.map_or([-v - pass, v - pass], |tilt| {
                        let own = vehicle[i];
                        [
                            (own - tilt).min(0.0).max(-v - pass),
                            (own + tilt).max(0.0).min(v - pass),
                        ]
                    });
                    both(
                        &mut a,
                        &mut b,
                        &[(vel(k, i), 1.0)],
                        lo.min(0.0),
                        hi.max(0.0),
                    );
                }
                // The rider's tilt: an octagon inscribed in the circle of tilt_max.
                for face in 0..8 {
                    let angle = face as Real * std::f64::consts::FRAC_PI_4;
                    add_row(
                        &mut a,
                        &mut b,
                        &[(pos(k, 3), angle.cos()), (pos(k, 4), angle.sin())],
                        tilt_face,
                    );
                }
            }
            if k < n {
                // Actuator accelerations (the Jacobian's rate left out: a share of the rating),
                // the passed rotation's share taken off as for the speeds.
                let pass = request
                    .passed_acceleration
                    .get(k)
                    .copied()
                    .unwrap_or([0.0; 2]);
                for m in 0..6 {
                    let terms: Vec<(Term, Real)> = (0..6)
                        .map(|j| (Term::Var(acc(k, j)), gradient[m][j]))
                        .collect();
                    let v = cfg.actuators[m][1] * ACCELERATION_SHARE;
                    let shift = gradient[m][3] * pass[0] + gradient[m][4] * pass[1];
                    shifted(&mut a, &mut b, &terms, v, shift);
                }
                for i in 0..d {
                    let v = slew(i, 1);
                    let shift = if matches!(i, 3 | 4) { pass[i - 3] } else { 0.0 };
                    shifted(&mut a, &mut b, &[(Term::Var(acc(k, i)), 1.0)], v, shift);
                }
            }
        }
        let rows = b.len();
        cost.values.iter_mut().for_each(|v| *v *= COST_SCALE);
        let pmat = CscMatrix::new_from_triplets(vars, vars, cost.rows, cost.cols, cost.values);
        let amat = CscMatrix::new_from_triplets(rows, vars, a.rows, a.cols, a.values);
        let q = vec![0.0; vars];
        let pattern = (amat.nnz(), rows);
        let reuse = self.pattern == Some(pattern) && self.solver.is_some();
        if reuse {
            let solver = self.solver.as_mut()?;
            if solver.update_A(&amat).is_err() || solver.update_b(&b).is_err() {
                self.solver = None;
            }
        }
        if !reuse || self.solver.is_none() {
            let settings = DefaultSettingsBuilder::default()
                .verbose(false)
                .presolve_enable(false)
                .input_sparse_dropzeros(false)
                .max_iter(60)
                .tol_gap_abs(1e-4)
                .tol_gap_rel(1e-4)
                .tol_feas(1e-6)
                .iterative_refinement_enable(false)
                .build()
                .ok()?;
            let cones = [
                SupportedConeT::ZeroConeT(equalities),
                SupportedConeT::NonnegativeConeT(rows - equalities),
            ];
            self.solver = DefaultSolver::new(&pmat, &q, &amat, &b, &cones, settings).ok();
            self.pattern = Some(pattern);
        }
        let solver = self.solver.as_mut()?;
        solver.solve();
        let sol = &solver.solution;
        match sol.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved
                if sol.x.iter().all(|v| v.is_finite()) =>
            {
                Some((sol.x.clone(), sol.iterations))
            }
            _ => None,
        }
    }
}

/// Where the solves run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Solving {
    /// On the caller's thread, at the simulated times (offline: reproducible).
    Inline,
    /// On a thread of their own (live: the tick never waits).
    Thread,
}

/// The predictive cueing's selection in the set-point generator's options
/// ([`crate::drive::DriveOptions::mpc`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MpcOptions {
    /// The `[mpc]` table.
    pub params: MpcParams,
    /// The rider's perception and head (`[perception]`).
    pub perception: PerceptionParams,
    /// Where the solves run.
    pub solving: Solving,
}

/// The statistics of a predictive cueing run.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MpcStats {
    /// Solves asked for.
    pub requested: u64,
    /// Each finished solve's wall time, s.
    pub seconds: Vec<Real>,
    /// Interior-point iterations over all solves.
    pub iterations: u64,
    /// QP solves (linearisations) over all solves.
    pub linearisations: u64,
    /// Solves not back when the next was due.
    pub late: u64,
    /// Solves that gave no acceptable plan.
    pub failed: u64,
    /// The time (driver clock, s) it fell back to the washout, if it did.
    pub fell_back_at: Option<Real>,
}

impl MpcStats {
    /// The `q` quantile of the solve times (`0 ≤ q ≤ 1`, nearest rank), s; 0 with none.
    #[must_use]
    pub fn quantile(&self, q: Real) -> Real {
        if self.seconds.is_empty() {
            return 0.0;
        }
        let mut sorted = self.seconds.clone();
        sorted.sort_by(Real::total_cmp);
        let k = ((q * sorted.len() as Real).ceil() as usize).clamp(1, sorted.len()) - 1;
        sorted[k]
    }
}

/// How far inside the rider's largest tilt the plan and the passed rotation stay at the tick,
/// rad (the set-point generator's slew may carry a pose a little beyond its command).
const PASS_TILT_MARGIN: Real = 0.1 * std::f64::consts::PI / 180.0;

/// The share of the slew's roll and pitch acceleration the passed rotation may use: the
/// plans use the rest, and the slew follows the two together without lagging (a lagging
/// slew catches up faster than its command and runs past it).
const PASS_ACCELERATION_SHARE: Real = 0.5;

/// The step of a passed rotation's prediction over a solve's horizon, s: the tick's own 1 ms
/// would cost the loop's thread about a third of a millisecond a solve with a recorded
/// future.
const PASS_PREDICTION_STEP: Real = 0.005;

/// The corner of the first-order low-pass that smooths the vehicle's rates before they are
/// passed (the packets' steps at 60 a second taken out), Hz.
pub const PASS_SMOOTHING_HZ: Real = 8.0;

/// The vehicle's roll and pitch rates passed beside the plan ([`MpcParams::rotation_pass_hz`]):
/// smoothed (first order, [`PASS_SMOOTHING_HZ`]), through a first-order high-pass at the
/// corner, integrated into an angle that leaks back to level at the same corner (so that a
/// held rate or a held angle is not passed for ever) and is held within half the rider's
/// largest tilt.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Pass {
    smooth: [Real; 2],
    low: [Real; 2],
    /// The passed roll and pitch, rad.
    angle: [Real; 2],
    /// Their rates, rad/s.
    rate: [Real; 2],
    /// Their accelerations, rad/s².
    acceleration: [Real; 2],
}

/// A [`Pass`]'s gains for one tick: the smoothing's, the high-pass's and the leak's.
#[derive(Debug, Clone, Copy, PartialEq)]
struct PassGains {
    smooth: Real,
    high: Real,
    dt: Real,
    limit: Real,
    /// The largest change of the passed rates, rad/s².
    acceleration_max: Real,
}

impl PassGains {
    fn new(corner_hz: Real, dt: Real, tilt_max: Real, acceleration_max: Real) -> Self {
        let tau = std::f64::consts::TAU;
        Self {
            smooth: 1.0 - (-dt * tau * PASS_SMOOTHING_HZ).exp(),
            high: 1.0 - (-dt * tau * corner_hz).exp(),
            dt,
            limit: 0.5 * tilt_max,
            acceleration_max,
        }
    }
}

impl Pass {
    /// One tick with the vehicle's roll and pitch rates `w` (rad/s).
    fn step(&mut self, w: [Real; 2], k: &PassGains) {
        for i in 0..2 {
            self.smooth[i] += k.smooth * (w[i] - self.smooth[i]);
            self.low[i] += k.high * (self.smooth[i] - self.low[i]);
            let high = self.smooth[i] - self.low[i];
            let free = (self.angle[i] + high * k.dt) * (1.0 - k.high);
            let step = k.acceleration_max * k.dt;
            let rate =
                ((free - self.angle[i]) / k.dt).clamp(self.rate[i] - step, self.rate[i] + step);
            let angle = (self.angle[i] + rate * k.dt).clamp(-k.limit, k.limit);
            let rate = (angle - self.angle[i]) / k.dt;
            self.acceleration[i] = (rate - self.rate[i]) / k.dt;
            self.rate[i] = rate;
            self.angle[i] = angle;
        }
    }

    /// Adds `share` of it to a pose's roll (3) and pitch (4): positions, rates and
    /// accelerations.
    fn add_to(&self, p: &mut [Real; 7], v: &mut [Real; 7], a: &mut [Real; 7], share: Real) {
        for i in 0..2 {
            p[3 + i] += share * self.angle[i];
            v[3 + i] += share * self.rate[i];
            a[3 + i] += share * self.acceleration[i];
        }
    }
}

#[cfg(feature = "mpc")]
enum Worker {
    Inline(Box<Planner>),
    Thread {
        requests: std::sync::mpsc::SyncSender<Request>,
        outcomes: std::sync::mpsc::Receiver<Outcome>,
    },
}

/// The predictive cueing as the set-point generator runs it, tick by tick: see the module
/// docs.
#[cfg(feature = "mpc")]
pub struct MpcCueing {
    worker: Worker,
    params: MpcParams,
    /// The prediction steps' boundaries from a plan's start, s.
    boundaries: Vec<Real>,
    head: [Real; 3],
    gravity: Real,
    turntable: bool,
    washout: Washout,
    tick_channels: Channels,
    ahead_channels: Channels,
    error: [Real; ERROR_STATES],
    /// The plan the tick follows.
    plan: Option<Plan>,
    /// A finished plan that starts later than now: followed from its `t0` on.
    next_plan: Option<Plan>,
    next_request: Real,
    pending: bool,
    bad_in_a_row: u32,
    fallen_back: bool,
    preview: Option<Vec<Sample>>,
    stats: MpcStats,
    /// The vehicle's rotation passed beside the plan, and its gains per tick (none when
    /// `rotation_pass_hz` is 0).
    pass: Pass,
    pass_gains: Option<PassGains>,
    tilt_max: Real,
    /// The passed rotation's largest acceleration, rad/s²: [`PASS_ACCELERATION_SHARE`] of
    /// the slew's smaller roll and pitch acceleration limit.
    pass_acceleration: Real,
    platform: Platform,
}

#[cfg(feature = "mpc")]
impl std::fmt::Debug for MpcCueing {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MpcCueing")
            .field("params", &self.params)
            .field("stats", &self.stats)
            .finish_non_exhaustive()
    }
}

#[cfg(feature = "mpc")]
impl MpcCueing {
    /// The predictive cueing of `platform` at tick period `period` (s), with the washout's
    /// parameters for the fallback. With [`Solving::Thread`] the solver's thread starts here
    /// and takes the scheduling and CPU affinity of the calling thread: create it before
    /// raising the loop's priority or pinning it (as `trislide drive` creates its `Driver`),
    /// so that a solve never holds the loop's core at the loop's priority.
    ///
    /// # Errors
    /// For invalid parameters (see [`Planner::new`], [`Washout::new`]), or a thread that
    /// cannot be started.
    pub fn new(
        platform: &Platform,
        config: PlannerConfig,
        cueing: CueingParams,
        period: Real,
        solving: Solving,
    ) -> Result<Self> {
        let turntable = config.turntable.is_some();
        let washout = Washout::new(cueing, period, turntable)?;
        let planner = Planner::new(platform.clone(), config)?;
        let params = config.params;
        let pass_acceleration = PASS_ACCELERATION_SHARE * config.slew[3][1].min(config.slew[4][1]);
        let pass_gains = (params.rotation_pass_hz > 0.0).then(|| {
            PassGains::new(
                params.rotation_pass_hz,
                period,
                config.tilt_max,
                pass_acceleration,
            )
        });
        let worker = match solving {
            Solving::Inline => Worker::Inline(Box::new(planner)),
            Solving::Thread => {
                let (requests, inbox) = std::sync::mpsc::sync_channel::<Request>(1);
                let (outbox, outcomes) = std::sync::mpsc::sync_channel::<Outcome>(2);
                let mut planner = planner;
                std::thread::Builder::new()
                    .name("mpc".into())
                    .spawn(move || {
                        while let Ok(request) = inbox.recv() {
                            if outbox.send(planner.solve(&request)).is_err() {
                                break;
                            }
                        }
                    })
                    .map_err(|e| Error::InvalidInput {
                        what: "mpc".into(),
                        reason: format!("cannot start the solver's thread: {e}"),
                    })?;
                Worker::Thread { requests, outcomes }
            }
        };
        let head = [
            config.perception.head.x,
            config.perception.head.y,
            config.perception.head.z,
        ];
        Ok(Self {
            worker,
            params,
            boundaries: boundaries(&params.step_lengths()),
            head,
            gravity: config.gravity,
            turntable,
            washout,
            tick_channels: Channels::new(&config.perception, period),
            ahead_channels: Channels::new(&config.perception, 1.0 / params.rate),
            error: [0.0; ERROR_STATES],
            plan: None,
            next_plan: None,
            next_request: 0.0,
            pending: false,
            bad_in_a_row: 0,
            fallen_back: false,
            preview: None,
            // An hour of solve times, so that the loop does not grow the list for as long.
            stats: MpcStats {
                seconds: Vec::with_capacity((params.rate * 3600.0) as usize),
                ..MpcStats::default()
            },
            pass: Pass::default(),
            pass_gains,
            tilt_max: config.tilt_max,
            pass_acceleration,
            platform: platform.clone(),
        })
    }

    /// Use the recorded future as the reference over the horizon: vehicle samples `(t,
    /// specific force m/s², angular velocity rad/s)` on the driver's clock.
    pub fn set_preview(&mut self, samples: Vec<Sample>) {
        self.preview = Some(samples);
    }

    /// The statistics so far.
    #[must_use]
    pub fn stats(&self) -> &MpcStats {
        &self.stats
    }

    /// Back to rest at home (on engaging): no plan, the filters at rest, the washout reset.
    pub fn reset(&mut self, now: Real) {
        self.washout.reset();
        self.error = [0.0; ERROR_STATES];
        self.plan = None;
        self.next_plan = None;
        self.next_request = now;
        self.bad_in_a_row = 0;
        self.fallen_back = false;
        self.pass = Pass::default();
    }

    /// The passed rotation predicted at `t0` plus each step boundary, from its state now
    /// (`now`): the vehicle's rates `w` held until `t0` and then as the reference has them
    /// (held, or dying away by `reference_decay`; or the recorded future's), in steps of
    /// [`PASS_PREDICTION_STEP`].
    /// Per boundary `[roll, pitch, roll rate, pitch rate]`, and per step the accelerations.
    fn predicted_pass(&self, now: Real, t0: Real, w: [Real; 2]) -> PassPrediction {
        if self.pass_gains.is_none() {
            return (Vec::new(), Vec::new(), Vec::new());
        }
        let gains_over = |h: Real| {
            PassGains::new(
                self.params.rotation_pass_hz,
                h,
                self.tilt_max,
                self.pass_acceleration,
            )
        };
        let full = gains_over(PASS_PREDICTION_STEP);
        let mut pass = self.pass;
        let mut t = now;
        let mut at = Vec::with_capacity(self.boundaries.len());
        // Each step's smallest and largest roll and pitch.
        let mut ranges: Vec<[[Real; 2]; 2]> = Vec::with_capacity(self.boundaries.len());
        for b in &self.boundaries {
            let mut range = [[pass.angle[0]; 2], [pass.angle[1]; 2]];
            // Steps of PASS_PREDICTION_STEP, the last one shorter to end at the boundary.
            while t0 + b - t > 1e-9 {
                let h = (t0 + b - t).min(PASS_PREDICTION_STEP);
                let gains = if h < PASS_PREDICTION_STEP - 1e-12 {
                    gains_over(h)
                } else {
                    full
                };
                t += h;
                let rates = match &self.preview {
                    Some(samples) => {
                        let (_, ws) = sample_at(samples, t);
                        [ws[0], ws[1]]
                    }
                    // As the reference has them: held, or dying away from the plan's start.
                    None => std::array::from_fn(|i| {
                        w[i] * left_of(self.params.reference_decay[3 + i], t - t0)
                    }),
                };
                pass.step(rates, &gains);
                if t >= t0 {
                    for i in 0..2 {
                        range[i][0] = range[i][0].min(pass.angle[i]);
                        range[i][1] = range[i][1].max(pass.angle[i]);
                    }
                }
            }
            at.push([pass.angle[0], pass.angle[1], pass.rate[0], pass.rate[1]]);
            ranges.push(range);
        }
        // `ranges[k]`: the step ending at boundary k (k ≥ 1).
        let spread = (0..at.len())
            .map(|k| {
                std::array::from_fn(|i| {
                    let o = at[k][i];
                    let stray = |r: &[[Real; 2]; 2]| (r[i][1] - o).max(o - r[i][0]);
                    let before = if k >= 1 { stray(&ranges[k]) } else { 0.0 };
                    let after = ranges.get(k + 1).map_or(0.0, stray);
                    before.max(after)
                })
            })
            .collect();
        let accelerations = at
            .windows(2)
            .zip(self.boundaries.windows(2))
            .map(|(o, b)| {
                let h = b[1] - b[0];
                [(o[1][2] - o[0][2]) / h, (o[1][3] - o[0][3]) / h]
            })
            .collect();
        (at, accelerations, spread)
    }

    fn reference(&self, t0: Real, f: &[Real; 3], w: &[Real; 3]) -> Vec<[Real; 6]> {
        let n = self.boundaries.len() - 1;
        match &self.preview {
            Some(samples) => (0..n)
                .map(|k| {
                    let mid = 0.5 * (self.boundaries[k] + self.boundaries[k + 1]);
                    let (fs, ws) = sample_at(samples, t0 + mid);
                    vehicle_signals(&fs, &ws, self.gravity)
                })
                .collect(),
            None => {
                let held = vehicle_signals(f, w, self.gravity);
                (0..n)
                    .map(|k| {
                        let mid = 0.5 * (self.boundaries[k] + self.boundaries[k + 1]);
                        std::array::from_fn(|c| {
                            held[c] * left_of(self.params.reference_decay[c], mid)
                        })
                    })
                    .collect()
            }
        }
    }

    fn take(&mut self, outcome: Outcome, now: Real) {
        self.pending = false;
        self.stats.seconds.push(outcome.seconds);
        self.stats.iterations += u64::from(outcome.iterations);
        self.stats.linearisations += u64::from(outcome.linearisations);
        match outcome.plan {
            // Followed from its own start: until then the plan it was predicted from.
            Some(plan) => {
                self.next_plan = Some(plan);
                self.bad_in_a_row = 0;
            }
            None => {
                self.stats.failed += 1;
                self.bad(now);
            }
        }
    }

    /// The finished plan becomes the one followed once its start time has come. It starts
    /// from the state the plan it replaces predicted at that time, so the pose and rates
    /// continue there; a plan that came late starts where it finds the tick.
    fn follow_next_plan_from(&mut self, now: Real) {
        if self.next_plan.as_ref().is_some_and(|p| now + 1e-9 >= p.t0) {
            self.plan = self.next_plan.take();
        }
    }

    fn bad(&mut self, now: Real) {
        self.bad_in_a_row += 1;
        if self.bad_in_a_row >= FALLBACK_SOLVES && !self.fallen_back {
            self.fallen_back = true;
            self.stats.fell_back_at = Some(now);
        }
    }

    /// One tick at `now` (s): the vehicle's specific force (m/s²) and angular velocity
    /// (rad/s) in, the platform's cue out (the plan's pose and rates, or the washout's once
    /// fallen back).
    pub fn step(
        &mut self,
        now: Real,
        specific_force: [Real; 3],
        angular_velocity: [Real; 3],
    ) -> Cue {
        let washout = self.washout.step(specific_force, angular_velocity);
        let (f, w) =
            crate::drive::cueing::finite_or_rest(specific_force, angular_velocity, self.gravity);
        if let Some(gains) = &self.pass_gains {
            self.pass.step([w[0], w[1]], gains);
        }
        // Finished solves.
        if let Worker::Thread { outcomes, .. } = &self.worker {
            let mut got = Vec::new();
            while let Ok(o) = outcomes.try_recv() {
                got.push(o);
            }
            for o in got {
                self.take(o, now);
            }
        }
        self.follow_next_plan_from(now);
        // A solve due: for a plan that starts one solve period from now.
        if !self.fallen_back && now + 1e-12 >= self.next_request {
            let ahead = 1.0 / self.params.rate;
            if self.pending {
                self.stats.late += 1;
                self.bad(now);
            } else {
                let t0 = now + ahead;
                // The newest plan: the one followed at t0.
                let newest = self.next_plan.as_ref().or(self.plan.as_ref());
                let (position, rate, acceleration) =
                    newest.map_or(([0.0; 7], [0.0; 7], [0.0; 7]), |p| p.at(t0));
                let mut error = self.error;
                // Over the solve period ahead, the plan's motion and the rotation passed now.
                let (mut p, mut v, mut a) = (position, rate, acceleration);
                self.pass.add_to(&mut p, &mut v, &mut a, 1.0);
                let u_p = platform_signals(&self.head, self.gravity, &p, &v, &a);
                let u_v = vehicle_signals(&f, &w, self.gravity);
                let u: [Real; 6] = std::array::from_fn(|c| u_p[c] - u_v[c]);
                self.ahead_channels.advance(&mut error, &u);
                let linearise_about = self
                    .boundaries
                    .iter()
                    .map(|b| {
                        let p = newest.map_or([0.0; 7], |p| p.at(t0 + b).0);
                        std::array::from_fn(|i| p[i])
                    })
                    .collect();
                let (passed, passed_acceleration, passed_spread) =
                    self.predicted_pass(now, t0, [w[0], w[1]]);
                let mut reference = self.reference(t0, &f, &w);
                // What the passed rotation makes the rider feel is not the plan's to give.
                for (k, r) in reference.iter_mut().enumerate() {
                    if let (Some(o), Some(o1), Some(acc)) =
                        (passed.get(k), passed.get(k + 1), passed_acceleration.get(k))
                    {
                        // Over the step: the mean of its ends, its acceleration.
                        let over = Pass {
                            angle: [0.5 * (o[0] + o1[0]), 0.5 * (o[1] + o1[1])],
                            rate: [0.5 * (o[2] + o1[2]), 0.5 * (o[3] + o1[3])],
                            acceleration: *acc,
                            ..Pass::default()
                        };
                        let (mut p, mut v, mut a) = ([0.0; 7], [0.0; 7], [0.0; 7]);
                        over.add_to(&mut p, &mut v, &mut a, 1.0);
                        let felt = platform_signals(&self.head, self.gravity, &p, &v, &a);
                        for c in 0..6 {
                            r[c] -= felt[c];
                        }
                    }
                }
                let request = Request {
                    t0,
                    position,
                    rate,
                    error,
                    reference,
                    linearise_about,
                    passed,
                    passed_acceleration,
                    passed_spread,
                };
                self.stats.requested += 1;
                match &mut self.worker {
                    Worker::Inline(planner) => {
                        let outcome = planner.solve(&request);
                        self.pending = true;
                        self.take(outcome, now);
                        self.follow_next_plan_from(now);
                    }
                    Worker::Thread { requests, .. } => {
                        if requests.try_send(request).is_ok() {
                            self.pending = true;
                        } else {
                            self.stats.late += 1;
                            self.bad(now);
                        }
                    }
                }
            }
            self.next_request += ahead;
            if self.next_request <= now {
                self.next_request = now + ahead;
            }
        }
        if self.plan.as_ref().is_some_and(|p| now > p.end()) && !self.fallen_back {
            self.fallen_back = true;
            self.stats.fell_back_at = Some(now);
        }
        if self.fallen_back {
            return washout;
        }
        let (mut p, mut v, mut a) = self
            .plan
            .as_ref()
            .map_or(([0.0; 7], [0.0; 7], [0.0; 7]), |plan| plan.at(now));
        if self.pass_gains.is_some() {
            // The passed rotation, as much of it as keeps the pose reachable and the rider
            // within the largest tilt (the plan knew it only as predicted), the tilt's
            // distance to stop at the slew's acceleration included: the set-point generator
            // follows the command's rates, and a tilt held at once from a fast outward rate
            // would run on past the limit.
            let plan_pose: [Real; 6] = std::array::from_fn(|i| p[i]);
            let fits = |share: Real| {
                let [roll, pitch] = self.pass.angle.map(|a| share * a);
                let q = with_passed(&plan_pose, Some(&[roll, pitch, 0.0, 0.0]));
                let radius = q[3].hypot(q[4]);
                let outward = if radius > 0.0 {
                    ((v[3] + share * self.pass.rate[0]) * q[3]
                        + (v[4] + share * self.pass.rate[1]) * q[4])
                        / radius
                } else {
                    0.0
                };
                let stopping = outward.max(0.0).powi(2) / (2.0 * self.pass_acceleration);
                tilt_of(&q) + stopping <= self.tilt_max - PASS_TILT_MARGIN
                    && crate::kinematics::is_reachable(&self.platform, &Pose::from_array(q))
            };
            let share = if fits(1.0) {
                1.0
            } else {
                let (mut lo, mut hi) = (0.0, 1.0);
                for _ in 0..12 {
                    let mid = 0.5 * (lo + hi);
                    if fits(mid) {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                lo
            };
            self.pass.add_to(&mut p, &mut v, &mut a, share);
        }
        // The perceived error's state, advanced over the tick.
        let u_p = platform_signals(&self.head, self.gravity, &p, &v, &a);
        let u_v = vehicle_signals(&f, &w, self.gravity);
        let u: [Real; 6] = std::array::from_fn(|c| u_p[c] - u_v[c]);
        self.tick_channels.advance(&mut self.error, &u);
        Cue {
            pose: Pose::new(p[0], p[1], p[2], p[3], p[4], p[5]),
            rates: [v[0], v[1], v[2], v[3], v[4], v[5]],
            turntable: if self.turntable {
                [p[6], v[6]]
            } else {
                [0.0; 2]
            },
        }
    }

    /// The model's perceived error per channel now (fx, fy, fz m/s², wx, wy, wz rad/s): the
    /// prediction model's own view, for diagnostics.
    #[must_use]
    pub fn predicted_error(&self) -> [Real; 6] {
        self.tick_channels.output(&self.error)
    }

    /// Whether it has fallen back to the washout.
    #[must_use]
    pub fn fallen_back(&self) -> bool {
        self.fallen_back
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The passed angle of a vehicle angle `amplitude · sin(2π f t)`, ticked at 1 kHz: its
    /// largest value over the last period of `seconds`.
    fn passed_amplitude(corner_hz: Real, f: Real, amplitude: Real, seconds: Real) -> Real {
        let dt = 1e-3;
        let gains = PassGains::new(corner_hz, dt, 1.0, Real::INFINITY);
        let mut pass = Pass::default();
        let w = std::f64::consts::TAU * f;
        let mut peak: Real = 0.0;
        for k in 0..(seconds / dt) as usize {
            let t = k as Real * dt;
            pass.step([amplitude * w * (w * t).cos(), 0.0], &gains);
            if t > seconds - 1.0 / f {
                peak = peak.max(pass.angle[0].abs());
            }
        }
        peak
    }

    #[test]
    fn the_passed_rotation_is_the_smoothed_double_high_pass_of_the_vehicles_angle() {
        // angle / vehicle angle = ωs / (s + ωs) · s² / (s + ωc)² (the smoothing, the rate's
        // high-pass, the angle's leak), in magnitude at s = iω.
        let closed = |corner: Real, f: Real| {
            let (w, ws, wc) = (
                std::f64::consts::TAU * f,
                std::f64::consts::TAU * PASS_SMOOTHING_HZ,
                std::f64::consts::TAU * corner,
            );
            ws / (w * w + ws * ws).sqrt() * (w * w) / (w * w + wc * wc)
        };
        let amplitude = 2f64.to_radians();
        for (corner, f) in [(0.5, 2.0), (0.5, 0.5), (0.5, 1.0), (1.0, 3.0), (0.25, 0.1)] {
            let got = passed_amplitude(corner, f, amplitude, 40.0) / amplitude;
            let want = closed(corner, f);
            assert!(
                (got - want).abs() < 0.01 * want.max(0.05),
                "corner {corner} Hz, {f} Hz: {got} against {want}"
            );
        }
        // At 2 Hz the rough road's rotation is passed nearly whole; slow tilts are not.
        assert!(closed(0.5, 2.0) > 0.9 && closed(0.5, 0.1) < 0.04);
    }

    #[test]
    fn a_held_rate_is_passed_for_a_moment_within_half_the_tilt_and_then_leaks_away() {
        let dt = 1e-3;
        let tilt_max = 15f64.to_radians();
        let gains = PassGains::new(0.5, dt, tilt_max, Real::INFINITY);
        let mut pass = Pass::default();
        let mut peak: Real = 0.0;
        // 80 °/s of roll for 3 s (a vehicle rolling over), then none: the double high-pass
        // of the angle's ramp, w t e^(-ωc t), would peak at w / (e ωc) = 9.4°, held at 7.5°.
        for k in 0..8000 {
            let w = if k < 3000 { 80f64.to_radians() } else { 0.0 };
            pass.step([w, -w], &gains);
            peak = peak.max(pass.angle[0].abs());
            assert!(pass.angle.iter().all(|a| a.abs() <= 0.5 * tilt_max + 1e-12));
        }
        assert!(peak > 0.499 * tilt_max, "{}", peak.to_degrees());
        assert!(
            pass.angle.iter().all(|a| a.abs() < 0.01f64.to_radians()),
            "{pass:?}"
        );
        assert!(
            pass.rate.iter().all(|r| r.abs() < 0.01f64.to_radians()),
            "{pass:?}"
        );
    }

    #[test]
    fn a_passed_rate_changes_at_most_at_its_acceleration() {
        let dt = 1e-3;
        let a_max = 12.5;
        let free = PassGains::new(0.5, dt, 15f64.to_radians(), Real::INFINITY);
        let gains = PassGains::new(0.5, dt, 15f64.to_radians(), a_max);
        let (mut limited, mut unlimited) = (Pass::default(), Pass::default());
        let mut fastest: Real = 0.0;
        // A rally stage's roll rate jumping by 60 °/s between two packets and back.
        for k in 0..8000 {
            let w = if (100..300).contains(&k) {
                60f64.to_radians()
            } else {
                0.0
            };
            limited.step([w, -w], &gains);
            unlimited.step([w, -w], &free);
            assert!(
                limited.acceleration.iter().all(|a| a.abs() <= a_max + 1e-9),
                "{limited:?}"
            );
            fastest = fastest.max(unlimited.acceleration[0].abs());
        }
        // Without the bound the same jump would change the rate faster.
        assert!(fastest > 2.0 * a_max, "{fastest}");
        // And the limited one still passes the rotation, and leaks back to level.
        assert!(limited.angle[0].abs() < 0.05f64.to_radians(), "{limited:?}");
    }
}
