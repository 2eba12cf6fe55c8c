//! `trislide calibrate` as a user runs it: plan, measure a machine built off its drawing (its
//! IK at the planned poses), identify it from the nominal description.

use std::path::Path;
use std::process::Command;

const AS_BUILT: &str = r#"
name = "as-built"
[explicit]
slideway_starts_mm = [[351.0, -134.0, 1.0], [-291.4, -236.6, -0.5], [-59.8, 372.1, 0.8]]
slideway_ends_mm   = [[350.2, 136.0, 1.5], [-57.0, -371.6, 0.7], [-292.3, 234.5, 0.2]]
platform_joints_mm = [[201.2, 0.8, 0.5], [-100.4, -172.9, -0.9], [-99.3, 174.0, 0.4]]
home_height_mm = 550.0
leg_min_length_mm = 405.087712549569
leg_stroke_mm = 330.0
"#;

fn trislide(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_trislide"))
        .args(args)
        .output()
        .expect("trislide runs")
}

fn rows(path: &Path) -> Vec<Vec<String>> {
    std::fs::read_to_string(path)
        .expect("a CSV")
        .lines()
        .map(|l| l.split(',').map(str::to_owned).collect())
        .collect()
}

#[test]
fn plan_measure_identify() {
    let dir = std::env::temp_dir().join(format!("trislide-calibrate-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a folder");
    let plan = dir.join("plan.csv");
    let truth = dir.join("as-built.toml");
    std::fs::write(&truth, AS_BUILT).expect("written");
    let done = trislide(&[
        "calibrate",
        "plan",
        "--poses",
        "40",
        "-o",
        plan.to_str().unwrap(),
    ]);
    assert!(
        done.status.success(),
        "{}",
        String::from_utf8_lossy(&done.stderr)
    );
    let poses = rows(&plan);
    assert_eq!(poses.len(), 41);
    for row in &poses[1..] {
        for angle in &row[3..6] {
            assert!(angle.parse::<f64>().unwrap().abs() <= 30.0 + 1e-9);
        }
    }
    // The as-built machine's joint readings at the planned poses.
    let readings = dir.join("readings.csv");
    let done = trislide(&[
        "--platform",
        truth.to_str().unwrap(),
        "ik",
        "--input",
        plan.to_str().unwrap(),
        "-o",
        readings.to_str().unwrap(),
    ]);
    assert!(done.status.success() || done.status.code() == Some(1));
    let measured: Vec<String> = std::iter::once(
        "d1_mm,d2_mm,d3_mm,l1_mm,l2_mm,l3_mm,x_mm,y_mm,z_mm,roll_deg,pitch_deg,yaw_deg".to_owned(),
    )
    .chain(
        rows(&readings)[1..]
            .iter()
            .zip(&poses[1..])
            .map(|(q, p)| format!("{},{}", q[..6].join(","), p.join(","))),
    )
    .collect();
    let measurements = dir.join("m.csv");
    let calibrated = dir.join("calibrated.toml");
    std::fs::write(&measurements, measured.join("\n") + "\n").expect("written");
    let done = trislide(&[
        "calibrate",
        "--measurements",
        measurements.to_str().unwrap(),
        "--json",
        "-o",
        calibrated.to_str().unwrap(),
    ]);
    assert!(
        done.status.success(),
        "{}",
        String::from_utf8_lossy(&done.stderr)
    );
    let report: serde_json::Value = serde_json::from_slice(&done.stdout).expect("JSON");
    assert!(report["residual_before_mm"]["rms"].as_f64().unwrap() > 0.5);
    assert!(report["residual_after_mm"]["worst"].as_f64().unwrap() < 1e-6);
    // In pose space too: the FK of the readings on each machine against the measured poses.
    let pose_error = |key: &str| report[key]["position_mm"]["worst"].as_f64().unwrap();
    assert!(pose_error("pose_residual_before") > 0.5, "{report:#}");
    assert!(pose_error("pose_residual_after") < 1e-6, "{report:#}");
    assert_eq!(report["pose_residual_after"]["fk_failed"], 0);
    let value = |name: &str| {
        report["parameters"]
            .as_array()
            .unwrap()
            .iter()
            .find(|p| p["name"] == name)
            .unwrap()["identified"]
            .as_f64()
            .unwrap()
    };
    assert!((value("joint1_x") - 201.2).abs() < 1e-6);
    assert!((value("joint3_y") - 174.0).abs() < 1e-6);
    // Slideway 1 starts 1 mm further along itself: its carriage reads 1 mm less (divided by
    // the cosine of its 0.17° turn, as the start is held where the nominal line crosses it).
    let u: [f64; 3] = [-0.8, 270.0, 0.5];
    let cosine = u[1] / (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt();
    assert!(
        (value("carriage1_offset") + 1.0 / cosine).abs() < 1e-6,
        "{}",
        value("carriage1_offset")
    );
    assert_eq!(report["unidentifiable"].as_array().unwrap().len(), 3);
    // The written machine reads like the machine as built at fresh poses.
    let fresh = dir.join("fresh.csv");
    std::fs::write(
        &fresh,
        "x_mm,y_mm,z_mm,roll_deg,pitch_deg,yaw_deg\n12,-30,25,4,-2,7\n-50,20,-10,-3,5,-12\n",
    )
    .expect("written");
    let ik = |platform: &Path| {
        let out = trislide(&[
            "--platform",
            platform.to_str().unwrap(),
            "ik",
            "--input",
            fresh.to_str().unwrap(),
        ]);
        String::from_utf8_lossy(&out.stdout)
            .lines()
            .skip(1)
            .map(|l| {
                l.split(',')
                    .take(6)
                    .map(|v| v.parse::<f64>().unwrap())
                    .collect::<Vec<_>>()
            })
            .collect::<Vec<_>>()
    };
    let (want, got) = (ik(&truth), ik(&calibrated));
    assert_eq!(want.len(), 2);
    for (a, b) in want.iter().zip(&got) {
        for k in 0..6 {
            assert!((a[k] - b[k]).abs() < 1e-6, "{a:?} vs {b:?}");
        }
    }
    let text = std::fs::read_to_string(&calibrated).expect("the identified machine");
    assert!(
        text.contains("[explicit]") && text.contains("[offsets]") && text.contains("[mass]"),
        "{text}"
    );
    // A row whose leg 2 reads 2 mm long is named as an outlier (line 8: the header is line
    // 1), and left out on request.
    let mut corrupted = measured.clone();
    let mut cells: Vec<String> = corrupted[7].split(',').map(str::to_owned).collect();
    cells[4] = format!("{}", cells[4].parse::<f64>().unwrap() + 2.0);
    corrupted[7] = cells.join(",");
    std::fs::write(&measurements, corrupted.join("\n") + "\n").expect("written");
    let args = [
        "calibrate",
        "--measurements",
        measurements.to_str().unwrap(),
        "--json",
    ];
    let done = trislide(&args);
    let report: serde_json::Value = serde_json::from_slice(&done.stdout).expect("JSON");
    let lines: Vec<u64> = report["outliers"]
        .as_array()
        .unwrap()
        .iter()
        .map(|o| o["line"].as_u64().unwrap())
        .collect();
    assert_eq!(lines, [8], "{report:#}");
    assert!(String::from_utf8_lossy(&done.stderr).contains("line 8: outlier"));
    let done = trislide(&[&args[..], &["--reject-outliers"]].concat());
    let report: serde_json::Value = serde_json::from_slice(&done.stdout).expect("JSON");
    assert_eq!(report["outliers_rejected"], true);
    assert!(
        report["residual_after_mm"]["worst"].as_f64().unwrap() < 1e-6,
        "{report:#}"
    );
    // Too few rows: a clear error, exit 2.
    std::fs::write(&measurements, measured[..4].join("\n") + "\n").expect("written");
    let done = trislide(&[
        "calibrate",
        "--measurements",
        measurements.to_str().unwrap(),
    ]);
    assert_eq!(done.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&done.stderr).contains("3 measurements"));
    std::fs::remove_dir_all(&dir).ok();
}

/// The three targets on the platform of the machine as built, in its {P}, mm.
const TARGETS: [(&str, [f64; 3]); 3] = [
    ("A", [150.0, 50.0, 80.0]),
    ("B", [-120.0, 100.0, 60.0]),
    ("C", [0.0, -160.0, 100.0]),
];

/// A point of {P} at a home-relative pose (mm, degrees) of a machine with the home height
/// `home_mm`, in {B}, mm.
fn in_base(pose: &[f64], p: &[f64; 3], home_mm: f64) -> [f64; 3] {
    let r = trislide::math::rotation_from_euler(
        pose[3].to_radians(),
        pose[4].to_radians(),
        pose[5].to_radians(),
    );
    let q = r * trislide::math::Vector3::new(p[0], p[1], p[2]);
    [q.x + pose[0], q.y + pose[1], q.z + pose[2] + home_mm]
}

#[test]
fn target_mode_writes_a_machine_that_predicts_the_targets() {
    let dir = std::env::temp_dir().join(format!("trislide-targets-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a folder");
    let (plan, truth, readings) = (
        dir.join("plan.csv"),
        dir.join("as-built.toml"),
        dir.join("readings.csv"),
    );
    std::fs::write(&truth, AS_BUILT).expect("written");
    let path = |p: &Path| p.to_str().unwrap().to_owned();
    assert!(
        trislide(&["calibrate", "plan", "--poses", "30", "-o", &path(&plan)])
            .status
            .success()
    );
    let done = trislide(&[
        "--platform",
        &path(&truth),
        "ik",
        "--input",
        &path(&plan),
        "-o",
        &path(&readings),
    ]);
    assert!(done.status.success() || done.status.code() == Some(1));
    let poses = rows(&plan);
    let joints = rows(&readings);
    let mut lines = vec!["d1_mm,d2_mm,d3_mm,l1_mm,l2_mm,l3_mm,target,px_mm,py_mm,pz_mm".to_owned()];
    let mut measured = Vec::new();
    for (q, p) in joints[1..].iter().zip(&poses[1..]) {
        let pose: Vec<f64> = p.iter().map(|v| v.parse().unwrap()).collect();
        for (name, t) in TARGETS {
            let at = in_base(&pose, &t, 550.0);
            lines.push(format!(
                "{},{name},{},{},{}",
                q[..6].join(","),
                at[0],
                at[1],
                at[2]
            ));
            measured.push(at);
        }
    }
    // One row that does not parse (line 3) and one target 300 mm off (line 11): both named
    // and left out, exit 2.
    let good = lines.clone();
    lines[2] = lines[2].replace(",B,", ",,");
    let mut far: Vec<String> = lines[10].split(',').map(str::to_owned).collect();
    far[7] = format!("{}", far[7].parse::<f64>().unwrap() + 300.0);
    lines[10] = far.join(",");
    let measurements = dir.join("targets.csv");
    std::fs::write(&measurements, lines.join("\n") + "\n").expect("written");
    let calibrated = dir.join("calibrated.toml");
    let done = trislide(&[
        "calibrate",
        "--measurements",
        &path(&measurements),
        "--json",
        "-o",
        &path(&calibrated),
    ]);
    let stderr = String::from_utf8_lossy(&done.stderr);
    assert_eq!(done.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("line 3: target: empty"), "{stderr}");
    assert!(
        stderr.contains("line 11:") && stderr.contains("unreachable on any nearby machine"),
        "{stderr}"
    );
    let report: serde_json::Value = serde_json::from_slice(&done.stdout).expect("JSON");
    assert_eq!(report["mode"], "target");
    assert_eq!(report["bad_rows"], 2);
    assert!(report["target_residual_before_mm"]["rms"].as_f64().unwrap() > 0.3);
    assert!(
        report["target_residual_after_mm"]["worst"]
            .as_f64()
            .unwrap()
            < 1e-5
    );
    // Named in the order first seen: B's first row was the bad one.
    let named = report["targets"].as_array().unwrap();
    let names: Vec<&str> = named.iter().map(|t| t["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["A", "C", "B"]);
    let targets: Vec<[f64; 3]> = TARGETS
        .iter()
        .map(|(name, _)| {
            let t = named.iter().find(|t| t["name"] == *name).unwrap();
            let p = t["position_mm"].as_array().unwrap();
            std::array::from_fn(|a| p[a].as_f64().unwrap())
        })
        .collect();
    // The written machine, in the frame of its joint centres: its FK of the readings places
    // the identified targets where they were measured.
    let text = std::fs::read_to_string(&calibrated).expect("written");
    assert!(
        text.contains("[explicit]") && text.contains("[offsets]"),
        "{text}"
    );
    let fk = trislide(&[
        "--platform",
        &path(&calibrated),
        "fk",
        "--input",
        &path(&readings),
    ]);
    assert!(fk.status.success() || fk.status.code() == Some(1));
    let fk_rows: Vec<Vec<f64>> = String::from_utf8_lossy(&fk.stdout)
        .lines()
        .skip(1)
        .map(|l| l.split(',').take(6).map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(fk_rows.len(), poses.len() - 1);
    let mut worst: f64 = 0.0;
    for (k, pose) in fk_rows.iter().enumerate() {
        for (t, target) in targets.iter().enumerate() {
            let got = in_base(pose, target, 550.0);
            let want = measured[3 * k + t];
            for a in 0..3 {
                worst = worst.max((got[a] - want[a]).abs());
            }
        }
    }
    assert!(
        worst < 1e-3,
        "the written machine puts a target {worst} mm off"
    );
    // Without the bad rows, a free frame: the tracker 2 m away and turned 30°; the frame is
    // found and reported.
    let turned: Vec<String> = good
        .iter()
        .enumerate()
        .map(|(k, l)| {
            if k == 0 {
                return l.clone();
            }
            let c: Vec<&str> = l.split(',').collect();
            let p: Vec<f64> = c[7..10].iter().map(|v| v.parse().unwrap()).collect();
            // {M} is {B} turned 30° about z, its origin at (2000, -500, 100) mm of {B}.
            let (s, cs) = 30f64.to_radians().sin_cos();
            let (x, y, z) = (p[0] - 2000.0, p[1] + 500.0, p[2] - 100.0);
            format!(
                "{},{},{},{},{}",
                c[..7].join(","),
                cs * x + s * y,
                -s * x + cs * y,
                z,
                ""
            )
            .trim_end_matches(',')
            .to_owned()
        })
        .collect();
    std::fs::write(&measurements, turned.join("\n") + "\n").expect("written");
    let done = trislide(&[
        "calibrate",
        "--measurements",
        &path(&measurements),
        "--frame",
        "free",
        "--json",
    ]);
    assert!(
        done.status.success(),
        "{}",
        String::from_utf8_lossy(&done.stderr)
    );
    let report: serde_json::Value = serde_json::from_slice(&done.stdout).expect("JSON");
    let frame = &report["frame"];
    eprintln!("{frame}");
    assert!(
        (frame["yaw_deg"].as_f64().unwrap() - 30.0).abs() < 0.6,
        "{frame}"
    );
    for (key, want) in [("x_mm", 2000.0), ("y_mm", -500.0), ("z_mm", 100.0)] {
        // The frame's origin is 2 m from the machine: the base held at nominal (build
        // errors of a millimetre and 0.2°) moves it by up to 2000 × 0.004.
        assert!(
            (frame[key].as_f64().unwrap() - want).abs() < 10.0,
            "{key}: {frame}"
        );
    }
    assert!(
        report["target_residual_after_mm"]["worst"]
            .as_f64()
            .unwrap()
            < 1e-5
    );
    assert_eq!(report["unidentifiable"].as_array().unwrap().len(), 9);
    std::fs::remove_dir_all(&dir).ok();
}
