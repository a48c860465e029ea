//! Estimating gains and phases from time series. Works on sample slices, never on files.

mod sine_fit;

pub use sine_fit::{fit_sine, wrap_deg, SineFit, SineFitAccumulator, SineFitError};
pub mod closed_loop;
pub mod comfort;
pub mod gain;
pub mod plot;
pub mod sim_segments;
