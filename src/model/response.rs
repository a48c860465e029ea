//! The analytic frequency response of the quarter car to a sinusoidal road, in closed form, and
//! its resonance peaks located to machine precision.
//!
//! With D(s) = m1 m2 s^4 + C (m1 + m2) s^3 + (Ks (m1 + m2) + Kw m2) s^2 + C Kw s + Ks Kw:
//! - y2 / r = Kw (C s + Ks) / D
//! - y1 / r = Kw (m2 s^2 + C s + Ks) / D
//! - (y2 - y1) / r = -Kw m2 s^2 / D
//! - (y1 - r) / r = y1 / r - 1
//! - y2'' / r = s^2 y2 / r

use std::f64::consts::PI;

use num_complex::Complex64;

use super::{ModeKind, Modes, Params};

/// An output of the model, as a ratio to the road displacement.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Output {
    /// y2 / r (the paper's response gain, or transmissibility) [m/m].
    SprungDisplacement,
    /// y1 / r [m/m].
    UnsprungDisplacement,
    /// (y2 - y1) / r [m/m].
    SuspensionTravel,
    /// (y1 - r) / r [m/m].
    TireDeflection,
    /// y2'' / r [(m/s^2)/m].
    SprungAcceleration,
}

impl Output {
    /// Every output, in the order tables list them.
    pub const ALL: [Output; 5] = [
        Output::SprungDisplacement,
        Output::UnsprungDisplacement,
        Output::SuspensionTravel,
        Output::TireDeflection,
        Output::SprungAcceleration,
    ];

    /// A snake_case name, as in QuarterCarState's fields.
    pub fn name(&self) -> &'static str {
        match self {
            Output::SprungDisplacement => "sprung_displacement",
            Output::UnsprungDisplacement => "unsprung_displacement",
            Output::SuspensionTravel => "suspension_travel",
            Output::TireDeflection => "tire_deflection",
            Output::SprungAcceleration => "sprung_acceleration",
        }
    }

    /// The unit of the gain.
    pub fn gain_unit(&self) -> &'static str {
        match self {
            Output::SprungAcceleration => "m/s^2 per m",
            _ => "m/m",
        }
    }

    /// The unit suffix for JSON keys (INTERFACE.md).
    pub fn gain_key_suffix(&self) -> &'static str {
        match self {
            Output::SprungAcceleration => "per_s2",
            _ => "m_per_m",
        }
    }
}

/// The characteristic polynomial D(s) = m1 m2 s^4 + C (m1 + m2) s^3 + (Ks (m1 + m2) + Kw m2) s^2
/// + C Kw s + Ks Kw: the denominator of every transfer function road -> output.
pub fn characteristic_polynomial(params: &Params, s: Complex64) -> Complex64 {
    let m2 = params.sprung_mass_kg();
    let m1 = params.unsprung_mass_kg();
    let ks = params.suspension_stiffness_n_per_m();
    let c = params.suspension_damping_n_s_per_m();
    let kw = params.tire_stiffness_n_per_m();
    let s2 = s * s;
    s2 * s2 * (m1 * m2)
        + s2 * s * (c * (m1 + m2))
        + s2 * (ks * (m1 + m2) + kw * m2)
        + s * (c * kw)
        + ks * kw
}

/// The complex ratio output / road at `frequency_hz`.
pub fn frequency_response(params: &Params, output: Output, frequency_hz: f64) -> Complex64 {
    let m2 = params.sprung_mass_kg();
    let ks = params.suspension_stiffness_n_per_m();
    let c = params.suspension_damping_n_s_per_m();
    let kw = params.tire_stiffness_n_per_m();
    let s = Complex64::new(0.0, 2.0 * PI * frequency_hz);
    let s2 = s * s;
    let d = characteristic_polynomial(params, s);
    match output {
        Output::SprungDisplacement => kw * (s * c + ks) / d,
        Output::UnsprungDisplacement => kw * (s2 * m2 + s * c + ks) / d,
        Output::SuspensionTravel => -kw * m2 * s2 / d,
        // Computed as (N - D) / D, not N / D - 1, so the gain stays exact near 0 Hz.
        Output::TireDeflection => (kw * (s2 * m2 + s * c + ks) - d) / d,
        Output::SprungAcceleration => s2 * kw * (s * c + ks) / d,
    }
}

/// Which mode a peak belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PeakKind {
    /// Body bounce (an oscillating mode in which the body moves most).
    Body,
    /// Wheel hop (an oscillating mode in which the wheel moves most).
    WheelHop,
    /// The mode in which body and wheel move together (the damper all but locks the suspension).
    BodyAndWheel,
    /// No oscillating mode within a factor 2 in frequency: named by its frequency alone.
    None,
}

impl PeakKind {
    /// A snake_case name.
    pub fn name(&self) -> &'static str {
        match self {
            PeakKind::Body => "body",
            PeakKind::WheelHop => "wheel_hop",
            PeakKind::BodyAndWheel => "body_and_wheel",
            PeakKind::None => "none",
        }
    }

    /// Words for a table: the mode, or the frequency when it belongs to none.
    pub fn describe(&self, frequency_hz: f64) -> String {
        match self {
            PeakKind::Body => "body bounce".into(),
            PeakKind::WheelHop => "wheel hop".into(),
            PeakKind::BodyAndWheel => "body and wheel together".into(),
            PeakKind::None => format!("peak at {frequency_hz:.4} Hz (no mode)"),
        }
    }
}

/// A local maximum of an output's gain.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Peak {
    /// The resonance it belongs to.
    pub kind: PeakKind,
    /// Where the gain peaks [Hz].
    pub frequency_hz: f64,
    /// The gain there (units of [`Output::gain_unit`]).
    pub gain: f64,
}

/// The local maxima of |output / road| over (0, `max_frequency_hz`], each found by a
/// golden-section search to the limit of f64 inside a bracket from a dense logarithmic scan,
/// labelled by the nearest oscillating mode (in log frequency, within a factor 2 of its natural
/// frequency; an overdamped pair has none, so a peak near no oscillating mode is
/// [`PeakKind::None`]). A gain that only rises towards the end of the range has no peak there.
pub fn find_peaks(params: &Params, output: Output, max_frequency_hz: f64) -> Vec<Peak> {
    let gain = |f: f64| frequency_response(params, output, f).norm();
    let modes = Modes::of(params);
    let lo_hz = (modes.lowest_scale_hz() * 1e-3).min(max_frequency_hz * 1e-3);
    let n: usize = 4000;
    let ratio = (max_frequency_hz / lo_hz).powf(1.0 / n as f64);
    let grid: Vec<f64> = (0..=n).map(|i| lo_hz * ratio.powi(i as i32)).collect();
    let values: Vec<f64> = grid.iter().map(|&f| gain(f)).collect();
    let mut peaks = Vec::new();
    for i in 1..n {
        if values[i] > values[i - 1] && values[i] >= values[i + 1] {
            let frequency_hz = golden_section_max(&gain, grid[i - 1], grid[i + 1]);
            // A flat top can satisfy the scan's test at two neighbouring points: one peak.
            if peaks.last().is_some_and(|p: &Peak| {
                (p.frequency_hz - frequency_hz).abs() <= 1e-9 * frequency_hz
            }) {
                continue;
            }
            let kind = peak_kind(&modes, frequency_hz);
            peaks.push(Peak {
                kind,
                frequency_hz,
                gain: gain(frequency_hz),
            });
        }
    }
    peaks
}

/// The oscillating mode nearest `frequency_hz` in log frequency, within a factor 2.
pub fn peak_kind(modes: &Modes, frequency_hz: f64) -> PeakKind {
    let nearest = modes
        .oscillating()
        .filter_map(|m| {
            m.natural_frequency_hz()
                .map(|f| (m, (frequency_hz / f).ln().abs()))
        })
        .min_by(|a, b| a.1.total_cmp(&b.1));
    match nearest {
        Some((m, d)) if d <= 2f64.ln() => match m.kind {
            ModeKind::BodyBounce => PeakKind::Body,
            ModeKind::WheelHop => PeakKind::WheelHop,
            ModeKind::BodyAndWheel => PeakKind::BodyAndWheel,
            ModeKind::Overdamped => PeakKind::None,
        },
        _ => PeakKind::None,
    }
}

/// The argument of the maximum of `f` on [a, b] by golden-section search, to the limit of f64.
pub fn golden_section_max(f: &impl Fn(f64) -> f64, mut a: f64, mut b: f64) -> f64 {
    let inv_phi = (5f64.sqrt() - 1.0) / 2.0;
    let mut c = b - inv_phi * (b - a);
    let mut d = a + inv_phi * (b - a);
    let (mut fc, mut fd) = (f(c), f(d));
    for _ in 0..200 {
        if (b - a) <= 4.0 * f64::EPSILON * b {
            break;
        }
        if fc > fd {
            b = d;
            d = c;
            fd = fc;
            c = b - inv_phi * (b - a);
            fc = f(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + inv_phi * (b - a);
            fd = f(d);
        }
    }
    0.5 * (a + b)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::state_space;

    /// The response from the state-space matrices, (jw I - A)^-1 B, independently of the
    /// closed-form polynomials.
    fn from_state_space(params: &Params, frequency_hz: f64) -> [Complex64; 4] {
        let (a, b) = state_space(params);
        let jw = Complex64::new(0.0, 2.0 * PI * frequency_hz);
        let m = nalgebra::Matrix4::<Complex64>::identity() * jw - a.map(|v| Complex64::new(v, 0.0));
        let x = m.lu().solve(&b.map(|v| Complex64::new(v, 0.0))).unwrap();
        [x[0], x[1], x[2], x[3]]
    }

    #[test]
    fn closed_form_matches_state_space() {
        let p = Params::paper_base_case();
        for f in [0.01, 0.23, 1.0, 3.3, 9.0, 25.0, 100.0] {
            let x = from_state_space(&p, f);
            let s = Complex64::new(0.0, 2.0 * PI * f);
            let expected = [x[0], x[1], x[0] - x[1], x[1] - 1.0, x[2] * s];
            for (output, e) in Output::ALL.iter().zip(expected) {
                let h = frequency_response(&p, *output, f);
                assert!(
                    (h - e).norm() <= 1e-9 * e.norm().max(1e-12),
                    "{} at {f}: {h} vs {e}",
                    output.name()
                );
            }
        }
    }

    #[test]
    fn static_gain_is_one_and_travel_vanishes() {
        let p = Params::paper_base_case();
        assert!(
            (frequency_response(&p, Output::SprungDisplacement, 0.0).norm() - 1.0).abs() < 1e-15
        );
        assert!(
            (frequency_response(&p, Output::UnsprungDisplacement, 0.0).norm() - 1.0).abs() < 1e-15
        );
        assert_eq!(
            frequency_response(&p, Output::SuspensionTravel, 0.0).norm(),
            0.0
        );
        assert_eq!(
            frequency_response(&p, Output::TireDeflection, 0.0).norm(),
            0.0
        );
    }

    #[test]
    fn peaks_are_true_local_maxima_near_the_modes() {
        let p = Params::paper_base_case();
        for output in Output::ALL {
            let peaks = find_peaks(&p, output, 25.0);
            assert_eq!(peaks.len(), 2, "{}: {peaks:?}", output.name());
        }
        let peaks = find_peaks(&p, Output::SprungDisplacement, 25.0);
        let body = peaks[0];
        assert_eq!(body.kind, PeakKind::Body);
        assert!(
            body.frequency_hz > 0.8 && body.frequency_hz < 1.1,
            "{body:?}"
        );
        assert_eq!(peaks[1].kind, PeakKind::WheelHop);
        for peak in peaks {
            let g = |f: f64| frequency_response(&p, Output::SprungDisplacement, f).norm();
            for df in [1e-6, 1e-4, 1e-2] {
                assert!(g(peak.frequency_hz * (1.0 + df)) <= peak.gain);
                assert!(g(peak.frequency_hz * (1.0 - df)) <= peak.gain);
            }
            // Stationary to the limit of f64: the gain 1e-6 away differs by O(1e-12).
            let h = 1e-6 * peak.frequency_hz;
            let slope = (g(peak.frequency_hz + h) - g(peak.frequency_hz - h)) / (2.0 * h);
            assert!(slope.abs() < 1e-6, "{peak:?} slope {slope}");
        }
    }

    /// 200 % damping: the 3.1 Hz peak of y2/r is the body-and-wheel mode's, not wheel hop's.
    #[test]
    fn an_overdamped_cases_peak_is_named_by_its_mode() {
        let p = Params::from_design(290.0, 59.0, 190_000.0, 1.0, 2.0).unwrap();
        let peaks = find_peaks(&p, Output::SprungDisplacement, 25.0);
        assert_eq!(peaks.len(), 1, "{peaks:?}");
        assert!((peaks[0].frequency_hz - 3.1).abs() < 0.1, "{peaks:?}");
        assert_eq!(peaks[0].kind, PeakKind::BodyAndWheel);
    }
}
