//! Ride comfort and road holding: ISO 2631-1 Wk-weighted RMS sprung acceleration with the
//! standard's comfort reactions, RMS dynamic tyre load over static tyre load, RMS suspension
//! working space and peaks, from time series ([`MetricsAccumulator`]) and analytically from
//! the transfer functions and a road spectrum ([`analytic_metrics`]).
//!
//! **Wk** is the standard's realisable filter (ISO 2631-1:1997 Annex A, vertical whole-body
//! vibration, seated), the product of
//! - band limiting: 2nd-order Butterworth high pass at f1 = 0.4 Hz and low pass at f2 = 100 Hz,
//! - the acceleration-velocity transition (1 + s/w3) / (1 + s/(Q4 w4) + s^2/w4^2), f3 = f4 =
//!   12.5 Hz, Q4 = 0.63,
//! - the upward step (1 + s/(Q5 w5) + s^2/w5^2) / (1 + s/(Q6 w6) + s^2/w6^2) (w5/w6)^2,
//!   f5 = 2.37 Hz, Q5 = 0.91, f6 = 3.35 Hz, Q6 = 0.91,
//!
//! checked against the standard's tabulated factors (0.482 at 1 Hz, 1.054 at 6.3 Hz, ...) in a
//! test. [`wk_response`] is the analog filter; [`WkFilter`] its discrete form for time series
//! (each second-order section by the bilinear transform, pre-warped at its own corner
//! frequency; within 1 % of the analog gain up to 50 Hz at 1 kHz sampling, checked in a test,
//! and 1.4 % at 80 Hz).
//!
//! **Road spectra** ([`RoadSpectrum`]) are sets of lines (frequency, mean-square road
//! displacement): an ISO 8608 class at a speed, integrated bin by bin over the band that
//! [`crate::road::Iso8608`] realises (each bin carrying the class's exact power), or the
//! paper's sines (each line one sine run, averaged). Any output's mean square is then the sum
//! over the lines of |H(f)|^2 times the line's power.
//!
//! Units: SI; the dynamic tyre load is Kw (y1 - r) [N] (the model has no gravity) and is
//! reported over the static load (m1 + m2) g; the working space is y2 - y1 [m]. Everything
//! here is pure and deterministic.

use std::f64::consts::PI;

use num_complex::Complex64;

use crate::model::{characteristic_polynomial, Outputs, Params};
use crate::road::{
    RoughnessClass, ISO8608_MAX_SPATIAL_FREQUENCY_CYCLES_PER_M,
    ISO8608_MIN_SPATIAL_FREQUENCY_CYCLES_PER_M,
};

/// ISO 2631-1 Wk band-limiting high-pass corner f1 [Hz].
pub const WK_F1_HZ: f64 = 0.4;
/// Wk band-limiting low-pass corner f2 [Hz].
pub const WK_F2_HZ: f64 = 100.0;
/// Wk acceleration-velocity transition f3 [Hz].
pub const WK_F3_HZ: f64 = 12.5;
/// Wk acceleration-velocity transition f4 [Hz].
pub const WK_F4_HZ: f64 = 12.5;
/// Wk transition quality factor Q4.
pub const WK_Q4: f64 = 0.63;
/// Wk upward-step f5 [Hz].
pub const WK_F5_HZ: f64 = 2.37;
/// Wk upward-step Q5.
pub const WK_Q5: f64 = 0.91;
/// Wk upward-step f6 [Hz].
pub const WK_F6_HZ: f64 = 3.35;
/// Wk upward-step Q6.
pub const WK_Q6: f64 = 0.91;
/// Butterworth quality factor of the band-limiting filters, 1/sqrt(2).
const Q_BUTTERWORTH: f64 = std::f64::consts::FRAC_1_SQRT_2;

/// What can go wrong building a road spectrum or a metrics accumulator.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ComfortError {
    /// A value broke its rule.
    #[error("{quantity} = {value} is invalid: it {rule}")]
    InvalidValue {
        /// Which value.
        quantity: ComfortQuantity,
        /// The rejected value.
        value: f64,
        /// The rule it broke.
        rule: &'static str,
    },
    /// No sine frequency was given.
    #[error("the list of road frequencies is empty")]
    NoFrequencies,
    /// The run was too short to measure anything after the settle time.
    #[error("no samples after the settle time of {settle_s} s: the run must be longer")]
    NoSamples {
        /// The settle time [s].
        settle_s: f64,
    },
}

/// A value a comfort or road-spectrum error names: each front end says it in its own words
/// ([`ComfortQuantity::name`], also its `Display`, is the library's).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ComfortQuantity {
    /// The sample step [s].
    Dt,
    /// The time before samples count [s].
    Settle,
    /// The vehicle speed over the road [m/s].
    VehicleSpeed,
    /// The lowest spatial frequency of the road spectrum [cycles/m].
    MinSpatialFrequency,
    /// The highest spatial frequency of the road spectrum [cycles/m].
    MaxSpatialFrequency,
    /// A sine road's amplitude [m].
    Amplitude,
    /// A sine road's frequency [Hz].
    Frequency,
}

impl ComfortQuantity {
    /// The library's name.
    pub fn name(self) -> &'static str {
        match self {
            ComfortQuantity::Dt => "dt",
            ComfortQuantity::Settle => "settle",
            ComfortQuantity::VehicleSpeed => "vehicle_speed",
            ComfortQuantity::MinSpatialFrequency => "min_spatial_frequency",
            ComfortQuantity::MaxSpatialFrequency => "max_spatial_frequency",
            ComfortQuantity::Amplitude => "amplitude",
            ComfortQuantity::Frequency => "frequency",
        }
    }
}

impl std::fmt::Display for ComfortQuantity {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

fn positive(quantity: ComfortQuantity, value: f64) -> Result<f64, ComfortError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(ComfortError::InvalidValue {
            quantity,
            value,
            rule: "must be finite and greater than 0",
        })
    }
}

/// An analog second-order section (b2 s^2 + b1 s + b0) / (a2 s^2 + a1 s + a0) and the
/// frequency [Hz] to pre-warp it at when discretised.
#[derive(Debug, Clone, Copy)]
struct AnalogSection {
    b: [f64; 3],
    a: [f64; 3],
    warp_hz: f64,
}

impl AnalogSection {
    fn at(&self, s: Complex64) -> Complex64 {
        (s * s * self.b[2] + s * self.b[1] + self.b[0])
            / (s * s * self.a[2] + s * self.a[1] + self.a[0])
    }
}

/// The four sections of Wk (band limiting high and low pass, transition, upward step).
fn wk_sections() -> [AnalogSection; 4] {
    let w = |f: f64| 2.0 * PI * f;
    let (w1, w2, w3, w4, w5, w6) = (
        w(WK_F1_HZ),
        w(WK_F2_HZ),
        w(WK_F3_HZ),
        w(WK_F4_HZ),
        w(WK_F5_HZ),
        w(WK_F6_HZ),
    );
    [
        // s^2 / (s^2 + w1 s / Q + w1^2)
        AnalogSection {
            b: [0.0, 0.0, 1.0],
            a: [w1 * w1, w1 / Q_BUTTERWORTH, 1.0],
            warp_hz: WK_F1_HZ,
        },
        // w2^2 / (s^2 + w2 s / Q + w2^2)
        AnalogSection {
            b: [w2 * w2, 0.0, 0.0],
            a: [w2 * w2, w2 / Q_BUTTERWORTH, 1.0],
            warp_hz: WK_F2_HZ,
        },
        // (1 + s / w3) / (1 + s / (Q4 w4) + s^2 / w4^2)
        AnalogSection {
            b: [1.0, 1.0 / w3, 0.0],
            a: [1.0, 1.0 / (WK_Q4 * w4), 1.0 / (w4 * w4)],
            warp_hz: WK_F4_HZ,
        },
        // (s^2 + w5 s / Q5 + w5^2) / (s^2 + w6 s / Q6 + w6^2)
        AnalogSection {
            b: [w5 * w5, w5 / WK_Q5, 1.0],
            a: [w6 * w6, w6 / WK_Q6, 1.0],
            warp_hz: WK_F6_HZ,
        },
    ]
}

/// The analog ISO 2631-1 Wk weighting at `frequency_hz` (complex; its norm is the weighting
/// factor of the standard's tables).
pub fn wk_response(frequency_hz: f64) -> Complex64 {
    let s = Complex64::new(0.0, 2.0 * PI * frequency_hz);
    wk_sections().iter().map(|sec| sec.at(s)).product()
}

/// |Wk|^2 at `frequency_hz`.
pub fn wk_gain_squared(frequency_hz: f64) -> f64 {
    wk_response(frequency_hz).norm_sqr()
}

/// One discrete biquad, direct form II transposed.
#[derive(Debug, Clone, Copy)]
struct Biquad {
    b: [f64; 3],
    a: [f64; 2],
    z: [f64; 2],
}

impl Biquad {
    fn bilinear(sec: &AnalogSection, dt_s: f64) -> Self {
        let wc = 2.0 * PI * sec.warp_hz;
        let k = wc / (0.5 * wc * dt_s).tan();
        let k2 = k * k;
        let [b0, b1, b2] = sec.b;
        let [a0, a1, a2] = sec.a;
        let nb = [
            b2 * k2 + b1 * k + b0,
            2.0 * (b0 - b2 * k2),
            b2 * k2 - b1 * k + b0,
        ];
        let na = [
            a2 * k2 + a1 * k + a0,
            2.0 * (a0 - a2 * k2),
            a2 * k2 - a1 * k + a0,
        ];
        Self {
            b: [nb[0] / na[0], nb[1] / na[0], nb[2] / na[0]],
            a: [na[1] / na[0], na[2] / na[0]],
            z: [0.0; 2],
        }
    }

    #[inline]
    fn process(&mut self, x: f64) -> f64 {
        let y = self.b[0] * x + self.z[0];
        self.z[0] = self.b[1] * x - self.a[0] * y + self.z[1];
        self.z[1] = self.b[2] * x - self.a[1] * y;
        y
    }

    fn response(&self, frequency_hz: f64, dt_s: f64) -> Complex64 {
        let z1 = Complex64::from_polar(1.0, -2.0 * PI * frequency_hz * dt_s);
        let z2 = z1 * z1;
        (self.b[0] + z1 * self.b[1] + z2 * self.b[2]) / (1.0 + z1 * self.a[0] + z2 * self.a[1])
    }
}

/// The Wk weighting as a discrete filter for samples `dt_s` apart: four biquads, starting at
/// rest. Filtering never allocates.
#[derive(Debug, Clone)]
pub struct WkFilter {
    sections: [Biquad; 4],
    dt_s: f64,
}

impl WkFilter {
    /// A filter for the sample step `dt_s` [s]; the step must be below 1 / (2 f2) = 5 ms so the
    /// 100 Hz band limit lies below the Nyquist frequency.
    pub fn new(dt_s: f64) -> Result<Self, ComfortError> {
        let dt_s = positive(ComfortQuantity::Dt, dt_s)?;
        if dt_s >= 0.5 / WK_F2_HZ {
            return Err(ComfortError::InvalidValue {
                quantity: ComfortQuantity::Dt,
                value: dt_s,
                rule: "must be below 0.005 s, so that the Wk filter's 100 Hz band limit is below the Nyquist frequency",
            });
        }
        let sections = wk_sections().map(|s| Biquad::bilinear(&s, dt_s));
        Ok(Self { sections, dt_s })
    }

    /// Filters one sample.
    #[inline]
    pub fn process(&mut self, x: f64) -> f64 {
        self.sections.iter_mut().fold(x, |v, s| s.process(v))
    }

    /// The discrete filter's response at `frequency_hz`.
    pub fn response(&self, frequency_hz: f64) -> Complex64 {
        self.sections
            .iter()
            .map(|s| s.response(frequency_hz, self.dt_s))
            .product()
    }
}

/// A comfort reaction of ISO 2631-1:1997 Annex C (public transport), by the overall Wk-weighted
/// RMS acceleration. The standard's ranges overlap; [`ComfortReaction::of`] gives all that
/// apply.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ComfortReaction {
    /// Less than 0.315 m/s^2.
    NotUncomfortable,
    /// 0.315 to 0.63 m/s^2.
    ALittleUncomfortable,
    /// 0.5 to 1 m/s^2.
    FairlyUncomfortable,
    /// 0.8 to 1.6 m/s^2.
    Uncomfortable,
    /// 1.25 to 2.5 m/s^2.
    VeryUncomfortable,
    /// Greater than 2 m/s^2.
    ExtremelyUncomfortable,
}

impl ComfortReaction {
    /// Every reaction with its range [m/s^2] (lower inclusive, upper exclusive).
    pub const RANGES: [(ComfortReaction, f64, f64); 6] = [
        (ComfortReaction::NotUncomfortable, 0.0, 0.315),
        (ComfortReaction::ALittleUncomfortable, 0.315, 0.63),
        (ComfortReaction::FairlyUncomfortable, 0.5, 1.0),
        (ComfortReaction::Uncomfortable, 0.8, 1.6),
        (ComfortReaction::VeryUncomfortable, 1.25, 2.5),
        (ComfortReaction::ExtremelyUncomfortable, 2.0, f64::INFINITY),
    ];

    /// The standard's words.
    pub fn label(self) -> &'static str {
        match self {
            ComfortReaction::NotUncomfortable => "not uncomfortable",
            ComfortReaction::ALittleUncomfortable => "a little uncomfortable",
            ComfortReaction::FairlyUncomfortable => "fairly uncomfortable",
            ComfortReaction::Uncomfortable => "uncomfortable",
            ComfortReaction::VeryUncomfortable => "very uncomfortable",
            ComfortReaction::ExtremelyUncomfortable => "extremely uncomfortable",
        }
    }

    /// The reactions whose range holds `wk_rms_m_per_s2` (one or two, as the ranges overlap).
    pub fn of(wk_rms_m_per_s2: f64) -> Vec<ComfortReaction> {
        Self::RANGES
            .iter()
            .filter(|(_, lo, hi)| wk_rms_m_per_s2 >= *lo && wk_rms_m_per_s2 < *hi)
            .map(|(r, _, _)| *r)
            .collect()
    }
}

/// The comfort rating as one phrase, e.g. "a little uncomfortable / fairly uncomfortable" where
/// the standard's ranges overlap.
pub fn comfort_rating(wk_rms_m_per_s2: f64) -> String {
    let labels: Vec<&str> = ComfortReaction::of(wk_rms_m_per_s2)
        .iter()
        .map(|r| r.label())
        .collect();
    if labels.is_empty() {
        "undefined".to_string()
    } else {
        labels.join(" / ")
    }
}

/// Ride comfort and road holding figures of one run or one analytic evaluation (serialised
/// with these names in `--json` documents).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Metrics {
    /// ISO 2631-1 Wk-weighted RMS sprung acceleration [m/s^2] (the comfort figure).
    pub wk_rms_sprung_acceleration_m_per_s2: f64,
    /// Unweighted RMS sprung acceleration [m/s^2].
    pub rms_sprung_acceleration_m_per_s2: f64,
    /// RMS dynamic tyre load Kw (y1 - r) over the static tyre load (m1 + m2) g (road holding).
    pub rms_dynamic_tire_load_ratio: f64,
    /// RMS suspension working space y2 - y1 [m] (rattle space).
    pub rms_working_space_m: f64,
    /// Peak |y2''| [m/s^2]; for random roads only from time series.
    pub peak_sprung_acceleration_m_per_s2: Option<f64>,
    /// Peak |Kw (y1 - r)| over the static load; for random roads only from time series.
    pub peak_dynamic_tire_load_ratio: Option<f64>,
    /// Peak |y2 - y1| [m]; for random roads only from time series.
    pub peak_working_space_m: Option<f64>,
}

impl Metrics {
    /// The ISO 2631-1 comfort rating of the weighted RMS acceleration.
    pub fn comfort_rating(&self) -> String {
        comfort_rating(self.wk_rms_sprung_acceleration_m_per_s2)
    }
}

/// One line of a road spectrum.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpectralLine {
    /// Temporal frequency [Hz].
    pub frequency_hz: f64,
    /// Mean-square road displacement the line carries [m^2].
    pub power_m2: f64,
    /// |Wk(f)|^2, cached.
    wk_gain_squared: f64,
}

/// What the spectrum describes, for peaks and reports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SpectrumKind {
    /// An ISO 8608 road: a continuous PSD, integrated bin by bin.
    Iso8608 {
        /// The class.
        class: RoughnessClass,
        /// The vehicle speed [m/s].
        vehicle_speed_m_per_s: f64,
    },
    /// Sine roads of one amplitude, each run separately; the metrics are their averages (mean
    /// squares averaged, peaks the largest).
    Sines {
        /// The amplitude [m].
        amplitude_m: f64,
    },
}

/// A road as a set of spectral lines (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct RoadSpectrum {
    kind: SpectrumKind,
    lines: Vec<SpectralLine>,
}

/// Bins per octave of [`RoadSpectrum::iso8608`]'s integration (512 lines over the 8 octaves).
pub const SPECTRUM_BINS_PER_OCTAVE: usize = 64;

impl RoadSpectrum {
    /// An ISO 8608 class at `vehicle_speed_m_per_s` [m/s] over the band that
    /// [`crate::road::Iso8608`] realises (0.011 .. 2.816 cycles/m), in
    /// [`SPECTRUM_BINS_PER_OCTAVE`] log-spaced bins, each bin's exact power at its geometric
    /// centre.
    pub fn iso8608(
        class: RoughnessClass,
        vehicle_speed_m_per_s: f64,
    ) -> Result<Self, ComfortError> {
        Self::iso8608_band(
            class,
            vehicle_speed_m_per_s,
            ISO8608_MIN_SPATIAL_FREQUENCY_CYCLES_PER_M,
            ISO8608_MAX_SPATIAL_FREQUENCY_CYCLES_PER_M,
            SPECTRUM_BINS_PER_OCTAVE,
        )
    }

    /// An ISO 8608 class over the spatial band `lo..hi` [cycles/m] in `bins_per_octave` bins.
    pub fn iso8608_band(
        class: RoughnessClass,
        vehicle_speed_m_per_s: f64,
        lo_cycles_per_m: f64,
        hi_cycles_per_m: f64,
        bins_per_octave: usize,
    ) -> Result<Self, ComfortError> {
        let v = positive(ComfortQuantity::VehicleSpeed, vehicle_speed_m_per_s)?;
        let lo = positive(ComfortQuantity::MinSpatialFrequency, lo_cycles_per_m)?;
        let hi = positive(ComfortQuantity::MaxSpatialFrequency, hi_cycles_per_m)?;
        if hi <= lo {
            return Err(ComfortError::InvalidValue {
                quantity: ComfortQuantity::MaxSpatialFrequency,
                value: hi,
                rule: "must be above the lower band edge",
            });
        }
        let bins = (((hi / lo).log2() * bins_per_octave.max(1) as f64).ceil() as usize).max(1);
        let ratio = (hi / lo).powf(1.0 / bins as f64);
        let lines = (0..bins)
            .map(|k| {
                let a = lo * ratio.powi(k as i32);
                let b = if k + 1 == bins {
                    hi
                } else {
                    lo * ratio.powi(k as i32 + 1)
                };
                SpectralLine::new((a * b).sqrt() * v, class.band_power_m2(a, b))
            })
            .collect();
        Ok(Self {
            kind: SpectrumKind::Iso8608 {
                class,
                vehicle_speed_m_per_s: v,
            },
            lines,
        })
    }

    /// The paper's roads: sines of `amplitude_m` [m] at each of `frequencies_hz` [Hz], each run
    /// separately; the mean squares are averaged over the runs.
    pub fn sines(amplitude_m: f64, frequencies_hz: &[f64]) -> Result<Self, ComfortError> {
        let a = positive(ComfortQuantity::Amplitude, amplitude_m)?;
        if frequencies_hz.is_empty() {
            return Err(ComfortError::NoFrequencies);
        }
        let n = frequencies_hz.len() as f64;
        let lines = frequencies_hz
            .iter()
            .map(|&f| {
                Ok(SpectralLine::new(
                    positive(ComfortQuantity::Frequency, f)?,
                    0.5 * a * a / n,
                ))
            })
            .collect::<Result<_, ComfortError>>()?;
        Ok(Self {
            kind: SpectrumKind::Sines { amplitude_m: a },
            lines,
        })
    }

    /// What the spectrum describes.
    pub fn kind(&self) -> SpectrumKind {
        self.kind
    }

    /// The lines.
    pub fn lines(&self) -> &[SpectralLine] {
        &self.lines
    }

    /// The road's mean square [m^2].
    pub fn mean_square_m2(&self) -> f64 {
        self.lines.iter().map(|l| l.power_m2).sum()
    }
}

impl SpectralLine {
    fn new(frequency_hz: f64, power_m2: f64) -> Self {
        Self {
            frequency_hz,
            power_m2,
            wk_gain_squared: wk_gain_squared(frequency_hz),
        }
    }
}

/// The metrics of a passive suspension from its transfer functions and a road spectrum: mean
/// squares are sums of |H(f)|^2 times each line's power. For sine roads the peaks are the
/// largest steady-state amplitudes (A |H|); for random roads they are `None`.
pub fn analytic_metrics(params: &Params, spectrum: &RoadSpectrum) -> Metrics {
    let m2 = params.sprung_mass_kg();
    let ks = params.suspension_stiffness_n_per_m();
    let c = params.suspension_damping_n_s_per_m();
    let kw = params.tire_stiffness_n_per_m();
    let static_n = params.static_tire_load_n();
    let (mut acc_wk, mut acc, mut tire, mut travel) = (0.0, 0.0, 0.0, 0.0);
    let (mut peak_acc, mut peak_tire, mut peak_travel) = (0.0f64, 0.0f64, 0.0f64);
    for line in &spectrum.lines {
        let s = Complex64::new(0.0, 2.0 * PI * line.frequency_hz);
        let s2 = s * s;
        let d = characteristic_polynomial(params, s);
        let inv_d2 = 1.0 / d.norm_sqr();
        // y2'' / r = s^2 Kw (C s + Ks) / D; (y2 - y1) / r = -Kw m2 s^2 / D;
        // (y1 - r) / r = (Kw (m2 s^2 + C s + Ks) - D) / D.
        let acc_g2 = (s2 * kw * (s * c + ks)).norm_sqr() * inv_d2;
        let travel_g2 = (kw * m2) * (kw * m2) * s2.norm_sqr() * inv_d2;
        let tire_g2 =
            (kw * (s2 * m2 + s * c + ks) - d).norm_sqr() * inv_d2 * (kw / static_n).powi(2);
        acc += acc_g2 * line.power_m2;
        acc_wk += acc_g2 * line.wk_gain_squared * line.power_m2;
        travel += travel_g2 * line.power_m2;
        tire += tire_g2 * line.power_m2;
        peak_acc = peak_acc.max(acc_g2);
        peak_travel = peak_travel.max(travel_g2);
        peak_tire = peak_tire.max(tire_g2);
    }
    let peaks = match spectrum.kind {
        SpectrumKind::Sines { amplitude_m } => Some([
            peak_acc.sqrt() * amplitude_m,
            peak_tire.sqrt() * amplitude_m,
            peak_travel.sqrt() * amplitude_m,
        ]),
        SpectrumKind::Iso8608 { .. } => None,
    };
    Metrics {
        wk_rms_sprung_acceleration_m_per_s2: acc_wk.sqrt(),
        rms_sprung_acceleration_m_per_s2: acc.sqrt(),
        rms_dynamic_tire_load_ratio: tire.sqrt(),
        rms_working_space_m: travel.sqrt(),
        peak_sprung_acceleration_m_per_s2: peaks.map(|p| p[0]),
        peak_dynamic_tire_load_ratio: peaks.map(|p| p[1]),
        peak_working_space_m: peaks.map(|p| p[2]),
    }
}

/// Metrics from a time series, sample by sample: the sprung acceleration goes through
/// [`WkFilter`] from the first sample on (so the filter settles with the run); samples before
/// the settle time are filtered but not counted. Never allocates.
#[derive(Debug, Clone)]
pub struct MetricsAccumulator {
    filter: WkFilter,
    tire_stiffness_n_per_m: f64,
    static_tire_load_n: f64,
    settle_s: f64,
    count: u64,
    sum_wk2: f64,
    sum_acc2: f64,
    sum_tire2: f64,
    sum_travel2: f64,
    peak_acc: f64,
    peak_tire: f64,
    peak_travel: f64,
}

impl MetricsAccumulator {
    /// An accumulator for samples `dt_s` apart of a car with `params` (for Kw and the static
    /// load), counting samples from `settle_s` [s] on.
    pub fn new(params: &Params, dt_s: f64, settle_s: f64) -> Result<Self, ComfortError> {
        if !(settle_s.is_finite() && settle_s >= 0.0) {
            return Err(ComfortError::InvalidValue {
                quantity: ComfortQuantity::Settle,
                value: settle_s,
                rule: "must be finite and at least 0",
            });
        }
        Ok(Self {
            filter: WkFilter::new(dt_s)?,
            tire_stiffness_n_per_m: params.tire_stiffness_n_per_m(),
            static_tire_load_n: params.static_tire_load_n(),
            settle_s,
            count: 0,
            sum_wk2: 0.0,
            sum_acc2: 0.0,
            sum_tire2: 0.0,
            sum_travel2: 0.0,
            peak_acc: 0.0,
            peak_tire: 0.0,
            peak_travel: 0.0,
        })
    }

    /// Adds the sample at time `t_s` [s].
    #[inline]
    pub fn add(&mut self, t_s: f64, out: &Outputs) {
        let a = out.sprung_acceleration_m_per_s2;
        let aw = self.filter.process(a);
        if t_s < self.settle_s {
            return;
        }
        let tire = self.tire_stiffness_n_per_m * out.tire_deflection_m / self.static_tire_load_n;
        let travel = out.suspension_travel_m;
        self.count += 1;
        self.sum_wk2 += aw * aw;
        self.sum_acc2 += a * a;
        self.sum_tire2 += tire * tire;
        self.sum_travel2 += travel * travel;
        self.peak_acc = self.peak_acc.max(a.abs());
        self.peak_tire = self.peak_tire.max(tire.abs());
        self.peak_travel = self.peak_travel.max(travel.abs());
    }

    /// The metrics of the samples counted so far.
    pub fn finish(&self) -> Result<Metrics, ComfortError> {
        if self.count == 0 {
            return Err(ComfortError::NoSamples {
                settle_s: self.settle_s,
            });
        }
        let n = self.count as f64;
        Ok(Metrics {
            wk_rms_sprung_acceleration_m_per_s2: (self.sum_wk2 / n).sqrt(),
            rms_sprung_acceleration_m_per_s2: (self.sum_acc2 / n).sqrt(),
            rms_dynamic_tire_load_ratio: (self.sum_tire2 / n).sqrt(),
            rms_working_space_m: (self.sum_travel2 / n).sqrt(),
            peak_sprung_acceleration_m_per_s2: Some(self.peak_acc),
            peak_dynamic_tire_load_ratio: Some(self.peak_tire),
            peak_working_space_m: Some(self.peak_travel),
        })
    }
}

/// Metrics of a recorded or simulated series: `samples` are (time [s], outputs), `dt_s` apart.
pub fn metrics_from_samples(
    params: &Params,
    dt_s: f64,
    settle_s: f64,
    samples: impl IntoIterator<Item = (f64, Outputs)>,
) -> Result<Metrics, ComfortError> {
    let mut acc = MetricsAccumulator::new(params, dt_s, settle_s)?;
    for (t_s, out) in samples {
        acc.add(t_s, &out);
    }
    acc.finish()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Integrator, Model};
    use crate::road::{self, Iso8608, Road};

    /// ISO 2631-1:1997 Table 3, Wk weighting factors (x 1000), 0.5 .. 80 Hz (third octaves).
    const WK_TABLE: [(f64, f64); 23] = [
        (0.5, 418.0),
        (0.63, 459.0),
        (0.8, 477.0),
        (1.0, 482.0),
        (1.25, 484.0),
        (1.6, 494.0),
        (2.0, 531.0),
        (2.5, 631.0),
        (3.15, 804.0),
        (4.0, 967.0),
        (5.0, 1039.0),
        (6.3, 1054.0),
        (8.0, 1036.0),
        (10.0, 988.0),
        (12.5, 902.0),
        (16.0, 768.0),
        (20.0, 636.0),
        (25.0, 513.0),
        (31.5, 405.0),
        (40.0, 314.0),
        (50.0, 246.0),
        (63.0, 186.0),
        (80.0, 132.0),
    ];

    #[test]
    fn wk_matches_the_standards_table() {
        // The table is given at the nominal third-octave frequencies and rounded to 3 digits;
        // the filter with the nominal constants lands within 2 % of it everywhere.
        for (f, w) in WK_TABLE {
            let got = wk_response(f).norm() * 1000.0;
            assert!(
                (got / w - 1.0).abs() < 0.02,
                "Wk({f} Hz) = {got:.1}, table {w}"
            );
        }
    }

    #[test]
    fn discrete_wk_follows_the_analog_filter() {
        for dt_s in [1e-3, 2e-3] {
            let filter = WkFilter::new(dt_s).unwrap();
            for (f, _) in WK_TABLE.iter().filter(|(f, _)| *f <= 0.05 / dt_s) {
                let analog = wk_response(*f).norm();
                let discrete = filter.response(*f).norm();
                assert!(
                    (discrete / analog - 1.0).abs() < 0.01,
                    "dt {dt_s}: {f} Hz {discrete} vs {analog}"
                );
            }
        }
        // A sine through the time-domain filter comes out with the filter's gain.
        let dt_s = 1e-3;
        let mut filter = WkFilter::new(dt_s).unwrap();
        let f = 6.3;
        let (mut sum, mut n) = (0.0, 0);
        for k in 0..200_000 {
            let y = filter.process((2.0 * PI * f * k as f64 * dt_s).sin());
            if k >= 100_000 {
                sum += y * y;
                n += 1;
            }
        }
        let rms = (sum / n as f64).sqrt();
        let expected = filter.response(f).norm() / 2f64.sqrt();
        assert!((rms / expected - 1.0).abs() < 1e-3, "{rms} vs {expected}");
        assert!(WkFilter::new(0.005).is_err() && WkFilter::new(0.0).is_err());
    }

    #[test]
    fn comfort_reactions_follow_annex_c() {
        assert_eq!(comfort_rating(0.2), "not uncomfortable");
        assert_eq!(comfort_rating(0.4), "a little uncomfortable");
        assert_eq!(
            comfort_rating(0.55),
            "a little uncomfortable / fairly uncomfortable"
        );
        assert_eq!(comfort_rating(0.9), "fairly uncomfortable / uncomfortable");
        assert_eq!(comfort_rating(3.0), "extremely uncomfortable");
    }

    #[test]
    fn iso_spectrum_carries_the_class_power() {
        let s = RoadSpectrum::iso8608(RoughnessClass::C, 20.0).unwrap();
        let expected = RoughnessClass::C.band_power_m2(
            ISO8608_MIN_SPATIAL_FREQUENCY_CYCLES_PER_M,
            ISO8608_MAX_SPATIAL_FREQUENCY_CYCLES_PER_M,
        );
        assert!((s.mean_square_m2() / expected - 1.0).abs() < 1e-9);
        assert_eq!(s.lines().len(), 8 * SPECTRUM_BINS_PER_OCTAVE);
        let road = Iso8608::new(RoughnessClass::C, 20.0, 1).unwrap();
        assert!((road.rms_m().powi(2) / s.mean_square_m2() - 1.0).abs() < 1e-9);
        assert!(RoadSpectrum::iso8608(RoughnessClass::C, 0.0).is_err());
        assert!(RoadSpectrum::iso8608(RoughnessClass::C, -3.0).is_err());
        assert_eq!(
            RoadSpectrum::sines(0.02, &[]),
            Err(ComfortError::NoFrequencies)
        );
    }

    #[test]
    fn analytic_sine_metrics_are_the_gains() {
        let p = Params::paper_base_case();
        let s = RoadSpectrum::sines(0.02, &[1.0]).unwrap();
        let m = analytic_metrics(&p, &s);
        let acc =
            crate::model::frequency_response(&p, crate::model::Output::SprungAcceleration, 1.0)
                .norm()
                * 0.02;
        assert!((m.rms_sprung_acceleration_m_per_s2 - acc / 2f64.sqrt()).abs() < 1e-12);
        assert!((m.peak_sprung_acceleration_m_per_s2.unwrap() - acc).abs() < 1e-12);
        assert!(
            (m.wk_rms_sprung_acceleration_m_per_s2 / m.rms_sprung_acceleration_m_per_s2
                - wk_response(1.0).norm())
            .abs()
                < 1e-12
        );
    }

    /// Simulates `params` over an ISO 8608 road and returns the simulated and analytic metrics.
    fn simulated_and_analytic(
        params: &Params,
        class: RoughnessClass,
        v: f64,
        seed: u64,
        duration_s: f64,
    ) -> (Metrics, Metrics) {
        let dt_s = 2e-3;
        let road = Iso8608::new(class, v, seed).unwrap();
        let mut model = Model::new(*params, dt_s, Integrator::Exact).unwrap();
        let mut acc = MetricsAccumulator::new(params, dt_s, 20.0).unwrap();
        let steps = (duration_s / dt_s) as u64;
        for k in 0..steps {
            let out = model.step(road::span(&road, k, dt_s));
            acc.add((k + 1) as f64 * dt_s, &out);
        }
        let _ = road.displacement_m(0.0);
        (
            acc.finish().unwrap(),
            analytic_metrics(params, &RoadSpectrum::iso8608(class, v).unwrap()),
        )
    }

    /// Requirement: analytic and simulated metrics agree within a few percent on long runs.
    /// 600 s of class C at 20 m/s and of class D at 10 m/s, for the paper's base case and its
    /// recommendation (40 % damping): every RMS figure within 2 % (measured: under 0.5 %).
    #[test]
    fn simulated_metrics_agree_with_the_analytic_ones() {
        let base = Params::paper_base_case();
        let recommended = Params::from_design(290.0, 59.0, 190_000.0, 1.0, 0.4).unwrap();
        for (params, class, v, seed) in [
            (base, RoughnessClass::C, 20.0, 3),
            (recommended, RoughnessClass::D, 10.0, 11),
        ] {
            let (sim, theory) = simulated_and_analytic(&params, class, v, seed, 600.0);
            for (name, s, t) in [
                (
                    "wk_rms_acceleration",
                    sim.wk_rms_sprung_acceleration_m_per_s2,
                    theory.wk_rms_sprung_acceleration_m_per_s2,
                ),
                (
                    "rms_acceleration",
                    sim.rms_sprung_acceleration_m_per_s2,
                    theory.rms_sprung_acceleration_m_per_s2,
                ),
                (
                    "rms_tire_load",
                    sim.rms_dynamic_tire_load_ratio,
                    theory.rms_dynamic_tire_load_ratio,
                ),
                (
                    "rms_working_space",
                    sim.rms_working_space_m,
                    theory.rms_working_space_m,
                ),
            ] {
                let error = s / t - 1.0;
                eprintln!(
                    "class {} {v} m/s {name}: simulated {s:.6} analytic {t:.6} ({:+.2} %)",
                    class.letter(),
                    error * 100.0
                );
                assert!(error.abs() < 0.02, "{name}: simulated {s} vs analytic {t}");
            }
            // Peaks of a Gaussian-like series sit at 3 to 5 standard deviations.
            let ratio = sim.peak_working_space_m.unwrap() / sim.rms_working_space_m;
            assert!(ratio > 2.5 && ratio < 6.0, "peak/rms {ratio}");
        }
    }
}
