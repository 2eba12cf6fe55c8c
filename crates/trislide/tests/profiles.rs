//! The shipped training profiles through the set-point generator and the perception model:
//! each illusion is felt as the profile says, and every set-point stays within the limits.

use trislide::description::profile_file::{BUILT_IN_PROFILES, load_profile, read_profile};
use trislide::drive::perception::CHANNELS;
use trislide::drive::profile::play;

#[test]
fn every_shipped_illusion_is_felt_as_its_profile_says() {
    let machine = trislide::Machine::paper_optimum();
    let [l_min, l_max] = machine.platform.leg_length_range();
    for (name, _) in BUILT_IN_PROFILES {
        let profile = load_profile(name).unwrap();
        let played = play(&machine, &profile, 0.005).unwrap();
        for (phase, outcome) in profile.phases.iter().zip(&played.phases) {
            let felt: Vec<String> = CHANNELS
                .iter()
                .zip(outcome.felt)
                .filter(|(_, s)| *s > 0.0)
                .map(|(c, s)| format!("{c} {s:.2} s"))
                .collect();
            eprintln!("{name} / {}: felt {}", phase.name, felt.join(", "));
            for (e, met) in &outcome.expectations {
                assert!(
                    met,
                    "{name} / {}: {e:?} not met (felt {felt:?})",
                    phase.name
                );
            }
        }
        assert!(played.expectations_met());
        // Every set-point within the travel, the turntable within its limits.
        for row in &played.rows {
            let q = row.set_point.joints;
            for i in 0..3 {
                let s = machine.platform.slideways()[i].length;
                assert!(q.slide[i] >= -1e-9 && q.slide[i] <= s + 1e-9);
                assert!(q.leg[i] >= l_min - 1e-9 && q.leg[i] <= l_max + 1e-9);
            }
            assert!(row.set_point.turntable[1].abs() <= 120f64.to_radians() + 1e-9);
            assert!(row.efforts.is_some());
        }
        // It ends parked at home with the turntable still.
        let last = played.rows.last().unwrap();
        assert_eq!(last.set_point.turntable[1], 0.0);
        assert!(
            last.set_point
                .pose
                .to_array()
                .iter()
                .all(|v| v.abs() < 1e-9)
        );
    }
}

#[test]
fn an_unmet_expectation_is_reported_and_bad_profiles_are_errors() {
    let machine = trislide::Machine::paper_optimum();
    // A turn expected unfelt while it starts: not met.
    let text = r#"
name = "wrong"
[[phase]]
name = "spin up"
duration_s = 3.0
turntable_deg_s = 40.0
expect = "unfelt"
"#;
    let profile = read_profile(text, "wrong.toml", "wrong").unwrap();
    let played = play(&machine, &profile, 0.01).unwrap();
    assert!(!played.expectations_met());
    let e = |t: &str| read_profile(t, "bad.toml", "bad").unwrap_err().to_string();
    assert!(e("[[phase]]\nname = \"a\"\nduration_s = -1\n").contains("duration_s"));
    assert!(e("[[phase]]\nname = \"a\"\nduration_s = 1\nexpect = \"maybe\"\n").contains("expect"));
    assert!(
        e("[[phase]]\nname = \"a\"\nduration_s = 1\nfelt = [\"wq\"]\n")
            .contains("unknown channel 'wq'")
    );
    assert!(
        e("[[phase]]\nname = \"a\"\nduration_s = 1\nturntable_deg_s2 = 3\n")
            .contains("without turntable_deg_s")
    );
    assert!(load_profile("no-such-profile").is_err());
}
