//! The stepped-sine sweep of BENCHMARKS.md (0.1 to 25 Hz in 0.1 Hz steps, each from rest, 10 s
//! settle plus 10 cycles, exact integrator) by each path of the library, side by side in one
//! run, on all cores and on one: one frequency at a time (`sim::run_sweep_each`, the scalar
//! reference) and four at a time in SIMD lanes (`sim::sweep_lanes`, AVX and portable). Best of
//! 9 each, interleaved so that a burst of load hits every path alike; checks that every path
//! gives the reference's gains bit for bit.
//!
//!     cargo bench --bench sweep_lanes
//!
//! With a path's name (`scalar`, `portable` or `avx`) it runs only that path, once, on one
//! thread: for counting its instructions with callgrind, which a busy machine does not disturb:
//!
//!     valgrind --tool=callgrind target/release/deps/sweep_lanes-* avx

use std::time::Instant;

use quarter_car::model::{Integrator, Params, SuspensionMode};
use quarter_car::sim::sweep_lanes::{run_sweep_lanes, Backend};
use quarter_car::sim::{run_sweep_each, Settle, SineRun, SineRunResult};

const RUNS: usize = 9;

/// One way of running the whole sweep.
type SweepPath<'a> = Box<dyn Fn() -> Vec<SineRunResult> + Sync + 'a>;

fn main() {
    let params = Params::paper_base_case();
    let template = SineRun {
        amplitude_m: 0.02,
        frequency_hz: 1.0,
        dt_s: 1e-3,
        integrator: Integrator::Exact,
        settle: Settle::Seconds(10.0),
        cycles: 10,
    };
    let frequencies: Vec<f64> = (1..=250).map(|i| i as f64 * 0.1).collect();
    let paths: Vec<(&str, SweepPath)> = vec![
        (
            "scalar, one frequency at a time",
            Box::new(|| {
                run_sweep_each(&params, &SuspensionMode::Passive, &template, &frequencies).unwrap()
            }),
        ),
        (
            "lanes, portable [f64; 4]",
            Box::new(|| {
                run_sweep_lanes(&params, &template, &frequencies, Backend::Portable).unwrap()
            }),
        ),
        (
            "lanes, AVX",
            Box::new(|| run_sweep_lanes(&params, &template, &frequencies, Backend::Avx).unwrap()),
        ),
    ];
    if let Some(only) = std::env::args().nth(1).filter(|a| a != "--bench") {
        let names = ["scalar", "portable", "avx"];
        let i = names.iter().position(|n| *n == only).unwrap_or_else(|| {
            panic!("unknown path {only:?}: one of {names:?}");
        });
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let results = pool.install(&paths[i].1);
        println!("{}: {} runs", paths[i].0, results.len());
        return;
    }
    if !Backend::Avx.is_available() {
        println!("(no AVX on this CPU: the AVX row runs the portable lanes)");
    }
    let reference = (paths[0].1)();
    let steps: u64 = reference.iter().map(|r| r.steps).sum();
    println!(
        "{} frequencies, {steps} steps, {:.1} s simulated",
        frequencies.len(),
        steps as f64 * template.dt_s
    );
    for (threads, label) in [(0, "all cores"), (1, "one core")] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let mut best = vec![f64::INFINITY; paths.len()];
        for _ in 0..RUNS {
            for (i, (_, path)) in paths.iter().enumerate() {
                let start = Instant::now();
                let results = pool.install(path);
                best[i] = best[i].min(start.elapsed().as_secs_f64());
                assert_eq!(
                    results, reference,
                    "{} differs from the scalar path",
                    paths[i].0
                );
            }
        }
        println!(
            "{label} ({} threads), best of {RUNS}:",
            pool.current_num_threads()
        );
        for (i, (name, _)) in paths.iter().enumerate() {
            println!(
                "  {name:34} {:8.2} ms  {:6.1} ns/step  {:5.2}x the scalar path",
                best[i] * 1e3,
                best[i] * 1e9 / steps as f64,
                best[0] / best[i]
            );
        }
    }
}
