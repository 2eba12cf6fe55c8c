//! What the dynamics tests share: a mass model with every body and an off-centre platform.

#![allow(dead_code)]

use nalgebra::{Matrix3, Vector3};
use trislide::dynamics::{DynamicModel, Friction, MassProperties, STANDARD_GRAVITY};

/// Every body with mass, the platform's centre of mass off its axis, a full inertia tensor.
pub fn mass() -> MassProperties {
    MassProperties {
        platform_mass: 150.0,
        platform_com: Vector3::new(0.012, -0.021, 0.05),
        platform_inertia: Matrix3::new(8.0, 0.3, -0.2, 0.3, 9.0, 0.1, -0.2, 0.1, 14.0),
        carriage_mass: 12.0,
        housing_mass: 6.0,
        housing_com: 0.15,
        housing_inertia: [0.01, 0.12],
        rod_mass: 3.0,
        rod_com: 0.2,
        rod_inertia: [0.002, 0.05],
        gravity: STANDARD_GRAVITY,
    }
}

pub fn model(mass: MassProperties) -> DynamicModel {
    DynamicModel {
        mass,
        friction: Friction::default(),
    }
}
