//! `trislide cue` and `trislide drive` run as a user runs them; the loopback test exchanges
//! packets with `drive` through the replay client for several seconds.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::needless_range_loop)]

use std::net::UdpSocket;
use std::process::{Command, Stdio};

use trislide::drive::status;
use trislide_cli::shared::packets::{InputPacket, OutputPacket, replay};

fn temp(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("trislide-drive-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

#[test]
fn packets_round_trip_and_reject_garbage() {
    let p = InputPacket {
        kind: 2,
        sequence: 77,
        time: 1.25,
        values: [1.0, -2.0, 3.5, 0.1, 0.2, -0.3],
    };
    let bytes = p.encode();
    assert_eq!(bytes.len(), 68);
    assert_eq!(&bytes[0..4], b"TSIN");
    assert_eq!(u16::from_le_bytes([bytes[4], bytes[5]]), 1);
    assert_eq!(
        u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]),
        77
    );
    assert_eq!(f64::from_le_bytes(bytes[20..28].try_into().unwrap()), 1.0);
    assert_eq!(InputPacket::decode(&bytes), Some(p));
    assert_eq!(InputPacket::decode(&bytes[..67]), None);
    let mut wrong = bytes;
    wrong[4] = 2;
    assert_eq!(InputPacket::decode(&wrong), None);
    let mut wrong = bytes;
    wrong[6] = 9;
    assert_eq!(InputPacket::decode(&wrong), None);
    let o = OutputPacket {
        status: 0x21,
        sequence: 5,
        time: 0.005,
        positions: [1.0; 6],
        speeds: [2.0; 6],
        turntable: [3.0, 4.0],
    };
    let bytes = o.encode();
    assert_eq!(bytes.len(), 132);
    assert_eq!(f64::from_le_bytes(bytes[124..132].try_into().unwrap()), 4.0);
    assert_eq!(OutputPacket::decode(&bytes), Some(o));
}

/// Offline cueing of a built-in scenario and of a CSV: the header, set-points within the
/// ratings, and a bad row reported by line.
#[test]
fn cue_writes_set_points() {
    let out = temp("braking.csv");
    let o = Command::new(env!("CARGO_BIN_EXE_trislide"))
        .args([
            "cue",
            "--scenario",
            "braking",
            "-o",
            out.to_str().unwrap(),
            "--json",
        ])
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let text = std::fs::read_to_string(&out).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "t_s,x_mm,y_mm,z_mm,roll_deg,pitch_deg,yaw_deg,d1_mm,d2_mm,d3_mm,l1_mm,l2_mm,l3_mm,d1_mm_s,d2_mm_s,d3_mm_s,l1_mm_s,l2_mm_s,l3_mm_s,status"
    );
    let rows: Vec<Vec<String>> = lines
        .map(|l| l.split(',').map(str::to_owned).collect())
        .collect();
    assert!(rows.len() > 7000);
    // Braking: the platform pitches nose-down (positive pitch about y, z up) while it lasts.
    let pitch_max = rows
        .iter()
        .map(|r| r[5].parse::<f64>().unwrap())
        .fold(f64::MIN, f64::max);
    assert!(pitch_max > 5.0, "{pitch_max}");
    for r in &rows {
        for k in 13..19 {
            let v: f64 = r[k].parse().unwrap();
            let limit = if k < 16 { 2000.0 } else { 500.0 };
            assert!(v.abs() <= limit * (1.0 + 1e-9));
        }
    }
    // A CSV with one bad row.
    let csv = temp("vehicle.csv");
    let mut text = String::from("t_s,fx_mps2,fy_mps2,fz_mps2,wx_deg_s,wy_deg_s,wz_deg_s\n");
    for k in 0..300 {
        let t = k as f64 * 0.01;
        if k == 100 {
            text.push_str("1.0,nan,0,9.81,0,0,0\n");
        } else {
            text.push_str(&format!("{t},1.0,0,9.81,0,0,5\n"));
        }
    }
    std::fs::write(&csv, text).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_trislide"))
        .args([
            "cue",
            "--input",
            csv.to_str().unwrap(),
            "-o",
            temp("cued.csv").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("line 102"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        std::fs::read_to_string(temp("cued.csv"))
            .unwrap()
            .lines()
            .count()
            > 2900
    );
}

/// The loopback test: `drive` runs for 6 s; the replay client sends vehicle motion at 60 Hz
/// for 2.5 s and listens for 3 s more. Set-points arrive at about the tick rate, in order,
/// within the ratings; the machine engages, and when the input stops the watchdog parks it
/// back at home.
#[test]
fn drive_and_replay_exchange_packets_and_the_watchdog_parks() {
    let receive = UdpSocket::bind("127.0.0.1:0").unwrap();
    let back = receive.local_addr().unwrap();
    let listen = {
        let probe = UdpSocket::bind("127.0.0.1:0").unwrap();
        probe.local_addr().unwrap()
    };
    let log = temp("drive-log.csv");
    let child = Command::new(env!("CARGO_BIN_EXE_trislide"))
        .args([
            "drive",
            "--listen",
            &listen.to_string(),
            "--send",
            &back.to_string(),
            "--duration",
            "6",
            "--watchdog",
            "0.2",
            "--ramp",
            "1",
            "--log",
            log.to_str().unwrap(),
            "--json",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(300));
    let samples: Vec<_> = (0..=250)
        .map(|k| (k as f64 * 0.01, [1.5, -1.0, 9.80665], [0.0, 0.0, 3.0]))
        .collect();
    let received = replay(&receive, listen, &samples, 60.0, 3.0).unwrap();
    let output = child.wait_with_output().unwrap();
    assert_eq!(
        output.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    assert!(
        !received.is_empty(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    // The rate: 1 kHz, with room for a busy machine.
    let window = received
        .iter()
        .filter(|(t, _)| (0.5..4.5).contains(t))
        .count();
    assert!(
        (2400..=4400).contains(&window),
        "{window} set-points in 4 s"
    );
    for pair in received.windows(2) {
        assert!(pair[1].1.sequence > pair[0].1.sequence, "out of order");
    }
    for (_, p) in &received {
        for k in 0..6 {
            let limit = if k < 3 { 2000.0 } else { 500.0 };
            assert!(p.speeds[k].abs() <= limit * (1.0 + 1e-9), "{:?}", p.speeds);
        }
    }
    assert!(
        received
            .iter()
            .any(|(t, p)| *t < 2.5 && p.status & status::ENGAGED != 0)
    );
    assert!(
        received
            .iter()
            .any(|(t, p)| *t > 2.5 && p.status & status::WATCHDOG != 0)
    );
    // Parked at home by the end of the listening: 2.5 s + 0.2 s watchdog + 1 s ramp + travel.
    let home = [
        135.0,
        135.0,
        135.0,
        150f64.hypot(550.0),
        150f64.hypot(550.0),
        150f64.hypot(550.0),
    ];
    let late: Vec<_> = received.iter().filter(|(t, _)| *t > 5.0).collect();
    assert!(!late.is_empty());
    for (_, p) in late {
        assert!(
            p.status & status::PARKED != 0,
            "{}",
            status::describe(p.status)
        );
        for k in 0..6 {
            assert!((p.positions[k] - home[k]).abs() < 1e-6, "{:?}", p.positions);
        }
    }
    let summary: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    assert!(summary["received"].as_u64().unwrap() > 100);
    assert!(std::fs::read_to_string(&log).unwrap().lines().count() > 4000);
}

/// A machine with a turntable: the sustained turn goes to the turntable one to one, the
/// platform's yaw stays at zero, and the torque column is `(I_tt + I_mech) α` while the
/// turn's rate ramps up (α from the turntable rate itself).
#[test]
fn turntable_takes_the_heading_and_its_torque_is_reported() {
    let text = std::fs::read_to_string(format!(
        "{}/../../platforms/paper-optimum.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap()
        + "\n[turntable]\ninertia_kgm2 = 120.0\n";
    let machine = temp("turntable.toml");
    std::fs::write(&machine, text).unwrap();
    let out = temp("turntable.csv");
    let o = Command::new(env!("CARGO_BIN_EXE_trislide"))
        .args([
            "-p",
            machine.to_str().unwrap(),
            "cue",
            "--scenario",
            "sustained-turn",
            "-o",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let text = std::fs::read_to_string(&out).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(
        &header[19..],
        &["status", "turntable_deg", "turntable_deg_s", "turntable_Nm"]
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| {
            l.split(',')
                .enumerate()
                .filter(|(k, _)| *k != 19)
                .map(|(_, v)| v.parse().unwrap())
                .collect()
        })
        .collect();
    // Mid-turn: 30°/s one to one, platform yaw zero.
    let mid = &rows[12_000];
    assert!((mid[20] - 30.0).abs() < 1e-6, "{mid:?}");
    assert!(mid[6].abs() < 1e-9);
    // Torque = (I_tt + I_z) α with I_z of the mechanism at home (its yaw is zero and the
    // platform nearly level): between 120 and 200 kg·m² in all.
    for k in (1200..1800).step_by(100) {
        let alpha = (rows[k + 1][20] - rows[k - 1][20]).to_radians() / 2e-3;
        if alpha.abs() > 0.05 {
            let inertia = rows[k][21] / alpha;
            assert!((120.0..200.0).contains(&inertia), "row {k}: {inertia}");
        }
    }
}

/// `trislide drive` started with `args` after the common ones (a short run that sends its
/// set-points nowhere and prints its summary as JSON), its output piped.
fn spawn_drive(listen: &str, args: &[&str]) -> std::process::Child {
    Command::new(env!("CARGO_BIN_EXE_trislide"))
        .args([
            "drive",
            "--listen",
            listen,
            "--send",
            "127.0.0.1:9",
            "--duration",
            "1.5",
        ])
        .args(["--ramp", "0.2", "--json"])
        // The ordinary scheduler unless the test asks otherwise (many runs share the cores).
        .args(if args.contains(&"--realtime") {
            &[][..]
        } else {
            &["--no-realtime"][..]
        })
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// Waits for a `spawn_drive` run: it succeeded, and its JSON summary.
fn drive_summary(child: std::process::Child) -> serde_json::Value {
    let out = child.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

/// `drive --game lfs`: Live for Speed's OutSim packets drive the machine; a packet of another
/// size is counted by its reason and ignored.
#[test]
fn drive_reads_live_for_speed_outsim_packets() {
    let port = std::net::UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let listen = format!("127.0.0.1:{port}");
    let child = spawn_drive(&listen, &["--game", "lfs"]);
    std::thread::sleep(std::time::Duration::from_millis(300));
    let sender = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    // Braking at 4 m/s² facing north (heading 0: forward is +Y of LFS's world).
    let mut packet = vec![0u8; 64];
    packet[28..32].copy_from_slice(&0f32.to_le_bytes());
    packet[32..36].copy_from_slice(&(-4f32).to_le_bytes());
    for k in 0..80u32 {
        // OutSim's time (ms) advances from packet to packet.
        packet[0..4].copy_from_slice(&(1000 + 10 * k).to_le_bytes());
        sender.send_to(&packet, &listen).unwrap();
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    sender.send_to(&[1u8, 2, 3], &listen).unwrap();
    let report = drive_summary(child);
    assert!(report["accepted"].as_u64().unwrap() >= 40, "{report}");
    assert_eq!(report["rejected_by_reason"]["size"], 1, "{report}");
    assert_eq!(
        report["received"].as_u64().unwrap(),
        report["accepted"].as_u64().unwrap() + 1,
        "{report}"
    );
    // With --no-realtime and no --cpu, the ordinary scheduler.
    assert!(
        report["realtime"]["sched_fifo_priority"].is_null(),
        "{report}"
    );
    assert_eq!(report["realtime"]["memory_locked"], false, "{report}");
    assert!(report["realtime"]["cpu"].is_null(), "{report}");
}

/// Without a real-time option the loop asks for SCHED_FIFO priority 80: where the system
/// allows it the loop runs so and says so; where not, it says at start that it runs at
/// ordinary priority and what that risks, and runs.
#[test]
fn drive_asks_for_real_time_by_default() {
    let out = Command::new(env!("CARGO_BIN_EXE_trislide"))
        .args(["drive", "--listen", "127.0.0.1:0", "--send", "127.0.0.1:9"])
        .args(["--duration", "0.3", "--ramp", "0.1", "--json"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    if report["realtime"]["sched_fifo_priority"] == 80 {
        assert_eq!(report["realtime"]["memory_locked"], true, "{report}");
        assert!(
            stderr.contains("the loop runs SCHED_FIFO priority 80, memory locked (the default; --no-realtime opts out)"),
            "{stderr}"
        );
    } else {
        assert!(
            report["realtime"]["sched_fifo_priority"].is_null(),
            "{report}"
        );
        assert!(
            stderr.contains(
                "the loop runs at ordinary priority: the real-time scheduler was refused"
            ) && stderr.contains("the watchdog may park the rig"),
            "{stderr}"
        );
    }
}

/// `drive --realtime 10 --cpu 0`: the loop runs under SCHED_FIFO with its memory locked, on
/// CPU 0, and says so on stderr and in its summary; where the OS refuses (no CAP_SYS_NICE or
/// CAP_IPC_LOCK), the run stops before the loop with exit status 2 and the reason. A CPU the
/// machine lacks and a priority outside 1 to 99 are refused by name.
#[test]
fn drive_runs_real_time_or_says_why_not() {
    let out = spawn_drive("127.0.0.1:0", &["--realtime", "10", "--cpu", "0"])
        .wait_with_output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    match out.status.code() {
        Some(0) => {
            let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
            assert_eq!(report["realtime"]["sched_fifo_priority"], 10, "{report}");
            assert_eq!(report["realtime"]["memory_locked"], true, "{report}");
            assert_eq!(report["realtime"]["cpu"], 0, "{report}");
            assert!(report["ticks"].as_u64().unwrap() > 1000, "{report}");
            assert!(
                stderr.contains("the loop runs SCHED_FIFO priority 10, memory locked, on CPU 0"),
                "{stderr}"
            );
        }
        Some(2) => assert!(
            stderr.contains("--realtime 10: the OS refused SCHED_FIFO: ")
                || stderr.contains("--realtime: cannot lock the process's memory (mlockall): "),
            "{stderr}"
        ),
        other => panic!("exit status {other:?}: {stderr}"),
    }
    for (args, expected) in [
        (["--cpu", "100000"], "--cpu 100000: there is no CPU 100000"),
        (["--realtime", "100"], "100 is not in 1..=99"),
        (["--realtime", "0"], "0 is not in 1..=99"),
    ] {
        let out = spawn_drive("127.0.0.1:0", &args)
            .wait_with_output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(expected), "{args:?}: {stderr}");
    }
}

/// `drive --game xplane --sim ADDR`: trislide subscribes to X-Plane's datarefs itself (six
/// RREF requests from its listening socket), X-Plane's answers drive the machine, and the
/// subscriptions are stopped (rate 0) at the end.
#[test]
fn drive_subscribes_to_x_plane_datarefs() {
    let sim = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    sim.set_read_timeout(Some(std::time::Duration::from_secs(5)))
        .unwrap();
    let port = std::net::UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let listen = format!("127.0.0.1:{port}");
    let sim_addr = sim.local_addr().unwrap().to_string();
    let child = spawn_drive(&listen, &["--game", "xplane", "--sim", &sim_addr]);
    let mut buffer = [0u8; 1024];
    let mut names = Vec::new();
    let mut from = None;
    for _ in 0..6 {
        let (n, addr) = sim.recv_from(&mut buffer).unwrap();
        assert_eq!(n, 413);
        assert_eq!(&buffer[..5], b"RREF\0");
        assert!(i32::from_le_bytes(buffer[5..9].try_into().unwrap()) > 0);
        let index = i32::from_le_bytes(buffer[9..13].try_into().unwrap());
        let name: String = buffer[13..413]
            .iter()
            .take_while(|b| **b != 0)
            .map(|b| *b as char)
            .collect();
        names.push((index, name));
        from = Some(addr);
    }
    names.sort();
    assert_eq!(names[0], (0, "sim/flightmodel/forces/g_nrml".to_string()));
    assert_eq!(names[5], (5, "sim/flightmodel/position/R".to_string()));
    // Answer as X-Plane does, to the socket that asked: 1.2 g normal, 0.3 g axial.
    let mut answer = b"RREF,".to_vec();
    for (index, value) in [
        (0i32, 1.2f32),
        (1, 0.3),
        (2, 0.0),
        (3, 0.0),
        (4, 0.0),
        (5, 2.0),
    ] {
        answer.extend_from_slice(&index.to_le_bytes());
        answer.extend_from_slice(&value.to_le_bytes());
    }
    for _ in 0..60 {
        sim.send_to(&answer, from.unwrap()).unwrap();
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    // At the end: six requests at rate 0.
    let mut stopped = 0;
    while stopped < 6 {
        let (n, _) = sim.recv_from(&mut buffer).unwrap();
        if n == 413 && i32::from_le_bytes(buffer[5..9].try_into().unwrap()) == 0 {
            stopped += 1;
        }
    }
    let report = drive_summary(child);
    assert!(report["accepted"].as_u64().unwrap() >= 30, "{report}");
    assert_eq!(report["rejected"], 0, "{report}");
}

/// `--sim` without `--game xplane` is refused with a reason.
#[test]
fn drive_refuses_sim_without_x_plane() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_trislide"))
        .args([
            "drive",
            "--game",
            "lfs",
            "--sim",
            "127.0.0.1:49000",
            "--duration",
            "0.1",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2), "{out:?}");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("--game xplane"), "{stderr}");
}

/// `drive --view`: the page's API says it is live, and `/api/live` is a WebSocket whose text
/// frames carry the set-point, its legs in 3D, the status, the input and the packet counters;
/// a pose packet shows in the frames that follow.
#[test]
fn drive_view_streams_live_frames() {
    use std::io::{Read, Write};
    let free = || {
        std::net::TcpListener::bind("127.0.0.1:0")
            .unwrap()
            .local_addr()
            .unwrap()
            .port()
    };
    let (view, udp) = (free(), free());
    let view_addr = format!("127.0.0.1:{view}");
    let listen = format!("127.0.0.1:{udp}");
    let mut child = Command::new(env!("CARGO_BIN_EXE_trislide"))
        .args([
            "drive",
            "--view",
            &view_addr,
            "--listen",
            &listen,
            "--send",
            "127.0.0.1:9",
            "--duration",
            "3",
            "--ramp",
            "0.2",
            "--watchdog",
            "2",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut stream = None;
    for _ in 0..100 {
        if let Ok(s) = std::net::TcpStream::connect(&view_addr) {
            stream = Some(s);
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    let mut stream = stream.expect("the live view listens");
    stream
        .set_read_timeout(Some(std::time::Duration::from_secs(5)))
        .unwrap();
    stream
        .write_all(
            format!(
                "GET /api/live HTTP/1.1\r\nHost: {view_addr}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n"
            )
            .as_bytes(),
        )
        .unwrap();
    // The handshake's answer, to its blank line.
    let mut head = Vec::new();
    let mut byte = [0u8; 1];
    while !head.ends_with(b"\r\n\r\n") {
        stream.read_exact(&mut byte).unwrap();
        head.push(byte[0]);
    }
    let head = String::from_utf8_lossy(&head);
    assert!(head.starts_with("HTTP/1.1 101"), "{head}");
    // RFC 6455's sample key gives this accept value.
    assert!(head.contains("s3pPLMBiTxaQ9kYGzzhZRbK+xOo="), "{head}");
    let mut frame = || -> serde_json::Value {
        let mut h = [0u8; 2];
        stream.read_exact(&mut h).unwrap();
        assert_eq!(h[0], 0x81, "a final text frame");
        let length = match h[1] & 0x7f {
            126 => {
                let mut b = [0u8; 2];
                stream.read_exact(&mut b).unwrap();
                usize::from(u16::from_be_bytes(b))
            }
            127 => {
                let mut b = [0u8; 8];
                stream.read_exact(&mut b).unwrap();
                u64::from_be_bytes(b) as usize
            }
            n => usize::from(n),
        };
        let mut payload = vec![0u8; length];
        stream.read_exact(&mut payload).unwrap();
        serde_json::from_slice(&payload).unwrap()
    };
    let first = frame();
    assert_eq!(first["source"], "trislide-v1");
    assert!(first["status_names"].as_str().unwrap().contains("parked"));
    assert_eq!(first["legs_3d"].as_array().unwrap().len(), 3);
    assert_eq!(first["packets"]["received"], 0);
    let sender = UdpSocket::bind("127.0.0.1:0").unwrap();
    for k in 0..50 {
        let p = InputPacket {
            kind: 2,
            sequence: k,
            time: 0.0,
            values: [0.0, 0.0, 25.0, 0.0, 0.0, 0.0],
        };
        sender.send_to(&p.encode(), &listen).unwrap();
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    let mut last = frame();
    for _ in 0..200 {
        if (last["pose"][2].as_f64().unwrap() - 25.0).abs() < 1e-6 {
            break;
        }
        last = frame();
    }
    assert!(
        (last["pose"][2].as_f64().unwrap() - 25.0).abs() < 1e-6,
        "{last}"
    );
    assert!(last["status_names"].as_str().unwrap().contains("engaged"));
    assert_eq!(last["input"]["kind"], "pose");
    assert!(
        last["packets"]["accepted"].as_u64().unwrap() >= 20,
        "{last}"
    );
    // The legs drawn are the IK's at the set-point's pose.
    let ik = trislide::inverse_kinematics(
        &trislide::Platform::paper_optimum(),
        &trislide::Pose::from_mm_deg([0.0, 0.0, 25.0, 0.0, 0.0, 0.0]),
    )
    .unwrap();
    let l1 = last["legs_3d"][0]["l_mm"].as_f64().unwrap();
    assert!((l1 - ik.legs[0].length * 1e3).abs() < 1e-6, "{l1}");
    let _ = child.kill();
    let _ = child.wait();
}
