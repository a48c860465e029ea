//! Batch simulation: model and road stepped as fast as the CPU allows, no I/O.
//!
//! A sine run starts from rest, lets the transient die out for a whole number of road cycles,
//! then fits a sine over a whole number of cycles to the road and to each output and reports
//! the measured gain and phase beside the analytic ones.
//!
//! Sample numbering: integrating step k (from k dt to (k + 1) dt) yields the sample with
//! `step = k + 1` at time `(k + 1) dt`; the state at rest at t = 0 is step 0 and is not emitted.

use std::f64::consts::PI;

pub use crate::analysis::wrap_deg;
use crate::analysis::{SineFitAccumulator, SineFitError};
use crate::model::{
    frequency_response, Integrator, Model, ModelError, Modes, Output, Outputs, Params, RoadSpan,
    Suspension, SuspensionMode,
};
use crate::road::{self, Road};

pub mod sweep_lanes;

/// How much of the residual transient, relative to its start, the automatic settle time leaves:
/// ln(1e8) / slowest decay rate.
pub const AUTO_SETTLE_RESIDUAL: f64 = 1e-8;

/// The batch sine road rotates a phasor one step at a time and recomputes it exactly with
/// `sin_cos` at every step number that is a multiple of this ([`run_sine_stepping`]).
const ANCHOR_STEPS: u64 = 1024;

/// What can go wrong setting up a batch run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    /// The model rejected the parameters or the step.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// A road option is out of range.
    #[error("{quantity} = {value} is invalid: it {rule}")]
    InvalidOption {
        /// Which option.
        quantity: SimQuantity,
        /// The rejected value.
        value: f64,
        /// The rule it broke.
        rule: String,
    },
    /// An undamped system never settles, so the settle time must be given.
    #[error("with zero damping the transient never dies out: give the settle time explicitly")]
    NeverSettles,
    /// The fit failed.
    #[error(transparent)]
    Fit(#[from] SineFitError),
}

/// An option of a sine run an error names: each front end says it in its own words
/// ([`SimQuantity::name`], also its `Display`, is the library's).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SimQuantity {
    /// The road amplitude [m].
    Amplitude,
    /// The road frequency [Hz].
    Frequency,
    /// The step [s].
    Dt,
    /// The settle time [s].
    Settle,
    /// The whole cycles fitted.
    Cycles,
}

impl SimQuantity {
    /// The library's name.
    pub fn name(self) -> &'static str {
        match self {
            SimQuantity::Amplitude => "amplitude",
            SimQuantity::Frequency => "frequency",
            SimQuantity::Dt => "dt",
            SimQuantity::Settle => "settle",
            SimQuantity::Cycles => "cycles",
        }
    }
}

impl std::fmt::Display for SimQuantity {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// How long to let the transient die out before measuring.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Settle {
    /// Until the slowest mode has decayed by [`AUTO_SETTLE_RESIDUAL`].
    Auto,
    /// At least this long [s] (rounded up to whole road cycles).
    Seconds(f64),
}

/// One sine run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SineRun {
    /// Road amplitude [m].
    pub amplitude_m: f64,
    /// Road frequency [Hz].
    pub frequency_hz: f64,
    /// Step [s].
    pub dt_s: f64,
    /// Integrator.
    pub integrator: Integrator,
    /// Settle time before measuring.
    pub settle: Settle,
    /// Whole road cycles to fit over.
    pub cycles: u32,
}

/// Measured and analytic gain and phase of one output.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GainMeasurement {
    /// The output.
    pub output: Output,
    /// Gain from the time series (units of [`Output::gain_unit`]).
    pub measured_gain: f64,
    /// Phase from the time series [deg], relative to the road, in (-180, 180].
    pub measured_phase_deg: f64,
    /// Closed-form gain.
    pub analytic_gain: f64,
    /// Closed-form phase [deg], in (-180, 180].
    pub analytic_phase_deg: f64,
}

impl GainMeasurement {
    /// (measured - analytic) / analytic; the absolute difference where the analytic gain is 0.
    pub fn relative_gain_error(&self) -> f64 {
        let diff = self.measured_gain - self.analytic_gain;
        if self.analytic_gain == 0.0 {
            diff
        } else {
            diff / self.analytic_gain
        }
    }

    /// measured - analytic phase [deg], wrapped into (-180, 180].
    pub fn phase_error_deg(&self) -> f64 {
        wrap_deg(self.measured_phase_deg - self.analytic_phase_deg)
    }
}

/// The result of one sine run.
#[derive(Debug, Clone, PartialEq)]
pub struct SineRunResult {
    /// The run's settings.
    pub run: SineRun,
    /// When the fit window started [s].
    pub settle_s: f64,
    /// The fit window's length [s].
    pub window_s: f64,
    /// Steps integrated.
    pub steps: u64,
    /// One measurement per output, in [`Output::ALL`] order.
    pub gains: [GainMeasurement; 5],
}

/// The automatic settle time [s] for a parameter set.
pub fn auto_settle_s(params: &Params) -> Result<f64, SimError> {
    let decay = Modes::of(params).slowest_decay_rate_per_s();
    // NaN (a degenerate parameter set) never settles either.
    if decay.is_nan() || decay <= 0.0 {
        return Err(SimError::NeverSettles);
    }
    Ok((1.0 / AUTO_SETTLE_RESIDUAL).ln() / decay)
}

fn check_run(run: &SineRun) -> Result<(), SimError> {
    let positive = |quantity, value: f64| {
        if value.is_finite() && value > 0.0 {
            Ok(())
        } else {
            Err(SimError::InvalidOption {
                quantity,
                value,
                rule: "must be finite and greater than 0".into(),
            })
        }
    };
    positive(SimQuantity::Amplitude, run.amplitude_m)?;
    positive(SimQuantity::Frequency, run.frequency_hz)?;
    positive(SimQuantity::Dt, run.dt_s)?;
    let nyquist_hz = 0.5 / run.dt_s;
    if run.frequency_hz >= nyquist_hz {
        return Err(SimError::InvalidOption {
            quantity: SimQuantity::Frequency,
            value: run.frequency_hz,
            rule: format!(
                "must be below half the step rate ({nyquist_hz} Hz at dt = {} s)",
                run.dt_s
            ),
        });
    }
    if let Settle::Seconds(s) = run.settle {
        if !(s.is_finite() && s >= 0.0) {
            return Err(SimError::InvalidOption {
                quantity: SimQuantity::Settle,
                value: s,
                rule: "must be finite and at least 0".into(),
            });
        }
    }
    if run.cycles == 0 {
        return Err(SimError::InvalidOption {
            quantity: SimQuantity::Cycles,
            value: 0.0,
            rule: "must be at least 1".into(),
        });
    }
    Ok(())
}

/// The steps of a sine run: settle, then the fit window, both whole road cycles on the step grid.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SinePlan {
    /// Steps before the fit window.
    pub settle_steps: u64,
    /// All steps of the run.
    pub total_steps: u64,
}

/// Checks a run and plans its steps.
pub fn plan_sine(params: &Params, run: &SineRun) -> Result<SinePlan, SimError> {
    check_run(run)?;
    let settle_s = match run.settle {
        Settle::Auto => auto_settle_s(params)?,
        Settle::Seconds(s) => s,
    };
    let (f, h) = (run.frequency_hz, run.dt_s);
    let settle_cycles = (settle_s * f).ceil();
    let settle_steps = (settle_cycles / f / h).round() as u64;
    let window_steps = ((run.cycles as f64) / f / h).round() as u64;
    Ok(SinePlan {
        settle_steps,
        total_steps: settle_steps + window_steps,
    })
}

/// Runs one sine from rest with the damper `mode` and measures every output's gain and phase.
/// A passive damper steps by `run.integrator`; a semi-active one by RK4 (whatever
/// `run.integrator` says) and, under [`Settle::Auto`], settles as long as the passive suspension
/// with the least damping c_min would (the slowest decay the damper can give): the run
/// [`effective_run`] makes. Analytic gains are those of the passive `params`. `on_sample` sees
/// every sample (step number, time [s], outputs) as it is made, for recording.
pub fn run_sine(
    params: &Params,
    mode: &SuspensionMode,
    run: &SineRun,
    on_sample: impl FnMut(u64, f64, &Outputs),
) -> Result<SineRunResult, SimError> {
    let run = effective_run(params, mode, run)?;
    plan_sine(params, &run)?;
    if *mode == SuspensionMode::Passive {
        let mut model = Model::new(*params, run.dt_s, run.integrator)?;
        return run_sine_stepping(params, &run, |span| model.step(span), on_sample);
    }
    let mut suspension = Suspension::new(*params, *mode, run.dt_s, Integrator::Rk4)?;
    run_sine_stepping(params, &run, |span| suspension.step(span), on_sample)
}

/// [`run_sine`] with any suspension: `step` advances it from rest one step over a road span
/// (a semi-active one, say: [`crate::model::Suspension::step`]; its step must be `run.dt_s`).
/// The analytic gains beside the measured ones are those of the passive `params`.
pub fn run_sine_stepping(
    params: &Params,
    run: &SineRun,
    mut step: impl FnMut(RoadSpan) -> Outputs,
    mut on_sample: impl FnMut(u64, f64, &Outputs),
) -> Result<SineRunResult, SimError> {
    let plan = plan_sine(params, run)?;
    let f = run.frequency_hz;
    let h = run.dt_s;
    let (first_fit_step, last_step) = (plan.settle_steps, plan.total_steps);
    // The sine road at each step's end by rotating a unit phasor one step (exact sin_cos again
    // every ANCHOR_STEPS, so rounding cannot build up: the values agree with
    // Sine::displacement_m to the rounding of sin's own argument, ~1e-12 relative after 100 s); it also gives the fit's basis. The middle of the step is
    // the end rotated back half a step. A third of the cost of three sin calls per step.
    let omega_rad_per_s = 2.0 * PI * f;
    let (half_sin, half_cos) = (0.5 * omega_rad_per_s * h).sin_cos();
    let (step_sin, step_cos) = (omega_rad_per_s * h).sin_cos();
    let amplitude_m = run.amplitude_m;
    let mut fit = SineFitAccumulator::<6>::new(f);
    let mut road_start_m = 0.0;
    let (mut sin_end, mut cos_end) = (0.0, 1.0);
    for k in 0..last_step {
        let n = k + 1;
        let t_s = n as f64 * h;
        if n % ANCHOR_STEPS == 0 {
            (sin_end, cos_end) = (omega_rad_per_s * t_s).sin_cos();
        } else {
            (sin_end, cos_end) = (
                sin_end * step_cos + cos_end * step_sin,
                cos_end * step_cos - sin_end * step_sin,
            );
        }
        let road_end_m = amplitude_m * sin_end;
        let road_mid_m = amplitude_m * (sin_end * half_cos - cos_end * half_sin);
        let out = step(RoadSpan {
            start_m: road_start_m,
            mid_m: road_mid_m,
            end_m: road_end_m,
        });
        road_start_m = road_end_m;
        on_sample(n, t_s, &out);
        if n > first_fit_step {
            fit.add_with_basis(
                sin_end,
                cos_end,
                &[
                    out.road_displacement_m,
                    out.sprung_displacement_m,
                    out.unsprung_displacement_m,
                    out.suspension_travel_m,
                    out.tire_deflection_m,
                    out.sprung_acceleration_m_per_s2,
                ],
            );
        }
    }
    sine_result(params, run, &plan, &fit)
}

/// The result of a sine run planned as `plan` from its fit of the road and the five outputs
/// (in [`Output::ALL`] order after the road).
fn sine_result(
    params: &Params,
    run: &SineRun,
    plan: &SinePlan,
    fit: &SineFitAccumulator<6>,
) -> Result<SineRunResult, SimError> {
    let (f, h) = (run.frequency_hz, run.dt_s);
    let (first_fit_step, last_step) = (plan.settle_steps, plan.total_steps);
    let fits = fit.finish()?;
    let road_fit = fits[0];
    let gains = std::array::from_fn(|i| {
        let output = Output::ALL[i];
        let analytic = frequency_response(params, output, f);
        let out_fit = fits[i + 1];
        GainMeasurement {
            output,
            measured_gain: out_fit.amplitude / road_fit.amplitude,
            measured_phase_deg: wrap_deg((out_fit.phase_rad - road_fit.phase_rad) * 180.0 / PI),
            analytic_gain: analytic.norm(),
            analytic_phase_deg: wrap_deg(analytic.arg() * 180.0 / PI),
        }
    });
    Ok(SineRunResult {
        run: *run,
        settle_s: first_fit_step as f64 * h,
        window_s: (last_step - first_fit_step) as f64 * h,
        steps: last_step,
        gains,
    })
}

/// The run [`run_sine`] makes of `run` with `mode`: unchanged when passive; RK4 and the
/// automatic settle time of the least-damped passive suspension (c_min) when semi-active.
pub fn effective_run(
    params: &Params,
    mode: &SuspensionMode,
    run: &SineRun,
) -> Result<SineRun, SimError> {
    if *mode == SuspensionMode::Passive {
        return Ok(*run);
    }
    let settle = match run.settle {
        Settle::Auto => Settle::Seconds(auto_settle_s(&least_damped(params, mode)?)?),
        s => s,
    };
    Ok(SineRun {
        settle,
        integrator: Integrator::Rk4,
        ..*run
    })
}

/// The parameters whose slowest mode bounds the settling under `mode`: the passive set, or
/// with the least damping a semi-active damper gives.
pub fn least_damped(
    params: &Params,
    mode: &SuspensionMode,
) -> Result<Params, crate::model::ModelError> {
    match mode {
        SuspensionMode::Passive => Ok(*params),
        SuspensionMode::SemiActive { bounds, .. }
        | SuspensionMode::ClosedLoop(crate::model::ClosedLoop::SemiActive { bounds }) => {
            params.with("suspension_damping", bounds.min_n_s_per_m)
        }
        // With no command a closed loop is the passive car.
        SuspensionMode::ClosedLoop(_) => Ok(*params),
    }
}

/// Runs a stepped-sine sweep with the damper `mode`: one [`run_sine`] from rest per frequency, on
/// all cores. Results come in the order of `frequencies_hz`. A passive sweep with the exact
/// integrator steps four frequencies at once in SIMD lanes ([`sweep_lanes`]), bit for bit what
/// [`run_sweep_each`] gives.
pub fn run_sweep(
    params: &Params,
    mode: &SuspensionMode,
    template: &SineRun,
    frequencies_hz: &[f64],
) -> Result<Vec<SineRunResult>, SimError> {
    if *mode == SuspensionMode::Passive && template.integrator == Integrator::Exact {
        return sweep_lanes::run_sweep_lanes(
            params,
            template,
            frequencies_hz,
            sweep_lanes::Backend::detect(),
        );
    }
    run_sweep_each(params, mode, template, frequencies_hz)
}

/// [`run_sweep`] one frequency at a time through [`run_sine`] (each on one core,
/// all cores in parallel): the reference the SIMD lanes are held to, and the path for RK4 and
/// semi-active dampers.
pub fn run_sweep_each(
    params: &Params,
    mode: &SuspensionMode,
    template: &SineRun,
    frequencies_hz: &[f64],
) -> Result<Vec<SineRunResult>, SimError> {
    use rayon::prelude::*;
    frequencies_hz
        .par_iter()
        .map(|&frequency_hz| {
            let run = SineRun {
                frequency_hz,
                ..*template
            };
            run_sine(params, mode, &run, |_, _, _| {})
        })
        .collect()
}

/// A model [`run_road`] can step: the passive [`Model`] or a [`Suspension`] of any mode.
pub trait Stepping {
    /// Advances one step.
    fn step(&mut self, road: RoadSpan) -> Outputs;
    /// The step [s].
    fn dt_s(&self) -> f64;
}

impl Stepping for Model {
    #[inline]
    fn step(&mut self, road: RoadSpan) -> Outputs {
        Model::step(self, road)
    }
    fn dt_s(&self) -> f64 {
        Model::dt_s(self)
    }
}

impl Stepping for Suspension {
    #[inline]
    fn step(&mut self, road: RoadSpan) -> Outputs {
        Suspension::step(self, road)
    }
    fn dt_s(&self) -> f64 {
        Suspension::dt_s(self)
    }
}

/// Evaluates any road over `steps` steps from rest and hands each sample to `on_sample`.
pub fn run_road(
    model: &mut impl Stepping,
    road: &impl Road,
    steps: u64,
    mut on_sample: impl FnMut(u64, f64, &Outputs),
) {
    let h = model.dt_s();
    for k in 0..steps {
        let out = model.step(road::span(road, k, h));
        let n = k + 1;
        on_sample(n, n as f64 * h, &out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn base_run(frequency_hz: f64, integrator: Integrator) -> SineRun {
        SineRun {
            amplitude_m: 0.02,
            frequency_hz,
            dt_s: 1e-3,
            integrator,
            settle: Settle::Auto,
            cycles: 10,
        }
    }

    #[test]
    fn simulated_gain_matches_theory_for_the_paper_base_case() {
        let params = Params::paper_base_case();
        for integrator in [Integrator::Exact, Integrator::Rk4] {
            for f in [0.23, 1.0, 5.0, 9.0, 15.0, 25.0] {
                let result = run_sine(
                    &params,
                    &SuspensionMode::Passive,
                    &base_run(f, integrator),
                    |_, _, _| {},
                )
                .unwrap();
                for g in &result.gains {
                    if g.analytic_gain == 0.0 {
                        continue;
                    }
                    assert!(
                        g.relative_gain_error().abs() <= 1e-4,
                        "{} {} at {f} Hz: gain {} vs {}",
                        integrator.name(),
                        g.output.name(),
                        g.measured_gain,
                        g.analytic_gain
                    );
                    assert!(
                        g.phase_error_deg().abs() <= 0.05,
                        "{} {} at {f} Hz: phase {} vs {}",
                        integrator.name(),
                        g.output.name(),
                        g.measured_phase_deg,
                        g.analytic_phase_deg
                    );
                }
            }
        }
    }

    #[test]
    fn whole_cycles_and_auto_settle() {
        let params = Params::paper_base_case();
        let result = run_sine(
            &params,
            &SuspensionMode::Passive,
            &base_run(2.0, Integrator::Exact),
            |_, _, _| {},
        )
        .unwrap();
        assert!((result.window_s - 5.0).abs() < 1e-12);
        assert!(result.settle_s >= auto_settle_s(&params).unwrap());
        assert_eq!(
            result.steps,
            ((result.settle_s + result.window_s) / 1e-3).round() as u64
        );
    }

    #[test]
    fn bad_options_are_named() {
        let params = Params::paper_base_case();
        let mut run = base_run(1.0, Integrator::Exact);
        run.frequency_hz = 600.0;
        let err = run_sine(&params, &SuspensionMode::Passive, &run, |_, _, _| {})
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("frequency = 600") && err.contains("500 Hz"),
            "{err}"
        );
        run.frequency_hz = -1.0;
        assert!(
            run_sine(&params, &SuspensionMode::Passive, &run, |_, _, _| {})
                .unwrap_err()
                .to_string()
                .contains("frequency = -1")
        );
        let undamped = Params::new(290.0, 59.0, 12000.0, 0.0, 190_000.0).unwrap();
        assert_eq!(
            run_sine(
                &undamped,
                &SuspensionMode::Passive,
                &base_run(1.0, Integrator::Exact),
                |_, _, _| {}
            ),
            Err(SimError::NeverSettles)
        );
    }

    #[test]
    fn batch_sine_road_is_the_sine_road() {
        let params = Params::paper_base_case();
        let run = SineRun {
            settle: Settle::Seconds(100.0),
            ..base_run(7.3, Integrator::Exact)
        };
        let road = crate::road::Sine {
            amplitude_m: 0.02,
            frequency_hz: 7.3,
        };
        let mut worst: f64 = 0.0;
        let mut count = 0u64;
        run_sine(&params, &SuspensionMode::Passive, &run, |n, t_s, out| {
            assert_eq!(t_s, n as f64 * 1e-3);
            worst = worst.max((out.road_displacement_m - road.displacement_m(t_s)).abs());
            count += 1;
        })
        .unwrap();
        assert!(count > 100_000);
        // sin(2 pi f t) itself carries the rounding of its argument (an ulp of ~5000 rad is
        // 1e-12): the two agree to that, and the phasor does not drift beyond it.
        assert!(worst < 1e-11 * 0.02, "phasor road drifts by {worst} m");
    }

    #[test]
    fn wrap_deg_range() {
        assert_eq!(wrap_deg(180.0), 180.0);
        assert_eq!(wrap_deg(-180.0), 180.0);
        assert!((wrap_deg(-270.0) - 90.0).abs() < 1e-12);
        assert!((wrap_deg(725.0) - 5.0).abs() < 1e-12);
    }
}
