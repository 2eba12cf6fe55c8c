#![doc = include_str!("../README.md")]
#![warn(missing_docs)]

pub mod arrays;
pub mod assembly_modes;
pub mod cueing;
pub mod design;
pub mod drive;
pub mod dynamics;
pub mod error;
pub mod forward_kinematics;
pub mod geometry;
pub mod jacobian;
pub mod kinematics;
pub mod math;
pub mod motion;
pub mod pose;
pub mod simulation;
pub mod singularity;
pub mod tracking;
pub mod workspace;

pub use error::{Error, Result};
pub use forward_kinematics::{
    FkOptions, ForwardKinematics, forward_kinematics, forward_kinematics_from_home,
    forward_kinematics_with,
};
pub use geometry::{ExplicitGeometry, Limits, Platform, Slideway, SymmetricGeometry};
pub use jacobian::{
    Twist, angular_velocity_to_euler_rates, condition_number, euler_rate_matrix_platform,
    euler_rates_to_angular_velocity, forward_velocity, inverse_velocity, jacobian, leg_tilt_rates,
    twist_from_pose_rates,
};
pub use kinematics::{
    InverseKinematics, LegState, LimitKind, Placement, Violation, inverse_kinematics,
    inverse_kinematics_at, is_reachable, joint_vector, legs_at,
};
pub use math::Real;
pub use pose::{JointVector, Pose};
