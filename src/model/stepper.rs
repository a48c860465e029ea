//! Fixed-step integration of the quarter car.
//!
//! Both integrators take the road at the start, the middle and the end of each step
//! ([`RoadSpan`]):
//! - [`Integrator::Exact`] (the default) is the exact discretisation of the state-space model
//!   for a road that is quadratic over the step through those three values: a second-order hold
//!   that does not lag (a zero-order hold lags half a step; FIELD_NOTES.md) and whose droop is
//!   third order in the step. It is stable for any step. The matrices come from one matrix
//!   exponential, computed when the parameters or the step change, never per step.
//! - [`Integrator::Rk4`] is the classic fourth-order Runge-Kutta scheme, with the same three road
//!   values at its stages. It is stable only up to a step set by the fastest eigenvalue, which
//!   [`Model::new`] checks.

use nalgebra::{Matrix3, Matrix4, Matrix4x3, SMatrix, Vector3, Vector4};
use num_complex::Complex64;

use super::{state_space, ModelError, Params};

/// The integration scheme.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Integrator {
    /// Exact discretisation with a second-order (quadratic) hold on the road.
    #[default]
    Exact,
    /// Classic fourth-order Runge-Kutta.
    Rk4,
}

impl Integrator {
    /// The name used on the command line and in messages.
    pub fn name(&self) -> &'static str {
        match self {
            Integrator::Exact => "exact",
            Integrator::Rk4 => "rk4",
        }
    }
}

/// The road displacement [m] at the start, the middle and the end of a step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RoadSpan {
    /// r at the start of the step [m].
    pub start_m: f64,
    /// r at the middle of the step [m].
    pub mid_m: f64,
    /// r at the end of the step [m].
    pub end_m: f64,
}

impl RoadSpan {
    /// A road that stays at `r_m` over the step.
    pub fn constant(r_m: f64) -> Self {
        Self {
            start_m: r_m,
            mid_m: r_m,
            end_m: r_m,
        }
    }

    /// Whether all three values are finite.
    pub fn is_finite(&self) -> bool {
        self.start_m.is_finite() && self.mid_m.is_finite() && self.end_m.is_finite()
    }
}

/// The state x = [y2, y1, y2', y1'] in [m, m, m/s, m/s].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct State {
    /// y2 [m].
    pub sprung_displacement_m: f64,
    /// y1 [m].
    pub unsprung_displacement_m: f64,
    /// y2' [m/s].
    pub sprung_velocity_m_per_s: f64,
    /// y1' [m/s].
    pub unsprung_velocity_m_per_s: f64,
}

impl State {
    pub(super) fn to_vector(self) -> Vector4<f64> {
        Vector4::new(
            self.sprung_displacement_m,
            self.unsprung_displacement_m,
            self.sprung_velocity_m_per_s,
            self.unsprung_velocity_m_per_s,
        )
    }

    pub(super) fn from_vector(x: &Vector4<f64>) -> Self {
        Self {
            sprung_displacement_m: x[0],
            unsprung_displacement_m: x[1],
            sprung_velocity_m_per_s: x[2],
            unsprung_velocity_m_per_s: x[3],
        }
    }
}

/// Everything QuarterCarState carries about one step, at the step's end.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Outputs {
    /// r [m].
    pub road_displacement_m: f64,
    /// y2 [m].
    pub sprung_displacement_m: f64,
    /// y1 [m].
    pub unsprung_displacement_m: f64,
    /// y2' [m/s].
    pub sprung_velocity_m_per_s: f64,
    /// y1' [m/s].
    pub unsprung_velocity_m_per_s: f64,
    /// y2'' [m/s^2].
    pub sprung_acceleration_m_per_s2: f64,
    /// y1'' [m/s^2].
    pub unsprung_acceleration_m_per_s2: f64,
    /// y2 - y1 [m].
    pub suspension_travel_m: f64,
    /// y1 - r [m].
    pub tire_deflection_m: f64,
}

impl Outputs {
    /// The outputs of state x = [y2, y1, y2', y1'] with its derivative `dx` and the road at
    /// `road_m`.
    pub(crate) fn from_state(x: &Vector4<f64>, dx: &Vector4<f64>, road_m: f64) -> Self {
        Outputs {
            road_displacement_m: road_m,
            sprung_displacement_m: x[0],
            unsprung_displacement_m: x[1],
            sprung_velocity_m_per_s: x[2],
            unsprung_velocity_m_per_s: x[3],
            sprung_acceleration_m_per_s2: dx[2],
            unsprung_acceleration_m_per_s2: dx[3],
            suspension_travel_m: x[0] - x[1],
            tire_deflection_m: x[1] - road_m,
        }
    }

    /// Whether every value is finite (a non-finite state is flagged, never a panic).
    pub fn is_finite(&self) -> bool {
        [
            self.road_displacement_m,
            self.sprung_displacement_m,
            self.unsprung_displacement_m,
            self.sprung_velocity_m_per_s,
            self.unsprung_velocity_m_per_s,
            self.sprung_acceleration_m_per_s2,
            self.unsprung_acceleration_m_per_s2,
            self.suspension_travel_m,
            self.tire_deflection_m,
        ]
        .iter()
        .all(|v| v.is_finite())
    }
}

/// Precomputed per (parameters, step, integrator): nothing here changes during stepping.
#[derive(Debug, Clone, Copy)]
struct Discretisation {
    a: Matrix4<f64>,
    b: Vector4<f64>,
    /// Exact: x' = phi x + gamma [r_start, r_mid, r_end].
    phi: Matrix4<f64>,
    gamma: Matrix4x3<f64>,
}

/// The coefficients of one exact step, row-major. [`Model::step`] computes every row of a
/// matrix-vector product as nalgebra's gemv does, a sum in column order:
/// `((m[i][0] x0 + m[i][1] x1) + m[i][2] x2) + m[i][3] x3`; the state row is the `phi` row sum
/// plus the `gamma` row sum, an acceleration the `accel_a` row sum plus `accel_b[i] r_end`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct ExactCoefficients {
    /// x' = phi x + gamma [r_start, r_mid, r_end].
    pub phi: [[f64; 4]; 4],
    pub gamma: [[f64; 3]; 4],
    /// The acceleration rows of x' = A x + B r: [y2'', y1''] = accel_a x + accel_b r.
    pub accel_a: [[f64; 4]; 2],
    pub accel_b: [f64; 2],
}

/// A quarter car stepping at a fixed step. It owns its state; stepping never allocates.
#[derive(Debug, Clone)]
pub struct Model {
    params: Params,
    dt_s: f64,
    integrator: Integrator,
    disc: Discretisation,
    x: Vector4<f64>,
}

impl Model {
    /// A model at rest (static equilibrium) with these parameters, step and integrator. Fails
    /// when the step is not positive and finite, or too large for the integrator to be stable.
    pub fn new(params: Params, dt_s: f64, integrator: Integrator) -> Result<Self, ModelError> {
        let disc = discretise(&params, dt_s, integrator)?;
        Ok(Self {
            params,
            dt_s,
            integrator,
            disc,
            x: Vector4::zeros(),
        })
    }

    /// Advances one step over the given road and returns the outputs at the step's end.
    #[inline]
    pub fn step(&mut self, road: RoadSpan) -> Outputs {
        let d = &self.disc;
        self.x = match self.integrator {
            Integrator::Exact => {
                d.phi * self.x + d.gamma * Vector3::new(road.start_m, road.mid_m, road.end_m)
            }
            Integrator::Rk4 => {
                let h = self.dt_s;
                let f = |x: &Vector4<f64>, r: f64| d.a * x + d.b * r;
                let k1 = f(&self.x, road.start_m);
                let k2 = f(&(self.x + k1 * (0.5 * h)), road.mid_m);
                let k3 = f(&(self.x + k2 * (0.5 * h)), road.mid_m);
                let k4 = f(&(self.x + k3 * h), road.end_m);
                self.x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0)
            }
        };
        self.outputs(road.end_m)
    }

    /// The exact discretisation's coefficients, for a stepper that advances many models at once
    /// with the same operations in the same order (`sim::sweep_lanes`); `None` under RK4.
    pub(crate) fn exact_coefficients(&self) -> Option<ExactCoefficients> {
        if self.integrator != Integrator::Exact {
            return None;
        }
        let d = &self.disc;
        Some(ExactCoefficients {
            phi: std::array::from_fn(|i| std::array::from_fn(|j| d.phi[(i, j)])),
            gamma: std::array::from_fn(|i| std::array::from_fn(|j| d.gamma[(i, j)])),
            accel_a: std::array::from_fn(|i| std::array::from_fn(|j| d.a[(i + 2, j)])),
            accel_b: std::array::from_fn(|i| d.b[i + 2]),
        })
    }

    /// The outputs of the current state with the road at `road_m`.
    pub fn outputs(&self, road_m: f64) -> Outputs {
        // Only the acceleration rows of x' = A x + B r are new (the others are the velocities).
        let accel =
            self.disc.a.fixed_rows::<2>(2) * self.x + self.disc.b.fixed_rows::<2>(2) * road_m;
        let dx = Vector4::new(self.x[2], self.x[3], accel[0], accel[1]);
        Outputs::from_state(&self.x, &dx, road_m)
    }

    /// Replaces the parameters from the next step on; the state carries over unchanged (the
    /// displacements and velocities are continuous across the change). On error nothing changes.
    pub fn set_params(&mut self, params: Params) -> Result<(), ModelError> {
        self.disc = discretise(&params, self.dt_s, self.integrator)?;
        self.params = params;
        Ok(())
    }

    /// Replaces the step from the next step on; on error nothing changes.
    pub fn set_dt(&mut self, dt_s: f64) -> Result<(), ModelError> {
        self.disc = discretise(&self.params, dt_s, self.integrator)?;
        self.dt_s = dt_s;
        Ok(())
    }

    /// Checks whether `params` would be accepted by [`Model::set_params`], without changing
    /// anything.
    pub fn check_params(&self, params: &Params) -> Result<(), ModelError> {
        check_stability(params, self.dt_s, self.integrator)
    }

    /// Puts the model back at a given state.
    pub fn set_state(&mut self, state: State) {
        self.x = state.to_vector();
    }

    /// The current state.
    pub fn state(&self) -> State {
        State::from_vector(&self.x)
    }

    /// The current parameters.
    pub fn params(&self) -> &Params {
        &self.params
    }

    /// The step [s].
    pub fn dt_s(&self) -> f64 {
        self.dt_s
    }

    /// The integrator.
    pub fn integrator(&self) -> Integrator {
        self.integrator
    }

    /// Kinetic plus potential energy of the state relative to the road at `road_m` [J].
    pub fn energy_j(&self, road_m: f64) -> f64 {
        let p = &self.params;
        let x = &self.x;
        0.5 * p.sprung_mass_kg() * x[2] * x[2]
            + 0.5 * p.unsprung_mass_kg() * x[3] * x[3]
            + 0.5 * p.suspension_stiffness_n_per_m() * (x[0] - x[1]).powi(2)
            + 0.5 * p.tire_stiffness_n_per_m() * (x[1] - road_m).powi(2)
    }
}

/// RK4's stability function R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24.
fn rk4_amplification(z: Complex64) -> f64 {
    (1.0 + z * (1.0 + z * (0.5 + z * (1.0 / 6.0 + z / 24.0)))).norm()
}

/// Whether RK4 with step `dt_s` keeps every eigenvalue inside its stability region.
fn rk4_stable(eigenvalues: &[Complex64; 4], dt_s: f64) -> bool {
    // A hair of tolerance: a purely imaginary eigenvalue (no damping) sits at |R| = 1 - O(z^6).
    eigenvalues
        .iter()
        .all(|lambda| rk4_amplification(lambda * dt_s) <= 1.0 + 1e-12)
}

pub(super) fn check_stability(
    params: &Params,
    dt_s: f64,
    integrator: Integrator,
) -> Result<(), ModelError> {
    if !(dt_s.is_finite() && dt_s > 0.0) {
        return Err(ModelError::InvalidStep { dt_s });
    }
    if integrator == Integrator::Rk4 {
        let eigenvalues = super::modes::eigenvalues(params);
        if !rk4_stable(&eigenvalues, dt_s) {
            return Err(ModelError::UnstableStep {
                dt_s,
                integrator: integrator.name(),
                max_stable_dt_s: rk4_max_stable_dt_s(&eigenvalues, dt_s),
            });
        }
    }
    Ok(())
}

/// The largest stable RK4 step below `unstable_dt_s`, by bisection.
fn rk4_max_stable_dt_s(eigenvalues: &[Complex64; 4], unstable_dt_s: f64) -> f64 {
    let (mut lo, mut hi) = (0.0, unstable_dt_s);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if rk4_stable(eigenvalues, mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

fn discretise(
    params: &Params,
    dt_s: f64,
    integrator: Integrator,
) -> Result<Discretisation, ModelError> {
    check_stability(params, dt_s, integrator)?;
    let (a, b) = state_space(params);
    let h = dt_s;
    // Augment the state with the road polynomial u(t) = u0 + u1 t + u2 t^2 / 2 as the chain
    // [u, u', u''] (u''' = 0): exp(M h) then holds the exact response to a quadratic road.
    let mut m = SMatrix::<f64, 7, 7>::zeros();
    m.fixed_view_mut::<4, 4>(0, 0).copy_from(&a);
    m.fixed_view_mut::<4, 1>(0, 4).copy_from(&b);
    m[(4, 5)] = 1.0;
    m[(5, 6)] = 1.0;
    let e = (m * h).exp();
    let phi: Matrix4<f64> = e.fixed_view::<4, 4>(0, 0).into();
    let g: Matrix4x3<f64> = e.fixed_view::<4, 3>(0, 4).into();
    let gamma = g * from_samples(h);
    Ok(Discretisation { a, b, phi, gamma })
}

/// [u, u', u''] at a step's start from the road at its start, middle and end (step `h` [s]).
fn from_samples(h: f64) -> Matrix3<f64> {
    #[rustfmt::skip]
    let m = Matrix3::new(
        1.0,              0.0,               0.0,
        -3.0 / h,         4.0 / h,           -1.0 / h,
        4.0 / (h * h),    -8.0 / (h * h),    4.0 / (h * h),
    );
    m
}

/// The exact discretisation of x' = A x + B r + E u over a step `h` [s], with the road
/// quadratic through its start, middle and end values (as [`Integrator::Exact`]) and the input
/// u held over the step (zero-order hold): x' = phi x + gamma [r_start, r_mid, r_end] + e_u u.
/// Returns (phi, gamma, e_u), all from one matrix exponential.
pub(super) fn exact_with_input(
    a: &Matrix4<f64>,
    b: &Vector4<f64>,
    e: &Vector4<f64>,
    h: f64,
) -> (Matrix4<f64>, Matrix4x3<f64>, Vector4<f64>) {
    // The road chain [u, u', u''] as in `discretise`, plus the held input (derivative 0).
    let mut m = SMatrix::<f64, 8, 8>::zeros();
    m.fixed_view_mut::<4, 4>(0, 0).copy_from(a);
    m.fixed_view_mut::<4, 1>(0, 4).copy_from(b);
    m[(4, 5)] = 1.0;
    m[(5, 6)] = 1.0;
    m.fixed_view_mut::<4, 1>(0, 7).copy_from(e);
    let x = (m * h).exp();
    let phi: Matrix4<f64> = x.fixed_view::<4, 4>(0, 0).into();
    let g: Matrix4x3<f64> = x.fixed_view::<4, 3>(0, 4).into();
    let e_u: Vector4<f64> = x.fixed_view::<4, 1>(0, 7).into();
    (phi, g * from_samples(h), e_u)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Modes;

    fn scaled(stiffness_scale: f64, damping_ratio: f64) -> Params {
        let base = Params::paper_base_case();
        let ks = base.suspension_stiffness_n_per_m() * stiffness_scale;
        let c = damping_ratio * (4.0 * ks * base.sprung_mass_kg()).sqrt();
        Params::new(290.0, 59.0, ks, c, 190_000.0).unwrap()
    }

    #[test]
    fn constant_road_gives_static_gain_one() {
        for integrator in [Integrator::Exact, Integrator::Rk4] {
            let mut model = Model::new(Params::paper_base_case(), 1e-3, integrator).unwrap();
            let mut out = Outputs::default();
            for _ in 0..30_000 {
                out = model.step(RoadSpan::constant(0.05));
            }
            assert!((out.sprung_displacement_m - 0.05).abs() < 1e-12, "{out:?}");
            assert!((out.unsprung_displacement_m - 0.05).abs() < 1e-12);
            assert!(out.tire_deflection_m.abs() < 1e-12 && out.suspension_travel_m.abs() < 1e-12);
        }
    }

    #[test]
    fn identical_runs_are_bit_identical() {
        let run = || {
            let mut model = Model::new(Params::paper_base_case(), 1e-3, Integrator::Exact).unwrap();
            (0..5000u64)
                .map(|k| {
                    let t = k as f64 * 1e-3;
                    let r = |t: f64| 0.02 * (7.0 * t).sin() + 0.01 * (31.0 * t).cos();
                    model.step(RoadSpan {
                        start_m: r(t),
                        mid_m: r(t + 5e-4),
                        end_m: r(t + 1e-3),
                    })
                })
                .map(|o| {
                    o.sprung_acceleration_m_per_s2.to_bits() ^ o.unsprung_displacement_m.to_bits()
                })
                .collect::<Vec<u64>>()
        };
        assert_eq!(run(), run());
    }

    #[test]
    fn undamped_mode_frequencies_match_closed_form() {
        // Zero damping: m1 m2 w^4 - (Ks (m1 + m2) + Kw m2) w^2 + Ks Kw = 0, a quadratic in w^2.
        let p = Params::new(290.0, 59.0, 12182.83659, 0.0, 190_000.0).unwrap();
        let (m1, m2, ks, kw): (f64, f64, f64, f64) = (59.0, 290.0, 12182.83659, 190_000.0);
        let (a, b, c) = (m1 * m2, -(ks * (m1 + m2) + kw * m2), ks * kw);
        let disc = (b * b - 4.0 * a * c).sqrt();
        let w_body = ((-b - disc) / (2.0 * a)).sqrt();
        let w_wheel = ((-b + disc) / (2.0 * a)).sqrt();
        let modes = Modes::of(&p);
        let two_pi = 2.0 * std::f64::consts::PI;
        assert!(
            (modes.pairs[0].natural_frequency_hz().unwrap() * two_pi - w_body).abs()
                < 1e-9 * w_body
        );
        assert!(
            (modes.pairs[1].natural_frequency_hz().unwrap() * two_pi - w_wheel).abs()
                < 1e-9 * w_wheel
        );
        assert!(
            modes.pairs[0].damping_ratio().unwrap().abs() < 1e-9
                && modes.pairs[1].damping_ratio().unwrap().abs() < 1e-9
        );
        // The paper's single-mass estimate sits close to the true body mode (m1 << m2).
        assert!(
            (p.natural_frequency_hz() - modes.pairs[0].natural_frequency_hz().unwrap()).abs()
                < 0.02
        );
    }

    #[test]
    fn eigen_modes_satisfy_the_characteristic_polynomial() {
        for zeta in [0.01, 0.2, 1.0, 5.0] {
            let p = scaled(1.0, zeta);
            let (m1, m2) = (p.unsprung_mass_kg(), p.sprung_mass_kg());
            let (ks, c, kw) = (
                p.suspension_stiffness_n_per_m(),
                p.suspension_damping_n_s_per_m(),
                p.tire_stiffness_n_per_m(),
            );
            for l in crate::model::modes::eigenvalues(&p) {
                let d = l.powi(4) * (m1 * m2)
                    + l.powi(3) * (c * (m1 + m2))
                    + l * l * (ks * (m1 + m2) + kw * m2)
                    + l * (c * kw)
                    + ks * kw;
                assert!(d.norm() < 1e-8 * ks * kw, "zeta {zeta}: D({l}) = {d}");
                assert!(l.re < 0.0, "zeta {zeta}: every mode decays");
            }
        }
    }

    #[test]
    fn extreme_sets_stay_bounded_and_lose_energy_with_no_input() {
        for scale in [0.1, 1.0, 10.0] {
            for zeta in [0.01, 0.2, 1.0, 5.0] {
                for dt_s in [1e-5, 1e-4, 1e-3, 1e-2] {
                    for integrator in [Integrator::Exact, Integrator::Rk4] {
                        let p = scaled(scale, zeta);
                        let mut model = match Model::new(p, dt_s, integrator) {
                            Ok(m) => m,
                            Err(ModelError::UnstableStep {
                                max_stable_dt_s, ..
                            }) => {
                                // Only RK4 has a limit, and it must really be the limit.
                                assert_eq!(integrator, Integrator::Rk4);
                                assert!(max_stable_dt_s < dt_s);
                                Model::new(p, max_stable_dt_s * 0.999, integrator).unwrap()
                            }
                            Err(e) => panic!("{e}"),
                        };
                        model.set_state(State {
                            sprung_displacement_m: 0.05,
                            unsprung_displacement_m: -0.01,
                            ..State::default()
                        });
                        let e0 = model.energy_j(0.0);
                        let steps = (2.0 / model.dt_s()).ceil() as u64;
                        let mut max_e: f64 = 0.0;
                        for _ in 0..steps {
                            let out = model.step(RoadSpan::constant(0.0));
                            assert!(out.is_finite());
                            max_e = max_e.max(model.energy_j(0.0));
                        }
                        let label =
                            format!("scale {scale} zeta {zeta} dt {dt_s} {}", integrator.name());
                        assert!(
                            max_e <= e0 * (1.0 + 1e-9),
                            "{label}: energy grew to {max_e} from {e0}"
                        );
                        assert!(model.energy_j(0.0) < e0, "{label}: energy did not decay");
                    }
                }
            }
        }
    }

    #[test]
    fn rk4_rejects_an_unstable_step_and_exact_does_not() {
        let p = scaled(1.0, 5.0);
        let err = Model::new(p, 1e-2, Integrator::Rk4).unwrap_err();
        assert!(
            err.to_string().contains("step 0.01 s is too large for rk4"),
            "{err}"
        );
        Model::new(p, 1e-2, Integrator::Exact).unwrap();
        for dt_s in [0.0, -1e-3, f64::NAN] {
            assert!(matches!(
                Model::new(p, dt_s, Integrator::Exact),
                Err(ModelError::InvalidStep { .. })
            ));
        }
    }

    #[test]
    fn parameter_change_carries_the_state_over() {
        let mut model = Model::new(Params::paper_base_case(), 1e-3, Integrator::Exact).unwrap();
        for _ in 0..500 {
            model.step(RoadSpan::constant(0.02));
        }
        let before = model.state();
        model.set_params(scaled(4.0, 0.4)).unwrap();
        assert_eq!(model.state(), before);
        // A rejected change changes nothing.
        let mut rk4 = Model::new(Params::paper_base_case(), 5e-3, Integrator::Rk4).unwrap();
        assert!(rk4.set_params(scaled(10.0, 5.0)).is_err());
        assert_eq!(*rk4.params(), Params::paper_base_case());
        // Continuity: the next step moves the state by O(h) only.
        let out = model.step(RoadSpan::constant(0.02));
        assert!((out.sprung_displacement_m - before.sprung_displacement_m).abs() < 1e-3 * 1.0);
    }
}
