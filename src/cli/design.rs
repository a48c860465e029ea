//! `quarter-car design`: a parameter set and everything derived from it.

use anyhow::Result;
use clap::Args;

use quarter_car::model::{Modes, Params, Poles};

use super::args::ParamArgs;
use super::output::{params_json, print_json};

/// `quarter-car design`.
#[derive(Debug, Args)]
pub struct DesignArgs {
    #[command(flatten)]
    params: ParamArgs,
    /// Print one JSON document on stdout.
    #[arg(long)]
    json: bool,
}

fn print_params(p: &Params) {
    let modes = Modes::of(p);
    println!("Parameters");
    println!(
        "  sprung mass m2               {:>16.6} kg",
        p.sprung_mass_kg()
    );
    println!(
        "  unsprung mass m1             {:>16.6} kg",
        p.unsprung_mass_kg()
    );
    println!(
        "  suspension stiffness Ks      {:>16.6} N/m",
        p.suspension_stiffness_n_per_m()
    );
    println!(
        "  suspension damping C         {:>16.6} N s/m",
        p.suspension_damping_n_s_per_m()
    );
    println!(
        "  tyre stiffness Kw            {:>16.6} N/m",
        p.tire_stiffness_n_per_m()
    );
    println!("Derived (the paper's definitions)");
    println!(
        "  ride rate RR                 {:>16.6} N/m",
        p.ride_rate_n_per_m()
    );
    println!(
        "  natural frequency sqrt(RR/m2) {:>15.9} rad/s = {:.9} Hz",
        p.natural_frequency_rad_per_s(),
        p.natural_frequency_hz()
    );
    println!(
        "  damping ratio C/sqrt(4 Ks m2) {:>15.9}",
        p.damping_ratio()
    );
    println!(
        "  stiffness ratio Kw/Ks        {:>16.6}",
        p.stiffness_ratio()
    );
    println!(
        "  wheel hop sqrt((Ks+Kw)/m1)   {:>16.6} rad/s = {:.6} Hz",
        p.wheel_hop_frequency_rad_per_s(),
        p.wheel_hop_frequency_hz()
    );
    println!("Modes (eigenvalues of the state matrix)");
    for m in &modes.pairs {
        match m.poles {
            Poles::Oscillatory {
                natural_frequency_hz,
                damped_frequency_hz,
                damping_ratio,
            } => println!(
                "  {:<24} natural {natural_frequency_hz:.6} Hz, damped {damped_frequency_hz:.6} Hz, damping ratio {damping_ratio:.6}, decay {:.6} 1/s",
                m.kind.words(),
                m.decay_rate_per_s
            ),
            Poles::Overdamped {
                rates_per_s,
                time_constants_s,
            } => println!(
                "  {:<24} two real poles -{:.6} and -{:.6} 1/s: time constants {:.6} s and {:.6} s (no natural frequency or damping ratio)",
                m.kind.words(),
                rates_per_s[0],
                rates_per_s[1],
                time_constants_s[0],
                time_constants_s[1]
            ),
        }
    }
}

/// `quarter-car design`.
pub fn run(args: &DesignArgs) -> Result<()> {
    let p = args.params.params()?;
    if args.json {
        print_json(&params_json(&p))
    } else {
        print_params(&p);
        Ok(())
    }
}
