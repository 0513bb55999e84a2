//! Every physical parameter of one wing simulation (MODEL.md §1) and the
//! batch-wide numerical settings (MODEL.md §6): ONE table, [`PARAMS`] and
//! [`NUMERICS`], from which `Params` (its fields and `Default`), validation,
//! the `simulate` flags, the sweep-spec keys, the units stored beside
//! results and the `--help` text are all derived. Adding a parameter is one
//! row in [`physical_params!`]'s invocation below plus its use in the kernel.
//!
//! Units inside the crate are mg, mm, ms (MODEL.md §0): force mN, torque
//! µN·m, inertia mg·mm², stiffness µN·m/rad, frequency kHz. Angles are
//! radians. Degrees and Hz appear only at the user interface; each row's
//! [`Scale`] converts.
//!
//! Ranges are physical and generous (several decades around RoboBee-sized
//! wings) but finite: they exclude the values where the model's arithmetic
//! breaks (a zero torque makes L/D = 0/0, a 10³⁰⁸ Hz drive overflows, a
//! kilometre root offset overflows f32 moments) rather than values that are
//! merely unusual. A simulation inside the ranges that still blows up is
//! reported `diverged`, never `ok`.

use serde::{Deserialize, Serialize};
use std::fmt;

/// Air density ρ (mg/mm³): 1.2 kg/m³.
pub const RHO: f64 = 1.2e-3;

/// Which restoring torque the pitch hinge applies (MODEL.md §3).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HingeKind {
    /// τ_h = k₀ ψ.
    Linear,
    /// Two-slope soft stop at ψ₀, stiffness k₂ = r_k·k₀ above it, smoothed over w.
    Stop,
    /// ψ ≡ 0: the one-degree-of-freedom model with C_D = 3.4 throughout.
    Rigid,
}

impl HingeKind {
    pub const ALL: [HingeKind; 3] = [HingeKind::Linear, HingeKind::Stop, HingeKind::Rigid];

    pub fn name(self) -> &'static str {
        match self {
            HingeKind::Linear => "linear",
            HingeKind::Stop => "stop",
            HingeKind::Rigid => "rigid",
        }
    }

    pub fn parse(s: &str) -> Option<HingeKind> {
        HingeKind::ALL.into_iter().find(|h| h.name() == s)
    }
}

/// Which quasi-steady coefficient fits to use (MODEL.md §2).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum AeroModel {
    /// C_L = 1.8 sin 2α, C_D = 1.9 − 1.5 cos 2α (the paper's; the default).
    #[default]
    Paper,
    /// Dickinson et al. 1999 fits (α in degrees inside the sine). CPU backend only.
    Dickinson1999,
}

/// How a value in the user's unit becomes the crate's internal unit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scale {
    /// The same unit inside and out.
    One,
    /// Hz at the interface, kHz inside (MODEL.md §0).
    HzToKhz,
    /// Degrees at the interface, radians inside.
    DegToRad,
}

impl Scale {
    /// User unit → internal unit.
    pub fn to_internal(self, v: f64) -> f64 {
        match self {
            Scale::One => v,
            Scale::HzToKhz => v * 1e-3,
            Scale::DegToRad => v.to_radians(),
        }
    }

    /// Internal unit → user unit.
    pub fn to_user(self, v: f64) -> f64 {
        match self {
            Scale::One => v,
            Scale::HzToKhz => v * 1e3,
            Scale::DegToRad => v.to_degrees(),
        }
    }
}

/// An interval of allowed values, each end open or closed. NaN is never in
/// it; both ends are finite, so neither is ±∞.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Range {
    pub min: f64,
    pub min_open: bool,
    pub max: f64,
    pub max_open: bool,
}

impl Range {
    /// [min, max].
    pub const fn closed(min: f64, max: f64) -> Range {
        Range {
            min,
            min_open: false,
            max,
            max_open: false,
        }
    }

    /// (min, max).
    pub const fn open(min: f64, max: f64) -> Range {
        Range {
            min,
            min_open: true,
            max,
            max_open: true,
        }
    }

    /// (min, max].
    pub const fn left_open(min: f64, max: f64) -> Range {
        Range {
            min,
            min_open: true,
            max,
            max_open: false,
        }
    }

    pub fn contains(&self, v: f64) -> bool {
        let above = if self.min_open {
            v > self.min
        } else {
            v >= self.min
        };
        let below = if self.max_open {
            v < self.max
        } else {
            v <= self.max
        };
        above && below
    }

    /// The same interval with both ends converted by `scale` (user → internal).
    pub fn to_internal(&self, scale: Scale) -> Range {
        Range {
            min: scale.to_internal(self.min),
            max: scale.to_internal(self.max),
            ..*self
        }
    }
}

impl Range {
    /// `[0.01, 0.99]`, `(0°, 180°)`, `(0, 1] ` with `unit` after each end
    /// when it is `°` and after the interval otherwise.
    pub fn describe(&self, unit: &str) -> String {
        let (a, b) = (fmt_number(self.min), fmt_number(self.max));
        let (l, r) = (
            if self.min_open { '(' } else { '[' },
            if self.max_open { ')' } else { ']' },
        );
        match unit {
            "" => format!("{l}{a}, {b}{r}"),
            "°" => format!("{l}{a}°, {b}°{r}"),
            u => format!("{l}{a}, {b}{r} {u}"),
        }
    }
}

impl fmt::Display for Range {
    /// `[0.01, 0.99]`, `(0, 180)`, `(0, 1]`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.describe(""))
    }
}

/// A number for messages: plain for ordinary magnitudes and whole numbers
/// below 10¹⁶, `1e308` style beyond them, so a huge value stays short.
pub fn fmt_number(v: f64) -> String {
    let a = v.abs();
    let whole = v.fract() == 0.0 && a < 1e16;
    if a != 0.0 && a.is_finite() && !whole && !(1e-4..1e5).contains(&a) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// One physical parameter: everything the interface, the specs and the store
/// need to know about it. Values of `default` and `range` are in the user's
/// unit; [`ParamDef::get`]/[`ParamDef::set`] work in internal units.
#[derive(Clone, Copy, Debug)]
pub struct ParamDef {
    /// The `Params` field, the sweep-spec key and (with `-` for `_`) the
    /// `simulate` flag.
    pub name: &'static str,
    /// The symbol in MODEL.md and the paper (`f`, `κ`, `k₀`, …).
    pub symbol: &'static str,
    /// The user unit in UDUNITS spelling, as stored in `units` attributes
    /// (`Hz`, `degree`, `uN m rad-1`, `1` for dimensionless).
    pub unit: &'static str,
    /// The user unit for people (`Hz`, `°`, `µN·m/rad`; empty for dimensionless).
    pub unit_text: &'static str,
    /// The flag's value placeholder in `--help` (`HZ`, `DEG`, …).
    pub value_name: &'static str,
    /// User unit → internal unit.
    pub scale: Scale,
    /// The default, in the user unit (MODEL.md §1).
    pub default: f64,
    /// The allowed values, in the user unit.
    pub range: Range,
    /// One line for `--help` and the docs.
    pub doc: &'static str,
    /// Why the range ends where it does.
    pub why: &'static str,
    /// True when a rigid twin (MODEL.md §7: ψ ≡ 0, 1-DOF) depends on it.
    pub rigid: bool,
    /// The value in internal units.
    pub get: fn(&Params) -> f64,
    /// Store a value given in internal units.
    pub set: fn(&mut Params, f64),
}

impl ParamDef {
    /// Check a value given in the user unit against the range; the error
    /// echoes it as written.
    pub fn check(&self, user: f64) -> Result<(), ParamError> {
        if self.range.contains(user) {
            Ok(())
        } else {
            Err(self.error(user))
        }
    }

    /// The error for `user` (in the user unit) outside the range; the value
    /// is shown with its unit ("200°", "-20 Hz").
    pub fn error(&self, user: f64) -> ParamError {
        ParamError {
            field: self.name,
            value: match self.unit_text {
                "" => fmt_number(user),
                "°" => format!("{}°", fmt_number(user)),
                u => format!("{} {u}", fmt_number(user)),
            },
            allowed: self.allowed(),
        }
    }

    /// The allowed range in words: "in [0.1, 10000] Hz".
    pub fn allowed(&self) -> String {
        format!("in {}", self.range.describe(self.unit_text))
    }

    /// Store a value given in the user unit.
    pub fn set_user(&self, p: &mut Params, user: f64) {
        (self.set)(p, self.scale.to_internal(user))
    }

    /// The value in the user unit.
    pub fn get_user(&self, p: &Params) -> f64 {
        self.scale.to_user((self.get)(p))
    }

    /// The `--help` line: doc, symbol, range with unit, default.
    pub fn help(&self) -> String {
        format!(
            "{} ({}): {} [default: {}]",
            self.doc,
            self.symbol,
            self.range.describe(self.unit_text),
            fmt_number(self.default)
        )
    }
}

/// The table row for parameter `name` (spec key / field name).
pub fn param_def(name: &str) -> Option<&'static ParamDef> {
    PARAMS.iter().find(|d| d.name == name)
}

/// Declares [`Params`], its `Default` and [`PARAMS`] from one list.
macro_rules! physical_params {
    ($(
        $field:ident {
            symbol: $symbol:literal,
            unit: $unit:literal,
            text: $text:literal,
            value_name: $value_name:literal,
            scale: $scale:ident,
            default: $default:expr,
            range: $range:expr,
            rigid: $rigid:literal,
            doc: $doc:literal,
            why: $why:literal $(,)?
        }
    ),* $(,)?) => {
        /// The physical parameters of one wing simulation (MODEL.md §1).
        ///
        /// Internal units (mg, mm, ms, radians, kHz). Construct with
        /// `Params::default()` and set fields; call [`Params::validate`]
        /// before integrating. Every `f64` field is a row of [`PARAMS`]
        /// (its unit, default, range and doc live there).
        #[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
        pub struct Params {
            $(
                #[doc = concat!($doc, " (", $symbol, "); see [`PARAMS`].")]
                pub $field: f64,
            )*
            /// Hinge law. Default linear.
            pub hinge: HingeKind,
            /// Coefficient fits. Default the paper's.
            pub aero: AeroModel,
        }

        /// Every physical parameter, in the order `--help` lists them.
        pub const PARAMS: &[ParamDef] = &[$(
            ParamDef {
                name: stringify!($field),
                symbol: $symbol,
                unit: $unit,
                unit_text: $text,
                value_name: $value_name,
                scale: Scale::$scale,
                default: $default,
                range: $range,
                doc: $doc,
                why: $why,
                rigid: $rigid,
                get: |p| p.$field,
                set: |p, v| p.$field = v,
            },
        )*];

        impl Default for Params {
            fn default() -> Self {
                Params {
                    $($field: Scale::$scale.to_internal($default),)*
                    hinge: HingeKind::Linear,
                    aero: AeroModel::Paper,
                }
            }
        }
    };
}

physical_params! {
    freq {
        symbol: "f", unit: "Hz", text: "Hz", value_name: "HZ", scale: HzToKhz,
        default: 120.0, range: Range::closed(0.1, 1.0e4), rigid: true,
        doc: "Drive frequency",
        why: "insects and robots flap at 1–1000 Hz; beyond the range the step \
              sizes and rates leave f32's comfortable range",
    },
    kappa {
        symbol: "κ", unit: "1", text: "", value_name: "K", scale: One,
        default: 0.5, range: Range::closed(0.01, 0.99), rigid: true,
        doc: "Split-cycle parameter: the first half-stroke lasts κ·T",
        why: "outside it one half-stroke gets fewer than 3 of 256 steps",
    },
    mmax {
        symbol: "M_max", unit: "uN m", text: "µN·m", value_name: "UNM", scale: One,
        default: 18.0, range: Range::closed(1.0e-3, 1.0e4), rigid: true,
        doc: "Actuator torque amplitude",
        why: "a zero torque leaves the wing at rest and L/D = 0/0",
    },
    kt {
        symbol: "k_t", unit: "uN m rad-1", text: "µN·m/rad", value_name: "UNM_PER_RAD",
        scale: One, default: 36.0, range: Range::closed(1.0e-3, 1.0e5), rigid: true,
        doc: "Actuator-transmission stiffness",
        why: "without a spring the stroke drifts without bound",
    },
    k0 {
        symbol: "k₀", unit: "uN m rad-1", text: "µN·m/rad", value_name: "UNM_PER_RAD",
        scale: One, default: 1.5, range: Range::closed(1.0e-3, 1.0e4), rigid: false,
        doc: "Base hinge stiffness",
        why: "the hinge must restore; the rigid hinge ignores it",
    },
    stop {
        symbol: "ψ₀", unit: "degree", text: "°", value_name: "DEG", scale: DegToRad,
        default: 40.0, range: Range::open(0.0, 180.0), rigid: false,
        doc: "Stop angle of the two-slope hinge, implies --hinge stop",
        why: "a pitch angle",
    },
    stop_ratio {
        symbol: "r_k", unit: "1", text: "", value_name: "R", scale: One,
        default: 20.0, range: Range::closed(1.0, 1.0e4), rigid: false,
        doc: "Stiffness ratio above the stop, k₂/k₀",
        why: "a stop stiffens; 10⁴·k₀ is already a wall",
    },
    stop_width {
        symbol: "w", unit: "degree", text: "°", value_name: "DEG", scale: DegToRad,
        default: 1.0, range: Range::closed(1.0e-3, 90.0), rigid: false,
        doc: "Smoothing width of the stop",
        why: "narrower widths overflow the softplus argument in f32",
    },
    inertia_stroke {
        symbol: "I_s", unit: "mg mm2", text: "mg·mm²", value_name: "MG_MM2", scale: One,
        default: 13.73, range: Range::closed(1.0e-3, 1.0e5), rigid: true,
        doc: "Wing inertia about the stroke axis",
        why: "a massless wing has no dynamics; with I_c, I_c² < I_s·I_p",
    },
    inertia_pitch {
        symbol: "I_p", unit: "mg mm2", text: "mg·mm²", value_name: "MG_MM2", scale: One,
        default: 0.889, range: Range::closed(1.0e-4, 1.0e4), rigid: false,
        doc: "Wing inertia about the pitch (hinge) axis",
        why: "a massless wing has no dynamics; with I_c, I_c² < I_s·I_p",
    },
    inertia_cross {
        symbol: "I_c", unit: "mg mm2", text: "mg·mm²", value_name: "MG_MM2", scale: One,
        default: 0.069, range: Range::closed(-1.0e3, 1.0e3), rigid: false,
        doc: "Product of inertia, with I_c² < I_s·I_p",
        why: "the mass matrix must stay positive definite",
    },
    span {
        symbol: "R", unit: "mm", text: "mm", value_name: "MM", scale: One,
        default: 15.0, range: Range::closed(0.1, 1.0e3), rigid: true,
        doc: "Wing length",
        why: "from a fruit fly to a large bird; R⁴ stays finite in f32",
    },
    area {
        symbol: "A_w", unit: "mm2", text: "mm²", value_name: "MM2", scale: One,
        default: 54.0, range: Range::closed(1.0e-2, 1.0e5), rigid: true,
        doc: "Wing area (chord c = A_w/R)",
        why: "c⁴ in the damping integral stays finite in f32",
    },
    root_offset {
        symbol: "d", unit: "mm", text: "mm", value_name: "MM", scale: One,
        default: 0.0, range: Range::closed(-1.0e3, 1.0e3), rigid: true,
        doc: "Lateral offset of the wing root from the body axis",
        why: "a body a metre wide; beyond it yaw moments overflow f32",
    },
    crd {
        symbol: "C_rd", unit: "1", text: "", value_name: "C", scale: One,
        default: 2.0, range: Range::closed(0.0, 1.0e3), rigid: false,
        doc: "Rotational damping coefficient",
        why: "damping dissipates; 0 is allowed (MODEL.md §1) but rarely periodic",
    },
}

/// One batch-wide numerical setting (MODEL.md §6), all dimensionless
/// (unit `1`). Integers (`integer`) are refused unless whole.
#[derive(Clone, Copy, Debug)]
pub struct NumericDef {
    /// The `Numerics` field, spec key and flag (with `-` for `_`).
    pub name: &'static str,
    pub symbol: &'static str,
    pub value_name: &'static str,
    /// True for counts: the value must be a whole number.
    pub integer: bool,
    pub default: f64,
    pub range: Range,
    pub doc: &'static str,
    pub get: fn(&Numerics) -> f64,
    /// Store a value that [`NumericDef::check`] accepted.
    pub set: fn(&mut Numerics, f64),
}

impl NumericDef {
    /// Check a value against the range (and wholeness for counts).
    pub fn check(&self, v: f64) -> Result<(), ParamError> {
        if self.range.contains(v) && (!self.integer || v.fract() == 0.0) {
            Ok(())
        } else {
            Err(ParamError {
                field: self.name,
                value: fmt_number(v),
                allowed: self.allowed(),
            })
        }
    }

    /// "an integer in [8, 1000000]".
    pub fn allowed(&self) -> String {
        if self.integer {
            format!("an integer in {}", self.range.describe(""))
        } else {
            format!("in {}", self.range.describe(""))
        }
    }

    /// The `--help` line.
    pub fn help(&self) -> String {
        format!(
            "{} ({}): {} [default: {}]",
            self.doc,
            self.symbol,
            self.allowed(),
            fmt_number(self.default)
        )
    }
}

/// The most RK4 steps one simulation may take, (n_tr + n_avg)·N: the GPU
/// kernel counts steps in 32 bits, and 10⁹ steps are already about ten
/// seconds per simulation.
pub const MAX_STEPS_PER_SIMULATION: u64 = 1_000_000_000;

/// Declares [`Numerics`], its `Default` and [`NUMERICS`] from one list.
macro_rules! numerics_table {
    ($(
        $field:ident : $ty:ident {
            symbol: $symbol:literal,
            value_name: $value_name:literal,
            integer: $integer:literal,
            default: $default:expr,
            range: $range:expr,
            doc: $doc:literal $(,)?
        }
    ),* $(,)?) => {
        /// Batch-wide numerical settings (MODEL.md §6). Every simulation
        /// integrated together in lockstep shares these. Rows of [`NUMERICS`].
        #[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
        pub struct Numerics {
            $(
                #[doc = concat!($doc, " (", $symbol, "); see [`NUMERICS`].")]
                pub $field: $ty,
            )*
        }

        /// Every numerical setting.
        pub const NUMERICS: &[NumericDef] = &[$(
            NumericDef {
                name: stringify!($field),
                symbol: $symbol,
                value_name: $value_name,
                integer: $integer,
                default: $default,
                range: $range,
                doc: $doc,
                get: |n| n.$field as f64,
                set: |n, v| n.$field = v as $ty,
            },
        )*];

        impl Default for Numerics {
            fn default() -> Self {
                Numerics { $($field: $default as $ty,)* }
            }
        }
    };
}

numerics_table! {
    steps: u32 {
        symbol: "N", value_name: "N", integer: true, default: 256.0,
        range: Range::closed(8.0, 1.0e6),
        doc: "RK4 steps per drive cycle",
    },
    transient: u32 {
        symbol: "n_tr", value_name: "N", integer: true, default: 12.0,
        range: Range::closed(0.0, 1.0e6),
        doc: "Transient cycles discarded before averaging",
    },
    average: u32 {
        symbol: "n_avg", value_name: "N", integer: true, default: 4.0,
        range: Range::closed(1.0, 1.0e6),
        doc: "Cycles averaged",
    },
    periodic_tol: f64 {
        symbol: "ε_p", value_name: "TOL", integer: false, default: 1e-3,
        range: Range::left_open(0.0, 1.0e30),
        doc: "Periodicity threshold above which a run is not_periodic (≥ 1: accept every finite run; ≤ 1e30 stays finite in f32)",
    },
}

/// The table row for numerical setting `name`.
pub fn numeric_def(name: &str) -> Option<&'static NumericDef> {
    NUMERICS.iter().find(|d| d.name == name)
}

impl Numerics {
    /// Total cycles integrated, n_tr + n_avg (saturating; validated settings
    /// are far below `u32::MAX`).
    pub fn cycles(&self) -> u32 {
        self.transient.saturating_add(self.average)
    }

    /// RK4 steps per simulation, (n_tr + n_avg)·N (cannot overflow u64).
    pub fn total_steps(&self) -> u64 {
        (self.transient as u64 + self.average as u64) * self.steps as u64
    }

    /// Every row's range, then (n_tr + n_avg)·N ≤ [`MAX_STEPS_PER_SIMULATION`].
    pub fn validate(&self) -> Result<(), ParamError> {
        for d in NUMERICS {
            d.check((d.get)(self))?;
        }
        let total = self.total_steps();
        if total > MAX_STEPS_PER_SIMULATION {
            return Err(ParamError {
                field: "steps",
                value: self.steps.to_string(),
                allowed: format!(
                    "such that (transient + average)·steps ≤ {} RK4 steps per simulation \
                     (here ({} + {})·{} = {})",
                    fmt_number(MAX_STEPS_PER_SIMULATION as f64),
                    self.transient,
                    self.average,
                    self.steps,
                    fmt_number(total as f64)
                ),
            });
        }
        Ok(())
    }
}

/// A parameter outside its allowed range. The value is in the user's unit
/// (Hz, degrees) as the command line and specs spell it.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("invalid {field} = {value}: must be {allowed}")]
pub struct ParamError {
    /// The parameter's name, as sweep specs spell it (flags use `-` for `_`).
    pub field: &'static str,
    /// The offending value, in the user-facing unit.
    pub value: String,
    /// The allowed range, in words with its unit.
    pub allowed: String,
}

impl ParamError {
    pub fn new(field: &'static str, value: f64, allowed: impl Into<String>) -> Self {
        ParamError {
            field,
            value: fmt_number(value),
            allowed: allowed.into(),
        }
    }
}

/// The one rule that couples parameters: the mass matrix stays positive
/// definite for every ψ iff I_c² < I_s·I_p (MODEL.md §5). Monotone in each
/// argument, so a grid satisfies it everywhere iff it holds at the largest
/// |I_c| and the smallest I_s and I_p.
pub fn check_mass_matrix(
    inertia_cross: f64,
    inertia_stroke: f64,
    inertia_pitch: f64,
) -> Result<(), ParamError> {
    if inertia_cross * inertia_cross < inertia_stroke * inertia_pitch {
        Ok(())
    } else {
        Err(ParamError {
            field: "inertia_cross",
            value: format!(
                "{inertia_cross} (with inertia_stroke = {inertia_stroke}, inertia_pitch = {inertia_pitch})"
            ),
            allowed: "such that I_c² < I_s·I_p (mg·mm²), so the mass matrix stays positive definite"
                .to_string(),
        })
    }
}

impl Params {
    /// Check every field against its row's range, then the cross-field rule
    /// ([`check_mass_matrix`]). The first failure is returned, naming the
    /// field (the spec spelling), the value in the user unit and the range.
    pub fn validate(&self) -> Result<(), ParamError> {
        for d in PARAMS {
            let v = (d.get)(self);
            if !d.range.to_internal(d.scale).contains(v) {
                return Err(d.error(d.scale.to_user(v)));
            }
        }
        check_mass_matrix(self.inertia_cross, self.inertia_stroke, self.inertia_pitch)
    }

    /// Drive period T = 1/f (ms).
    pub fn period(&self) -> f64 {
        1.0 / self.freq
    }

    /// The same wing with a rigid hinge (for authority ratios, MODEL.md §7).
    pub fn rigid_twin(&self) -> Params {
        Params {
            hinge: HingeKind::Rigid,
            ..*self
        }
    }
}

impl Params {
    /// Which optional terms of the kernel this simulation needs: bit 0 the
    /// stop hinge's softplus pair, bit 1 the root offset's cos φ. A vector of
    /// CPU lanes or a GPU subgroup pays for a term when any member needs it.
    pub fn kernel_class(&self) -> u8 {
        (self.hinge == HingeKind::Stop) as u8 | ((self.root_offset != 0.0) as u8) << 1
    }
}

/// Indices of `params` grouped by [`Params::kernel_class`], stable within a
/// class: the order in which backends pack simulations side by side.
pub fn kernel_class_order(params: &[Params]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..params.len()).collect();
    order.sort_by_key(|&i| params[i].kernel_class());
    order
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_match_model_md() {
        let p = Params::default();
        p.validate().unwrap();
        Numerics::default().validate().unwrap();
        assert_eq!(p.freq, 0.12);
        assert_eq!(p.mmax, 18.0);
        assert_eq!(p.kt, 36.0);
        assert_eq!(p.inertia_stroke, 13.73);
        assert_eq!(p.inertia_pitch, 0.889);
        assert!((p.area / p.span - 3.6).abs() < 1e-12);
    }
}
