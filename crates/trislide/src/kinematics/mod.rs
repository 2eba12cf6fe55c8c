//! Kinematics: where the joints are for a pose ([`inverse`]; for arrays of poses, four at a
//! time in SIMD lanes, [`rows`]), where the platform is for the
//! joints ([`forward`], every assembly mode in [`assembly_modes`], along a trajectory in
//! [`tracking`]), how velocities map between them ([`jacobian`]), where that map fails
//! ([`singularity`]), and the constructors of [`Platform`](crate::Platform) that check that a
//! machine reaches its own home pose ([`home`]).
//!
//! The items of [`inverse`] are re-exported here, so `trislide::kinematics::legs_at` names
//! the same function as `trislide::kinematics::inverse::legs_at`.

pub mod assembly_modes;
pub mod forward;
pub mod home;
pub mod inverse;
pub mod jacobian;
pub mod rows;
pub mod singularity;
pub mod tracking;

pub use crate::error::{LimitKind, Violation};
pub use inverse::{
    InverseKinematics, LegState, Placement, inverse_kinematics, inverse_kinematics_at,
    is_reachable, joint_margin, joint_vector, legs_at, segment_distance,
};
