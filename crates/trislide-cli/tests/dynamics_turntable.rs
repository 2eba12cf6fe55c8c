//! `trislide dynamics` on a turning base: a turntable speeding up under a still platform
//! needs its own and the mechanism's inertia times its acceleration; the torque rating flags
//! the rows over it; bad turntable columns and flags are errors.

use std::process::Command;

fn trislide(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_trislide"))
        .args(args)
        .output()
        .expect("trislide runs")
}

const TRAINER: &str = r#"
name = "trainer"
[geometry]
platform_height_mm = 300.0
base_height_mm = 1050.0
home_height_mm = 550.0
leg_stroke_mm = 330.0
slide_range_mm = 270.0
[mass]
platform_kg = 180.0
platform_com_mm = [0.0, 0.0, 120.0]
platform_inertia_kgm2 = [14.0, 15.0, 20.0]
carriage_kg = 15.0
housing_kg = 9.0
housing_com_mm = 180.0
housing_inertia_kgm2 = [0.02, 0.15]
rod_kg = 3.0
rod_com_mm = 250.0
rod_inertia_kgm2 = [0.003, 0.06]
[turntable]
inertia_kgm2 = 120.0
max_torque_Nm = 130.0
"#;

#[test]
fn a_spin_up_needs_the_summed_inertia_and_the_rating_flags_it() {
    let dir = std::env::temp_dir().join(format!("trislide-turning-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a folder");
    let machine_path = dir.join("trainer.toml");
    std::fs::write(&machine_path, TRAINER).expect("written");
    let machine = trislide::Machine::from_path(&machine_path).expect("a machine");
    // The platform still at home, the turntable at 1 rad/s² from rest: angle ½ α t².
    let alpha: f64 = 1.0;
    let mut csv = String::from("t_s,x_mm,y_mm,z_mm,roll_deg,pitch_deg,yaw_deg,turntable_deg\n");
    for k in 0..201 {
        let t = k as f64 * 0.01;
        csv.push_str(&format!(
            "{t},0,0,0,0,0,0,{}\n",
            (0.5 * alpha * t * t).to_degrees()
        ));
    }
    let trajectory = dir.join("spin-up.csv");
    std::fs::write(&trajectory, &csv).expect("written");
    let out = dir.join("forces.csv");
    let m = path(&machine_path);
    let done = trislide(&[
        "--platform",
        &m,
        "dynamics",
        "--trajectory",
        &path(&trajectory),
        "-o",
        &path(&out),
        "--json",
    ]);
    let text = std::fs::read_to_string(&out).expect("the rows");
    let mut reader = csv::Reader::from_reader(text.as_bytes());
    let header: Vec<String> = reader
        .headers()
        .expect("a header")
        .iter()
        .map(str::to_owned)
        .collect();
    let column = header
        .iter()
        .position(|h| h == "turntable_Nm")
        .expect("turntable_Nm");
    assert_eq!(header[column + 1], "flags");
    // The mechanism's inertia about the axis (summed by hand at home in the library's
    // tests), and the turntable's own.
    let model = machine.dynamics.expect("[mass]");
    let mechanism = trislide::dynamics::vertical_angular_momentum(
        &machine.platform,
        &model.mass,
        &trislide::dynamics::MotionState::at_rest(trislide::Pose::HOME),
        1.0,
    )
    .expect("a momentum");
    let want = (120.0 + mechanism) * alpha;
    let rows: Vec<csv::StringRecord> = reader.records().map(|r| r.expect("a row")).collect();
    for row in &rows[5..195] {
        let torque: f64 = row[column].parse().expect("a number");
        assert!((torque - want).abs() < 1e-6 * want, "{torque} vs {want}");
        // 120 + the mechanism's inertia at 1 rad/s²: over the 130 N·m rating.
        assert!(row[column + 1].contains("turntable_torque"), "{:?}", row);
    }
    assert_eq!(
        done.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&done.stderr)
    );
    let summary: serde_json::Value = serde_json::from_slice(&done.stdout).expect("JSON");
    assert_eq!(summary["turntable"]["exceeded"], true);
    assert!((summary["turntable"]["peak_torque_Nm"].as_f64().unwrap() - want).abs() < 1e-3 * want);

    // A steady spin at 120°/s with the platform still: no torque, a summary that says so.
    let done = trislide(&[
        "--platform",
        &m,
        "dynamics",
        "--motion",
        "z:0:1",
        "--duration",
        "1",
        "--rate",
        "100",
        "--turntable-rate",
        "120",
        "--json",
    ]);
    assert_eq!(
        done.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&done.stderr)
    );
    let summary: serde_json::Value = serde_json::from_slice(&done.stdout).expect("JSON");
    assert!(summary["turntable"]["peak_torque_Nm"].as_f64().unwrap() < 1e-9);
    assert!((summary["turntable"]["peak_rate_deg_s"].as_f64().unwrap() - 120.0).abs() < 1e-9);

    // A rate column without the angle, or the turntable twice: errors.
    std::fs::write(
        &trajectory,
        csv.replace("turntable_deg\n", "turntable_deg_s\n"),
    )
    .expect("written");
    let done = trislide(&[
        "--platform",
        &m,
        "dynamics",
        "--trajectory",
        &path(&trajectory),
    ]);
    assert_eq!(done.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&done.stderr).contains("without turntable_deg"));
    std::fs::write(&trajectory, &csv).expect("written");
    let done = trislide(&[
        "--platform",
        &m,
        "dynamics",
        "--trajectory",
        &path(&trajectory),
        "--turntable-rate",
        "30",
    ]);
    assert_eq!(done.status.code(), Some(2));
    // simulate on the spinning base: the feed-forward of the inverse dynamics on the
    // turntable, integrated by the forward dynamics on the turntable, follows the motion.
    let done = trislide(&[
        "--platform",
        &m,
        "simulate",
        "--motion",
        "z:10:1",
        "--motion",
        "roll:3:0.7",
        "--duration",
        "1.5",
        "--turntable-rate",
        "90",
        "--controller",
        "feedforward",
        "--json",
    ]);
    assert!(
        done.status.success(),
        "{}",
        String::from_utf8_lossy(&done.stderr)
    );
    let report: serde_json::Value = serde_json::from_slice(&done.stdout).expect("JSON");
    let error = report["worst_tracking_error_mm"].as_f64().unwrap();
    assert!(error < 0.01, "{error}");
    // ... and its efforts are not those of the still base.
    let slide = |spin: Option<&str>| -> f64 {
        let out = dir.join("simulated.csv");
        let mut args = vec![
            "--platform",
            &m,
            "simulate",
            "--motion",
            "z:10:1",
            "--duration",
            "0.2",
            "--controller",
            "feedforward",
            "-o",
            out.to_str().unwrap(),
        ];
        if let Some(rate) = spin {
            args.extend(["--turntable-rate", rate]);
        }
        assert!(trislide(&args).status.success());
        let text = std::fs::read_to_string(&out).expect("the rows");
        let row: Vec<&str> = text.lines().nth(50).expect("a row").split(',').collect();
        row[13].parse().expect("slide1_N")
    };
    assert!((slide(Some("90")) - slide(None)).abs() > 0.01);
    std::fs::remove_dir_all(&dir).ok();
}

fn path(p: &std::path::Path) -> String {
    p.to_str().expect("a path").to_owned()
}
