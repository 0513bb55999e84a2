//! The yaw authority at the operating point under each model variant: the
//! frequency of the linear hinge's largest L/D at κ = 0.5 (MODEL.md §7,
//! the paper's criterion, found again for every variant), where the rigid
//! wing, the 40° stop (k₂/k₀ = 20) and the linear hinge are driven; also
//! the 40° stop at its own largest L/D. One linear and one stop scan per
//! variant, each with its rigid twins, reduced by [`operating_point`] and
//! [`reduce`].

use std::path::{Path, PathBuf};

use ndarray::IxDyn;
use serde_json::{json, Value};

use super::{spec_for, Variant, ADDED_MASS, DICKINSON, MOVING, VARIANTS};
use crate::dataset::Dataset;
use crate::engine::Backend;
use crate::operating_point::{operating_point, Criterion};
use crate::params::Numerics;
use crate::plot::lines::{render_sized, Dash, Legend, Marker, Panel, Series, PALETTE};
use crate::reduce::reduce;
use crate::reproduce::in_memory::run_spec;
use crate::reproduce::wing3d::H;
use crate::reproduce::{csv, stamped, ReproduceError, Written};
use plotters::style::RGBColor;

/// The frequencies scanned for every variant's operating point (Hz):
/// (first, last, count). Wider than Fig. 7's 80–200 Hz: added mass lowers
/// the resonances.
pub fn scan(quick: bool) -> (f64, f64, usize) {
    if quick {
        (70.0, 190.0, 13)
    } else {
        (50.0, 250.0, 401)
    }
}

/// One variant's row of the table (authorities in µN·m per unit κ; NaN
/// where the simulations behind a value are not ok or the operating point
/// is not inside the scan).
#[derive(Clone, Debug)]
pub struct Row {
    pub variant: Variant,
    /// The linear hinge's max-L/D frequency (Hz; the scan's edge when
    /// `status` is 3).
    pub freq_hz: f64,
    /// The linear hinge's operating-point status (0 ok, 3 edge, …).
    pub status: u8,
    /// The linear hinge's L/D there.
    pub lift_to_drag: f64,
    pub authority_rigid: f64,
    pub authority_stop40: f64,
    pub authority_linear: f64,
    /// Authority / the rigid wing's at the same frequency and options.
    pub ratio_stop40: f64,
    pub ratio_linear: f64,
    /// The 40° stop at its own max-L/D frequency.
    pub stop40_own_freq_hz: f64,
    pub stop40_own_ratio: f64,
    pub stop40_own_status: u8,
    pub simulations: usize,
}

/// One hinge's scan: its operating point (0-d), the scan reduced over κ
/// (dims `[freq]`), and the simulations it took.
struct Scan {
    op: Dataset,
    reduced: Dataset,
    simulations: usize,
}

fn hinge_scan(
    hinge: &str,
    quick: bool,
    num: &Numerics,
    v: &Variant,
    backend: &mut dyn Backend,
) -> Result<Scan, ReproduceError> {
    let (a, b, n) = scan(quick);
    let mut axes = json!({
        "freq": {"linspace": [a, b, n]},
        "kappa": [0.5 - H, 0.5, 0.5 + H],
        "hinge": hinge,
        "authority_ratio": true,
    });
    if hinge == "stop" {
        axes["stop"] = json!(40);
    }
    let sp = spec_for(axes, num, v)?;
    let (ds, rigid) = run_spec(&sp, backend, &mut |_, _| {})?;
    let rigid = rigid.expect("the spec asks for rigid twins");
    let op = operating_point(&ds, Some(&rigid), Criterion::MaxLiftToDrag)?;
    let reduced = reduce(&ds, Some(&rigid))?.dataset;
    Ok(Scan {
        op,
        reduced,
        simulations: ds.len() + rigid.len(),
    })
}

/// A 0-d dataset's `name`.
fn at0(d: &Dataset, name: &str) -> f64 {
    d.vars[name].data[IxDyn(&[])]
}

/// `name` of the `[freq]` dataset at frequency `f` (Hz), NaN when that
/// cell is not ok or `f` is not a sample.
fn at_freq(d: &Dataset, name: &str, f: f64) -> f64 {
    let freqs = d.dims[0].coord.numbers().expect("freq");
    match freqs.iter().position(|&x| x == f) {
        Some(i) if d.status[IxDyn(&[i])] == 0 => d.vars[name].data[IxDyn(&[i])],
        _ => f64::NAN,
    }
}

fn row(v: Variant, lin: &Scan, stop: &Scan) -> Row {
    let status = lin.op.status[IxDyn(&[])];
    let f = at0(&lin.op, "freq");
    // Values at the operating point only when it is one.
    let f_ok = if status == 0 { f } else { f64::NAN };
    let own = stop.op.status[IxDyn(&[])];
    Row {
        variant: v,
        freq_hz: f,
        status,
        lift_to_drag: at0(&lin.op, "lift_to_drag"),
        authority_rigid: at_freq(&lin.reduced, "rigid_authority", f_ok),
        authority_stop40: at_freq(&stop.reduced, "authority", f_ok),
        authority_linear: at0(&lin.op, "authority"),
        ratio_stop40: at_freq(&stop.reduced, "authority_ratio", f_ok),
        ratio_linear: at0(&lin.op, "authority_ratio"),
        stop40_own_freq_hz: at0(&stop.op, "freq"),
        stop40_own_ratio: at0(&stop.op, "authority_ratio"),
        stop40_own_status: own,
        simulations: lin.simulations + stop.simulations,
    }
}

/// Every variant's row, in [`VARIANTS`]' order.
pub fn operating_points(
    quick: bool,
    num: &Numerics,
    backend: &mut dyn Backend,
) -> Result<Vec<Row>, ReproduceError> {
    VARIANTS
        .iter()
        .map(|v| {
            let lin = hinge_scan("linear", quick, num, v, backend)?;
            let stop = hinge_scan("stop", quick, num, v, backend)?;
            Ok(row(*v, &lin, &stop))
        })
        .collect()
}

/// The CSV's columns, with units.
pub const HEADER: [&str; 15] = [
    "aero_dickinson1999",
    "cop_moving",
    "added_mass",
    "freq_hz_max_lift_to_drag_linear",
    "status_0ok_3edge",
    "lift_to_drag_linear",
    "authority_rigid_uNm",
    "authority_stop40_uNm",
    "authority_linear_uNm",
    "authority_ratio_rigid",
    "authority_ratio_stop40",
    "authority_ratio_linear",
    "stop40_own_freq_hz_max_lift_to_drag",
    "stop40_own_authority_ratio",
    "stop40_own_status_0ok_3edge",
];

impl Row {
    /// The CSV row, in [`HEADER`]'s order.
    fn cells(&self) -> Vec<f64> {
        let flag = |o| self.variant.has(o) as u8 as f64;
        vec![
            flag(DICKINSON),
            flag(MOVING),
            flag(ADDED_MASS),
            self.freq_hz,
            self.status as f64,
            self.lift_to_drag,
            self.authority_rigid,
            self.authority_stop40,
            self.authority_linear,
            // The rigid wing against itself: 1 wherever it has an authority.
            if self.authority_rigid.is_finite() && self.authority_rigid != 0.0 {
                1.0
            } else {
                f64::NAN
            },
            self.ratio_stop40,
            self.ratio_linear,
            self.stop40_own_freq_hz,
            self.stop40_own_ratio,
            self.stop40_own_status as f64,
        ]
    }

    fn json(&self) -> Value {
        json!({
            "freq_hz": self.freq_hz,
            "status": self.status,
            "lift_to_drag_linear": self.lift_to_drag,
            "authority_uNm": {
                "rigid": self.authority_rigid,
                "stop40": self.authority_stop40,
                "linear": self.authority_linear,
            },
            "authority_ratio": {
                "stop40": self.ratio_stop40,
                "linear": self.ratio_linear,
            },
            "stop40_own": {
                "freq_hz": self.stop40_own_freq_hz,
                "authority_ratio": self.stop40_own_ratio,
                "status": self.stop40_own_status,
            },
        })
    }
}

/// `fig_robustness.csv`, the figure, and the rows as JSON.
pub fn write(
    out: &Path,
    quick: bool,
    rows: &[Row],
    w: &mut Written,
) -> Result<Value, ReproduceError> {
    let cells: Vec<Vec<f64>> = rows.iter().map(Row::cells).collect();
    w.push(csv(out, "fig_robustness.csv", &HEADER, &cells)?);
    w.extend(figure(out, quick, rows)?);
    let (a, b, n) = scan(quick);
    let by_variant: serde_json::Map<String, Value> = rows
        .iter()
        .map(|r| (r.variant.key.to_string(), r.json()))
        .collect();
    Ok(json!({
        "criterion": "max_lift_to_drag of the linear hinge at kappa = 0.5",
        "scan_hz": [a, b, n],
        "authority_unit": "uN*m per unit kappa",
        "simulations": rows.iter().map(|r| r.simulations).sum::<usize>(),
        "variants": by_variant,
    }))
}

/// A lollipop per value: a stem from zero (no legend) and a marked head.
fn lollipops(name: &str, color: RGBColor, marker: Marker, pts: &[(f64, f64)]) -> [Series; 2] {
    let stems = pts
        .iter()
        .flat_map(|&(x, y)| [(x, 0.0), (x, y), (f64::NAN, f64::NAN)])
        .collect();
    [
        Series {
            points: stems,
            color,
            width: 3,
            ..Series::default()
        },
        Series {
            name: name.into(),
            points: pts.to_vec(),
            color,
            marker,
            dash: Dash::None,
            ..Series::default()
        },
    ]
}

/// Panel (a) the authorities, (b) the ratios, one group per variant.
fn figure(out: &Path, quick: bool, rows: &[Row]) -> Result<Vec<PathBuf>, ReproduceError> {
    let ticks: Vec<(f64, String)> = rows
        .iter()
        .enumerate()
        .map(|(i, r)| (i as f64, r.variant.label.to_string()))
        .collect();
    let at = |dx: f64, f: &dyn Fn(&Row) -> f64| -> Vec<(f64, f64)> {
        rows.iter()
            .enumerate()
            .map(|(i, r)| (i as f64 + dx, f(r)))
            .collect()
    };
    let grey = RGBColor(110, 110, 110);
    let mut a = Vec::new();
    a.extend(lollipops(
        "rigid wing",
        grey,
        Marker::Square,
        &at(-0.2, &|r| r.authority_rigid),
    ));
    a.extend(lollipops(
        "40° stop",
        PALETTE[1],
        Marker::Triangle,
        &at(0.0, &|r| r.authority_stop40),
    ));
    a.extend(lollipops(
        "linear hinge",
        PALETTE[0],
        Marker::Circle,
        &at(0.2, &|r| r.authority_linear),
    ));
    let mut b = Vec::new();
    b.push(Series {
        name: "rigid wing (= 1)".into(),
        points: vec![(-0.5, 1.0), (rows.len() as f64 - 0.5, 1.0)],
        color: grey,
        dash: Dash::Dashed,
        ..Series::default()
    });
    b.extend(lollipops(
        "40° stop",
        PALETTE[1],
        Marker::Triangle,
        &at(0.0, &|r| r.ratio_stop40),
    ));
    b.extend(lollipops(
        "linear hinge",
        PALETTE[0],
        Marker::Circle,
        &at(0.2, &|r| r.ratio_linear),
    ));
    let panel = |title: &str, y: &str, series: Vec<Series>| Panel {
        title: title.into(),
        x_label: "model (docs/model-options.md)".into(),
        y_label: y.into(),
        series,
        zero_line: true,
        // Below zero right of the default model: empty in both panels.
        legend: Legend::LowerRight,
        x_ticks: ticks.clone(),
        ..Panel::default()
    };
    let panels = [
        panel(
            "(a) yaw authority ∂τ/∂κ at κ = 0.5 at the operating point",
            "∂τ_yaw/∂κ [µN·m]",
            a,
        ),
        panel(
            "(b) authority ratio A/A_rigid (< 0: reversed, anomalous yaw)",
            "authority ratio",
            b,
        ),
    ];
    let (lo, hi, n) = scan(quick);
    let ops: Vec<String> = rows
        .iter()
        .map(|r| match r.status {
            0 => format!("{} {:.1} Hz", r.variant.label, r.freq_hz),
            s => format!("{} none (status {s})", r.variant.label),
        })
        .collect();
    let caption = [
        format!(
            "Operating point of each model: the linear hinge's largest L/D at κ = 0.5, scanned {lo}–{hi} Hz ({n} samples); all three wings driven there:"
        ),
        ops.join(", ") + ".",
        format!("A = central difference over κ = 0.5 ± {H}; ratio against the rigid wing of the same model and frequency."),
        "fig_robustness.csv also gives the 40° stop at its own max-L/D frequency.".to_string(),
    ];
    Ok(render_sized(
        &panels,
        1,
        &stamped(quick, &caption),
        (1000, 430),
        &out.join("fig_robustness"),
    )?)
}
