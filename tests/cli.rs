//! The real `quarter-car` binary, as a user runs it: stdout, stderr and exit status.

mod common;
use common::*;

#[test]
fn design_prints_the_papers_base_case() {
    let d = json(&["design", "--json"]);
    assert!((d["suspension_stiffness_n_per_m"].as_f64().unwrap() - 12182.83659).abs() < 5e-6);
    assert!((d["suspension_damping_n_s_per_m"].as_f64().unwrap() - 751.853455).abs() < 5e-7);
    assert!((d["ride_rate_n_per_m"].as_f64().unwrap() - 11448.74111).abs() < 5e-6);
    assert_eq!(d["natural_frequency_hz"].as_f64().unwrap(), 1.0);
    let body = &d["modes"][0];
    assert_eq!(body["kind"], "body_bounce");
    assert!(body["natural_frequency_hz"].as_f64().unwrap() > 0.99);
    assert_eq!(d["modes"][1]["kind"], "wheel_hop");
    assert!(d["modes"][1]["natural_frequency_hz"].as_f64().unwrap() > 9.0);
    // Human text names the quantities with units.
    let text = String::from_utf8(quarter_car(&["design"]).stdout).unwrap();
    assert!(
        text.contains("12182.836590 N/m") && text.contains("751.853455 N s/m"),
        "{text}"
    );
}

/// 200 % damping overdamps one pair of eigenvalues: `design` gives its two real poles and time
/// constants, no natural frequency or damping ratio, and names the other pair by what moves.
#[test]
fn design_of_an_overdamped_case_reports_two_real_poles() {
    let d = json(&["design", "--damping-ratio", "2", "--json"]);
    let modes = d["modes"].as_array().unwrap();
    let over: Vec<&serde_json::Value> =
        modes.iter().filter(|m| m["kind"] == "overdamped").collect();
    assert_eq!(over.len(), 1, "{modes:?}");
    assert!(
        over[0].get("natural_frequency_hz").is_none() && over[0].get("damping_ratio").is_none()
    );
    let rates: Vec<f64> = over[0]["pole_rates_per_s"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let taus: Vec<f64> = over[0]["time_constants_s"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    // Each rate is a root of the characteristic polynomial (m2 = 290, m1 = 59, Kw = 190000).
    let (m1, m2, kw) = (59.0f64, 290.0f64, 190_000.0f64);
    let ks = d["suspension_stiffness_n_per_m"].as_f64().unwrap();
    let c = d["suspension_damping_n_s_per_m"].as_f64().unwrap();
    for (r, tau) in rates.iter().zip(&taus) {
        let s = -r;
        let dd = m1 * m2 * s.powi(4)
            + c * (m1 + m2) * s.powi(3)
            + (ks * (m1 + m2) + kw * m2) * s * s
            + c * kw * s
            + ks * kw;
        assert!(
            dd.abs() < 1e-9 * (m1 * m2 * r.powi(4) + ks * kw),
            "{r}: {dd}"
        );
        assert!((r * tau - 1.0).abs() < 1e-12);
    }
    assert!(
        modes.iter().any(|m| m["kind"] == "body_and_wheel"),
        "{modes:?}"
    );
    let text = String::from_utf8(quarter_car(&["design", "--damping-ratio", "2"]).stdout).unwrap();
    assert!(
        text.contains("two real poles") && text.contains("time constants"),
        "{text}"
    );
    assert!(!text.contains("damping ratio 4.4"), "{text}");
    let r = json(&["response", "--damping-ratio", "2", "--json"]);
    let peaks = r["outputs"]["sprung_displacement"]["peaks"]
        .as_array()
        .unwrap();
    assert!(peaks.iter().all(|p| p["kind"] != "wheel_hop"), "{peaks:?}");
}

#[test]
fn design_from_stiffness_and_damping_or_frequency_and_ratio() {
    let d = json(&[
        "design",
        "--suspension-stiffness",
        "38000",
        "--suspension-damping",
        "1000",
        "--json",
    ]);
    assert!((d["natural_frequency_hz"].as_f64().unwrap() - 1.663115105).abs() < 5e-10);
    assert!((d["stiffness_ratio"].as_f64().unwrap() - 5.0).abs() < 1e-12);
    let d = json(&[
        "design",
        "--natural-frequency",
        "1.5",
        "--damping-ratio",
        "0.4",
        "--json",
    ]);
    assert!((d["suspension_stiffness_n_per_m"].as_f64().unwrap() - 29799.84726).abs() < 5e-6);
    assert!((d["damping_ratio"].as_f64().unwrap() - 0.4).abs() < 1e-12);
    // An integer-looking value is a double like any other.
    let d = json(&["design", "--suspension-stiffness", "20000", "--json"]);
    assert_eq!(d["suspension_stiffness_n_per_m"].as_f64().unwrap(), 20000.0);
}

#[test]
fn response_json_and_csv_cover_the_grid_and_peaks() {
    let r = json(&["response", "--json"]);
    let f = r["frequency_hz"].as_array().unwrap();
    assert_eq!(f.len(), 51);
    assert_eq!(f[50].as_f64().unwrap(), 25.0);
    let sprung = &r["outputs"]["sprung_displacement"];
    assert_eq!(sprung["gain_m_per_m"][0].as_f64().unwrap(), 1.0);
    let peaks = sprung["peaks"].as_array().unwrap();
    assert_eq!(peaks[0]["kind"], "body");
    let body_hz = peaks[0]["frequency_hz"].as_f64().unwrap();
    assert!(body_hz > 0.9 && body_hz < 1.05, "{body_hz}");
    assert_eq!(peaks[1]["kind"], "wheel_hop");
    assert!(r["outputs"]["sprung_acceleration"]["gain_per_s2"].is_array());

    let out = quarter_car(&[
        "response",
        "--csv",
        "--from-hz",
        "1",
        "--to-hz",
        "2",
        "--step-hz",
        "0.5",
    ]);
    let csv = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 4);
    assert!(lines[0].starts_with(
        "frequency_hz,sprung_displacement_gain_m_per_m,sprung_displacement_phase_deg"
    ));
    assert_eq!(lines[0].split(',').count(), 11);
    assert!(lines[3].starts_with("2,"));
}

#[test]
fn simulate_measures_the_analytic_gain() {
    let s = json(&["simulate", "--frequency", "1,9", "--json"]);
    let runs = s["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 2);
    for run in runs {
        for (name, output) in run["outputs"].as_object().unwrap() {
            let err = output["relative_gain_error"].as_f64().unwrap();
            assert!(err.abs() < 1e-4, "{name}: {err}");
            assert!(output["phase_error_deg"].as_f64().unwrap().abs() < 0.05);
        }
    }
    let out = quarter_car(&[
        "simulate",
        "--sweep-from-hz",
        "1",
        "--sweep-to-hz",
        "3",
        "--sweep-step-hz",
        "1",
        "--csv",
    ]);
    let csv = String::from_utf8(out.stdout).unwrap();
    assert_eq!(csv.lines().count(), 1 + 3 * 5);
}

#[test]
fn bad_input_names_the_option_and_value() {
    let cases: &[(&[&str], &str)] = &[
        (&["design", "--sprung-mass", "0"], "--sprung-mass = 0"),
        (&["design", "--unsprung-mass", "-3"], "--unsprung-mass = -3"),
        (
            &["design", "--tire-stiffness", "nan"],
            "--tire-stiffness = NaN",
        ),
        (
            &["design", "--suspension-stiffness", "inf"],
            "--suspension-stiffness = inf",
        ),
        (
            &["design", "--suspension-damping", "-1"],
            "--suspension-damping = -1",
        ),
        (
            &["design", "--damping-ratio", "-0.2"],
            "--damping-ratio -0.2",
        ),
        (
            &["design", "--natural-frequency", "5"],
            "--natural-frequency 5 Hz is out of reach",
        ),
        (
            &["response", "--from-hz", "10", "--to-hz", "5"],
            "--to-hz 5",
        ),
        (&["response", "--step-hz", "0"], "--step-hz 0"),
        (&["simulate", "--frequency", "0"], "--frequency 0"),
        (&["simulate", "--frequency", "600"], "--frequency 600"),
        (&["simulate", "--amplitude", "-1"], "--amplitude -1"),
        (&["simulate", "--dt", "0"], "--dt 0"),
        (
            &["simulate", "--dt", "0.1", "--integrator", "rk4"],
            "too large for rk4",
        ),
        (
            &[
                "simulate",
                "--sweep-from-hz",
                "5",
                "--sweep-to-hz",
                "1",
                "--sweep-step-hz",
                "1",
            ],
            "--sweep-to-hz 1",
        ),
        (&["simulate", "--settle", "soon"], "--settle \"soon\""),
        (&["simulate", "--suspension-damping", "0"], "zero damping"),
        (&["simulate", "--cycles", "0"], "--cycles 0"),
    ];
    for (args, expected) in cases {
        let stderr = fails(args);
        assert!(
            stderr.contains(expected),
            "{args:?}: expected {expected:?} in {stderr:?}"
        );
    }
    // clap's own errors (unknown option, missing value) exit non-zero too.
    fails(&["design", "--mass", "3"]);
    fails(&["simulate", "--frequency"]);
}
