//! The five physical parameters, their validation, the paper's derived quantities and its
//! inverse design rule (natural frequency and damping ratio to Ks and C).

use std::f64::consts::PI;

use super::{ModelError, Quantity};

/// The paper's sprung mass m2 [kg] (a quarter of the body).
pub const PAPER_SPRUNG_MASS_KG: f64 = 290.0;
/// The paper's unsprung mass m1 [kg] (wheel, hub, half the suspension).
pub const PAPER_UNSPRUNG_MASS_KG: f64 = 59.0;
/// The paper's tyre stiffness Kw [N/m].
pub const PAPER_TIRE_STIFFNESS_N_PER_M: f64 = 190_000.0;
/// The paper's base-case bounce natural frequency [Hz].
pub const PAPER_NATURAL_FREQUENCY_HZ: f64 = 1.0;
/// The paper's base-case damping ratio (20 % of critical).
pub const PAPER_DAMPING_RATIO: f64 = 0.2;

/// A validated parameter set of the 2-DOF quarter-car model. Every value is finite, the masses
/// and stiffnesses are positive and the damping is non-negative, so a model built from it can
/// always step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Params {
    sprung_mass_kg: f64,
    unsprung_mass_kg: f64,
    suspension_stiffness_n_per_m: f64,
    suspension_damping_n_s_per_m: f64,
    tire_stiffness_n_per_m: f64,
}

/// Names of the parameters as ROS 2 parameters and message fields use them (INTERFACE.md).
pub const PARAM_NAMES: [&str; 5] = [
    "sprung_mass",
    "unsprung_mass",
    "suspension_stiffness",
    "suspension_damping",
    "tire_stiffness",
];

fn check_positive(quantity: Quantity, value: f64) -> Result<f64, ModelError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(ModelError::InvalidParameter {
            quantity,
            value,
            rule: "must be finite and greater than 0",
        })
    }
}

fn check_non_negative(quantity: Quantity, value: f64) -> Result<f64, ModelError> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(ModelError::InvalidParameter {
            quantity,
            value,
            rule: "must be finite and at least 0",
        })
    }
}

impl Params {
    /// Checks and builds a parameter set. The error names the first offending parameter and its
    /// value.
    pub fn new(
        sprung_mass_kg: f64,
        unsprung_mass_kg: f64,
        suspension_stiffness_n_per_m: f64,
        suspension_damping_n_s_per_m: f64,
        tire_stiffness_n_per_m: f64,
    ) -> Result<Self, ModelError> {
        Ok(Self {
            sprung_mass_kg: check_positive(Quantity::SprungMass, sprung_mass_kg)?,
            unsprung_mass_kg: check_positive(Quantity::UnsprungMass, unsprung_mass_kg)?,
            suspension_stiffness_n_per_m: check_positive(
                Quantity::SuspensionStiffness,
                suspension_stiffness_n_per_m,
            )?,
            suspension_damping_n_s_per_m: check_non_negative(
                Quantity::SuspensionDamping,
                suspension_damping_n_s_per_m,
            )?,
            tire_stiffness_n_per_m: check_positive(
                Quantity::TireStiffness,
                tire_stiffness_n_per_m,
            )?,
        })
    }

    /// The inverse design rule of the paper's section 4: from the masses, the tyre stiffness, a
    /// bounce natural frequency and a damping ratio, the suspension stiffness and damping.
    ///
    /// Ride rate RR = m2 wn^2; Ks = RR Kw / (Kw - RR) (springs in series); C = 2 zeta sqrt(Ks m2).
    /// Fails when the frequency is out of reach: RR must stay below Kw, i.e.
    /// f < sqrt(Kw / m2) / (2 pi).
    pub fn from_design(
        sprung_mass_kg: f64,
        unsprung_mass_kg: f64,
        tire_stiffness_n_per_m: f64,
        natural_frequency_hz: f64,
        damping_ratio: f64,
    ) -> Result<Self, ModelError> {
        check_positive(Quantity::SprungMass, sprung_mass_kg)?;
        check_positive(Quantity::UnsprungMass, unsprung_mass_kg)?;
        check_positive(Quantity::TireStiffness, tire_stiffness_n_per_m)?;
        check_positive(Quantity::NaturalFrequency, natural_frequency_hz)?;
        check_non_negative(Quantity::DampingRatio, damping_ratio)?;
        let omega_rad_per_s = 2.0 * PI * natural_frequency_hz;
        let ride_rate_n_per_m = sprung_mass_kg * omega_rad_per_s * omega_rad_per_s;
        if ride_rate_n_per_m >= tire_stiffness_n_per_m {
            return Err(ModelError::UnreachableNaturalFrequency {
                natural_frequency_hz,
                max_hz: (tire_stiffness_n_per_m / sprung_mass_kg).sqrt() / (2.0 * PI),
            });
        }
        let suspension_stiffness_n_per_m = ride_rate_n_per_m * tire_stiffness_n_per_m
            / (tire_stiffness_n_per_m - ride_rate_n_per_m);
        let suspension_damping_n_s_per_m =
            damping_ratio * (4.0 * suspension_stiffness_n_per_m * sprung_mass_kg).sqrt();
        Self::new(
            sprung_mass_kg,
            unsprung_mass_kg,
            suspension_stiffness_n_per_m,
            suspension_damping_n_s_per_m,
            tire_stiffness_n_per_m,
        )
    }

    /// The paper's base case (section 4.1): m2 = 290 kg, m1 = 59 kg, Kw = 190000 N/m, 1 Hz, 20 %
    /// damping, giving Ks = 12182.83659 N/m and C = 751.853455 N s/m.
    pub fn paper_base_case() -> Self {
        Self::from_design(
            PAPER_SPRUNG_MASS_KG,
            PAPER_UNSPRUNG_MASS_KG,
            PAPER_TIRE_STIFFNESS_N_PER_M,
            PAPER_NATURAL_FREQUENCY_HZ,
            PAPER_DAMPING_RATIO,
        )
        .expect("the paper's base case is a valid design")
    }

    /// Builds a set from values in the order of [`PARAM_NAMES`].
    pub fn from_array(values: [f64; 5]) -> Result<Self, ModelError> {
        Self::new(values[0], values[1], values[2], values[3], values[4])
    }

    /// The values in the order of [`PARAM_NAMES`].
    pub fn to_array(&self) -> [f64; 5] {
        [
            self.sprung_mass_kg,
            self.unsprung_mass_kg,
            self.suspension_stiffness_n_per_m,
            self.suspension_damping_n_s_per_m,
            self.tire_stiffness_n_per_m,
        ]
    }

    /// A copy with one parameter, named as in [`PARAM_NAMES`], replaced and checked.
    pub fn with(&self, name: &str, value: f64) -> Result<Self, ModelError> {
        let index = PARAM_NAMES
            .iter()
            .position(|known| *known == name)
            .ok_or_else(|| ModelError::UnknownParameter {
                name: name.to_string(),
            })?;
        let mut values = self.to_array();
        values[index] = value;
        Self::from_array(values)
    }

    /// m2 [kg].
    pub fn sprung_mass_kg(&self) -> f64 {
        self.sprung_mass_kg
    }
    /// m1 [kg].
    pub fn unsprung_mass_kg(&self) -> f64 {
        self.unsprung_mass_kg
    }
    /// Ks [N/m].
    pub fn suspension_stiffness_n_per_m(&self) -> f64 {
        self.suspension_stiffness_n_per_m
    }
    /// C [N s/m].
    pub fn suspension_damping_n_s_per_m(&self) -> f64 {
        self.suspension_damping_n_s_per_m
    }
    /// Kw [N/m].
    pub fn tire_stiffness_n_per_m(&self) -> f64 {
        self.tire_stiffness_n_per_m
    }

    /// Ride rate RR = Ks Kw / (Ks + Kw) [N/m]: the suspension spring and the tyre in series.
    pub fn ride_rate_n_per_m(&self) -> f64 {
        let (ks, kw) = (
            self.suspension_stiffness_n_per_m,
            self.tire_stiffness_n_per_m,
        );
        ks * kw / (ks + kw)
    }

    /// The paper's bounce natural frequency wn = sqrt(RR / m2) [rad/s].
    pub fn natural_frequency_rad_per_s(&self) -> f64 {
        (self.ride_rate_n_per_m() / self.sprung_mass_kg).sqrt()
    }

    /// The paper's bounce natural frequency [Hz].
    pub fn natural_frequency_hz(&self) -> f64 {
        self.natural_frequency_rad_per_s() / (2.0 * PI)
    }

    /// The paper's damping ratio zeta_s = C / sqrt(4 Ks m2).
    pub fn damping_ratio(&self) -> f64 {
        self.suspension_damping_n_s_per_m
            / (4.0 * self.suspension_stiffness_n_per_m * self.sprung_mass_kg).sqrt()
    }

    /// The classic wheel-hop frequency estimate sqrt((Ks + Kw) / m1) [rad/s]: the unsprung mass
    /// between the suspension spring and the tyre with the body held still.
    pub fn wheel_hop_frequency_rad_per_s(&self) -> f64 {
        ((self.suspension_stiffness_n_per_m + self.tire_stiffness_n_per_m) / self.unsprung_mass_kg)
            .sqrt()
    }

    /// The wheel-hop frequency estimate [Hz].
    pub fn wheel_hop_frequency_hz(&self) -> f64 {
        self.wheel_hop_frequency_rad_per_s() / (2.0 * PI)
    }

    /// Stiffness ratio Kw / Ks (the paper's section 4.4 uses 5 and 20).
    pub fn stiffness_ratio(&self) -> f64 {
        self.tire_stiffness_n_per_m / self.suspension_stiffness_n_per_m
    }

    /// Static tyre load of the quarter car under gravity, (m1 + m2) g [N], for road-holding
    /// metrics (the model itself works about static equilibrium and has no gravity).
    pub fn static_tire_load_n(&self) -> f64 {
        (self.sprung_mass_kg + self.unsprung_mass_kg) * STANDARD_GRAVITY_M_PER_S2
    }
}

/// Standard gravity [m/s^2].
pub const STANDARD_GRAVITY_M_PER_S2: f64 = 9.806_65;

impl Default for Params {
    fn default() -> Self {
        Self::paper_base_case()
    }
}

#[cfg(test)]
mod tests {
    //! The design rules against every number the paper's tables print (section 4).
    use super::*;

    /// Decimal places of a printed number.
    fn decimals(printed: &str) -> i32 {
        printed
            .split('.')
            .nth(1)
            .map_or(0, |frac| frac.len() as i32)
    }

    /// `value` rounded to the printed number of decimals is the printed number.
    fn assert_rounds_to(what: &str, value: f64, printed: &str) {
        let p: f64 = printed.parse().unwrap();
        let half_ulp = 0.5 * 10f64.powi(-decimals(printed));
        assert!(
            (value - p).abs() <= half_ulp * (1.0 + 1e-9),
            "{what}: computed {value}, the paper prints {printed}"
        );
    }

    /// `value` cut (not rounded) to the printed number of decimals is the printed number.
    fn assert_truncates_to(what: &str, value: f64, printed: &str) {
        let p: f64 = printed.parse().unwrap();
        let ulp = 10f64.powi(-decimals(printed));
        assert!(
            value >= p - 1e-12 && value < p + ulp,
            "{what}: computed {value}, the paper prints {printed} (truncated)"
        );
    }

    fn paper(natural_frequency_hz: f64, damping_ratio: f64) -> Params {
        Params::from_design(290.0, 59.0, 190_000.0, natural_frequency_hz, damping_ratio).unwrap()
    }

    #[test]
    fn section_4_1_base_case() {
        let p = Params::paper_base_case();
        assert_rounds_to("wn", p.natural_frequency_rad_per_s(), "6.283185307");
        assert_rounds_to("RR", p.ride_rate_n_per_m(), "11448.74111");
        assert_rounds_to("Ks", p.suspension_stiffness_n_per_m(), "12182.83659");
        assert_rounds_to("C", p.suspension_damping_n_s_per_m(), "751.853455");
        assert_rounds_to("fn", p.natural_frequency_hz(), "1");
        assert_rounds_to("zeta", p.damping_ratio(), "0.2");
        assert_eq!(p.sprung_mass_kg(), 290.0);
        assert_eq!(p.unsprung_mass_kg(), 59.0);
        assert_eq!(p.tire_stiffness_n_per_m(), 190_000.0);
    }

    #[test]
    fn section_4_2_table_every_row() {
        // (fn, wn, RR, Ks, C) as printed.
        let rows = [
            ("1", "6.283185307", "11448.74", "12182.83659", "751.853453"),
            (
                "1.16",
                "7.288494956",
                "15405.43",
                "16764.73031",
                "881.9770328",
            ),
            (
                "1.25",
                "7.853981634",
                "17888.66",
                "19747.94325",
                "957.2379887",
            ),
            (
                "1.5",
                "9.424777961",
                "25759.67",
                "29799.84726",
                "1175.888138",
            ),
            (
                "1.75",
                "10.99557429",
                "35061.77",
                "42996.07795",
                "1412.451067",
            ),
            ("2", "12.56637061", "45794.96", "60337.99864", "1673.225365"),
        ];
        for (f, wn, rr, ks, c) in rows {
            let p = paper(f.parse().unwrap(), 0.2);
            assert_rounds_to("wn", p.natural_frequency_rad_per_s(), wn);
            assert_rounds_to("RR", p.ride_rate_n_per_m(), rr);
            assert_rounds_to("Ks", p.suspension_stiffness_n_per_m(), ks);
            assert_rounds_to("fn", p.natural_frequency_hz(), f);
            assert_rounds_to("zeta", p.damping_ratio(), "0.2");
            match f {
                // The paper's own C differs in the last printed digits from 2 zeta sqrt(Ks m2)
                // on two rows: 751.853453 where section 4.1 (and we) give 751.853455, and
                // 1673.225365 where we give 1673.2253694. Both are 3e-9 relative: a rounded
                // intermediate in the paper's spreadsheet. Held to that relative size here.
                "1" | "2" => {
                    let printed: f64 = c.parse().unwrap();
                    let rel = (p.suspension_damping_n_s_per_m() - printed).abs() / printed;
                    assert!(
                        rel < 3e-9,
                        "row {f}: C = {} vs {c}",
                        p.suspension_damping_n_s_per_m()
                    );
                }
                _ => assert_rounds_to("C", p.suspension_damping_n_s_per_m(), c),
            }
        }
    }

    #[test]
    fn section_4_3_damping_family() {
        // The table prints Ks rounded to 12183 N/m and C truncated (not rounded) to its
        // decimals, computed from the exact Ks: 375.9267 prints as 375.92, 1503.7069 as 1503.70,
        // 3759.2673 as 3759.26. (With Ks = 12183 itself C would be 375.9292, 751.8585, ...:
        // 751.85 would not fit.)
        let rows = [
            (0.1, "375.92"),
            (0.2, "751.85"),
            (0.4, "1503.70"),
            (1.0, "3759.26"),
            (2.0, "7518.5"),
        ];
        for (zeta, c) in rows {
            let p = paper(1.0, zeta);
            assert_rounds_to("Ks", p.suspension_stiffness_n_per_m(), "12183");
            assert_truncates_to("C", p.suspension_damping_n_s_per_m(), c);
            assert_rounds_to("zeta", p.damping_ratio(), &format!("{zeta}"));
        }
    }

    #[test]
    fn section_4_4_stiffness_ratios() {
        // (Kw/Ks, Ks, RR, wn, fn) as printed.
        let cases = [
            ("5", 38000.0, "31666.66667", "10.44966039", "1.663115105"),
            ("20", 9500.0, "9047.619048", "5.585578428", "0.888972417"),
        ];
        for (ratio, ks, rr, wn, f) in cases {
            let p = Params::new(290.0, 59.0, ks, 0.0, 190_000.0).unwrap();
            assert_rounds_to("Kw/Ks", p.stiffness_ratio(), ratio);
            assert_rounds_to("RR", p.ride_rate_n_per_m(), rr);
            assert_rounds_to("wn", p.natural_frequency_rad_per_s(), wn);
            assert_rounds_to("fn", p.natural_frequency_hz(), f);
        }
    }

    #[test]
    fn design_rule_inverts_the_derived_quantities() {
        for f in [0.5, 1.0, 1.7, 3.0] {
            for zeta in [0.0, 0.05, 0.4, 3.0] {
                let p = paper(f, zeta);
                assert!((p.natural_frequency_hz() - f).abs() < 1e-12 * f.max(1.0));
                assert!((p.damping_ratio() - zeta).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn invalid_values_name_the_parameter_and_value() {
        let cases: [([f64; 5], &str); 6] = [
            ([0.0, 59.0, 1.0, 1.0, 1.0], "sprung_mass"),
            ([290.0, -1.0, 1.0, 1.0, 1.0], "unsprung_mass"),
            ([290.0, 59.0, f64::NAN, 1.0, 1.0], "suspension_stiffness"),
            ([290.0, 59.0, 1.0, -0.5, 1.0], "suspension_damping"),
            ([290.0, 59.0, 1.0, f64::INFINITY, 1.0], "suspension_damping"),
            ([290.0, 59.0, 1.0, 1.0, 0.0], "tire_stiffness"),
        ];
        for (values, name) in cases {
            let err = Params::from_array(values).unwrap_err();
            let text = err.to_string();
            assert!(text.contains(name), "{text}");
            assert!(
                matches!(err, ModelError::InvalidParameter { quantity: q, .. } if q.name() == name)
            );
        }
        // Zero damping is valid.
        Params::new(290.0, 59.0, 1.0, 0.0, 1.0).unwrap();
        let err = Params::paper_base_case().with("spring", 1.0).unwrap_err();
        assert!(err.to_string().contains("\"spring\""));
    }

    #[test]
    fn unreachable_natural_frequency_is_an_error() {
        // RR must stay below Kw: sqrt(190000 / 290) / 2 pi = 4.0738 Hz.
        let err = Params::from_design(290.0, 59.0, 190_000.0, 4.1, 0.2).unwrap_err();
        assert!(err.to_string().contains("4.073"), "{err}");
    }
}
