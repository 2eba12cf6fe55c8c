//! Driving the machine: motion cueing from a vehicle's motion to a platform pose ([`cueing`]),
//! the safe set-point generator of the real-time loop ([`setpoint`]), what the rider feels
//! ([`perception`]), and the disorientation trainer's profiles ([`profile`]).
//!
//! The items of [`setpoint`] are re-exported here (`trislide::drive::Driver`,
//! `trislide::drive::status`, ...).

pub mod cueing;
pub mod perception;
pub mod profile;
pub mod setpoint;

pub use setpoint::{DriveOptions, Driver, Input, SetPoint, status};
