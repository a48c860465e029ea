//! `quarter-car optimize`: the Ks and C that minimise the Wk-weighted RMS acceleration under the
//! user's limits, the Pareto front with the paper's recommendation judged on it, and the
//! semi-active dampers against the optimised passive one.

use std::time::Instant;

use anyhow::{anyhow, bail, Result};
use clap::{Args, ValueEnum};
use serde::Serialize;

use quarter_car::analysis::plot::{Curve, Marker, Plot, Scale};
use quarter_car::model::Params;
use quarter_car::optimize::{
    evaluate, grid_search, judge, optimize, pareto_front, refine_front, thin_front, Design,
    Judgement, Limits, Objective, SearchRange,
};
use quarter_car::report::as_display;

use super::args::{explain, simulated_road};
use super::args::{
    FormatArgs, ParamArgs, RoadArgs, RoadDocument, SemiActiveArgs, SimArgs, SimulationReport,
};
use super::output::{mode_rows, print_csv, print_json, print_modes, MetricsReport, ModeRow};

/// How the objective is evaluated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Method {
    /// From the transfer functions and the road spectrum (exact, fast).
    Analytic,
    /// By simulating every design over one realisation of the road (ISO 8608 only).
    Simulation,
}

impl Method {
    /// As `--method` and the `--json` document spell it.
    fn name(self) -> &'static str {
        match self {
            Method::Analytic => "analytic",
            Method::Simulation => "simulation",
        }
    }
}

/// `optimize --json` (INTERFACE.md). Field names are the document's keys.
#[derive(Serialize)]
struct OptimizeDocument<'a> {
    road: &'a RoadDocument,
    method: &'static str,
    simulation: Option<SimulationReport>,
    car: Car,
    limits: Limits,
    search_range: SearchRangeDocument,
    optimum: DesignDocument,
    grid_optimum: DesignDocument,
    evaluations: usize,
    refined: bool,
    threads: usize,
    wall_time_s: f64,
    pareto_front: Vec<DesignDocument>,
    pareto_front_size: usize,
    pareto_front_exact: bool,
    paper_recommendation: JudgementDocument<'a>,
    optimum_on_front: JudgementDocument<'a>,
    reference_design: JudgementDocument<'a>,
    semi_active: Option<Vec<ModeRow>>,
    plot: Option<String>,
}

/// A design of the Pareto front: a row of `--csv` (numbers as Rust prints them).
#[derive(Serialize)]
struct FrontRow {
    #[serde(serialize_with = "as_display")]
    suspension_stiffness_n_per_m: f64,
    #[serde(serialize_with = "as_display")]
    suspension_damping_n_s_per_m: f64,
    #[serde(serialize_with = "as_display")]
    natural_frequency_hz: f64,
    #[serde(serialize_with = "as_display")]
    damping_ratio: f64,
    #[serde(serialize_with = "as_display")]
    wk_rms_sprung_acceleration_m_per_s2: f64,
    #[serde(serialize_with = "as_display")]
    rms_dynamic_tire_load_ratio: f64,
    #[serde(serialize_with = "as_display")]
    rms_working_space_m: f64,
    #[serde(serialize_with = "as_display")]
    rms_sprung_acceleration_m_per_s2: f64,
}

impl FrontRow {
    fn of(d: &Design) -> Self {
        let m = d.metrics;
        Self {
            suspension_stiffness_n_per_m: d.ks_n_per_m(),
            suspension_damping_n_s_per_m: d.c_n_s_per_m(),
            natural_frequency_hz: d.params.natural_frequency_hz(),
            damping_ratio: d.params.damping_ratio(),
            wk_rms_sprung_acceleration_m_per_s2: m.wk_rms_sprung_acceleration_m_per_s2,
            rms_dynamic_tire_load_ratio: m.rms_dynamic_tire_load_ratio,
            rms_working_space_m: m.rms_working_space_m,
            rms_sprung_acceleration_m_per_s2: m.rms_sprung_acceleration_m_per_s2,
        }
    }
}

/// The fixed masses and tyre.
#[derive(Serialize)]
struct Car {
    sprung_mass_kg: f64,
    unsprung_mass_kg: f64,
    tire_stiffness_n_per_m: f64,
    static_tire_load_n: f64,
}

/// Where Ks and C were searched.
#[derive(Serialize)]
struct SearchRangeDocument {
    min_suspension_stiffness_n_per_m: f64,
    max_suspension_stiffness_n_per_m: f64,
    min_suspension_damping_n_s_per_m: f64,
    max_suspension_damping_n_s_per_m: f64,
    grid_points_per_axis: usize,
}

/// One design: Ks and C, as frequency and damping ratio too, and its metrics.
#[derive(Serialize)]
struct DesignDocument {
    suspension_stiffness_n_per_m: f64,
    suspension_damping_n_s_per_m: f64,
    natural_frequency_hz: f64,
    damping_ratio: f64,
    metrics: MetricsReport,
}

/// A design judged against the front and the optimum.
#[derive(Serialize)]
struct JudgementDocument<'a> {
    wk_rms_vs_optimum_percent: f64,
    tire_load_vs_optimum_percent: f64,
    working_space_vs_optimum_percent: f64,
    design: DesignDocument,
    meets_limits: bool,
    dominated: bool,
    front_comfort_at_same_road_holding_m_per_s2: Option<f64>,
    front_road_holding_at_same_comfort: Option<f64>,
    verdict: &'a str,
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
    /// Write the Pareto plot here (.svg or .png).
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

impl DesignDocument {
    fn of(d: &Design) -> Self {
        Self {
            suspension_stiffness_n_per_m: d.ks_n_per_m(),
            suspension_damping_n_s_per_m: d.c_n_s_per_m(),
            natural_frequency_hz: d.params.natural_frequency_hz(),
            damping_ratio: d.params.damping_ratio(),
            metrics: MetricsReport::of(&d.metrics),
        }
    }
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

impl JudgementDocument<'_> {
    fn of<'j>(j: &'j Judgement, optimum: &Design) -> JudgementDocument<'j> {
        let (c, t, w) = versus(&j.design, optimum);
        JudgementDocument {
            wk_rms_vs_optimum_percent: c,
            tire_load_vs_optimum_percent: t,
            working_space_vs_optimum_percent: w,
            design: DesignDocument::of(&j.design),
            meets_limits: j.meets_limits,
            dominated: j.dominated,
            front_comfort_at_same_road_holding_m_per_s2: j
                .front_comfort_at_same_road_holding_m_per_s2,
            front_road_holding_at_same_comfort: j.front_road_holding_at_same_comfort,
            verdict: &j.verdict,
        }
    }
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
pub fn run(args: &OptimizeArgs) -> Result<()> {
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
    let spinner = super::output::progress::spinner("optimize");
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
            let settings = args.semi_active.settings()?;
            Some(
                quarter_car::optimize::compare_modes(
                    &optimum.best.params,
                    &s,
                    &settings,
                    Some(&limits),
                )
                .map_err(explain)?,
            )
        }
        _ => None,
    };
    spinner.finish_and_clear();
    if let Some(path) = &args.plot {
        pareto_plot(
            &optimum.grid,
            &front,
            &optimum.best,
            &paper_judgement,
            &reference_design,
            &limits,
            &road.label,
        )
        .write(path)?;
    }
    if args.format.json {
        return print_json(&OptimizeDocument {
            road: &road.report,
            method: args.method.name(),
            simulation: sim.as_ref().map(|_| args.sim.report()),
            car: Car {
                sprung_mass_kg: reference.sprung_mass_kg(),
                unsprung_mass_kg: reference.unsprung_mass_kg(),
                tire_stiffness_n_per_m: reference.tire_stiffness_n_per_m(),
                static_tire_load_n: reference.static_tire_load_n(),
            },
            limits,
            search_range: SearchRangeDocument {
                min_suspension_stiffness_n_per_m: range.min_ks_n_per_m,
                max_suspension_stiffness_n_per_m: range.max_ks_n_per_m,
                min_suspension_damping_n_s_per_m: range.min_c_n_s_per_m,
                max_suspension_damping_n_s_per_m: range.max_c_n_s_per_m,
                grid_points_per_axis: range.points_per_axis,
            },
            optimum: DesignDocument::of(&optimum.best),
            grid_optimum: DesignDocument::of(&optimum.grid_best),
            evaluations: optimum.evaluations,
            refined: !args.no_refine,
            threads: rayon::current_num_threads(),
            wall_time_s: wall_s,
            pareto_front: listed.iter().map(DesignDocument::of).collect(),
            pareto_front_size: front.len(),
            pareto_front_exact: args.method == Method::Analytic,
            paper_recommendation: JudgementDocument::of(&paper_judgement, &optimum.best),
            optimum_on_front: JudgementDocument::of(&optimum_judgement, &optimum.best),
            reference_design: JudgementDocument::of(&reference_judgement, &optimum.best),
            semi_active: modes.as_ref().map(|m| mode_rows(m, Some(&limits))),
            plot: args.plot.as_ref().map(|p| p.display().to_string()),
        });
    }
    if args.format.csv {
        let rows: Vec<FrontRow> = listed.iter().map(FrontRow::of).collect();
        return print_csv(&rows);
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
    println!("Road: {}; method: {}", road.label, args.method.name());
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

/// The Pareto plot (analysis/plot, as the other figures): road-holding ratio (x) against
/// Wk-weighted RMS acceleration (y), a sample of the grid's designs that meet the
/// working-space limit as dots, the front as a line, the tyre-load limit as a thin vertical
/// line, the optimum, the paper's recommendation and the reference design called out.
fn pareto_plot(
    grid: &[Design],
    front: &[Design],
    optimum: &Design,
    paper: &Judgement,
    reference: &Design,
    limits: &Limits,
    road: &str,
) -> Plot {
    let at = |d: &Design| (d.road_holding_ratio(), d.comfort_m_per_s2());
    let marks = [optimum, &paper.design, reference];
    // The view: the front and the called-out designs; grid designs far off it are left out.
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for (x, y) in front.iter().chain(marks).map(at) {
        (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
    }
    if let Some(l) = limits.max_rms_dynamic_tire_load_ratio {
        (x0, x1) = (x0.min(l), x1.max(l));
    }
    let (dx, dy) = ((x1 - x0).max(1e-9), (y1 - y0).max(1e-9));
    let inside = |(x, y): (f64, f64)| {
        x >= x0 - 0.05 * dx && x <= x1 + 0.3 * dx && y >= y0 - 0.05 * dy && y <= y1 + 0.3 * dy
    };
    let admissible: Vec<(f64, f64)> = grid
        .iter()
        .filter(|d| {
            limits
                .max_rms_working_space_m
                .is_none_or(|l| d.metrics.rms_working_space_m <= l)
        })
        .map(at)
        .filter(|&p| inside(p))
        .collect();
    // At most ~600 dots: enough to show the region, few enough to leave room for the labels.
    let stride = (admissible.len() / 600).max(1);
    let mut curves = vec![
        Curve::markers(
            "designs meeting the working-space limit",
            admissible.into_iter().step_by(stride).collect(),
            7,
        ),
        Curve::line(
            "Pareto front",
            front.iter().map(at).filter(|&p| inside(p)).collect(),
            0,
        ),
    ];
    if let Some(l) = limits.max_rms_dynamic_tire_load_ratio {
        curves.push(Curve::thin(
            &format!("tyre-load limit {l}"),
            vec![(l, y0), (l, y1)],
            1,
        ));
    }
    let hz_percent = |d: &Design| {
        format!(
            "{:.2} Hz, {:.0} %",
            d.params.natural_frequency_hz(),
            d.params.damping_ratio() * 100.0
        )
    };
    Plot {
        title: format!("Comfort against road holding: {road}"),
        x_label: "RMS dynamic tyre load / static load [-]".into(),
        y_label: "Wk-weighted RMS sprung acceleration [m/s²]".into(),
        x_scale: Scale::Linear,
        y_scale: Scale::Linear,
        curves,
        markers: vec![
            Marker {
                at: at(&paper.design),
                label: "paper: 1 Hz, 40 %".into(),
                color: 1,
            },
            Marker {
                at: at(reference),
                label: format!("reference ({})", hz_percent(reference)),
                color: 3,
            },
            Marker {
                at: at(optimum),
                label: format!("optimum ({})", hz_percent(optimum)),
                color: 2,
            },
        ],
    }
}
