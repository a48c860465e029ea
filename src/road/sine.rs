//! The paper's road: r(t) = A sin(2 pi f t).

use std::f64::consts::PI;

use super::Road;

/// A sine road r(t) = amplitude sin(2 pi frequency t), starting at 0 with rising slope.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sine {
    /// Amplitude A [m].
    pub amplitude_m: f64,
    /// Frequency f [Hz].
    pub frequency_hz: f64,
}

impl Sine {
    /// The paper's default road, 0.02 sin(2 pi t).
    pub fn paper_default() -> Self {
        Self {
            amplitude_m: 0.02,
            frequency_hz: 1.0,
        }
    }
}

impl Road for Sine {
    #[inline]
    fn displacement_m(&self, t_s: f64) -> f64 {
        self.amplitude_m * (2.0 * PI * self.frequency_hz * t_s).sin()
    }
}
