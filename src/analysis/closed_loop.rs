//! A closed loop over time: plots of the recorded states beside the force or damping the
//! commands applied (the typed reading is [`crate::record::closed_loop`]).

use std::path::{Path, PathBuf};

use super::plot::{Curve, Plot, PlotError, Scale};
use crate::model::{ClosedLoop, SuspensionMode};
use crate::record::closed_loop::{Applied, ClosedLoopRecording, Source};
use crate::record::StateSeries;

/// Most points a time plot draws (every n-th state beyond).
const MAX_POINTS: usize = 20_000;

/// Writes into `dir` (PNG and SVG each) the displacements over time (`closed_loop_states`)
/// and the force (`closed_loop_force`) and damping (`closed_loop_damping`) applied, each where
/// a mode of its kind ran: commanded steps and fallback steps as two curves. Time is from
/// the first state [s].
pub fn time_plots(
    dir: &Path,
    states: &StateSeries,
    cl: &ClosedLoopRecording,
    applied: &Applied,
) -> Result<Vec<PathBuf>, PlotError> {
    let n = states.len();
    if n == 0 {
        return Ok(Vec::new());
    }
    let every = n.div_ceil(MAX_POINTS).max(1);
    let t0 = states.stamp_ns[0];
    let t = |k: usize| (states.stamp_ns[k] - t0) as f64 * 1e-9;
    let picked: Vec<usize> = (0..n).step_by(every).collect();
    let series = |v: &[f64]| picked.iter().map(|&k| (t(k), v[k])).collect::<Vec<_>>();
    let mut written = Vec::new();
    let states_plot = Plot {
        title: "closed loop: displacements".into(),
        x_label: "time [s]".into(),
        y_label: "displacement [m]".into(),
        x_scale: Scale::Linear,
        y_scale: Scale::Linear,
        curves: vec![
            Curve::line("road r", series(&states.road_displacement_m), 0),
            Curve::line("body y2", series(&states.sprung_displacement_m), 1),
            Curve::line("wheel y1", series(&states.unsprung_displacement_m), 2),
        ],
        markers: vec![],
    };
    written.extend(states_plot.write_both(dir, "closed_loop_states")?.0);
    for (damping, stem, title, unit) in [
        (false, "closed_loop_force", "force applied", "force [N]"),
        (
            true,
            "closed_loop_damping",
            "damping applied",
            "damping [N s/m]",
        ),
    ] {
        let of_kind = |k: usize| match cl.mode_at(applied.step[k]).map(|m| m.mode) {
            Some(SuspensionMode::ClosedLoop(ClosedLoop::SemiActive { .. })) => damping,
            Some(SuspensionMode::ClosedLoop(_)) => !damping,
            _ => false,
        };
        let points = |commanded: bool| {
            picked
                .iter()
                .filter(|&&k| {
                    of_kind(k) && matches!(applied.source[k], Source::Command(_)) == commanded
                })
                .map(|&k| (t(k), applied.value[k]))
                .collect::<Vec<_>>()
        };
        let (by_command, fallback) = (points(true), points(false));
        if by_command.is_empty() && fallback.is_empty() {
            continue;
        }
        let mut curves = vec![Curve::line("commanded", by_command, 3)];
        if !fallback.is_empty() {
            curves.push(Curve::markers(
                "fallback (no command, or stale)",
                fallback,
                4,
            ));
        }
        let plot = Plot {
            title: format!("closed loop: {title}"),
            x_label: "time [s]".into(),
            y_label: unit.into(),
            x_scale: Scale::Linear,
            y_scale: Scale::Linear,
            curves,
            markers: vec![],
        };
        written.extend(plot.write_both(dir, stem)?.0);
    }
    Ok(written)
}
