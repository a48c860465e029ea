//! The argument groups several commands share, each turned into a checked configuration once
//! (ripgrep's `LowArgs -> HiArgs`): parameters, output format, frequency grid, integrator, road
//! class, the metrics road, simulation settings and the damper.

use anyhow::{anyhow, bail, Context, Result};
use clap::{Args, ValueEnum};

use quarter_car::analysis::comfort::{ComfortError, ComfortQuantity, RoadSpectrum};
use quarter_car::model::{
    DamperBounds, DamperLaw, Integrator, ModelError, Params, Quantity, SuspensionMode,
    PAPER_DAMPING_RATIO, PAPER_NATURAL_FREQUENCY_HZ, PAPER_SPRUNG_MASS_KG,
    PAPER_TIRE_STIFFNESS_N_PER_M, PAPER_UNSPRUNG_MASS_KG,
};
use quarter_car::optimize::{OptimizeError, SemiActiveSettings, Setting, SimulatedRoad};
use quarter_car::road::{Iso8608, RoadError, RoadQuantity};

/// The physical parameters. Ks comes from --suspension-stiffness or from --natural-frequency
/// (the paper's design rule); C from --suspension-damping or from --damping-ratio.
#[derive(Debug, Clone, Args)]
pub struct ParamArgs {
    /// Sprung mass m2 [kg].
    #[arg(long, value_name = "KG", default_value_t = PAPER_SPRUNG_MASS_KG, allow_negative_numbers = true)]
    pub sprung_mass: f64,
    /// Unsprung mass m1 [kg].
    #[arg(long, value_name = "KG", default_value_t = PAPER_UNSPRUNG_MASS_KG, allow_negative_numbers = true)]
    pub unsprung_mass: f64,
    /// Tyre stiffness Kw [N/m].
    #[arg(long, value_name = "N_PER_M", default_value_t = PAPER_TIRE_STIFFNESS_N_PER_M, allow_negative_numbers = true)]
    pub tire_stiffness: f64,
    /// Suspension stiffness Ks [N/m]. Default: from the natural frequency.
    #[arg(
        long,
        value_name = "N_PER_M",
        conflicts_with = "natural_frequency",
        allow_negative_numbers = true
    )]
    pub suspension_stiffness: Option<f64>,
    /// Suspension damping C [N s/m]. Default: from the damping ratio.
    #[arg(
        long,
        value_name = "N_S_PER_M",
        conflicts_with = "damping_ratio",
        allow_negative_numbers = true
    )]
    pub suspension_damping: Option<f64>,
    /// Bounce natural frequency sqrt(RR / m2) / 2 pi [Hz], giving Ks by the paper's design rule
    /// [default: 1].
    #[arg(long, value_name = "HZ", allow_negative_numbers = true)]
    pub natural_frequency: Option<f64>,
    /// Damping ratio C / sqrt(4 Ks m2), giving C [default: 0.2].
    #[arg(long, value_name = "RATIO", allow_negative_numbers = true)]
    pub damping_ratio: Option<f64>,
}

impl ParamArgs {
    /// The checked parameter set. Errors name the option and the value.
    pub fn params(&self) -> Result<Params> {
        let option = model_error;
        let stiffness = match self.suspension_stiffness {
            Some(ks) => ks,
            None => {
                let f = self.natural_frequency.unwrap_or(PAPER_NATURAL_FREQUENCY_HZ);
                Params::from_design(
                    self.sprung_mass,
                    self.unsprung_mass,
                    self.tire_stiffness,
                    f,
                    0.0,
                )
                .map_err(option)?
                .suspension_stiffness_n_per_m()
            }
        };
        let damping = match self.suspension_damping {
            Some(c) => c,
            None => {
                let zeta = self.damping_ratio.unwrap_or(PAPER_DAMPING_RATIO);
                if !(zeta.is_finite() && zeta >= 0.0) {
                    bail!("--damping-ratio {zeta} is invalid: it must be finite and at least 0");
                }
                zeta * (4.0 * stiffness * self.sprung_mass).sqrt()
            }
        };
        Params::new(
            self.sprung_mass,
            self.unsprung_mass,
            stiffness,
            damping,
            self.tire_stiffness,
        )
        .map_err(option)
    }
}

/// The option that sets the model quantity `q`.
pub fn option_of(q: Quantity) -> &'static str {
    match q {
        Quantity::SprungMass => "--sprung-mass",
        Quantity::UnsprungMass => "--unsprung-mass",
        Quantity::SuspensionStiffness => "--suspension-stiffness",
        Quantity::SuspensionDamping => "--suspension-damping",
        Quantity::TireStiffness => "--tire-stiffness",
        Quantity::NaturalFrequency => "--natural-frequency",
        Quantity::DampingRatio => "--damping-ratio",
        Quantity::MinDamping => "--min-damping",
        Quantity::MaxDamping => "--max-damping",
        Quantity::SkyDamping => "--sky-damping",
        Quantity::GroundDamping => "--ground-damping",
    }
}

/// A model error in this CLI's words: each quantity named by its option, the step by `--dt`.
pub fn model_error(e: ModelError) -> anyhow::Error {
    match e {
        ModelError::InvalidParameter {
            quantity,
            value,
            rule,
        } => anyhow!("{} = {value} is invalid: it {rule}", option_of(quantity)),
        ModelError::BelowBound {
            quantity,
            value,
            bound,
            bound_value,
        } => anyhow!(
            "{} = {value} is invalid: it must be finite and at least {} ({bound_value})",
            option_of(quantity),
            option_of(bound)
        ),
        ModelError::UnreachableNaturalFrequency {
            natural_frequency_hz,
            max_hz,
        } => anyhow!(
            "--natural-frequency {natural_frequency_hz} Hz is out of reach: with this tyre and sprung mass it must be below {max_hz:.6} Hz"
        ),
        ModelError::InvalidStep { dt_s } => {
            anyhow!("--dt {dt_s} is invalid: it must be finite and greater than 0")
        }
        ModelError::UnstableStep {
            dt_s,
            integrator,
            max_stable_dt_s,
        } => anyhow!(
            "--dt {dt_s} s is too large for {integrator} with these parameters: it is stable up to {max_stable_dt_s:.6e} s"
        ),
        ModelError::UnstableDamper {
            damping_n_s_per_m,
            dt_s,
            max_stable_dt_s,
        } => anyhow!(
            "--max-damping = {damping_n_s_per_m} N s/m is too large: RK4 at --dt {dt_s} s is unstable with it (and these masses and stiffnesses); at this damping it is stable up to {max_stable_dt_s:.6e} s"
        ),
        e @ (ModelError::UnknownParameter { .. } | ModelError::InvalidCommand { .. }) => e.into(),
    }
}

/// Output format of a command.
#[derive(Debug, Clone, Args)]
pub struct FormatArgs {
    /// Print one JSON document on stdout.
    #[arg(long, conflicts_with = "csv")]
    pub json: bool,
    /// Print the table as CSV on stdout.
    #[arg(long)]
    pub csv: bool,
}

/// A frequency grid from `--from-hz` to `--to-hz` in steps of `--step-hz`.
#[derive(Debug, Clone, Args)]
pub struct GridArgs {
    /// First frequency of the grid [Hz].
    #[arg(
        long,
        value_name = "HZ",
        default_value_t = 0.0,
        allow_negative_numbers = true
    )]
    pub from_hz: f64,
    /// Last frequency of the grid [Hz].
    #[arg(
        long,
        value_name = "HZ",
        default_value_t = 25.0,
        allow_negative_numbers = true
    )]
    pub to_hz: f64,
    /// Grid spacing [Hz].
    #[arg(
        long,
        value_name = "HZ",
        default_value_t = 0.5,
        allow_negative_numbers = true
    )]
    pub step_hz: f64,
}

/// The frequencies of a range, endpoints included, or an error naming the options.
pub fn frequency_grid(
    from_hz: f64,
    to_hz: f64,
    step_hz: f64,
    names: [&str; 3],
) -> Result<Vec<f64>> {
    let [from, to, step] = names;
    if !from_hz.is_finite() || from_hz < 0.0 {
        bail!("{from} {from_hz} is invalid: it must be finite and at least 0");
    }
    if !to_hz.is_finite() || to_hz < from_hz {
        bail!("{to} {to_hz} is invalid: the range {from_hz}..{to_hz} Hz is empty or inverted");
    }
    if !(step_hz.is_finite() && step_hz > 0.0) {
        bail!("{step} {step_hz} is invalid: it must be finite and greater than 0");
    }
    let count = ((to_hz - from_hz) / step_hz + 1e-9).floor() as usize + 1;
    if count > 10_000_000 {
        bail!("{step} {step_hz} is too fine: the grid would have {count} points");
    }
    // Each point from its index, so no error accumulates along the grid, rounded to the decimals
    // the bounds and step were written with: 0.1 + 2 x 0.1 is 0.3, not 0.30000000000000004.
    let decimals = |v: f64| {
        let text = format!("{v}");
        text.split_once('.').map_or(0, |(_, d)| d.len())
    };
    let places = decimals(from_hz).max(decimals(step_hz));
    Ok((0..count)
        .map(|i| {
            let f = from_hz + i as f64 * step_hz;
            format!("{f:.places$}").parse().unwrap_or(f)
        })
        .collect())
}

/// The road of `quarter-car simulate`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum IntegratorArg {
    /// Exact discretisation with a quadratic road hold (no lag; stable at any step).
    Exact,
    /// Classic fourth-order Runge-Kutta.
    Rk4,
}

impl From<IntegratorArg> for Integrator {
    fn from(arg: IntegratorArg) -> Self {
        match arg {
            IntegratorArg::Exact => Integrator::Exact,
            IntegratorArg::Rk4 => Integrator::Rk4,
        }
    }
}

/// The ISO 8608 class of a `--road-class` argument (any case), or an error naming the argument.
pub fn road_class_arg(letter: &str) -> Result<quarter_car::road::RoughnessClass> {
    quarter_car::road::RoughnessClass::from_letter(letter).ok_or_else(|| {
        anyhow::anyhow!(
            "--road-class {letter:?} is invalid: ISO 8608 classes are A, B, C, D, E, F, G and H"
        )
    })
}

/// The road the metrics are taken on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum RoadKind {
    /// An ISO 8608 random road of a class at a speed.
    Iso8608,
    /// The paper's sine roads, each frequency run separately (metrics averaged over them).
    Sines,
}

/// The road options.
#[derive(Debug, Clone, Args)]
pub struct RoadArgs {
    /// Road: an ISO 8608 random road, or the paper's sines.
    #[arg(long, value_enum, default_value_t = RoadKind::Iso8608)]
    pub road: RoadKind,
    /// ISO 8608 roughness class, A (very good) to H.
    #[arg(long, value_name = "A..H", default_value = "C")]
    pub road_class: String,
    /// Vehicle speed [m/s].
    #[arg(
        long,
        value_name = "M_PER_S",
        default_value_t = 20.0,
        allow_negative_numbers = true
    )]
    pub speed: f64,
    /// Seed of the ISO 8608 road's realisation (simulations only).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Sine amplitude [m] (--road sines).
    #[arg(
        long,
        value_name = "M",
        default_value_t = 0.02,
        allow_negative_numbers = true
    )]
    pub amplitude: f64,
    /// Sine frequencies [Hz] (--road sines), comma-separated [default: 0.5 to 25 in steps of 0.5,
    /// the paper's range].
    #[arg(
        long,
        value_name = "HZ",
        value_delimiter = ',',
        allow_negative_numbers = true
    )]
    pub frequencies: Vec<f64>,
}

/// The road of `optimize` and `metrics` as `--json` gives it: `kind` names it.
#[derive(Debug, Clone, serde::Serialize)]
#[serde(tag = "kind")]
pub enum RoadDocument {
    /// An ISO 8608 random road.
    #[serde(rename = "iso8608")]
    Iso8608 {
        /// Roughness class, A to H.
        class: &'static str,
        /// The class's reference displacement PSD [m^3].
        reference_psd_m3: f64,
        /// Vehicle speed [m/s].
        vehicle_speed_m_per_s: f64,
        /// Seed of the simulated realisation.
        seed: u64,
        /// RMS road displacement over the band [m].
        rms_m: f64,
        /// Temporal frequency band [Hz].
        band_hz: [f64; 2],
    },
    /// A sum of sines.
    #[serde(rename = "sines")]
    Sines {
        /// Amplitude of each sine [m].
        amplitude_m: f64,
        /// Their frequencies [Hz].
        frequencies_hz: Vec<f64>,
    },
}

/// The checked road.
pub struct CheckedRoad {
    /// The road's displacement spectrum, for the analytic metrics.
    pub spectrum: RoadSpectrum,
    /// The ISO 8608 road to simulate over (none for the sines).
    pub iso: Option<Iso8608>,
    /// The road as `--json` gives it.
    pub report: RoadDocument,
    /// One line naming the road.
    pub label: String,
}

impl RoadArgs {
    /// The checked road; errors name the options.
    pub fn check(&self) -> Result<CheckedRoad> {
        match self.road {
            RoadKind::Iso8608 => {
                let class = road_class_arg(&self.road_class)?;
                if !(self.speed.is_finite() && self.speed > 0.0) {
                    bail!("--speed {} is invalid: the vehicle speed must be finite and greater than 0 m/s", self.speed);
                }
                let spectrum =
                    RoadSpectrum::iso8608(class, self.speed).context("ISO 8608 spectrum")?;
                let iso = Iso8608::new(class, self.speed, self.seed).context("ISO 8608 road")?;
                let (lo, hi) = iso.frequency_band_hz();
                let report = RoadDocument::Iso8608 {
                    class: class.letter(),
                    reference_psd_m3: class.reference_psd_m3(),
                    vehicle_speed_m_per_s: self.speed,
                    seed: self.seed,
                    rms_m: spectrum.mean_square_m2().sqrt(),
                    band_hz: [lo, hi],
                };
                let label = format!("ISO 8608 class {} at {} m/s", class.letter(), self.speed);
                Ok(CheckedRoad {
                    spectrum,
                    iso: Some(iso),
                    report,
                    label,
                })
            }
            RoadKind::Sines => {
                let frequencies = if self.frequencies.is_empty() {
                    frequency_grid(
                        0.5,
                        25.0,
                        0.5,
                        ["--frequencies", "--frequencies", "--frequencies"],
                    )?
                } else {
                    self.frequencies.clone()
                };
                if let Some(f) = frequencies.iter().find(|f| !(f.is_finite() && **f > 0.0)) {
                    bail!("--frequencies {f} is invalid: every frequency must be finite and greater than 0 Hz");
                }
                if !(self.amplitude.is_finite() && self.amplitude > 0.0) {
                    bail!(
                        "--amplitude {} is invalid: it must be finite and greater than 0 m",
                        self.amplitude
                    );
                }
                let spectrum = RoadSpectrum::sines(self.amplitude, &frequencies)?;
                let report = RoadDocument::Sines {
                    amplitude_m: self.amplitude,
                    frequencies_hz: frequencies.clone(),
                };
                let label = format!(
                    "{} sines of {} m, {}..{} Hz",
                    frequencies.len(),
                    self.amplitude,
                    frequencies[0],
                    frequencies[frequencies.len() - 1]
                );
                Ok(CheckedRoad {
                    spectrum,
                    iso: None,
                    report,
                    label,
                })
            }
        }
    }
}

/// Simulation options.
#[derive(Debug, Clone, Args)]
pub struct SimArgs {
    /// Simulation step [s] (below 0.005 s for the Wk filter).
    #[arg(
        long,
        value_name = "S",
        default_value_t = 0.002,
        allow_negative_numbers = true
    )]
    pub dt: f64,
    /// Simulated time per design [s].
    #[arg(
        long,
        value_name = "S",
        default_value_t = 120.0,
        allow_negative_numbers = true
    )]
    pub duration: f64,
    /// Time before the metrics start counting [s].
    #[arg(
        long,
        value_name = "S",
        default_value_t = 10.0,
        allow_negative_numbers = true
    )]
    pub settle: f64,
}

/// The `simulation` object of `optimize --json` and `metrics --json`: how the simulated objective
/// ran.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct SimulationReport {
    /// Simulation step [s].
    pub dt_s: f64,
    /// Simulated time per design [s].
    pub duration_s: f64,
    /// Time before the metrics start counting [s].
    pub settle_s: f64,
}

impl SimArgs {
    /// The options as the `--json` documents report them.
    pub fn report(&self) -> SimulationReport {
        SimulationReport {
            dt_s: self.dt,
            duration_s: self.duration,
            settle_s: self.settle,
        }
    }
}

/// Semi-active damper options.
#[derive(Debug, Clone, Args)]
pub struct SemiActiveArgs {
    /// Least damping of the controllable damper [N s/m].
    #[arg(
        long,
        value_name = "N_S_PER_M",
        default_value_t = 300.0,
        allow_negative_numbers = true
    )]
    pub min_damping: f64,
    /// Most damping of the controllable damper [N s/m].
    #[arg(
        long,
        value_name = "N_S_PER_M",
        default_value_t = 5000.0,
        allow_negative_numbers = true
    )]
    pub max_damping: f64,
    /// Ideal sky damping c_sky of the skyhook law [N s/m].
    #[arg(
        long,
        value_name = "N_S_PER_M",
        default_value_t = 2500.0,
        allow_negative_numbers = true
    )]
    pub sky_damping: f64,
    /// Ideal ground damping c_gnd of the groundhook law [N s/m].
    #[arg(
        long,
        value_name = "N_S_PER_M",
        default_value_t = 2500.0,
        allow_negative_numbers = true
    )]
    pub ground_damping: f64,
}

impl SemiActiveArgs {
    /// The checked bounds and both laws' gains; errors name the options.
    pub fn settings(&self) -> Result<SemiActiveSettings> {
        for kind in [SuspensionKind::Skyhook, SuspensionKind::Groundhook] {
            self.mode(kind)?;
        }
        Ok(SemiActiveSettings {
            bounds: DamperBounds {
                min_n_s_per_m: self.min_damping,
                max_n_s_per_m: self.max_damping,
            },
            sky_damping_n_s_per_m: self.sky_damping,
            ground_damping_n_s_per_m: self.ground_damping,
        })
    }

    /// The checked bounds and the law of `kind`; errors name the options.
    pub fn mode(&self, kind: SuspensionKind) -> Result<SuspensionMode> {
        let bounds = DamperBounds {
            min_n_s_per_m: self.min_damping,
            max_n_s_per_m: self.max_damping,
        };
        bounds.check().map_err(model_error)?;
        let law = match kind {
            SuspensionKind::Passive => return Ok(SuspensionMode::Passive),
            SuspensionKind::Skyhook => DamperLaw::Skyhook {
                sky_damping_n_s_per_m: self.sky_damping,
            },
            SuspensionKind::Groundhook => DamperLaw::Groundhook {
                ground_damping_n_s_per_m: self.ground_damping,
            },
        };
        law.check().map_err(model_error)?;
        Ok(SuspensionMode::SemiActive { law, bounds })
    }
}

/// The damper of a batch run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SuspensionKind {
    /// The constant damping C.
    Passive,
    /// A controllable damper following the clipped skyhook law (stepped by RK4).
    Skyhook,
    /// A controllable damper following the clipped groundhook law (stepped by RK4).
    Groundhook,
}

/// The damper of `simulate` and `simulate-road`: passive, or semi-active with these settings.
#[derive(Debug, Clone, Args)]
pub struct SuspensionArgs {
    /// Damper: the constant C, or a semi-active damper between --min-damping and
    /// --max-damping (C then unused; always stepped by RK4, as the law depends on the state).
    #[arg(long, value_enum, default_value_t = SuspensionKind::Passive)]
    pub suspension: SuspensionKind,
    #[command(flatten)]
    pub damper: SemiActiveArgs,
}

impl SuspensionArgs {
    /// The checked mode; errors name the options.
    pub fn mode(&self) -> Result<SuspensionMode> {
        self.damper.mode(self.suspension)
    }
}

/// `--dt`, the integration step [s] of a batch run: finite and greater than 0. Every command's
/// `--dt` is checked here.
pub fn check_dt(dt_s: f64) -> Result<f64> {
    if !(dt_s.is_finite() && dt_s > 0.0) {
        bail!("--dt {dt_s} is invalid: it must be finite and greater than 0");
    }
    Ok(dt_s)
}

/// Checks that `mode` with `params` steps stably at `dt_s`; the error names the option at
/// fault (--max-damping, or --dt).
pub fn check_mode(
    mode: &SuspensionMode,
    params: &Params,
    dt_s: f64,
    passive_integrator: quarter_car::model::Integrator,
) -> Result<()> {
    mode.check(params, dt_s, passive_integrator)
        .map_err(model_error)
}

/// The option that sets the optimiser's `setting`.
fn setting_option(setting: Setting) -> &'static str {
    match setting {
        Setting::MinStiffness => "--ks-min",
        Setting::MaxStiffness => "--ks-max",
        Setting::MinDamping => "--c-min",
        Setting::MaxDamping => "--c-max",
        Setting::Grid => "--grid",
        Setting::MaxWorkingSpace => "--max-working-space",
        Setting::MaxTireLoadRatio => "--max-tire-load-ratio",
        Setting::Dt => "--dt",
        Setting::Settle => "--settle",
        Setting::Duration => "--duration",
        Setting::Gains => "the tuned gains",
    }
}

/// An optimiser error in this CLI's words, with a hint at the option to change.
pub fn explain(e: OptimizeError) -> anyhow::Error {
    match e {
        OptimizeError::InvalidValue {
            setting,
            value,
            rule,
        } => anyhow!("{} {value} is invalid: it {rule}", setting_option(setting)),
        OptimizeError::EmptyRange {
            min_setting,
            min,
            max,
        } => {
            let max_setting = match min_setting {
                Setting::MinStiffness => Setting::MaxStiffness,
                _ => Setting::MaxDamping,
            };
            anyhow!(
                "the search range of {} is empty: {} {min} > {} {max}",
                min_setting.quantity(),
                setting_option(min_setting),
                setting_option(max_setting)
            )
        }
        OptimizeError::LimitUnreachable { limit, .. } => anyhow!(
            "{e} (relax {} or widen the search range)",
            setting_option(limit)
        ),
        OptimizeError::LimitsConflict { .. } => {
            anyhow!("{e} (relax --max-working-space or --max-tire-load-ratio)")
        }
        OptimizeError::Model(e) => model_error(e),
        e @ OptimizeError::Comfort(_) => e.into(),
    }
}

/// The simulated road of `--method simulation` and the semi-active comparison (ISO 8608 only).
pub fn simulated_road(road: &CheckedRoad, sim: &SimArgs) -> Result<SimulatedRoad> {
    check_dt(sim.dt)?;
    let iso = road.iso.as_ref().ok_or_else(|| anyhow!("simulation needs --road iso8608 (sine roads are evaluated exactly by the analytic method)"))?;
    SimulatedRoad::new(iso, sim.dt, sim.duration, sim.settle).map_err(explain)
}

/// A road error in this CLI's words: the road's parameter named by the option that sets it
/// (`names`: (the road's setting, the option), for the options of the command at hand).
pub fn road_error(e: RoadError, names: &[(RoadQuantity, &str)]) -> anyhow::Error {
    match e {
        RoadError::InvalidValue {
            quantity,
            value,
            rule,
        } => {
            let option = names
                .iter()
                .find(|(q, _)| *q == quantity)
                .map_or(quantity.name(), |(_, option)| option);
            anyhow!("{option} = {value} is invalid: it {rule}")
        }
        e => e.into(),
    }
}

/// A metrics error in this CLI's words: `dt` is `dt_words` (`--dt`, or the recording's sample
/// step), `settle` is `--settle`.
pub fn comfort_error(e: ComfortError, dt_words: &str) -> anyhow::Error {
    match e {
        ComfortError::InvalidValue {
            quantity,
            value,
            rule,
        } => {
            let name = match quantity {
                ComfortQuantity::Dt => dt_words,
                ComfortQuantity::Settle => "--settle",
                other => other.name(),
            };
            anyhow!("{name} {value} is invalid: it {rule}")
        }
        e => e.into(),
    }
}
