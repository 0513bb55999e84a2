//! Figures from the 2-DOF wing model (MODEL.md §5–§7): the operating point
//! (the frequency of the linear hinge's largest L/D at κ = 0.5, MODEL.md
//! §7), yaw authority against frequency for stop hinges, the linear hinge
//! and a rigid wing (the paper's Fig. 5), and τ against κ at the operating
//! point (a Fig. 7 analogue).

use std::path::Path;

use serde_json::json;

use super::in_memory::run_spec;
use super::{csv, ReproduceError, Written};
use crate::engine::Backend;
use crate::operating_point::{operating_point, Criterion};
use crate::params::{HingeKind, Numerics, Params};
use crate::plot::lines::{
    render_captioned, render_sized, Dash, Legend, Marker, Panel, Point, Series, VLine, PALETTE,
};
use crate::summary::{Status, Summary};
use crate::sweep::spec;
use ndarray::IxDyn;
use plotters::style::colors::BLACK;
use plotters::style::RGBColor;

/// Central-difference step of the authority (MODEL.md §7 default).
pub const H: f64 = 0.05;

/// A hinge configuration of the figures.
#[derive(Clone, Copy, Debug)]
pub struct Config {
    pub name: &'static str,
    pub hinge: HingeKind,
    /// Stop angle (degrees) for `Stop`.
    pub stop_deg: f64,
}

impl Config {
    pub fn params(&self, freq_hz: f64, kappa: f64) -> Params {
        Params {
            freq: freq_hz * 1e-3,
            kappa,
            hinge: self.hinge,
            stop: self.stop_deg.to_radians(),
            ..Params::default()
        }
    }
}

const fn stop(name: &'static str, deg: f64) -> Config {
    Config {
        name,
        hinge: HingeKind::Stop,
        stop_deg: deg,
    }
}

const RIGID: Config = Config {
    name: "rigid",
    hinge: HingeKind::Rigid,
    stop_deg: 40.0,
};
const LINEAR: Config = Config {
    name: "linear",
    hinge: HingeKind::Linear,
    stop_deg: 40.0,
};

/// Yaw of finished simulations, NaN unless ok.
fn ok_yaw(s: &Summary) -> f64 {
    if s.status == Status::Ok {
        s.yaw
    } else {
        f64::NAN
    }
}

/// Fig. 5: ∂τ/∂κ at κ = 0.5 (central difference, h = 0.05) against
/// frequency for stops 30°–90°, the linear hinge and a rigid wing.
pub fn fig5(
    out: &Path,
    quick: bool,
    num: &Numerics,
    op: &OperatingPoint,
    backend: &mut dyn Backend,
    w: &mut Written,
) -> Result<serde_json::Value, ReproduceError> {
    let configs: Vec<Config> = if quick {
        vec![
            stop("stop 30°", 30.0),
            stop("stop 60°", 60.0),
            stop("stop 90°", 90.0),
            LINEAR,
            RIGID,
        ]
    } else {
        vec![
            stop("stop 30°", 30.0),
            stop("stop 40°", 40.0),
            stop("stop 50°", 50.0),
            stop("stop 60°", 60.0),
            stop("stop 70°", 70.0),
            stop("stop 80°", 80.0),
            stop("stop 90°", 90.0),
            LINEAR,
            RIGID,
        ]
    };
    let freqs: Vec<f64> = if quick {
        vec![50.0, 110.0, 170.0, 230.0, 290.0]
    } else {
        (0..=50).map(|i| 50.0 + 5.0 * i as f64).collect()
    };
    let mut params = Vec::new();
    for c in &configs {
        for &f in &freqs {
            params.push(c.params(f, 0.5 - H));
            params.push(c.params(f, 0.5 + H));
        }
    }
    let s = backend.run(&params, num, &mut |_| {})?;
    let auth = |ci: usize, fi: usize| {
        let k = 2 * (ci * freqs.len() + fi);
        (ok_yaw(&s[k + 1]) - ok_yaw(&s[k])) / (2.0 * H)
    };
    let mut header = vec!["freq_hz".to_string()];
    header.extend(
        configs
            .iter()
            .map(|c| c.name.replace('°', "deg").replace(' ', "_")),
    );
    let rows: Vec<Vec<f64>> = freqs
        .iter()
        .enumerate()
        .map(|(fi, &f)| {
            std::iter::once(f)
                .chain((0..configs.len()).map(|ci| auth(ci, fi)))
                .collect()
        })
        .collect();
    let hdr: Vec<&str> = header.iter().map(String::as_str).collect();
    w.push(csv(out, "fig5_authority_vs_freq.csv", &hdr, &rows)?);
    const MARKS: [Marker; 4] = [
        Marker::Circle,
        Marker::Triangle,
        Marker::Square,
        Marker::Cross,
    ];
    let mut n_stop = 0;
    let series = configs
        .iter()
        .enumerate()
        .map(|(ci, c)| {
            let points = freqs
                .iter()
                .enumerate()
                .map(|(fi, &f)| (f, auth(ci, fi)))
                .collect();
            match c.hinge {
                HingeKind::Rigid => Series {
                    name: c.name.to_string(),
                    points,
                    color: RGBColor(110, 110, 110),
                    width: 4,
                    ..Series::default()
                },
                HingeKind::Linear => Series {
                    name: c.name.to_string(),
                    points,
                    color: BLACK,
                    dash: Dash::Dashed,
                    width: 3,
                    ..Series::default()
                },
                HingeKind::Stop => {
                    n_stop += 1;
                    Series {
                        name: c.name.to_string(),
                        points,
                        color: PALETTE[(n_stop - 1) % PALETTE.len()],
                        marker: MARKS[(n_stop - 1) % MARKS.len()],
                        dash: if n_stop % 2 == 0 {
                            Dash::Dashed
                        } else {
                            Dash::Solid
                        },
                        ..Series::default()
                    }
                }
            }
        })
        .collect();
    let panels = [Panel {
        title: format!("yaw authority ∂τ/∂κ at κ = 0.5 (central difference, h = {H})"),
        x_label: "drive frequency [Hz]".into(),
        y_label: "∂τ_yaw/∂κ [µN·m]".into(),
        series,
        zero_line: true,
        legend: Legend::UpperRight,
        vlines: vec![VLine {
            color: RGBColor(200, 0, 0),
            ..VLine::new(
                op.freq_hz,
                format!("max L/D of the linear hinge, {:.1} Hz", op.freq_hz),
            )
        }],
        ..Panel::default()
    }];
    let caption = [
        format!(
            "2-DOF model, MODEL.md defaults (k0 = 1.5 µN·m/rad, k2/k0 = 20), {} RK4 steps per cycle.",
            num.steps
        ),
        "Red dotted: the operating point, the linear hinge's largest L/D at κ = 0.5.".to_string(),
    ];
    w.extend(render_sized(
        &panels,
        1,
        &caption,
        (1000, 620),
        &out.join("fig5_authority_vs_freq"),
    )?);
    let not_ok = s.iter().filter(|x| x.status != Status::Ok).count();
    let rigid_i = configs.len() - 1;
    let rigid_positive = (0..freqs.len()).all(|fi| auth(rigid_i, fi) > 0.0);
    Ok(json!({
        "simulations": s.len(),
        "not_ok": not_ok,
        "rigid_authority_positive_50_300_hz": rigid_positive,
    }))
}

/// The operating point of the MODEL.md default wing with a linear hinge:
/// the frequency of its largest L/D at κ = 0.5 (MODEL.md §7).
#[derive(Clone, Debug)]
pub struct OperatingPoint {
    pub freq_hz: f64,
    pub lift_to_drag: f64,
    /// ∂τ/∂κ at κ = 0.5 there (µN·m).
    pub authority: f64,
    /// The scanned frequencies where L/D is within 0.1 % of its maximum.
    pub band_hz: (f64, f64),
    /// The scan: (freq, L/D at κ = 0.5, authority).
    pub scan: Vec<(f64, f64, f64)>,
}

/// Scanned frequencies (Hz): (first, last, count).
pub fn scan_range(quick: bool) -> (f64, f64, usize) {
    if quick {
        (100.0, 160.0, 31)
    } else {
        (80.0, 200.0, 241)
    }
}

/// Find the operating point by scanning the linear hinge's frequency at
/// κ ∈ {0.45, 0.5, 0.55} and reducing with [`operating_point`].
pub fn find_operating_point(
    out: &Path,
    quick: bool,
    num: &Numerics,
    backend: &mut dyn Backend,
    w: &mut Written,
) -> Result<OperatingPoint, ReproduceError> {
    let (a, b, n) = scan_range(quick);
    // Every numerical setting as the spec spells it (serde, so "auto" and
    // the settling knobs travel too).
    let mut spec_json = serde_json::json!({
        "freq": {"linspace": [a, b, n]},
        "kappa": [0.5 - H, 0.5, 0.5 + H],
        "hinge": "linear",
    });
    if let (Some(o), serde_json::Value::Object(nums)) = (
        spec_json.as_object_mut(),
        serde_json::to_value(num).expect("numerics serialise"),
    ) {
        o.extend(nums);
    }
    let text = spec_json.to_string();
    let sp = spec::parse(&text)?;
    let (ds, _) = run_spec(&sp, backend, &mut |_, _| {})?;
    let op = operating_point(&ds, None, Criterion::MaxLiftToDrag)?;
    let freqs: Vec<f64> = ds.dims[0].coord.numbers().expect("freq").to_vec();
    let ld = &ds.var("lift_to_drag")?.data;
    let yaw = &ds.var("yaw")?.data;
    let ok = |f: usize, k: usize| ds.status[IxDyn(&[f, k])] == Status::Ok as u8;
    let scan: Vec<(f64, f64, f64)> = freqs
        .iter()
        .enumerate()
        .map(|(f, &x)| {
            let l = if ok(f, 1) {
                ld[IxDyn(&[f, 1])]
            } else {
                f64::NAN
            };
            let a = if ok(f, 0) && ok(f, 2) {
                (yaw[IxDyn(&[f, 2])] - yaw[IxDyn(&[f, 0])]) / (2.0 * H)
            } else {
                f64::NAN
            };
            (x, l, a)
        })
        .collect();
    w.push(csv(
        out,
        "fig7_operating_point_scan.csv",
        &["freq_hz", "lift_to_drag_linear", "authority_linear_uNm"],
        &scan.iter().map(|r| vec![r.0, r.1, r.2]).collect::<Vec<_>>(),
    )?);
    let at = |name: &str| op.vars[name].data[IxDyn(&[])];
    if op.status[IxDyn(&[])] != Status::Ok as u8 {
        return Err(ReproduceError::NoOperatingPoint {
            range: format!("{a}–{b} Hz"),
            status: op.status[IxDyn(&[])],
        });
    }
    let best = at("lift_to_drag");
    let within: Vec<f64> = scan
        .iter()
        .filter(|r| r.1 >= best * (1.0 - 1e-3))
        .map(|r| r.0)
        .collect();
    Ok(OperatingPoint {
        freq_hz: at("freq"),
        lift_to_drag: best,
        authority: at("authority"),
        band_hz: (within[0], within[within.len() - 1]),
        scan,
    })
}

/// Per-hinge numbers at the operating point.
fn hinge_stats(s: &[Summary], lo: usize, mid: usize, hi: usize) -> serde_json::Value {
    let a = (ok_yaw(&s[hi]) - ok_yaw(&s[lo])) / (2.0 * H);
    let m = &s[mid];
    json!({
        "authority_uNm": a,
        "phi_pp_deg": m.phi_pp.to_degrees(),
        "psi_abs_mean_deg": m.psi_abs_mean.to_degrees(),
        "lift_to_drag": m.lift_to_drag,
        "status_at_kappa_0_5": m.status.name(),
    })
}

/// Fig. 7 analogue: (a) the linear hinge's L/D against frequency with its
/// maximum, (b) τ against κ there for a rigid wing, a 40° stop and the
/// linear hinge.
pub fn fig7(
    out: &Path,
    quick: bool,
    num: &Numerics,
    op: &OperatingPoint,
    backend: &mut dyn Backend,
    w: &mut Written,
) -> Result<serde_json::Value, ReproduceError> {
    let configs = [RIGID, stop("stop 40°", 40.0), LINEAR];
    let keys = ["rigid", "stop40", "linear"];
    let n = if quick { 9 } else { 41 };
    let ks: Vec<f64> = (0..n)
        .map(|i| 0.3 + 0.4 * i as f64 / (n - 1) as f64)
        .collect();
    let freq = op.freq_hz;
    let mut params: Vec<Params> = configs
        .iter()
        .flat_map(|c| ks.iter().map(move |&k| c.params(freq, k)))
        .collect();
    // κ = 0.5 − h, 0.5, 0.5 + h and the paper's quoted κ = 0.45 exactly.
    let extra = configs.len() * n;
    for c in &configs {
        params.extend([0.5 - H, 0.5, 0.5 + H].map(|k| c.params(freq, k)));
    }
    let s = backend.run(&params, num, &mut |_| {})?;
    let stats: Vec<serde_json::Value> = (0..configs.len())
        .map(|c| {
            let b = extra + 3 * c;
            hinge_stats(&s, b, b + 1, b + 2)
        })
        .collect();
    let rows: Vec<Vec<f64>> = ks
        .iter()
        .enumerate()
        .map(|(i, &k)| {
            std::iter::once(k)
                .chain((0..configs.len()).map(|c| ok_yaw(&s[c * n + i])))
                .collect()
        })
        .collect();
    w.push(csv(
        out,
        "fig7_torque_vs_kappa_3d.csv",
        &["kappa", "rigid", "stop_40deg", "linear"],
        &rows,
    )?);
    let num_of = |c: usize, k: &str| stats[c][k].as_f64().unwrap_or(f64::NAN);
    let colors = [RGBColor(90, 90, 90), PALETTE[1], PALETTE[0]];
    let dashes = [Dash::Solid, Dash::Dashed, Dash::Solid];
    let marks = [Marker::Square, Marker::Triangle, Marker::Circle];
    let series = configs
        .iter()
        .enumerate()
        .map(|(c, cfg)| Series {
            name: format!(
                "{}: A = {:+.2} µN·m, φpp {:.1}°, mean|ψ| {:.1}°, L/D {:.3}",
                cfg.name,
                num_of(c, "authority_uNm"),
                num_of(c, "phi_pp_deg"),
                num_of(c, "psi_abs_mean_deg"),
                num_of(c, "lift_to_drag"),
            ),
            points: rows.iter().map(|r| (r[0], r[c + 1])).collect(),
            color: colors[c],
            dash: dashes[c],
            marker: marks[c],
            ..Series::default()
        })
        .collect();
    let scan_ld: Vec<(f64, f64)> = op.scan.iter().map(|r| (r.0, r.1)).collect();
    let panels = [
        Panel {
            title: "(a) linear hinge: L/D at κ = 0.5 against frequency".into(),
            x_label: "drive frequency [Hz]".into(),
            y_label: "lift-to-drag ratio L/D".into(),
            series: vec![Series {
                name: "L/D, linear hinge, κ = 0.5".into(),
                points: scan_ld,
                color: PALETTE[0],
                ..Series::default()
            }],
            points: vec![Point {
                x: op.freq_hz,
                y: op.lift_to_drag,
                label: format!("max {:.4} at {:.1} Hz", op.lift_to_drag, op.freq_hz),
            }],
            legend: Legend::LowerRight,
            ..Panel::default()
        },
        Panel {
            title: format!("(b) yaw torque against κ at {freq:.1} Hz (max L/D)"),
            x_label: "split-cycle parameter κ".into(),
            y_label: "τ_yaw [µN·m]".into(),
            series,
            zero_line: true,
            legend: Legend::UpperLeft,
            ..Panel::default()
        },
    ];
    let (a, b, nf) = scan_range(quick);
    let caption = [
        format!(
            "Operating point (MODEL.md §7, the paper's criterion): the frequency of the linear hinge's largest L/D at κ = 0.5, scanned {a}–{b} Hz in {} steps of {:.2} Hz",
            nf - 1,
            (b - a) / (nf - 1) as f64
        ),
        format!(
            "(L/D within 0.1 % of its maximum over {:.1}–{:.1} Hz). All three hinges are driven there; A = ∂τ/∂κ at κ = 0.5 (central difference, h = {H}).",
            op.band_hz.0, op.band_hz.1
        ),
        "The rigid wing and the 40° stop keep a positive slope (normal yaw), the linear hinge's is reversed (anomalous yaw), as in the paper's Fig. 7.".to_string(),
    ];
    w.extend(render_captioned(
        &panels,
        2,
        &caption,
        &out.join("fig7_torque_vs_kappa_3d"),
    )?);
    let by_key = |i: usize| stats[i].clone();
    Ok(json!({
        "freq_hz": freq,
        "criterion": "max_lift_to_drag",
        "criterion_hinge": "linear",
        "scan_hz": [a, b, nf],
        "lift_to_drag_within_0_1_percent_hz": [op.band_hz.0, op.band_hz.1],
        "authority": {
            keys[0]: num_of(0, "authority_uNm"),
            keys[1]: num_of(1, "authority_uNm"),
            keys[2]: num_of(2, "authority_uNm"),
        },
        "authority_unit": "uN*m per unit kappa",
        "hinges": { keys[0]: by_key(0), keys[1]: by_key(1), keys[2]: by_key(2) },
        "yaw_at_kappa_0_45": {
            keys[0]: ok_yaw(&s[extra]),
            keys[1]: ok_yaw(&s[extra + 3]),
            keys[2]: ok_yaw(&s[extra + 6]),
        },
    }))
}
