//! Modal analysis from the eigenvalues of the state matrix: each mode as it really is, which the
//! paper's single-mass formulas only approximate. A complex pair of eigenvalues is an oscillating
//! mode with a natural frequency and a damping ratio; a real pair (a mode its damper has
//! overdamped) is two exponentials with their own time constants, and has neither.

use std::f64::consts::PI;

use num_complex::Complex64;

use super::{state_space, Params};

/// What moves in a mode, judged by the eigenvector's ratio |y2 / y1| of body to wheel motion.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModeKind {
    /// The body moves more than twice as much as the wheel: body bounce.
    BodyBounce,
    /// The wheel moves more than twice as much as the body: wheel hop.
    WheelHop,
    /// Body and wheel move within a factor 2 of each other: the damper all but locks the
    /// suspension and the whole car bounces on its tyre.
    BodyAndWheel,
    /// A real pair of eigenvalues: no oscillation at all.
    Overdamped,
}

impl ModeKind {
    /// A snake_case name.
    pub fn name(&self) -> &'static str {
        match self {
            ModeKind::BodyBounce => "body_bounce",
            ModeKind::WheelHop => "wheel_hop",
            ModeKind::BodyAndWheel => "body_and_wheel",
            ModeKind::Overdamped => "overdamped",
        }
    }

    /// Words for a table.
    pub fn words(&self) -> &'static str {
        match self {
            ModeKind::BodyBounce => "body bounce",
            ModeKind::WheelHop => "wheel hop",
            ModeKind::BodyAndWheel => "body and wheel together",
            ModeKind::Overdamped => "overdamped",
        }
    }
}

/// A mode's pair of eigenvalues.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Poles {
    /// A complex pair l = -zeta wn +- j wd.
    Oscillatory {
        /// Undamped natural frequency wn / 2 pi [Hz].
        natural_frequency_hz: f64,
        /// Damped natural frequency wd / 2 pi [Hz].
        damped_frequency_hz: f64,
        /// Damping ratio zeta (< 1).
        damping_ratio: f64,
    },
    /// Two real eigenvalues -1/tau1, -1/tau2: two decaying exponentials, slower first.
    Overdamped {
        /// The decay rates 1/tau, slower first [1/s].
        rates_per_s: [f64; 2],
        /// The time constants tau, slower (longer) first [s].
        time_constants_s: [f64; 2],
    },
}

/// One mode of the quarter car.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mode {
    /// What moves.
    pub kind: ModeKind,
    /// The eigenvalues.
    pub poles: Poles,
    /// Decay rate of the slower of the pair's exponentials [1/s].
    pub decay_rate_per_s: f64,
}

impl Mode {
    /// The natural frequency [Hz] of an oscillating mode; `None` when overdamped.
    pub fn natural_frequency_hz(&self) -> Option<f64> {
        match self.poles {
            Poles::Oscillatory {
                natural_frequency_hz,
                ..
            } => Some(natural_frequency_hz),
            Poles::Overdamped { .. } => None,
        }
    }

    /// The damping ratio of an oscillating mode; `None` when overdamped.
    pub fn damping_ratio(&self) -> Option<f64> {
        match self.poles {
            Poles::Oscillatory { damping_ratio, .. } => Some(damping_ratio),
            Poles::Overdamped { .. } => None,
        }
    }

    /// |l1 l2|^(1/2) / 2 pi [Hz]: wn for a complex pair; for a real pair only an ordering key.
    fn order_hz(&self) -> f64 {
        match self.poles {
            Poles::Oscillatory {
                natural_frequency_hz,
                ..
            } => natural_frequency_hz,
            Poles::Overdamped { rates_per_s, .. } => {
                (rates_per_s[0] * rates_per_s[1]).sqrt() / (2.0 * PI)
            }
        }
    }
}

/// The two modes, ordered by |l1 l2| (the natural frequency of an oscillating mode).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Modes {
    /// Both modes, the lower first.
    pub pairs: [Mode; 2],
}

/// The four eigenvalues of the state matrix [1/s].
pub(crate) fn eigenvalues(params: &Params) -> [Complex64; 4] {
    let (a, _) = state_space(params);
    let ev = a.complex_eigenvalues();
    [ev[0], ev[1], ev[2], ev[3]]
}

/// |y2 / y1| of the free motion at eigenvalue `l`: from the body's equation
/// (m2 l^2 + C l + Ks) y2 = (C l + Ks) y1.
fn body_to_wheel(params: &Params, l: Complex64) -> f64 {
    let c = params.suspension_damping_n_s_per_m();
    let ks = params.suspension_stiffness_n_per_m();
    let coupling = l * c + ks;
    (coupling / (l * l * params.sprung_mass_kg() + coupling)).norm()
}

fn mode_from_pair(params: &Params, l1: Complex64, l2: Complex64) -> Mode {
    if l1.im != 0.0 {
        let wn = (l1 * l2).re.abs().sqrt();
        let ratio = body_to_wheel(params, l1);
        let kind = if ratio > 2.0 {
            ModeKind::BodyBounce
        } else if ratio < 0.5 {
            ModeKind::WheelHop
        } else {
            ModeKind::BodyAndWheel
        };
        Mode {
            kind,
            poles: Poles::Oscillatory {
                natural_frequency_hz: wn / (2.0 * PI),
                damped_frequency_hz: l1.im.abs() / (2.0 * PI),
                damping_ratio: -(l1 + l2).re / (2.0 * wn),
            },
            decay_rate_per_s: -l1.re,
        }
    } else {
        let (a, b) = ((-l1.re).min(-l2.re), (-l1.re).max(-l2.re));
        Mode {
            kind: ModeKind::Overdamped,
            poles: Poles::Overdamped {
                rates_per_s: [a, b],
                time_constants_s: [1.0 / a, 1.0 / b],
            },
            decay_rate_per_s: a,
        }
    }
}

impl Modes {
    /// Both modes of a parameter set.
    pub fn of(params: &Params) -> Self {
        let ev = eigenvalues(params);
        // Pair complex conjugates; pair what real roots remain together. Sorting by |l| puts a
        // conjugate pair side by side.
        let (mut complex, mut real): (Vec<Complex64>, Vec<Complex64>) =
            ev.iter().partition(|l| l.im.abs() > 1e-9 * l.norm());
        complex.sort_by(|a, b| a.norm().total_cmp(&b.norm()).then(a.im.total_cmp(&b.im)));
        real.sort_by(|a, b| a.norm().total_cmp(&b.norm()));
        let mut pairs: Vec<(Complex64, Complex64)> =
            complex.chunks(2).map(|p| (p[0], p[1])).collect();
        let real: Vec<Complex64> = real
            .into_iter()
            .map(|l| Complex64::new(l.re, 0.0))
            .collect();
        pairs.extend(real.chunks(2).map(|p| (p[0], p[1])));
        let mut modes: Vec<Mode> = pairs
            .into_iter()
            .map(|(a, b)| mode_from_pair(params, a, b))
            .collect();
        modes.sort_by(|a, b| a.order_hz().total_cmp(&b.order_hz()));
        Self {
            pairs: [modes[0], modes[1]],
        }
    }

    /// The oscillating modes (complex pairs), lower first.
    pub fn oscillating(&self) -> impl Iterator<Item = &Mode> {
        self.pairs
            .iter()
            .filter(|m| matches!(m.poles, Poles::Oscillatory { .. }))
    }

    /// The mode of a kind, if there is one.
    pub fn of_kind(&self, kind: ModeKind) -> Option<&Mode> {
        self.pairs.iter().find(|m| m.kind == kind)
    }

    /// The lowest rate among the pairs, as an ordering scale [Hz]: the natural frequency of the
    /// lower mode, or the geometric mean of an overdamped pair's rates over 2 pi.
    pub fn lowest_scale_hz(&self) -> f64 {
        self.pairs[0].order_hz()
    }

    /// The slowest decay rate of any mode [1/s]: how long a transient takes to die out.
    pub fn slowest_decay_rate_per_s(&self) -> f64 {
        self.pairs[0]
            .decay_rate_per_s
            .min(self.pairs[1].decay_rate_per_s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The base case: two oscillating modes, body bounce near 1 Hz, wheel hop near 9.3 Hz.
    #[test]
    fn base_case_has_body_bounce_and_wheel_hop() {
        let m = Modes::of(&Params::paper_base_case());
        assert_eq!(m.pairs[0].kind, ModeKind::BodyBounce);
        assert_eq!(m.pairs[1].kind, ModeKind::WheelHop);
        assert!((m.pairs[0].natural_frequency_hz().unwrap() - 1.004).abs() < 1e-3);
    }

    /// 200 % damping: the damper overdamps one pair into two real poles; the other pair is the
    /// whole car bouncing on its tyre. The four eigenvalues are the roots of the characteristic
    /// polynomial D(s) = m1 m2 s^4 + C (m1 + m2) s^3 + (Ks (m1 + m2) + Kw m2) s^2 + C Kw s + Ks Kw,
    /// checked here by evaluating D at each reported pole, independently of the eigen solver.
    #[test]
    fn an_overdamped_pair_is_two_real_poles() {
        let p = Params::from_design(290.0, 59.0, 190_000.0, 1.0, 2.0).unwrap();
        let m = Modes::of(&p);
        let (m1, m2, ks, c, kw) = (
            59.0,
            290.0,
            p.suspension_stiffness_n_per_m(),
            p.suspension_damping_n_s_per_m(),
            190_000.0,
        );
        let d = |s: f64| {
            m1 * m2 * s.powi(4)
                + c * (m1 + m2) * s.powi(3)
                + (ks * (m1 + m2) + kw * m2) * s * s
                + c * kw * s
                + ks * kw
        };
        let over = m.of_kind(ModeKind::Overdamped).expect("an overdamped pair");
        let Poles::Overdamped {
            rates_per_s,
            time_constants_s,
        } = over.poles
        else {
            unreachable!()
        };
        for (r, tau) in rates_per_s.iter().zip(time_constants_s) {
            let scale = m1 * m2 * r.powi(4) + ks * kw;
            assert!(d(-r).abs() < 1e-9 * scale, "D(-{r}) = {}", d(-r));
            assert!((tau * r - 1.0).abs() < 1e-15);
        }
        // The numbers: 0.276 Hz and 20.97 Hz as rates over 2 pi.
        assert!(
            (rates_per_s[0] / (2.0 * PI) - 0.276).abs() < 1e-3,
            "{rates_per_s:?}"
        );
        assert!(
            (rates_per_s[1] / (2.0 * PI) - 20.97).abs() < 1e-2,
            "{rates_per_s:?}"
        );
        assert!(over.natural_frequency_hz().is_none() && over.damping_ratio().is_none());
        let osc: Vec<&Mode> = m.oscillating().collect();
        assert_eq!(osc.len(), 1);
        assert_eq!(osc[0].kind, ModeKind::BodyAndWheel);
        // Close to the whole car (m1 + m2) on the tyre alone: sqrt(Kw / (m1 + m2)) / 2 pi.
        let locked_hz = (kw / (m1 + m2)).sqrt() / (2.0 * PI);
        let wn = osc[0].natural_frequency_hz().unwrap();
        assert!((wn / locked_hz - 1.0).abs() < 0.1, "{wn} vs {locked_hz}");
    }
}
