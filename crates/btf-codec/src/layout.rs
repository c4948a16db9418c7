//! Layout kernels shared by the codecs' passes over the data: the tensor stores a slice's texels
//! with interleaved RGB (`3 · texel + channel`), and the factorizations want one contiguous
//! column per channel.
//!
//! [`deinterleave_rgb`] is the one de-interleave of the hot loops (`pca-global`'s chunks,
//! `tucker`'s chunks): 8 texels at a time with AVX2 blends and permutes where the processor
//! has them (pulp's safe intrinsics, through faer), bit-identical to the scalar reference.
//! f16 storage is converted inside the same loop on AVX2 ([`deinterleave_rgb_f16`]: integer
//! ops and one exact multiply, no F16C call per 8 values; `half`'s slice conversion calls a
//! non-inlined F16C function per 8 values, which was 12 % of a 256² `pca-global` encode in
//! perf; the conversion was most of the de-interleave's time, which was 28 % of a paper-scale
//! `pca-global` encode: 3.6 GiB/s of f16 a core against a 16 GiB/s read, `benches/layout.rs`), or first in
//! bulk ([`btf_core::f16_to_f32`]) elsewhere: `half`'s per-value `to_f32` dispatches on the
//! CPU at every call, and that dispatch was most of a pass (perf of `pca-global` and `tucker`
//! on f16 input).

/// `cols[ch][i] = src[3 i + ch] − mean[ch]`, non-finite values read as 0. `src` holds
/// `3 · cols[0].len()` values; the three columns have the same length. Panics otherwise.
pub fn deinterleave_rgb(src: &[f32], cols: [&mut [f32]; 3], mean: [f32; 3]) {
    deinterleave("deinterleave_rgb", src, cols, mean)
}

/// [`deinterleave_rgb`] of f16 values, bit-identical to converting them first: on AVX2 the
/// conversion is fused into the de-interleave (exact for every finite value; infinities and
/// NaNs load as +0, so no finiteness test follows); elsewhere values are converted in
/// blocks of 768 on the stack (F16C where the processor has it), then de-interleaved.
pub fn deinterleave_rgb_f16(src: &[half::f16], cols: [&mut [f32]; 3], mean: [f32; 3]) {
    deinterleave("deinterleave_rgb_f16", src, cols, mean)
}

/// Asks the processor to bring every 64-byte line of `data` into its caches (x86_64 with AVX2:
/// SSE prefetch; nothing elsewhere). A hint only: no value changes. The passes that read many short
/// runs far apart (`tucker`'s chunks: 6561 runs of 768 bytes at 256², 81 × 81, f16, each in
/// another page) call it a few runs ahead, so the first load of a run does not wait on memory.
pub fn prefetch<T>(data: &[T]) {
    #[cfg(target_arch = "x86_64")]
    {
        use core::arch::x86_64::_MM_HINT_T0;
        let bytes = core::mem::size_of_val(data);
        let p = data.as_ptr().cast::<i8>();
        if let Some(simd) = faer::traits::pulp::x86::V3::try_new() {
            for off in (0..bytes).step_by(64) {
                simd.sse._mm_prefetch::<_MM_HINT_T0>(p.wrapping_add(off));
            }
        }
    }
}

/// A stored value type the de-interleave reads: f32, or f16 converted on the way.
trait Stored: Copy {
    /// [`deinterleave_scalar`] of these values (f16: converted in blocks of 768 on the stack).
    fn scalar(src: &[Self], cols: [&mut [f32]; 3], mean: [f32; 3]);

    /// Whether [`Stored::load8`] can give non-finite lanes (then the de-interleave zeroes them).
    const NON_FINITE: bool;

    /// The 8 values of `src` (8 long) as f32 lanes.
    #[cfg(target_arch = "x86_64")]
    fn load8(simd: faer::traits::pulp::x86::V3, src: &[Self]) -> core::arch::x86_64::__m256;
}

impl Stored for f32 {
    const NON_FINITE: bool = true;

    fn scalar(src: &[f32], cols: [&mut [f32]; 3], mean: [f32; 3]) {
        deinterleave_scalar(src, cols, mean)
    }

    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    fn load8(_: faer::traits::pulp::x86::V3, src: &[f32]) -> core::arch::x86_64::__m256 {
        let part: [f32; 8] = src.try_into().expect("8 values");
        faer::traits::pulp::cast(part)
    }
}

impl Stored for half::f16 {
    // Infinities and NaNs load as +0.
    const NON_FINITE: bool = false;

    fn scalar(src: &[half::f16], [c0, c1, c2]: [&mut [f32]; 3], mean: [f32; 3]) {
        const TEXELS: usize = 256;
        let mut tmp = [0.0f32; 3 * TEXELS];
        for (i, s) in src.chunks(3 * TEXELS).enumerate() {
            let (a, b) = (i * TEXELS, i * TEXELS + s.len() / 3);
            let t = &mut tmp[..s.len()];
            btf_core::f16_to_f32(s, t);
            deinterleave_scalar(t, [&mut c0[a..b], &mut c1[a..b], &mut c2[a..b]], mean);
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    fn load8(simd: faer::traits::pulp::x86::V3, src: &[half::f16]) -> core::arch::x86_64::__m256 {
        f16x8_to_f32(simd, core::array::from_fn(|j| src[j].to_bits()))
    }
}

/// The checked de-interleave of either stored type: AVX2 where the processor has it.
fn deinterleave<T: Stored>(what: &str, src: &[T], cols: [&mut [f32]; 3], mean: [f32; 3]) {
    let rows = cols[0].len();
    assert!(
        src.len() == 3 * rows && cols[1].len() == rows && cols[2].len() == rows,
        "{what}: {} values for columns of {rows}, {}, {}",
        src.len(),
        cols[1].len(),
        cols[2].len()
    );
    #[cfg(target_arch = "x86_64")]
    if let Some(simd) = faer::traits::pulp::x86::V3::try_new() {
        return simd.vectorize(
            #[inline(always)]
            || deinterleave_v3(simd, src, cols, mean),
        );
    }
    T::scalar(src, cols, mean)
}

/// The scalar reference of [`deinterleave_rgb`].
fn deinterleave_scalar(src: &[f32], [c0, c1, c2]: [&mut [f32]; 3], [m0, m1, m2]: [f32; 3]) {
    let f = |y: f32| if y.is_finite() { y } else { 0.0 };
    for (s, (a, (b, c))) in src
        .chunks_exact(3)
        .zip(c0.iter_mut().zip(c1.iter_mut().zip(c2.iter_mut())))
    {
        *a = f(s[0]) - m0;
        *b = f(s[1]) - m1;
        *c = f(s[2]) - m2;
    }
}

/// 8 f16 values (their bits) as f32, exactly for every finite value; infinities and NaNs give
/// +0 (what the de-interleave reads them as), so every lane is finite. Integer ops and one
/// multiply: the magnitude's bits shifted into an f32's place (a normal f16 becomes a normal
/// f32 2^112 too small, a subnormal one a subnormal f32 of the same ratio), scaled by 2^112
/// exactly, the sign put back, exponent-31 lanes cleared.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn f16x8_to_f32(simd: faer::traits::pulp::x86::V3, bits: [u16; 8]) -> core::arch::x86_64::__m256 {
    use core::arch::x86_64::{__m256, __m256i};
    use faer::traits::pulp::cast;
    let (avx, avx2) = (simd.avx, simd.avx2);
    let splat = |x: u32| -> __m256i { cast([x; 8]) };
    let h = avx2._mm256_cvtepu16_epi32(cast(bits));
    let shifted = avx2._mm256_slli_epi32::<13>(avx2._mm256_and_si256(h, splat(0x7fff)));
    // 2^112 = 2^(127 − 15): the exponent bias of f32 less that of f16.
    let magnitude = avx._mm256_mul_ps(cast(shifted), cast::<__m256i, __m256>(splat(239 << 23)));
    let sign = avx2._mm256_slli_epi32::<16>(avx2._mm256_and_si256(h, splat(0x8000)));
    let value = avx._mm256_or_ps(magnitude, cast(sign));
    // Infinity and NaN (exponent 31): +0.
    let special = avx2._mm256_cmpgt_epi32(shifted, splat((0x7c00 << 13) - 1));
    avx._mm256_andnot_ps(cast(special), value)
}

/// The AVX2 body of [`deinterleave_rgb`] and [`deinterleave_rgb_f16`]: whole groups of 8
/// texels in registers ([`Stored::load8`]), the rest through [`Stored::scalar`].
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn deinterleave_v3<T: Stored>(
    simd: faer::traits::pulp::x86::V3,
    src: &[T],
    [c0, c1, c2]: [&mut [f32]; 3],
    m: [f32; 3],
) {
    use core::arch::x86_64::{__m256, __m256i, _CMP_EQ_OQ};
    use faer::traits::pulp::cast;
    let (avx, avx2) = (simd.avx, simd.avx2);
    // Texels 8 i .. 8 i + 8 are the 24 values x0 | x1 | x2, channel ch of texel j at 3 j + ch:
    // two blends gather a channel's 8 values (each at its position in x0, x1 or x2), one
    // permute puts them in texel order.
    let idx: [__m256i; 3] = [
        cast([0i32, 3, 6, 1, 4, 7, 2, 5]),
        cast([1i32, 4, 7, 2, 5, 0, 3, 6]),
        cast([2i32, 5, 0, 3, 6, 1, 4, 7]),
    ];
    let mean: [__m256; 3] = m.map(|x| cast([x; 8]));
    let zero: __m256 = cast([0.0f32; 8]);
    let whole = c0.len() / 8 * 8;
    let store = |out: &mut [f32], y: __m256, k: usize| {
        let mut y = avx2._mm256_permutevar8x32_ps(y, idx[k]);
        if T::NON_FINITE {
            // y − y is 0 exactly when y is finite (inf − inf and NaN give NaN).
            let finite = avx._mm256_cmp_ps::<_CMP_EQ_OQ>(avx._mm256_sub_ps(y, y), zero);
            y = avx._mm256_and_ps(y, finite);
        }
        let y = avx._mm256_sub_ps(y, mean[k]);
        out.copy_from_slice(&cast::<__m256, [f32; 8]>(y));
    };
    for (g, (a, (b, c))) in c0[..whole]
        .chunks_exact_mut(8)
        .zip(
            c1[..whole]
                .chunks_exact_mut(8)
                .zip(c2[..whole].chunks_exact_mut(8)),
        )
        .enumerate()
    {
        let s = &src[24 * g..24 * g + 24];
        let (x0, x1, x2) = (
            T::load8(simd, &s[..8]),
            T::load8(simd, &s[8..16]),
            T::load8(simd, &s[16..]),
        );
        let r = avx._mm256_blend_ps::<0b0010_0100>(avx._mm256_blend_ps::<0b1001_0010>(x0, x1), x2);
        let g = avx._mm256_blend_ps::<0b0100_1001>(avx._mm256_blend_ps::<0b0010_0100>(x0, x1), x2);
        let bl = avx._mm256_blend_ps::<0b1001_0010>(avx._mm256_blend_ps::<0b0100_1001>(x0, x1), x2);
        store(a, r, 0);
        store(b, g, 1);
        store(c, bl, 2);
    }
    T::scalar(
        &src[3 * whole..],
        [&mut c0[whole..], &mut c1[whole..], &mut c2[whole..]],
        m,
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    fn split(x: &mut [f32], rows: usize) -> [&mut [f32]; 3] {
        let (c0, rest) = x.split_at_mut(rows);
        let (c1, c2) = rest.split_at_mut(rows);
        [c0, c1, c2]
    }

    #[test]
    fn simd_deinterleave_is_the_scalar_one_bit_for_bit() {
        for rows in [0, 5, 8, 29, 256] {
            let src: Vec<f32> = (0..3 * rows)
                .map(|i| match i % 17 {
                    3 => f32::NAN,
                    7 => f32::INFINITY,
                    11 => f32::NEG_INFINITY,
                    _ => (i as f32 * 0.37).sin() * 1e3,
                })
                .collect();
            let m = [0.25f32, -1.5, 3.0];
            let (mut a, mut b) = (vec![9.0f32; 3 * rows], vec![9.0f32; 3 * rows]);
            deinterleave_rgb(&src, split(&mut a, rows), m);
            deinterleave_scalar(&src, split(&mut b, rows), m);
            assert!(
                a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()),
                "{rows}"
            );
            assert!(a.iter().all(|x| x.is_finite()));
            if rows > 0 {
                assert_eq!(a[rows], src[1] - m[1]); // texel 0, green
            }
        }
    }

    #[test]
    fn every_f16_bit_pattern_converts_like_half() {
        // All 65536 patterns (zeros, subnormals, normals, infinities, NaNs), 8-texel groups plus
        // a tail: finite values bit-identical to `half`'s conversion, the rest 0.
        let src: Vec<half::f16> = (0..=u16::MAX).map(half::f16::from_bits).collect();
        let src = &src[..src.len() / 3 * 3];
        let rows = src.len() / 3;
        let wide: Vec<f32> = src.iter().map(|x| x.to_f32()).collect();
        let (mut a, mut b) = (vec![9.0f32; 3 * rows], vec![9.0f32; 3 * rows]);
        deinterleave_rgb_f16(src, split(&mut a, rows), [0.0; 3]);
        deinterleave_scalar(&wide, split(&mut b, rows), [0.0; 3]);
        for (i, (x, y)) in a.iter().zip(&b).enumerate() {
            assert_eq!(x.to_bits(), y.to_bits(), "value {i}: {x} against {y}");
        }
        // One subnormal and one negative normal where they land.
        assert_eq!(a[0], 0.0);
        assert_eq!(a[rows], half::f16::from_bits(1).to_f32()); // texel 0, green: 2^-24
        assert!(a.iter().all(|x| x.is_finite()));
        assert!(wide.iter().any(|x| !x.is_finite()));
    }

    #[test]
    fn f16_input_is_converted_exactly() {
        // 600 texels: two full stack blocks and a partial one.
        let rows = 600;
        let src: Vec<half::f16> = (0..3 * rows)
            .map(|i| half::f16::from_f32(((i as f32) * 0.013).cos() * 4.0))
            .collect();
        let wide: Vec<f32> = src.iter().map(|x| x.to_f32()).collect();
        let m = [0.5f32, 0.0, -2.0];
        let (mut a, mut b) = (vec![0.0f32; 3 * rows], vec![0.0f32; 3 * rows]);
        deinterleave_rgb_f16(&src, split(&mut a, rows), m);
        deinterleave_scalar(&wide, split(&mut b, rows), m);
        assert!(a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()));
        assert_eq!(a[2 * rows + 599], wide[3 * 599 + 2] + 2.0);
    }
}
