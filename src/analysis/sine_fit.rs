//! Least-squares fit of y(t) = a sin(w t) + b cos(w t) + c at a known frequency: the amplitude
//! and phase of a steady-state sinusoid, unbiased by a constant offset.
//!
//! [`SineFitAccumulator`] fits several channels sampled at the same times in one streaming pass
//! (no storage: what batch sweeps use); [`fit_sine`] is the same fit over slices.

use std::f64::consts::PI;

use nalgebra::{Matrix3, Vector3};

/// The fitted sinusoid y(t) = amplitude sin(2 pi f t + phase) + offset.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SineFit {
    /// Amplitude (units of the samples).
    pub amplitude: f64,
    /// Phase [rad], relative to sin(2 pi f t), in (-pi, pi].
    pub phase_rad: f64,
    /// Constant offset (units of the samples).
    pub offset: f64,
    /// RMS of the residual (units of the samples): how far from one pure sine the data is.
    pub residual_rms: f64,
}

/// Why a fit could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SineFitError {
    /// The slices differ in length, or are too short.
    #[error("a sine fit needs at least 3 samples with one time each, got {times} times and {values} values")]
    TooFewSamples {
        /// Number of times.
        times: usize,
        /// Number of values.
        values: usize,
    },
    /// The normal equations are singular (for example all samples at one phase).
    #[error("the samples do not determine a sine at {frequency_hz} Hz")]
    Singular {
        /// The frequency [Hz].
        frequency_hz: f64,
    },
}

/// Streaming least-squares sine fit of `N` channels sampled at common times.
#[derive(Debug, Clone)]
pub struct SineFitAccumulator<const N: usize> {
    omega_rad_per_s: f64,
    count: usize,
    /// Sums of sin^2, sin cos, cos^2, sin, cos: the Gram matrix of the basis [sin, cos, 1]
    /// (with `count` for 1 x 1), symmetric, so five sums.
    sums: [f64; 5],
    /// Per channel: sums of y sin, y cos, y.
    rhs: [[f64; 3]; N],
    sum_sq: [f64; N],
}

impl<const N: usize> SineFitAccumulator<N> {
    /// An empty fit at `frequency_hz`.
    pub fn new(frequency_hz: f64) -> Self {
        Self {
            omega_rad_per_s: 2.0 * PI * frequency_hz,
            count: 0,
            sums: [0.0; 5],
            rhs: [[0.0; 3]; N],
            sum_sq: [0.0; N],
        }
    }

    /// Adds the samples of every channel at time `t_s`.
    #[inline]
    pub fn add(&mut self, t_s: f64, values: &[f64; N]) {
        let (s, c) = (self.omega_rad_per_s * t_s).sin_cos();
        self.add_with_basis(s, c, values);
    }

    /// Adds samples taken where sin(w t) = `sin_wt` and cos(w t) = `cos_wt`, for a caller that
    /// has them already.
    #[inline]
    pub fn add_with_basis(&mut self, sin_wt: f64, cos_wt: f64, values: &[f64; N]) {
        let (s, c) = (sin_wt, cos_wt);
        self.sums[0] += s * s;
        self.sums[1] += s * c;
        self.sums[2] += c * c;
        self.sums[3] += s;
        self.sums[4] += c;
        for ((rhs, sum_sq), &y) in self.rhs.iter_mut().zip(&mut self.sum_sq).zip(values) {
            rhs[0] += y * s;
            rhs[1] += y * c;
            rhs[2] += y;
            *sum_sq += y * y;
        }
        self.count += 1;
    }

    /// The accumulator holding these sums, for a caller that accumulated them itself in the
    /// order [`SineFitAccumulator::add_with_basis`] does (`sim::sweep_lanes`, many fits at once).
    /// `sum_sq` feeds only each fit's `residual_rms`; a caller that never reads it may pass 0.
    pub(crate) fn from_sums(
        frequency_hz: f64,
        count: usize,
        sums: [f64; 5],
        rhs: [[f64; 3]; N],
        sum_sq: [f64; N],
    ) -> Self {
        Self {
            omega_rad_per_s: 2.0 * PI * frequency_hz,
            count,
            sums,
            rhs,
            sum_sq,
        }
    }

    /// The number of samples added.
    pub fn count(&self) -> usize {
        self.count
    }

    /// The fit of every channel.
    pub fn finish(&self) -> Result<[SineFit; N], SineFitError> {
        let frequency_hz = self.omega_rad_per_s / (2.0 * PI);
        if self.count < 3 {
            return Err(SineFitError::TooFewSamples {
                times: self.count,
                values: self.count,
            });
        }
        let [ss, sc, cc, s1, c1] = self.sums;
        let n = self.count as f64;
        #[rustfmt::skip]
        let gram = Matrix3::new(
            ss, sc, s1,
            sc, cc, c1,
            s1, c1, n,
        );
        let lu = gram.lu();
        let mut fits = [SineFit {
            amplitude: 0.0,
            phase_rad: 0.0,
            offset: 0.0,
            residual_rms: 0.0,
        }; N];
        for (fit, (rhs, &sum_sq)) in fits.iter_mut().zip(self.rhs.iter().zip(&self.sum_sq)) {
            let rhs = Vector3::new(rhs[0], rhs[1], rhs[2]);
            let coef = lu
                .solve(&rhs)
                .ok_or(SineFitError::Singular { frequency_hz })?;
            // Residual sum of squares of a least-squares fit: y.y - coef.(B^T y).
            let residual_sq = (sum_sq - coef.dot(&rhs)).max(0.0);
            *fit = SineFit {
                amplitude: coef[0].hypot(coef[1]),
                phase_rad: coef[1].atan2(coef[0]),
                offset: coef[2],
                residual_rms: (residual_sq / n).sqrt(),
            };
        }
        Ok(fits)
    }
}

/// Fits a sine of `frequency_hz` to `values` sampled at `times_s`.
pub fn fit_sine(
    times_s: &[f64],
    values: &[f64],
    frequency_hz: f64,
) -> Result<SineFit, SineFitError> {
    if times_s.len() != values.len() || values.len() < 3 {
        return Err(SineFitError::TooFewSamples {
            times: times_s.len(),
            values: values.len(),
        });
    }
    // Remove the mean first so a large offset cannot swamp the oscillation in the sums.
    let mean = values.iter().sum::<f64>() / values.len() as f64;
    let mut acc = SineFitAccumulator::<1>::new(frequency_hz);
    for (&t, &y) in times_s.iter().zip(values) {
        acc.add(t, &[y - mean]);
    }
    let [mut fit] = acc.finish()?;
    fit.offset += mean;
    Ok(fit)
}

/// Wraps an angle into (-180, 180] degrees.
pub fn wrap_deg(angle_deg: f64) -> f64 {
    let wrapped = angle_deg - 360.0 * (angle_deg / 360.0).round();
    if wrapped <= -180.0 {
        wrapped + 360.0
    } else {
        wrapped
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_a_known_sine_with_offset() {
        let f = 3.7;
        let times: Vec<f64> = (0..2000).map(|i| i as f64 * 1e-3).collect();
        let values: Vec<f64> = times
            .iter()
            .map(|t| 0.5 * (2.0 * PI * f * t + 0.3).sin() + 2.0)
            .collect();
        let fit = fit_sine(&times, &values, f).unwrap();
        assert!((fit.amplitude - 0.5).abs() < 1e-12);
        assert!((fit.phase_rad - 0.3).abs() < 1e-12);
        assert!((fit.offset - 2.0).abs() < 1e-12);
        assert!(fit.residual_rms < 1e-6);
    }

    #[test]
    fn residual_measures_what_is_not_the_sine() {
        let f = 2.0;
        let times: Vec<f64> = (0..1000).map(|i| i as f64 * 1e-3).collect();
        // A second harmonic of amplitude 0.1 is orthogonal to the fit over whole cycles: its RMS
        // 0.1 / sqrt(2) is left in the residual.
        let values: Vec<f64> = times
            .iter()
            .map(|t| (2.0 * PI * f * t).sin() + 0.1 * (4.0 * PI * f * t).sin())
            .collect();
        let fit = fit_sine(&times, &values, f).unwrap();
        assert!((fit.amplitude - 1.0).abs() < 1e-9);
        assert!((fit.residual_rms - 0.1 / 2f64.sqrt()).abs() < 1e-6);
    }

    #[test]
    fn rejects_too_few_samples() {
        assert!(matches!(
            fit_sine(&[0.0], &[1.0], 1.0),
            Err(SineFitError::TooFewSamples { .. })
        ));
    }
}
