//! Section 4.4: sprung-mass acceleration against suspension travel as the damping varies, in
//! steady state (closed form, the recordings beside it) and including the start-up from rest
//! (the recorded runs, the optimum refined over runs simulated the same way).

use std::collections::BTreeMap;
use std::path::Path;

use serde::Serialize;

use super::exact::{minimise_over_damping, params_4_4, startup_4_4, steady_4_4};
use super::verdict::{argmin, Claims, Verdict};
use super::{draw, Run, Run44, StudyError, SECTION_4_4_DAMPING_RATIOS};
use crate::analysis::plot::{Curve, Marker, Plot, Scale};
use crate::model::golden_section_max;

/// One stiffness ratio's optima and largest values, in steady state and including the start-up,
/// as `study.json` gives them.
#[derive(Debug, Clone, Serialize)]
pub(super) struct RatioSummary {
    steady_optimum_damping_ratio: f64,
    steady_optimum_interior: bool,
    steady_optimum_acceleration_m_per_s2: f64,
    steady_optimum_travel_m: f64,
    steady_max_travel_m: f64,
    steady_max_acceleration_m_per_s2: f64,
    startup_optimum_damping_ratio: f64,
    startup_optimum_interior: bool,
    startup_optimum_acceleration_m_per_s2: f64,
    startup_optimum_travel_m: f64,
    startup_max_travel_m: f64,
    startup_max_acceleration_m_per_s2: f64,
}

impl RatioSummary {
    /// The largest travel [m] and acceleration [m/s^2]: in steady state over the damping range,
    /// or including the start-up over the runs.
    fn largest(&self, startup: bool) -> (f64, f64) {
        if startup {
            (
                self.startup_max_travel_m,
                self.startup_max_acceleration_m_per_s2,
            )
        } else {
            (
                self.steady_max_travel_m,
                self.steady_max_acceleration_m_per_s2,
            )
        }
    }
}

/// Writes section 4.4 of the report and its two plots; returns its summary for `study.json`.
#[allow(clippy::approx_constant)] // the paper's tables, as printed
pub(super) fn section_4_4(
    out: &Path,
    rows_4_4: &[Run44],
    run: &Run,
    c: &mut Claims,
    problems: &mut BTreeMap<String, Vec<String>>,
) -> Result<BTreeMap<String, RatioSummary>, StudyError> {
    c.md.push_str("## 4.4 Sprung-mass acceleration against suspension travel, damping varied\n\nRoad 0.02 sin(3.14 t) (0.4997 Hz). Steady state: amplitudes from the sine fit of each recording beside the closed form; start-up: the largest |value| over the whole run from rest (no closed form: measured from the recordings, the optimum refined by golden-section search over runs simulated the same way).\n\n![4.4 steady state](4_4_steady.png)\n![4.4 including the start-up](4_4_startup.png)\n\n");
    c.md.push_str("| stiffness ratio | paper Ks | our Ks | paper RR | our RR | paper fn [Hz] | our fn [Hz] |\n|---|---|---|---|---|---|---|\n");
    for (ratio, pks, prr, pfn) in [
        (5.0, 38000.0, 31666.66667, 1.663115105),
        (20.0, 9500.0, 9047.619048, 0.888972417),
    ] {
        let q = params_4_4(ratio, 0.2)?;
        c.md.push_str(&format!(
            "| {ratio} | {pks} | {:.3} | {prr} | {:.5} | {pfn} | {:.9} |\n",
            q.suspension_stiffness_n_per_m(),
            q.ride_rate_n_per_m(),
            q.natural_frequency_hz()
        ));
    }
    c.md.push_str("\n| ratio | damping | C [N s/m] | steady acc. amplitude, exact [m/s^2] | measured (error) | steady travel amplitude, exact [m] | measured (error) | start-up largest abs acc. [m/s^2] | start-up largest abs travel [m] |\n|---|---|---|---|---|---|---|---|---|\n");
    for v in rows_4_4 {
        let (xa, ma) = (
            v.exact_acceleration_amplitude_m_per_s2,
            v.steady_acceleration_amplitude_m_per_s2,
        );
        let (xt, mt) = (v.exact_travel_amplitude_m, v.steady_travel_amplitude_m);
        c.md.push_str(&format!(
            "| {} | {:.0} % | {:.1} | {xa:.6} | {ma:.6} ({:.1e}) | {xt:.7} | {mt:.7} ({:.1e}) | {:.5} | {:.6} |\n",
            v.stiffness_ratio,
            100.0 * v.damping_ratio,
            v.suspension_damping_n_s_per_m,
            (ma - xa) / xa,
            (mt - xt) / xt,
            v.startup_max_acceleration_m_per_s2,
            v.startup_max_travel_m
        ));
    }
    let (z_lo, z_hi) = (
        SECTION_4_4_DAMPING_RATIOS[0],
        SECTION_4_4_DAMPING_RATIOS[SECTION_4_4_DAMPING_RATIOS.len() - 1],
    );
    let scan: Vec<f64> = (0..=600)
        .map(|i| z_lo * (z_hi / z_lo).powf(i as f64 / 600.0))
        .collect();
    let mut s44 = BTreeMap::new();
    let mut steady_curves = Vec::new();
    let mut startup_curves = Vec::new();
    let mut steady_markers = Vec::new();
    let mut startup_markers = Vec::new();
    let mut findings = Vec::new();
    for (ci, ratio) in [5.0, 20.0].into_iter().enumerate() {
        let runs: Vec<&Run44> = rows_4_4
            .iter()
            .filter(|v| v.stiffness_ratio == ratio)
            .collect();
        let zetas: Vec<f64> = runs.iter().map(|v| v.damping_ratio).collect();
        let labels: Vec<String> = zetas
            .iter()
            .map(|z| format!("{:.0} %", z * 100.0))
            .collect();
        let measured_steady: Vec<(f64, f64)> = runs
            .iter()
            .map(|v| {
                (
                    v.steady_travel_amplitude_m,
                    v.steady_acceleration_amplitude_m_per_s2,
                )
            })
            .collect();
        let startup: Vec<(f64, f64)> = runs
            .iter()
            .map(|v| (v.startup_max_travel_m, v.startup_max_acceleration_m_per_s2))
            .collect();
        let exact = |z: f64| {
            params_4_4(ratio, z)
                .map(|p| steady_4_4(&p))
                .unwrap_or((f64::NAN, f64::NAN))
        };
        let curve: Vec<(f64, f64)> = scan
            .iter()
            .map(|&z| {
                let (a, t) = exact(z);
                (t, a)
            })
            .collect();
        // Steady optimum: the least acceleration on the closed form, over the damping range.
        let steady_opt = minimise_over_damping(&|z| exact(z).0, z_lo, z_hi, 600);
        let (steady_z, steady_interior) = match steady_opt {
            Some(z) => (z, true),
            None => (
                if exact(z_hi).0 < exact(z_lo).0 {
                    z_hi
                } else {
                    z_lo
                },
                false,
            ),
        };
        let (sa, st) = exact(steady_z);
        // Start-up optimum: the run with the least largest |y2''|, refined between its neighbours.
        let accs: Vec<f64> = startup.iter().map(|x| x.1).collect();
        let i = argmin(&accs);
        let startup_interior = i > 0 && i + 1 < accs.len();
        let (startup_z, startup_a, startup_t) = if startup_interior {
            let value = |t: f64| {
                params_4_4(ratio, t.exp())
                    .ok()
                    .and_then(|p| startup_4_4(&p, run.dt_s, run.cycles).ok())
                    .map_or(f64::NEG_INFINITY, |x| -x.0)
            };
            let z = golden_section_max(&value, zetas[i - 1].ln(), zetas[i + 1].ln()).exp();
            let (a, t) = startup_4_4(&params_4_4(ratio, z)?, run.dt_s, run.cycles)?;
            (z, a, t)
        } else {
            (zetas[i], startup[i].1, startup[i].0)
        };
        steady_curves.push(Curve::thin(
            &format!("ratio {ratio}, closed form, damping 5 to 300 %"),
            curve,
            ci,
        ));
        steady_curves.push(
            Curve::markers(
                &format!("ratio {ratio}, measured, labelled by damping"),
                measured_steady.clone(),
                ci,
            )
            .with_point_labels(labels.clone()),
        );
        startup_curves.push(Curve::line(
            &format!("ratio {ratio}, one run per damping"),
            startup.clone(),
            ci,
        ));
        startup_curves.push(
            Curve::markers(
                &format!("ratio {ratio}, measured, labelled by damping"),
                startup.clone(),
                ci,
            )
            .with_point_labels(labels.clone()),
        );
        // An optimum inside the range of dampings, or the least at its end.
        let optimum_label = |interior: bool, z: f64| {
            if interior {
                format!("ratio {ratio}: optimum {:.1} %", z * 100.0)
            } else {
                format!("ratio {ratio}: least at {:.0} % (end of range)", z * 100.0)
            }
        };
        steady_markers.push(Marker {
            at: (st, sa),
            label: optimum_label(steady_interior, steady_z),
            color: ci,
        });
        startup_markers.push(Marker {
            at: (startup_t, startup_a),
            label: optimum_label(startup_interior, startup_z),
            color: ci,
        });
        // The paper's sides of the optimum, on the closed form (steady) and on the runs (start-up).
        let steady_below = scan
            .iter()
            .filter(|&&z| z < steady_z * (1.0 - 1e-6))
            .all(|&z| {
                let (a, t) = exact(z);
                a > sa && t > st
            });
        let steady_above = scan
            .iter()
            .filter(|&&z| z > steady_z * (1.0 + 1e-6))
            .all(|&z| {
                let (a, t) = exact(z);
                a > sa && t < st
            });
        let startup_below = (0..i).all(|j| startup[j].1 > startup_a && startup[j].0 > startup_t);
        let startup_above =
            (i + 1..startup.len()).all(|j| startup[j].1 > startup_a && startup[j].0 < startup_t);
        let steady_max = |k: usize| {
            scan.iter()
                .map(|&z| if k == 0 { exact(z).0 } else { exact(z).1 })
                .fold(0.0, f64::max)
        };
        s44.insert(
            format!("ratio_{ratio:.0}"),
            RatioSummary {
                steady_optimum_damping_ratio: steady_z,
                steady_optimum_interior: steady_interior,
                steady_optimum_acceleration_m_per_s2: sa,
                steady_optimum_travel_m: st,
                steady_max_travel_m: steady_max(1),
                steady_max_acceleration_m_per_s2: steady_max(0),
                startup_optimum_damping_ratio: startup_z,
                startup_optimum_interior: startup_interior,
                startup_optimum_acceleration_m_per_s2: startup_a,
                startup_optimum_travel_m: startup_t,
                startup_max_travel_m: startup.iter().map(|x| x.0).fold(0.0, f64::max),
                startup_max_acceleration_m_per_s2: startup.iter().map(|x| x.1).fold(0.0, f64::max),
            },
        );
        findings.push((
            steady_interior,
            steady_z,
            steady_below,
            steady_above,
            startup_interior,
            startup_z,
            startup_below,
            startup_above,
        ));
    }
    let (r5, r20) = (&s44["ratio_5"], &s44["ratio_20"]);
    for (label, prefix, k) in [
        (
            "steady state (closed form, the recordings beside it in the table)",
            "steady",
            0,
        ),
        (
            "including the start-up from rest (the recorded runs)",
            "startup",
            1,
        ),
    ] {
        c.md.push_str(&format!("\nConclusions, {label}:\n\n"));
        let ((travel5, acc5), (travel20, acc20)) = (r5.largest(k == 1), r20.largest(k == 1));
        let section = format!("4.4 {prefix}");
        let over = if k == 0 {
            "over 5 to 300 % on the closed form"
        } else {
            "over the 12 runs"
        };
        c.claim(
            &section,
            "The largest suspension travel is much smaller for ratio 5 than for ratio 20",
            Verdict::Holds(travel5 < travel20),
            &format!("{travel5:.5} m against {travel20:.5} m, {over}"),
        );
        c.claim(
            &section,
            "The largest sprung-mass acceleration is larger for ratio 5",
            Verdict::Holds(acc5 > acc20),
            &format!("{acc5:.4} against {acc20:.4} m/s^2, {over}"),
        );
        let f = |i: usize| findings[i];
        let pick = |i: usize| {
            if k == 0 {
                (f(i).0, f(i).1, f(i).2, f(i).3)
            } else {
                (f(i).4, f(i).5, f(i).6, f(i).7)
            }
        };
        let (i5, z5, b5, a5) = pick(0);
        let (i20, z20, b20, a20) = pick(1);
        let place = |interior: bool, z: f64| {
            if interior {
                format!("{:.2} %", z * 100.0)
            } else {
                format!(
                    "none inside: least at {:.0} %, the end of the range",
                    z * 100.0
                )
            }
        };
        c.claim(
            &section,
            "Both have an optimum (lowest point) inside the damping range",
            Verdict::Holds(i5 && i20),
            &format!(
                "ratio 5: {}, ratio 20: {}, of 5 to 300 %{}",
                place(i5, z5),
                place(i20, z20),
                if k == 0 {
                    ", located on the closed form"
                } else {
                    ", refined by golden-section search over simulated runs"
                }
            ),
        );
        let sides = |b5: bool, b20: bool, below: bool| {
            let (e5, e20) = if below {
                (z5 > z_lo * 1.000001, z20 > z_lo * 1.000001)
            } else {
                (z5 < z_hi / 1.000001, z20 < z_hi / 1.000001)
            };
            if !e5 || !e20 {
                let which: Vec<&str> = [(e5, "5"), (e20, "20")]
                    .iter()
                    .filter(|x| !x.0)
                    .map(|x| x.1)
                    .collect();
                Verdict::NotApplicable(format!("for ratio {} the least acceleration is at the {} end of the range ({:.0} %), and the study covers no damping {} it", which.join(" and "), if below { "lower" } else { "upper" }, if below { z_lo * 100.0 } else { z_hi * 100.0 }, if below { "below" } else { "above" }))
            } else {
                Verdict::Holds(b5 && b20)
            }
        };
        let yes = |b: bool| if b { "yes" } else { "no" };
        let runs = if k == 0 {
            "every damping of the closed-form scan"
        } else {
            "every run"
        };
        c.claim(
            &section,
            "Less damping than the optimum: more acceleration and more travel",
            sides(b5, b20, true),
            &format!(
                "{runs} below the least point has both larger: ratio 5 {}, ratio 20 {}",
                yes(b5),
                yes(b20)
            ),
        );
        let above = sides(a5, a20, false);
        let detail = match above {
            Verdict::NotApplicable(_) => "nothing to compare".to_string(),
            _ => format!(
                "{runs} above the least point has more acceleration and less travel: ratio 5 {}, ratio 20 {}",
                yes(a5),
                yes(a20)
            ),
        };
        c.claim(
            &section,
            "More damping than the optimum: more acceleration, less travel",
            above,
            &detail,
        );
    }
    let xy =
        |title: &str, x_label: &str, y_label: &str, curves: Vec<Curve>, markers: Vec<Marker>| {
            Plot {
                title: title.into(),
                x_label: x_label.into(),
                y_label: y_label.into(),
                x_scale: Scale::Log,
                y_scale: Scale::Linear,
                curves,
                markers,
            }
        };
    draw(
        &xy(
            "4.4 steady state, road 0.02 sin(3.14 t), damping 5 to 300 %",
            "suspension travel amplitude [m]",
            "sprung-mass acceleration amplitude [m/s^2]",
            steady_curves,
            steady_markers,
        ),
        out,
        "4_4_steady",
        problems,
    )?;
    draw(
        &xy(
            "4.4 largest values of a run from rest, road 0.02 sin(3.14 t)",
            "largest |suspension travel| [m]",
            "largest |sprung-mass acceleration| [m/s^2]",
            startup_curves,
            startup_markers,
        ),
        out,
        "4_4_startup",
        problems,
    )?;
    Ok(s44)
}
