//! The stepped-sine estimator: the road cut into segments of constant frequency at its
//! zero crossings, each left to settle, a sine fitted over its whole settled cycles.

use super::*;

/// Upward zero crossings of the road (mean removed) as fractional sample indices.
pub(super) fn crossings(road: &[f64]) -> Vec<f64> {
    let mut out = Vec::new();
    for i in 1..road.len() {
        let (a, b) = (road[i - 1], road[i]);
        if a < 0.0 && b >= 0.0 {
            out.push((i - 1) as f64 + (-a) / (b - a));
        }
    }
    out
}

/// Runs of equal periods: (first crossing index, last crossing index) into `c`, at least two
/// periods long.
pub(super) fn equal_period_runs(c: &[f64]) -> Vec<(usize, usize)> {
    let mut runs = Vec::new();
    let mut start = 0;
    while start + 1 < c.len() {
        let p0 = c[start + 1] - c[start];
        let mut end = start + 1;
        while end + 1 < c.len() {
            let p = c[end + 1] - c[end];
            if (p - p0).abs() > PERIOD_TOLERANCE * p0 + 1e-6 {
                break;
            }
            end += 1;
        }
        if end - start >= 2 {
            runs.push((start, end));
            start = end;
        } else {
            start += 1;
        }
    }
    runs
}

/// The share of the road's cycles that lie in runs of at least four equal periods.
pub(super) fn steady_share(piece: &Piece, _dt_s: f64) -> f64 {
    let c = crossings(&piece.s.road_displacement_m[piece.lo..piece.hi]);
    if c.len() < 3 {
        return 0.0;
    }
    let total = (c.len() - 1) as f64;
    let steady: usize = equal_period_runs(&c)
        .iter()
        .filter(|(a, b)| b - a >= 4)
        .map(|(a, b)| b - a)
        .sum();
    steady as f64 / total
}

pub(super) fn snap(frequency_hz: f64, known: &[f64]) -> f64 {
    known
        .iter()
        .copied()
        .filter(|k| (k - frequency_hz).abs() <= 1e-3 * k)
        .min_by(|a, b| {
            (a - frequency_hz)
                .abs()
                .total_cmp(&(b - frequency_hz).abs())
        })
        .unwrap_or(frequency_hz)
}

/// Complex phasors (output / road) of one window of samples [lo, hi) at `frequency_hz`.
pub(super) fn fit_window(
    s: &StateSeries,
    lo: usize,
    hi: usize,
    dt_s: f64,
    frequency_hz: f64,
) -> Option<[Complex64; 5]> {
    let ch = channels(s);
    let mut acc = SineFitAccumulator::<6>::new(frequency_hz);
    let omega = 2.0 * PI * frequency_hz;
    let (step_sin, step_cos) = (omega * dt_s).sin_cos();
    let (mut sn, mut cs) = (0.0f64, 1.0f64);
    #[allow(clippy::needless_range_loop)]
    for i in lo..hi {
        let k = i - lo;
        if k.is_multiple_of(1024) {
            (sn, cs) = (omega * dt_s * k as f64).sin_cos();
        }
        acc.add_with_basis(
            sn,
            cs,
            &[ch[0][i], ch[1][i], ch[2][i], ch[3][i], ch[4][i], ch[5][i]],
        );
        (sn, cs) = (sn * step_cos + cs * step_sin, cs * step_cos - sn * step_sin);
    }
    let fits = acc.finish().ok()?;
    let phasor = |f: &crate::analysis::SineFit| Complex64::from_polar(f.amplitude, f.phase_rad);
    let r = phasor(&fits[0]);
    if r.norm() == 0.0 {
        return None;
    }
    Some(std::array::from_fn(|k| phasor(&fits[k + 1]) / r))
}

pub(super) fn max_relative_difference(a: &[Complex64; 5], b: &[Complex64; 5]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).norm() / y.norm().max(1e-300))
        .fold(0.0, f64::max)
}

#[allow(clippy::too_many_arguments)]
pub(super) fn stepped_sine(
    piece: &Piece,
    dt_s: f64,
    hints: &Hints,
    segments: &mut Vec<SineSegment>,
    excluded: &mut Vec<Exclusion>,
    notes: &mut Vec<String>,
) {
    let s = piece.s;
    let road = &s.road_displacement_m[piece.lo..piece.hi];
    let c: Vec<f64> = crossings(road)
        .into_iter()
        .map(|x| x + piece.lo as f64)
        .collect();
    // Candidate segments: (first crossing, last crossing, where the transient starts [index],
    // the segment's first step).
    let mut candidates: Vec<(f64, f64, usize, Option<&SegmentHint>)> = Vec::new();
    let (piece_first, piece_last) = piece.steps();
    // A file that keeps only windows: the segments the piece lies in, whose start may be
    // missing; else the segments that lie wholly in the piece.
    let windowed = !hints.recorded_windows.is_empty();
    let hinted: Vec<&SegmentHint> = hints
        .segments
        .iter()
        .filter(|h| {
            if windowed {
                h.first_step <= piece_last && h.last_step >= piece_first
            } else {
                h.first_step >= piece_first && h.last_step <= piece_last
            }
        })
        .collect();
    let mut used_hints = false;
    if !hinted.is_empty() {
        used_hints = true;
        for h in &hinted {
            if windowed && piece_first < h.first_step && piece_last == h.first_step {
                // The segment's first state, kept to end the previous segment's window.
                continue;
            }
            if windowed
                && (piece_last < h.last_step
                    || piece_first > h.fit_first_step.saturating_sub(1).max(h.first_step))
            {
                let (a, b) = (piece_first.max(h.first_step), piece_last.min(h.last_step));
                excluded.push(Exclusion {
                    steps: (a, b),
                    reason: format!(
                        "at {} Hz: steps {a}..{b} are the start-up from rest, kept for its largest values; the fit window is steps {}..{}",
                        h.frequency_hz, h.fit_first_step, h.last_step
                    ),
                });
                continue;
            }
            let lo = piece.lo + s.step[piece.lo..piece.hi].partition_point(|&x| x < h.first_step);
            let hi = piece.lo + s.step[piece.lo..piece.hi].partition_point(|&x| x <= h.last_step);
            let inside: Vec<f64> = c
                .iter()
                .copied()
                .filter(|&x| x >= lo as f64 && x <= (hi - 1) as f64)
                .collect();
            if inside.len() < 2 {
                excluded.push(Exclusion {
                    steps: (h.first_step, h.last_step),
                    reason: format!("at {} Hz: too short for one road cycle", h.frequency_hz),
                });
                continue;
            }
            let f_data =
                (inside.len() - 1) as f64 / ((inside[inside.len() - 1] - inside[0]) * dt_s);
            if (f_data - h.frequency_hz).abs() > 0.01 * h.frequency_hz {
                notes.push(format!(
                    "segment at steps {}..{} is recorded as {} Hz but its road crosses zero at {:.6} Hz: analysed at the measured frequency",
                    h.first_step, h.last_step, h.frequency_hz, f_data
                ));
            }
            candidates.push((inside[0], inside[inside.len() - 1], lo, Some(h)));
        }
        // Anything of the piece outside the hinted segments is detected from the data.
        let covered_lo = hinted.iter().map(|h| h.first_step).min().unwrap_or(0);
        let covered_hi = hinted.iter().map(|h| h.last_step).max().unwrap_or(0);
        if s.step[piece.lo] < covered_lo || s.step[piece.hi - 1] > covered_hi {
            notes.push(format!(
                "steps {}..{} lie outside the recorded segment list: detected from the road",
                s.step[piece.lo],
                s.step[piece.hi - 1]
            ));
            used_hints = false;
            candidates.clear();
        }
    }
    if !used_hints {
        let runs = equal_period_runs(&c);
        if runs.is_empty() {
            excluded.push(Exclusion {
                steps: piece.steps(),
                reason: "no steady sine in the road: no two successive road periods agree within 0.02 % (a broadband road? try --method h1)".into(),
            });
            return;
        }
        for (k, &(a, b)) in runs.iter().enumerate() {
            // The transient starts at the piece's start (from rest, after a gap or a parameter
            // change), later runs at their first crossing: at most a period after the frequency
            // changed, so the settle wait errs on the long side.
            let start = if k == 0 {
                piece.lo
            } else {
                (c[a].floor() as usize).max(piece.lo)
            };
            candidates.push((c[a], c[b], start, None));
        }
    }
    let settle_s = settle_time_s(&piece.params);
    for (first_c, last_c, start_index, hint) in candidates {
        let cycles_total = {
            let inside: Vec<f64> = c
                .iter()
                .copied()
                .filter(|&x| x >= first_c - 1e-9 && x <= last_c + 1e-9)
                .collect();
            inside
        };
        let n_cycles = cycles_total.len() - 1;
        let measured_f = n_cycles as f64 / ((last_c - first_c) * dt_s);
        let mut known = hints.frequencies_hz.clone();
        if let Some(h) = hint {
            known.push(h.frequency_hz);
        }
        let f = snap(measured_f, &known);
        let seg_steps = (
            hint.map_or(s.step[start_index], |h| h.first_step),
            s.step[(last_c.ceil() as usize).min(piece.hi - 1)],
        );
        // The segment starts at its first step, which a file of windows may not hold: samples
        // before the first present one.
        let missing_samples =
            hint.map_or(0, |h| s.step[start_index].saturating_sub(h.first_step)) / piece.stride;
        let t_start = s.stamp_s[piece.lo]
            + (start_index as f64 - missing_samples as f64 - piece.lo as f64) * dt_s;
        let index_time = |x: f64| s.stamp_s[piece.lo] + (x - piece.lo as f64) * dt_s;
        // Model settle: the first crossing at least settle_s after the segment's start.
        let mut fit_from: Option<(usize, SettleBy)> = None;
        if let Some(ts) = settle_s {
            let mut ready = cycles_total
                .iter()
                .position(|&x| index_time(x) - t_start >= ts);
            if let Some(h) = hint {
                // The batch run's own fit window, if later.
                let hinted_index = piece.lo as f64
                    + s.step[piece.lo..piece.hi].partition_point(|&x| x < h.fit_first_step) as f64;
                if let Some(r) = ready {
                    if cycles_total[r] < hinted_index - 1.0 {
                        ready = cycles_total.iter().position(|&x| x >= hinted_index - 1.0);
                    }
                }
            }
            if let Some(r) = ready {
                if r < n_cycles {
                    fit_from = Some((r, SettleBy::Model));
                }
            }
        }
        // Data settle: the earliest cycle after which whole-cycle fits stop changing.
        let mut data_change = f64::NAN;
        let mut tolerance = 0.0;
        if fit_from.is_none() {
            let per_cycle: Vec<Option<[Complex64; 5]>> = (0..n_cycles)
                .map(|k| {
                    fit_window(
                        s,
                        cycles_total[k].ceil() as usize,
                        cycles_total[k + 1].ceil() as usize,
                        dt_s,
                        f,
                    )
                })
                .collect();
            let mut changes = vec![f64::INFINITY; n_cycles];
            for k in 1..n_cycles {
                if let (Some(a), Some(b)) = (&per_cycle[k - 1], &per_cycle[k]) {
                    changes[k] = max_relative_difference(a, b);
                }
            }
            let decay = Modes::of(&piece.params).slowest_decay_rate_per_s();
            let q = (-decay / f).exp();
            tolerance = if q < 1.0 {
                DATA_SETTLE_TOLERANCE * (1.0 - q) / q.max(1e-12)
            } else {
                0.0
            };
            // Earliest j such that every change from j+1 on is within tolerance.
            let mut j = n_cycles;
            while j > 1 && changes[j - 1] <= tolerance {
                j -= 1;
            }
            // Cycle j differs from j - 1 by changes[j]: from j on, every cycle is settled.
            if j < n_cycles && changes[j] <= tolerance {
                let worst = changes[j..].iter().copied().fold(0.0, f64::max);
                data_change = worst;
                fit_from = Some((
                    j,
                    SettleBy::Data {
                        change_per_cycle: worst,
                    },
                ));
            } else if n_cycles >= 2 {
                // The last cycle still changes this much from the one before.
                data_change = changes[n_cycles - 1];
            }
        }
        let Some((r, settled_by)) = fit_from else {
            let have_s = (last_c - start_index as f64) * dt_s;
            let need = match settle_s {
                Some(ts) => format!("the transient needs {ts:.3} s (slowest mode decayed by {SETTLE_RESIDUAL:e}) plus one cycle ({:.4} s)", 1.0 / f),
                None => "the system is undamped, so the transient never dies out".to_string(),
            };
            let changing = if data_change.is_nan() {
                String::new()
            } else {
                format!(", and its last whole cycle still differs from the one before by {:.2e} (at most {tolerance:.2e} is taken as settled: a transient under {DATA_SETTLE_TOLERANCE:e})", data_change)
            };
            excluded.push(Exclusion {
                steps: seg_steps,
                reason: format!("at {f:.6} Hz: too short for one settled cycle: {need}, the segment has {have_s:.3} s{changing}"),
            });
            continue;
        };
        let lo = cycles_total[r].ceil() as usize;
        let hi = (cycles_total[n_cycles].ceil() as usize).min(piece.hi);
        let Some(h) = fit_window(s, lo, hi, dt_s, f) else {
            excluded.push(Exclusion {
                steps: seg_steps,
                reason: format!("at {f:.6} Hz: the fit is singular"),
            });
            continue;
        };
        let cycles = n_cycles - r;
        let half_window_spread = if cycles >= 2 {
            let mid = cycles_total[r + cycles / 2].ceil() as usize;
            match (
                fit_window(s, lo, mid, dt_s, f),
                fit_window(s, mid, hi, dt_s, f),
            ) {
                (Some(a), Some(b)) => a
                    .iter()
                    .zip(&b)
                    .map(|(x, y)| (x.norm() - y.norm()).abs() / y.norm().max(1e-300))
                    .fold(0.0, f64::max),
                _ => f64::NAN,
            }
        } else {
            f64::NAN
        };
        let settle_here_s = index_time(lo as f64) - t_start;
        let warning = match (settled_by, settle_s) {
            (SettleBy::Data { .. }, Some(ts)) => Some(format!(
                "at {f:.6} Hz (steps {}..{}): too short for the model's settle rule: {cycles} settled cycle{} after {settle_here_s:.2} s, settled by the data, so a transient of up to {DATA_SETTLE_TOLERANCE:e} may remain in the gains; the slowest mode needs {ts:.2} s to decay by {SETTLE_RESIDUAL:e}, so a segment of at least {:.1} s ({ts:.2} s and two cycles) measures it to that",
                seg_steps.0,
                seg_steps.1,
                if cycles == 1 { "" } else { "s" },
                ts + 2.0 / f
            )),
            _ if cycles < 2 => Some(format!(
                "at {f:.6} Hz (steps {}..{}): one settled cycle only, so the window's steadiness (half-window spread) cannot be checked; a segment {:.1} s longer gives two",
                seg_steps.0,
                seg_steps.1,
                1.0 / f
            )),
            _ => None,
        };
        segments.push(SineSegment {
            model_settle_s: settle_s,
            warning,
            frequency_hz: f,
            measured_frequency_hz: measured_f,
            steps: seg_steps,
            fit_steps: (s.step[lo], s.step[hi - 1]),
            settle_s: index_time(lo as f64) - t_start,
            window_s: (hi - lo) as f64 * dt_s,
            cycles,
            settled_by,
            half_window_spread,
            params: piece.params,
            estimates: std::array::from_fn(|k| {
                estimate(&piece.params, Output::ALL[k], f, h[k], None)
            }),
        });
    }
}
