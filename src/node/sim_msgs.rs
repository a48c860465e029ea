//! Rust mirrors of the `simulation_interfaces` (ROS 2 Jazzy, 1.5.1) types the node serves,
//! field for field as in `ros/simulation_interfaces/` (the standard's .msg, .srv and .action
//! files), so their CDR is the package's own: `Result`, `SimulationState`,
//! `SimulatorFeatures`, the requests and responses of `GetSimulatorFeatures`,
//! `GetSimulationState`, `SetSimulationState`, `ResetSimulation` and `StepSimulation`, and the
//! goal, result and feedback of the `SimulateSteps` action. The constants are the standard's.

use ros2_client::Message;
use serde::{Deserialize, Serialize};

/// The ROS package these types belong to.
pub const PACKAGE: &str = "simulation_interfaces";

/// `simulation_interfaces/msg/Result` codes.
pub mod result {
    /// The simulator does not support this.
    pub const FEATURE_UNSUPPORTED: u8 = 0;
    /// Done.
    pub const OK: u8 = 1;
    /// Not found.
    pub const NOT_FOUND: u8 = 2;
    /// Not possible in the current state.
    pub const INCORRECT_STATE: u8 = 3;
    /// Tried and failed, or refused (the message says why).
    pub const OPERATION_FAILED: u8 = 4;
    /// SetSimulationState: the simulation was in the target state already.
    pub const ALREADY_IN_TARGET_STATE: u8 = 101;
    /// SetSimulationState: the transition was tried and failed.
    pub const STATE_TRANSITION_ERROR: u8 = 102;
    /// SetSimulationState: the standard forbids this transition (pause while stopped).
    pub const INCORRECT_TRANSITION: u8 = 103;
}

/// `simulation_interfaces/msg/SimulationState` values.
pub mod state {
    /// Paused and reset.
    pub const STOPPED: u8 = 0;
    /// Running.
    pub const PLAYING: u8 = 1;
    /// Holding state and time.
    pub const PAUSED: u8 = 2;
    /// Closing.
    pub const QUITTING: u8 = 3;
    /// No world loaded.
    pub const NO_WORLD: u8 = 4;
    /// A world is loading.
    pub const LOADING_WORLD: u8 = 5;
}

/// `simulation_interfaces/msg/SimulatorFeatures` values (those this node may list).
pub mod feature {
    /// ResetSimulation in one or more scopes.
    pub const SIMULATION_RESET: u16 = 20;
    /// ResetSimulation SCOPE_TIME.
    pub const SIMULATION_RESET_TIME: u16 = 21;
    /// ResetSimulation SCOPE_STATE.
    pub const SIMULATION_RESET_STATE: u16 = 22;
    /// ResetSimulation SCOPE_SPAWNED.
    pub const SIMULATION_RESET_SPAWNED: u16 = 23;
    /// GetSimulationState.
    pub const SIMULATION_STATE_GETTING: u16 = 24;
    /// SetSimulationState.
    pub const SIMULATION_STATE_SETTING: u16 = 25;
    /// SetSimulationState to STATE_PAUSED.
    pub const SIMULATION_STATE_PAUSE: u16 = 26;
    /// StepSimulation with one step.
    pub const STEP_SIMULATION_SINGLE: u16 = 31;
    /// Several steps per call.
    pub const STEP_SIMULATION_MULTIPLE: u16 = 32;
    /// The SimulateSteps action.
    pub const STEP_SIMULATION_ACTION: u16 = 33;
}

/// `simulation_interfaces/srv/ResetSimulation` scope bits.
pub mod scope {
    /// The simulator's choice (here: everything it can reset).
    pub const DEFAULT: u8 = 0;
    /// Simulation time.
    pub const TIME: u8 = 1;
    /// The state of the entities (the car, the built-in road).
    pub const STATE: u8 = 2;
    /// Spawned entities.
    pub const SPAWNED: u8 = 4;
    /// Everything.
    pub const ALL: u8 = 255;
}

/// `simulation_interfaces/msg/Result`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct SimResult {
    /// One of [`result`].
    pub result: u8,
    /// Why, when not OK.
    pub error_message: String,
}

impl SimResult {
    /// RESULT_OK, no message.
    pub fn ok() -> Self {
        Self {
            result: result::OK,
            error_message: String::new(),
        }
    }

    /// `code` with `why`.
    pub fn failed(code: u8, why: impl Into<String>) -> Self {
        Self {
            result: code,
            error_message: why.into(),
        }
    }
}

/// `simulation_interfaces/msg/SimulationState`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct SimulationState {
    /// One of [`state`].
    pub state: u8,
}

/// `simulation_interfaces/msg/SimulatorFeatures`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct SimulatorFeatures {
    /// Supported [`feature`]s.
    pub features: Vec<u16>,
    /// Spawn formats (none here).
    pub spawn_formats: Vec<String>,
    /// Free text.
    pub custom_info: String,
}

/// An empty request: rosidl gives an empty struct one `uint8` member.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct EmptyRequest {
    /// Always 0.
    pub structure_needs_at_least_one_member: u8,
}

/// `GetSimulatorFeatures` response.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct GetSimulatorFeaturesResponse {
    /// What the simulator supports.
    pub features: SimulatorFeatures,
}

/// `GetSimulationState` response.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct GetSimulationStateResponse {
    /// The state now.
    pub state: SimulationState,
    /// Always OK here.
    pub result: SimResult,
}

/// `SetSimulationState` request.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct SetSimulationStateRequest {
    /// The target state.
    pub state: SimulationState,
}

/// The response of `SetSimulationState`, `ResetSimulation` and `StepSimulation` (each is one
/// `Result`).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ResultResponse {
    /// The outcome.
    pub result: SimResult,
}

/// `ResetSimulation` request.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct ResetSimulationRequest {
    /// A bit field of [`scope`].
    pub scope: u8,
}

/// `StepSimulation` request.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct StepSimulationRequest {
    /// Steps to take (the standard's default is 1).
    pub steps: u64,
}

/// `SimulateSteps` goal.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct SimulateStepsGoal {
    /// Steps to take.
    pub steps: u64,
}

/// `SimulateSteps` feedback.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct SimulateStepsFeedback {
    /// Steps taken so far.
    pub completed_steps: u64,
    /// Steps still to take.
    pub remaining_steps: u64,
}

impl Message for SimResult {}
impl Message for SimulationState {}
impl Message for SimulatorFeatures {}
impl Message for EmptyRequest {}
impl Message for GetSimulatorFeaturesResponse {}
impl Message for GetSimulationStateResponse {}
impl Message for SetSimulationStateRequest {}
impl Message for ResultResponse {}
impl Message for ResetSimulationRequest {}
impl Message for StepSimulationRequest {}
impl Message for SimulateStepsGoal {}
impl Message for SimulateStepsFeedback {}

#[cfg(test)]
mod tests {
    use super::*;

    fn cdr<T: Serialize>(v: &T) -> Vec<u8> {
        let mut out = Vec::new();
        cdr_encoding::to_writer::<_, byteorder::LittleEndian, _>(&mut out, v).unwrap();
        out
    }

    fn back<T: serde::de::DeserializeOwned>(b: &[u8]) -> T {
        cdr_encoding::from_bytes::<T, byteorder::LittleEndian>(b)
            .unwrap()
            .0
    }

    #[test]
    fn result_is_a_byte_then_a_cdr_string() {
        let r = SimResult::failed(result::OPERATION_FAILED, "no");
        // u8, pad to 4, u32 length counting the NUL, bytes, NUL.
        let b = cdr(&ResultResponse { result: r.clone() });
        assert_eq!(b, [4, 0, 0, 0, 3, 0, 0, 0, b'n', b'o', 0]);
        assert_eq!(back::<ResultResponse>(&b).result, r);
    }

    #[test]
    fn step_request_and_feedback_are_aligned_u64s() {
        let b = cdr(&StepSimulationRequest { steps: 1000 });
        assert_eq!(b, 1000u64.to_le_bytes());
        let f = SimulateStepsFeedback {
            completed_steps: 3,
            remaining_steps: 997,
        };
        let b = cdr(&f);
        assert_eq!(&b[..8], &3u64.to_le_bytes());
        assert_eq!(&b[8..], &997u64.to_le_bytes());
        assert_eq!(back::<SimulateStepsFeedback>(&b), f);
    }

    #[test]
    fn state_scope_and_empty_request_are_one_byte() {
        let s = SetSimulationStateRequest {
            state: SimulationState {
                state: state::PAUSED,
            },
        };
        assert_eq!(cdr(&s), [2]);
        assert_eq!(cdr(&ResetSimulationRequest { scope: scope::ALL }), [255]);
        assert_eq!(cdr(&EmptyRequest::default()), [0]);
    }

    #[test]
    fn get_state_response_is_state_then_result() {
        let r = GetSimulationStateResponse {
            state: SimulationState {
                state: state::PLAYING,
            },
            result: SimResult::ok(),
        };
        // state, result code, pad, empty string (length 1: the NUL).
        assert_eq!(cdr(&r), [1, 1, 0, 0, 1, 0, 0, 0, 0]);
    }

    #[test]
    fn features_are_a_u16_sequence_then_strings() {
        let f = GetSimulatorFeaturesResponse {
            features: SimulatorFeatures {
                features: vec![feature::SIMULATION_RESET, feature::STEP_SIMULATION_ACTION],
                spawn_formats: vec![],
                custom_info: "q".into(),
            },
        };
        let b = cdr(&f);
        assert_eq!(
            b,
            [2, 0, 0, 0, 20, 0, 33, 0, 0, 0, 0, 0, 2, 0, 0, 0, b'q', 0]
        );
        assert_eq!(back::<GetSimulatorFeaturesResponse>(&b), f);
    }
}
