//! `/clock` into the loop, and the clock a change of `use_sim_time` switches to.

use ros2_client::parameters::ParameterValue;

use crate::msgs::Clock;
use crate::node::params::{self, Change};
use crate::node::rt::{ClockMode, Input};

use super::parameters::{ClockRefusal, Refused};
use super::*;

impl Ros {
    pub(super) fn on_clock(&mut self, msg: Clock) {
        self.stats.clock_msgs.inc();
        let t = msg.clock.to_nanos();
        if self.last_clock_ns.is_some_and(|last| t < last) {
            self.report_once("clock_backwards", || {
                format!("/clock went back to {t} ns; ignored")
            });
            return;
        }
        self.last_clock_ns = Some(t);
        if matches!(self.mode, ClockMode::Sim)
            && self.inputs.try_push(Input::Clock { t_ns: t }).is_ok()
        {
            self.wake_loop();
        }
    }

    /// The clock a change of `use_sim_time` switches to (wall or sim), if it switches; refused
    /// under lock-step and fast, whose steps follow road samples or nothing.
    pub(super) fn clock_switch(&self, change: &Change) -> Result<Option<ClockMode>, Refused> {
        let Some((_, value)) = change
            .changed
            .iter()
            .find(|(n, _)| n == params::USE_SIM_TIME)
        else {
            return Ok(None);
        };
        let want = if matches!(value, ParameterValue::Boolean(true)) {
            ClockMode::Sim
        } else {
            ClockMode::Wall
        };
        let refused = |why| Refused::ClockSwitch {
            value: value.clone(),
            why,
        };
        if self.fleet_car.is_some() && want != self.mode {
            return Err(refused(ClockRefusal::FleetCar));
        }
        if self.replaying && want != self.mode {
            return Err(refused(ClockRefusal::Replaying));
        }
        match self.mode {
            ClockMode::Wall | ClockMode::Sim => Ok((want != self.mode).then_some(want)),
            other => Err(refused(ClockRefusal::NoClock(other))),
        }
    }
}
