//! `drive` set up as a rig builder would: another game's packets never move the machine (every
//! pair of Live for Speed, Forza, F1 and Codemasters against every other `--game`), a rig file
//! with two SMC3 boards on pseudo-terminals whose frames are the logged set-points through the
//! file's channels and counts, the effects' gains, the game's input in the log, the wiring
//! test, and the smaller things (`localhost`, names in any case, `--output-rate` above the
//! tick rate, `--check`).

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::needless_range_loop)]

use std::io::Read;
use std::net::UdpSocket;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use serialport::{SerialPort, TTYPort};
use trislide::Platform;

fn temp(name: &str) -> std::path::PathBuf {
    std::env::temp_dir().join(format!("trislide-rig-{}-{name}", std::process::id()))
}

fn free_port() -> u16 {
    UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

fn put(p: &mut [u8], offset: usize, values: &[f32]) {
    for (k, v) in values.iter().enumerate() {
        p[offset + 4 * k..offset + 4 * k + 4].copy_from_slice(&v.to_le_bytes());
    }
}

/// The `k`th packet of a game braking hard (8 m/s², level, straight), as the game sends it.
fn packets(game: &str, k: u32) -> Vec<Vec<u8>> {
    match game {
        "lfs" => {
            // OutSimPack: time (ms), heading 0 (forward is +Y of LFS's world).
            let mut p = vec![0u8; 64];
            p[0..4].copy_from_slice(&(1000 + 16 * k).to_le_bytes());
            put(&mut p, 28, &[0.0, -8.0, 0.0]);
            vec![p]
        }
        "forza" => {
            let mut p = vec![0u8; 324];
            p[0..4].copy_from_slice(&1u32.to_le_bytes());
            p[4..8].copy_from_slice(&(5000 + 16 * k).to_le_bytes());
            put(&mut p, 20, &[0.0, 0.0, -8.0]);
            vec![p]
        }
        "f1" => {
            let header = |size: usize, id: u8| {
                let mut p = vec![0u8; size];
                p[0..2].copy_from_slice(&2024u16.to_le_bytes());
                p[2] = 24;
                p[6] = id;
                p[7..15].copy_from_slice(&77u64.to_le_bytes());
                p[23..27].copy_from_slice(&(100 + k).to_le_bytes());
                p
            };
            let mut motion = header(1349, 0);
            put(&mut motion, 29 + 36, &[0.0, -0.8, 0.0]);
            vec![motion, header(237, 13), header(1285, 2)]
        }
        "codemasters" => {
            let mut p = vec![0u8; 264];
            put(&mut p, 0, &[10.0 + k as f32 / 60.0]);
            // Level at heading 0: the right axis is −X, the forward axis +Z.
            put(&mut p, 4 * 11, &[-1.0, 0.0, 0.0]);
            put(&mut p, 4 * 14, &[0.0, 0.0, 1.0]);
            put(&mut p, 4 * 34, &[0.0, -0.8]);
            vec![p]
        }
        other => panic!("{other}"),
    }
}

fn trislide(args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_trislide"));
    c.args(args).stdout(Stdio::piped()).stderr(Stdio::piped());
    c
}

/// Each of Live for Speed's, Forza's, F1's and Codemasters' packets sent to every other
/// `--game`: 20 runs, four at a time, each a third of a second of packets; the machine stays parked on every
/// logged tick, no packet is accepted, and the text summary names the reason.
#[test]
fn another_games_packets_leave_the_machine_parked() {
    let sources = ["lfs", "forza", "f1", "codemasters"];
    let games = ["lfs", "forza", "beamng", "f1", "codemasters", "xplane"];
    let mut runs = Vec::new();
    for source in sources {
        for game in games.iter().filter(|g| **g != source) {
            runs.push((source, *game));
        }
    }
    assert_eq!(runs.len(), 20);
    // Four at a time, so that the suite stays quick on two cores.
    for batch in runs.chunks(4) {
        let started: Vec<_> = batch
            .iter()
            .map(|(source, game)| {
                let listen = format!("127.0.0.1:{}", free_port());
                let log = temp(&format!("pair-{source}-{game}.csv"));
                let child = trislide(&[
                    "drive",
                    "--game",
                    game,
                    "--listen",
                    &listen,
                    "--send",
                    "127.0.0.1:9",
                    "--duration",
                    "1.0",
                    "--ramp",
                    "0.1",
                    "--rate",
                    "500",
                    "--no-realtime",
                    "--log",
                    log.to_str().unwrap(),
                ])
                .spawn()
                .unwrap();
                (source, game, listen, log, child)
            })
            .collect();
        std::thread::sleep(Duration::from_millis(400));
        let sender = UdpSocket::bind("127.0.0.1:0").unwrap();
        for k in 0..20 {
            for (source, _, listen, _, _) in &started {
                for p in packets(source, k) {
                    sender.send_to(&p, listen).unwrap();
                }
            }
            std::thread::sleep(Duration::from_millis(16));
        }
        for (source, game, _, log, child) in started {
            let out = child.wait_with_output().unwrap();
            let stderr = String::from_utf8_lossy(&out.stderr);
            assert!(out.status.success(), "{source} to {game}: {stderr}");
            assert!(stderr.contains(" accepted, "), "{stderr}");
            assert!(
                stderr.contains("(0 accepted, ") && stderr.contains(" rejected: "),
                "{source} to {game}: {stderr}"
            );
            // Said while it runs, with what sends packets of that size, and in the summary
            // with what was expected.
            if (*source, *game) == ("forza", "lfs") {
                assert!(
                    stderr.contains("324-byte packets are not Live for Speed's: is another game sending here? Forza Data Out sends 232, 311 or 324"),
                    "{stderr}"
                );
                assert!(
                    stderr.contains(" size 324 bytes (Live for Speed sends 64 or 68"),
                    "{stderr}"
                );
            }
            let text = std::fs::read_to_string(&log).unwrap();
            let status = text
                .lines()
                .next()
                .unwrap()
                .split(',')
                .position(|c| c == "status")
                .unwrap();
            let rows: Vec<&str> = text.lines().skip(1).collect();
            assert!(rows.len() > 200, "{}", rows.len());
            for row in rows {
                let cell = row.split(',').nth(status).unwrap();
                assert!(cell.contains("parked"), "{source} to {game}: {row}");
            }
            let _ = std::fs::remove_file(log);
        }
    }
}

/// The default machine's travel fractions of a logged row's joints (mm), as the README
/// defines them: `d / S` for a carriage, `(l − l_min) / (l_max − l_min)` for a leg.
/// Runs `trislide ARGS`, which must succeed; its standard output.
fn checked(args: &[&str]) -> String {
    let out = trislide(args).output().unwrap();
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn fractions(m: &Platform, joints_mm: &[f64]) -> [f64; 6] {
    let [l_min, l_max] = m.leg_length_range();
    std::array::from_fn(|k| {
        let q = joints_mm[k] / 1e3;
        let x = if k < 3 {
            q / m.slideways()[k].length
        } else {
            (q - l_min) / (l_max - l_min)
        };
        x.clamp(0.0, 1.0)
    })
}

fn board() -> (TTYPort, TTYPort, String) {
    let (mut controller, port) = TTYPort::pair().unwrap();
    controller.set_timeout(Duration::from_millis(200)).unwrap();
    let name = port.name().unwrap();
    (controller, port, name)
}

fn record(mut controller: TTYPort, seconds: f64) -> std::thread::JoinHandle<Vec<u8>> {
    std::thread::spawn(move || {
        let mut got = Vec::new();
        let mut buffer = [0u8; 4096];
        let end = Instant::now() + Duration::from_secs_f64(seconds);
        while Instant::now() < end {
            match controller.read(&mut buffer) {
                Ok(n) => got.extend_from_slice(&buffer[..n]),
                Err(_) => std::thread::sleep(Duration::from_millis(1)),
            }
        }
        got
    })
}

/// A rig file as the builder writes it: Live for Speed, its surge off, two SMC3
/// boards on pseudo-terminals with channels and counts of their own, 100 frames a second.
/// Every frame on each board is a logged set-point through that map (within one count, in
/// the log's order); a hard stop gives neither surge nor pitch; the log's `in_kind` and
/// `in_values` carry the game's input.
#[test]
fn a_rig_file_maps_each_boards_channels_and_gains() {
    let (c1, _p1, n1) = board();
    let (c2, _p2, n2) = board();
    let port = free_port();
    let log = temp("rig-log.csv");
    let rig = temp("rig.toml");
    std::fs::write(
        &rig,
        format!(
            "game = \"lfs\"\nlisten = \"localhost:{port}\"\nramp_s = 0.2\nrealtime = false\n\
             [effects]\nsurge = 1.0\n[games.lfs.effects]\nsurge = 0.0\n\
             [[output]]\nto = \"serial:{n1}\"\nformat = \"smc3\"\nrate_hz = 100\n\
             channels = [\"l1\", \"d2\", \"d3\"]\ncounts = [[900, 100], [0, 1023], [200, 800]]\n\
             [[output]]\nto = \"serial:{n2}\"\nformat = \"smc3\"\nrate_hz = 100\n\
             channels = [\"d1\", \"l2\", \"l3\"]\ncounts = [[0, 1023], [0, 1023], [300, 700]]\n"
        ),
    )
    .unwrap();
    let child = trislide(&[
        "drive",
        "--rig",
        rig.to_str().unwrap(),
        "--duration",
        "1.6",
        "--log",
        log.to_str().unwrap(),
        "--json",
    ])
    .spawn()
    .unwrap();
    let (r1, r2) = (record(c1, 4.0), record(c2, 4.0));
    std::thread::sleep(Duration::from_millis(300));
    let sender = UdpSocket::bind("127.0.0.1:0").unwrap();
    for k in 0..70 {
        for p in packets("lfs", k) {
            sender.send_to(&p, format!("127.0.0.1:{port}")).unwrap();
        }
        std::thread::sleep(Duration::from_millis(16));
    }
    let out = child.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(report["output_errors"], 0, "{report}");
    assert!(report["accepted"].as_u64().unwrap() > 50, "{report}");
    assert_eq!(report["effects"]["surge"], 0.0, "{report}");
    let text = std::fs::read_to_string(&log).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|c| *c == name).unwrap();
    let (d1, kind, values, x, pitch, received) = (
        col("d1_mm"),
        col("in_kind"),
        col("in_values"),
        col("x_mm"),
        col("pitch_deg"),
        col("received"),
    );
    let m = Platform::paper_optimum();
    let mut mapped: [Vec<[i64; 3]>; 2] = [Vec::new(), Vec::new()];
    let maps: [[(usize, [f64; 2]); 3]; 2] = [
        [(3, [900.0, 100.0]), (1, [0.0, 1023.0]), (2, [200.0, 800.0])],
        [(0, [0.0, 1023.0]), (4, [0.0, 1023.0]), (5, [300.0, 700.0])],
    ];
    let mut with_input = 0;
    for row in text.lines().skip(1) {
        let cells: Vec<&str> = row.split(',').collect();
        let joints: Vec<f64> = cells[d1..d1 + 6]
            .iter()
            .map(|c| c.parse().unwrap())
            .collect();
        let f = fractions(&m, &joints);
        for b in 0..2 {
            mapped[b].push(maps[b].map(|(k, [s, e])| (s + f[k] * (e - s)).round() as i64));
        }
        // Neither surge nor pitch from the hard stop.
        let (xv, pv): (f64, f64) = (cells[x].parse().unwrap(), cells[pitch].parse().unwrap());
        assert!(xv.abs() < 0.05 && pv.abs() < 0.01, "{row}");
        if cells[received] != "0" {
            with_input += 1;
            assert_eq!(cells[kind], "lfs", "{row}");
            let v: Vec<f64> = cells[values]
                .split(';')
                .map(|v| v.parse().unwrap())
                .collect();
            assert_eq!(v.len(), 6, "{row}");
            // The decoded motion, SI: braking at 8 m/s² (before the gains), gravity up.
            assert!(
                (v[0] + 8.0).abs() < 1e-4 && (v[2] - 9.80665).abs() < 1e-4,
                "{row}"
            );
        }
    }
    assert!(with_input > 50, "{with_input}");
    for (b, bytes) in [r1.join().unwrap(), r2.join().unwrap()].iter().enumerate() {
        assert!(bytes.len() >= 15 * 100, "board {b}: {} bytes", bytes.len());
        assert_eq!(bytes.len() % 15, 0);
        let mut at = 0;
        for frame in bytes.chunks_exact(15) {
            let v: Vec<i64> = frame
                .chunks_exact(5)
                .enumerate()
                .map(|(n, f)| {
                    assert_eq!((f[0], f[1], f[4]), (b'[', b'A' + n as u8, b']'));
                    i64::from(f[2]) << 8 | i64::from(f[3])
                })
                .collect();
            let close = |row: &[i64; 3]| row.iter().zip(&v).all(|(a, b)| (a - b).abs() <= 1);
            at += mapped[b][at..].iter().position(close).unwrap_or_else(|| {
                panic!("board {b}: frame {v:?} is no logged set-point after row {at}")
            });
        }
        // Inverted channel: l1 at home is 900 + x (100 − 900), not x · 1023.
        let home = fractions(&m, &{
            let q = trislide::inverse_kinematics(&m, &trislide::Pose::HOME)
                .unwrap()
                .joints
                .to_mm();
            q.to_vec()
        });
        if b == 0 {
            let first = i64::from(bytes[2]) << 8 | i64::from(bytes[3]);
            assert_eq!(first, (900.0 - home[3] * 800.0).round() as i64);
        }
    }
    let _ = std::fs::remove_file(log);
    let _ = std::fs::remove_file(rig);
}

/// `drive --rig rig.toml --test d2 --duration 6 --log LOG`: d2 spans at least 10 mm, the
/// other five joints stay where home puts them (within 0.01 mm); the summary says which axis
/// moved.
#[test]
fn the_wiring_test_moves_one_actuator_alone() {
    let rig = temp("wiring.toml");
    let log = temp("wiring.csv");
    let out_port = free_port();
    std::fs::write(
        &rig,
        format!(
            "listen = \"localhost:{}\"\nramp_s = 1.0\nrate_hz = 500\nrealtime = false\n[[output]]\nto = \"udp:localhost:{out_port}\"\nformat = \"smc3\"\nchannels = [\"d1\", \"d2\", \"d3\"]\n",
            free_port()
        ),
    )
    .unwrap();
    let out: Output = trislide(&[
        "drive",
        "--rig",
        rig.to_str().unwrap(),
        "--test",
        "d2",
        "--duration",
        "6",
        "--log",
        log.to_str().unwrap(),
    ])
    .output()
    .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("wiring test: d2 moved from"), "{stderr}");
    let text = std::fs::read_to_string(&log).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let d1 = header.iter().position(|c| *c == "d1_mm").unwrap();
    let mut range = [[f64::MAX, f64::MIN]; 6];
    for row in text.lines().skip(1) {
        let cells: Vec<&str> = row.split(',').collect();
        for k in 0..6 {
            let v: f64 = cells[d1 + k].parse().unwrap();
            range[k] = [range[k][0].min(v), range[k][1].max(v)];
        }
    }
    let span = |k: usize| range[k][1] - range[k][0];
    assert!(span(1) >= 10.0, "d2 spans {} mm", span(1));
    // The park at the end takes over the command's rate in pose space (no jolt), and the
    // one-actuator curve bends away from that tangent: the others move by micrometres then.
    for k in [0, 2, 3, 4, 5] {
        assert!(span(k) < 0.01, "joint {k} moved {} mm", span(k));
    }
    let _ = std::fs::remove_file(log);
    let _ = std::fs::remove_file(rig);
}

/// The smaller things: `localhost` and game names in any case are taken; `--output-rate`
/// above the tick rate is refused; `--check` prints each output's counts at home and at the
/// travel ends (the inverted channel the other way round) and moves nothing; a rig file's
/// error names the file, the line and the key.
#[test]
fn addresses_names_rates_and_the_check() {
    let out = trislide(&[
        "drive",
        "--game",
        "LFS",
        "--listen",
        "localhost:0",
        "--from",
        "localhost",
        "--duration",
        "0.2",
        "--no-realtime",
        "--json",
    ])
    .output()
    .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = trislide(&[
        "drive",
        "--output-rate",
        "2000",
        "--duration",
        "0.1",
        "--no-realtime",
    ])
    .output()
    .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("--output-rate 2000: more frames a second than the loop's 1000"),
        "{stderr}"
    );
    let root = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../rigs/smc3-two-boards.toml"
    );
    let stdout = checked(&["drive", "--rig", root, "--check"]);
    assert!(stdout.contains("A: d1 counts 0 at travel start (0.0 mm), 512 at home (135.0 mm), 1023 at travel end (270.0 mm)"), "{stdout}");
    assert!(
        stdout.contains("C: l3 counts 1023 at travel start") && stdout.contains("inverted"),
        "{stdout}"
    );
    let odrive = concat!(env!("CARGO_MANIFEST_DIR"), "/../../rigs/odrive.toml");
    checked(&["drive", "--rig", odrive, "--check"]);
    // The predictive cueing from the rig file, its [mpc] over the platform's; a flag wins.
    let predictive = temp("predictive.toml");
    std::fs::write(
        &predictive,
        "game = \"lfs\"\n[cueing]\nkind = \"mpc\"\n[mpc]\nhorizon_s = 2.4\ntilt_rate_max_deg_s = [inf, 2.5]\nrotation_pass_hz = 1.0\nreference_decay_s = [inf, 2.0, inf, inf, inf, inf]\n",
    )
    .unwrap();
    let predictive = predictive.to_str().unwrap();
    let stdout = checked(&["drive", "--rig", predictive, "--check"]);
    assert!(stdout.contains("cueing: mpc;"), "{stdout}");
    assert!(
        stdout.contains("mpc: horizon_s 2.4, step_s 0.2, step_growth 1.35 (5 steps)"),
        "{stdout}"
    );
    // ln(1 + 2.4 · 0.35 / 0.2) / ln 1.35 = 5.49: five growing steps; the roll unbounded.
    assert!(
        stdout.contains(
            "angular_velocity_weight [0.2, 0.4, 1.0] per (°/s)², tilt_rate_max_deg_s [none, 2.5], rotation_pass_hz 1, reference_decay_s [inf, 2.0, inf, inf, inf, inf]"
        ),
        "{stdout}"
    );
    let stdout = checked(&[
        "drive", "--rig", predictive, "--cueing", "washout", "--check",
    ]);
    assert!(
        stdout.contains("cueing: washout;") && !stdout.contains("mpc: "),
        "{stdout}"
    );
    let _ = std::fs::remove_file(predictive);
    let bad = temp("bad.toml");
    std::fs::write(&bad, "game = \"lfs\"\n[[output]]\nto = \"udp:localhost:9\"\nformat = \"smc3\"\nchanels = [\"d1\"]\n").unwrap();
    let out = trislide(&["drive", "--rig", bad.to_str().unwrap(), "--check"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("bad.toml line 5") && stderr.contains("chanels"),
        "{stderr}"
    );
    let _ = std::fs::remove_file(bad);
    // A serial port too slow for its frames is refused by the check as by a run, before
    // any port is opened (this path need not exist): two ODrive axes' lines, 58 bytes at
    // most, 250 a second need 145 000 baud.
    let slow = temp("slow.toml");
    std::fs::write(
        &slow,
        "game = \"lfs\"\n[[output]]\nto = \"serial:/dev/nonexistent-trislide@115200\"\nformat = \"odrive\"\nmm_per_turn = 5.0\nrate_hz = 250\nchannels = [\"d1\", \"d2\"]\n",
    )
    .unwrap();
    for extra in [&["--check"][..], &["--duration", "1"][..]] {
        let mut args = vec!["drive", "--rig", slow.to_str().unwrap()];
        args.extend_from_slice(extra);
        let out = trislide(&args).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{extra:?}");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(
            stderr.contains("need 145000 baud, more than the port's 115200"),
            "{extra:?}: {stderr}"
        );
    }
    let _ = std::fs::remove_file(slow);
}
