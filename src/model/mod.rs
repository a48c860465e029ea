//! The pure 2-DOF quarter-car model: parameters and the paper's design rules, the state-space
//! matrices, fixed-step integration (exact discretisation and RK4), modal analysis and the
//! analytic frequency response.
//!
//! Nothing here reads a clock, spawns a thread, touches a file or logs: the same inputs give
//! bit-identical outputs, on every run.
//!
//! ```
//! use quarter_car::model::{Integrator, Model, Params, RoadSpan};
//! let mut model = Model::new(Params::paper_base_case(), 0.001, Integrator::Exact).unwrap();
//! let out = model.step(RoadSpan::constant(0.01));
//! assert!(out.sprung_displacement_m > 0.0);
//! ```
//!
//! Units are SI throughout. Displacements are measured from static equilibrium (no gravity).

mod actuated;
mod damper_parameters;
mod modes;
mod params;
mod response;
mod semi_active;
mod stepper;

pub use actuated::{
    ActuatedModel, Actuation, ClosedLoop, COMMAND_TIMEOUT, COMMAND_TIMEOUT_DEFAULT_S,
};
pub use damper_parameters::{damper_mode, is_damper_parameter, DAMPER_PARAMETERS, SUSPENSION_MODE};
pub use modes::{Mode, ModeKind, Modes, Poles};
pub use params::{
    Params, PAPER_DAMPING_RATIO, PAPER_NATURAL_FREQUENCY_HZ, PAPER_SPRUNG_MASS_KG,
    PAPER_TIRE_STIFFNESS_N_PER_M, PAPER_UNSPRUNG_MASS_KG, PARAM_NAMES, STANDARD_GRAVITY_M_PER_S2,
};
pub use response::{
    characteristic_polynomial, find_peaks, frequency_response, golden_section_max, peak_kind,
    Output, Peak, PeakKind,
};
pub use semi_active::{DamperBounds, DamperLaw, SemiActiveModel, Suspension, SuspensionMode};
pub(crate) use stepper::ExactCoefficients;
pub use stepper::{Integrator, Model, Outputs, RoadSpan, State};

use nalgebra::{Matrix4, Vector4};

/// A quantity of the model an error names, as a value: each front end (a CLI option, a ROS
/// parameter, a parameter-file line) says it in its own words. [`Quantity::name`] (also its
/// `Display`) is the ROS parameter and message field name of INTERFACE.md.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Quantity {
    /// m2 [kg].
    SprungMass,
    /// m1 [kg].
    UnsprungMass,
    /// Ks [N/m].
    SuspensionStiffness,
    /// C [N s/m].
    SuspensionDamping,
    /// Kw [N/m].
    TireStiffness,
    /// The bounce natural frequency of the design rule [Hz].
    NaturalFrequency,
    /// The damping ratio of the design rule.
    DampingRatio,
    /// A controllable damper's least damping [N s/m].
    MinDamping,
    /// A controllable damper's most damping [N s/m].
    MaxDamping,
    /// The skyhook laws' sky damping [N s/m].
    SkyDamping,
    /// The groundhook law's ground damping [N s/m].
    GroundDamping,
}

impl Quantity {
    /// The five physical parameters, in the order of [`PARAM_NAMES`].
    pub const PARAMS: [Quantity; 5] = [
        Quantity::SprungMass,
        Quantity::UnsprungMass,
        Quantity::SuspensionStiffness,
        Quantity::SuspensionDamping,
        Quantity::TireStiffness,
    ];

    /// The ROS parameter (and message field) name.
    pub fn name(self) -> &'static str {
        match self {
            Quantity::SprungMass => "sprung_mass",
            Quantity::UnsprungMass => "unsprung_mass",
            Quantity::SuspensionStiffness => "suspension_stiffness",
            Quantity::SuspensionDamping => "suspension_damping",
            Quantity::TireStiffness => "tire_stiffness",
            Quantity::NaturalFrequency => "natural_frequency",
            Quantity::DampingRatio => "damping_ratio",
            Quantity::MinDamping => "min_damping",
            Quantity::MaxDamping => "max_damping",
            Quantity::SkyDamping => "sky_damping",
            Quantity::GroundDamping => "ground_damping",
        }
    }
}

impl std::fmt::Display for Quantity {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A number as a message shows it: as Rust prints it (shortest round trip) when its size is
/// between 1e-4 and 1e15, else in exponent form, so 1e308 reads `1e308`, not 309 digits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Shown(pub f64);

impl std::fmt::Display for Shown {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let size = self.0.abs();
        if size == 0.0 || !size.is_finite() || (1e-4..1e15).contains(&size) {
            write!(f, "{}", self.0)
        } else {
            write!(f, "{:e}", self.0)
        }
    }
}

/// What can go wrong building or changing a model. Every variant names the offending value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelError {
    /// A parameter broke its rule.
    #[error("parameter {quantity} = {} is invalid: it {rule}", Shown(*.value))]
    InvalidParameter {
        /// Which quantity.
        quantity: Quantity,
        /// The rejected value.
        value: f64,
        /// The rule it broke.
        rule: &'static str,
    },
    /// A parameter is below another that bounds it from below.
    #[error("parameter {quantity} = {value} is invalid: it must be finite and at least {bound} ({bound_value})")]
    BelowBound {
        /// Which quantity.
        quantity: Quantity,
        /// The rejected value.
        value: f64,
        /// The quantity that bounds it.
        bound: Quantity,
        /// Its value.
        bound_value: f64,
    },
    /// A name that is not one of the five physical parameters.
    #[error("unknown parameter {name:?}: expected one of sprung_mass, unsprung_mass, suspension_stiffness, suspension_damping, tire_stiffness")]
    UnknownParameter {
        /// The name given.
        name: String,
    },
    /// The design rule cannot reach this natural frequency with this tyre (RR >= Kw).
    #[error("natural frequency {natural_frequency_hz} Hz is out of reach: with this tyre and sprung mass it must be below {max_hz:.6} Hz")]
    UnreachableNaturalFrequency {
        /// The requested frequency [Hz].
        natural_frequency_hz: f64,
        /// The exclusive upper limit [Hz].
        max_hz: f64,
    },
    /// The step is not a positive finite number.
    #[error("step {dt_s} s is invalid: it must be finite and greater than 0")]
    InvalidStep {
        /// The step [s].
        dt_s: f64,
    },
    /// A controllable damper's most damping makes its RK4 step unstable.
    #[error("max_damping = {damping_n_s_per_m} N s/m is too large: RK4 at step {dt_s} s is unstable with it (and these masses and stiffnesses); at this damping it is stable up to {max_stable_dt_s:.6e} s")]
    UnstableDamper {
        /// The damping that made it unstable [N s/m].
        damping_n_s_per_m: f64,
        /// The step [s].
        dt_s: f64,
        /// The largest stable step with that damping [s].
        max_stable_dt_s: f64,
    },
    /// An actuator command's field broke its rule (INTERFACE.md "Closing the loop").
    #[error("actuator command {field} = {value} is invalid: it {rule}")]
    InvalidCommand {
        /// The field's name, as in ActuatorCommand.
        field: &'static str,
        /// The rejected value.
        value: f64,
        /// The rule it broke.
        rule: &'static str,
    },
    /// The step is too large for the integrator to stay stable with these parameters.
    #[error("step {dt_s} s is too large for {integrator} with these parameters: it is stable up to {max_stable_dt_s:.6e} s")]
    UnstableStep {
        /// The step [s].
        dt_s: f64,
        /// The integrator's name.
        integrator: &'static str,
        /// The largest stable step [s].
        max_stable_dt_s: f64,
    },
}

/// The continuous state-space matrices x' = A x + B r, with x = [y2, y1, y2', y1'] and r the
/// road displacement (the paper's equations of motion).
pub fn state_space(params: &Params) -> (Matrix4<f64>, Vector4<f64>) {
    let m2 = params.sprung_mass_kg();
    let m1 = params.unsprung_mass_kg();
    let ks = params.suspension_stiffness_n_per_m();
    let c = params.suspension_damping_n_s_per_m();
    let kw = params.tire_stiffness_n_per_m();
    #[rustfmt::skip]
    let a = Matrix4::new(
        0.0,      0.0,              1.0,      0.0,
        0.0,      0.0,              0.0,      1.0,
        -ks / m2, ks / m2,          -c / m2,  c / m2,
        ks / m1,  -(ks + kw) / m1,  c / m1,   -c / m1,
    );
    let b = Vector4::new(0.0, 0.0, 0.0, kw / m1);
    (a, b)
}
