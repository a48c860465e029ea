//! The passive stepped-sine sweep with the exact integrator, four frequencies at a time in
//! SIMD lanes: what [`super::run_sweep`] runs.
//!
//! Each lane does exactly the operations of the one-frequency path ([`super::run_sine`]: the
//! phasor road, `Model::step`, `Model::outputs`, `SineFitAccumulator::add_with_basis`) in the
//! same order, with no fused multiply-add, so every sum rounds as it does there and the results
//! are bit for bit those of [`super::run_sweep_each`] (the tests check every frequency of the
//! benchmark sweep on both back ends). The fit is accumulated in the same pass as the stepping.
//!
//! Back ends ([`Backend`]): AVX (4 f64 lanes in one 256-bit register, `core::arch` intrinsics)
//! where the CPU has it, found at run time; otherwise the same code on plain `[f64; 4]`.
//!
//! Layout: the runs are sorted by length and grouped four at a time; a group steps until its
//! longest run ends (sorted, about 8 % of the lane-steps of the benchmark sweep are spare).
//! Every lane of a group is at the same step number, so the phasor's exact re-anchoring
//! (every [`super::ANCHOR_STEPS`]) falls on the same step in all of them. The loop runs in
//! chunks between events (an anchor, a lane's fit window opening, a lane's run ending), so no
//! lane branches inside a chunk. A chunk where no lane is in its fit window skips the fit; in
//! the others a lane outside its window has its basis (sin, cos, 1) ANDed to +0.0, so it adds
//! +0.0 or -0.0 to each sum, which leaves the sum unchanged (a sum that starts at +0.0 is never
//! -0.0, and x + -0.0 is x for every x).

use std::f64::consts::PI;

use rayon::prelude::*;

use super::{plan_sine, sine_result, SimError, SinePlan, SineRun, SineRunResult, ANCHOR_STEPS};
use crate::analysis::SineFitAccumulator;
use crate::model::{ExactCoefficients, Integrator, Model, Params, SuspensionMode};

/// Frequencies stepped at once.
const LANES: usize = 4;

/// How the lanes are computed. Both give the same bits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Backend {
    /// AVX: one 256-bit register holds the four lanes (x86-64 with AVX only).
    Avx,
    /// Plain `[f64; 4]` arrays (whatever the compiler makes of them for the baseline target).
    Portable,
}

impl Backend {
    /// The fastest back end this CPU runs.
    pub fn detect() -> Self {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx") {
            return Backend::Avx;
        }
        Backend::Portable
    }

    /// Whether this CPU can run the back end.
    pub fn is_available(self) -> bool {
        match self {
            #[cfg(target_arch = "x86_64")]
            Backend::Avx => std::arch::is_x86_feature_detected!("avx"),
            #[cfg(not(target_arch = "x86_64"))]
            Backend::Avx => false,
            Backend::Portable => true,
        }
    }

    /// Its name in benchmarks and messages.
    pub fn name(self) -> &'static str {
        match self {
            Backend::Avx => "avx",
            Backend::Portable => "portable",
        }
    }
}

/// [`super::run_sweep`] (passive) on `backend`; falls back to [`super::run_sweep_each`] when the
/// template's integrator is not the exact one, and to the portable lanes when the CPU cannot run
/// `backend`. Results come in the order of `frequencies_hz`.
pub fn run_sweep_lanes(
    params: &Params,
    template: &SineRun,
    frequencies_hz: &[f64],
    backend: Backend,
) -> Result<Vec<SineRunResult>, SimError> {
    if template.integrator != Integrator::Exact {
        return super::run_sweep_each(params, &SuspensionMode::Passive, template, frequencies_hz);
    }
    let backend = if backend.is_available() {
        backend
    } else {
        Backend::Portable
    };
    // Checked in the order the one-frequency path checks, so a bad sweep fails the same way.
    let runs = frequencies_hz
        .iter()
        .map(|&frequency_hz| {
            let run = SineRun {
                frequency_hz,
                ..*template
            };
            plan_sine(params, &run).map(|plan| (run, plan))
        })
        .collect::<Result<Vec<_>, _>>()?;
    if runs.is_empty() {
        return Ok(Vec::new());
    }
    let coefficients = Model::new(*params, template.dt_s, Integrator::Exact)?
        .exact_coefficients()
        .expect("an exact model has exact coefficients");
    let mut order: Vec<usize> = (0..runs.len()).collect();
    order.sort_by_key(|&i| std::cmp::Reverse(runs[i].1.total_steps));
    let groups: Vec<[LanePlan; LANES]> = order
        .chunks(LANES)
        .map(|chunk| {
            // A short group's spare lanes repeat its last run and are not read out.
            std::array::from_fn(|lane| {
                let (index, spare) = match chunk.get(lane) {
                    Some(&i) => (i, false),
                    None => (chunk[chunk.len() - 1], true),
                };
                LanePlan::new(&runs[index].0, &runs[index].1, index, spare)
            })
        })
        .collect();
    let amplitude_m = template.amplitude_m;
    let dt_s = template.dt_s;
    let fits: Vec<(usize, SineFitAccumulator<6>)> = groups
        .par_iter()
        .flat_map_iter(|group| run_group(backend, &coefficients, amplitude_m, dt_s, group))
        .collect();
    let mut by_index: Vec<Option<SineFitAccumulator<6>>> = vec![None; runs.len()];
    for (index, fit) in fits {
        by_index[index] = Some(fit);
    }
    runs.iter()
        .zip(by_index)
        .map(|((run, plan), fit)| {
            sine_result(params, run, plan, &fit.expect("every run is in one group"))
        })
        .collect()
}

/// One lane's run.
#[derive(Debug, Clone, Copy)]
struct LanePlan {
    /// Where its result goes; `None` for a spare lane.
    index: Option<usize>,
    frequency_hz: f64,
    omega_rad_per_s: f64,
    /// The fit takes the samples after this one...
    settle_steps: u64,
    /// ...up to and including this one, the last.
    total_steps: u64,
}

impl LanePlan {
    fn new(run: &SineRun, plan: &SinePlan, index: usize, spare: bool) -> Self {
        Self {
            index: (!spare).then_some(index),
            frequency_hz: run.frequency_hz,
            omega_rad_per_s: 2.0 * PI * run.frequency_hz,
            settle_steps: plan.settle_steps,
            total_steps: plan.total_steps,
        }
    }
}

fn run_group(
    backend: Backend,
    coefficients: &ExactCoefficients,
    amplitude_m: f64,
    dt_s: f64,
    lanes: &[LanePlan; LANES],
) -> Vec<(usize, SineFitAccumulator<6>)> {
    match backend {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: run_sweep_lanes picks Avx only where the CPU has AVX.
        Backend::Avx => unsafe { avx::run_group(coefficients, amplitude_m, dt_s, lanes) },
        _ => run_group_in::<Portable>(coefficients, amplitude_m, dt_s, lanes),
    }
}

/// Four f64 lanes and the operations the sweep needs, each lane by lane as f64 does it.
trait Lanes: Copy {
    fn from_array(values: [f64; LANES]) -> Self;
    fn to_array(self) -> [f64; LANES];
    fn splat(value: f64) -> Self;
    fn add(self, other: Self) -> Self;
    fn sub(self, other: Self) -> Self;
    fn mul(self, other: Self) -> Self;
    /// Each lane's bits ANDed with `mask`'s (all ones or all zeros per lane).
    fn and(self, mask: Self) -> Self;
}

/// The portable back end.
#[derive(Clone, Copy)]
struct Portable([f64; LANES]);

impl Lanes for Portable {
    #[inline(always)]
    fn from_array(values: [f64; LANES]) -> Self {
        Portable(values)
    }
    #[inline(always)]
    fn to_array(self) -> [f64; LANES] {
        self.0
    }
    #[inline(always)]
    fn splat(value: f64) -> Self {
        Portable([value; LANES])
    }
    #[inline(always)]
    fn add(self, other: Self) -> Self {
        Portable(std::array::from_fn(|i| self.0[i] + other.0[i]))
    }
    #[inline(always)]
    fn sub(self, other: Self) -> Self {
        Portable(std::array::from_fn(|i| self.0[i] - other.0[i]))
    }
    #[inline(always)]
    fn mul(self, other: Self) -> Self {
        Portable(std::array::from_fn(|i| self.0[i] * other.0[i]))
    }
    #[inline(always)]
    fn and(self, mask: Self) -> Self {
        Portable(std::array::from_fn(|i| {
            f64::from_bits(self.0[i].to_bits() & mask.0[i].to_bits())
        }))
    }
}

#[cfg(target_arch = "x86_64")]
mod avx {
    use std::arch::x86_64::*;

    use super::{run_group_in, ExactCoefficients, LanePlan, Lanes, SineFitAccumulator, LANES};

    /// The AVX back end. Only ever made inside [`run_group`], which runs only where the CPU has
    /// AVX: that is what makes the intrinsics below sound.
    #[derive(Clone, Copy)]
    pub(super) struct Avx(__m256d);

    impl Lanes for Avx {
        #[inline(always)]
        fn from_array(values: [f64; LANES]) -> Self {
            // SAFETY: AVX is present (see the type); the load reads four f64.
            Avx(unsafe { _mm256_loadu_pd(values.as_ptr()) })
        }
        #[inline(always)]
        fn to_array(self) -> [f64; LANES] {
            let mut out = [0.0; LANES];
            // SAFETY: AVX is present; the store writes four f64.
            unsafe { _mm256_storeu_pd(out.as_mut_ptr(), self.0) };
            out
        }
        #[inline(always)]
        fn splat(value: f64) -> Self {
            // SAFETY: AVX is present (see the type).
            Avx(unsafe { _mm256_set1_pd(value) })
        }
        #[inline(always)]
        fn add(self, other: Self) -> Self {
            // SAFETY: AVX is present (see the type).
            Avx(unsafe { _mm256_add_pd(self.0, other.0) })
        }
        #[inline(always)]
        fn sub(self, other: Self) -> Self {
            // SAFETY: AVX is present (see the type).
            Avx(unsafe { _mm256_sub_pd(self.0, other.0) })
        }
        #[inline(always)]
        fn mul(self, other: Self) -> Self {
            // SAFETY: AVX is present (see the type).
            Avx(unsafe { _mm256_mul_pd(self.0, other.0) })
        }
        #[inline(always)]
        fn and(self, mask: Self) -> Self {
            // SAFETY: AVX is present (see the type).
            Avx(unsafe { _mm256_and_pd(self.0, mask.0) })
        }
    }

    /// [`super::run_group_in`] compiled for AVX.
    ///
    /// # Safety
    /// The CPU must have AVX.
    #[target_feature(enable = "avx")]
    pub(super) unsafe fn run_group(
        coefficients: &ExactCoefficients,
        amplitude_m: f64,
        dt_s: f64,
        lanes: &[LanePlan; LANES],
    ) -> Vec<(usize, SineFitAccumulator<6>)> {
        run_group_in::<Avx>(coefficients, amplitude_m, dt_s, lanes)
    }
}

/// What does not change while a group steps.
struct Constants<V> {
    phi: [[V; 4]; 4],
    gamma: [[V; 3]; 4],
    accel_a: [[V; 4]; 2],
    accel_b: [V; 2],
    amplitude_m: V,
    step_sin: V,
    step_cos: V,
    half_sin: V,
    half_cos: V,
}

/// What a group carries from step to step.
struct Stepper<V> {
    /// [y2, y1, y2', y1'].
    x: [V; 4],
    sin_end: V,
    cos_end: V,
    road_start_m: V,
}

/// The sums of `SineFitAccumulator<6>` over the road and the five outputs, lane by lane.
struct FitSums<V> {
    sums: [V; 5],
    rhs: [[V; 3]; 6],
    sum_sq: [V; 6],
}

/// m x as nalgebra's gemv sums it: in column order.
#[inline(always)]
fn row_dot<V: Lanes, const N: usize>(m: &[V; N], x: &[V; N]) -> V {
    let mut acc = m[0].mul(x[0]);
    for j in 1..N {
        acc = m[j].mul(x[j]).add(acc);
    }
    acc
}

/// One sample: the road at the step's end from the phasor (`sin_end`, `cos_end`), the step, the
/// outputs and, with `FIT`, the fit of the lanes whose `fit_mask` is all ones.
#[inline(always)]
fn sample<V: Lanes, const FIT: bool>(
    k: &Constants<V>,
    s: &mut Stepper<V>,
    fit: &mut FitSums<V>,
    sin_end: V,
    cos_end: V,
    fit_mask: V,
) {
    let road_end_m = k.amplitude_m.mul(sin_end);
    let road_mid_m = k
        .amplitude_m
        .mul(sin_end.mul(k.half_cos).sub(cos_end.mul(k.half_sin)));
    let road = [s.road_start_m, road_mid_m, road_end_m];
    let x: [V; 4] =
        std::array::from_fn(|i| row_dot(&k.phi[i], &s.x).add(row_dot(&k.gamma[i], &road)));
    let accel: [V; 2] =
        std::array::from_fn(|i| row_dot(&k.accel_a[i], &x).add(k.accel_b[i].mul(road_end_m)));
    s.x = x;
    s.sin_end = sin_end;
    s.cos_end = cos_end;
    s.road_start_m = road_end_m;
    if FIT {
        // Outside its window a lane's basis is +0.0, so each of its terms is +0.0 or -0.0 (its
        // values are finite: the exact step is stable) and leaves its sums unchanged.
        let (sn, cs) = (sin_end.and(fit_mask), cos_end.and(fit_mask));
        let add = |sum: &mut V, term: V| *sum = sum.add(term);
        add(&mut fit.sums[0], sn.mul(sn));
        add(&mut fit.sums[1], sn.mul(cs));
        add(&mut fit.sums[2], cs.mul(cs));
        add(&mut fit.sums[3], sn);
        add(&mut fit.sums[4], cs);
        let channels = [
            road_end_m,
            x[0],
            x[1],
            x[0].sub(x[1]),
            x[1].sub(road_end_m),
            accel[0],
        ];
        for ((rhs, sum_sq), y) in fit.rhs.iter_mut().zip(&mut fit.sum_sq).zip(channels) {
            let y_in = y.and(fit_mask);
            add(&mut rhs[0], y.mul(sn));
            add(&mut rhs[1], y.mul(cs));
            add(&mut rhs[2], y_in);
            add(sum_sq, y_in.mul(y_in));
        }
    }
}

/// `steps` samples with the phasor rotated one step each.
#[inline(always)]
fn chunk<V: Lanes, const FIT: bool>(
    k: &Constants<V>,
    s: &mut Stepper<V>,
    fit: &mut FitSums<V>,
    steps: u64,
    fit_mask: V,
) {
    for _ in 0..steps {
        let sin_end = s.sin_end.mul(k.step_cos).add(s.cos_end.mul(k.step_sin));
        let cos_end = s.cos_end.mul(k.step_cos).sub(s.sin_end.mul(k.step_sin));
        sample::<V, FIT>(k, s, fit, sin_end, cos_end, fit_mask);
    }
}

/// Steps one group of lanes from rest to its longest run's end; returns each real lane's fit.
#[inline(always)]
fn run_group_in<V: Lanes>(
    coefficients: &ExactCoefficients,
    amplitude_m: f64,
    dt_s: f64,
    lanes: &[LanePlan; LANES],
) -> Vec<(usize, SineFitAccumulator<6>)> {
    let c = coefficients;
    let h = dt_s;
    let per_lane =
        |f: &dyn Fn(&LanePlan) -> f64| V::from_array(std::array::from_fn(|i| f(&lanes[i])));
    let k = Constants {
        phi: c.phi.map(|row| row.map(V::splat)),
        gamma: c.gamma.map(|row| row.map(V::splat)),
        accel_a: c.accel_a.map(|row| row.map(V::splat)),
        accel_b: c.accel_b.map(V::splat),
        amplitude_m: V::splat(amplitude_m),
        step_sin: per_lane(&|l| (l.omega_rad_per_s * h).sin_cos().0),
        step_cos: per_lane(&|l| (l.omega_rad_per_s * h).sin_cos().1),
        half_sin: per_lane(&|l| (0.5 * l.omega_rad_per_s * h).sin_cos().0),
        half_cos: per_lane(&|l| (0.5 * l.omega_rad_per_s * h).sin_cos().1),
    };
    let zero = V::splat(0.0);
    let mut s = Stepper {
        x: [zero; 4],
        sin_end: zero,
        cos_end: V::splat(1.0),
        road_start_m: zero,
    };
    let mut fit = FitSums {
        sums: [zero; 5],
        rhs: [[zero; 3]; 6],
        sum_sq: [zero; 6],
    };
    let last = lanes.iter().map(|l| l.total_steps).max().unwrap_or(0);
    let mut out = Vec::with_capacity(LANES);
    let mut n = 0u64;
    while n < last {
        // The next event after sample n: an anchor, a fit window opening after its sample, or
        // a run's last sample.
        let mut event = (n / ANCHOR_STEPS + 1) * ANCHOR_STEPS;
        for l in lanes {
            for bound in [l.settle_steps, l.total_steps] {
                if bound > n && bound < event {
                    event = bound;
                }
            }
        }
        let event = event.min(last);
        // Samples n + 1 ..= event: each lane is in its fit window for all of them or none.
        let fitting: [bool; LANES] =
            std::array::from_fn(|i| lanes[i].settle_steps <= n && n < lanes[i].total_steps);
        let fit_mask = V::from_array(fitting.map(|f| f64::from_bits(if f { u64::MAX } else { 0 })));
        let anchored = event % ANCHOR_STEPS == 0;
        let rotated = event - n - u64::from(anchored);
        let any_fit = fitting.iter().any(|&f| f);
        if any_fit {
            chunk::<V, true>(&k, &mut s, &mut fit, rotated, fit_mask);
        } else {
            chunk::<V, false>(&k, &mut s, &mut fit, rotated, fit_mask);
        }
        if anchored {
            let t_s = event as f64 * h;
            let phasor: [(f64, f64); LANES] =
                std::array::from_fn(|i| (lanes[i].omega_rad_per_s * t_s).sin_cos());
            let sin_end = V::from_array(phasor.map(|p| p.0));
            let cos_end = V::from_array(phasor.map(|p| p.1));
            if any_fit {
                sample::<V, true>(&k, &mut s, &mut fit, sin_end, cos_end, fit_mask);
            } else {
                sample::<V, false>(&k, &mut s, &mut fit, sin_end, cos_end, fit_mask);
            }
        }
        n = event;
        for (i, l) in lanes.iter().enumerate() {
            if let (Some(index), true) = (l.index, l.total_steps == n) {
                let lane = |v: V| v.to_array()[i];
                let acc = SineFitAccumulator::from_sums(
                    l.frequency_hz,
                    (l.total_steps - l.settle_steps) as usize,
                    fit.sums.map(lane),
                    fit.rhs.map(|r| r.map(lane)),
                    fit.sum_sq.map(lane),
                );
                out.push((index, acc));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::{run_sweep_each, Settle};

    /// The benchmark sweep of BENCHMARKS.md: 0.1 to 25 Hz in 0.1 Hz steps, 10 s settle, 10
    /// cycles.
    fn benchmark_sweep() -> (SineRun, Vec<f64>) {
        let template = SineRun {
            amplitude_m: 0.02,
            frequency_hz: 1.0,
            dt_s: 1e-3,
            integrator: Integrator::Exact,
            settle: Settle::Seconds(10.0),
            cycles: 10,
        };
        (template, (1..=250).map(|i| i as f64 * 0.1).collect())
    }

    #[test]
    fn lanes_are_bit_identical_to_one_frequency_at_a_time_on_every_sweep_frequency() {
        let params = Params::paper_base_case();
        let (template, frequencies) = benchmark_sweep();
        let reference =
            run_sweep_each(&params, &SuspensionMode::Passive, &template, &frequencies).unwrap();
        for backend in [Backend::Portable, Backend::Avx] {
            if !backend.is_available() {
                eprintln!(
                    "{} is not available on this CPU: not tested",
                    backend.name()
                );
                continue;
            }
            let lanes = run_sweep_lanes(&params, &template, &frequencies, backend).unwrap();
            assert_eq!(lanes.len(), reference.len());
            for (got, want) in lanes.iter().zip(&reference) {
                // PartialEq on f64 would let -0.0 equal 0.0: compare the bits.
                let bits = |r: &SineRunResult| {
                    r.gains
                        .map(|g| [g.measured_gain, g.measured_phase_deg].map(f64::to_bits))
                };
                assert_eq!(got.run, want.run);
                assert_eq!(
                    (got.steps, got.settle_s, got.window_s),
                    (want.steps, want.settle_s, want.window_s)
                );
                assert_eq!(
                    bits(got),
                    bits(want),
                    "{} at {} Hz: {:?} vs {:?}",
                    backend.name(),
                    want.run.frequency_hz,
                    got.gains,
                    want.gains
                );
                assert_eq!(got, want);
            }
        }
    }
}
