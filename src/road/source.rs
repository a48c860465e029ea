//! [`RoadSource`]: every road behind one type, chosen and configured by the road parameters.

use std::collections::BTreeMap;

use super::error::{non_negative, positive, RoadQuantity as Q};
use super::params::*;
use super::{
    Bump, BumpShape, Chirp, Iso8608, Road, RoadError, RoughnessClass, SampledRoad, Sine, Step,
    SteppedSine, Sweep,
};

/// The road driving the model: one of the generators, samples from the `road_profile` topic, or
/// a flat road. Built from the road parameters by [`RoadSource::from_parameters`].
#[derive(Debug, Clone, PartialEq)]
pub enum RoadSource {
    /// A flat road, r = 0 (`road_source = zero`).
    Zero,
    /// `sine`: the paper's road.
    Sine(Sine),
    /// `sweep`: a stepped sine.
    SteppedSine(SteppedSine),
    /// `chirp`: a continuous sweep.
    Chirp(Chirp),
    /// `step`.
    Step(Step),
    /// `bump`.
    Bump(Bump),
    /// `iso8608`: a seeded random road.
    Iso8608(Iso8608),
    /// `topic`: samples from `road_profile`, pushed by the node.
    Sampled(SampledRoad),
}

impl Road for RoadSource {
    #[inline]
    fn displacement_m(&self, t_s: f64) -> f64 {
        match self {
            RoadSource::Zero => 0.0,
            RoadSource::Sine(r) => r.displacement_m(t_s),
            RoadSource::SteppedSine(r) => r.displacement_m(t_s),
            RoadSource::Chirp(r) => r.displacement_m(t_s),
            RoadSource::Step(r) => r.displacement_m(t_s),
            RoadSource::Bump(r) => r.displacement_m(t_s),
            RoadSource::Iso8608(r) => r.displacement_m(t_s),
            RoadSource::Sampled(r) => r.displacement_m(t_s),
        }
    }
}

impl Default for RoadSource {
    /// The paper's road, 0.02 sin(2 pi t) (the defaults of `road_source`, `road_amplitude` and
    /// `road_frequency`).
    fn default() -> Self {
        RoadSource::Sine(Sine::paper_default())
    }
}

impl RoadSource {
    /// The road chosen by `road_source` and configured by the other road parameters
    /// ([`ROAD_PARAMETERS`]); `lookup` gives a parameter's value by name, `None` (or
    /// for the default. Only the parameters of the chosen road are
    /// read and checked. A double parameter also takes an integer value (converted exactly).
    ///
    /// ```
    /// use quarter_car::road::{Road, RoadSetting, RoadSource};
    /// let road = RoadSource::from_parameters(|name| match name {
    ///     "road_source" => Some(RoadSetting::String("step".into())),
    ///     "road_step_height" => Some(RoadSetting::Double(0.1)),
    ///     _ => None,
    /// })
    /// .unwrap();
    /// assert_eq!(road.displacement_m(2.0), 0.1);
    /// ```
    pub fn from_parameters(
        lookup: impl Fn(&str) -> Option<RoadSetting>,
    ) -> Result<Self, RoadError> {
        let p = Lookup(&lookup);
        let source = p.string(Q::Source)?;
        Ok(match source.as_str() {
            "zero" => RoadSource::Zero,
            "sine" => RoadSource::Sine(Sine {
                amplitude_m: non_negative(Q::Amplitude, p.double(Q::Amplitude)?)?,
                frequency_hz: positive(Q::Frequency, p.double(Q::Frequency)?)?,
            }),
            "sweep" => RoadSource::SteppedSine(SteppedSine::new(
                &p.double_array(Q::SweepFrequencies)?,
                p.double(Q::Amplitude)?,
                p.double(Q::SweepDwell)?,
            )?),
            "chirp" => {
                let sweep = match p.string(Q::ChirpSweep)?.as_str() {
                    "linear" => Sweep::Linear,
                    "logarithmic" => Sweep::Logarithmic,
                    other => {
                        return Err(RoadError::InvalidChoice {
                            quantity: Q::ChirpSweep,
                            value: other.to_owned(),
                            expected: "linear, logarithmic",
                        })
                    }
                };
                RoadSource::Chirp(Chirp::new(
                    p.double(Q::ChirpStartFrequency)?,
                    p.double(Q::ChirpEndFrequency)?,
                    p.double(Q::ChirpDuration)?,
                    p.double(Q::Amplitude)?,
                    sweep,
                )?)
            }
            "step" => RoadSource::Step(Step::new(
                p.double(Q::StepHeight)?,
                p.double(Q::StepStart)?,
            )?),
            "bump" => {
                let shape = match p.string(Q::BumpShape)?.as_str() {
                    "half_sine" => BumpShape::HalfSine,
                    "one_minus_cosine" => BumpShape::OneMinusCosine,
                    other => {
                        return Err(RoadError::InvalidChoice {
                            quantity: Q::BumpShape,
                            value: other.to_owned(),
                            expected: "one_minus_cosine, half_sine",
                        })
                    }
                };
                RoadSource::Bump(Bump::new(
                    p.double(Q::BumpHeight)?,
                    p.double(Q::BumpLength)?,
                    p.double(Q::VehicleSpeed)?,
                    p.double(Q::BumpStart)?,
                    shape,
                )?)
            }
            "iso8608" => {
                let letter = p.string(Q::Iso8608Class)?;
                let class =
                    RoughnessClass::from_letter(&letter).ok_or(RoadError::InvalidChoice {
                        quantity: Q::Iso8608Class,
                        value: letter,
                        expected: "A, B, C, D, E, F, G, H",
                    })?;
                let seed = p.integer(Q::Seed)?;
                let seed = u64::try_from(seed).map_err(|_| RoadError::InvalidInteger {
                    quantity: Q::Seed,
                    value: seed,
                    rule: "must not be negative",
                })?;
                RoadSource::Iso8608(Iso8608::new(class, p.double(Q::VehicleSpeed)?, seed)?)
            }
            "topic" => {
                let capacity = p.integer(Q::TopicCapacity)?;
                // Beyond 2^24 samples (two 128 MiB buffers) is a mistake, not a need.
                let capacity = usize::try_from(capacity)
                    .ok()
                    .filter(|c| (2..=1 << 24).contains(c))
                    .ok_or(RoadError::InvalidInteger {
                        quantity: Q::TopicCapacity,
                        value: capacity,
                        rule: "must be between 2 and 16777216",
                    })?;
                RoadSource::Sampled(SampledRoad::new(capacity, p.double(Q::TopicMaxLead)?)?)
            }
            other => {
                return Err(RoadError::InvalidChoice {
                    quantity: Q::Source,
                    value: other.to_owned(),
                    expected: ROAD_SOURCE_CHOICES,
                })
            }
        })
    }

    /// As [`RoadSource::from_parameters`], from a map of parameter values by name.
    pub fn from_parameter_map(
        parameters: &BTreeMap<String, RoadSetting>,
    ) -> Result<Self, RoadError> {
        Self::from_parameters(|name| parameters.get(name).cloned())
    }

    /// The `road_source` word of this road.
    pub fn kind(&self) -> &'static str {
        match self {
            RoadSource::Zero => "zero",
            RoadSource::Sine(_) => "sine",
            RoadSource::SteppedSine(_) => "sweep",
            RoadSource::Chirp(_) => "chirp",
            RoadSource::Step(_) => "step",
            RoadSource::Bump(_) => "bump",
            RoadSource::Iso8608(_) => "iso8608",
            RoadSource::Sampled(_) => "topic",
        }
    }

    /// The sampled road, when `road_source = topic`, for pushing samples into.
    pub fn sampled_mut(&mut self) -> Option<&mut SampledRoad> {
        match self {
            RoadSource::Sampled(r) => Some(r),
            _ => None,
        }
    }

    /// The sampled road, when `road_source = topic`.
    pub fn sampled(&self) -> Option<&SampledRoad> {
        match self {
            RoadSource::Sampled(r) => Some(r),
            _ => None,
        }
    }
}

/// Typed reads of the road parameters, falling back to the table's defaults.
struct Lookup<'a, F: Fn(&str) -> Option<RoadSetting>>(&'a F);

impl<F: Fn(&str) -> Option<RoadSetting>> Lookup<'_, F> {
    fn value(&self, q: Q) -> Option<RoadSetting> {
        (self.0)(q.name()).or_else(|| road_parameter(q.name()).map(|p| p.default.to_setting()))
    }

    fn double(&self, name: Q) -> Result<f64, RoadError> {
        match self.value(name) {
            Some(RoadSetting::Double(v)) => Ok(v),
            Some(RoadSetting::Integer(i)) => exact_f64(name, i),
            other => Err(wrong_type(name, "double", &other)),
        }
    }

    fn integer(&self, name: Q) -> Result<i64, RoadError> {
        match self.value(name) {
            Some(RoadSetting::Integer(i)) => Ok(i),
            other => Err(wrong_type(name, "integer", &other)),
        }
    }

    fn string(&self, name: Q) -> Result<String, RoadError> {
        match self.value(name) {
            Some(RoadSetting::String(s)) => Ok(s),
            other => Err(wrong_type(name, "string", &other)),
        }
    }

    fn double_array(&self, name: Q) -> Result<Vec<f64>, RoadError> {
        match self.value(name) {
            Some(RoadSetting::DoubleArray(v)) => Ok(v),
            Some(RoadSetting::IntegerArray(v)) => {
                v.into_iter().map(|i| exact_f64(name, i)).collect()
            }
            other => Err(wrong_type(name, "double array", &other)),
        }
    }
}

fn exact_f64(name: Q, i: i64) -> Result<f64, RoadError> {
    let v = i as f64;
    // i64 -> f64 -> i128 round trip: exact iff the integer has at most 53 significant bits.
    if v as i128 == i as i128 {
        Ok(v)
    } else {
        Err(RoadError::InvalidInteger {
            quantity: name,
            value: i,
            rule: "is not exactly representable as a double",
        })
    }
}

fn wrong_type(name: Q, expected: &'static str, got: &Option<RoadSetting>) -> RoadError {
    let got = match got {
        Some(RoadSetting::Other(text)) => text.clone(),
        Some(v) => format!("{v:?}"),
        None => "NotSet".to_string(),
    };
    RoadError::WrongType {
        quantity: name,
        expected,
        got,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn build(pairs: &[(&str, RoadSetting)]) -> Result<RoadSource, RoadError> {
        let map: BTreeMap<String, RoadSetting> = pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.clone()))
            .collect();
        RoadSource::from_parameters(|name| map.get(name).cloned())
    }

    fn s(v: &str) -> RoadSetting {
        RoadSetting::String(v.to_owned())
    }

    #[test]
    fn defaults_give_the_paper_sine() {
        let road = build(&[]).unwrap();
        assert_eq!(
            road,
            RoadSource::Sine(Sine {
                amplitude_m: 0.02,
                frequency_hz: 1.0
            })
        );
        assert_eq!(road, RoadSource::default());
        assert!((road.displacement_m(0.25) - 0.02).abs() < 1e-15);
        // A parameter not set (the node passes ROS's NotSet as None) takes its default.
        let road = RoadSource::from_parameters(|_| None).unwrap();
        assert_eq!(road.kind(), "sine");
    }

    #[test]
    fn every_source_builds_from_defaults() {
        for kind in [
            "topic", "sine", "sweep", "chirp", "step", "bump", "iso8608", "zero",
        ] {
            let road = build(&[(ROAD_SOURCE, s(kind))]).unwrap();
            assert_eq!(road.kind(), kind);
            assert!(road.displacement_m(3.3).is_finite());
        }
        let mut road = build(&[(ROAD_SOURCE, s("topic"))]).unwrap();
        assert_eq!(road.displacement_m(1.0), 0.0);
        road.sampled_mut().unwrap().push(1.0, 0.01, 1.0).unwrap();
        assert_eq!(road.displacement_m(2.0), 0.01);
        assert_eq!(road.sampled().unwrap().capacity(), 1024);
    }

    #[test]
    fn parameters_configure_the_road() {
        let road = build(&[
            (ROAD_SOURCE, s("sine")),
            (ROAD_AMPLITUDE, RoadSetting::Double(0.05)),
            (ROAD_FREQUENCY, RoadSetting::Integer(2)),
        ])
        .unwrap();
        assert_eq!(
            road,
            RoadSource::Sine(Sine {
                amplitude_m: 0.05,
                frequency_hz: 2.0
            })
        );
        let road = build(&[
            (ROAD_SOURCE, s("sweep")),
            (
                ROAD_SWEEP_FREQUENCIES,
                RoadSetting::IntegerArray(vec![1, 2, 4]),
            ),
            (ROAD_SWEEP_DWELL, RoadSetting::Double(3.0)),
        ])
        .unwrap();
        match &road {
            RoadSource::SteppedSine(r) => {
                assert_eq!(r.frequencies_hz(), &[1.0, 2.0, 4.0]);
                assert_eq!(r.duration_s(), 9.0);
            }
            other => panic!("{other:?}"),
        }
        let road = build(&[(ROAD_SOURCE, s("chirp")), (ROAD_CHIRP_SWEEP, s("linear"))]).unwrap();
        assert!(
            matches!(road, RoadSource::Chirp(c) if c.sweep() == Sweep::Linear && c.end_frequency_hz() == 20.0)
        );
        let road = build(&[
            (ROAD_SOURCE, s("iso8608")),
            (ROAD_ISO8608_CLASS, s("e")),
            (ROAD_SEED, RoadSetting::Integer(99)),
            (ROAD_VEHICLE_SPEED, RoadSetting::Double(15.0)),
        ])
        .unwrap();
        assert_eq!(
            road,
            RoadSource::Iso8608(Iso8608::new(RoughnessClass::E, 15.0, 99).unwrap())
        );
        let road = build(&[(ROAD_SOURCE, s("bump")), (ROAD_BUMP_SHAPE, s("half_sine"))]).unwrap();
        assert!(matches!(road, RoadSource::Bump(b) if b.shape() == BumpShape::HalfSine));
    }

    #[test]
    fn errors_name_the_parameter_and_the_value() {
        let cases: Vec<(Vec<(&str, RoadSetting)>, &str)> = vec![
            (vec![(ROAD_SOURCE, s("gravel"))], "road_source = \"gravel\""),
            (
                vec![(ROAD_SOURCE, RoadSetting::Integer(3))],
                "road_source has the wrong type: expected string, got Integer(3)",
            ),
            (
                vec![(ROAD_AMPLITUDE, RoadSetting::Double(-1.0))],
                "road_amplitude = -1",
            ),
            (
                vec![(ROAD_FREQUENCY, RoadSetting::Boolean(true))],
                "road_frequency has the wrong type",
            ),
            (
                vec![(ROAD_FREQUENCY, RoadSetting::Integer(i64::MAX))],
                "road_frequency = 9223372036854775807",
            ),
            (
                vec![(ROAD_SOURCE, s("chirp")), (ROAD_CHIRP_SWEEP, s("cubic"))],
                "road_chirp_sweep = \"cubic\"",
            ),
            (
                vec![(ROAD_SOURCE, s("bump")), (ROAD_BUMP_SHAPE, s("square"))],
                "road_bump_shape = \"square\"",
            ),
            (
                vec![(ROAD_SOURCE, s("iso8608")), (ROAD_ISO8608_CLASS, s("Z"))],
                "road_iso8608_class = \"Z\"",
            ),
            (
                vec![
                    (ROAD_SOURCE, s("iso8608")),
                    (ROAD_SEED, RoadSetting::Integer(-5)),
                ],
                "road_seed = -5",
            ),
            (
                vec![
                    (ROAD_SOURCE, s("topic")),
                    (ROAD_TOPIC_CAPACITY, RoadSetting::Integer(0)),
                ],
                "road_topic_capacity = 0",
            ),
            (
                vec![
                    (ROAD_SOURCE, s("sweep")),
                    (ROAD_SWEEP_FREQUENCIES, RoadSetting::DoubleArray(vec![])),
                ],
                "road_sweep_frequencies is an empty list",
            ),
        ];
        for (pairs, expected) in cases {
            let err = build(&pairs).unwrap_err().to_string();
            assert!(
                err.contains(expected),
                "{err:?} should contain {expected:?}"
            );
        }
        // Parameters of other roads are not checked.
        assert!(build(&[
            (ROAD_SOURCE, s("step")),
            (ROAD_AMPLITUDE, RoadSetting::Double(-1.0))
        ])
        .is_ok());
    }

    #[test]
    fn the_table_is_complete_and_typed() {
        let mut names: Vec<&str> = ROAD_PARAMETERS.iter().map(|p| p.name).collect();
        assert_eq!(names.len(), 20);
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), ROAD_PARAMETERS.len(), "duplicate names");
        for p in ROAD_PARAMETERS {
            assert!(p.name.starts_with("road_"));
            assert!(!p.description.is_empty());
            let typed = matches!(
                (p.default.to_setting(), p.default.type_name()),
                (RoadSetting::Double(_), "double")
                    | (RoadSetting::Integer(_), "integer")
                    | (RoadSetting::String(_), "string")
                    | (RoadSetting::DoubleArray(_), "double_array")
            );
            assert!(typed, "{}", p.name);
        }
        assert_eq!(
            road_parameter("road_amplitude").unwrap().default,
            RoadParameterDefault::Double(0.02)
        );
        assert_eq!(road_parameter("road_frequency").unwrap().unit, "Hz");
        assert!(road_parameter("sprung_mass").is_none());
    }
}
