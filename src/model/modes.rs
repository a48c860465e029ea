//! Modal analysis from the eigenvalues of the state matrix: both modes' natural frequencies and
//! damping ratios, which the paper's single-mass formulas only approximate.

use std::f64::consts::PI;

use num_complex::Complex64;

use super::{state_space, Params};

/// One vibration mode, from a pair of eigenvalues l1, l2 of the state matrix: wn = sqrt(l1 l2),
/// zeta = -(l1 + l2) / (2 wn). A complex pair gives zeta < 1; a real pair (an overdamped
/// mode) gives zeta >= 1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mode {
    /// Undamped natural frequency [Hz].
    pub natural_frequency_hz: f64,
    /// Damped natural frequency [Hz]; 0 for an overdamped mode.
    pub damped_frequency_hz: f64,
    /// Damping ratio (1 is critical).
    pub damping_ratio: f64,
    /// Decay rate of the slower of the pair's exponentials [1/s].
    pub decay_rate_per_s: f64,
}

/// The two modes, slower first: body bounce, then wheel hop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Modes {
    /// Body bounce (the lower natural frequency).
    pub body: Mode,
    /// Wheel hop (the higher natural frequency).
    pub wheel_hop: Mode,
}

/// The four eigenvalues of the state matrix [1/s].
pub(crate) fn eigenvalues(params: &Params) -> [Complex64; 4] {
    let (a, _) = state_space(params);
    let ev = a.complex_eigenvalues();
    [ev[0], ev[1], ev[2], ev[3]]
}

fn mode_from_pair(l1: Complex64, l2: Complex64) -> Mode {
    let product = (l1 * l2).re;
    let sum = (l1 + l2).re;
    let wn = product.abs().sqrt();
    let damped = if l1.im.abs() > 0.0 { l1.im.abs() } else { 0.0 };
    Mode {
        natural_frequency_hz: wn / (2.0 * PI),
        damped_frequency_hz: damped / (2.0 * PI),
        damping_ratio: -sum / (2.0 * wn),
        decay_rate_per_s: (-l1.re).min(-l2.re),
    }
}

impl Modes {
    /// Both modes of a parameter set.
    pub fn of(params: &Params) -> Self {
        let ev = eigenvalues(params);
        // Pair complex conjugates; pair what real roots remain together. Sorting by |l| puts a
        // conjugate pair side by side; real roots sort among them.
        let (mut complex, mut real): (Vec<Complex64>, Vec<Complex64>) =
            ev.iter().partition(|l| l.im.abs() > 1e-9 * l.norm());
        complex.sort_by(|a, b| a.norm().total_cmp(&b.norm()).then(a.im.total_cmp(&b.im)));
        real.sort_by(|a, b| a.norm().total_cmp(&b.norm()));
        let mut pairs: Vec<(Complex64, Complex64)> =
            complex.chunks(2).map(|p| (p[0], p[1])).collect();
        pairs.extend(real.chunks(2).map(|p| (p[0], p[1])));
        let mut modes: Vec<Mode> = pairs
            .into_iter()
            .map(|(a, b)| mode_from_pair(a, b))
            .collect();
        modes.sort_by(|a, b| a.natural_frequency_hz.total_cmp(&b.natural_frequency_hz));
        Self {
            body: modes[0],
            wheel_hop: modes[1],
        }
    }

    /// The slowest decay rate of any mode [1/s]: how long a transient takes to die out.
    pub fn slowest_decay_rate_per_s(&self) -> f64 {
        self.body
            .decay_rate_per_s
            .min(self.wheel_hop.decay_rate_per_s)
    }
}
