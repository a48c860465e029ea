//! `quarter-car optimize` and `quarter-car metrics`: ride comfort and road holding on ISO 8608
//! roads (or the paper's sines), the Ks and C that minimise the Wk-weighted RMS acceleration
//! under the user's limits, the Pareto front with the paper's recommendation judged on it, and
//! the semi-active skyhook and groundhook dampers against the optimised passive one.

use std::io::Write;
use std::time::Instant;

use anyhow::{anyhow, bail, Context, Result};
use clap::{Args, ValueEnum};
use serde_json::{json, Value};

use quarter_car::analysis::comfort::{analytic_metrics, Metrics, RoadSpectrum};
use quarter_car::model::{DamperBounds, DamperLaw, Params, SemiActiveModel, SuspensionMode};
use quarter_car::optimize::{
    evaluate, grid_search, judge, log_space, optimize, pareto_front, refine_front, thin_front,
    tune_semi_active, Design, Judgement, Limits, Objective, OptimizeError, SearchRange,
    SimulatedRoad,
};
use quarter_car::road::Iso8608;

use crate::cli::{frequency_grid, FormatArgs, ParamArgs};

/// The road the metrics are taken on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum RoadKind {
    /// An ISO 8608 random road of a class at a speed.
    Iso8608,
    /// The paper's sine roads, each frequency run separately (metrics averaged over them).
    Sines,
}

/// The road options.
#[derive(Debug, Clone, Args)]
pub struct RoadArgs {
    /// Road: an ISO 8608 random road, or the paper's sines.
    #[arg(long, value_enum, default_value_t = RoadKind::Iso8608)]
    pub road: RoadKind,
    /// ISO 8608 roughness class, A (very good) to H.
    #[arg(long, value_name = "A..H", default_value = "C")]
    pub road_class: String,
    /// Vehicle speed [m/s].
    #[arg(
        long,
        value_name = "M_PER_S",
        default_value_t = 20.0,
        allow_negative_numbers = true
    )]
    pub speed: f64,
    /// Seed of the ISO 8608 road's realisation (simulations only).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Sine amplitude [m] (--road sines).
    #[arg(
        long,
        value_name = "M",
        default_value_t = 0.02,
        allow_negative_numbers = true
    )]
    pub amplitude: f64,
    /// Sine frequencies [Hz] (--road sines), comma-separated [default: 0.5 to 25 in steps of 0.5,
    /// the paper's range].
    #[arg(
        long,
        value_name = "HZ",
        value_delimiter = ',',
        allow_negative_numbers = true
    )]
    pub frequencies: Vec<f64>,
}

/// The checked road.
struct CheckedRoad {
    spectrum: RoadSpectrum,
    iso: Option<Iso8608>,
    json: Value,
    label: String,
}

impl RoadArgs {
    fn check(&self) -> Result<CheckedRoad> {
        match self.road {
            RoadKind::Iso8608 => {
                let class = crate::cli::road_class_arg(&self.road_class)?;
                if !(self.speed.is_finite() && self.speed > 0.0) {
                    bail!("--speed {} is invalid: the vehicle speed must be finite and greater than 0 m/s", self.speed);
                }
                let spectrum =
                    RoadSpectrum::iso8608(class, self.speed).context("ISO 8608 spectrum")?;
                let iso = Iso8608::new(class, self.speed, self.seed).context("ISO 8608 road")?;
                let (lo, hi) = iso.frequency_band_hz();
                let json = json!({
                    "kind": "iso8608",
                    "class": class.letter(),
                    "reference_psd_m3": class.reference_psd_m3(),
                    "vehicle_speed_m_per_s": self.speed,
                    "seed": self.seed,
                    "rms_m": spectrum.mean_square_m2().sqrt(),
                    "band_hz": [lo, hi],
                });
                let label = format!("ISO 8608 class {} at {} m/s", class.letter(), self.speed);
                Ok(CheckedRoad {
                    spectrum,
                    iso: Some(iso),
                    json,
                    label,
                })
            }
            RoadKind::Sines => {
                let frequencies = if self.frequencies.is_empty() {
                    frequency_grid(
                        0.5,
                        25.0,
                        0.5,
                        ["--frequencies", "--frequencies", "--frequencies"],
                    )?
                } else {
                    self.frequencies.clone()
                };
                if let Some(f) = frequencies.iter().find(|f| !(f.is_finite() && **f > 0.0)) {
                    bail!("--frequencies {f} is invalid: every frequency must be finite and greater than 0 Hz");
                }
                if !(self.amplitude.is_finite() && self.amplitude > 0.0) {
                    bail!(
                        "--amplitude {} is invalid: it must be finite and greater than 0 m",
                        self.amplitude
                    );
                }
                let spectrum = RoadSpectrum::sines(self.amplitude, &frequencies)?;
                let json = json!({ "kind": "sines", "amplitude_m": self.amplitude, "frequencies_hz": frequencies });
                let label = format!(
                    "{} sines of {} m, {}..{} Hz",
                    frequencies.len(),
                    self.amplitude,
                    frequencies[0],
                    frequencies[frequencies.len() - 1]
                );
                Ok(CheckedRoad {
                    spectrum,
                    iso: None,
                    json,
                    label,
                })
            }
        }
    }
}

/// How the objective is evaluated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Method {
    /// From the transfer functions and the road spectrum (exact, fast).
    Analytic,
    /// By simulating every design over one realisation of the road (ISO 8608 only).
    Simulation,
}

/// Simulation options.
#[derive(Debug, Clone, Args)]
pub struct SimArgs {
    /// Simulation step [s] (below 0.005 s for the Wk filter).
    #[arg(
        long,
        value_name = "S",
        default_value_t = 0.002,
        allow_negative_numbers = true
    )]
    pub dt: f64,
    /// Simulated time per design [s].
    #[arg(
        long,
        value_name = "S",
        default_value_t = 120.0,
        allow_negative_numbers = true
    )]
    pub duration: f64,
    /// Time before the metrics start counting [s].
    #[arg(
        long,
        value_name = "S",
        default_value_t = 10.0,
        allow_negative_numbers = true
    )]
    pub settle: f64,
}

/// Semi-active damper options.
#[derive(Debug, Clone, Args)]
pub struct SemiActiveArgs {
    /// Least damping of the controllable damper [N s/m].
    #[arg(
        long,
        value_name = "N_S_PER_M",
        default_value_t = 300.0,
        allow_negative_numbers = true
    )]
    pub min_damping: f64,
    /// Most damping of the controllable damper [N s/m].
    #[arg(
        long,
        value_name = "N_S_PER_M",
        default_value_t = 5000.0,
        allow_negative_numbers = true
    )]
    pub max_damping: f64,
    /// Ideal sky damping c_sky of the skyhook law [N s/m].
    #[arg(
        long,
        value_name = "N_S_PER_M",
        default_value_t = 2500.0,
        allow_negative_numbers = true
    )]
    pub sky_damping: f64,
    /// Ideal ground damping c_gnd of the groundhook law [N s/m].
    #[arg(
        long,
        value_name = "N_S_PER_M",
        default_value_t = 2500.0,
        allow_negative_numbers = true
    )]
    pub ground_damping: f64,
}

impl SemiActiveArgs {
    /// The checked bounds and the law of `kind`; errors name the options.
    pub fn mode(&self, kind: SuspensionKind) -> Result<SuspensionMode> {
        let bounds = DamperBounds {
            min_n_s_per_m: self.min_damping,
            max_n_s_per_m: self.max_damping,
        };
        bounds.check().map_err(damper_option_names)?;
        let law = match kind {
            SuspensionKind::Passive => return Ok(SuspensionMode::Passive),
            SuspensionKind::Skyhook => DamperLaw::Skyhook {
                sky_damping_n_s_per_m: self.sky_damping,
            },
            SuspensionKind::Groundhook => DamperLaw::Groundhook {
                ground_damping_n_s_per_m: self.ground_damping,
            },
        };
        law.check().map_err(damper_option_names)?;
        Ok(SuspensionMode::SemiActive { law, bounds })
    }
}

/// The damper of a batch run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SuspensionKind {
    /// The constant damping C.
    Passive,
    /// A controllable damper following the clipped skyhook law (stepped by RK4).
    Skyhook,
    /// A controllable damper following the clipped groundhook law (stepped by RK4).
    Groundhook,
}

/// The damper of `simulate` and `simulate-road`: passive, or semi-active with these settings.
#[derive(Debug, Clone, Args)]
pub struct SuspensionArgs {
    /// Damper: the constant C, or a semi-active damper between --min-damping and
    /// --max-damping (C then unused; always stepped by RK4, as the law depends on the state).
    #[arg(long, value_enum, default_value_t = SuspensionKind::Passive)]
    pub suspension: SuspensionKind,
    #[command(flatten)]
    pub damper: SemiActiveArgs,
}

impl SuspensionArgs {
    /// The checked mode; errors name the options.
    pub fn mode(&self) -> Result<SuspensionMode> {
        self.damper.mode(self.suspension)
    }
}

/// The mode as recordings' metadata and `--json` give it.
pub fn mode_json(mode: &SuspensionMode) -> Value {
    match mode {
        SuspensionMode::Passive => json!({ "mode": "passive" }),
        SuspensionMode::SemiActive { law, bounds } => {
            let (key, gain) = match *law {
                DamperLaw::Skyhook {
                    sky_damping_n_s_per_m: g,
                }
                | DamperLaw::ActiveSkyhook {
                    sky_damping_n_s_per_m: g,
                }
                | DamperLaw::IdealSkyhook {
                    sky_damping_n_s_per_m: g,
                } => ("sky_damping_n_s_per_m", g),
                DamperLaw::Groundhook {
                    ground_damping_n_s_per_m: g,
                } => ("ground_damping_n_s_per_m", g),
            };
            json!({ "mode": law.name(), "min_damping_n_s_per_m": bounds.min_n_s_per_m, "max_damping_n_s_per_m": bounds.max_n_s_per_m, key: gain })
        }
        SuspensionMode::ClosedLoop(quarter_car::model::ClosedLoop::SemiActive { bounds }) => {
            json!({ "mode": "semi_active", "min_damping_n_s_per_m": bounds.min_n_s_per_m, "max_damping_n_s_per_m": bounds.max_n_s_per_m })
        }
        SuspensionMode::ClosedLoop(kind) => json!({ "mode": kind.name() }),
    }
}

/// Checks that `mode` with `params` steps stably at `dt_s`; the error names the option at
/// fault (--max-damping, or --dt).
pub fn check_mode(
    mode: &SuspensionMode,
    params: &Params,
    dt_s: f64,
    passive_integrator: quarter_car::model::Integrator,
) -> Result<()> {
    mode.check(params, dt_s, passive_integrator)
        .map_err(|e| match e {
            quarter_car::model::ModelError::UnstableDamper { .. } => damper_option_names(e),
            e => anyhow!("--dt: {e}"),
        })
}

/// The model's damper parameter names in an error, as this CLI's options.
fn damper_option_names(e: quarter_car::model::ModelError) -> anyhow::Error {
    anyhow!(
        "{}",
        e.to_string()
            .replace("min_damping", "--min-damping")
            .replace("max_damping", "--max-damping")
            .replace("sky_damping", "--sky-damping")
            .replace("ground_damping", "--ground-damping")
    )
}

/// `quarter-car optimize`.
#[derive(Debug, Args)]
pub struct OptimizeArgs {
    /// Masses and tyre (fixed); Ks and C given here are the reference design, judged beside the
    /// paper's recommendation.
    #[command(flatten)]
    pub params: ParamArgs,
    #[command(flatten)]
    pub road: RoadArgs,
    /// Largest RMS suspension working space y2 - y1 [m]; `none` for no limit [default: 0.03 on
    /// ISO 8608 roads, none on the paper's sines].
    #[arg(long, value_name = "M|none")]
    pub max_working_space: Option<String>,
    /// Largest RMS dynamic tyre load over the static load (m1 + m2) g; `none` for no limit
    /// [default: 0.333333 on ISO 8608 roads (the static load 3 standard deviations of the
    /// dynamic load), none on the paper's sines (whose 2 cm at up to 25 Hz lift any wheel)].
    #[arg(long, value_name = "RATIO|none")]
    pub max_tire_load_ratio: Option<String>,
    /// Smallest suspension stiffness searched [N/m].
    #[arg(
        long,
        value_name = "N_PER_M",
        default_value_t = 5000.0,
        allow_negative_numbers = true
    )]
    pub ks_min: f64,
    /// Largest suspension stiffness searched [N/m].
    #[arg(
        long,
        value_name = "N_PER_M",
        default_value_t = 100_000.0,
        allow_negative_numbers = true
    )]
    pub ks_max: f64,
    /// Smallest damping searched [N s/m].
    #[arg(
        long,
        value_name = "N_S_PER_M",
        default_value_t = 100.0,
        allow_negative_numbers = true
    )]
    pub c_min: f64,
    /// Largest damping searched [N s/m].
    #[arg(
        long,
        value_name = "N_S_PER_M",
        default_value_t = 10_000.0,
        allow_negative_numbers = true
    )]
    pub c_max: f64,
    /// Grid points per axis (log-spaced) before refinement (with --method simulation, 21 is
    /// plenty: each row's refinement costs about 150 simulations).
    #[arg(long, value_name = "N", default_value_t = 61)]
    pub grid: usize,
    /// Stop at the best grid design (no refinement).
    #[arg(long)]
    pub no_refine: bool,
    /// How designs are evaluated.
    #[arg(long, value_enum, default_value_t = Method::Analytic)]
    pub method: Method,
    #[command(flatten)]
    pub sim: SimArgs,
    /// Pareto front points listed (evenly thinned; analytically at least 30 are traced).
    #[arg(long, value_name = "N", default_value_t = 20)]
    pub front_points: usize,
    /// Write the Pareto plot (SVG) here.
    #[arg(long, value_name = "PATH")]
    pub plot: Option<std::path::PathBuf>,
    /// Skip the semi-active comparison (simulated; ISO 8608 roads only).
    #[arg(long)]
    pub no_semi_active: bool,
    #[command(flatten)]
    pub semi_active: SemiActiveArgs,
    #[command(flatten)]
    pub format: FormatArgs,
}

/// `quarter-car metrics`.
#[derive(Debug, Args)]
pub struct MetricsArgs {
    #[command(flatten)]
    pub params: ParamArgs,
    #[command(flatten)]
    pub road: RoadArgs,
    #[command(flatten)]
    pub sim: SimArgs,
    #[command(flatten)]
    pub semi_active: SemiActiveArgs,
    /// Take the metrics of a recording's states instead (an MCAP file of `simulate --out` or the
    /// node); the car is the recording's first parameter set, else the parameter options. The
    /// first --settle seconds are skipped.
    #[arg(long, value_name = "MCAP")]
    pub recording: Option<std::path::PathBuf>,
    /// The QuarterCarState topic of --recording [default: the first].
    #[arg(long, value_name = "TOPIC", requires = "recording")]
    pub topic: Option<String>,
    /// Print one JSON document on stdout.
    #[arg(long)]
    pub json: bool,
}

fn limit(text: &str, option: &str) -> Result<Option<f64>> {
    if text.trim().eq_ignore_ascii_case("none") {
        return Ok(None);
    }
    let v: f64 = text
        .trim()
        .parse()
        .map_err(|_| anyhow!("{option} {text:?} is invalid: expected a number or `none`"))?;
    if !(v.is_finite() && v > 0.0) {
        bail!("{option} {v} is invalid: it must be finite and greater than 0 (or `none`)");
    }
    Ok(Some(v))
}

/// Rewrites the library's names into this command's options.
fn explain(e: OptimizeError) -> anyhow::Error {
    let hint = match &e {
        OptimizeError::EmptyRange { quantity, .. } if quantity.contains("stiffness") => {
            " (--ks-min > --ks-max)"
        }
        OptimizeError::EmptyRange { .. } => " (--c-min > --c-max)",
        OptimizeError::LimitUnreachable { limit, .. } if limit.contains("working") => {
            " (relax --max-working-space or widen the search range)"
        }
        OptimizeError::LimitUnreachable { .. } => {
            " (relax --max-tire-load-ratio or widen the search range)"
        }
        OptimizeError::LimitsConflict { .. } => {
            " (relax --max-working-space or --max-tire-load-ratio)"
        }
        _ => "",
    };
    let text = e
        .to_string()
        .replace("min_suspension_stiffness", "--ks-min")
        .replace("max_suspension_stiffness", "--ks-max")
        .replace("min_suspension_damping", "--c-min")
        .replace("max_suspension_damping", "--c-max")
        .replace("grid = 0", "--grid 0");
    anyhow!("{text}{hint}")
}

/// The metrics of one time series, as `metrics --recording` and `simulate --road iso8608` print them.
pub fn print_metrics(m: &Metrics) {
    println!(
        "  Wk-weighted RMS sprung acceleration  {:.4} m/s^2 ({})",
        m.wk_rms_sprung_acceleration_m_per_s2,
        m.comfort_rating()
    );
    println!(
        "  RMS sprung acceleration              {:.4} m/s^2",
        m.rms_sprung_acceleration_m_per_s2
    );
    println!(
        "  RMS dynamic tyre load / static load  {:.4}",
        m.rms_dynamic_tire_load_ratio
    );
    println!(
        "  RMS working space                    {:.5} m",
        m.rms_working_space_m
    );
    println!(
        "  peaks: acceleration {:.4} m/s^2, tyre load ratio {:.4}, working space {:.5} m",
        m.peak_sprung_acceleration_m_per_s2.unwrap_or(f64::NAN),
        m.peak_dynamic_tire_load_ratio.unwrap_or(f64::NAN),
        m.peak_working_space_m.unwrap_or(f64::NAN)
    );
}

/// The metrics as `--json` gives them.
pub fn metrics_json(m: &Metrics) -> Value {
    json!({
        "wk_rms_sprung_acceleration_m_per_s2": m.wk_rms_sprung_acceleration_m_per_s2,
        "comfort_rating": m.comfort_rating(),
        "rms_sprung_acceleration_m_per_s2": m.rms_sprung_acceleration_m_per_s2,
        "rms_dynamic_tire_load_ratio": m.rms_dynamic_tire_load_ratio,
        "rms_working_space_m": m.rms_working_space_m,
        "peak_sprung_acceleration_m_per_s2": m.peak_sprung_acceleration_m_per_s2,
        "peak_dynamic_tire_load_ratio": m.peak_dynamic_tire_load_ratio,
        "peak_working_space_m": m.peak_working_space_m,
    })
}

fn design_json(d: &Design) -> Value {
    json!({
        "suspension_stiffness_n_per_m": d.ks_n_per_m(),
        "suspension_damping_n_s_per_m": d.c_n_s_per_m(),
        "natural_frequency_hz": d.params.natural_frequency_hz(),
        "damping_ratio": d.params.damping_ratio(),
        "metrics": metrics_json(&d.metrics),
    })
}

/// How `d` compares with the optimum, in percent: (Wk RMS, tyre load, working space) changes.
fn versus(d: &Design, optimum: &Design) -> (f64, f64, f64) {
    let (a, b) = (d.metrics, optimum.metrics);
    (
        (a.wk_rms_sprung_acceleration_m_per_s2 / b.wk_rms_sprung_acceleration_m_per_s2 - 1.0)
            * 100.0,
        (a.rms_dynamic_tire_load_ratio / b.rms_dynamic_tire_load_ratio - 1.0) * 100.0,
        (a.rms_working_space_m / b.rms_working_space_m - 1.0) * 100.0,
    )
}

fn versus_text(d: &Design, optimum: &Design) -> String {
    let (c, t, w) = versus(d, optimum);
    format!("against the optimum: Wk RMS {c:+.1} %, dynamic tyre load {t:+.1} %, working space {w:+.1} %")
}

fn judgement_json(j: &Judgement, optimum: &Design) -> Value {
    let (c, t, w) = versus(&j.design, optimum);
    json!({
        "wk_rms_vs_optimum_percent": c,
        "tire_load_vs_optimum_percent": t,
        "working_space_vs_optimum_percent": w,
        "design": design_json(&j.design),
        "meets_limits": j.meets_limits,
        "dominated": j.dominated,
        "front_comfort_at_same_road_holding_m_per_s2": j.front_comfort_at_same_road_holding_m_per_s2,
        "front_road_holding_at_same_comfort": j.front_road_holding_at_same_comfort,
        "verdict": j.verdict,
    })
}

use crate::cli::print_json;

/// One semi-active comparison row.
struct ModeMetrics {
    mode: &'static str,
    damping: String,
    metrics: Metrics,
}

/// Simulates the passive `params` and the skyhook and groundhook dampers with the same spring
/// over the same road realisation.
fn compare_modes(
    params: &Params,
    sim: &SimulatedRoad,
    sa: &SemiActiveArgs,
    limits: Option<&Limits>,
) -> Result<Vec<ModeMetrics>> {
    let bounds = DamperBounds {
        min_n_s_per_m: sa.min_damping,
        max_n_s_per_m: sa.max_damping,
    };
    let named = damper_option_names;
    let passive = sim.passive_metrics(params).map_err(explain)?;
    let mut rows = vec![ModeMetrics {
        mode: "passive",
        damping: format!("C = {:.1} N s/m", params.suspension_damping_n_s_per_m()),
        metrics: passive,
    }];
    for (mode, law) in [
        (
            "skyhook",
            DamperLaw::Skyhook {
                sky_damping_n_s_per_m: sa.sky_damping,
            },
        ),
        (
            "groundhook",
            DamperLaw::Groundhook {
                ground_damping_n_s_per_m: sa.ground_damping,
            },
        ),
    ] {
        let mut model = SemiActiveModel::new(*params, law, bounds, sim.dt_s()).map_err(named)?;
        let metrics = sim.run(params, |s| model.step(s)).map_err(explain)?;
        let gain = match law {
            DamperLaw::Skyhook {
                sky_damping_n_s_per_m,
            }
            | DamperLaw::ActiveSkyhook {
                sky_damping_n_s_per_m,
            }
            | DamperLaw::IdealSkyhook {
                sky_damping_n_s_per_m,
            } => sky_damping_n_s_per_m,
            DamperLaw::Groundhook {
                ground_damping_n_s_per_m,
            } => ground_damping_n_s_per_m,
        };
        rows.push(ModeMetrics {
            mode,
            damping: format!(
                "c in {:.0}..{:.0} N s/m, gain {:.0} N s/m",
                sa.min_damping, sa.max_damping, gain
            ),
            metrics,
        });
    }
    if let Some(limits) = limits {
        // Skyhook with its gain tuned for comfort under the same limits as the passive optimum.
        let gains = log_space(100.0, 20_000.0, 16);
        let (gain, metrics, met) = tune_semi_active(
            sim,
            params,
            bounds,
            |g| DamperLaw::Skyhook {
                sky_damping_n_s_per_m: g,
            },
            &gains,
            limits,
        )
        .map_err(explain)?;
        rows.push(ModeMetrics {
            mode: "skyhook_tuned",
            damping: format!(
                "c in {:.0}..{:.0} N s/m, gain {:.0} N s/m (best of 16 gains 100..20000 {})",
                sa.min_damping,
                sa.max_damping,
                gain,
                if met {
                    "meeting the limits"
                } else {
                    "- none meets the limits: least miss"
                }
            ),
            metrics,
        });
    }
    Ok(rows)
}

fn modes_json(rows: &[ModeMetrics], limits: Option<&Limits>) -> Value {
    let passive = rows[0].metrics;
    Value::Array(
        rows.iter()
            .map(|r| {
                json!({
                    "mode": r.mode,
                    "damping": r.damping,
                    "metrics": metrics_json(&r.metrics),
                    "meets_limits": limits.map(|l| l.met_by(&r.metrics)),
                    "wk_rms_change_vs_passive_percent": (r.metrics.wk_rms_sprung_acceleration_m_per_s2 / passive.wk_rms_sprung_acceleration_m_per_s2 - 1.0) * 100.0,
                    "tire_load_change_vs_passive_percent": (r.metrics.rms_dynamic_tire_load_ratio / passive.rms_dynamic_tire_load_ratio - 1.0) * 100.0,
                    "working_space_change_vs_passive_percent": (r.metrics.rms_working_space_m / passive.rms_working_space_m - 1.0) * 100.0,
                })
            })
            .collect(),
    )
}

fn print_modes(rows: &[ModeMetrics]) {
    let passive = rows[0].metrics;
    println!(
        "  {:<13} {:>12} {:>9} {:>11} {:>9} {:>11} {:>9}   damper",
        "mode", "Wk RMS m/s2", "change", "tyre ratio", "change", "work. sp. m", "change"
    );
    for r in rows {
        let m = r.metrics;
        println!(
            "  {:<13} {:>12.4} {:>8.1}% {:>11.4} {:>8.1}% {:>11.5} {:>8.1}%   {}",
            r.mode,
            m.wk_rms_sprung_acceleration_m_per_s2,
            (m.wk_rms_sprung_acceleration_m_per_s2 / passive.wk_rms_sprung_acceleration_m_per_s2
                - 1.0)
                * 100.0,
            m.rms_dynamic_tire_load_ratio,
            (m.rms_dynamic_tire_load_ratio / passive.rms_dynamic_tire_load_ratio - 1.0) * 100.0,
            m.rms_working_space_m,
            (m.rms_working_space_m / passive.rms_working_space_m - 1.0) * 100.0,
            r.damping
        );
    }
}

fn simulated_road(road: &CheckedRoad, sim: &SimArgs) -> Result<SimulatedRoad> {
    let iso = road.iso.as_ref().ok_or_else(|| anyhow!("simulation needs --road iso8608 (sine roads are evaluated exactly by the analytic method)"))?;
    SimulatedRoad::new(iso, sim.dt, sim.duration, sim.settle).map_err(|e| {
        anyhow!(
            "{}",
            e.to_string()
                .replace("dt =", "--dt")
                .replace("duration =", "--duration")
                .replace("settle =", "--settle")
        )
    })
}

/// The paper's recommendation: 1 Hz by its design rule and 40 % damping.
fn paper_recommendation(base: &Params) -> Result<Params> {
    Params::from_design(
        base.sprung_mass_kg(),
        base.unsprung_mass_kg(),
        base.tire_stiffness_n_per_m(),
        1.0,
        0.4,
    )
    .map_err(|e| {
        anyhow!("the paper's recommendation (1 Hz, 40 %) is not reachable with this car: {e}")
    })
}

/// `quarter-car optimize`.
pub fn optimize_command(args: &OptimizeArgs) -> Result<()> {
    let reference = args.params.params()?;
    let road = args.road.check()?;
    let default_limit = |iso: &'static str| if road.iso.is_some() { iso } else { "none" };
    let limits = Limits {
        max_rms_working_space_m: limit(
            args.max_working_space
                .as_deref()
                .unwrap_or(default_limit("0.03")),
            "--max-working-space",
        )?,
        max_rms_dynamic_tire_load_ratio: limit(
            args.max_tire_load_ratio
                .as_deref()
                .unwrap_or(default_limit("0.333333")),
            "--max-tire-load-ratio",
        )?,
    };
    let range = SearchRange {
        min_ks_n_per_m: args.ks_min,
        max_ks_n_per_m: args.ks_max,
        min_c_n_s_per_m: args.c_min,
        max_c_n_s_per_m: args.c_max,
        points_per_axis: args.grid,
    };
    range.check().map_err(explain)?;
    let start = Instant::now();
    let spinner = crate::cli_progress::spinner("optimize");
    spinner.set_message(format!(
        "searching a {n} x {n} grid of Ks and C",
        n = range.points_per_axis
    ));
    let sim = match args.method {
        Method::Simulation => Some(simulated_road(&road, &args.sim)?),
        Method::Analytic => None,
    };
    let objective = match &sim {
        Some(s) => Objective::Simulation(s),
        None => Objective::Analytic(&road.spectrum),
    };
    let optimum = if args.no_refine {
        grid_search(&objective, &reference, &range, &limits)
    } else {
        optimize(&objective, &reference, &range, &limits)
    }
    .map_err(explain)?;
    let wall_s = start.elapsed().as_secs_f64();
    let grid_front = pareto_front(&optimum.grid, limits.max_rms_working_space_m);
    // Analytically the front is traced exactly (epsilon constraint on the tyre load); by
    // simulation that would cost a full optimisation per point, so the grid's front stands.
    spinner.set_message("tracing the Pareto front");
    let front = match args.method {
        Method::Analytic => {
            let coarse = SearchRange {
                points_per_axis: range.points_per_axis.min(31),
                ..range
            };
            refine_front(
                &objective,
                &reference,
                &coarse,
                limits.max_rms_working_space_m,
                &grid_front,
                args.front_points.max(30),
            )
            .map_err(explain)?
        }
        Method::Simulation => grid_front.clone(),
    };
    let listed = thin_front(&front, args.front_points.max(2));
    let paper = paper_recommendation(&reference)?;
    let paper_design = evaluate(
        &objective,
        &reference,
        paper.suspension_stiffness_n_per_m(),
        paper.suspension_damping_n_s_per_m(),
    )
    .map_err(explain)?;
    let reference_design = evaluate(
        &objective,
        &reference,
        reference.suspension_stiffness_n_per_m(),
        reference.suspension_damping_n_s_per_m(),
    )
    .map_err(explain)?;
    let paper_judgement = judge(&front, &paper_design, &limits);
    let optimum_judgement = judge(&front, &optimum.best, &limits);
    let reference_judgement = judge(&front, &reference_design, &limits);
    let modes = match (&road.iso, args.no_semi_active) {
        (Some(_), false) => {
            spinner.set_message("simulating the semi-active dampers");
            let s = match &sim {
                Some(s) => s.clone(),
                None => simulated_road(&road, &args.sim)?,
            };
            Some(compare_modes(
                &optimum.best.params,
                &s,
                &args.semi_active,
                Some(&limits),
            )?)
        }
        _ => None,
    };
    spinner.finish_and_clear();
    if let Some(path) = &args.plot {
        let verdict = format!(
            "{}; {}",
            paper_judgement.verdict,
            versus_text(&paper_design, &optimum.best)
        );
        let svg = pareto_svg(
            &optimum.grid,
            &front,
            &optimum.best,
            &paper_judgement,
            &verdict,
            &reference_design,
            &limits,
            &road.label,
        );
        std::fs::write(path, svg)
            .with_context(|| format!("writing the plot {}", path.display()))?;
    }
    if args.format.json {
        return print_json(&json!({
            "road": road.json,
            "method": match args.method { Method::Analytic => "analytic", Method::Simulation => "simulation" },
            "simulation": sim.as_ref().map(|_| json!({ "dt_s": args.sim.dt, "duration_s": args.sim.duration, "settle_s": args.sim.settle })),
            "car": { "sprung_mass_kg": reference.sprung_mass_kg(), "unsprung_mass_kg": reference.unsprung_mass_kg(), "tire_stiffness_n_per_m": reference.tire_stiffness_n_per_m(), "static_tire_load_n": reference.static_tire_load_n() },
            "limits": { "max_rms_working_space_m": limits.max_rms_working_space_m, "max_rms_dynamic_tire_load_ratio": limits.max_rms_dynamic_tire_load_ratio },
            "search_range": {
                "min_suspension_stiffness_n_per_m": range.min_ks_n_per_m, "max_suspension_stiffness_n_per_m": range.max_ks_n_per_m,
                "min_suspension_damping_n_s_per_m": range.min_c_n_s_per_m, "max_suspension_damping_n_s_per_m": range.max_c_n_s_per_m,
                "grid_points_per_axis": range.points_per_axis,
            },
            "optimum": design_json(&optimum.best),
            "grid_optimum": design_json(&optimum.grid_best),
            "evaluations": optimum.evaluations,
            "refined": !args.no_refine,
            "threads": rayon::current_num_threads(),
            "wall_time_s": wall_s,
            "pareto_front": listed.iter().map(design_json).collect::<Vec<_>>(),
            "pareto_front_size": front.len(),
            "pareto_front_exact": args.method == Method::Analytic,
            "paper_recommendation": judgement_json(&paper_judgement, &optimum.best),
            "optimum_on_front": judgement_json(&optimum_judgement, &optimum.best),
            "reference_design": judgement_json(&reference_judgement, &optimum.best),
            "semi_active": modes.as_ref().map(|m| modes_json(m, Some(&limits))),
            "plot": args.plot.as_ref().map(|p| p.display().to_string()),
        }));
    }
    if args.format.csv {
        let mut out = std::io::stdout().lock();
        writeln!(out, "suspension_stiffness_n_per_m,suspension_damping_n_s_per_m,natural_frequency_hz,damping_ratio,wk_rms_sprung_acceleration_m_per_s2,rms_dynamic_tire_load_ratio,rms_working_space_m,rms_sprung_acceleration_m_per_s2")?;
        for d in &listed {
            let m = d.metrics;
            writeln!(
                out,
                "{},{},{},{},{},{},{},{}",
                d.ks_n_per_m(),
                d.c_n_s_per_m(),
                d.params.natural_frequency_hz(),
                d.params.damping_ratio(),
                m.wk_rms_sprung_acceleration_m_per_s2,
                m.rms_dynamic_tire_load_ratio,
                m.rms_working_space_m,
                m.rms_sprung_acceleration_m_per_s2
            )?;
        }
        return Ok(());
    }
    let show = |name: &str, d: &Design| {
        let m = d.metrics;
        println!(
            "  {name:<24} Ks {:>9.1} N/m  C {:>7.1} N s/m  ({:.3} Hz, {:>4.1} %)  Wk RMS {:.4} m/s^2  tyre {:.4}  work. space {:.5} m",
            d.ks_n_per_m(),
            d.c_n_s_per_m(),
            d.params.natural_frequency_hz(),
            d.params.damping_ratio() * 100.0,
            m.wk_rms_sprung_acceleration_m_per_s2,
            m.rms_dynamic_tire_load_ratio,
            m.rms_working_space_m
        );
    };
    let fmt_limit =
        |l: Option<f64>, unit: &str| l.map_or("none".to_string(), |v| format!("{v}{unit}"));
    println!(
        "Road: {}; method: {}",
        road.label,
        match args.method {
            Method::Analytic => "analytic",
            Method::Simulation => "simulation",
        }
    );
    println!(
        "Limits: RMS working space <= {}, RMS dynamic tyre load / static <= {}; search Ks {}..{} N/m, C {}..{} N s/m, {}x{} grid",
        fmt_limit(limits.max_rms_working_space_m, " m"),
        fmt_limit(limits.max_rms_dynamic_tire_load_ratio, ""),
        range.min_ks_n_per_m,
        range.max_ks_n_per_m,
        range.min_c_n_s_per_m,
        range.max_c_n_s_per_m,
        range.points_per_axis,
        range.points_per_axis
    );
    println!(
        "Optimum ({} evaluations, {:.3} s):",
        optimum.evaluations, wall_s
    );
    show("optimum", &optimum.best);
    println!(
        "    comfort (ISO 2631-1): {}",
        optimum.best.metrics.comfort_rating()
    );
    show("paper (1 Hz, 40 %)", &paper_design);
    println!(
        "    {}; {}",
        paper_judgement.verdict,
        versus_text(&paper_design, &optimum.best)
    );
    show("reference (given)", &reference_design);
    println!(
        "    {}; {}",
        reference_judgement.verdict,
        versus_text(&reference_design, &optimum.best)
    );
    println!(
        "Pareto front, comfort against road holding ({} designs{}, {} listed; working-space limit applied):",
        front.len(),
        if args.method == Method::Analytic { ", traced exactly by the epsilon-constraint method" } else { " of the grid" },
        listed.len()
    );
    println!(
        "  {:>10} {:>9} {:>8} {:>7} {:>12} {:>11} {:>11}",
        "Ks N/m", "C N s/m", "f Hz", "zeta", "Wk RMS m/s2", "tyre ratio", "work. sp. m"
    );
    for d in &listed {
        let m = d.metrics;
        println!(
            "  {:>10.1} {:>9.1} {:>8.3} {:>7.3} {:>12.4} {:>11.4} {:>11.5}",
            d.ks_n_per_m(),
            d.c_n_s_per_m(),
            d.params.natural_frequency_hz(),
            d.params.damping_ratio(),
            m.wk_rms_sprung_acceleration_m_per_s2,
            m.rms_dynamic_tire_load_ratio,
            m.rms_working_space_m
        );
    }
    if let Some(rows) = &modes {
        println!("Semi-active against the optimised passive suspension (same spring, simulated {} s at dt {} s):", args.sim.duration, args.sim.dt);
        print_modes(rows);
        let misses: Vec<&str> = rows
            .iter()
            .filter(|r| !limits.met_by(&r.metrics))
            .map(|r| r.mode)
            .collect();
        if !misses.is_empty() {
            println!("  (judged on these simulated figures, these miss the limits: {}; the passive optimum sits on a limit analytically, so one road realisation can put it a fraction over)", misses.join(", "));
        }
    }
    if let Some(path) = &args.plot {
        println!("Plot: {}", path.display());
    }
    Ok(())
}

/// `quarter-car metrics --recording`: the metrics of recorded states.
fn recording_metrics(args: &MetricsArgs, path: &std::path::Path) -> Result<()> {
    use quarter_car::analysis::comfort::metrics_from_samples;
    use quarter_car::model::Outputs;
    let recording = quarter_car::record::Recording::open(path)
        .with_context(|| format!("opening {}", path.display()))?;
    let (channel, s) = recording
        .states(args.topic.as_deref())
        .with_context(|| format!("reading the states of {}", path.display()))?;
    if s.len() < 3 {
        bail!(
            "{} has {} states on {}: too few to measure",
            path.display(),
            s.len(),
            channel.topic
        );
    }
    let params = match quarter_car::record::optional(recording.parameter_sets(None))? {
        Some((_, sets)) if !sets.is_empty() => sets[0]
            .message
            .params()
            .map_err(|e| anyhow!("the recording's parameter set is invalid: {e}"))?,
        _ => args.params.params()?,
    };
    let mut steps: Vec<f64> = s.stamp_s.windows(2).map(|w| w[1] - w[0]).collect();
    steps.sort_by(f64::total_cmp);
    let dt_s = steps[steps.len() / 2];
    let gaps = s.gaps();
    let t0 = s.stamp_s[0];
    let samples = (0..s.len()).map(|i| {
        (
            s.stamp_s[i] - t0,
            Outputs {
                road_displacement_m: s.road_displacement_m[i],
                sprung_displacement_m: s.sprung_displacement_m[i],
                unsprung_displacement_m: s.unsprung_displacement_m[i],
                sprung_velocity_m_per_s: s.sprung_velocity_m_per_s[i],
                unsprung_velocity_m_per_s: s.unsprung_velocity_m_per_s[i],
                sprung_acceleration_m_per_s2: s.sprung_acceleration_m_per_s2[i],
                unsprung_acceleration_m_per_s2: s.unsprung_acceleration_m_per_s2[i],
                suspension_travel_m: s.suspension_travel_m[i],
                tire_deflection_m: s.tire_deflection_m[i],
            },
        )
    });
    let m = metrics_from_samples(&params, dt_s, args.sim.settle, samples).map_err(|e| {
        anyhow!(
            "{}",
            e.to_string()
                .replace("dt =", "the recording's sample step")
                .replace("settle =", "--settle")
        )
    })?;
    let duration_s = s.stamp_s[s.len() - 1] - t0;
    if args.json {
        return print_json(&json!({
            "recording": path.display().to_string(),
            "topic": channel.topic,
            "states": s.len(),
            "sample_step_s": dt_s,
            "duration_s": duration_s,
            "settle_s": args.sim.settle,
            "step_gaps": gaps.len(),
            "parameters": crate::cli::params_json(&params),
            "metrics": metrics_json(&m),
        }));
    }
    println!(
        "Recording: {} ({}: {} states, {:.3} s at {:.6} s steps, {} gaps; first {} s skipped)",
        path.display(),
        channel.topic,
        s.len(),
        duration_s,
        dt_s,
        gaps.len(),
        args.sim.settle
    );
    print_metrics(&m);
    if !gaps.is_empty() {
        println!(
            "  note: {} gaps in step; the Wk filter assumes evenly spaced samples",
            gaps.len()
        );
    }
    Ok(())
}

/// `quarter-car metrics`.
pub fn metrics_command(args: &MetricsArgs) -> Result<()> {
    if let Some(path) = &args.recording {
        return recording_metrics(args, path);
    }
    let params = args.params.params()?;
    let road = args.road.check()?;
    let analytic = analytic_metrics(&params, &road.spectrum);
    let simulated = match &road.iso {
        Some(_) => {
            let spinner = crate::cli_progress::spinner("metrics");
            spinner.set_message("simulating the passive and semi-active dampers");
            let sim = simulated_road(&road, &args.sim)?;
            let modes = compare_modes(&params, &sim, &args.semi_active, None)?;
            spinner.finish_and_clear();
            Some(modes)
        }
        None => None,
    };
    if args.json {
        return print_json(&json!({
            "road": road.json,
            "parameters": crate::cli::params_json(&params),
            "analytic": metrics_json(&analytic),
            "simulation": simulated.as_ref().map(|_| json!({ "dt_s": args.sim.dt, "duration_s": args.sim.duration, "settle_s": args.sim.settle })),
            "simulated": simulated.as_ref().map(|m| modes_json(m, None)),
        }));
    }
    println!("Road: {}", road.label);
    println!(
        "Design: Ks {:.1} N/m, C {:.1} N s/m ({:.3} Hz, {:.1} % damping)",
        params.suspension_stiffness_n_per_m(),
        params.suspension_damping_n_s_per_m(),
        params.natural_frequency_hz(),
        params.damping_ratio() * 100.0
    );
    println!("Analytic (transfer functions and the road spectrum):");
    println!(
        "  Wk-weighted RMS sprung acceleration  {:.4} m/s^2 ({})",
        analytic.wk_rms_sprung_acceleration_m_per_s2,
        analytic.comfort_rating()
    );
    println!(
        "  RMS sprung acceleration              {:.4} m/s^2",
        analytic.rms_sprung_acceleration_m_per_s2
    );
    println!(
        "  RMS dynamic tyre load / static load  {:.4}",
        analytic.rms_dynamic_tire_load_ratio
    );
    println!(
        "  RMS working space                    {:.5} m",
        analytic.rms_working_space_m
    );
    if let (Some(a), Some(t), Some(w)) = (
        analytic.peak_sprung_acceleration_m_per_s2,
        analytic.peak_dynamic_tire_load_ratio,
        analytic.peak_working_space_m,
    ) {
        println!(
            "  peaks: acceleration {a:.4} m/s^2, tyre load ratio {t:.4}, working space {w:.5} m"
        );
    }
    if let Some(rows) = &simulated {
        println!(
            "Simulated ({} s at dt {} s, seed {}), passive and semi-active with the same spring:",
            args.sim.duration, args.sim.dt, args.road.seed
        );
        print_modes(rows);
        let p = rows[0].metrics;
        println!(
            "  passive peaks: acceleration {:.4} m/s^2, tyre load ratio {:.4}, working space {:.5} m",
            p.peak_sprung_acceleration_m_per_s2.unwrap_or(f64::NAN),
            p.peak_dynamic_tire_load_ratio.unwrap_or(f64::NAN),
            p.peak_working_space_m.unwrap_or(f64::NAN)
        );
    }
    Ok(())
}

/// Escapes text for SVG.
fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// The Pareto plot: road-holding ratio (x) against Wk-weighted RMS acceleration (y), the grid's
/// designs that meet the working-space limit as grey dots, the front as a line, the optimum,
/// the paper's recommendation and the reference design marked, the tyre-load limit dashed.
#[allow(clippy::too_many_arguments)]
fn pareto_svg(
    grid: &[Design],
    front: &[Design],
    optimum: &Design,
    paper: &Judgement,
    verdict: &str,
    reference: &Design,
    limits: &Limits,
    road: &str,
) -> String {
    let (w, h) = (900.0, 620.0);
    let (left, right, top, bottom) = (80.0, 220.0, 50.0, 60.0);
    let admissible: Vec<&Design> = grid
        .iter()
        .filter(|d| {
            limits
                .max_rms_working_space_m
                .is_none_or(|l| d.metrics.rms_working_space_m <= l)
        })
        .collect();
    let marks = [optimum, &paper.design, reference];
    let xs = front.iter().chain(marks).map(|d| d.road_holding_ratio());
    let ys = front.iter().chain(marks).map(|d| d.comfort_m_per_s2());
    let (mut x0, mut x1) = xs
        .clone()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
        });
    let (mut y0, mut y1) = ys
        .clone()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| {
            (a.min(y), b.max(y))
        });
    if let Some(l) = limits.max_rms_dynamic_tire_load_ratio {
        x0 = x0.min(l);
        x1 = x1.max(l);
    }
    let (dx, dy) = ((x1 - x0).max(1e-9), (y1 - y0).max(1e-9));
    x0 -= 0.05 * dx;
    x1 += 0.3 * dx;
    y0 -= 0.05 * dy;
    y1 += 0.3 * dy;
    let px = |x: f64| left + (x - x0) / (x1 - x0) * (w - left - right);
    let py = |y: f64| h - bottom - (y - y0) / (y1 - y0) * (h - top - bottom);
    let inside = |d: &Design| {
        let (x, y) = (d.road_holding_ratio(), d.comfort_m_per_s2());
        x >= x0 && x <= x1 && y >= y0 && y <= y1
    };
    let mut s = String::new();
    s.push_str(&format!("<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\" font-family=\"sans-serif\" font-size=\"13\">\n"));
    s.push_str(&format!(
        "<rect width=\"{w}\" height=\"{h}\" fill=\"white\"/>\n"
    ));
    s.push_str(&format!(
        "<text x=\"{}\" y=\"28\" font-size=\"16\">Comfort against road holding: {}</text>\n",
        left,
        esc(road)
    ));
    // Axes and ticks.
    let (ax0, ax1, ay0, ay1) = (px(x0), px(x1), py(y0), py(y1));
    s.push_str(&format!("<rect x=\"{ax0}\" y=\"{ay1}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"black\"/>\n", ax1 - ax0, ay0 - ay1));
    for i in 0..=5 {
        let x = x0 + (x1 - x0) * i as f64 / 5.0;
        let y = y0 + (y1 - y0) * i as f64 / 5.0;
        s.push_str(&format!("<line x1=\"{0}\" y1=\"{ay0}\" x2=\"{0}\" y2=\"{1}\" stroke=\"black\"/><text x=\"{0}\" y=\"{2}\" text-anchor=\"middle\">{x:.3}</text>\n", px(x), ay0 + 5.0, ay0 + 20.0));
        s.push_str(&format!("<line x1=\"{ax0}\" y1=\"{0}\" x2=\"{1}\" y2=\"{0}\" stroke=\"black\"/><text x=\"{2}\" y=\"{3}\" text-anchor=\"end\">{y:.3}</text>\n", py(y), ax0 - 5.0, ax0 - 8.0, py(y) + 4.0));
    }
    s.push_str(&format!("<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">RMS dynamic tyre load / static load</text>\n", (ax0 + ax1) / 2.0, h - 15.0));
    s.push_str(&format!("<text transform=\"translate(20 {}) rotate(-90)\" text-anchor=\"middle\">Wk-weighted RMS sprung acceleration [m/s²]</text>\n", (ay0 + ay1) / 2.0));
    // Admissible grid designs, at most ~3000 dots.
    let stride = (admissible.len() / 3000).max(1);
    for d in admissible.iter().step_by(stride).filter(|d| inside(d)) {
        s.push_str(&format!(
            "<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"1.5\" fill=\"#bbbbbb\"/>\n",
            px(d.road_holding_ratio()),
            py(d.comfort_m_per_s2())
        ));
    }
    // The tyre-load limit.
    if let Some(l) = limits.max_rms_dynamic_tire_load_ratio {
        s.push_str(&format!("<line x1=\"{0}\" y1=\"{ay0}\" x2=\"{0}\" y2=\"{ay1}\" stroke=\"#aa0000\" stroke-dasharray=\"6 4\"/><text x=\"{1}\" y=\"{2}\" fill=\"#aa0000\">tyre-load limit {l}</text>\n", px(l), px(l) + 4.0, ay1 + 16.0));
    }
    // The front.
    let points: Vec<String> = front
        .iter()
        .filter(|d| inside(d))
        .map(|d| {
            format!(
                "{:.1},{:.1}",
                px(d.road_holding_ratio()),
                py(d.comfort_m_per_s2())
            )
        })
        .collect();
    s.push_str(&format!(
        "<polyline points=\"{}\" fill=\"none\" stroke=\"#1f5fbf\" stroke-width=\"2\"/>\n",
        points.join(" ")
    ));
    let mark = |s: &mut String, d: &Design, color: &str, label: &str, dy: f64| {
        let (x, y) = (px(d.road_holding_ratio()), py(d.comfort_m_per_s2()));
        s.push_str(&format!(
            "<circle cx=\"{x:.1}\" cy=\"{y:.1}\" r=\"6\" fill=\"{color}\" stroke=\"black\"/>\n"
        ));
        s.push_str(&format!(
            "<text x=\"{:.1}\" y=\"{:.1}\" fill=\"{color}\">{}</text>\n",
            x + 9.0,
            y + dy,
            esc(label)
        ));
    };
    mark(&mut s, &paper.design, "#cc0000", "paper: 1 Hz, 40 %", 14.0);
    mark(
        &mut s,
        reference,
        "#aa6600",
        &format!(
            "reference ({:.2} Hz, {:.0} %)",
            reference.params.natural_frequency_hz(),
            reference.params.damping_ratio() * 100.0
        ),
        20.0,
    );
    mark(
        &mut s,
        optimum,
        "#008800",
        &format!(
            "optimum ({:.2} Hz, {:.0} %)",
            optimum.params.natural_frequency_hz(),
            optimum.params.damping_ratio() * 100.0
        ),
        -8.0,
    );
    // Legend and verdict.
    let lx = w - right + 10.0;
    s.push_str(&format!(
        "<text x=\"{lx}\" y=\"{}\" fill=\"#1f5fbf\">— Pareto front</text>\n",
        top + 20.0
    ));
    s.push_str(&format!(
        "<text x=\"{lx}\" y=\"{}\" fill=\"#888888\">• designs in range</text>\n",
        top + 40.0
    ));
    s.push_str(&format!("<text x=\"{lx}\" y=\"{}\">(working space</text><text x=\"{lx}\" y=\"{}\">limit met)</text>\n", top + 56.0, top + 72.0));
    let mut line_y = top + 110.0;
    s.push_str(&format!(
        "<text x=\"{lx}\" y=\"{line_y}\" fill=\"#cc0000\">Paper's design:</text>\n"
    ));
    let mut current = String::new();
    for word in verdict.split_whitespace() {
        if current.len() + word.len() > 26 {
            line_y += 16.0;
            s.push_str(&format!(
                "<text x=\"{lx}\" y=\"{line_y}\" font-size=\"12\">{}</text>\n",
                esc(&current)
            ));
            current.clear();
        }
        if !current.is_empty() {
            current.push(' ');
        }
        current.push_str(word);
    }
    if !current.is_empty() {
        line_y += 16.0;
        s.push_str(&format!(
            "<text x=\"{lx}\" y=\"{line_y}\" font-size=\"12\">{}</text>\n",
            esc(&current)
        ));
    }
    s.push_str("</svg>\n");
    s
}
