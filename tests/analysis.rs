//! `quarter-car analyze`, `simulate-road` and `study` as a user runs them: recordings made by
//! the real binary (or written here with the library's recorder, for the bad inputs), analysed,
//! and the numbers checked against the analytic response.

mod common;
use common::*;

use std::path::Path;

use quarter_car::model::{
    find_peaks, frequency_response, Integrator, Model, Output as Out, Params,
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

/// The quarter car's closed form written out here, independently of the library: with
/// D(s) = m1 m2 s^4 + C (m1 + m2) s^3 + (Ks (m1 + m2) + Kw m2) s^2 + C Kw s + Ks Kw,
/// y2/r = Kw (C s + Ks) / D(s) and y2''/r = s^2 y2/r, at s = j 2 pi f.
fn y2_over_r(ks: f64, c: f64, f_hz: f64) -> (f64, f64) {
    let (m1, m2, kw) = (59.0f64, 290.0f64, 190_000.0f64);
    let w = 2.0 * std::f64::consts::PI * f_hz;
    // D(jw) = m1 m2 w^4 - (Ks (m1 + m2) + Kw m2) w^2 + Ks Kw + j (C Kw w - C (m1 + m2) w^3).
    let d_re = m1 * m2 * w.powi(4) - (ks * (m1 + m2) + kw * m2) * w * w + ks * kw;
    let d_im = c * kw * w - c * (m1 + m2) * w.powi(3);
    let gain = kw * (ks * ks + c * c * w * w).sqrt() / (d_re * d_re + d_im * d_im).sqrt();
    (gain, gain * w * w)
}

/// The paper's design rule: Ks from the natural frequency sqrt(RR / m2), C from the ratio.
fn paper_design(fn_hz: f64, zeta: f64) -> (f64, f64) {
    let (m2, kw) = (290.0f64, 190_000.0f64);
    let rr = (2.0 * std::f64::consts::PI * fn_hz).powi(2) * m2;
    let ks = rr * kw / (kw - rr);
    (ks, zeta * (4.0 * ks * m2).sqrt())
}

/// Every local maximum of `v` on 0.2 to 25 Hz: a 20000-point log scan brackets each, a ternary
/// search refines it.
fn maxima(v: &dyn Fn(f64) -> f64) -> Vec<(f64, f64)> {
    let n = 20_000;
    let x: Vec<f64> = (0..=n)
        .map(|i| 0.2 * (25.0f64 / 0.2).powf(i as f64 / n as f64))
        .collect();
    let y: Vec<f64> = x.iter().map(|&f| v(f)).collect();
    (1..n)
        .filter(|&i| y[i] > y[i - 1] && y[i] >= y[i + 1])
        .map(|i| {
            let (mut a, mut b) = (x[i - 1], x[i + 1]);
            for _ in 0..200 {
                let (c, d) = (a + (b - a) / 3.0, b - (b - a) / 3.0);
                if v(c) < v(d) {
                    a = c
                } else {
                    b = d
                }
            }
            let f = (a + b) / 2.0;
            (f, v(f))
        })
        .collect()
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * b.abs()
}

#[test]
#[allow(clippy::approx_constant)] // the paper's road, 0.02 sin(3.14 t)
fn study_reports_the_papers_numbers_checked_against_theory() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("study");
    let started = std::time::Instant::now();
    let s = json(&["study", "--out", out.to_str().unwrap(), "--json"]);
    eprintln!("study took {:.1} s", started.elapsed().as_secs_f64());
    assert!(
        f(&s["worst_relative_gain_error"]) < 1e-6,
        "{}",
        s["worst_relative_gain_error"]
    );
    let verdict = |section: &str, claim: &str| -> String {
        s["verdicts"]
            .as_array()
            .unwrap()
            .iter()
            .find(|v| v["section"] == section && v["claim"] == claim)
            .unwrap_or_else(|| panic!("no verdict {section} {claim}"))["verdict"]
            .as_str()
            .unwrap()
            .to_string()
    };
    // 4.2: each extremum where the closed form has it, measured beside it.
    let cases = s["section_4_2"].as_array().unwrap();
    assert_eq!(cases.len(), 6);
    let mut wheel_hop_rms = Vec::new();
    for (case, fn_hz) in cases.iter().zip([1.0, 1.16, 1.25, 1.5, 1.75, 2.0]) {
        let (ks, c) = paper_design(fn_hz, 0.2);
        assert!(close(
            f(&case["parameters"]["suspension_stiffness_n_per_m"]),
            ks,
            1e-12
        ));
        let gain = |fr: f64| y2_over_r(ks, c, fr).0;
        let msa = |fr: f64| gain(fr).powi(2) * 0.02 * (2.0 * std::f64::consts::PI * fr).powi(2);
        let rms = |fr: f64| y2_over_r(ks, c, fr).1 * 0.02 / 2f64.sqrt();
        for (key, value_key, v) in [
            ("gain_peaks", "gain_m_per_m", &gain as &dyn Fn(f64) -> f64),
            (
                "paper_msa_peaks",
                "value_m_per_s2",
                &msa as &dyn Fn(f64) -> f64,
            ),
            (
                "rms_acceleration_peaks",
                "value_m_per_s2",
                &rms as &dyn Fn(f64) -> f64,
            ),
        ] {
            let want = maxima(v);
            let got = case[key].as_array().unwrap();
            assert_eq!(
                got.len(),
                want.len(),
                "{fn_hz} Hz {key}: {got:?} vs {want:?}"
            );
            for (g, (wf, wv)) in got.iter().zip(&want) {
                assert!(
                    close(f(&g["frequency_hz"]), *wf, 1e-6),
                    "{fn_hz} Hz {key}: {g} vs {wf}"
                );
                let exact = f(&g[format!("exact_{value_key}").as_str()]);
                let measured = f(&g[format!("measured_{value_key}").as_str()]);
                assert!(close(exact, *wv, 1e-10), "{fn_hz} Hz {key}: {g} vs {wv}");
                assert!(close(measured, *wv, 1e-6), "{fn_hz} Hz {key}: {g} vs {wv}");
            }
            if key == "rms_acceleration_peaks" {
                wheel_hop_rms.push(want.last().unwrap().1);
            }
        }
        // Grid frequencies as written (3 digits), the located extrema at full precision.
        for fr in case["frequencies_hz"].as_array().unwrap() {
            let text = fr.to_string();
            assert!(
                text.len() <= 5 || text.len() > 12,
                "{fn_hz} Hz: frequency {text}"
            );
        }
    }
    // The wheel-hop RMS maxima rise with the natural frequency: so must the verdict say.
    assert!(
        wheel_hop_rms.windows(2).all(|w| w[1] > w[0]),
        "{wheel_hop_rms:?}"
    );
    assert_eq!(
        verdict(
            "4.2",
            "By the true RMS, the peak at wheel hop grows with the natural frequency"
        ),
        "holds"
    );
    // 4.3: the gain at 1 Hz exactly.
    let damping = s["section_4_3"].as_array().unwrap();
    let (ks, _) = paper_design(1.0, 0.2);
    for (d, zeta) in damping.iter().zip([0.1, 0.2, 0.4, 1.0, 2.0]) {
        let c = zeta * (4.0 * ks * 290.0f64).sqrt();
        let at = &d["at_resonance"];
        assert_eq!(f(&at["frequency_hz"]), 1.0);
        let want = y2_over_r(ks, c, 1.0).0;
        assert!(close(f(&at["exact_gain_m_per_m"]), want, 1e-10), "{d}");
        assert!(close(f(&at["measured_gain_m_per_m"]), want, 1e-6), "{d}");
    }
    // 4.4 steady state: on the closed form the acceleration still falls at 300 % damping, so
    // there is nothing above the least point to judge.
    let w44 = 3.14f64;
    for ratio in [5.0f64, 20.0] {
        let ks = 190_000.0 / ratio;
        let acc = |zeta: f64| {
            let c = zeta * (4.0 * ks * 290.0f64).sqrt();
            y2_over_r(ks, c, w44 / (2.0 * std::f64::consts::PI)).1 * 0.02
        };
        assert!(acc(3.0) < acc(2.9), "ratio {ratio}");
        let key = format!("ratio_{ratio:.0}");
        assert_eq!(
            s["section_4_4"]["summary"][key.as_str()]["steady_optimum_interior"],
            false
        );
    }
    assert_eq!(
        verdict(
            "4.4 steady",
            "More damping than the optimum: more acceleration, less travel"
        ),
        "not applicable"
    );
    // Plots: every layout check passed (axis labels, tick labels apart by their measured text
    // extents, legend outside the data, labels over no point), and every image exists.
    assert_eq!(
        s["plot_layout_problems"],
        serde_json::json!({}),
        "{}",
        s["plot_layout_problems"]
    );
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    let images: Vec<&str> = report
        .lines()
        .filter(|l| l.starts_with("!["))
        .map(|l| l.split('(').nth(1).unwrap().trim_end_matches(')'))
        .collect();
    assert_eq!(images.len(), 9, "{images:?}");
    for image in images {
        let png = std::fs::read(out.join(image)).unwrap();
        assert!(png.starts_with(b"\x89PNG"), "{image}");
        assert!(out.join(image.replace(".png", ".svg")).is_file(), "{image}");
    }
    assert!(report.contains("12182.83659"), "{report}");
    assert!(!report.contains("Plot layout problems"), "{report}");
    // The recordings stay, each keeping only what the report uses (about 150 MB in all, where
    // every state is about 650 MB), and `analyze` of a kept file gives the report's numbers bit for
    // bit (`study::tests` checks the bits; through JSON text, parsed by serde_json's default
    // parser, which is not correctly rounded, to 1e-15): the 4.4 steady amplitudes (gain times
    // the road amplitude) and 4.3's gain at 1 Hz.
    assert_eq!(s["recordings_kept"], true);
    assert_eq!(s["full_recordings"], false);
    let bytes: u64 = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "mcap"))
        .map(|p| std::fs::metadata(p).unwrap().len())
        .sum();
    assert_eq!(bytes, s["recorded_bytes"].as_u64().unwrap());
    assert!(bytes < 200_000_000, "{bytes} bytes of recordings");
    for row in s["section_4_4"]["runs"].as_array().unwrap() {
        let file = out.join(row["file"].as_str().unwrap());
        let a = json(&["analyze", file.to_str().unwrap(), "--json"]);
        let seg = &a["segments"][0]["outputs"];
        assert!(a["warnings"].as_array().unwrap().is_empty(), "{a}");
        assert!(
            close(
                f(&seg["sprung_acceleration"]["gain_per_s2"]) * 0.02,
                f(&row["steady_acceleration_amplitude_m_per_s2"]),
                1e-15
            ),
            "{row}"
        );
        assert!(
            close(
                f(&seg["suspension_travel"]["gain_m_per_m"]) * 0.02,
                f(&row["steady_travel_amplitude_m"]),
                1e-15
            ),
            "{row}"
        );
    }
    // The other readers of such a file: info names the windows (no other gap), replay makes
    // every step again and finds the kept ones bit for bit, metrics takes the last window.
    let file = out.join("4_4_ratio_20_damping_005pct.mcap");
    let file = file.to_str().unwrap();
    let info = json(&["info", file, "--json"]);
    assert_eq!(info["steps"]["recorded"], "fit_windows", "{info}");
    assert_eq!(info["steps"]["gaps_not_between_windows"], 0, "{info}");
    let windows = info["steps"]["recorded_windows"]
        .as_array()
        .unwrap()
        .clone();
    let kept: u64 = windows
        .iter()
        .map(|w| w[1].as_u64().unwrap() - w[0].as_u64().unwrap() + 1)
        .sum();
    assert_eq!(info["steps"]["count"].as_u64(), Some(kept), "{info}");
    let replay = json(&["replay", file, "--json"]);
    assert_eq!(replay["compared_states"].as_u64(), Some(kept), "{replay}");
    assert_eq!(
        replay["bit_identical_states"].as_u64(),
        Some(kept),
        "{replay}"
    );
    let metrics = json(&["metrics", "--recording", file, "--json"]);
    assert_eq!(&metrics["window"], windows.last().unwrap(), "{metrics}");
    for (d, zeta) in damping.iter().zip([10, 20, 40, 100, 200]) {
        let file = out.join(format!("4_3_damping_{zeta:03}pct.mcap"));
        let a = json(&["analyze", file.to_str().unwrap(), "--json"]);
        let at_1_hz = a["segments"]
            .as_array()
            .unwrap()
            .iter()
            .find(|seg| seg["frequency_hz"] == 1.0)
            .unwrap_or_else(|| panic!("{zeta} %: no 1 Hz segment"));
        assert!(
            close(
                f(&at_1_hz["outputs"]["sprung_displacement"]["gain_m_per_m"]),
                f(&d["at_resonance"]["measured_gain_m_per_m"]),
                1e-15
            ),
            "{zeta} %"
        );
    }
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
