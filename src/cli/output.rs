//! The `--json` documents and printed blocks several commands share: the parameter set, the
//! damper mode, ride metrics, the semi-active comparison; [`progress`]: the progress bars.

pub mod progress;

use std::io::Write;

use anyhow::Result;
use serde::Serialize;
use serde_json::Value;

use quarter_car::analysis::comfort::Metrics;
use quarter_car::model::{Params, SuspensionMode};
use quarter_car::optimize::{Limits, ModeMetrics};
use quarter_car::record::metadata::{DamperReport, ParamReport};

/// The parameter set and everything derived from it, as `design --json` prints it and
/// recordings hold it.
pub fn params_json(p: &Params) -> Value {
    to_value(&ParamReport::of(p))
}

/// Prints one JSON document on stdout (INTERFACE.md's `--json`), pretty, newline-terminated.
pub fn print_json(document: &impl serde::Serialize) -> Result<()> {
    // Through a Value: its map sorts the keys, so every document has them in the same (sorted)
    // order, whatever its struct's field order (INTERFACE.md's `--json` outputs).
    let value = serde_json::to_value(document)?;
    let mut out = std::io::stdout().lock();
    serde_json::to_writer_pretty(&mut out, &value)?;
    writeln!(out)?;
    Ok(())
}

/// The mode as recordings' metadata and `--json` give it.
pub fn mode_json(mode: &SuspensionMode) -> Value {
    to_value(&DamperReport::of(mode))
}

/// Prints rows as CSV on stdout through the `csv` crate: the header from the row struct's field
/// names, quoting where a value needs it, an empty field for `None`.
pub fn print_csv<T: serde::Serialize>(rows: &[T]) -> Result<()> {
    let mut out = csv::Writer::from_writer(std::io::stdout().lock());
    for row in rows {
        out.serialize(row)?;
    }
    out.flush()?;
    Ok(())
}

/// A report struct as a JSON value (keys sorted, as every `--json` document has them).
pub fn to_value<T: serde::Serialize>(report: &T) -> Value {
    // Plain structs of numbers and strings: serialising cannot fail.
    serde_json::to_value(report).unwrap_or(Value::Null)
}

/// The metrics of one time series, as `metrics --recording` and `simulate --road iso8608` print them.
pub fn print_metrics(m: &Metrics) {
    println!(
        "  Wk-weighted RMS sprung acceleration  {:.4} m/s^2 ({})",
        m.wk_rms_sprung_acceleration_m_per_s2,
        m.comfort_rating()
    );
    println!(
        "  RMS sprung acceleration              {:.4} m/s^2",
        m.rms_sprung_acceleration_m_per_s2
    );
    println!(
        "  RMS dynamic tyre load / static load  {:.4}",
        m.rms_dynamic_tire_load_ratio
    );
    println!(
        "  RMS working space                    {:.5} m",
        m.rms_working_space_m
    );
    println!(
        "  peaks: acceleration {:.4} m/s^2, tyre load ratio {:.4}, working space {:.5} m",
        m.peak_sprung_acceleration_m_per_s2.unwrap_or(f64::NAN),
        m.peak_dynamic_tire_load_ratio.unwrap_or(f64::NAN),
        m.peak_working_space_m.unwrap_or(f64::NAN)
    );
}

/// The metrics as `--json` gives them: the metrics and their ISO 2631-1 comfort rating.
#[derive(Debug, Clone, Serialize)]
pub struct MetricsReport {
    #[serde(flatten)]
    metrics: Metrics,
    comfort_rating: String,
}

impl MetricsReport {
    /// The report of these metrics.
    pub fn of(m: &Metrics) -> Self {
        Self {
            metrics: *m,
            comfort_rating: m.comfort_rating(),
        }
    }
}

/// One row of the semi-active comparison as `--json` gives it.
#[derive(Debug, Clone, Serialize)]
pub struct ModeRow {
    mode: &'static str,
    damping: String,
    metrics: MetricsReport,
    meets_limits: Option<bool>,
    wk_rms_change_vs_passive_percent: f64,
    tire_load_change_vs_passive_percent: f64,
    working_space_change_vs_passive_percent: f64,
}

/// The comparison's rows as `--json` gives them (changes against the first row, the passive car).
pub fn mode_rows(rows: &[ModeMetrics], limits: Option<&Limits>) -> Vec<ModeRow> {
    let passive = rows[0].metrics;
    rows.iter()
        .map(|r| {
            let [wk, tire, space] = r.change_vs_percent(&passive);
            ModeRow {
                mode: r.mode,
                damping: r.damping.clone(),
                metrics: MetricsReport::of(&r.metrics),
                meets_limits: limits.map(|l| l.met_by(&r.metrics)),
                wk_rms_change_vs_passive_percent: wk,
                tire_load_change_vs_passive_percent: tire,
                working_space_change_vs_passive_percent: space,
            }
        })
        .collect()
}

/// The comparison's rows as a table.
pub fn print_modes(rows: &[ModeMetrics]) {
    let passive = rows[0].metrics;
    println!(
        "  {:<13} {:>12} {:>9} {:>11} {:>9} {:>11} {:>9}   damper",
        "mode", "Wk RMS m/s2", "change", "tyre ratio", "change", "work. sp. m", "change"
    );
    for r in rows {
        let m = r.metrics;
        let [wk, tire, space] = r.change_vs_percent(&passive);
        println!(
            "  {:<13} {:>12.4} {wk:>8.1}% {:>11.4} {tire:>8.1}% {:>11.5} {space:>8.1}%   {}",
            r.mode,
            m.wk_rms_sprung_acceleration_m_per_s2,
            m.rms_dynamic_tire_load_ratio,
            m.rms_working_space_m,
            r.damping
        );
    }
}
