//! `trislide profile` as a user runs it: the built-in list, a shipped illusion played with
//! its rows, JSON and plot, and a profile whose expectation is not met (exit 1).

use std::process::Command;

fn trislide(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_trislide"))
        .args(args)
        .output()
        .expect("trislide runs")
}

#[test]
fn the_leans_are_played_and_reported() {
    let done = trislide(&["profile", "--list"]);
    let list = String::from_utf8_lossy(&done.stdout);
    for name in ["graveyard-spin", "leans", "somatogravic", "coriolis"] {
        assert!(list.contains(name), "{list}");
    }
    let dir = std::env::temp_dir().join(format!("trislide-profile-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a folder");
    let rows = dir.join("run.csv");
    let plot = dir.join("run.svg");
    let done = trislide(&[
        "profile",
        "leans",
        "--rate",
        "200",
        "-o",
        rows.to_str().unwrap(),
        "--plot",
        plot.to_str().unwrap(),
        "--json",
    ]);
    assert!(
        done.status.success(),
        "{}",
        String::from_utf8_lossy(&done.stderr)
    );
    let summary: serde_json::Value = serde_json::from_slice(&done.stdout).expect("JSON");
    assert_eq!(summary["expectations_met"], true);
    let phases = summary["phases"].as_array().unwrap();
    assert_eq!(phases[3]["name"], "quick return");
    assert!(phases[3]["felt_s"]["wx"].as_f64().unwrap() > 0.1);
    assert_eq!(phases[1]["felt_s"]["wx"], 0.0);
    let text = std::fs::read_to_string(&rows).expect("the rows");
    let mut reader = csv::Reader::from_reader(text.as_bytes());
    let header: Vec<String> = reader
        .headers()
        .unwrap()
        .iter()
        .map(str::to_owned)
        .collect();
    for column in [
        "t_s",
        "phase",
        "roll_deg",
        "turntable_deg_s",
        "perceived_wx_deg_s",
        "felt",
        "leg1_N",
        "turntable_Nm",
    ] {
        assert!(
            header.iter().any(|h| h == column),
            "no {column}: {header:?}"
        );
    }
    let records: Vec<csv::StringRecord> = reader.records().map(|r| r.unwrap()).collect();
    let roll = header.iter().position(|h| h == "roll_deg").unwrap();
    let peak = records
        .iter()
        .map(|r| r[roll].parse::<f64>().unwrap())
        .fold(0.0f64, f64::max);
    assert!((peak - 10.0).abs() < 0.05, "{peak}");
    assert_eq!(&records.last().unwrap()[1], "park");
    assert!(std::fs::read_to_string(&plot).unwrap().contains("<svg"));

    // A turn expected unfelt: exit 1, and the text summary says which.
    let wrong = dir.join("wrong.toml");
    std::fs::write(
        &wrong,
        "name = \"wrong\"\n[[phase]]\nname = \"spin up\"\nduration_s = 3\nturntable_deg_s = 40\nexpect = \"unfelt\"\nchannels = [\"wz\"]\n",
    )
    .unwrap();
    let done = trislide(&["profile", wrong.to_str().unwrap(), "--rate", "100"]);
    assert_eq!(done.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&done.stdout).contains("unfelt wz: NOT MET"));
    let done = trislide(&["profile", "no-such-profile"]);
    assert_eq!(done.status.code(), Some(2));
    std::fs::remove_dir_all(&dir).ok();
}

/// `drive --profile` plays a profile in real time: the set-points follow it, the turntable
/// turns, and the machine parks at its end.
#[test]
fn drive_plays_a_profile_in_real_time_and_parks() {
    let dir = std::env::temp_dir().join(format!("trislide-drive-profile-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a folder");
    let profile = dir.join("short.toml");
    std::fs::write(
        &profile,
        "name = \"short\"\n[[phase]]\nname = \"wait\"\nduration_s = 0.4\n\
         [[phase]]\nname = \"roll and turn\"\nduration_s = 1.0\nto = [0, 0, 0, 2, 0, 0]\n\
         rate_deg_s = 8\nturntable_deg_s = 10\nturntable_deg_s2 = 40\n",
    )
    .expect("written");
    let log = dir.join("log.csv");
    let done = trislide(&[
        "drive",
        "--profile",
        profile.to_str().unwrap(),
        "--listen",
        "127.0.0.1:0",
        "--send",
        "127.0.0.1:9",
        "--rate",
        "200",
        "--ramp",
        "0.2",
        "--log",
        log.to_str().unwrap(),
    ]);
    assert!(
        done.status.success(),
        "{}",
        String::from_utf8_lossy(&done.stderr)
    );
    assert!(String::from_utf8_lossy(&done.stderr).contains("playing profile short"));
    let text = std::fs::read_to_string(&log).expect("the log");
    let mut reader = csv::Reader::from_reader(text.as_bytes());
    let header: Vec<String> = reader
        .headers()
        .unwrap()
        .iter()
        .map(str::to_owned)
        .collect();
    let column = |name: &str| header.iter().position(|h| h == name).unwrap();
    let (roll, spin, state) = (
        column("roll_deg"),
        column("turntable_deg_s"),
        column("status"),
    );
    let rows: Vec<csv::StringRecord> = reader.records().map(|r| r.unwrap()).collect();
    let peak = |c: usize| {
        rows.iter()
            .map(|r| r[c].parse::<f64>().unwrap())
            .fold(0.0f64, f64::max)
    };
    assert!((peak(roll) - 2.0).abs() < 0.05, "{}", peak(roll));
    assert!((peak(spin) - 10.0).abs() < 0.1, "{}", peak(spin));
    let last = rows.last().unwrap();
    assert!(last[state].contains("parked"), "{:?}", last);
    assert_eq!(last[spin].parse::<f64>().unwrap(), 0.0);
    std::fs::remove_dir_all(&dir).ok();
}
