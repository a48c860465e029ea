//! Stepping never allocates: a counting global allocator sees no allocation while either
//! integrator steps, a parameter change is applied, a semi-active damper steps or the damper
//! mode switches, or a batch sine run's inner loop runs.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use quarter_car::model::{Integrator, Model, Params, RoadSpan};
use quarter_car::road::{self, Sine};

struct Counting;

thread_local! {
    // Per thread: tests run in parallel, and only this test's thread is watched.
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|n| n.set(n.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations_during(f: impl FnOnce()) -> u64 {
    let before = ALLOCATIONS.with(Cell::get);
    f();
    ALLOCATIONS.with(Cell::get) - before
}

#[test]
fn stepping_and_parameter_changes_do_not_allocate() {
    let stiffer = Params::from_design(290.0, 59.0, 190_000.0, 1.5, 0.4).unwrap();
    for integrator in [Integrator::Exact, Integrator::Rk4] {
        let mut model = Model::new(Params::paper_base_case(), 1e-3, integrator).unwrap();
        let sine = Sine::paper_default();
        let mut sink = 0.0;
        let n = allocations_during(|| {
            for k in 0..100_000u64 {
                sink += model
                    .step(road::span(&sine, k, 1e-3))
                    .sprung_acceleration_m_per_s2;
            }
            sink += model.step(RoadSpan::constant(0.0)).tire_deflection_m;
        });
        let n_change = allocations_during(|| model.set_params(stiffer).unwrap());
        assert_eq!(
            n_change,
            0,
            "{}: a parameter change allocated {n_change} times",
            integrator.name()
        );
        assert!(sink.is_finite());
        assert_eq!(
            n,
            0,
            "{} allocated {n} times while stepping",
            integrator.name()
        );
    }
}

#[test]
fn a_batch_sine_run_allocates_only_before_its_loop() {
    use quarter_car::sim::{run_sine, Settle, SineRun};
    let params = Params::paper_base_case();
    let short = SineRun {
        amplitude_m: 0.02,
        frequency_hz: 5.0,
        dt_s: 1e-3,
        integrator: Integrator::Exact,
        settle: Settle::Seconds(1.0),
        cycles: 2,
    };
    let long = SineRun {
        settle: Settle::Seconds(100.0),
        cycles: 200,
        ..short
    };
    // Whatever a run allocates is set-up: a run 100 times longer allocates no more.
    let a = allocations_during(|| {
        run_sine(&params, &short, |_, _, _| {}).unwrap();
    });
    let b = allocations_during(|| {
        run_sine(&params, &long, |_, _, _| {}).unwrap();
    });
    assert_eq!(a, b, "allocations grow with the run's length: {a} vs {b}");
}

#[test]
fn semi_active_stepping_and_mode_switches_do_not_allocate() {
    use quarter_car::model::{DamperBounds, DamperLaw, Suspension, SuspensionMode};
    let p = Params::paper_base_case();
    let bounds = DamperBounds {
        min_n_s_per_m: 200.0,
        max_n_s_per_m: 4000.0,
    };
    let sky = SuspensionMode::SemiActive {
        law: DamperLaw::Skyhook {
            sky_damping_n_s_per_m: 2500.0,
        },
        bounds,
    };
    let ground = SuspensionMode::SemiActive {
        law: DamperLaw::Groundhook {
            ground_damping_n_s_per_m: 2500.0,
        },
        bounds,
    };
    let mut s = Suspension::new(p, SuspensionMode::Passive, 1e-3, Integrator::Exact).unwrap();
    let sine = Sine::paper_default();
    let mut sink = 0.0;
    let n = allocations_during(|| {
        for (i, mode) in [sky, ground, SuspensionMode::Passive, sky]
            .into_iter()
            .enumerate()
        {
            s.reconfigure(p, mode).unwrap();
            for k in 0..20_000u64 {
                sink += s
                    .step(road::span(&sine, i as u64 * 20_000 + k, 1e-3))
                    .sprung_acceleration_m_per_s2;
            }
        }
        s.set_params(p.with("sprung_mass", 300.0).unwrap()).unwrap();
        sink += s.step(RoadSpan::constant(0.0)).tire_deflection_m;
    });
    assert!(sink.is_finite());
    assert_eq!(
        n, 0,
        "semi-active stepping or a mode switch allocated {n} times"
    );
}

#[test]
fn closed_loop_stepping_does_not_allocate() {
    use quarter_car::model::{Actuation, ClosedLoop, DamperBounds, Suspension, SuspensionMode};
    let p = Params::paper_base_case();
    let semi = ClosedLoop::SemiActive {
        bounds: DamperBounds {
            min_n_s_per_m: 200.0,
            max_n_s_per_m: 4000.0,
        },
    };
    let mut s = Suspension::new(p, SuspensionMode::Passive, 1e-3, Integrator::Exact).unwrap();
    let sine = Sine::paper_default();
    let mut sink: f64 = 0.0;
    let n = allocations_during(|| {
        for (i, kind) in [ClosedLoop::Active, semi, ClosedLoop::DamperInLoop]
            .into_iter()
            .enumerate()
        {
            s.reconfigure(p, SuspensionMode::ClosedLoop(kind)).unwrap();
            for k in 0..20_000u64 {
                let u = if k % 3 == 0 {
                    Actuation::Fallback
                } else {
                    Actuation::Command {
                        force_n: -sink.clamp(-100.0, 100.0),
                        damping_n_s_per_m: 1000.0,
                    }
                };
                let step = i as u64 * 20_000 + k;
                sink += s
                    .step_with(road::span(&sine, step, 1e-3), u)
                    .sprung_acceleration_m_per_s2;
            }
        }
    });
    assert!(sink.is_finite());
    assert_eq!(n, 0, "closed-loop stepping or a switch allocated {n} times");
}
