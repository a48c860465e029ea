//! The closed form's side of the study: the exact curves, their located extrema beside the
//! values measured from the recordings, the frequencies each case records, and section 4.4's
//! parameter sets and runs from rest.

use std::f64::consts::PI;

use serde::Serialize;

use super::{
    StudyError, GRID_HZ, ROAD_AMPLITUDE_M, SECTION_4_3_RESONANCE_HZ, SECTION_4_4_FREQUENCY_HZ,
};
use crate::analysis::gain::Analysis;
use crate::model::{
    frequency_response, golden_section_max, peak_kind, Integrator, Modes, Output, Params, PeakKind,
};
use crate::report::Keyed;
use crate::sim::{self, Settle, SineRun};

/// A located extremum as `study.json` gives it.
#[derive(Debug, Clone, Serialize)]
pub(super) struct LocatedReport {
    kind: &'static str,
    frequency_hz: f64,
    #[serde(flatten)]
    exact: Keyed<f64>,
    #[serde(flatten)]
    measured: Keyed<Option<f64>>,
    relative_error: Option<f64>,
}

/// One extremum located on the closed form, with the value measured from the recording at the
/// same frequency.
#[derive(Debug, Clone, Copy)]
pub(super) struct Located {
    pub(super) kind: PeakKind,
    pub(super) frequency_hz: f64,
    pub(super) exact: f64,
    pub(super) measured: Option<f64>,
}

impl Located {
    pub(super) fn error(&self) -> Option<f64> {
        self.measured.map(|m| (m - self.exact) / self.exact)
    }
    /// As `study.json` gives it, the values keyed `exact_{unit_key}` and `measured_{unit_key}`.
    pub(super) fn report(&self, unit_key: &str) -> LocatedReport {
        LocatedReport {
            kind: self.kind.name(),
            frequency_hz: self.frequency_hz,
            exact: Keyed(format!("exact_{unit_key}"), self.exact),
            measured: Keyed(format!("measured_{unit_key}"), self.measured),
            relative_error: self.error(),
        }
    }
    /// "1.2345 at 0.9712 Hz (measured 1.2345, error 1.2e-7)".
    pub(super) fn cell(&self, decimals: usize) -> String {
        let measured = match (self.measured, self.error()) {
            (Some(m), Some(e)) => format!("measured {m:.decimals$}, error {e:.1e}"),
            _ => "not measured".into(),
        };
        format!(
            "{:.decimals$} at {:.4} Hz ({measured})",
            self.exact, self.frequency_hz
        )
    }
}

/// The paper's "mean square acceleration": gain^2 times the peak road acceleration A w^2
/// [m/s^2].
pub(super) fn paper_msa(f_hz: f64, gain: f64) -> f64 {
    gain * gain * ROAD_AMPLITUDE_M * (2.0 * PI * f_hz).powi(2)
}

/// The true RMS of y2'' under the road A sin(w t), from the acceleration gain [m/s^2].
pub(super) fn rms_acceleration(acceleration_gain: f64) -> f64 {
    acceleration_gain * ROAD_AMPLITUDE_M / 2f64.sqrt()
}

/// The exact curves whose extrema the report states, as functions of frequency.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Quantity {
    /// y2/r [m/m].
    Gain,
    /// The paper's mean square acceleration [m/s^2].
    PaperMsa,
    /// RMS y2'' [m/s^2].
    RmsAcceleration,
}

impl Quantity {
    pub(super) fn exact(self, p: &Params, f_hz: f64) -> f64 {
        match self {
            Quantity::Gain => frequency_response(p, Output::SprungDisplacement, f_hz).norm(),
            Quantity::PaperMsa => paper_msa(
                f_hz,
                frequency_response(p, Output::SprungDisplacement, f_hz).norm(),
            ),
            Quantity::RmsAcceleration => {
                rms_acceleration(frequency_response(p, Output::SprungAcceleration, f_hz).norm())
            }
        }
    }
    /// From the recording's estimates at exactly `f_hz`.
    pub(super) fn measured(self, a: &Analysis, f_hz: f64) -> Option<f64> {
        match self {
            Quantity::Gain => measured_gain(a, Output::SprungDisplacement, f_hz),
            Quantity::PaperMsa => {
                measured_gain(a, Output::SprungDisplacement, f_hz).map(|g| paper_msa(f_hz, g))
            }
            Quantity::RmsAcceleration => {
                measured_gain(a, Output::SprungAcceleration, f_hz).map(rms_acceleration)
            }
        }
    }
}

/// The local maxima of `q` over the grid's range: a 4000-point log scan brackets each, golden
/// section refines it; each named by its mode.
pub(super) fn exact_maxima(p: &Params, q: Quantity) -> Vec<(PeakKind, f64)> {
    let value = |f: f64| q.exact(p, f);
    let (lo, hi) = GRID_HZ;
    let n = 4000;
    let grid: Vec<f64> = (0..=n)
        .map(|i| lo * (hi / lo).powf(i as f64 / n as f64))
        .collect();
    let v: Vec<f64> = grid.iter().map(|&f| value(f)).collect();
    let modes = Modes::of(p);
    (1..n)
        .filter(|&i| v[i] > v[i - 1] && v[i] >= v[i + 1])
        .map(|i| {
            let f = golden_section_max(&value, grid[i - 1], grid[i + 1]);
            (peak_kind(&modes, f), f)
        })
        .collect()
}

pub(super) fn measured_gain(a: &Analysis, output: Output, f_hz: f64) -> Option<f64> {
    a.estimates(output)
        .iter()
        .find(|e| (e.frequency_hz - f_hz).abs() <= 1e-9 * f_hz)
        .map(|e| e.gain)
}

pub(super) fn locate(p: &Params, a: &Analysis, q: Quantity) -> Vec<Located> {
    exact_maxima(p, q)
        .into_iter()
        .map(|(kind, f)| Located {
            kind,
            frequency_hz: f,
            exact: q.exact(p, f),
            measured: q.measured(a, f),
        })
        .collect()
}

/// A frequency written to 3 significant digits, as a decimal number (0.249, not 0.2490...01).
pub(super) fn three_digits(f: f64) -> f64 {
    let decimals = (2 - f.log10().floor() as i32).max(0) as usize;
    format!("{f:.decimals$}").parse().unwrap_or(f)
}

/// A case's frequencies: 24 log-spaced from 0.2 to 25 Hz (3 digits), 1 Hz, and every extremum
/// the report states, exactly where the closed form has it.
pub(super) fn grid(params: &Params) -> Vec<f64> {
    let n = 24;
    let (lo, hi) = GRID_HZ;
    let mut exact: Vec<f64> = vec![SECTION_4_3_RESONANCE_HZ];
    for q in [
        Quantity::Gain,
        Quantity::PaperMsa,
        Quantity::RmsAcceleration,
    ] {
        exact.extend(exact_maxima(params, q).into_iter().map(|(_, f)| f));
    }
    let mut f: Vec<f64> = (0..n)
        .map(|i| three_digits(lo * (hi / lo).powf(i as f64 / (n - 1) as f64)))
        .collect();
    f.extend(exact);
    f.sort_by(f64::total_cmp);
    f.dedup_by(|a, b| (*a - *b).abs() < 1e-9 * *b);
    f
}

/// Section 4.4's parameter set: stiffness ratio Kw/Ks and damping ratio C / sqrt(4 Ks m2).
pub(super) fn params_4_4(ratio: f64, zeta: f64) -> Result<Params, StudyError> {
    let ks = 190_000.0 / ratio;
    Ok(Params::new(
        290.0,
        59.0,
        ks,
        zeta * (4.0 * ks * 290.0).sqrt(),
        190_000.0,
    )?)
}

/// Steady amplitudes under 4.4's road: (y2'' [m/s^2], y2 - y1 [m]), in closed form.
pub(super) fn steady_4_4(p: &Params) -> (f64, f64) {
    let f = SECTION_4_4_FREQUENCY_HZ;
    (
        ROAD_AMPLITUDE_M * frequency_response(p, Output::SprungAcceleration, f).norm(),
        ROAD_AMPLITUDE_M * frequency_response(p, Output::SuspensionTravel, f).norm(),
    )
}

/// The largest |y2''| and |y2 - y1| of a run from rest under 4.4's road, as recorded.
pub(super) fn startup_4_4(p: &Params, dt_s: f64, cycles: u32) -> Result<(f64, f64), StudyError> {
    let (mut acc, mut travel) = (0.0f64, 0.0f64);
    sim::run_sine(
        p,
        &crate::model::SuspensionMode::Passive,
        &SineRun {
            amplitude_m: ROAD_AMPLITUDE_M,
            frequency_hz: SECTION_4_4_FREQUENCY_HZ,
            dt_s,
            integrator: Integrator::Exact,
            settle: Settle::Auto,
            cycles,
        },
        |_, _, o| {
            acc = acc.max(o.sprung_acceleration_m_per_s2.abs());
            travel = travel.max(o.suspension_travel_m.abs());
        },
    )?;
    Ok((acc, travel))
}

/// The damping ratio in [lo, hi] that minimises `value` (a log scan of 600 points brackets it,
/// golden section refines it); `None` when the least value is at an end of the range.
pub(super) fn minimise_over_damping(
    value: &dyn Fn(f64) -> f64,
    lo: f64,
    hi: f64,
    n: usize,
) -> Option<f64> {
    let z: Vec<f64> = (0..=n)
        .map(|i| lo * (hi / lo).powf(i as f64 / n as f64))
        .collect();
    let v: Vec<f64> = z.iter().map(|&x| value(x)).collect();
    let i = (0..=n).min_by(|&a, &b| v[a].total_cmp(&v[b]))?;
    if i == 0 || i == n {
        return None;
    }
    let x = golden_section_max(&|t: f64| -value(t.exp()), z[i - 1].ln(), z[i + 1].ln());
    Some(x.exp())
}

pub(super) fn analytic_curve(p: &Params, q: Quantity) -> Vec<(f64, f64)> {
    let (lo, hi) = GRID_HZ;
    (0..=600)
        .map(|i| lo * (hi / lo).powf(i as f64 / 600.0))
        .map(|f| (f, q.exact(p, f)))
        .collect()
}

pub(super) fn measured_curve(a: &Analysis, q: Quantity) -> Vec<(f64, f64)> {
    a.estimates(Output::SprungDisplacement)
        .iter()
        .filter_map(|e| q.measured(a, e.frequency_hz).map(|v| (e.frequency_hz, v)))
        .collect()
}

/// The mode a peak belongs to, in words for a table cell that already gives its frequency.
pub(super) fn mode_words(kind: PeakKind) -> &'static str {
    match kind {
        PeakKind::Body => "body bounce",
        PeakKind::WheelHop => "wheel hop",
        PeakKind::BodyAndWheel => "body and wheel together",
        PeakKind::None => "of no oscillating mode",
    }
}

pub(super) fn find_kind(v: &[Located], kind: PeakKind) -> Option<Located> {
    v.iter().find(|x| x.kind == kind).copied()
}

/// The 24-point log grid's frequencies in [lo, hi], the same in every case.
pub(super) fn log_grid_between(lo: f64, hi: f64) -> Vec<f64> {
    let (a, b) = GRID_HZ;
    (0..24)
        .map(|i| three_digits(a * (b / a).powf(i as f64 / 23.0)))
        .filter(|f| *f >= lo && *f <= hi)
        .collect()
}
