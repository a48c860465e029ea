//! `quarter-car analyze`, `simulate-road` and `study` as a user runs them: recordings made by
//! the real binary (or written here with the library's recorder, for the bad inputs), analysed,
//! and the numbers checked against the analytic response.

mod common;
use common::*;

use std::path::Path;

use quarter_car::model::{
    find_peaks, frequency_response, Integrator, Model, Output as Out, Params, PeakKind,
};
use quarter_car::msgs::{Header, QuarterCarState, SuspensionParams};
use quarter_car::record::{schema, Qos, Recorder};
use quarter_car::road::{self, Road};
use ros2_client::builtin_interfaces::Time;
use serde_json::Value;

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

#[test]
fn stepped_sine_recording_matches_theory_within_0_1_percent_at_the_peaks_and_across_the_band() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("sweep.mcap");
    let p = Params::paper_base_case();
    let peaks = find_peaks(&p, Out::SprungDisplacement, 25.0);
    let mut freqs: Vec<f64> = (0..16)
        .map(|i| 0.2 * 125f64.powf(i as f64 / 15.0))
        .collect();
    freqs.extend(peaks.iter().map(|pk| pk.frequency_hz));
    let list = freqs
        .iter()
        .map(|x| format!("{x}"))
        .collect::<Vec<_>>()
        .join(",");
    ok(&[
        "simulate",
        "--frequency",
        &list,
        "--cycles",
        "4",
        "--out",
        file.to_str().unwrap(),
        "--json",
    ]);
    let plots = dir.path().join("plots");
    let a = json(&[
        "analyze",
        file.to_str().unwrap(),
        "--json",
        "--plot",
        plots.to_str().unwrap(),
    ]);
    assert_eq!(a["method"], "stepped_sine");
    let segments = a["segments"].as_array().unwrap();
    assert_eq!(segments.len(), freqs.len(), "{a}");
    for (seg, &fr) in segments.iter().zip(&freqs) {
        assert!((f(&seg["frequency_hz"]) - fr).abs() < 1e-9 * fr);
        for (name, o) in seg["outputs"].as_object().unwrap() {
            let e = f(&o["relative_gain_error"]);
            assert!(e.abs() < 1e-3, "{name} at {fr} Hz: error {e}");
            assert!(
                f(&o["phase_error_deg"]).abs() < 0.1,
                "{name} at {fr} Hz: {o}"
            );
        }
    }
    // At the peaks themselves: the measured gain is the analytic peak gain.
    for pk in &peaks {
        let seg = segments
            .iter()
            .find(|s| (f(&s["frequency_hz"]) - pk.frequency_hz).abs() < 1e-9)
            .unwrap();
        let g = f(&seg["outputs"]["sprung_displacement"]["gain_m_per_m"]);
        assert!(
            (g - pk.gain).abs() < 1e-3 * pk.gain,
            "{:?}: {g} vs {}",
            pk.kind,
            pk.gain
        );
    }
    assert!(
        a["excluded"].as_array().unwrap().is_empty(),
        "{}",
        a["excluded"]
    );
    for name in [
        "sprung_displacement_gain.png",
        "sprung_displacement_gain_log.svg",
        "sprung_acceleration_gain.svg",
    ] {
        let bytes = std::fs::read(plots.join(name)).unwrap();
        assert!(bytes.len() > 1000, "{name}");
    }
    // Table and CSV.
    let text = String::from_utf8(ok(&["analyze", file.to_str().unwrap()]).stdout).unwrap();
    assert!(
        text.contains("stepped_sine") && text.contains("largest |relative gain error|"),
        "{text}"
    );
    let csv = String::from_utf8(ok(&["analyze", file.to_str().unwrap(), "--csv"]).stdout).unwrap();
    assert_eq!(csv.lines().count(), 1 + 5 * freqs.len());
}

#[test]
fn chirp_h1_matches_theory_within_2_percent_where_coherent() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("chirp.mcap");
    ok(&[
        "simulate-road",
        "--road",
        "chirp",
        "--duration",
        "400",
        "--out",
        file.to_str().unwrap(),
    ]);
    let a = json(&["analyze", file.to_str().unwrap(), "--json"]);
    assert_eq!(a["method"], "h1", "{}", a["method_reason"]);
    let spectrum = &a["spectra"][0];
    let freqs = spectrum["frequency_hz"].as_array().unwrap();
    assert!(
        f(&freqs[0]) < 0.5 && f(&freqs[freqs.len() - 1]) > 20.0,
        "band {} .. {}",
        freqs[0],
        freqs[freqs.len() - 1]
    );
    let p = Params::paper_base_case();
    for o in Out::ALL {
        let col = &spectrum["outputs"][o.name()];
        let gains = col[format!("gain_{}", o.gain_key_suffix())]
            .as_array()
            .unwrap();
        let coherence = col["coherence"].as_array().unwrap();
        let mut checked = 0;
        for ((fr, g), c) in freqs.iter().zip(gains).zip(coherence) {
            if f(c) > 0.99 {
                let analytic = frequency_response(&p, o, f(fr)).norm();
                assert!(
                    (f(g) - analytic).abs() < 0.02 * analytic,
                    "{} at {fr} Hz: {g} vs {analytic} (coherence {c})",
                    o.name()
                );
                checked += 1;
            }
        }
        assert!(checked >= 100, "{}: only {checked} coherent bins", o.name());
    }
}

#[test]
fn iso_road_h1_is_coherent_and_close() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("iso.mcap");
    ok(&[
        "simulate-road",
        "--road",
        "iso8608",
        "--duration",
        "400",
        "--speed",
        "20",
        "--out",
        file.to_str().unwrap(),
    ]);
    let a = json(&["analyze", file.to_str().unwrap(), "--json"]);
    assert_eq!(a["method"], "h1");
    let s = &a["spectra"][0];
    assert!(
        s["bins_between_lines_left_out"].as_u64().unwrap() > 0,
        "the line spectrum's gaps are left out"
    );
    // The ISO road is a sum of 256 cosines: between its lines the bins hold leakage. What is
    // reported is coherent and close (see benches/ANALYSIS_BENCH.md for the worst case).
    let worst = f(&a["summary"]["unsprung_displacement"]["max_abs_relative_gain_error"]);
    assert!(worst < 0.02, "{worst}");
}

#[test]
fn study_reports_the_papers_numbers_checked_against_theory() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("study");
    let started = std::time::Instant::now();
    let s = json(&["study", "--out", out.to_str().unwrap(), "--json"]);
    eprintln!("study took {:.1} s", started.elapsed().as_secs_f64());
    assert!(f(&s["worst_relative_gain_error"]) < 1e-3);
    // 4.1 / 4.2: per case, the measured peaks against find_peaks of the case's parameters.
    let cases = s["section_4_2"].as_array().unwrap();
    assert_eq!(cases.len(), 6);
    let mut previous_body_gain = 0.0;
    for case in cases {
        let q = &case["parameters"];
        let p = Params::new(
            f(&q["sprung_mass_kg"]),
            f(&q["unsprung_mass_kg"]),
            f(&q["suspension_stiffness_n_per_m"]),
            f(&q["suspension_damping_n_s_per_m"]),
            f(&q["tire_stiffness_n_per_m"]),
        )
        .unwrap();
        let theory = find_peaks(&p, Out::SprungDisplacement, 25.0);
        let peaks = case["peaks"].as_array().unwrap();
        assert_eq!(peaks.len(), theory.len(), "{case}");
        for (m, t) in peaks.iter().zip(&theory) {
            assert!(
                (f(&m["measured_gain_m_per_m"]) - t.gain).abs() < 1e-3 * t.gain,
                "{m} vs {t:?}"
            );
            // The frequency from a parabola through points 3 % apart: to 0.5 %.
            assert!(
                (f(&m["measured_frequency_hz"]) - t.frequency_hz).abs() < 5e-3 * t.frequency_hz,
                "{m} vs {t:?}"
            );
        }
        let body = theory.iter().find(|t| t.kind == PeakKind::Body).unwrap();
        assert!(
            body.gain > previous_body_gain,
            "the paper: higher natural frequency, higher gain"
        );
        previous_body_gain = body.gain;
        // The paper's mean square acceleration at the body peak: gain^2 A w^2 on the grid; the
        // analytic maximum bounds it from above and is near.
        let msa = f(&case["paper_msa_body_peak"]["value_m_per_s2"]);
        let fm = f(&case["paper_msa_body_peak"]["frequency_hz"]);
        let analytic = frequency_response(&p, Out::SprungDisplacement, fm)
            .norm()
            .powi(2)
            * 0.02
            * (2.0 * std::f64::consts::PI * fm).powi(2);
        assert!(
            (msa - analytic).abs() < 2e-3 * analytic,
            "{msa} vs {analytic}"
        );
    }
    // 4.3: damping ratios as the paper's table and their peaks.
    let damping = s["section_4_3"].as_array().unwrap();
    let ratios: Vec<f64> = damping.iter().map(|d| f(&d["damping_ratio"])).collect();
    for (r, want) in ratios.iter().zip([0.1, 0.2, 0.4, 1.0, 2.0]) {
        assert!((r - want).abs() < 1e-12);
    }
    // 4.4: the steady amplitudes against the analytic ones, and the start-up optimum inside.
    for run in s["section_4_4"]["runs"].as_array().unwrap() {
        let (m, a) = (
            f(&run["steady_acceleration_amplitude_m_per_s2"]),
            f(&run["analytic_acceleration_amplitude_m_per_s2"]),
        );
        assert!((m - a).abs() < 1e-3 * a, "{run}");
        assert!(f(&run["startup_max_acceleration_m_per_s2"]) >= m);
    }
    assert_eq!(
        s["section_4_4"]["summary"]["ratio_5"]["startup_optimum_interior"],
        true
    );
    // The report: images that exist, numbers, verdicts.
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    for line in report.lines().filter(|l| l.starts_with("![")) {
        let image = line.split('(').nth(1).unwrap().trim_end_matches(')');
        assert!(out.join(image).is_file(), "{image}");
        assert!(out.join(image.replace(".png", ".svg")).is_file(), "{image}");
    }
    assert!(report.contains("**holds**") && report.contains("**does not hold**"));
    assert!(
        report.contains("| body | 0.97") && report.contains("12182.83659"),
        "{report}"
    );
    assert!(out.join("4_2_fn_1.00hz.mcap").is_file());
}

/// Writes states (and parameter sets at given steps) in the node's layout.
fn write_recording(
    path: &Path,
    states: &[(u64, quarter_car::model::Outputs)],
    params: &[(u64, Params)],
    dt_s: f64,
    with_states: bool,
) {
    let mut rec = Recorder::create(path, quarter_car::record::Overwrite::Replace).unwrap();
    let sc = rec
        .add_channel(
            "/quarter_car/state",
            &schema::QUARTER_CAR_STATE,
            Qos::DEFAULT,
        )
        .unwrap();
    let pc = rec
        .add_channel(
            "/quarter_car/suspension_params",
            &schema::SUSPENSION_PARAMS,
            Qos::DEFAULT,
        )
        .unwrap();
    let mut pi = 0;
    for (step, out) in states {
        while pi < params.len() && params[pi].0 <= *step {
            let [m2, m1, ks, c, kw] = params[pi].1.to_array();
            let t = ((params[pi].0 as f64) * dt_s * 1e9) as u64;
            rec.write(
                pc,
                t,
                t,
                &SuspensionParams {
                    sprung_mass: m2,
                    unsprung_mass: m1,
                    suspension_stiffness: ks,
                    suspension_damping: c,
                    tire_stiffness: kw,
                },
            )
            .unwrap();
            pi += 1;
        }
        if with_states {
            let t = (*step as f64 * dt_s * 1e9).round() as u64;
            rec.write(
                sc,
                t,
                t,
                &QuarterCarState::from_outputs(
                    Header::new(Time::from_nanos(t as i64), "quarter_car"),
                    *step,
                    out,
                ),
            )
            .unwrap();
        }
    }
    rec.finish().unwrap();
}

fn sine_states(
    params: &[(u64, Params)],
    f_hz: f64,
    steps: u64,
) -> Vec<(u64, quarter_car::model::Outputs)> {
    let road = road::Sine {
        amplitude_m: 0.02,
        frequency_hz: f_hz,
    };
    let mut model = Model::new(params[0].1, 1e-3, Integrator::Exact).unwrap();
    let mut out = Vec::new();
    for k in 0..steps {
        if let Some((_, p)) = params.iter().find(|(s, _)| *s == k + 1 && k > 0) {
            model.set_params(*p).unwrap();
        }
        let _ = road.displacement_m(0.0);
        out.push((k + 1, model.step(road::span(&road, k, 1e-3))));
    }
    out
}

#[test]
fn bad_inputs_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let p = Params::paper_base_case();
    let path = |n: &str| dir.path().join(n).to_str().unwrap().to_string();
    // No state topic at all.
    write_recording(
        Path::new(&path("nostates.mcap")),
        &sine_states(&[(0, p)], 2.0, 10),
        &[(0, p)],
        1e-3,
        false,
    );
    let e = fails(&["analyze", &path("nostates.mcap")]);
    assert!(
        e.contains("QuarterCarState") && e.contains("nostates.mcap"),
        "{e}"
    );
    // Not MCAP.
    std::fs::write(path("text.mcap"), "hello").unwrap();
    let e = fails(&["analyze", &path("text.mcap")]);
    assert!(e.contains("not an MCAP file"), "{e}");
    // Too short for one settled cycle.
    write_recording(
        Path::new(&path("short.mcap")),
        &sine_states(&[(0, p)], 2.0, 3000),
        &[(0, p)],
        1e-3,
        true,
    );
    let e = fails(&["analyze", &path("short.mcap")]);
    assert!(
        e.contains("too short for one settled cycle") && e.contains("needs"),
        "{e}"
    );
    // A zero road.
    let zero: Vec<_> = (1..5000)
        .map(|k| (k, quarter_car::model::Outputs::default()))
        .collect();
    write_recording(Path::new(&path("zero.mcap")), &zero, &[(0, p)], 1e-3, true);
    let e = fails(&["analyze", &path("zero.mcap")]);
    assert!(e.contains("road displacement is 0 throughout"), "{e}");
    // Gaps in step: split, each side analysed alone, said so.
    let mut states = sine_states(&[(0, p)], 2.0, 80_000);
    states.drain(40_000..40_050);
    write_recording(
        Path::new(&path("gaps.mcap")),
        &states,
        &[(0, p)],
        1e-3,
        true,
    );
    let out = ok(&["analyze", &path("gaps.mcap"), "--json"]);
    let a: Value = serde_json::from_slice(&out.stdout).unwrap();
    let notes = a["notes"].to_string();
    assert!(
        notes.contains("gap in step after step 40000") && notes.contains("50 states missing"),
        "{notes}"
    );
    assert!(String::from_utf8_lossy(&out.stderr).contains("gap in step"));
    for seg in a["segments"].as_array().unwrap() {
        let (lo, hi) = (
            seg["first_step"].as_u64().unwrap(),
            seg["last_step"].as_u64().unwrap(),
        );
        assert!(
            hi <= 40_000 || lo > 40_050,
            "a segment spans the gap: {seg}"
        );
        assert!(f(&seg["outputs"]["sprung_displacement"]["relative_gain_error"]).abs() < 1e-3);
    }
    // Parameters changed mid-run: split, each side with its own analytic values.
    let stiff = Params::from_design(290.0, 59.0, 190_000.0, 1.5, 0.2).unwrap();
    let sets = [(0, p), (40_001, stiff)];
    write_recording(
        Path::new(&path("change.mcap")),
        &sine_states(&sets, 2.0, 80_000),
        &sets,
        1e-3,
        true,
    );
    let a = json(&["analyze", &path("change.mcap"), "--json"]);
    assert!(
        a["notes"]
            .to_string()
            .contains("parameters changed at step 40001"),
        "{}",
        a["notes"]
    );
    let segs = a["segments"].as_array().unwrap();
    assert_eq!(segs.len(), 2, "{a}");
    let after = f(&segs[1]["outputs"]["sprung_displacement"]["analytic_gain_m_per_m"]);
    assert!(
        (after - frequency_response(&stiff, Out::SprungDisplacement, 2.0).norm()).abs() < 1e-12
    );
    for seg in segs {
        assert!(
            f(&seg["outputs"]["sprung_displacement"]["relative_gain_error"]).abs() < 1e-3,
            "{seg}"
        );
    }
    // Bad options.
    let e = fails(&["analyze", &path("gaps.mcap"), "--segment-s", "-1"]);
    assert!(e.contains("--segment-s -1"), "{e}");
    let e = fails(&[
        "simulate-road",
        "--road",
        "chirp",
        "--chirp-end-hz",
        "600",
        "--out",
        &path("x.mcap"),
    ]);
    assert!(e.contains("--chirp-end-hz 600"), "{e}");
    let e = fails(&[
        "simulate-road",
        "--road",
        "iso8608",
        "--road-class",
        "Z",
        "--out",
        &path("x.mcap"),
    ]);
    assert!(e.contains("--road-class \"Z\""), "{e}");
    // The option's first name still works.
    let e = fails(&[
        "simulate-road",
        "--road",
        "iso8608",
        "--iso-class",
        "Z",
        "--out",
        &path("x.mcap"),
    ]);
    assert!(e.contains("--road-class \"Z\""), "{e}");
}
