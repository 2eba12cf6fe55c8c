//! The web API of `trislide serve`: answers agree with the library's IK, bad requests get 4xx
//! answers with a message, and the server keeps serving.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::needless_range_loop)]

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};

use trislide::{Platform, Pose, inverse_kinematics};

fn start() -> SocketAddr {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let address = listener.local_addr().unwrap();
    std::thread::spawn(move || {
        trislide_cli::shared::web::serve_on(
            listener,
            &trislide::Machine::builtin("paper-optimum").unwrap(),
            None,
        )
    });
    address
}

/// One HTTP/1.1 request; the status code and the body.
fn request(
    address: SocketAddr,
    method: &str,
    path: &str,
    content_type: &str,
    body: &[u8],
) -> (u16, String) {
    let mut stream = TcpStream::connect(address).unwrap();
    let head = format!(
        "{method} {path} HTTP/1.1\r\nHost: localhost\r\nContent-Type: {content_type}\r\nContent-Length: {}\r\nConnection: close\r\n\r\n",
        body.len()
    );
    stream.write_all(head.as_bytes()).unwrap();
    let _ = stream.write_all(body);
    let mut response = Vec::new();
    let _ = stream.read_to_end(&mut response);
    let text = String::from_utf8_lossy(&response).into_owned();
    let status: u16 = text.split_whitespace().nth(1).unwrap().parse().unwrap();
    let body = text.split("\r\n\r\n").nth(1).unwrap_or("").to_owned();
    (status, body)
}

fn json(body: &str) -> serde_json::Value {
    serde_json::from_str(body).unwrap_or_else(|e| panic!("{e}: {body}"))
}

fn pose_body(p: [f64; 6]) -> String {
    format!(
        r#"{{"x_mm": {}, "y_mm": {}, "z_mm": {}, "roll_deg": {}, "pitch_deg": {}, "yaw_deg": {}}}"#,
        p[0], p[1], p[2], p[3], p[4], p[5]
    )
}

#[test]
fn the_page_and_the_machine_are_served() {
    let address = start();
    let (status, page) = request(address, "GET", "/", "text/plain", b"");
    assert_eq!(status, 200);
    assert!(page.contains("<canvas") && page.contains("/api/ik"));
    let (status, body) = request(address, "GET", "/api/machine", "text/plain", b"");
    assert_eq!(status, 200);
    let m = json(&body);
    assert_eq!(m["slideways"].as_array().unwrap().len(), 3);
    assert!((m["home_height_mm"].as_f64().unwrap() - 550.0).abs() < 1e-9);
    let x = m["extremes"]
        .as_array()
        .unwrap()
        .iter()
        .find(|e| e["axis"].as_str().unwrap().eq_ignore_ascii_case("x"))
        .unwrap();
    assert!((x["plus"].as_f64().unwrap() - 155.885).abs() < 1e-3, "{x}");
    assert_eq!(m["dynamics"], true);
    assert_eq!(m["live"], false);
    assert_eq!(m["profile"], false);
    // No profile plays here: /api/profile says so.
    let (status, body) = request(address, "GET", "/api/profile", "text/plain", b"");
    assert_eq!(status, 404);
    assert!(
        json(&body)["error"].as_str().unwrap().contains("--profile"),
        "{body}"
    );
    let (status, _) = request(address, "GET", "/nothing", "text/plain", b"");
    assert_eq!(status, 404);
    // three.js, vendored: the committed files byte for byte; nothing else under /vendor.
    for name in [
        "three.module.min.js",
        "three.core.min.js",
        "OrbitControls.js",
    ] {
        let (status, body) = request(
            address,
            "GET",
            &format!("/vendor/three/{name}"),
            "text/plain",
            b"",
        );
        assert_eq!(status, 200, "{name}");
        let committed = std::fs::read_to_string(format!(
            "{}/web/vendor/three/{name}",
            env!("CARGO_MANIFEST_DIR")
        ))
        .unwrap();
        assert_eq!(body, committed, "{name}");
    }
    assert!(page.contains("/vendor/three/three.module.min.js"));
    let (status, _) = request(
        address,
        "GET",
        "/vendor/three/../Cargo.toml",
        "text/plain",
        b"",
    );
    assert_eq!(status, 404);
    // No live drive behind `serve`.
    let (status, body) = request(address, "GET", "/api/live", "text/plain", b"");
    assert!(status == 404 || status == 400, "{status} {body}");
}

/// A trajectory's samples carry the actuator forces of the inverse dynamics at each (the
/// description has `[mass]`): at rest, the static forces.
#[test]
fn trajectories_carry_actuator_forces() {
    let address = start();
    let mut csv = String::from("t_s,x_mm,y_mm,z_mm,roll_deg,pitch_deg,yaw_deg\n");
    for k in 0..5 {
        csv.push_str(&format!("{},10,-5,20,1,2,3\n", f64::from(k) * 0.1));
    }
    let (status, body) = request(
        address,
        "POST",
        "/api/trajectory",
        "text/csv",
        csv.as_bytes(),
    );
    assert_eq!(status, 200, "{body}");
    let samples = json(&body)["samples"].as_array().unwrap().clone();
    let machine = trislide::Machine::builtin("paper-optimum").unwrap();
    let state = trislide::dynamics::MotionState::at_rest(Pose::from_mm_deg([
        10.0, -5.0, 20.0, 1.0, 2.0, 3.0,
    ]));
    let want = trislide::dynamics::inverse_dynamics(
        &machine.platform,
        machine.dynamics.as_ref().unwrap(),
        &state,
    )
    .unwrap()
    .efforts();
    for s in &samples {
        let got: Vec<f64> = s["efforts_N"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        for k in 0..6 {
            assert!((got[k] - want[k]).abs() < 1e-6, "{k}: {got:?} vs {want:?}");
        }
    }
    // The legs carry the weight: every leg force is a push.
    assert!(want[3..].iter().all(|f| *f > 100.0), "{want:?}");
}

#[test]
fn ik_answers_agree_with_the_library() {
    let address = start();
    let machine = Platform::paper_optimum();
    for p in [
        [0.0; 6],
        [20.0, -10.0, 30.0, 5.0, -3.0, 10.0],
        [400.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    ] {
        let (status, body) = request(
            address,
            "POST",
            "/api/ik",
            "application/json",
            pose_body(p).as_bytes(),
        );
        assert_eq!(status, 200, "{body}");
        let v = json(&body);
        let ik = inverse_kinematics(&machine, &Pose::from_mm_deg(p)).unwrap();
        let q = ik.joints.to_mm();
        for (k, key) in ["d1_mm", "d2_mm", "d3_mm", "l1_mm", "l2_mm", "l3_mm"]
            .iter()
            .enumerate()
        {
            assert!((v[key].as_f64().unwrap() - q[k]).abs() < 1e-9);
        }
        assert_eq!(v["reachable"], ik.is_reachable());
        let legs = v["legs_3d"].as_array().unwrap();
        for i in 0..3 {
            assert!((legs[i]["l_mm"].as_f64().unwrap() - q[3 + i]).abs() < 1e-9);
            let joint = &legs[i]["joint_mm"];
            assert!((joint[2].as_f64().unwrap() - ik.legs[i].joint.z * 1e3).abs() < 1e-9);
        }
        if !ik.is_reachable() {
            assert!(!v["violation_text"].as_array().unwrap().is_empty());
        }
    }
}

#[test]
fn bad_requests_get_4xx_and_the_server_keeps_serving() {
    let address = start();
    let big = vec![b'1'; 2 << 20];
    let cases: Vec<(&str, &str, Vec<u8>)> = vec![
        ("/api/ik", "application/json", b"{not json".to_vec()),
        (
            "/api/ik",
            "application/json",
            br#"{"x_mm": NaN, "y_mm": 0, "z_mm": 0, "roll_deg": 0, "pitch_deg": 0, "yaw_deg": 0}"#
                .to_vec(),
        ),
        ("/api/ik", "application/json", br#"{"x_mm": 1}"#.to_vec()),
        (
            "/api/ik",
            "application/json",
            pose_body([1e12, 0.0, 0.0, 0.0, 0.0, 0.0]).into_bytes(),
        ),
        (
            "/api/ik",
            "application/json",
            pose_body([0.0, 0.0, 0.0, 0.0, 5000.0, 0.0]).into_bytes(),
        ),
        ("/api/ik", "text/plain", pose_body([0.0; 6]).into_bytes()),
        ("/api/ik", "application/json", big.clone()),
        ("/api/trajectory", "text/csv", b"t_s,x_mm\n0,1\n".to_vec()),
        (
            "/api/trajectory",
            "text/csv",
            b"t_s,x_mm,y_mm,z_mm,roll_deg,pitch_deg,yaw_deg\n0,0,0,0,0,0,0\n0.1,x,0,0,0,0,0\n"
                .to_vec(),
        ),
        ("/api/trajectory", "text/csv", big),
    ];
    for (path, content_type, body) in cases {
        let (status, answer) = request(address, "POST", path, content_type, &body);
        assert!(
            (400..500).contains(&status),
            "{path} {}: {status} {answer}",
            String::from_utf8_lossy(&body[..body.len().min(60)])
        );
        if status != 413 || !answer.is_empty() {
            assert!(json(&answer)["error"].is_string(), "{answer}");
        }
    }
    // Still serving.
    let (status, _) = request(
        address,
        "POST",
        "/api/ik",
        "application/json",
        pose_body([0.0; 6]).as_bytes(),
    );
    assert_eq!(status, 200);
    let (status, body) = request(
        address,
        "POST",
        "/api/trajectory",
        "text/csv",
        b"t_s,x_mm,y_mm,z_mm,roll_deg,pitch_deg,yaw_deg\n0,0,0,0,0,0,0\n0.5,10,0,0,0,0,0\n",
    );
    assert_eq!(status, 200);
    assert_eq!(json(&body)["samples"].as_array().unwrap().len(), 2);
}

/// One client may hold at most `PER_CLIENT` connections open: with that many requests' bodies
/// left hanging, the next request is refused with 429, and answered again once they go.
#[test]
fn one_client_cannot_hold_the_server() {
    let address = start();
    let limit = trislide_cli::shared::web::PER_CLIENT;
    let mut hanging = Vec::new();
    for _ in 0..limit {
        let mut s = TcpStream::connect(address).unwrap();
        s.write_all(
            b"POST /api/ik HTTP/1.1\r\nHost: localhost\r\nContent-Type: application/json\r\nContent-Length: 100\r\n\r\n{",
        )
        .unwrap();
        hanging.push(s);
    }
    // Let the server read every head.
    std::thread::sleep(std::time::Duration::from_millis(300));
    let (status, body) = request(
        address,
        "POST",
        "/api/ik",
        "application/json",
        pose_body([0.0; 6]).as_bytes(),
    );
    assert_eq!(status, 429, "{body}");
    assert!(json(&body)["error"].as_str().unwrap().contains("in flight"));
    drop(hanging);
    std::thread::sleep(std::time::Duration::from_millis(300));
    let (status, body) = request(
        address,
        "POST",
        "/api/ik",
        "application/json",
        pose_body([0.0; 6]).as_bytes(),
    );
    assert_eq!(status, 200, "{body}");
}

/// Found by fuzzing: a wrong method and a plain GET of the WebSocket route answered without
/// a JSON `error` (once, when the server was axum's: its own empty 405 and text 400). Every
/// refusal is JSON.
#[test]
fn every_refusal_is_json() {
    let address = start();
    for (method, path) in [
        ("PUT", "/api/trajectory"),
        ("DELETE", "/api/ik"),
        ("POST", "/api/machine"),
        ("GET", "/api/live"),
    ] {
        let (status, body) = request(address, method, path, "text/plain", b"");
        assert!((400..500).contains(&status), "{method} {path}: {status}");
        let value = json(&body);
        assert!(value["error"].is_string(), "{method} {path}: {body}");
    }
}
