//! `quarter-car response`: the analytic gain and phase of every output, and the peaks.

use std::collections::BTreeMap;
use std::f64::consts::PI;
use std::io::Write;

use anyhow::Result;
use clap::Args;
use serde::Serialize;

use quarter_car::model::{find_peaks, frequency_response, Output};
use quarter_car::record::metadata::ParamReport;
use quarter_car::report::Keyed;

use super::args::{frequency_grid, FormatArgs, GridArgs, ParamArgs};
use super::output::print_json;

/// `quarter-car response`.
#[derive(Debug, Args)]
pub struct ResponseArgs {
    #[command(flatten)]
    params: ParamArgs,
    #[command(flatten)]
    grid: GridArgs,
    #[command(flatten)]
    format: FormatArgs,
}

/// `response --json` (INTERFACE.md).
#[derive(Serialize)]
struct ResponseDocument<'a> {
    parameters: ParamReport,
    frequency_hz: &'a [f64],
    outputs: BTreeMap<&'static str, OutputDocument<'a>>,
}

/// One output over the grid: the gain keyed with its unit (`gain_m_per_m`, `gain_per_s2`).
#[derive(Serialize)]
struct OutputDocument<'a> {
    #[serde(flatten)]
    gain: Keyed<&'a [f64]>,
    phase_deg: &'a [f64],
    peaks: Vec<PeakDocument>,
}

/// A peak, located by golden-section search.
#[derive(Serialize)]
struct PeakDocument {
    kind: &'static str,
    frequency_hz: f64,
    #[serde(flatten)]
    gain: Keyed<f64>,
}

/// Phase [deg] unwrapped along an ordered sequence, starting in (-180, 180].
fn unwrap_phase_deg(wrapped_deg: &[f64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(wrapped_deg.len());
    let mut offset = 0.0;
    for (i, &p) in wrapped_deg.iter().enumerate() {
        if i > 0 {
            let prev = wrapped_deg[i - 1];
            offset -= 360.0 * ((p - prev) / 360.0).round();
        }
        out.push(p + offset);
    }
    out
}

/// `quarter-car response`.
pub fn run(args: &ResponseArgs) -> Result<()> {
    let p = args.params.params()?;
    let grid = frequency_grid(
        args.grid.from_hz,
        args.grid.to_hz,
        args.grid.step_hz,
        ["--from-hz", "--to-hz", "--step-hz"],
    )?;
    let max_hz = (*grid.last().unwrap_or(&25.0)).max(1e-3);
    let columns: Vec<(Output, Vec<f64>, Vec<f64>)> = Output::ALL
        .iter()
        .map(|&o| {
            let h: Vec<_> = grid.iter().map(|&f| frequency_response(&p, o, f)).collect();
            let gain = h.iter().map(|h| h.norm()).collect();
            let wrapped: Vec<f64> = h.iter().map(|h| h.arg() * 180.0 / PI).collect();
            (o, gain, unwrap_phase_deg(&wrapped))
        })
        .collect();
    let peaks: Vec<(Output, Vec<quarter_car::model::Peak>)> = Output::ALL
        .iter()
        .map(|&o| (o, find_peaks(&p, o, max_hz)))
        .collect();
    if args.format.json {
        let outputs = columns
            .iter()
            .zip(&peaks)
            .map(|((o, gain, phase), (_, pk))| {
                let gain_key = format!("gain_{}", o.gain_key_suffix());
                let peaks = pk
                    .iter()
                    .map(|pk| PeakDocument {
                        kind: pk.kind.name(),
                        frequency_hz: pk.frequency_hz,
                        gain: Keyed(gain_key.clone(), pk.gain),
                    })
                    .collect();
                let output = OutputDocument {
                    gain: Keyed(gain_key, gain.as_slice()),
                    phase_deg: phase,
                    peaks,
                };
                (o.name(), output)
            })
            .collect();
        return print_json(&ResponseDocument {
            parameters: ParamReport::of(&p),
            frequency_hz: &grid,
            outputs,
        });
    }
    if args.format.csv {
        // Columns per output, named at run time: records of fields as Rust prints the numbers.
        let mut out = csv::Writer::from_writer(std::io::stdout().lock());
        let mut header = vec!["frequency_hz".to_string()];
        for (o, _, _) in &columns {
            header.push(format!("{}_gain_{}", o.name(), o.gain_key_suffix()));
            header.push(format!("{}_phase_deg", o.name()));
        }
        out.write_record(&header)?;
        for (i, f) in grid.iter().enumerate() {
            let mut record = vec![f.to_string()];
            for (_, gain, phase) in &columns {
                record.push(gain[i].to_string());
                record.push(phase[i].to_string());
            }
            out.write_record(&record)?;
        }
        out.flush()?;
        return Ok(());
    }
    let mut out = std::io::stdout().lock();
    writeln!(
        out,
        "Gain and phase relative to the road displacement (phase unwrapped along the grid)"
    )?;
    write!(out, "{:>9}", "f [Hz]")?;
    for (o, _, _) in &columns {
        write!(
            out,
            " {:>22} {:>9}",
            format!("{} [{}]", short_name(*o), o.gain_unit()),
            "[deg]"
        )?;
    }
    writeln!(out)?;
    for (i, f) in grid.iter().enumerate() {
        write!(out, "{f:>9.3}")?;
        for (_, gain, phase) in &columns {
            write!(out, " {:>22.6} {:>9.2}", gain[i], phase[i])?;
        }
        writeln!(out)?;
    }
    writeln!(
        out,
        "Peaks (found by golden-section search, not read off the grid)"
    )?;
    for (o, pk) in &peaks {
        for pk in pk {
            writeln!(
                out,
                "  {:<22} {:<26} at {:.9} Hz: gain {:.9} {}",
                o.name(),
                pk.kind.describe(pk.frequency_hz),
                pk.frequency_hz,
                pk.gain,
                o.gain_unit()
            )?;
        }
    }
    Ok(())
}

fn short_name(o: Output) -> &'static str {
    match o {
        Output::SprungDisplacement => "y2/r",
        Output::UnsprungDisplacement => "y1/r",
        Output::SuspensionTravel => "(y2-y1)/r",
        Output::TireDeflection => "(y1-r)/r",
        Output::SprungAcceleration => "y2''/r",
    }
}
