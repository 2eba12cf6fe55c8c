//! The `trislide` command as a library: argument parsing, platform description files,
//! batch CSV processing and output formatting. `main.rs` only calls [`run`].
//!
//! Everything here speaks the units of files and the command line (millimetres and degrees);
//! the `trislide` library crate underneath speaks SI.

pub mod batch;
pub mod cli;
pub mod commands;
pub mod description;
pub mod design;
pub mod drive;
pub mod dynamics;
pub mod plot;
pub mod report;
pub mod serve;
pub mod workspace;

use clap::Parser;

/// Parses `args` (the first being the program name) and runs the command.
///
/// Returns the exit status: 0 all fine, 1 some pose unreachable or some solve not converged.
///
/// # Errors
/// Bad input (unreadable or invalid files, malformed numbers): the caller prints the error
/// chain and exits with status 2. Usage errors are printed by clap, which exits itself.
pub fn run<I, T>(args: I) -> anyhow::Result<u8>
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    let cli = cli::Cli::parse_from(args);
    let machine = description::load_machine(cli.platform.as_deref())?;
    let platform = &machine.platform;
    match &cli.command {
        cli::Command::Describe(a) => commands::describe(platform, a),
        cli::Command::Ik(a) => commands::ik(platform, a),
        cli::Command::Fk(a) => commands::fk(platform, a),
        cli::Command::Workspace(a) => workspace::run(platform, a),
        cli::Command::Design(a) => design::run(a),
        cli::Command::Singularity(a) => commands::singularity(platform, a),
        cli::Command::Dynamics(a) => dynamics::run_dynamics(&machine, a),
        cli::Command::Simulate(a) => dynamics::run_simulate(&machine, a),
        cli::Command::Cue(a) => drive::run_cue(&machine, a),
        cli::Command::Drive(a) => drive::run_drive(&machine, a),
        cli::Command::Serve(a) => serve::run(platform, a),
    }
}
