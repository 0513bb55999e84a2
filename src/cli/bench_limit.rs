//! This machine's limit for the CPU SIMD lanes, measured in the same run as
//! `bench`'s rates (BENCHMARKS.md §2 and §6): one thread of independent FMA
//! chains per instruction set (12 × 8 lanes for AVX2, 24 × 16 for AVX-512),
//! timed in thread CPU time (other processes' load does not count), times
//! the cores; divided by the kernel's necessary work per simulation-step.
//!
//! The work is counted from the kernel (BENCHMARKS.md §6), in
//! FMA-equivalent vector instructions per step of one lane: 306 for the
//! linear hinge (≈ 186 FP32 instructions after contraction, 4 sin/cos
//! pairs at ≈ 20, 4 divisions at ≈ 10 issue slots), and 52 more per
//! evaluation for the stop hinge's softplus pair (`model::hinge`: one exp
//! ≈ 14, one division ≈ 10, the logarithm's polynomial ≈ 8, selects and the
//! rest ≈ 20), 514 in all.

use crate::arith::SimdLevel;

/// FMA-equivalent instructions per simulation-step, linear hinge.
pub const WORK_LINEAR: f64 = 306.0;
/// The same for the stop hinge (the linear step plus 4 softplus pairs).
pub const WORK_STOP: f64 = WORK_LINEAR + 4.0 * 52.0;

/// Lane-FMA per second of the whole machine (one thread's CPU-time rate ×
/// cores) at AVX2 and AVX-512, where this CPU has them.
#[derive(Clone, Copy, Debug, Default, serde::Serialize)]
pub struct Peak {
    pub avx2_lane_fma_per_s: Option<f64>,
    pub avx512_lane_fma_per_s: Option<f64>,
}

impl Peak {
    /// Measure (best of 3, ≈ 0.1 s each per instruction set).
    pub fn measure() -> Peak {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get()) as f64;
        let best = |level: SimdLevel| {
            level.supported().then(|| {
                (0..3)
                    .filter_map(|_| probe::lane_fma_per_cpu_second(level))
                    .fold(0.0, f64::max)
                    * cores
            })
        };
        Peak {
            avx2_lane_fma_per_s: best(SimdLevel::Avx2).filter(|&r| r > 0.0),
            avx512_lane_fma_per_s: best(SimdLevel::Avx512).filter(|&r| r > 0.0),
        }
    }

    /// The limit (simulation-steps/s) of the SIMD lanes at `level` on a
    /// case ("linear", "stop"; "random" and others have no single count):
    /// `None` where there is no FMA probe for the level or no count.
    pub fn limit(&self, level: SimdLevel, case: &str) -> Option<f64> {
        let work = match case {
            "linear" => WORK_LINEAR,
            "stop" => WORK_STOP,
            _ => return None,
        };
        let peak = match level {
            SimdLevel::Avx512 => self.avx512_lane_fma_per_s,
            SimdLevel::Avx2 => self.avx2_lane_fma_per_s,
            SimdLevel::Sse | SimdLevel::Scalar => None,
        }?;
        Some(peak / work)
    }
}

#[cfg(target_arch = "x86_64")]
mod probe {
    use crate::arith::SimdLevel;
    use std::arch::x86_64::*;

    const ITERS: u64 = 1 << 24;

    /// Lane-FMA per CPU-second of this thread at `level` (None: no probe).
    pub fn lane_fma_per_cpu_second(level: SimdLevel) -> Option<f64> {
        let iters = std::hint::black_box(ITERS);
        let t0 = thread_cpu_seconds();
        // SAFETY: the caller checked `level.supported()`.
        let lane_fma = match level {
            SimdLevel::Avx2 => {
                std::hint::black_box(unsafe { avx2(iters) });
                12.0 * 8.0
            }
            SimdLevel::Avx512 => {
                std::hint::black_box(unsafe { avx512(iters) });
                24.0 * 16.0
            }
            SimdLevel::Sse | SimdLevel::Scalar => return None,
        };
        let t = thread_cpu_seconds() - t0;
        (t > 0.0).then(|| iters as f64 * lane_fma / t)
    }

    fn thread_cpu_seconds() -> f64 {
        let mut ts = libc::timespec {
            tv_sec: 0,
            tv_nsec: 0,
        };
        // SAFETY: a valid pointer to a timespec.
        unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
        ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
    }

    #[target_feature(enable = "avx2,fma")]
    unsafe fn avx2(iters: u64) -> f32 {
        let (b, c) = (_mm256_set1_ps(0.999), _mm256_set1_ps(0.001));
        let mut acc = [_mm256_set1_ps(0.5); 12];
        for (k, a) in acc.iter_mut().enumerate() {
            *a = _mm256_add_ps(*a, _mm256_set1_ps(k as f32 * 1e-3));
        }
        for _ in 0..iters {
            for a in acc.iter_mut() {
                *a = _mm256_fmadd_ps(*a, b, c);
            }
        }
        let s = acc
            .iter()
            .fold(_mm256_setzero_ps(), |s, &a| _mm256_add_ps(s, a));
        let mut v = [0f32; 8];
        _mm256_storeu_ps(v.as_mut_ptr(), s);
        v.iter().sum()
    }

    #[target_feature(enable = "avx512f")]
    unsafe fn avx512(iters: u64) -> f32 {
        let (b, c) = (_mm512_set1_ps(0.999), _mm512_set1_ps(0.001));
        let mut acc = [_mm512_set1_ps(0.5); 24];
        for (k, a) in acc.iter_mut().enumerate() {
            *a = _mm512_add_ps(*a, _mm512_set1_ps(k as f32 * 1e-3));
        }
        for _ in 0..iters {
            for a in acc.iter_mut() {
                *a = _mm512_fmadd_ps(*a, b, c);
            }
        }
        let s = acc
            .iter()
            .fold(_mm512_setzero_ps(), |s, &a| _mm512_add_ps(s, a));
        _mm512_reduce_add_ps(s)
    }
}

#[cfg(not(target_arch = "x86_64"))]
mod probe {
    use crate::arith::SimdLevel;

    pub fn lane_fma_per_cpu_second(_: SimdLevel) -> Option<f64> {
        None
    }
}
