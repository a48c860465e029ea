//! The runs that chose the analysis defaults (BENCHMARKS.md, "What limits H1 accuracy"): each
//! prints, per output, how many estimates are coherent and the worst gain error among them.
use super::tests::simulate;
use super::*;
use crate::road::{self, Road};

/// Analyses `steps` of the base case over `road` and prints the coherent estimates' worst error.
fn report(label: &str, road: &impl Road, steps: u64, hints: Hints, segment_s: Option<f64>) {
    let p = Params::paper_base_case();
    let input = Input {
        series: simulate(&p, road, steps),
        params: vec![(0, p)],
        hints,
        ..Default::default()
    };
    let options = Options {
        segment_s,
        ..Default::default()
    };
    let a = analyze(&input, &options).unwrap();
    for o in Output::ALL {
        let es = a.estimates(o);
        let coherent: Vec<_> = es.iter().filter(|e| e.coherence.unwrap() > 0.99).collect();
        let worst = coherent.iter().max_by(|a, b| {
            a.relative_gain_error()
                .abs()
                .total_cmp(&b.relative_gain_error().abs())
        });
        let (error, at_hz) = worst
            .map(|e| (e.relative_gain_error().abs(), e.frequency_hz))
            .unwrap_or((0.0, 0.0));
        println!(
            "{label} {}: {} of {} coherent, worst {error:.4} at {at_hz:.3}",
            o.name(),
            coherent.len(),
            es.len()
        );
    }
}

#[test]
#[ignore]
fn iso_grid() {
    for (dur, v, seg) in [
        (400.0, 20.0, None),
        (400.0, 20.0, Some(8.192)),
        (1200.0, 20.0, None),
        (400.0, 10.0, None),
    ] {
        let iso =
            road::Iso8608::new(road::RoughnessClass::from_letter("C").unwrap(), v, 7).unwrap();
        let hints = Hints {
            road_source: Some("iso8608".into()),
            band_hz: Some(iso.frequency_band_hz()),
            ..Default::default()
        };
        report(
            &format!("iso {dur} {v} {seg:?}"),
            &iso,
            (dur * 1000.0) as u64,
            hints,
            seg,
        );
    }
}

#[test]
#[ignore]
fn chirp_grid() {
    for (dur, sweep, seg) in [
        (400.0, road::Sweep::Logarithmic, Some(65.536)),
        (400.0, road::Sweep::Logarithmic, Some(131.072)),
        (400.0, road::Sweep::Linear, Some(65.536)),
        (400.0, road::Sweep::Linear, Some(131.072)),
        (800.0, road::Sweep::Logarithmic, Some(131.072)),
        (800.0, road::Sweep::Logarithmic, Some(262.144)),
    ] {
        let chirp = road::Chirp::new(0.2, 30.0, dur, 0.02, sweep).unwrap();
        let hints = Hints {
            road_source: Some("chirp".into()),
            chirp: Some(chirp),
            ..Default::default()
        };
        report(
            &format!("{dur} {sweep:?} {seg:?}"),
            &chirp,
            (dur * 1000.0) as u64,
            hints,
            seg,
        );
    }
}
