//! The optimisation the paper's title promises: the suspension stiffness Ks and damping C that
//! minimise the ISO 2631-1 Wk-weighted RMS sprung acceleration on a road, subject to limits on
//! the RMS suspension working space and the RMS dynamic tyre load; and the Pareto front between
//! comfort and road holding, with any design (the paper's recommendation of about 1 Hz and 40 %
//! damping, say) judged against it.
//!
//! The objective is evaluated either analytically ([`Objective::Analytic`]: transfer functions
//! and a [`RoadSpectrum`], microseconds per design) or by simulation ([`Objective::Simulation`]:
//! the exact-discretisation model driven over one precomputed realisation of the road, the same
//! for every design, metrics from the time series).
//!
//! The search ([`optimize`]): a log-spaced grid over the (Ks, C) range, on all cores; each
//! grid row's best C refined (below); then, between the neighbours of the best row's Ks, a
//! golden-section search over
//! ln Ks of the best feasible comfort at that Ks, itself found by scanning the C axis and
//! refining between the best feasible C's neighbours (golden section for an interior minimum,
//! bisection onto a limit where a neighbour breaks it). Nested one-dimensional searches follow
//! a constraint boundary that crosses the grid diagonally, where a zooming 2-D grid stalls. A
//! design is only ever accepted when it meets the limits. When no grid
//! design meets the limits the error says which limit, the best value any design reaches and by
//! how much it misses.
//!
//! ```
//! use quarter_car::analysis::comfort::RoadSpectrum;
//! use quarter_car::model::Params;
//! use quarter_car::optimize::{optimize, Limits, Objective, SearchRange};
//! use quarter_car::road::RoughnessClass;
//! let spectrum = RoadSpectrum::iso8608(RoughnessClass::C, 20.0).unwrap();
//! let range = SearchRange { min_ks_n_per_m: 5e3, max_ks_n_per_m: 1e5, min_c_n_s_per_m: 100.0, max_c_n_s_per_m: 1e4, points_per_axis: 21 };
//! let limits = Limits { max_rms_working_space_m: Some(0.02), max_rms_dynamic_tire_load_ratio: Some(0.4) };
//! let best = optimize(&Objective::Analytic(&spectrum), &Params::paper_base_case(), &range, &limits).unwrap();
//! assert!(best.best.metrics.rms_working_space_m <= 0.02);
//! ```
//!
//! Pure: no I/O; the grid runs on rayon's pool.

mod compare;
mod pareto;
mod simulated;

pub use compare::{compare_modes, ModeMetrics, SemiActiveSettings};
pub use pareto::{judge, pareto_front, refine_front, thin_front, Judgement};
pub use simulated::SimulatedRoad;

use rayon::prelude::*;

use crate::analysis::comfort::{analytic_metrics, ComfortError, Metrics, RoadSpectrum};
use crate::model::{ModelError, Params};

/// Golden-section iterations of each one-dimensional refinement (the bracket shrinks to
/// 0.618^40 = 4e-9 of a grid cell).
pub const GOLDEN_ITERATIONS: usize = 40;
const INV_PHI: f64 = 0.618_033_988_749_894_8;

/// A setting of the optimiser an error names, as a value: each front end says it in its own
/// words ([`Setting::name`] is the library's).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Setting {
    /// [`SearchRange::min_ks_n_per_m`].
    MinStiffness,
    /// [`SearchRange::max_ks_n_per_m`].
    MaxStiffness,
    /// [`SearchRange::min_c_n_s_per_m`].
    MinDamping,
    /// [`SearchRange::max_c_n_s_per_m`].
    MaxDamping,
    /// [`SearchRange::points_per_axis`].
    Grid,
    /// [`Limits::max_rms_working_space_m`].
    MaxWorkingSpace,
    /// [`Limits::max_rms_dynamic_tire_load_ratio`].
    MaxTireLoadRatio,
    /// The simulation step [s].
    Dt,
    /// The time before the metrics count [s].
    Settle,
    /// The simulated time [s].
    Duration,
    /// The gains a semi-active law is tuned over.
    Gains,
}

impl Setting {
    /// The library's name of the setting.
    pub fn name(self) -> &'static str {
        match self {
            Setting::MinStiffness => "min_suspension_stiffness",
            Setting::MaxStiffness => "max_suspension_stiffness",
            Setting::MinDamping => "min_suspension_damping",
            Setting::MaxDamping => "max_suspension_damping",
            Setting::Grid => "grid",
            Setting::MaxWorkingSpace => "max_rms_working_space",
            Setting::MaxTireLoadRatio => "max_rms_dynamic_tire_load_ratio",
            Setting::Dt => "dt",
            Setting::Settle => "settle",
            Setting::Duration => "duration",
            Setting::Gains => "gains",
        }
    }

    /// What a range bound or a limit is of, in words with its unit.
    pub fn quantity(self) -> &'static str {
        match self {
            Setting::MinStiffness | Setting::MaxStiffness => "suspension stiffness [N/m]",
            Setting::MinDamping | Setting::MaxDamping => "suspension damping [N s/m]",
            Setting::MaxWorkingSpace => "RMS working space [m]",
            Setting::MaxTireLoadRatio => "RMS dynamic tyre load / static load",
            other => other.name(),
        }
    }
}

impl std::fmt::Display for Setting {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// What can go wrong setting up or running an optimisation. Every variant names the values.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OptimizeError {
    /// A bound or limit is not a positive finite number.
    #[error("{setting} = {value} is invalid: it {rule}")]
    InvalidValue {
        /// Which setting.
        setting: Setting,
        /// The rejected value.
        value: f64,
        /// The rule it broke.
        rule: &'static str,
    },
    /// A search range holds no design.
    #[error("the search range of {} is empty: minimum {min} > maximum {max}", min_setting.quantity())]
    EmptyRange {
        /// The range's lower bound; the upper is [`Setting::MaxStiffness`] or
        /// [`Setting::MaxDamping`].
        min_setting: Setting,
        /// Its minimum.
        min: f64,
        /// Its maximum.
        max: f64,
    },
    /// No design in the range meets one limit.
    #[error("no design in the search range meets the {} limit of {limit_value:.6}: the best, Ks = {ks_n_per_m:.1} N/m and C = {c_n_s_per_m:.1} N s/m, reaches {best_value:.6}, missing it by {miss_percent:.1} %", limit.quantity())]
    LimitUnreachable {
        /// Which limit.
        limit: Setting,
        /// The limit.
        limit_value: f64,
        /// The best value any design reaches.
        best_value: f64,
        /// By how much it misses, in percent of the limit.
        miss_percent: f64,
        /// Where [N/m].
        ks_n_per_m: f64,
        /// Where [N s/m].
        c_n_s_per_m: f64,
    },
    /// Each limit can be met alone but no design meets both.
    #[error("no design in the search range meets both limits: the closest, Ks = {ks_n_per_m:.1} N/m and C = {c_n_s_per_m:.1} N s/m, misses the working-space limit by {working_space_miss_percent:.1} % and the dynamic tyre load limit by {tire_load_miss_percent:.1} %")]
    LimitsConflict {
        /// Miss of the working-space limit [%] (0 when met).
        working_space_miss_percent: f64,
        /// Miss of the tyre-load limit [%] (0 when met).
        tire_load_miss_percent: f64,
        /// Where [N/m].
        ks_n_per_m: f64,
        /// Where [N s/m].
        c_n_s_per_m: f64,
    },
    /// The model rejected a design or the step.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The metrics could not be computed.
    #[error(transparent)]
    Comfort(#[from] ComfortError),
}

/// Limits a design must meet; `None` is no limit.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct Limits {
    /// Largest RMS suspension working space [m].
    pub max_rms_working_space_m: Option<f64>,
    /// Largest RMS dynamic tyre load over the static load.
    pub max_rms_dynamic_tire_load_ratio: Option<f64>,
}

impl Limits {
    fn check(&self) -> Result<(), OptimizeError> {
        for (name, v) in [
            (Setting::MaxWorkingSpace, self.max_rms_working_space_m),
            (
                Setting::MaxTireLoadRatio,
                self.max_rms_dynamic_tire_load_ratio,
            ),
        ] {
            if let Some(v) = v {
                if !(v.is_finite() && v > 0.0) {
                    return Err(OptimizeError::InvalidValue {
                        setting: name,
                        value: v,
                        rule: "must be finite and greater than 0",
                    });
                }
            }
        }
        Ok(())
    }

    /// Relative excess over each limit, (value - limit) / limit, 0 where met or unlimited:
    /// (working space, tyre load).
    pub fn misses(&self, m: &Metrics) -> (f64, f64) {
        let miss = |limit: Option<f64>, v: f64| limit.map_or(0.0, |l| ((v - l) / l).max(0.0));
        (
            miss(self.max_rms_working_space_m, m.rms_working_space_m),
            miss(
                self.max_rms_dynamic_tire_load_ratio,
                m.rms_dynamic_tire_load_ratio,
            ),
        )
    }

    /// Whether the metrics meet every limit.
    pub fn met_by(&self, m: &Metrics) -> bool {
        self.misses(m) == (0.0, 0.0)
    }
}

/// The (Ks, C) rectangle searched, gridded log-spaced with `points_per_axis` per axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SearchRange {
    /// Smallest Ks [N/m].
    pub min_ks_n_per_m: f64,
    /// Largest Ks [N/m].
    pub max_ks_n_per_m: f64,
    /// Smallest C [N s/m].
    pub min_c_n_s_per_m: f64,
    /// Largest C [N s/m].
    pub max_c_n_s_per_m: f64,
    /// Grid points per axis (at least 2, or 1 for a range of one value).
    pub points_per_axis: usize,
}

impl SearchRange {
    /// Checks the range: positive finite bounds, minimum at most maximum, at least one point.
    pub fn check(&self) -> Result<(), OptimizeError> {
        for (name, v) in [
            (Setting::MinStiffness, self.min_ks_n_per_m),
            (Setting::MaxStiffness, self.max_ks_n_per_m),
            (Setting::MinDamping, self.min_c_n_s_per_m),
            (Setting::MaxDamping, self.max_c_n_s_per_m),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(OptimizeError::InvalidValue {
                    setting: name,
                    value: v,
                    rule: "must be finite and greater than 0",
                });
            }
        }
        if self.min_ks_n_per_m > self.max_ks_n_per_m {
            return Err(OptimizeError::EmptyRange {
                min_setting: Setting::MinStiffness,
                min: self.min_ks_n_per_m,
                max: self.max_ks_n_per_m,
            });
        }
        if self.min_c_n_s_per_m > self.max_c_n_s_per_m {
            return Err(OptimizeError::EmptyRange {
                min_setting: Setting::MinDamping,
                min: self.min_c_n_s_per_m,
                max: self.max_c_n_s_per_m,
            });
        }
        if self.points_per_axis == 0 {
            return Err(OptimizeError::InvalidValue {
                setting: Setting::Grid,
                value: 0.0,
                rule: "must be at least 1",
            });
        }
        Ok(())
    }

    /// The grid's Ks values [N/m], log-spaced, ends included.
    pub fn ks_values(&self) -> Vec<f64> {
        log_space(
            self.min_ks_n_per_m,
            self.max_ks_n_per_m,
            self.points_per_axis,
        )
    }

    /// The grid's C values [N s/m], log-spaced, ends included.
    pub fn c_values(&self) -> Vec<f64> {
        log_space(
            self.min_c_n_s_per_m,
            self.max_c_n_s_per_m,
            self.points_per_axis,
        )
    }
}

/// `n` log-spaced values from `lo` to `hi`, ends exact.
pub fn log_space(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    if n <= 1 || lo == hi {
        return vec![lo; n.min(1)];
    }
    let (a, b) = (lo.ln(), hi.ln());
    (0..n)
        .map(|i| match i {
            0 => lo,
            i if i + 1 == n => hi,
            i => (a + (b - a) * i as f64 / (n - 1) as f64).exp(),
        })
        .collect()
}

/// How a design's metrics are found.
#[derive(Debug, Clone, Copy)]
pub enum Objective<'a> {
    /// From the transfer functions and the road spectrum.
    Analytic(&'a RoadSpectrum),
    /// From a simulation over one realisation of the road.
    Simulation(&'a SimulatedRoad),
}

/// A design and its metrics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Design {
    /// The parameters (masses and tyre from the base set, Ks and C the design's).
    pub params: Params,
    /// Its metrics.
    pub metrics: Metrics,
}

impl Design {
    /// Ks [N/m].
    pub fn ks_n_per_m(&self) -> f64 {
        self.params.suspension_stiffness_n_per_m()
    }

    /// C [N s/m].
    pub fn c_n_s_per_m(&self) -> f64 {
        self.params.suspension_damping_n_s_per_m()
    }

    /// The comfort figure: Wk-weighted RMS sprung acceleration [m/s^2].
    pub fn comfort_m_per_s2(&self) -> f64 {
        self.metrics.wk_rms_sprung_acceleration_m_per_s2
    }

    /// The road-holding figure: RMS dynamic tyre load over static load.
    pub fn road_holding_ratio(&self) -> f64 {
        self.metrics.rms_dynamic_tire_load_ratio
    }
}

/// Evaluates one design: `base`'s masses and tyre with this Ks and C.
pub fn evaluate(
    objective: &Objective,
    base: &Params,
    ks_n_per_m: f64,
    c_n_s_per_m: f64,
) -> Result<Design, OptimizeError> {
    let params = Params::new(
        base.sprung_mass_kg(),
        base.unsprung_mass_kg(),
        ks_n_per_m,
        c_n_s_per_m,
        base.tire_stiffness_n_per_m(),
    )?;
    let metrics = match objective {
        Objective::Analytic(spectrum) => analytic_metrics(&params, spectrum),
        Objective::Simulation(road) => road.passive_metrics(&params)?,
    };
    Ok(Design { params, metrics })
}

/// Evaluates every (Ks, C) pair of the two axes on all cores; rows of C for each Ks, in order.
pub fn evaluate_axes(
    objective: &Objective,
    base: &Params,
    ks: &[f64],
    c: &[f64],
) -> Result<Vec<Design>, OptimizeError> {
    let pairs: Vec<(f64, f64)> = ks
        .iter()
        .flat_map(|&k| c.iter().map(move |&c| (k, c)))
        .collect();
    pairs
        .par_iter()
        .map(|&(k, c)| evaluate(objective, base, k, c))
        .collect()
}

/// Evaluates the whole grid of a range.
pub fn evaluate_grid(
    objective: &Objective,
    base: &Params,
    range: &SearchRange,
) -> Result<Vec<Design>, OptimizeError> {
    range.check()?;
    evaluate_axes(objective, base, &range.ks_values(), &range.c_values())
}

/// The result of [`optimize`].
#[derive(Debug, Clone, PartialEq)]
pub struct Optimum {
    /// The best design found.
    pub best: Design,
    /// The best design of the first grid.
    pub grid_best: Design,
    /// The designs of the first grid (for the Pareto front and plots).
    pub grid: Vec<Design>,
    /// Designs evaluated in all.
    pub evaluations: usize,
}

fn best_feasible<'a>(designs: &'a [Design], limits: &Limits) -> Option<(usize, &'a Design)> {
    designs
        .iter()
        .enumerate()
        .filter(|(_, d)| limits.met_by(&d.metrics))
        .min_by(|a, b| a.1.comfort_m_per_s2().total_cmp(&b.1.comfort_m_per_s2()))
}

/// The error for a grid on which no design meets the limits.
fn infeasible(designs: &[Design], limits: &Limits) -> OptimizeError {
    let min_by = |key: &dyn Fn(&Design) -> f64| {
        designs
            .iter()
            .min_by(|a, b| key(a).total_cmp(&key(b)))
            .copied()
    };
    if let Some(limit) = limits.max_rms_working_space_m {
        if let Some(d) = min_by(&|d| d.metrics.rms_working_space_m) {
            if d.metrics.rms_working_space_m > limit {
                return OptimizeError::LimitUnreachable {
                    limit: Setting::MaxWorkingSpace,
                    limit_value: limit,
                    best_value: d.metrics.rms_working_space_m,
                    miss_percent: (d.metrics.rms_working_space_m / limit - 1.0) * 100.0,
                    ks_n_per_m: d.ks_n_per_m(),
                    c_n_s_per_m: d.c_n_s_per_m(),
                };
            }
        }
    }
    if let Some(limit) = limits.max_rms_dynamic_tire_load_ratio {
        if let Some(d) = min_by(&|d| d.metrics.rms_dynamic_tire_load_ratio) {
            if d.metrics.rms_dynamic_tire_load_ratio > limit {
                return OptimizeError::LimitUnreachable {
                    limit: Setting::MaxTireLoadRatio,
                    limit_value: limit,
                    best_value: d.metrics.rms_dynamic_tire_load_ratio,
                    miss_percent: (d.metrics.rms_dynamic_tire_load_ratio / limit - 1.0) * 100.0,
                    ks_n_per_m: d.ks_n_per_m(),
                    c_n_s_per_m: d.c_n_s_per_m(),
                };
            }
        }
    }
    // Each can be met alone: the design whose larger miss is smallest.
    let worst_miss = |d: &Design| {
        let (a, b) = limits.misses(&d.metrics);
        a.max(b)
    };
    match min_by(&worst_miss) {
        Some(d) => {
            let (ws, tl) = limits.misses(&d.metrics);
            OptimizeError::LimitsConflict {
                working_space_miss_percent: ws * 100.0,
                tire_load_miss_percent: tl * 100.0,
                ks_n_per_m: d.ks_n_per_m(),
                c_n_s_per_m: d.c_n_s_per_m(),
            }
        }
        None => OptimizeError::InvalidValue {
            setting: Setting::Grid,
            value: 0.0,
            rule: "must be at least 1",
        },
    }
}

/// The grid search alone: every design of the range's grid on all cores, the best feasible one
/// as the optimum (no refinement).
pub fn grid_search(
    objective: &Objective,
    base: &Params,
    range: &SearchRange,
    limits: &Limits,
) -> Result<Optimum, OptimizeError> {
    range.check()?;
    limits.check()?;
    let grid = evaluate_grid(objective, base, range)?;
    let evaluations = grid.len();
    match best_feasible(&grid, limits) {
        Some((_, d)) => Ok(Optimum {
            best: *d,
            grid_best: *d,
            evaluations,
            grid,
        }),
        None => Err(infeasible(&grid, limits)),
    }
}

/// Finds the Ks and C in `range` minimising the Wk-weighted RMS sprung acceleration subject to
/// `limits`: the range's grid, then [`REFINEMENTS`] zoom refinements around the best feasible
/// point (see the module docs).
pub fn optimize(
    objective: &Objective,
    base: &Params,
    range: &SearchRange,
    limits: &Limits,
) -> Result<Optimum, OptimizeError> {
    let Optimum {
        grid_best,
        grid,
        mut evaluations,
        ..
    } = grid_search(objective, base, range, limits)?;
    let ks = range.ks_values();
    let c = range.c_values();
    let index = grid.iter().position(|d| *d == grid_best).unwrap_or(0);
    let evaluations_cell = std::sync::atomic::AtomicUsize::new(0);
    let count = |n: usize| {
        evaluations_cell.fetch_add(n, std::sync::atomic::Ordering::Relaxed);
    };
    let mut best = grid_best;
    let mut consider = |d: Option<Design>| {
        if let Some(d) = d {
            if d.comfort_m_per_s2() < best.comfort_m_per_s2() {
                best = d;
            }
        }
    };
    // Outer: golden section over ln Ks between the neighbours of the best grid row, of the
    // best feasible comfort over C at that Ks (the inner search).
    let inner = |ks_n_per_m: f64| -> Result<Option<Design>, OptimizeError> {
        best_c(objective, base, ks_n_per_m, &c, limits, &count)
    };
    // Every grid row refined in C first: the coarse C axis can rank the rows wrongly.
    let rows: Vec<Option<Design>> = ks.par_iter().map(|&k| inner(k)).collect::<Result<_, _>>()?;
    let mut k = index / c.len();
    let mut best_row = f64::INFINITY;
    for (i, row) in rows.iter().enumerate() {
        if let Some(d) = row {
            if d.comfort_m_per_s2() < best_row {
                best_row = d.comfort_m_per_s2();
                k = i;
            }
        }
        consider(*row);
    }
    let (lo_ks, hi_ks) = (ks[k.saturating_sub(1)], ks[(k + 1).min(ks.len() - 1)]);
    if hi_ks > lo_ks {
        let value = |d: &Option<Design>| d.map_or(f64::INFINITY, |d| d.comfort_m_per_s2());
        let (mut a, mut b) = (lo_ks.ln(), hi_ks.ln());
        let mut x1 = b - INV_PHI * (b - a);
        let mut x2 = a + INV_PHI * (b - a);
        let mut d1 = inner(x1.exp())?;
        let mut d2 = inner(x2.exp())?;
        consider(d1);
        consider(d2);
        for _ in 0..GOLDEN_ITERATIONS {
            if value(&d1) <= value(&d2) {
                b = x2;
                x2 = x1;
                d2 = d1;
                x1 = b - INV_PHI * (b - a);
                d1 = inner(x1.exp())?;
                consider(d1);
            } else {
                a = x1;
                x1 = x2;
                d1 = d2;
                x2 = a + INV_PHI * (b - a);
                d2 = inner(x2.exp())?;
                consider(d2);
            }
        }
    }
    evaluations += evaluations_cell.load(std::sync::atomic::Ordering::Relaxed);
    Ok(Optimum {
        best,
        grid_best,
        grid,
        evaluations,
    })
}

/// The best feasible design at one Ks: the C axis scanned, then refined between the best
/// feasible point's neighbours: a golden-section search for the unconstrained minimum there
/// (kept when feasible) and a bisection towards each infeasible neighbour onto the limit.
fn best_c(
    objective: &Objective,
    base: &Params,
    ks_n_per_m: f64,
    c: &[f64],
    limits: &Limits,
    count: &(dyn Fn(usize) + Sync),
) -> Result<Option<Design>, OptimizeError> {
    let row = evaluate_axes(objective, base, &[ks_n_per_m], c)?;
    count(row.len());
    let Some((i, &grid_best)) = best_feasible(&row, limits) else {
        return Ok(None);
    };
    let mut best = grid_best;
    let eval = |c_n_s_per_m: f64| {
        count(1);
        evaluate(objective, base, ks_n_per_m, c_n_s_per_m)
    };
    let (lo, hi) = (c[i.saturating_sub(1)], c[(i + 1).min(c.len() - 1)]);
    if hi > lo {
        let (mut a, mut b) = (lo.ln(), hi.ln());
        let mut x1 = b - INV_PHI * (b - a);
        let mut x2 = a + INV_PHI * (b - a);
        let mut f1 = eval(x1.exp())?;
        let mut f2 = eval(x2.exp())?;
        for _ in 0..GOLDEN_ITERATIONS {
            if f1.comfort_m_per_s2() <= f2.comfort_m_per_s2() {
                b = x2;
                x2 = x1;
                f2 = f1;
                x1 = b - INV_PHI * (b - a);
                f1 = eval(x1.exp())?;
            } else {
                a = x1;
                x1 = x2;
                f1 = f2;
                x2 = a + INV_PHI * (b - a);
                f2 = eval(x2.exp())?;
            }
        }
        for d in [f1, f2] {
            if limits.met_by(&d.metrics) && d.comfort_m_per_s2() < best.comfort_m_per_s2() {
                best = d;
            }
        }
    }
    for j in [i.checked_sub(1), Some(i + 1).filter(|&j| j < c.len())]
        .into_iter()
        .flatten()
    {
        if limits.met_by(&row[j].metrics) {
            continue;
        }
        // Bisect between the feasible c[i] and the infeasible c[j], keeping the feasible end.
        let (mut good, mut bad) = (c[i].ln(), c[j].ln());
        let mut good_design = row[i];
        for _ in 0..GOLDEN_ITERATIONS {
            let mid = 0.5 * (good + bad);
            let d = eval(mid.exp())?;
            if limits.met_by(&d.metrics) {
                good = mid;
                good_design = d;
            } else {
                bad = mid;
            }
        }
        if good_design.comfort_m_per_s2() < best.comfort_m_per_s2() {
            best = good_design;
        }
    }
    Ok(Some(best))
}

/// A semi-active law's best gain on a simulated road: the gain of `law_for(gain)` among `gains`
/// (evaluated on all cores) with the least Wk-weighted RMS acceleration that meets `limits`, or,
/// when none does, the one whose larger relative miss is least. Returns (gain, metrics, whether
/// it meets the limits).
pub fn tune_semi_active(
    road: &SimulatedRoad,
    params: &Params,
    bounds: crate::model::DamperBounds,
    law_for: impl Fn(f64) -> crate::model::DamperLaw + Sync,
    gains: &[f64],
    limits: &Limits,
) -> Result<(f64, Metrics, bool), OptimizeError> {
    let runs: Vec<(f64, Metrics)> = gains
        .par_iter()
        .map(|&g| {
            let mut model =
                crate::model::SemiActiveModel::new(*params, law_for(g), bounds, road.dt_s())?;
            Ok((g, road.run(params, |s| model.step(s))?))
        })
        .collect::<Result<_, OptimizeError>>()?;
    let feasible = runs
        .iter()
        .filter(|(_, m)| limits.met_by(m))
        .min_by(|a, b| {
            a.1.wk_rms_sprung_acceleration_m_per_s2
                .total_cmp(&b.1.wk_rms_sprung_acceleration_m_per_s2)
        });
    if let Some((g, m)) = feasible {
        return Ok((*g, *m, true));
    }
    let worst = |m: &Metrics| {
        let (a, b) = limits.misses(m);
        a.max(b)
    };
    runs.iter()
        .min_by(|a, b| worst(&a.1).total_cmp(&worst(&b.1)))
        .map(|(g, m)| (*g, *m, false))
        .ok_or(OptimizeError::InvalidValue {
            setting: Setting::Gains,
            value: 0.0,
            rule: "must not be empty",
        })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::road::RoughnessClass;

    fn range(n: usize) -> SearchRange {
        SearchRange {
            min_ks_n_per_m: 5e3,
            max_ks_n_per_m: 1e5,
            min_c_n_s_per_m: 100.0,
            max_c_n_s_per_m: 1e4,
            points_per_axis: n,
        }
    }

    #[test]
    fn log_space_ends_are_exact() {
        let v = log_space(5e3, 1e5, 7);
        assert_eq!(v.len(), 7);
        assert_eq!((v[0], v[6]), (5e3, 1e5));
        assert!(v.windows(2).all(|w| w[1] > w[0]));
        assert_eq!(log_space(3.0, 3.0, 5), vec![3.0]);
    }

    /// Requirement: the optimiser's result checked against a brute-force grid. A 401 x 401 grid
    /// over the same range finds no feasible design better than the optimum by more than
    /// 0.01 %, and the optimum meets the limits.
    #[test]
    fn optimum_beats_a_brute_force_grid() {
        let spectrum = RoadSpectrum::iso8608(RoughnessClass::C, 20.0).unwrap();
        let objective = Objective::Analytic(&spectrum);
        let base = Params::paper_base_case();
        for limits in [
            Limits {
                max_rms_working_space_m: Some(0.02),
                max_rms_dynamic_tire_load_ratio: Some(0.35),
            },
            Limits {
                max_rms_working_space_m: Some(0.012),
                max_rms_dynamic_tire_load_ratio: None,
            },
            Limits {
                max_rms_working_space_m: None,
                max_rms_dynamic_tire_load_ratio: Some(0.3),
            },
        ] {
            let opt = optimize(&objective, &base, &range(31), &limits).unwrap();
            assert!(limits.met_by(&opt.best.metrics));
            let brute = evaluate_grid(&objective, &base, &range(401)).unwrap();
            let (_, b) = best_feasible(&brute, &limits).unwrap();
            // And no better than the fine grid by more than its resolution can explain.
            assert!(opt.best.comfort_m_per_s2() >= b.comfort_m_per_s2() * (1.0 - 2e-3));
            assert!(
                opt.best.comfort_m_per_s2() <= b.comfort_m_per_s2() * (1.0 + 1e-4),
                "{limits:?}: optimum {} (Ks {}, C {}) vs brute force {} (Ks {}, C {})",
                opt.best.comfort_m_per_s2(),
                opt.best.ks_n_per_m(),
                opt.best.c_n_s_per_m(),
                b.comfort_m_per_s2(),
                b.ks_n_per_m(),
                b.c_n_s_per_m()
            );
        }
    }

    #[test]
    fn bad_ranges_and_unreachable_limits_are_explained() {
        let spectrum = RoadSpectrum::iso8608(RoughnessClass::C, 20.0).unwrap();
        let objective = Objective::Analytic(&spectrum);
        let base = Params::paper_base_case();
        let mut r = range(11);
        r.min_ks_n_per_m = 2e5;
        let err = optimize(&objective, &base, &r, &Limits::default()).unwrap_err();
        assert!(matches!(err, OptimizeError::EmptyRange { .. }), "{err}");
        assert!(err.to_string().contains("suspension stiffness"), "{err}");
        let mut r = range(11);
        r.min_c_n_s_per_m = -1.0;
        assert!(optimize(&objective, &base, &r, &Limits::default())
            .unwrap_err()
            .to_string()
            .contains("min_suspension_damping = -1"));
        // A working space nobody can meet.
        let limits = Limits {
            max_rms_working_space_m: Some(1e-4),
            max_rms_dynamic_tire_load_ratio: None,
        };
        let err = optimize(&objective, &base, &range(11), &limits).unwrap_err();
        match &err {
            OptimizeError::LimitUnreachable {
                limit,
                best_value,
                miss_percent,
                ..
            } => {
                assert!(limit.quantity().contains("working space"));
                assert!(*best_value > 1e-4 && *miss_percent > 0.0);
            }
            other => panic!("{other}"),
        }
        assert!(err.to_string().contains("missing it by"), "{err}");
        // Tight in both: each alone reachable, not together.
        let ws = evaluate_grid(&objective, &base, &range(11)).unwrap();
        let min_ws = ws
            .iter()
            .map(|d| d.metrics.rms_working_space_m)
            .fold(f64::INFINITY, f64::min);
        let min_tl = ws
            .iter()
            .map(|d| d.metrics.rms_dynamic_tire_load_ratio)
            .fold(f64::INFINITY, f64::min);
        let limits = Limits {
            max_rms_working_space_m: Some(min_ws * 1.001),
            max_rms_dynamic_tire_load_ratio: Some(min_tl * 1.001),
        };
        let err = optimize(&objective, &base, &range(11), &limits).unwrap_err();
        assert!(matches!(err, OptimizeError::LimitsConflict { .. }), "{err}");
    }

    #[test]
    fn front_is_non_dominated_and_ordered() {
        let spectrum = RoadSpectrum::iso8608(RoughnessClass::C, 20.0).unwrap();
        let objective = Objective::Analytic(&spectrum);
        let base = Params::paper_base_case();
        let grid = evaluate_grid(&objective, &base, &range(41)).unwrap();
        let front = pareto_front(&grid, Some(0.02));
        assert!(front.len() > 5);
        for w in front.windows(2) {
            assert!(w[1].comfort_m_per_s2() >= w[0].comfort_m_per_s2());
            assert!(w[1].road_holding_ratio() < w[0].road_holding_ratio());
        }
        // Every admissible design is weakly dominated by a front design.
        for d in grid
            .iter()
            .filter(|d| d.metrics.rms_working_space_m <= 0.02)
        {
            assert!(front
                .iter()
                .any(|f| f.comfort_m_per_s2() <= d.comfort_m_per_s2()
                    && f.road_holding_ratio() <= d.road_holding_ratio()));
        }
        // A front point judges as on the front; a poor design as dominated.
        let j = judge(&front, &front[front.len() / 2], &Limits::default());
        assert!(!j.dominated, "{}", j.verdict);
        let poor = evaluate(&objective, &base, 1e5, 100.0).unwrap();
        let j = judge(&front, &poor, &Limits::default());
        assert!(j.dominated, "{}", j.verdict);
    }

    #[test]
    fn refined_front_dominates_the_grid_front() {
        let spectrum = RoadSpectrum::iso8608(RoughnessClass::C, 20.0).unwrap();
        let objective = Objective::Analytic(&spectrum);
        let base = Params::paper_base_case();
        let grid = evaluate_grid(&objective, &base, &range(41)).unwrap();
        let front = pareto_front(&grid, Some(0.02));
        let exact = refine_front(&objective, &base, &range(21), Some(0.02), &front, 15).unwrap();
        assert!(exact.len() >= 10, "{}", exact.len());
        for w in exact.windows(2) {
            assert!(
                w[1].comfort_m_per_s2() >= w[0].comfort_m_per_s2()
                    && w[1].road_holding_ratio() < w[0].road_holding_ratio()
            );
        }
        // No grid design lies more than 1 % beyond the exact front (interpolated between its
        // designs, in whichever direction is well conditioned where the front is steep or flat).
        for g in &front {
            let j = judge(&exact, g, &Limits::default());
            let by_comfort = j
                .front_comfort_at_same_road_holding_m_per_s2
                .is_some_and(|c| c <= g.comfort_m_per_s2() * 1.01);
            let by_holding = j
                .front_road_holding_at_same_comfort
                .is_some_and(|h| h <= g.road_holding_ratio() * 1.01);
            assert!(
                by_comfort || by_holding,
                "grid ({}, {}) beyond the exact front: {j:?}",
                g.comfort_m_per_s2(),
                g.road_holding_ratio()
            );
        }
    }

    #[test]
    fn simulated_objective_agrees_with_the_analytic_one() {
        let road = crate::road::Iso8608::new(RoughnessClass::C, 20.0, 5).unwrap();
        let sim = SimulatedRoad::new(&road, 2e-3, 300.0, 20.0).unwrap();
        let spectrum = RoadSpectrum::iso8608(RoughnessClass::C, 20.0).unwrap();
        let base = Params::paper_base_case();
        for (ks, c) in [(12_000.0, 1500.0), (30_000.0, 800.0)] {
            let a = evaluate(&Objective::Analytic(&spectrum), &base, ks, c).unwrap();
            let s = evaluate(&Objective::Simulation(&sim), &base, ks, c).unwrap();
            let e = s.comfort_m_per_s2() / a.comfort_m_per_s2() - 1.0;
            assert!(
                e.abs() < 0.03,
                "Ks {ks} C {c}: simulated {} analytic {}",
                s.comfort_m_per_s2(),
                a.comfort_m_per_s2()
            );
        }
    }
}
