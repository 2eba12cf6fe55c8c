//! The `trislide` command run as a user runs it: arguments, files, exit status, output.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::needless_range_loop)]

use std::io::Write;
use std::path::PathBuf;
use std::process::{Command, Output, Stdio};

use trislide::{Platform, Pose, inverse_kinematics};

fn trislide(args: &[&str], stdin: Option<&str>) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_trislide"))
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the trislide binary runs");
    {
        let mut input = child.stdin.take().expect("stdin");
        if let Some(text) = stdin {
            // A command that refuses its arguments exits without reading its input: the pipe
            // may then close before all of it is written.
            match input.write_all(text.as_bytes()) {
                Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => {}
                other => other.expect("write stdin"),
            }
        }
    }
    child.wait_with_output().expect("trislide finishes")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn temp_file(name: &str, contents: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("trislide-cli-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join(name);
    std::fs::write(&path, contents).expect("write temp file");
    path
}

fn json(o: &Output) -> serde_json::Value {
    serde_json::from_str(&stdout(o)).unwrap_or_else(|e| panic!("{e}: {}", stdout(o)))
}

fn platform_file(name: &str) -> String {
    format!("{}/../../platforms/{name}", env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn describe_shows_the_default_machine() {
    let out = trislide(&["describe", "--json"], None);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let v = json(&out);
    assert_eq!(v["name"], "paper-optimum");
    assert!((v["r_p_mm"].as_f64().unwrap() - 200.0).abs() < 1e-9);
    assert!((v["r_s_mm"].as_f64().unwrap() - 350.0).abs() < 1e-9);
    let home_leg = 150f64.hypot(550.0);
    assert!((v["leg_length_mm"]["min"].as_f64().unwrap() - (home_leg - 165.0)).abs() < 1e-9);
    assert!((v["leg_length_mm"]["max"].as_f64().unwrap() - (home_leg + 165.0)).abs() < 1e-9);
    assert!((v["home"]["joints"]["l2_mm"].as_f64().unwrap() - home_leg).abs() < 1e-9);
    assert!((v["home"]["joints"]["d3_mm"].as_f64().unwrap() - 135.0).abs() < 1e-9);
    let text = stdout(&trislide(&["describe"], None));
    assert!(text.contains("r_p            200.000 mm"), "{text}");
    assert!(text.contains("405.088 .. 735.088 mm"), "{text}");
}

#[test]
fn shipped_platforms_load() {
    let out = trislide(
        &[
            "--platform",
            &platform_file("paper-round3.toml"),
            "describe",
            "--json",
        ],
        None,
    );
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let v = json(&out);
    assert_eq!(v["name"], "paper-round3");
    assert!((v["r_p_mm"].as_f64().unwrap() - 2.0 * 230.0 / 3.0).abs() < 1e-9);
    let stroke =
        v["leg_length_mm"]["max"].as_f64().unwrap() - v["leg_length_mm"]["min"].as_f64().unwrap();
    assert!((stroke - 400.0).abs() < 1e-9);
    // The built-in name works without a file, and the file equals the built-in default.
    let by_name = json(&trislide(
        &["describe", "--json", "-p", "paper-round3"],
        None,
    ));
    assert_eq!(by_name, v);
    let file = json(&trislide(
        &[
            "describe",
            "--json",
            "-p",
            &platform_file("paper-optimum.toml"),
        ],
        None,
    ));
    assert_eq!(file, json(&trislide(&["describe", "--json"], None)));
}

#[test]
fn ik_of_one_pose_matches_the_library() {
    let out = trislide(&["ik", "-20,10,30,2,-3,15", "--json"], None);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let v = json(&out);
    let expected = inverse_kinematics(
        &Platform::paper_optimum(),
        &Pose::from_mm_deg([-20.0, 10.0, 30.0, 2.0, -3.0, 15.0]),
    )
    .unwrap()
    .joints
    .to_mm();
    for (k, name) in ["d1_mm", "d2_mm", "d3_mm", "l1_mm", "l2_mm", "l3_mm"]
        .iter()
        .enumerate()
    {
        assert!(
            (v["joints"][name].as_f64().unwrap() - expected[k]).abs() < 1e-9,
            "{name}"
        );
    }
    assert_eq!(v["reachable"], true);
    assert_eq!(v["pose"]["pitch_deg"], -3.0);
    // The batch CSV columns are top-level keys too.
    assert_eq!(v["d1_mm"], v["joints"]["d1_mm"]);
    assert_eq!(v["l3_mm"], v["joints"]["l3_mm"]);
    let text = stdout(&trislide(&["ik", "0,0,0,0,0,0"], None));
    assert!(text.contains("reachable: yes"), "{text}");
}

#[test]
fn ik_exit_status_says_what_happened() {
    let unreachable = trislide(&["ik", "0,0,200,0,0,0", "--json"], None);
    assert_eq!(unreachable.status.code(), Some(1));
    let v = json(&unreachable);
    assert_eq!(v["reachable"], false);
    let violations = v["violations"].as_array().unwrap();
    assert_eq!(violations.len(), 3);
    assert_eq!(violations[0]["limit"], "l1_max");
    let excess = 150f64.hypot(750.0) - (150f64.hypot(550.0) + 165.0);
    assert!((violations[0]["excess"].as_f64().unwrap() - excess).abs() < 1e-9);
    // Far outside: still an answer, not a crash.
    let far = trislide(&["ik", "1e9,-1e9,1e9,720,-400,1e5"], None);
    assert_eq!(far.status.code(), Some(1), "{}", stderr(&far));
    for bad in [
        &["ik", "1,2,3"][..],
        &["ik", "1,2,3,4,5,x"],
        &["ik", "nan,0,0,0,0,0"],
        &["ik"],
        &["nonsense"],
    ] {
        let out = trislide(bad, None);
        assert_eq!(out.status.code(), Some(2), "{bad:?}");
        assert!(!stderr(&out).is_empty());
        assert!(!stderr(&out).contains("panicked"));
    }
}

#[test]
fn fk_of_one_joint_vector_inverts_ik() {
    let pose = [12.0, -8.0, 25.0, 3.0, 4.0, -6.0];
    let q = inverse_kinematics(&Platform::paper_optimum(), &Pose::from_mm_deg(pose))
        .unwrap()
        .joints
        .to_mm();
    let arg = q.map(|v| format!("{v:.17}")).join(",");
    let out = trislide(&["fk", &arg, "--json"], None);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let v = json(&out);
    for (k, name) in ["x_mm", "y_mm", "z_mm", "roll_deg", "pitch_deg", "yaw_deg"]
        .iter()
        .enumerate()
    {
        assert!(
            (v["pose"][name].as_f64().unwrap() - pose[k]).abs() < 1e-9,
            "{name}: {v}"
        );
    }
    assert!(v["iterations"].as_u64().unwrap() >= 1);
    assert!(v["residual_mm"].as_f64().unwrap() < 1e-9);
    assert_eq!(v["residual"], v["residual_mm"]);
    assert_eq!(v["yaw_deg"], v["pose"]["yaw_deg"]);
    // From a guess, and with a result that is out of reach.
    let out = trislide(&["fk", &arg, "--guess", "10,-5,20,0,0,0"], None);
    assert_eq!(out.status.code(), Some(0));
    assert!(stdout(&out).contains("reachable: yes"));
    let no_assembly = trislide(&["fk", "135,135,135,10,10,10", "--json"], None);
    assert_eq!(no_assembly.status.code(), Some(1));
    assert!(
        json(&no_assembly)["error"]
            .as_str()
            .unwrap()
            .contains("not converged")
    );
}

const POSES: &str = "\
x_mm,y_mm,z_mm,roll_deg,pitch_deg,yaw_deg
0,0,0,0,0,0
10,0,20,0,5,0
# a comment line
abc,0,0,0,0,0
0,0,200,0,0,0
1,2,3
-20,10,30,2,-3,15
";

#[test]
fn ik_batch_reports_bad_rows_and_finishes_the_rest() {
    let input = temp_file("poses.csv", POSES);
    let output = input.with_file_name("joints.csv");
    let out = trislide(
        &[
            "ik",
            "--input",
            input.to_str().unwrap(),
            "--output",
            output.to_str().unwrap(),
        ],
        None,
    );
    assert_eq!(out.status.code(), Some(2), "a malformed row is bad input");
    let err = stderr(&out);
    assert!(err.contains("line 5: x_mm: 'abc' is not a number"), "{err}");
    assert!(err.contains("line 6: unreachable"), "{err}");
    assert!(err.contains("line 7: roll_deg: missing value"), "{err}");
    let written = std::fs::read_to_string(&output).unwrap();
    let mut reader = csv::Reader::from_reader(written.as_bytes());
    assert_eq!(
        reader.headers().unwrap().iter().collect::<Vec<_>>(),
        [
            "d1_mm",
            "d2_mm",
            "d3_mm",
            "l1_mm",
            "l2_mm",
            "l3_mm",
            "reachable",
            "violations"
        ]
    );
    let rows: Vec<csv::StringRecord> = reader.records().map(Result::unwrap).collect();
    assert_eq!(rows.len(), 6, "one output row per input row");
    assert_eq!(&rows[0][6], "true");
    assert_eq!(&rows[2][0], "");
    assert!(rows[2][7].contains("not a number"));
    assert_eq!(&rows[3][6], "false");
    assert!(rows[3][7].starts_with("l1_max="), "{}", &rows[3][7]);
    let machine = Platform::paper_optimum();
    let last = inverse_kinematics(
        &machine,
        &Pose::from_mm_deg([-20.0, 10.0, 30.0, 2.0, -3.0, 15.0]),
    )
    .unwrap()
    .joints
    .to_mm();
    for k in 0..6 {
        let v: f64 = rows[5][k].parse().unwrap();
        assert!((v - last[k]).abs() < 1e-9);
    }
}

#[test]
fn batch_exit_status_is_one_for_unreachable_rows_only() {
    let good = "x_mm,y_mm,z_mm,roll_deg,pitch_deg,yaw_deg\n0,0,0,0,0,0\n1,1,1,1,1,1\n";
    assert_eq!(
        trislide(&["ik", "-i", "-"], Some(good)).status.code(),
        Some(0)
    );
    let far = format!("{good}0,0,300,0,0,0\n");
    let out = trislide(&["ik", "-i", "-", "-o", "-"], Some(&far));
    assert_eq!(out.status.code(), Some(1));
    assert_eq!(stdout(&out).lines().count(), 4);
    // Columns in another order, with extra columns, are fine.
    let shuffled = "t_s,yaw_deg,pitch_deg,roll_deg,z_mm,y_mm,x_mm\n0.5,0,0,0,0,135,0\n";
    let out = trislide(&["ik", "-i", "-"], Some(shuffled));
    assert_eq!(out.status.code(), Some(0));
    let row = stdout(&out).lines().nth(1).unwrap().to_string();
    assert!(row.starts_with("270"), "{row}");
    // A header without a needed column is bad input, said clearly.
    let out = trislide(&["ik", "-i", "-"], Some("x_mm,y_mm\n1,2\n"));
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("no column z_mm"), "{}", stderr(&out));
    let out = trislide(&["ik", "-i", "-"], Some(""));
    assert_eq!(out.status.code(), Some(2));
    let out = trislide(&["ik", "-i", "/nonexistent/poses.csv"], None);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("/nonexistent/poses.csv"));
}

#[test]
fn ik_batch_then_fk_batch_returns_the_poses() {
    let ik = trislide(&["ik", "-i", "-"], Some(POSES));
    let joints = stdout(&ik);
    let fk = trislide(&["fk", "-i", "-"], Some(&joints));
    // The bad rows of the IK output are bad rows of the FK input.
    assert_eq!(fk.status.code(), Some(2), "{}", stderr(&fk));
    let mut reader = csv::Reader::from_reader(fk.stdout.as_slice());
    assert_eq!(
        reader.headers().unwrap().iter().collect::<Vec<_>>(),
        [
            "x_mm",
            "y_mm",
            "z_mm",
            "roll_deg",
            "pitch_deg",
            "yaw_deg",
            "iterations",
            "residual",
            "reachable",
            "violations",
            "other_mode"
        ]
    );
    let rows: Vec<csv::StringRecord> = reader.records().map(Result::unwrap).collect();
    assert_eq!(rows.len(), 6);
    let expected = [
        Some([0.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
        Some([10.0, 0.0, 20.0, 0.0, 5.0, 0.0]),
        None,
        Some([0.0, 0.0, 200.0, 0.0, 0.0, 0.0]),
        None,
        Some([-20.0, 10.0, 30.0, 2.0, -3.0, 15.0]),
    ];
    for (row, e) in rows.iter().zip(expected) {
        match e {
            Some(pose) => {
                for k in 0..6 {
                    let v: f64 = row[k].parse().unwrap();
                    assert!((v - pose[k]).abs() < 1e-9, "{row:?}");
                }
                let residual: f64 = row[7].parse().unwrap();
                assert!(residual < 1e-9);
                assert_eq!(&row[10], "false", "{row:?}: the machine's own mode");
            }
            None => {
                assert_eq!(&row[0], "");
                assert!(row[9].starts_with("error:"));
                assert_eq!(&row[10], "", "{row:?}: no pose, no mode");
            }
        }
    }
    assert_eq!(&rows[3][8], "false", "200 mm up is past the legs' stroke");
}

#[test]
fn json_lines_in_batch() {
    let out = trislide(&["ik", "-i", "-", "--json"], Some(POSES));
    let lines: Vec<serde_json::Value> = stdout(&out)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 6);
    assert_eq!(lines[2]["line"], 5);
    assert!(lines[2]["error"].as_str().unwrap().contains("abc"));
    assert_eq!(lines[3]["reachable"], false);
}

fn description(geometry: &str) -> String {
    format!("name = \"test\"\n[geometry]\n{geometry}")
}

const GOOD_GEOMETRY: &str = "platform_height_mm = 300\nbase_height_mm = 1050\n\
    home_height_mm = 550\nleg_stroke_mm = 330\nslide_range_mm = 270\n";

#[test]
fn bad_descriptions_name_the_file_the_key_and_the_reason() {
    let cases = [
        (
            "unknown.toml",
            description(&format!("{GOOD_GEOMETRY}stroke_mm = 3\n")),
            "stroke_mm",
            "unknown field",
        ),
        (
            "missing.toml",
            description(&GOOD_GEOMETRY.replace("base_height_mm = 1050\n", "")),
            "base_height_mm",
            "missing field",
        ),
        (
            "negative.toml",
            description(&GOOD_GEOMETRY.replace("= 330", "= -330")),
            "geometry.leg_stroke_mm",
            "positive",
        ),
        (
            "zero.toml",
            description(&GOOD_GEOMETRY.replace("= 270", "= 0")),
            "geometry.slide_range_mm",
            "positive",
        ),
        (
            "nan.toml",
            description(&GOOD_GEOMETRY.replace("= 550", "= nan")),
            "geometry.home_height_mm",
            "finite",
        ),
        (
            "inf.toml",
            description(&GOOD_GEOMETRY.replace("= 300", "= inf")),
            "geometry.platform_height_mm",
            "finite",
        ),
        (
            "home.toml",
            description(&format!("{GOOD_GEOMETRY}leg_min_length_mm = 700\n")),
            "geometry.leg_min_length_mm",
            "home pose",
        ),
        (
            "notable.toml",
            "name = \"x\"\n".to_string(),
            "[geometry]",
            "missing",
        ),
        (
            "limits.toml",
            format!(
                "{}[limits]\nleg_tilt_range_deg = [0, 10]\n",
                description(GOOD_GEOMETRY)
            ),
            "limits.leg_tilt_range_deg",
            "home pose",
        ),
        (
            "unknown-top.toml",
            format!("{}[masses]\nplatform_kg = 3\n", description(GOOD_GEOMETRY)),
            "masses",
            "unknown field",
        ),
        (
            "incomplete-mass.toml",
            format!("{}[mass]\nplatform_kg = 3\n", description(GOOD_GEOMETRY)),
            "platform_com_mm",
            "missing field",
        ),
        (
            "syntax.toml",
            "name = \n".to_string(),
            "syntax.toml",
            "TOML parse error",
        ),
    ];
    for (file, text, key, reason) in cases {
        let path = temp_file(file, &text);
        let out = trislide(&["--platform", path.to_str().unwrap(), "describe"], None);
        assert_eq!(out.status.code(), Some(2), "{file}");
        let err = stderr(&out);
        assert!(err.contains(file), "{file}: {err}");
        assert!(err.contains(key), "{file}: {err}");
        assert!(err.contains(reason), "{file}: {err}");
        assert!(!err.contains("panicked"), "{file}: {err}");
    }
    let out = trislide(
        &["--platform", "/nonexistent/machine.toml", "describe"],
        None,
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("/nonexistent/machine.toml"));
}

#[test]
fn explicit_description_is_the_same_machine() {
    let machine = Platform::paper_optimum();
    let s = machine.slideways();
    let point =
        |v: trislide::math::Vector3| format!("[{}, {}, {}]", v.x * 1e3, v.y * 1e3, v.z * 1e3);
    let text = format!(
        "name = \"explicit\"\n[explicit]\nslideway_starts_mm = [{}, {}, {}]\nslideway_ends_mm = [{}, {}, {}]\n\
         platform_joints_mm = [{}, {}, {}]\nhome_height_mm = 550\nleg_stroke_mm = 330\n\
         [limits]\nspherical_joint_cone_deg = 40\nleg_tilt_range_deg = [-45, 30]\nleg_clearance_mm = 50\n",
        point(s[0].start),
        point(s[1].start),
        point(s[2].start),
        point(s[0].end()),
        point(s[1].end()),
        point(s[2].end()),
        point(machine.platform_joints()[0]),
        point(machine.platform_joints()[1]),
        point(machine.platform_joints()[2]),
    );
    let path = temp_file("explicit.toml", &text);
    let p = path.to_str().unwrap();
    let out = trislide(&["-p", p, "ik", "10,-20,30,4,-5,6", "--json"], None);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let v = json(&out);
    let expected = inverse_kinematics(
        &machine,
        &Pose::from_mm_deg([10.0, -20.0, 30.0, 4.0, -5.0, 6.0]),
    )
    .unwrap()
    .joints
    .to_mm();
    for (k, name) in ["d1_mm", "d2_mm", "d3_mm", "l1_mm", "l2_mm", "l3_mm"]
        .iter()
        .enumerate()
    {
        assert!((v["joints"][name].as_f64().unwrap() - expected[k]).abs() < 1e-9);
    }
    // The optional limits are in force: a 45° roll bends the spherical joints past 40°.
    let out = trislide(&["-p", p, "ik", "0,0,0,45,0,0", "--json"], None);
    assert_eq!(out.status.code(), Some(1));
    let v = json(&out);
    let codes: Vec<&str> = v["violations"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x["limit"].as_str().unwrap())
        .collect();
    assert!(codes.iter().any(|c| c.starts_with("cone")), "{codes:?}");
    let describe = json(&trislide(&["-p", p, "describe", "--json"], None));
    assert_eq!(describe["limits"]["leg_clearance_mm"], 50.0);
    assert!(describe["geometry"].is_null());
}

/// Unrelated rows (random reachable poses far apart) are each solved from home, so every
/// pose comes back whatever the order; a smooth run of rows is solved warm.
#[test]
fn fk_batch_of_unrelated_rows_returns_each_pose() {
    use rand::{Rng, SeedableRng};
    let machine = Platform::paper_optimum();
    let mut rng = rand::rngs::StdRng::seed_from_u64(3);
    let mut poses = Vec::new();
    while poses.len() < 60 {
        let p = [
            rng.random_range(-150.0..150.0),
            rng.random_range(-130.0..130.0),
            rng.random_range(-150.0..150.0),
            rng.random_range(-40.0..40.0),
            rng.random_range(-40.0..40.0),
            rng.random_range(-40.0..40.0),
        ];
        if inverse_kinematics(&machine, &Pose::from_mm_deg(p))
            .unwrap()
            .is_reachable()
        {
            poses.push(p);
        }
    }
    let mut csv = String::from("d1_mm,d2_mm,d3_mm,l1_mm,l2_mm,l3_mm\n");
    for p in &poses {
        let q = inverse_kinematics(&machine, &Pose::from_mm_deg(*p))
            .unwrap()
            .joints
            .to_mm();
        csv.push_str(&q.map(|v| format!("{v:.17}")).join(","));
        csv.push('\n');
    }
    let out = trislide(&["fk", "-i", "-"], Some(&csv));
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let mut reader = csv::Reader::from_reader(out.stdout.as_slice());
    for (row, p) in reader.records().map(Result::unwrap).zip(&poses) {
        for k in 0..6 {
            let v: f64 = row[k].parse().unwrap();
            assert!((v - p[k]).abs() < 1e-6, "{row:?} vs {p:?}");
        }
    }
}

/// A joint vector whose solve from home crosses a parallel singularity and cannot be brought
/// back along the joints' straight path: flagged in its row (`other_mode`), counted on
/// stderr, exit status 1; the next row, in the machine's own mode, is not.
#[test]
fn fk_says_when_a_row_is_in_another_assembly_mode() {
    let csv = "d1_mm,d2_mm,d3_mm,l1_mm,l2_mm,l3_mm\n\
               228.9,108.3,149.4,605.4,453.6,722.6\n\
               135,135,135,570.4,570.4,570.4\n";
    let out = trislide(&["fk", "-i", "-"], Some(csv));
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("line 2: the pose found is in another assembly mode"),
        "{}",
        stderr(&out)
    );
    assert!(
        stderr(&out).contains("1 rows in another assembly mode"),
        "{}",
        stderr(&out)
    );
    let mut reader = csv::Reader::from_reader(out.stdout.as_slice());
    let rows: Vec<csv::StringRecord> = reader.records().map(Result::unwrap).collect();
    assert_eq!(&rows[0][10], "true");
    assert_eq!(&rows[1][10], "false");
    let out = trislide(
        &["fk", "228.9,108.3,149.4,605.4,453.6,722.6", "--json"],
        None,
    );
    assert_eq!(out.status.code(), Some(1));
    let value: serde_json::Value = serde_json::from_str(&stdout(&out)).unwrap();
    assert_eq!(value["other_mode"], true);
    let out = trislide(&["fk", "135,135,135,570.4,570.4,570.4"], None);
    assert_eq!(out.status.code(), Some(0), "{}", stdout(&out));
    assert!(!stdout(&out).contains("another assembly mode"));
}

#[test]
fn fk_all_lists_every_assembly_mode() {
    let q = inverse_kinematics(&Platform::paper_optimum(), &Pose::HOME)
        .unwrap()
        .joints
        .to_mm()
        .map(|v| format!("{v:.17}"))
        .join(",");
    let out = trislide(&["fk", &q, "--all", "--json"], None);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let v = json(&out);
    let solutions = v["solutions"].as_array().unwrap();
    assert_eq!(solutions.len(), 16);
    for s in solutions {
        for key in ["x_mm", "y_mm", "z_mm", "roll_deg", "pitch_deg", "yaw_deg"] {
            assert!(s["pose"][key].is_number());
        }
        assert!(s["residual_mm"].as_f64().unwrap() < 1e-9);
        assert!(s["reachable"].is_boolean());
        assert!(s["det_sign"] == 1 || s["det_sign"] == -1);
    }
    assert!(
        solutions[0]["pose"]["z_mm"].as_f64().unwrap().abs() < 1e-6,
        "nearest home first"
    );
}

/// `fk --all` in batch: one CSV row per solution, each solving its input row's joints; a row
/// with no solution and a bad row keep their place; the exit status ranks bad input first.
#[test]
fn fk_all_batch_lists_every_solution_of_every_row() {
    let machine = Platform::paper_optimum();
    let poses = [Pose::HOME, Pose::new(0.05, -0.03, 0.02, 0.1, -0.05, 0.2)];
    let mut input = String::from("d1_mm,d2_mm,d3_mm,l1_mm,l2_mm,l3_mm\n");
    for p in &poses {
        let q = inverse_kinematics(&machine, p).unwrap().joints.to_mm();
        input.push_str(&q.map(|v| format!("{v:.17}")).join(","));
        input.push('\n');
    }
    input.push_str("135,135,135,10,10,10\n135,nan,135,500,500,500\n");
    let file = temp_file("fk-all.csv", &input);
    let out = trislide(&["fk", "--input", file.to_str().unwrap(), "--all"], None);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    let text = stdout(&out);
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "line,mode,count,x_mm,y_mm,z_mm,roll_deg,pitch_deg,yaw_deg,residual_mm,reachable,det_sign,violations"
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    for (line, pose) in [(2, poses[0]), (3, poses[1])] {
        let mine: Vec<&Vec<&str>> = rows.iter().filter(|r| r[0] == line.to_string()).collect();
        let count: usize = mine[0][2].parse().unwrap();
        assert_eq!(mine.len(), count);
        assert!(count >= 2 && count.is_multiple_of(2), "{count}");
        let q = inverse_kinematics(&machine, &pose).unwrap().joints.to_mm();
        for (k, r) in mine.iter().enumerate() {
            assert_eq!(r[1], (k + 1).to_string());
            let v: Vec<f64> = r[3..9].iter().map(|s| s.parse().unwrap()).collect();
            let qk = inverse_kinematics(
                &machine,
                &Pose::from_mm_deg([v[0], v[1], v[2], v[3], v[4], v[5]]),
            )
            .unwrap()
            .joints
            .to_mm();
            for j in 0..6 {
                assert!((qk[j] - q[j]).abs() < 1e-8, "line {line} mode {}", k + 1);
            }
            assert!(r[11] == "1" || r[11] == "-1");
        }
        // The nearest to the guess (home) first: for home itself, home.
        if line == 2 {
            assert!(
                mine[0][3..9]
                    .iter()
                    .all(|s| s.parse::<f64>().unwrap().abs() < 1e-6)
            );
        }
    }
    let no_solution = rows.iter().find(|r| r[0] == "4").unwrap();
    assert_eq!(no_solution[2], "0");
    assert!(no_solution.join(",").contains("no real solution"));
    let bad = rows.iter().find(|r| r[0] == "5").unwrap();
    assert!(bad.join(",").contains("error"), "{bad:?}");
    assert!(stderr(&out).contains("line 4") && stderr(&out).contains("line 5"));

    // JSON lines: one object per input row, shaped as the single fk --all --json.
    let out = trislide(
        &["fk", "--input", file.to_str().unwrap(), "--all", "--json"],
        None,
    );
    let objects: Vec<serde_json::Value> = stdout(&out)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(objects.len(), 4);
    assert_eq!(objects[0]["line"], 2);
    assert_eq!(
        objects[0]["count"].as_u64().unwrap() as usize,
        objects[0]["solutions"].as_array().unwrap().len()
    );
    assert!(objects[0]["odd_count_reason"].is_null());
    assert_eq!(objects[2]["count"], 0);
}

/// A trajectory through the flat-platform singularity, FK in batch: the rows near it carry
/// warnings (on standard error, and in the JSON lines), the rows far from it none.
#[test]
fn fk_batch_warns_near_a_singularity() {
    let machine = Platform::paper_optimum();
    let mut input = String::from("d1_mm,d2_mm,d3_mm,l1_mm,l2_mm,l3_mm\n");
    let heights: Vec<f64> = (0..=40).map(|k| -0.40 - f64::from(k) * 0.005).collect();
    for z in &heights {
        let q = inverse_kinematics(&machine, &Pose::new(0.01, -0.005, *z, 0.02, -0.01, 0.05))
            .unwrap()
            .joints
            .to_mm();
        input.push_str(&q.map(|v| format!("{v:.17}")).join(","));
        input.push('\n');
    }
    let file = temp_file("through-singularity.csv", &input);
    let guess = "10,-5,-400,1.1459,-0.5730,2.8648";
    let out = trislide(
        &[
            "fk",
            "--input",
            file.to_str().unwrap(),
            "--guess",
            guess,
            "--json",
            "--verbose",
        ],
        None,
    );
    let objects: Vec<serde_json::Value> = stdout(&out)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(objects.len(), heights.len());
    for (o, z) in objects.iter().zip(&heights) {
        let warned = o["warnings"].as_array().is_some_and(|w| !w.is_empty());
        if *z > -0.52 {
            assert!(!warned, "z {z}: {o}");
        }
        if (z + 0.55).abs() < 0.003 && o["error"].is_null() {
            assert!(warned, "z {z}: {o}");
        }
    }
    assert!(
        stderr(&out).contains("warning: near a singularity"),
        "{}",
        stderr(&out)
    );
}

/// `trislide singularity --map/--output`: a slice through the flat-platform singularity; the
/// CSV agrees with the library, the least value lies on the singular row, the picture is
/// written, bad slices are errors naming the flag.
#[test]
fn singularity_map_over_a_slice() {
    let dir = std::env::temp_dir().join(format!("trislide-cli-map-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("map.csv");
    let svg = dir.join("map.svg");
    let out = trislide(
        &[
            "singularity",
            "--plane",
            "xz",
            "--range1",
            "-100,100",
            "--range2",
            "-700,100",
            "--resolution",
            "25",
            "--output",
            csv.to_str().unwrap(),
            "--map",
            svg.to_str().unwrap(),
            "--json",
        ],
        None,
    );
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let v = json(&out);
    assert_eq!(v["points"], 9 * 33);
    assert!(
        (v["least"]["z_mm"].as_f64().unwrap() + 550.0).abs() < 1e-9,
        "{v}"
    );
    assert!(v["least"]["inverse_condition"].as_f64().unwrap() < 1e-9);
    assert!(std::fs::read_to_string(&svg).unwrap().contains("<svg"));
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "x_mm,y_mm,z_mm,inverse_condition,determinant,reachable"
    );
    let machine = Platform::paper_optimum();
    let mut rows = 0;
    for line in lines {
        let f: Vec<&str> = line.split(',').collect();
        let p: Vec<f64> = f[..5].iter().map(|s| s.parse().unwrap()).collect();
        let pose = Pose::from_mm_deg([p[0], p[1], p[2], 0.0, 0.0, 0.0]);
        let s = trislide::singularity::singularity(&machine, &pose).unwrap();
        assert!((s.inverse_condition - p[3]).abs() < 1e-12);
        assert_eq!(f[5] == "true", trislide::is_reachable(&machine, &pose));
        rows += 1;
    }
    assert_eq!(rows, 9 * 33);
    for bad in [
        vec!["singularity", "--map", "x.svg", "--range1", "5,1"],
        vec!["singularity", "--map", "x.svg", "--resolution", "0"],
        vec!["singularity", "--map", "x.svg", "--resolution", "0.001"],
        vec!["singularity", "--map", "x.svg", "--plane", "xw"],
        vec!["singularity"],
    ] {
        let out = trislide(&bad, None);
        assert_eq!(out.status.code(), Some(2), "{bad:?}: {}", stderr(&out));
        assert!(!stderr(&out).is_empty());
    }
}

/// A long batch keeps standard error to the first 20 problem rows and a summary (the counts,
/// the rows over each limit, how many were not shown, the exit status); `--verbose` shows
/// every problem row; the output has every row either way.
#[test]
fn a_batch_reports_its_first_problem_rows_then_a_summary() {
    let mut input = String::from("x_mm,y_mm,z_mm,roll_deg,pitch_deg,yaw_deg\n");
    for k in 0..40 {
        // 30 rows far above the workspace, 5 bad rows, 5 reachable rows.
        input.push_str(match k % 8 {
            3 => "1,2,x,0,0,0\n",
            7 => "0,0,0,0,0,0\n",
            _ => "0,0,400,0,0,0\n",
        });
    }
    let file = temp_file("long-batch.csv", &input);
    let path = file.to_str().unwrap();
    let quiet = trislide(&["ik", "--input", path], None);
    assert_eq!(quiet.status.code(), Some(2));
    assert_eq!(
        stdout(&quiet).lines().count(),
        41,
        "every row is in the output"
    );
    let err = stderr(&quiet);
    let rows: Vec<&str> = err.lines().filter(|l| l.contains(" line ")).collect();
    assert_eq!(rows.len(), 20, "{err}");
    assert!(rows[0].contains("line 2: unreachable"), "{err}");
    assert!(
        err.contains("40 rows: 5 reachable, 30 unreachable, 5 bad"),
        "{err}"
    );
    assert!(err.contains("rows over each limit: "), "{err}");
    assert!(err.contains("15 more problem rows not shown"), "{err}");
    assert!(
        err.contains("exit status 2: some row is bad input"),
        "{err}"
    );

    let verbose = trislide(&["ik", "--input", path, "--verbose", "--json"], None);
    let err = stderr(&verbose);
    assert_eq!(
        err.lines().filter(|l| l.contains(" line ")).count(),
        35,
        "{err}"
    );
    assert!(!err.contains("not shown"), "{err}");
    assert_eq!(stdout(&verbose).lines().count(), 40);
}

/// `describe --toml` writes a description that describes the same machine: for the built-in
/// machine and for an explicit one with limits, the written file gives the same
/// `describe --json` and the same IK as the original, and writing it again changes nothing.
#[test]
fn describe_toml_writes_the_same_machine() {
    let explicit = "name = \"tilted\"\n[explicit]\n\
        slideway_starts_mm = [[351.5, -135.25, 2.0], [-291.9, -235.6, 0.0], [-58.1, 370.6, -1.0]]\n\
        slideway_ends_mm = [[349.5, 134.75, 2.0], [-58.1, -370.6, 0.0], [-291.9, 235.6, -1.0]]\n\
        platform_joints_mm = [[200.3, 0.0, 0.0], [-100.0, -173.2, 0.5], [-100.0, 173.2, 0.0]]\n\
        home_height_mm = 550.5\nleg_stroke_mm = 330.0\n\
        [limits]\nspherical_joint_cone_deg = 40.0\nleg_clearance_mm = 30.0\n";
    let original = temp_file("tilted.toml", explicit);
    for platform in ["paper-round3", original.to_str().unwrap()] {
        let written = trislide(&["--platform", platform, "describe", "--toml"], None);
        assert_eq!(written.status.code(), Some(0), "{}", stderr(&written));
        let file = temp_file("written.toml", &stdout(&written));
        let again = file.to_str().unwrap();
        for command in [
            &["describe", "--json"][..],
            &["ik", "10,-5,20,2,3,-4", "--json"][..],
        ] {
            let a = trislide(&[&["--platform", platform][..], command].concat(), None);
            let b = trislide(&[&["--platform", again][..], command].concat(), None);
            assert_eq!(json(&a), json(&b), "{platform} {command:?}");
        }
        let twice = trislide(&["--platform", again, "describe", "--toml"], None);
        assert_eq!(stdout(&twice), stdout(&written));
    }
}

/// `ik --columns`: the named outputs only, in the order named, each the library's value
/// for the row; a bad row keeps its place with its error; unknown, repeated and JSON-bound
/// names refused (exit 2).
#[test]
fn ik_batch_writes_only_the_columns_asked_for() {
    let out = trislide(
        &[
            "ik",
            "-i",
            "-",
            "--columns",
            "margin_mm,reachable,cone_deg,joints,tilt_deg",
        ],
        Some(POSES),
    );
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    let mut reader = csv::Reader::from_reader(out.stdout.as_slice());
    let header: Vec<String> = reader.headers().unwrap().iter().map(String::from).collect();
    let mut expected: Vec<String> = ["d1", "d2", "d3", "l1", "l2", "l3"]
        .iter()
        .map(|j| format!("{j}_margin_mm"))
        .collect();
    expected.push("reachable".into());
    expected.extend((1..=3).map(|i| format!("cone{i}_deg")));
    expected.extend(["d1_mm", "d2_mm", "d3_mm", "l1_mm", "l2_mm", "l3_mm"].map(String::from));
    expected.extend((1..=3).map(|i| format!("tilt{i}_deg")));
    assert_eq!(header, expected);
    let machine = Platform::paper_optimum();
    let poses: Vec<&str> = POSES
        .lines()
        .skip(1)
        .filter(|l| !l.starts_with('#'))
        .collect();
    let rows: Vec<csv::StringRecord> = reader.records().map(Result::unwrap).collect();
    assert_eq!(rows.len(), poses.len());
    for (row, pose) in rows.iter().zip(&poses) {
        let numbers: Result<Vec<f64>, _> = pose.split(',').map(str::parse::<f64>).collect();
        let Some(numbers) = numbers.ok().filter(|n| n.len() == 6) else {
            assert_eq!(&row[6], "false");
            assert!(
                row.iter().enumerate().all(|(k, v)| k == 6 || v.is_empty()),
                "{row:?}"
            );
            continue;
        };
        let ik =
            inverse_kinematics(&machine, &Pose::from_mm_deg(numbers.try_into().unwrap())).unwrap();
        let value = |k: usize| row[k].parse::<f64>().unwrap();
        for i in 0..3 {
            assert_eq!(value(i), ik.slide_margin[i] * 1000.0);
            assert_eq!(value(3 + i), ik.leg_margin[i] * 1000.0);
            assert_eq!(value(7 + i), ik.legs[i].cone_angle().to_degrees());
            assert_eq!(value(16 + i), ik.legs[i].tilt().to_degrees());
        }
        assert_eq!(&row[6], if ik.is_reachable() { "true" } else { "false" });
        for (j, want) in ik.joints.to_mm().iter().enumerate() {
            assert_eq!(value(10 + j), *want);
        }
    }
    // The default columns, named, are today's CSV byte for byte.
    let named = trislide(
        &["ik", "-i", "-", "--columns", "joints,reachable,violations"],
        Some(POSES),
    );
    let plain = trislide(&["ik", "-i", "-"], Some(POSES));
    assert_eq!(named.stdout, plain.stdout);
    for (columns, says) in [
        ("joint", "'joint' is not an output of ik"),
        ("joints,joints", "'joints' is named twice"),
    ] {
        let out = trislide(&["ik", "-i", "-", "--columns", columns], Some(POSES));
        assert_eq!(out.status.code(), Some(2));
        assert!(stderr(&out).contains(says), "{}", stderr(&out));
    }
    let out = trislide(
        &["ik", "-i", "-", "--columns", "joints", "--json"],
        Some(POSES),
    );
    assert_eq!(out.status.code(), Some(2));
}

/// `ik --columns det_sign`: the sign of `det J` of each row, the library's; a sign other
/// than home's marks exactly the rows whose joints `fk --input` brings back elsewhere.
#[test]
fn ik_det_sign_column_marks_the_rows_fk_brings_back_elsewhere() {
    use rand::{Rng, SeedableRng};
    use trislide::kinematics::rows::{IkRowsOut, inverse_kinematics_rows};
    let mut rng = rand::rngs::StdRng::seed_from_u64(29);
    let mut poses = vec![0.0; 6];
    poses.extend((0..6 * 400).map(|_| rng.random_range(-50.0..50.0)));
    let mut csv_in = String::from("x_mm,y_mm,z_mm,roll_deg,pitch_deg,yaw_deg\n");
    for pose in poses.chunks_exact(6) {
        let cells: Vec<String> = pose.iter().map(f64::to_string).collect();
        csv_in.push_str(&cells.join(","));
        csv_in.push('\n');
    }
    let out = trislide(
        &["ik", "-i", "-", "--columns", "det_sign,joints"],
        Some(&csv_in),
    );
    assert!(matches!(out.status.code(), Some(0 | 1)), "{}", stderr(&out));
    let mut reader = csv::Reader::from_reader(out.stdout.as_slice());
    assert_eq!(&reader.headers().unwrap()[0], "det_sign");
    let rows: Vec<csv::StringRecord> = reader.records().map(Result::unwrap).collect();
    let mut signs = vec![0_i8; rows.len()];
    inverse_kinematics_rows(
        &Platform::paper_optimum(),
        &poses,
        IkRowsOut {
            det_sign: Some(&mut signs),
            ..IkRowsOut::default()
        },
    )
    .unwrap();
    let read: Vec<i8> = rows.iter().map(|r| r[0].parse().unwrap()).collect();
    assert_eq!(read, signs);
    // The joints through fk --input, one row each (far apart: each solved from home).
    let mut joints_in = String::from("d1_mm,d2_mm,d3_mm,l1_mm,l2_mm,l3_mm\n");
    for row in &rows {
        let cells: Vec<&str> = row.iter().skip(1).collect();
        joints_in.push_str(&cells.join(","));
        joints_in.push('\n');
    }
    let fk = trislide(&["fk", "-i", "-"], Some(&joints_in));
    let mut reader = csv::Reader::from_reader(fk.stdout.as_slice());
    let back: Vec<csv::StringRecord> = reader.records().map(Result::unwrap).collect();
    assert_eq!(back.len(), rows.len());
    let mut beyond = 0;
    for (k, (row, pose)) in back.iter().zip(poses.chunks_exact(6)).enumerate() {
        let returned = (0..6).all(|c| (row[c].parse::<f64>().unwrap() - pose[c]).abs() < 1e-3);
        assert_eq!(
            returned,
            read[k] == read[0],
            "row {k}: sign {} {row:?}",
            read[k]
        );
        beyond += usize::from(!returned);
    }
    assert!(beyond > 0, "the box has poses beyond the singularity");
}
