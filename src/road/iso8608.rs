//! ISO 8608 random roads: a seeded, reproducible realisation of a road roughness class A..H.
//!
//! ISO 8608 gives the one-sided displacement PSD of a road as
//! Gd(n) = Gd(n0) (n / n0)^-2, with n the spatial frequency [cycles/m], n0 = 0.1 cycles/m and
//! Gd(n0) the class's geometric mean (16e-6 m^3 for class A, times 4 for each class after it).
//!
//! The road is realised as a **sum of 256 cosines** over the ISO band n = 0.011 .. 2.816 cycles/m
//! (8 octaves from 0.011, 32 log-spaced bins per octave):
//! z(x) = sum_k A_k cos(2 pi n_k x + phi_k), with A_k = sqrt(2 P_k) and P_k the integral of
//! Gd over bin k (so each bin carries exactly the class's power), n_k drawn uniformly inside
//! bin k (which keeps the sum from repeating: equally spaced lines would make it periodic) and
//! phi_k uniform in [0, 2 pi). Driven over at speed v, x = v t. Everything is drawn once, at
//! construction, from SplitMix64 seeded with the seed; evaluation is 256 cosines and no
//! allocation: about 3 us per evaluation in a release build on the project's machine, so the
//! three evaluations per step of a 1 kHz loop take under 1 % of a core. (A precomputed grid
//! would be cheaper per step but bounds the run length; the sum has no end.)
//!
//! **Determinism:** the generator, the bin edges and the amplitudes use only IEEE arithmetic
//! and `sqrt` (correctly rounded everywhere), and the cosines come from the pure-Rust `libm`
//! crate rather than the platform's maths library, so the same class, speed and seed give a
//! bit-identical road on every machine.
//!
//! **Start:** the constant z(0) is subtracted, so the road starts at 0 (static equilibrium)
//! without a jump; it is 0 before t = 0. A constant offset changes nothing but the mean, which
//! the PSD does not see (the band starts at 0.011 cycles/m).

use std::f64::consts::TAU;

use super::error::{positive, RoadQuantity as Q};
use super::rng::SplitMix64;
use super::{Road, RoadError};

/// The ISO 8608 reference spatial frequency n0 [cycles/m].
pub const ISO8608_REFERENCE_SPATIAL_FREQUENCY_CYCLES_PER_M: f64 = 0.1;
/// The lowest spatial frequency realised [cycles/m] (ISO 8608's band starts here).
pub const ISO8608_MIN_SPATIAL_FREQUENCY_CYCLES_PER_M: f64 = 0.011;
/// Octaves realised above [`ISO8608_MIN_SPATIAL_FREQUENCY_CYCLES_PER_M`].
pub const ISO8608_OCTAVES: usize = 8;
/// Cosine terms per octave.
pub const ISO8608_TERMS_PER_OCTAVE: usize = 32;
/// Cosine terms in all: 256.
pub const ISO8608_TERMS: usize = ISO8608_OCTAVES * ISO8608_TERMS_PER_OCTAVE;
/// The highest spatial frequency realised [cycles/m]: 0.011 * 2^8 = 2.816 (ISO 8608: 2.83).
pub const ISO8608_MAX_SPATIAL_FREQUENCY_CYCLES_PER_M: f64 =
    ISO8608_MIN_SPATIAL_FREQUENCY_CYCLES_PER_M * (1 << ISO8608_OCTAVES) as f64;
/// 2^(1/32), the ratio between neighbouring bin edges (a literal, so no `powf` is involved).
const BIN_RATIO: f64 = 1.021_897_148_654_116_6;

/// An ISO 8608 road roughness class.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum RoughnessClass {
    /// Very good, Gd(n0) = 16e-6 m^3.
    A,
    /// Good, 64e-6 m^3.
    B,
    /// Average, 256e-6 m^3.
    C,
    /// Poor, 1024e-6 m^3.
    D,
    /// Very poor, 4096e-6 m^3.
    E,
    /// 16384e-6 m^3.
    F,
    /// 65536e-6 m^3.
    G,
    /// 262144e-6 m^3.
    H,
}

impl RoughnessClass {
    /// All classes, A first.
    pub const ALL: [RoughnessClass; 8] = [
        RoughnessClass::A,
        RoughnessClass::B,
        RoughnessClass::C,
        RoughnessClass::D,
        RoughnessClass::E,
        RoughnessClass::F,
        RoughnessClass::G,
        RoughnessClass::H,
    ];

    /// The class from its letter, `A` to `H` (either case); `None` otherwise.
    pub fn from_letter(letter: &str) -> Option<Self> {
        let upper = letter.trim().to_ascii_uppercase();
        Self::ALL.into_iter().find(|c| c.letter() == upper)
    }

    /// The class's letter.
    pub fn letter(self) -> &'static str {
        ["A", "B", "C", "D", "E", "F", "G", "H"][self as usize]
    }

    /// The class's geometric-mean Gd(n0) [m^3]: 16e-6 * 4^k for the k-th class.
    pub fn reference_psd_m3(self) -> f64 {
        16e-6 * (1u64 << (2 * self as u32)) as f64
    }

    /// The class's limits on Gd(n0) [m^3]: from half to twice the geometric mean (class A
    /// reaches down to 0).
    pub fn psd_limits_m3(self) -> (f64, f64) {
        let mean = self.reference_psd_m3();
        let lower = if self == RoughnessClass::A {
            0.0
        } else {
            mean / 2.0
        };
        (lower, 2.0 * mean)
    }

    /// The class's displacement PSD Gd(n) [m^3] at spatial frequency `n_cycles_per_m`.
    pub fn displacement_psd_m3(self, n_cycles_per_m: f64) -> f64 {
        let ratio = ISO8608_REFERENCE_SPATIAL_FREQUENCY_CYCLES_PER_M / n_cycles_per_m;
        self.reference_psd_m3() * ratio * ratio
    }

    /// The power [m^2] of Gd between spatial frequencies `a` and `b` [cycles/m]:
    /// Gd(n0) n0^2 (1/a - 1/b).
    pub fn band_power_m2(self, a_cycles_per_m: f64, b_cycles_per_m: f64) -> f64 {
        let n0 = ISO8608_REFERENCE_SPATIAL_FREQUENCY_CYCLES_PER_M;
        self.reference_psd_m3() * n0 * n0 * (1.0 / a_cycles_per_m - 1.0 / b_cycles_per_m)
    }
}

/// One cosine of the sum.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Term {
    amplitude_m: f64,
    angular_frequency_rad_per_s: f64,
    phase_rad: f64,
}

/// A seeded ISO 8608 random road, driven over at a constant speed (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct Iso8608 {
    class: RoughnessClass,
    vehicle_speed_m_per_s: f64,
    seed: u64,
    terms: Vec<Term>,
    offset_m: f64,
}

impl Iso8608 {
    /// A class-`class` road at `vehicle_speed_m_per_s` [m/s] (finite, > 0), realised from
    /// `seed`.
    pub fn new(
        class: RoughnessClass,
        vehicle_speed_m_per_s: f64,
        seed: u64,
    ) -> Result<Self, RoadError> {
        let v = positive(Q::VehicleSpeed, vehicle_speed_m_per_s)?;
        let mut rng = SplitMix64::new(seed);
        let mut terms = Vec::with_capacity(ISO8608_TERMS);
        let mut lower = ISO8608_MIN_SPATIAL_FREQUENCY_CYCLES_PER_M;
        for k in 0..ISO8608_TERMS {
            // Octave edges exactly, between them repeated multiplication.
            let upper = if (k + 1) % ISO8608_TERMS_PER_OCTAVE == 0 {
                ISO8608_MIN_SPATIAL_FREQUENCY_CYCLES_PER_M
                    * (1u64 << ((k + 1) / ISO8608_TERMS_PER_OCTAVE)) as f64
            } else {
                lower * BIN_RATIO
            };
            let n = lower + rng.next_f64() * (upper - lower);
            let phase_rad = TAU * rng.next_f64();
            terms.push(Term {
                amplitude_m: (2.0 * class.band_power_m2(lower, upper)).sqrt(),
                angular_frequency_rad_per_s: TAU * n * v,
                phase_rad,
            });
            lower = upper;
        }
        let offset_m = terms
            .iter()
            .map(|t| t.amplitude_m * libm::cos(t.phase_rad))
            .sum();
        Ok(Self {
            class,
            vehicle_speed_m_per_s: v,
            seed,
            terms,
            offset_m,
        })
    }

    /// The roughness class.
    pub fn class(&self) -> RoughnessClass {
        self.class
    }

    /// The vehicle speed [m/s].
    pub fn vehicle_speed_m_per_s(&self) -> f64 {
        self.vehicle_speed_m_per_s
    }

    /// The seed.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// The standard deviation [m] of the realised road: sqrt of the sum of A_k^2 / 2, i.e. the
    /// class's power over the realised band.
    pub fn rms_m(&self) -> f64 {
        self.terms
            .iter()
            .map(|t| 0.5 * t.amplitude_m * t.amplitude_m)
            .sum::<f64>()
            .sqrt()
    }

    /// The realised temporal frequency band [Hz]: the spatial band times the speed.
    pub fn frequency_band_hz(&self) -> (f64, f64) {
        (
            ISO8608_MIN_SPATIAL_FREQUENCY_CYCLES_PER_M * self.vehicle_speed_m_per_s,
            ISO8608_MAX_SPATIAL_FREQUENCY_CYCLES_PER_M * self.vehicle_speed_m_per_s,
        )
    }
}

impl Road for Iso8608 {
    #[inline]
    fn displacement_m(&self, t_s: f64) -> f64 {
        if t_s.is_nan() || t_s <= 0.0 {
            return 0.0;
        }
        let mut sum_m = 0.0;
        for term in &self.terms {
            sum_m += term.amplitude_m
                * libm::cos(term.angular_frequency_rad_per_s * t_s + term.phase_rad);
        }
        sum_m - self.offset_m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// In-place iterative radix-2 FFT (test helper; `re.len()` a power of two).
    fn fft(re: &mut [f64], im: &mut [f64]) {
        let n = re.len();
        let mut j = 0;
        for i in 1..n {
            let mut bit = n >> 1;
            while j & bit != 0 {
                j ^= bit;
                bit >>= 1;
            }
            j |= bit;
            if i < j {
                re.swap(i, j);
                im.swap(i, j);
            }
        }
        let mut len = 2;
        while len <= n {
            let angle = -TAU / len as f64;
            for start in (0..n).step_by(len) {
                for k in 0..len / 2 {
                    let (s, c) = (angle * k as f64).sin_cos();
                    let (a, b) = (start + k, start + k + len / 2);
                    let (xr, xi) = (re[b] * c - im[b] * s, re[b] * s + im[b] * c);
                    re[b] = re[a] - xr;
                    im[b] = im[a] - xi;
                    re[a] += xr;
                    im[a] += xi;
                }
            }
            len <<= 1;
        }
    }

    /// Welch estimate of the one-sided PSD [m^2/Hz] of `x` sampled at `fs_hz`: Hann window,
    /// `segment` samples per segment, 50 % overlap. Returns (frequency step [Hz], PSD).
    fn welch(x: &[f64], fs_hz: f64, segment: usize) -> (f64, Vec<f64>) {
        let window: Vec<f64> = (0..segment)
            .map(|i| 0.5 - 0.5 * (TAU * i as f64 / segment as f64).cos())
            .collect();
        let window_power: f64 = window.iter().map(|w| w * w).sum();
        let mut psd = vec![0.0; segment / 2 + 1];
        let mut count = 0;
        let mut start = 0;
        while start + segment <= x.len() {
            let mean = x[start..start + segment].iter().sum::<f64>() / segment as f64;
            let mut re: Vec<f64> = (0..segment)
                .map(|i| (x[start + i] - mean) * window[i])
                .collect();
            let mut im = vec![0.0; segment];
            fft(&mut re, &mut im);
            for (k, p) in psd.iter_mut().enumerate() {
                let one_sided = if k == 0 || k == segment / 2 { 1.0 } else { 2.0 };
                *p += one_sided * (re[k] * re[k] + im[k] * im[k]) / (fs_hz * window_power);
            }
            count += 1;
            start += segment / 2;
        }
        psd.iter_mut().for_each(|p| *p /= count as f64);
        (fs_hz / segment as f64, psd)
    }

    #[test]
    fn class_values_are_the_standard_ones() {
        let expected = [
            16.0, 64.0, 256.0, 1024.0, 4096.0, 16384.0, 65536.0, 262144.0,
        ];
        for (class, e) in RoughnessClass::ALL.into_iter().zip(expected) {
            assert_eq!(class.reference_psd_m3(), e * 1e-6);
            assert_eq!(RoughnessClass::from_letter(class.letter()), Some(class));
        }
        assert_eq!(RoughnessClass::from_letter("c"), Some(RoughnessClass::C));
        assert_eq!(RoughnessClass::from_letter("I"), None);
        assert_eq!(RoughnessClass::C.displacement_psd_m3(0.1), 256e-6);
        assert!((RoughnessClass::C.displacement_psd_m3(0.2) - 64e-6).abs() < 1e-18);
        assert_eq!(ISO8608_MAX_SPATIAL_FREQUENCY_CYCLES_PER_M, 2.816);
        assert!((BIN_RATIO.powi(32) - 2.0).abs() < 1e-14);
    }

    /// The realised PSD matches the class in every octave band of the realised spatial band
    /// 0.011 .. 2.816 cycles/m: the band power of a Welch estimate, turned into an estimate of
    /// Gd(n0), is within 5 % of the class value in the six inner octaves and within 10 % in
    /// the two edge octaves (where the window leaks power across the band edges; measured:
    /// -4.4 % in the lowest octave, under 1.6 % elsewhere), and every estimate falls inside the
    /// class's limits. Welch: 2^17 samples at 64 Hz, 10 m/s, Hann segments of 2^14, 50 % overlap.
    #[test]
    fn psd_matches_the_class() {
        let v = 10.0;
        let fs_hz = 64.0; // Nyquist 32 Hz > 2.816 cycles/m * 10 m/s = 28.16 Hz
        let class = RoughnessClass::D;
        let road = Iso8608::new(class, v, 42).unwrap();
        let x: Vec<f64> = (0..1 << 17)
            .map(|i| road.displacement_m(i as f64 / fs_hz))
            .collect();
        let (df_hz, psd_m2_per_hz) = welch(&x, fs_hz, 1 << 14);
        for octave in 0..ISO8608_OCTAVES {
            let a = ISO8608_MIN_SPATIAL_FREQUENCY_CYCLES_PER_M * (1 << octave) as f64;
            let b = 2.0 * a;
            // Sum the PSD over the band in temporal frequency: f = n v.
            let power_m2: f64 = psd_m2_per_hz
                .iter()
                .enumerate()
                .filter(|(k, _)| {
                    let f = *k as f64 * df_hz;
                    f >= a * v && f < b * v
                })
                .map(|(_, p)| p * df_hz)
                .sum();
            let estimate_m3 = class.reference_psd_m3() * power_m2 / class.band_power_m2(a, b);
            let error = estimate_m3 / class.reference_psd_m3() - 1.0;
            let tolerance = if octave == 0 || octave == ISO8608_OCTAVES - 1 {
                0.10
            } else {
                0.05
            };
            assert!(
                error.abs() < tolerance,
                "octave {a}..{b} cycles/m: Gd(n0) estimate {estimate_m3:e} m^3, error {error:.3}"
            );
            let (lo, hi) = class.psd_limits_m3();
            assert!(estimate_m3 > lo && estimate_m3 < hi);
        }
        // And the variance is the class's power over the band.
        let mean = x.iter().sum::<f64>() / x.len() as f64;
        let var = x.iter().map(|z| (z - mean).powi(2)).sum::<f64>() / x.len() as f64;
        let expected = class.band_power_m2(
            ISO8608_MIN_SPATIAL_FREQUENCY_CYCLES_PER_M,
            ISO8608_MAX_SPATIAL_FREQUENCY_CYCLES_PER_M,
        );
        assert!((road.rms_m().powi(2) / expected - 1.0).abs() < 1e-9);
        assert!(
            (var / expected - 1.0).abs() < 0.3,
            "variance {var:e} vs {expected:e}"
        );
    }

    #[test]
    fn same_seed_same_road_other_seed_other_road() {
        let a = Iso8608::new(RoughnessClass::C, 20.0, 7).unwrap();
        let b = Iso8608::new(RoughnessClass::C, 20.0, 7).unwrap();
        let c = Iso8608::new(RoughnessClass::C, 20.0, 8).unwrap();
        assert_eq!(a, b);
        for i in 0..1000 {
            let t = i as f64 * 0.0137;
            assert_eq!(a.displacement_m(t).to_bits(), b.displacement_m(t).to_bits());
        }
        assert_ne!(a.displacement_m(1.0), c.displacement_m(1.0));
    }

    /// Pinned values: the same seed must give this road on every machine and every build.
    #[test]
    fn pinned_values_for_seed_1() {
        let road = Iso8608::new(RoughnessClass::C, 20.0, 1).unwrap();
        let got: Vec<u64> = [0.5, 1.0, 10.0, 1000.0]
            .iter()
            .map(|&t| road.displacement_m(t).to_bits())
            .collect();
        assert_eq!(
            got,
            PINNED_SEED_1,
            "values {:?}",
            got.iter().map(|b| f64::from_bits(*b)).collect::<Vec<_>>()
        );
    }

    const PINNED_SEED_1: [u64; 4] = [
        4572609354450767050,
        13806454369292189327,
        13788174196722588648,
        13800296744947510244,
    ];

    #[test]
    fn starts_at_zero_and_scales_with_class() {
        let c = Iso8608::new(RoughnessClass::C, 20.0, 3).unwrap();
        let d = Iso8608::new(RoughnessClass::D, 20.0, 3).unwrap();
        assert_eq!(c.displacement_m(0.0), 0.0);
        assert!(c.displacement_m(1e-6).abs() < 1e-6);
        // Same seed, class D is twice the amplitude of class C (4x the PSD).
        assert!((d.displacement_m(2.5) - 2.0 * c.displacement_m(2.5)).abs() < 1e-12);
        let (lo_hz, hi_hz) = c.frequency_band_hz();
        assert!((lo_hz - 0.22).abs() < 1e-12 && (hi_hz - 56.32).abs() < 1e-12);
    }

    #[test]
    fn rejects_bad_speed_naming_it() {
        let err = Iso8608::new(RoughnessClass::A, 0.0, 1).unwrap_err();
        assert!(err.to_string().contains("road_vehicle_speed = 0"), "{err}");
    }
}
