//! `trislide design` as a user runs it.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::needless_range_loop)]

use std::path::PathBuf;
use std::process::{Command, Output};

fn trislide(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_trislide"))
        .args(args)
        .output()
        .expect("trislide runs")
}

fn paper_plan() -> String {
    format!(
        "{}/../../plans/paper-table3.toml",
        env!("CARGO_MANIFEST_DIR")
    )
}

fn temp_plan(name: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("trislide-design-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn paper_plan_json_has_the_documented_shape() {
    let out = trislide(&["design", &paper_plan(), "--json"]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let runs = v["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 9);
    assert_eq!(runs[0]["factors"]["A"], 300.0);
    assert_eq!(runs[4]["factors"]["C"], 600.0);
    // Every run of the paper's plan has X = 2 · 155.885 mm and Y = 270 mm.
    for r in runs {
        assert!((r["spans"]["x"].as_f64().unwrap() - 311.769).abs() < 1e-3);
        assert!((r["spans"]["y"].as_f64().unwrap() - 270.0).abs() < 1e-6);
    }
    // Table 4's layout: the mean η of each factor's levels; A1 = (η1 + η2 + η3) / 3.
    let eta = |i: usize| runs[i]["eta"].as_f64().unwrap();
    let a1 = v["effects"]["A"][0].as_f64().unwrap();
    assert!((a1 - (eta(0) + eta(1) + eta(2)) / 3.0).abs() < 1e-12);
    assert_eq!(v["effects"]["D"].as_array().unwrap().len(), 3);
    assert_eq!(v["optimum"]["levels"]["A"], 1);
    assert_eq!(v["optimum"]["levels"]["D"], 3);
    let anova = v["anova"].as_array().unwrap();
    assert_eq!(anova.len(), 5);
    assert_eq!(anova.iter().filter(|r| r["pooled"] == true).count(), 1);
    assert!(v["optimum"]["confirmation"]["eta"].as_f64().is_some());
    assert!(v["optimum"]["predicted"].as_f64().is_some());
}

#[test]
fn rounds_move_the_levels() {
    let out = trislide(&["design", &paper_plan(), "--rounds", "2", "--json"]);
    assert_eq!(out.status.code(), Some(0));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let rounds = v["rounds"].as_array().unwrap();
    assert_eq!(rounds.len(), 2);
    // Round 1's best A is its first level, 300 mm: round 2's levels are 250, 300, 350.
    let second = &rounds[1]["runs"].as_array().unwrap();
    let a_levels: std::collections::BTreeSet<i64> = second
        .iter()
        .map(|r| r["factors"]["A"].as_f64().unwrap().round() as i64)
        .collect();
    assert_eq!(
        a_levels.into_iter().collect::<Vec<_>>(),
        vec![250, 300, 350]
    );
    assert_eq!(
        v["runs"], rounds[1]["runs"],
        "the top level is the last round"
    );
}

#[test]
fn bad_plans_are_clear_errors() {
    let good = std::fs::read_to_string(paper_plan()).unwrap();
    let cases = [
        (
            "array.toml",
            good.replace("array = \"L9\"", "array = \"L7\""),
            "unknown array",
        ),
        (
            "key.toml",
            good.replace("key = \"base_height_mm\"", "key = \"base_mm\""),
            "base_mm",
        ),
        (
            "levels.toml",
            good.replace("levels = [500, 550, 600]", "levels = [500, 550]"),
            "levels",
        ),
        (
            "unknown.toml",
            good.replace("[weights]", "[weights]\nspeed = 3"),
            "unknown field",
        ),
        (
            "base.toml",
            good.replace("base = \"paper-optimum\"", "base = \"missing.toml\""),
            "missing.toml",
        ),
    ];
    for (name, text, needle) in cases {
        let path = temp_plan(name, &text);
        let out = trislide(&["design", path.to_str().unwrap()]);
        assert_eq!(out.status.code(), Some(2), "{name}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(name) && err.contains(needle), "{name}: {err}");
    }
    // A level that makes an invalid machine is a reported run, not a crash.
    let path = temp_plan(
        "invalid.toml",
        &good.replace("levels = [270, 300, 330]", "levels = [270, 300, 3000]"),
    );
    let out = trislide(&["design", path.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(0));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("invalid design"), "{text}");
}

/// The pictures are written as the extension says, and a wrong extension is bad input.
/// `workspace KIND --resolution 20 --plot PATH`.
fn workspace_plot(kind: &str, path: &std::path::Path) -> Output {
    trislide(&[
        "workspace",
        kind,
        "--resolution",
        "20",
        "--plot",
        path.to_str().unwrap(),
    ])
}

#[test]
fn pictures_are_svg_or_png() {
    let dir = std::env::temp_dir().join(format!("trislide-plots-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let svg = dir.join("effects.svg");
    let png = dir.join("slices.png");
    let dex = dir.join("dexterity.svg");
    let out = trislide(&["design", &paper_plan(), "--plot", svg.to_str().unwrap()]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.contains("<svg") && text.contains("platform_height"));
    let out = workspace_plot("volume", &png);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    // The same figure as SVG gives the picture's size; the PNG decodes to it, drawn on white,
    // with the home cell's green (the largest margin) and the edge cells' red among its pixels.
    let svg_slices = dir.join("slices.svg");
    let out = workspace_plot("volume", &svg_slices);
    assert_eq!(out.status.code(), Some(0));
    let text = std::fs::read_to_string(&svg_slices).unwrap();
    let attribute = |name: &str| -> u32 {
        let start = text.find(&format!("{name}=\"")).unwrap() + name.len() + 2;
        text[start..].split('"').next().unwrap().parse().unwrap()
    };
    let decoder = png::Decoder::new(std::io::Cursor::new(&bytes));
    let mut reader = decoder.read_info().unwrap();
    let mut pixels = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut pixels).unwrap();
    assert_eq!(
        (info.width, info.height),
        (attribute("width"), attribute("height"))
    );
    assert_eq!(info.color_type, png::ColorType::Rgb);
    let rgb: Vec<[u8; 3]> = pixels[..info.buffer_size()]
        .chunks_exact(3)
        .map(|p| [p[0], p[1], p[2]])
        .collect();
    let white = rgb.iter().filter(|p| **p == [255, 255, 255]).count();
    assert!(
        white > rgb.len() / 3,
        "{white} white pixels of {}",
        rgb.len()
    );
    assert!(
        rgb.iter().any(|p| p[1] > 180 && p[0] < 60 && p[2] < 80),
        "no green"
    );
    assert!(
        rgb.iter().any(|p| p[0] > 230 && p[1] < 60 && p[2] < 80),
        "no red"
    );
    let out = workspace_plot("dexterity", &dex);
    assert_eq!(out.status.code(), Some(0));
    assert!(std::fs::read_to_string(&dex).unwrap().contains("<svg"));
    let out = trislide(&["design", &paper_plan(), "--plot", "effects.jpg"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains(".svg or .png"));
}

#[test]
fn optimise_reports_the_continuous_optimum() {
    let out = trislide(&["design", &paper_plan(), "--optimise", "--json"]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let c = &v["continuous"];
    assert!(c["improvement_over_taguchi"].as_f64().unwrap() >= -1e-9);
    assert!(
        c["optimum"]["eta"].as_f64().unwrap()
            >= v["optimum"]["confirmation"]["eta"].as_f64().unwrap() - 1e-9
    );
    assert!(c["taguchi_shift"]["A"].is_number());
}

/// A plan may give its base machine inline and its weights as a list of six.
#[test]
fn inline_base_and_weight_list() {
    let path = temp_plan(
        "inline.toml",
        "array = \"L4\"\nweights = [1, 1, 1, 1, 1, 0.5]\n[base]\nplatform_height_mm = 300\n\
         base_height_mm = 1050\nhome_height_mm = 550\nleg_stroke_mm = 330\nslide_range_mm = 270\n\
         [[factors]]\nname = \"rho\"\nkey = \"platform_height_mm\"\nlevels = [280, 320]\n",
    );
    let out = trislide(&["design", path.to_str().unwrap(), "--json"]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["weights"][5], 0.5);
    assert_eq!(v["runs"].as_array().unwrap().len(), 4);
    assert_eq!(v["runs"][2]["factors"]["rho"], 320.0);
}
