//! Games' telemetry to the vehicle frame, by closed forms: a car facing any heading that
//! accelerates forward feels it along x; a car pitched nose up at rest feels gravity's share
//! along x; a turning car's yaw rate is about z; bad packets are rejected by reason. Each
//! game's packets, built here from the layouts in the module docs, and replayed as a stream
//! with steps, pauses, teleports and garbage through the real-time loop, never take a
//! set-point outside the machine's limits.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use trislide::Platform;
use trislide::drive::telemetry::{Decoder, Game, Rejection, xplane};
use trislide::drive::{DriveOptions, Driver, Input};
use trislide::dynamics::ActuatorRatings;

/// A stateless decode of one packet, as a fresh decoder reads it.
fn decode(game: Game, bytes: &[u8], gravity: f64) -> Result<Input, Rejection> {
    Decoder::new(game, gravity)
        .decode(bytes)
        .map(|i| i.expect("an input"))
}

const G: f64 = 9.80665;

/// A clock every built packet takes the next count of (ms or frames), so that a decoder's
/// stream always advances.
static CLOCK: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(1000);

fn tick() -> u32 {
    CLOCK.fetch_add(17, std::sync::atomic::Ordering::Relaxed)
}

fn put(buffer: &mut [u8], offset: usize, values: &[f32]) {
    for (k, v) in values.iter().enumerate() {
        buffer[offset + 4 * k..offset + 4 * k + 4].copy_from_slice(&v.to_le_bytes());
    }
}

fn motion(input: Input) -> ([f64; 3], [f64; 3]) {
    match input {
        Input::Vehicle {
            specific_force,
            angular_velocity,
        } => (specific_force, angular_velocity),
        other => panic!("{other:?}"),
    }
}

fn close(a: [f64; 3], b: [f64; 3]) -> bool {
    a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-5)
}

/// An OutSimPack: angular velocity, heading, pitch, roll, acceleration (world frame).
fn lfs(omega: [f32; 3], heading: f32, pitch: f32, roll: f32, accel: [f32; 3], id: bool) -> Vec<u8> {
    let mut p = vec![0u8; if id { 68 } else { 64 }];
    p[0..4].copy_from_slice(&tick().to_le_bytes());
    put(&mut p, 4, &omega);
    put(&mut p, 16, &[heading, pitch, roll]);
    put(&mut p, 28, &accel);
    p
}

#[test]
fn live_for_speed_outsim() {
    for heading in [0.0f32, 0.7, 1.5707964, -2.4] {
        // Forward in LFS's world at heading H is (−sin H, cos H, 0).
        let a = 3.0f32;
        let accel = [-a * heading.sin(), a * heading.cos(), 0.0];
        let (f, w) = motion(
            decode(
                Game::Lfs,
                &lfs([0.0, 0.0, 0.4], heading, 0.0, 0.0, accel, false),
                G,
            )
            .unwrap(),
        );
        assert!(close(f, [3.0, 0.0, G]), "{heading}: {f:?}");
        // A yaw rate about the world's up is about the car's up.
        assert!(close(w, [0.0, 0.0, 0.4]), "{w:?}");
    }
    // Nose up by 10° at rest: gravity's share along the car's forward axis.
    let pitch = 10f32.to_radians();
    let (f, _) = motion(
        decode(
            Game::Lfs,
            &lfs([0.0; 3], 0.3, pitch, 0.0, [0.0; 3], true),
            G,
        )
        .unwrap(),
    );
    let p = f64::from(pitch);
    assert!(close(f, [G * p.sin(), 0.0, G * p.cos()]), "{f:?}");
    // OutSimPack2 with Opts 0x0c (time and main): 64 bytes; with LFST and ID too (0x0f): 72.
    let mut p2 = vec![0u8; 72];
    p2[0..4].copy_from_slice(b"LFST");
    put(&mut p2, 12, &[0.0, 0.0, 0.2]);
    put(&mut p2, 36, &[0.0, 2.0, 0.0]);
    let (f, w) = motion(decode(Game::Lfs, &p2, G).unwrap());
    assert!(
        close(f, [2.0, 0.0, G]) && close(w, [0.0, 0.0, 0.2]),
        "{f:?} {w:?}"
    );
    // Wrong sizes and non-finite values.
    assert_eq!(decode(Game::Lfs, &[0u8; 10], G), Err(Rejection::Size));
    let mut bad = lfs([0.0; 3], 0.0, 0.0, 0.0, [0.0; 3], false);
    put(&mut bad, 28, &[f32::NAN]);
    assert_eq!(decode(Game::Lfs, &bad, G), Err(Rejection::NotFinite));
}

/// A Forza Sled packet: IsRaceOn, acceleration and angular velocity (car frame), attitude.
fn forza(size: usize, racing: bool, accel: [f32; 3], omega: [f32; 3], ypr: [f32; 3]) -> Vec<u8> {
    let mut p = vec![0u8; size];
    p[0..4].copy_from_slice(&u32::from(racing).to_le_bytes());
    p[4..8].copy_from_slice(&tick().to_le_bytes());
    put(&mut p, 20, &accel);
    put(&mut p, 44, &omega);
    put(&mut p, 56, &ypr);
    p
}

#[test]
fn forza_data_out() {
    for size in [232, 311, 324] {
        // 2 m/s² forward (local Z), yawing left at 0.3 rad/s (about local Y, up), level.
        let (f, w) = motion(
            decode(
                Game::Forza,
                &forza(
                    size,
                    true,
                    [0.0, 0.0, 2.0],
                    [0.0, 0.3, 0.0],
                    [1.0, 0.0, 0.0],
                ),
                G,
            )
            .unwrap(),
        );
        assert!(close(f, [2.0, 0.0, G]), "{size}: {f:?}");
        assert!(close(w, [0.0, 0.0, 0.3]), "{w:?}");
    }
    // Rolled by 5° at rest: gravity's share sideways, the rest up.
    let roll = 5f32.to_radians();
    let (f, _) = motion(
        decode(
            Game::Forza,
            &forza(232, true, [0.0; 3], [0.0; 3], [0.0, 0.0, roll]),
            G,
        )
        .unwrap(),
    );
    let r = f64::from(roll);
    assert!(
        (f[1].abs() - G * r.sin()).abs() < 1e-5 && (f[2] - G * r.cos()).abs() < 1e-5,
        "{f:?}"
    );
    // Menus and pauses park; other sizes are rejected.
    assert_eq!(
        decode(
            Game::Forza,
            &forza(311, false, [0.0; 3], [0.0; 3], [0.0; 3]),
            G
        ),
        Ok(Input::Park)
    );
    assert_eq!(decode(Game::Forza, &[0u8; 300], G), Err(Rejection::Size));
}

/// A BeamNG MotionSim packet: acceleration (x right, y forward, z up), roll, pitch, yaw and
/// their rates.
fn beamng(accel: [f32; 3], rpy: [f32; 3], rates: [f32; 3]) -> Vec<u8> {
    let mut p = vec![0u8; 88];
    p[0..4].copy_from_slice(b"BNG1");
    put(&mut p, 4, &[100.0, -20.0, 3.0]);
    put(&mut p, 28, &accel);
    put(&mut p, 40, &[0.0, 0.0, 1.0]);
    put(&mut p, 52, &rpy);
    put(&mut p, 64, &rates);
    p
}

#[test]
fn beamng_motion_sim() {
    // Accelerating at 2 m/s² and turning right at 3 m/s², level, yawing left at 0.3 rad/s.
    let (f, w) = motion(
        decode(
            Game::BeamNg,
            &beamng([3.0, 2.0, 0.0], [0.0; 3], [0.1, 0.2, 0.3]),
            G,
        )
        .unwrap(),
    );
    assert!(close(f, [2.0, -3.0, G]), "{f:?}");
    assert!(close(w, [0.1, -0.2, 0.3]), "{w:?}");
    // Nose up by 8° and right side down by 5° at rest.
    let (pitch, roll) = (8f32.to_radians(), 5f32.to_radians());
    let (f, _) = motion(
        decode(
            Game::BeamNg,
            &beamng([0.0; 3], [roll, pitch, 0.4], [0.0; 3]),
            G,
        )
        .unwrap(),
    );
    let (p, r) = (f64::from(pitch), f64::from(roll));
    assert!(
        close(
            f,
            [G * p.sin(), G * p.cos() * r.sin(), G * p.cos() * r.cos()]
        ),
        "{f:?}"
    );
    let mut wrong = beamng([0.0; 3], [0.0; 3], [0.0; 3]);
    wrong[0..4].copy_from_slice(b"BNG2");
    assert_eq!(decode(Game::BeamNg, &wrong, G), Err(Rejection::Magic));
    assert_eq!(decode(Game::BeamNg, &wrong[..87], G), Err(Rejection::Size));
    let mut nan = beamng([0.0; 3], [0.0; 3], [0.0; 3]);
    put(&mut nan, 64, &[f32::INFINITY]);
    assert_eq!(decode(Game::BeamNg, &nan, G), Err(Rejection::NotFinite));
}

/// An F1 header of `format` for packet `id` with the player's car `player`.
fn f1_header(size: usize, format: u16, id: u8, player: u8) -> Vec<u8> {
    let mut p = vec![0u8; size];
    p[0..2].copy_from_slice(&format.to_le_bytes());
    p[2] = (format % 100) as u8;
    p[6] = id;
    p[7..15].copy_from_slice(&0x1234_5678_9abc_def0u64.to_le_bytes());
    p[23..27].copy_from_slice(&tick().to_le_bytes());
    p[27] = player;
    p
}

/// An F1 motion packet with every car's g-forces, the player's as given.
fn f1_motion(format: u16, player: u8, g: [f32; 3]) -> Vec<u8> {
    let mut p = f1_header(1349, format, 0, player);
    for car in 0..22 {
        let values = if car == usize::from(player) {
            g
        } else {
            [9.0, -9.0, 5.0]
        };
        put(&mut p, 29 + 60 * car + 36, &values);
    }
    p
}

#[test]
fn f1_motion_and_motion_ex() {
    for (format, ex_size) in [(2023u16, 217usize), (2024, 237), (2025, 273)] {
        let mut d = Decoder::new(Game::F1, G);
        // The player's car: 0.5 g lateral (a left-hand turn: accelerating to the left),
        // 1.2 g accelerating, 0.3 g vertical (gravity left out: 1.3 g felt).
        let (f, w) = motion(
            d.decode(&f1_motion(format, 3, [0.5, 1.2, 0.3]))
                .unwrap()
                .unwrap(),
        );
        assert!(close(f, [1.2 * G, 0.5 * G, 1.3 * G]), "{format}: {f:?}");
        assert!(close(w, [0.0; 3]), "no motion ex yet: {w:?}");
        // Motion ex: yawing about the car's y (up) at 0.4 rad/s, rolling about z at 0.1.
        let mut ex = f1_header(ex_size, format, 13, 3);
        put(&mut ex, 173, &[0.0, 0.4, 0.1]);
        assert_eq!(d.decode(&ex), Ok(None));
        let (_, w) = motion(
            d.decode(&f1_motion(format, 3, [0.0, 0.0, 0.0]))
                .unwrap()
                .unwrap(),
        );
        assert!(close(w, [0.1, 0.0, 0.4]), "{w:?}");
        // The same frame again: the clock did not advance.
        let mut again = f1_motion(format, 3, [0.0; 3]);
        assert!(d.decode(&again).is_ok());
        assert_eq!(d.decode(&again), Err(Rejection::Clock));
        // Another year's packet in this stream: another layout.
        let other_year = if format == 2023 { 2024 } else { 2023 };
        assert_eq!(
            d.decode(&f1_motion(other_year, 3, [0.0; 3])),
            Err(Rejection::Layout)
        );
        // A new session starts the frame count again.
        again[7] ^= 0xff;
        assert!(d.decode(&again).is_ok());
        // A motion ex of another year's size, another packet, another car index.
        let other = if format == 2023 { 237 } else { 217 };
        assert_eq!(
            d.decode(&f1_header(other, format, 13, 3)),
            Err(Rejection::Size)
        );
        assert_eq!(
            d.decode(&f1_header(1285, format, 2, 3)),
            Err(Rejection::Unused)
        );
        assert_eq!(
            d.decode(&f1_motion(format, 22, [0.0; 3])),
            Err(Rejection::Magic)
        );
    }
    let mut d = Decoder::new(Game::F1, G);
    assert_eq!(
        d.decode(&f1_motion(2022, 0, [0.0, 0.0, 0.0])),
        Err(Rejection::Magic)
    );
    // A game year that is not the format's.
    let mut wrong_year = f1_motion(2024, 0, [0.0; 3]);
    wrong_year[2] = 23;
    assert_eq!(d.decode(&wrong_year), Err(Rejection::Magic));
    assert_eq!(d.decode(&[0u8; 20]), Err(Rejection::Size));
}

/// A Codemasters extradata=3 array: run time, the car at heading `psi` (anticlockwise from
/// above) pitched nose up by `pitch`, lateral and longitudinal g.
fn codemasters(time: f32, psi: f32, pitch: f32, g: [f32; 2]) -> Vec<u8> {
    let mut p = vec![0u8; 264];
    put(&mut p, 0, &[time]);
    // The games' world: X left, Y up, Z forward at heading 0 (right-handed); the car's
    // forward axis turns towards +X as it turns left; the roll vector is its right axis.
    let (s, c) = psi.sin_cos();
    let (sp, cp) = pitch.sin_cos();
    put(&mut p, 4 * 11, &[-c, 0.0, s]);
    put(&mut p, 4 * 14, &[s * cp, sp, c * cp]);
    put(&mut p, 4 * 34, &g);
    p
}

#[test]
fn codemasters_extradata_3() {
    let mut d = Decoder::new(Game::Codemasters, G);
    // The first packet: no rate yet. Level, 0.3 g accelerating, 0.2 g to the left.
    let (f, w) = motion(
        d.decode(&codemasters(10.0, 0.5, 0.0, [0.2, 0.3]))
            .unwrap()
            .unwrap(),
    );
    assert!(close(f, [0.3 * G, 0.2 * G, G]), "{f:?}");
    assert!(close(w, [0.0; 3]));
    // Turning left at 0.4 rad/s for 10 ms.
    let (_, w) = motion(
        d.decode(&codemasters(10.01, 0.504, 0.0, [0.0; 2]))
            .unwrap()
            .unwrap(),
    );
    assert!(
        close(w.map(|v| (v * 1e3).round() / 1e3), [0.0, 0.0, 0.4]),
        "{w:?}"
    );
    // Pitching nose up at 0.5 rad/s: about the car's left axis, negative.
    let (f, w) = motion(
        d.decode(&codemasters(10.02, 0.504, 0.005, [0.0; 2]))
            .unwrap()
            .unwrap(),
    );
    assert!((w[1] + 0.5).abs() < 1e-3 && w[2].abs() < 1e-3, "{w:?}");
    assert!((f[2] - G * 0.005f64.cos()).abs() < 1e-4, "{f:?}");
    // A restart (the clock goes back) is refused while the stream runs, taken once it
    // stopped, with no rate.
    let restarted = codemasters(0.0, 2.0, 0.0, [0.0; 2]);
    assert_eq!(d.decode(&restarted), Err(Rejection::Clock));
    d.restart();
    let (_, w) = motion(d.decode(&restarted).unwrap().unwrap());
    assert!(close(w, [0.0; 3]));
    assert_eq!(d.decode(&[0u8; 256]), Err(Rejection::Size));
    // Axes that are not unit directions at right angles.
    let mut flat = codemasters(1.0, 0.0, 0.0, [0.0; 2]);
    put(&mut flat, 4 * 11, &[0.0, 0.0, 0.0]);
    assert_eq!(d.decode(&flat), Err(Rejection::OutOfRange));
    let mut skew = codemasters(1.1, 0.0, 0.0, [0.0; 2]);
    put(&mut skew, 4 * 11, &[0.8, 0.0, 0.6]);
    assert_eq!(d.decode(&skew), Err(Rejection::OutOfRange));
}

/// An X-Plane DATA packet of (group, 8 values) blocks.
fn xplane_data(groups: &[(i32, [f32; 8])]) -> Vec<u8> {
    let mut p = b"DATA*".to_vec();
    for (index, values) in groups {
        p.extend_from_slice(&index.to_le_bytes());
        for v in values {
            p.extend_from_slice(&v.to_le_bytes());
        }
    }
    p
}

#[test]
fn xplane_data_and_rref() {
    let mut d = Decoder::new(Game::XPlane, G);
    // Rates before g-loads: kept, no input yet.
    let rates = (16, [0.1, 0.2, 0.3, -999.0, -999.0, -999.0, -999.0, -999.0]);
    assert_eq!(d.decode(&xplane_data(&[rates])), Ok(None));
    // g-loads: normal 1.5, axial 0.2, side 0.1 (with Mach and VVI before them).
    let loads = (4, [0.3, -999.0, 500.0, -999.0, 1.5, 0.2, 0.1, -999.0]);
    let (f, w) = motion(
        d.decode(&xplane_data(&[(3, [0.0; 8]), loads]))
            .unwrap()
            .unwrap(),
    );
    assert!(close(f, [0.2 * G, -0.1 * G, 1.5 * G]), "{f:?}");
    // Q 0.1, P 0.2, R 0.3 (rad/s): roll P about x, pitch Q nose up, yaw R nose right.
    assert!(close(w, [0.2, -0.1, -0.3]), "{w:?}");
    assert_eq!(
        d.decode(&xplane_data(&[(3, [0.0; 8])])),
        Err(Rejection::Unused)
    );
    assert_eq!(d.decode(&b"DATA*\0\0\0"[..]), Err(Rejection::Size));
    // RREF answers: indices of trislide's subscriptions, rates in deg/s.
    let mut d = Decoder::new(Game::XPlane, G);
    let mut rref = b"RREF,".to_vec();
    for (index, value) in [(0i32, 1.0f32), (1, -0.1), (2, 0.0), (5, 10.0), (77, 3.0)] {
        rref.extend_from_slice(&index.to_le_bytes());
        rref.extend_from_slice(&value.to_le_bytes());
    }
    let (f, w) = motion(d.decode(&rref).unwrap().unwrap());
    assert!(close(f, [-0.1 * G, 0.0, G]), "{f:?}");
    assert!(close(w, [0.0, 0.0, -10f64.to_radians()]), "{w:?}");
    assert_eq!(d.decode(&rref[..rref.len() - 3]), Err(Rejection::Size));
    assert_eq!(d.decode(b"XXXX,abcdefgh"), Err(Rejection::Magic));
    let mut nan = b"RREF,".to_vec();
    nan.extend_from_slice(&0i32.to_le_bytes());
    nan.extend_from_slice(&f32::NAN.to_le_bytes());
    assert_eq!(d.decode(&nan), Err(Rejection::NotFinite));
    // The subscription request: 413 bytes, the dataref's name NUL-padded.
    let s = xplane::subscription(3, 50);
    assert_eq!(s.len(), 413);
    assert_eq!(&s[0..5], b"RREF\0");
    assert_eq!(i32::from_le_bytes(s[5..9].try_into().unwrap()), 50);
    assert_eq!(i32::from_le_bytes(s[9..13].try_into().unwrap()), 3);
    assert_eq!(&s[13..13 + 26], b"sim/flightmodel/position/P");
    assert!(s[13 + 26..].iter().all(|b| *b == 0));
}

/// The packets of `game` for a vehicle with this specific force's horizontal part (m/s²),
/// yaw rate (rad/s) and heading (rad), at time `t` (s): one packet, or F1's motion and
/// motion ex.
fn packet(game: Game, t: f32, accel: [f32; 2], yaw_rate: f32, heading: f32) -> Vec<Vec<u8>> {
    let [ax, ay] = accel;
    match game {
        Game::Lfs => {
            let (s, c) = heading.sin_cos();
            // Forward (−sin H, cos H), right (cos H, sin H) in the world.
            let world = [-s * ax + c * -ay, c * ax + s * -ay, 0.0];
            vec![lfs([0.0, 0.0, yaw_rate], heading, 0.0, 0.0, world, false)]
        }
        Game::Forza => vec![forza(
            311,
            true,
            [-ay, 0.0, ax],
            [0.0, yaw_rate, 0.0],
            [heading, 0.0, 0.0],
        )],
        Game::BeamNg => vec![beamng(
            [-ay, ax, 0.0],
            [0.0, 0.0, heading],
            [0.0, 0.0, yaw_rate],
        )],
        Game::F1 => {
            let mut ex = f1_header(237, 2024, 13, 0);
            put(&mut ex, 173, &[0.0, yaw_rate, 0.0]);
            let g = G as f32;
            vec![f1_motion(2024, 0, [ay / g, ax / g, 0.0]), ex]
        }
        Game::Codemasters => {
            let g = G as f32;
            vec![codemasters(t, heading, 0.0, [ay / g, ax / g])]
        }
        Game::XPlane => {
            let g = G as f32;
            let loads = (4, [0.0, 0.0, 0.0, 0.0, 1.0, ax / g, -ay / g, 0.0]);
            let rates = (16, [0.0, 0.0, -yaw_rate, 0.0, 0.0, 0.0, 0.0, 0.0]);
            vec![xplane_data(&[loads, rates])]
        }
    }
}

/// Every game's packets in a recorded-style stream: steady driving, steps of acceleration,
/// a pause (no packets), a teleport (a reset to the pits: heading and clock jump, with a
/// crash-sized spike of 50 g and 20 rad/s), bursts of garbage and wrong sizes, a game that
/// stops. Every set-point stays within the limits, the
/// machine holds or parks through the pause and the stop, and the decoder always answers.
#[test]
fn every_game_stream_keeps_set_points_within_limits() {
    let machine = Platform::paper_optimum();
    let o = DriveOptions::with_ratings(ActuatorRatings::default());
    for game in Game::ALL {
        let mut decoder = Decoder::new(game, G);
        let mut driver = Driver::new(&machine, o).unwrap();
        let mut points = Vec::new();
        let mut accepted = 0;
        let ticks = (16.0 / o.period) as usize;
        let mut state: u64 = 0x2545_f491_4f6c_dd1d;
        for k in 0..ticks {
            let t = k as f64 * o.period;
            // 60 packets a second, as most games send.
            let sends = k % ((1.0 / 60.0 / o.period).round() as usize) == 0;
            let (mut accel, mut yaw, mut heading, mut clock) =
                ([0.0f32; 2], 0.0f32, 0.3f32, t as f32);
            if (1.0..3.0).contains(&t) {
                accel = [6.0, 0.0]; // a hard launch, as a step
            } else if (3.0..4.5).contains(&t) {
                accel = [-9.0, 7.0]; // braking into a bend
                yaw = 0.8;
            } else if (6.5..8.0).contains(&t) {
                // After the teleport: another heading, the clock restarted; the jump's first
                // packets read a crash-sized spike.
                heading = 2.5;
                clock = (t - 6.5) as f32;
                accel = if t < 6.55 {
                    [400.0, -300.0]
                } else {
                    [3.0, -4.0]
                };
                yaw = if t < 6.55 { 20.0 } else { -0.5 };
            }
            let paused = (4.5..6.5).contains(&t) || t >= 10.0;
            let mut input = None;
            if sends && !paused {
                for bytes in packet(game, clock, accel, yaw, heading) {
                    if let Ok(Some(i)) = decoder.decode_at(t, &bytes) {
                        accepted += 1;
                        input = Some(i);
                    }
                }
            }
            // Garbage bursts: random bytes of random sizes, and truncated packets.
            if (2.0..2.2).contains(&t) || (7.0..7.1).contains(&t) {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                let size = (state % 400) as usize;
                let junk: Vec<u8> = (0..size).map(|i| (state >> (i % 56)) as u8).collect();
                if let Ok(Some(i)) = decoder.decode_at(t, &junk) {
                    input = Some(i);
                }
                let good = packet(game, clock, accel, yaw, heading).remove(0);
                assert!(
                    decoder.decode_at(t, &good[..good.len() / 2]).is_err(),
                    "{game:?}"
                );
            }
            points.push(driver.tick(t, input));
        }
        assert!(accepted > 300, "{game:?}: {accepted}");
        common::check_set_points(&machine, &o, &points).unwrap_or_else(|e| panic!("{game:?}: {e}"));
        // The game moved the machine, and its stop parked it.
        let moved = points.iter().map(|p| p.pose.x.abs()).fold(0.0, f64::max);
        assert!(moved > 1e-3, "{game:?}: {moved}");
        let last = points.last().unwrap();
        assert!(
            last.status & trislide::drive::status::PARKED != 0,
            "{game:?}: {:#x}",
            last.status
        );
    }
}

/// trislide's own 68-byte input packets (`TSIN`, version 1): vehicle motion, a pose, a park.
fn trislide_v1(kind: u16, sequence: u32, values: [f64; 6]) -> Vec<u8> {
    let mut p = b"TSIN".to_vec();
    p.extend_from_slice(&1u16.to_le_bytes());
    p.extend_from_slice(&kind.to_le_bytes());
    p.extend_from_slice(&sequence.to_le_bytes());
    p.extend_from_slice(&(f64::from(sequence) * 0.01).to_le_bytes());
    for v in values {
        p.extend_from_slice(&v.to_le_bytes());
    }
    p
}

/// Two seconds of a source's packets at 60 a second, of a car braking into a bend: each
/// game's (F1 with a lap-data packet too, X-Plane both ways), or trislide-v1's (vehicle,
/// pose and park packets).
fn stream(source: Option<Game>) -> Vec<Vec<Vec<u8>>> {
    (0..120)
        .map(|k| {
            let t = k as f32 / 60.0;
            match source {
                Some(game) => {
                    let mut packets = packet(game, 3.0 + t, [-7.0, 4.0], 0.5, 0.3 + 0.5 * t);
                    match game {
                        Game::F1 => packets.push(f1_header(1285, 2024, 2, 0)),
                        Game::XPlane => {
                            let mut rref = b"RREF,".to_vec();
                            for (index, value) in [(0i32, 1.2f32), (1, -0.5), (5, 10.0)] {
                                rref.extend_from_slice(&index.to_le_bytes());
                                rref.extend_from_slice(&value.to_le_bytes());
                            }
                            packets.push(rref);
                        }
                        _ => {}
                    }
                    packets
                }
                None => {
                    let s = k as u32;
                    vec![
                        trislide_v1(1, s, [-7.0, 4.0, G, 0.0, 0.0, 30.0]),
                        trislide_v1(2, s, [0.0; 6]),
                        trislide_v1(2, s, [20.0, -10.0, 30.0, 2.0, -3.0, 5.0]),
                        trislide_v1(3, s, [0.0; 6]),
                    ]
                }
            }
        })
        .collect()
}

/// Every pair: each game's packets, and trislide-v1's, sent to every other game's decoder
/// never give a vehicle input, and the machine stays parked on every tick; each source's
/// own decoder does take its packets (so the streams are real ones).
#[test]
fn another_games_packets_leave_the_machine_parked() {
    let machine = Platform::paper_optimum();
    let o = DriveOptions::with_ratings(ActuatorRatings::default());
    let sources: Vec<Option<Game>> = Game::ALL.iter().copied().map(Some).chain([None]).collect();
    for source in sources {
        let packets = stream(source);
        if let Some(own) = source {
            let mut d = Decoder::new(own, G);
            let taken = packets
                .iter()
                .flatten()
                .filter(|p| matches!(d.decode(p), Ok(Some(Input::Vehicle { .. }))))
                .count();
            assert!(taken >= 100, "{own:?} takes its own packets: {taken}");
        }
        for game in Game::ALL {
            if Some(game) == source {
                continue;
            }
            let mut decoder = Decoder::new(game, G);
            let mut driver = Driver::new(&machine, o).unwrap();
            let per_packet = (1.0 / 60.0 / o.period).round() as usize;
            let mut reasons = std::collections::BTreeSet::new();
            for k in 0..packets.len() * per_packet {
                let t = k as f64 * o.period;
                let mut input = None;
                if k % per_packet == 0 {
                    for bytes in &packets[k / per_packet] {
                        match decoder.decode_at(t, bytes) {
                            Ok(Some(Input::Vehicle { .. })) => {
                                panic!("{game:?} took a packet of {source:?}")
                            }
                            Ok(i) => input = i.or(input),
                            Err(why) => {
                                reasons.insert(why);
                            }
                        }
                    }
                }
                let point = driver.tick(t, input);
                assert!(
                    point.status & trislide::drive::status::PARKED != 0,
                    "{game:?} fed {source:?}: {:#x} at {t}",
                    point.status
                );
            }
            assert!(!reasons.is_empty(), "{game:?} fed {source:?}: no reason");
        }
    }
}

/// F1 23 and F1 24 motion packets as a standing car sends them (vertical 0.018 and −0.020 g,
/// lateral −0.005 and 0.025 g, longitudinal −0.004 and −0.0004 g, as captured): ten seconds
/// of them keep the seat within 30 mm and 3° of home, where reading the vertical as a g-meter
/// (1 at rest) would be free fall.
#[test]
fn a_standing_f1_car_stays_at_home() {
    let machine = Platform::paper_optimum();
    let o = DriveOptions::with_ratings(ActuatorRatings::default());
    for (format, g) in [
        (2023u16, [-0.005f32, -0.004, 0.018]),
        (2024, [0.025, -0.0004, -0.020]),
    ] {
        let mut decoder = Decoder::new(Game::F1, G);
        let mut driver = Driver::new(&machine, o).unwrap();
        let per_packet = (1.0 / 60.0 / o.period).round() as usize;
        let (mut worst_mm, mut worst_deg, mut engaged) = (0.0f64, 0.0f64, false);
        for k in 0..(10.0 / o.period) as usize {
            let t = k as f64 * o.period;
            let mut input = None;
            if k % per_packet == 0 {
                input = decoder.decode_at(t, &f1_motion(format, 0, g)).unwrap();
            }
            let p = driver.tick(t, input);
            engaged |= p.status & trislide::drive::status::ENGAGED != 0;
            let v = p.pose.to_mm_deg();
            worst_mm = v[..3].iter().fold(worst_mm, |m, x| m.max(x.abs()));
            worst_deg = v[3..].iter().fold(worst_deg, |m, x| m.max(x.abs()));
        }
        assert!(engaged, "{format}: the packets engage the machine");
        assert!(
            worst_mm < 30.0 && worst_deg < 3.0,
            "{format}: {worst_mm} mm, {worst_deg}°"
        );
    }
}

/// Pearson's correlation of two series.
fn correlation(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len() as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let cov: f64 = a.iter().zip(b).map(|(x, y)| (x - ma) * (y - mb)).sum();
    let va: f64 = a.iter().map(|x| (x - ma).powi(2)).sum();
    let vb: f64 = b.iter().map(|y| (y - mb).powi(2)).sum();
    cov / (va * vb).sqrt()
}

/// A centred moving average over `2 half + 1` samples (shorter at the ends).
fn smooth(x: &[f64], half: usize) -> Vec<f64> {
    (0..x.len())
        .map(|k| {
            let (a, b) = (k.saturating_sub(half), (k + half + 1).min(x.len()));
            x[a..b].iter().sum::<f64>() / (b - a) as f64
        })
        .collect()
}

#[test]
fn a_recorded_dirt_rally_stage_decodes_into_its_own_motion() {
    // 30 s of a DiRT Rally 2.0 stage as the game sent it (tests/fixtures/games: a pcap on
    // Ethernet, IPv4, UDP; each payload the 264-byte array). Its senses are checked against
    // the car's own motion in the same packets: the speed's rate of change (field 7) against
    // the longitudinal specific force; the front wheels' speed difference against the yaw
    // rate (from the decoder's own attitudes), which only the world's right handedness gets
    // right; the speed times that yaw rate against the lateral specific force; and the
    // vertical, which a mirrored world turns upside down.
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../tests/fixtures/games/dirt-rally-2-noorinbee.pcap");
    let bytes = std::fs::read(path).unwrap();
    let word = |at: usize| u32::from_le_bytes(bytes[at..at + 4].try_into().unwrap());
    let mut decoder = Decoder::new(Game::Codemasters, G);
    let (mut t, mut speed, mut fx, mut fy, mut fz, mut wz) =
        (vec![], vec![], vec![], vec![], vec![], vec![]);
    // The front wheels' speeds, right less left (fields 28 and 27, m/s).
    let mut front = vec![];
    let mut at = 24;
    while at < bytes.len() {
        let length = word(at + 8) as usize;
        let payload = &bytes[at + 16 + 42..at + 16 + length];
        let field = |k: usize| {
            f64::from(f32::from_le_bytes(
                payload[4 * k..4 * k + 4].try_into().unwrap(),
            ))
        };
        let (f, w) = motion(decoder.decode(payload).unwrap().unwrap());
        t.push(field(0));
        speed.push(field(7));
        fx.push(f[0]);
        fy.push(f[1]);
        fz.push(f[2]);
        wz.push(w[2]);
        front.push(field(28) - field(27));
        at += 16 + length;
    }
    let n = t.len();
    assert!(n > 1700, "{n} packets");
    let rate: Vec<f64> = (0..n)
        .map(|k| {
            let (a, b) = (k.saturating_sub(1), (k + 1).min(n - 1));
            (speed[b] - speed[a]) / (t[b] - t[a])
        })
        .collect();
    let centripetal: Vec<f64> = (0..n).map(|k| speed[k] * wz[k]).collect();
    let longitudinal = correlation(&smooth(&rate, 7), &smooth(&fx, 7));
    let lateral = correlation(&smooth(&centripetal, 7), &smooth(&fy, 7));
    // The handedness by itself: turning left (ω_z > 0) the right wheels are the outer ones
    // and run faster, by the yaw rate times the track (about 1.5 m). On gravel the wheels
    // slip, so it holds in most samples of a turn (a mirrored world: in few), and on average.
    let (yaw, wheels) = (smooth(&wz, 7), smooth(&front, 7));
    let turns: Vec<(f64, f64)> = yaw
        .iter()
        .zip(&wheels)
        .filter(|(w, _)| w.abs() > 0.2)
        .map(|(w, d)| (*w, *d))
        .collect();
    let outer = turns.iter().filter(|(w, d)| w * d > 0.0).count() as f64 / turns.len() as f64;
    let track = turns.iter().map(|(w, d)| w * d).sum::<f64>()
        / turns.iter().map(|(w, _)| w * w).sum::<f64>();
    assert!(longitudinal > 0.9, "longitudinal {longitudinal}");
    assert!(lateral > 0.5, "lateral {lateral}");
    assert!(turns.len() > 300, "{} samples turning", turns.len());
    assert!(
        outer > 0.75,
        "the outer front wheel faster in {outer} of the turns"
    );
    assert!((1.0..2.5).contains(&track), "track {track} m");
    // The vertical is gravity's share on the car's up axis: near g, never upside down.
    let mean_fz = fz.iter().sum::<f64>() / n as f64;
    assert!((mean_fz - G).abs() < 0.3, "mean fz {mean_fz}");
    assert!(fz.iter().all(|f| *f > 0.5 * G), "the car upside down");
}
