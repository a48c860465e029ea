//! A chirp: a sine whose frequency sweeps continuously from one frequency to another.

use std::f64::consts::TAU;

use super::error::{non_negative, positive, RoadQuantity as Q};
use super::{Road, RoadError};

/// How the instantaneous frequency moves from the start to the end frequency.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sweep {
    /// f(t) = f0 + (f1 - f0) t / T.
    Linear,
    /// f(t) = f0 (f1 / f0)^(t / T): equal time per octave, the usual choice for a frequency
    /// response over decades.
    Logarithmic,
}

impl Sweep {
    /// The ROS parameter word for this sweep (`linear`, `logarithmic`).
    pub fn as_str(self) -> &'static str {
        match self {
            Sweep::Linear => "linear",
            Sweep::Logarithmic => "logarithmic",
        }
    }
}

/// r(t) = A sin(phi(t)), phi(t) = 2 pi * integral of f from 0 to t, with f sweeping from
/// `start_frequency_hz` at t = 0 to `end_frequency_hz` at t = `duration_s` ([`Sweep`]).
///
/// Closed-form phases: linear phi = 2 pi (f0 t + (f1 - f0) t^2 / (2 T)); logarithmic
/// phi = 2 pi f0 T (k^(t/T) - 1) / ln k with k = f1 / f0 (the linear form when f0 = f1).
/// Before t = 0 the road is 0; after `duration_s` it goes on at the end frequency with continuous
/// phase. Sweeping down (f1 < f0) is allowed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Chirp {
    start_frequency_hz: f64,
    end_frequency_hz: f64,
    duration_s: f64,
    amplitude_m: f64,
    sweep: Sweep,
    /// ln(f1 / f0), precomputed for the logarithmic sweep.
    log_ratio: f64,
    /// phi(T) [rad], the phase at the end of the sweep.
    end_phase_rad: f64,
}

impl Chirp {
    /// A chirp from `start_frequency_hz` to `end_frequency_hz` [Hz] (finite, > 0) over
    /// `duration_s` [s] (finite, > 0), amplitude `amplitude_m` [m] (finite, >= 0).
    pub fn new(
        start_frequency_hz: f64,
        end_frequency_hz: f64,
        duration_s: f64,
        amplitude_m: f64,
        sweep: Sweep,
    ) -> Result<Self, RoadError> {
        let f0 = positive(Q::ChirpStartFrequency, start_frequency_hz)?;
        let f1 = positive(Q::ChirpEndFrequency, end_frequency_hz)?;
        let duration_s = positive(Q::ChirpDuration, duration_s)?;
        let amplitude_m = non_negative(Q::Amplitude, amplitude_m)?;
        let mut chirp = Self {
            start_frequency_hz: f0,
            end_frequency_hz: f1,
            duration_s,
            amplitude_m,
            sweep,
            log_ratio: (f1 / f0).ln(),
            end_phase_rad: 0.0,
        };
        chirp.end_phase_rad = chirp.sweep_phase_rad(duration_s);
        Ok(chirp)
    }

    /// The start frequency f0 [Hz].
    pub fn start_frequency_hz(&self) -> f64 {
        self.start_frequency_hz
    }

    /// The end frequency f1 [Hz].
    pub fn end_frequency_hz(&self) -> f64 {
        self.end_frequency_hz
    }

    /// The sweep duration T [s].
    pub fn duration_s(&self) -> f64 {
        self.duration_s
    }

    /// The amplitude [m].
    pub fn amplitude_m(&self) -> f64 {
        self.amplitude_m
    }

    /// The sweep law.
    pub fn sweep(&self) -> Sweep {
        self.sweep
    }

    /// The instantaneous frequency f(t) [Hz] (f0 before the start, f1 after the end).
    pub fn frequency_at_hz(&self, t_s: f64) -> f64 {
        let t = t_s.clamp(0.0, self.duration_s);
        let (f0, f1, big_t) = (
            self.start_frequency_hz,
            self.end_frequency_hz,
            self.duration_s,
        );
        match self.sweep {
            Sweep::Linear => f0 + (f1 - f0) * t / big_t,
            Sweep::Logarithmic => f0 * (self.log_ratio * t / big_t).exp(),
        }
    }

    /// phi(t) [rad] for 0 <= t <= T.
    fn sweep_phase_rad(&self, t_s: f64) -> f64 {
        let (f0, f1, big_t) = (
            self.start_frequency_hz,
            self.end_frequency_hz,
            self.duration_s,
        );
        let linear = || TAU * (f0 * t_s + (f1 - f0) * t_s * t_s / (2.0 * big_t));
        match self.sweep {
            Sweep::Linear => linear(),
            // exp_m1 keeps precision for small t and for f1 close to f0.
            Sweep::Logarithmic if self.log_ratio != 0.0 => {
                TAU * f0 * big_t * (self.log_ratio * t_s / big_t).exp_m1() / self.log_ratio
            }
            Sweep::Logarithmic => linear(),
        }
    }
}

impl Road for Chirp {
    #[inline]
    fn displacement_m(&self, t_s: f64) -> f64 {
        if t_s.is_nan() || t_s <= 0.0 {
            return 0.0;
        }
        let phase_rad = if t_s <= self.duration_s {
            self.sweep_phase_rad(t_s)
        } else {
            self.end_phase_rad + TAU * self.end_frequency_hz * (t_s - self.duration_s)
        };
        self.amplitude_m * phase_rad.sin()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The phase by numerically integrating the instantaneous frequency (Simpson's rule).
    fn integrated_phase_rad(chirp: &Chirp, t_s: f64) -> f64 {
        let n = 20_000;
        let h = t_s / n as f64;
        let mut sum = chirp.frequency_at_hz(0.0) + chirp.frequency_at_hz(t_s);
        for i in 1..n {
            let w = if i % 2 == 1 { 4.0 } else { 2.0 };
            sum += w * chirp.frequency_at_hz(i as f64 * h);
        }
        TAU * sum * h / 3.0
    }

    #[test]
    fn phase_is_the_integral_of_the_frequency() {
        for sweep in [Sweep::Linear, Sweep::Logarithmic] {
            let chirp = Chirp::new(0.5, 20.0, 30.0, 0.01, sweep).unwrap();
            for t in [0.3, 7.0, 15.5, 29.9] {
                let expected = integrated_phase_rad(&chirp, t);
                assert!(
                    (chirp.sweep_phase_rad(t) - expected).abs() < 1e-6,
                    "{sweep:?} t = {t}: {} vs {expected}",
                    chirp.sweep_phase_rad(t)
                );
                assert!((chirp.displacement_m(t) - 0.01 * expected.sin()).abs() < 1e-9);
            }
        }
    }

    #[test]
    fn known_values() {
        // Linear 1 -> 3 Hz over 2 s: phi(1) = 2 pi (1 + 2 / 4) = 3 pi -> sin = 0;
        // phi(0.5) = 2 pi (0.5 + 0.125) = 1.25 pi -> sin = -sqrt(2)/2.
        let chirp = Chirp::new(1.0, 3.0, 2.0, 0.1, Sweep::Linear).unwrap();
        assert!(chirp.displacement_m(1.0).abs() < 1e-12);
        assert!((chirp.displacement_m(0.5) + 0.1 * 0.5_f64.sqrt()).abs() < 1e-12);
        assert_eq!(chirp.frequency_at_hz(1.0), 2.0);
        // Logarithmic 1 -> 4 Hz over 2 s: f(1) = 2 Hz (the geometric mean).
        let log = Chirp::new(1.0, 4.0, 2.0, 0.1, Sweep::Logarithmic).unwrap();
        assert!((log.frequency_at_hz(1.0) - 2.0).abs() < 1e-12);
        assert_eq!(log.displacement_m(0.0), 0.0);
        assert_eq!(log.displacement_m(-3.0), 0.0);
    }

    #[test]
    fn continues_at_the_end_frequency_without_a_jump() {
        let chirp = Chirp::new(1.0, 5.0, 4.0, 0.1, Sweep::Logarithmic).unwrap();
        let a = chirp.displacement_m(4.0 - 1e-9);
        let b = chirp.displacement_m(4.0 + 1e-9);
        assert!((a - b).abs() < 1e-6);
        // One period of 5 Hz later, the same value.
        assert!((chirp.displacement_m(4.1) - chirp.displacement_m(4.3)).abs() < 1e-9);
    }

    #[test]
    fn equal_frequencies_are_a_plain_sine() {
        let chirp = Chirp::new(2.0, 2.0, 5.0, 0.1, Sweep::Logarithmic).unwrap();
        assert!((chirp.displacement_m(0.125) - 0.1).abs() < 1e-12);
    }

    #[test]
    fn rejects_bad_parameters_naming_them() {
        let err = Chirp::new(0.0, 1.0, 1.0, 0.1, Sweep::Linear).unwrap_err();
        assert!(
            err.to_string().contains("road_chirp_start_frequency = 0"),
            "{err}"
        );
        let err = Chirp::new(1.0, f64::INFINITY, 1.0, 0.1, Sweep::Linear).unwrap_err();
        assert!(
            err.to_string().contains("road_chirp_end_frequency = inf"),
            "{err}"
        );
        let err = Chirp::new(1.0, 2.0, -1.0, 0.1, Sweep::Linear).unwrap_err();
        assert!(
            err.to_string().contains("road_chirp_duration = -1"),
            "{err}"
        );
        let err = Chirp::new(1.0, 2.0, 1.0, -0.1, Sweep::Linear).unwrap_err();
        assert!(err.to_string().contains("road_amplitude = -0.1"), "{err}");
    }
}
