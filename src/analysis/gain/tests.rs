use super::*;
use crate::model::{Integrator, Model, RoadSpan};
use crate::road::{self, Road};

/// `steps` exact 1 ms steps of `params` over `road`, from rest.
pub(super) fn simulate(params: &Params, road: &impl Road, steps: u64) -> StateSeries {
    let mut model = Model::new(*params, 1e-3, Integrator::Exact).unwrap();
    let mut s = StateSeries::default();
    crate::sim::run_road(&mut model, road, steps, |n, t, o| s.push_outputs(n, t, o));
    s
}

/// A continuous-phase stepped sine from rest (as the node runs it): no metadata at all.
fn stepped(params: &Params, freqs: &[f64], dwell_s: f64) -> StateSeries {
    let road = road::SteppedSine::new(freqs, 0.02, dwell_s).unwrap();
    simulate(
        params,
        &road,
        (freqs.len() as f64 * dwell_s / 1e-3).round() as u64,
    )
}

#[test]
fn stepped_sine_from_the_data_alone() {
    let p = Params::paper_base_case();
    let freqs = [1.0, 3.0, 9.0];
    let input = Input {
        series: stepped(&p, &freqs, 25.0),
        params: vec![(0, p)],
        ..Default::default()
    };
    let a = analyze(&input, &Options::default()).unwrap();
    assert_eq!(a.method, Method::SteppedSine, "{}", a.method_reason);
    assert_eq!(
        a.segments.len(),
        3,
        "{:?} {:?}",
        a.segments
            .iter()
            .map(|s| s.frequency_hz)
            .collect::<Vec<_>>(),
        a.excluded
    );
    for (seg, f) in a.segments.iter().zip(freqs) {
        assert!(
            (seg.frequency_hz - f).abs() < 1e-5 * f,
            "{} vs {f}",
            seg.frequency_hz
        );
        for e in &seg.estimates {
            assert!(e.relative_gain_error().abs() < 1e-3, "{:?}", e);
        }
    }
}

/// A sweep that the recording ends before finishing: the frequencies it never reached are
/// named in a note, not passed over in silence.
#[test]
fn sweep_frequencies_not_reached_are_noted() {
    let p = Params::paper_base_case();
    let input = Input {
        series: stepped(&p, &[1.0, 3.0], 25.0),
        params: vec![(0, p)],
        hints: Hints {
            road_source: Some("sweep".into()),
            frequencies_hz: vec![1.0, 3.0, 9.0, 12.0],
            sweep_frequencies_hz: vec![1.0, 3.0, 9.0, 12.0],
            ..Default::default()
        },
        ..Default::default()
    };
    let a = analyze(&input, &Options::default()).unwrap();
    assert_eq!(a.segments.len(), 2, "{:?}", a.excluded);
    let note = a
        .notes
        .iter()
        .find(|n| n.contains("not measured"))
        .unwrap_or_else(|| panic!("{:?}", a.notes));
    assert!(
        note.starts_with("2 of the 4 frequencies") && note.ends_with("9, 12 Hz"),
        "{note}"
    );
}

#[test]
fn a_short_dwell_is_left_out_with_the_reason() {
    let p = Params::paper_base_case();
    // 3 s at 2 Hz: six cycles, nowhere near settled (the model needs 15 s).
    let s = stepped(&p, &[2.0], 3.0);
    let input = Input {
        series: s,
        params: vec![(0, p)],
        ..Default::default()
    };
    match analyze(
        &input,
        &Options {
            method: Some(Method::SteppedSine),
            ..Default::default()
        },
    ) {
        Err(GainError::NothingUsable { excluded }) => {
            let text = summarize(&excluded);
            assert!(text.contains("too short for one settled cycle"), "{text}");
        }
        other => panic!("expected an exclusion, got {other:?}"),
    }
}

#[test]
fn gaps_and_parameter_changes_split_the_run() {
    let p = Params::paper_base_case();
    let mut s = stepped(&p, &[2.0], 40.0);
    // Drop 100 states in the middle.
    let cut = 20_000;
    for col in [
        &mut s.road_displacement_m,
        &mut s.sprung_displacement_m,
        &mut s.unsprung_displacement_m,
        &mut s.sprung_velocity_m_per_s,
        &mut s.unsprung_velocity_m_per_s,
        &mut s.sprung_acceleration_m_per_s2,
        &mut s.unsprung_acceleration_m_per_s2,
        &mut s.suspension_travel_m,
        &mut s.tire_deflection_m,
        &mut s.stamp_s,
    ] {
        col.drain(cut..cut + 100);
    }
    s.step.drain(cut..cut + 100);
    let input = Input {
        series: s,
        params: vec![(0, p)],
        ..Default::default()
    };
    let a = analyze(&input, &Options::default()).unwrap();
    assert!(
        a.notes
            .iter()
            .any(|n| n.contains("gap in step after step 20000")),
        "{:?}",
        a.notes
    );
    // The part after the gap restarts its settle count; both parts give a segment.
    assert!(!a.segments.is_empty());
    for seg in &a.segments {
        assert!(
            seg.steps.0 > 20_000 || seg.steps.1 <= 20_000,
            "{seg:?} spans the gap"
        );
    }
    // A parameter change mid-run.
    let stiff = Params::from_design(290.0, 59.0, 190_000.0, 1.5, 0.2).unwrap();
    let mut s = StateSeries::default();
    let road = road::Sine {
        amplitude_m: 0.02,
        frequency_hz: 2.0,
    };
    let mut model = Model::new(p, 1e-3, Integrator::Exact).unwrap();
    for k in 0..60_000u64 {
        if k == 30_000 {
            model.set_params(stiff).unwrap();
        }
        let o = model.step(road::span(&road, k, 1e-3));
        s.push_outputs(k + 1, (k + 1) as f64 * 1e-3, &o);
    }
    let input = Input {
        series: s,
        params: vec![(0, p), (30_001, stiff)],
        ..Default::default()
    };
    let a = analyze(&input, &Options::default()).unwrap();
    assert!(
        a.notes
            .iter()
            .any(|n| n.contains("parameters changed at step 30001")),
        "{:?}",
        a.notes
    );
    assert_eq!(a.segments.len(), 2, "{:?}", a.excluded);
    assert_eq!(a.segments[1].params, stiff);
    for seg in &a.segments {
        for e in &seg.estimates {
            assert!(e.relative_gain_error().abs() < 1e-3, "{e:?}");
        }
    }
    let _ = RoadSpan::constant(0.0);
    let _ = road.displacement_m(0.0);
}

#[test]
fn zero_road_and_too_few_states() {
    let p = Params::paper_base_case();
    let mut s = StateSeries::default();
    let o = crate::model::Outputs::default();
    for k in 1..100 {
        s.push_outputs(k, k as f64 * 1e-3, &o);
    }
    let input = Input {
        series: s,
        params: vec![(0, p)],
        ..Default::default()
    };
    let err = analyze(&input, &Options::default())
        .unwrap_err()
        .to_string();
    assert!(err.contains("road displacement is 0 throughout"), "{err}");
    let input = Input {
        series: StateSeries::default(),
        params: vec![(0, p)],
        ..Default::default()
    };
    assert!(matches!(
        analyze(&input, &Options::default()),
        Err(GainError::TooFewStates { count: 0 })
    ));
}

#[test]
fn h1_of_a_chirp_matches_theory_where_coherent() {
    let p = Params::paper_base_case();
    let road = road::Chirp::new(0.2, 30.0, 400.0, 0.02, road::Sweep::Logarithmic).unwrap();
    let input = Input {
        series: simulate(&p, &road, 400_000),
        params: vec![(0, p)],
        hints: Hints {
            road_source: Some("chirp".into()),
            chirp: Some(road),
            ..Default::default()
        },
        ..Default::default()
    };
    let a = analyze(&input, &Options::default()).unwrap();
    assert_eq!(a.method, Method::H1, "{}", a.method_reason);
    let mut checked = 0;
    for e in a.estimates(Output::SprungDisplacement) {
        if e.coherence.unwrap() > 0.99 {
            assert!(e.relative_gain_error().abs() < 0.02, "{e:?}");
            checked += 1;
        }
    }
    assert!(checked > 20, "{checked}");
}
