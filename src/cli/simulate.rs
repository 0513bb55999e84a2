//! `flapscape simulate`: one wing, one summary.

use std::io::Write;
use std::path::PathBuf;

use anyhow::Context;

use super::param_flags::{NumericFlags, ParamFlags};
use crate::engine::BackendChoice;
use crate::params::{
    check_hinge_uses, plausibility, AeroModel, CopModel, HingeKind, Implausible, Numerics, Params,
    Steps, PARAMS,
};
use crate::reference::rk4::trace;
use crate::reference::Precision;
use crate::summary::{Status, Summary};

/// The wing's parameters as flags, in user units (Hz, degrees): one flag
/// per row of the parameter table (`crate::params::PARAMS`, `NUMERICS`),
/// plus the hinge law and the coefficient fits.
#[derive(Debug, Clone, clap::Args)]
pub struct WingArgs {
    /// Hinge law [default: linear, or stop when --stop is given].
    #[arg(long, value_enum)]
    pub hinge: Option<HingeKind>,
    /// Aerodynamic coefficient fits (docs/model-options.md §1).
    #[arg(long, value_enum, default_value_t = AeroModel::Paper)]
    pub aero: AeroModel,
    /// Centre of pressure: fixed at c/4, or Whitney & Wood's moving
    /// x_cp/c = 0.82|α|/π + 0.05 (docs/model-options.md §2).
    #[arg(long, value_enum, default_value_t = CopModel::Fixed)]
    pub cop: CopModel,
    /// Thin-plate added mass in stroke and pitch, after Whitney & Wood 2010
    /// (docs/model-options.md §3) [default: off].
    #[arg(long)]
    pub added_mass: bool,
    #[command(flatten)]
    pub params: ParamFlags,
    #[command(flatten)]
    pub numerics: NumericFlags,
}

impl WingArgs {
    /// Convert to internal units and validate (errors name the flag's
    /// field); a flag the hinge ignores is refused (exit 2), naming both.
    pub fn to_params(&self) -> anyhow::Result<(Params, Numerics)> {
        let mut p = self.params.to_params()?;
        p.hinge = self
            .hinge
            .unwrap_or_else(|| HingeKind::unnamed(self.params.given("stop").is_some()));
        p.aero = self.aero;
        p.cop = self.cop;
        p.added_mass = self.added_mass;
        for d in PARAMS {
            if let Some(v) = self.params.given(d.name) {
                check_hinge_uses(&[p.hinge], d, &d.show(v))
                    .map_err(|e| crate::cli::input_error(e.to_string()))?;
            }
        }
        let num = self.numerics.to_numerics()?;
        p.validate()?;
        Ok((p, num))
    }
}

#[derive(Debug, clap::Args)]
#[command(allow_negative_numbers = true)]
pub struct Args {
    #[command(flatten)]
    pub wing: WingArgs,
    /// Arithmetic of `--backend cpu`. `--backend auto` does not read it: it
    /// takes a hardware GPU (f32) or else the CPU's f32 SIMD lanes at this
    /// CPU's level (avx512 16, avx2 8, sse 4 lanes; `FLAPSCAPE_SIMD` forces
    /// one), the path `flapscape validate` checks; the GPU is always f32.
    #[arg(long, value_enum, default_value_t = Precision::F64)]
    pub precision: Precision,
    /// Where to integrate. auto: a hardware GPU adapter (f32) when there is
    /// one, else the CPU's f32 SIMD lanes at the run-time level (not f64:
    /// ask for `--backend cpu` for the f64 reference). The header says
    /// which path ran.
    #[arg(long, value_enum, default_value_t = BackendChoice::Auto)]
    pub backend: BackendChoice,
    /// Print one JSON object (MODEL.md §6 field names, MODEL.md units: mN, µN·m, rad, mW).
    #[arg(long)]
    pub json: bool,
    /// Write the time series of the averaged cycles to this CSV file (CPU
    /// reference; window·steps ≤ 1000000 rows, the window being --average cycles rounded up to whole periods).
    #[arg(long, value_name = "FILE.csv")]
    pub trace: Option<PathBuf>,
}

pub use crate::simulate::MAX_TRACE_ROWS;

pub fn run(args: Args) -> anyhow::Result<()> {
    let (p, num) = args.wing.to_params()?;
    for w in plausibility(&p) {
        super::note(&format!("warning: {w}"));
    }
    // The window is `average` cycles, or up to an even number of periods
    // (≤ 8 cycles more) when the auto transient finds a period of 2–4.
    if let (Some(_), Err(e)) = (&args.trace, crate::simulate::check_trace_rows(&num)) {
        return Err(crate::cli::input_error(format!(
            "--trace could write window·steps = {}·{} = {} rows (window: average = {} cycles, rounded up to whole periods); at most {MAX_TRACE_ROWS} (lower --average or --steps)",
            e.window, e.steps, e.rows, e.average
        )));
    }
    if let Some(path) = &args.trace {
        crate::fsutil::check_output("--trace", path, &[]).map_err(|e| {
            crate::cli::input_error(format!(
                "{e}; give a file name such as {}",
                path.join("trace.csv").display()
            ))
        })?;
    }
    let mut backend =
        crate::engine::open_backend_noting(args.backend, args.precision, &mut super::note)?;
    let summary = backend.run(&[p], &num, &mut |_| {})?[0];
    if let Some(path) = &args.trace {
        write_trace(path, &p, &num, args.precision).context("--trace")?;
    }
    let out = std::io::stdout();
    let mut out = out.lock();
    if args.json {
        writeln!(out, "{}", serde_json::to_string_pretty(&summary)?)?;
    } else {
        let path = format!("{} (--backend {})", backend.describe(), args.backend);
        write_report(&mut out, &p, &num, &summary, &path)?;
    }
    if summary.status == Status::Diverged {
        return Err(anyhow::anyhow!(
            "the simulation diverged (a NaN or an unbounded state): {}",
            slip_hint(
                &plausibility(&p),
                "check the parameters, or try more --steps per cycle"
            )
        ));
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
    write_header(out, p, num, s, backend)?;
    write_fields(out, s)?;
    write_status(out, p, num, s)
}

/// The report's first lines: the wing, the drive and the numerics.
fn write_header(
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
            crate::params::fmt_sig(p.stop_ratio, 7),
            p.stop_width.to_degrees()
        ),
        HingeKind::Linear => "linear hinge".to_string(),
        HingeKind::Rigid => "rigid wing (ψ ≡ 0)".to_string(),
    };
    // Seven significant digits at most: f comes back from kHz as
    // 120.00000000000001.
    let g = |x: f64| crate::params::fmt_sig(x, 7);
    match p.hinge {
        HingeKind::Rigid => writeln!(out, "flapscape simulate — {hinge}")?,
        _ => writeln!(
            out,
            "flapscape simulate — {hinge}, k₀ = {} µN·m/rad",
            g(p.k0)
        )?,
    }
    writeln!(
        out,
        "  drive     f = {} Hz, κ = {}, M_max = {} µN·m, k_t = {} µN·m/rad",
        g(p.freq * 1e3),
        g(p.kappa),
        g(p.mmax),
        g(p.kt)
    )?;
    let transient = match num.transient.fixed() {
        Some(n) => format!("{n} transient cycles"),
        None => format!(
            "transient until settled (ε_s = {:.0e}, at most {} cycles)",
            num.settle_tol, num.max_transient
        ),
    };
    let steps = match num.steps {
        Steps::Fixed(n) => format!("{n} RK4 steps/cycle"),
        Steps::Auto => format!(
            "{} RK4 steps/cycle (auto: integration error ≤ step_tol = {:.0e} of each scale)",
            s.steps, num.step_tol
        ),
    };
    writeln!(
        out,
        "  numerics  {steps}, {transient}, ≥ {} averaged",
        num.average
    )?;
    writeln!(out, "  path      {backend}")?;
    writeln!(out)
}

/// Decimals that show `x` with at most 7 significant digits (6 below 10,
/// one fewer per decade above): the report's columns stay aligned and no
/// value claims more digits than f32 lanes hold.
fn decimals7(x: f64) -> usize {
    if x.is_finite() && x.abs() >= 10.0 {
        (6 - x.abs().log10().floor() as i64).max(0) as usize
    } else {
        6
    }
}

/// The summary's values with their error bars and units.
fn write_fields(out: &mut impl Write, s: &Summary) -> std::io::Result<()> {
    let deg = |x: f64| x.to_degrees();
    writeln!(
        out,
        "  yaw torque (wing pair)   τ_yaw   = {:>+12.p$} ± {:.1e} µN·m",
        s.yaw,
        s.yaw_err,
        p = decimals7(s.yaw),
    )?;
    writeln!(
        out,
        "  lift (one wing)          L       = {:>12.p$} ± {:.1e} mN",
        s.lift,
        s.lift_err,
        p = decimals7(s.lift),
    )?;
    writeln!(
        out,
        "  drag (one wing, |D|)     D̄       = {:>12.p$} ± {:.1e} mN",
        s.drag_abs,
        s.drag_abs_err,
        p = decimals7(s.drag_abs),
    )?;
    writeln!(
        out,
        "  lift-to-drag             L/D     = {:>12.p$} ± {:.1e}",
        s.lift_to_drag,
        s.lift_to_drag_err,
        p = decimals7(s.lift_to_drag),
    )?;
    writeln!(
        out,
        "  stroke peak-to-peak      φ_pp    = {:>12.4} ± {:.1e} °",
        deg(s.phi_pp),
        deg(s.phi_pp_err)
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
        "  actuator power           P̄       = {:>12.p$} mW",
        s.power,
        p = decimals7(s.power),
    )?;
    writeln!(
        out,
        "  aero + damping power     P̄_aero  = {:>12.p$} mW",
        s.power_aero,
        p = decimals7(s.power_aero),
    )
}

/// How the simulation ended: status, period, steps, symmetry, and what ± means.
fn write_status(
    out: &mut impl Write,
    p: &Params,
    num: &Numerics,
    s: &Summary,
) -> std::io::Result<()> {
    let period = match s.period as u32 {
        0 => "no period ≤ 4 found".to_string(),
        1 => "period 1 cycle".to_string(),
        k => format!("period {k} cycles"),
    };
    writeln!(
        out,
        "  status                   {} ({period}, {} cycles integrated, periodicity {:.2e}, threshold {:.0e})",
        s.status.name(),
        s.cycles,
        s.periodicity,
        num.periodic_tol
    )?;
    if crate::steps::ladder_exhausted(s, num) {
        writeln!(
            out,
            "  not_periodic because the integration-error estimate exceeds step_tol even at {} steps/cycle (the ladder's top)",
            crate::steps::LADDER_TOP
        )?;
    }
    let integration = match num.steps {
        Steps::Fixed(_) => ",",
        Steps::Auto => ", the integration-error estimate of auto steps (at least step_tol of the scale for lift, drag, L/D and yaw) and",
    };
    writeln!(
        out,
        "  half-period asymmetry    |y₀ + y(κT)| = {:.2e} rad (settled symmetric orbit at κ = 0.5: ≲ 2 ε_s)",
        s.asymmetry
    )?;
    if s.symmetry_broken(p.kappa, num.settle_tol) {
        writeln!(
            out,
            "  symmetry-broken orbit: the drive is symmetric (κ = 0.5) but the orbit is not (asymmetry > {}·ε_s); \
             its yaw {:+.4} µN·m is a trim yaw, and its mirror image is an orbit too",
            crate::reference::settle::SYMMETRY_FACTOR,
            s.yaw
        )?;
    }
    writeln!(
        out,
        "  (± : error bar of the average against the periodic steady state{integration} round-off included)"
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
    use crate::simulate::{row, TRACE_COLUMNS};
    let header: Vec<&str> = TRACE_COLUMNS.iter().map(|c| c.csv).collect();
    let mut rows = header.join(",") + "\n";
    let f32 = !matches!(precision, Precision::F64);
    trace(p, num, f32, |s| {
        let cells: Vec<String> = row(s).iter().map(|v| v.to_string()).collect();
        rows.push_str(&cells.join(","));
        rows.push('\n');
    });
    crate::fsutil::write_atomic(path, rows.as_bytes())
        .with_context(|| format!("cannot write {}", path.display()))?;
    Ok(())
}

/// What to try when runs diverged: the likely unit slips when there are
/// any, else `otherwise`.
pub fn slip_hint(slips: &[Implausible], otherwise: &str) -> String {
    if slips.is_empty() {
        otherwise.to_string()
    } else {
        slips
            .iter()
            .map(|w| w.to_string())
            .collect::<Vec<_>>()
            .join("; ")
    }
}
