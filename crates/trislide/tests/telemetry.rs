//! Games' telemetry to the vehicle frame, by closed forms: a car facing any heading that
//! accelerates forward feels it along x; a car pitched nose up at rest feels gravity's share
//! along x; a turning car's yaw rate is about z; bad packets are rejected by reason.

use trislide::drive::Input;
use trislide::drive::telemetry::{Game, Rejection, decode};

const G: f64 = 9.80665;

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
    p[0..4].copy_from_slice(&1234u32.to_le_bytes());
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
