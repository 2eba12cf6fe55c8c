//! Design: what a machine reaches ([`workspace`]), the orthogonal arrays of a matrix experiment
//! ([`arrays`]), the paper's Taguchi design with its continuous optimum ([`taguchi`]), and the
//! Pareto front of designs from requirements ([`synthesis`]).
//!
//! The items of [`taguchi`] are re-exported here (`trislide::design::run_experiment`, ...).

pub mod arrays;
pub mod synthesis;
pub mod taguchi;
pub mod workspace;

pub use taguchi::{
    AnovaRow, ContinuousOptimum, Effect, Experiment, Factor, Outcome, Plan, Response, Run,
    SignalToNoise, eta, optimise, recentre, run_experiment, run_rounds, validate_plan,
};
