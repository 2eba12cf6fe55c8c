//! Forward dynamics: the platform's motion under actuator efforts, integrated in
//! time, open loop or under a joint-space controller tracking a motion.
//!
//! The efforts are affine in the platform's acceleration at a given pose and twist:
//! `τ(ν̇) = τ₀ + A ν̇` with `A = J⁻ᵀ M` (the mass matrix seen through the Jacobian). Both
//! come from the inverse dynamics: `τ₀` at `ν̇ = 0` (gravity, velocity terms and friction),
//! and the six columns of `A` from unit accelerations. Given efforts `τ`, the acceleration
//! is `ν̇ = A⁻¹ (τ - τ₀)`.
//!
//! **Integrator**: the classical fourth-order Runge-Kutta method on the state
//! `(T, R, v, ω)` (`Ṫ = v`, `Ṙ = [ω]× R`, `(v̇, ω̇) = ν̇`), with `R` re-orthonormalised
//! (polar decomposition by the SVD) after each step; a fixed step, 1 ms by default. Its
//! global error falls as `h⁴`.
//!
//! On a turning base (`_on_turntable`; the turntable's motion prescribed as a function of
//! time, [`TurntableProfile`]) the same holds with the inverse dynamics on the turntable: the
//! pose and the twist stay in `{B}`.

use crate::dynamics::{
    DynamicModel, InverseDynamics, MotionState, TurntableMotion, inverse_dynamics,
    inverse_dynamics_on_turntable,
};
use crate::error::{Error, Result};
use crate::geometry::Platform;
use crate::kinematics::Placement;
use crate::kinematics::jacobian::Twist;
use crate::math::{Matrix3, Matrix6, Real, Vector3, Vector6};
use crate::pose::{JointVector, Pose};

/// The platform's mechanical state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct State {
    /// Where the platform is.
    pub placement: Placement,
    /// Its twist `(v, ω)` in `{B}`.
    pub twist: Twist,
}

impl State {
    /// At rest at a pose.
    #[must_use]
    pub fn at_rest(platform: &Platform, pose: &Pose) -> Self {
        Self {
            placement: Placement::from_pose(pose, platform.home_height()),
            twist: Twist {
                linear: Vector3::zeros(),
                angular: Vector3::zeros(),
            },
        }
    }

    /// The home-relative pose.
    #[must_use]
    pub fn pose(&self, platform: &Platform) -> Pose {
        self.placement.to_pose(platform.home_height())
    }

    fn motion(&self, platform: &Platform, acceleration: &Vector6) -> MotionState {
        MotionState {
            pose: self.pose(platform),
            twist: self.twist,
            acceleration: Twist {
                linear: Vector3::new(acceleration[0], acceleration[1], acceleration[2]),
                angular: Vector3::new(acceleration[3], acceleration[4], acceleration[5]),
            },
        }
    }
}

/// A turntable's prescribed motion: its rate and acceleration at a time.
pub type TurntableProfile<'a> = dyn Fn(Real) -> TurntableMotion + Sync + 'a;

/// `τ₀` and `A` of the module docs at a state, and the inverse dynamics at `ν̇ = 0` (for the
/// joint values and rates).
///
/// # Errors
/// As [`inverse_dynamics`].
pub fn effort_map(
    platform: &Platform,
    model: &DynamicModel,
    state: &State,
) -> Result<(Vector6, Matrix6, InverseDynamics)> {
    effort_map_on_turntable(platform, model, state, &TurntableMotion::default())
}

/// [`effort_map`] on a base turning as `spin` says.
///
/// # Errors
/// As [`inverse_dynamics_on_turntable`].
pub fn effort_map_on_turntable(
    platform: &Platform,
    model: &DynamicModel,
    state: &State,
    spin: &TurntableMotion,
) -> Result<(Vector6, Matrix6, InverseDynamics)> {
    let base = inverse_dynamics_on_turntable(
        platform,
        model,
        &state.motion(platform, &Vector6::zeros()),
        spin,
    )?;
    let tau0 = Vector6::from(base.efforts());
    let mut a = Matrix6::zeros();
    for k in 0..6 {
        let mut unit = Vector6::zeros();
        unit[k] = 1.0;
        let id =
            inverse_dynamics_on_turntable(platform, model, &state.motion(platform, &unit), spin)?;
        let column = Vector6::from(id.efforts()) - tau0;
        a.set_column(k, &column);
    }
    Ok((tau0, a, base))
}

/// The platform's acceleration `(a, α)` (m/s², rad/s², `{B}`) under actuator efforts
/// `(F_slide_1..3, F_leg_1..3)` (N).
///
/// # Errors
/// As [`inverse_dynamics`]; [`Error::Singular`] where the efforts do not determine the
/// acceleration.
pub fn forward_dynamics(
    platform: &Platform,
    model: &DynamicModel,
    state: &State,
    efforts: &[Real; 6],
) -> Result<Vector6> {
    forward_dynamics_on_turntable(platform, model, state, efforts, &TurntableMotion::default())
}

/// [`forward_dynamics`] on a base turning as `spin` says.
///
/// # Errors
/// As [`forward_dynamics`].
pub fn forward_dynamics_on_turntable(
    platform: &Platform,
    model: &DynamicModel,
    state: &State,
    efforts: &[Real; 6],
    spin: &TurntableMotion,
) -> Result<Vector6> {
    let (tau0, a, _) = effort_map_on_turntable(platform, model, state, spin)?;
    a.lu()
        .solve(&(Vector6::from(*efforts) - tau0))
        .filter(|x| x.iter().all(|v| v.is_finite()))
        .ok_or(Error::Singular {
            condition: Real::INFINITY,
        })
}

/// What drives the actuators during a simulation.
pub trait Controller {
    /// The efforts (N) at time `t` (s) and state.
    ///
    /// # Errors
    /// When they cannot be computed (the state is singular, say).
    fn efforts(&mut self, t: Real, state: &State) -> Result<[Real; 6]>;
}

/// Efforts given as a function of time alone (open loop).
pub struct OpenLoop<F: FnMut(Real) -> [Real; 6]>(pub F);

impl<F: FnMut(Real) -> [Real; 6]> Controller for OpenLoop<F> {
    fn efforts(&mut self, t: Real, _state: &State) -> Result<[Real; 6]> {
        Ok((self.0)(t))
    }
}

/// A reference for the joint-space controllers: the desired pose, twist and acceleration at
/// a time.
pub type Reference<'a> = dyn FnMut(Real) -> MotionState + 'a;

/// Joint-space PD with gravity compensation: `τ = G(q) + K_p (q_d - q) + K_d (q̇_d - q̇)`, with
/// `G` the static efforts at the current pose (from the inverse dynamics at rest).
pub struct Pd<'a> {
    /// The machine.
    pub platform: &'a Platform,
    /// Its dynamics.
    pub model: &'a DynamicModel,
    /// Stiffness, N/m.
    pub kp: Real,
    /// Damping, N·s/m.
    pub kd: Real,
    /// The motion to track.
    pub reference: Box<Reference<'a>>,
}

/// Joint-space computed torque: the inverse dynamics at the current state with the commanded
/// joint acceleration `q̈_d + K_d (q̇_d - q̇) + K_p (q_d - q)`, so that each joint's error
/// obeys `ë + K_d ė + K_p e = 0` (`K_p = ω_n²`, `K_d = 2 ζ ω_n`).
pub struct ComputedTorque<'a> {
    /// The machine.
    pub platform: &'a Platform,
    /// Its dynamics.
    pub model: &'a DynamicModel,
    /// Stiffness, 1/s².
    pub kp: Real,
    /// Damping, 1/s.
    pub kd: Real,
    /// The motion to track.
    pub reference: Box<Reference<'a>>,
    /// The turntable's motion, when the base turns (its model then includes it).
    pub turntable: Option<&'a TurntableProfile<'a>>,
}

fn desired_joints(
    platform: &Platform,
    model: &DynamicModel,
    desired: &MotionState,
) -> Result<InverseDynamics> {
    inverse_dynamics(platform, model, desired)
}

impl Controller for Pd<'_> {
    fn efforts(&mut self, t: Real, state: &State) -> Result<[Real; 6]> {
        let desired = desired_joints(self.platform, self.model, &(self.reference)(t))?;
        let at_rest = State {
            placement: state.placement,
            twist: Twist {
                linear: Vector3::zeros(),
                angular: Vector3::zeros(),
            },
        };
        let gravity = inverse_dynamics(
            self.platform,
            &DynamicModel {
                friction: Default::default(),
                ..*self.model
            },
            &at_rest.motion(self.platform, &Vector6::zeros()),
        )?;
        let actual = inverse_dynamics(
            self.platform,
            self.model,
            &state.motion(self.platform, &Vector6::zeros()),
        )?;
        let (q, qd) = (actual.joints.to_array(), actual.rates.to_array());
        let (q_ref, qd_ref) = (desired.joints.to_array(), desired.rates.to_array());
        let g = gravity.efforts();
        Ok(std::array::from_fn(|k| {
            g[k] + self.kp * (q_ref[k] - q[k]) + self.kd * (qd_ref[k] - qd[k])
        }))
    }
}

impl Controller for ComputedTorque<'_> {
    fn efforts(&mut self, t: Real, state: &State) -> Result<[Real; 6]> {
        let spin = self
            .turntable
            .map_or_else(TurntableMotion::default, |f| f(t));
        let desired = desired_joints(self.platform, self.model, &(self.reference)(t))?;
        let (tau0, a, actual) = effort_map_on_turntable(self.platform, self.model, state, &spin)?;
        let (q, qd) = (actual.joints.to_vector(), actual.rates.to_vector());
        let command = desired.accelerations.to_vector()
            + (desired.rates.to_vector() - qd) * self.kd
            + (desired.joints.to_vector() - q) * self.kp;
        // q̈ = J ν̇ + (q̈ at ν̇ = 0): solve for the platform acceleration that gives it.
        let j = crate::kinematics::jacobian::jacobian(self.platform, &state.pose(self.platform))?;
        let bias = actual.accelerations.to_vector();
        let nu_dot = j.lu().solve(&(command - bias)).ok_or(Error::Singular {
            condition: Real::INFINITY,
        })?;
        let tau = tau0 + a * nu_dot;
        Ok(std::array::from_fn(|k| tau[k]))
    }
}

/// One integrated sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimulatedSample {
    /// Time, s.
    pub t: Real,
    /// The state.
    pub state: State,
    /// The pose.
    pub pose: Pose,
    /// The joint vector.
    pub joints: JointVector,
    /// The efforts applied at the start of the step (N).
    pub efforts: [Real; 6],
}

fn orthonormalise(r: &Matrix3) -> Matrix3 {
    let svd = r.svd(true, true);
    match (svd.u, svd.v_t) {
        (Some(u), Some(v_t)) => u * v_t,
        _ => *r,
    }
}

fn derivative(
    platform: &Platform,
    model: &DynamicModel,
    controller: &mut dyn Controller,
    t: Real,
    state: &State,
    spin: &TurntableProfile,
) -> Result<(State, [Real; 6])> {
    let efforts = controller.efforts(t, state)?;
    let accel = forward_dynamics_on_turntable(platform, model, state, &efforts, &spin(t))?;
    Ok((
        State {
            placement: Placement {
                origin: state.twist.linear,
                rotation: state.twist.angular.cross_matrix() * state.placement.rotation,
            },
            twist: Twist {
                linear: Vector3::new(accel[0], accel[1], accel[2]),
                angular: Vector3::new(accel[3], accel[4], accel[5]),
            },
        },
        efforts,
    ))
}

fn advance(state: &State, rate: &State, h: Real) -> State {
    State {
        placement: Placement {
            origin: state.placement.origin + rate.placement.origin * h,
            rotation: state.placement.rotation + rate.placement.rotation * h,
        },
        twist: Twist {
            linear: state.twist.linear + rate.twist.linear * h,
            angular: state.twist.angular + rate.twist.angular * h,
        },
    }
}

/// Integrates from `start` for `duration` seconds with step `step` (RK4; see the module
/// docs), calling `controller` four times a step. Returns the samples at every step,
/// the first being the start.
///
/// # Errors
/// [`Error::InvalidInput`] for a non-positive step or duration, or over 10 million steps;
/// any error of the dynamics or the controller, naming the time it happened.
pub fn simulate(
    platform: &Platform,
    model: &DynamicModel,
    controller: &mut dyn Controller,
    start: State,
    duration: Real,
    step: Real,
) -> Result<Vec<SimulatedSample>> {
    simulate_on_turntable(platform, model, controller, start, duration, step, &|_| {
        TurntableMotion::default()
    })
}

/// [`simulate`] on a base turning as `spin` says (prescribed).
///
/// # Errors
/// As [`simulate`].
pub fn simulate_on_turntable(
    platform: &Platform,
    model: &DynamicModel,
    controller: &mut dyn Controller,
    start: State,
    duration: Real,
    step: Real,
    spin: &TurntableProfile,
) -> Result<Vec<SimulatedSample>> {
    if !(step.is_finite() && step > 0.0 && duration.is_finite() && duration >= 0.0) {
        return Err(Error::InvalidInput {
            what: "simulation".into(),
            reason: "the step must be positive and the duration zero or more".into(),
        });
    }
    let steps = (duration / step + 1e-9).floor() as usize;
    if steps > 10_000_000 {
        return Err(Error::InvalidInput {
            what: "simulation".into(),
            reason: format!("{steps} steps is too many (at most 10 million): use a larger step"),
        });
    }
    let mut out = Vec::with_capacity(steps + 1);
    let mut state = start;
    let at = |e: Error, t: Real| Error::InvalidInput {
        what: format!("simulation at t = {t:.6} s"),
        reason: e.to_string(),
    };
    for k in 0..=steps {
        let t = k as Real * step;
        let (k1, efforts) =
            derivative(platform, model, controller, t, &state, spin).map_err(|e| at(e, t))?;
        let pose = state.pose(platform);
        out.push(SimulatedSample {
            t,
            state,
            pose,
            joints: crate::kinematics::joint_vector(platform, &pose)?,
            efforts,
        });
        if k == steps {
            break;
        }
        let h = step;
        let (k2, _) = derivative(
            platform,
            model,
            controller,
            t + h / 2.0,
            &advance(&state, &k1, h / 2.0),
            spin,
        )
        .map_err(|e| at(e, t + h / 2.0))?;
        let (k3, _) = derivative(
            platform,
            model,
            controller,
            t + h / 2.0,
            &advance(&state, &k2, h / 2.0),
            spin,
        )
        .map_err(|e| at(e, t + h / 2.0))?;
        let (k4, _) = derivative(
            platform,
            model,
            controller,
            t + h,
            &advance(&state, &k3, h),
            spin,
        )
        .map_err(|e| at(e, t + h))?;
        let combine = |f: &dyn Fn(&State) -> Vector3| {
            (f(&k1) + f(&k2) * 2.0 + f(&k3) * 2.0 + f(&k4)) * (h / 6.0)
        };
        let rotation_rate = (k1.placement.rotation
            + k2.placement.rotation * 2.0
            + k3.placement.rotation * 2.0
            + k4.placement.rotation)
            * (h / 6.0);
        state = State {
            placement: Placement {
                origin: state.placement.origin + combine(&|s| s.placement.origin),
                rotation: orthonormalise(&(state.placement.rotation + rotation_rate)),
            },
            twist: Twist {
                linear: state.twist.linear + combine(&|s| s.twist.linear),
                angular: state.twist.angular + combine(&|s| s.twist.angular),
            },
        };
    }
    Ok(out)
}
