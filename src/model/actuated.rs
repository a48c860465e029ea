//! Closed-loop suspensions: the damper's force or coefficient comes from outside the model (a
//! controller or a damper test bench in the loop, INTERFACE.md "Closing the loop"), as an input
//! of the step, held over the whole step (zero-order hold).
//!
//! The three kinds ([`ClosedLoop`]), with u the input of the step:
//! - `active`: the spring Ks, the passive damper C, and a force u between the masses (+u on the
//!   body, -u on the wheel);
//! - `semi_active`: the spring Ks and a damper of coefficient u, clipped to
//!   [`min_damping`, `max_damping`];
//! - `damper_in_loop`: the spring Ks and the force u as the whole damper force (what a bench
//!   measures on a real damper).
//!
//! [`Actuation::Fallback`] (no command, or a stale one) is the passive car: u = 0 in `active`,
//! the damper C in `semi_active` and `damper_in_loop`.
//!
//! **Stepping.** `active` and `damper_in_loop` are linear in the state with a known input, so
//! they step by the exact discretisation of x' = A x + B r + E u (E = [0, 0, 1/m2, -1/m1]),
//! the road quadratic over the step as in [`super::Integrator::Exact`] and u held:
//! x' = phi x + gamma [r0, r_mid, r1] + e_u u, all from one matrix exponential made at
//! construction. `damper_in_loop`'s fallback is the passive exact model itself, bit for bit.
//! In `semi_active` the damper force c (y2' - y1') is a product of input and state; with c
//! changing every step an exact step would need a matrix exponential per step, so it steps by
//! RK4 with c held over the step, and construction checks that RK4 is stable for every
//! damping it can be given (the bounds, points between them, and the fallback C).
//!
//! A state's accelerations are those at the end of its step with the step's input held.
//! Stepping never allocates and is deterministic: the same inputs give the same bits.

use nalgebra::{Matrix4, Matrix4x3, Vector3, Vector4};

/// Age [s] (ROS time) beyond which the latest actuator command is stale and the closed loop
/// falls back to the passive car. Here, beside the fallback it selects, so the node, the
/// recorder and the replay read it without importing each other.
pub const COMMAND_TIMEOUT: &str = "command_timeout";

/// `command_timeout`'s default [s] (INTERFACE.md).
pub const COMMAND_TIMEOUT_DEFAULT_S: f64 = 0.05;

use super::stepper::{check_stability, exact_with_input};
use super::{state_space, DamperBounds, Integrator, Model, ModelError, Outputs, Params, RoadSpan};
use super::{State, SuspensionMode};

/// Which closed loop: what the command's value means.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ClosedLoop {
    /// Ks, C and the command's force between the masses.
    Active,
    /// Ks and a damper whose coefficient is the command's damping, clipped to the bounds.
    SemiActive {
        /// The damper's least and most damping.
        bounds: DamperBounds,
    },
    /// Ks and the command's force as the whole damper force.
    DamperInLoop,
}

impl ClosedLoop {
    /// The `suspension_mode` value: `active`, `semi_active` or `damper_in_loop`.
    pub fn name(&self) -> &'static str {
        match self {
            ClosedLoop::Active => "active",
            ClosedLoop::SemiActive { .. } => "semi_active",
            ClosedLoop::DamperInLoop => "damper_in_loop",
        }
    }

    /// Checks the field of a command this kind uses (the others are ignored): a force must be
    /// finite, a damping finite and at least 0. The error names the field and the value.
    pub fn check_command(&self, force_n: f64, damping_n_s_per_m: f64) -> Result<(), ModelError> {
        match self {
            ClosedLoop::Active | ClosedLoop::DamperInLoop if !force_n.is_finite() => {
                Err(ModelError::InvalidCommand {
                    field: "force",
                    value: force_n,
                    rule: "must be finite",
                })
            }
            ClosedLoop::SemiActive { .. }
                if !(damping_n_s_per_m.is_finite() && damping_n_s_per_m >= 0.0) =>
            {
                Err(ModelError::InvalidCommand {
                    field: "damping",
                    value: damping_n_s_per_m,
                    rule: "must be finite and at least 0",
                })
            }
            _ => Ok(()),
        }
    }
}

/// The actuator's input over one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Actuation {
    /// No command in force (none yet, or the latest is stale): the passive car.
    Fallback,
    /// A command's values (checked with [`ClosedLoop::check_command`]); the mode picks one.
    Command {
        /// Force between the masses [N] (`active`, `damper_in_loop`).
        force_n: f64,
        /// Damping coefficient [N s/m] (`semi_active`, clipped to the bounds).
        damping_n_s_per_m: f64,
    },
}

/// What is held over the step once the mode has read the actuation.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Held {
    /// The force [N] through the forced linear step.
    Force(f64),
    /// The passive exact model (`damper_in_loop`'s fallback).
    Passive,
    /// The damping [N s/m], RK4.
    Damping(f64),
}

/// A quarter car whose damper is closed through an actuator command. Stepping never allocates.
#[derive(Debug, Clone)]
pub struct ActuatedModel {
    params: Params,
    kind: ClosedLoop,
    dt_s: f64,
    /// x' = A x + B r + E u: A with C (`active`) or without a damper (`damper_in_loop`).
    a: Matrix4<f64>,
    b: Vector4<f64>,
    e: Vector4<f64>,
    phi: Matrix4<f64>,
    gamma: Matrix4x3<f64>,
    e_u: Vector4<f64>,
    /// The passive car (the fallback of `damper_in_loop`), its state kept equal to `x` while it
    /// steps.
    passive: Model,
    x: Vector4<f64>,
    held: Held,
}

impl ActuatedModel {
    /// A model at rest. Fails when the step is not positive and finite, the bounds are invalid,
    /// or (in `semi_active`) RK4 is unstable at the step for a damping it can be given.
    pub fn new(params: Params, kind: ClosedLoop, dt_s: f64) -> Result<Self, ModelError> {
        check_stability(&params, dt_s, Integrator::Exact)?;
        if let ClosedLoop::SemiActive { bounds } = kind {
            check_semi_active(&params, &bounds, dt_s)?;
        }
        let linear = match kind {
            ClosedLoop::DamperInLoop => params.with("suspension_damping", 0.0)?,
            _ => params,
        };
        let (a, b) = state_space(&linear);
        let e = Vector4::new(
            0.0,
            0.0,
            1.0 / params.sprung_mass_kg(),
            -1.0 / params.unsprung_mass_kg(),
        );
        let (phi, gamma, e_u) = exact_with_input(&a, &b, &e, dt_s);
        let mut m = Self {
            params,
            kind,
            dt_s,
            a,
            b,
            e,
            phi,
            gamma,
            e_u,
            passive: Model::new(params, dt_s, Integrator::Exact)?,
            x: Vector4::zeros(),
            held: Held::Passive,
        };
        m.held = m.resolve(Actuation::Fallback);
        Ok(m)
    }

    /// What the mode holds over a step for this actuation.
    #[inline]
    fn resolve(&self, u: Actuation) -> Held {
        match (self.kind, u) {
            (ClosedLoop::Active, Actuation::Fallback) => Held::Force(0.0),
            (ClosedLoop::DamperInLoop, Actuation::Fallback) => Held::Passive,
            (ClosedLoop::Active | ClosedLoop::DamperInLoop, Actuation::Command { force_n, .. }) => {
                Held::Force(force_n)
            }
            (ClosedLoop::SemiActive { .. }, Actuation::Fallback) => {
                Held::Damping(self.params.suspension_damping_n_s_per_m())
            }
            (
                ClosedLoop::SemiActive { bounds },
                Actuation::Command {
                    damping_n_s_per_m, ..
                },
            ) => Held::Damping(bounds.clamp(damping_n_s_per_m)),
        }
    }

    #[inline]
    fn derivative(&self, x: &Vector4<f64>, r_m: f64, c: f64) -> Vector4<f64> {
        let p = &self.params;
        let spring_n = p.suspension_stiffness_n_per_m() * (x[0] - x[1]);
        let damper_n = c * (x[2] - x[3]);
        let tire_n = p.tire_stiffness_n_per_m() * (x[1] - r_m);
        Vector4::new(
            x[2],
            x[3],
            (-spring_n - damper_n) / p.sprung_mass_kg(),
            (spring_n + damper_n - tire_n) / p.unsprung_mass_kg(),
        )
    }

    /// Advances one step over the road span with the actuation held over it, and returns the
    /// outputs at the step's end.
    #[inline]
    pub fn step(&mut self, road: RoadSpan, u: Actuation) -> Outputs {
        self.held = self.resolve(u);
        match self.held {
            Held::Force(f) => {
                self.x = self.phi * self.x
                    + self.gamma * Vector3::new(road.start_m, road.mid_m, road.end_m)
                    + self.e_u * f;
            }
            Held::Passive => {
                self.passive.set_state(State::from_vector(&self.x));
                self.passive.step(road);
                self.x = self.passive.state().to_vector();
            }
            Held::Damping(c) => {
                let h = self.dt_s;
                let k1 = self.derivative(&self.x, road.start_m, c);
                let k2 = self.derivative(&(self.x + k1 * (0.5 * h)), road.mid_m, c);
                let k3 = self.derivative(&(self.x + k2 * (0.5 * h)), road.mid_m, c);
                let k4 = self.derivative(&(self.x + k3 * h), road.end_m, c);
                self.x += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
            }
        }
        self.outputs(road.end_m)
    }

    /// The outputs of the current state with the road at `road_m` and the last step's input.
    pub fn outputs(&self, road_m: f64) -> Outputs {
        let x = &self.x;
        let dx = match self.held {
            Held::Force(f) => {
                let accel = self.a.fixed_rows::<2>(2) * x
                    + self.b.fixed_rows::<2>(2) * road_m
                    + self.e.fixed_rows::<2>(2) * f;
                Vector4::new(x[2], x[3], accel[0], accel[1])
            }
            Held::Passive => {
                let mut passive = self.passive.clone();
                passive.set_state(State::from_vector(x));
                return passive.outputs(road_m);
            }
            Held::Damping(c) => self.derivative(x, road_m, c),
        };
        Outputs::from_state(x, &dx, road_m)
    }

    /// The force [N] the damper (with the actuator) put on the body over the last step, at the
    /// step's end state: the held force in `active` (beside C) and `damper_in_loop`, -c v_rel
    /// in `semi_active` and the passive fallback.
    pub fn applied(&self) -> (f64, f64) {
        let v_rel = self.x[2] - self.x[3];
        match self.held {
            Held::Force(f) => (f, f64::NAN),
            Held::Passive => {
                let c = self.params.suspension_damping_n_s_per_m();
                (-c * v_rel, c)
            }
            Held::Damping(c) => (-c * v_rel, c),
        }
    }

    /// The current state.
    pub fn state(&self) -> State {
        State::from_vector(&self.x)
    }

    /// Puts the model at a given state.
    pub fn set_state(&mut self, state: State) {
        self.x = state.to_vector();
    }

    /// The parameters.
    pub fn params(&self) -> &Params {
        &self.params
    }

    /// The kind of loop.
    pub fn kind(&self) -> ClosedLoop {
        self.kind
    }

    /// The step [s].
    pub fn dt_s(&self) -> f64 {
        self.dt_s
    }

    /// The integrator of the commanded step (RK4 in `semi_active`, exact otherwise).
    pub fn integrator(&self) -> Integrator {
        match self.kind {
            ClosedLoop::SemiActive { .. } => Integrator::Rk4,
            _ => Integrator::Exact,
        }
    }
}

/// RK4 with a held damping must be stable for every damping a `semi_active` command can give:
/// the bounds and points between them (stability need not be monotone in c), and the fallback
/// C. The error names the damping and the largest stable step with it.
fn check_semi_active(params: &Params, bounds: &DamperBounds, dt_s: f64) -> Result<(), ModelError> {
    bounds.check()?;
    const POINTS: usize = 16;
    let (lo, hi) = (bounds.min_n_s_per_m, bounds.max_n_s_per_m);
    let between = (0..=POINTS).map(|i| lo + (hi - lo) * i as f64 / POINTS as f64);
    for c in between.chain([params.suspension_damping_n_s_per_m()]) {
        Model::new(params.with("suspension_damping", c)?, dt_s, Integrator::Rk4).map_err(|e| {
            match e {
                ModelError::UnstableStep {
                    dt_s,
                    max_stable_dt_s,
                    ..
                } => ModelError::UnstableDamper {
                    damping_n_s_per_m: c,
                    dt_s,
                    max_stable_dt_s,
                },
                e => e,
            }
        })?;
    }
    Ok(())
}

impl From<ClosedLoop> for SuspensionMode {
    fn from(kind: ClosedLoop) -> Self {
        SuspensionMode::ClosedLoop(kind)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Suspension;
    use crate::road::{self, Sine};

    const DT_S: f64 = 1e-3;

    fn bounds() -> DamperBounds {
        DamperBounds {
            min_n_s_per_m: 200.0,
            max_n_s_per_m: 4000.0,
        }
    }

    fn force(f: f64) -> Actuation {
        Actuation::Command {
            force_n: f,
            damping_n_s_per_m: f64::NAN,
        }
    }

    fn damping(c: f64) -> Actuation {
        Actuation::Command {
            force_n: f64::NAN,
            damping_n_s_per_m: c,
        }
    }

    /// An independent reference: RK4 on the continuous equations at `DT_S / sub`, the input
    /// held, the road linear over each fine substep (from a quadratic through the span).
    fn fine_rk4(
        p: &Params,
        x0: [f64; 4],
        steps: &[(RoadSpan, f64, f64)], // (road, force between masses [N], damping [N s/m])
        sub: usize,
    ) -> Vec<[f64; 4]> {
        let (m2, m1) = (p.sprung_mass_kg(), p.unsprung_mass_kg());
        let (ks, kw) = (p.suspension_stiffness_n_per_m(), p.tire_stiffness_n_per_m());
        let f = |x: [f64; 4], r: f64, u: f64, c: f64| {
            let between = -ks * (x[0] - x[1]) - c * (x[2] - x[3]) + u;
            [x[2], x[3], between / m2, (-between - kw * (x[1] - r)) / m1]
        };
        let add = |x: [f64; 4], k: [f64; 4], s: f64| std::array::from_fn(|i| x[i] + k[i] * s);
        let mut x = x0;
        let mut out = Vec::new();
        for (span, u, c) in steps {
            let road = |t: f64| {
                // The quadratic through (0, start), (1/2, mid), (1, end) in units of the step.
                let (a, m, b) = (span.start_m, span.mid_m, span.end_m);
                a * (1.0 - t) * (1.0 - 2.0 * t) + 4.0 * m * t * (1.0 - t) + b * t * (2.0 * t - 1.0)
            };
            let h = DT_S / sub as f64;
            for j in 0..sub {
                let t = j as f64 / sub as f64;
                let dt = 1.0 / sub as f64;
                let k1 = f(x, road(t), *u, *c);
                let k2 = f(add(x, k1, 0.5 * h), road(t + 0.5 * dt), *u, *c);
                let k3 = f(add(x, k2, 0.5 * h), road(t + 0.5 * dt), *u, *c);
                let k4 = f(add(x, k3, h), road(t + dt), *u, *c);
                x = std::array::from_fn(|i| {
                    x[i] + (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]) * (h / 6.0)
                });
            }
            out.push(x);
        }
        out
    }

    fn as_array(s: State) -> [f64; 4] {
        [
            s.sprung_displacement_m,
            s.unsprung_displacement_m,
            s.sprung_velocity_m_per_s,
            s.unsprung_velocity_m_per_s,
        ]
    }

    #[test]
    fn a_constant_force_settles_at_the_static_deflection() {
        // Static balance with +F on the body, -F on the wheel: Ks (y2 - y1) = F, Kw y1 = 0.
        let p = Params::paper_base_case();
        let f_n = 150.0;
        let mut m = ActuatedModel::new(p, ClosedLoop::Active, DT_S).unwrap();
        let mut out = Outputs::default();
        for _ in 0..30_000 {
            out = m.step(RoadSpan::constant(0.0), force(f_n));
        }
        let travel_m = f_n / p.suspension_stiffness_n_per_m();
        assert!(
            (out.sprung_displacement_m - travel_m).abs() < 1e-12,
            "{out:?}"
        );
        assert!(out.unsprung_displacement_m.abs() < 1e-12);
        assert!(out.sprung_acceleration_m_per_s2.abs() < 1e-9);
    }

    #[test]
    fn forced_steps_match_an_independent_fine_integration() {
        let p = Params::paper_base_case();
        let sine = Sine::paper_default();
        // A force that changes every step (held over it), as a controller's would.
        let steps: Vec<(RoadSpan, f64)> = (0..2000u64)
            .map(|k| {
                let u = 300.0 * (0.013 * k as f64).sin() + 50.0 * ((k % 7) as f64 - 3.0);
                (road::span(&sine, k, DT_S), u)
            })
            .collect();
        let c = p.suspension_damping_n_s_per_m();
        for (kind, c_ref) in [(ClosedLoop::Active, c), (ClosedLoop::DamperInLoop, 0.0)] {
            let mut m = ActuatedModel::new(p, kind, DT_S).unwrap();
            let reference = fine_rk4(
                &p,
                [0.0; 4],
                &steps
                    .iter()
                    .map(|&(s, u)| (s, u, c_ref))
                    .collect::<Vec<_>>(),
                50,
            );
            let mut worst: f64 = 0.0;
            for ((span, u), want) in steps.iter().zip(&reference) {
                m.step(*span, force(*u));
                let got = as_array(m.state());
                for i in 0..4 {
                    worst = worst.max((got[i] - want[i]).abs());
                }
            }
            eprintln!(
                "{}: exact vs fine RK4, worst state difference {worst:e}",
                kind.name()
            );
            assert!(worst < 1e-11, "{}: {worst:e}", kind.name());
        }
    }

    #[test]
    fn commanded_damping_is_held_clipped_and_matches_a_fine_integration() {
        let p = Params::paper_base_case();
        let sine = Sine::paper_default();
        let kind = ClosedLoop::SemiActive { bounds: bounds() };
        let commanded: Vec<f64> = (0..2000u64)
            .map(|k| 2500.0 + 2500.0 * (0.01 * k as f64).sin())
            .collect();
        let mut m = ActuatedModel::new(p, kind, DT_S).unwrap();
        let steps: Vec<(RoadSpan, f64, f64)> = commanded
            .iter()
            .enumerate()
            .map(|(k, c)| {
                (
                    road::span(&sine, k as u64, DT_S),
                    0.0,
                    c.clamp(200.0, 4000.0),
                )
            })
            .collect();
        let reference = fine_rk4(&p, [0.0; 4], &steps, 50);
        let mut worst: f64 = 0.0;
        for ((span, _, c_clipped), (want, c)) in steps.iter().zip(reference.iter().zip(&commanded))
        {
            m.step(*span, damping(*c));
            assert_eq!(m.applied().1, *c_clipped);
            let got = as_array(m.state());
            for i in 0..4 {
                worst = worst.max((got[i] - want[i]).abs());
            }
        }
        eprintln!("semi_active: RK4 at 1 ms vs fine RK4, worst state difference {worst:e}");
        // RK4's own error at 1 ms on velocities of about 0.1 m/s (measured 6.4e-9).
        assert!(worst < 2e-8, "{worst:e}");
    }

    #[test]
    fn the_fallback_is_the_passive_car() {
        let p = Params::paper_base_case();
        let sine = Sine::paper_default();
        let mut passive = Model::new(p, DT_S, Integrator::Exact).unwrap();
        let mut dil = ActuatedModel::new(p, ClosedLoop::DamperInLoop, DT_S).unwrap();
        let mut active = ActuatedModel::new(p, ClosedLoop::Active, DT_S).unwrap();
        let kind = ClosedLoop::SemiActive { bounds: bounds() };
        let mut semi = ActuatedModel::new(p, kind, DT_S).unwrap();
        let mut rk4 = Model::new(p, DT_S, Integrator::Rk4).unwrap();
        for k in 0..3000 {
            let span = road::span(&sine, k, DT_S);
            let want = passive.step(span);
            // damper_in_loop falls back to the passive exact model itself, bit for bit.
            assert_eq!(dil.step(span, Actuation::Fallback), want);
            // active with no force: the same system through another matrix exponential.
            let a = active.step(span, Actuation::Fallback);
            assert!((a.sprung_displacement_m - want.sprung_displacement_m).abs() < 1e-14);
            assert!(
                (a.sprung_acceleration_m_per_s2 - want.sprung_acceleration_m_per_s2).abs() < 1e-11
            );
            // semi_active: the damper C by RK4.
            let s = semi.step(span, Actuation::Fallback);
            let r = rk4.step(span);
            assert!((s.sprung_displacement_m - r.sprung_displacement_m).abs() < 1e-15);
        }
    }

    #[test]
    fn a_passive_force_answered_one_step_late_is_nearly_the_passive_car() {
        // A bench answering f = -C (y2' - y1') from the state it last saw: one step of delay.
        let p = Params::paper_base_case();
        let c = p.suspension_damping_n_s_per_m();
        let sine = Sine::paper_default();
        let mut passive = Model::new(p, DT_S, Integrator::Exact).unwrap();
        let mut dil = ActuatedModel::new(p, ClosedLoop::DamperInLoop, DT_S).unwrap();
        let (mut worst, mut peak): (f64, f64) = (0.0, 0.0);
        let mut f_n = 0.0;
        for k in 0..5000 {
            let span = road::span(&sine, k, DT_S);
            let want = passive.step(span);
            let got = dil.step(span, force(f_n));
            f_n = -c * (got.sprung_velocity_m_per_s - got.unsprung_velocity_m_per_s);
            worst = worst.max((got.sprung_displacement_m - want.sprung_displacement_m).abs());
            peak = peak.max(want.sprung_displacement_m.abs());
        }
        assert!(worst < 5e-3 * peak, "worst {worst:e} of peak {peak:e}");
    }

    #[test]
    fn every_damping_semi_active_can_be_given_is_checked_for_rk4_stability() {
        let p = Params::paper_base_case();
        let wild = DamperBounds {
            min_n_s_per_m: 200.0,
            max_n_s_per_m: 1e7,
        };
        let err = ActuatedModel::new(p, ClosedLoop::SemiActive { bounds: wild }, DT_S).unwrap_err();
        assert!(matches!(err, ModelError::UnstableDamper { .. }), "{err}");
        // A fallback C that RK4 cannot step is refused too.
        let c_wild = p.with("suspension_damping", 1e7).unwrap();
        let err = ActuatedModel::new(c_wild, ClosedLoop::SemiActive { bounds: bounds() }, DT_S)
            .unwrap_err();
        assert!(err.to_string().contains("10000000"), "{err}");
        // Active and damper_in_loop step exactly: any damping and force is stable.
        ActuatedModel::new(c_wild, ClosedLoop::Active, DT_S).unwrap();
    }

    #[test]
    fn commands_are_checked_by_the_field_the_mode_uses() {
        let semi = ClosedLoop::SemiActive { bounds: bounds() };
        assert!(ClosedLoop::Active.check_command(f64::NAN, 0.0).is_err());
        assert!(ClosedLoop::DamperInLoop
            .check_command(f64::INFINITY, 0.0)
            .is_err());
        assert!(ClosedLoop::Active.check_command(10.0, f64::NAN).is_ok());
        let err = semi.check_command(0.0, -1.0).unwrap_err();
        assert!(err.to_string().contains("damping = -1"), "{err}");
        assert!(semi.check_command(f64::NAN, f64::INFINITY).is_err());
        assert!(semi.check_command(f64::NAN, 1e9).is_ok());
    }

    #[test]
    fn a_suspension_switches_into_and_out_of_closed_loops_keeping_its_state() {
        let p = Params::paper_base_case();
        let sine = Sine::paper_default();
        let mut s = Suspension::new(p, SuspensionMode::Passive, DT_S, Integrator::Exact).unwrap();
        let run = |s: &mut Suspension, from: u64, u: Actuation| {
            let mut bits = Vec::new();
            for k in from..from + 500 {
                let o = s.step_with(road::span(&sine, k, DT_S), u);
                bits.push(o.sprung_acceleration_m_per_s2.to_bits());
            }
            bits
        };
        let both = Actuation::Command {
            force_n: 20.0,
            damping_n_s_per_m: 900.0,
        };
        let mut all = Vec::new();
        for (i, kind) in [
            ClosedLoop::Active,
            ClosedLoop::SemiActive { bounds: bounds() },
            ClosedLoop::DamperInLoop,
        ]
        .into_iter()
        .enumerate()
        {
            let before = s.state();
            s.reconfigure(p, kind.into()).unwrap();
            assert_eq!(
                (s.state(), s.mode()),
                (before, SuspensionMode::ClosedLoop(kind))
            );
            all.extend(run(&mut s, i as u64 * 500, both));
        }
        s.reconfigure(p, SuspensionMode::Passive).unwrap();
        assert!(s.state().sprung_displacement_m.is_finite());
        // Deterministic: the same sequence again gives the same bits.
        let mut again =
            Suspension::new(p, SuspensionMode::Passive, DT_S, Integrator::Exact).unwrap();
        let mut all2 = Vec::new();
        for (i, kind) in [
            ClosedLoop::Active,
            ClosedLoop::SemiActive { bounds: bounds() },
            ClosedLoop::DamperInLoop,
        ]
        .into_iter()
        .enumerate()
        {
            again.reconfigure(p, kind.into()).unwrap();
            all2.extend(run(&mut again, i as u64 * 500, both));
        }
        assert_eq!(all, all2);
    }
}
