//! The real-time loop: its own thread, owning the model, the road and a preallocated sample
//! buffer. It talks to the rest of the node only through bounded lock-free queues
//! ([`super::ring`]): commands and inputs in, samples out. In the loop there is no allocation,
//! no lock, no I/O and no log line; when the output queue is full the sample is dropped and
//! counted (never a stall), and the publisher thread is woken with a futex `unpark`.
//!
//! Clock modes ([`ClockMode`]):
//! - `wall`: a step every period on absolute deadlines ([`super::sched`], with its overrun
//!   policy); stamps are the ROS (system) time of the start plus `step * period`;
//! - `sim`: steps follow `/clock`: each clock message runs the steps up to its time; stamps
//!   are `/clock` time;
//! - `lock-step`: one step per road sample received, stamped with the sample's stamp (the road
//!   over the step goes linearly from the previous sample to this one), so the same input
//!   sequence gives bit-identical states;
//! - `fast`: as fast as possible, simulation time from 0; the loop waits for room in the output
//!   queue instead of dropping, so no sample is lost.
//!
//! Step `n` (1, 2, ...) is the state at time `t0 + n * period`, after `n` steps from rest.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::thread::Thread;
use std::time::Instant;

use crate::model::{Integrator, ModelError, Outputs, Params, Suspension, SuspensionMode};
use crate::road::RoadSource;

use super::actuator::{CommandIn, Commands};
use super::ring::{Consumer, Producer};
use super::sched::OverrunPolicy;
use super::sim_control::Order;
use super::stats::Stats;

mod car;
mod clock;
mod fleet;
mod pause;
mod recording;
pub use fleet::{Fleet, FleetCar};

/// How steps are timed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum ClockMode {
    /// Real time on the wall clock.
    #[default]
    Wall,
    /// Steps follow `/clock` (what `use_sim_time` selects).
    Sim,
    /// One step per road sample.
    LockStep,
    /// As fast as possible, time from 0.
    Fast,
}

/// One published state.
#[derive(Debug, Clone, Copy)]
pub struct Sample {
    /// Step index (1 = after the first step).
    pub step: u64,
    /// ROS time of the state [ns].
    pub stamp_ns: i64,
    /// The model outputs.
    pub outputs: Outputs,
    /// When the sample was due (its deadline in wall mode, its computation otherwise).
    pub due: Instant,
}

/// A change for the loop, applied at the start of the next step.
#[derive(Debug, Clone)]
pub enum Command {
    /// New physical parameters (already validated), the damper mode unchanged.
    Params(Params),
    /// New physical parameters and damper mode together (already validated); the state
    /// carries over.
    Suspension(Params, SuspensionMode),
    /// A new road (built, and so allocated, by the sender; the old one goes back to it on the
    /// garbage queue, so the loop never frees memory either).
    Road(Box<RoadSource>),
    /// Switch between `wall` and `sim` (`use_sim_time` set at run time): the step count goes
    /// on; from the next step, stepping and stamps follow the new clock.
    Clock(ClockMode),
    /// Simulation control ([`super::sim_control`]): pause, play, take N steps while paused,
    /// cancel them, reset. Acknowledged through [`SimSync`].
    Sim(Order),
    /// A new `command_timeout` [ns].
    CommandTimeout(i64),
    /// `~/state` has a subscriber: a lock-step closed loop may publish its first state.
    StateSubscribed,
}

/// What the loop tells simulation control's service glue ([`super::sim_services`]).
#[derive(Debug, Default)]
pub struct SimSync {
    /// Simulation commands applied so far (stored with Release after `step_target`).
    pub applied: AtomicU64,
    /// The step count at which the last stepping request ends: set when a `Step` is applied
    /// (the step count then plus the steps asked) or a `CancelSteps` (the step count then).
    pub step_target: AtomicU64,
    /// The step count when the last `Step` was applied (where its request starts).
    pub step_start: AtomicU64,
    /// The step count when the last simulation command was applied.
    pub applied_at_step: AtomicU64,
    /// Set while the loop holds (paused, no steps left to take).
    pub holding: AtomicBool,
    /// Set while paused: every state then is one a harness asked for, and the publisher
    /// waits out a full send window rather than drop it.
    pub paused: AtomicBool,
}

/// A timed input.
#[derive(Debug, Clone, Copy)]
pub enum Input {
    /// A road sample (already checked finite and in order).
    Road {
        /// Stamp [ns, ROS time].
        stamp_ns: i64,
        /// r [m].
        r_m: f64,
    },
    /// A `/clock` time [ns].
    Clock {
        /// Time [ns].
        t_ns: i64,
    },
    /// An actuator command (checked finite for the mode by the sender; [`super::actuator`]).
    Actuator(CommandIn),
    /// An input of a replayed recording (`run --replay`, [`super::replay_feed`]), taken in at
    /// the start of step `take_at` (the loop's step count before it), not earlier: the inputs
    /// reach the model at the steps the recorded run took them at. Queued in order of
    /// `take_at`, ahead of the loop; one taken late is counted (`replay_late_inputs`).
    Replayed {
        /// The step count at which to take it in.
        take_at: u64,
        /// What it is.
        what: Replayed,
    },
}

/// What a replayed input carries.
#[derive(Debug, Clone, Copy)]
pub enum Replayed {
    /// A road sample, stamped relative to the loop's start (added to the loop's own time base,
    /// so the road's times and so the states are those of the recorded run, bit for bit).
    Road {
        /// Stamp since the loop's start [ns].
        from_start_ns: i64,
        /// r [m].
        r_m: f64,
    },
    /// A parameter set (already validated).
    Params(Params),
    /// An actuator command, its stamp relative to the loop's start (so its age at each step is
    /// the recorded run's).
    Command(CommandIn),
    /// A reset of simulation control the recorded run applied at this step: the car at rest
    /// and the built-in road at its t = 0 (`state`), the time at 0 (`time`, where this loop
    /// owns time).
    Reset {
        /// SCOPE_STATE.
        state: bool,
        /// SCOPE_TIME.
        time: bool,
    },
    /// A change of damper (mode or settings, already validated), the parameters kept.
    Damper(SuspensionMode),
    /// A change of `command_timeout` [ns].
    CommandTimeout(i64),
    /// The end of the recording (queued with `take_at` = `u64::MAX`, so it is held for good and
    /// shows the feed is ahead).
    End,
}

/// Fixed settings of a loop.
#[derive(Debug, Clone)]
pub struct LoopConfig {
    /// Step period [ns].
    pub period_ns: u64,
    /// Clock mode.
    pub mode: ClockMode,
    /// Overrun policy (wall mode).
    pub policy: OverrunPolicy,
    /// Publish every n-th step (1 = every step).
    pub publish_every: u64,
    /// Stop after this many steps.
    pub max_steps: Option<u64>,
    /// Initial parameters.
    pub params: Params,
    /// Initial damper mode (passive steps by exact discretisation, semi-active by RK4).
    pub suspension: SuspensionMode,
    /// Initial road.
    pub road: RoadSource,
    /// ROS time at the start [ns] (wall mode; fast mode uses 0, sim the first `/clock`).
    pub t0_ns: i64,
    /// A topic road older than this is held and reported stale [ns].
    pub road_timeout_ns: i64,
    /// An actuator command older than this is stale: the closed loop falls back [ns].
    pub command_timeout_ns: i64,
    /// Busy-wait this long before each deadline instead of sleeping [ns] (0 = sleep only).
    pub spin_ns: u64,
    /// Test instrumentation: after every `n`-th step, sleep `ns` (a forced overrun). `None`
    /// in the node.
    #[doc(hidden)]
    pub stall: Option<(u64, u64)>,
    /// Start paused: no step until a `Play` or `Step` command (`run --paused`).
    pub start_paused: bool,
}

impl LoopConfig {
    /// The paper's base case, passive, on the default road (a 0.02 m 1 Hz sine), stepping every
    /// `period_ns` in `mode` for `max_steps` steps, with `run`'s defaults otherwise (catch up
    /// after an overrun, every step published, road timeout 0.1 s, command timeout 0.05 s, no
    /// spin, not paused): what tests and benchmarks start from, changing what they measure.
    pub fn base_case(period_ns: u64, mode: ClockMode, max_steps: Option<u64>) -> Self {
        LoopConfig {
            period_ns,
            mode,
            policy: OverrunPolicy::CatchUp,
            publish_every: 1,
            max_steps,
            params: Params::paper_base_case(),
            suspension: SuspensionMode::Passive,
            road: RoadSource::default(),
            t0_ns: 0,
            road_timeout_ns: 100_000_000,
            command_timeout_ns: (crate::model::COMMAND_TIMEOUT_DEFAULT_S * 1e9) as i64,
            spin_ns: 0,
            stall: None,
            start_paused: false,
        }
    }
}

/// The loop's queues and shared flags.
pub struct LoopIo {
    /// Commands in.
    pub commands: Consumer<Command>,
    /// Inputs in.
    pub inputs: Consumer<Input>,
    /// Samples out.
    pub samples: Producer<Sample>,
    /// Replaced roads out, to be freed by the receiver.
    pub garbage: Producer<Box<RoadSource>>,
    /// Every step's state, parameter change and road sample taken, to the recorder (when
    /// recording).
    pub record: Option<Producer<crate::record::RecordItem>>,
    /// The thread to wake after a push.
    pub publisher: Thread,
    /// Set by anyone to stop the loop.
    pub stop: Arc<AtomicBool>,
    /// Set by the loop while a topic road is stale.
    pub road_stale: Arc<AtomicBool>,
    /// Statistics.
    pub stats: Arc<Stats>,
    /// Simulation control's acknowledgements.
    pub sim: Arc<SimSync>,
}

/// The loop's state.
pub struct Loop {
    cfg: LoopConfig,
    io: LoopIo,
    model: Suspension,
    road: Box<RoadSource>,
    step: u64,
    t0_ns: Option<i64>,
    last_good: crate::model::State,
    lockstep_prev_r: Option<f64>,
    /// A replayed input popped before its step, held until then (the queue cannot be peeked).
    held: Option<(u64, Replayed)>,
    /// Whether a replay feeds the loop (a replayed input has been seen).
    replaying: bool,
    /// Paused by simulation control: steps only the `budget`.
    paused: bool,
    /// Steps still to take while paused.
    budget: u64,
    /// The step at which the built-in road's time starts (moved by a reset of the state).
    road_origin: u64,
    /// The closed loop's commands.
    commands: Commands,
    /// Lock-step closed loop with a topic road: samples taken, not yet stepped over (allocated
    /// once).
    lockstep_roads: std::collections::VecDeque<(i64, f64)>,
    /// The stamp of the latest state computed (the time a command taken now first applies).
    last_stamp_ns: i64,
    /// `~/state` has a subscriber ([`Command::StateSubscribed`]).
    subscribed: bool,
}

/// Road samples a lock-step closed loop holds while it waits for a command.
const LOCKSTEP_ROAD_BACKLOG: usize = 1024;

/// Builds the loop (allocating everything it needs) or says why the parameters do not run.
pub fn build(cfg: LoopConfig, io: LoopIo) -> Result<Loop, ModelError> {
    let model = Suspension::new(
        cfg.params,
        cfg.suspension,
        cfg.period_ns as f64 * 1e-9,
        Integrator::Exact,
    )?;
    let road = Box::new(cfg.road.clone());
    let t0_ns = match cfg.mode {
        ClockMode::Wall => Some(cfg.t0_ns),
        ClockMode::Fast => Some(0),
        ClockMode::Sim | ClockMode::LockStep => None,
    };
    let paused = cfg.start_paused;
    io.sim.paused.store(paused, Ordering::Relaxed);
    Ok(Loop {
        cfg,
        io,
        model,
        road,
        step: 0,
        t0_ns,
        last_good: Default::default(),
        lockstep_prev_r: None,
        held: None,
        replaying: false,
        paused,
        budget: 0,
        road_origin: 0,
        commands: Commands::default(),
        lockstep_roads: std::collections::VecDeque::with_capacity(LOCKSTEP_ROAD_BACKLOG),
        last_stamp_ns: t0_ns.unwrap_or(0),
        subscribed: false,
    })
}

impl Loop {
    /// The stamp the next step's state will carry [ns].
    fn next_stamp_ns(&self) -> u64 {
        (self.t0_ns.unwrap_or(0) + (self.step as i64 + 1) * self.cfg.period_ns as i64).max(0) as u64
    }

    fn done(&self) -> bool {
        self.io.stop.load(Ordering::Relaxed) || self.cfg.max_steps.is_some_and(|m| self.step >= m)
    }
}

#[cfg(test)]
/// A loop's queues for a test: commands, inputs and samples as given, no recorder, replaced
/// roads dropped.
pub(crate) fn test_io(
    commands: Consumer<Command>,
    inputs: Consumer<Input>,
    samples: Producer<Sample>,
    stats: &Arc<Stats>,
) -> LoopIo {
    LoopIo {
        commands,
        inputs,
        samples,
        garbage: super::ring::ring(4).0,
        record: None,
        publisher: std::thread::current(),
        stop: Arc::new(AtomicBool::new(false)),
        road_stale: Arc::new(AtomicBool::new(false)),
        stats: Arc::clone(stats),
        sim: Default::default(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Model;
    use crate::model::{Actuation, RoadSpan};
    use crate::node::ring::ring;
    use std::time::Duration;

    /// Counts heap allocations made by threads that opted in, so a test can show the loop
    /// makes none (the allocator of this crate's unit-test binary only).
    mod counting {
        use std::alloc::{GlobalAlloc, Layout, System};
        use std::cell::Cell;

        pub struct Counting;
        thread_local! {
            pub static ON: Cell<bool> = const { Cell::new(false) };
            pub static COUNT: Cell<u64> = const { Cell::new(0) };
        }
        fn note() {
            let _ = ON.try_with(|on| {
                if on.get() {
                    let _ = COUNT.try_with(|c| c.set(c.get() + 1));
                }
            });
        }
        unsafe impl GlobalAlloc for Counting {
            unsafe fn alloc(&self, l: Layout) -> *mut u8 {
                note();
                unsafe { System.alloc(l) }
            }
            unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
                note();
                unsafe { System.dealloc(p, l) }
            }
            unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
                note();
                unsafe { System.realloc(p, l, n) }
            }
        }
        #[global_allocator]
        static A: Counting = Counting;
    }

    #[test]
    fn the_loop_thread_never_allocates_or_frees() {
        let stats = Arc::new(Stats::default());
        let (mut cmd_tx, commands) = ring(16);
        let (mut in_tx, inputs) = ring(4096);
        let (samples_tx, mut samples) = ring(100_000);
        let (garbage, mut garbage_rx) = ring(4);
        let mut c = cfg(ClockMode::Wall, 400);
        c.road = RoadSource::from_parameters(|n| {
            (n == "road_source").then(|| crate::road::RoadSetting::String("topic".into()))
        })
        .unwrap();
        let io = LoopIo {
            commands,
            inputs,
            samples: samples_tx,
            garbage,
            record: None,
            publisher: std::thread::current(),
            stop: Arc::new(AtomicBool::new(false)),
            road_stale: Arc::new(AtomicBool::new(false)),
            stats: Arc::clone(&stats),
            sim: Default::default(),
        };
        let mut l = build(c, io).unwrap();
        let t0 = ros2_client::builtin_interfaces::Time::now().to_nanos();
        // Inputs and commands queued before and while it runs: road samples, a new
        // parameter set (a new discretisation), a new road (the old one goes back).
        for k in 0..2000 {
            in_tx
                .try_push(Input::Road {
                    stamp_ns: t0 + k * 200_000,
                    r_m: 0.001 * (k % 10) as f64,
                })
                .unwrap();
        }
        cmd_tx
            .try_push(Command::Params(
                Params::paper_base_case()
                    .with("sprung_mass", 300.0)
                    .unwrap(),
            ))
            .unwrap();
        // Replayed inputs (`run --replay`): held until their step, then taken in.
        let replayed_set = Params::paper_base_case()
            .with("suspension_damping", 1500.0)
            .unwrap();
        in_tx
            .try_push(Input::Replayed {
                take_at: 50,
                what: Replayed::Params(replayed_set),
            })
            .unwrap();
        in_tx
            .try_push(Input::Replayed {
                take_at: 60,
                what: Replayed::Road {
                    from_start_ns: 400_000_000,
                    r_m: 0.002,
                },
            })
            .unwrap();
        in_tx
            .try_push(Input::Replayed {
                take_at: u64::MAX,
                what: Replayed::End,
            })
            .unwrap();
        let new_road = Box::new(RoadSource::default());
        let h = std::thread::spawn(move || {
            counting::ON.with(|on| on.set(true));
            l.run();
            counting::ON.with(|on| on.set(false));
            counting::COUNT.with(|c| c.get())
        });
        std::thread::sleep(Duration::from_millis(100));
        // A switch to a semi-active damper (RK4 from the same state), while running.
        let sky = crate::model::SuspensionMode::SemiActive {
            law: crate::model::DamperLaw::Skyhook {
                sky_damping_n_s_per_m: 2500.0,
            },
            bounds: crate::model::DamperBounds {
                min_n_s_per_m: 200.0,
                max_n_s_per_m: 4000.0,
            },
        };
        cmd_tx
            .try_push(Command::Suspension(Params::paper_base_case(), sky))
            .unwrap();
        std::thread::sleep(Duration::from_millis(50));
        cmd_tx.try_push(Command::Road(new_road)).unwrap();
        let allocations = h.join().unwrap();
        assert_eq!(stats.steps.get(), 400);
        assert_eq!(stats.replay_late_inputs.get(), 0);
        assert!(stats.road_accepted.get() > 100);
        assert!(
            garbage_rx.try_pop().is_some(),
            "the replaced road came back to be freed"
        );
        assert_eq!(drain(&mut samples).len(), 400);
        assert_eq!(allocations, 0, "the loop thread allocated or freed");
    }

    /// Waits (with a deadline) for the next sample of a running loop.
    fn next_sample(c: &mut Consumer<Sample>) -> Sample {
        let until = Instant::now() + Duration::from_secs(10);
        loop {
            if let Some(s) = c.try_pop() {
                return s;
            }
            assert!(Instant::now() < until, "no sample within 10 s");
            std::thread::sleep(Duration::from_micros(200));
        }
    }

    fn command(step: u64, force_n: f64) -> Input {
        Input::Actuator(CommandIn {
            stamp_ns: 0,
            step,
            force_n,
            damping_n_s_per_m: 0.0,
        })
    }

    #[test]
    fn lock_step_closed_loop_steps_on_each_answer_repeats_while_waiting_and_never_allocates() {
        let stats = Arc::new(Stats::default());
        let (mut cmd_tx, commands) = ring(16);
        let (mut in_tx, inputs) = ring(64);
        let (samples_tx, mut samples) = ring(1000);
        let mut c = cfg(ClockMode::LockStep, 4);
        c.suspension = crate::model::ClosedLoop::Active.into();
        let mut l = build(c, test_io(commands, inputs, samples_tx, &stats)).unwrap();
        let h = std::thread::spawn(move || {
            counting::ON.with(|on| on.set(true));
            l.run();
            counting::ON.with(|on| on.set(false));
            counting::COUNT.with(|c| c.get())
        });
        // Nothing goes out before ~/state has a subscriber.
        std::thread::sleep(Duration::from_millis(50));
        assert!(samples.try_pop().is_none());
        cmd_tx.try_push(Command::StateSubscribed).unwrap();
        let s0 = next_sample(&mut samples);
        assert_eq!(
            (s0.step, s0.stamp_ns, s0.outputs.sprung_displacement_m),
            (0, 0, 0.0)
        );
        // A command for a future step is refused; the loop waits for the answer to 0 and
        // publishes state 0 again (a repeat, once a second).
        in_tx.try_push(command(3, 1.0)).unwrap();
        let again = next_sample(&mut samples);
        assert_eq!(again.step, 0);
        let mut model = Suspension::new(
            Params::paper_base_case(),
            crate::model::ClosedLoop::Active.into(),
            1e-3,
            Integrator::Exact,
        )
        .unwrap();
        let road = RoadSource::default();
        for k in 0..4u64 {
            let force_n = 100.0 * (k as f64 + 1.0);
            in_tx.try_push(command(k, force_n)).unwrap();
            let s = next_sample(&mut samples);
            let want = model.step_with(
                crate::road::span(&road, k, 1e-3),
                Actuation::Command {
                    force_n,
                    damping_n_s_per_m: 0.0,
                },
            );
            assert_eq!((s.step, s.stamp_ns), (k + 1, (k as i64 + 1) * 1_000_000));
            assert_eq!(s.outputs, want, "step {}", k + 1);
        }
        let allocations = h.join().unwrap();
        let cs = stats.commands.report();
        assert_eq!(
            (
                cs.commands_rejected_future,
                cs.command_delay_one_step,
                cs.command_stale_steps
            ),
            (1, 3, 0) // the answer to state 0 says step 0, "not known": not measured
        );
        assert_eq!(allocations, 0, "the loop thread allocated or freed");
    }

    struct Rig {
        samples: Consumer<Sample>,
        stats: Arc<Stats>,
    }

    fn rig(cfg: LoopConfig) -> (Loop, Rig) {
        let stats = Arc::new(Stats::default());
        let (_c, commands) = ring(4);
        let (_i, inputs) = ring(4);
        let (samples_tx, samples) = ring(100_000);
        let io = test_io(commands, inputs, samples_tx, &stats);
        (build(cfg, io).unwrap(), Rig { samples, stats })
    }

    fn cfg(mode: ClockMode, steps: u64) -> LoopConfig {
        LoopConfig::base_case(1_000_000, mode, Some(steps))
    }

    fn drain(c: &mut Consumer<Sample>) -> Vec<Sample> {
        std::iter::from_fn(|| c.try_pop()).collect()
    }

    #[test]
    fn fast_mode_is_the_model_bit_for_bit() {
        let (mut l, mut r) = rig(cfg(ClockMode::Fast, 2000));
        l.run();
        let got = drain(&mut r.samples);
        assert_eq!(got.len(), 2000);
        let mut model = Model::new(Params::paper_base_case(), 1e-3, Integrator::Exact).unwrap();
        let road = RoadSource::default();
        for (k, s) in got.iter().enumerate() {
            let want = model.step(crate::road::span(&road, k as u64, 1e-3));
            assert_eq!(s.step, k as u64 + 1);
            assert_eq!(s.stamp_ns, (k as i64 + 1) * 1_000_000);
            assert_eq!(s.outputs, want, "step {}", k + 1);
        }
    }

    #[test]
    fn decimation_publishes_every_nth_step() {
        let mut c = cfg(ClockMode::Fast, 100);
        c.publish_every = 10;
        let (mut l, mut r) = rig(c);
        l.run();
        let steps: Vec<u64> = drain(&mut r.samples).iter().map(|s| s.step).collect();
        assert_eq!(steps, (1..=10).map(|k| k * 10).collect::<Vec<_>>());
        assert_eq!(r.stats.steps.get(), 100);
    }

    #[test]
    fn wall_clock_catch_up_keeps_every_step_after_forced_overruns() {
        let mut c = cfg(ClockMode::Wall, 300);
        c.stall = Some((50, 4_500_000)); // 4.5 ms stall every 50 steps: >= 4 ticks missed
        let (mut l, mut r) = rig(c);
        let t = Instant::now();
        l.run();
        let wall = t.elapsed();
        let got = drain(&mut r.samples);
        assert_eq!(got.len(), 300, "no gap under catch-up");
        let t0 = got[0].stamp_ns - 1_000_000;
        assert!(got
            .iter()
            .enumerate()
            .all(|(k, s)| s.step == k as u64 + 1 && s.stamp_ns == t0 + (k as i64 + 1) * 1_000_000));
        assert!(
            r.stats.overruns.get() >= 5 && r.stats.missed_ticks.get() >= 15,
            "{} {}",
            r.stats.overruns.get(),
            r.stats.missed_ticks.get()
        );
        assert_eq!(r.stats.skipped_ticks.get(), 0);
        // simulation time stayed on the wall clock: 300 steps in about 300 ms
        assert!(wall < Duration::from_millis(300 + 150), "{wall:?}");
    }

    #[test]
    fn wall_clock_skip_drops_missed_ticks_and_counts_them() {
        let mut c = cfg(ClockMode::Wall, 300);
        c.policy = OverrunPolicy::Skip;
        c.stall = Some((50, 4_500_000));
        let (mut l, mut r) = rig(c);
        let t = Instant::now();
        l.run();
        let wall = t.elapsed();
        let got = drain(&mut r.samples);
        assert_eq!(got.len(), 300, "every step taken is still published");
        let skipped = r.stats.skipped_ticks.get();
        assert!(skipped >= 15, "{skipped}");
        assert_eq!(skipped, r.stats.missed_ticks.get());
        // simulation time fell behind the wall clock by the skipped ticks
        assert!(
            wall >= Duration::from_millis(300 + skipped - 1),
            "{wall:?} vs {skipped} skipped"
        );
    }

    #[test]
    fn switching_wall_sim_wall_keeps_the_step_count_and_follows_each_clock() {
        let stats = Arc::new(Stats::default());
        let (mut cmd_tx, commands) = ring(16);
        let (mut in_tx, inputs) = ring(64);
        let (samples_tx, mut samples) = ring(100_000);
        let io = test_io(commands, inputs, samples_tx, &stats);
        let mut l = build(cfg(ClockMode::Wall, 400), io).unwrap();
        let h = std::thread::spawn(move || l.run());
        let ms = |n| std::thread::sleep(Duration::from_millis(n));
        ms(100);
        cmd_tx.try_push(Command::Clock(ClockMode::Sim)).unwrap();
        ms(50); // no steps without /clock
        let wall = drain(&mut samples);
        let t_clock = 1_000_000_000_000i64;
        for k in 0..=10 {
            in_tx
                .try_push(Input::Clock {
                    t_ns: t_clock + k * 10_000_000,
                })
                .unwrap();
            ms(5);
        }
        ms(60);
        let sim = drain(&mut samples);
        let switched_back = ros2_client::builtin_interfaces::Time::now().to_nanos();
        cmd_tx.try_push(Command::Clock(ClockMode::Wall)).unwrap();
        h.join().unwrap();
        let wall_again = drain(&mut samples);
        let steps: Vec<u64> = wall
            .iter()
            .chain(&sim)
            .chain(&wall_again)
            .map(|s| s.step)
            .collect();
        assert_eq!(
            steps,
            (1..=400).collect::<Vec<_>>(),
            "no gap and no step back"
        );
        assert!((60..=160).contains(&wall.len()), "{}", wall.len());
        assert_eq!(sim.len(), 100, "10 ms of /clock is 10 steps");
        assert!(sim
            .iter()
            .enumerate()
            .all(|(j, s)| s.stamp_ns == t_clock + (j as i64 + 1) * 1_000_000));
        let first = wall_again[0].stamp_ns;
        assert!(
            (switched_back..switched_back + 100_000_000).contains(&first),
            "{first} vs {switched_back}"
        );
        assert!(wall_again
            .windows(2)
            .all(|w| w[1].stamp_ns - w[0].stamp_ns == 1_000_000));
    }

    #[test]
    fn lock_step_steps_once_per_road_sample() {
        let stats = Arc::new(Stats::default());
        let (_c, commands) = ring(4);
        let (mut inputs_tx, inputs) = ring(16);
        let (samples_tx, mut samples) = ring(16);
        let mut c = cfg(ClockMode::LockStep, 3);
        c.road = RoadSource::from_parameters(|n| {
            (n == "road_source").then(|| crate::road::RoadSetting::String("topic".into()))
        })
        .unwrap();
        let io = test_io(commands, inputs, samples_tx, &stats);
        for (k, r) in [0.01, 0.02, 0.015].iter().enumerate() {
            inputs_tx
                .try_push(Input::Road {
                    stamp_ns: 5_000 + k as i64,
                    r_m: *r,
                })
                .unwrap();
        }
        build(c, io).unwrap().run();
        let got = drain(&mut samples);
        assert_eq!(
            got.iter().map(|s| (s.step, s.stamp_ns)).collect::<Vec<_>>(),
            [(1, 5_000), (2, 5_001), (3, 5_002)]
        );
        let mut model = Model::new(Params::paper_base_case(), 1e-3, Integrator::Exact).unwrap();
        let want1 = model.step(RoadSpan {
            start_m: 0.01,
            mid_m: 0.01,
            end_m: 0.01,
        });
        let want2 = model.step(RoadSpan {
            start_m: 0.01,
            mid_m: 0.015,
            end_m: 0.02,
        });
        assert_eq!((got[0].outputs, got[1].outputs), (want1, want2));
    }

    /// `run --cars`: one thread steps three cars on one schedule, each from its own queues:
    /// a parameter set sent to car 2 changes car 2 only (the others are the model with the
    /// base case, bit for bit), every car takes every step, and the fleet's loop allocates and
    /// frees nothing once its room is reserved.
    #[test]
    fn one_fleet_thread_steps_every_car_with_its_own_parameters_and_never_allocates() {
        const CARS: usize = 3;
        const STEPS: u64 = 200;
        let (tx, rx) = std::sync::mpsc::channel();
        let mut outs = Vec::new();
        let mut cmds = Vec::new();
        let mut inputs_kept = Vec::new();
        let mut all_stats = Vec::new();
        let mut dones = Vec::new();
        for _ in 0..CARS {
            let stats = Arc::new(Stats::default());
            let (cmd_tx, commands) = ring(16);
            let (in_tx, inputs) = ring(16);
            let (samples_tx, samples) = ring(10_000);
            let io = test_io(commands, inputs, samples_tx, &stats);
            let l = build(cfg(ClockMode::Wall, STEPS), io).unwrap();
            let loop_done = Arc::new(AtomicBool::new(false));
            tx.send(FleetCar {
                the_loop: l,
                loop_done: Arc::clone(&loop_done),
            })
            .unwrap();
            outs.push(samples);
            cmds.push(cmd_tx);
            inputs_kept.push(in_tx);
            all_stats.push(stats);
            dones.push(loop_done);
        }
        let heavier = Params::paper_base_case()
            .with("sprung_mass", 300.0)
            .unwrap();
        cmds[1].try_push(Command::Params(heavier)).unwrap();
        drop(tx);
        let h = std::thread::spawn(move || {
            let mut fleet = Fleet::new(CARS);
            let stop = AtomicBool::new(false);
            counting::ON.with(|on| on.set(true));
            let me = std::thread::current();
            fleet.run(&rx, 1_000_000, OverrunPolicy::CatchUp, 0, &stop, &me);
            counting::ON.with(|on| on.set(false));
            drop(fleet);
            counting::COUNT.with(|c| c.get())
        });
        let allocations = h.join().unwrap();
        assert_eq!(allocations, 0, "the fleet's loop allocated or freed");
        let dt_s = 1e-3;
        let road = RoadSource::default();
        let mut stamps = Vec::new();
        for (k, samples) in outs.iter_mut().enumerate() {
            assert!(dones[k].load(Ordering::Acquire), "car {k} not marked done");
            let got = drain(samples);
            let steps: Vec<u64> = got.iter().map(|s| s.step).collect();
            assert_eq!(steps, (1..=STEPS).collect::<Vec<_>>(), "car {k}");
            // One grid: a step's state carries one stamp in every car, a period apart.
            stamps.push(got.iter().map(|s| s.stamp_ns).collect::<Vec<_>>());
            assert!(
                stamps[k].windows(2).all(|w| w[1] - w[0] == 1_000_000),
                "car {k}"
            );
            assert_eq!(all_stats[k].steps.get(), STEPS);
            let params = if k == 1 {
                heavier
            } else {
                Params::paper_base_case()
            };
            let mut m = Model::new(params, dt_s, Integrator::Exact).unwrap();
            for (i, s) in got.iter().enumerate() {
                let want = m.step(crate::road::span(&road, i as u64, dt_s));
                assert_eq!(s.outputs, want, "car {k} step {}", s.step);
            }
        }
        assert!(stamps.iter().all(|s| *s == stamps[0]));
    }
}
