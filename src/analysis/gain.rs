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
    let mut cuts: Vec<(usize, bool)> = vec![(0, true)];
    for i in 1..n {
        let (a, b) = (s.step[i - 1], s.step[i]);
        if b != a + stride {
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
                Err(reason) => excluded.push(Exclusion {
                    steps: piece.steps(),
                    reason,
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

/// Upward zero crossings of the road (mean removed) as fractional sample indices.
fn crossings(road: &[f64]) -> Vec<f64> {
    let mut out = Vec::new();
    for i in 1..road.len() {
        let (a, b) = (road[i - 1], road[i]);
        if a < 0.0 && b >= 0.0 {
            out.push((i - 1) as f64 + (-a) / (b - a));
        }
    }
    out
}

/// Runs of equal periods: (first crossing index, last crossing index) into `c`, at least two
/// periods long.
fn equal_period_runs(c: &[f64]) -> Vec<(usize, usize)> {
    let mut runs = Vec::new();
    let mut start = 0;
    while start + 1 < c.len() {
        let p0 = c[start + 1] - c[start];
        let mut end = start + 1;
        while end + 1 < c.len() {
            let p = c[end + 1] - c[end];
            if (p - p0).abs() > PERIOD_TOLERANCE * p0 + 1e-6 {
                break;
            }
            end += 1;
        }
        if end - start >= 2 {
            runs.push((start, end));
            start = end;
        } else {
            start += 1;
        }
    }
    runs
}

/// The share of the road's cycles that lie in runs of at least four equal periods.
fn steady_share(piece: &Piece, _dt_s: f64) -> f64 {
    let c = crossings(&piece.s.road_displacement_m[piece.lo..piece.hi]);
    if c.len() < 3 {
        return 0.0;
    }
    let total = (c.len() - 1) as f64;
    let steady: usize = equal_period_runs(&c)
        .iter()
        .filter(|(a, b)| b - a >= 4)
        .map(|(a, b)| b - a)
        .sum();
    steady as f64 / total
}

fn snap(frequency_hz: f64, known: &[f64]) -> f64 {
    known
        .iter()
        .copied()
        .filter(|k| (k - frequency_hz).abs() <= 1e-3 * k)
        .min_by(|a, b| {
            (a - frequency_hz)
                .abs()
                .total_cmp(&(b - frequency_hz).abs())
        })
        .unwrap_or(frequency_hz)
}

/// Complex phasors (output / road) of one window of samples [lo, hi) at `frequency_hz`.
fn fit_window(
    s: &StateSeries,
    lo: usize,
    hi: usize,
    dt_s: f64,
    frequency_hz: f64,
) -> Option<[Complex64; 5]> {
    let ch = channels(s);
    let mut acc = SineFitAccumulator::<6>::new(frequency_hz);
    let omega = 2.0 * PI * frequency_hz;
    let (step_sin, step_cos) = (omega * dt_s).sin_cos();
    let (mut sn, mut cs) = (0.0f64, 1.0f64);
    #[allow(clippy::needless_range_loop)]
    for i in lo..hi {
        let k = i - lo;
        if k.is_multiple_of(1024) {
            (sn, cs) = (omega * dt_s * k as f64).sin_cos();
        }
        acc.add_with_basis(
            sn,
            cs,
            &[ch[0][i], ch[1][i], ch[2][i], ch[3][i], ch[4][i], ch[5][i]],
        );
        (sn, cs) = (sn * step_cos + cs * step_sin, cs * step_cos - sn * step_sin);
    }
    let fits = acc.finish().ok()?;
    let phasor = |f: &crate::analysis::SineFit| Complex64::from_polar(f.amplitude, f.phase_rad);
    let r = phasor(&fits[0]);
    if r.norm() == 0.0 {
        return None;
    }
    Some(std::array::from_fn(|k| phasor(&fits[k + 1]) / r))
}

fn max_relative_difference(a: &[Complex64; 5], b: &[Complex64; 5]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).norm() / y.norm().max(1e-300))
        .fold(0.0, f64::max)
}

#[allow(clippy::too_many_arguments)]
fn stepped_sine(
    piece: &Piece,
    dt_s: f64,
    hints: &Hints,
    segments: &mut Vec<SineSegment>,
    excluded: &mut Vec<Exclusion>,
    notes: &mut Vec<String>,
) {
    let s = piece.s;
    let road = &s.road_displacement_m[piece.lo..piece.hi];
    let c: Vec<f64> = crossings(road)
        .into_iter()
        .map(|x| x + piece.lo as f64)
        .collect();
    // Candidate segments: (first crossing, last crossing, where the transient starts [index]).
    let mut candidates: Vec<(f64, f64, usize, Option<&SegmentHint>)> = Vec::new();
    let hinted: Vec<&SegmentHint> = hints
        .segments
        .iter()
        .filter(|h| h.first_step >= s.step[piece.lo] && h.last_step <= s.step[piece.hi - 1])
        .collect();
    let mut used_hints = false;
    if !hinted.is_empty() {
        used_hints = true;
        for h in &hinted {
            let lo = piece.lo + s.step[piece.lo..piece.hi].partition_point(|&x| x < h.first_step);
            let hi = piece.lo + s.step[piece.lo..piece.hi].partition_point(|&x| x <= h.last_step);
            let inside: Vec<f64> = c
                .iter()
                .copied()
                .filter(|&x| x >= lo as f64 && x <= (hi - 1) as f64)
                .collect();
            if inside.len() < 2 {
                excluded.push(Exclusion {
                    steps: (h.first_step, h.last_step),
                    reason: format!("at {} Hz: too short for one road cycle", h.frequency_hz),
                });
                continue;
            }
            let f_data =
                (inside.len() - 1) as f64 / ((inside[inside.len() - 1] - inside[0]) * dt_s);
            if (f_data - h.frequency_hz).abs() > 0.01 * h.frequency_hz {
                notes.push(format!(
                    "segment at steps {}..{} is recorded as {} Hz but its road crosses zero at {:.6} Hz: analysed at the measured frequency",
                    h.first_step, h.last_step, h.frequency_hz, f_data
                ));
            }
            candidates.push((inside[0], inside[inside.len() - 1], lo, Some(h)));
        }
        // Anything of the piece outside the hinted segments is detected from the data.
        let covered_lo = hinted.iter().map(|h| h.first_step).min().unwrap_or(0);
        let covered_hi = hinted.iter().map(|h| h.last_step).max().unwrap_or(0);
        if s.step[piece.lo] < covered_lo || s.step[piece.hi - 1] > covered_hi {
            notes.push(format!(
                "steps {}..{} lie outside the recorded segment list: detected from the road",
                s.step[piece.lo],
                s.step[piece.hi - 1]
            ));
            used_hints = false;
            candidates.clear();
        }
    }
    if !used_hints {
        let runs = equal_period_runs(&c);
        if runs.is_empty() {
            excluded.push(Exclusion {
                steps: piece.steps(),
                reason: "no steady sine in the road: no two successive road periods agree within 0.02 % (a broadband road? try --method h1)".into(),
            });
            return;
        }
        for (k, &(a, b)) in runs.iter().enumerate() {
            // The transient starts at the piece's start (from rest, after a gap or a parameter
            // change), later runs at their first crossing: at most a period after the frequency
            // changed, so the settle wait errs on the long side.
            let start = if k == 0 {
                piece.lo
            } else {
                (c[a].floor() as usize).max(piece.lo)
            };
            candidates.push((c[a], c[b], start, None));
        }
    }
    let settle_s = settle_time_s(&piece.params);
    for (first_c, last_c, start_index, hint) in candidates {
        let cycles_total = {
            let inside: Vec<f64> = c
                .iter()
                .copied()
                .filter(|&x| x >= first_c - 1e-9 && x <= last_c + 1e-9)
                .collect();
            inside
        };
        let n_cycles = cycles_total.len() - 1;
        let measured_f = n_cycles as f64 / ((last_c - first_c) * dt_s);
        let mut known = hints.frequencies_hz.clone();
        if let Some(h) = hint {
            known.push(h.frequency_hz);
        }
        let f = snap(measured_f, &known);
        let seg_steps = (
            s.step[start_index],
            s.step[(last_c.ceil() as usize).min(piece.hi - 1)],
        );
        let t_start = s.stamp_s[piece.lo] + (start_index - piece.lo) as f64 * dt_s;
        let index_time = |x: f64| s.stamp_s[piece.lo] + (x - piece.lo as f64) * dt_s;
        // Model settle: the first crossing at least settle_s after the segment's start.
        let mut fit_from: Option<(usize, SettleBy)> = None;
        if let Some(ts) = settle_s {
            let mut ready = cycles_total
                .iter()
                .position(|&x| index_time(x) - t_start >= ts);
            if let Some(h) = hint {
                // The batch run's own fit window, if later.
                let hinted_index = piece.lo as f64
                    + s.step[piece.lo..piece.hi].partition_point(|&x| x < h.fit_first_step) as f64;
                if let Some(r) = ready {
                    if cycles_total[r] < hinted_index - 1.0 {
                        ready = cycles_total.iter().position(|&x| x >= hinted_index - 1.0);
                    }
                }
            }
            if let Some(r) = ready {
                if r < n_cycles {
                    fit_from = Some((r, SettleBy::Model));
                }
            }
        }
        // Data settle: the earliest cycle after which whole-cycle fits stop changing.
        let mut data_change = f64::NAN;
        let mut tolerance = 0.0;
        if fit_from.is_none() {
            let per_cycle: Vec<Option<[Complex64; 5]>> = (0..n_cycles)
                .map(|k| {
                    fit_window(
                        s,
                        cycles_total[k].ceil() as usize,
                        cycles_total[k + 1].ceil() as usize,
                        dt_s,
                        f,
                    )
                })
                .collect();
            let mut changes = vec![f64::INFINITY; n_cycles];
            for k in 1..n_cycles {
                if let (Some(a), Some(b)) = (&per_cycle[k - 1], &per_cycle[k]) {
                    changes[k] = max_relative_difference(a, b);
                }
            }
            let decay = Modes::of(&piece.params).slowest_decay_rate_per_s();
            let q = (-decay / f).exp();
            tolerance = if q < 1.0 {
                DATA_SETTLE_TOLERANCE * (1.0 - q) / q.max(1e-12)
            } else {
                0.0
            };
            // Earliest j such that every change from j+1 on is within tolerance.
            let mut j = n_cycles;
            while j > 1 && changes[j - 1] <= tolerance {
                j -= 1;
            }
            // Cycle j differs from j - 1 by changes[j]: from j on, every cycle is settled.
            if j < n_cycles && changes[j] <= tolerance {
                let worst = changes[j..].iter().copied().fold(0.0, f64::max);
                data_change = worst;
                fit_from = Some((
                    j,
                    SettleBy::Data {
                        change_per_cycle: worst,
                    },
                ));
            } else if n_cycles >= 2 {
                // The last cycle still changes this much from the one before.
                data_change = changes[n_cycles - 1];
            }
        }
        let Some((r, settled_by)) = fit_from else {
            let have_s = (last_c - start_index as f64) * dt_s;
            let need = match settle_s {
                Some(ts) => format!("the transient needs {ts:.3} s (slowest mode decayed by {SETTLE_RESIDUAL:e}) plus one cycle ({:.4} s)", 1.0 / f),
                None => "the system is undamped, so the transient never dies out".to_string(),
            };
            let changing = if data_change.is_nan() {
                String::new()
            } else {
                format!(", and its last whole cycle still differs from the one before by {:.2e} (at most {tolerance:.2e} is taken as settled: a transient under {DATA_SETTLE_TOLERANCE:e})", data_change)
            };
            excluded.push(Exclusion {
                steps: seg_steps,
                reason: format!("at {f:.6} Hz: too short for one settled cycle: {need}, the segment has {have_s:.3} s{changing}"),
            });
            continue;
        };
        let lo = cycles_total[r].ceil() as usize;
        let hi = (cycles_total[n_cycles].ceil() as usize).min(piece.hi);
        let Some(h) = fit_window(s, lo, hi, dt_s, f) else {
            excluded.push(Exclusion {
                steps: seg_steps,
                reason: format!("at {f:.6} Hz: the fit is singular"),
            });
            continue;
        };
        let cycles = n_cycles - r;
        let half_window_spread = if cycles >= 2 {
            let mid = cycles_total[r + cycles / 2].ceil() as usize;
            match (
                fit_window(s, lo, mid, dt_s, f),
                fit_window(s, mid, hi, dt_s, f),
            ) {
                (Some(a), Some(b)) => a
                    .iter()
                    .zip(&b)
                    .map(|(x, y)| (x.norm() - y.norm()).abs() / y.norm().max(1e-300))
                    .fold(0.0, f64::max),
                _ => f64::NAN,
            }
        } else {
            f64::NAN
        };
        let settle_here_s = index_time(lo as f64) - t_start;
        let warning = match (settled_by, settle_s) {
            (SettleBy::Data { .. }, Some(ts)) => Some(format!(
                "at {f:.6} Hz (steps {}..{}): too short for the model's settle rule: {cycles} settled cycle{} after {settle_here_s:.2} s, settled by the data, so a transient of up to {DATA_SETTLE_TOLERANCE:e} may remain in the gains; the slowest mode needs {ts:.2} s to decay by {SETTLE_RESIDUAL:e}, so a segment of at least {:.1} s ({ts:.2} s and two cycles) measures it to that",
                seg_steps.0,
                seg_steps.1,
                if cycles == 1 { "" } else { "s" },
                ts + 2.0 / f
            )),
            _ if cycles < 2 => Some(format!(
                "at {f:.6} Hz (steps {}..{}): one settled cycle only, so the window's steadiness (half-window spread) cannot be checked; a segment {:.1} s longer gives two",
                seg_steps.0,
                seg_steps.1,
                1.0 / f
            )),
            _ => None,
        };
        segments.push(SineSegment {
            model_settle_s: settle_s,
            warning,
            frequency_hz: f,
            measured_frequency_hz: measured_f,
            steps: seg_steps,
            fit_steps: (s.step[lo], s.step[hi - 1]),
            settle_s: index_time(lo as f64) - t_start,
            window_s: (hi - lo) as f64 * dt_s,
            cycles,
            settled_by,
            half_window_spread,
            params: piece.params,
            estimates: std::array::from_fn(|k| {
                estimate(&piece.params, Output::ALL[k], f, h[k], None)
            }),
        });
    }
}

fn hann(n: usize) -> Vec<f64> {
    // Periodic Hann, as scipy.signal.get_window('hann', n) (the Welch default).
    (0..n)
        .map(|i| 0.5 - 0.5 * (2.0 * PI * i as f64 / n as f64).cos())
        .collect()
}

fn h1(piece: &Piece, dt_s: f64, options: &Options, hints: &Hints) -> Result<Spectrum, String> {
    use rustfft::FftPlanner;
    let s = piece.s;
    let fs = 1.0 / dt_s;
    let settle = settle_time_s(&piece.params).unwrap_or(0.0);
    let settle_samples = (settle / dt_s).ceil() as usize;
    let mut nperseg = match options.segment_s {
        Some(seg) => {
            if !(seg.is_finite() && seg > 0.0) {
                return Err(format!(
                    "--segment-s {seg} is invalid: it must be finite and greater than 0"
                ));
            }
            (seg / dt_s).round() as usize
        }
        None => (32.0 / dt_s).round().max(16.0) as usize,
    };
    if options.segment_s.is_none() && hints.chirp.is_some() {
        // A chirp passes each frequency once: a window sees it at one place, and the error of
        // windowing a response (about the group delay over the window length, several % near a
        // 20 %-damped resonance with 32 s windows) shrinks only with longer windows. The
        // largest power of two up to a third of the run: 131 s of a 400 s chirp, 0.9 % near
        // the body resonance; the coherence of so few averages says little (see the docs).
        nperseg = (piece.len() / 3).max(256);
        nperseg = 1 << (usize::BITS - 1 - nperseg.leading_zeros());
    } else if options.segment_s.is_none() {
        nperseg = nperseg.next_power_of_two();
        // At least 8 averages (with 50 % overlap: 4.5 segment lengths) after the transient.
        while nperseg > 256 && piece.len().saturating_sub(settle_samples) < nperseg * 9 / 2 {
            nperseg /= 2;
        }
    }
    // A run recorded from its first step from rest (step 0 is rest, not recorded) is the system's
    // whole response to a causal road: nothing to skip, and the rest before it is known exactly,
    // so half a window of zeros goes before it (the first window is centred on the start).
    // Anywhere else the state at the start is arbitrary: its transient is skipped.
    let stride = if piece.len() > 1 {
        s.step[piece.lo + 1].saturating_sub(s.step[piece.lo]).max(1)
    } else {
        1
    };
    let from_rest = piece.restart && piece.lo == 0 && s.step[0] <= stride;
    let (skip, skipped_note) = if from_rest {
        (0, 0.0)
    } else if piece.len().saturating_sub(settle_samples) >= nperseg * 2 {
        (settle_samples, settle)
    } else {
        (0, 0.0)
    };
    let pad = if from_rest { nperseg / 2 } else { 0 };
    let lo = piece.lo + skip;
    let len = piece.hi - lo + pad;
    if len < nperseg || nperseg < 16 {
        return Err(format!(
            "too short for a spectrum: {:.3} s after the transient ({settle:.3} s), less than one Welch segment of {:.3} s",
            (piece.hi - lo) as f64 * dt_s,
            nperseg as f64 * dt_s
        ));
    }
    let step = nperseg / 2;
    let count = (len - nperseg) / step + 1;
    let window = hann(nperseg);
    let mut planner = FftPlanner::<f64>::new();
    let fft = planner.plan_fft_forward(nperseg);
    let bins = nperseg / 2 + 1;
    let mut grr = vec![0.0; bins];
    let mut gry = vec![[Complex64::new(0.0, 0.0); 5]; bins];
    let mut gyy = vec![[0.0; 5]; bins];
    let ch = channels(s);
    let mut buffers: Vec<Vec<Complex64>> = vec![vec![Complex64::new(0.0, 0.0); nperseg]; 6];
    let mut scratch = vec![Complex64::new(0.0, 0.0); fft.get_inplace_scratch_len()];
    for seg in 0..count {
        // Window start in padded coordinates: the first `pad` samples are the rest before step 1.
        let a = seg * step;
        let zeros = pad.saturating_sub(a).min(nperseg);
        for (c, buffer) in buffers.iter_mut().enumerate() {
            let start = lo + a + zeros - pad;
            let x = &ch[c][start..start + nperseg - zeros];
            let mean = x.iter().sum::<f64>() / nperseg as f64;
            for (b, &w) in buffer[..zeros].iter_mut().zip(&window) {
                *b = Complex64::new(-mean * w, 0.0);
            }
            for ((b, &v), &w) in buffer[zeros..].iter_mut().zip(x).zip(&window[zeros..]) {
                *b = Complex64::new((v - mean) * w, 0.0);
            }
            fft.process_with_scratch(buffer, &mut scratch);
        }
        for k in 0..bins {
            let r = buffers[0][k];
            grr[k] += r.norm_sqr();
            for o in 0..5 {
                let y = buffers[o + 1][k];
                gry[k][o] += r.conj() * y;
                gyy[k][o] += y.norm_sqr();
            }
        }
    }
    let df = fs / nperseg as f64;
    let mut f_min = options.min_frequency_hz.unwrap_or(0.1).max(2.0 * df);
    let mut f_max = options.max_frequency_hz.unwrap_or(25.0).min(0.5 * fs - df);
    let half_segment_s = 0.5 * nperseg as f64 * dt_s;
    let band = match &hints.chirp {
        Some(chirp) => {
            // What the chirp swept over while the windows' centres passed.
            let t_a = s.stamp_s[lo] + half_segment_s - pad as f64 * dt_s;
            let t_b = s.stamp_s[piece.hi - 1] - half_segment_s;
            let (fa, fb) = (chirp.frequency_at_hz(t_a), chirp.frequency_at_hz(t_b));
            Some((fa.min(fb), fa.max(fb)))
        }
        None => hints.band_hz,
    };
    if let Some((a, b)) = band {
        // Two resolution bins in from the edges, where the band's own leakage ends.
        f_min = f_min.max(a + 2.0 * df);
        f_max = f_max.min(b - 2.0 * df);
    }
    let peak_grr = grr.iter().copied().fold(0.0, f64::max);
    let usable: Vec<usize> = (1..bins)
        .filter(|&k| {
            let f = k as f64 * df;
            f >= f_min && f <= f_max && grr[k] > 1e-12 * peak_grr
        })
        .collect();
    // A road of discrete lines (the ISO 8608 generator is a sum of cosines) leaves bins between
    // its lines holding only leakage from a neighbouring line: coherent, but the gain of
    // another frequency. Keep the bins that hold at least half the local peak power.
    let local_peak = |k: usize| {
        grr[k.saturating_sub(3)..(k + 4).min(bins)]
            .iter()
            .copied()
            .fold(0.0, f64::max)
    };
    let before = usable.len();
    let usable: Vec<usize> = usable
        .into_iter()
        .filter(|&k| grr[k] >= 0.5 * local_peak(k))
        .collect();
    let between_lines = before - usable.len();
    if usable.is_empty() {
        return Err(format!(
            "the road has no power between {f_min:.3} and {f_max:.3} Hz"
        ));
    }
    // Log-spaced picks of at most max_points bins.
    let picks: Vec<usize> = if usable.len() <= options.max_points.max(2) {
        usable
    } else {
        let (fa, fb) = (
            usable[0] as f64,
            *usable.last().unwrap_or(&usable[0]) as f64,
        );
        let m = options.max_points.max(2);
        let mut out: Vec<usize> = (0..m)
            .map(|i| {
                let target = fa * (fb / fa).powf(i as f64 / (m - 1) as f64);
                let j = usable
                    .partition_point(|&k| (k as f64) < target)
                    .min(usable.len() - 1);
                usable[j]
            })
            .collect();
        out.dedup();
        out
    };
    let estimates = picks
        .iter()
        .map(|&k| {
            let f = k as f64 * df;
            std::array::from_fn(|o| {
                let h = gry[k][o] / grr[k];
                let coherence = if gyy[k][o] > 0.0 {
                    gry[k][o].norm_sqr() / (grr[k] * gyy[k][o])
                } else {
                    0.0
                };
                estimate(&piece.params, Output::ALL[o], f, h, Some(coherence))
            })
        })
        .collect();
    Ok(Spectrum {
        between_lines,
        from_rest,
        band_hz: (f_min, f_max),
        steps: (s.step[lo], s.step[piece.hi - 1]),
        skipped_s: skipped_note,
        segment_s: nperseg as f64 * dt_s,
        resolution_hz: df,
        averages: count,
        params: piece.params,
        estimates,
    })
}

/// The chirp sweep law of a recorded name (`linear`; anything else: logarithmic, the default).
fn sweep_of(name: &str) -> crate::road::Sweep {
    if name == "linear" {
        crate::road::Sweep::Linear
    } else {
        crate::road::Sweep::Logarithmic
    }
}

fn f64_list(value: Option<&Value>) -> Vec<f64> {
    match value {
        Some(Value::Array(a)) => a.iter().filter_map(Value::as_f64).collect(),
        Some(v) => v.as_f64().into_iter().collect(),
        None => Vec::new(),
    }
}

/// Gathers the analysis input from a recording: the states of `topic` (the first
/// QuarterCarState topic when None), the parameter sets (the SuspensionParams topic, else the
/// metadata), and the metadata's hints.
pub fn load(
    recording: &Recording,
    topic: Option<&str>,
) -> Result<Input, crate::record::RecordError> {
    let (channel, series) = recording.states(topic)?;
    if series.is_empty() {
        return Err(crate::record::RecordError::Invalid {
            path: recording.path().to_path_buf(),
            reason: format!(
                "topic {} ({}) holds no states: nothing to analyse",
                channel.topic, channel.schema_name
            ),
        });
    }
    let mut notes = Vec::new();
    // The metadata only hints: a file whose metadata breaks the contract is still analysed.
    let meta = RunMetadata::of(recording).unwrap_or_else(|e| {
        notes.push(format!("the recording's metadata was ignored: {e}"));
        RunMetadata::default()
    });
    let meta_params = meta.parameters;
    let mut hints = Hints::default();
    if let Some(road) = &meta.road {
        hints.road_source = Some(road.source().to_string());
        match road {
            RoadReport::Sine(s) | RoadReport::SteppedSine(s) => {
                hints.frequencies_hz = s.frequencies_hz.clone();
                hints.sweep_frequencies_hz = s.frequencies_hz.clone();
            }
            RoadReport::Chirp(c) => {
                hints.chirp = crate::road::Chirp::new(
                    c.start_frequency_hz,
                    c.end_frequency_hz,
                    c.duration_s,
                    c.amplitude_m,
                    sweep_of(&c.sweep),
                )
                .ok();
            }
            RoadReport::Iso8608(i) => hints.band_hz = Some((i.band_hz[0], i.band_hz[1])),
        }
    }
    // The node's run: its ROS road parameters.
    if let Some(p) = meta.node.as_ref().map(|n| &n.parameters) {
        if hints.road_source.is_none() {
            hints.road_source = p
                .get("road_source")
                .and_then(Value::as_str)
                .map(String::from);
        }
        if hints.road_source.as_deref() == Some("sweep") && hints.sweep_frequencies_hz.is_empty() {
            hints.sweep_frequencies_hz = f64_list(p.get("road_sweep_frequencies"));
        }
        hints
            .frequencies_hz
            .extend(f64_list(p.get("road_sweep_frequencies")));
        hints
            .frequencies_hz
            .extend(f64_list(p.get("road_frequency")));
        let g = |k: &str| p.get(k).and_then(Value::as_f64);
        if hints.road_source.as_deref() == Some("chirp") && hints.chirp.is_none() {
            if let (Some(f0), Some(f1), Some(d)) = (
                g("road_chirp_start_frequency"),
                g("road_chirp_end_frequency"),
                g("road_chirp_duration"),
            ) {
                let sweep = sweep_of(
                    p.get("road_chirp_sweep")
                        .and_then(Value::as_str)
                        .unwrap_or(""),
                );
                hints.chirp = crate::road::Chirp::new(f0, f1, d, 1.0, sweep).ok();
            }
        }
        if hints.road_source.as_deref() == Some("iso8608") && hints.band_hz.is_none() {
            if let Some(v) = g("road_vehicle_speed") {
                hints.band_hz = Some((
                    crate::road::ISO8608_MIN_SPATIAL_FREQUENCY_CYCLES_PER_M * v,
                    crate::road::ISO8608_MAX_SPATIAL_FREQUENCY_CYCLES_PER_M * v,
                ));
            }
        }
    }
    hints.segments = meta
        .segments
        .iter()
        .map(|s| SegmentHint {
            frequency_hz: s.frequency_hz,
            first_step: s.first_step,
            fit_first_step: s.fit_first_step,
            last_step: s.last_step,
        })
        .collect();
    // Parameter sets: from the topic next to the states (same node prefix), else any.
    let prefix = channel
        .topic
        .rsplit_once('/')
        .map(|(p, _)| p.to_string())
        .unwrap_or_default();
    let params_topic = format!("{prefix}/suspension_params");
    let sets = crate::record::optional(
        recording
            .parameter_sets(Some(&params_topic))
            .or_else(|_| recording.parameter_sets(None)),
    )?;
    let mut params = Vec::new();
    hints.sim = super::sim_segments::SimCuts::read(recording)?;
    match sets {
        Some((params_channel, sets)) if !sets.is_empty() => {
            // Stamps that jump (simulation control) do not tell the step: the file order does.
            let by_order = if hints.sim.time_breaks.is_empty() {
                None
            } else {
                Some(super::sim_segments::param_steps(
                    recording,
                    &channel,
                    &params_channel,
                )?)
            };
            for (k, timed) in sets.iter().enumerate() {
                match timed.message.params() {
                    Ok(p) => {
                        // The step in force from: the first state stamped at or after the set.
                        let t_s = timed.log_time_ns as f64 * 1e-9;
                        let index = match by_order.as_ref().and_then(|o| o.get(k)) {
                            Some(&from) => series.step.partition_point(|&x| x < from),
                            None => series.stamp_s.partition_point(|&x| x < t_s - 1e-12),
                        };
                        let step = series.step.get(index).copied().unwrap_or(u64::MAX);
                        let step = if params.is_empty() && index == 0 {
                            0
                        } else {
                            step
                        };
                        params.push((step, p));
                    }
                    Err(e) => notes.push(format!(
                        "a recorded parameter set is invalid and was ignored: {e}"
                    )),
                }
            }
            if let (Some(first), Some(meta)) = (params.first(), meta_params) {
                if first.0 > 0 {
                    // States before the first set: the metadata's parameters.
                    params.insert(0, (0, meta));
                }
            }
        }
        _ => {
            if let Some(p) = meta_params {
                notes.push(
                    "no SuspensionParams topic: the parameters come from the recording's metadata"
                        .into(),
                );
                params.push((0, p));
            }
        }
    }
    if let Some(road_source) = &hints.road_source {
        if road_source == "topic"
            && crate::record::optional(recording.road_samples(None))?
                .is_none_or(|(_, r)| r.is_empty())
        {
            notes.push("the road came from the road_profile topic, which is not in the recording: the road is taken from the states' road_displacement".into());
        }
    }
    Ok(Input {
        series,
        params,
        hints,
        notes,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Integrator, Model, RoadSpan};
    use crate::road::{self, Road};

    pub(super) fn push(s: &mut StateSeries, step: u64, t: f64, o: &crate::model::Outputs) {
        s.step.push(step);
        s.stamp_s.push(t);
        s.road_displacement_m.push(o.road_displacement_m);
        s.sprung_displacement_m.push(o.sprung_displacement_m);
        s.unsprung_displacement_m.push(o.unsprung_displacement_m);
        s.sprung_velocity_m_per_s.push(o.sprung_velocity_m_per_s);
        s.unsprung_velocity_m_per_s
            .push(o.unsprung_velocity_m_per_s);
        s.sprung_acceleration_m_per_s2
            .push(o.sprung_acceleration_m_per_s2);
        s.unsprung_acceleration_m_per_s2
            .push(o.unsprung_acceleration_m_per_s2);
        s.suspension_travel_m.push(o.suspension_travel_m);
        s.tire_deflection_m.push(o.tire_deflection_m);
    }

    /// A continuous-phase stepped sine from rest (as the node runs it): no metadata at all.
    fn stepped(params: &Params, freqs: &[f64], dwell_s: f64) -> StateSeries {
        let road = road::SteppedSine::new(freqs, 0.02, dwell_s).unwrap();
        let mut model = Model::new(*params, 1e-3, Integrator::Exact).unwrap();
        let mut s = StateSeries::default();
        let steps = (freqs.len() as f64 * dwell_s / 1e-3).round() as u64;
        crate::sim::run_road(&mut model, &road, steps, |n, t, o| push(&mut s, n, t, o));
        s
    }

    #[test]
    fn stepped_sine_from_the_data_alone() {
        let p = Params::paper_base_case();
        let freqs = [1.0, 3.0, 9.0];
        let input = Input {
            series: stepped(&p, &freqs, 25.0),
            params: vec![(0, p)],
            ..Default::default()
        };
        let a = analyze(&input, &Options::default()).unwrap();
        assert_eq!(a.method, Method::SteppedSine, "{}", a.method_reason);
        assert_eq!(
            a.segments.len(),
            3,
            "{:?} {:?}",
            a.segments
                .iter()
                .map(|s| s.frequency_hz)
                .collect::<Vec<_>>(),
            a.excluded
        );
        for (seg, f) in a.segments.iter().zip(freqs) {
            assert!(
                (seg.frequency_hz - f).abs() < 1e-5 * f,
                "{} vs {f}",
                seg.frequency_hz
            );
            for e in &seg.estimates {
                assert!(e.relative_gain_error().abs() < 1e-3, "{:?}", e);
            }
        }
    }

    /// A sweep that the recording ends before finishing: the frequencies it never reached are
    /// named in a note, not passed over in silence.
    #[test]
    fn sweep_frequencies_not_reached_are_noted() {
        let p = Params::paper_base_case();
        let input = Input {
            series: stepped(&p, &[1.0, 3.0], 25.0),
            params: vec![(0, p)],
            hints: Hints {
                road_source: Some("sweep".into()),
                frequencies_hz: vec![1.0, 3.0, 9.0, 12.0],
                sweep_frequencies_hz: vec![1.0, 3.0, 9.0, 12.0],
                ..Default::default()
            },
            ..Default::default()
        };
        let a = analyze(&input, &Options::default()).unwrap();
        assert_eq!(a.segments.len(), 2, "{:?}", a.excluded);
        let note = a
            .notes
            .iter()
            .find(|n| n.contains("not measured"))
            .unwrap_or_else(|| panic!("{:?}", a.notes));
        assert!(
            note.starts_with("2 of the 4 frequencies") && note.ends_with("9, 12 Hz"),
            "{note}"
        );
    }

    #[test]
    fn a_short_dwell_is_left_out_with_the_reason() {
        let p = Params::paper_base_case();
        // 3 s at 2 Hz: six cycles, nowhere near settled (the model needs 15 s).
        let s = stepped(&p, &[2.0], 3.0);
        let input = Input {
            series: s,
            params: vec![(0, p)],
            ..Default::default()
        };
        match analyze(
            &input,
            &Options {
                method: Some(Method::SteppedSine),
                ..Default::default()
            },
        ) {
            Err(GainError::NothingUsable { excluded }) => {
                let text = summarize(&excluded);
                assert!(text.contains("too short for one settled cycle"), "{text}");
            }
            other => panic!("expected an exclusion, got {other:?}"),
        }
    }

    #[test]
    fn gaps_and_parameter_changes_split_the_run() {
        let p = Params::paper_base_case();
        let mut s = stepped(&p, &[2.0], 40.0);
        // Drop 100 states in the middle.
        let cut = 20_000;
        for col in [
            &mut s.road_displacement_m,
            &mut s.sprung_displacement_m,
            &mut s.unsprung_displacement_m,
            &mut s.sprung_velocity_m_per_s,
            &mut s.unsprung_velocity_m_per_s,
            &mut s.sprung_acceleration_m_per_s2,
            &mut s.unsprung_acceleration_m_per_s2,
            &mut s.suspension_travel_m,
            &mut s.tire_deflection_m,
            &mut s.stamp_s,
        ] {
            col.drain(cut..cut + 100);
        }
        s.step.drain(cut..cut + 100);
        let input = Input {
            series: s,
            params: vec![(0, p)],
            ..Default::default()
        };
        let a = analyze(&input, &Options::default()).unwrap();
        assert!(
            a.notes
                .iter()
                .any(|n| n.contains("gap in step after step 20000")),
            "{:?}",
            a.notes
        );
        // The part after the gap restarts its settle count; both parts give a segment.
        assert!(!a.segments.is_empty());
        for seg in &a.segments {
            assert!(
                seg.steps.0 > 20_000 || seg.steps.1 <= 20_000,
                "{seg:?} spans the gap"
            );
        }
        // A parameter change mid-run.
        let stiff = Params::from_design(290.0, 59.0, 190_000.0, 1.5, 0.2).unwrap();
        let mut s = StateSeries::default();
        let road = road::Sine {
            amplitude_m: 0.02,
            frequency_hz: 2.0,
        };
        let mut model = Model::new(p, 1e-3, Integrator::Exact).unwrap();
        for k in 0..60_000u64 {
            if k == 30_000 {
                model.set_params(stiff).unwrap();
            }
            let o = model.step(road::span(&road, k, 1e-3));
            push(&mut s, k + 1, (k + 1) as f64 * 1e-3, &o);
        }
        let input = Input {
            series: s,
            params: vec![(0, p), (30_001, stiff)],
            ..Default::default()
        };
        let a = analyze(&input, &Options::default()).unwrap();
        assert!(
            a.notes
                .iter()
                .any(|n| n.contains("parameters changed at step 30001")),
            "{:?}",
            a.notes
        );
        assert_eq!(a.segments.len(), 2, "{:?}", a.excluded);
        assert_eq!(a.segments[1].params, stiff);
        for seg in &a.segments {
            for e in &seg.estimates {
                assert!(e.relative_gain_error().abs() < 1e-3, "{e:?}");
            }
        }
        let _ = RoadSpan::constant(0.0);
        let _ = road.displacement_m(0.0);
    }

    #[test]
    fn zero_road_and_too_few_states() {
        let p = Params::paper_base_case();
        let mut s = StateSeries::default();
        let o = crate::model::Outputs::default();
        for k in 1..100 {
            push(&mut s, k, k as f64 * 1e-3, &o);
        }
        let input = Input {
            series: s,
            params: vec![(0, p)],
            ..Default::default()
        };
        let err = analyze(&input, &Options::default())
            .unwrap_err()
            .to_string();
        assert!(err.contains("road displacement is 0 throughout"), "{err}");
        let input = Input {
            series: StateSeries::default(),
            params: vec![(0, p)],
            ..Default::default()
        };
        assert!(matches!(
            analyze(&input, &Options::default()),
            Err(GainError::TooFewStates { count: 0 })
        ));
    }

    #[test]
    fn h1_of_a_chirp_matches_theory_where_coherent() {
        let p = Params::paper_base_case();
        let road = road::Chirp::new(0.2, 30.0, 400.0, 0.02, road::Sweep::Logarithmic).unwrap();
        let mut model = Model::new(p, 1e-3, Integrator::Exact).unwrap();
        let mut s = StateSeries::default();
        crate::sim::run_road(&mut model, &road, 400_000, |n, t, o| push(&mut s, n, t, o));
        let hints = Hints {
            road_source: Some("chirp".into()),
            chirp: Some(road),
            ..Default::default()
        };
        let input = Input {
            series: s,
            params: vec![(0, p)],
            hints,
            ..Default::default()
        };
        let a = analyze(&input, &Options::default()).unwrap();
        assert_eq!(a.method, Method::H1, "{}", a.method_reason);
        let mut checked = 0;
        for e in a.estimates(Output::SprungDisplacement) {
            if e.coherence.unwrap() > 0.99 {
                assert!(e.relative_gain_error().abs() < 0.02, "{e:?}");
                checked += 1;
            }
        }
        assert!(checked > 20, "{checked}");
    }
}
#[cfg(test)]
mod experiment {
    use super::*;
    use crate::model::{Integrator, Model};
    use crate::road;
    #[test]
    #[ignore]
    fn iso_grid() {
        let p = Params::paper_base_case();
        for (dur, v, seg) in [
            (400.0, 20.0, None),
            (400.0, 20.0, Some(8.192)),
            (1200.0, 20.0, None),
            (400.0, 10.0, None),
        ] {
            let iso =
                road::Iso8608::new(road::RoughnessClass::from_letter("C").unwrap(), v, 7).unwrap();
            let mut model = Model::new(p, 1e-3, Integrator::Exact).unwrap();
            let mut s = StateSeries::default();
            crate::sim::run_road(&mut model, &iso, (dur * 1000.0) as u64, |n, t, o| {
                super::tests::push(&mut s, n, t, o)
            });
            let hints = Hints {
                road_source: Some("iso8608".into()),
                band_hz: Some(iso.frequency_band_hz()),
                ..Default::default()
            };
            let input = Input {
                series: s,
                params: vec![(0, p)],
                hints,
                ..Default::default()
            };
            let a = analyze(
                &input,
                &Options {
                    segment_s: seg,
                    ..Default::default()
                },
            )
            .unwrap();
            for o in Output::ALL {
                let es = a.estimates(o);
                let coh: Vec<_> = es.iter().filter(|e| e.coherence.unwrap() > 0.99).collect();
                let worst = coh
                    .iter()
                    .map(|e| e.relative_gain_error().abs())
                    .fold(0.0, f64::max);
                let wf = coh
                    .iter()
                    .max_by(|a, b| {
                        a.relative_gain_error()
                            .abs()
                            .total_cmp(&b.relative_gain_error().abs())
                    })
                    .map(|e| e.frequency_hz)
                    .unwrap_or(0.0);
                println!(
                    "iso {dur} {v} {seg:?} {}: {} of {} coherent, worst {worst:.4} at {wf:.3}",
                    o.name(),
                    coh.len(),
                    es.len()
                );
            }
        }
    }
    #[test]
    #[ignore]
    fn chirp_grid() {
        let p = Params::paper_base_case();
        for (dur, sweep, seg) in [
            (400.0, road::Sweep::Logarithmic, Some(65.536)),
            (400.0, road::Sweep::Logarithmic, Some(131.072)),
            (400.0, road::Sweep::Linear, Some(65.536)),
            (400.0, road::Sweep::Linear, Some(131.072)),
            (800.0, road::Sweep::Logarithmic, Some(131.072)),
            (800.0, road::Sweep::Logarithmic, Some(262.144)),
        ] {
            let chirp = road::Chirp::new(0.2, 30.0, dur, 0.02, sweep).unwrap();
            let mut model = Model::new(p, 1e-3, Integrator::Exact).unwrap();
            let mut s = StateSeries::default();
            crate::sim::run_road(&mut model, &chirp, (dur * 1000.0) as u64, |n, t, o| {
                super::tests::push(&mut s, n, t, o)
            });
            let hints = Hints {
                road_source: Some("chirp".into()),
                chirp: Some(chirp),
                ..Default::default()
            };
            let input = Input {
                series: s,
                params: vec![(0, p)],
                hints,
                ..Default::default()
            };
            let a = analyze(
                &input,
                &Options {
                    segment_s: seg,
                    ..Default::default()
                },
            )
            .unwrap();
            for o in Output::ALL {
                let es = a.estimates(o);
                let coh: Vec<_> = es.iter().filter(|e| e.coherence.unwrap() > 0.99).collect();
                let worst = coh
                    .iter()
                    .map(|e| e.relative_gain_error().abs())
                    .fold(0.0, f64::max);
                let wf = coh
                    .iter()
                    .max_by(|a, b| {
                        a.relative_gain_error()
                            .abs()
                            .total_cmp(&b.relative_gain_error().abs())
                    })
                    .map(|e| e.frequency_hz)
                    .unwrap_or(0.0);
                println!(
                    "{dur} {sweep:?} {seg:?} {}: {} of {} coherent, worst {worst:.4} at {wf:.3}",
                    o.name(),
                    coh.len(),
                    es.len()
                );
            }
        }
    }
}

#[cfg(test)]
mod node_like {
    use super::tests::push;
    use super::*;
    use crate::model::{Integrator, Model};
    use crate::road;

    /// A 10 s dwell (the node's old default; continuous phase, no metadata), decimated to every
    /// 2nd step: whatever is reported is right to 0.1 %, a segment settled only by the data is
    /// warned about, and the rest is left out with a reason.
    #[test]
    fn short_sweep_dwell_is_never_silently_wrong() {
        let p = Params::paper_base_case();
        let freqs = crate::road::params::DEFAULT_SWEEP_FREQUENCIES_HZ;
        let road = road::SteppedSine::new(freqs, 0.02, 10.0).unwrap();
        let mut model = Model::new(p, 1e-3, Integrator::Exact).unwrap();
        let mut s = StateSeries::default();
        let steps = (freqs.len() as f64 * 10.0 / 1e-3) as u64;
        crate::sim::run_road(&mut model, &road, steps, |n, t, o| {
            if n % 2 == 0 {
                push(&mut s, n, t, o)
            }
        });
        let input = Input {
            series: s,
            params: vec![(0, p)],
            ..Default::default()
        };
        let a = analyze(&input, &Options::default()).unwrap();
        assert_eq!(a.method, Method::SteppedSine);
        assert!(
            a.notes.iter().any(|n| n.contains("every 2 steps")),
            "{:?}",
            a.notes
        );
        for seg in &a.segments {
            assert!(
                freqs
                    .iter()
                    .any(|f| (f - seg.frequency_hz).abs() < 1e-4 * f),
                "{}",
                seg.frequency_hz
            );
            for e in &seg.estimates {
                assert!(
                    e.relative_gain_error().abs() < 1e-3,
                    "{} Hz {}: {e:?} ({:?})",
                    seg.frequency_hz,
                    e.output.name(),
                    seg.settled_by
                );
            }
        }
        eprintln!(
            "{} segments fitted, {} left out: {:?}",
            a.segments.len(),
            a.excluded.len(),
            a.excluded.iter().map(|e| &e.reason).collect::<Vec<_>>()
        );
        assert_eq!(
            a.segments.len() + a.excluded.len(),
            freqs.len(),
            "{:?}",
            a.excluded
        );
        for e in &a.excluded {
            assert!(
                e.reason.contains("too short for one settled cycle"),
                "{}",
                e.reason
            );
        }
        for seg in &a.segments {
            if matches!(seg.settled_by, SettleBy::Data { .. }) {
                let w = seg.warning.as_deref().unwrap_or_default();
                assert!(
                    w.contains("too short for the model's settle rule"),
                    "{seg:?}"
                );
            }
        }
        assert_eq!(
            a.warnings.len(),
            a.segments.iter().filter(|s| s.warning.is_some()).count()
        );
        assert!(!a.warnings.is_empty());
    }

    /// The node's default sweep (continuous phase, no metadata): every segment settles by the
    /// model, fits two or more cycles, carries no warning and is right to 1e-6.
    #[test]
    fn default_node_sweep_measures_to_1e_6() {
        let p = Params::paper_base_case();
        let freqs = crate::road::params::DEFAULT_SWEEP_FREQUENCIES_HZ;
        let dwell_s = crate::road::params::DEFAULT_SWEEP_DWELL_S;
        let road = road::SteppedSine::new(freqs, 0.02, dwell_s).unwrap();
        let mut model = Model::new(p, 1e-3, Integrator::Exact).unwrap();
        let mut s = StateSeries::default();
        let steps = (freqs.len() as f64 * dwell_s / 1e-3) as u64;
        crate::sim::run_road(&mut model, &road, steps, |n, t, o| push(&mut s, n, t, o));
        let input = Input {
            series: s,
            params: vec![(0, p)],
            ..Default::default()
        };
        let a = analyze(&input, &Options::default()).unwrap();
        assert_eq!(a.segments.len(), freqs.len(), "{:?}", a.excluded);
        assert!(a.warnings.is_empty(), "{:?}", a.warnings);
        for seg in &a.segments {
            assert_eq!(seg.settled_by, SettleBy::Model, "{seg:?}");
            assert!(seg.cycles >= 2, "{seg:?}");
            for e in &seg.estimates {
                assert!(
                    e.relative_gain_error().abs() < 1e-6,
                    "{} Hz {}: {e:?}",
                    seg.frequency_hz,
                    e.output.name()
                );
            }
        }
    }
}
