//! The machine a command works on: `--platform FILE`, a built-in machine's name, or the
//! built-in paper optimum (the description format itself lives in the library,
//! `trislide::description`).

use std::path::Path;

use anyhow::Result;
use trislide::Machine;
use trislide::description::BUILT_IN;

/// Loads the machine: the file at `path` if given, else the built-in paper optimum.
///
/// A path that does not exist but names a built-in machine (`paper-optimum`,
/// `paper-round3`) selects it.
///
/// # Errors
/// When the file cannot be read or its description is invalid (the message names the file,
/// the key and the reason).
pub fn load_machine(path: Option<&Path>) -> Result<Machine> {
    let Some(path) = path else {
        return Ok(Machine::builtin("paper-optimum")?);
    };
    if !path.exists()
        && let Some((name, _)) = BUILT_IN.iter().find(|(n, _)| path.as_os_str() == *n)
    {
        return Ok(Machine::builtin(name)?);
    }
    Ok(Machine::from_path(path)?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use trislide::Platform;

    /// The shipped default file describes exactly the library's built-in machine.
    #[test]
    fn built_in_description_is_the_library_default() {
        let parsed = load_machine(None).unwrap().platform;
        assert_eq!(parsed, Platform::paper_optimum());
    }

    #[test]
    fn a_built_in_name_selects_it_and_a_missing_file_is_an_error() {
        let m = load_machine(Some(Path::new("paper-round3"))).unwrap();
        let g = m.platform.symmetric_geometry().unwrap();
        assert_eq!(
            (
                g.platform_height,
                g.base_height,
                g.home_height,
                g.leg_stroke
            ),
            (0.230, 1.050, 0.550, 0.400)
        );
        let e = format!(
            "{:#}",
            load_machine(Some(Path::new("nowhere.toml"))).unwrap_err()
        );
        assert!(
            e.contains("cannot read platform description nowhere.toml"),
            "{e}"
        );
    }

    #[test]
    fn both_or_neither_geometry_table_is_an_error() {
        let both = format!(
            "{}\n[explicit]\nslideway_starts_mm = [[0,0,0],[0,0,0],[0,0,0]]\n\
             slideway_ends_mm = [[0,0,0],[0,0,0],[0,0,0]]\nplatform_joints_mm = [[0,0,0],[0,0,0],[0,0,0]]\n\
             home_height_mm = 1\nleg_stroke_mm = 1\n",
            trislide::description::PAPER_OPTIMUM_TOML
        );
        let e = Machine::from_toml_str_named(&both, "f.toml", "x")
            .unwrap_err()
            .to_string();
        assert!(e.contains("f.toml") && e.contains("exactly one"), "{e}");
        let e = Machine::from_toml_str_named("name = \"n\"", "g.toml", "x")
            .unwrap_err()
            .to_string();
        assert!(e.contains("g.toml") && e.contains("[geometry]"), "{e}");
    }

    #[test]
    fn name_defaults_to_the_file_stem() {
        let text =
            trislide::description::PAPER_OPTIMUM_TOML.replace("name = \"paper-optimum\"", "");
        assert_eq!(
            Machine::from_toml_str_named(&text, "o", "stem")
                .unwrap()
                .name(),
            "stem"
        );
    }
}
