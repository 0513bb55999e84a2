//! `flapscape simulate`: one wing, one summary.

use std::io::Write;
use std::path::PathBuf;

use anyhow::Context;

use crate::engine::BackendChoice;
use crate::params::{AeroModel, HingeKind, Numerics, Params};
use crate::reference::rk4::{trace, TraceSample};
use crate::reference::Precision;
use crate::summary::Summary;

/// The wing's parameters as flags, in user units (Hz, degrees). Defaults are
/// MODEL.md §1's.
#[derive(Debug, Clone, clap::Args)]
pub struct WingArgs {
    /// Drive frequency f (Hz).
    #[arg(long, value_name = "HZ", default_value_t = 120.0)]
    pub freq: f64,
    /// Split-cycle parameter κ in (0, 1): the first half-stroke lasts κ·T.
    #[arg(long, value_name = "K", default_value_t = 0.5)]
    pub kappa: f64,
    /// Hinge law [default: linear, or stop when --stop is given].
    #[arg(long, value_enum)]
    pub hinge: Option<HingeArg>,
    /// Stop angle ψ₀ of the two-slope hinge (degrees); implies --hinge stop [default: 40].
    #[arg(long, value_name = "DEG")]
    pub stop: Option<f64>,
    /// Stiffness ratio above the stop, k₂/k₀ (≥ 1).
    #[arg(long, value_name = "R", default_value_t = 20.0)]
    pub stop_ratio: f64,
    /// Smoothing width of the stop (degrees).
    #[arg(long, value_name = "DEG", default_value_t = 1.0)]
    pub stop_width: f64,
    /// Base hinge stiffness k₀ (µN·m/rad).
    #[arg(long, value_name = "UNM_PER_RAD", default_value_t = 1.5)]
    pub k0: f64,
    /// Actuator torque amplitude M_max (µN·m).
    #[arg(long, value_name = "UNM", default_value_t = 18.0)]
    pub mmax: f64,
    /// Actuator-transmission stiffness k_t (µN·m/rad).
    #[arg(long, value_name = "UNM_PER_RAD", default_value_t = 36.0)]
    pub kt: f64,
    /// Rotational damping coefficient C_rd (≥ 0).
    #[arg(long, value_name = "C", default_value_t = 2.0)]
    pub crd: f64,
    /// Lateral offset of the wing root from the body axis d (mm).
    #[arg(long, value_name = "MM", default_value_t = 0.0)]
    pub root_offset: f64,
    /// Wing area A_w (mm²).
    #[arg(long, value_name = "MM2", default_value_t = 54.0)]
    pub area: f64,
    /// Wing length R (mm).
    #[arg(long, value_name = "MM", default_value_t = 15.0)]
    pub span: f64,
    /// Wing inertia about the stroke axis I_s (mg·mm²).
    #[arg(long, value_name = "MG_MM2", default_value_t = 13.73)]
    pub inertia_stroke: f64,
    /// Wing inertia about the pitch axis I_p (mg·mm²).
    #[arg(long, value_name = "MG_MM2", default_value_t = 0.889)]
    pub inertia_pitch: f64,
    /// Product of inertia I_c (mg·mm²).
    #[arg(long, value_name = "MG_MM2", default_value_t = 0.069)]
    pub inertia_cross: f64,
    /// Aerodynamic coefficient fits (dickinson1999: CPU backend only).
    #[arg(long, value_enum, default_value_t = AeroArg::Paper)]
    pub aero: AeroArg,
    /// RK4 steps per drive cycle (≥ 8).
    #[arg(long, value_name = "N", default_value_t = 256)]
    pub steps: u32,
    /// Transient cycles discarded before averaging.
    #[arg(long, value_name = "N", default_value_t = 12)]
    pub transient: u32,
    /// Cycles averaged (≥ 1).
    #[arg(long, value_name = "N", default_value_t = 4)]
    pub average: u32,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum HingeArg {
    Linear,
    Stop,
    Rigid,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum AeroArg {
    Paper,
    Dickinson1999,
}

impl WingArgs {
    /// Convert to internal units and validate (errors name the flag's field).
    pub fn to_params(&self) -> Result<(Params, Numerics), crate::params::ParamError> {
        let hinge = match (self.hinge, self.stop) {
            (Some(HingeArg::Linear), _) => HingeKind::Linear,
            (Some(HingeArg::Stop), _) | (None, Some(_)) => HingeKind::Stop,
            (Some(HingeArg::Rigid), _) => HingeKind::Rigid,
            (None, None) => HingeKind::Linear,
        };
        let p = Params {
            freq: self.freq * 1e-3,
            kappa: self.kappa,
            mmax: self.mmax,
            kt: self.kt,
            k0: self.k0,
            hinge,
            stop: self.stop.unwrap_or(40.0).to_radians(),
            stop_ratio: self.stop_ratio,
            stop_width: self.stop_width.to_radians(),
            inertia_stroke: self.inertia_stroke,
            inertia_pitch: self.inertia_pitch,
            inertia_cross: self.inertia_cross,
            span: self.span,
            area: self.area,
            root_offset: self.root_offset,
            crd: self.crd,
            aero: match self.aero {
                AeroArg::Paper => AeroModel::Paper,
                AeroArg::Dickinson1999 => AeroModel::Dickinson1999,
            },
        };
        let num = Numerics {
            steps: self.steps,
            transient: self.transient,
            average: self.average,
            ..Numerics::default()
        };
        p.validate()?;
        num.validate()?;
        Ok((p, num))
    }
}

#[derive(Debug, clap::Args)]
#[command(allow_negative_numbers = true)]
pub struct Args {
    #[command(flatten)]
    pub wing: WingArgs,
    /// Floating-point precision of the CPU backend (the GPU is always f32).
    #[arg(long, value_enum, default_value_t = Precision::F64)]
    pub precision: Precision,
    /// Where to integrate.
    #[arg(long, value_enum, default_value_t = BackendChoice::Auto)]
    pub backend: BackendChoice,
    /// Print one JSON object (MODEL.md §6 field names, MODEL.md units: mN, µN·m, rad, mW).
    #[arg(long)]
    pub json: bool,
    /// Write the time series of the averaged cycles to this CSV file (CPU reference).
    #[arg(long, value_name = "FILE.csv")]
    pub trace: Option<PathBuf>,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let (p, num) = args.wing.to_params()?;
    // The kernel has the paper's coefficients only: `auto` takes the CPU for
    // Dickinson's, and an explicit `gpu` is a flag combination to refuse.
    let choice = match (p.aero, args.backend) {
        (AeroModel::Dickinson1999, BackendChoice::Auto) => BackendChoice::Cpu,
        (AeroModel::Dickinson1999, BackendChoice::Gpu) => {
            return Err(crate::cli::input_error(
                "--aero dickinson1999 runs on the CPU only: use --backend cpu or auto",
            ))
        }
        (_, choice) => choice,
    };
    let mut backend = crate::engine::open_backend_noting(choice, args.precision, &mut super::note)?;
    let summary = backend.run(&[p], &num, &mut |_| {})?[0];
    if let Some(path) = &args.trace {
        write_trace(path, &p, &num, args.precision)
            .with_context(|| format!("writing trace {}", path.display()))?;
    }
    let out = std::io::stdout();
    let mut out = out.lock();
    if args.json {
        writeln!(out, "{}", serde_json::to_string_pretty(&summary)?)?;
    } else {
        write_report(&mut out, &p, &num, &summary, &backend.describe())?;
    }
    Ok(())
}

/// The human-readable summary: degrees for angles, units on every line.
pub fn write_report(
    out: &mut impl Write,
    p: &Params,
    num: &Numerics,
    s: &Summary,
    backend: &str,
) -> std::io::Result<()> {
    let hinge = match p.hinge {
        HingeKind::Stop => format!(
            "stop hinge at {:.1}° (k₂/k₀ = {}, width {:.2}°)",
            p.stop.to_degrees(),
            p.stop_ratio,
            p.stop_width.to_degrees()
        ),
        HingeKind::Linear => "linear hinge".to_string(),
        HingeKind::Rigid => "rigid wing (ψ ≡ 0)".to_string(),
    };
    writeln!(out, "flapscape simulate — {hinge}, k₀ = {} µN·m/rad", p.k0)?;
    writeln!(
        out,
        "  drive     f = {} Hz, κ = {}, M_max = {} µN·m, k_t = {} µN·m/rad",
        p.freq * 1e3,
        p.kappa,
        p.mmax,
        p.kt
    )?;
    writeln!(
        out,
        "  numerics  {} RK4 steps/cycle, {} transient + {} averaged cycles; {backend}",
        num.steps, num.transient, num.average
    )?;
    writeln!(out)?;
    let deg = |x: f64| x.to_degrees();
    writeln!(
        out,
        "  yaw torque (wing pair)   τ_yaw   = {:>+12.6} µN·m",
        s.yaw
    )?;
    writeln!(
        out,
        "  lift (one wing)          L       = {:>12.6} mN",
        s.lift
    )?;
    writeln!(
        out,
        "  drag (one wing, |D|)     D̄       = {:>12.6} mN",
        s.drag_abs
    )?;
    writeln!(
        out,
        "  lift-to-drag             L/D     = {:>12.6}",
        s.lift_to_drag
    )?;
    writeln!(
        out,
        "  stroke peak-to-peak      φ_pp    = {:>12.4} °",
        deg(s.phi_pp)
    )?;
    writeln!(
        out,
        "  stroke bias              φ̄       = {:>+12.4} °",
        deg(s.phi_mean)
    )?;
    writeln!(
        out,
        "  pitch, largest           |ψ|max  = {:>12.4} °",
        deg(s.psi_max)
    )?;
    writeln!(
        out,
        "  pitch, stroke-averaged   mean|ψ| = {:>12.4} °",
        deg(s.psi_abs_mean)
    )?;
    writeln!(
        out,
        "  actuator power           P̄       = {:>12.6} mW",
        s.power
    )?;
    writeln!(
        out,
        "  aero + damping power     P̄_aero  = {:>12.6} mW",
        s.power_aero
    )?;
    writeln!(
        out,
        "  status                   {} (periodicity {:.2e}, threshold {:.0e})",
        s.status.name(),
        s.periodicity,
        num.periodic_tol
    )?;
    Ok(())
}

/// CSV of every sample of the averaged cycles, from the CPU reference.
fn write_trace(
    path: &std::path::Path,
    p: &Params,
    num: &Numerics,
    precision: Precision,
) -> anyhow::Result<()> {
    let mut rows = String::from("t_ms,phi_rad,psi_rad,dphi_rad_per_ms,dpsi_rad_per_ms,m_act_uNm,lift_mN,drag_mN,yaw_moment_uNm\n");
    let push = |rows: &mut String, s: &TraceSample| {
        use std::fmt::Write;
        let _ = writeln!(
            rows,
            "{},{},{},{},{},{},{},{},{}",
            s.t,
            s.state[0],
            s.state[1],
            s.state[2],
            s.state[3],
            s.m_act,
            s.lift,
            s.drag,
            s.yaw_moment
        );
    };
    let f32 = !matches!(precision, Precision::F64);
    trace(p, num, f32, |s| push(&mut rows, s));
    crate::fsutil::write_atomic(path, rows.as_bytes())?;
    Ok(())
}
