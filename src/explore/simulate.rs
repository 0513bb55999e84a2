//! `GET /api/simulate`: one design through the CPU f64 reference.
//!
//! The query keys are the `simulate` flags in snake_case, in user units (Hz,
//! degrees, µN·m, …), parsed and validated by the sweep spec's own code
//! ([`crate::sweep::spec::parse`], [`Params::validate`]), so a value the CLI
//! refuses is refused here with the same field and range. The summary is
//! [`crate::reference::rk4::simulate`]'s in f64 (what `flapscape simulate
//! --backend cpu --json` prints); the trace is every sample of the averaged
//! cycles (what `--trace` writes).

use rayon::prelude::*;
use serde::Serialize;
use serde_json::{json, Map, Value};

use super::error::ApiError;
use crate::params::{AeroModel, Numerics, Params};
use crate::reference::rk4::{simulate, trace, TraceSample};
use crate::summary::{Status, Summary};

/// Every key `/api/simulate` accepts: the parameter table's physical
/// parameters, the hinge law, the model options (coefficient fits, centre
/// of pressure, added mass), the numerics.
pub fn keys() -> Vec<&'static str> {
    crate::params::PARAMS
        .iter()
        .map(|d| d.name)
        .chain(["hinge", "aero", "cop", "added_mass"])
        .chain(crate::params::NUMERICS.iter().map(|d| d.name))
        .collect()
}

/// κ values of the τ_yaw(κ) curve returned with every simulation.
pub const KAPPA_SCAN: [f64; 5] = [0.4, 0.45, 0.5, 0.55, 0.6];

/// Bounds on what one request may cost.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Limits {
    /// RK4 steps per cycle.
    pub max_steps: u32,
    /// steps × (transient + average) of one simulation (each request runs
    /// it 1 + `KAPPA_SCAN.len()` times).
    pub max_total_steps: u64,
    /// steps × average: samples in the trace.
    pub max_trace_samples: u64,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_steps: 8192,
            max_total_steps: 1 << 20,
            max_trace_samples: 1 << 15,
        }
    }
}

impl Limits {
    pub fn to_json(&self) -> Value {
        json!({
            "max_steps": self.max_steps,
            "max_total_steps": self.max_total_steps,
            "max_trace_samples": self.max_trace_samples,
        })
    }

    /// Refuse numerics that would cost more than these limits.
    pub fn check(&self, num: &Numerics) -> Result<(), ApiError> {
        let steps = num.steps.most() as u64;
        if num.steps.most() > self.max_steps {
            return Err(ApiError::bad(
                "steps",
                num.steps.to_string(),
                format!("an integer in 8..={} on this server", self.max_steps),
            ));
        }
        let total = num.total_steps();
        if total > self.max_total_steps {
            let field = match num.transient {
                crate::params::Transient::Auto => "max_transient",
                crate::params::Transient::Fixed(_) => "transient",
            };
            return Err(ApiError::bad(
                field,
                format!(
                    "{} (at most {total} RK4 steps = steps × {} cycles)",
                    (crate::params::numeric_def(field).expect("a row").get)(num)
                        .map_or("auto".into(), |v| v.to_string()),
                    num.max_cycles()
                ),
                format!(
                    "such that steps × the most cycles ≤ {} on this server",
                    self.max_total_steps
                ),
            ));
        }
        let window = num.longest_window() as u64;
        if steps * window > self.max_trace_samples {
            return Err(ApiError::bad(
                "average",
                format!(
                    "{} (steps × the longest window, {window} cycles = {} trace samples)",
                    num.average,
                    steps * window
                ),
                format!(
                    "such that steps × window ≤ {} on this server",
                    self.max_trace_samples
                ),
            ));
        }
        Ok(())
    }
}

/// A query value as the JSON a sweep spec would hold: an integer, a finite
/// number, or text (hinge names).
fn spec_value(key: &str, text: &str) -> Result<Value, ApiError> {
    let t = text.trim();
    if let Ok(n) = t.parse::<u64>() {
        return Ok(Value::from(n));
    }
    if let Ok(n) = t.parse::<i64>() {
        return Ok(Value::from(n));
    }
    if let Ok(x) = t.parse::<f64>() {
        return serde_json::Number::from_f64(x)
            .filter(|_| x.is_finite())
            .map(Value::Number)
            .ok_or_else(|| ApiError::bad(key, text, "a finite number"));
    }
    if let Some(d) = crate::params::param_def(key) {
        return Err(ApiError::bad(key, text, d.range.describe(&d.unit_text())));
    }
    if let Some(d) = crate::params::numeric_def(key) {
        // "auto" where the row takes it (what a spec, and so /api/cell, says).
        return match d.parse(t)? {
            None => Ok(Value::from("auto")),
            Some(_) => Err(ApiError::bad(key, text, d.allowed())),
        };
    }
    Ok(Value::from(t))
}

/// Parse and validate the query of `/api/simulate`.
pub fn parse_query(
    pairs: &[(String, String)],
    limits: &Limits,
) -> Result<(Params, Numerics), ApiError> {
    let mut map = Map::new();
    let mut aero = AeroModel::Paper;
    for (k, v) in pairs {
        let known = keys();
        if !known.contains(&k.as_str()) {
            return Err(ApiError::bad(
                k,
                v,
                format!("a known key: one of {}", known.join(", ")),
            ));
        }
        if map.contains_key(k) || (k == "aero" && pairs.iter().filter(|(q, _)| q == k).count() > 1)
        {
            return Err(ApiError::bad(k, v, "given once"));
        }
        if k == "aero" {
            aero = v.parse().map_err(|_: crate::named::UnknownName| {
                ApiError::bad(
                    "aero",
                    v,
                    format!("one of {}", AeroModel::names().join(", ")),
                )
            })?;
            continue;
        }
        map.insert(k.clone(), spec_value(k, v)?);
    }
    let text = serde_json::to_string(&Value::Object(map)).expect("a JSON object serialises");
    let spec = crate::sweep::spec::parse(&text)?;
    if let Some(a) = spec.axes.first() {
        return Err(ApiError::bad_msg(&a.key, "one value, not an axis"));
    }
    let mut p = spec.base;
    p.aero = aero;
    p.validate()?;
    spec.numerics.validate()?;
    limits.check(&spec.numerics)?;
    Ok((p, spec.numerics))
}

/// The time series of the averaged cycles (MODEL.md units), one entry per
/// RK4 step start.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Trace {
    /// Time since the start of the averaging window (ms).
    pub t: Vec<f64>,
    /// Stroke φ and pitch ψ (rad).
    pub phi: Vec<f64>,
    pub psi: Vec<f64>,
    /// φ̇, ψ̇ (rad/ms).
    pub dphi: Vec<f64>,
    pub dpsi: Vec<f64>,
    /// Actuator torque M_act (µN·m).
    pub m_act: Vec<f64>,
    /// Lift and drag of one wing (mN).
    pub lift: Vec<f64>,
    pub drag: Vec<f64>,
    /// Yaw moment M_z of one wing (µN·m).
    pub yaw_moment: Vec<f64>,
}

impl Trace {
    fn push(&mut self, s: &TraceSample) {
        self.t.push(s.t);
        self.phi.push(s.state[0]);
        self.psi.push(s.state[1]);
        self.dphi.push(s.state[2]);
        self.dpsi.push(s.state[3]);
        self.m_act.push(s.m_act);
        self.lift.push(s.lift);
        self.drag.push(s.drag);
        self.yaw_moment.push(s.yaw_moment);
    }

    /// Units of every series.
    pub fn units() -> Value {
        json!({"t": "ms", "phi": "rad", "psi": "rad", "dphi": "rad/ms", "dpsi": "rad/ms",
               "m_act": "uN m", "lift": "mN", "drag": "mN", "yaw_moment": "uN m"})
    }
}

/// One simulation in f64 with its trace: the same integration, in the same
/// operation order, as [`simulate::<f64>`] (so the summary is bit-for-bit
/// the CPU reference's) and as `flapscape simulate --trace`.
pub fn trace_f64(p: &Params, num: &Numerics) -> (Summary, Trace) {
    let mut out = Trace::default();
    let summary = trace(p, num, false, |s| out.push(s));
    (summary, out)
}

/// τ_yaw at each κ of `kappas` (the rest of `p` kept), on all cores.
pub fn kappa_scan(p: &Params, num: &Numerics, kappas: &[f64]) -> Vec<Summary> {
    kappas
        .par_iter()
        .map(|&k| simulate::<f64>(&Params { kappa: k, ..*p }, num).summary)
        .collect()
}

/// The scan's yaw breaks the drive's symmetry (`reduce`'s check, every κ
/// ok): a symmetry-broken orbit, whose central difference would mix mirror
/// branches.
fn scan_symmetry_broken(scan: &[Summary]) -> bool {
    if scan.iter().any(|s| s.status != Status::Ok) {
        return false;
    }
    let rule = crate::reduce::kappa_rule(&KAPPA_SCAN).expect("the scan is symmetric");
    let col = |f: fn(&Summary) -> f64| {
        ndarray::ArrayD::from_shape_vec(ndarray::IxDyn(&[scan.len()]), scan.iter().map(f).collect())
            .expect("one axis")
    };
    let broken = crate::reduce::symmetry_broken(&col(|s| s.yaw), &col(|s| s.yaw_err), 0, &rule);
    broken.iter().any(|&b| b)
}

/// The trace as `flapscape simulate --trace` writes it (CPU f64): the
/// header names each column with its unit (`t_ms`, `phi_rad`, …), one row
/// per RK4 step start of the averaged cycles, numbers as Rust prints them.
pub fn trace_csv(p: &Params, num: &Numerics) -> String {
    use crate::simulate::{row, TRACE_COLUMNS};
    let header: Vec<&str> = TRACE_COLUMNS.iter().map(|c| c.csv).collect();
    let mut out = header.join(",") + "\n";
    trace(p, num, false, |s| {
        let cells: Vec<String> = row(s).iter().map(|v| v.to_string()).collect();
        out.push_str(&cells.join(","));
        out.push('\n');
    });
    out
}

fn nums(v: &[f64]) -> Value {
    Value::Array(
        v.iter()
            .map(|&x| serde_json::Number::from_f64(x).map_or(Value::Null, Value::Number))
            .collect(),
    )
}

/// The whole answer of `/api/simulate` for validated parameters.
pub fn simulate_json(p: &Params, num: &Numerics) -> Value {
    let (summary, trace) = trace_f64(p, num);
    let scan = kappa_scan(p, num, &KAPPA_SCAN);
    let yaw: Vec<f64> = scan.iter().map(|s| s.yaw).collect();
    let ok = |k: usize| scan[k].status == Status::Ok;
    // Central difference over κ = 0.45, 0.55 (indices 1 and 3).
    // Never across mirror branches (issue 24).
    let broken = scan_symmetry_broken(&scan);
    let slope =
        (ok(1) && ok(3) && !broken).then(|| (yaw[3] - yaw[1]) / (KAPPA_SCAN[3] - KAPPA_SCAN[1]));
    let trim_yaw = ok(2).then(|| scan[2].yaw.abs());
    let trace_v = serde_json::to_value(&trace).expect("trace serialises");
    let trace_v = match trace_v {
        Value::Object(m) => Value::Object(
            m.into_iter()
                .map(|(k, v)| {
                    let xs: Vec<f64> = v
                        .as_array()
                        .map(|a| a.iter().map(|x| x.as_f64().unwrap_or(f64::NAN)).collect())
                        .unwrap_or_default();
                    (k, nums(&xs))
                })
                .collect(),
        ),
        v => v,
    };
    json!({
        "summary": summary,
        "trace": trace_v,
        "trace_units": Trace::units(),
        "period_ms": p.period(),
        "params": p,
        "params_units": "MODEL.md internal units: freq kHz, angles rad, torques uN m, stiffness uN m rad-1, lengths mm, inertia mg mm2",
        "numerics": num,
        "backend": "cpu f64 reference",
        // The likely unit slips (the CLI's stderr warnings), shown by the page.
        "warnings": crate::params::plausibility(p).iter().map(ToString::to_string).collect::<Vec<_>>(),
        "kappa_scan": {
            "kappa": KAPPA_SCAN,
            "yaw": nums(&yaw),
            "status": scan.iter().map(|s| s.status.name()).collect::<Vec<_>>(),
            "d_yaw_d_kappa": slope,
            "symmetry_broken": broken,
            "trim_yaw": trim_yaw,
            "units": {"kappa": "1", "yaw": "uN m", "d_yaw_d_kappa": "uN m", "trim_yaw": "uN m"},
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn q(pairs: &[(&str, &str)]) -> Vec<(String, String)> {
        pairs
            .iter()
            .map(|(a, b)| (a.to_string(), b.to_string()))
            .collect()
    }

    #[test]
    fn query_uses_user_units_and_the_spec_rules() {
        let (p, num) = parse_query(
            &q(&[("freq", "150"), ("stop", "30"), ("steps", "64")]),
            &Limits::default(),
        )
        .unwrap();
        assert_eq!(p.freq, 0.15);
        assert_eq!(p.hinge, crate::params::HingeKind::Stop);
        assert!((p.stop - 30f64.to_radians()).abs() < 1e-15);
        assert_eq!(num.steps, crate::params::Steps::Fixed(64));
        for (pairs, field) in [
            (q(&[("kappa", "1.5")]), "kappa"),
            (q(&[("freq", "inf")]), "freq"),
            (q(&[("freq", "abc")]), "freq"),
            (q(&[("frq", "100")]), "frq"),
            (q(&[("hinge", "soft")]), "hinge"),
            (q(&[("steps", "4")]), "steps"),
            (q(&[("steps", "100000")]), "steps"),
            (q(&[("transient", "4000000000")]), "transient"),
            (q(&[("kt", "1"), ("kt", "2")]), "kt"),
            (q(&[("aero", "x")]), "aero"),
        ] {
            let e = parse_query(&pairs, &Limits::default()).unwrap_err();
            assert_eq!(e.field.as_deref(), Some(field), "{pairs:?}: {e}");
            assert_eq!(e.status, 400);
        }
    }

    #[test]
    fn trace_summary_is_the_reference_and_means_match() {
        // Opaque to the optimiser: with constant inputs LLVM may fold some
        // libm calls at compile time in one instantiation and not the other.
        let p = std::hint::black_box(Params::default());
        // At a fixed count: under auto the samples come from a run from rest
        // at the chosen count and the summary from the ladder's warm rungs.
        let num = std::hint::black_box(Numerics {
            steps: crate::params::Steps::Fixed(256),
            ..Numerics::default()
        });
        let (s, tr) = trace_f64(&p, &num);
        assert_eq!(s, simulate::<f64>(&p, &num).summary);
        assert_eq!(tr.t.len(), (num.steps.most() * num.average) as usize);
        // φ̄ from the trace's samples (periodic trapezoid weights, from the
        // samples' own times over the averaging window) equals the summary's.
        let window = num.average as f64 / p.freq;
        let m = tr.t.len();
        let mut acc = 0.0;
        for (i, phi) in tr.phi.iter().enumerate() {
            let next = if i + 1 < m {
                tr.t[i + 1]
            } else {
                tr.t[0] + window
            };
            let prev = if i > 0 {
                tr.t[i - 1]
            } else {
                tr.t[m - 1] - window
            };
            acc += 0.5 * (next - prev) * phi;
        }
        let mean = acc / window;
        assert!(
            (mean - s.phi_mean).abs() < 1e-12,
            "{mean} vs {}",
            s.phi_mean
        );
    }
}
