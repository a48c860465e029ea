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
//! Layout: the runs are packed into groups of four lanes ([`pack_groups`]). A group's first
//! lane takes the longest run left; each other lane then takes, one after another, the longest
//! runs left that still end within the first lane's run, so few lane-steps are spare (the
//! benchmark sweep: 1.2 %, against 7.1 % when four runs of neighbouring lengths stepped side
//! by side and the shorter ones idled until the longest ended). A lane starts each of its runs
//! from rest, so the lanes of a group are at different step numbers of their runs. The loop runs
//! in chunks between events (a lane's phasor re-anchoring every [`super::ANCHOR_STEPS`] of its
//! own run, its fit window opening, its run ending), so no lane branches inside a chunk; an
//! anchoring lane takes its exact `sin_cos` on the chunk's last sample. A chunk where no lane
//! is in its fit window skips the fit; one where every lane is skips the masks; in the others
//! a lane outside its window has its basis (sin, cos, 1) ANDed to +0.0, so it adds +0.0 or
//! -0.0 to each sum, which leaves the sum unchanged (a sum that starts at +0.0 is never -0.0,
//! and x + -0.0 is x for every x).
//!
//! The fit's sums of squares (which only the fit's residual needs) are not accumulated: a sweep
//! reports gains and phases, never the residual.

use std::f64::consts::PI;

use rayon::prelude::*;

use super::{plan_sine, sine_result, SimError, SinePlan, SineRun, SineRunResult, ANCHOR_STEPS};
use crate::analysis::SineFitAccumulator;
use crate::model::{ExactCoefficients, Integrator, Model, Params, SuspensionMode};

/// Frequencies stepped at once (a multiple of 4, the f64 lanes of an AVX register).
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
    let lengths: Vec<u64> = runs.iter().map(|(_, plan)| plan.total_steps).collect();
    let groups: Vec<[Vec<LanePlan>; LANES]> = pack_groups(&lengths)
        .into_iter()
        .map(|lanes| {
            lanes.map(|queue| {
                queue
                    .into_iter()
                    .map(|i| LanePlan::new(&runs[i].0, &runs[i].1, i))
                    .collect()
            })
        })
        .collect();
    let amplitude_m = template.amplitude_m;
    let dt_s = template.dt_s;
    // Each group its own job, longest first (pack_groups makes them in that order): a core
    // that is done takes the next, and the last to start are the shortest, so the cores finish
    // close together.
    let fits: Vec<(usize, SineFitAccumulator<6>)> = groups
        .par_iter()
        .with_max_len(1)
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

/// Packs runs of `lengths_steps` into groups of [`LANES`] lanes, each lane a queue of run
/// indices stepped one after another: a group's first lane takes the longest run left, and each
/// other lane in turn the longest runs left that fit in what remains of the first lane's length.
/// Groups come longest first; every run is in exactly one lane.
fn pack_groups(lengths_steps: &[u64]) -> Vec<[Vec<usize>; LANES]> {
    let mut left: Vec<usize> = (0..lengths_steps.len()).collect();
    // Longest first; equal lengths in their given order.
    left.sort_by_key(|&i| std::cmp::Reverse(lengths_steps[i]));
    let mut groups = Vec::new();
    while !left.is_empty() {
        let lead = left.remove(0);
        let horizon_steps = lengths_steps[lead];
        let group: [Vec<usize>; LANES] = std::array::from_fn(|lane| {
            if lane == 0 {
                return vec![lead];
            }
            let mut queue = Vec::new();
            let mut used_steps = 0;
            // `left` is longest first: the first run that fits is the longest that fits.
            while let Some(at) = left
                .iter()
                .position(|&i| used_steps + lengths_steps[i] <= horizon_steps)
            {
                let run = left.remove(at);
                used_steps += lengths_steps[run];
                queue.push(run);
            }
            queue
        });
        groups.push(group);
    }
    groups
}

/// One run of a lane.
#[derive(Debug, Clone, Copy)]
struct LanePlan {
    /// Where its result goes.
    index: usize,
    frequency_hz: f64,
    omega_rad_per_s: f64,
    /// The fit takes the samples after this one...
    settle_steps: u64,
    /// ...up to and including this one, the last.
    total_steps: u64,
}

impl LanePlan {
    fn new(run: &SineRun, plan: &SinePlan, index: usize) -> Self {
        Self {
            index,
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
    lanes: &[Vec<LanePlan>; LANES],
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

    /// 256-bit registers a value of the lanes takes.
    const REGISTERS: usize = LANES / 4;

    /// The AVX back end: four lanes to a 256-bit register. Only ever made inside
    /// [`run_group`], which runs only where the CPU has AVX: that is what makes the intrinsics
    /// below sound.
    #[derive(Clone, Copy)]
    pub(super) struct Avx([__m256d; REGISTERS]);

    /// `$op` on each register of two values (a macro, not a closure: a closure would be a
    /// function of its own, compiled without AVX).
    macro_rules! each {
        ($a:expr, $b:expr, $op:ident) => {{
            let mut out = $a.0;
            for (o, b) in out.iter_mut().zip($b.0) {
                // SAFETY: AVX is present (see the type).
                *o = unsafe { $op(*o, b) };
            }
            Avx(out)
        }};
    }

    impl Lanes for Avx {
        #[inline(always)]
        fn from_array(values: [f64; LANES]) -> Self {
            // SAFETY: AVX is present (see the type).
            let mut out = [unsafe { _mm256_setzero_pd() }; REGISTERS];
            for (r, v) in out.iter_mut().enumerate() {
                // SAFETY: AVX is present; the load reads four f64 of `values`.
                *v = unsafe { _mm256_loadu_pd(values[4 * r..].as_ptr()) };
            }
            Avx(out)
        }
        #[inline(always)]
        fn to_array(self) -> [f64; LANES] {
            let mut out = [0.0; LANES];
            for (r, &v) in self.0.iter().enumerate() {
                // SAFETY: AVX is present; the store writes four f64 of `out`.
                unsafe { _mm256_storeu_pd(out[4 * r..].as_mut_ptr(), v) };
            }
            out
        }
        #[inline(always)]
        fn splat(value: f64) -> Self {
            // SAFETY: AVX is present (see the type).
            Avx([unsafe { _mm256_set1_pd(value) }; REGISTERS])
        }
        #[inline(always)]
        fn add(self, other: Self) -> Self {
            each!(self, other, _mm256_add_pd)
        }
        #[inline(always)]
        fn sub(self, other: Self) -> Self {
            each!(self, other, _mm256_sub_pd)
        }
        #[inline(always)]
        fn mul(self, other: Self) -> Self {
            each!(self, other, _mm256_mul_pd)
        }
        #[inline(always)]
        fn and(self, mask: Self) -> Self {
            each!(self, mask, _mm256_and_pd)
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
        lanes: &[Vec<LanePlan>; LANES],
    ) -> Vec<(usize, SineFitAccumulator<6>)> {
        run_group_in::<Avx>(coefficients, amplitude_m, dt_s, lanes)
    }
}

/// What does not change while a lane steps one run.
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

/// The sums of `SineFitAccumulator<6>` over the road and the five outputs, lane by lane (not
/// the sums of squares: see the module's docs).
struct FitSums<V> {
    sums: [V; 5],
    rhs: [[V; 3]; 6],
}

/// Which lanes of a chunk add their samples to their fits.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Fitting {
    None,
    /// Those whose lane of the mask is all ones.
    Some,
    All,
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
/// outputs and, with `FIT`, the fit of the lanes whose `fit_mask` is all ones (of every lane
/// without `MASK`).
#[inline(always)]
fn sample<V: Lanes, const FIT: bool, const MASK: bool>(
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
    s.x = x;
    s.sin_end = sin_end;
    s.cos_end = cos_end;
    s.road_start_m = road_end_m;
    if FIT {
        let sprung_accel = row_dot(&k.accel_a[0], &x).add(k.accel_b[0].mul(road_end_m));
        // Outside its window a lane's basis is +0.0, so each of its terms is +0.0 or -0.0 (its
        // values are finite: the exact step is stable) and leaves its sums unchanged.
        let (sn, cs) = if MASK {
            (sin_end.and(fit_mask), cos_end.and(fit_mask))
        } else {
            (sin_end, cos_end)
        };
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
            sprung_accel,
        ];
        for (rhs, y) in fit.rhs.iter_mut().zip(channels) {
            add(&mut rhs[0], y.mul(sn));
            add(&mut rhs[1], y.mul(cs));
            add(&mut rhs[2], if MASK { y.and(fit_mask) } else { y });
        }
    }
}

/// The phasor rotated one step.
#[inline(always)]
fn rotate<V: Lanes>(k: &Constants<V>, s: &Stepper<V>) -> (V, V) {
    (
        s.sin_end.mul(k.step_cos).add(s.cos_end.mul(k.step_sin)),
        s.cos_end.mul(k.step_cos).sub(s.sin_end.mul(k.step_sin)),
    )
}

/// `steps` samples with the phasor rotated one step each.
#[inline(always)]
fn chunk<V: Lanes, const FIT: bool, const MASK: bool>(
    k: &Constants<V>,
    s: &mut Stepper<V>,
    fit: &mut FitSums<V>,
    steps: u64,
    fit_mask: V,
) {
    for _ in 0..steps {
        let (sin_end, cos_end) = rotate(k, s);
        sample::<V, FIT, MASK>(k, s, fit, sin_end, cos_end, fit_mask);
    }
}

/// [`chunk`] for the lanes `fitting` says.
#[inline(always)]
fn chunk_fitting<V: Lanes>(
    k: &Constants<V>,
    s: &mut Stepper<V>,
    fit: &mut FitSums<V>,
    steps: u64,
    fitting: Fitting,
    fit_mask: V,
) {
    match fitting {
        Fitting::None => chunk::<V, false, false>(k, s, fit, steps, fit_mask),
        Fitting::Some => chunk::<V, true, true>(k, s, fit, steps, fit_mask),
        Fitting::All => chunk::<V, true, false>(k, s, fit, steps, fit_mask),
    }
}

/// [`sample`] for the lanes `fitting` says.
#[inline(always)]
fn sample_fitting<V: Lanes>(
    k: &Constants<V>,
    s: &mut Stepper<V>,
    fit: &mut FitSums<V>,
    (sin_end, cos_end): (V, V),
    fitting: Fitting,
    fit_mask: V,
) {
    match fitting {
        Fitting::None => sample::<V, false, false>(k, s, fit, sin_end, cos_end, fit_mask),
        Fitting::Some => sample::<V, true, true>(k, s, fit, sin_end, cos_end, fit_mask),
        Fitting::All => sample::<V, true, false>(k, s, fit, sin_end, cos_end, fit_mask),
    }
}

/// `v` with lane `lane` set to `value`.
#[inline(always)]
fn with_lane<V: Lanes>(v: V, lane: usize, value: f64) -> V {
    let mut values = v.to_array();
    values[lane] = value;
    V::from_array(values)
}

/// Steps one group: each lane its queue of runs, each run from rest; returns each run's fit.
#[inline(always)]
fn run_group_in<V: Lanes>(
    coefficients: &ExactCoefficients,
    amplitude_m: f64,
    dt_s: f64,
    lanes: &[Vec<LanePlan>; LANES],
) -> Vec<(usize, SineFitAccumulator<6>)> {
    let c = coefficients;
    let h = dt_s;
    let zero = V::splat(0.0);
    let one = V::splat(1.0);
    // An idle lane (no run, or its queue done) rests with its road at 0: the phasor (0, 1)
    // turned by 0 each step.
    let mut k = Constants {
        phi: c.phi.map(|row| row.map(V::splat)),
        gamma: c.gamma.map(|row| row.map(V::splat)),
        accel_a: c.accel_a.map(|row| row.map(V::splat)),
        accel_b: c.accel_b.map(V::splat),
        amplitude_m: V::splat(amplitude_m),
        step_sin: zero,
        step_cos: one,
        half_sin: zero,
        half_cos: one,
    };
    let mut s = Stepper {
        x: [zero; 4],
        sin_end: zero,
        cos_end: one,
        road_start_m: zero,
    };
    let mut fit = FitSums {
        sums: [zero; 5],
        rhs: [[zero; 3]; 6],
    };
    let mut queues = lanes.each_ref().map(|queue| queue.iter());
    // Each lane's run and the samples of it made so far.
    let mut current: [Option<LanePlan>; LANES] = [None; LANES];
    let mut done_steps = [0u64; LANES];
    // Starts lane i's next run from rest, or leaves it idle at rest.
    let start_next = |i: usize,
                      run: &mut Option<LanePlan>,
                      queue: &mut std::slice::Iter<'_, LanePlan>,
                      k: &mut Constants<V>,
                      s: &mut Stepper<V>,
                      fit: &mut FitSums<V>| {
        *run = queue.next().copied();
        let ((step_sin, step_cos), (half_sin, half_cos)) = match run {
            Some(l) => (
                (l.omega_rad_per_s * h).sin_cos(),
                (0.5 * l.omega_rad_per_s * h).sin_cos(),
            ),
            None => ((0.0, 1.0), (0.0, 1.0)),
        };
        k.step_sin = with_lane(k.step_sin, i, step_sin);
        k.step_cos = with_lane(k.step_cos, i, step_cos);
        k.half_sin = with_lane(k.half_sin, i, half_sin);
        k.half_cos = with_lane(k.half_cos, i, half_cos);
        s.x = s.x.map(|v| with_lane(v, i, 0.0));
        s.sin_end = with_lane(s.sin_end, i, 0.0);
        s.cos_end = with_lane(s.cos_end, i, 1.0);
        s.road_start_m = with_lane(s.road_start_m, i, 0.0);
        fit.sums = fit.sums.map(|v| with_lane(v, i, 0.0));
        fit.rhs = fit.rhs.map(|r| r.map(|v| with_lane(v, i, 0.0)));
    };
    for i in 0..LANES {
        start_next(i, &mut current[i], &mut queues[i], &mut k, &mut s, &mut fit);
    }
    let mut out = Vec::with_capacity(lanes.iter().map(Vec::len).sum());
    while current.iter().any(Option::is_some) {
        // Samples until the first event of any lane after its sample n: its next anchor, its
        // fit window opening after its sample, or its run's last sample.
        let mut chunk_steps = u64::MAX;
        for (run, &n) in current.iter().zip(&done_steps) {
            if let Some(l) = run {
                let anchor = (n / ANCHOR_STEPS + 1) * ANCHOR_STEPS;
                for bound in [anchor, l.settle_steps, l.total_steps] {
                    if bound > n {
                        chunk_steps = chunk_steps.min(bound - n);
                    }
                }
            }
        }
        // Each lane is in its fit window for all samples of the chunk or for none.
        let fitting: [bool; LANES] =
            std::array::from_fn(|i| current[i].is_some_and(|l| l.settle_steps <= done_steps[i]));
        let fit_mask = V::from_array(fitting.map(|f| f64::from_bits(if f { u64::MAX } else { 0 })));
        let mode = if fitting.iter().all(|&f| f) {
            Fitting::All
        } else if fitting.iter().any(|&f| f) {
            Fitting::Some
        } else {
            Fitting::None
        };
        let anchored: [bool; LANES] = std::array::from_fn(|i| {
            current[i].is_some() && (done_steps[i] + chunk_steps) % ANCHOR_STEPS == 0
        });
        if anchored.iter().any(|&a| a) {
            chunk_fitting(&k, &mut s, &mut fit, chunk_steps - 1, mode, fit_mask);
            // The chunk's last sample: the anchoring lanes' phasor exact, the others' rotated.
            let (sin_end, cos_end) = rotate(&k, &s);
            let (mut sin_end, mut cos_end) = (sin_end.to_array(), cos_end.to_array());
            for i in 0..LANES {
                if let (Some(l), true) = (current[i], anchored[i]) {
                    let t_s = (done_steps[i] + chunk_steps) as f64 * h;
                    (sin_end[i], cos_end[i]) = (l.omega_rad_per_s * t_s).sin_cos();
                }
            }
            let phasor = (V::from_array(sin_end), V::from_array(cos_end));
            sample_fitting(&k, &mut s, &mut fit, phasor, mode, fit_mask);
        } else {
            chunk_fitting(&k, &mut s, &mut fit, chunk_steps, mode, fit_mask);
        }
        for i in 0..LANES {
            let Some(l) = current[i] else { continue };
            done_steps[i] += chunk_steps;
            if done_steps[i] < l.total_steps {
                continue;
            }
            let lane = |v: V| v.to_array()[i];
            out.push((
                l.index,
                SineFitAccumulator::from_sums(
                    l.frequency_hz,
                    (l.total_steps - l.settle_steps) as usize,
                    fit.sums.map(lane),
                    fit.rhs.map(|r| r.map(lane)),
                    // Not accumulated: nothing the sweep reports reads the residual.
                    [0.0; 6],
                ),
            ));
            done_steps[i] = 0;
            start_next(i, &mut current[i], &mut queues[i], &mut k, &mut s, &mut fit);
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

    /// Every back end this CPU runs gives, for every frequency, the one-frequency path's
    /// results bit for bit.
    fn assert_lanes_bit_identical(params: &Params, template: &SineRun, frequencies: &[f64]) {
        let reference =
            run_sweep_each(params, &SuspensionMode::Passive, template, frequencies).unwrap();
        for backend in [Backend::Portable, Backend::Avx] {
            if !backend.is_available() {
                eprintln!(
                    "{} is not available on this CPU: not tested",
                    backend.name()
                );
                continue;
            }
            let lanes = run_sweep_lanes(params, template, frequencies, backend).unwrap();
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

    #[test]
    fn lanes_are_bit_identical_to_one_frequency_at_a_time_on_every_sweep_frequency() {
        let (template, frequencies) = benchmark_sweep();
        assert_lanes_bit_identical(&Params::paper_base_case(), &template, &frequencies);
    }

    #[test]
    fn lanes_are_bit_identical_on_uneven_sweeps() {
        // Fewer runs than lanes (idle lanes), a repeated frequency, out of order, the
        // automatic settle time, another step and a stiffer car: runs of unrelated lengths
        // packed back to back, anchoring at different steps in one group.
        let params = Params::new(250.0, 40.0, 30_000.0, 1_500.0, 200_000.0).unwrap();
        let template = SineRun {
            amplitude_m: 0.05,
            frequency_hz: 1.0,
            dt_s: 5e-4,
            integrator: Integrator::Exact,
            settle: Settle::Auto,
            cycles: 3,
        };
        assert_lanes_bit_identical(&params, &template, &[7.0, 0.3]);
        assert_lanes_bit_identical(
            &params,
            &template,
            &[4.0, 0.25, 19.5, 4.0, 0.8, 33.3, 2.2, 11.0, 0.5, 60.0, 1.7],
        );
    }

    #[test]
    fn packing_puts_every_run_in_one_lane_within_its_group_s_first_run() {
        let (template, frequencies) = benchmark_sweep();
        let params = Params::paper_base_case();
        let lengths: Vec<u64> = frequencies
            .iter()
            .map(|&frequency_hz| {
                let run = SineRun {
                    frequency_hz,
                    ..template
                };
                plan_sine(&params, &run).unwrap().total_steps
            })
            .collect();
        let groups = pack_groups(&lengths);
        let mut seen = vec![0; lengths.len()];
        let mut group_steps = 0;
        let mut last_horizon = u64::MAX;
        for group in &groups {
            let horizon = lengths[group[0][0]];
            assert!(horizon <= last_horizon, "groups come longest first");
            last_horizon = horizon;
            group_steps += horizon;
            for queue in group {
                let lane_steps: u64 = queue.iter().map(|&i| lengths[i]).sum();
                assert!(lane_steps <= horizon);
                for &i in queue {
                    seen[i] += 1;
                }
            }
        }
        assert!(seen.iter().all(|&n| n == 1), "every run exactly once");
        let run_steps: u64 = lengths.iter().sum();
        let spare = 1.0 - run_steps as f64 / (group_steps * LANES as u64) as f64;
        assert!(spare < 0.02, "{:.1} % of lane-steps spare", spare * 100.0);
    }
}
