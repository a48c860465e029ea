//! `quarter-car run --cars N`: N cars in one process, each a full node to the contract
//! (`/car1/quarter_car` ... `/carN/quarter_car`, under the `__ns` given, if any) with its own
//! topics, parameter services, /parameter_events entries, /diagnostics status and recording,
//! all on one DDS participant (one discovery, one set of rustdds threads and sockets).
//!
//! Threads: ONE loop thread steps every car each period on one wall-clock schedule
//! ([`rt::Fleet`]: one wake-up a period for all cars, each car's own model, road, queues,
//! statistics and simulation control), ONE publisher thread writes every car's `~/state`; each
//! car keeps its own ROS thread (services, inputs, /diagnostics: it validates and queues; one
//! car's refused parameter never reaches another's store or loop) and its own recorder. The
//! cars step on the wall clock: `--clock` other than `wall`, `use_sim_time` and `--replay` are
//! refused. Per-car parameters come from
//! the parameter files as rcl matches them (`/car3/quarter_car:`, `/**:`), `-p` applies to
//! every car. `--record run.mcap` writes `run.car1.mcap` ... `run.carN.mcap`, each a recording
//! of one node that every reader and `analyze` takes as it is.

use std::sync::atomic::AtomicBool;
use std::sync::mpsc;
use std::sync::Arc;

use super::endpoints::{self, Endpoints};
use super::error::{NodeThread, RunError};
use super::plan::{record_path, RunPlan};
use super::ring::Consumer;
use super::rt::{self, ClockMode, FleetCar, Sample};
use super::workers::{fleet_publisher_loop, spawning, PublisherPart};
use super::{os, report_end, run_started, RunArgs};

/// What a car hands to the fleet's shared threads (each car thread holds a clone; the threads
/// end once every car is done and every clone is dropped).
#[derive(Clone)]
pub(super) struct FleetLink {
    /// The car's number (1, 2, ...).
    pub(super) car: usize,
    pub(super) loops: mpsc::Sender<FleetCar>,
    pub(super) loop_thread: std::thread::Thread,
    pub(super) publishers: mpsc::Sender<(PublisherPart, Consumer<Sample>)>,
}

/// The fleet's loop and publisher threads.
struct Shared {
    the_loop: std::thread::JoinHandle<()>,
    publisher: std::thread::JoinHandle<()>,
    /// Wakes the loop from its sleep at the end (every car is stopped by then).
    stop: Arc<AtomicBool>,
}

/// Spawns the fleet's loop (with `--realtime`/`--cpu` as the single node's loop gets them)
/// and publisher threads.
fn spawn_shared(args: &RunArgs, plan: &RunPlan) -> Result<(Shared, FleetLink), RunError> {
    let n = args.cars;
    let (pub_tx, pub_rx) = mpsc::channel();
    let publisher = std::thread::Builder::new()
        .name("qc-publish".into())
        .spawn(move || fleet_publisher_loop(pub_rx, n))
        .map_err(spawning(NodeThread::FleetPublisher))?;
    let (loop_tx, loop_rx) = mpsc::channel();
    let publisher_thread = publisher.thread().clone();
    let stop = Arc::new(AtomicBool::new(false));
    let (period_ns, policy, spin_ns) = (plan.period_ns, args.overrun, args.spin_us * 1000);
    let (realtime, rt_priority, cpu) = (args.realtime, args.rt_priority, args.cpu);
    let loop_stop = Arc::clone(&stop);
    let the_loop = std::thread::Builder::new()
        .name("qc-loop".into())
        .spawn(move || {
            let outcome = os::prepare_loop_thread(realtime, rt_priority, cpu);
            for r in &outcome.refused {
                log::warn!("the fleet's loop thread: {r}");
            }
            if !outcome.granted.is_empty() {
                log::info!("the fleet's loop thread: {}", outcome.granted.join(", "));
            }
            let mut fleet = rt::Fleet::new(n);
            fleet.run(
                &loop_rx,
                period_ns,
                policy,
                spin_ns,
                &loop_stop,
                &publisher_thread,
            );
        })
        .map_err(spawning(NodeThread::FleetLoop))?;
    let link = FleetLink {
        car: 0,
        loops: loop_tx,
        loop_thread: the_loop.thread().clone(),
        publishers: pub_tx,
    };
    Ok((
        Shared {
            the_loop,
            publisher,
            stop,
        },
        link,
    ))
}

/// `error` of car `car` of `cars`.
fn car_error(car: usize, cars: usize, error: RunError) -> RunError {
    RunError::Car {
        car,
        cars,
        source: Box::new(error),
    }
}

/// How long the fleet's DDS start-up took: the participant, then each car's endpoints (its
/// node, topics, writers, readers and service servers), in the order they were made.
struct StartUp {
    participant_s: f64,
    endpoints_s: f64,
    /// Car 1's, the middle car's and the last car's endpoints: a time that grows with the
    /// car's number is work per endpoint that grows with the endpoints already made.
    first_s: f64,
    middle_s: f64,
    last_s: f64,
    cars: usize,
}

impl StartUp {
    fn new(participant_s: f64, car_s: &[f64]) -> Self {
        let at = |i: usize| car_s.get(i).copied().unwrap_or(0.0);
        Self {
            participant_s,
            endpoints_s: car_s.iter().sum(),
            first_s: at(0),
            middle_s: at(car_s.len() / 2),
            last_s: at(car_s.len().saturating_sub(1)),
            cars: car_s.len(),
        }
    }
}

impl std::fmt::Display for StartUp {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "fleet start-up: participant {:.3} s, {} cars' endpoints {:.3} s (car 1 {:.1} ms, \
             car {} {:.1} ms, car {} {:.1} ms)",
            self.participant_s,
            self.cars,
            self.endpoints_s,
            self.first_s * 1e3,
            self.cars / 2 + 1,
            self.middle_s * 1e3,
            self.cars,
            self.last_s * 1e3
        )
    }
}

/// The most cars one process runs (each car costs a node's DDS entities and three threads).
pub(super) const MAX_CARS: usize = 1000;

/// The recording of car `k` beside the requested file: `run.mcap` -> `run.car3.mcap`.
pub(super) fn car_record_path(path: &std::path::Path, k: usize) -> std::path::PathBuf {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let name = match path.extension() {
        Some(ext) => format!("{stem}.car{k}.{}", ext.to_string_lossy()),
        None => format!("{stem}.car{k}"),
    };
    path.with_file_name(name)
}

/// The arguments of car `k`: its namespace `<ns>/carK` (the first `__ns` rule wins, as in
/// rcl) and its own recording file.
fn car_args(
    args: &RunArgs,
    namespace: &str,
    k: usize,
    record: Option<&std::path::Path>,
) -> RunArgs {
    let mut a = args.clone();
    let ns = format!("{}/car{k}", namespace.trim_end_matches('/'));
    a.ros_args
        .splice(0..0, ["-r".to_string(), format!("__ns:={ns}")]);
    a.record = record.map(|p| car_record_path(p, k));
    a.cars = 1;
    a
}

/// Runs the fleet until SIGINT/SIGTERM/SIGHUP, `--duration` or `--steps`; prints each car's
/// statistics at exit, in car order.
pub(super) fn run(args: RunArgs) -> Result<(), RunError> {
    let n = args.cars;
    if !(1..=MAX_CARS).contains(&n) {
        return Err(RunError::Cars {
            cars: n,
            max: MAX_CARS,
        });
    }
    if args.replay.is_some() {
        return Err(RunError::FleetReplay(n));
    }
    // The options and the namespace the cars go under, checked once.
    let base = RunPlan::new(&args)?;
    if base.mode != ClockMode::Wall {
        return Err(RunError::FleetClock {
            cars: n,
            clock: base.mode,
        });
    }
    let namespace = base.identity.namespace.clone();
    // A folder is resolved once, so that every car's file has the same start time.
    let record = match &args.record {
        Some(r) => Some(record_path(
            r,
            &base.identity.name,
            std::time::SystemTime::now(),
        )?),
        None => None,
    };
    let mut cars = Vec::with_capacity(n);
    for k in 1..=n {
        let a = car_args(&args, &namespace, k, record.as_deref());
        let plan = RunPlan::new(&a).map_err(|e| car_error(k, n, e.into()))?;
        if plan.mode != ClockMode::Wall {
            return Err(RunError::CarSimTime { car: k, cars: n });
        }
        cars.push((a, plan));
    }
    os::install_signal_handlers().map_err(RunError::Signals)?;
    // One participant: DDS security, if on, chooses the enclave by the first car's name.
    let first = cars[0].1.identity.fully_qualified_name();
    let t_participant = std::time::Instant::now();
    let (participant, context) = endpoints::participant(&first, &cars[0].1)?;
    let participant_s = t_participant.elapsed().as_secs_f64();
    let mut started = Vec::with_capacity(n);
    let mut car_s = Vec::with_capacity(n);
    for (k, (a, plan)) in cars.into_iter().enumerate() {
        let t_car = std::time::Instant::now();
        let ep = Endpoints::on_context(&context, participant.clone(), &plan)
            .map_err(|e| car_error(k + 1, n, e.into()))?;
        car_s.push(t_car.elapsed().as_secs_f64());
        started.push((a, plan, ep));
    }
    log::info!("{}", StartUp::new(participant_s, &car_s));
    // Every car's sockets are the shared participant's: confined once for all, here, before
    // the cars' threads start (each did it at its start, over every descriptor of the
    // process: 100 threads scanning thousands of descriptors at once starved rustdds's
    // threads for seconds, and a peer's short lease ran out).
    if started
        .first()
        .is_some_and(|(_, _, ep)| ep.resolved.loopback)
    {
        let confined = os::confine_udp_to_loopback();
        for (_, _, ep) in &mut started {
            ep.resolved.confined = Some(confined.clone());
        }
    }
    let (shared, link) = spawn_shared(&args, &base)?;
    let mut threads = Vec::with_capacity(n);
    for (k, (a, plan, ep)) in started.into_iter().enumerate() {
        let car_link = FleetLink {
            car: k + 1,
            ..link.clone()
        };
        let spawned = std::thread::Builder::new()
            .name(format!("qc-car{}", k + 1))
            .spawn(move || {
                let ended = run_started(&a, plan, ep, Some(&car_link));
                drop(car_link);
                let failed = match &ended {
                    Ok(e) => e.dds_lost,
                    Err(_) => true,
                };
                if failed {
                    os::request_stop(); // one car failing (or DDS lost) stops the fleet
                }
                (a, ended)
            });
        match spawned {
            Ok(t) => threads.push(t),
            Err(e) => {
                os::request_stop();
                drop(link);
                for t in threads {
                    let _ = t.join();
                }
                return Err(RunError::SpawnCar {
                    car: k + 1,
                    source: e,
                });
            }
        }
    }
    drop(link);
    let ended: Vec<_> = threads.into_iter().map(|t| t.join()).collect();
    // Every car is stopped: the shared threads end (the publisher once it has drained them).
    shared
        .stop
        .store(true, std::sync::atomic::Ordering::Release);
    shared.the_loop.thread().unpark();
    let _ = shared.the_loop.join();
    shared.publisher.thread().unpark();
    let _ = shared.publisher.join();
    // Reports in car order, once every car has ended; the first failure is the fleet's.
    let mut first_error = None;
    for (k, t) in ended.into_iter().enumerate() {
        let outcome = match t {
            Ok((a, Ok(ended))) => report_end(ended, &a),
            Ok((_, Err(e))) => Err(e),
            Err(_) => Err(RunError::Panicked),
        };
        if let Err(e) = outcome {
            let e = car_error(k + 1, n, e);
            eprintln!("quarter-car run: {}", e.one_line());
            first_error.get_or_insert(e);
        }
    }
    match first_error {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_car_records_beside_the_asked_file() {
        let p = std::path::Path::new("/tmp/x/run.mcap");
        assert_eq!(
            car_record_path(p, 3),
            std::path::Path::new("/tmp/x/run.car3.mcap")
        );
        let p = std::path::Path::new("run");
        assert_eq!(car_record_path(p, 12), std::path::Path::new("run.car12"));
    }

    #[test]
    fn cars_go_under_the_given_namespace_and_a_later_ns_rule_loses() {
        let args = RunArgs {
            ros_args: vec!["-r".into(), "__ns:=/elsewhere".into()],
            ..Default::default()
        };
        let a = car_args(&args, "/rig", 7, None);
        let plan = RunPlan::new(&a).unwrap();
        assert_eq!(
            plan.identity.fully_qualified_name(),
            "/rig/car7/quarter_car"
        );
        let a = car_args(&RunArgs::default(), "/", 2, None);
        let plan = RunPlan::new(&a).unwrap();
        assert_eq!(plan.identity.fully_qualified_name(), "/car2/quarter_car");
    }

    #[test]
    fn a_fleet_of_no_cars_or_a_replayed_fleet_is_refused() {
        let e = run(RunArgs {
            cars: 0,
            ..Default::default()
        })
        .unwrap_err();
        assert!(e.to_string().starts_with("--cars 0 is invalid"), "{e}");
        let e = run(RunArgs {
            cars: 2,
            replay: Some("x.mcap".into()),
            ..Default::default()
        })
        .unwrap_err();
        assert!(e.to_string().starts_with("--replay with --cars 2"), "{e}");
    }
}
