//! Machine descriptions: reading, writing back, and the errors that name the file and the key.
#![cfg(feature = "toml")]
#![allow(clippy::unwrap_used)]

use trislide::description::{BUILT_IN, motion_file, plan_file};
use trislide::math::Vector3;
use trislide::{Error, ExplicitGeometry, Limits, Machine, Platform};

/// Reads what `machine.to_toml()` writes and checks every field against the original.
fn assert_round_trip(machine: &Machine) -> Machine {
    let text = machine.to_toml();
    let again = Machine::from_toml_str_named(&text, "written", "unnamed")
        .unwrap_or_else(|e| panic!("the written description does not load: {e}\n{text}"));
    assert_eq!(again.platform, machine.platform, "platform\n{text}");
    assert_eq!(again.description, machine.description);
    assert_eq!(again.dynamics, machine.dynamics, "dynamics\n{text}");
    assert_eq!(again.ratings, machine.ratings, "ratings\n{text}");
    assert_eq!(again.cueing, machine.cueing, "cueing\n{text}");
    assert_eq!(again.turntable, machine.turntable, "turntable\n{text}");
    // Writing is a fixed point: the same machine writes the same text.
    assert_eq!(again.to_toml(), text);
    again
}

#[test]
fn every_shipped_machine_round_trips() {
    for (name, text) in BUILT_IN {
        let m = Machine::from_toml_str_named(text, name, name).unwrap();
        assert!(m.dynamics.is_some(), "{name} ships a [mass] table");
        assert_round_trip(&m);
        // The shipped file from disk is the embedded text.
        let from_disk = Machine::from_path(format!(
            "{}/../../platforms/{name}.toml",
            env!("CARGO_MANIFEST_DIR")
        ))
        .unwrap();
        assert_eq!(from_disk.platform, m.platform);
        assert_eq!(Machine::builtin(name).unwrap().platform, m.platform);
    }
    assert_eq!(Machine::paper_optimum().platform, Platform::paper_optimum());
}

/// A machine with arbitrary slideways (none parallel to another, starts off the ground plane),
/// every optional table, a full inertia tensor and numbers with many digits.
const EXPLICIT: &str = r#"
name = "odd-rig"
description = "three unequal slideways"

[explicit]
slideway_starts_mm = [[351.123456789, -135.5, 3.25], [-291.913, -235.609, -1.5], [-58.087, 370.609, 0.1]]
slideway_ends_mm   = [[349.9, 141.7, 3.25], [-50.3, -372.25, 2.0], [-299.1, 233.3, 0.1]]
platform_joints_mm = [[201.5, 0.3, 0.0], [-100.7, -173.205, 1.1], [-99.1, 170.0, -0.7]]
home_height_mm = 551.3
leg_stroke_mm = 330.7

[limits]
spherical_joint_cone_deg = 37.3
leg_tilt_range_deg = [-47.1, 33.3]
leg_clearance_mm = 41.7

[mass]
platform_kg = 181.3
platform_com_mm = [1.1, -2.3, 121.7]
platform_inertia_kgm2 = [14.1, 15.2, 20.3, 0.11, -0.07, 0.013]
carriage_kg = 15.1
housing_kg = 9.3
housing_com_mm = 180.7
housing_inertia_kgm2 = [0.021, 0.153]
rod_kg = 3.3
rod_com_mm = 250.1
rod_inertia_kgm2 = [0.0031, 0.061]
gravity_mps2 = 9.81

[friction]
slide_viscous_N_s_per_m = 61.3
leg_coulomb_N = 40.7

[actuators]
slide_peak_force_N = 2000.5
slide_max_speed_mm_s = 2000.3
leg_max_acceleration_mm_s2 = 10000.7

[cueing]
translational_scale = [0.31, 0.42, 0.53]
tilt_max_deg = 13.7
rotational_limit_deg_s = 47.3
return_break_rad_s = 0.61

[turntable]
inertia_kgm2 = 120.5
max_rate_deg_s = 93.7
"#;

#[test]
fn an_explicit_machine_with_every_table_round_trips() {
    let m = Machine::from_toml_str_named(EXPLICIT, "odd.toml", "odd").unwrap();
    assert_eq!(m.name(), "odd-rig");
    assert!(m.platform.symmetric_geometry().is_none());
    assert!(m.platform.limits().has_optional());
    let t = m.turntable.unwrap();
    assert!((t.limits[0] - 93.7f64.to_radians()).abs() < 1e-15);
    assert_eq!(t.limits[1], trislide::Turntable::DEFAULT_LIMITS[1]);
    let again = assert_round_trip(&m);
    assert!(again.to_toml().contains("[explicit]"));
}

/// The leg range given or not: without `leg_min_length_mm` an explicit machine's home is at
/// mid-stroke, and the written file says the resolved value, which reads to the same machine.
#[test]
fn a_resolved_leg_range_is_written() {
    let m = Machine::from_toml_str_named(EXPLICIT, "odd.toml", "odd").unwrap();
    let text = m.to_toml();
    assert!(text.contains("leg_min_length_mm"), "{text}");
}

/// A machine made in code, with SI values no decimal millimetre reads to exactly, writes a
/// file that reads back to within an ulp of each value, and is a fixed point from then on.
#[test]
fn a_machine_made_in_code_reads_back_to_the_same_values() {
    let base = Platform::paper_optimum();
    let e = base.explicit_geometry();
    let nudge = |v: Vector3, k: f64| v + Vector3::new(1.234_567e-4, -7.654_321e-5, 0.0) * k;
    let geometry = ExplicitGeometry {
        slideway_starts: [
            nudge(e.slideway_starts[0], 1.0),
            nudge(e.slideway_starts[1], 2.0),
            nudge(e.slideway_starts[2], 3.0),
        ],
        slideway_ends: e.slideway_ends,
        platform_joints: [
            nudge(e.platform_joints[0], 0.5),
            e.platform_joints[1],
            e.platform_joints[2],
        ],
        home_height: e.home_height + 1.0 / 3.0 * 1e-3,
        leg_min_length: e.leg_min_length,
        leg_stroke: e.leg_stroke,
    };
    let platform = Platform::from_explicit("made", geometry, Limits::default()).unwrap();
    let machine = Machine::from_platform(platform);
    let text = machine.to_toml();
    let again = Machine::from_toml_str_named(&text, "written", "x").unwrap();
    let (a, b) = (
        machine.platform.explicit_geometry(),
        again.platform.explicit_geometry(),
    );
    for i in 0..3 {
        assert!((a.slideway_starts[i] - b.slideway_starts[i]).amax() < 1e-15);
        assert!((a.slideway_ends[i] - b.slideway_ends[i]).amax() < 1e-15);
        assert!((a.platform_joints[i] - b.platform_joints[i]).amax() < 1e-15);
    }
    assert!((a.home_height - b.home_height).abs() < 1e-15);
    assert!(again.dynamics.is_none());
    assert_round_trip(&again);
}

/// The short forms: one argument, or `str::parse`; errors then name the text `description`.
#[test]
fn a_description_parses_from_text_alone() {
    let m = Machine::from_toml_str(EXPLICIT).unwrap();
    assert_eq!(m.name(), "odd-rig");
    let parsed: Machine = EXPLICIT.parse().unwrap();
    assert_eq!(parsed.platform, m.platform);
    let unnamed = EXPLICIT.replace("name = \"odd-rig\"", "");
    assert_eq!(Machine::from_toml_str(&unnamed).unwrap().name(), "unnamed");
    let e = "[geometry]\nplatform_height_mm = 300\n"
        .parse::<Machine>()
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("description: ") && e.contains("base_height_mm"),
        "{e}"
    );
}

fn reason(e: &Error) -> String {
    e.to_string()
}

#[test]
fn errors_name_the_origin_and_the_key() {
    let unknown = EXPLICIT.replace("rod_kg = 3.3", "rod_kg = 3.3\nrod_colour = 1.0");
    let e = reason(&Machine::from_toml_str_named(&unknown, "odd.toml", "x").unwrap_err());
    assert!(
        e.starts_with("odd.toml: ") && e.contains("rod_colour"),
        "{e}"
    );

    let negative = EXPLICIT.replace("rod_kg = 3.3", "rod_kg = -3.3");
    let e = reason(&Machine::from_toml_str_named(&negative, "odd.toml", "x").unwrap_err());
    assert!(e.contains("odd.toml") && e.contains("rod_kg"), "{e}");

    let inertia = EXPLICIT.replace("[0.021, 0.153]", "[0.021]");
    let e = reason(&Machine::from_toml_str_named(&inertia, "odd.toml", "x").unwrap_err());
    assert!(e.contains("housing_inertia_kgm2"), "{e}");

    let no_mass = EXPLICIT.replace("[mass]", "[unused]");
    let e = reason(&Machine::from_toml_str_named(&no_mass, "odd.toml", "x").unwrap_err());
    assert!(e.contains("odd.toml") && e.contains("unused"), "{e}");

    let rating = EXPLICIT.replace("slide_peak_force_N = 2000.5", "slide_peak_force_N = 0.0");
    let e = reason(&Machine::from_toml_str_named(&rating, "odd.toml", "x").unwrap_err());
    assert!(e.contains("key actuators.slide_peak_force_N"), "{e}");

    let geometry = EXPLICIT.replace(
        "leg_stroke_mm = 330.7",
        "leg_stroke_mm = 330.7\nleg_min_length_mm = 5000.0",
    );
    let e = reason(&Machine::from_toml_str_named(&geometry, "odd.toml", "x").unwrap_err());
    assert!(e.starts_with("odd.toml: key explicit."), "{e}");

    let e = reason(&Machine::from_path("/no/such/machine.toml").unwrap_err());
    assert!(
        e.contains("cannot read platform description /no/such/machine.toml"),
        "{e}"
    );
    let e = reason(&Machine::builtin("paper-nine").unwrap_err());
    assert!(
        e.contains("paper-nine") && e.contains("paper-round3"),
        "{e}"
    );

    let m = Machine::from_platform(Platform::paper_optimum());
    let e = reason(&m.dynamics().unwrap_err());
    assert!(e.contains("no [mass] table"), "{e}");
}

#[test]
fn motion_files_read_and_name_their_errors() {
    let path = format!(
        "{}/../../motions/heave-and-roll.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let f = motion_file::load_motion(&path).unwrap();
    assert_eq!(f.duration, Some(6.0));
    assert_eq!(f.rate, Some(1000.0));
    assert!(!f.motion.moves.is_empty());
    // The first move goes up 60 mm and pitches 4°.
    let to = f.motion.moves[0].to.to_mm_deg();
    assert!((to[2] - 60.0).abs() < 1e-12 && (to[4] - 4.0).abs() < 1e-12);

    let e = motion_file::read_motion(
        "[[sine]]\naxis = \"w\"\namplitude = 1\nfrequency_hz = 1\n",
        "m.toml",
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("m.toml") && e.contains("sine 1") && e.contains("'w'"),
        "{e}"
    );
    let e = motion_file::read_motion(
        "[[move]]\nto = [0,0,1,0,0,0]\nduration_s = 1\nprofile = \"cubic\"\n",
        "m.toml",
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("move 1") && e.contains("cubic"), "{e}");
}

#[test]
fn plan_files_read_their_base_and_name_their_errors() {
    let path = format!(
        "{}/../../plans/paper-table3.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let p = plan_file::load_plan(&path).unwrap();
    assert_eq!(p.plan.array.name, "L9");
    assert_eq!(p.plan.factors.len(), 4);
    assert_eq!(
        p.plan.base,
        *Platform::paper_optimum().symmetric_geometry().unwrap()
    );

    let e = plan_file::read_plan("array = \"L7\"\nfactors = []\n", "p.toml", None, "p")
        .unwrap_err()
        .to_string();
    assert!(e.contains("p.toml: key array") && e.contains("L9"), "{e}");
    let e = plan_file::read_plan(
        "array = \"L9\"\nbase = \"no-such-machine.toml\"\nfactors = []\n",
        "p.toml",
        None,
        "p",
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("key base") && e.contains("no-such-machine.toml"),
        "{e}"
    );
}

/// `[cueing]` is written with every key, defaults too (what `describe --toml` gives a rig
/// builder to tune), and reads back to the same parameters.
#[test]
fn the_written_cueing_table_has_every_key() {
    let machine = Machine::paper_optimum();
    let text = machine.to_toml();
    let table: toml::Table = text.parse().unwrap();
    let cueing = table["cueing"].as_table().expect("a [cueing] table");
    for key in [
        "translational_scale",
        "translational_limit_mps2",
        "translational_break_rad_s",
        "translational_damping",
        "return_break_rad_s",
        "tilt_break_rad_s",
        "tilt_damping",
        "tilt_max_deg",
        "tilt_rate_max_deg_s",
        "tilt_acceleration_max_deg_s2",
        "rotational_scale",
        "rotational_limit_deg_s",
        "rotational_break_rad_s",
        "rotational_damping",
        "gravity_mps2",
    ] {
        assert!(cueing.contains_key(key), "{key}\n{text}");
    }
    assert_eq!(cueing["tilt_max_deg"].as_float(), Some(15.0));
    let again = Machine::from_toml_str(&text).unwrap();
    assert_eq!(again.cueing, machine.cueing);
}

/// `[turntable] park_deg_s2`: the gentle stop's deceleration, 10 °/s² when absent, read and
/// written back; not positive, or above the turntable's maximum acceleration, an error naming
/// the key.
#[test]
fn the_turntables_park_deceleration_is_read_defaulted_and_checked() {
    let base = "name = \"t\"\n[geometry]\nplatform_height_mm = 300.0\nbase_height_mm = 1050.0\n\
                home_height_mm = 550.0\nleg_stroke_mm = 330.0\nslide_range_mm = 270.0\n\
                [turntable]\ninertia_kgm2 = 10.0\n";
    let m = Machine::from_toml_str_named(base, "t.toml", "t").unwrap();
    let t = m.turntable.unwrap();
    assert!((t.park_acceleration - 10f64.to_radians()).abs() < 1e-15);
    let given = format!("{base}park_deg_s2 = 4.5\n");
    let m = Machine::from_toml_str_named(&given, "t.toml", "t").unwrap();
    assert!((m.turntable.unwrap().park_acceleration - 4.5f64.to_radians()).abs() < 1e-15);
    assert!(m.to_toml().contains("park_deg_s2 = 4.5"), "{}", m.to_toml());
    assert_round_trip(&m);
    // A turntable slower than the default's 10 °/s² stops gently at its own maximum.
    let slow = format!("{base}max_acceleration_deg_s2 = 6.0\n");
    let m = Machine::from_toml_str_named(&slow, "t.toml", "t").unwrap();
    assert!((m.turntable.unwrap().park_acceleration - 6f64.to_radians()).abs() < 1e-15);
    for (bad, says) in [
        ("park_deg_s2 = 0.0", "positive"),
        ("park_deg_s2 = -3.0", "positive"),
        ("park_deg_s2 = nan", "positive"),
        (
            "park_deg_s2 = 90.0",
            "above the turntable's maximum acceleration",
        ),
    ] {
        let text = format!("{base}{bad}\n");
        let e = Machine::from_toml_str_named(&text, "t.toml", "t")
            .unwrap_err()
            .to_string();
        assert!(e.contains("t.toml"), "{e}");
        assert!(e.contains("turntable.park_deg_s2"), "{e}");
        assert!(e.contains(says), "{bad}: {e}");
    }
    let e = Machine::from_toml_str_named(&format!("{base}park_deg_s = 5.0\n"), "t.toml", "t")
        .unwrap_err()
        .to_string();
    assert!(e.contains("park_deg_s"), "{e}");
}
