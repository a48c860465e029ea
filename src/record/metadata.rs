//! The `quarter_car` metadata record: how a recording was made, one typed contract written by
//! every writer (batch runs, the study, the node, `replay --out`) and read by every reader
//! (`replay`, `analyze`, `metrics`).
//!
//! MCAP metadata is a map of strings; [`RunMetadata::to_map`] and [`RunMetadata::from_map`] are
//! the one place that says which key holds what. Structured values (road, damper, parameter
//! set, segments, the node's parameters) are compact JSON of the `Serialize` structs here, keys
//! sorted. One spelling per key: a parameter set is `sprung_mass_kg`, ...; files made before this
//! contract (a batch run's `parameters` with derived figures, the node's `parameters` holding its
//! ROS parameters `sprung_mass`, ..., `replay --out`'s `road` holding a description) are still
//! read, through the aliases and the legacy branches of [`RunMetadata::from_map`].
//!
//! ```
//! use quarter_car::model::{Integrator, Params};
//! use quarter_car::record::metadata::RunMetadata;
//! let meta = RunMetadata {
//!     command: Some("simulate".into()),
//!     integrator: Some(Integrator::Exact),
//!     dt_s: Some(1e-3),
//!     parameters: Some(Params::paper_base_case()),
//!     ..RunMetadata::default()
//! };
//! let back = RunMetadata::from_map(&meta.to_map()).unwrap();
//! assert_eq!(back.dt_s, Some(1e-3));
//! assert_eq!(back.parameters, meta.parameters);
//! ```

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::model::{
    DamperBounds, DamperLaw, Integrator, Mode, Modes, Params, Poles, SuspensionMode,
};

/// The name of the metadata record.
pub const NAME: &str = "quarter_car";

/// What is wrong with a recording's `quarter_car` metadata: the key and why.
#[derive(Debug, thiserror::Error)]
pub enum MetadataError {
    /// A key's value does not parse as what the contract says it holds.
    #[error("metadata {key} {value:?} is invalid: {reason}")]
    Invalid {
        /// The key.
        key: &'static str,
        /// Its value.
        value: String,
        /// Why it does not parse.
        reason: MetadataFault,
    },
}

/// Why a metadata value does not parse, for [`MetadataError::Invalid`]: the parser's error as
/// it came, or the rule of the contract it breaks.
#[derive(Debug, thiserror::Error)]
pub enum MetadataFault {
    /// Not the JSON of what the key holds.
    #[error(transparent)]
    Json(#[from] serde_json::Error),
    /// Not a number.
    #[error(transparent)]
    Number(#[from] std::num::ParseFloatError),
    /// Not a whole number.
    #[error(transparent)]
    WholeNumber(#[from] std::num::ParseIntError),
    /// `integrator` is neither integrator.
    #[error("expected exact or rk4")]
    Integrator,
    /// `recorded_windows` are not ordered, disjoint step windows.
    #[error("expected [first, last] step windows, in order, not overlapping")]
    Windows,
    /// `recorded` names another layout than [`RECORDED_FIT_WINDOWS`].
    #[error("expected {RECORDED_FIT_WINDOWS}")]
    Recorded,
    /// `recorded` without `recorded_windows`.
    #[error("no recorded_windows beside it")]
    NoWindows,
    /// `recorded_windows` without `recorded`.
    #[error("no recorded beside it")]
    NoRecorded,
    /// `suspension` is not a damper.
    #[error(transparent)]
    Damper(#[from] DamperReportError),
    /// `parameters` break the model's rules.
    #[error(transparent)]
    Params(#[from] crate::model::ModelError),
}

/// A parameter set as a reader needs it: the five values. Reads the ROS parameter names of
/// recordings made before the contract (`sprung_mass`, ...) too; derived figures beside them are
/// ignored.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ParamSet {
    /// Sprung mass m2 [kg].
    #[serde(alias = "sprung_mass")]
    pub sprung_mass_kg: f64,
    /// Unsprung mass m1 [kg].
    #[serde(alias = "unsprung_mass")]
    pub unsprung_mass_kg: f64,
    /// Suspension stiffness Ks [N/m].
    #[serde(alias = "suspension_stiffness")]
    pub suspension_stiffness_n_per_m: f64,
    /// Suspension damping C [N s/m].
    #[serde(alias = "suspension_damping")]
    pub suspension_damping_n_s_per_m: f64,
    /// Tyre stiffness Kw [N/m].
    #[serde(alias = "tire_stiffness")]
    pub tire_stiffness_n_per_m: f64,
}

impl ParamSet {
    /// The set of `p`.
    pub fn of(p: &Params) -> Self {
        Self {
            sprung_mass_kg: p.sprung_mass_kg(),
            unsprung_mass_kg: p.unsprung_mass_kg(),
            suspension_stiffness_n_per_m: p.suspension_stiffness_n_per_m(),
            suspension_damping_n_s_per_m: p.suspension_damping_n_s_per_m(),
            tire_stiffness_n_per_m: p.tire_stiffness_n_per_m(),
        }
    }

    /// The checked parameters.
    pub fn params(&self) -> Result<Params, crate::model::ModelError> {
        Params::new(
            self.sprung_mass_kg,
            self.unsprung_mass_kg,
            self.suspension_stiffness_n_per_m,
            self.suspension_damping_n_s_per_m,
            self.tire_stiffness_n_per_m,
        )
    }
}

/// One mode of vibration, as [`ParamReport`] gives it: a complex pair has a natural frequency,
/// a damped frequency and a damping ratio; an overdamped mode two real poles and their time
/// constants.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ModeReport {
    /// What moves: `body_bounce`, `wheel_hop` or `body_and_wheel`.
    pub kind: &'static str,
    /// Undamped natural frequency [Hz] (a complex pair).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub natural_frequency_hz: Option<f64>,
    /// Damped frequency [Hz] (a complex pair).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub damped_frequency_hz: Option<f64>,
    /// Damping ratio (a complex pair).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub damping_ratio: Option<f64>,
    /// The two real poles' decay rates, slower first [1/s] (overdamped).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pole_rates_per_s: Option<[f64; 2]>,
    /// Their time constants, slower first [s] (overdamped).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub time_constants_s: Option<[f64; 2]>,
    /// Decay rate of the envelope [1/s].
    pub decay_rate_per_s: f64,
}

impl From<&Mode> for ModeReport {
    fn from(m: &Mode) -> Self {
        let mut report = Self {
            kind: m.kind.name(),
            natural_frequency_hz: None,
            damped_frequency_hz: None,
            damping_ratio: None,
            pole_rates_per_s: None,
            time_constants_s: None,
            decay_rate_per_s: m.decay_rate_per_s,
        };
        match m.poles {
            Poles::Oscillatory {
                natural_frequency_hz,
                damped_frequency_hz,
                damping_ratio,
            } => {
                report.natural_frequency_hz = Some(natural_frequency_hz);
                report.damped_frequency_hz = Some(damped_frequency_hz);
                report.damping_ratio = Some(damping_ratio);
            }
            Poles::Overdamped {
                rates_per_s,
                time_constants_s,
            } => {
                report.pole_rates_per_s = Some(rates_per_s);
                report.time_constants_s = Some(time_constants_s);
            }
        }
        report
    }
}

/// A parameter set and everything derived from it: what recordings write under `parameters`
/// and what `design --json` prints.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ParamReport {
    /// The five values.
    #[serde(flatten)]
    pub set: ParamSet,
    /// Ride rate RR [N/m].
    pub ride_rate_n_per_m: f64,
    /// Bounce natural frequency sqrt(RR / m2) [rad/s].
    pub natural_frequency_rad_per_s: f64,
    /// The same [Hz].
    pub natural_frequency_hz: f64,
    /// C / sqrt(4 Ks m2).
    pub damping_ratio: f64,
    /// Kw / Ks.
    pub stiffness_ratio: f64,
    /// sqrt((Ks + Kw) / m1) [rad/s].
    pub wheel_hop_frequency_rad_per_s: f64,
    /// The same [Hz].
    pub wheel_hop_frequency_hz: f64,
    /// The eigenvalues of the state matrix as modes (a complex pair or two real poles each).
    pub modes: Vec<ModeReport>,
}

impl ParamReport {
    /// The report of `p`.
    pub fn of(p: &Params) -> Self {
        let modes = Modes::of(p);
        Self {
            set: ParamSet::of(p),
            ride_rate_n_per_m: p.ride_rate_n_per_m(),
            natural_frequency_rad_per_s: p.natural_frequency_rad_per_s(),
            natural_frequency_hz: p.natural_frequency_hz(),
            damping_ratio: p.damping_ratio(),
            stiffness_ratio: p.stiffness_ratio(),
            wheel_hop_frequency_rad_per_s: p.wheel_hop_frequency_rad_per_s(),
            wheel_hop_frequency_hz: p.wheel_hop_frequency_hz(),
            modes: modes.pairs.iter().map(ModeReport::from).collect(),
        }
    }
}

/// The damper, as recordings and `--json` give it (`mode` names the law).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DamperReport {
    /// `passive`, `skyhook`, `groundhook`, `active_skyhook` or `ideal_skyhook`.
    pub mode: String,
    /// Least damping of a controllable damper [N s/m].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_damping_n_s_per_m: Option<f64>,
    /// Most damping of a controllable damper [N s/m].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_damping_n_s_per_m: Option<f64>,
    /// Sky damping of the skyhook laws [N s/m].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sky_damping_n_s_per_m: Option<f64>,
    /// Ground damping of the groundhook law [N s/m].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ground_damping_n_s_per_m: Option<f64>,
}

impl DamperReport {
    /// The report of `mode`.
    pub fn of(mode: &SuspensionMode) -> Self {
        let mut r = Self {
            mode: mode.name().to_string(),
            min_damping_n_s_per_m: None,
            max_damping_n_s_per_m: None,
            sky_damping_n_s_per_m: None,
            ground_damping_n_s_per_m: None,
        };
        if let SuspensionMode::ClosedLoop(crate::model::ClosedLoop::SemiActive { bounds }) = mode {
            r.min_damping_n_s_per_m = Some(bounds.min_n_s_per_m);
            r.max_damping_n_s_per_m = Some(bounds.max_n_s_per_m);
        }
        if let SuspensionMode::SemiActive { law, bounds } = mode {
            r.min_damping_n_s_per_m = Some(bounds.min_n_s_per_m);
            r.max_damping_n_s_per_m = Some(bounds.max_n_s_per_m);
            match *law {
                DamperLaw::Skyhook {
                    sky_damping_n_s_per_m: g,
                }
                | DamperLaw::ActiveSkyhook {
                    sky_damping_n_s_per_m: g,
                }
                | DamperLaw::IdealSkyhook {
                    sky_damping_n_s_per_m: g,
                } => r.sky_damping_n_s_per_m = Some(g),
                DamperLaw::Groundhook {
                    ground_damping_n_s_per_m: g,
                } => r.ground_damping_n_s_per_m = Some(g),
            }
        }
        r
    }

    /// The mode it describes; the error names what is missing or unknown.
    pub fn mode(&self) -> Result<SuspensionMode, DamperReportError> {
        let need = |v: Option<f64>, key: &'static str| v.ok_or(DamperReportError::Missing { key });
        let sky = || need(self.sky_damping_n_s_per_m, "sky_damping_n_s_per_m");
        let law = match self.mode.as_str() {
            "passive" => return Ok(SuspensionMode::Passive),
            "skyhook" => DamperLaw::Skyhook {
                sky_damping_n_s_per_m: sky()?,
            },
            "active_skyhook" => DamperLaw::ActiveSkyhook {
                sky_damping_n_s_per_m: sky()?,
            },
            "ideal_skyhook" => DamperLaw::IdealSkyhook {
                sky_damping_n_s_per_m: sky()?,
            },
            "groundhook" => DamperLaw::Groundhook {
                ground_damping_n_s_per_m: need(
                    self.ground_damping_n_s_per_m,
                    "ground_damping_n_s_per_m",
                )?,
            },
            other => {
                return Err(DamperReportError::UnknownMode {
                    mode: other.to_string(),
                })
            }
        };
        let bounds = DamperBounds {
            min_n_s_per_m: need(self.min_damping_n_s_per_m, "min_damping_n_s_per_m")?,
            max_n_s_per_m: need(self.max_damping_n_s_per_m, "max_damping_n_s_per_m")?,
        };
        Ok(SuspensionMode::SemiActive { law, bounds })
    }
}

/// Why a recorded damper does not describe a mode.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DamperReportError {
    /// A key the mode needs is missing.
    #[error("no {key}")]
    Missing {
        /// The key.
        key: &'static str,
    },
    /// The mode's name is none this program knows.
    #[error("unknown mode {mode:?}")]
    UnknownMode {
        /// The name recorded.
        mode: String,
    },
}

/// Sines from rest: one frequency (`sine`) or a stepped-sine sweep (`stepped_sine`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SineRoad {
    /// Amplitude A of r = A sin(2 pi f t) [m].
    pub amplitude_m: f64,
    /// The frequencies, each run from rest [Hz].
    pub frequencies_hz: Vec<f64>,
    /// Always true: each frequency starts from rest.
    pub each_from_rest: bool,
    /// The settle option as given: seconds or `auto`.
    pub settle: String,
    /// Whole cycles fitted.
    pub cycles: u32,
}

/// A chirp.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ChirpRoad {
    /// Start frequency [Hz].
    pub start_frequency_hz: f64,
    /// End frequency [Hz].
    pub end_frequency_hz: f64,
    /// Sweep duration [s].
    pub duration_s: f64,
    /// `linear` or `logarithmic`.
    pub sweep: String,
    /// Amplitude [m].
    pub amplitude_m: f64,
}

/// An ISO 8608 random road.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Iso8608Road {
    /// Roughness class letter, A to H.
    pub class: String,
    /// Vehicle speed [m/s].
    pub vehicle_speed_m_per_s: f64,
    /// Seed of the realisation.
    pub seed: u64,
    /// The band the road holds power in [Hz].
    pub band_hz: [f64; 2],
    /// RMS displacement [m].
    pub rms_m: f64,
    /// Simulated time [s] (`simulate --road iso8608`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub duration_s: Option<f64>,
    /// Time before the metrics count [s] (`simulate --road iso8608`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub settle_s: Option<f64>,
}

/// The road of a batch run, tagged by `source`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "source", rename_all = "snake_case")]
pub enum RoadReport {
    /// One sine from rest.
    Sine(SineRoad),
    /// Sines from rest, one after another.
    SteppedSine(SineRoad),
    /// A chirp.
    Chirp(ChirpRoad),
    /// An ISO 8608 road.
    Iso8608(Iso8608Road),
}

impl RoadReport {
    /// The `source` tag: `sine`, `stepped_sine`, `chirp` or `iso8608`.
    pub fn source(&self) -> &'static str {
        match self {
            RoadReport::Sine(_) => "sine",
            RoadReport::SteppedSine(_) => "stepped_sine",
            RoadReport::Chirp(_) => "chirp",
            RoadReport::Iso8608(_) => "iso8608",
        }
    }
}

/// One stepped-sine segment as a batch run planned it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Segment {
    /// Road frequency [Hz].
    pub frequency_hz: f64,
    /// First step of the segment (the run starts from rest there).
    pub first_step: u64,
    /// First step of the fit.
    pub fit_first_step: u64,
    /// Last step of the segment.
    pub last_step: u64,
}

/// The live node's run.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct NodeRun {
    /// The command line.
    pub command_line: String,
    /// The node's fully qualified name.
    pub node: String,
    /// Loop rate [Hz].
    pub rate_hz: f64,
    /// Clock mode (`wall`, `sim`, ...).
    pub clock: String,
    /// Loop period [ns].
    pub period_ns: u64,
    /// Every ROS parameter the node started with, by its ROS name (INTERFACE.md).
    pub parameters: serde_json::Map<String, serde_json::Value>,
}

/// A recording's `quarter_car` metadata. `None` (or empty) fields are not written.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RunMetadata {
    /// The version of the program that wrote the file.
    pub version: Option<String>,
    /// The batch command (`simulate`, `simulate-road`, `study`, `replay`); none for the node.
    pub command: Option<String>,
    /// The road of a batch run.
    pub road: Option<RoadReport>,
    /// The integrator of the passive suspension.
    pub integrator: Option<Integrator>,
    /// The integration step [s].
    pub dt_s: Option<f64>,
    /// A stepped sine's segments.
    pub segments: Vec<Segment>,
    /// The damper.
    pub suspension: Option<SuspensionMode>,
    /// The parameter set the run started with.
    pub parameters: Option<Params>,
    /// The recording a replay came from.
    pub replayed_from: Option<String>,
    /// What a replay replayed, in words.
    pub replayed_road: Option<String>,
    /// The node's run.
    pub node: Option<NodeRun>,
    /// The steps whose states the file keeps, as inclusive [first, last] windows in order, when
    /// it keeps only some (written as `recorded: fit_windows` and `recorded_windows`); empty
    /// when it keeps every state the run made.
    pub recorded_windows: Vec<[u64; 2]>,
}

/// The `recorded` value of a file that keeps only the windows a study's report uses.
pub const RECORDED_FIT_WINDOWS: &str = "fit_windows";

fn json_string<T: Serialize>(value: &T) -> String {
    // Through a Value, so the keys come out sorted, as in every file written so far.
    serde_json::to_value(value)
        .map(|v| v.to_string())
        .unwrap_or_default()
}

impl RunMetadata {
    /// The metadata as the MCAP record's map.
    pub fn to_map(&self) -> BTreeMap<String, String> {
        let mut m = BTreeMap::new();
        let mut put = |key: &str, value: String| {
            m.insert(key.to_string(), value);
        };
        if let Some(v) = &self.version {
            put("version", v.clone());
        }
        if let Some(v) = &self.command {
            put("command", v.clone());
        }
        if let Some(road) = &self.road {
            put("road", json_string(road));
        }
        if let Some(i) = self.integrator {
            put("integrator", i.name().to_string());
        }
        if let Some(dt_s) = self.dt_s {
            put("dt_s", format!("{dt_s:e}"));
        }
        if !self.segments.is_empty() {
            put("segments", json_string(&self.segments));
        }
        if let Some(mode) = &self.suspension {
            put("suspension", json_string(&DamperReport::of(mode)));
        }
        if let Some(p) = &self.parameters {
            put("parameters", json_string(&ParamReport::of(p)));
        }
        if let Some(v) = &self.replayed_from {
            put("replayed_from", v.clone());
        }
        if let Some(v) = &self.replayed_road {
            put("replayed_road", v.clone());
        }
        if let Some(n) = &self.node {
            put("command_line", n.command_line.clone());
            put("node", n.node.clone());
            put("rate_hz", n.rate_hz.to_string());
            put("clock", n.clock.clone());
            put("period_ns", n.period_ns.to_string());
            put("node_parameters", json_string(&n.parameters));
        }
        if !self.recorded_windows.is_empty() {
            put("recorded", RECORDED_FIT_WINDOWS.to_string());
            put("recorded_windows", json_string(&self.recorded_windows));
        }
        m
    }

    /// Reads the record's map, files made before the contract included; keys it does not know
    /// are ignored. The error names the key whose value does not parse.
    pub fn from_map(m: &BTreeMap<String, String>) -> Result<Self, MetadataError> {
        fn invalid(
            key: &'static str,
            value: &str,
            reason: impl Into<MetadataFault>,
        ) -> MetadataError {
            MetadataError::Invalid {
                key,
                value: value.to_string(),
                reason: reason.into(),
            }
        }
        fn json<T: serde::de::DeserializeOwned>(
            key: &'static str,
            value: &str,
        ) -> Result<T, MetadataError> {
            serde_json::from_str(value).map_err(|e| invalid(key, value, e))
        }
        let get = |key: &str| m.get(key).map(String::as_str);
        let mut out = RunMetadata {
            version: get("version").map(String::from),
            command: get("command").map(String::from),
            replayed_from: get("replayed_from").map(String::from),
            replayed_road: get("replayed_road").map(String::from),
            ..Self::default()
        };
        if let Some(v) = get("road") {
            if v.trim_start().starts_with('{') {
                out.road = Some(json("road", v)?);
            } else {
                // `replay --out` before the contract: the road in words.
                out.replayed_road = Some(v.to_string());
            }
        }
        if let Some(v) = get("integrator") {
            out.integrator = Some(match v {
                "exact" => Integrator::Exact,
                "rk4" => Integrator::Rk4,
                _ => return Err(invalid("integrator", v, MetadataFault::Integrator)),
            });
        }
        if let Some(v) = get("dt_s") {
            out.dt_s = Some(v.parse().map_err(|e| invalid("dt_s", v, e))?);
        }
        if let Some(v) = get("segments") {
            out.segments = json("segments", v)?;
        }
        match (get("recorded"), get("recorded_windows")) {
            (None, None) => {}
            (Some(RECORDED_FIT_WINDOWS), Some(v)) => {
                let windows: Vec<[u64; 2]> = json("recorded_windows", v)?;
                let ordered = windows.iter().all(|w| w[0] <= w[1])
                    && windows.windows(2).all(|p| p[0][1] < p[1][0]);
                if windows.is_empty() || !ordered {
                    return Err(invalid("recorded_windows", v, MetadataFault::Windows));
                }
                out.recorded_windows = windows;
            }
            (Some(r), Some(_)) => return Err(invalid("recorded", r, MetadataFault::Recorded)),
            (Some(r), None) => return Err(invalid("recorded", r, MetadataFault::NoWindows)),
            (None, Some(v)) => {
                return Err(invalid("recorded_windows", v, MetadataFault::NoRecorded))
            }
        }
        if let Some(v) = get("suspension") {
            let report: DamperReport = json("suspension", v)?;
            out.suspension = Some(report.mode().map_err(|e| invalid("suspension", v, e))?);
        }
        // The node's ROS parameters: `node_parameters`, or (before the contract) `parameters`.
        let node_parameters = match (get("node_parameters"), get("period_ns")) {
            (Some(v), _) => Some(json("node_parameters", v)?),
            (None, Some(_)) => match get("parameters") {
                Some(v) => Some(json("parameters", v)?),
                None => None,
            },
            (None, None) => None,
        };
        if let Some(v) = get("parameters") {
            let set: ParamSet = json("parameters", v)?;
            out.parameters = Some(set.params().map_err(|e| invalid("parameters", v, e))?);
        }
        if let Some(v) = get("period_ns") {
            let rate = get("rate_hz").unwrap_or_default();
            out.node = Some(NodeRun {
                command_line: get("command_line").unwrap_or_default().to_string(),
                node: get("node").unwrap_or_default().to_string(),
                rate_hz: rate.parse().map_err(|e| invalid("rate_hz", rate, e))?,
                clock: get("clock").unwrap_or_default().to_string(),
                period_ns: v.parse().map_err(|e| invalid("period_ns", v, e))?,
                parameters: node_parameters.unwrap_or_default(),
            });
        }
        Ok(out)
    }

    /// The metadata of `recording` (empty when it has no `quarter_car` record); a value that
    /// breaks the contract is an error naming the file and the key.
    pub fn of(recording: &super::Recording) -> Result<Self, super::RecordError> {
        let all = recording.metadata()?;
        match all.get(NAME) {
            Some(m) => {
                Self::from_map(m).map_err(|e| super::RecordError::invalid(recording.path(), e))
            }
            None => Ok(Self::default()),
        }
    }
}
