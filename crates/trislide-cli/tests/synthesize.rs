//! `trislide synthesize` as a user runs it: the front CSV, the plot, JSON, a chosen design
//! written as a description that loads, and the errors of a spec no design meets.

use std::process::Command;

fn trislide(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_trislide"))
        .args(args)
        .output()
        .expect("trislide runs")
}

const SPEC: &str = r#"
base = "paper-optimum"
population = 24
generations = 8
[variables]
base_height_mm = [800, 1300]
home_height_mm = [400, 700]
leg_stroke_mm = [200, 400]
[requirements]
box = { z_mm = [-60, 60], roll_deg = [-8, 8], points = 3 }
[objectives]
minimise = ["leg_stroke_mm", "footprint_mm"]
maximise = ["home_height_mm"]
"#;

#[test]
fn front_plot_json_and_a_chosen_design() {
    let dir = std::env::temp_dir().join(format!("trislide-synthesize-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a folder");
    let path = |name: &str| dir.join(name).to_str().unwrap().to_owned();
    std::fs::write(path("spec.toml"), SPEC).expect("written");
    let done = trislide(&[
        "synthesize",
        &path("spec.toml"),
        "-o",
        &path("front.csv"),
        "--plot",
        &path("front.svg"),
    ]);
    let stderr = String::from_utf8_lossy(&done.stderr);
    assert!(done.status.success(), "{stderr}");
    assert!(stderr.contains("designs on the front of spec"), "{stderr}");
    let text = std::fs::read_to_string(path("front.csv")).expect("the front");
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some(
            "base_height_mm,home_height_mm,leg_stroke_mm,leg_stroke_mm,footprint_mm,home_height_mm,binding"
        )
    );
    let rows: Vec<Vec<String>> = lines
        .map(|l| {
            let mut reader = csv::ReaderBuilder::new()
                .has_headers(false)
                .from_reader(l.as_bytes());
            reader
                .records()
                .next()
                .unwrap()
                .unwrap()
                .iter()
                .map(str::to_owned)
                .collect()
        })
        .collect();
    assert!(rows.len() >= 3, "{text}");
    for row in &rows {
        let base: f64 = row[0].parse().unwrap();
        assert!((800.0..=1300.0).contains(&base));
        assert_eq!(row[2], row[3]);
        assert_eq!(row[1], row[5]);
        assert!(row[6].starts_with("pose "), "{row:?}");
    }
    let svg = std::fs::read_to_string(path("front.svg")).expect("the plot");
    assert!(svg.contains("<svg") && svg.contains("paper optimum"));

    // JSON: the same front for the same seed.
    let done = trislide(&["synthesize", &path("spec.toml"), "--json"]);
    assert!(done.status.success());
    let json: serde_json::Value = serde_json::from_slice(&done.stdout).expect("JSON");
    let designs = json["designs"].as_array().unwrap();
    assert_eq!(designs.len(), rows.len());
    let first: f64 = rows[0][2].parse().unwrap();
    assert!((designs[0]["variables"]["leg_stroke_mm"].as_f64().unwrap() - first).abs() < 1e-9);

    // The shortest stroke, as a machine file that loads and reaches the box.
    let done = trislide(&[
        "synthesize",
        &path("spec.toml"),
        "--pick",
        "min:leg_stroke_mm",
        "-o",
        &path("chosen.toml"),
    ]);
    assert!(
        done.status.success(),
        "{}",
        String::from_utf8_lossy(&done.stderr)
    );
    let least = rows
        .iter()
        .map(|r| r[2].parse::<f64>().unwrap())
        .fold(f64::INFINITY, f64::min);
    let chosen = trislide::Machine::from_path(path("chosen.toml")).expect("a machine");
    let g = chosen.platform.symmetric_geometry().expect("symmetric");
    assert!((g.leg_stroke * 1000.0 - least).abs() < 1e-6);
    assert!(chosen.dynamics.is_some(), "the base's tables are kept");
    let ik = trislide(&["--platform", &path("chosen.toml"), "ik", "0,0,60,8,0,0"]);
    assert!(
        ik.status.success(),
        "{}",
        String::from_utf8_lossy(&ik.stdout)
    );
    let done = trislide(&[
        "synthesize",
        &path("spec.toml"),
        "--pick",
        "knee",
        "-o",
        &path("knee.toml"),
    ]);
    assert!(done.status.success());
    let done = trislide(&["synthesize", &path("spec.toml"), "--pick", "min:volume"]);
    assert_eq!(done.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&done.stderr).contains("not an objective of the spec"));

    // No design in the bounds reaches the box: exit 2 with what the closest missed.
    std::fs::write(
        path("tight.toml"),
        SPEC.replace("leg_stroke_mm = [200, 400]", "leg_stroke_mm = [60, 80]"),
    )
    .expect("written");
    let done = trislide(&["synthesize", &path("tight.toml")]);
    assert_eq!(done.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&done.stderr);
    assert!(
        stderr.contains("no design within the bounds meets every requirement")
            && stderr.contains("reach:"),
        "{stderr}"
    );
    std::fs::remove_dir_all(&dir).ok();
}
