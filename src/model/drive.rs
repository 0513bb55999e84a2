//! The split-cycle drive's step grid (MODEL.md §4, §6).
//!
//! The phase θ runs 0 → π in the first κT of each period and π → 2π in the
//! remaining (1 − κ)T; M_act = M_max cos θ. On the step grid the kink sits
//! on a step boundary: n₁ steps of κT/n₁, then N − n₁ steps of (1 − κ)T/(N − n₁).
//! θ on the grid depends only on the step index, never on accumulated time;
//! the kernel computes it (`model::dynamics`, `reference::rk4`, the WGSL)
//! from the step sizes `SimParams` holds.

/// Steps in the first part of the cycle: n₁ = clamp(round(κN), 1, N − 1).
pub fn first_part_steps(kappa: f64, steps: u32) -> u32 {
    let n1 = (kappa * steps as f64).round();
    (n1.max(1.0) as u32).min(steps - 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kink_on_step_boundary() {
        assert_eq!(first_part_steps(0.5, 256), 128);
        assert_eq!(first_part_steps(0.45, 256), 115);
        assert_eq!(first_part_steps(0.001, 256), 1);
        assert_eq!(first_part_steps(0.999, 256), 255);
    }
}
