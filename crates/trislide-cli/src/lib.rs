//! The `trislide` command as a library: the command line ([`cli`]), one module per subcommand
//! ([`commands`]) and what they share ([`shared`]: batch CSV processing, reports, plots, the
//! UDP packets, ...). `main.rs` only calls [`run`].
//!
//! Everything here speaks the units of files and the command line (millimetres and degrees);
//! the `trislide` library crate underneath speaks SI, and reads the description files.

pub mod cli;
pub mod commands;
pub mod shared;

use clap::Parser;

use crate::commands::{
    calibrate, cue, describe, design, drive, dynamics, export, fk, ik, perceive, profile, serve,
    simulate, singularity, synthesize, workspace,
};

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
    let machine = shared::machine::load_machine(cli.platform.as_deref())?;
    let platform = &machine.platform;
    match &cli.command {
        cli::Command::Describe(a) => describe::run(&machine, a),
        cli::Command::Ik(a) => ik::run(platform, a),
        cli::Command::Fk(a) => fk::run(platform, a),
        cli::Command::Workspace(a) => workspace::run(platform, a),
        cli::Command::Design(a) => design::run(a),
        cli::Command::Synthesize(a) => synthesize::run(a),
        cli::Command::Perceive(a) => perceive::run(&machine, a),
        cli::Command::Profile(a) => profile::run(&machine, a),
        cli::Command::Singularity(a) => singularity::run(platform, a),
        cli::Command::Dynamics(a) => dynamics::run(&machine, a),
        cli::Command::Simulate(a) => simulate::run(&machine, a),
        cli::Command::Cue(a) => cue::run(&machine, a),
        cli::Command::Drive(a) => drive::run(&machine, cli.platform.is_some(), a),
        cli::Command::Serve(a) => serve::run(&machine, a),
        cli::Command::Export(a) => export::run(&machine, a),
        cli::Command::Calibrate(a) => calibrate::run(&machine, a),
    }
}
