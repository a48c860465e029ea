//! Semi-active suspensions: a controllable damper whose damping follows a skyhook or
//! groundhook law between a minimum and a maximum, as a real controllable damper's does
//! (Karnopp, Crosby & Harwood, "Vibration control using semi-active force generators", ASME J.
//! Eng. Ind. 96 (1974) 619-626, for skyhook; Valasek et al., 1997, for groundhook).
//!
//! With the relative velocity v_rel = y2' - y1', the damper pushes the sprung mass with
//! -c v_rel and the unsprung mass with +c v_rel; a semi-active damper can only choose
//! c in [c_min, c_max], never the sign of its force. The laws ([`DamperLaw`]) are the
//! continuous ("clipped") forms:
//! - **skyhook**, an ideal damper c_sky from the body to the sky, -c_sky y2': where it is
//!   realisable (y2' v_rel > 0), c = clamp(c_sky y2' / v_rel, c_min, c_max); elsewhere c_min;
//! - **groundhook**, an ideal damper c_gnd from the wheel to the ground, -c_gnd y1' on the
//!   unsprung mass: where realisable (-y1' v_rel > 0), c = clamp(-c_gnd y1' / v_rel, c_min,
//!   c_max); elsewhere c_min;
//! - **active skyhook**, what an active suspension makes of it: a passive c_min plus an
//!   actuator between the masses pushing the body with -c_sky y2' and the wheel with
//!   +c_sky y2' (not realisable by a damper; a reference only, the force the clipped skyhook
//!   gives wherever it is neither clipped nor unrealisable);
//! - **ideal skyhook**, Karnopp's damper hooked to the sky: a passive c_min plus -c_sky y2' on
//!   the body alone, its reaction taken by the inertial frame (realisable by nothing; the
//!   reference the skyhook literature compares against).
//!
//! The damper force of the clipped laws is continuous in the state (at the switching surfaces
//! both branches give c_min v_rel, and as v_rel -> 0 the clamped force -> 0), but not smooth.
//!
//! **Stepping.** The damping depends on the state, so the exact linear discretisation of
//! [`super::Integrator::Exact`] does not apply. [`SemiActiveModel`] uses classic RK4 with the
//! law evaluated at every stage (the same stage road values as [`super::Integrator::Rk4`]),
//! stable where RK4 is stable for both the c_min and the c_max linear systems (checked at
//! construction). Accuracy, measured in the tests: with c_min = c_max the law is a constant
//! damper and the RMS figures match the exact linear model's to 2e-7 relative at dt = 1 ms
//! (tested to 1e-6); for skyhook on an ISO 8608 class C road at 20 m/s the Wk-weighted RMS
//! acceleration at dt = 1 ms and 0.25 ms differs by 3e-5 relative (tested to 1e-3: the
//! switching lowers the order near each switch, but the force stays continuous).
//!
//! The outputs are the same [`Outputs`] as the passive model's, the accelerations from the
//! forces at the step's end.

use nalgebra::Vector4;

use super::{ActuatedModel, Actuation, ClosedLoop};
use super::{Integrator, Model, ModelError, Outputs, Params, RoadSpan, State};

/// The bounds of a controllable damper [N s/m].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DamperBounds {
    /// The least damping it can give [N s/m] (finite, at least 0).
    pub min_n_s_per_m: f64,
    /// The most [N s/m] (finite, at least the minimum).
    pub max_n_s_per_m: f64,
}

impl DamperBounds {
    /// Checks the bounds; the error names the bound and the value.
    pub fn check(&self) -> Result<(), ModelError> {
        if !(self.min_n_s_per_m.is_finite() && self.min_n_s_per_m >= 0.0) {
            return Err(ModelError::InvalidParameter {
                name: "min_damping",
                value: self.min_n_s_per_m,
                rule: "must be finite and at least 0",
            });
        }
        if !(self.max_n_s_per_m.is_finite() && self.max_n_s_per_m >= self.min_n_s_per_m) {
            return Err(ModelError::InvalidParameter {
                name: "max_damping",
                value: self.max_n_s_per_m,
                rule: "must be finite and at least min_damping",
            });
        }
        Ok(())
    }

    #[inline]
    pub(super) fn clamp(&self, c: f64) -> f64 {
        c.clamp(self.min_n_s_per_m, self.max_n_s_per_m)
    }
}

/// How the controllable damper chooses its damping (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DamperLaw {
    /// Clipped continuous skyhook with the ideal sky damping [N s/m].
    Skyhook {
        /// c_sky [N s/m].
        sky_damping_n_s_per_m: f64,
    },
    /// Clipped continuous groundhook with the ideal ground damping [N s/m].
    Groundhook {
        /// c_gnd [N s/m].
        ground_damping_n_s_per_m: f64,
    },
    /// An active reference: c_min plus an actuator between the masses with force -c_sky y2'
    /// on the body (a reference, not a damper).
    ActiveSkyhook {
        /// c_sky [N s/m].
        sky_damping_n_s_per_m: f64,
    },
    /// Karnopp's ideal: c_min plus a damper c_sky from the body to the inertial frame (a
    /// reference, not a damper: nothing pushes the wheel back).
    IdealSkyhook {
        /// c_sky [N s/m].
        sky_damping_n_s_per_m: f64,
    },
}

impl DamperLaw {
    /// The law's name, as on the command line.
    pub fn name(&self) -> &'static str {
        match self {
            DamperLaw::Skyhook { .. } => "skyhook",
            DamperLaw::Groundhook { .. } => "groundhook",
            DamperLaw::ActiveSkyhook { .. } => "active_skyhook",
            DamperLaw::IdealSkyhook { .. } => "ideal_skyhook",
        }
    }

    /// Checks the law's gain; the error names it (`sky_damping`, `ground_damping`) and the value.
    pub fn check(&self) -> Result<(), ModelError> {
        let (name, v) = match *self {
            DamperLaw::Skyhook {
                sky_damping_n_s_per_m: v,
            }
            | DamperLaw::ActiveSkyhook {
                sky_damping_n_s_per_m: v,
            }
            | DamperLaw::IdealSkyhook {
                sky_damping_n_s_per_m: v,
            } => ("sky_damping", v),
            DamperLaw::Groundhook {
                ground_damping_n_s_per_m: v,
            } => ("ground_damping", v),
        };
        if !(v.is_finite() && v >= 0.0) {
            return Err(ModelError::InvalidParameter {
                name,
                value: v,
                rule: "must be finite and at least 0",
            });
        }
        Ok(())
    }

    /// The forces [N] (on the sprung mass, on the unsprung mass) of the damper (for the
    /// references, of the passive c_min with the actuator or the sky damper) at sprung velocity
    /// `v2` and unsprung velocity `v1` [m/s]. Between the masses they are opposite; the ideal
    /// skyhook's sky damper pushes the body alone.
    #[inline]
    pub fn forces_n(&self, bounds: &DamperBounds, v2_m_per_s: f64, v1_m_per_s: f64) -> (f64, f64) {
        let v_rel = v2_m_per_s - v1_m_per_s;
        match *self {
            DamperLaw::ActiveSkyhook {
                sky_damping_n_s_per_m,
            } => {
                let f = -sky_damping_n_s_per_m * v2_m_per_s - bounds.min_n_s_per_m * v_rel;
                (f, -f)
            }
            DamperLaw::IdealSkyhook {
                sky_damping_n_s_per_m,
            } => {
                let between = -bounds.min_n_s_per_m * v_rel;
                (between - sky_damping_n_s_per_m * v2_m_per_s, -between)
            }
            _ => {
                let f = -self.damping_n_s_per_m(bounds, v2_m_per_s, v1_m_per_s) * v_rel;
                (f, -f)
            }
        }
    }

    /// The damping [N s/m] the law commands at these velocities (for the references, their
    /// passive part c_min).
    #[inline]
    pub fn damping_n_s_per_m(
        &self,
        bounds: &DamperBounds,
        v2_m_per_s: f64,
        v1_m_per_s: f64,
    ) -> f64 {
        let v_rel = v2_m_per_s - v1_m_per_s;
        match *self {
            DamperLaw::Skyhook {
                sky_damping_n_s_per_m,
            } => {
                if v2_m_per_s * v_rel > 0.0 {
                    bounds.clamp(sky_damping_n_s_per_m * v2_m_per_s / v_rel)
                } else {
                    bounds.min_n_s_per_m
                }
            }
            DamperLaw::Groundhook {
                ground_damping_n_s_per_m,
            } => {
                if -v1_m_per_s * v_rel > 0.0 {
                    bounds.clamp(-ground_damping_n_s_per_m * v1_m_per_s / v_rel)
                } else {
                    bounds.min_n_s_per_m
                }
            }
            DamperLaw::ActiveSkyhook { .. } | DamperLaw::IdealSkyhook { .. } => {
                bounds.min_n_s_per_m
            }
        }
    }
}

/// A quarter car with a controllable damper, stepped by RK4 with the law at every stage. The
/// parameters' own damping C is not used: the law sets it. Stepping never allocates.
#[derive(Debug, Clone)]
pub struct SemiActiveModel {
    params: Params,
    law: DamperLaw,
    bounds: DamperBounds,
    dt_s: f64,
    x: Vector4<f64>,
}

impl SemiActiveModel {
    /// A model at rest. Fails when the law or the bounds are invalid, or the step is not
    /// positive or too large for RK4 with either bound's damping.
    pub fn new(
        params: Params,
        law: DamperLaw,
        bounds: DamperBounds,
        dt_s: f64,
    ) -> Result<Self, ModelError> {
        bounds.check()?;
        law.check()?;
        let with = |c: f64| params.with("suspension_damping", c);
        let c_top = match law {
            // The references act like up to c_min + c_sky on the body.
            DamperLaw::ActiveSkyhook {
                sky_damping_n_s_per_m,
            }
            | DamperLaw::IdealSkyhook {
                sky_damping_n_s_per_m,
            } => bounds.min_n_s_per_m + sky_damping_n_s_per_m,
            _ => bounds.max_n_s_per_m,
        };
        Model::new(with(bounds.min_n_s_per_m)?, dt_s, Integrator::Rk4)?;
        Model::new(with(c_top)?, dt_s, Integrator::Rk4).map_err(|e| match e {
            ModelError::UnstableStep {
                dt_s,
                max_stable_dt_s,
                ..
            } => ModelError::UnstableDamper {
                damping_n_s_per_m: c_top,
                dt_s,
                max_stable_dt_s,
            },
            e => e,
        })?;
        Ok(Self {
            params,
            law,
            bounds,
            dt_s,
            x: Vector4::zeros(),
        })
    }

    #[inline]
    fn derivative(&self, x: &Vector4<f64>, r_m: f64) -> Vector4<f64> {
        let p = &self.params;
        let spring_n = p.suspension_stiffness_n_per_m() * (x[0] - x[1]);
        let (sprung_n, unsprung_n) = self.law.forces_n(&self.bounds, x[2], x[3]);
        let tire_n = p.tire_stiffness_n_per_m() * (x[1] - r_m);
        Vector4::new(
            x[2],
            x[3],
            (-spring_n + sprung_n) / p.sprung_mass_kg(),
            (spring_n + unsprung_n - tire_n) / p.unsprung_mass_kg(),
        )
    }

    /// Advances one step over the road span and returns the outputs at the step's end.
    #[inline]
    pub fn step(&mut self, road: RoadSpan) -> Outputs {
        let h = self.dt_s;
        let k1 = self.derivative(&self.x, road.start_m);
        let k2 = self.derivative(&(self.x + k1 * (0.5 * h)), road.mid_m);
        let k3 = self.derivative(&(self.x + k2 * (0.5 * h)), road.mid_m);
        let k4 = self.derivative(&(self.x + k3 * h), road.end_m);
        self.x += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
        self.outputs(road.end_m)
    }

    /// The outputs of the current state with the road at `road_m`.
    pub fn outputs(&self, road_m: f64) -> Outputs {
        let x = &self.x;
        Outputs::from_state(x, &self.derivative(x, road_m), road_m)
    }

    /// The damping [N s/m] the law commands in the current state.
    pub fn damping_n_s_per_m(&self) -> f64 {
        self.law
            .damping_n_s_per_m(&self.bounds, self.x[2], self.x[3])
    }

    /// The current state.
    pub fn state(&self) -> State {
        State {
            sprung_displacement_m: self.x[0],
            unsprung_displacement_m: self.x[1],
            sprung_velocity_m_per_s: self.x[2],
            unsprung_velocity_m_per_s: self.x[3],
        }
    }

    /// Puts the model at a given state.
    pub fn set_state(&mut self, state: State) {
        self.x = Vector4::new(
            state.sprung_displacement_m,
            state.unsprung_displacement_m,
            state.sprung_velocity_m_per_s,
            state.unsprung_velocity_m_per_s,
        );
    }

    /// The parameters (their damping unused).
    pub fn params(&self) -> &Params {
        &self.params
    }

    /// The law.
    pub fn law(&self) -> DamperLaw {
        self.law
    }

    /// The bounds.
    pub fn bounds(&self) -> DamperBounds {
        self.bounds
    }

    /// The step [s].
    pub fn dt_s(&self) -> f64 {
        self.dt_s
    }
}

/// The damper a suspension has: the parameters' constant C (passive), or a controllable
/// damper following a law between bounds (semi-active).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SuspensionMode {
    /// The constant damping C of the parameters.
    Passive,
    /// A controllable damper; the parameters' C is not used.
    SemiActive {
        /// How it chooses its damping.
        law: DamperLaw,
        /// Its least and most damping.
        bounds: DamperBounds,
    },
    /// A damper closed through actuator commands (a controller or a bench in the loop).
    ClosedLoop(ClosedLoop),
}

impl SuspensionMode {
    /// The mode's name: `passive`, or the law's name (`skyhook`, `groundhook`, ...).
    pub fn name(&self) -> &'static str {
        match self {
            SuspensionMode::Passive => "passive",
            SuspensionMode::SemiActive { law, .. } => law.name(),
            SuspensionMode::ClosedLoop(kind) => kind.name(),
        }
    }

    /// Checks that a suspension of this mode with `params` steps stably at `dt_s` (the passive
    /// one with `passive_integrator`; a semi-active one always steps by RK4), without building
    /// anything to keep. The error names the value and the limit.
    pub fn check(
        &self,
        params: &Params,
        dt_s: f64,
        passive_integrator: Integrator,
    ) -> Result<(), ModelError> {
        Suspension::new(*params, *self, dt_s, passive_integrator).map(|_| ())
    }
}

// The passive model carries its precomputed discretisation; boxing it would put an indirection
// in the hot step for a size that does not matter (one per run).
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
enum Stepper {
    Passive(Model),
    SemiActive(SemiActiveModel),
    Actuated(ActuatedModel),
}

/// A passive or a semi-active quarter car behind one type, so a node or a batch run selects
/// the mode, steps either the same way and switches between them with the state carried over.
/// Stepping and switching never allocate.
#[derive(Debug, Clone)]
pub struct Suspension {
    stepper: Stepper,
    /// The integrator of the passive mode (semi-active modes step by RK4).
    passive_integrator: Integrator,
}

impl Suspension {
    /// A suspension at rest. Fails as [`Model::new`] or [`SemiActiveModel::new`] do.
    pub fn new(
        params: Params,
        mode: SuspensionMode,
        dt_s: f64,
        passive_integrator: Integrator,
    ) -> Result<Self, ModelError> {
        let stepper = match mode {
            SuspensionMode::Passive => {
                Stepper::Passive(Model::new(params, dt_s, passive_integrator)?)
            }
            SuspensionMode::SemiActive { law, bounds } => {
                Stepper::SemiActive(SemiActiveModel::new(params, law, bounds, dt_s)?)
            }
            SuspensionMode::ClosedLoop(kind) => {
                Stepper::Actuated(ActuatedModel::new(params, kind, dt_s)?)
            }
        };
        Ok(Self {
            stepper,
            passive_integrator,
        })
    }

    /// Advances one step (a closed loop with no command: [`Actuation::Fallback`]).
    #[inline]
    pub fn step(&mut self, road: RoadSpan) -> Outputs {
        self.step_with(road, Actuation::Fallback)
    }

    /// Advances one step with the actuator's input held over it (used by the closed-loop
    /// modes, ignored by the others).
    #[inline]
    pub fn step_with(&mut self, road: RoadSpan, u: Actuation) -> Outputs {
        match &mut self.stepper {
            Stepper::Passive(m) => m.step(road),
            Stepper::SemiActive(m) => m.step(road),
            Stepper::Actuated(m) => m.step(road, u),
        }
    }

    /// Changes the parameters and the mode from the next step on; the state (displacements
    /// and velocities) carries over unchanged, so there is no jump in it. On error nothing
    /// changes.
    pub fn reconfigure(&mut self, params: Params, mode: SuspensionMode) -> Result<(), ModelError> {
        if let (Stepper::Passive(m), SuspensionMode::Passive) = (&mut self.stepper, mode) {
            // The same path as a passive parameter change always took.
            return m.set_params(params);
        }
        let state = self.state();
        let mut next = Suspension::new(params, mode, self.dt_s(), self.passive_integrator)?;
        next.set_state(state);
        *self = next;
        Ok(())
    }

    /// Changes the parameters, keeping the mode and the state. On error nothing changes.
    pub fn set_params(&mut self, params: Params) -> Result<(), ModelError> {
        self.reconfigure(params, self.mode())
    }

    /// The mode now.
    pub fn mode(&self) -> SuspensionMode {
        match &self.stepper {
            Stepper::Passive(_) => SuspensionMode::Passive,
            Stepper::SemiActive(m) => SuspensionMode::SemiActive {
                law: m.law(),
                bounds: m.bounds(),
            },
            Stepper::Actuated(m) => SuspensionMode::ClosedLoop(m.kind()),
        }
    }

    /// The outputs of the current state with the road at `road_m`.
    pub fn outputs(&self, road_m: f64) -> Outputs {
        match &self.stepper {
            Stepper::Passive(m) => m.outputs(road_m),
            Stepper::SemiActive(m) => m.outputs(road_m),
            Stepper::Actuated(m) => m.outputs(road_m),
        }
    }

    /// The current state.
    pub fn state(&self) -> State {
        match &self.stepper {
            Stepper::Passive(m) => m.state(),
            Stepper::SemiActive(m) => m.state(),
            Stepper::Actuated(m) => m.state(),
        }
    }

    /// Puts the suspension at a given state.
    pub fn set_state(&mut self, state: State) {
        match &mut self.stepper {
            Stepper::Passive(m) => m.set_state(state),
            Stepper::SemiActive(m) => m.set_state(state),
            Stepper::Actuated(m) => m.set_state(state),
        }
    }

    /// The step [s].
    pub fn dt_s(&self) -> f64 {
        match &self.stepper {
            Stepper::Passive(m) => m.dt_s(),
            Stepper::SemiActive(m) => m.dt_s(),
            Stepper::Actuated(m) => m.dt_s(),
        }
    }

    /// The integrator stepping now (RK4 in a semi-active mode).
    pub fn integrator(&self) -> Integrator {
        match &self.stepper {
            Stepper::Passive(m) => m.integrator(),
            Stepper::SemiActive(_) => Integrator::Rk4,
            Stepper::Actuated(m) => m.integrator(),
        }
    }

    /// The parameters (their damping unused in a semi-active mode).
    pub fn params(&self) -> &Params {
        match &self.stepper {
            Stepper::Passive(m) => m.params(),
            Stepper::SemiActive(m) => m.params(),
            Stepper::Actuated(m) => m.params(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::comfort::{Metrics, MetricsAccumulator};
    use crate::road::{self, Iso8608, RoughnessClass};

    fn run(
        step: &mut dyn FnMut(RoadSpan) -> Outputs,
        params: &Params,
        dt_s: f64,
        duration_s: f64,
    ) -> Metrics {
        let road = Iso8608::new(RoughnessClass::C, 20.0, 9).unwrap();
        let mut acc = MetricsAccumulator::new(params, dt_s, 10.0).unwrap();
        for k in 0..(duration_s / dt_s) as u64 {
            let out = step(road::span(&road, k, dt_s));
            acc.add((k + 1) as f64 * dt_s, &out);
        }
        acc.finish().unwrap()
    }

    #[test]
    fn equal_bounds_are_the_passive_damper() {
        let p = Params::paper_base_case();
        let c = p.suspension_damping_n_s_per_m();
        let bounds = DamperBounds {
            min_n_s_per_m: c,
            max_n_s_per_m: c,
        };
        let dt_s = 1e-3;
        for law in [
            DamperLaw::Skyhook {
                sky_damping_n_s_per_m: 3000.0,
            },
            DamperLaw::Groundhook {
                ground_damping_n_s_per_m: 3000.0,
            },
        ] {
            let mut semi = SemiActiveModel::new(p, law, bounds, dt_s).unwrap();
            let mut exact = Model::new(p, dt_s, Integrator::Exact).unwrap();
            let a = run(&mut |s| semi.step(s), &p, dt_s, 60.0);
            let b = run(&mut |s| exact.step(s), &p, dt_s, 60.0);
            for (x, y) in [
                (
                    a.wk_rms_sprung_acceleration_m_per_s2,
                    b.wk_rms_sprung_acceleration_m_per_s2,
                ),
                (a.rms_dynamic_tire_load_ratio, b.rms_dynamic_tire_load_ratio),
                (a.rms_working_space_m, b.rms_working_space_m),
            ] {
                eprintln!(
                    "{}: equal bounds vs exact passive {:e}",
                    law.name(),
                    x / y - 1.0
                );
                assert!((x / y - 1.0).abs() < 1e-6, "{}: {x} vs {y}", law.name());
            }
        }
    }

    #[test]
    fn a_suspension_switches_modes_keeping_its_state() {
        let p = Params::paper_base_case();
        let dt_s = 1e-3;
        let sky = SuspensionMode::SemiActive {
            law: DamperLaw::Skyhook {
                sky_damping_n_s_per_m: 2500.0,
            },
            bounds: DamperBounds {
                min_n_s_per_m: 200.0,
                max_n_s_per_m: 4000.0,
            },
        };
        let road = road::Sine::paper_default();
        let mut s = Suspension::new(p, SuspensionMode::Passive, dt_s, Integrator::Exact).unwrap();
        let mut exact = Model::new(p, dt_s, Integrator::Exact).unwrap();
        let mut semi = SemiActiveModel::new(
            p,
            DamperLaw::Skyhook {
                sky_damping_n_s_per_m: 2500.0,
            },
            DamperBounds {
                min_n_s_per_m: 200.0,
                max_n_s_per_m: 4000.0,
            },
            dt_s,
        )
        .unwrap();
        for k in 0..700 {
            // Passive: the exact model, bit for bit.
            assert_eq!(
                s.step(road::span(&road, k, dt_s)),
                exact.step(road::span(&road, k, dt_s))
            );
        }
        let before = s.state();
        s.reconfigure(p, sky).unwrap();
        assert_eq!(
            (s.state(), s.mode(), s.integrator()),
            (before, sky, Integrator::Rk4)
        );
        // From the switch on, the semi-active model from the same state, bit for bit.
        semi.set_state(before);
        for k in 700..1400 {
            assert_eq!(
                s.step(road::span(&road, k, dt_s)),
                semi.step(road::span(&road, k, dt_s))
            );
        }
        // A refused change (RK4 unstable at c_max) changes nothing and says which value.
        let at = s.state();
        let wild = SuspensionMode::SemiActive {
            law: DamperLaw::Skyhook {
                sky_damping_n_s_per_m: 2500.0,
            },
            bounds: DamperBounds {
                min_n_s_per_m: 200.0,
                max_n_s_per_m: 1e7,
            },
        };
        let err = s.reconfigure(p, wild).unwrap_err();
        assert!(err.to_string().contains("max_damping = 10000000"), "{err}");
        assert_eq!((s.state(), s.mode()), (at, sky));
        s.reconfigure(p, SuspensionMode::Passive).unwrap();
        assert_eq!(
            (s.state(), s.mode(), s.integrator()),
            (at, SuspensionMode::Passive, Integrator::Exact)
        );
    }

    #[test]
    fn laws_follow_their_definitions() {
        let b = DamperBounds {
            min_n_s_per_m: 300.0,
            max_n_s_per_m: 4000.0,
        };
        let sky = DamperLaw::Skyhook {
            sky_damping_n_s_per_m: 2000.0,
        };
        // Realisable: body moving up faster than the wheel -> c = 2000 * 0.5 / 0.25 = 4000.
        assert_eq!(sky.damping_n_s_per_m(&b, 0.5, 0.25), 4000.0);
        assert_eq!(sky.damping_n_s_per_m(&b, 0.5, 0.0), 2000.0);
        assert_eq!(sky.damping_n_s_per_m(&b, 0.5, 0.49), 4000.0); // clipped at the maximum
        assert_eq!(sky.damping_n_s_per_m(&b, 0.5, 0.7), 300.0); // not realisable: minimum
        assert_eq!(sky.damping_n_s_per_m(&b, 0.01, 0.0), 2000.0);
        let gnd = DamperLaw::Groundhook {
            ground_damping_n_s_per_m: 2000.0,
        };
        assert_eq!(gnd.damping_n_s_per_m(&b, 0.0, -0.5), 2000.0);
        assert_eq!(gnd.damping_n_s_per_m(&b, 0.0, 0.5), 2000.0);
        assert_eq!(gnd.damping_n_s_per_m(&b, 1.0, 0.5), 300.0); // wheel and v_rel same sign: minimum
                                                                // The force is never active: it always opposes the relative velocity.
        for (v2, v1) in [(0.3, -0.2), (-0.4, 0.1), (0.2, 0.5), (-0.1, -0.6)] {
            for law in [sky, gnd] {
                let (on_body, on_wheel) = law.forces_n(&b, v2, v1);
                assert!(on_body * (v2 - v1) <= 0.0 && on_wheel == -on_body);
            }
        }
        let bad = DamperBounds {
            min_n_s_per_m: 500.0,
            max_n_s_per_m: 100.0,
        };
        let err = SemiActiveModel::new(Params::paper_base_case(), sky, bad, 1e-3).unwrap_err();
        assert!(err.to_string().contains("max_damping = 100"), "{err}");
        let err = SemiActiveModel::new(Params::paper_base_case(), sky, b, 0.05).unwrap_err();
        assert!(matches!(err, ModelError::UnstableStep { .. }), "{err}");
    }

    #[test]
    fn skyhook_converges_with_the_step() {
        let p = Params::paper_base_case();
        let b = DamperBounds {
            min_n_s_per_m: 200.0,
            max_n_s_per_m: 4000.0,
        };
        let law = DamperLaw::Skyhook {
            sky_damping_n_s_per_m: 2500.0,
        };
        let metrics = |dt_s: f64| {
            let mut m = SemiActiveModel::new(p, law, b, dt_s).unwrap();
            run(&mut |s| m.step(s), &p, dt_s, 60.0)
        };
        let (coarse, fine) = (metrics(1e-3), metrics(2.5e-4));
        let e = coarse.wk_rms_sprung_acceleration_m_per_s2
            / fine.wk_rms_sprung_acceleration_m_per_s2
            - 1.0;
        eprintln!("skyhook Wk RMS, dt 1 ms vs 0.25 ms: {e:e}");
        assert!(e.abs() < 1e-3, "dt 1 ms vs 0.25 ms: {e:e}");
    }
    /// The ideal skyhook's closed form: Karnopp, Crosby & Harwood (1974) define the skyhook as
    /// a damper c_sky from the body to an inertial reference; with it (here beside a passive
    /// c_min, the force acting between the masses, as an actuator's would) the quarter car is
    /// still linear, and its body transmissibility is the closed form
    ///   Y2/R = Kw (Ks + c_min s) / [(m2 s^2 + (c_min + c_sky) s + Ks)(m1 s^2 + c_min s + Ks + Kw)
    ///          - (Ks + c_min s)(Ks + (c_min + c_sky) s)],  s = j 2 pi f,
    /// solved here from the two equations of motion. No published number for a quarter car with
    /// the paper's parameters was found to cite, so this reproduces the published law's closed
    /// form (not a published figure): [`DamperLaw::ActiveSkyhook`] stepped by RK4 and measured by
    /// the sine fit matches it to 1e-4 from 0.5 to 15 Hz (measured: 1.1e-6), and at the body
    /// resonance it gives the comfort gain the skyhook is known for: the body no longer
    /// amplifies the road (measured: the paper's passive peak of 2.98 at 1 Hz falls to 1.00,
    /// its value at 0 Hz, with c_sky = 2500 N s/m, c_min = 300 N s/m).
    #[test]
    fn active_skyhook_matches_its_closed_form_transmissibility() {
        use num_complex::Complex64;
        let p = Params::paper_base_case();
        let (m2, m1, ks, kw) = (
            p.sprung_mass_kg(),
            p.unsprung_mass_kg(),
            p.suspension_stiffness_n_per_m(),
            p.tire_stiffness_n_per_m(),
        );
        let (c_min, c_sky) = (300.0, 2500.0);
        let closed_form = |f_hz: f64| {
            let s = Complex64::new(0.0, 2.0 * std::f64::consts::PI * f_hz);
            // m2 s^2 Y2 = -(Ks + c_min s)(Y2 - Y1) - c_sky s Y2
            // m1 s^2 Y1 = (Ks + c_min s)(Y2 - Y1) + c_sky s Y2 - Kw (Y1 - R)
            let k = ks + c_min * s;
            let (a11, a12) = (m2 * s * s + k + c_sky * s, -k);
            let (a21, a22) = (-k - c_sky * s, m1 * s * s + k + kw);
            // Cramer's rule with right-hand side (0, Kw R), R = 1.
            (-(a12 * kw)) / (a11 * a22 - a12 * a21)
        };
        let law = DamperLaw::ActiveSkyhook {
            sky_damping_n_s_per_m: c_sky,
        };
        let bounds = DamperBounds {
            min_n_s_per_m: c_min,
            max_n_s_per_m: c_min,
        };
        let mut worst: f64 = 0.0;
        for f_hz in [0.5, 1.0, 1.5, 3.0, 8.0, 10.0, 15.0] {
            let run = crate::sim::SineRun {
                amplitude_m: 0.02,
                frequency_hz: f_hz,
                dt_s: 1e-3,
                integrator: Integrator::Rk4,
                settle: crate::sim::Settle::Seconds(60.0),
                cycles: 10,
            };
            let mut m = SemiActiveModel::new(p, law, bounds, 1e-3).unwrap();
            let r = crate::sim::run_sine_stepping(&p, &run, |s| m.step(s), |_, _, _| {}).unwrap();
            let measured = r
                .gains
                .iter()
                .find(|g| g.output == crate::model::Output::SprungDisplacement)
                .unwrap()
                .measured_gain;
            let e = measured / closed_form(f_hz).norm() - 1.0;
            worst = worst.max(e.abs());
            assert!(
                e.abs() < 1e-4,
                "{f_hz} Hz: measured {measured} vs closed form {}",
                closed_form(f_hz).norm()
            );
        }
        let passive_peak =
            crate::model::frequency_response(&p, crate::model::Output::SprungDisplacement, 1.0)
                .norm();
        let sky_peak = (1..=300)
            .map(|i| closed_form(i as f64 * 0.01).norm())
            .fold(0.0, f64::max);
        eprintln!("active skyhook vs its closed form: worst {worst:.1e}; body peak passive {passive_peak:.3}, skyhook {sky_peak:.3}");
        assert!(
            sky_peak < 0.4 * passive_peak,
            "skyhook peak {sky_peak} vs passive {passive_peak}"
        );
    }

    /// A published skyhook figure with its whole setup: the "Passive vs Skyhook" results of the
    /// public repository Ezhilkirthik/Quarter-Car-Suspension-Control-Phase-and-Gain-Margin-
    /// Analysis-Using-Bode-Plots (GitHub; README.md at bf06b318, setup in "Matlab
    /// Manuscript/init_params.m" and "Values_Comparison.m"), a MATLAB/Simulink quarter car
    /// like the paper's: m_s 300 kg, m_u 40 kg, k_s 15000 N/m, c_s 1000 N s/m, k_t 200000 N/m,
    /// a 1 cm road step, skyhook "u = -c_sky * dot(z_s)" beside the passive damper with
    /// c_sky = 2000 N s/m on the body alone (our [`DamperLaw::IdealSkyhook`] with c_min = c_s;
    /// with the actuator's reaction on the wheel, [`DamperLaw::ActiveSkyhook`], the body-mode
    /// damping is 0.680, not 0.70: the source's figures tell the two apart). Its README:
    /// "Peak body acceleration: Passive = 2.061 m/s^2 | Skyhook = 1.882 m/s^2", "Max suspension
    /// travel: Passive = 0.0134 m | Skyhook = 0.0135 m", "Body mode: 0.21 -> 0.70" (damping
    /// ratio). A student project, not a peer-reviewed paper: it is cited because it is the
    /// only stored source giving skyhook-against-passive numbers together with everything
    /// needed to rebuild them (the papers found, Karnopp 1974 and 1995 among them, were
    /// readable only to their first page). Two differences, both covered by the tolerances:
    /// its tyre has 50 N s/m of damping, which this model has not (measured by an independent
    /// SciPy model: the peaks move by under 1.2 %, the damping ratios by under 0.001); its
    /// figures come from Simulink's variable-step log. Its RMS figure (0.289 -> 0.262 m/s^2)
    /// is not used: it is an average over unevenly spaced log samples, not over time.
    /// Measured here: body-mode damping 0.212 -> 0.705, peak acceleration 2.070 -> 1.898 m/s^2
    /// (published 2.061 -> 1.882: +0.4 %, +0.9 %), comfort gain 8.3 % (published 8.7 %), travel
    /// 0.0137 -> 0.0138 m.
    #[test]
    fn ideal_skyhook_reproduces_a_published_step_response() {
        use nalgebra::Matrix4;
        let p = Params::new(300.0, 40.0, 15_000.0, 1000.0, 200_000.0).unwrap();
        let (c_s, c_sky) = (1000.0, 2000.0);
        // Body-mode damping ratio from the eigenvalues of x' = A x, x = [y2, y1, y2', y1'].
        let body_damping_ratio = |c_sky: f64| {
            let (m2, m1, ks, kw) = (300.0, 40.0, 15_000.0, 200_000.0);
            #[rustfmt::skip]
            let a = Matrix4::new(
                0.0, 0.0, 1.0, 0.0,
                0.0, 0.0, 0.0, 1.0,
                -ks / m2, ks / m2, -(c_s + c_sky) / m2, c_s / m2,
                ks / m1, -(ks + kw) / m1, c_s / m1, -c_s / m1,
            );
            let body = a
                .complex_eigenvalues()
                .iter()
                .filter(|l| l.im > 0.0)
                .min_by(|x, y| x.norm().total_cmp(&y.norm()))
                .copied()
                .unwrap();
            -body.re / body.norm()
        };
        let (zeta_passive, zeta_sky) = (body_damping_ratio(0.0), body_damping_ratio(c_sky));
        // The passive matrix is the model's own: its modes agree.
        assert!(
            (zeta_passive
                - crate::model::Modes::of(&p).pairs[0]
                    .damping_ratio()
                    .unwrap())
            .abs()
                < 1e-9
        );
        // 20 s from rest after a 1 cm step at t = 0 (the repository's stop time).
        let dt_s = 1e-4;
        let peaks = |step: &mut dyn FnMut(RoadSpan) -> Outputs| {
            let (mut acc, mut travel) = (0.0f64, 0.0f64);
            for _ in 0..(20.0 / dt_s) as usize {
                let out = step(RoadSpan::constant(0.01));
                acc = acc.max(out.sprung_acceleration_m_per_s2.abs());
                travel = travel.max(out.suspension_travel_m.abs());
            }
            (acc, travel)
        };
        let mut passive = Model::new(p, dt_s, Integrator::Exact).unwrap();
        let (acc_passive, travel_passive) = peaks(&mut |s| passive.step(s));
        let bounds = DamperBounds {
            min_n_s_per_m: c_s,
            max_n_s_per_m: c_s,
        };
        let mut sky = SemiActiveModel::new(
            p,
            DamperLaw::IdealSkyhook {
                sky_damping_n_s_per_m: c_sky,
            },
            bounds,
            dt_s,
        )
        .unwrap();
        let (acc_sky, travel_sky) = peaks(&mut |s| sky.step(s));
        let gain = 1.0 - acc_sky / acc_passive;
        eprintln!(
            "published step response: body damping {zeta_passive:.3} -> {zeta_sky:.3}, peak acceleration {acc_passive:.3} -> {acc_sky:.3} m/s^2 (gain {:.1} %), travel {travel_passive:.4} -> {travel_sky:.4} m",
            gain * 100.0
        );
        assert!(
            (zeta_passive - 0.21).abs() < 0.005 && (zeta_sky - 0.70).abs() < 0.01,
            "damping {zeta_passive} -> {zeta_sky}"
        );
        assert!(
            (acc_passive / 2.061 - 1.0).abs() < 0.02,
            "passive peak {acc_passive}"
        );
        assert!(
            (acc_sky / 1.882 - 1.0).abs() < 0.02,
            "skyhook peak {acc_sky}"
        );
        assert!(
            (gain - (1.0 - 1.882 / 2.061)).abs() < 0.01,
            "comfort gain {gain}"
        );
        assert!(
            (travel_passive / 0.0134 - 1.0).abs() < 0.04
                && (travel_sky / 0.0135 - 1.0).abs() < 0.04,
            "travel {travel_passive} -> {travel_sky}"
        );
    }

    /// A published skyhook figure: Karnopp, Crosby & Harwood, "Vibration Control Using
    /// Semi-Active Force Generators", ASME J. Eng. Ind. 96 (1974) 619-626, abstract: "Computer
    /// simulation studies show that performance comparable to that of fully active vibration
    /// control systems can be achieved with the semi-active type of device" (the skyhook
    /// damper; see also Karnopp, "Active and Semi-Active Vibration Isolation", ASME J. Mech.
    /// Des. 117 (1995) 177-185).
    /// Reproduced on an ISO 8608 class C road at 20 m/s, paper's car (1 Hz): the clipped
    /// skyhook (c in 0 .. 20000 N s/m, c_sky = 2500 N s/m) reaches the active skyhook's
    /// Wk-weighted RMS acceleration within 5 % (measured: 1.4 % better), and both improve on
    /// the paper's passive base case (20 % damping) by more than 20 % (measured: 25 %).
    #[test]
    fn semi_active_skyhook_nearly_matches_the_active_skyhook() {
        let dt_s = 1e-3;
        let p = Params::paper_base_case();
        let road = Iso8608::new(RoughnessClass::C, 20.0, 9).unwrap();
        let sim = crate::optimize::SimulatedRoad::new(&road, dt_s, 150.0, 10.0).unwrap();
        let passive = sim
            .passive_metrics(&p)
            .unwrap()
            .wk_rms_sprung_acceleration_m_per_s2;
        let wk = |law: DamperLaw, bounds: DamperBounds| {
            let mut m = SemiActiveModel::new(p, law, bounds, dt_s).unwrap();
            sim.run(&p, |s| m.step(s))
                .unwrap()
                .wk_rms_sprung_acceleration_m_per_s2
        };
        let semi = wk(
            DamperLaw::Skyhook {
                sky_damping_n_s_per_m: 2500.0,
            },
            DamperBounds {
                min_n_s_per_m: 0.0,
                max_n_s_per_m: 20_000.0,
            },
        );
        let active = wk(
            DamperLaw::ActiveSkyhook {
                sky_damping_n_s_per_m: 2500.0,
            },
            DamperBounds {
                min_n_s_per_m: 0.0,
                max_n_s_per_m: 0.0,
            },
        );
        eprintln!("Wk RMS: passive {passive:.4}, semi-active skyhook {semi:.4}, active skyhook {active:.4} m/s^2");
        assert!(
            (semi / active - 1.0).abs() < 0.05,
            "semi-active {semi} vs active {active}"
        );
        assert!(
            semi < 0.8 * passive && active < 0.8 * passive,
            "passive {passive}"
        );
    }
}
