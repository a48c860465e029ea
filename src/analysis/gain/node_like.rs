use super::*;
use crate::model::{Integrator, Model};
use crate::road;

/// A 10 s dwell (the node's old default; continuous phase, no metadata), decimated to every
/// 2nd step: whatever is reported is right to 0.1 %, a segment settled only by the data is
/// warned about, and the rest is left out with a reason.
#[test]
fn short_sweep_dwell_is_never_silently_wrong() {
    let p = Params::paper_base_case();
    let freqs = crate::road::params::DEFAULT_SWEEP_FREQUENCIES_HZ;
    let road = road::SteppedSine::new(freqs, 0.02, 10.0).unwrap();
    let mut model = Model::new(p, 1e-3, Integrator::Exact).unwrap();
    let mut s = StateSeries::default();
    let steps = (freqs.len() as f64 * 10.0 / 1e-3) as u64;
    crate::sim::run_road(&mut model, &road, steps, |n, t, o| {
        if n % 2 == 0 {
            s.push_outputs(n, t, o)
        }
    });
    let input = Input {
        series: s,
        params: vec![(0, p)],
        ..Default::default()
    };
    let a = analyze(&input, &Options::default()).unwrap();
    assert_eq!(a.method, Method::SteppedSine);
    assert!(
        a.notes.iter().any(|n| n.contains("every 2 steps")),
        "{:?}",
        a.notes
    );
    for seg in &a.segments {
        assert!(
            freqs
                .iter()
                .any(|f| (f - seg.frequency_hz).abs() < 1e-4 * f),
            "{}",
            seg.frequency_hz
        );
        for e in &seg.estimates {
            assert!(
                e.relative_gain_error().abs() < 1e-3,
                "{} Hz {}: {e:?} ({:?})",
                seg.frequency_hz,
                e.output.name(),
                seg.settled_by
            );
        }
    }
    eprintln!(
        "{} segments fitted, {} left out: {:?}",
        a.segments.len(),
        a.excluded.len(),
        a.excluded.iter().map(|e| &e.reason).collect::<Vec<_>>()
    );
    assert_eq!(
        a.segments.len() + a.excluded.len(),
        freqs.len(),
        "{:?}",
        a.excluded
    );
    for e in &a.excluded {
        assert!(
            e.reason.contains("too short for one settled cycle"),
            "{}",
            e.reason
        );
    }
    for seg in &a.segments {
        if matches!(seg.settled_by, SettleBy::Data { .. }) {
            let w = seg.warning.as_deref().unwrap_or_default();
            assert!(
                w.contains("too short for the model's settle rule"),
                "{seg:?}"
            );
        }
    }
    assert_eq!(
        a.warnings.len(),
        a.segments.iter().filter(|s| s.warning.is_some()).count()
    );
    assert!(!a.warnings.is_empty());
}

/// The node's default sweep (continuous phase, no metadata): every segment settles by the
/// model, fits two or more cycles, carries no warning and is right to 1e-6.
#[test]
fn default_node_sweep_measures_to_1e_6() {
    let p = Params::paper_base_case();
    let freqs = crate::road::params::DEFAULT_SWEEP_FREQUENCIES_HZ;
    let dwell_s = crate::road::params::DEFAULT_SWEEP_DWELL_S;
    let road = road::SteppedSine::new(freqs, 0.02, dwell_s).unwrap();
    let mut model = Model::new(p, 1e-3, Integrator::Exact).unwrap();
    let mut s = StateSeries::default();
    let steps = (freqs.len() as f64 * dwell_s / 1e-3) as u64;
    crate::sim::run_road(&mut model, &road, steps, |n, t, o| s.push_outputs(n, t, o));
    let input = Input {
        series: s,
        params: vec![(0, p)],
        ..Default::default()
    };
    let a = analyze(&input, &Options::default()).unwrap();
    assert_eq!(a.segments.len(), freqs.len(), "{:?}", a.excluded);
    assert!(a.warnings.is_empty(), "{:?}", a.warnings);
    for seg in &a.segments {
        assert_eq!(seg.settled_by, SettleBy::Model, "{seg:?}");
        assert!(seg.cycles >= 2, "{seg:?}");
        for e in &seg.estimates {
            assert!(
                e.relative_gain_error().abs() < 1e-6,
                "{} Hz {}: {e:?}",
                seg.frequency_hz,
                e.output.name()
            );
        }
    }
}
