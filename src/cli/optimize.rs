//! `quarter-car optimize`: the Ks and C that minimise the Wk-weighted RMS acceleration under the
//! user's limits, the Pareto front with the paper's recommendation judged on it, and the
//! semi-active dampers against the optimised passive one.

use std::io::Write;
use std::time::Instant;

use anyhow::{anyhow, bail, Context, Result};
use clap::{Args, ValueEnum};
use serde_json::{json, Value};

use quarter_car::model::Params;
use quarter_car::optimize::{
    evaluate, grid_search, judge, optimize, pareto_front, refine_front, thin_front, Design,
    Judgement, Limits, Objective, SearchRange,
};

use super::args::{explain, simulated_road};
use super::args::{FormatArgs, ParamArgs, RoadArgs, SemiActiveArgs, SimArgs};
use super::output::{metrics_json, modes_json, print_json, print_modes};

/// How the objective is evaluated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Method {
    /// From the transfer functions and the road spectrum (exact, fast).
    Analytic,
    /// By simulating every design over one realisation of the road (ISO 8608 only).
    Simulation,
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
            "simulation": sim.as_ref().map(|_| args.sim.report()),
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
