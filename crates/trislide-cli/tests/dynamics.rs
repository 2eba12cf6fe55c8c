//! `trislide dynamics` and `trislide simulate` run as a user runs them.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::needless_range_loop)]

use std::path::PathBuf;
use std::process::{Command, Output};

use trislide::dynamics::inverse_dynamics;
use trislide::motion::{Motion, Sinusoid};
use trislide_cli::shared::machine::load_machine;

fn trislide(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_trislide"))
        .args(args)
        .output()
        .expect("the trislide binary runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("trislide-dyn-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn repo(path: &str) -> String {
    format!("{}/../../{path}", env!("CARGO_MANIFEST_DIR"))
}

fn read_csv(path: &PathBuf) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_owned)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(str::to_owned).collect())
        .collect();
    (header, rows)
}

/// The per-sample CSV: the header, one row per sample, and forces equal to the library's for
/// the same motion (the built-in machine's [mass] and [friction]).
#[test]
fn dynamics_writes_every_sample_as_the_library_computes_it() {
    let out_path = temp("forces.csv");
    let out = trislide(&[
        "dynamics",
        "--motion",
        "z:30:1",
        "--motion",
        "pitch:5:0.5",
        "--duration",
        "2",
        "-o",
        out_path.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let summary = String::from_utf8_lossy(&out.stdout);
    assert!(
        summary.contains("leg1") && summary.contains("rms"),
        "{summary}"
    );
    let (header, rows) = read_csv(&out_path);
    assert_eq!(
        header.join(","),
        "t_s,d1_mm,d2_mm,d3_mm,l1_mm,l2_mm,l3_mm,d1_mm_s,d2_mm_s,d3_mm_s,l1_mm_s,l2_mm_s,l3_mm_s,\
         d1_mm_s2,d2_mm_s2,d3_mm_s2,l1_mm_s2,l2_mm_s2,l3_mm_s2,slide1_N,slide2_N,slide3_N,leg1_N,\
         leg2_N,leg3_N,power_W,flags"
    );
    assert_eq!(rows.len(), 2001);
    let machine = load_machine(None).unwrap();
    let model = *machine.dynamics().unwrap();
    let motion = Motion {
        sines: vec![
            Sinusoid {
                axis: 2,
                amplitude: 0.03,
                frequency: 1.0,
                phase: 0.0,
                offset: 0.0,
            },
            Sinusoid {
                axis: 4,
                amplitude: 5f64.to_radians(),
                frequency: 0.5,
                phase: 0.0,
                offset: 0.0,
            },
        ],
        ..Motion::default()
    };
    for k in [0, 333, 1000, 1999] {
        let row: Vec<f64> = rows[k][..26].iter().map(|v| v.parse().unwrap()).collect();
        let id =
            inverse_dynamics(&machine.platform, &model, &motion.sample(row[0]).state()).unwrap();
        for j in 0..6 {
            assert!((row[1 + j] - id.joints.to_array()[j] * 1000.0).abs() < 1e-9);
            assert!((row[19 + j] - id.efforts()[j]).abs() < 1e-9 * id.efforts()[j].abs().max(1.0));
        }
        assert!((row[25] - id.power()).abs() < 1e-9 * id.power().abs().max(1.0));
    }
}

/// The joint reactions file: at rest at home, the three spherical forces hold the platform's
/// weight, and the revolute moments have no component along their slideways.
#[test]
fn reactions_hold_the_platform() {
    let path = temp("reactions.csv");
    let out = trislide(&[
        "dynamics",
        "--motion",
        "z:0:1",
        "--duration",
        "0.01",
        "--reactions",
        path.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let (header, rows) = read_csv(&path);
    assert_eq!(header.len(), 28);
    assert_eq!(header[1], "sph1_x_N");
    assert_eq!(header[27], "rev3_mz_Nm");
    let machine = load_machine(None).unwrap();
    let weight = machine.dynamics().unwrap().mass.platform_mass * 9.80665;
    for row in &rows {
        let v: Vec<f64> = row.iter().map(|x| x.parse().unwrap()).collect();
        let fz = v[3] + v[6] + v[9];
        assert!((fz - weight).abs() < 1e-9 * weight, "{fz} vs {weight}");
        let fx = v[1] + v[4] + v[7];
        assert!(fx.abs() < 1e-9 * weight);
        for (leg, s) in machine.platform.slideways().iter().enumerate() {
            let m = trislide::math::Vector3::new(v[19 + 3 * leg], v[20 + 3 * leg], v[21 + 3 * leg]);
            assert!(m.dot(&s.direction).abs() < 1e-9 * m.norm().max(1.0));
        }
    }
}

/// A trajectory CSV with only poses: rates and accelerations are estimated, the forces come
/// out close to those of the exact derivatives; a bad row is reported with its line and the
/// rest is done (exit 2).
#[test]
fn trajectory_csv_with_estimated_derivatives_and_a_bad_row() {
    let motion = Motion {
        sines: vec![Sinusoid {
            axis: 2,
            amplitude: 0.03,
            frequency: 1.0,
            phase: 0.0,
            offset: 0.0,
        }],
        ..Motion::default()
    };
    let mut text = String::from("t_s,x_mm,y_mm,z_mm,roll_deg,pitch_deg,yaw_deg\n");
    for k in 0..=1000 {
        let s = motion.sample(k as f64 / 500.0);
        let p = s.pose.to_mm_deg();
        text.push_str(&format!(
            "{},{},{},{},{},{},{}\n",
            s.t, p[0], p[1], p[2], p[3], p[4], p[5]
        ));
    }
    let good = temp("trajectory.csv");
    std::fs::write(&good, &text).unwrap();
    let out_path = temp("trajectory-forces.csv");
    let out = trislide(&[
        "dynamics",
        "--trajectory",
        good.to_str().unwrap(),
        "--no-friction",
        "-o",
        out_path.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let (_, rows) = read_csv(&out_path);
    assert_eq!(rows.len(), 1001);
    let machine = load_machine(None).unwrap();
    let mut model = *machine.dynamics().unwrap();
    model.friction = Default::default();
    // Step 2 ms, ω = 2π: acceleration error ≤ A ω⁴ h²/12 ≈ 1.6e-5 m/s² inside: forces to 0.1 N.
    for k in [1, 250, 500, 999] {
        let row: Vec<f64> = rows[k][..26].iter().map(|v| v.parse().unwrap()).collect();
        let id =
            inverse_dynamics(&machine.platform, &model, &motion.sample(row[0]).state()).unwrap();
        for j in 3..6 {
            assert!(
                (row[19 + j] - id.efforts()[j]).abs() < 0.1,
                "row {k}: {} vs {}",
                row[19 + j],
                id.efforts()[j]
            );
        }
    }
    // One bad row among them.
    let bad_text = text.replacen("\n0.5,", "\n0.5x,", 1);
    let bad = temp("trajectory-bad.csv");
    std::fs::write(&bad, bad_text).unwrap();
    let out = trislide(&["dynamics", "--trajectory", bad.to_str().unwrap(), "--json"]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(stderr(&out).contains("line 252"), "{}", stderr(&out));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["samples"], 1000);
    assert_eq!(v["bad_rows"], 1);
}

/// Flags: a sample outside the workspace, and ratings exceeded (a description with small
/// ratings), give exit status 1 and say which.
#[test]
fn flags_and_ratings() {
    let out_path = temp("flagged.csv");
    let out = trislide(&[
        "dynamics",
        "--motion",
        "z:250:0.5",
        "--duration",
        "2",
        "-o",
        out_path.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(v["unreachable_samples"].as_u64().unwrap() > 0);
    let (_, rows) = read_csv(&out_path);
    assert!(rows.iter().any(|r| r[26].contains("unreachable:l1_max")));

    let text = std::fs::read_to_string(repo("platforms/paper-optimum.toml"))
        .unwrap()
        .replace("leg_peak_force_N = 6000.0", "leg_peak_force_N = 700.0");
    let weak = temp("weak.toml");
    std::fs::write(&weak, text).unwrap();
    let out = trislide(&[
        "-p",
        weak.to_str().unwrap(),
        "dynamics",
        "--motion",
        "z:30:1",
        "--duration",
        "1",
        "--json",
    ]);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let leg1 = &v["actuators"][3];
    assert_eq!(leg1["actuator"], "leg1");
    assert!(
        leg1["exceeded"]
            .as_array()
            .unwrap()
            .iter()
            .any(|e| e == "peak force")
    );
    assert_eq!(v["actuators"][0]["exceeded"].as_array().unwrap().len(), 0);
}

#[test]
fn bad_input_is_named() {
    for (args, needle) in [
        (vec!["dynamics", "--motion", "w:1:1"], "axis 'w'"),
        (vec!["dynamics", "--motion", "z:abc:1"], "amplitude"),
        (
            vec!["dynamics", "--motion", "move:0,0,10:1"],
            "expected 6 numbers",
        ),
        (vec!["dynamics"], "no motion"),
        (
            vec!["dynamics", "--motion", "z:1:1", "--rate", "0"],
            "--rate",
        ),
        (
            vec!["simulate", "--motion", "z:1:1", "--step", "0"],
            "--step",
        ),
    ] {
        let out = trislide(&args);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {}", stderr(&out));
        assert!(stderr(&out).contains(needle), "{args:?}: {}", stderr(&out));
    }
    // A description without [mass].
    let text = std::fs::read_to_string(repo("platforms/paper-optimum.toml")).unwrap();
    let cut = text.split("\n# Dynamics").next().unwrap();
    let bare = temp("bare.toml");
    std::fs::write(&bare, cut).unwrap();
    let out = trislide(&[
        "-p",
        bare.to_str().unwrap(),
        "dynamics",
        "--motion",
        "z:1:1",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("no [mass] table"), "{}", stderr(&out));
    // A bad mass value names its key.
    let negative = text.replace("rod_kg = 3.0", "rod_kg = -3.0");
    let bad = temp("negative.toml");
    std::fs::write(&bad, negative).unwrap();
    let out = trislide(&["-p", bad.to_str().unwrap(), "describe"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("mass.rod_kg"), "{}", stderr(&out));
}

/// The shipped motion file runs; simulate with computed torque tracks it; the efforts the
/// dynamics writes (friction off), fed back open loop, reproduce the motion.
#[test]
fn motion_file_simulate_and_efforts_round_trip() {
    let file = repo("motions/heave-and-roll.toml");
    let out = trislide(&["dynamics", "--motion-file", &file, "--json"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["samples"], 6001);

    let out = trislide(&[
        "simulate",
        "--motion-file",
        &file,
        "--start-offset",
        "5,0,-5,0,1,0",
        "--json",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(v["worst_tracking_error_mm"].as_f64().unwrap() > 4.0);
    assert!(v["final_tracking_error_mm"].as_f64().unwrap() < 1e-3, "{v}");

    let forces = temp("roundtrip-forces.csv");
    let out = trislide(&[
        "dynamics",
        "--motion",
        "z:20:1",
        "--motion",
        "roll:3:0.7",
        "--duration",
        "2",
        "--no-friction",
        "-o",
        forces.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let sim = temp("roundtrip-sim.csv");
    let text = std::fs::read_to_string(repo("platforms/paper-optimum.toml")).unwrap();
    let frictionless = text
        .split("\n# ASSUMED friction")
        .next()
        .unwrap()
        .to_owned()
        + "\n[actuators]\nleg_peak_force_N = 6000.0\n";
    let machine = temp("frictionless.toml");
    std::fs::write(&machine, frictionless).unwrap();
    let out = trislide(&[
        "-p",
        machine.to_str().unwrap(),
        "simulate",
        "--controller",
        "efforts",
        "--efforts",
        forces.to_str().unwrap(),
        "--motion",
        "z:20:1",
        "--motion",
        "roll:3:0.7",
        "--duration",
        "1",
        "-o",
        sim.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    // Efforts sampled at 1 kHz and interpolated linearly: the motion is followed to 0.05 mm.
    assert!(v["worst_tracking_error_mm"].as_f64().unwrap() < 0.05, "{v}");
    let (header, rows) = read_csv(&sim);
    assert_eq!(header[0], "t_s");
    assert_eq!(header.last().unwrap(), "tracking_error_mm");
    assert_eq!(rows.len(), 1001);
}

/// Without --output the rows go to standard output and the summary to standard error, so the
/// command pipes like the batch commands.
#[test]
fn rows_go_to_standard_output_by_default() {
    let out = trislide(&["dynamics", "--motion", "z:30:1", "--duration", "0.1"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let text = String::from_utf8_lossy(&out.stdout);
    let mut lines = text.lines();
    assert!(lines.next().unwrap().starts_with("t_s,d1_mm,"));
    assert_eq!(lines.count(), 101);
    assert!(stderr(&out).contains("peak N"), "{}", stderr(&out));
    let out = trislide(&["cue", "--scenario", "braking", "--rate", "100"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert!(String::from_utf8_lossy(&out.stdout).starts_with("t_s,x_mm,"));
}
