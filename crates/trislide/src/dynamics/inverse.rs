//! Inverse dynamics (SPEC.md "Dynamics"; paper Section IV, eqs. 24-45): the efforts of the
//! three linear motors and the three leg motors, and the joint reactions, for a motion of the
//! platform; two independent formulations that must agree; the mechanism's energy.
//!
//! Bodies (all SI, frames as in SPEC.md):
//! - the **platform**: mass `m_p`, centre of mass `c_p` in `{P}`, inertia `I_p` about it in
//!   `{P}`;
//! - **carriage** `i`: mass `m_c`, translating along `u_i`;
//! - **leg housing** `i`: mass `m_h`, turning about `u_i` through `b_i` by the tilt `θ_i`,
//!   centre of mass at `b_i + c_h w_i`, principal inertia `(axial, transverse)` about it;
//! - **leg rod** `i`: mass `m_r`, turning with the housing and sliding along `w_i`, centre of
//!   mass at `P_i - c_r w_i`, principal inertia likewise.
//!
//! Efforts: `F_slide_i` along `u_i` on carriage `i`, `F_leg_i` along `w_i` on rod `i` (positive
//! pushing the platform away from the base), each plus its friction (viscous `c q̇` and
//! Coulomb `F_c sign q̇`, smoothed below [`COULOMB_SMOOTHING_SPEED`](super::model::COULOMB_SMOOTHING_SPEED), which the actuator must
//! overcome).
//!
//! [`inverse_dynamics`] is the Newton-Euler route of the paper, generalised to these bodies:
//! the moment balance of each leg about its revolute axis (eq. 30) fixes the spherical joint
//! force's component along the leg's tilt direction `t_i = u_i × w_i` (eq. 36); the platform's
//! six equations (eqs. 40-42, the matrix `D` of eq. 43) fix the other two components of the
//! three joint forces; projecting the carriage's and the rod's equations on their actuator
//! axes gives the efforts (eqs. 44-45). [`inverse_dynamics_virtual_work`] is independent: it
//! never forms a reaction force, but equates the virtual power of the actuators,
//! `τ · J δν`, to that of every body's inertia and weight for the six unit twists `δν`, with
//! each body's velocity map written on its own and its accelerations obtained by forward-mode
//! automatic differentiation (dual numbers) of that map along the motion.
//!
//! A turntable may carry the whole mechanism about the z axis of `{B}` through its origin
//! ([`TurntableMotion`]; the `_on_turntable` forms): the pose and the twist stay in `{B}`, and
//! both formulations take each body's acceleration as seen from the ground, `a + 2Ω × v + Ω̇
//! × r + Ω × (Ω × r)`, and its angular velocity `ω + Ω`, acceleration `α + Ω̇ + Ω × ω`. The
//! torque about the axis the mechanism needs is the rate of change of its angular momentum
//! about the axis (Newton-Euler) or the virtual power of a unit turn of the whole mechanism
//! (virtual power).

use super::model::{DynamicModel, MassProperties};
use super::state::{MotionState, TurntableMotion, leg_motions};
use crate::error::{Error, Result};
use crate::geometry::Platform;
use crate::math::{Matrix3, Matrix6, Real, Vector3, Vector6};
use crate::pose::JointVector;

/// The actuator efforts and joint reactions of a motion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InverseDynamics {
    /// Joint positions `q` (m).
    pub joints: JointVector,
    /// Joint rates `q̇` (m/s).
    pub rates: JointVector,
    /// Joint accelerations `q̈` (m/s²).
    pub accelerations: JointVector,
    /// Linear motor forces `F_slide_i` along `u_i`, N (friction included).
    pub slide: [Real; 3],
    /// Leg forces `F_leg_i` along `w_i`, N (friction included).
    pub leg: [Real; 3],
    /// Force of leg `i` on the platform at the spherical joint, N, `{B}`.
    pub spherical: [Vector3; 3],
    /// Force of carriage `i` on its leg at the revolute joint, N, `{B}`.
    pub revolute_force: [Vector3; 3],
    /// Moment of carriage `i` on its leg about `b_i`, N·m, `{B}` (normal to `u_i`: the joint
    /// carries no moment about its axis).
    pub revolute_moment: [Vector3; 3],
    /// The torque about the vertical axis through the origin of `{B}` that the base must give
    /// the mechanism, N·m: the rate of change of its bodies' angular momentum about that axis
    /// seen from the ground (a turntable's drive gives this plus its own `I Ω̇`).
    pub turntable: Real,
}

impl InverseDynamics {
    /// The efforts as one vector `(F_slide_1..3, F_leg_1..3)`, N.
    #[must_use]
    pub fn efforts(&self) -> [Real; 6] {
        [
            self.slide[0],
            self.slide[1],
            self.slide[2],
            self.leg[0],
            self.leg[1],
            self.leg[2],
        ]
    }

    /// Total actuator power `Σ F q̇`, W.
    #[must_use]
    pub fn power(&self) -> Real {
        let q = self.rates.to_array();
        self.efforts().iter().zip(q).map(|(f, r)| f * r).sum()
    }
}

fn gravity_vector(mass: &MassProperties) -> Vector3 {
    Vector3::new(0.0, 0.0, -mass.gravity)
}

/// Inverse dynamics by Newton-Euler (see the module docs; paper eqs. 24-45 generalised), on a
/// base that does not turn.
///
/// # Errors
/// [`Error::InvalidInput`] for a non-finite state; [`Error::Singular`] at a parallel
/// singularity (the platform equations of eq. 43 cannot be solved) or a zero-length leg.
pub fn inverse_dynamics(
    platform: &Platform,
    model: &DynamicModel,
    state: &MotionState,
) -> Result<InverseDynamics> {
    inverse_dynamics_on_turntable(platform, model, state, &TurntableMotion::default())
}

/// The inertial ("seen from the ground") acceleration of a point at `r` moving at `v` with
/// acceleration `a` relative to a base turning about its z axis: `a + 2Ω × v + Ω̇ × r + Ω × (Ω
/// × r)` (all in `{B}`).
fn inertial(a: &Vector3, v: &Vector3, r: &Vector3, spin: &TurntableMotion) -> Vector3 {
    let (omega, omega_rate) = (Vector3::z() * spin.rate, Vector3::z() * spin.acceleration);
    a + 2.0 * omega.cross(v) + omega_rate.cross(r) + omega.cross(&omega.cross(r))
}

/// A rigid body's `I α + ω × I ω` with its inertial angular velocity `ω_rel + Ω` and
/// acceleration `α_rel + Ω̇ + Ω × ω_rel` (in `{B}`).
fn euler_torque(
    inertia: &Matrix3,
    omega: &Vector3,
    alpha: &Vector3,
    spin: &TurntableMotion,
) -> Vector3 {
    let turn = Vector3::z() * spin.rate;
    let w = omega + turn;
    let a = alpha + Vector3::z() * spin.acceleration + turn.cross(omega);
    inertia * a + w.cross(&(inertia * w))
}

/// Inverse dynamics by Newton-Euler on a base carried by a turntable that turns at `spin`
/// about the z axis of `{B}` through its origin (the pose and the twist stay in `{B}`):
/// every body's inertial acceleration gains its Coriolis, Euler and centripetal terms, its
/// angular velocity the turntable's, and [`InverseDynamics::turntable`] is the torque about
/// the axis the mechanism needs. With `spin` zero this is [`inverse_dynamics`].
///
/// # Errors
/// As [`inverse_dynamics`].
pub fn inverse_dynamics_on_turntable(
    platform: &Platform,
    model: &DynamicModel,
    state: &MotionState,
    spin: &TurntableMotion,
) -> Result<InverseDynamics> {
    if !(spin.rate.is_finite() && spin.acceleration.is_finite()) {
        return Err(Error::InvalidInput {
            what: "turntable motion".into(),
            reason: "its rate and acceleration must be finite".into(),
        });
    }
    let legs = leg_motions(platform, state)?;
    let m = &model.mass;
    let g = gravity_vector(m);
    let rotation = state.pose.rotation();
    let origin = state.pose.origin(platform.home_height());
    let com = origin + rotation * m.platform_com;
    let (omega, alpha) = (state.twist.angular, state.acceleration.angular);
    let inertia = rotation * m.platform_inertia * rotation.transpose();
    // Platform centre-of-mass acceleration: a + α × r + ω × (ω × r), r = R c_p; then as seen
    // from the ground.
    let r = com - origin;
    let com_velocity = state.twist.linear + omega.cross(&r);
    let com_accel = inertial(
        &(state.acceleration.linear + alpha.cross(&r) + omega.cross(&omega.cross(&r))),
        &com_velocity,
        &com,
        spin,
    );
    let platform_torque = euler_torque(&inertia, &omega, &alpha, spin);
    let leg_inertia = |w: &Vector3, [axial, transverse]: [Real; 2]| {
        Matrix3::identity() * transverse + w * w.transpose() * (axial - transverse)
    };
    // The turntable's torque: the rate of change of every body's angular momentum about the
    // vertical axis, seen from the ground (gravity has no moment about it).
    let mut turntable = (com.cross(&(com_accel * m.platform_mass)) + platform_torque).z;

    // Each leg (housing + rod): bodies at distances c from b along w, their accelerations as
    // seen from the ground, and each one's I α + ω × I ω.
    let mut tangential = [0.0; 3];
    let mut body_accel = [[Vector3::zeros(); 3]; 3];
    let mut body_torque = [[Vector3::zeros(); 2]; 3];
    for (i, leg) in legs.iter().enumerate() {
        let [_, d_rate, d_accel] = leg.slide;
        let [l, l_rate, l_accel] = leg.length;
        let [tilt_rate, tilt_accel] = leg.tilt_rate;
        let (u, w, t) = (leg.u, leg.w, leg.t);
        let s = l - m.rod_com;
        let carriage = inertial(&(u * d_accel), &(u * d_rate), &leg.b, spin);
        let housing = inertial(
            &(u * d_accel + (t * tilt_accel - w * (tilt_rate * tilt_rate)) * m.housing_com),
            &(u * d_rate + t * (tilt_rate * m.housing_com)),
            &(leg.b + w * m.housing_com),
            spin,
        );
        let rod = inertial(
            &(u * d_accel
                + w * l_accel
                + t * (2.0 * l_rate * tilt_rate)
                + (t * tilt_accel - w * (tilt_rate * tilt_rate)) * s),
            &(u * d_rate + w * l_rate + t * (tilt_rate * s)),
            &(leg.b + w * s),
            spin,
        );
        body_accel[i] = [carriage, housing, rod];
        let (leg_omega, leg_alpha) = (u * tilt_rate, u * tilt_accel);
        body_torque[i] = [
            euler_torque(
                &leg_inertia(&w, m.housing_inertia),
                &leg_omega,
                &leg_alpha,
                spin,
            ),
            euler_torque(
                &leg_inertia(&w, m.rod_inertia),
                &leg_omega,
                &leg_alpha,
                spin,
            ),
        ];
        // Moment about the revolute axis u through b (eq. 30): the joint carries none.
        // u · [l w × (−F_p) + Σ c w × m g] = u · Σ [I α + ω × I ω + c w × m a].
        let bodies = [
            (m.housing_mass, m.housing_com, housing, body_torque[i][0]),
            (m.rod_mass, s, rod, body_torque[i][1]),
        ];
        let mut moment = 0.0;
        for (mass, c, accel, rotational) in bodies {
            let arm = w * c;
            moment += u.dot(&rotational) + u.dot(&arm.cross(&(accel * mass)))
                - u.dot(&arm.cross(&(g * mass)));
            turntable += ((leg.b + arm).cross(&(accel * mass)) + rotational).z;
        }
        turntable += leg.b.cross(&(carriage * m.carriage_mass)).z;
        // u · (l w × (−F)) = −l t · F.
        tangential[i] = -moment / l;
    }

    // The platform (eqs. 40-43): F_p,i = f_t t + α_i u + β_i w; six equations in (α_i, β_i).
    let mut matrix = Matrix6::zeros();
    let mut force = (com_accel - g) * m.platform_mass;
    let mut torque = platform_torque;
    for (i, leg) in legs.iter().enumerate() {
        let lever = leg.joint - com;
        let known = leg.t * tangential[i];
        force -= known;
        torque -= lever.cross(&known);
        for (k, axis) in [leg.u, leg.w].into_iter().enumerate() {
            let moment = lever.cross(&axis);
            let column = 2 * i + k;
            for row in 0..3 {
                matrix[(row, column)] = axis[row];
                matrix[(row + 3, column)] = moment[row];
            }
        }
    }
    let rhs = Vector6::new(force.x, force.y, force.z, torque.x, torque.y, torque.z);
    let lu = matrix.lu();
    let solution = lu.solve(&rhs).filter(|x| x.iter().all(|v| v.is_finite()));
    let Some(x) = solution else {
        return Err(Error::Singular {
            condition: Real::INFINITY,
        });
    };

    let mut result = InverseDynamics {
        joints: JointVector::from_array([0.0; 6]),
        rates: JointVector::from_array([0.0; 6]),
        accelerations: JointVector::from_array([0.0; 6]),
        slide: [0.0; 3],
        leg: [0.0; 3],
        spherical: [Vector3::zeros(); 3],
        revolute_force: [Vector3::zeros(); 3],
        revolute_moment: [Vector3::zeros(); 3],
        turntable,
    };
    let (mut q, mut q_rate, mut q_accel) = ([0.0; 6], [0.0; 6], [0.0; 6]);
    for (i, leg) in legs.iter().enumerate() {
        let (along_u, along_w) = (x[2 * i], x[2 * i + 1]);
        let spherical = leg.t * tangential[i] + leg.u * along_u + leg.w * along_w;
        let [carriage, housing, rod] = body_accel[i];
        let [d, d_rate, d_accel] = leg.slide;
        let [l, l_rate, l_accel] = leg.length;
        // Carriage and leg along u (eq. 44): F_slide = Σ m (a − g)·u + F_p·u over the
        // carriage, the housing and the rod.
        let slide = [
            (m.carriage_mass, carriage),
            (m.housing_mass, housing),
            (m.rod_mass, rod),
        ]
        .iter()
        .map(|(mass, a)| mass * (a - g).dot(&leg.u))
        .sum::<Real>()
            + along_u;
        // Rod along w (eq. 45): F_leg = m_r (a_r − g)·w + F_p·w.
        let leg_force = m.rod_mass * (rod - g).dot(&leg.w) + along_w;
        result.slide[i] = slide + model.friction.slide.force(d_rate);
        result.leg[i] = leg_force + model.friction.leg.force(l_rate);
        result.spherical[i] = spherical;
        // The leg assembly's Newton and Euler equations give the revolute joint's reaction.
        let masses = [m.housing_mass, m.rod_mass];
        let reaction =
            (housing * masses[0] + rod * masses[1]) - g * (masses[0] + masses[1]) + spherical;
        let arms = [leg.w * m.housing_com, leg.w * (l - m.rod_com)];
        let mut moment = body_torque[i][0] + body_torque[i][1] - (leg.w * l).cross(&(-spherical));
        for k in 0..2 {
            let accel = if k == 0 { housing } else { rod };
            moment += arms[k].cross(&(accel * masses[k])) - arms[k].cross(&(g * masses[k]));
        }
        result.revolute_force[i] = reaction;
        result.revolute_moment[i] = moment;
        q[i] = d;
        q[3 + i] = l;
        q_rate[i] = d_rate;
        q_rate[3 + i] = l_rate;
        q_accel[i] = d_accel;
        q_accel[3 + i] = l_accel;
    }
    result.joints = JointVector::from_array(q);
    result.rates = JointVector::from_array(q_rate);
    result.accelerations = JointVector::from_array(q_accel);
    Ok(result)
}

// ---------------------------------------------------------------------------------------
// The second formulation: virtual power, with accelerations by dual numbers.

/// A dual number `v + d ε` (`ε² = 0`): its `d` part carries a time derivative through the
/// velocity maps below.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Dual {
    v: Real,
    d: Real,
}

impl Dual {
    fn new(v: Real, d: Real) -> Self {
        Self { v, d }
    }
    fn constant(v: Real) -> Self {
        Self { v, d: 0.0 }
    }
    fn sqrt(self) -> Self {
        let r = self.v.sqrt();
        Self::new(r, self.d / (2.0 * r))
    }
}

impl std::ops::Add for Dual {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        Self::new(self.v + o.v, self.d + o.d)
    }
}
impl std::ops::Sub for Dual {
    type Output = Self;
    fn sub(self, o: Self) -> Self {
        Self::new(self.v - o.v, self.d - o.d)
    }
}
impl std::ops::Mul for Dual {
    type Output = Self;
    fn mul(self, o: Self) -> Self {
        Self::new(self.v * o.v, self.v * o.d + self.d * o.v)
    }
}
impl std::ops::Div for Dual {
    type Output = Self;
    fn div(self, o: Self) -> Self {
        Self::new(self.v / o.v, (self.d * o.v - self.v * o.d) / (o.v * o.v))
    }
}

type D3 = [Dual; 3];

fn d3(v: &Vector3, d: &Vector3) -> D3 {
    [
        Dual::new(v.x, d.x),
        Dual::new(v.y, d.y),
        Dual::new(v.z, d.z),
    ]
}
fn d3c(v: &Vector3) -> D3 {
    d3(v, &Vector3::zeros())
}
fn add(a: D3, b: D3) -> D3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
fn sub(a: D3, b: D3) -> D3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn scale(a: D3, k: Dual) -> D3 {
    [a[0] * k, a[1] * k, a[2] * k]
}
fn dot(a: D3, b: D3) -> Dual {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn cross(a: D3, b: D3) -> D3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn value(a: D3) -> Vector3 {
    Vector3::new(a[0].v, a[1].v, a[2].v)
}
fn derivative(a: D3) -> Vector3 {
    Vector3::new(a[0].d, a[1].d, a[2].d)
}

/// Velocities of every body for a platform twist: the velocity map whose derivative along the
/// motion gives the accelerations. Positions enter as `(value, rate)` duals, the twist as
/// `(value, derivative)` duals. Returns per leg `(ḋ, l̇, v_carriage, v_housing, v_rod,
/// ω_leg)` and the platform's `(v_com, ω)`.
struct BodyVelocities {
    joint_rates: [Dual; 6],
    carriage: [D3; 3],
    housing: [D3; 3],
    rod: [D3; 3],
    leg_omega: [D3; 3],
    /// Unit leg axis per leg (real part), for the inertia tensors.
    axes: [Vector3; 3],
    /// Where each carriage, housing and rod centre of mass is (real part), per leg.
    centres: [[Vector3; 3]; 3],
    platform: D3,
    platform_omega: D3,
    /// Where the platform's centre of mass is (real part).
    platform_centre: Vector3,
}

fn body_velocities(
    platform: &Platform,
    mass: &MassProperties,
    origin: D3,
    rotation: &[D3; 3],
    linear: D3,
    angular: D3,
) -> BodyVelocities {
    // rotation[c] is column c of R (as duals).
    let rotate = |p: &Vector3| -> D3 {
        add(
            add(
                scale(rotation[0], Dual::constant(p.x)),
                scale(rotation[1], Dual::constant(p.y)),
            ),
            scale(rotation[2], Dual::constant(p.z)),
        )
    };
    let mut out = BodyVelocities {
        joint_rates: [Dual::constant(0.0); 6],
        carriage: [[Dual::constant(0.0); 3]; 3],
        housing: [[Dual::constant(0.0); 3]; 3],
        rod: [[Dual::constant(0.0); 3]; 3],
        leg_omega: [[Dual::constant(0.0); 3]; 3],
        axes: [Vector3::zeros(); 3],
        centres: [[Vector3::zeros(); 3]; 3],
        platform: [Dual::constant(0.0); 3],
        platform_omega: angular,
        platform_centre: Vector3::zeros(),
    };
    for (i, s) in platform.slideways().iter().enumerate() {
        let u = d3c(&s.direction);
        let arm = rotate(&platform.platform_joints()[i]);
        let joint = add(origin, arm);
        let joint_velocity = add(linear, cross(angular, arm));
        let along = dot(sub(joint, d3c(&s.start)), u);
        let b = add(d3c(&s.start), scale(u, along));
        let leg = sub(joint, b);
        let length = dot(leg, leg).sqrt();
        let w = scale(leg, Dual::constant(1.0) / length);
        let t = cross(u, w);
        let slide_rate = dot(u, joint_velocity);
        let length_rate = dot(w, joint_velocity);
        let tilt_rate = dot(t, joint_velocity) / length;
        let carriage = scale(u, slide_rate);
        out.joint_rates[i] = slide_rate;
        out.joint_rates[3 + i] = length_rate;
        out.carriage[i] = carriage;
        out.housing[i] = add(
            carriage,
            scale(t, tilt_rate * Dual::constant(mass.housing_com)),
        );
        let s_rod = length - Dual::constant(mass.rod_com);
        out.rod[i] = add(
            add(carriage, scale(w, length_rate)),
            scale(t, tilt_rate * s_rod),
        );
        out.leg_omega[i] = scale(u, tilt_rate);
        out.axes[i] = value(w);
        let (b, w) = (value(b), value(w));
        out.centres[i] = [b, b + w * mass.housing_com, b + w * s_rod.v];
    }
    let com_arm = rotate(&mass.platform_com);
    out.platform = add(linear, cross(angular, com_arm));
    out.platform_centre = value(add(origin, com_arm));
    out
}

/// Inverse dynamics by virtual power (the second, independent formulation; see the module
/// docs), on a base that does not turn. Friction is added as in [`inverse_dynamics`].
///
/// # Errors
/// As [`inverse_dynamics`].
pub fn inverse_dynamics_virtual_work(
    platform: &Platform,
    model: &DynamicModel,
    state: &MotionState,
) -> Result<[Real; 6]> {
    inverse_dynamics_virtual_work_on_turntable(platform, model, state, &TurntableMotion::default())
        .map(|(efforts, _)| efforts)
}

/// Inverse dynamics by virtual power on a turning base (as
/// [`inverse_dynamics_on_turntable`]): every body's inertia force from its acceleration seen
/// from the ground; the efforts from the six unit twists, and the turntable's torque from a
/// unit virtual turn of the whole mechanism about the axis (the actuators do no work in it).
/// Returns the efforts (N) and that torque (N·m).
///
/// # Errors
/// As [`inverse_dynamics`].
pub fn inverse_dynamics_virtual_work_on_turntable(
    platform: &Platform,
    model: &DynamicModel,
    state: &MotionState,
    spin: &TurntableMotion,
) -> Result<([Real; 6], Real)> {
    let m = &model.mass;
    if !(spin.rate.is_finite() && spin.acceleration.is_finite()) {
        return Err(Error::InvalidInput {
            what: "turntable motion".into(),
            reason: "its rate and acceleration must be finite".into(),
        });
    }
    state.ensure_finite()?;
    let g = gravity_vector(m);
    let rotation = state.pose.rotation();
    let origin = state.pose.origin(platform.home_height());
    let (v, omega) = (state.twist.linear, state.twist.angular);
    let (a, alpha) = (state.acceleration.linear, state.acceleration.angular);
    // Positions move at the twist: Ṫ = v, Ṙ = [ω]× R; the twist moves at (a, α).
    let rotation_rate = omega.cross_matrix() * rotation;
    let columns: [D3; 3] = std::array::from_fn(|c| {
        d3(
            &rotation.column(c).into_owned(),
            &rotation_rate.column(c).into_owned(),
        )
    });
    let actual = body_velocities(
        platform,
        m,
        d3(&origin, &v),
        &columns,
        d3(&v, &a),
        d3(&omega, &alpha),
    );
    let still: [D3; 3] = std::array::from_fn(|c| d3c(&rotation.column(c).into_owned()));
    // Inertial and weight "forces" of each body: m (a − g) and I α + ω × I ω.
    let leg_inertia = |w: &Vector3, [axial, transverse]: [Real; 2]| {
        Matrix3::identity() * transverse + w * w.transpose() * (axial - transverse)
    };
    let platform_inertia = rotation * m.platform_inertia * rotation.transpose();
    let torque = |inertia: &Matrix3, w: D3| euler_torque(inertia, &value(w), &derivative(w), spin);
    // Each body's inertia and weight force m (a − g), a seen from the ground.
    let pull = |mass: Real, velocity: D3, at: &Vector3| {
        (inertial(&derivative(velocity), &value(velocity), at, spin) - g) * mass
    };
    let platform_pull = pull(m.platform_mass, actual.platform, &actual.platform_centre);
    let platform_torque = torque(&platform_inertia, actual.platform_omega);
    let leg_inertias: [Matrix3; 3] = std::array::from_fn(|i| {
        let w = actual.axes[i];
        leg_inertia(&w, m.housing_inertia) + leg_inertia(&w, m.rod_inertia)
    });
    let leg_torques: [Vector3; 3] =
        std::array::from_fn(|i| torque(&leg_inertias[i], actual.leg_omega[i]));
    let leg_pulls: [[Vector3; 3]; 3] = std::array::from_fn(|i| {
        [
            pull(m.carriage_mass, actual.carriage[i], &actual.centres[i][0]),
            pull(m.housing_mass, actual.housing[i], &actual.centres[i][1]),
            pull(m.rod_mass, actual.rod[i], &actual.centres[i][2]),
        ]
    });
    // A unit virtual turn about the axis: each body moves at z × r and turns at z.
    let z = Vector3::z();
    let mut turntable = platform_pull.dot(&z.cross(&actual.platform_centre)) + platform_torque.z;
    for i in 0..3 {
        for (k, pull) in leg_pulls[i].iter().enumerate() {
            turntable += pull.dot(&z.cross(&actual.centres[i][k]));
        }
        turntable += leg_torques[i].z;
    }
    let mut j_transpose = Matrix6::zeros();
    let mut rhs = Vector6::zeros();
    for k in 0..6 {
        let mut unit = Vector6::zeros();
        unit[k] = 1.0;
        let virtual_velocity = body_velocities(
            platform,
            m,
            d3c(&origin),
            &still,
            d3c(&Vector3::new(unit[0], unit[1], unit[2])),
            d3c(&Vector3::new(unit[3], unit[4], unit[5])),
        );
        for j in 0..6 {
            j_transpose[(k, j)] = virtual_velocity.joint_rates[j].v;
        }
        let mut power = platform_pull.dot(&value(virtual_velocity.platform))
            + platform_torque.dot(&value(virtual_velocity.platform_omega));
        for i in 0..3 {
            let virtual_v = [
                virtual_velocity.carriage[i],
                virtual_velocity.housing[i],
                virtual_velocity.rod[i],
            ];
            for (pull, v) in leg_pulls[i].iter().zip(virtual_v) {
                power += pull.dot(&value(v));
            }
            power += leg_torques[i].dot(&value(virtual_velocity.leg_omega[i]));
        }
        rhs[k] = power;
    }
    let tau = j_transpose
        .lu()
        .solve(&rhs)
        .filter(|x| x.iter().all(|v| v.is_finite()))
        .ok_or(Error::Singular {
            condition: Real::INFINITY,
        })?;
    let rates: [Real; 6] = std::array::from_fn(|j| actual.joint_rates[j].v);
    let efforts = std::array::from_fn(|j| {
        let friction = if j < 3 {
            model.friction.slide
        } else {
            model.friction.leg
        };
        tau[j] + friction.force(rates[j])
    });
    Ok((efforts, turntable))
}

/// One moving body at an instant (SI, `{B}`): mass, centre of mass, its velocity, angular
/// velocity, and inertia tensor about the centre of mass.
struct BodyState {
    mass: Real,
    centre: Vector3,
    velocity: Vector3,
    omega: Vector3,
    inertia: Matrix3,
}

/// Every moving body of the mechanism: the platform, then per leg the carriage (a point
/// mass), the housing and the rod (turning at `θ̇ u`, inertia `I_t (1 - w wᵀ) + I_a w wᵀ`).
fn body_states(
    platform: &Platform,
    mass: &MassProperties,
    state: &MotionState,
) -> Result<Vec<BodyState>> {
    let legs = leg_motions(platform, state)?;
    let rotation = state.pose.rotation();
    let origin = state.pose.origin(platform.home_height());
    let (v, omega) = (state.twist.linear, state.twist.angular);
    let com = origin + rotation * mass.platform_com;
    let mut bodies = vec![BodyState {
        mass: mass.platform_mass,
        centre: com,
        velocity: v + omega.cross(&(com - origin)),
        omega,
        inertia: rotation * mass.platform_inertia * rotation.transpose(),
    }];
    for leg in &legs {
        let [_, d_rate, _] = leg.slide;
        let [l, l_rate, _] = leg.length;
        let [tilt_rate, _] = leg.tilt_rate;
        let leg_omega = leg.u * tilt_rate;
        let inertia = |[axial, transverse]: [Real; 2]| {
            Matrix3::identity() * transverse + leg.w * leg.w.transpose() * (axial - transverse)
        };
        let carriage = leg.u * d_rate;
        let s = l - mass.rod_com;
        bodies.push(BodyState {
            mass: mass.carriage_mass,
            centre: leg.b,
            velocity: carriage,
            omega: Vector3::zeros(),
            inertia: Matrix3::zeros(),
        });
        bodies.push(BodyState {
            mass: mass.housing_mass,
            centre: leg.b + leg.w * mass.housing_com,
            velocity: carriage + leg.t * (tilt_rate * mass.housing_com),
            omega: leg_omega,
            inertia: inertia(mass.housing_inertia),
        });
        bodies.push(BodyState {
            mass: mass.rod_mass,
            centre: leg.b + leg.w * s,
            velocity: carriage + leg.w * l_rate + leg.t * (tilt_rate * s),
            omega: leg_omega,
            inertia: inertia(mass.rod_inertia),
        });
    }
    Ok(bodies)
}

/// Kinetic and potential energy of the mechanism in a motion state, J (potential zero at
/// `z = 0` of `{B}`): `Σ ½ m |v|² + ½ ω·I ω + m g z` over the platform, carriages, housings
/// and rods.
///
/// # Errors
/// As [`leg_motions`].
pub fn energy(
    platform: &Platform,
    mass: &MassProperties,
    state: &MotionState,
) -> Result<(Real, Real)> {
    energy_on_turntable(platform, mass, state, 0.0)
}

/// The same on a base turning at `turntable_rate` (rad/s) about the z axis of `{B}`, seen from
/// the ground: each body's velocity `v + Ω z × r` and angular velocity `ω + Ω z` (the
/// turntable's own `½ I Ω²` not included).
///
/// # Errors
/// As [`leg_motions`].
pub fn energy_on_turntable(
    platform: &Platform,
    mass: &MassProperties,
    state: &MotionState,
    turntable_rate: Real,
) -> Result<(Real, Real)> {
    let spin = Vector3::z() * turntable_rate;
    let (mut kinetic, mut potential) = (0.0, 0.0);
    for b in body_states(platform, mass, state)? {
        let (v, w) = (b.velocity + spin.cross(&b.centre), b.omega + spin);
        kinetic += 0.5 * (b.mass * v.norm_squared() + w.dot(&(b.inertia * w)));
        potential += b.mass * mass.gravity * b.centre.z;
    }
    Ok((kinetic, potential))
}

/// The mechanism's angular momentum about the vertical axis through the origin of `{B}`
/// (kg·m²/s), seen from the ground, when the base turns at `turntable_rate` (rad/s) about
/// that axis and the platform moves relative to the base as `state` says: `Σ [I_b ω_b + m r ×
/// v]·z` over the platform, carriages (point masses), housings and rods, with each body's
/// angular velocity `Ω z + ω_rel` and velocity `v_rel + Ω z × r`. A turntable's torque is the
/// rate of change of this plus its own `I Ω` (gravity has no moment about a vertical axis).
///
/// # Errors
/// As [`leg_motions`].
pub fn vertical_angular_momentum(
    platform: &Platform,
    mass: &MassProperties,
    state: &MotionState,
    turntable_rate: Real,
) -> Result<Real> {
    let spin = Vector3::z() * turntable_rate;
    Ok(body_states(platform, mass, state)?
        .iter()
        .map(|b| {
            let velocity = b.velocity + spin.cross(&b.centre);
            (b.inertia * (b.omega + spin) + b.centre.cross(&velocity) * b.mass).z
        })
        .sum())
}
