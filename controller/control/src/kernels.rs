//! Small dense kernels on column-major slices, written for the sizes of the whole-body QP
//! (tens of rows): contiguous inner loops with independent accumulators, no allocation
//! (nalgebra's `gemm` allocates packing buffers through matrixmultiply).

/// Dot product with four independent accumulators (a dependent chain of additions is latency
/// bound). Lengths must match.
#[inline(always)]
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut acc = [0.0; 4];
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for k in 0..4 {
            acc[k] += x[k] * y[k];
        }
    }
    let mut tail = 0.0;
    for (x, y) in ra.iter().zip(rb) {
        tail += x * y;
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// Whether the CPU has AVX2 (detected once, then cached by std).
#[cfg(target_arch = "x86_64")]
#[inline]
pub(crate) fn has_avx2() -> bool {
    std::arch::is_x86_feature_detected!("avx2")
}
