//! The `~/simulate_steps` action (SimulateSteps): new goals, cancel and result requests, the
//! goal status topic, and the end of a goal.

use ros2_client::action::{
    CancelGoalResponse, GetResultResponse, GoalId, GoalInfo, GoalStatusEnum, SendGoalResponse,
};
use ros2_client::action_msgs::{CancelGoalResponseEnum, GoalStatus, GoalStatusArray};
use ros2_client::builtin_interfaces::Time;

use super::{from_cyclone, LoopLink, Run, SimServices, Waiter};
use crate::node::sim_control::{Order, Stepper};
use crate::node::sim_msgs::{result, ResultResponse, SimResult};

/// How many ended goals are remembered.
const ENDED_KEPT: usize = 16;

fn goal_id_is(a: &GoalId, b: &GoalId) -> bool {
    a.uuid == b.uuid
}

/// The goal a CancelGoal request names (its fields are private in ros2-client: read back from
/// its CDR, which is a GoalInfo).
fn cancel_target(req: &ros2_client::action::CancelGoalRequest) -> Option<GoalInfo> {
    let mut b = Vec::new();
    cdr_encoding::to_writer::<_, byteorder::LittleEndian, _>(&mut b, req).ok()?;
    cdr_encoding::from_bytes::<GoalInfo, byteorder::LittleEndian>(&b)
        .ok()
        .map(|(g, _)| g)
}

impl SimServices {
    pub(super) fn end_goal(
        &mut self,
        info: GoalInfo,
        status: GoalStatusEnum,
        result: ResultResponse,
    ) {
        let a = &mut self.action;
        for id in a.waiting.drain(..) {
            a.result_replies.reply(
                id,
                GetResultResponse {
                    status,
                    result: result.clone(),
                },
            );
        }
        a.ended.push_back((info, status, result));
        while a.ended.len() > ENDED_KEPT {
            a.ended.pop_front();
        }
        self.publish_statuses();
    }

    pub(super) fn publish_statuses(&self) {
        let a = &self.action;
        let mut status_list: Vec<GoalStatus> = a
            .ended
            .iter()
            .map(|(info, status, _)| GoalStatus {
                goal_info: info.clone(),
                status: *status,
            })
            .collect();
        if let Some(Run {
            waiter: Waiter::Goal { info },
            cancelled,
            ..
        }) = &self.run
        {
            status_list.push(GoalStatus {
                goal_info: info.clone(),
                status: if *cancelled {
                    GoalStatusEnum::Canceling
                } else {
                    GoalStatusEnum::Executing
                },
            });
        }
        let _ = a.server.send_goal_statuses(GoalStatusArray { status_list });
    }

    /// New goals, cancel requests and result requests of the action.
    pub(super) fn take_goals(&mut self, link: &mut LoopLink<'_>) {
        while let Ok(Some((id, req))) = self.action.server.receive_goal() {
            if from_cyclone(&id) {
                continue; // rmw_cyclonedds's goals are not served (docs/ros2.md)
            }
            let info = GoalInfo {
                goal_id: req.goal_id,
                stamp: Time::now(),
            };
            self.action.goal_replies.reply(
                id,
                SendGoalResponse {
                    accepted: true,
                    stamp: info.stamp,
                },
            );
            let begun = Self::room(link)
                .and_then(|()| self.control.begin_steps(Stepper::Action, req.goal.steps));
            match begun {
                Ok(order) => {
                    let seq = self.send(link, &[order]);
                    self.run = Some(Run {
                        waiter: Waiter::Goal { info },
                        steps: req.goal.steps,
                        seq,
                        start: None,
                        cancelled: false,
                        last_feedback: 0,
                    });
                    self.publish_statuses();
                }
                // Accepted and ended at once: the result carries the standard's code and why.
                Err(why) => self.end_goal(
                    info,
                    GoalStatusEnum::Aborted,
                    ResultResponse { result: why },
                ),
            }
        }
        while let Ok(Some((id, req))) = self.action.server.receive_cancel_request() {
            let target = cancel_target(&req);
            let running = match (&self.run, &target) {
                (
                    Some(Run {
                        waiter: Waiter::Goal { info },
                        cancelled: false,
                        ..
                    }),
                    Some(t),
                ) if t.goal_id.uuid.is_nil() || goal_id_is(&t.goal_id, &info.goal_id) => {
                    Some(info.clone())
                }
                _ => None,
            };
            let resp = match running {
                Some(info) if Self::room(link).is_ok() => {
                    let seq = self.send(link, &[Order::CancelSteps]);
                    if let Some(run) = self.run.as_mut() {
                        run.cancelled = true;
                        run.seq = seq;
                    }
                    self.publish_statuses();
                    CancelGoalResponse {
                        return_code: CancelGoalResponseEnum::None,
                        goals_canceling: vec![info],
                    }
                }
                Some(_) => CancelGoalResponse {
                    return_code: CancelGoalResponseEnum::Rejected,
                    goals_canceling: Vec::new(),
                },
                None => {
                    let ended = target.as_ref().is_some_and(|t| {
                        self.action
                            .ended
                            .iter()
                            .any(|(i, _, _)| goal_id_is(&i.goal_id, &t.goal_id))
                    });
                    CancelGoalResponse {
                        return_code: if ended {
                            CancelGoalResponseEnum::GoalTerminated
                        } else {
                            CancelGoalResponseEnum::UnknownGoal
                        },
                        goals_canceling: Vec::new(),
                    }
                }
            };
            self.action.cancel_replies.reply(id, resp);
        }
        while let Ok(Some((id, req))) = self.action.server.receive_result_request() {
            let a = &mut self.action;
            if let Some((_, status, result)) = a
                .ended
                .iter()
                .find(|(i, _, _)| goal_id_is(&i.goal_id, &req.goal_id))
            {
                let resp = GetResultResponse {
                    status: *status,
                    result: result.clone(),
                };
                a.result_replies.reply(id, resp);
            } else if matches!(&self.run, Some(Run { waiter: Waiter::Goal { info }, .. })
                if goal_id_is(&info.goal_id, &req.goal_id))
            {
                a.waiting.push(id);
            } else {
                a.result_replies.reply(
                    id,
                    GetResultResponse {
                        status: GoalStatusEnum::Unknown,
                        result: ResultResponse {
                            result: SimResult::failed(result::NOT_FOUND, "no such goal"),
                        },
                    },
                );
            }
        }
    }
}
