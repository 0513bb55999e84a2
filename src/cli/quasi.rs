//! `flapscape quasi-steady`: the translational model (MODEL.md §8) at one speed.

use crate::quasi_steady as qs;

#[derive(Debug, clap::Args)]
#[command(allow_negative_numbers = true)]
pub struct Args {
    /// Dimensionless speed v = β·ẋ, β = √(ρ A r_cp / k₀), in [0, 1000]. Also
    /// the stroke velocity amplitude U used for the authority ratio.
    #[arg(long, value_name = "V", allow_hyphen_values = true)]
    pub speed: f64,
    /// Print one JSON object: psi (rad), cl, cd, lift_to_drag, authority_ratio.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let v = args.speed;
    if !qs::SPEED_RANGE.contains(v) {
        return Err(crate::cli::input_error(format!(
            "invalid speed = {}: must be a dimensionless speed in {}",
            crate::params::fmt_number(v),
            qs::SPEED_RANGE
        )));
    }
    let psi = qs::psi_of_speed(v);
    let (cl, cd) = (qs::cl_of_speed(v), qs::cd_of_speed(v));
    let ratio = if v > 0.0 { qs::authority_ratio(v) } else { 1.0 };
    if args.json {
        let o = serde_json::json!({
            "speed": v, "psi": psi, "cl": cl, "cd": cd, "lift_to_drag": cl / cd, "authority_ratio": ratio,
        });
        println!("{}", serde_json::to_string_pretty(&o)?);
    } else {
        let (psi_star, ld_star, v_star) = qs::max_lift_to_drag();
        println!(
            "translational quasi-steady model, linear hinge, v = β·ẋ = {}",
            crate::params::fmt_number(v)
        );
        println!("  pitch               ψ      = {:.4}°", psi.to_degrees());
        println!("  lift coefficient    C_L    = {cl:.6}");
        println!("  drag coefficient    C_D    = {cd:.6}");
        println!("  lift-to-drag        L/D    = {:.6}   (max {ld_star:.4} at ψ* = {:.2}°, v* = {v_star:.4})", cl / cd, psi_star.to_degrees());
        println!("  authority ratio     A/A_CD = {ratio:+.6}   (∂F̄/∂κ at κ = 0.5 over the constant-C_D = 3.4 slope, U = v)");
    }
    Ok(())
}
