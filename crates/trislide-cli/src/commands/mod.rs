//! One module per subcommand, each with its clap arguments and its `run`; what several of them
//! use lives in [`crate::shared`].

pub mod calibrate;
pub mod cue;
pub mod describe;
pub mod design;
pub mod drive;
pub mod dynamics;
pub mod export;
pub mod fk;
pub mod ik;
pub mod perceive;
pub mod profile;
pub mod serve;
pub mod simulate;
pub mod singularity;
pub mod synthesize;
pub mod workspace;
