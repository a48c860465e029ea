//! A step: the road rises (or drops) by a height at one instant, e.g. driving up a kerb.

use super::error::{finite, non_negative, RoadQuantity as Q};
use super::{Road, RoadError};

/// An **ideal** step: r(t) = 0 for t < `start_s`, `height_m` for t >= `start_s`.
///
/// Not smoothed: the integrators sample the road at the start, middle and end of each step
/// ([`super::span`]), so the step reaches the model within one time step, at the resolution of
/// the time step, which is what a step response wants. A step that falls inside a time step is
/// seen by the exact (quadratic-hold) integrator as a steep quadratic ramp over that step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    height_m: f64,
    start_s: f64,
}

impl Step {
    /// A step of `height_m` [m] (finite; negative drops) at `start_s` [s] (finite, >= 0).
    pub fn new(height_m: f64, start_s: f64) -> Result<Self, RoadError> {
        Ok(Self {
            height_m: finite(Q::StepHeight, height_m)?,
            start_s: non_negative(Q::StepStart, start_s)?,
        })
    }

    /// The height [m].
    pub fn height_m(&self) -> f64 {
        self.height_m
    }

    /// The time of the step [s].
    pub fn start_s(&self) -> f64 {
        self.start_s
    }
}

impl Road for Step {
    #[inline]
    fn displacement_m(&self, t_s: f64) -> f64 {
        if t_s >= self.start_s {
            self.height_m
        } else {
            0.0
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_at_known_times() {
        let step = Step::new(0.05, 1.0).unwrap();
        assert_eq!(step.displacement_m(0.0), 0.0);
        assert_eq!(step.displacement_m(0.999_999), 0.0);
        assert_eq!(step.displacement_m(1.0), 0.05);
        assert_eq!(step.displacement_m(1e6), 0.05);
        assert_eq!(step.displacement_m(f64::NAN), 0.0);
        let span = super::super::span(&step, 1000, 0.001);
        assert_eq!((span.start_m, span.mid_m, span.end_m), (0.05, 0.05, 0.05));
        let span = super::super::span(&step, 999, 0.001);
        assert_eq!((span.start_m, span.mid_m, span.end_m), (0.0, 0.0, 0.05));
    }

    #[test]
    fn rejects_bad_parameters_naming_them() {
        let err = Step::new(f64::NAN, 1.0).unwrap_err();
        assert!(err.to_string().contains("road_step_height = NaN"), "{err}");
        let err = Step::new(0.1, -1.0).unwrap_err();
        assert!(err.to_string().contains("road_step_start = -1"), "{err}");
    }
}
