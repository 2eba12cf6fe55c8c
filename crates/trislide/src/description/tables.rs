//! The tables of a description file, as serde reads and writes them (millimetres, degrees).

use serde::{Deserialize, Serialize};

/// A whole description file.
#[derive(Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct Description {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub geometry: Option<GeometryTable>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub explicit: Option<ExplicitTable>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub limits: Option<LimitsTable>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub offsets: Option<OffsetsTable>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mass: Option<MassTable>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub friction: Option<FrictionTable>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub actuators: Option<ActuatorsTable>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cueing: Option<CueingTable>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub turntable: Option<TurntableTable>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub perception: Option<PerceptionTable>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mpc: Option<MpcTable>,
}

/// `[geometry]`: the symmetric parameters of SPEC.md, millimetres. Also a plan's inline
/// `base`.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct GeometryTable {
    /// ρ, mm.
    pub platform_height_mm: f64,
    /// B, mm.
    pub base_height_mm: f64,
    /// Z_h, mm.
    pub home_height_mm: f64,
    /// L, mm.
    pub leg_stroke_mm: f64,
    /// S, mm.
    pub slide_range_mm: f64,
    /// `l_min`, mm (default: home at mid-stroke).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub leg_min_length_mm: Option<f64>,
}

/// `[explicit]`: three slideway segments in {B} and three joint points in {P}, millimetres.
#[derive(Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct ExplicitTable {
    pub slideway_starts_mm: [[f64; 3]; 3],
    pub slideway_ends_mm: [[f64; 3]; 3],
    pub platform_joints_mm: [[f64; 3]; 3],
    pub home_height_mm: f64,
    pub leg_stroke_mm: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub leg_min_length_mm: Option<f64>,
}

/// `[offsets]`: what each joint reads beyond its geometric value (a calibration's), mm; each
/// key optional, zero by default.
#[derive(Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct OffsetsTable {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub carriage_offsets_mm: Option<[f64; 3]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub leg_length_offsets_mm: Option<[f64; 3]>,
}

/// `[limits]`: each key optional.
#[derive(Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct LimitsTable {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub spherical_joint_cone_deg: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub leg_tilt_range_deg: Option<[f64; 2]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub leg_clearance_mm: Option<f64>,
}

/// `[mass]`: kg, mm, kg·m² (see SPEC.md "Dynamics").
#[derive(Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct MassTable {
    pub platform_kg: f64,
    pub platform_com_mm: [f64; 3],
    pub platform_inertia_kgm2: Vec<f64>,
    pub carriage_kg: f64,
    pub housing_kg: f64,
    pub housing_com_mm: f64,
    pub housing_inertia_kgm2: [f64; 2],
    pub rod_kg: f64,
    pub rod_com_mm: f64,
    pub rod_inertia_kgm2: [f64; 2],
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gravity_mps2: Option<f64>,
}

/// `[friction]`: viscous N·s/m and Coulomb N per actuator kind (each absent key is 0).
#[derive(Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct FrictionTable {
    #[serde(
        rename = "slide_viscous_N_s_per_m",
        skip_serializing_if = "Option::is_none"
    )]
    pub slide_viscous_n_s_per_m: Option<f64>,
    #[serde(rename = "slide_coulomb_N", skip_serializing_if = "Option::is_none")]
    pub slide_coulomb_n: Option<f64>,
    #[serde(
        rename = "leg_viscous_N_s_per_m",
        skip_serializing_if = "Option::is_none"
    )]
    pub leg_viscous_n_s_per_m: Option<f64>,
    #[serde(rename = "leg_coulomb_N", skip_serializing_if = "Option::is_none")]
    pub leg_coulomb_n: Option<f64>,
}

/// `[actuators]`: ratings, N, mm/s, mm/s² (each absent key: not rated).
#[derive(Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct ActuatorsTable {
    #[serde(rename = "slide_peak_force_N", skip_serializing_if = "Option::is_none")]
    pub slide_peak_force_n: Option<f64>,
    #[serde(
        rename = "slide_continuous_force_N",
        skip_serializing_if = "Option::is_none"
    )]
    pub slide_continuous_force_n: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub slide_max_speed_mm_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub slide_max_acceleration_mm_s2: Option<f64>,
    #[serde(rename = "leg_peak_force_N", skip_serializing_if = "Option::is_none")]
    pub leg_peak_force_n: Option<f64>,
    #[serde(
        rename = "leg_continuous_force_N",
        skip_serializing_if = "Option::is_none"
    )]
    pub leg_continuous_force_n: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub leg_max_speed_mm_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub leg_max_acceleration_mm_s2: Option<f64>,
}

/// `[cueing]`: the washout's parameters (each key optional; defaults of
/// [`crate::drive::cueing::CueingParams`]).
#[derive(Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct CueingTable {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub translational_scale: Option<[f64; 3]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub translational_limit_mps2: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub translational_break_rad_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub translational_damping: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub return_break_rad_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tilt_break_rad_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tilt_damping: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tilt_max_deg: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tilt_rate_max_deg_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tilt_acceleration_max_deg_s2: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rotational_scale: Option<[f64; 3]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rotational_limit_deg_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rotational_break_rad_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rotational_damping: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gravity_mps2: Option<f64>,
}

/// `[turntable]`: the 360° yaw turntable under the base.
#[derive(Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct TurntableTable {
    pub inertia_kgm2: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_rate_deg_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_acceleration_deg_s2: Option<f64>,
    #[serde(rename = "max_torque_Nm", skip_serializing_if = "Option::is_none")]
    pub max_torque_nm: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub park_deg_s2: Option<f64>,
}

/// `[mpc]`: the predictive cueing's horizon, step, rate and weights (each key optional;
/// defaults of [`crate::drive::mpc::MpcParams`]).
#[derive(Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct MpcTable {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub horizon_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub step_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub step_growth: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rate_hz: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub specific_force_weight: Option<[f64; 3]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub angular_velocity_weight: Option<[f64; 3]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub input_weight: Option<[f64; 6]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub home_weight: Option<[f64; 6]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub iterations: Option<u32>,
    /// Roll's and pitch's, °/s; `inf`: no bound.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tilt_rate_max_deg_s: Option<[f64; 2]>,
    /// The high-pass's corner for the vehicle's roll and pitch passed beside the plan, Hz; 0:
    /// none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rotation_pass_hz: Option<f64>,
    /// In real time, the time constants of the held reference's decay to rest per perceived
    /// channel, s; `inf`: held.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reference_decay_s: Option<[f64; 6]>,
}

/// `[perception]`: the vestibular model and the rider's head (each key optional; defaults of
/// [`crate::drive::perception::PerceptionParams`]).
#[derive(Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct PerceptionTable {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub canal_time_constant_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub canal_adaptation_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub canal_short_time_constant_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub otolith_lead_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub otolith_long_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub otolith_short_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub specific_force_threshold_mps2: Option<[f64; 3]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub angular_velocity_threshold_deg_s: Option<[f64; 3]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub head_mm: Option<[f64; 3]>,
}
