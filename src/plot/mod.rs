//! Figures: heatmaps of sweeps and their reductions, line charts for the
//! paper's figures. Text uses DejaVu Sans, bundled (`assets/`), so no
//! system font library is needed.

pub mod colormap;
pub mod heatmap;
pub mod lines;

use std::path::{Path, PathBuf};
use std::sync::Once;

use crate::reduce::read_report;
use crate::sweep::manifest::AxisInfo;
use crate::sweep::store::{read_f64_shaped, read_u8_shaped};
use crate::sweep::{read_manifest, SweepError};
use heatmap::{Heatmap, PlotAxis};

/// The font family every chart asks for.
pub const FONT: &str = "sans-serif";

static FONT_BYTES: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");

/// Register the bundled font with plotters (once per process).
pub fn ensure_fonts() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        use plotters::style::FontStyle;
        for style in [
            FontStyle::Normal,
            FontStyle::Bold,
            FontStyle::Italic,
            FontStyle::Oblique,
        ] {
            plotters::style::register_font(FONT, style, FONT_BYTES)
                .unwrap_or_else(|_| panic!("bundled DejaVuSans.ttf is a valid font"));
        }
    });
}

/// Failures of plotting.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    #[error("drawing failed: {0}")]
    Draw(String),
    #[error("no field `{0}` in this directory (known: {1})")]
    UnknownField(String, String),
    #[error("no axis `{0}` for this field (axes: {1})")]
    UnknownAxis(String, String),
    #[error("`{0}` needs --at NAME=VALUE: {1}")]
    BadAt(String, String),
    #[error("a heatmap needs two numeric axes with more than one value; this field has: {0}")]
    NotTwoD(String),
    #[error(transparent)]
    Sweep(#[from] SweepError),
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
}

/// `base` + "." + `ext` (not `with_extension`, which would cut "kappa=0.5").
pub fn with_suffix(base: &Path, ext: &str) -> PathBuf {
    let mut s = base.as_os_str().to_os_string();
    s.push(".");
    s.push(ext);
    PathBuf::from(s)
}

/// Units as people write them: the parameter table's UDUNITS spellings
/// ("uN m rad-1" → "µN·m/rad", "degree" → "°"), and "uN*m" → "µN·m",
/// "mm^2" → "mm²", "deg" → "°".
pub fn pretty_unit(u: &str) -> String {
    if let Some(d) = crate::params::PARAMS.iter().find(|d| d.unit == u) {
        return d.unit_text.to_string();
    }
    u.replace("uN*m", "µN·m")
        .replace("mg*mm^2", "mg·mm²")
        .replace("mm^2", "mm²")
        .replace("deg", "°")
}

/// "name [unit]" (no brackets for dimensionless).
pub fn label(name: &str, unit: &str) -> String {
    match unit {
        "" | "1" => name.to_string(),
        u => format!("{name} [{}]", pretty_unit(u)),
    }
}

/// An array loaded for plotting: its axes, values and mask.
pub struct FieldData {
    pub name: String,
    pub unit: String,
    pub axes: Vec<AxisInfo>,
    pub values: Vec<f64>,
    pub masked: Vec<bool>,
}

fn io_at(path: &Path) -> impl FnOnce(std::io::Error) -> PlotError + '_ {
    move |source| PlotError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Prefix that picks a reduced array when a sweep field has the same name
/// (`reduced/lift_to_drag` is L/D at κ = 0.5, `lift_to_drag` the sweep's).
pub const REDUCED_PREFIX: &str = "reduced/";

/// Load field `name` of the sweep (or its reduction) in `dir`: sweep
/// fields first, then reduced arrays (or only those, with `reduced/`). Cells whose
/// simulations were not ok are masked.
pub fn load_field(dir: &Path, name: &str) -> Result<FieldData, PlotError> {
    let m = read_manifest(dir)?;
    let report = read_report(dir);
    let mut known: Vec<String> = Vec::new();
    let forced = name.starts_with(REDUCED_PREFIX);
    let rname = name.strip_prefix(REDUCED_PREFIX).unwrap_or(name);
    for (stage, prefix) in
        std::iter::once((&m.sweep, "")).chain(m.rigid.iter().map(|r| (r, "rigid_")))
    {
        for f in &stage.fields {
            known.push(f.name.clone());
            if f.name == name && !forced {
                let sp = dir.join(format!("{prefix}status.npy"));
                let status = read_u8_shaped(&sp, &stage.shape).map_err(io_at(&sp))?;
                let is_status = f.dtype == "|u1";
                let p = dir.join(&f.file);
                let values = if is_status {
                    status.iter().map(|&s| s as f64).collect()
                } else {
                    read_f64_shaped(&p, &stage.shape).map_err(io_at(&p))?
                };
                return Ok(FieldData {
                    name: f.name.clone(),
                    unit: f.unit.clone(),
                    axes: stage.axes.clone(),
                    masked: status.iter().map(|&s| s != 0 && !is_status).collect(),
                    values,
                });
            }
        }
    }
    if let Some(r) = &report {
        for a in &r.arrays {
            known.push(format!("{REDUCED_PREFIX}{}", a.name));
            if a.name == rname {
                let sp = dir
                    .join(crate::reduce::REDUCED_DIR)
                    .join("reduced_status.npy");
                let status = read_u8_shaped(&sp, &r.shape).map_err(io_at(&sp))?;
                let p = dir.join(&a.file);
                let values = if a.dtype == "|u1" {
                    status.iter().map(|&s| s as f64).collect()
                } else {
                    read_f64_shaped(&p, &r.shape).map_err(io_at(&p))?
                };
                let collides = m.sweep.fields.iter().any(|f| f.name == a.name);
                return Ok(FieldData {
                    name: if collides {
                        format!("{REDUCED_PREFIX}{}", a.name)
                    } else {
                        a.name.clone()
                    },
                    unit: a.unit.clone(),
                    axes: r.axes.clone(),
                    masked: status.iter().map(|&s| s != 0 && a.dtype != "|u1").collect(),
                    values,
                });
            }
        }
    }
    Err(PlotError::UnknownField(name.to_string(), known.join(", ")))
}

/// What to plot.
#[derive(Clone, Debug, Default)]
pub struct PlotRequest {
    /// Field name; default authority_ratio, else authority, else yaw.
    pub field: Option<String>,
    pub x: Option<String>,
    pub y: Option<String>,
    /// (axis, value): fix other axes at the nearest value.
    pub at: Vec<(String, String)>,
    /// Cap on the diverging colour limit |z|; default 1.2 for
    /// authority_ratio (1 = rigid-like), none otherwise.
    pub limit: Option<f64>,
}

/// A finished plot: the files and how the slice was chosen.
#[derive(Clone, Debug)]
pub struct PlotOutput {
    pub files: Vec<PathBuf>,
    /// "hinge = stop (from --at)", "kappa = 0.5 (default: middle)".
    pub slice: Vec<String>,
}

/// Fields drawn with the diverging map and their zero contour.
fn signed_field(name: &str) -> (bool, bool) {
    let base = name.strip_prefix("rigid_").unwrap_or(name);
    match base {
        "authority" | "authority_ratio" | "yaw" => (true, true),
        "phi_mean" | "power_aero" => (true, false),
        _ => (false, false),
    }
}

/// Draw a heatmap of one field of `dir` into `dir/plots/`.
pub fn plot_dir(dir: &Path, req: &PlotRequest) -> Result<PlotOutput, PlotError> {
    let field = match &req.field {
        Some(f) => f.clone(),
        None => match read_report(dir) {
            Some(r) if r.arrays.iter().any(|a| a.name == "authority_ratio") => {
                "authority_ratio".into()
            }
            Some(_) => "authority".into(),
            None => "yaw".into(),
        },
    };
    let f = load_field(dir, &field)?;
    let field = f.name.clone();
    let names = || {
        f.axes
            .iter()
            .map(|a| a.name.clone())
            .collect::<Vec<_>>()
            .join(", ")
    };
    let find = |n: &str| {
        f.axes
            .iter()
            .position(|a| a.name == n)
            .ok_or_else(|| PlotError::UnknownAxis(n.to_string(), names()))
    };
    let plottable: Vec<usize> = (0..f.axes.len())
        .filter(|&i| f.axes[i].len() > 1 && f.axes[i].numbers().is_some())
        .collect();
    let xi = match &req.x {
        Some(n) => find(n)?,
        None => *plottable
            .first()
            .ok_or_else(|| PlotError::NotTwoD(names()))?,
    };
    let yi = match &req.y {
        Some(n) => find(n)?,
        None => *plottable
            .iter()
            .find(|&&i| i != xi)
            .ok_or_else(|| PlotError::NotTwoD(names()))?,
    };
    for i in [xi, yi] {
        if !plottable.contains(&i) || xi == yi {
            return Err(PlotError::NotTwoD(names()));
        }
    }
    // Fix every other axis.
    let mut fixed = vec![0usize; f.axes.len()];
    let mut slice = Vec::new();
    for (n, v) in &req.at {
        let k = find(n)?;
        let a = &f.axes[k];
        let j = match (a.numbers(), v.parse::<f64>()) {
            (Some(nums), Ok(x)) => nums
                .iter()
                .enumerate()
                .min_by(|p, q| (p.1 - x).abs().total_cmp(&(q.1 - x).abs()))
                .map(|(j, _)| j)
                .expect("non-empty axis"),
            (Some(_), Err(_)) => {
                return Err(PlotError::BadAt(n.clone(), format!("{v} is not a number")))
            }
            (None, _) => (0..a.len()).find(|&j| a.text(j) == *v).ok_or_else(|| {
                PlotError::BadAt(
                    n.clone(),
                    format!(
                        "{v} is not one of {}",
                        (0..a.len())
                            .map(|j| a.text(j))
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                )
            })?,
        };
        fixed[k] = j;
        slice.push(format!("{n} = {} (from --at {n}={v})", a.text(j)));
    }
    for (k, a) in f.axes.iter().enumerate() {
        if k != xi && k != yi && a.len() > 1 && !req.at.iter().any(|(n, _)| *n == a.name) {
            fixed[k] = a.len() / 2;
            slice.push(format!(
                "{} = {} (default: middle value; choose with --at)",
                a.name,
                a.text(fixed[k])
            ));
        }
    }
    let shape: Vec<usize> = f.axes.iter().map(AxisInfo::len).collect();
    let (nx, ny) = (shape[xi], shape[yi]);
    let mut z = Vec::with_capacity(nx * ny);
    let mut masked = Vec::with_capacity(nx * ny);
    let mut idx = fixed.clone();
    for j in 0..ny {
        for i in 0..nx {
            idx[xi] = i;
            idx[yi] = j;
            let flat = idx
                .iter()
                .zip(&shape)
                .fold(0usize, |acc, (&a, &n)| acc * n + a);
            z.push(f.values[flat]);
            masked.push(f.masked[flat]);
        }
    }
    let axis = |k: usize| {
        let a = &f.axes[k];
        PlotAxis {
            label: label(&a.name, &a.unit),
            values: a.numbers().expect("numeric axis"),
            log: a.spacing == crate::sweep::spec::Spacing::Logspace,
        }
    };
    let at_text: Vec<String> = f
        .axes
        .iter()
        .enumerate()
        .filter(|(k, a)| *k != xi && *k != yi && a.len() > 1)
        .map(|(k, a)| format!("{}={}", a.name, a.text(fixed[k])))
        .collect();
    let (diverging, zero) = signed_field(&field);
    let title = if at_text.is_empty() {
        field.clone()
    } else {
        format!("{field} at {}", at_text.join(", "))
    };
    let h = Heatmap {
        title,
        x: axis(xi),
        y: axis(yi),
        z,
        masked,
        bar_label: label(&field, &f.unit),
        diverging,
        zero_contour: zero,
        limit: req.limit.or(if field == "authority_ratio" {
            Some(1.2)
        } else {
            None
        }),
    };
    let plots = dir.join("plots");
    std::fs::create_dir_all(&plots).map_err(io_at(&plots))?;
    let mut stem = format!(
        "{}-{}-{}",
        field.replace('/', "_"),
        f.axes[xi].name,
        f.axes[yi].name
    );
    for t in &at_text {
        stem.push('-');
        stem.push_str(&t.replace(['/', ' '], "_"));
    }
    let files = heatmap::render(&h, &plots.join(stem))?;
    Ok(PlotOutput { files, slice })
}
