//! Gain and phase of every output relative to the road, estimated from recorded states, with the
//! analytic value and the error beside each estimate.
//!
//! Two estimators, chosen from the data (the recording's metadata is only a hint):
//! - **stepped sine** ([`Method::SteppedSine`]): the road is cut into segments of constant
//!   frequency (from its upward zero crossings, or the batch run's own segment list), the
//!   transient is left to die out (the slowest mode decayed by [`SETTLE_RESIDUAL`], from the
//!   recorded parameters; failing that, until whole-cycle fits stop changing) and a sine is
//!   fitted over the whole cycles that remain;
//! - **H1** ([`Method::H1`]) for broadband roads (chirp, random road): H1 = G_ry / G_rr from
//!   averaged cross and auto spectra (Welch: Hann window, 50 % overlap, mean removed), with the
//!   coherence |G_ry|^2 / (G_rr G_yy).
//!
//! Nothing is silently wrong: a gap in `step` or a parameter change splits the run
//! ([`Analysis::notes`]); whatever cannot be analysed (a zero road, a segment too short for one
//! settled cycle, no steady sine) is listed in [`Analysis::excluded`] with the reason.
//!
//! Works on sample columns ([`StateSeries`]), not files; [`load`] gathers them from a
//! [`Recording`].
//!
//! ```
//! use quarter_car::analysis::gain::{analyze, Input, Options};
//! use quarter_car::model::Params;
//! use quarter_car::record::StateSeries;
//! let p = Params::paper_base_case();
//! let mut s = StateSeries::default();
//! // ... fill `s` from a run (see the tests) ...
//! let input = Input { series: s, params: vec![(0, p)], hints: Default::default(), notes: vec![] };
//! assert!(analyze(&input, &Options::default()).is_err()); // no samples: an error, never a gain
//! ```

mod from_recording;
mod h1;
mod stepped_sine;

pub use from_recording::load;
use h1::*;
use stepped_sine::*;

use std::collections::BTreeMap;
use std::f64::consts::PI;

use num_complex::Complex64;
use serde_json::Value;

use super::{wrap_deg, SineFitAccumulator};
use crate::model::{frequency_response, Modes, Output, Params};
use crate::record::metadata::{RoadReport, RunMetadata};
use crate::record::{Recording, StateSeries};

/// How far the slowest mode must have decayed (relative to its start) before a stepped-sine
/// segment is fitted: the batch runs' own automatic settle rule.
pub const SETTLE_RESIDUAL: f64 = 1e-8;

/// Largest transient left in a fit window when the settle point is judged from the data (a
/// segment shorter than the model's settle time): 0.01 %. A transient decaying by q per cycle
/// changes successive whole-cycle fits by d when it is d q / (1 - q): so the per-cycle change
/// accepted is this times (1 - q) / q, with q from the slowest mode.
pub const DATA_SETTLE_TOLERANCE: f64 = 1e-4;

/// Relative spread of one segment's periods accepted as one frequency.
pub const PERIOD_TOLERANCE: f64 = 2e-4;

/// Which estimator.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// Sine fits per constant-frequency segment.
    SteppedSine,
    /// H1 from averaged spectra.
    H1,
}

impl Method {
    /// A snake_case name.
    pub fn name(&self) -> &'static str {
        match self {
            Method::SteppedSine => "stepped_sine",
            Method::H1 => "h1",
        }
    }
}

/// One stepped-sine segment as a batch run planned it (metadata `segments`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentHint {
    /// Road frequency [Hz].
    pub frequency_hz: f64,
    /// First step of the segment (the run starts from rest there).
    pub first_step: u64,
    /// First step the run itself fitted over.
    pub fit_first_step: u64,
    /// Last step of the segment.
    pub last_step: u64,
}

/// What the recording's metadata says about its road: used to choose and to check, never
/// trusted over the data.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Hints {
    /// The road source as recorded (`sine`, `stepped_sine`, `sweep`, `chirp`, `iso8608`, ...).
    pub road_source: Option<String>,
    /// Batch segments.
    pub segments: Vec<SegmentHint>,
    /// Frequencies the road was set to [Hz]; a measured frequency within 0.1 % snaps to one.
    pub frequencies_hz: Vec<f64>,
    /// The frequencies a stepped sine or sweep road steps through, in order [Hz], when the
    /// recording lists them: those with no analysed segment are named in a note.
    pub sweep_frequencies_hz: Vec<f64>,
    /// The chirp the road was, if it was one: H1 reports only the band it swept over the
    /// analysed time (outside it the bins hold leakage, coherent but of another frequency).
    pub chirp: Option<crate::road::Chirp>,
    /// The band the road excites [Hz], if known (a random road's).
    pub band_hz: Option<(f64, f64)>,
    /// What simulation control did: resets of the state start new segments.
    pub sim: super::sim_segments::SimCuts,
    /// The step windows the file keeps, when it keeps only some (metadata `recorded_windows`):
    /// the gaps between them are the recorder's, and a segment's settling counts from its
    /// `first_step` in the metadata, not from its first state present.
    pub recorded_windows: Vec<[u64; 2]>,
}

impl Hints {
    /// The method the road source implies, if it names one.
    pub fn method(&self) -> Option<Method> {
        match self.road_source.as_deref()? {
            "sine" | "stepped_sine" | "sweep" => Some(Method::SteppedSine),
            "chirp" | "iso8608" | "random" | "step" | "bump" => Some(Method::H1),
            _ => None,
        }
    }
}

/// Everything the analysis needs: states, the parameter sets in force, hints, and notes made
/// while loading.
#[derive(Debug, Clone, Default)]
pub struct Input {
    /// The states, in recorded order.
    pub series: StateSeries,
    /// (first step it applies to, parameter set), in step order.
    pub params: Vec<(u64, Params)>,
    /// Metadata hints.
    pub hints: Hints,
    /// What loading found worth saying.
    pub notes: Vec<String>,
}

/// Settings of the analysis.
#[derive(Debug, Clone, PartialEq)]
pub struct Options {
    /// Force an estimator (default: from the data and the hints).
    pub method: Option<Method>,
    /// Welch segment length [s] (default: about 32 s at 1 kHz, shorter for short runs; for a
    /// chirp, the largest power of two of samples up to a third of the run).
    pub segment_s: Option<f64>,
    /// Most frequencies reported per H1 spectrum (log-spaced picks of the bins).
    pub max_points: usize,
    /// Lowest frequency reported by H1 [Hz] (default: 0.1 Hz or two bins, the larger).
    pub min_frequency_hz: Option<f64>,
    /// Highest frequency reported by H1 [Hz] (default: 25 Hz or the Nyquist frequency).
    pub max_frequency_hz: Option<f64>,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            method: None,
            segment_s: None,
            max_points: 200,
            min_frequency_hz: None,
            max_frequency_hz: None,
        }
    }
}

/// One estimate of one output at one frequency.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// The output.
    pub output: Output,
    /// Frequency [Hz].
    pub frequency_hz: f64,
    /// Estimated gain (units of [`Output::gain_unit`]).
    pub gain: f64,
    /// Estimated phase relative to the road [deg], in (-180, 180].
    pub phase_deg: f64,
    /// Closed-form gain for the recorded parameters.
    pub analytic_gain: f64,
    /// Closed-form phase [deg].
    pub analytic_phase_deg: f64,
    /// Coherence (H1 only).
    pub coherence: Option<f64>,
}

impl Estimate {
    /// (estimate - analytic) / analytic (the difference where the analytic gain is 0).
    pub fn relative_gain_error(&self) -> f64 {
        let d = self.gain - self.analytic_gain;
        if self.analytic_gain == 0.0 {
            d
        } else {
            d / self.analytic_gain
        }
    }

    /// Phase error [deg], wrapped into (-180, 180].
    pub fn phase_error_deg(&self) -> f64 {
        wrap_deg(self.phase_deg - self.analytic_phase_deg)
    }
}

/// How a segment's settle point was found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SettleBy {
    /// The recorded parameters' slowest mode decayed by [`SETTLE_RESIDUAL`].
    Model,
    /// Whole-cycle fits stopped changing; the largest relative change per cycle left.
    Data {
        /// Largest per-cycle relative change of any output's phasor in the window.
        change_per_cycle: f64,
    },
}

/// One fitted stepped-sine segment.
#[derive(Debug, Clone, PartialEq)]
pub struct SineSegment {
    /// Road frequency [Hz] (measured from the zero crossings; snapped to a recorded one within
    /// 0.1 %).
    pub frequency_hz: f64,
    /// Frequency from the zero crossings alone [Hz].
    pub measured_frequency_hz: f64,
    /// First and last step of the segment.
    pub steps: (u64, u64),
    /// First and last step fitted over.
    pub fit_steps: (u64, u64),
    /// Time from the segment's start to the fit window [s].
    pub settle_s: f64,
    /// Fit window [s].
    pub window_s: f64,
    /// Whole road cycles in the window.
    pub cycles: usize,
    /// How the settle point was found.
    pub settled_by: SettleBy,
    /// Relative difference of the gains fitted over each half of the window (the largest over
    /// the outputs): how steady the window is.
    pub half_window_spread: f64,
    /// The parameters in force.
    pub params: Params,
    /// One estimate per output, in [`Output::ALL`] order.
    pub estimates: [Estimate; 5],
    /// The time the recorded parameters' slowest mode takes to decay by [`SETTLE_RESIDUAL`] [s]
    /// (`None` when undamped).
    pub model_settle_s: Option<f64>,
    /// Set when the segment is too short for the accuracy the model's settle rule gives: why,
    /// and how long a segment would be enough.
    pub warning: Option<String>,
}

impl SineSegment {
    /// How the settle point was decided, in words.
    pub fn settle_rule(&self) -> String {
        match (self.settled_by, self.model_settle_s) {
            (SettleBy::Model, Some(t)) => format!(
                "model: fitted from the first road cycle after the recorded parameters' slowest mode has decayed by {SETTLE_RESIDUAL:e} ({t:.3} s)"
            ),
            (SettleBy::Model, None) => "model".to_string(),
            (SettleBy::Data { change_per_cycle }, _) => format!(
                "data: the segment is shorter than the model's settle time, so fitted from the first cycle after which whole-cycle fits change by at most {change_per_cycle:.2e} per cycle (a transient under {DATA_SETTLE_TOLERANCE:e})"
            ),
        }
    }
}

/// One H1 spectrum over a stretch of constant parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct Spectrum {
    /// First and last step used.
    pub steps: (u64, u64),
    /// Skipped at the start for the transient [s] (0 for a run recorded from rest, whose first
    /// window is centred on its start with the rest before it as zeros).
    pub skipped_s: f64,
    /// Whether the run was recorded from rest.
    pub from_rest: bool,
    /// Welch segment length [s].
    pub segment_s: f64,
    /// Frequency resolution [Hz].
    pub resolution_hz: f64,
    /// Segments averaged.
    pub averages: usize,
    /// Bins left out in the band because they hold less than half the road power of a bin
    /// within three of them (leakage between the lines of a line spectrum).
    pub between_lines: usize,
    /// The band reported [Hz].
    pub band_hz: (f64, f64),
    /// The parameters in force.
    pub params: Params,
    /// Per reported frequency, one estimate per output in [`Output::ALL`] order.
    pub estimates: Vec<[Estimate; 5]>,
}

/// Something left out, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct Exclusion {
    /// First and last step concerned.
    pub steps: (u64, u64),
    /// Why.
    pub reason: String,
}

/// The result of [`analyze`].
#[derive(Debug, Clone, PartialEq)]
pub struct Analysis {
    /// The estimator used.
    pub method: Method,
    /// Why that one.
    pub method_reason: String,
    /// Sample interval [s].
    pub dt_s: f64,
    /// Stepped-sine segments.
    pub segments: Vec<SineSegment>,
    /// H1 spectra.
    pub spectra: Vec<Spectrum>,
    /// What was left out.
    pub excluded: Vec<Exclusion>,
    /// Splits and other remarks.
    pub notes: Vec<String>,
    /// Segments too short for the accuracy of the model's settle rule (each segment's
    /// [`SineSegment::warning`]).
    pub warnings: Vec<String>,
}

impl Analysis {
    /// Every estimate of one output, in frequency order.
    pub fn estimates(&self, output: Output) -> Vec<Estimate> {
        let index = Output::ALL.iter().position(|o| *o == output).unwrap_or(0);
        let mut all: Vec<Estimate> = self
            .segments
            .iter()
            .map(|s| s.estimates[index])
            .chain(
                self.spectra
                    .iter()
                    .flat_map(|s| s.estimates.iter().map(move |e| e[index])),
            )
            .collect();
        all.sort_by(|a, b| a.frequency_hz.total_cmp(&b.frequency_hz));
        all
    }
}

/// Why no analysis could be made at all.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GainError {
    /// Fewer than three states.
    #[error("too few states to analyse: {count} (a gain needs at least one settled road cycle)")]
    TooFewStates {
        /// How many there are.
        count: usize,
    },
    /// No parameters at all, so no analytic values and no settle time.
    #[error("the recording holds no suspension parameters (no SuspensionParams topic and no `parameters` metadata): the analytic values cannot be computed")]
    NoParameters,
    /// [`Options::segment_s`] is not a length (a front end names its own option).
    #[error(
        "the Welch segment length {segment_s} s is invalid: it must be finite and greater than 0"
    )]
    SegmentLength {
        /// The length asked for [s].
        segment_s: f64,
    },
    /// Everything was left out.
    #[error("nothing could be analysed: {}", summarize(.excluded))]
    NothingUsable {
        /// What was left out and why.
        excluded: Vec<Exclusion>,
    },
}

fn summarize(excluded: &[Exclusion]) -> String {
    excluded
        .iter()
        .map(|e| format!("steps {}..{}: {}", e.steps.0, e.steps.1, e.reason))
        .collect::<Vec<_>>()
        .join("; ")
}

/// Columns of one piece of constant parameters and contiguous steps.
struct Piece<'a> {
    s: &'a StateSeries,
    /// Index range [lo, hi) into the series.
    lo: usize,
    hi: usize,
    params: Params,
    /// Where its transient starts (0 or a parameter change): index into the series.
    restart: bool,
    /// Steps per sample.
    stride: u64,
}

impl Piece<'_> {
    fn steps(&self) -> (u64, u64) {
        (self.s.step[self.lo], self.s.step[self.hi - 1])
    }
    fn len(&self) -> usize {
        self.hi - self.lo
    }
}

fn channels(s: &StateSeries) -> [&[f64]; 6] {
    [
        &s.road_displacement_m,
        &s.sprung_displacement_m,
        &s.unsprung_displacement_m,
        &s.suspension_travel_m,
        &s.tire_deflection_m,
        &s.sprung_acceleration_m_per_s2,
    ]
}

/// The most common step increment (1, or the node's decimation).
fn stride(step: &[u64]) -> u64 {
    let mut counts: BTreeMap<u64, usize> = BTreeMap::new();
    for w in step.windows(2).take(10_000) {
        if w[1] > w[0] {
            *counts.entry(w[1] - w[0]).or_default() += 1;
        }
    }
    counts
        .into_iter()
        .max_by_key(|(_, c)| *c)
        .map(|(d, _)| d)
        .unwrap_or(1)
}

fn estimate(
    params: &Params,
    output: Output,
    frequency_hz: f64,
    h: Complex64,
    coherence: Option<f64>,
) -> Estimate {
    let a = frequency_response(params, output, frequency_hz);
    Estimate {
        output,
        frequency_hz,
        gain: h.norm(),
        phase_deg: wrap_deg(h.arg() * 180.0 / PI),
        analytic_gain: a.norm(),
        analytic_phase_deg: wrap_deg(a.arg() * 180.0 / PI),
        coherence,
    }
}

fn settle_time_s(params: &Params) -> Option<f64> {
    let decay = Modes::of(params).slowest_decay_rate_per_s();
    (decay > 0.0).then(|| (1.0 / SETTLE_RESIDUAL).ln() / decay)
}

fn describe_change(a: &Params, b: &Params) -> String {
    let names = crate::model::PARAM_NAMES;
    let (va, vb) = (a.to_array(), b.to_array());
    let changed: Vec<String> = (0..5)
        .filter(|&i| va[i] != vb[i])
        .map(|i| format!("{} {} -> {}", names[i], va[i], vb[i]))
        .collect();
    changed.join(", ")
}

/// Analyses the states: segments or spectra, each with analytic values, plus what was left out.
pub fn analyze(input: &Input, options: &Options) -> Result<Analysis, GainError> {
    let s = &input.series;
    let n = s.len();
    if n < 3 {
        return Err(GainError::TooFewStates { count: n });
    }
    if input.params.is_empty() {
        return Err(GainError::NoParameters);
    }
    if let Some(segment_s) = options.segment_s.filter(|s| !(s.is_finite() && *s > 0.0)) {
        return Err(GainError::SegmentLength { segment_s });
    }
    let mut notes = input.notes.clone();
    let mut excluded = Vec::new();
    let stride = stride(&s.step);
    // The sample interval from the stamps over the whole run, on the step grid (a live node's
    // stamps jitter; its steps do not).
    // Where simulation control made the stamps jump, over the longest stretch without one.
    let (base_lo, base_hi) = super::sim_segments::time_base_range(s, &input.hints.sim.time_breaks);
    let span_steps = (s.step[base_hi].saturating_sub(s.step[base_lo])) as f64;
    let dt_step_s = if span_steps > 0.0 {
        (s.stamp_s[base_hi] - s.stamp_s[base_lo]) / span_steps
    } else {
        0.0
    };
    if !(dt_step_s > 0.0 && dt_step_s.is_finite()) {
        return Err(GainError::NothingUsable {
            excluded: vec![Exclusion {
                steps: (s.step[0], s.step[n - 1]),
                reason: "the stamps do not advance: no time base".into(),
            }],
        });
    }
    let dt_s = dt_step_s * stride as f64;
    if stride > 1 {
        notes.push(format!(
            "states are recorded every {stride} steps (sample interval {dt_s} s)"
        ));
    }
    // Cut at gaps and parameter changes.
    let windows = &input.hints.recorded_windows;
    if !windows.is_empty() {
        notes.push(format!(
            "the recording keeps only {} windows of steps (metadata recorded: fit_windows): each segment's fit window and, where kept, its start-up from rest; the gaps between them are by design, and each segment settles from its first step in the metadata",
            windows.len()
        ));
    }
    let by_design = |a: u64, b: u64| windows.windows(2).any(|w| w[0][1] == a && w[1][0] == b);
    let mut cuts: Vec<(usize, bool)> = vec![(0, true)];
    for i in 1..n {
        let (a, b) = (s.step[i - 1], s.step[i]);
        if b != a + stride && by_design(a, b) {
            cuts.push((i, false));
        } else if b != a + stride {
            let missing = if b > a { (b - a) / stride - 1 } else { 0 };
            notes.push(if b > a {
                format!(
                    "gap in step after step {a} (next is {b}: {missing} states missing, {:.6} s): the run is split there and each side analysed alone",
                    (b - a) as f64 * dt_step_s
                )
            } else {
                format!("step goes back from {a} to {b}: the run is split there and each side analysed alone")
            });
            cuts.push((i, false));
        }
    }
    // A reset of the state: the car at rest again, a new transient.
    for (index, after) in super::sim_segments::reset_cuts(s, &input.hints.sim.resets) {
        notes.push(format!(
            "simulation control reset the state after step {after}: the run is split there and the transient after it left to settle again"
        ));
        cuts.push((index, true));
    }
    // Parameter changes, mapped to the first state at or after their step.
    let mut param_at: Vec<(usize, Params)> = Vec::new();
    for (k, (step, p)) in input.params.iter().enumerate() {
        let index = s.step.partition_point(|&x| x < *step);
        if k == 0 {
            if index > 0 {
                // Parameters only known from a later point: the states before are left out.
                excluded.push(Exclusion {
                    steps: (s.step[0], s.step[index - 1]),
                    reason: format!("no parameter set recorded before step {step}: no analytic values, left out"),
                });
                cuts.push((index, true));
            }
            param_at.push((index, *p));
            continue;
        }
        let previous = param_at.last().map(|x| x.1).unwrap_or(*p);
        if *p == previous {
            continue;
        }
        if index < n {
            notes.push(format!(
                "parameters changed at step {} (t = {:.6} s): {}; the run is split there and the transient after it left to settle again",
                s.step[index],
                s.stamp_s[index],
                describe_change(&previous, p)
            ));
            cuts.push((index, true));
        }
        param_at.push((index, *p));
    }
    cuts.sort_by_key(|c| c.0);
    cuts.dedup_by_key(|c| c.0);
    let skip_before = if param_at[0].0 > 0 { param_at[0].0 } else { 0 };
    let mut pieces = Vec::new();
    for (k, &(lo, restart)) in cuts.iter().enumerate() {
        let hi = cuts.get(k + 1).map(|c| c.0).unwrap_or(n);
        if lo < skip_before || hi <= lo {
            continue;
        }
        let params = param_at
            .iter()
            .rev()
            .find(|(i, _)| *i <= lo)
            .map(|x| x.1)
            .unwrap_or(param_at[0].1);
        pieces.push(Piece {
            s,
            lo,
            hi,
            params,
            restart: restart || lo == 0,
            stride,
        });
    }
    // Zero roads.
    pieces.retain(|p| {
        let nonzero = s.road_displacement_m[p.lo..p.hi].iter().any(|&r| r != 0.0);
        if !nonzero {
            excluded.push(Exclusion {
                steps: p.steps(),
                reason: "the road displacement is 0 throughout: nothing excites the model (under road_source=topic, did any road_profile sample arrive?)".into(),
            });
        }
        nonzero
    });
    let hinted = input.hints.method();
    let (method, method_reason) = match (options.method, hinted) {
        (Some(m), _) => (m, "chosen on the command line".to_string()),
        (None, Some(m)) => (
            m,
            format!(
                "the recorded road source is {}",
                input.hints.road_source.as_deref().unwrap_or("?")
            ),
        ),
        (None, None) => {
            let share = pieces
                .iter()
                .map(|p| steady_share(p, dt_s))
                .fold(0.0, f64::max);
            if share >= 0.5 {
                (
                    Method::SteppedSine,
                    format!(
                        "{:.0} % of the road's cycles lie in runs of equal period",
                        100.0 * share
                    ),
                )
            } else {
                (Method::H1, format!("only {:.0} % of the road's cycles lie in runs of equal period: a broadband road", 100.0 * share))
            }
        }
    };
    if let (Some(h), Some(m)) = (hinted, options.method) {
        if h != m {
            notes.push(format!(
                "the recorded road source ({}) suggests {}, but {} was asked for",
                input.hints.road_source.as_deref().unwrap_or("?"),
                h.name(),
                m.name()
            ));
        }
    }
    let mut segments = Vec::new();
    let mut spectra = Vec::new();
    for piece in &pieces {
        match method {
            Method::SteppedSine => stepped_sine(
                piece,
                dt_s,
                &input.hints,
                &mut segments,
                &mut excluded,
                &mut notes,
            ),
            Method::H1 => match h1(piece, dt_s, options, &input.hints) {
                Ok(spectrum) => spectra.push(spectrum),
                Err(why) => excluded.push(Exclusion {
                    steps: piece.steps(),
                    reason: why.to_string(),
                }),
            },
        }
    }
    segments.sort_by_key(|seg| seg.steps.0);
    if method == Method::SteppedSine {
        let missing: Vec<String> = input
            .hints
            .sweep_frequencies_hz
            .iter()
            .filter(|&&f| {
                !segments
                    .iter()
                    .any(|seg| (seg.frequency_hz - f).abs() <= 1e-3 * f)
            })
            .map(|f| f.to_string())
            .collect();
        if !missing.is_empty() {
            let asked = input.hints.sweep_frequencies_hz.len();
            notes.push(format!(
                "{} of the {asked} frequencies the road steps through were measured; not measured (not reached before the recording ended, or left out as listed): {} Hz",
                asked - missing.len(),
                missing.join(", ")
            ));
        }
    }
    if segments.is_empty() && spectra.is_empty() {
        return Err(GainError::NothingUsable { excluded });
    }
    let warnings = segments.iter().filter_map(|s| s.warning.clone()).collect();
    Ok(Analysis {
        method,
        method_reason,
        dt_s,
        segments,
        spectra,
        excluded,
        notes,
        warnings,
    })
}

#[cfg(test)]
mod experiment;
#[cfg(test)]
mod node_like;
#[cfg(test)]
mod tests;
