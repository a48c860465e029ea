//! What `optimize` and `metrics` share: the semi-active dampers against the passive one on one
//! simulated road, and the wording of the optimiser's errors in their options.

use anyhow::{anyhow, Result};
use serde_json::{json, Value};

use quarter_car::analysis::comfort::Metrics;
use quarter_car::model::{DamperBounds, DamperLaw, Params, SemiActiveModel};
use quarter_car::optimize::{log_space, tune_semi_active, Limits, OptimizeError, SimulatedRoad};

use super::args::{damper_option_names, CheckedRoad, SemiActiveArgs, SimArgs};
use super::output::metrics_json;

/// Rewrites the library's names into this command's options.
pub fn explain(e: OptimizeError) -> anyhow::Error {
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

/// One semi-active comparison row.
pub struct ModeMetrics {
    /// The damper's name.
    pub mode: &'static str,
    /// Its damping settings, in words.
    pub damping: String,
    /// Its metrics on the road.
    pub metrics: Metrics,
}

/// Simulates the passive `params` and the skyhook and groundhook dampers with the same spring
/// over the same road realisation.
pub fn compare_modes(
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

pub fn modes_json(rows: &[ModeMetrics], limits: Option<&Limits>) -> Value {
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

pub fn print_modes(rows: &[ModeMetrics]) {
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

pub fn simulated_road(road: &CheckedRoad, sim: &SimArgs) -> Result<SimulatedRoad> {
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
