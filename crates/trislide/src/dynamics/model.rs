//! The dynamic model of the mechanism (SPEC.md "Dynamics"): the moving bodies' mass properties,
//! the actuators' friction and their ratings (SI).

use crate::error::{Error, Result};
use crate::math::{Matrix3, Real, Vector3};

/// Standard gravity, m/s².
pub const STANDARD_GRAVITY: Real = 9.806_65;

/// Mass properties of the moving bodies (SI; see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MassProperties {
    /// Platform (with its payload) mass, kg.
    pub platform_mass: Real,
    /// Platform centre of mass in `{P}`, m.
    pub platform_com: Vector3,
    /// Platform inertia about its centre of mass, in `{P}`, kg·m² (symmetric).
    pub platform_inertia: Matrix3,
    /// Mass of each carriage, kg.
    pub carriage_mass: Real,
    /// Mass of each leg housing, kg.
    pub housing_mass: Real,
    /// Housing centre of mass: distance from the revolute axis along the leg, m.
    pub housing_com: Real,
    /// Housing principal inertia `[axial, transverse]` about its centre of mass, kg·m².
    pub housing_inertia: [Real; 2],
    /// Mass of each leg rod, kg.
    pub rod_mass: Real,
    /// Rod centre of mass: distance from the spherical joint back along the leg, m.
    pub rod_com: Real,
    /// Rod principal inertia `[axial, transverse]` about its centre of mass, kg·m².
    pub rod_inertia: [Real; 2],
    /// Gravitational acceleration, m/s², along `-z` of `{B}`.
    pub gravity: Real,
}

impl MassProperties {
    /// Checks that every value is finite, masses and inertias are not negative, the platform
    /// inertia is symmetric positive semi-definite and the triangle inequality holds for it.
    ///
    /// # Errors
    /// [`Error::InvalidPlatform`] naming the `mass.` key at fault.
    pub fn validate(&self) -> Result<()> {
        let bad = |key: &str, reason: &str| Error::InvalidPlatform {
            field: format!("mass.{key}"),
            reason: reason.to_owned(),
        };
        let scalars = [
            ("platform_kg", self.platform_mass),
            ("carriage_kg", self.carriage_mass),
            ("housing_kg", self.housing_mass),
            ("rod_kg", self.rod_mass),
            ("housing_inertia_kgm2", self.housing_inertia[0]),
            ("housing_inertia_kgm2", self.housing_inertia[1]),
            ("rod_inertia_kgm2", self.rod_inertia[0]),
            ("rod_inertia_kgm2", self.rod_inertia[1]),
        ];
        for (key, v) in scalars {
            if !v.is_finite() || v < 0.0 {
                return Err(bad(key, "must be a finite number, zero or more"));
            }
        }
        for (key, v) in [
            ("housing_com_mm", self.housing_com),
            ("rod_com_mm", self.rod_com),
        ] {
            if !v.is_finite() {
                return Err(bad(key, "must be a finite number"));
            }
        }
        if !self.platform_com.iter().all(|v| v.is_finite()) {
            return Err(bad("platform_com_mm", "must be three finite numbers"));
        }
        if !(self.gravity.is_finite() && self.gravity >= 0.0) {
            return Err(bad("gravity_mps2", "must be a finite number, zero or more"));
        }
        let i = &self.platform_inertia;
        if !i.iter().all(|v| v.is_finite()) || (i - i.transpose()).amax() > 1e-12 * i.amax() {
            return Err(bad("platform_inertia_kgm2", "must be finite and symmetric"));
        }
        let eigen = i.symmetric_eigenvalues();
        let (a, b, c) = (eigen[0], eigen[1], eigen[2]);
        let tol = 1e-12 * i.amax().max(1e-300);
        if eigen.iter().any(|&e| e < -tol) || a + b < c - tol || b + c < a - tol || a + c < b - tol
        {
            return Err(bad(
                "platform_inertia_kgm2",
                "is not the inertia of a body: its principal moments must be positive and each \
                 at most the sum of the other two",
            ));
        }
        Ok(())
    }

    /// The paper's simplified model: a massless rod (the link is one body whose centre of mass
    /// stays at a fixed distance from the revolute axis).
    #[must_use]
    pub fn with_massless_rods(mut self) -> Self {
        self.rod_mass = 0.0;
        self.rod_inertia = [0.0; 2];
        self
    }
}

/// Speed (m/s) below which Coulomb friction is proportional to speed rather than constant:
/// `sign(q̇)` is smoothed to `clamp(q̇ / COULOMB_SMOOTHING_SPEED, -1, 1)`, so that friction is
/// a function of the speed (the inverse and the forward dynamics agree, and a joint at rest
/// gets no arbitrary ±F_c). 5 mm/s.
pub const COULOMB_SMOOTHING_SPEED: Real = 0.005;

/// Friction of one kind of actuator: `F = viscous · q̇ + coulomb · sat(q̇ / v_s)` opposing
/// motion, with `v_s` = [`COULOMB_SMOOTHING_SPEED`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ActuatorFriction {
    /// Viscous coefficient, N·s/m.
    pub viscous: Real,
    /// Coulomb friction force, N.
    pub coulomb: Real,
}

impl ActuatorFriction {
    /// The force (N) the actuator spends on friction at speed `rate` (m/s).
    #[must_use]
    pub fn force(&self, rate: Real) -> Real {
        self.viscous * rate + self.coulomb * (rate / COULOMB_SMOOTHING_SPEED).clamp(-1.0, 1.0)
    }
}

/// Friction of the linear motors and of the legs.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Friction {
    /// The linear motors (carriages).
    pub slide: ActuatorFriction,
    /// The legs.
    pub leg: ActuatorFriction,
}

/// The ratings of one kind of actuator (SI). A value of `f64::INFINITY` means "not rated".
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rating {
    /// Peak force, N.
    pub peak_force: Real,
    /// Continuous (RMS) force, N.
    pub continuous_force: Real,
    /// Largest speed, m/s.
    pub max_speed: Real,
    /// Largest acceleration, m/s².
    pub max_acceleration: Real,
}

impl Default for Rating {
    fn default() -> Self {
        Self {
            peak_force: Real::INFINITY,
            continuous_force: Real::INFINITY,
            max_speed: Real::INFINITY,
            max_acceleration: Real::INFINITY,
        }
    }
}

/// Ratings of the linear motors and of the legs.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ActuatorRatings {
    /// The linear motors.
    pub slide: Rating,
    /// The legs.
    pub leg: Rating,
}

/// Everything the dynamics needs beyond the geometry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DynamicModel {
    /// Mass properties.
    pub mass: MassProperties,
    /// Friction (zero by default).
    pub friction: Friction,
}
