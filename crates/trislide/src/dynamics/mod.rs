//! Dynamics: the mechanism's mass properties, friction and ratings ([`model`]), the platform's
//! motion at an instant and what the legs do ([`state`]), the efforts for a motion by two
//! independent formulations and the energy ([`inverse`]), motions to feed it ([`motion`]), and
//! the motion under given efforts ([`simulation`]).
//!
//! The items of [`model`], [`state`] and [`inverse`] are re-exported here
//! (`trislide::dynamics::inverse_dynamics`, `trislide::dynamics::MassProperties`, ...).

pub mod batch;
pub mod inverse;
pub mod model;
pub mod motion;
pub mod run;
pub mod simulation;
pub mod state;

pub use inverse::{
    InverseDynamics, energy, energy_on_turntable, inverse_dynamics, inverse_dynamics_on_turntable,
    inverse_dynamics_virtual_work, inverse_dynamics_virtual_work_on_turntable,
    vertical_angular_momentum,
};
pub use model::{
    ActuatorFriction, ActuatorRatings, COULOMB_SMOOTHING_SPEED, DynamicModel, Friction,
    MassProperties, Rating, STANDARD_GRAVITY,
};
pub use state::{LegMotion, MotionState, TurntableMotion, euler_rates, leg_motions};
