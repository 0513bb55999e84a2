//! What decides a CPU backend's arithmetic: the [`Precision`] asked for,
//! the [`SimdLevel`] the lanes run at (detected at run time, or forced by
//! `FLAPSCAPE_SIMD`), and the [`arithmetic`] string a store records. Shared
//! by `reference` (which runs them), `backend` (whose errors carry
//! [`SimdError`]) and the command line, so it lives below all of them.
//!
//! | level | lanes | features | multiply-adds |
//! |---|---|---|---|
//! | `avx512` | 16 | AVX-512 F/VL/DQ + AVX2 + FMA | fused |
//! | `avx2` | 8 | AVX2 + FMA | fused |
//! | `sse` | 4 | SSE2 (every x86-64) | separate |
//! | `scalar` | 1 | none (any CPU) | separate |

use crate::named::named_enum;

named_enum! {
    /// Floating-point precision of the CPU path (`--precision`).
    #[derive(Clone, Copy, Debug, PartialEq, Eq)]
    pub enum Precision: "precision" {
        /// The reference.
        F64 = "f64",
        /// The twin of the WGSL kernel, one simulation at a time.
        F32 = "f32",
        /// The same f32 kernel in SIMD lanes (16 per vector with AVX-512, 8
        /// with AVX2, 4 with SSE, 1 without; chosen at run time,
        /// `FLAPSCAPE_SIMD` forces one): the fast CPU path, every model
        /// option included. `f32x8` is its old name, still accepted.
        F32Simd = "f32-simd" | "f32x8" | "f32_simd",
    }
}

/// The environment variable that forces a level.
pub const SIMD_ENV: &str = "FLAPSCAPE_SIMD";

named_enum! {
    /// An instruction-set level of the lane kernel.
    #[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
    pub enum SimdLevel: "SIMD level" {
        /// One lane, no vector instructions (any CPU).
        Scalar = "scalar",
        /// Four lanes, SSE2.
        Sse = "sse",
        /// Eight lanes, AVX2 with fused multiply-adds.
        Avx2 = "avx2",
        /// Sixteen lanes, AVX-512 F/VL/DQ with fused multiply-adds.
        Avx512 = "avx512",
    }
}

/// `FLAPSCAPE_SIMD` names a level this build or CPU cannot run.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SimdError {
    #[error("{SIMD_ENV}={value:?}: unknown level; expected scalar, sse, avx2 or avx512")]
    Unknown { value: String },
    #[error("{SIMD_ENV}={level}: this CPU does not support it (best here: {best})")]
    Unsupported {
        level: &'static str,
        best: &'static str,
    },
}

impl SimdLevel {
    /// Simulations per vector.
    pub fn lanes(self) -> usize {
        match self {
            SimdLevel::Scalar => 1,
            SimdLevel::Sse => 4,
            SimdLevel::Avx2 => 8,
            SimdLevel::Avx512 => 16,
        }
    }

    /// Whether the level fuses multiply-adds (its results differ from the
    /// unfused levels' by round-off, so a resumed sweep must keep it).
    pub fn fused(self) -> bool {
        matches!(self, SimdLevel::Avx2 | SimdLevel::Avx512)
    }

    /// Whether this CPU can run the level.
    pub fn supported(self) -> bool {
        match self {
            SimdLevel::Scalar => true,
            #[cfg(target_arch = "x86_64")]
            SimdLevel::Sse => true,
            #[cfg(target_arch = "x86_64")]
            SimdLevel::Avx2 => is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma"),
            #[cfg(target_arch = "x86_64")]
            SimdLevel::Avx512 => {
                SimdLevel::Avx2.supported()
                    && is_x86_feature_detected!("avx512f")
                    && is_x86_feature_detected!("avx512vl")
                    && is_x86_feature_detected!("avx512dq")
            }
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }

    /// The widest level this CPU runs.
    pub fn best() -> SimdLevel {
        SimdLevel::ALL
            .into_iter()
            .rev()
            .find(|l| l.supported())
            .unwrap_or(SimdLevel::Scalar)
    }

    /// The level `FLAPSCAPE_SIMD` forces, checked, or the best one when it
    /// is unset or empty.
    pub fn from_env() -> Result<SimdLevel, SimdError> {
        match std::env::var(SIMD_ENV) {
            Ok(v) if !v.trim().is_empty() => {
                let l: SimdLevel = v
                    .trim()
                    .parse()
                    .map_err(|_| SimdError::Unknown { value: v.clone() })?;
                if l.supported() {
                    Ok(l)
                } else {
                    Err(SimdError::Unsupported {
                        level: l.name(),
                        best: SimdLevel::best().name(),
                    })
                }
            }
            _ => Ok(SimdLevel::best()),
        }
    }

    /// [`SimdLevel::from_env`], or the best level when the variable is
    /// invalid (backends check it first with `from_env` and refuse).
    pub fn configured() -> SimdLevel {
        SimdLevel::from_env().unwrap_or_else(|_| SimdLevel::best())
    }
}

/// What decides the numbers the CPU backend produces in `precision` at
/// `level`: `cpu_f64`, `cpu_f32`, and for the SIMD lanes `cpu_f32x8`
/// (separate multiply-adds: scalar, sse) or `cpu_f32x8_fma` (avx2,
/// avx512). The SIMD strings keep their historical spelling: a store's
/// identity (and its hash) includes them, so renaming them would make every
/// existing store refuse `--resume`.
pub fn arithmetic(precision: Precision, level: SimdLevel) -> &'static str {
    match precision {
        Precision::F64 => "cpu_f64",
        Precision::F32 => "cpu_f32",
        Precision::F32Simd if level.fused() => "cpu_f32x8_fma",
        Precision::F32Simd => "cpu_f32x8",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_old_precision_name_is_still_accepted() {
        for s in ["f32-simd", "f32x8", "f32_simd"] {
            assert_eq!(s.parse::<Precision>(), Ok(Precision::F32Simd), "{s}");
        }
        assert_eq!(Precision::F32Simd.name(), "f32-simd");
        let p: Precision = serde_json::from_str("\"f32x8\"").unwrap();
        assert_eq!(p, Precision::F32Simd);
    }

    #[test]
    fn arithmetic_strings_are_the_ones_stores_hold() {
        use Precision::*;
        use SimdLevel::*;
        let got: Vec<&str> = [
            (F64, Avx2),
            (F32, Avx2),
            (F32Simd, Scalar),
            (F32Simd, Sse),
            (F32Simd, Avx2),
            (F32Simd, Avx512),
        ]
        .iter()
        .map(|&(p, l)| arithmetic(p, l))
        .collect();
        assert_eq!(
            got,
            [
                "cpu_f64",
                "cpu_f32",
                "cpu_f32x8",
                "cpu_f32x8",
                "cpu_f32x8_fma",
                "cpu_f32x8_fma"
            ]
        );
    }
}
