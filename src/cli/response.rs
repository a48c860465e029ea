//! `quarter-car response`: the analytic gain and phase of every output, and the peaks.

use std::f64::consts::PI;
use std::io::Write;

use anyhow::Result;
use clap::Args;
use serde_json::{json, Value};

use quarter_car::model::{find_peaks, frequency_response, Output};

use super::args::{frequency_grid, FormatArgs, GridArgs, ParamArgs};
use super::output::{params_json, print_json};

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
        let mut outputs = serde_json::Map::new();
        for ((o, gain, phase), (_, pk)) in columns.iter().zip(&peaks) {
            let gain_key = format!("gain_{}", o.gain_key_suffix());
            let peaks: Vec<Value> = pk
                .iter()
                .map(|pk| json!({ "kind": pk.kind.name(), "frequency_hz": pk.frequency_hz, &gain_key: pk.gain }))
                .collect();
            outputs.insert(
                o.name().into(),
                json!({ &gain_key: gain, "phase_deg": phase, "peaks": peaks }),
            );
        }
        return print_json(
            &json!({ "parameters": params_json(&p), "frequency_hz": grid, "outputs": outputs }),
        );
    }
    let mut out = std::io::stdout().lock();
    if args.format.csv {
        write!(out, "frequency_hz")?;
        for (o, _, _) in &columns {
            write!(
                out,
                ",{}_gain_{},{}_phase_deg",
                o.name(),
                o.gain_key_suffix(),
                o.name()
            )?;
        }
        writeln!(out)?;
        for (i, f) in grid.iter().enumerate() {
            write!(out, "{f}")?;
            for (_, gain, phase) in &columns {
                write!(out, ",{},{}", gain[i], phase[i])?;
            }
            writeln!(out)?;
        }
        return Ok(());
    }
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
