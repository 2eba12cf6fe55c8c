#![doc = include_str!("../README.md")]
#![warn(missing_docs)]

#[cfg(feature = "json")]
pub mod answers;
pub mod batch;
pub mod calibration;
#[cfg(feature = "toml")]
pub mod description;
pub mod design;
pub mod drive;
pub mod dynamics;
pub mod error;
pub mod export;
pub mod geometry;
pub mod kinematics;
pub mod machine;
pub mod math;
pub mod pose;

// The short paths of the modules inside the domains, as users have named them.
pub use design::{arrays, workspace};
pub use drive::cueing;
pub use dynamics::{motion, simulation};
pub use kinematics::forward as forward_kinematics;
pub use kinematics::{assembly_modes, jacobian, singularity, tracking};

pub use error::{Error, LimitKind, Result, Violation};
pub use geometry::{ExplicitGeometry, Limits, Platform, Slideway, SymmetricGeometry};
pub use kinematics::forward::{
    FkOptions, ForwardKinematics, ModeSolution, forward_kinematics, forward_kinematics_from_home,
    forward_kinematics_own_mode, forward_kinematics_with,
};
pub use kinematics::inverse::{
    InverseKinematics, LegState, Placement, inverse_kinematics, inverse_kinematics_at,
    inverse_kinematics_reusing, is_reachable, joint_vector, legs_at,
};
pub use kinematics::jacobian::{
    Twist, angular_velocity_to_euler_rates, condition_number, euler_rate_matrix_platform,
    euler_rates_to_angular_velocity, forward_velocity, inverse_velocity, jacobian, leg_tilt_rates,
    twist_from_pose_rates,
};
pub use machine::{Machine, Turntable};
pub use math::Real;
pub use pose::{JointVector, Pose};
