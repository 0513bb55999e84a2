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

crate::named::named_enum! {
    /// Which restoring torque the pitch hinge applies (MODEL.md §3).
    #[derive(Clone, Copy, Debug, PartialEq, Eq)]
    pub enum HingeKind: "hinge kind" {
        /// τ_h = k₀ ψ.
        Linear = "linear",
        /// Two-slope soft stop at ψ₀, stiffness k₂ = r_k·k₀ above it, smoothed over w.
        Stop = "stop",
        /// ψ ≡ 0: the one-degree-of-freedom model with C_D = 3.4 throughout.
        Rigid = "rigid",
    }
}

impl HingeKind {
    /// The hinge of a wing whose hinge is not named (flags, specs, the
    /// explorer): a stop angle given implies a stop hinge, else linear.
    /// The one place of that rule.
    pub fn unnamed(stop_given: bool) -> HingeKind {
        if stop_given {
            HingeKind::Stop
        } else {
            HingeKind::Linear
        }
    }
}

crate::named::named_enum! {
    /// Which quasi-steady coefficient fits to use (MODEL.md §2).
    #[derive(Clone, Copy, Debug, PartialEq, Eq)]
    pub enum AeroModel: "coefficient fit" {
        /// C_L = 1.8 sin 2α, C_D = 1.9 − 1.5 cos 2α (the paper's; the default).
        Paper = "paper",
        /// Dickinson et al. 1999 fits (α in degrees inside the sine).
        Dickinson1999 = "dickinson1999",
    }
}

crate::named::named_enum! {
    /// Where the quasi-steady normal force acts along the chord
    /// (docs/model-options.md §2).
    #[derive(Clone, Copy, Debug, PartialEq, Eq)]
    pub enum CopModel: "centre of pressure" {
        /// x_cp = c/4 behind the hinge (the paper's; the default).
        Fixed = "fixed",
        /// Whitney & Wood's x_cp/c = 0.82|α|/π + 0.05.
        Moving = "moving",
    }
}

#[allow(clippy::derivable_impls)]
impl Default for CopModel {
    fn default() -> CopModel {
        CopModel::Fixed
    }
}

/// The model options' spec keys (docs/model-options.md): categorical, like
/// `hinge`, each a scalar or a list of values.
pub const OPTION_KEYS: &[&str] = &["aero", "cop", "added_mass"];

/// One value of a model option (docs/model-options.md): what a spec key of
/// [`OPTION_KEYS`] or an option axis holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ModelOption {
    Aero(AeroModel),
    Cop(CopModel),
    /// Thin-plate added mass on (true) or off.
    AddedMass(bool),
}

impl ModelOption {
    /// The value of option `key` written as `text` (`"dickinson1999"`,
    /// `"moving"`, `"true"`); `Err` with the allowed values.
    pub fn parse(key: &str, text: &str) -> Result<ModelOption, String> {
        let bad = |names: String| format!("{text:?} is not one of {names}");
        match key {
            "aero" => text
                .parse()
                .map(ModelOption::Aero)
                .map_err(|_| bad(AeroModel::quoted_names())),
            "cop" => text
                .parse()
                .map(ModelOption::Cop)
                .map_err(|_| bad(CopModel::quoted_names())),
            "added_mass" => match text {
                "false" => Ok(ModelOption::AddedMass(false)),
                "true" => Ok(ModelOption::AddedMass(true)),
                _ => Err(bad("false, true".into())),
            },
            _ => Err(format!(
                "{key} is not a model option ({})",
                OPTION_KEYS.join(", ")
            )),
        }
    }

    /// The value's name, as a spec or a flag spells it.
    pub fn name(self) -> &'static str {
        match self {
            ModelOption::Aero(a) => a.name(),
            ModelOption::Cop(c) => c.name(),
            ModelOption::AddedMass(false) => "false",
            ModelOption::AddedMass(true) => "true",
        }
    }

    /// Set this option in `p`.
    pub fn apply(self, p: &mut Params) {
        match self {
            ModelOption::Aero(a) => p.aero = a,
            ModelOption::Cop(c) => p.cop = c,
            ModelOption::AddedMass(b) => p.added_mass = b,
        }
    }

    /// True when the rigid wing (ψ ≡ 0) does not depend on this option:
    /// the centre of pressure only moves the pitch moment; the coefficient
    /// fit (C_D at ψ = 0) and the added stroke inertia change a rigid wing.
    pub fn hinge_only(key: &str) -> bool {
        key == "cop"
    }
}

// `named_enum!` variants carry doc comments only, so no `#[default]` there.
#[allow(clippy::derivable_impls)]
impl Default for AeroModel {
    fn default() -> AeroModel {
        AeroModel::Paper
    }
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

/// A number with at most `digits` significant digits for messages and
/// figure notes: `1.7e-5`, `0.1235`, `120` (never `120.00000000000001`).
pub fn fmt_sig(v: f64, digits: usize) -> String {
    if v == 0.0 {
        return "0".to_string();
    }
    if !v.is_finite() {
        return format!("{v}");
    }
    let digits = digits.max(1);
    let e = v.abs().log10().floor() as i32;
    let trim = |s: String| -> String {
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    };
    if (-4..5).contains(&e) {
        let decimals = (digits as i32 - 1 - e).max(0) as usize;
        trim(format!("{v:.decimals$}"))
    } else {
        let s = format!("{:.*e}", digits - 1, v);
        let (m, x) = s.split_once('e').expect("exponent form");
        format!("{}e{x}", trim(m.to_string()))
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
            value: self.show(user),
            allowed: self.allowed(),
        }
    }

    /// The user unit for people (`Hz`, `°`, `µN·m/rad`; empty for
    /// dimensionless), derived from [`ParamDef::unit`] by [`crate::units::pretty`].
    pub fn unit_text(&self) -> String {
        crate::units::pretty(self.unit)
    }

    /// `user` (in the user unit) with its unit: "200°", "-20 Hz".
    pub fn show(&self, user: f64) -> String {
        format!("{}{}", fmt_number(user), crate::units::suffix(self.unit))
    }

    /// The allowed range in words: "in [0.1, 10000] Hz".
    pub fn allowed(&self) -> String {
        format!("in {}", self.range.describe(&self.unit_text()))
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
            self.range.describe(&self.unit_text()),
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
            /// Centre of pressure. Default fixed at c/4.
            #[serde(default)]
            pub cop: CopModel,
            /// Thin-plate added mass (docs/model-options.md §3). Default off.
            #[serde(default)]
            pub added_mass: bool,
        }

        /// Every physical parameter, in the order `--help` lists them.
        pub const PARAMS: &[ParamDef] = &[$(
            ParamDef {
                name: stringify!($field),
                symbol: $symbol,
                unit: $unit,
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
                    cop: CopModel::Fixed,
                    added_mass: false,
                }
            }
        }
    };
}

physical_params! {
    freq {
        symbol: "f", unit: "Hz", value_name: "HZ", scale: HzToKhz,
        default: 120.0, range: Range::closed(0.1, 1.0e4), rigid: true,
        doc: "Drive frequency",
        why: "insects and robots flap at 1–1000 Hz; far below, 256 steps per \
              cycle are too coarse (runs come out diverged), far above, stroke \
              amplitudes vanish in f32",
    },
    kappa {
        symbol: "κ", unit: "1", value_name: "K", scale: One,
        default: 0.5, range: Range::closed(0.01, 0.99), rigid: true,
        doc: "Split-cycle parameter: the first half-stroke lasts κ·T",
        why: "outside it one half-stroke gets fewer than 3 of 256 steps",
    },
    mmax {
        symbol: "M_max", unit: "uN m", value_name: "UNM", scale: One,
        default: 18.0, range: Range::closed(1.0e-3, 1.0e4), rigid: true,
        doc: "Actuator torque amplitude",
        why: "a zero torque leaves the wing at rest and L/D = 0/0",
    },
    kt {
        symbol: "k_t", unit: "uN m rad-1", value_name: "UNM_PER_RAD",
        scale: One, default: 36.0, range: Range::closed(1.0e-3, 1.0e5), rigid: true,
        doc: "Actuator-transmission stiffness",
        why: "without a spring the stroke drifts without bound",
    },
    k0 {
        symbol: "k₀", unit: "uN m rad-1", value_name: "UNM_PER_RAD",
        scale: One, default: 1.5, range: Range::closed(1.0e-3, 1.0e4), rigid: false,
        doc: "Base hinge stiffness",
        why: "the hinge must restore; the rigid hinge ignores it",
    },
    stop {
        symbol: "ψ₀", unit: "degree", value_name: "DEG", scale: DegToRad,
        default: 40.0, range: Range::open(0.0, 180.0), rigid: false,
        doc: "Stop angle of the two-slope hinge, implies --hinge stop",
        why: "a stop at or beyond 180° never engages",
    },
    stop_ratio {
        symbol: "r_k", unit: "1", value_name: "R", scale: One,
        default: 20.0, range: Range::closed(1.0, 1.0e4), rigid: false,
        doc: "Stiffness ratio above the stop, k₂/k₀",
        why: "a stop stiffens; 10⁴·k₀ is already a wall",
    },
    stop_width {
        symbol: "w", unit: "degree", value_name: "DEG", scale: DegToRad,
        default: 1.0, range: Range::closed(1.0e-3, 90.0), rigid: false,
        doc: "Smoothing width of the stop",
        why: "narrower widths overflow the softplus argument in f32",
    },
    inertia_stroke {
        symbol: "I_s", unit: "mg mm2", value_name: "MG_MM2", scale: One,
        default: 13.73, range: Range::closed(1.0e-3, 1.0e5), rigid: true,
        doc: "Wing inertia about the stroke axis",
        why: "a massless wing has no dynamics; with I_c, I_c² < I_s·I_p",
    },
    inertia_pitch {
        symbol: "I_p", unit: "mg mm2", value_name: "MG_MM2", scale: One,
        default: 0.889, range: Range::closed(1.0e-4, 1.0e4), rigid: false,
        doc: "Wing inertia about the pitch (hinge) axis",
        why: "a massless wing has no dynamics; with I_c, I_c² < I_s·I_p",
    },
    inertia_cross {
        symbol: "I_c", unit: "mg mm2", value_name: "MG_MM2", scale: One,
        default: 0.069, range: Range::closed(-1.0e3, 1.0e3), rigid: false,
        doc: "Product of inertia, with I_c² < I_s·I_p",
        why: "the mass matrix must stay positive definite",
    },
    span {
        symbol: "R", unit: "mm", value_name: "MM", scale: One,
        default: 15.0, range: Range::closed(0.1, 1.0e3), rigid: true,
        doc: "Wing length",
        why: "from a fruit fly to a large bird; R⁴ stays finite in f32",
    },
    area {
        symbol: "A_w", unit: "mm2", value_name: "MM2", scale: One,
        default: 54.0, range: Range::closed(1.0e-2, 1.0e5), rigid: true,
        doc: "Wing area (chord c = A_w/R)",
        why: "c⁴ in the damping integral stays finite in f32",
    },
    root_offset {
        symbol: "d", unit: "mm", value_name: "MM", scale: One,
        default: 0.0, range: Range::closed(-1.0e3, 1.0e3), rigid: true,
        doc: "Lateral offset of the wing root from the body axis",
        why: "a body a metre wide; beyond it yaw moments overflow f32",
    },
    crd {
        symbol: "C_rd", unit: "1", value_name: "C", scale: One,
        default: 2.0, range: Range::closed(0.0, 1.0e3), rigid: false,
        doc: "Rotational damping coefficient",
        why: "damping dissipates; 0 is allowed (MODEL.md §1) but rarely periodic",
    },
}

/// How the transient ends (MODEL.md §6, extended): after a fixed number
/// of cycles, or per simulation once its cycle map has settled
/// ([`crate::reference::settle`]). Specs and flags spell it `"auto"` or a
/// whole number of cycles.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Transient {
    /// Each simulation runs until its cycle-start state has settled (to
    /// `settle_tol`, with period detection), at most `max_transient` cycles.
    #[default]
    Auto,
    /// Exactly this many transient cycles for every simulation (MODEL.md §6).
    Fixed(u32),
}

impl Transient {
    /// The fixed count, or `None` for auto.
    pub fn fixed(self) -> Option<u32> {
        match self {
            Transient::Auto => None,
            Transient::Fixed(n) => Some(n),
        }
    }
}

impl fmt::Display for Transient {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Transient::Auto => f.write_str("auto"),
            Transient::Fixed(n) => write!(f, "{n}"),
        }
    }
}

impl std::str::FromStr for Transient {
    type Err = ParamError;
    /// "auto" or a whole number of cycles in the table's range.
    fn from_str(s: &str) -> Result<Transient, ParamError> {
        let d = numeric_def("transient").expect("transient is a row");
        match d.parse(s)? {
            None => Ok(Transient::Auto),
            Some(v) => Ok(Transient::Fixed(v as u32)),
        }
    }
}

impl Serialize for Transient {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Transient::Auto => s.serialize_str("auto"),
            Transient::Fixed(n) => s.serialize_u32(*n),
        }
    }
}

impl<'de> Deserialize<'de> for Transient {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Transient, D::Error> {
        let v = auto_or_count(d, "transient", "cycles")?;
        Ok(v.map_or(Transient::Auto, Transient::Fixed))
    }
}

/// `"auto"` (`None`) or a whole number (`Some`): how specs spell the rows
/// `key` that take either (`transient`, `steps`); `what` names the count.
fn auto_or_count<'de, D: serde::Deserializer<'de>>(
    d: D,
    key: &str,
    what: &str,
) -> Result<Option<u32>, D::Error> {
    #[derive(Deserialize)]
    #[serde(untagged)]
    enum Raw {
        N(u32),
        S(String),
    }
    match Raw::deserialize(d)? {
        Raw::N(n) => Ok(Some(n)),
        Raw::S(s) if s == "auto" => Ok(None),
        Raw::S(s) => Err(serde::de::Error::custom(format!(
            "{key} = {s:?}: expected \"auto\" or a whole number of {what}"
        ))),
    }
}

/// A value a [`NumericDef`] row stores: a number in the table's terms, or
/// "auto" (`None`) where the row allows it.
pub trait NumericValue: Copy {
    fn to_table(self) -> Option<f64>;
    fn from_table(v: Option<f64>) -> Self;
}

/// Plain numbers: no auto (the range check runs before `from_table`).
macro_rules! plain_numeric {
    ($($t:ty),*) => {$(
        impl NumericValue for $t {
            fn to_table(self) -> Option<f64> {
                Some(self as f64)
            }
            fn from_table(v: Option<f64>) -> Self {
                v.expect("checked: this row has no auto") as $t
            }
        }
    )*};
}

plain_numeric!(u32, f64);

impl NumericValue for Transient {
    fn to_table(self) -> Option<f64> {
        self.fixed().map(f64::from)
    }
    fn from_table(v: Option<f64>) -> Self {
        v.map_or(Transient::Auto, |v| Transient::Fixed(v as u32))
    }
}

/// RK4 steps per drive cycle: a fixed count for every simulation (MODEL.md
/// §6: 256 by default), or `"auto"`: each simulation climbs
/// [`crate::steps::LADDER`] until its integration-error estimate meets
/// `step_tol` ([`crate::steps`]). Specs and flags spell it `"auto"` or a
/// whole number.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Steps {
    Auto,
    Fixed(u32),
}

impl Steps {
    /// The fixed count, or `None` for auto.
    pub fn fixed(self) -> Option<u32> {
        match self {
            Steps::Auto => None,
            Steps::Fixed(n) => Some(n),
        }
    }

    /// The most steps per cycle a simulation takes: the fixed count, or the
    /// ladder's top with auto (what limits on work and output are sized by).
    pub fn most(self) -> u32 {
        self.fixed().unwrap_or(crate::steps::LADDER_TOP)
    }
}

impl fmt::Display for Steps {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Steps::Auto => f.write_str("auto"),
            Steps::Fixed(n) => write!(f, "{n}"),
        }
    }
}

impl Serialize for Steps {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Steps::Auto => s.serialize_str("auto"),
            Steps::Fixed(n) => s.serialize_u32(*n),
        }
    }
}

impl<'de> Deserialize<'de> for Steps {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Steps, D::Error> {
        let v = auto_or_count(d, "steps", "steps per cycle")?;
        Ok(v.map_or(Steps::Auto, Steps::Fixed))
    }
}

impl NumericValue for Steps {
    fn to_table(self) -> Option<f64> {
        self.fixed().map(f64::from)
    }
    fn from_table(v: Option<f64>) -> Self {
        v.map_or(Steps::Auto, |v| Steps::Fixed(v as u32))
    }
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
    /// True when the row also takes the word "auto".
    pub auto: bool,
    /// The default (`None`: auto).
    pub default: Option<f64>,
    pub range: Range,
    pub doc: &'static str,
    /// Why the range ends where it does.
    pub why: &'static str,
    /// The value (`None`: auto).
    pub get: fn(&Numerics) -> Option<f64>,
    /// Store a value that [`NumericDef::check`] accepted (`None`: auto).
    pub set: fn(&mut Numerics, Option<f64>),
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

    /// Check a stored value (auto is fine where the row allows it).
    pub fn check_value(&self, v: Option<f64>) -> Result<(), ParamError> {
        match v {
            Some(v) => self.check(v),
            None if self.auto => Ok(()),
            None => Err(ParamError {
                field: self.name,
                value: "auto".into(),
                allowed: self.allowed(),
            }),
        }
    }

    /// A command-line word: "auto" (where allowed) or a number in range.
    pub fn parse(&self, s: &str) -> Result<Option<f64>, ParamError> {
        let t = s.trim();
        if self.auto && t == "auto" {
            return Ok(None);
        }
        let v: f64 = t.parse().map_err(|_| ParamError {
            field: self.name,
            value: s.chars().take(40).collect(),
            allowed: self.allowed(),
        })?;
        self.check(v)?;
        Ok(Some(v))
    }

    /// "an integer in [8, 1000000]", "\"auto\" or an integer in [0, 1000000]".
    pub fn allowed(&self) -> String {
        let num = if self.integer {
            format!("an integer in {}", self.range.describe(""))
        } else {
            format!("in {}", self.range.describe(""))
        };
        if self.auto {
            format!("\"auto\" or {num}")
        } else {
            num
        }
    }

    /// The default as the table prints it.
    pub fn default_text(&self) -> String {
        self.default.map_or("auto".into(), fmt_number)
    }

    /// The `--help` line.
    pub fn help(&self) -> String {
        self.help_with(self.default)
    }

    /// The `--help` line of a command whose default is `default` (`None`: auto).
    pub fn help_with(&self, default: Option<f64>) -> String {
        format!(
            "{} ({}): {} [default: {}]",
            self.doc,
            self.symbol,
            self.allowed(),
            default.map_or("auto".into(), fmt_number)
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
            auto: $auto:literal,
            default: $default:expr,
            range: $range:expr,
            doc: $doc:literal,
            why: $why:literal $(,)?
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
                auto: $auto,
                default: $default,
                range: $range,
                doc: $doc,
                why: $why,
                get: |n| NumericValue::to_table(n.$field),
                set: |n, v| n.$field = NumericValue::from_table(v),
            },
        )*];

        impl Default for Numerics {
            fn default() -> Self {
                Numerics { $($field: NumericValue::from_table($default),)* }
            }
        }
    };
}

numerics_table! {
    steps: Steps {
        symbol: "N", value_name: "auto|N", integer: true, auto: true, default: None,
        range: Range::closed(8.0, 1.0e6),
        doc: "RK4 steps per drive cycle: auto = each simulation climbs the ladder 32…2048 until its integration-error estimate meets step_tol, or a fixed count (MODEL.md §6: 256)",
        why: "fewer than 8 cannot resolve a split cycle; (transient + average)·steps ≤ 10⁹ per simulation",
    },
    transient: Transient {
        symbol: "n_tr", value_name: "auto|N", integer: true, auto: true, default: None,
        range: Range::closed(0.0, 1.0e6),
        doc: "Transient cycles before averaging: auto = until the cycle-start state has settled (to settle_tol, period 1–4 detected), else a fixed count",
        why: "(transient + average)·steps ≤ 10⁹ per simulation",
    },
    average: u32 {
        symbol: "n_avg", value_name: "N", integer: true, auto: false, default: Some(4.0),
        range: Range::closed(2.0, 1.0e6),
        doc: "Cycles averaged (a period of 2–4 cycles found by auto: rounded up to an even number of periods); the error bars compare the window's two halves",
        why: "two halves to compare for the error bars; (transient + average)·steps ≤ 10⁹ per simulation",
    },
    settle_tol: f64 {
        symbol: "ε_s", value_name: "TOL", integer: false, auto: false, default: Some(1e-4),
        range: Range::closed(1.0e-12, 1.0),
        doc: "Auto transient: largest estimated remaining error of the cycle-start state (φ, ψ in rad, rates in rad per 1/ω) at which it ends",
        why: "below 10⁻¹² not even f64 settles; 1 rad is no settling at all",
    },
    max_transient: u32 {
        symbol: "n_cap", value_name: "N", integer: true, auto: false, default: Some(400.0),
        range: Range::closed(1.0, 1.0e6),
        doc: "Auto transient: the most transient cycles before a simulation is called not_periodic",
        why: "(max_transient + average + 8)·steps ≤ 10⁹ per simulation",
    },
    step_tol: f64 {
        symbol: "ε_h", value_name: "TOL", integer: false, auto: false, default: Some(1e-5),
        range: Range::closed(1.0e-9, 1.0e-1),
        doc: "Auto steps: largest integration-error estimate of lift, drag_abs, lift_to_drag and yaw, relative to their scales (drag_abs, drag_abs·R, 1), at which a step count is taken",
        why: "below 10⁻⁹ even 1024 f64 steps rarely meet it (and f32 round-off is 10⁻⁷); above 10⁻¹ it is no check",
    },
    periodic_tol: f64 {
        symbol: "ε_p", value_name: "TOL", integer: false, auto: false, default: Some(1e-3),
        range: Range::left_open(0.0, 1.0e30),
        doc: "Periodicity threshold above which a run is not_periodic",
        why: "≥ 1 accepts every finite run; ≤ 10³⁰ stays finite in f32",
    },
}

/// The parameter table as Markdown (README.md's "Parameters" section is
/// this text; a test keeps them equal).
pub fn markdown_table() -> String {
    let mut s = String::from(
        "| flag / spec key | symbol | meaning | unit | default | range | rigid twin | why the range ends there |\n\
         |---|---|---|---|---|---|---|---|\n",
    );
    for d in PARAMS {
        s.push_str(&format!(
            "| `{}` | {} | {} | {} | {} | {} | {} | {} |\n",
            d.name,
            d.symbol,
            d.doc,
            match d.unit_text().as_str() {
                "" => "1".to_string(),
                u => u.to_string(),
            },
            fmt_number(d.default),
            d.range.describe(&d.unit_text()),
            if d.rigid { "depends" } else { "ignores" },
            d.why
        ));
    }
    for d in NUMERICS {
        s.push_str(&format!(
            "| `{}` | {} | {} | 1 | {} | {} | depends | {} |\n",
            d.name,
            d.symbol,
            d.doc,
            d.default_text(),
            d.allowed().trim_start_matches("in "),
            d.why
        ));
    }
    s
}

/// The table row for numerical setting `name`.
pub fn numeric_def(name: &str) -> Option<&'static NumericDef> {
    NUMERICS.iter().find(|d| d.name == name)
}

impl Numerics {
    /// The averaging window of a simulation with period k (cycles): the
    /// `average` cycles for k = 1 (halves of ⌊W/2⌋ and ⌈W/2⌉ cycles), else
    /// the smallest even number of periods covering `average` cycles, so the
    /// window splits into two halves of whole periods (the error bars
    /// compare them). A fixed transient has k = 1.
    pub fn window(&self, k: u32) -> u32 {
        if k <= 1 {
            return self.average;
        }
        let two_k = 2 * k;
        self.average.div_ceil(two_k).saturating_mul(two_k)
    }

    /// The longest window a simulation can average: `average` with a fixed
    /// transient, the largest [`Numerics::window`] over k = 1…4 with auto
    /// (less than average + 8).
    pub fn longest_window(&self) -> u32 {
        match self.transient {
            Transient::Fixed(_) => self.window(1),
            Transient::Auto => (1..=4).map(|k| self.window(k)).max().expect("four periods"),
        }
    }

    /// The most cycles one simulation integrates: n_tr + window with a
    /// fixed transient, n_cap + the longest window with auto.
    pub fn max_cycles(&self) -> u32 {
        match self.transient {
            Transient::Fixed(n) => n.saturating_add(self.window(1)),
            Transient::Auto => self.max_transient.saturating_add(self.longest_window()),
        }
    }

    /// The most RK4 steps per simulation, max_cycles·N (cannot overflow u64).
    pub fn total_steps(&self) -> u64 {
        self.max_cycles() as u64 * self.steps.most() as u64
    }

    /// Every row's range, then max_cycles·N ≤ [`MAX_STEPS_PER_SIMULATION`].
    pub fn validate(&self) -> Result<(), ParamError> {
        for d in NUMERICS {
            d.check_value((d.get)(self))?;
        }
        let total = self.total_steps();
        if total > MAX_STEPS_PER_SIMULATION {
            let (cycles, parts) = match self.transient {
                Transient::Fixed(n) => (
                    "(transient + average)",
                    format!("({n} + {})", self.window(1)),
                ),
                Transient::Auto => (
                    "(max_transient + average + 8)",
                    format!("({} + {})", self.max_transient, self.longest_window()),
                ),
            };
            return Err(ParamError {
                field: "steps",
                value: self.steps.to_string(),
                allowed: format!(
                    "such that {cycles}·steps ≤ {} RK4 steps per simulation \
                     (here {parts}·{} = {})",
                    fmt_number(MAX_STEPS_PER_SIMULATION as f64),
                    self.steps.most(),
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
    /// stop hinge's softplus pair, bit 1 the root offset's cos φ, bits 2–4
    /// the model options (Dickinson's fits, the moving centre of pressure,
    /// added mass). A vector of CPU lanes or a GPU subgroup pays for a term
    /// when any member needs it.
    pub fn kernel_class(&self) -> u8 {
        (self.hinge == HingeKind::Stop) as u8
            | ((self.root_offset != 0.0) as u8) << 1
            | ((self.aero == AeroModel::Dickinson1999) as u8) << 2
            | ((self.cop == CopModel::Moving) as u8) << 3
            | (self.added_mass as u8) << 4
    }
}

/// Indices of `params` grouped by steps per cycle (`steps[i]` is
/// simulation i's), then by [`Params::kernel_class`], stable within a
/// group: the order in which backends pack simulations side by side, so
/// that a vector's lanes and neighbouring GPU invocations share their loop
/// length and mostly their branches (a sweep whose last axis is the hinge
/// kind, or ladder rungs mixed in one call, would otherwise diverge in
/// every vector and subgroup).
pub fn kernel_class_order(params: &[Params], steps: &[u32]) -> Vec<usize> {
    assert_eq!(params.len(), steps.len());
    let mut order: Vec<usize> = (0..params.len()).collect();
    order.sort_by_key(|&i| (steps[i], params[i].kernel_class()));
    order
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Windows are whole periods, even in number, and the longest one
    /// bounds every simulation's window (average 7: period 3 needs 12).
    #[test]
    fn windows_are_whole_even_periods() {
        for average in 2..40 {
            let n = Numerics {
                average,
                ..Numerics::default()
            };
            assert_eq!(n.window(1), average);
            for k in 2..=4 {
                let w = n.window(k);
                assert!(
                    w >= average && w.is_multiple_of(2 * k) && w < average + 2 * k,
                    "{average} {k}"
                );
                assert!(w <= n.longest_window());
            }
            assert!(n.longest_window() < average + 8);
        }
        let n = Numerics {
            average: 7,
            ..Numerics::default()
        };
        assert_eq!((n.window(3), n.window(4), n.longest_window()), (12, 8, 12));
    }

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

/// The rows only the stop hinge reads (MODEL.md §3).
const STOP_ONLY: &[&str] = &["stop", "stop_ratio", "stop_width"];

impl HingeKind {
    /// True when this hinge's equations read parameter `d`: the rigid wing
    /// (MODEL.md §7) only the rows marked `rigid`, the linear hinge all but
    /// the stop's, the stop hinge every row.
    pub fn uses(self, d: &ParamDef) -> bool {
        match self {
            HingeKind::Rigid => d.rigid,
            HingeKind::Linear => !STOP_ONLY.contains(&d.name),
            HingeKind::Stop => true,
        }
    }
}

/// A parameter the user set explicitly although no chosen hinge reads it
/// (`--stop 40 --hinge linear`): refused, since the run would silently not
/// be what was asked for.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{param} = {value} is ignored by the {hinge} hinge: leave {param} out, or choose a hinge that uses it ({users})")]
pub struct IgnoredParam {
    pub param: &'static str,
    /// The value as given, with its unit.
    pub value: String,
    /// The hinges chosen, "linear" or "linear and rigid".
    pub hinge: String,
    /// The hinges that read the parameter.
    pub users: String,
}

/// Refuse a parameter given explicitly (`given`: its row and the value as
/// the user wrote it) when none of `hinges` reads it. The one rule for
/// flags and specs.
pub fn check_hinge_uses(
    hinges: &[HingeKind],
    d: &'static ParamDef,
    given: &str,
) -> Result<(), IgnoredParam> {
    if hinges.iter().any(|h| h.uses(d)) {
        return Ok(());
    }
    let names = |hs: Vec<HingeKind>| hs.iter().map(|h| h.name()).collect::<Vec<_>>();
    let users = names(
        HingeKind::ALL
            .iter()
            .copied()
            .filter(|h| h.uses(d))
            .collect(),
    )
    .join(" or ");
    Err(IgnoredParam {
        param: d.name,
        value: given.to_string(),
        hinge: names(hinges.to_vec()).join(" and "),
        users: format!("--hinge {users}"),
    })
}

/// A value inside its range that is probably a unit slip.
#[derive(Clone, Debug, PartialEq)]
pub enum Implausible {
    /// f below 1 Hz: probably typed in kHz.
    SubHertz { hz: f64 },
    /// A stop angle under 3° or not wider than its smoothing width:
    /// probably typed in radians.
    TinyStop { deg: f64, width_deg: f64 },
}

/// The smallest stop angle that is not suspicious (°).
pub const PLAUSIBLE_STOP_DEG: f64 = 3.0;

impl fmt::Display for Implausible {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Implausible::SubHertz { hz } => write!(
                f,
                "freq = {} Hz is below 1 Hz: did you mean {} Hz? frequencies are in Hz",
                fmt_sig(hz, 6),
                fmt_sig(hz * 1e3, 6)
            ),
            Implausible::TinyStop { deg, width_deg } => {
                let why = if deg <= width_deg {
                    format!(
                        "not wider than its smoothing width (stop_width = {}°)",
                        fmt_sig(width_deg, 6)
                    )
                } else {
                    format!("under {PLAUSIBLE_STOP_DEG}°")
                };
                write!(
                    f,
                    "stop = {}° is {why}: did you mean {}°? stop angles are in degrees, not radians",
                    fmt_sig(deg, 6),
                    fmt_sig(deg.to_degrees(), 4)
                )
            }
        }
    }
}

/// Every likely unit slip in `p` (empty when none). The library does not
/// print: the CLI warns on stderr.
pub fn plausibility(p: &Params) -> Vec<Implausible> {
    let mut out = Vec::new();
    let hz = p.freq * 1e3;
    if hz < 1.0 {
        out.push(Implausible::SubHertz { hz });
    }
    let (deg, width_deg) = (p.stop.to_degrees(), p.stop_width.to_degrees());
    if p.hinge == HingeKind::Stop && (deg < PLAUSIBLE_STOP_DEG || deg <= width_deg) {
        out.push(Implausible::TinyStop { deg, width_deg });
    }
    out
}
