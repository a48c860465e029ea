//! Model steps per second on one core, for each integrator, side by side in one run.
//!
//!     cargo bench --bench model_step
//!
//! Two loops per integrator: the bare step on a precomputed road span (what the model costs),
//! and the full batch step with a sine road evaluated at the step's middle and end (what
//! `quarter-car simulate` costs per step). Then the same bare step through `Suspension` (the
//! node's one stepping path for every damper mode): passive (exact), and skyhook (RK4 with
//! the law at every stage).

use std::hint::black_box;
use std::time::Instant;

use quarter_car::model::{
    DamperBounds, DamperLaw, Integrator, Model, Params, RoadSpan, Suspension, SuspensionMode,
};
use quarter_car::road::{self, Sine};
use quarter_car::sim::Stepping;

const STEPS: u64 = 20_000_000;

fn best_of<F: FnMut() -> f64>(runs: usize, mut f: F) -> f64 {
    (0..runs).map(|_| f()).fold(f64::INFINITY, f64::min)
}

fn bare(mut model: impl Stepping) -> f64 {
    let span = RoadSpan {
        start_m: 0.01,
        mid_m: 0.011,
        end_m: 0.012,
    };
    best_of(5, || {
        let start = Instant::now();
        let mut acc = 0.0;
        for _ in 0..STEPS {
            acc += model.step(black_box(span)).sprung_acceleration_m_per_s2;
        }
        black_box(acc);
        start.elapsed().as_secs_f64()
    })
}

fn with_sine_road(integrator: Integrator) -> f64 {
    let mut model = Model::new(Params::paper_base_case(), 1e-3, integrator).unwrap();
    let road = Sine::paper_default();
    best_of(5, || {
        let start = Instant::now();
        let mut acc = 0.0;
        for k in 0..STEPS {
            acc += model
                .step(road::span(&road, k, 1e-3))
                .sprung_acceleration_m_per_s2;
        }
        black_box(acc);
        start.elapsed().as_secs_f64()
    })
}

fn main() {
    println!(
        "{:<8} {:>22} {:>26}",
        "", "bare step [M steps/s]", "with sine road [M steps/s]"
    );
    let mut rates = Vec::new();
    for integrator in [Integrator::Exact, Integrator::Rk4] {
        let bare_rate = STEPS as f64
            / bare(Model::new(Params::paper_base_case(), 1e-3, integrator).unwrap())
            / 1e6;
        let road_rate = STEPS as f64 / with_sine_road(integrator) / 1e6;
        println!(
            "{:<8} {:>22.1} {:>26.1}",
            integrator.name(),
            bare_rate,
            road_rate
        );
        rates.push(bare_rate);
    }
    println!(
        "exact / rk4 bare-step speed ratio: {:.2}",
        rates[0] / rates[1]
    );
    let skyhook = SuspensionMode::SemiActive {
        law: DamperLaw::Skyhook {
            sky_damping_n_s_per_m: 2500.0,
        },
        bounds: DamperBounds {
            min_n_s_per_m: 300.0,
            max_n_s_per_m: 5000.0,
        },
    };
    for (name, mode) in [
        ("Suspension, passive", SuspensionMode::Passive),
        ("Suspension, skyhook", skyhook),
    ] {
        let suspension =
            Suspension::new(Params::paper_base_case(), mode, 1e-3, Integrator::Exact).unwrap();
        println!(
            "{name:<20} bare step [M steps/s] {:>8.1}",
            STEPS as f64 / bare(suspension) / 1e6
        );
    }
}
