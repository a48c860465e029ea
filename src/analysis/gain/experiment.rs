use super::*;
use crate::model::{Integrator, Model};
use crate::road;
#[test]
#[ignore]
fn iso_grid() {
    let p = Params::paper_base_case();
    for (dur, v, seg) in [
        (400.0, 20.0, None),
        (400.0, 20.0, Some(8.192)),
        (1200.0, 20.0, None),
        (400.0, 10.0, None),
    ] {
        let iso =
            road::Iso8608::new(road::RoughnessClass::from_letter("C").unwrap(), v, 7).unwrap();
        let mut model = Model::new(p, 1e-3, Integrator::Exact).unwrap();
        let mut s = StateSeries::default();
        crate::sim::run_road(&mut model, &iso, (dur * 1000.0) as u64, |n, t, o| {
            s.push_outputs(n, t, o)
        });
        let hints = Hints {
            road_source: Some("iso8608".into()),
            band_hz: Some(iso.frequency_band_hz()),
            ..Default::default()
        };
        let input = Input {
            series: s,
            params: vec![(0, p)],
            hints,
            ..Default::default()
        };
        let a = analyze(
            &input,
            &Options {
                segment_s: seg,
                ..Default::default()
            },
        )
        .unwrap();
        for o in Output::ALL {
            let es = a.estimates(o);
            let coh: Vec<_> = es.iter().filter(|e| e.coherence.unwrap() > 0.99).collect();
            let worst = coh
                .iter()
                .map(|e| e.relative_gain_error().abs())
                .fold(0.0, f64::max);
            let wf = coh
                .iter()
                .max_by(|a, b| {
                    a.relative_gain_error()
                        .abs()
                        .total_cmp(&b.relative_gain_error().abs())
                })
                .map(|e| e.frequency_hz)
                .unwrap_or(0.0);
            println!(
                "iso {dur} {v} {seg:?} {}: {} of {} coherent, worst {worst:.4} at {wf:.3}",
                o.name(),
                coh.len(),
                es.len()
            );
        }
    }
}
#[test]
#[ignore]
fn chirp_grid() {
    let p = Params::paper_base_case();
    for (dur, sweep, seg) in [
        (400.0, road::Sweep::Logarithmic, Some(65.536)),
        (400.0, road::Sweep::Logarithmic, Some(131.072)),
        (400.0, road::Sweep::Linear, Some(65.536)),
        (400.0, road::Sweep::Linear, Some(131.072)),
        (800.0, road::Sweep::Logarithmic, Some(131.072)),
        (800.0, road::Sweep::Logarithmic, Some(262.144)),
    ] {
        let chirp = road::Chirp::new(0.2, 30.0, dur, 0.02, sweep).unwrap();
        let mut model = Model::new(p, 1e-3, Integrator::Exact).unwrap();
        let mut s = StateSeries::default();
        crate::sim::run_road(&mut model, &chirp, (dur * 1000.0) as u64, |n, t, o| {
            s.push_outputs(n, t, o)
        });
        let hints = Hints {
            road_source: Some("chirp".into()),
            chirp: Some(chirp),
            ..Default::default()
        };
        let input = Input {
            series: s,
            params: vec![(0, p)],
            hints,
            ..Default::default()
        };
        let a = analyze(
            &input,
            &Options {
                segment_s: seg,
                ..Default::default()
            },
        )
        .unwrap();
        for o in Output::ALL {
            let es = a.estimates(o);
            let coh: Vec<_> = es.iter().filter(|e| e.coherence.unwrap() > 0.99).collect();
            let worst = coh
                .iter()
                .map(|e| e.relative_gain_error().abs())
                .fold(0.0, f64::max);
            let wf = coh
                .iter()
                .max_by(|a, b| {
                    a.relative_gain_error()
                        .abs()
                        .total_cmp(&b.relative_gain_error().abs())
                })
                .map(|e| e.frequency_hz)
                .unwrap_or(0.0);
            println!(
                "{dur} {sweep:?} {seg:?} {}: {} of {} coherent, worst {worst:.4} at {wf:.3}",
                o.name(),
                coh.len(),
                es.len()
            );
        }
    }
}
