//! Period jitter of the node's real-time loop at 1 kHz, beside plain sleep loops, in one run.
//!
//!     cargo bench --bench loop_jitter            # 5 s per variant
//!     QC_BENCH_SECONDS=30 cargo bench --bench loop_jitter
//!
//! Each variant wakes 1000 times a second and records how late each wake-up is after its
//! deadline (the deadline grid is `k * 1 ms` from the start, so a late wake-up never shifts
//! the next deadline):
//! - `thread::sleep(1 ms)`: the naive loop (sleep a period after each wake-up); its lateness
//!   is measured against its own previous wake-up (the period's excess over 1 ms), since
//!   against the grid it drifts without bound (the drift at the end is printed);
//! - `thread::sleep(deadline - now)`: absolute deadlines with the default 50 us timer slack;
//! - the node's loop ([`quarter_car::node::rt`]): clock_nanosleep(TIMER_ABSTIME) with 1 ns
//!   timer slack, the model stepping and samples queued to a consumer thread;
//! - the same with `--spin 100` (sleep to 100 us before the deadline, then busy-wait);
//! - the same under SCHED_FIFO (if the system grants it);
//! - first, the platform's floor: how long a thread that never sleeps is kept off its CPU.
//!
//! Prints a Markdown table (p50, p99, p99.9, max wake-up latency [us], overruns).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use quarter_car::node::meters::Histogram;
use quarter_car::node::os;
use quarter_car::node::ring::ring;
use quarter_car::node::rt::{self, ClockMode, LoopConfig, LoopIo};
use quarter_car::node::stats::Stats;

const PERIOD_NS: u64 = 1_000_000;

struct Row {
    name: String,
    p50: f64,
    p99: f64,
    p999: f64,
    max: f64,
    overruns: u64,
    wakes: u64,
}

fn row(name: &str, h: &Histogram, overruns: u64) -> Row {
    Row {
        name: name.into(),
        p50: h.quantile_ns(0.5) as f64 / 1e3,
        p99: h.quantile_ns(0.99) as f64 / 1e3,
        p999: h.quantile_ns(0.999) as f64 / 1e3,
        max: h.max_ns() as f64 / 1e3,
        overruns,
        wakes: h.count(),
    }
}

fn plain_sleep(seconds: u64, absolute: bool) -> Row {
    let h = Histogram::new();
    let n = seconds * 1000;
    let start = Instant::now();
    let mut overruns = 0;
    let mut last = start;
    for k in 1..=n {
        let deadline = if absolute {
            start + Duration::from_nanos(k * PERIOD_NS)
        } else {
            last + Duration::from_nanos(PERIOD_NS)
        };
        if absolute {
            let now = Instant::now();
            if deadline > now {
                std::thread::sleep(deadline - now);
            }
        } else {
            std::thread::sleep(Duration::from_nanos(PERIOD_NS));
        }
        let now = Instant::now();
        let late = now.saturating_duration_since(deadline).as_nanos() as u64;
        last = now;
        if late >= PERIOD_NS {
            overruns += 1;
        }
        h.record(late);
    }
    let drift_ms = (last.duration_since(start).as_nanos() as f64 - (n * PERIOD_NS) as f64) / 1e6;
    let name = if absolute {
        "thread::sleep(deadline - now), absolute deadlines".to_string()
    } else {
        format!("thread::sleep(1 ms) after each wake-up (drifted {drift_ms:.0} ms in {seconds} s)")
    };
    row(&name, &h, overruns)
}

fn node_loop(seconds: u64, spin_us: u64, realtime: bool) -> Row {
    let stats = Arc::new(Stats::default());
    let (_cmd_tx, cmd_rx) = ring(8);
    let (_in_tx, in_rx) = ring(8);
    let (sample_tx, mut sample_rx) = ring(4096);
    let (garbage_tx, _garbage_rx) = ring(4);
    let done = Arc::new(AtomicBool::new(false));
    let consumer = {
        let done = Arc::clone(&done);
        std::thread::spawn(move || {
            let mut n = 0u64;
            while !done.load(Ordering::Acquire) {
                while sample_rx.try_pop().is_some() {
                    n += 1;
                }
                std::thread::park_timeout(Duration::from_millis(50));
            }
            n
        })
    };
    let cfg = LoopConfig {
        spin_ns: spin_us * 1000,
        ..LoopConfig::base_case(PERIOD_NS, ClockMode::Wall, Some(seconds * 1000))
    };
    let io = LoopIo {
        commands: cmd_rx,
        inputs: in_rx,
        samples: sample_tx,
        garbage: garbage_tx,
        record: None,
        publisher: consumer.thread().clone(),
        stop: Arc::new(AtomicBool::new(false)),
        road_stale: Arc::new(AtomicBool::new(false)),
        stats: Arc::clone(&stats),
        sim: Default::default(),
    };
    let mut l = rt::build(cfg, io).expect("loop");
    let granted = std::thread::spawn(move || {
        let outcome = if realtime {
            Some(os::make_realtime(80, None))
        } else {
            os::tight_timer_slack();
            None
        };
        l.run();
        outcome
    })
    .join()
    .expect("loop thread");
    done.store(true, Ordering::Release);
    consumer.thread().unpark();
    let consumed = consumer.join().unwrap_or(0);
    assert_eq!(
        consumed,
        seconds * 1000,
        "every sample reaches the consumer"
    );
    let mut name = "node loop (clock_nanosleep ABSTIME, slack 1 ns)".to_string();
    if spin_us > 0 {
        name = format!("node loop, --spin {spin_us}");
    }
    if let Some(o) = granted {
        if o.refused.is_empty() {
            name = format!(
                "node loop, --realtime (SCHED_FIFO 80, mlockall){}",
                if spin_us > 0 {
                    format!(", --spin {spin_us}")
                } else {
                    String::new()
                }
            );
        } else {
            name = format!("node loop, --realtime REFUSED: {}", o.refused.join("; "));
        }
    }
    row(&name, &stats.wake_latency, stats.overruns.get())
}

/// The platform's floor: a thread that never sleeps, reading the clock back to back, and for
/// each 1 ms period the longest gap between two reads (the longest the thread was kept off
/// its CPU). No loop, however it waits, can be on time by less than this. SCHED_OTHER: a
/// SCHED_FIFO spinner would be throttled by the kernel's RT limit (50 ms every second).
fn platform_floor(seconds: u64) -> Row {
    let h = Histogram::new();
    let start = Instant::now();
    let end = start + Duration::from_secs(seconds);
    let (mut last, mut slot_end, mut worst, mut overruns) =
        (start, start + Duration::from_nanos(PERIOD_NS), 0u64, 0u64);
    while last < end {
        let now = Instant::now();
        worst = worst.max(now.duration_since(last).as_nanos() as u64);
        last = now;
        if now >= slot_end {
            h.record(worst);
            overruns += u64::from(worst >= PERIOD_NS);
            worst = 0;
            slot_end += Duration::from_nanos(PERIOD_NS);
        }
    }
    row(
        "platform floor: a thread spinning on the clock, longest gap between reads in each 1 ms",
        &h,
        overruns,
    )
}

fn main() {
    let seconds: u64 = std::env::var("QC_BENCH_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(5);
    eprintln!(
        "loop_jitter: {seconds} s per variant at 1 kHz on {} CPUs",
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    );
    let rows = vec![
        platform_floor(seconds),
        plain_sleep(seconds, false),
        plain_sleep(seconds, true),
        node_loop(seconds, 0, false),
        node_loop(seconds, 100, false),
        node_loop(seconds, 0, true),
        node_loop(seconds, 100, true),
        node_loop(seconds, 1000, false),
    ];
    println!("| loop at 1 kHz ({seconds} s each) | wakes | p50 [us] | p99 [us] | p99.9 [us] | max [us] | late >= 1 period |");
    println!("|---|---:|---:|---:|---:|---:|---:|");
    for r in rows {
        println!(
            "| {} | {} | {:.1} | {:.1} | {:.1} | {:.1} | {} |",
            r.name, r.wakes, r.p50, r.p99, r.p999, r.max, r.overruns
        );
    }
}
