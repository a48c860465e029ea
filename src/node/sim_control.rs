//! Simulation control (the `simulation_interfaces` standard) as a pure state machine: what a
//! SetSimulationState, ResetSimulation, StepSimulation or SimulateSteps request does to the
//! simulation's state (STOPPED, PLAYING, PAUSED, QUITTING) and which orders it gives the loop,
//! or which result code and message refuse it. No I/O and no clock: the node's service glue
//! asks it, sends the orders down the loop's command queue and answers with what it says.
//!
//! The rules (docs/ros2.md, "Simulation control"), after Gazebo's ros_gz_sim where the
//! standard leaves a choice:
//! - PLAYING steps in the clock mode; PAUSED takes no steps; STOPPED is PAUSED after a reset
//!   of every scope this node can reset; a step taken while STOPPED makes it PAUSED.
//! - Steps are taken only while paused (or stopped), one stepping request at a time.
//! - A reset is refused while steps are being taken; SCOPE_TIME only where the node owns time.

use super::sim_msgs::{feature, result, scope, state, SimResult, SimulatorFeatures};

/// The most steps one StepSimulation or SimulateSteps request may ask for: 2^32 (about 50
/// days of simulated time at 1 kHz), so the step count can never overflow.
pub const MAX_STEPS_PER_REQUEST: u64 = 1 << 32;

/// The simulation's state (a `SimulationState` value).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunState {
    /// Paused after a reset.
    Stopped,
    /// Stepping in the clock mode.
    Playing,
    /// Holding state and time.
    Paused,
    /// Ending the node.
    Quitting,
}

impl RunState {
    /// The `SimulationState` value.
    pub fn code(self) -> u8 {
        match self {
            RunState::Stopped => state::STOPPED,
            RunState::Playing => state::PLAYING,
            RunState::Paused => state::PAUSED,
            RunState::Quitting => state::QUITTING,
        }
    }

    /// The standard's name of the state.
    pub fn name(self) -> &'static str {
        match self {
            RunState::Stopped => "STOPPED",
            RunState::Playing => "PLAYING",
            RunState::Paused => "PAUSED",
            RunState::Quitting => "QUITTING",
        }
    }
}

impl Order {
    /// What it does, for /diagnostics and the recording.
    pub fn describe(self) -> String {
        match self {
            Order::Pause => "paused".into(),
            Order::Play => "playing".into(),
            Order::Step(n) => format!("{n} steps asked"),
            Order::CancelSteps => "steps cancelled".into(),
            Order::Reset { state, time } => match (state, time) {
                (true, true) => "reset: state and time".into(),
                (true, false) => "reset: state".into(),
                (false, true) => "reset: time".into(),
                (false, false) => "reset: nothing".into(),
            },
            Order::Quit => "quitting".into(),
        }
    }
}

/// What the loop is told to do.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Order {
    /// Stop stepping (state and time held).
    Pause,
    /// Step in the clock mode again.
    Play,
    /// Take this many steps, then hold again (while paused).
    Step(u64),
    /// Drop the steps not yet taken.
    CancelSteps,
    /// Reset: the car at rest and the built-in road at its t = 0 (`state`), the simulation
    /// time at 0 (`time`).
    Reset {
        /// SCOPE_STATE.
        state: bool,
        /// SCOPE_TIME.
        time: bool,
    },
    /// End the node cleanly.
    Quit,
}

/// Which request is stepping.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stepper {
    /// A StepSimulation call.
    Service,
    /// A SimulateSteps goal.
    Action,
}

impl Stepper {
    fn name(self) -> &'static str {
        match self {
            Stepper::Service => "a StepSimulation call",
            Stepper::Action => "a SimulateSteps goal",
        }
    }
}

/// The state machine.
#[derive(Debug, Clone)]
pub struct SimControl {
    state: RunState,
    /// Whether the node owns simulation time (`fast`, `lock-step`), so SCOPE_TIME can reset it.
    owns_time: bool,
    /// The clock mode's name, for messages.
    clock: &'static str,
    stepping: Option<(Stepper, u64)>,
}

impl SimControl {
    /// Starting PLAYING, or PAUSED (`--paused`: a harness sets the node up before the first
    /// step); `owns_time` for the `fast` and `lock-step` clocks, named `clock`.
    pub fn new(start_paused: bool, owns_time: bool, clock: &'static str) -> Self {
        Self {
            state: if start_paused {
                RunState::Paused
            } else {
                RunState::Playing
            },
            owns_time,
            clock,
            stepping: None,
        }
    }

    /// The state now.
    pub fn state(&self) -> RunState {
        self.state
    }

    /// The stepping request in progress and its step count, if any.
    pub fn stepping(&self) -> Option<(Stepper, u64)> {
        self.stepping
    }

    /// Exactly what works: every reset but SCOPE_SPAWNED (SCOPE_TIME where the node owns time),
    /// getting and setting the state, pausing, single and multiple steps, the action.
    pub fn features(&self) -> SimulatorFeatures {
        let mut features = vec![feature::SIMULATION_RESET];
        if self.owns_time {
            features.push(feature::SIMULATION_RESET_TIME);
        }
        features.extend([
            feature::SIMULATION_RESET_STATE,
            feature::SIMULATION_STATE_GETTING,
            feature::SIMULATION_STATE_SETTING,
            feature::SIMULATION_STATE_PAUSE,
            feature::STEP_SIMULATION_SINGLE,
            feature::STEP_SIMULATION_MULTIPLE,
            feature::STEP_SIMULATION_ACTION,
        ]);
        SimulatorFeatures {
            features,
            spawn_formats: Vec::new(),
            custom_info: format!(
                "quarter-car: one quarter-car model, nothing to spawn; clock {}; see docs/ros2.md",
                self.clock
            ),
        }
    }

    fn quitting(&self) -> Option<SimResult> {
        (self.state == RunState::Quitting)
            .then(|| SimResult::failed(result::INCORRECT_STATE, "the node is quitting"))
    }

    /// SetSimulationState to `target`.
    pub fn set_state(&mut self, target: u8) -> Result<Vec<Order>, SimResult> {
        if let Some(r) = self.quitting() {
            return Err(r);
        }
        let to = match target {
            state::STOPPED => RunState::Stopped,
            state::PLAYING => RunState::Playing,
            state::PAUSED => RunState::Paused,
            state::QUITTING => RunState::Quitting,
            state::NO_WORLD | state::LOADING_WORLD => {
                return Err(SimResult::failed(
                    result::FEATURE_UNSUPPORTED,
                    format!(
                        "state {target} ({}) cannot be set: the node has one built-in world, \
                         always loaded",
                        if target == state::NO_WORLD {
                            "STATE_NO_WORLD"
                        } else {
                            "STATE_LOADING_WORLD"
                        }
                    ),
                ))
            }
            other => {
                return Err(SimResult::failed(
                    result::OPERATION_FAILED,
                    format!("state {other} is not a SimulationState (0-5)"),
                ))
            }
        };
        if to == self.state {
            return Err(SimResult::failed(
                result::ALREADY_IN_TARGET_STATE,
                format!("the simulation is {} already", to.name()),
            ));
        }
        if let (Some((who, n)), false) = (self.stepping, to == RunState::Quitting) {
            return Err(SimResult::failed(
                result::STATE_TRANSITION_ERROR,
                format!(
                    "{} of {n} steps is in progress: wait for it (or cancel the goal) first",
                    who.name()
                ),
            ));
        }
        let orders =
            match (self.state, to) {
                (RunState::Stopped, RunState::Paused) => return Err(SimResult::failed(
                    result::INCORRECT_TRANSITION,
                    "pausing a STOPPED simulation is not a transition of the standard: play it, \
                     or step it (which leaves it PAUSED)",
                )),
                (_, RunState::Playing) => vec![Order::Play],
                (_, RunState::Paused) => vec![Order::Pause],
                (from, RunState::Stopped) => {
                    let reset = Order::Reset {
                        state: true,
                        time: self.owns_time,
                    };
                    if from == RunState::Playing {
                        vec![Order::Pause, reset]
                    } else {
                        vec![reset]
                    }
                }
                (_, RunState::Quitting) => {
                    let mut v = Vec::new();
                    if self.stepping.take().is_some() {
                        v.push(Order::CancelSteps);
                    }
                    v.push(Order::Quit);
                    v
                }
            };
        self.state = to;
        Ok(orders)
    }

    /// ResetSimulation in `scope_bits`; the orders (a `Reset`) or why not.
    pub fn reset(&mut self, scope_bits: u8) -> Result<Vec<Order>, SimResult> {
        if let Some(r) = self.quitting() {
            return Err(r);
        }
        let known = scope::TIME | scope::STATE | scope::SPAWNED;
        let (time, st) = match scope_bits {
            // The simulator's choice, and everything: all this node can reset.
            scope::DEFAULT | scope::ALL => (self.owns_time, true),
            bits if bits & !known != 0 => {
                return Err(SimResult::failed(
                    result::OPERATION_FAILED,
                    format!(
                        "scope {bits:#04x} has unknown bits {:#04x}: the scopes are TIME (1), \
                         STATE (2), SPAWNED (4), or DEFAULT (0) / ALL (255)",
                        bits & !known
                    ),
                ))
            }
            bits => {
                if bits & scope::SPAWNED != 0 {
                    return Err(SimResult::failed(
                        result::FEATURE_UNSUPPORTED,
                        "SCOPE_SPAWNED: nothing can be spawned in this simulator",
                    ));
                }
                if bits & scope::TIME != 0 && !self.owns_time {
                    return Err(SimResult::failed(
                        result::FEATURE_UNSUPPORTED,
                        format!(
                            "SCOPE_TIME: with clock {} the node does not own time (it follows \
                             {}); time can be reset with clock fast or lock-step",
                            self.clock,
                            if self.clock == "sim" {
                                "/clock"
                            } else {
                                "the wall clock"
                            }
                        ),
                    ));
                }
                (bits & scope::TIME != 0, bits & scope::STATE != 0)
            }
        };
        if let Some((who, n)) = self.stepping {
            return Err(SimResult::failed(
                result::INCORRECT_STATE,
                format!(
                    "{} of {n} steps is in progress: a reset now would split it; wait for it (or \
                     cancel the goal) first",
                    who.name()
                ),
            ));
        }
        Ok(vec![Order::Reset { state: st, time }])
    }

    /// A StepSimulation call or SimulateSteps goal of `steps`: the order, or why not.
    pub fn begin_steps(&mut self, who: Stepper, steps: u64) -> Result<Order, SimResult> {
        if let Some(r) = self.quitting() {
            return Err(r);
        }
        if self.state == RunState::Playing {
            return Err(SimResult::failed(
                result::OPERATION_FAILED,
                "the simulation is PLAYING: steps are taken only while it is paused \
                 (SetSimulationState STATE_PAUSED first)",
            ));
        }
        if steps == 0 {
            return Err(SimResult::failed(
                result::OPERATION_FAILED,
                "steps is 0: ask for at least one step",
            ));
        }
        if steps > MAX_STEPS_PER_REQUEST {
            return Err(SimResult::failed(
                result::OPERATION_FAILED,
                format!(
                    "steps {steps} is more than one request may take ({MAX_STEPS_PER_REQUEST})"
                ),
            ));
        }
        if let Some((other, n)) = self.stepping {
            return Err(SimResult::failed(
                result::INCORRECT_STATE,
                format!(
                    "{} of {n} steps is in progress: one stepping request at a time",
                    other.name()
                ),
            ));
        }
        self.stepping = Some((who, steps));
        // Stepped out of STOPPED, the simulation is no longer the reset one.
        self.state = RunState::Paused;
        Ok(Order::Step(steps))
    }

    /// The stepping request has ended (all steps taken, or cancelled).
    pub fn end_steps(&mut self) {
        self.stepping = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn code(r: Result<impl std::fmt::Debug, SimResult>) -> u8 {
        r.expect_err("refused").result
    }

    #[test]
    fn pause_play_stop_and_their_refusals() {
        let mut c = SimControl::new(false, true, "fast");
        assert_eq!(c.state().code(), state::PLAYING);
        assert_eq!(c.set_state(state::PAUSED), Ok(vec![Order::Pause]));
        assert_eq!(
            code(c.set_state(state::PAUSED)),
            result::ALREADY_IN_TARGET_STATE
        );
        assert_eq!(
            c.set_state(state::STOPPED),
            Ok(vec![Order::Reset {
                state: true,
                time: true
            }])
        );
        assert_eq!(
            code(c.set_state(state::PAUSED)),
            result::INCORRECT_TRANSITION
        );
        assert_eq!(c.state(), RunState::Stopped);
        assert_eq!(
            code(c.set_state(state::NO_WORLD)),
            result::FEATURE_UNSUPPORTED
        );
        assert_eq!(
            code(c.set_state(state::LOADING_WORLD)),
            result::FEATURE_UNSUPPORTED
        );
        assert_eq!(code(c.set_state(9)), result::OPERATION_FAILED);
        assert_eq!(c.state(), RunState::Stopped);
        assert_eq!(c.set_state(state::PLAYING), Ok(vec![Order::Play]));
        // Stopping while playing pauses first; wall time is not reset.
        let mut w = SimControl::new(false, false, "wall");
        assert_eq!(
            w.set_state(state::STOPPED),
            Ok(vec![
                Order::Pause,
                Order::Reset {
                    state: true,
                    time: false
                }
            ])
        );
    }

    #[test]
    fn steps_only_while_paused_one_request_at_a_time() {
        let mut c = SimControl::new(false, true, "fast");
        assert_eq!(
            code(c.begin_steps(Stepper::Service, 1)),
            result::OPERATION_FAILED
        );
        c.set_state(state::PAUSED).unwrap();
        assert_eq!(
            code(c.begin_steps(Stepper::Service, 0)),
            result::OPERATION_FAILED
        );
        assert_eq!(
            code(c.begin_steps(Stepper::Service, u64::MAX)),
            result::OPERATION_FAILED
        );
        assert_eq!(c.stepping(), None);
        assert_eq!(c.begin_steps(Stepper::Action, 10), Ok(Order::Step(10)));
        assert_eq!(
            code(c.begin_steps(Stepper::Service, 1)),
            result::INCORRECT_STATE
        );
        assert_eq!(code(c.reset(scope::STATE)), result::INCORRECT_STATE);
        assert_eq!(
            code(c.set_state(state::PLAYING)),
            result::STATE_TRANSITION_ERROR
        );
        assert_eq!(c.stepping(), Some((Stepper::Action, 10)));
        c.end_steps();
        assert_eq!(
            c.begin_steps(Stepper::Service, MAX_STEPS_PER_REQUEST),
            Ok(Order::Step(MAX_STEPS_PER_REQUEST))
        );
    }

    #[test]
    fn a_step_out_of_stopped_leaves_it_paused() {
        let mut c = SimControl::new(true, true, "fast");
        c.set_state(state::STOPPED).unwrap();
        c.begin_steps(Stepper::Service, 1).unwrap();
        c.end_steps();
        assert_eq!(c.state(), RunState::Paused);
    }

    #[test]
    fn reset_scopes() {
        let mut fast = SimControl::new(true, true, "fast");
        let reset = |state, time| Ok(vec![Order::Reset { state, time }]);
        assert_eq!(fast.reset(scope::DEFAULT), reset(true, true));
        assert_eq!(fast.reset(scope::ALL), reset(true, true));
        assert_eq!(fast.reset(scope::TIME), reset(false, true));
        assert_eq!(fast.reset(scope::STATE), reset(true, false));
        assert_eq!(fast.reset(scope::STATE | scope::TIME), reset(true, true));
        assert_eq!(
            code(fast.reset(scope::SPAWNED)),
            result::FEATURE_UNSUPPORTED
        );
        assert_eq!(code(fast.reset(8)), result::OPERATION_FAILED);
        assert_eq!(
            code(fast.reset(scope::STATE | 0x40)),
            result::OPERATION_FAILED
        );
        let mut wall = SimControl::new(false, false, "wall");
        assert_eq!(wall.reset(scope::DEFAULT), reset(true, false));
        assert_eq!(wall.reset(scope::STATE), reset(true, false));
        let why = wall.reset(scope::TIME | scope::STATE).unwrap_err();
        assert_eq!(why.result, result::FEATURE_UNSUPPORTED);
        assert!(
            why.error_message.contains("wall clock"),
            "{}",
            why.error_message
        );
        // A reset while playing leaves it playing.
        assert_eq!(wall.state(), RunState::Playing);
    }

    #[test]
    fn quitting_cancels_steps_and_refuses_the_rest() {
        let mut c = SimControl::new(true, true, "fast");
        c.begin_steps(Stepper::Action, 5).unwrap();
        assert_eq!(
            c.set_state(state::QUITTING),
            Ok(vec![Order::CancelSteps, Order::Quit])
        );
        assert_eq!(code(c.set_state(state::PLAYING)), result::INCORRECT_STATE);
        assert_eq!(code(c.reset(scope::STATE)), result::INCORRECT_STATE);
        assert_eq!(
            code(c.begin_steps(Stepper::Service, 1)),
            result::INCORRECT_STATE
        );
    }

    #[test]
    fn features_list_time_reset_only_where_time_is_owned() {
        let f = SimControl::new(false, true, "fast").features().features;
        assert!(f.contains(&feature::SIMULATION_RESET_TIME));
        assert!(!f.contains(&feature::SIMULATION_RESET_SPAWNED));
        let w = SimControl::new(false, false, "wall").features().features;
        assert!(!w.contains(&feature::SIMULATION_RESET_TIME));
        assert!(w.contains(&feature::STEP_SIMULATION_ACTION));
    }
}
