//! `drive`'s controller outputs as a user wires them: the SMC3 firmware's frames on two
//! serial ports and an interface string with start and stop bytes on one (pseudo-terminal
//! pairs stand in for the boards), ODrive lines over UDP; each checked against the bytes the
//! firmware expects for the machine's home, computed here from the inverse kinematics.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::needless_range_loop)]

use std::io::Read;
use std::net::UdpSocket;
use std::process::{Command, Stdio};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use serialport::{SerialPort, TTYPort};
use trislide::{Platform, Pose, inverse_kinematics};
use trislide_cli::shared::packets::InputPacket;

/// The default machine's travel fractions at home (0 to 1: d1, d2, d3, l1, l2, l3).
fn home_fractions() -> [f64; 6] {
    let m = Platform::paper_optimum();
    let q = inverse_kinematics(&m, &Pose::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0))
        .unwrap()
        .joints
        .to_array();
    let [l_min, l_max] = m.leg_length_range();
    std::array::from_fn(|k| {
        if k < 3 {
            q[k] / m.slideways()[k].length
        } else {
            (q[k] - l_min) / (l_max - l_min)
        }
    })
}

/// A pseudo-terminal pair: the controller's end (read here) and the path trislide opens.
fn board() -> (TTYPort, TTYPort, String) {
    let (mut controller, port) = TTYPort::pair().unwrap();
    controller.set_timeout(Duration::from_millis(200)).unwrap();
    let name = port.name().unwrap();
    (controller, port, name)
}

/// Reads what arrives on a controller's end for `seconds`.
fn record(mut controller: TTYPort, seconds: f64) -> JoinHandle<Vec<u8>> {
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

fn free_port() -> u16 {
    UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// Sends pose packets (mm, deg) to `listen` for `seconds`.
fn send_poses(listen: &str, pose: [f64; 6], seconds: f64) {
    let sender = UdpSocket::bind("127.0.0.1:0").unwrap();
    let end = Instant::now() + Duration::from_secs_f64(seconds);
    let mut sequence = 0;
    while Instant::now() < end {
        let p = InputPacket {
            kind: 2,
            sequence,
            time: 0.0,
            values: pose,
        };
        sender.send_to(&p.encode(), listen).unwrap();
        sequence += 1;
        std::thread::sleep(Duration::from_millis(10));
    }
}

fn drive(args: &[&str]) -> std::process::Child {
    Command::new(env!("CARGO_BIN_EXE_trislide"))
        .arg("drive")
        .arg("--no-realtime")
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn finish(child: std::process::Child) -> serde_json::Value {
    let out = child.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

/// SMC3: `[A hi lo]` frames, 10 bits, the carriages on the first board and the legs on the
/// second; the first frames are home's; a commanded pose moves the first carriage.
#[test]
fn smc3_frames_reach_two_boards() {
    let (c1, _p1, n1) = board();
    let (c2, _p2, n2) = board();
    let listen = format!("127.0.0.1:{}", free_port());
    let (o1, o2) = (format!("serial:{n1}"), format!("serial:{n2}@500000"));
    let child = drive(&[
        "--format",
        "smc3",
        "--output",
        &o1,
        "--output",
        &o2,
        "--listen",
        &listen,
        "--duration",
        "1.5",
        "--ramp",
        "0.2",
        "--watchdog",
        "5",
        "--json",
    ]);
    let (r1, r2) = (record(c1, 4.0), record(c2, 4.0));
    std::thread::sleep(Duration::from_millis(300));
    send_poses(&listen, [30.0, 20.0, 15.0, 2.0, 0.0, 0.0], 0.8);
    let report = finish(child);
    let (b1, b2) = (r1.join().unwrap(), r2.join().unwrap());
    assert_eq!(report["format"], "smc3");
    assert_eq!(report["output_errors"], 0, "{report}");
    let home = home_fractions().map(|x| (x * 1023.0).round() as u16);
    for (bytes, board) in [(&b1, 0usize), (&b2, 1)] {
        assert!(
            bytes.len() >= 15 * 500,
            "board {board}: {} bytes",
            bytes.len()
        );
        assert_eq!(bytes.len() % 15, 0, "board {board}: whole frames only");
        let mut values = Vec::new();
        for frame in bytes.chunks_exact(15) {
            let mut v = [0u16; 3];
            for (m, motor) in frame.chunks_exact(5).enumerate() {
                assert_eq!(motor[0], b'[');
                assert_eq!(motor[1], b'A' + m as u8);
                assert_eq!(motor[4], b']');
                v[m] = u16::from(motor[2]) << 8 | u16::from(motor[3]);
                assert!(v[m] <= 1023);
            }
            values.push(v);
        }
        assert_eq!(
            values[0][..],
            home[3 * board..3 * board + 3],
            "board {board}'s first frame is home"
        );
        assert_eq!(values.last().unwrap()[..], home[3 * board..3 * board + 3]);
    }
    // The pose moved every carriage while it came.
    let moved = (0..3)
        .map(|m| {
            b1.chunks_exact(15)
                .map(|f| {
                    (i32::from(f[5 * m + 2]) << 8 | i32::from(f[5 * m + 3])) - i32::from(home[m])
                })
                .map(i32::abs)
                .max()
                .unwrap()
        })
        .min()
        .unwrap();
    assert!(moved > 5, "{moved}");
}

/// A template at 100 frames a second with start and stop strings: `GO\n`, 5-byte frames (two
/// 16-bit counts and a CR), `ST\n` once parked.
#[test]
fn template_with_start_and_stop_strings() {
    let (c, _p, n) = board();
    let listen = format!("127.0.0.1:{}", free_port());
    let output = format!("serial:{n}@115200");
    let child = drive(&[
        "--format",
        "template",
        "--template",
        "<Axis1a><Axis4a><13>",
        "--bits",
        "16",
        "--start",
        "GO<10>",
        "--stop",
        "ST<10>",
        "--output",
        &output,
        "--output-rate",
        "100",
        "--listen",
        &listen,
        "--duration",
        "1",
        "--ramp",
        "0.2",
        "--json",
    ]);
    let r = record(c, 4.0);
    std::thread::sleep(Duration::from_millis(300));
    send_poses(&listen, [-20.0, 10.0, -15.0, 0.0, 2.0, 0.0], 0.5);
    let report = finish(child);
    let bytes = r.join().unwrap();
    assert_eq!(report["output_errors"], 0, "{report}");
    let home = home_fractions().map(|x| (x * 65535.0).round() as u16);
    // Frames before the start string: home, while parked.
    let start = bytes
        .windows(3)
        .position(|w| w == b"GO\n")
        .expect("a start string");
    assert_eq!(start % 5, 0);
    let frames_before: Vec<&[u8]> = bytes[..start].chunks_exact(5).collect();
    for f in &frames_before {
        assert_eq!(u16::from_be_bytes([f[0], f[1]]), home[0]);
        assert_eq!(u16::from_be_bytes([f[2], f[3]]), home[3]);
        assert_eq!(f[4], 13);
    }
    let rest = &bytes[start + 3..];
    let stop = rest
        .windows(3)
        .enumerate()
        .find(|(k, w)| k % 5 == 0 && *w == b"ST\n")
        .map(|(k, _)| k)
        .expect("a stop string on a frame boundary");
    let frames: Vec<&[u8]> = rest[..stop].chunks_exact(5).collect();
    assert!(frames.iter().all(|f| f[4] == 13));
    // About 100 frames a second for the run (1 s, then the park).
    let total = frames_before.len() + frames.len();
    assert!((100..=400).contains(&total), "{total} frames");
    let moved = frames
        .iter()
        .map(|f| (i32::from(u16::from_be_bytes([f[0], f[1]])) - i32::from(home[0])).abs())
        .max()
        .unwrap();
    assert!(moved > 100, "{moved}");
    // After the stop: home again.
    let last = frames.last().unwrap();
    assert_eq!(u16::from_be_bytes([last[0], last[1]]), home[0]);
}

/// ODrive over UDP: six `p` lines a frame, the turns of each actuator's travel at 5 mm a turn.
#[test]
fn odrive_lines_over_udp() {
    let controller = UdpSocket::bind("127.0.0.1:0").unwrap();
    controller
        .set_read_timeout(Some(Duration::from_secs(3)))
        .unwrap();
    let output = format!("udp:{}", controller.local_addr().unwrap());
    let listen = format!("127.0.0.1:{}", free_port());
    let child = drive(&[
        "--format",
        "odrive",
        "--mm-per-turn",
        "5",
        "--output",
        &output,
        "--listen",
        &listen,
        "--duration",
        "0.3",
        "--output-rate",
        "50",
        "--json",
    ]);
    let mut buffer = [0u8; 1024];
    let (n, _) = controller.recv_from(&mut buffer).unwrap();
    let report = finish(child);
    assert_eq!(report["format"], "odrive");
    let text = std::str::from_utf8(&buffer[..n]).unwrap();
    let m = Platform::paper_optimum();
    let [l_min, l_max] = m.leg_length_range();
    let home = home_fractions();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 6, "{text}");
    for (k, line) in lines.iter().enumerate() {
        let fields: Vec<&str> = line.split(' ').collect();
        assert_eq!(fields[0], "p");
        assert_eq!(fields[1], k.to_string());
        let travel_mm = if k < 3 {
            home[k] * m.slideways()[k].length * 1e3
        } else {
            home[k] * (l_max - l_min) * 1e3
        };
        let turns: f64 = fields[2].parse().unwrap();
        assert!(
            (turns - travel_mm / 5.0).abs() < 1e-5,
            "{line}: {travel_mm}"
        );
        assert_eq!(fields[3], "0.00000");
        assert_eq!(fields[4], "0");
    }
}

/// Outputs that cannot work are refused before the loop starts, with the reason.
#[test]
fn bad_outputs_are_refused() {
    let cases: [(&[&str], &str); 7] = [
        (
            &["--output", "tcp:1.2.3.4:5"],
            "udp:HOST:PORT or serial:PATH",
        ),
        (
            &["--format", "smc3", "--output", "udp:127.0.0.1:9"],
            "two outputs",
        ),
        (&["--format", "smc3"], "needs --output"),
        (
            &["--format", "odrive", "--output", "udp:127.0.0.1:9"],
            "--mm-per-turn",
        ),
        (
            &[
                "--format",
                "template",
                "--template",
                "<Axis9a>",
                "--output",
                "udp:127.0.0.1:9",
            ],
            "<Axis9a>",
        ),
        (
            &["--output", "serial:/dev/trislide-no-such-port"],
            "/dev/trislide-no-such-port",
        ),
        (
            &["--format", "warp", "--output", "udp:127.0.0.1:9"],
            "'warp'",
        ),
    ];
    for (args, expected) in cases {
        let out = Command::new(env!("CARGO_BIN_EXE_trislide"))
            .arg("drive")
            .args(args)
            .args(["--duration", "0.1"])
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(stderr.contains(expected), "{args:?}: {stderr}");
    }
    // A serial port too slow for the frames at the tick rate.
    let (_c, _p, n) = board();
    let out = Command::new(env!("CARGO_BIN_EXE_trislide"))
        .args([
            "drive",
            "--format",
            "template",
            "--template",
            "<Axis1a><Axis2a><Axis3a>",
            "--output",
            &format!("serial:{n}@9600"),
            "--duration",
            "0.1",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("set --output-rate"), "{stderr}");
}
