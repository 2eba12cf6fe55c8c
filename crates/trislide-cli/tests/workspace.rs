//! `trislide workspace` as a user runs it.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::needless_range_loop)]

use std::process::{Command, Output};

fn trislide(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_trislide"))
        .args(args)
        .output()
        .expect("trislide runs")
}

fn json(o: &Output) -> serde_json::Value {
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_slice(&o.stdout).unwrap()
}

#[test]
fn ranges_json_has_the_documented_shape_and_values() {
    let v = json(&trislide(&["workspace", "--json"]));
    let x = &v["axes"]["x"];
    let x_max = 135.0 / 30f64.to_radians().cos();
    assert!((x["plus"].as_f64().unwrap() - x_max).abs() < 1e-6);
    assert!(
        (x["minus"].as_f64().unwrap() - x_max).abs() < 1e-6,
        "minus is a magnitude"
    );
    let y = &v["axes"]["y"];
    assert!((y["plus"].as_f64().unwrap() - 135.0).abs() < 1e-6);
    assert_eq!(y["plus_limit"], "d1_max");
    assert_eq!(y["minus_limit"], "d1_min");
    for axis in ["x", "y", "z", "roll", "pitch", "yaw"] {
        let a = &v["axes"][axis];
        for key in ["plus", "minus", "plus_limit", "minus_limit"] {
            assert!(!a[key].is_null(), "{axis}.{key}");
        }
    }
    let yaw = v["axes"]["yaw"]["plus"].as_f64().unwrap();
    assert!((yaw - (0.135f64 / 0.2).asin().to_degrees()).abs() < 1e-6);
    // The pitch range passes the parallel singularity at +57.53° (the library's tests check
    // where); no other end does.
    let pitch = v["axes"]["pitch"]["plus_singular_at"].as_f64().unwrap();
    assert!((pitch - 57.53).abs() < 0.01, "{pitch}");
    assert!(pitch < v["axes"]["pitch"]["plus"].as_f64().unwrap());
    assert!(v["axes"]["pitch"]["minus_singular_at"].is_null());
    assert!(v["axes"]["x"]["plus_singular_at"].is_null());
    let text = String::from_utf8(trislide(&["workspace"]).stdout).unwrap();
    assert!(
        text.contains("155.885") && text.contains("135.000"),
        "{text}"
    );
    assert!(
        text.contains("pitch +: passes a parallel singularity at +57.529 deg"),
        "{text}"
    );
}

#[test]
fn volume_and_point_clouds() {
    let dir = std::env::temp_dir().join(format!("trislide-ws-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("cloud.csv");
    let ply = dir.join("cloud.ply");
    let a = json(&trislide(&[
        "workspace",
        "volume",
        "--resolution",
        "20",
        "--json",
        "--points",
        csv.to_str().unwrap(),
    ]));
    let b = json(&trislide(&[
        "workspace",
        "volume",
        "--resolution",
        "20",
        "--json",
        "--points",
        ply.to_str().unwrap(),
    ]));
    assert_eq!(a, b);
    let n = a["reachable_cells"].as_u64().unwrap() as usize;
    let litres = a["volume_l"].as_f64().unwrap();
    assert!(
        (litres - n as f64 * 8e-3).abs() < 1e-9,
        "20 mm cells are 8 ml each"
    );
    let csv_text = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(csv_text.lines().next(), Some("x_mm,y_mm,z_mm"));
    assert_eq!(csv_text.lines().count(), n + 1);
    let ply_text = std::fs::read_to_string(&ply).unwrap();
    assert!(ply_text.starts_with("ply\nformat ascii 1.0\n"));
    assert!(ply_text.contains(&format!("element vertex {n}\n")));
    let bad = trislide(&["workspace", "volume", "--points", "cloud.txt"]);
    assert_eq!(bad.status.code(), Some(2));
    let bad = trislide(&["workspace", "volume", "--resolution", "0"]);
    assert_eq!(bad.status.code(), Some(2));
    let bad = trislide(&["workspace", "volume", "--orientation", "1,2"]);
    assert_eq!(bad.status.code(), Some(2));
}

#[test]
fn orientation_and_dexterity_run() {
    let o = json(&trislide(&[
        "workspace",
        "orientation",
        "--resolution",
        "6",
        "--json",
    ]));
    assert!(o["reachable_cells"].as_u64().unwrap() > 0);
    let d = json(&trislide(&[
        "workspace",
        "dexterity",
        "--resolution",
        "20",
        "--json",
    ]));
    let least = d["workspace_least"]["inverse_condition"].as_f64().unwrap();
    let slice = d["slice_least"]["inverse_condition"].as_f64().unwrap();
    assert!(least > 0.0 && least <= slice && slice <= 1.0);
}

#[test]
fn singularity_command_classifies() {
    let home = trislide(&["singularity", "0,0,0,0,0,0", "--json"]);
    assert_eq!(home.status.code(), Some(0));
    let v: serde_json::Value = serde_json::from_slice(&home.stdout).unwrap();
    assert_eq!(v["kind"], "regular");
    assert!(v["inverse_condition"].as_f64().unwrap() > 0.1);
    let flat = trislide(&["singularity", "0,0,-550,0,0,0", "--json"]);
    assert_eq!(flat.status.code(), Some(1));
    let v: serde_json::Value = serde_json::from_slice(&flat.stdout).unwrap();
    assert_eq!(v["kind"], "parallel");
    let bad = trislide(&["singularity", "0,0,nan,0,0,0"]);
    assert_eq!(bad.status.code(), Some(2));
}
