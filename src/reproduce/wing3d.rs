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
use crate::params::{HingeKind, ModelOption, Numerics, Params};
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

    /// [`Config::params`] with the model `options` set (none: MODEL.md's).
    pub fn params_with(&self, freq_hz: f64, kappa: f64, options: &[ModelOption]) -> Params {
        let mut p = self.params(freq_hz, kappa);
        for o in options {
            o.apply(&mut p);
        }
        p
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
pub(super) fn ok_yaw(s: &Summary) -> f64 {
    if s.status == Status::Ok {
        s.yaw
    } else {
        f64::NAN
    }
}

/// Fig. 5's hinges: stops 30°–90° (quick: three of them), linear, rigid
/// (last).
pub(super) fn fig5_configs(quick: bool) -> Vec<Config> {
    let stops: &[(&'static str, f64)] = if quick {
        &[("stop 30°", 30.0), ("stop 60°", 60.0), ("stop 90°", 90.0)]
    } else {
        &[
            ("stop 30°", 30.0),
            ("stop 40°", 40.0),
            ("stop 50°", 50.0),
            ("stop 60°", 60.0),
            ("stop 70°", 70.0),
            ("stop 80°", 80.0),
            ("stop 90°", 90.0),
        ]
    };
    let mut configs: Vec<Config> = stops.iter().map(|&(n, d)| stop(n, d)).collect();
    configs.extend([LINEAR, RIGID]);
    configs
}

/// Fig. 5's frequencies (Hz): 50–300 every 5 Hz, or every 10 Hz for
/// `--quick` (enough to show the linear hinge's reversal band, about
/// 125–150 Hz, with three samples inside it).
pub(super) fn fig5_freqs(quick: bool) -> Vec<f64> {
    let step = if quick { 10.0 } else { 5.0 };
    let n = (250.0 / step) as usize;
    (0..=n).map(|i| 50.0 + step * i as f64).collect()
}

/// The first and last frequency where `auth` is negative (reversed yaw),
/// or None when no sample is.
fn reversal_band(freqs: &[f64], auth: &[f64]) -> Option<(f64, f64)> {
    let neg: Vec<f64> = freqs
        .iter()
        .zip(auth)
        .filter(|(_, a)| **a < 0.0)
        .map(|(f, _)| *f)
        .collect();
    Some((*neg.first()?, *neg.last()?))
}

/// Fig. 5's caption line on the linear hinge's reversal in this sampling.
fn reversal_words(freqs: &[f64], band: Option<(f64, f64)>) -> String {
    let step = freqs.get(1).map_or(0.0, |f| f - freqs[0]);
    match band {
        Some((a, b)) => format!(
            "Sampled every {step} Hz: the linear hinge's authority is reversed (< 0) from {a} to {b} Hz."
        ),
        None => format!(
            "Sampled every {step} Hz, no frequency shows the linear hinge's reversal band; run without --quick to see it."
        ),
    }
}

/// The authority ∂τ/∂κ at κ = 0.5 of every hinge at every frequency,
/// `auth[config][freq]`, and the simulations behind it, with the model
/// `options` set (none: MODEL.md's model).
pub(super) fn authority_table(
    configs: &[Config],
    freqs: &[f64],
    num: &Numerics,
    options: &[ModelOption],
    backend: &mut dyn Backend,
) -> Result<(Vec<Vec<f64>>, Vec<Summary>), ReproduceError> {
    let mut params = Vec::new();
    for c in configs {
        for &f in freqs {
            params.push(c.params_with(f, 0.5 - H, options));
            params.push(c.params_with(f, 0.5 + H, options));
        }
    }
    let s = backend.run(&params, num, &mut |_| {})?;
    let auth = (0..configs.len())
        .map(|ci| {
            (0..freqs.len())
                .map(|fi| {
                    let k = 2 * (ci * freqs.len() + fi);
                    (ok_yaw(&s[k + 1]) - ok_yaw(&s[k])) / (2.0 * H)
                })
                .collect()
        })
        .collect();
    Ok((auth, s))
}

/// One line per hinge: rigid grey and thick, linear black dashed, stops
/// in palette colours and markers, dashes alternating.
pub(super) fn fig5_series(configs: &[Config], freqs: &[f64], auth: &[Vec<f64>]) -> Vec<Series> {
    const MARKS: [Marker; 4] = [
        Marker::Circle,
        Marker::Triangle,
        Marker::Square,
        Marker::Cross,
    ];
    let mut n_stop = 0;
    configs
        .iter()
        .zip(auth)
        .map(|(c, a)| {
            let points = freqs.iter().copied().zip(a.iter().copied()).collect();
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
        .collect()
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
    let configs = fig5_configs(quick);
    let freqs = fig5_freqs(quick);
    let (auth, s) = authority_table(&configs, &freqs, num, &[], backend)?;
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
                .chain(auth.iter().map(|a| a[fi]))
                .collect()
        })
        .collect();
    let hdr: Vec<&str> = header.iter().map(String::as_str).collect();
    w.push(csv(out, "fig5_authority_vs_freq.csv", &hdr, &rows)?);
    let panels = [Panel {
        title: format!("yaw authority ∂τ/∂κ at κ = 0.5 (central difference, h = {H})"),
        x_label: "drive frequency [Hz]".into(),
        y_label: "∂τ_yaw/∂κ [µN·m]".into(),
        series: fig5_series(&configs, &freqs, &auth),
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
    let linear = configs
        .iter()
        .position(|c| c.hinge == HingeKind::Linear)
        .expect("fig. 5 draws the linear hinge");
    let band = reversal_band(&freqs, &auth[linear]);
    let caption = [
        format!(
            "2-DOF model, MODEL.md defaults (k0 = 1.5 µN·m/rad, k2/k0 = 20), {} RK4 steps per cycle.",
            num.steps
        ),
        "Red dotted: the operating point, the linear hinge's largest L/D at κ = 0.5.".to_string(),
        reversal_words(&freqs, band),
    ];
    w.extend(render_sized(
        &panels,
        1,
        &super::stamped(quick, &caption),
        (1000, 620),
        &out.join("fig5_authority_vs_freq"),
    )?);
    let not_ok = s.iter().filter(|x| x.status != Status::Ok).count();
    let rigid_positive = auth[configs.len() - 1].iter().all(|&a| a > 0.0);
    Ok(json!({
        "simulations": s.len(),
        "not_ok": not_ok,
        "rigid_authority_positive_50_300_hz": rigid_positive,
        "freqs_hz": [freqs[0], freqs[freqs.len() - 1], freqs.len()],
        "linear_reversal_band_hz": band.map(|(a, b)| [a, b]),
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

/// Fig. 7's three hinges and their keys in `summary.json`.
const FIG7: [(Config, &str); 3] = [
    (RIGID, "rigid"),
    (stop("stop 40°", 40.0), "stop40"),
    (LINEAR, "linear"),
];

/// Fig. 7's simulations at the operating point: τ over `ks` per hinge,
/// then each hinge at κ = 0.5 − h, 0.5, 0.5 + h.
struct KappaScan {
    ks: Vec<f64>,
    s: Vec<Summary>,
    /// Per hinge, [`hinge_stats`].
    stats: Vec<serde_json::Value>,
}

impl KappaScan {
    /// Index of the first of the three κ = 0.5 ∓ h runs of hinge `c`.
    fn around_half(&self, c: usize) -> usize {
        FIG7.len() * self.ks.len() + 3 * c
    }

    /// Hinge `c`'s number `k` of [`hinge_stats`] (NaN when missing).
    fn stat(&self, c: usize, k: &str) -> f64 {
        self.stats[c][k].as_f64().unwrap_or(f64::NAN)
    }

    /// Rows κ, then τ_yaw of each hinge.
    fn rows(&self) -> Vec<Vec<f64>> {
        let n = self.ks.len();
        self.ks
            .iter()
            .enumerate()
            .map(|(i, &k)| {
                std::iter::once(k)
                    .chain((0..FIG7.len()).map(|c| ok_yaw(&self.s[c * n + i])))
                    .collect()
            })
            .collect()
    }
}

fn kappa_scan(
    quick: bool,
    num: &Numerics,
    freq: f64,
    backend: &mut dyn Backend,
) -> Result<KappaScan, ReproduceError> {
    let n = if quick { 9 } else { 41 };
    let ks: Vec<f64> = (0..n)
        .map(|i| 0.3 + 0.4 * i as f64 / (n - 1) as f64)
        .collect();
    let mut params: Vec<Params> = FIG7
        .iter()
        .flat_map(|(c, _)| ks.iter().map(move |&k| c.params(freq, k)))
        .collect();
    // κ = 0.5 − h, 0.5, 0.5 + h and the paper's quoted κ = 0.45 exactly.
    for (c, _) in &FIG7 {
        params.extend([0.5 - H, 0.5, 0.5 + H].map(|k| c.params(freq, k)));
    }
    let s = backend.run(&params, num, &mut |_| {})?;
    let mut scan = KappaScan {
        ks,
        s,
        stats: Vec::new(),
    };
    scan.stats = (0..FIG7.len())
        .map(|c| {
            let b = scan.around_half(c);
            hinge_stats(&scan.s, b, b + 1, b + 2)
        })
        .collect();
    Ok(scan)
}

/// Panel (b)'s lines: τ against κ per hinge, named with its numbers.
fn fig7_series(scan: &KappaScan, rows: &[Vec<f64>]) -> Vec<Series> {
    let colors = [RGBColor(90, 90, 90), PALETTE[1], PALETTE[0]];
    let dashes = [Dash::Solid, Dash::Dashed, Dash::Solid];
    let marks = [Marker::Square, Marker::Triangle, Marker::Circle];
    FIG7.iter()
        .enumerate()
        .map(|(c, (cfg, _))| Series {
            name: format!(
                "{}: A = {:+.2} µN·m, φpp {:.1}°, mean|ψ| {:.1}°, L/D {:.3}",
                cfg.name,
                scan.stat(c, "authority_uNm"),
                scan.stat(c, "phi_pp_deg"),
                scan.stat(c, "psi_abs_mean_deg"),
                scan.stat(c, "lift_to_drag"),
            ),
            points: rows.iter().map(|r| (r[0], r[c + 1])).collect(),
            color: colors[c],
            dash: dashes[c],
            marker: marks[c],
            ..Series::default()
        })
        .collect()
}

/// Panel (a): the linear hinge's L/D scan with its maximum.
fn scan_panel(op: &OperatingPoint) -> Panel {
    Panel {
        title: "(a) linear hinge: L/D at κ = 0.5 against frequency".into(),
        x_label: "drive frequency [Hz]".into(),
        y_label: "lift-to-drag ratio L/D".into(),
        series: vec![Series {
            name: "L/D, linear hinge, κ = 0.5".into(),
            points: op.scan.iter().map(|r| (r.0, r.1)).collect(),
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
    }
}

fn fig7_caption(quick: bool, op: &OperatingPoint) -> [String; 3] {
    let (a, b, nf) = scan_range(quick);
    [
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
    ]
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
    let freq = op.freq_hz;
    let scan = kappa_scan(quick, num, freq, backend)?;
    let rows = scan.rows();
    w.push(csv(
        out,
        "fig7_torque_vs_kappa_3d.csv",
        &["kappa", "rigid", "stop_40deg", "linear"],
        &rows,
    )?);
    let panels = [
        scan_panel(op),
        Panel {
            title: format!("(b) yaw torque against κ at {freq:.1} Hz (max L/D)"),
            x_label: "split-cycle parameter κ".into(),
            y_label: "τ_yaw [µN·m]".into(),
            series: fig7_series(&scan, &rows),
            zero_line: true,
            legend: Legend::UpperLeft,
            ..Panel::default()
        },
    ];
    w.extend(render_captioned(
        &panels,
        2,
        &super::stamped(quick, &fig7_caption(quick, op)),
        &out.join("fig7_torque_vs_kappa_3d"),
    )?);
    let (a, b, nf) = scan_range(quick);
    let per_hinge = |f: &dyn Fn(usize) -> serde_json::Value| -> serde_json::Value {
        FIG7.iter()
            .enumerate()
            .map(|(c, (_, key))| (key.to_string(), f(c)))
            .collect::<serde_json::Map<_, _>>()
            .into()
    };
    Ok(json!({
        "freq_hz": freq,
        "criterion": "max_lift_to_drag",
        "criterion_hinge": "linear",
        "scan_hz": [a, b, nf],
        "lift_to_drag_within_0_1_percent_hz": [op.band_hz.0, op.band_hz.1],
        "authority": per_hinge(&|c| json!(scan.stat(c, "authority_uNm"))),
        "authority_unit": "uN*m per unit kappa",
        "hinges": per_hinge(&|c| scan.stats[c].clone()),
        "yaw_at_kappa_0_45": per_hinge(&|c| json!(ok_yaw(&scan.s[scan.around_half(c)]))),
    }))
}
