//! SiLU and its derivative, with a branch-free `exp` that vectorises.

use super::gemm::sized;

/// `e^x` to within 2 ulp for `|x| <= 87` (saturating beyond), branch-free so a loop over a
/// slice vectorises (the libm call does not, and was 6 % of a training step).
#[inline(always)]
pub(crate) fn exp(x: f32) -> f32 {
    const LOG2E: f32 = std::f32::consts::LOG2_E;
    // ln 2 split so that k·LN2_HI is exact for the k that occur
    const LN2_HI: f32 = 0.693_145_75;
    const LN2_LO: f32 = 1.428_606_8e-6;
    // adding and subtracting 1.5·2^23 rounds to the nearest integer
    const ROUND: f32 = 12_582_912.0;
    let x = x.clamp(-87.0, 87.0);
    // k + ROUND: its low mantissa bits hold k as an integer
    let shifted = x * LOG2E + ROUND;
    let k = shifted - ROUND;
    let r = (x - k * LN2_HI) - k * LN2_LO;
    // e^r on |r| <= ln2 / 2: Taylor to degree 6 (relative error < 2e-7 there)
    let p = 1.0
        + r * (1.0
            + r * (0.5
                + r * (1.0 / 6.0 + r * (1.0 / 24.0 + r * (1.0 / 120.0 + r * (1.0 / 720.0))))));
    // 2^k from those bits: integer lane arithmetic, where `k as i32` (a saturating conversion)
    // was done one lane at a time
    let biased = shifted
        .to_bits()
        .wrapping_sub(ROUND.to_bits())
        .wrapping_add(127);
    let scale = f32::from_bits(biased << 23);
    p * scale
}

/// `pre ⊙ sigmoid(pre)` into `out`, with the sigmoid kept in `sigmoid` for the backward pass.
pub(crate) fn silu(pre: &[f32], out: &mut Vec<f32>, sigmoid: &mut Vec<f32>) {
    sized(sigmoid, pre.len());
    sized(out, pre.len());
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2, checked just above.
        unsafe { silu_avx2(pre, out, sigmoid) };
        return;
    }
    silu_lanes(pre, out, sigmoid);
}

/// [`silu_lanes`] compiled for AVX2: the same operations per element (no fused multiply-adds),
/// so the same numbers, eight at a time instead of four.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn silu_avx2(pre: &[f32], out: &mut [f32], sigmoid: &mut [f32]) {
    silu_lanes(pre, out, sigmoid);
}

#[inline(always)]
fn silu_lanes(pre: &[f32], out: &mut [f32], sigmoid: &mut [f32]) {
    for ((o, s), &z) in out.iter_mut().zip(sigmoid.iter_mut()).zip(pre) {
        *s = 1.0 / (1.0 + exp(-z));
        *o = z * *s;
    }
}

/// `g ⊙ silu'(pre)` in place, from the kept sigmoid.
pub(crate) fn silu_backward(g: &mut [f32], pre: &[f32], sigmoid: &[f32]) {
    for ((g, z), s) in g.iter_mut().zip(pre).zip(sigmoid) {
        *g *= s * (1.0 + z * (1.0 - s));
    }
}
