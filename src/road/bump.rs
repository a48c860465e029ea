//! A single bump (a speed hump, a pothole with negative height) driven over at constant speed.

use std::f64::consts::{PI, TAU};

use super::error::{finite, non_negative, positive, RoadQuantity as Q};
use super::{Road, RoadError};

/// The bump's profile along its length.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BumpShape {
    /// h sin(pi x / L): one half sine wave; the slope jumps at both ends.
    HalfSine,
    /// h (1 - cos(2 pi x / L)) / 2: a smooth hump, slope 0 at both ends.
    OneMinusCosine,
}

impl BumpShape {
    /// The ROS parameter word for this shape (`half_sine`, `one_minus_cosine`).
    pub fn as_str(self) -> &'static str {
        match self {
            BumpShape::HalfSine => "half_sine",
            BumpShape::OneMinusCosine => "one_minus_cosine",
        }
    }
}

/// A bump of `height_m` and `length_m` (along the road), met at `start_s` and driven over at
/// `vehicle_speed_m_per_s`, so it lasts `length_m / vehicle_speed_m_per_s` seconds. The road is
/// 0 before and after it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bump {
    height_m: f64,
    length_m: f64,
    vehicle_speed_m_per_s: f64,
    start_s: f64,
    shape: BumpShape,
    duration_s: f64,
}

impl Bump {
    /// A bump of `height_m` [m] (finite; negative is a dip), `length_m` [m] (finite, > 0), at
    /// `vehicle_speed_m_per_s` [m/s] (finite, > 0), starting at `start_s` [s] (finite, >= 0).
    pub fn new(
        height_m: f64,
        length_m: f64,
        vehicle_speed_m_per_s: f64,
        start_s: f64,
        shape: BumpShape,
    ) -> Result<Self, RoadError> {
        let height_m = finite(Q::BumpHeight, height_m)?;
        let length_m = positive(Q::BumpLength, length_m)?;
        let vehicle_speed_m_per_s = positive(Q::VehicleSpeed, vehicle_speed_m_per_s)?;
        let start_s = non_negative(Q::BumpStart, start_s)?;
        Ok(Self {
            height_m,
            length_m,
            vehicle_speed_m_per_s,
            start_s,
            shape,
            duration_s: length_m / vehicle_speed_m_per_s,
        })
    }

    /// The height [m].
    pub fn height_m(&self) -> f64 {
        self.height_m
    }

    /// The length along the road [m].
    pub fn length_m(&self) -> f64 {
        self.length_m
    }

    /// The vehicle speed [m/s].
    pub fn vehicle_speed_m_per_s(&self) -> f64 {
        self.vehicle_speed_m_per_s
    }

    /// When the tyre meets the bump [s].
    pub fn start_s(&self) -> f64 {
        self.start_s
    }

    /// The shape.
    pub fn shape(&self) -> BumpShape {
        self.shape
    }

    /// How long the tyre is on the bump [s].
    pub fn duration_s(&self) -> f64 {
        self.duration_s
    }
}

impl Road for Bump {
    #[inline]
    fn displacement_m(&self, t_s: f64) -> f64 {
        let tau_s = t_s - self.start_s;
        if !(tau_s > 0.0 && tau_s < self.duration_s) {
            return 0.0;
        }
        let fraction = tau_s / self.duration_s;
        match self.shape {
            BumpShape::HalfSine => self.height_m * (PI * fraction).sin(),
            BumpShape::OneMinusCosine => 0.5 * self.height_m * (1.0 - (TAU * fraction).cos()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_at_known_times() {
        // 2 m long at 10 m/s: 0.2 s, from 1.0 s to 1.2 s, peak at 1.1 s.
        for shape in [BumpShape::HalfSine, BumpShape::OneMinusCosine] {
            let bump = Bump::new(0.05, 2.0, 10.0, 1.0, shape).unwrap();
            assert!((bump.duration_s() - 0.2).abs() < 1e-15);
            assert_eq!(bump.displacement_m(0.5), 0.0);
            assert_eq!(bump.displacement_m(1.0), 0.0);
            assert!((bump.displacement_m(1.1) - 0.05).abs() < 1e-12, "{shape:?}");
            assert!(bump.displacement_m(1.2).abs() < 1e-12);
            assert_eq!(bump.displacement_m(1.2 + 1e-9), 0.0);
            assert_eq!(bump.displacement_m(5.0), 0.0);
        }
        let half = Bump::new(0.05, 2.0, 10.0, 1.0, BumpShape::HalfSine).unwrap();
        assert!((half.displacement_m(1.05) - 0.05 * 0.5_f64.sqrt()).abs() < 1e-12);
        let cos = Bump::new(0.05, 2.0, 10.0, 1.0, BumpShape::OneMinusCosine).unwrap();
        assert!((cos.displacement_m(1.05) - 0.025).abs() < 1e-12);
    }

    #[test]
    fn rejects_bad_parameters_naming_them() {
        let err = Bump::new(0.05, 0.0, 10.0, 1.0, BumpShape::HalfSine).unwrap_err();
        assert!(err.to_string().contains("road_bump_length = 0"), "{err}");
        let err = Bump::new(0.05, 1.0, -3.0, 1.0, BumpShape::HalfSine).unwrap_err();
        assert!(err.to_string().contains("road_vehicle_speed = -3"), "{err}");
        let err = Bump::new(f64::INFINITY, 1.0, 3.0, 1.0, BumpShape::HalfSine).unwrap_err();
        assert!(err.to_string().contains("road_bump_height = inf"), "{err}");
        let err = Bump::new(0.1, 1.0, 3.0, f64::NAN, BumpShape::HalfSine).unwrap_err();
        assert!(err.to_string().contains("road_bump_start = NaN"), "{err}");
    }
}
