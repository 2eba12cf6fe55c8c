//! `cue --packets`: a game's telemetry recorded in a packet capture, as a rig builder records
//! it (tcpdump's pcap on Ethernet, Linux's cooked capture, loopback, raw IP; Wireshark's
//! pcapng), decoded as `drive --game` decodes it live. The recording is 30 s of a DiRT Rally
//! 2.0 stage (tests/fixtures/games): the test reads the file's records itself and checks the
//! command's counts, times and cues against them.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

/// The recorded stage: a classic pcap on Ethernet, IPv4, UDP to port 20777.
fn recording() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../tests/fixtures/games/dirt-rally-2-noorinbee.pcap")
}

fn temp(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("trislide-packets-{}-{name}", std::process::id()))
}

fn trislide(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_trislide"))
        .args(args)
        .output()
        .unwrap()
}

fn json(out: &Output) -> Value {
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

/// The recording's records read by hand: (capture time in s, UDP payload).
fn records() -> Vec<(f64, Vec<u8>)> {
    let bytes = std::fs::read(recording()).unwrap();
    let word = |at: usize| u32::from_le_bytes(bytes[at..at + 4].try_into().unwrap());
    assert_eq!(word(0), 0xA1B2_C3D4, "a microsecond pcap");
    assert_eq!(word(20), 1, "on Ethernet");
    let mut out = Vec::new();
    let mut at = 24;
    while at < bytes.len() {
        let (seconds, micros, length) = (word(at), word(at + 4), word(at + 8) as usize);
        let frame = &bytes[at + 16..at + 16 + length];
        // Ethernet (14 bytes), IPv4 without options (20), UDP (8) to port 20777.
        assert_eq!(&frame[12..14], &[0x08, 0x00]);
        assert_eq!(u16::from_be_bytes([frame[36], frame[37]]), 20777);
        out.push((
            f64::from(seconds) + f64::from(micros) * 1e-6,
            frame[42..].to_vec(),
        ));
        at += 16 + length;
    }
    out
}

/// A classic pcap file of `link` (a link-layer type) holding `frames` at their times.
fn pcap(link: u32, frames: &[(f64, Vec<u8>)]) -> Vec<u8> {
    let mut out = Vec::new();
    for v in [0xA1B2_C3D4u32, 0x0004_0002, 0, 0, 65535, link] {
        out.extend_from_slice(&v.to_le_bytes());
    }
    for (t, data) in frames {
        let seconds = t.floor();
        let micros = ((t - seconds) * 1e6).round() as u32;
        for v in [seconds as u32, micros, data.len() as u32, data.len() as u32] {
            out.extend_from_slice(&v.to_le_bytes());
        }
        out.extend_from_slice(data);
    }
    out
}

/// An IPv4 header and a UDP header (checksums left zero, which UDP over IPv4 allows) around
/// `payload`, sent to `port`.
fn ip_udp(payload: &[u8], port: u16) -> Vec<u8> {
    let total = (20 + 8 + payload.len()) as u16;
    let mut out = vec![0x45, 0];
    out.extend_from_slice(&total.to_be_bytes());
    out.extend_from_slice(&[0, 0, 0x40, 0, 64, 17, 0, 0, 127, 0, 0, 1, 127, 0, 0, 1]);
    out.extend_from_slice(&50000u16.to_be_bytes());
    out.extend_from_slice(&port.to_be_bytes());
    out.extend_from_slice(&((8 + payload.len()) as u16).to_be_bytes());
    out.extend_from_slice(&[0, 0]);
    out.extend_from_slice(payload);
    out
}

/// An Ethernet frame (zero addresses) around an IPv4 packet.
fn ethernet(ip: &[u8]) -> Vec<u8> {
    let mut f = vec![0u8; 12];
    f.extend_from_slice(&[0x08, 0x00]);
    f.extend_from_slice(ip);
    f
}

/// `cue --packets` of the recording as `game`'s, with `extra` arguments.
fn cue_recording(game: &str, extra: &[&str]) -> Output {
    let path = recording();
    let mut args = vec!["cue", "--packets", path.to_str().unwrap(), "--game", game];
    args.extend_from_slice(extra);
    trislide(&args)
}

/// `cue --packets PATH --game GAME`.
fn cue_path(path: &Path, game: &str) -> Output {
    trislide(&["cue", "--packets", path.to_str().unwrap(), "--game", game])
}

fn cue(path: &Path, extra: &[&str]) -> Value {
    let mut args = vec![
        "cue",
        "--packets",
        path.to_str().unwrap(),
        "--game",
        "codemasters",
        "--json",
    ];
    args.extend_from_slice(extra);
    json(&trislide(&args))
}

#[test]
fn the_recorded_stage_is_read_whole_and_cued() {
    let records = records();
    let n = records.len();
    assert!(n > 1700, "{n} records");
    let out = cue(&recording(), &[]);
    let packets = &out["packets"];
    assert_eq!(packets["game"], "codemasters");
    assert_eq!(packets["frames"], n);
    assert_eq!(packets["accepted"], n);
    assert_eq!(packets["samples"], n);
    assert_eq!(packets["not_udp"], 0);
    assert_eq!(packets["rejected"], serde_json::json!({}));
    // The samples span the capture times (microseconds in the file).
    let span = records[n - 1].0 - records[0].0;
    let duration = packets["duration_s"].as_f64().unwrap();
    assert!((duration - span).abs() < 1e-5, "{duration} against {span}");
    // The cueing ran over the whole span at 1 kHz, every set-point reachable, the rider's
    // tilt within the default 15°.
    let ticks = out["ticks"].as_u64().unwrap() as f64;
    assert!((ticks - span * 1000.0).abs() < 10.0, "{ticks} ticks");
    assert_eq!(out["unreachable_setpoints"], 0);
    assert!(out["peak_tilt_deg"].as_f64().unwrap() <= 15.0 + 1e-6);
    assert!(
        out["perceived_error"]["specific_force_mps2"]["rms"]
            .as_f64()
            .unwrap()
            > 0.0
    );
}

#[test]
fn the_hardest_braking_pitches_the_platform_nose_down() {
    // The stage's hardest braking by its own longitudinal g (field 35: negative braking).
    let records = records();
    let g_long = |p: &[u8]| f32::from_le_bytes(p[140..144].try_into().unwrap());
    let (k, hardest) = records
        .iter()
        .enumerate()
        .map(|(k, (_, p))| (k, g_long(p)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap();
    assert!(hardest < -2.0, "{hardest} g");
    let at = records[k].0 - records[0].0;
    let setpoints = temp("stage.csv");
    let out = cue_recording("codemasters", &["-o", setpoints.to_str().unwrap()]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains(&format!("read {} frames", records.len())),
        "{stderr}"
    );
    let text = std::fs::read_to_string(&setpoints).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let (t_col, pitch_col) = (
        header.iter().position(|c| *c == "t_s").unwrap(),
        header.iter().position(|c| *c == "pitch_deg").unwrap(),
    );
    // Nose-down is a positive pitch (about +y, the left): the rider leans forward. Within
    // the second after the peak the platform pitches down further than anywhere in the
    // second before the braking began.
    let rows: Vec<(f64, f64)> = lines
        .map(|l| {
            let v: Vec<&str> = l.split(',').collect();
            (v[t_col].parse().unwrap(), v[pitch_col].parse().unwrap())
        })
        .collect();
    let start = rows[0].0;
    let within = |a: f64, b: f64| {
        rows.iter()
            .filter(|(t, _)| t - start >= a && t - start <= b)
            .map(|r| r.1)
            .fold(f64::MIN, f64::max)
    };
    let during = within(at, at + 1.0);
    assert!(
        during > 1.0,
        "pitch {during}° after the hardest braking at {at} s"
    );
}

#[test]
fn every_link_layer_tcpdump_writes_gives_the_same_samples() {
    let records: Vec<(f64, Vec<u8>)> = records().into_iter().take(400).collect();
    let reference = {
        let path = temp("ethernet.pcap");
        let frames: Vec<(f64, Vec<u8>)> = records
            .iter()
            .map(|(t, p)| (*t, ethernet(&ip_udp(p, 20777))))
            .collect();
        std::fs::write(&path, pcap(1, &frames)).unwrap();
        cue(&path, &[])
    };
    assert_eq!(reference["packets"]["accepted"], 400);
    // Linux cooked capture (tcpdump -i any): a 16-byte header ending in the protocol type;
    // v2: 20 bytes starting with it; the BSD loopback: 4 bytes of address family; raw IP.
    let sll = |ip: Vec<u8>| {
        let mut f = vec![0, 0, 0, 1, 0, 6, 1, 2, 3, 4, 5, 6, 0, 0, 0x08, 0x00];
        f.extend_from_slice(&ip);
        f
    };
    let sll2 = |ip: Vec<u8>| {
        let mut f = vec![
            0x08, 0x00, 0, 0, 0, 0, 0, 1, 0, 1, 0, 6, 1, 2, 3, 4, 5, 6, 0, 0,
        ];
        f.extend_from_slice(&ip);
        f
    };
    let null = |ip: Vec<u8>| {
        let mut f = 2u32.to_le_bytes().to_vec();
        f.extend_from_slice(&ip);
        f
    };
    type Wrap<'a> = &'a dyn Fn(Vec<u8>) -> Vec<u8>;
    let layers: [(u32, &str, Wrap); 4] = [
        (113, "sll", &sll),
        (276, "sll2", &sll2),
        (0, "null", &null),
        (101, "raw", &|ip| ip),
    ];
    for (link, name, wrap) in layers {
        let path = temp(&format!("{name}.pcap"));
        let frames: Vec<(f64, Vec<u8>)> = records
            .iter()
            .map(|(t, p)| (*t, wrap(ip_udp(p, 20777))))
            .collect();
        std::fs::write(&path, pcap(link, &frames)).unwrap();
        let out = cue(&path, &[]);
        assert_eq!(out["packets"]["accepted"], 400, "{name}");
        assert_eq!(
            out["perceived_error"], reference["perceived_error"],
            "{name}: the same samples cue the same"
        );
    }
}

#[test]
fn a_pcapng_capture_with_other_traffic_keeps_only_the_games_datagrams() {
    use pcap_file::DataLink;
    use pcap_file::pcapng::PcapNgWriter;
    use pcap_file::pcapng::blocks::enhanced_packet::EnhancedPacketBlock;
    use pcap_file::pcapng::blocks::interface_description::InterfaceDescriptionBlock;
    use std::borrow::Cow;
    use std::time::Duration;

    let records: Vec<(f64, Vec<u8>)> = records().into_iter().take(300).collect();
    let path = temp("mixed.pcapng");
    let mut writer = PcapNgWriter::new(std::fs::File::create(&path).unwrap()).unwrap();
    writer
        .write_pcapng_block(InterfaceDescriptionBlock {
            linktype: DataLink::RAW,
            snaplen: 0,
            options: vec![],
        })
        .unwrap();
    let mut write = |t: f64, data: Vec<u8>| {
        writer
            .write_pcapng_block(EnhancedPacketBlock {
                interface_id: 0,
                timestamp: Duration::from_secs_f64(t),
                original_len: data.len() as u32,
                data: Cow::Owned(data),
                options: vec![],
            })
            .unwrap();
    };
    for (k, (t, p)) in records.iter().enumerate() {
        write(*t, ip_udp(p, 20777));
        if k == 100 {
            // Another program's datagram to the same port (an LFS OutSim packet's size),
            // another port's, and a TCP segment.
            write(*t + 1e-4, ip_udp(&[0u8; 64], 20777));
            write(*t + 2e-4, ip_udp(&[0u8; 48], 53));
            let mut tcp = ip_udp(&[0u8; 12], 80);
            tcp[9] = 6;
            write(*t + 3e-4, tcp);
        }
    }
    drop(writer);
    let out = cue(&path, &[]);
    let packets = &out["packets"];
    assert_eq!(packets["frames"], 303);
    assert_eq!(packets["accepted"], 300);
    assert_eq!(packets["rejected"], serde_json::json!({"size": 2}));
    assert_eq!(packets["not_udp"], 1);
    // Only the game's port: the other port's datagram is counted apart.
    let out = cue(&path, &["--port", "20777"]);
    assert_eq!(out["packets"]["rejected"], serde_json::json!({"size": 1}));
    assert_eq!(out["packets"]["other_port"], 1);
}

#[test]
fn what_is_not_the_games_capture_is_said() {
    // The wrong game: nothing taken, each reason counted.
    let out = cue_recording("lfs", &[]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("no Live for Speed motion"), "{stderr}");
    assert!(stderr.contains("refused"), "{stderr}");
    // Another port: nothing left.
    let out = cue_recording("codemasters", &["--port", "9999"]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("to a port other than 9999 (1") && stderr.contains("to port 20777)"),
        "{stderr}"
    );
    // A file that is no capture, a capture cut short, an unknown game, no game.
    let csv = temp("not.pcap");
    std::fs::write(&csv, "t_s,fx_mps2\n0,0\n").unwrap();
    let out = trislide(&[
        "cue",
        "--packets",
        csv.to_str().unwrap(),
        "--game",
        "codemasters",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("not a packet capture"));
    let cut = temp("cut.pcap");
    let bytes = std::fs::read(recording()).unwrap();
    std::fs::write(&cut, &bytes[..bytes.len() - 100]).unwrap();
    // A capture stopped while writing its last frame: the frames before it are cued, and
    // where it stopped is said.
    let whole = records().len();
    let out = trislide(&[
        "cue",
        "--packets",
        cut.to_str().unwrap(),
        "--game",
        "codemasters",
        "--json",
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    let report = json(&out);
    assert_eq!(report["packets"]["frames"], whole - 1);
    let why = report["packets"]["cut_short"].as_str().unwrap();
    assert!(
        why.starts_with(&format!("after frame {}", whole - 1)),
        "{why}"
    );
    assert!(
        stderr.contains("cut.pcap") && stderr.contains("stops being readable"),
        "{stderr}"
    );
    // Cut within its first record: no frame, and why.
    let first = temp("first.pcap");
    std::fs::write(&first, &bytes[..140]).unwrap();
    let out = cue_path(&first, "codemasters");
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("in its 0 frames") && stderr.contains("stops being readable"),
        "{stderr}"
    );
    let out = trislide(&["cue", "--packets", cut.to_str().unwrap(), "--game", "dirt"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("'dirt' is not one of"));
    let out = trislide(&["cue", "--packets", cut.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--game"));
}

#[test]
fn a_gap_in_the_stream_parks_the_machine_as_it_would_live() {
    // Three seconds of the stage's packets left out (from 10 s): the watchdog parks the
    // machine in the gap, and the packets after it engage it again.
    let records = records();
    let t0 = records[0].0;
    let kept: Vec<(f64, Vec<u8>)> = records
        .iter()
        .filter(|(t, _)| !(10.0..13.0).contains(&(t - t0)))
        .map(|(t, p)| (*t, ethernet(&ip_udp(p, 20777))))
        .collect();
    let path = temp("gap.pcap");
    std::fs::write(&path, pcap(1, &kept)).unwrap();
    let setpoints = temp("gap.csv");
    let out = cue(&path, &["-o", setpoints.to_str().unwrap()]);
    let gap = out["packets"]["largest_gap_s"].as_f64().unwrap();
    assert!((3.0..3.1).contains(&gap), "{gap}");
    let text = std::fs::read_to_string(&setpoints).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let status = header.iter().position(|c| *c == "status").unwrap();
    let at = |from: f64, to: f64| -> Vec<String> {
        text.lines()
            .skip(1)
            .filter_map(|l| {
                let v: Vec<&str> = l.split(',').collect();
                let t: f64 = v[0].parse().unwrap();
                (from..to).contains(&t).then(|| v[status].to_owned())
            })
            .collect()
    };
    assert!(at(8.0, 9.9).iter().all(|s| s.contains("engaged")));
    let gap_ticks = at(10.2, 12.9);
    assert!(gap_ticks.iter().all(|s| !s.contains("engaged")), "the gap");
    assert!(gap_ticks.iter().any(|s| s.contains("watchdog")), "the gap");
    assert!(
        at(20.0, 25.0).iter().all(|s| s.contains("engaged")),
        "after the gap"
    );
    // In the text summary, the gap is said.
    let out = trislide(&[
        "cue",
        "--packets",
        path.to_str().unwrap(),
        "--game",
        "codemasters",
        "-o",
        setpoints.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("longer than the watchdog"), "{stderr}");
}

#[test]
fn the_predictive_cueing_keeps_a_rough_stage_within_the_ratings_without_the_limiter() {
    // Eight seconds of the stage (gravel, braking at up to 2 g): the plans' motion is what
    // the set-points do, so the set-point generator's limiter never has to act.
    let records = records();
    let start = records[0].0;
    let cut: Vec<(f64, Vec<u8>)> = records
        .iter()
        .filter(|(t, _)| *t < start + 8.0)
        .map(|(t, payload)| (*t, ethernet(&ip_udp(payload, 20777))))
        .collect();
    let path = temp("rough-eight-seconds.pcap");
    std::fs::write(&path, pcap(1, &cut)).unwrap();
    let out = cue(&path, &["--cueing", "mpc"]);
    assert_eq!(out["mpc"]["failed"], 0, "{out}");
    assert_eq!(out["unreachable_setpoints"], 0);
    assert!(out["peak_tilt_deg"].as_f64().unwrap() <= 15.0, "{out}");
    // Roll's rate unbounded: the plans and the passed roll turn fast into the stage's
    // corners, and the rider's tilt still stops at 15° (the slew, which follows the
    // command's rates, carried it to 15.15° when the passed roll's rate could change faster
    // than the slew's acceleration).
    let fast = temp("fast-roll.toml");
    let base = String::from_utf8(trislide(&["describe", "--toml"]).stdout).unwrap();
    std::fs::write(
        &fast,
        format!(
            "{base}\n[mpc]\ntilt_rate_max_deg_s = [inf, 3.0]\nreference_decay_s = [inf, 2.0, inf, 0.3, 0.3, inf]\n"
        ),
    )
    .unwrap();
    let fast_out = cue(&path, &["--cueing", "mpc", "-p", fast.to_str().unwrap()]);
    assert_eq!(fast_out["unreachable_setpoints"], 0, "{fast_out}");
    assert!(
        fast_out["peak_tilt_deg"].as_f64().unwrap() <= 15.0,
        "{fast_out}"
    );
    let _ = std::fs::remove_file(&fast);
    for key in [
        "ticks_workspace_limited",
        "ticks_speed_limited",
        "ticks_acceleration_limited",
    ] {
        assert_eq!(out[key], 0, "{key}: {out}");
    }
    // And it moved: more than a fifth of some actuator's travel.
    let used = out["travel_used"].as_object().unwrap();
    assert!(used.values().any(|v| v.as_f64().unwrap() > 0.2), "{used:?}");
}
