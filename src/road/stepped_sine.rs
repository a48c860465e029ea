//! A stepped sine: a sine dwelling at each of a list of frequencies in turn, for frequency
//! response measurements one frequency at a time.

use std::f64::consts::TAU;

use super::error::{non_negative, positive, RoadQuantity as Q};
use super::{Road, RoadError};

/// r(t) = A sin(phi_k + 2 pi f_k (t - k T)) for k T <= t < (k + 1) T, where f_k is the k-th
/// frequency and T the dwell time.
///
/// **Phase is continuous across steps**: phi_k is the phase the previous dwell ended at, so the
/// displacement never jumps (only its slope changes at a step). Dwell 0 starts at phase 0, like
/// [`super::Sine`]. Before t = 0 the road is 0; after the last dwell it stays at the last
/// frequency (with continuous phase), so a run longer than [`SteppedSine::duration_s`] sees a
/// plain sine at the end.
///
/// The per-dwell start phases are computed once at construction; evaluation is one `sin`.
#[derive(Debug, Clone, PartialEq)]
pub struct SteppedSine {
    frequencies_hz: Vec<f64>,
    /// Phase [rad, in [0, 2 pi)] at the start of each dwell.
    start_phases_rad: Vec<f64>,
    amplitude_m: f64,
    dwell_s: f64,
}

impl SteppedSine {
    /// A stepped sine over `frequencies_hz` (each finite and > 0, in the order given), with
    /// amplitude `amplitude_m` [m] (finite, >= 0) and dwell time `dwell_s` [s] per frequency
    /// (finite, > 0).
    pub fn new(frequencies_hz: &[f64], amplitude_m: f64, dwell_s: f64) -> Result<Self, RoadError> {
        if frequencies_hz.is_empty() {
            return Err(RoadError::EmptyList {
                quantity: Q::SweepFrequencies,
            });
        }
        for (index, &value) in frequencies_hz.iter().enumerate() {
            if !(value.is_finite() && value > 0.0) {
                return Err(RoadError::InvalidElement {
                    quantity: Q::SweepFrequencies,
                    index,
                    value,
                    rule: "must be finite and greater than 0",
                });
            }
        }
        let amplitude_m = non_negative(Q::Amplitude, amplitude_m)?;
        let dwell_s = positive(Q::SweepDwell, dwell_s)?;
        let mut start_phases_rad = Vec::with_capacity(frequencies_hz.len());
        let mut phase_rad = 0.0_f64;
        for &f in frequencies_hz {
            start_phases_rad.push(phase_rad);
            phase_rad = (phase_rad + TAU * f * dwell_s).rem_euclid(TAU);
        }
        Ok(Self {
            frequencies_hz: frequencies_hz.to_vec(),
            start_phases_rad,
            amplitude_m,
            dwell_s,
        })
    }

    /// The frequencies [Hz], in order.
    pub fn frequencies_hz(&self) -> &[f64] {
        &self.frequencies_hz
    }

    /// The amplitude [m].
    pub fn amplitude_m(&self) -> f64 {
        self.amplitude_m
    }

    /// The dwell time per frequency [s].
    pub fn dwell_s(&self) -> f64 {
        self.dwell_s
    }

    /// The time the last dwell ends [s]: frequency count times dwell.
    pub fn duration_s(&self) -> f64 {
        self.frequencies_hz.len() as f64 * self.dwell_s
    }

    /// The index of the dwell that time `t_s` [s] falls in (0 before the start, the last index
    /// after the end).
    pub fn dwell_index(&self, t_s: f64) -> usize {
        if t_s.is_nan() || t_s <= 0.0 {
            return 0;
        }
        let k = (t_s / self.dwell_s).floor();
        let last = self.frequencies_hz.len() - 1;
        if k >= last as f64 {
            last
        } else {
            k as usize
        }
    }

    /// The frequency [Hz] in force at time `t_s` [s].
    pub fn frequency_at_hz(&self, t_s: f64) -> f64 {
        self.frequencies_hz[self.dwell_index(t_s)]
    }
}

impl Road for SteppedSine {
    #[inline]
    fn displacement_m(&self, t_s: f64) -> f64 {
        if t_s.is_nan() || t_s <= 0.0 {
            return 0.0;
        }
        let k = self.dwell_index(t_s);
        let tau_s = t_s - k as f64 * self.dwell_s;
        self.amplitude_m * (self.start_phases_rad[k] + TAU * self.frequencies_hz[k] * tau_s).sin()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_dwell_is_the_plain_sine() {
        let road = SteppedSine::new(&[1.0, 2.0], 0.02, 10.0).unwrap();
        let sine = super::super::Sine {
            amplitude_m: 0.02,
            frequency_hz: 1.0,
        };
        for i in 0..1000 {
            let t = i as f64 * 0.00999;
            assert!(
                (road.displacement_m(t) - sine.displacement_m(t)).abs() < 1e-12,
                "t = {t}"
            );
        }
        assert_eq!(road.displacement_m(-1.0), 0.0);
        assert_eq!(road.displacement_m(0.0), 0.0);
    }

    #[test]
    fn known_values_and_continuous_phase() {
        // 1 Hz for 0.25 s ends at phase pi/2; 2 Hz then starts there.
        let road = SteppedSine::new(&[1.0, 2.0], 0.1, 0.25).unwrap();
        assert!(
            (road.displacement_m(0.125) - 0.1 * (std::f64::consts::FRAC_PI_4).sin()).abs() < 1e-12
        );
        // At t = 0.25 + 0.0625: phase pi/2 + 2 pi 2 0.0625 = pi/2 + pi/4.
        let expected = 0.1 * (std::f64::consts::FRAC_PI_2 + std::f64::consts::FRAC_PI_4).sin();
        assert!((road.displacement_m(0.3125) - expected).abs() < 1e-12);
        // No jump at the step.
        let before = road.displacement_m(0.25 - 1e-9);
        let after = road.displacement_m(0.25 + 1e-9);
        assert!((before - after).abs() < 1e-6, "{before} vs {after}");
        assert_eq!(road.frequency_at_hz(0.1), 1.0);
        assert_eq!(road.frequency_at_hz(0.3), 2.0);
        // After the end: the last frequency goes on.
        assert_eq!(road.frequency_at_hz(100.0), 2.0);
        assert_eq!(road.duration_s(), 0.5);
    }

    #[test]
    fn rejects_bad_parameters_naming_them() {
        assert_eq!(
            SteppedSine::new(&[], 0.02, 1.0),
            Err(RoadError::EmptyList {
                quantity: crate::road::RoadQuantity::SweepFrequencies
            })
        );
        let err = SteppedSine::new(&[1.0, -2.0], 0.02, 1.0).unwrap_err();
        assert!(matches!(err, RoadError::InvalidElement { index: 1, value, .. } if value == -2.0));
        assert!(
            err.to_string().contains("road_sweep_frequencies[1] = -2"),
            "{err}"
        );
        let err = SteppedSine::new(&[1.0], f64::NAN, 1.0).unwrap_err();
        assert!(err.to_string().contains("road_amplitude = NaN"), "{err}");
        let err = SteppedSine::new(&[1.0], 0.02, 0.0).unwrap_err();
        assert!(err.to_string().contains("road_sweep_dwell = 0"), "{err}");
    }
}
