//! A machine description (TOML text) to a validated machine, and the same text read as a
//! `drive --rig` file. What must hold: a description that parses builds a machine whose home
//! pose is reachable, and it writes back (`to_toml`) to a description that parses to the
//! same machine; a rig file that parses has every gain within 0 to 2 for every game.

#![no_main]

use libfuzzer_sys::fuzz_target;
use trislide::{Machine, Pose, inverse_kinematics};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(rig) = trislide_cli::shared::rig::Rig::parse(text, std::path::Path::new("fuzz.toml")) {
        for game in trislide::drive::telemetry::Game::ALL {
            assert!(rig.effects(Some(game)).invalid().is_none(), "gains within 0 to 2");
        }
    }
    let Ok(machine) = Machine::from_toml_str(text) else {
        return;
    };
    let home = inverse_kinematics(&machine.platform, &Pose::HOME).expect("home solves");
    assert!(
        home.is_reachable(),
        "a machine that loads has a reachable home: {:?}",
        home.violations
    );
    let again = Machine::from_toml_str(&machine.to_toml()).expect("its own description loads");
    assert_eq!(
        again.platform, machine.platform,
        "to_toml keeps the geometry"
    );
    assert_eq!(
        again.dynamics, machine.dynamics,
        "to_toml keeps the mass model"
    );
});
