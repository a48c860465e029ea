//! The damper's settings by parameter name (as the node's ROS parameters and a recording's
//! parameter metadata give them): `suspension_mode` and the semi-active damper's four values,
//! with their defaults. Here, below the node and the replay, so both read a damper the same way.

use super::{ClosedLoop, DamperBounds, DamperLaw, ModelError, SuspensionMode};

/// The damper mode: `passive`, `skyhook`, `groundhook`, or a closed loop: `active`,
/// `semi_active`, `damper_in_loop` (INTERFACE.md "Closing the loop").
pub const SUSPENSION_MODE: &str = "suspension_mode";

/// The semi-active damper's parameters, their defaults (those of `metrics` and `optimize`)
/// and descriptions; their names are the ones the model's errors use.
pub const DAMPER_PARAMETERS: [(&str, f64, &str); 4] = [
    ("min_damping", 300.0, "c_min, least damping of the controllable damper [N s/m] (skyhook, groundhook); >= 0"),
    ("max_damping", 5000.0, "c_max, most damping of the controllable damper [N s/m] (skyhook, groundhook); >= min_damping, RK4-stable at the node's step"),
    ("sky_damping", 2500.0, "c_sky, ideal damping from the body to the sky [N s/m] of the skyhook law; >= 0"),
    ("ground_damping", 2500.0, "c_gnd, ideal damping from the wheel to the ground [N s/m] of the groundhook law; >= 0"),
];

/// Whether `name` is `suspension_mode` or one of the damper's parameters.
pub fn is_damper_parameter(name: &str) -> bool {
    name == SUSPENSION_MODE || DAMPER_PARAMETERS.iter().any(|(n, _, _)| *n == name)
}

/// The damper that `mode` (`suspension_mode`'s word) selects, with the damper values `value`
/// gives by name [N s/m] (`None`: the default of [`DAMPER_PARAMETERS`]). Every damper value is
/// checked, whatever the mode, so a later switch finds valid values. `Ok(None)`: `mode` is
/// none of `passive`, `skyhook`, `groundhook`, `active`, `semi_active`, `damper_in_loop` (each front end says so in its own words).
pub fn damper_mode(
    mode: &str,
    value: impl Fn(&str) -> Option<f64>,
) -> Result<Option<SuspensionMode>, ModelError> {
    let double = |name: &str| {
        value(name).unwrap_or_else(|| {
            DAMPER_PARAMETERS
                .iter()
                .find(|(n, _, _)| *n == name)
                .map_or(f64::NAN, |(_, default, _)| *default)
        })
    };
    let bounds = DamperBounds {
        min_n_s_per_m: double("min_damping"),
        max_n_s_per_m: double("max_damping"),
    };
    let sky = DamperLaw::Skyhook {
        sky_damping_n_s_per_m: double("sky_damping"),
    };
    let ground = DamperLaw::Groundhook {
        ground_damping_n_s_per_m: double("ground_damping"),
    };
    for check in [bounds.check(), sky.check(), ground.check()] {
        check?;
    }
    Ok(match mode {
        "passive" => Some(SuspensionMode::Passive),
        "skyhook" => Some(SuspensionMode::SemiActive { law: sky, bounds }),
        "groundhook" => Some(SuspensionMode::SemiActive {
            law: ground,
            bounds,
        }),
        "active" => Some(ClosedLoop::Active.into()),
        "semi_active" => Some(ClosedLoop::SemiActive { bounds }.into()),
        "damper_in_loop" => Some(ClosedLoop::DamperInLoop.into()),
        _ => None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_fill_what_is_not_given_and_bad_values_are_refused() {
        let sky = damper_mode("skyhook", |n| (n == "sky_damping").then_some(1000.0)).unwrap();
        assert_eq!(
            sky,
            Some(SuspensionMode::SemiActive {
                law: DamperLaw::Skyhook {
                    sky_damping_n_s_per_m: 1000.0
                },
                bounds: DamperBounds {
                    min_n_s_per_m: 300.0,
                    max_n_s_per_m: 5000.0
                },
            })
        );
        assert_eq!(
            damper_mode("passive", |_| None).unwrap(),
            Some(SuspensionMode::Passive)
        );
        assert_eq!(damper_mode("fullactive", |_| None).unwrap(), None);
        // Checked even when passive, so a later switch finds valid values.
        assert!(damper_mode("passive", |n| (n == "min_damping").then_some(-3.0)).is_err());
        assert!(is_damper_parameter("max_damping") && is_damper_parameter(SUSPENSION_MODE));
        assert!(!is_damper_parameter("sprung_mass"));
    }
}
