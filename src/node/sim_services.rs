//! Simulation control served the ROS 2 way: the `simulation_interfaces` services
//! (`~/get_simulator_features`, `~/get_simulation_state`, `~/set_simulation_state`,
//! `~/reset_simulation`, `~/step_simulation`) in both service mappings, and the
//! `~/simulate_steps` action (SimulateSteps) in rmw_fastrtps's mapping. The decisions are
//! [`super::sim_control::SimControl`]'s; this module turns them into loop commands and answers
//! when the loop has done what was asked:
//! - a pause, play or reset is answered once the loop has applied it (after a pause, no new
//!   state follows the reply);
//! - StepSimulation and SimulateSteps are answered once the last of their steps is published
//!   (the loop acknowledges the order and says at which step the request ends, [`SimSync`]);
//! - a cancelled goal stops at the next step and its result says how many were taken.
//!
//! Every reply is held back until the client's reply reader is matched ([`Held`]), as the
//! parameter services do. All of it runs on the ROS thread; the loop only reads its queue.

mod action;

use std::collections::VecDeque;
use std::sync::atomic::Ordering;
use std::thread::Thread;
use std::time::Instant;

use ros2_client::action::{
    ActionServer, ActionServerQosPolicies, CancelGoalResponse, GetResultResponse, GoalInfo,
    GoalStatusEnum, SendGoalResponse,
};
use ros2_client::builtin_interfaces::Time;
use ros2_client::dds::{Node, ServiceMapping};
use ros2_client::qos::{Durability, History};
use ros2_client::request_id::RmwRequestId;
use ros2_client::{ActionTypeName, Name};

use super::error::EndpointError;
use super::ring::Producer;
use super::rt::{Command, SimSync};
use super::services::{service_qos, Held, One, Readers};
use super::sim_control::{Order, RunState, SimControl, Stepper};
use super::sim_msgs::{
    result, EmptyRequest, GetSimulationStateResponse, GetSimulatorFeaturesResponse,
    ResetSimulationRequest, ResultResponse, SetSimulationStateRequest, SimResult,
    SimulateStepsFeedback, SimulateStepsGoal, SimulationState, StepSimulationRequest, PACKAGE,
};
use super::stats::Stats;
use crate::msgs::{DiagnosticArray, DiagnosticStatus, Header, KeyValue};

/// What the services need of the rest of the node, lent for one round.
pub struct LoopLink<'a> {
    /// The loop's command queue.
    pub commands: &'a mut Producer<Command>,
    /// The loop thread, woken after a command (it sleeps while paused).
    pub loop_thread: Option<&'a Thread>,
    /// The loop's acknowledgements.
    pub sync: &'a SimSync,
    /// The step and publish counts.
    pub stats: &'a Stats,
    /// Every n-th step is published.
    pub publish_every: u64,
}

impl LoopLink<'_> {
    fn applied(&self) -> u64 {
        self.sync.applied.load(Ordering::Acquire)
    }

    /// Whether every state up to step `upto` that is published has been.
    fn published_through(&self, upto: u64) -> bool {
        let last = upto - upto % self.publish_every.max(1);
        self.stats.last_published_step.get() >= last
    }
}

/// The five servers of one mapping.
struct Servers {
    features: One<EmptyRequest, GetSimulatorFeaturesResponse>,
    get_state: One<EmptyRequest, GetSimulationStateResponse>,
    set_state: One<SetSimulationStateRequest, ResultResponse>,
    reset: One<ResetSimulationRequest, ResultResponse>,
    step: One<StepSimulationRequest, ResultResponse>,
}

impl Servers {
    fn new(
        node: &mut Node,
        resolve: &dyn Fn(&'static str) -> Result<String, EndpointError>,
        mapping: ServiceMapping,
    ) -> Result<Self, EndpointError> {
        macro_rules! one {
            ($name:literal, $ty:literal) => {
                One::new(node, mapping, &resolve($name)?, PACKAGE, $ty)?
            };
        }
        Ok(Self {
            features: one!("get_simulator_features", "GetSimulatorFeatures"),
            get_state: one!("get_simulation_state", "GetSimulationState"),
            set_state: one!("set_simulation_state", "SetSimulationState"),
            reset: one!("reset_simulation", "ResetSimulation"),
            step: one!("step_simulation", "StepSimulation"),
        })
    }

    fn pending(&self) -> usize {
        self.features.pending()
            + self.get_state.pending()
            + self.set_state.pending()
            + self.reset.pending()
            + self.step.pending()
    }
}

/// Which server a deferred reply goes out on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Via {
    SetState,
    Reset,
}

/// A reply sent once the loop has applied order `seq` and published what it had stepped.
struct AfterAck {
    seq: u64,
    mapping: usize,
    via: Via,
    id: RmwRequestId,
    resp: ResultResponse,
    /// Also wait until every state stepped so far is published (the simulation holds after
    /// the order, so no state follows the reply; while playing the steps never catch up).
    wait_published: bool,
    /// What it did, for [`SimServices::take_events`].
    what: String,
    /// Whether an order went to the loop (QUITTING alone does not).
    to_loop: bool,
}

/// Who waits for a stepping request.
enum Waiter {
    /// A StepSimulation call.
    Call { mapping: usize, id: RmwRequestId },
    /// A SimulateSteps goal.
    Goal { info: GoalInfo },
}

/// The stepping request in progress.
struct Run {
    waiter: Waiter,
    steps: u64,
    /// The order (Step, later CancelSteps) whose acknowledgement fixes the end.
    seq: u64,
    /// The step count before the first step (known once the Step is acknowledged).
    start: Option<u64>,
    cancelled: bool,
    last_feedback: u64,
}

type StepsResult = GetResultResponse<ResultResponse>;

/// The SimulateSteps action server and its goals.
struct Action {
    server: ActionServer<SimulateStepsGoal, ResultResponse, SimulateStepsFeedback>,
    goal_replies: Held<SendGoalResponse>,
    cancel_replies: Held<CancelGoalResponse>,
    result_replies: Held<StepsResult>,
    /// Result requests of the running goal, answered when it ends.
    waiting: Vec<RmwRequestId>,
    /// Goals that ended, newest last (kept for late result requests and the status topic).
    ended: VecDeque<(GoalInfo, GoalStatusEnum, ResultResponse)>,
}

/// The simulation-control services and action.
pub struct SimServices {
    control: SimControl,
    /// rmw_fastrtps's mapping, then rmw_cyclonedds's.
    servers: [Servers; 2],
    action: Action,
    run: Option<Run>,
    after_ack: Vec<AfterAck>,
    /// Orders sent to the loop so far.
    sent: u64,
    /// When QUITTING was accepted.
    quitting_since: Option<Instant>,
    /// What happened since [`SimServices::take_events`] was last called, each with the step
    /// count then.
    events: Vec<(String, u64)>,
    /// Steps taken on request, and resets, since the start (for /diagnostics).
    steps_requested: u64,
    resets: u64,
}

/// Mapping indices.
const FASTRTPS: usize = 0;
const CYCLONE: usize = 1;

/// Whether a request id's writer is a Cyclone DDS participant (vendor id 01.10 at the start of
/// its GUID prefix): rmw_cyclonedds's requests also reach the rmw_fastrtps-mapping server,
/// where a short request (a step count) parses as a valid one of ours.
fn from_cyclone(id: &RmwRequestId) -> bool {
    id.writer_gid.to_bytes16()[..2] == [0x01, 0x10]
}

impl SimServices {
    /// Creates the servers in both mappings and the action; `resolve` gives a service's full
    /// name from its private name (`step_simulation` -> `/quarter_car/step_simulation`).
    pub fn new(
        node: &mut Node,
        resolve: &dyn Fn(&'static str) -> Result<String, EndpointError>,
        control: SimControl,
    ) -> Result<Self, EndpointError> {
        let servers = [
            Servers::new(node, resolve, ServiceMapping::Enhanced)?,
            Servers::new(node, resolve, ServiceMapping::Cyclone)?,
        ];
        let full = resolve("simulate_steps")?;
        let name = Name::parse(&full).map_err(|error| EndpointError::ActionName {
            name: full.clone(),
            error,
        })?;
        let qos = service_qos();
        // rcl_action's defaults: the status topic is transient local, depth 1.
        let status_qos = qos
            .clone()
            .durability(Durability::TransientLocal)
            .history(History::KeepLast { depth: 1 });
        let server = node
            .create_action_server(
                ServiceMapping::Enhanced,
                &name,
                &ActionTypeName::new(PACKAGE, "SimulateSteps"),
                ActionServerQosPolicies {
                    goal_service: qos.clone(),
                    result_service: qos.clone(),
                    cancel_service: qos.clone(),
                    feedback_publisher: qos,
                    status_publisher: status_qos,
                },
            )
            .map_err(|error| EndpointError::Action {
                name: full.clone(),
                error,
            })?;
        let base = format!("{full}/_action/");
        Ok(Self {
            control,
            servers,
            action: Action {
                server,
                goal_replies: Held::new(ServiceMapping::Enhanced, &format!("{base}send_goal")),
                cancel_replies: Held::new(ServiceMapping::Enhanced, &format!("{base}cancel_goal")),
                result_replies: Held::new(ServiceMapping::Enhanced, &format!("{base}get_result")),
                waiting: Vec::new(),
                ended: VecDeque::new(),
            },
            run: None,
            after_ack: Vec::new(),
            sent: 0,
            quitting_since: None,
            events: Vec::new(),
            steps_requested: 0,
            resets: 0,
        })
    }

    /// Registers the servers' readers with `registry` under consecutive tokens from `first`.
    pub fn register(
        &mut self,
        registry: &rustdds::mio1::Registry,
        first: usize,
    ) -> std::io::Result<usize> {
        use rustdds::mio1::{Interest, Token};
        let mut t = first;
        let mut reg = |s: &mut dyn rustdds::mio1::event::Source| {
            let r = registry.register(s, Token(t), Interest::READABLE);
            t += 1;
            r
        };
        for s in &mut self.servers {
            reg(s.features.server_mut())?;
            reg(s.get_state.server_mut())?;
            reg(s.set_state.server_mut())?;
            reg(s.reset.server_mut())?;
            reg(s.step.server_mut())?;
        }
        reg(self.action.server.goal_server())?;
        reg(self.action.server.cancel_server())?;
        reg(self.action.server.result_server())?;
        Ok(t)
    }

    /// What simulation control did since the last call (each with the step count when the loop
    /// applied it: every state up to that step came before), as /diagnostics events, which
    /// the recording keeps too.
    pub fn take_events(&mut self, fqn: &str) -> Vec<DiagnosticArray> {
        let events = std::mem::take(&mut self.events);
        for (what, _) in &events {
            if what.contains("reset") {
                self.resets += 1;
            }
        }
        events
            .into_iter()
            .map(|(what, step)| DiagnosticArray {
                header: Header {
                    stamp: Time::now(),
                    frame_id: String::new(),
                },
                status: vec![DiagnosticStatus {
                    level: DiagnosticStatus::OK,
                    name: format!("{fqn}: simulation control"),
                    message: what,
                    hardware_id: fqn.to_string(),
                    values: vec![
                        KeyValue {
                            key: "simulation_state".into(),
                            value: self.control.state().name().into(),
                        },
                        KeyValue {
                            key: "step".into(),
                            value: step.to_string(),
                        },
                    ],
                }],
            })
            .collect()
    }

    /// Adds the simulation state, the steps taken on request and the resets to the loop's
    /// periodic /diagnostics status; its message says when the simulation is not playing.
    pub fn add_diagnostics(&self, msg: &mut DiagnosticArray) {
        let Some(s) = msg.status.first_mut() else {
            return;
        };
        let state = self.control.state();
        if state != RunState::Playing && s.level == DiagnosticStatus::OK {
            s.message = format!("simulation {}", state.name());
        }
        for (key, value) in [
            ("simulation_state", state.name().to_string()),
            (
                "simulation_steps_requested",
                self.steps_requested.to_string(),
            ),
            ("simulation_resets", self.resets.to_string()),
        ] {
            s.values.push(KeyValue {
                key: key.into(),
                value,
            });
        }
    }

    /// When QUITTING was accepted (the node ends once its replies are out).
    pub fn quitting_since(&self) -> Option<Instant> {
        self.quitting_since
    }

    /// Whether [`SimServices::serve`] has work with no new request: [`SimServices::busy`], or
    /// result requests waiting for their goal.
    pub fn has_work(&self) -> bool {
        self.busy() || !self.action.waiting.is_empty()
    }

    /// Replies held back or waiting for the loop (the ROS thread polls faster meanwhile).
    pub fn busy(&self) -> bool {
        self.run.is_some()
            || !self.after_ack.is_empty()
            || self.servers.iter().map(Servers::pending).sum::<usize>() > 0
            || self.action.goal_replies.pending()
                + self.action.cancel_replies.pending()
                + self.action.result_replies.pending()
                > 0
    }

    /// Sends `orders` to the loop (room was checked); the sequence number of the last.
    fn send(&mut self, link: &mut LoopLink<'_>, orders: &[Order]) -> u64 {
        for &o in orders {
            if o == Order::Quit {
                self.quitting_since = Some(Instant::now());
                continue;
            }
            // Room was checked before the state machine was asked.
            let _ = link.commands.try_push(Command::Sim(o));
            self.sent += 1;
        }
        if let Some(t) = link.loop_thread {
            t.unpark();
        }
        self.sent
    }

    fn room(link: &LoopLink<'_>) -> Result<(), SimResult> {
        if link.commands.capacity() - link.commands.len() >= 2 {
            Ok(())
        } else {
            Err(SimResult::failed(
                result::OPERATION_FAILED,
                "the loop's command queue is full: try again",
            ))
        }
    }

    /// One round: progress of the stepping request, deferred replies, new requests, held-back
    /// replies.
    pub fn serve(
        &mut self,
        link: &mut LoopLink<'_>,
        readers: &mut Readers<'_>,
        on_error: &mut dyn FnMut(String),
    ) {
        self.progress(link);
        self.answer_acked(link);
        // rmw_cyclonedds's mapping first: its requests are skipped on the other.
        for m in [CYCLONE, FASTRTPS] {
            self.take_requests(m, link);
        }
        self.take_goals(link);
        for s in &mut self.servers {
            s.features.flush(readers, on_error, "GetSimulatorFeatures");
            s.get_state.flush(readers, on_error, "GetSimulationState");
            s.set_state.flush(readers, on_error, "SetSimulationState");
            s.reset.flush(readers, on_error, "ResetSimulation");
            s.step.flush(readers, on_error, "StepSimulation");
        }
        let a = &mut self.action;
        a.goal_replies.flush(
            a.server.goal_server(),
            readers,
            on_error,
            "SimulateSteps goal",
        );
        a.cancel_replies.flush(
            a.server.cancel_server(),
            readers,
            on_error,
            "SimulateSteps cancel",
        );
        a.result_replies.flush(
            a.server.result_server(),
            readers,
            on_error,
            "SimulateSteps result",
        );
    }

    fn take_requests(&mut self, m: usize, link: &mut LoopLink<'_>) {
        let skip = |id: &RmwRequestId| m == FASTRTPS && from_cyclone(id);
        while let Some((id, _)) = self.servers[m].features.receive() {
            if !skip(&id) {
                let features = self.control.features();
                self.servers[m]
                    .features
                    .reply(id, GetSimulatorFeaturesResponse { features });
            }
        }
        while let Some((id, _)) = self.servers[m].get_state.receive() {
            if !skip(&id) {
                let resp = GetSimulationStateResponse {
                    state: SimulationState {
                        state: self.control.state().code(),
                    },
                    result: SimResult::ok(),
                };
                self.servers[m].get_state.reply(id, resp);
            }
        }
        while let Some((id, req)) = self.servers[m].set_state.receive() {
            if skip(&id) {
                continue;
            }
            let decided = Self::room(link).and_then(|()| self.control.set_state(req.state.state));
            self.decided(m, Via::SetState, id, decided, link);
        }
        while let Some((id, req)) = self.servers[m].reset.receive() {
            if skip(&id) {
                continue;
            }
            let decided = Self::room(link).and_then(|()| self.control.reset(req.scope));
            self.decided(m, Via::Reset, id, decided, link);
        }
        while let Some((id, req)) = self.servers[m].step.receive() {
            if skip(&id) {
                continue;
            }
            let begun = Self::room(link)
                .and_then(|()| self.control.begin_steps(Stepper::Service, req.steps));
            match begun {
                Ok(order) => {
                    let seq = self.send(link, &[order]);
                    self.run = Some(Run {
                        waiter: Waiter::Call { mapping: m, id },
                        steps: req.steps,
                        seq,
                        start: None,
                        cancelled: false,
                        last_feedback: 0,
                    });
                }
                Err(why) => self.servers[m]
                    .step
                    .reply(id, ResultResponse { result: why }),
            }
        }
    }

    /// Answers a set-state or reset request: refused at once, accepted once applied.
    fn decided(
        &mut self,
        mapping: usize,
        via: Via,
        id: RmwRequestId,
        decided: Result<Vec<Order>, SimResult>,
        link: &mut LoopLink<'_>,
    ) {
        let resp = |result| ResultResponse { result };
        match decided {
            Ok(orders) => {
                let seq = self.send(link, &orders);
                let wait_published = self.control.state() != RunState::Playing;
                let what = orders
                    .iter()
                    .map(|o| o.describe())
                    .collect::<Vec<_>>()
                    .join(", ");
                self.after_ack.push(AfterAck {
                    seq,
                    mapping,
                    via,
                    id,
                    resp: resp(SimResult::ok()),
                    wait_published,
                    what,
                    to_loop: orders.iter().any(|&o| o != Order::Quit),
                });
            }
            Err(why) => {
                let s = &mut self.servers[mapping];
                match via {
                    Via::SetState => s.set_state.reply(id, resp(why)),
                    Via::Reset => s.reset.reply(id, resp(why)),
                }
            }
        }
    }

    fn answer_acked(&mut self, link: &LoopLink<'_>) {
        let applied = link.applied();
        // Held: nothing the loop stepped before the order is still unpublished.
        let caught_up = link.published_through(link.stats.steps.get());
        let mut i = 0;
        while i < self.after_ack.len() {
            let a = &self.after_ack[i];
            if a.seq <= applied && (caught_up || !a.wait_published) {
                let a = self.after_ack.swap_remove(i);
                let at = if a.to_loop {
                    link.sync.applied_at_step.load(Ordering::Relaxed)
                } else {
                    link.stats.steps.get()
                };
                self.events.push((a.what, at));
                let s = &mut self.servers[a.mapping];
                match a.via {
                    Via::SetState => s.set_state.reply(a.id, a.resp),
                    Via::Reset => s.reset.reply(a.id, a.resp),
                }
            } else {
                i += 1;
            }
        }
    }

    /// The stepping request: its start once acknowledged, feedback, its end once the last step
    /// is published.
    fn progress(&mut self, link: &mut LoopLink<'_>) {
        let Some(run) = self.run.as_mut() else {
            return;
        };
        if link.applied() < run.seq {
            return;
        }
        let target = link.sync.step_target.load(Ordering::Relaxed);
        let start = *run
            .start
            .get_or_insert(link.sync.step_start.load(Ordering::Relaxed));
        let taken = link.stats.steps.get().min(target);
        let completed = taken.saturating_sub(start);
        let done = taken >= target && link.published_through(target);
        if let Waiter::Goal { info } = &run.waiter {
            // Steps count as completed once published: what the harness can see.
            let seen = if done {
                completed
            } else {
                link.stats
                    .last_published_step
                    .get()
                    .min(taken)
                    .saturating_sub(start)
            };
            if seen != run.last_feedback {
                run.last_feedback = seen;
                let _ = self.action.server.send_feedback(
                    info.goal_id,
                    SimulateStepsFeedback {
                        completed_steps: seen,
                        remaining_steps: run.steps.saturating_sub(seen),
                    },
                );
            }
        }
        if !done {
            return;
        }
        let Some(run) = self.run.take() else {
            return;
        };
        self.control.end_steps();
        self.steps_requested += completed;
        let who = match run.waiter {
            Waiter::Call { .. } => "StepSimulation",
            Waiter::Goal { .. } => "SimulateSteps",
        };
        self.events.push((
            format!(
                "{who}: {completed} of {} steps taken{}, steps {} to {}",
                run.steps,
                if run.cancelled { " (cancelled)" } else { "" },
                start + 1,
                start + completed
            ),
            start + completed,
        ));
        let result = if run.cancelled {
            SimResult::failed(
                result::OK,
                format!("cancelled after {completed} of {} steps", run.steps),
            )
        } else {
            SimResult::ok()
        };
        match run.waiter {
            Waiter::Call { mapping, id } => self.servers[mapping]
                .step
                .reply(id, ResultResponse { result }),
            Waiter::Goal { info } => {
                let status = if run.cancelled {
                    GoalStatusEnum::Canceled
                } else {
                    GoalStatusEnum::Succeeded
                };
                self.end_goal(info, status, ResultResponse { result });
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cyclone_writers_are_told_by_their_vendor_id() {
        use ros2_client::gid::Gid;
        let guid = |b0, b1| {
            let mut b = [7u8; 16];
            b[0] = b0;
            b[1] = b1;
            rustdds::GUID::from_bytes(b)
        };
        let id = |b0, b1| RmwRequestId {
            writer_gid: Gid::from(guid(b0, b1)),
            sequence_number: 1,
        };
        assert!(from_cyclone(&id(0x01, 0x10)));
        assert!(!from_cyclone(&id(0x01, 0x0f)));
    }
}
