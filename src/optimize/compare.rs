//! The semi-active dampers against the passive one on one simulated road: what `optimize` and
//! `metrics` both report. The passive car, the clipped skyhook and groundhook dampers with the
//! same spring over the same road realisation and, under limits, skyhook with its gain tuned for
//! comfort under them.

use super::{log_space, tune_semi_active, Limits, OptimizeError, SimulatedRoad};
use crate::analysis::comfort::Metrics;
use crate::model::{DamperBounds, DamperLaw, Params, SemiActiveModel};

/// The sky gains [N s/m] the tuned skyhook chooses from: 16, log-spaced.
const TUNED_GAINS: (f64, f64, usize) = (100.0, 20_000.0, 16);

/// One row of the comparison.
#[derive(Debug, Clone, PartialEq)]
pub struct ModeMetrics {
    /// The damper's name: `passive`, `skyhook`, `groundhook`, `skyhook_tuned`.
    pub mode: &'static str,
    /// Its damping settings, in words.
    pub damping: String,
    /// Its metrics on the road.
    pub metrics: Metrics,
}

impl ModeMetrics {
    /// The change of each metric against `passive` [%]: Wk-weighted RMS acceleration, RMS
    /// dynamic tyre load ratio, RMS working space.
    pub fn change_vs_percent(&self, passive: &Metrics) -> [f64; 3] {
        let m = &self.metrics;
        let change = |a: f64, b: f64| (a / b - 1.0) * 100.0;
        [
            change(
                m.wk_rms_sprung_acceleration_m_per_s2,
                passive.wk_rms_sprung_acceleration_m_per_s2,
            ),
            change(
                m.rms_dynamic_tire_load_ratio,
                passive.rms_dynamic_tire_load_ratio,
            ),
            change(m.rms_working_space_m, passive.rms_working_space_m),
        ]
    }
}

/// The semi-active settings compared: the damper's bounds and each law's gain [N s/m].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SemiActiveSettings {
    /// The controllable damper's bounds.
    pub bounds: DamperBounds,
    /// c_sky of the skyhook law [N s/m].
    pub sky_damping_n_s_per_m: f64,
    /// c_gnd of the groundhook law [N s/m].
    pub ground_damping_n_s_per_m: f64,
}

/// Simulates the passive `params` and the skyhook and groundhook dampers of `settings` with the
/// same spring over the same road realisation; with `limits`, also skyhook with its gain tuned
/// for comfort under them. The passive row comes first.
pub fn compare_modes(
    params: &Params,
    sim: &SimulatedRoad,
    settings: &SemiActiveSettings,
    limits: Option<&Limits>,
) -> Result<Vec<ModeMetrics>, OptimizeError> {
    let bounds = settings.bounds;
    let (min, max) = (bounds.min_n_s_per_m, bounds.max_n_s_per_m);
    let mut rows = vec![ModeMetrics {
        mode: "passive",
        damping: format!("C = {:.1} N s/m", params.suspension_damping_n_s_per_m()),
        metrics: sim.passive_metrics(params)?,
    }];
    for (mode, law, gain) in [
        (
            "skyhook",
            DamperLaw::Skyhook {
                sky_damping_n_s_per_m: settings.sky_damping_n_s_per_m,
            },
            settings.sky_damping_n_s_per_m,
        ),
        (
            "groundhook",
            DamperLaw::Groundhook {
                ground_damping_n_s_per_m: settings.ground_damping_n_s_per_m,
            },
            settings.ground_damping_n_s_per_m,
        ),
    ] {
        let mut model = SemiActiveModel::new(*params, law, bounds, sim.dt_s())?;
        let metrics = sim.run(params, |s| model.step(s))?;
        rows.push(ModeMetrics {
            mode,
            damping: format!("c in {min:.0}..{max:.0} N s/m, gain {gain:.0} N s/m"),
            metrics,
        });
    }
    if let Some(limits) = limits {
        let (lo, hi, n) = TUNED_GAINS;
        let (gain, metrics, met) = tune_semi_active(
            sim,
            params,
            bounds,
            |g| DamperLaw::Skyhook {
                sky_damping_n_s_per_m: g,
            },
            &log_space(lo, hi, n),
            limits,
        )?;
        let verdict = if met {
            "meeting the limits"
        } else {
            "- none meets the limits: least miss"
        };
        rows.push(ModeMetrics {
            mode: "skyhook_tuned",
            damping: format!(
                "c in {min:.0}..{max:.0} N s/m, gain {gain:.0} N s/m (best of {n} gains {lo}..{hi} {verdict})"
            ),
            metrics,
        });
    }
    Ok(rows)
}
