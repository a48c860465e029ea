//! Road profiles: the displacement r(t) [m] under the tyre as a function of time [s].
//!
//! A road is anything with [`Road::displacement_m`]; [`span`] samples it at the three points
//! of a step that the integrators take (start, middle, end).
//!
//! Generators (each validated at construction, errors as [`RoadError`] naming the setting
//! as a [`RoadQuantity`] and the value): [`Sine`] (the paper's), [`SteppedSine`], [`Chirp`], [`Step`],
//! [`Bump`], [`Iso8608`] (seeded random road); [`SampledRoad`] interpolates samples from the
//! `road_profile` topic. [`RoadSource`] is all of them behind one type, built from the ROS
//! parameters listed in [`ROAD_PARAMETERS`].
//!
//! Everything here is pure and deterministic: no clock, threads, files or logging, and no
//! allocation after construction (evaluation and [`SampledRoad::push`] never allocate).
//! Time is in seconds since the start of the run; displacements in metres from equilibrium.

mod bump;
mod chirp;
mod error;
mod iso8608;
pub mod params;
mod rng;
mod sampled;
mod sine;
mod source;
mod step;
mod stepped_sine;

pub use bump::{Bump, BumpShape};
pub use chirp::{Chirp, Sweep};
pub use error::{RoadError, RoadQuantity};
pub use iso8608::{
    Iso8608, RoughnessClass, ISO8608_MAX_SPATIAL_FREQUENCY_CYCLES_PER_M,
    ISO8608_MIN_SPATIAL_FREQUENCY_CYCLES_PER_M, ISO8608_OCTAVES,
    ISO8608_REFERENCE_SPATIAL_FREQUENCY_CYCLES_PER_M, ISO8608_TERMS, ISO8608_TERMS_PER_OCTAVE,
};
pub use params::{
    road_parameter, RoadParameter, RoadParameterDefault, RoadSetting, ROAD_PARAMETERS,
};
pub use sampled::{SampleRejection, SampledRoad};
pub use sine::Sine;
pub use source::RoadSource;
pub use step::Step;
pub use stepped_sine::SteppedSine;

use crate::model::RoadSpan;

/// A road profile r(t).
pub trait Road {
    /// The road displacement [m] at time `t_s` [s] since the start of the run.
    fn displacement_m(&self, t_s: f64) -> f64;
}

/// The road over step `step_index` of length `dt_s`, with time counted as `step_index * dt_s`
/// (never accumulated, so long runs do not drift).
#[inline]
pub fn span(road: &impl Road, step_index: u64, dt_s: f64) -> RoadSpan {
    let k = step_index as f64;
    RoadSpan {
        start_m: road.displacement_m(k * dt_s),
        mid_m: road.displacement_m((k + 0.5) * dt_s),
        end_m: road.displacement_m((k + 1.0) * dt_s),
    }
}
