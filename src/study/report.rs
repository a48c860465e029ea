//! The report: the paper's tables beside ours, the verdicts, the plots, and `study.json`.

use std::collections::BTreeMap;
use std::path::Path;

use serde::Serialize;

use super::exact::{
    analytic_curve, find_kind, locate, log_grid_between, measured_curve, mode_words, Located,
    LocatedReport, Quantity,
};
use super::section_4_4::{section_4_4, RatioSummary};
use super::verdict::{
    argmax, argmin, join, judge, resolution, resolution_pick, strictly_increasing, Claims, Verdict,
    VerdictReport,
};
use super::{
    draw, write, CaseParams, CaseResult, Run, Run44, StudyError, DAMPING_RATIOS, GRID_HZ,
    NATURAL_FREQUENCIES_HZ, SECTION_4_3_RESONANCE_HZ,
};
use crate::analysis::plot::{Curve, Marker, Plot, Scale};
use crate::model::{frequency_response, Output, Params, PeakKind};

/// A 4.2 case: its parameters and the located maxima of its gain, paper's MSA and RMS y2''.
type Row42 = (Params, Vec<Located>, Vec<Located>, Vec<Located>);

#[allow(clippy::too_many_lines, clippy::approx_constant)] // the paper's tables, as printed
pub(super) fn report(
    out: &Path,
    results: &[CaseResult],
    rows_4_4: &[Run44],
    run: Run,
) -> Result<StudySummary, StudyError> {
    let mut problems: BTreeMap<String, Vec<String>> = BTreeMap::new();
    let by = |name: &str| results.iter().find(|r| r.case.name == name);
    let fam_42: Vec<&CaseResult> = results
        .iter()
        .filter(|r| r.case.name.starts_with("4_2"))
        .collect();
    let fam_43: Vec<&CaseResult> = results
        .iter()
        .filter(|r| r.case.name.starts_with("4_3"))
        .collect();
    let base = by("4_2_fn_1.00hz").expect("the base case is part of the study");
    let mut c = Claims {
        md: String::new(),
        list: Vec::new(),
    };
    c.md.push_str("# The paper's section 4, reproduced\n\n");
    c.md.push_str(&format!(
        "Every case below was simulated from rest as a batch run (exact integrator, step {} ms), recorded to MCAP and analysed back from the recording with `quarter-car analyze`'s estimator (a sine fit over {} whole cycles after the slowest mode has decayed by 1e-8, per frequency). {} simulated steps in {:.2} s of wall time.\n\n",
        run.dt_s * 1e3, run.cycles, run.total_steps, run.wall_s
    ));
    c.md.push_str("How the numbers are found: every extremum stated (a peak of the gain, of the mean square or RMS acceleration, an optimum damping) is located on the closed-form response (a dense logarithmic scan brackets it, golden-section search refines it to the limit of f64), and that exact frequency is one of the frequencies recorded, so the value measured from the recording stands beside the exact one with its relative error. Verdicts are taken on the exact values, and each says whether the measured values are fine enough to bear it out; where they are not, the verdict is **cannot judge**, with the closed form's answer beside it. A claim whose premise is empty (an optimum at the end of the range, with nothing beyond it) is **not applicable**, with the reason. The response grid: 24 frequencies from 0.2 to 25 Hz, log-spaced and written to 3 digits, plus 1 Hz and each case's exact extrema.\n\n");
    c.md.push_str(&if run.full {
        format!("Recordings: every state of every case, in this folder ({:.0} MB).\n\n", run.recorded_bytes as f64 / 1e6)
    } else {
        format!("Recordings: in this folder, each case's MCAP file keeping only what this report uses ({:.1} MB in all): every frequency's fit window (from the state before the fit's first step to the segment's last), and for 4.4 also the start-up from rest up to its largest values; the metadata says so (`recorded: fit_windows`, with the windows), and `quarter-car analyze` of a file gives this report's gains. `quarter-car study --full-recordings` records every state (about 650 MB).\n\n", run.recorded_bytes as f64 / 1e6)
    });
    let mut worst = 0.0f64;
    for r in results {
        for seg in &r.analysis.segments {
            for e in &seg.estimates {
                if e.analytic_gain > 0.0 {
                    worst = worst.max(e.relative_gain_error().abs());
                }
            }
        }
    }
    c.md.push_str(&format!("Largest relative gain error of any output at any frequency of any case against the closed form: {worst:.2e}.\n\n"));

    // 4.1
    c.md.push_str("## 4.1 Response gain of the base case\n\n![gain, linear axes](4_1_gain.png)\n![gain, log axes](4_1_gain_log.png)\n\n");
    let p = base.case.params;
    c.md.push_str("| parameter | paper | ours |\n|---|---|---|\n");
    for (name, paper, ours) in [
        ("tyre stiffness [N/m]", 190000.0, p.tire_stiffness_n_per_m()),
        ("natural frequency [Hz]", 1.0, p.natural_frequency_hz()),
        (
            "angular natural frequency [rad/s]",
            6.283185307,
            p.natural_frequency_rad_per_s(),
        ),
        ("ride rate [N/m]", 11448.74111, p.ride_rate_n_per_m()),
        (
            "suspension stiffness [N/m]",
            12182.83659,
            p.suspension_stiffness_n_per_m(),
        ),
        ("damping ratio", 0.2, p.damping_ratio()),
        (
            "suspension damping [N s/m]",
            751.853455,
            p.suspension_damping_n_s_per_m(),
        ),
    ] {
        c.md.push_str(&format!("| {name} | {paper} | {ours:.6} |\n"));
    }
    let base_peaks = locate(&p, &base.analysis, Quantity::Gain);
    c.md.push_str("\n| peak of y2/r (mode) | exact frequency [Hz] | exact gain [m/m] | measured gain at that frequency [m/m] | relative error |\n|---|---|---|---|---|\n");
    for pk in &base_peaks {
        c.md.push_str(&format!(
            "| {} | {:.6} | {:.6} | {} | {} |\n",
            pk.kind.describe(pk.frequency_hz),
            pk.frequency_hz,
            pk.exact,
            pk.measured
                .map_or("not measured".into(), |m| format!("{m:.6}")),
            pk.error().map_or("-".into(), |e| format!("{e:.1e}"))
        ));
    }
    let pts = measured_curve(&base.analysis, Quantity::Gain);
    let first = pts[0];
    let last = *pts.last().unwrap_or(&first);
    let g0 = frequency_response(&p, Output::SprungDisplacement, 0.0).norm();
    let at = |f: f64| Quantity::Gain.exact(&p, f);
    c.md.push_str("\nThe paper's conclusions:\n\n");
    c.claim(
        "4.1",
        "Gain 1 at 0 Hz",
        Verdict::Holds((g0 - 1.0).abs() < 1e-12),
        &format!(
            "exact gain at 0 Hz {g0:.12}; at {} Hz, the lowest frequency run, exact {:.6}, measured {:.6}",
            first.0,
            at(first.0),
            first.1
        ),
    );
    let body = find_kind(&base_peaks, PeakKind::Body);
    let hop = find_kind(&base_peaks, PeakKind::WheelHop);
    match body {
        Some(b) => c.claim(
            "4.1",
            "The gain rises to a maximum at resonance",
            Verdict::Holds(b.exact > 1.0),
            &format!(
                "body-bounce peak {}; the bounce natural frequency sqrt(RR/m2) is {:.4} Hz: the peak sits {:.2} % below it, as damping moves a peak of transmissibility",
                b.cell(5),
                p.natural_frequency_hz(),
                100.0 * (1.0 - b.frequency_hz / p.natural_frequency_hz())
            ),
        ),
        None => c.claim("4.1", "The gain rises to a maximum at resonance", Verdict::Holds(false), "the closed form has no body-bounce peak"),
    }
    match hop {
        Some(h) => c.claim(
            "4.1",
            "A slight increase at wheel hop",
            Verdict::Holds(true),
            &format!(
                "a local maximum {}; wheel hop sqrt((Ks+Kw)/m1)/2pi = {:.3} Hz",
                h.cell(5),
                p.wheel_hop_frequency_hz()
            ),
        ),
        None => c.claim(
            "4.1",
            "A slight increase at wheel hop",
            Verdict::Holds(false),
            "the closed form has no local maximum near wheel hop",
        ),
    }
    let hop_f = hop.map_or(10.0, |h| h.frequency_hz);
    let falling = (0..=200)
        .map(|i| hop_f * (GRID_HZ.1 / hop_f).powf(i as f64 / 200.0))
        .map(at)
        .collect::<Vec<_>>()
        .windows(2)
        .all(|w| w[1] < w[0]);
    c.claim(
        "4.1",
        "Beyond wheel hop the gain tends to 0",
        Verdict::Holds(falling && at(last.0) < 0.05),
        &format!(
            "the exact gain falls all the way from the wheel-hop peak to {} Hz, where it is {:.5} (measured {:.5}), and as 1/f^3 beyond",
            last.0,
            at(last.0),
            last.1
        ),
    );
    c.md.push('\n');
    let pl =
        |title: &str, y: &str, curves: Vec<Curve>, markers: Vec<Marker>, xs: Scale, ys: Scale| {
            Plot {
                title: title.into(),
                x_label: "road frequency [Hz]".into(),
                y_label: y.into(),
                x_scale: xs,
                y_scale: ys,
                curves,
                markers,
            }
        };
    let base_curves = vec![
        Curve::line("y2/r, closed form", analytic_curve(&p, Quantity::Gain), 0),
        Curve::markers("y2/r, measured from the recording", pts.clone(), 1),
    ];
    let base_markers: Vec<Marker> = base_peaks
        .iter()
        .map(|pk| Marker {
            at: (pk.frequency_hz, pk.exact),
            label: format!(
                "{} peak {:.4} at {:.3} Hz",
                pk.kind.describe(pk.frequency_hz),
                pk.exact,
                pk.frequency_hz
            ),
            color: 1,
        })
        .collect();
    for (stem, s) in [("4_1_gain", Scale::Linear), ("4_1_gain_log", Scale::Log)] {
        draw(
            &pl(
                "4.1 response gain y2/r, base case",
                "gain y2/r [m/m]",
                base_curves.clone(),
                base_markers.clone(),
                s,
                s,
            ),
            out,
            stem,
            &mut problems,
        )?;
    }

    // 4.1 family + 4.2
    c.md.push_str("## 4.1 (family) and 4.2: natural frequencies 1 to 2 Hz\n\n![gain family](4_1_family.png)\n![mean square acceleration](4_2_msa.png)\n![RMS acceleration](4_2_rms.png)\n\n");
    c.md.push_str("Peaks of y2/r: exact value at the exact frequency, and the value measured there.\n\n| fn [Hz] | paper Ks [N/m] | our Ks [N/m] | paper C [N s/m] | our C [N s/m] | paper RR [N/m] | our RR [N/m] | body-bounce peak of y2/r | wheel-hop peak of y2/r |\n|---|---|---|---|---|---|---|---|---|\n");
    let paper_42 = [
        (12182.83659, 751.853453, 11448.74),
        (16764.73031, 881.9770328, 15405.43),
        (19747.94325, 957.2379887, 17888.66),
        (29799.84726, 1175.888138, 25759.67),
        (42996.07795, 1412.451067, 35061.77),
        (60337.99864, 1673.225365, 45794.96),
    ];
    let none = || "no local maximum".to_string();
    let mut family_json = Vec::new();
    let mut rows = Vec::new();
    for (r, (pks, pc, prr)) in fam_42.iter().zip(paper_42) {
        let q = r.case.params;
        let gain = locate(&q, &r.analysis, Quantity::Gain);
        let msa = locate(&q, &r.analysis, Quantity::PaperMsa);
        let rms = locate(&q, &r.analysis, Quantity::RmsAcceleration);
        c.md.push_str(&format!(
            "| {:.2} | {pks} | {:.5} | {pc} | {:.5} | {prr} | {:.2} | {} | {} |\n",
            q.natural_frequency_hz(),
            q.suspension_stiffness_n_per_m(),
            q.suspension_damping_n_s_per_m(),
            q.ride_rate_n_per_m(),
            find_kind(&gain, PeakKind::Body).map_or_else(none, |x| x.cell(4)),
            find_kind(&gain, PeakKind::WheelHop).map_or_else(none, |x| x.cell(4)),
        ));
        family_json.push(Case42 {
            case: r.case.name.clone(),
            file: r.file.file_name().map(|f| f.to_string_lossy().to_string()),
            parameters: CaseParams::of(&q),
            frequencies_hz: r
                .analysis
                .estimates(Output::SprungDisplacement)
                .iter()
                .map(|e| e.frequency_hz)
                .collect(),
            gain_peaks: reports(&gain, "gain_m_per_m"),
            paper_msa_peaks: reports(&msa, "value_m_per_s2"),
            rms_acceleration_peaks: reports(&rms, "value_m_per_s2"),
        });
        rows.push((q, gain, msa, rms));
    }
    let series = |pick: &dyn Fn(&Row42) -> Option<Located>| -> (Vec<f64>, Vec<Option<f64>>) {
        rows.iter()
            .map(|r| pick(r).map_or((f64::NAN, None), |x| (x.exact, x.measured)))
            .unzip()
    };
    let (body_gain, body_gain_m) = series(&|r| find_kind(&r.1, PeakKind::Body));
    let (msa_b, msa_b_m) = series(&|r| find_kind(&r.2, PeakKind::Body));
    let (msa_h, msa_h_m) = series(&|r| find_kind(&r.2, PeakKind::WheelHop));
    let (rms_b, rms_b_m) = series(&|r| find_kind(&r.3, PeakKind::Body));
    let (rms_h, rms_h_m) = series(&|r| find_kind(&r.3, PeakKind::WheelHop));
    c.md.push('\n');
    c.claim(
        "4.1",
        "The gain is higher for a higher natural frequency",
        judge(
            strictly_increasing(&body_gain),
            &resolution(&body_gain, &body_gain_m),
        ),
        &format!(
            "exact body-bounce peak gains {} for fn = 1 to 2 Hz; {}",
            join(&body_gain, 5, " < "),
            resolution(&body_gain, &body_gain_m)
        ),
    );
    c.md.push_str("\nThe paper's \"mean square acceleration\" (MSA) is gain squared times the peak road acceleration A w^2, not a mean square; the true RMS of y2'' under the road A sin(w t) is (y2''/r gain) A / sqrt(2). Both, at their exact local maxima (the frequency of each differs from the gain peak's), with the values measured there:\n\n");
    c.md.push_str("| fn [Hz] | paper's MSA, body-bounce maximum [m/s^2] | paper's MSA, wheel-hop maximum [m/s^2] | RMS y2'', body-bounce maximum [m/s^2] | RMS y2'', wheel-hop maximum [m/s^2] |\n|---|---|---|---|---|\n");
    for (q, _, msa, rms) in &rows {
        c.md.push_str(&format!(
            "| {:.2} | {} | {} | {} | {} |\n",
            q.natural_frequency_hz(),
            find_kind(msa, PeakKind::Body).map_or_else(none, |x| x.cell(4)),
            find_kind(msa, PeakKind::WheelHop).map_or_else(none, |x| x.cell(4)),
            find_kind(rms, PeakKind::Body).map_or_else(none, |x| x.cell(4)),
            find_kind(rms, PeakKind::WheelHop).map_or_else(none, |x| x.cell(4)),
        ));
    }
    c.md.push('\n');
    let fns = NATURAL_FREQUENCIES_HZ;
    c.claim(
        "4.2",
        "The mean square acceleration is largest for 2 Hz",
        judge(
            argmax(&msa_b) == 5,
            &resolution_pick(&msa_b, &msa_b_m, &argmax),
        ),
        &format!(
            "largest exact body-bounce MSA maximum {:.4} m/s^2, for fn = {} Hz; {}",
            msa_b[argmax(&msa_b)],
            fns[argmax(&msa_b)],
            resolution_pick(&msa_b, &msa_b_m, &argmax)
        ),
    );
    c.claim(
        "4.2",
        "The stiffer the spring, the larger the MSA peak at resonance",
        judge(strictly_increasing(&msa_b), &resolution(&msa_b, &msa_b_m)),
        &format!(
            "{} m/s^2; {}",
            join(&msa_b, 4, " < "),
            resolution(&msa_b, &msa_b_m)
        ),
    );
    c.claim(
        "4.2",
        "The MSA is least for 1 Hz",
        judge(
            argmin(&msa_b) == 0,
            &resolution_pick(&msa_b, &msa_b_m, &argmin),
        ),
        &format!(
            "smallest {:.4} m/s^2, for fn = {} Hz; {}",
            msa_b[argmin(&msa_b)],
            fns[argmin(&msa_b)],
            resolution_pick(&msa_b, &msa_b_m, &argmin)
        ),
    );
    c.claim(
        "4.2",
        "Stiffer springs give more MSA at wheel hop too",
        judge(strictly_increasing(&msa_h), &resolution(&msa_h, &msa_h_m)),
        &format!(
            "exact wheel-hop MSA maxima {} m/s^2; {}",
            join(&msa_h, 4, ", "),
            resolution(&msa_h, &msa_h_m)
        ),
    );
    c.claim(
        "4.2",
        "By the true RMS, the peak near bounce grows with the natural frequency",
        judge(strictly_increasing(&rms_b), &resolution(&rms_b, &rms_b_m)),
        &format!(
            "exact maxima {} m/s^2; {}",
            join(&rms_b, 4, ", "),
            resolution(&rms_b, &rms_b_m)
        ),
    );
    c.claim(
        "4.2",
        "By the true RMS, the peak at wheel hop grows with the natural frequency",
        judge(strictly_increasing(&rms_h), &resolution(&rms_h, &rms_h_m)),
        &format!(
            "exact maxima {} m/s^2; {}",
            join(&rms_h, 4, ", "),
            resolution(&rms_h, &rms_h_m)
        ),
    );
    c.md.push('\n');
    let fam_curves = |q: Quantity, what: &str| -> Vec<Curve> {
        let mut v = Vec::new();
        for (i, r) in fam_42.iter().enumerate() {
            v.push(Curve::thin(
                &format!("{}, {what} closed form", r.case.label),
                analytic_curve(&r.case.params, q),
                i,
            ));
            v.push(Curve::markers(
                &format!("{}, measured", r.case.label),
                measured_curve(&r.analysis, q),
                i,
            ));
        }
        v
    };
    draw(
        &pl(
            "4.1 response gain y2/r, natural frequencies 1 to 2 Hz",
            "gain y2/r [m/m]",
            fam_curves(Quantity::Gain, "y2/r"),
            vec![],
            Scale::Log,
            Scale::Linear,
        ),
        out,
        "4_1_family",
        &mut problems,
    )?;
    draw(
        &pl(
            "4.2 the paper's mean square acceleration: gain^2 x A w^2",
            "paper's MSA [m/s^2]",
            fam_curves(Quantity::PaperMsa, "MSA"),
            vec![],
            Scale::Log,
            Scale::Linear,
        ),
        out,
        "4_2_msa",
        &mut problems,
    )?;
    draw(
        &pl(
            "4.2 true RMS sprung-mass acceleration, road 0.02 sin(w t)",
            "RMS y2'' [m/s^2]",
            fam_curves(Quantity::RmsAcceleration, "RMS"),
            vec![],
            Scale::Log,
            Scale::Linear,
        ),
        out,
        "4_2_rms",
        &mut problems,
    )?;

    // 4.3
    let beyond_f = log_grid_between(2.0, GRID_HZ.1);
    c.md.push_str("## 4.3 Damping 10 to 200 % of critical\n\n![damping family](4_3_damping.png)\n![damping family, log axes](4_3_damping_log.png)\n\n");
    c.md.push_str(&format!("\"At resonance\" is read as at 1 Hz, the natural frequency of every case here; \"beyond it\" as the mean of y2/r over the {} grid frequencies from 2 to 25 Hz that every case shares ({} Hz).\n\n", beyond_f.len(), beyond_f.iter().map(|f| f.to_string()).collect::<Vec<_>>().join(", ")));
    c.md.push_str("| damping | paper C [N s/m] | our C [N s/m] | largest y2/r, 0.2 to 25 Hz (exact, located) | y2/r at 1 Hz: exact | measured at 1 Hz (error) | mean y2/r, 2 to 25 Hz: exact | measured (error) |\n|---|---|---|---|---|---|---|---|\n");
    let paper_43 = [375.92, 751.85, 1503.70, 3759.26, 7518.5];
    let mut damping_json = Vec::new();
    let (mut at1, mut at1_m, mut mean, mut mean_m, mut top, mut top_m) = (
        Vec::new(),
        Vec::new(),
        Vec::new(),
        Vec::new(),
        Vec::new(),
        Vec::new(),
    );
    for (r, pc) in fam_43.iter().zip(paper_43) {
        let q = r.case.params;
        let peaks = locate(&q, &r.analysis, Quantity::Gain);
        // The largest gain anywhere: the highest local maximum, or an end of the range.
        let highest = peaks
            .iter()
            .copied()
            .max_by(|a, b| a.exact.total_cmp(&b.exact));
        let x1 = Quantity::Gain.exact(&q, SECTION_4_3_RESONANCE_HZ);
        let m1 = Quantity::Gain.measured(&r.analysis, SECTION_4_3_RESONANCE_HZ);
        let xs: Vec<f64> = beyond_f
            .iter()
            .map(|&f| Quantity::Gain.exact(&q, f))
            .collect();
        let ms: Option<Vec<f64>> = beyond_f
            .iter()
            .map(|&f| Quantity::Gain.measured(&r.analysis, f))
            .collect();
        let xm = xs.iter().sum::<f64>() / xs.len() as f64;
        let mm = ms.as_ref().map(|v| v.iter().sum::<f64>() / v.len() as f64);
        let err = |m: Option<f64>, x: f64| {
            m.map_or("not measured".to_string(), |m| {
                format!("{m:.5} ({:.1e})", (m - x) / x)
            })
        };
        c.md.push_str(&format!(
            "| {:.0} % | {pc} | {:.2} | {} | {x1:.5} | {} | {xm:.5} | {} |\n",
            q.damping_ratio() * 100.0,
            q.suspension_damping_n_s_per_m(),
            highest.map_or_else(none, |h| format!("{} ({})", h.cell(4), mode_words(h.kind))),
            err(m1, x1),
            err(mm, xm),
        ));
        at1.push(x1);
        at1_m.push(m1);
        mean.push(xm);
        mean_m.push(mm);
        top.push(highest.map_or(f64::NAN, |h| h.exact));
        top_m.push(highest.and_then(|h| h.measured));
        damping_json.push(Case43 {
            case: r.case.name.clone(),
            damping_ratio: q.damping_ratio(),
            suspension_damping_n_s_per_m: q.suspension_damping_n_s_per_m(),
            gain_peaks: reports(&peaks, "gain_m_per_m"),
            at_resonance: AtResonance {
                frequency_hz: SECTION_4_3_RESONANCE_HZ,
                exact_gain_m_per_m: x1,
                measured_gain_m_per_m: m1,
            },
            beyond_resonance: BeyondResonance {
                frequencies_hz: beyond_f.clone(),
                exact_mean_gain_m_per_m: xm,
                measured_mean_gain_m_per_m: mm,
            },
        });
    }
    let pct = |i: usize| DAMPING_RATIOS[i] * 100.0;
    c.md.push('\n');
    c.claim(
        "4.3",
        "10 % damping has the largest gain at resonance",
        judge(argmax(&at1) == 0, &resolution_pick(&at1, &at1_m, &argmax)),
        &format!(
            "at 1 Hz {:.4} for 10 %; the largest is for {:.0} %; {}",
            at1[0],
            pct(argmax(&at1)),
            resolution_pick(&at1, &at1_m, &argmax)
        ),
    );
    c.claim(
        "4.3",
        "... but the least beyond it",
        judge(
            argmin(&mean) == 0,
            &resolution_pick(&mean, &mean_m, &argmin),
        ),
        &format!(
            "mean 2 to 25 Hz {:.4} for 10 %; the least is for {:.0} %; {}",
            mean[0],
            pct(argmin(&mean)),
            resolution_pick(&mean, &mean_m, &argmin)
        ),
    );
    c.claim(
        "4.3",
        "200 % damping has the least gain at resonance",
        judge(argmin(&at1) == 4, &resolution_pick(&at1, &at1_m, &argmin)),
        &format!(
            "at 1 Hz {:.4} for 200 %; the least is for {:.0} %; {}",
            at1[4],
            pct(argmin(&at1)),
            resolution_pick(&at1, &at1_m, &argmin)
        ),
    );
    c.claim(
        "4.3",
        "... and the highest beyond it",
        judge(
            argmax(&mean) == 4,
            &resolution_pick(&mean, &mean_m, &argmax),
        ),
        &format!(
            "mean 2 to 25 Hz {:.4} for 200 %; the highest is for {:.0} %; {}",
            mean[4],
            pct(argmax(&mean)),
            resolution_pick(&mean, &mean_m, &argmax)
        ),
    );
    c.claim(
        "4.3",
        "100 % damping: low at resonance, higher beyond",
        Verdict::Holds(at1[3] < at1[1] && mean[3] > mean[1]),
        &format!(
            "at 1 Hz {:.4} against {:.4} for 20 %; mean 2 to 25 Hz {:.4} against {:.4} for 20 %",
            at1[3], at1[1], mean[3], mean[1]
        ),
    );
    c.claim("4.3", "40 % is best both at resonance and beyond", judge(argmin(&top) == 2 && argmin(&mean) == 2, &resolution_pick(&top, &top_m, &argmin)), &format!("the largest gain anywhere from 0.2 to 25 Hz is least for {:.0} % ({:.4}; 40 %: {:.4}; {}); the mean 2 to 25 Hz is least for {:.0} % (40 %: {:.4}, 10 %: {:.4}): 40 % lowers the resonance peak but raises the gain above it relative to lighter damping, a compromise, not best on both counts", pct(argmin(&top)), top[argmin(&top)], top[2], resolution_pick(&top, &top_m, &argmin), pct(argmin(&mean)), mean[2], mean[0]));
    c.md.push('\n');
    let damp_curves: Vec<Curve> = fam_43
        .iter()
        .enumerate()
        .flat_map(|(i, r)| {
            vec![
                Curve::thin(
                    &format!("{}, closed form", r.case.label),
                    analytic_curve(&r.case.params, Quantity::Gain),
                    i,
                ),
                Curve::markers(
                    &format!("{}, measured", r.case.label),
                    measured_curve(&r.analysis, Quantity::Gain),
                    i,
                ),
            ]
        })
        .collect();
    for (stem, s) in [
        ("4_3_damping", Scale::Linear),
        ("4_3_damping_log", Scale::Log),
    ] {
        draw(
            &pl(
                "4.3 response gain y2/r, damping 10 to 200 % of critical",
                "gain y2/r [m/m]",
                damp_curves.clone(),
                vec![],
                s,
                s,
            ),
            out,
            stem,
            &mut problems,
        )?;
    }

    let s44 = section_4_4(out, rows_4_4, &run, &mut c, &mut problems)?;
    let increasing = strictly_increasing(&body_gain);
    c.md.push_str("\n## Conclusion (section 5)\n\n");
    c.claim(
        "5",
        "Lower natural frequency, less transmissibility and mean square acceleration",
        Verdict::Holds(increasing && strictly_increasing(&msa_b)),
        "see 4.1 and 4.2",
    );
    c.md.push_str("- About 40 % damping is the best compromise: see 4.3 for what holds of it.\n");
    if !problems.is_empty() {
        c.md.push_str("\n## Plot layout problems\n\n");
        for (stem, list) in &problems {
            c.md.push_str(&format!("- {stem}: {}\n", list.join("; ")));
        }
    }
    write(&out.join("report.md"), &c.md)?;
    let summary = StudySummary {
        output_folder: out.display().to_string(),
        wall_s: run.wall_s,
        simulated_steps: run.total_steps,
        recorded_bytes: run.recorded_bytes,
        full_recordings: run.full,
        recordings_kept: true,
        worst_relative_gain_error: worst,
        section_4_1: Section41 {
            parameters: CaseParams::of(&p),
            gain_peaks: reports(&base_peaks, "gain_m_per_m"),
            exact_gain_at_0_hz_m_per_m: g0,
            lowest_frequency_hz: first.0,
            measured_gain_at_lowest_frequency_m_per_m: first.1,
            highest_frequency_hz: last.0,
            measured_gain_at_highest_frequency_m_per_m: last.1,
        },
        section_4_2: family_json,
        section_4_3: damping_json,
        section_4_4: Section44 {
            runs: rows_4_4.to_vec(),
            summary: s44,
        },
        verdicts: c.list,
        plot_layout_problems: problems,
        report: out.join("report.md").display().to_string(),
    };
    // Through a Value, whose map sorts the keys: the order every JSON document of this program
    // has (INTERFACE.md's `--json`).
    let text = serde_json::to_value(&summary)
        .and_then(|v| serde_json::to_string_pretty(&v))
        .unwrap_or_default();
    write(&out.join("study.json"), &text)?;
    Ok(summary)
}

/// What `study` made, as `study.json` and `study --json` give it.
#[derive(Debug, Clone, Serialize)]
pub struct StudySummary {
    output_folder: String,
    wall_s: f64,
    simulated_steps: u64,
    recorded_bytes: u64,
    full_recordings: bool,
    recordings_kept: bool,
    /// The largest relative gain error of any output at any frequency of any case against the
    /// closed form.
    pub worst_relative_gain_error: f64,
    section_4_1: Section41,
    section_4_2: Vec<Case42>,
    section_4_3: Vec<Case43>,
    section_4_4: Section44,
    verdicts: Vec<VerdictReport>,
    plot_layout_problems: BTreeMap<String, Vec<String>>,
    report: String,
}

/// 4.1: the base case's peaks and the ends of its measured curve.
#[derive(Debug, Clone, Serialize)]
struct Section41 {
    parameters: CaseParams,
    gain_peaks: Vec<LocatedReport>,
    exact_gain_at_0_hz_m_per_m: f64,
    lowest_frequency_hz: f64,
    measured_gain_at_lowest_frequency_m_per_m: f64,
    highest_frequency_hz: f64,
    measured_gain_at_highest_frequency_m_per_m: f64,
}

/// A 4.2 case: its maxima of the gain, the paper's MSA and the RMS acceleration.
#[derive(Debug, Clone, Serialize)]
struct Case42 {
    case: String,
    file: Option<String>,
    parameters: CaseParams,
    frequencies_hz: Vec<f64>,
    gain_peaks: Vec<LocatedReport>,
    paper_msa_peaks: Vec<LocatedReport>,
    rms_acceleration_peaks: Vec<LocatedReport>,
}

/// A 4.3 case: its peaks, its gain at resonance and its mean gain beyond.
#[derive(Debug, Clone, Serialize)]
struct Case43 {
    case: String,
    damping_ratio: f64,
    suspension_damping_n_s_per_m: f64,
    gain_peaks: Vec<LocatedReport>,
    at_resonance: AtResonance,
    beyond_resonance: BeyondResonance,
}

#[derive(Debug, Clone, Serialize)]
struct AtResonance {
    frequency_hz: f64,
    exact_gain_m_per_m: f64,
    measured_gain_m_per_m: Option<f64>,
}

#[derive(Debug, Clone, Serialize)]
struct BeyondResonance {
    frequencies_hz: Vec<f64>,
    exact_mean_gain_m_per_m: f64,
    measured_mean_gain_m_per_m: Option<f64>,
}

/// 4.4: every run, and per stiffness ratio the optima.
#[derive(Debug, Clone, Serialize)]
struct Section44 {
    runs: Vec<Run44>,
    summary: BTreeMap<String, RatioSummary>,
}

/// Located extrema as `study.json` gives them, values keyed `exact_{unit_key}`,
/// `measured_{unit_key}`.
fn reports(located: &[Located], unit_key: &str) -> Vec<LocatedReport> {
    located.iter().map(|x| x.report(unit_key)).collect()
}
