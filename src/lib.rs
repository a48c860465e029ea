//! `quarter-car`: the 2-DOF quarter-car suspension model of the study *Optimization of
//! Suspension Performance Parameters using a Quarter Car Model in MATLAB-Simulink*, as a library,
//! a batch simulator and a live ROS 2 node.
//!
//! - [`model`]: the pure, deterministic model core (parameters, design rules, integration,
//!   modes, analytic frequency response, semi-active dampers). No I/O.
//! - [`road`]: road profiles r(t): sine, sweeps, step, bump, ISO 8608, sampled.
//! - [`sim`]: batch runs of model and road, as fast as the CPU allows. No I/O.
//! - [`analysis`]: gains and phases from time series, comfort metrics, plots.
//! - [`optimize`], [`study`]: the optimisation and the paper's studies.
//! - [`record`]: MCAP recordings (writing, reading, recovery); [`replay`]: re-simulating them;
//!   [`batch`]: batch runs recorded.
//! - [`report`]: helpers for the report structs behind `--json`, `study.json` and CSV.
//! - [`msgs`]: the ROS 2 messages; [`node`]: the live node; `keystore`: SROS2 keystores (with
//!   the default `security` feature).
//!
//! Units are SI throughout; names carry them (`dt_s`, `frequency_hz`, `sprung_mass_kg`).
#![warn(missing_docs)]

pub mod analysis;
pub mod batch;
#[cfg(feature = "security")]
pub mod keystore;
pub mod model;
pub mod msgs;
pub mod node;
pub mod optimize;
pub mod param_value;
pub mod record;
pub mod replay;
pub mod report;
pub mod road;
pub mod sim;
pub mod study;
mod utc;
