//! The H1 estimator for broadband roads: averaged cross and auto spectra (Welch), with the
//! coherence.

use super::*;

pub(super) fn hann(n: usize) -> Vec<f64> {
    // Periodic Hann, as scipy.signal.get_window('hann', n) (the Welch default).
    (0..n)
        .map(|i| 0.5 - 0.5 * (2.0 * PI * i as f64 / n as f64).cos())
        .collect()
}

/// Why a piece gives no H1 spectrum (it is left out, with this as the reason).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub(super) enum NoSpectrum {
    /// Less than one Welch segment after the transient.
    #[error("too short for a spectrum: {after_transient_s:.3} s after the transient ({transient_s:.3} s), less than one Welch segment of {segment_s:.3} s")]
    TooShort {
        after_transient_s: f64,
        transient_s: f64,
        segment_s: f64,
    },
    /// No bin in the band holds road power.
    #[error("the road has no power between {from_hz:.3} and {to_hz:.3} Hz")]
    NoRoadPower { from_hz: f64, to_hz: f64 },
}

pub(super) fn h1(
    piece: &Piece,
    dt_s: f64,
    options: &Options,
    hints: &Hints,
) -> Result<Spectrum, NoSpectrum> {
    use rustfft::FftPlanner;
    let s = piece.s;
    let fs = 1.0 / dt_s;
    let settle = settle_time_s(&piece.params).unwrap_or(0.0);
    let settle_samples = (settle / dt_s).ceil() as usize;
    let mut nperseg = match options.segment_s {
        Some(seg) => {
            // Checked by `analyze`.
            (seg / dt_s).round() as usize
        }
        None => (32.0 / dt_s).round().max(16.0) as usize,
    };
    if options.segment_s.is_none() && hints.chirp.is_some() {
        // A chirp passes each frequency once: a window sees it at one place, and the error of
        // windowing a response (about the group delay over the window length, several % near a
        // 20 %-damped resonance with 32 s windows) shrinks only with longer windows. The
        // largest power of two up to a third of the run: 131 s of a 400 s chirp, 0.9 % near
        // the body resonance; the coherence of so few averages says little (see the docs).
        nperseg = (piece.len() / 3).max(256);
        nperseg = 1 << (usize::BITS - 1 - nperseg.leading_zeros());
    } else if options.segment_s.is_none() {
        nperseg = nperseg.next_power_of_two();
        // At least 8 averages (with 50 % overlap: 4.5 segment lengths) after the transient.
        while nperseg > 256 && piece.len().saturating_sub(settle_samples) < nperseg * 9 / 2 {
            nperseg /= 2;
        }
    }
    // A run recorded from its first step from rest (step 0 is rest, not recorded) is the system's
    // whole response to a causal road: nothing to skip, and the rest before it is known exactly,
    // so half a window of zeros goes before it (the first window is centred on the start).
    // Anywhere else the state at the start is arbitrary: its transient is skipped.
    let stride = if piece.len() > 1 {
        s.step[piece.lo + 1].saturating_sub(s.step[piece.lo]).max(1)
    } else {
        1
    };
    let from_rest = piece.restart && piece.lo == 0 && s.step[0] <= stride;
    let (skip, skipped_note) = if from_rest {
        (0, 0.0)
    } else if piece.len().saturating_sub(settle_samples) >= nperseg * 2 {
        (settle_samples, settle)
    } else {
        (0, 0.0)
    };
    let pad = if from_rest { nperseg / 2 } else { 0 };
    let lo = piece.lo + skip;
    let len = piece.hi - lo + pad;
    if len < nperseg || nperseg < 16 {
        return Err(NoSpectrum::TooShort {
            after_transient_s: (piece.hi - lo) as f64 * dt_s,
            transient_s: settle,
            segment_s: nperseg as f64 * dt_s,
        });
    }
    let step = nperseg / 2;
    let count = (len - nperseg) / step + 1;
    let window = hann(nperseg);
    let mut planner = FftPlanner::<f64>::new();
    let fft = planner.plan_fft_forward(nperseg);
    let bins = nperseg / 2 + 1;
    let mut grr = vec![0.0; bins];
    let mut gry = vec![[Complex64::new(0.0, 0.0); 5]; bins];
    let mut gyy = vec![[0.0; 5]; bins];
    let ch = channels(s);
    let mut buffers: Vec<Vec<Complex64>> = vec![vec![Complex64::new(0.0, 0.0); nperseg]; 6];
    let mut scratch = vec![Complex64::new(0.0, 0.0); fft.get_inplace_scratch_len()];
    for seg in 0..count {
        // Window start in padded coordinates: the first `pad` samples are the rest before step 1.
        let a = seg * step;
        let zeros = pad.saturating_sub(a).min(nperseg);
        for (c, buffer) in buffers.iter_mut().enumerate() {
            let start = lo + a + zeros - pad;
            let x = &ch[c][start..start + nperseg - zeros];
            let mean = x.iter().sum::<f64>() / nperseg as f64;
            for (b, &w) in buffer[..zeros].iter_mut().zip(&window) {
                *b = Complex64::new(-mean * w, 0.0);
            }
            for ((b, &v), &w) in buffer[zeros..].iter_mut().zip(x).zip(&window[zeros..]) {
                *b = Complex64::new((v - mean) * w, 0.0);
            }
            fft.process_with_scratch(buffer, &mut scratch);
        }
        for k in 0..bins {
            let r = buffers[0][k];
            grr[k] += r.norm_sqr();
            for o in 0..5 {
                let y = buffers[o + 1][k];
                gry[k][o] += r.conj() * y;
                gyy[k][o] += y.norm_sqr();
            }
        }
    }
    let df = fs / nperseg as f64;
    let mut f_min = options.min_frequency_hz.unwrap_or(0.1).max(2.0 * df);
    let mut f_max = options.max_frequency_hz.unwrap_or(25.0).min(0.5 * fs - df);
    let half_segment_s = 0.5 * nperseg as f64 * dt_s;
    let band = match &hints.chirp {
        Some(chirp) => {
            // What the chirp swept over while the windows' centres passed.
            let t_a = s.stamp_s[lo] + half_segment_s - pad as f64 * dt_s;
            let t_b = s.stamp_s[piece.hi - 1] - half_segment_s;
            let (fa, fb) = (chirp.frequency_at_hz(t_a), chirp.frequency_at_hz(t_b));
            Some((fa.min(fb), fa.max(fb)))
        }
        None => hints.band_hz,
    };
    if let Some((a, b)) = band {
        // Two resolution bins in from the edges, where the band's own leakage ends.
        f_min = f_min.max(a + 2.0 * df);
        f_max = f_max.min(b - 2.0 * df);
    }
    let peak_grr = grr.iter().copied().fold(0.0, f64::max);
    let usable: Vec<usize> = (1..bins)
        .filter(|&k| {
            let f = k as f64 * df;
            f >= f_min && f <= f_max && grr[k] > 1e-12 * peak_grr
        })
        .collect();
    // A road of discrete lines (the ISO 8608 generator is a sum of cosines) leaves bins between
    // its lines holding only leakage from a neighbouring line: coherent, but the gain of
    // another frequency. Keep the bins that hold at least half the local peak power.
    let local_peak = |k: usize| {
        grr[k.saturating_sub(3)..(k + 4).min(bins)]
            .iter()
            .copied()
            .fold(0.0, f64::max)
    };
    let before = usable.len();
    let usable: Vec<usize> = usable
        .into_iter()
        .filter(|&k| grr[k] >= 0.5 * local_peak(k))
        .collect();
    let between_lines = before - usable.len();
    if usable.is_empty() {
        return Err(NoSpectrum::NoRoadPower {
            from_hz: f_min,
            to_hz: f_max,
        });
    }
    // Log-spaced picks of at most max_points bins.
    let picks: Vec<usize> = if usable.len() <= options.max_points.max(2) {
        usable
    } else {
        let (fa, fb) = (
            usable[0] as f64,
            *usable.last().unwrap_or(&usable[0]) as f64,
        );
        let m = options.max_points.max(2);
        let mut out: Vec<usize> = (0..m)
            .map(|i| {
                let target = fa * (fb / fa).powf(i as f64 / (m - 1) as f64);
                let j = usable
                    .partition_point(|&k| (k as f64) < target)
                    .min(usable.len() - 1);
                usable[j]
            })
            .collect();
        out.dedup();
        out
    };
    let estimates = picks
        .iter()
        .map(|&k| {
            let f = k as f64 * df;
            std::array::from_fn(|o| {
                let h = gry[k][o] / grr[k];
                let coherence = if gyy[k][o] > 0.0 {
                    gry[k][o].norm_sqr() / (grr[k] * gyy[k][o])
                } else {
                    0.0
                };
                estimate(&piece.params, Output::ALL[o], f, h, Some(coherence))
            })
        })
        .collect();
    Ok(Spectrum {
        between_lines,
        from_rest,
        band_hz: (f_min, f_max),
        steps: (s.step[lo], s.step[piece.hi - 1]),
        skipped_s: skipped_note,
        segment_s: nperseg as f64 * dt_s,
        resolution_hz: df,
        averages: count,
        params: piece.params,
        estimates,
    })
}
