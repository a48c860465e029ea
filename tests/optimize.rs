//! `quarter-car optimize` and `quarter-car metrics` as a user runs them: the optimum against a
//! brute-force grid, the Pareto table and plot, the paper's recommendation judged, the
//! semi-active comparison, and clear errors for bad input.

mod common;
use common::*;

use quarter_car::analysis::comfort::RoadSpectrum;
use quarter_car::model::Params;
use quarter_car::optimize::{evaluate_grid, Limits, Objective, SearchRange};
use quarter_car::road::RoughnessClass;
use serde_json::Value;

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

/// The command's optimum for class C at 25 m/s (working-space limit active, Ks at the range's
/// lower end) is no worse than the best feasible design of a
/// 301 x 301 brute-force grid over the same range (computed here through the library), and it
/// meets the limits.
#[test]
fn optimum_is_checked_against_a_brute_force_grid() {
    let d = json(&[
        "optimize",
        "--road-class",
        "C",
        "--speed",
        "25",
        "--max-working-space",
        "0.016",
        "--max-tire-load-ratio",
        "0.38",
        "--grid",
        "31",
        "--no-semi-active",
        "--json",
    ]);
    let opt = &d["optimum"];
    let m = &opt["metrics"];
    let comfort = f(&m["wk_rms_sprung_acceleration_m_per_s2"]);
    assert!(
        f(&m["rms_working_space_m"]) <= 0.016 && f(&m["rms_dynamic_tire_load_ratio"]) <= 0.38,
        "{opt}"
    );
    let spectrum = RoadSpectrum::iso8608(RoughnessClass::C, 25.0).unwrap();
    let range = SearchRange {
        min_ks_n_per_m: 5000.0,
        max_ks_n_per_m: 100_000.0,
        min_c_n_s_per_m: 100.0,
        max_c_n_s_per_m: 10_000.0,
        points_per_axis: 301,
    };
    let limits = Limits {
        max_rms_working_space_m: Some(0.016),
        max_rms_dynamic_tire_load_ratio: Some(0.38),
    };
    let grid = evaluate_grid(
        &Objective::Analytic(&spectrum),
        &Params::paper_base_case(),
        &range,
    )
    .unwrap();
    let brute = grid
        .iter()
        .filter(|g| limits.met_by(&g.metrics))
        .map(|g| g.comfort_m_per_s2())
        .fold(f64::INFINITY, f64::min);
    assert!(
        comfort <= brute * (1.0 + 1e-4),
        "optimum {comfort} vs brute force {brute}"
    );
    assert!(
        comfort >= brute * (1.0 - 5e-3),
        "optimum {comfort} implausibly below the grid's {brute}"
    );
    // The refinement did better than its own first grid, or as well.
    assert!(comfort <= f(&d["grid_optimum"]["metrics"]["wk_rms_sprung_acceleration_m_per_s2"]));
}

/// The Pareto front comes as JSON and CSV, ordered (comfort worsens as road holding improves),
/// the paper's recommendation is placed and judged, and the SVG plot shows it.
#[test]
fn pareto_front_table_plot_and_the_papers_design() {
    let dir = tempfile::tempdir().unwrap();
    let plot = dir.path().join("front.svg");
    let d = json(&[
        "optimize",
        "--no-semi-active",
        "--json",
        "--plot",
        plot.to_str().unwrap(),
    ]);
    let front = d["pareto_front"].as_array().unwrap();
    assert!(front.len() >= 10, "{}", front.len());
    for w in front.windows(2) {
        let c = |v: &Value| f(&v["metrics"]["wk_rms_sprung_acceleration_m_per_s2"]);
        let t = |v: &Value| f(&v["metrics"]["rms_dynamic_tire_load_ratio"]);
        assert!(c(&w[1]) >= c(&w[0]) && t(&w[1]) < t(&w[0]));
    }
    let paper = &d["paper_recommendation"];
    assert!((f(&paper["design"]["natural_frequency_hz"]) - 1.0).abs() < 1e-9);
    assert!((f(&paper["design"]["damping_ratio"]) - 0.4).abs() < 1e-9);
    assert!(paper["verdict"].as_str().unwrap().len() > 10);
    assert!(paper["dominated"].is_boolean() && paper["meets_limits"].is_boolean());
    // The optimum minimises comfort under the limits, so a feasible paper design cannot beat it.
    if paper["meets_limits"].as_bool().unwrap() {
        assert!(f(&paper["wk_rms_vs_optimum_percent"]) >= -1e-6);
    }
    let svg = std::fs::read_to_string(&plot).unwrap();
    assert!(
        svg.starts_with("<svg")
            && svg.contains("<polyline")
            && svg.contains("paper: 1 Hz, 40 %")
            && svg.contains("optimum")
    );
    // CSV: a header with units and one row per listed front design.
    let out = quarter_car(&[
        "optimize",
        "--no-semi-active",
        "--csv",
        "--front-points",
        "12",
    ]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert!(
        lines[0].starts_with("suspension_stiffness_n_per_m,suspension_damping_n_s_per_m,"),
        "{}",
        lines[0]
    );
    assert_eq!(lines.len(), 13);
    assert!(lines[1].split(',').all(|v| v.parse::<f64>().is_ok()));
}

/// The semi-active dampers are compared with the optimised passive one on the same metrics,
/// and the skyhook law improves comfort over it.
#[test]
fn semi_active_is_compared_with_the_optimised_passive() {
    let d = json(&["optimize", "--grid", "21", "--duration", "80", "--json"]);
    let modes = d["semi_active"].as_array().unwrap();
    let names: Vec<&str> = modes.iter().map(|m| m["mode"].as_str().unwrap()).collect();
    assert_eq!(names, ["passive", "skyhook", "groundhook", "skyhook_tuned"]);
    assert!(modes.iter().all(|m| m["meets_limits"].is_boolean()));
    let passive = f(&modes[0]["metrics"]["wk_rms_sprung_acceleration_m_per_s2"]);
    let optimum = f(&d["optimum"]["metrics"]["wk_rms_sprung_acceleration_m_per_s2"]);
    assert!(
        (passive / optimum - 1.0).abs() < 0.03,
        "simulated passive {passive} vs analytic optimum {optimum}"
    );
    assert!(
        f(&modes[1]["wk_rms_change_vs_passive_percent"]) < -10.0,
        "{}",
        modes[1]
    );
    // Groundhook trades comfort for road holding.
    assert!(
        f(&modes[2]["tire_load_change_vs_passive_percent"]) < 0.0,
        "{}",
        modes[2]
    );
}

/// The simulation method finds about the same optimum as the analytic one.
#[test]
fn simulated_optimisation_agrees_with_the_analytic_one() {
    let base = ["optimize", "--grid", "9", "--no-semi-active", "--json"];
    let a = json(&base);
    let s = json(&[&base[..], &["--method", "simulation", "--duration", "100"]].concat());
    let comfort = |d: &Value| f(&d["optimum"]["metrics"]["wk_rms_sprung_acceleration_m_per_s2"]);
    assert!(
        (comfort(&s) / comfort(&a) - 1.0).abs() < 0.03,
        "simulated {} analytic {}",
        comfort(&s),
        comfort(&a)
    );
    assert_eq!(s["method"], "simulation");
}

/// `metrics`: analytic and simulated figures of one design agree within a few percent.
#[test]
fn metrics_analytic_and_simulated_agree() {
    let d = json(&[
        "metrics",
        "--road-class",
        "B",
        "--speed",
        "25",
        "--duration",
        "200",
        "--json",
    ]);
    let a = &d["analytic"];
    let s = &d["simulated"][0]["metrics"];
    for key in [
        "wk_rms_sprung_acceleration_m_per_s2",
        "rms_dynamic_tire_load_ratio",
        "rms_working_space_m",
    ] {
        let (x, y) = (f(&s[key]), f(&a[key]));
        assert!(
            (x / y - 1.0).abs() < 0.03,
            "{key}: simulated {x} analytic {y}"
        );
    }
    assert!(a["comfort_rating"]
        .as_str()
        .unwrap()
        .contains("uncomfortable"));
}

#[test]
fn bad_input_is_explained() {
    let e = fails(&["optimize", "--road-class", "I"]);
    assert!(
        e.contains("--road-class") && e.contains("A, B, C, D, E, F, G and H"),
        "{e}"
    );
    let e = fails(&["optimize", "--speed", "0"]);
    assert!(e.contains("--speed 0"), "{e}");
    let e = fails(&["optimize", "--speed", "-5"]);
    assert!(e.contains("--speed -5"), "{e}");
    let e = fails(&[
        "optimize",
        "--max-working-space",
        "0.001",
        "--no-semi-active",
    ]);
    assert!(
        e.contains("working space") && e.contains("limit of 0.001") && e.contains("missing it by"),
        "{e}"
    );
    let e = fails(&[
        "optimize",
        "--max-tire-load-ratio",
        "0.1",
        "--no-semi-active",
    ]);
    assert!(
        e.contains("tyre load") && e.contains("missing it by"),
        "{e}"
    );
    let e = fails(&["optimize", "--ks-min", "200000"]);
    assert!(e.contains("empty") && e.contains("--ks-min"), "{e}");
    let e = fails(&["optimize", "--c-min", "500", "--c-max", "100"]);
    assert!(e.contains("empty") && e.contains("--c-min"), "{e}");
    let e = fails(&["optimize", "--grid", "0"]);
    assert!(e.contains("--grid 0"), "{e}");
    // The paper's sines run with no limits by default, and then optimise.
    let d = json(&["optimize", "--road", "sines", "--grid", "11", "--json"]);
    assert!(
        d["limits"]["max_rms_working_space_m"].is_null()
            && d["optimum"]["metrics"]["peak_working_space_m"].is_number()
    );
    let e = fails(&["optimize", "--road", "sines", "--method", "simulation"]);
    assert!(e.contains("iso8608"), "{e}");
    let e = fails(&["metrics", "--min-damping", "900", "--max-damping", "100"]);
    assert!(e.contains("--max-damping = 100"), "{e}");
}

/// `metrics --recording`: the metrics of a recorded sine run (after its transient) are the
/// analytic ones of that sine.
#[test]
fn metrics_of_a_recording_match_the_analytic_sine() {
    let dir = tempfile::tempdir().unwrap();
    let mcap = dir.path().join("sine.mcap");
    let out = quarter_car(&[
        "simulate",
        "--frequency",
        "2",
        "--out",
        mcap.to_str().unwrap(),
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let rec = json(&[
        "metrics",
        "--recording",
        mcap.to_str().unwrap(),
        "--settle",
        "16",
        "--json",
    ]);
    assert_eq!(rec["step_gaps"], 0);
    let a = json(&[
        "optimize",
        "--road",
        "sines",
        "--frequencies",
        "2",
        "--max-working-space",
        "none",
        "--max-tire-load-ratio",
        "none",
        "--grid",
        "5",
        "--json",
    ]);
    let theory = &a["reference_design"]["design"]["metrics"];
    for key in [
        "wk_rms_sprung_acceleration_m_per_s2",
        "rms_sprung_acceleration_m_per_s2",
        "rms_dynamic_tire_load_ratio",
        "rms_working_space_m",
        "peak_working_space_m",
    ] {
        let (x, y) = (f(&rec["metrics"][key]), f(&theory[key]));
        assert!(
            (x / y - 1.0).abs() < 5e-3,
            "{key}: recorded {x} analytic {y}"
        );
    }
    let e = fails(&[
        "metrics",
        "--recording",
        dir.path().join("missing.mcap").to_str().unwrap(),
    ]);
    assert!(e.contains("missing.mcap"), "{e}");
}
