//! A small complex FFT (radix 2, Bluestein for other lengths) and the 2D transform the
//! Fourier-domain integration uses.

use rayon::prelude::*;

#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(super) struct C64 {
    pub(super) re: f64,
    pub(super) im: f64,
}

impl C64 {
    pub(super) const fn new(re: f64, im: f64) -> Self {
        Self { re, im }
    }
    fn mul(self, o: C64) -> C64 {
        C64::new(
            self.re * o.re - self.im * o.im,
            self.re * o.im + self.im * o.re,
        )
    }
    fn conj(self) -> C64 {
        C64::new(self.re, -self.im)
    }
    fn cis(a: f64) -> C64 {
        C64::new(a.cos(), a.sin())
    }
}

/// In-place radix-2 FFT of a power-of-two length; `inverse` uses `e^{+i}` (unscaled).
fn fft_pow2(a: &mut [C64], inverse: bool) {
    let n = a.len();
    if n <= 1 {
        return;
    }
    let mut j = 0usize;
    for i in 1..n {
        let mut bit = n >> 1;
        while j & bit != 0 {
            j ^= bit;
            bit >>= 1;
        }
        j |= bit;
        if i < j {
            a.swap(i, j);
        }
    }
    let sign = if inverse { 1.0 } else { -1.0 };
    let mut len = 2;
    while len <= n {
        let w = C64::cis(sign * 2.0 * std::f64::consts::PI / len as f64);
        for start in (0..n).step_by(len) {
            let mut wk = C64::new(1.0, 0.0);
            for k in 0..len / 2 {
                let u = a[start + k];
                let v = a[start + k + len / 2].mul(wk);
                a[start + k] = C64::new(u.re + v.re, u.im + v.im);
                a[start + k + len / 2] = C64::new(u.re - v.re, u.im - v.im);
                wk = wk.mul(w);
            }
        }
        len <<= 1;
    }
}

/// In-place DFT of any length (Bluestein's chirp-z through radix 2 when not a power of two);
/// `inverse` uses `e^{+i}` (unscaled).
fn fft(a: &mut [C64], inverse: bool) {
    let n = a.len();
    if n.is_power_of_two() {
        fft_pow2(a, inverse);
        return;
    }
    let sign = if inverse { 1.0 } else { -1.0 };
    // chirp w_k = e^{sign i π k² / n}; k² mod 2n keeps the angle exact for large k.
    let chirp: Vec<C64> = (0..n)
        .map(|k| {
            let k2 = (k as u128 * k as u128 % (2 * n as u128)) as f64;
            C64::cis(sign * std::f64::consts::PI * k2 / n as f64)
        })
        .collect();
    let m = (2 * n - 1).next_power_of_two();
    let mut x = vec![C64::default(); m];
    for k in 0..n {
        x[k] = a[k].mul(chirp[k]);
    }
    let mut y = vec![C64::default(); m];
    y[0] = chirp[0].conj();
    for k in 1..n {
        y[k] = chirp[k].conj();
        y[m - k] = chirp[k].conj();
    }
    fft_pow2(&mut x, false);
    fft_pow2(&mut y, false);
    for k in 0..m {
        x[k] = x[k].mul(y[k]);
    }
    fft_pow2(&mut x, true);
    for k in 0..n {
        let v = x[k].mul(chirp[k]);
        a[k] = C64::new(v.re / m as f64, v.im / m as f64);
    }
}

/// 2D DFT of an `n × n` row-major array (rows, then columns); `inverse` scales by 1/n².
pub(super) fn fft2(a: &mut [C64], n: usize, inverse: bool) {
    a.par_chunks_mut(n).for_each(|row| fft(row, inverse));
    let mut col = vec![C64::default(); n];
    for c in 0..n {
        for r in 0..n {
            col[r] = a[r * n + c];
        }
        fft(&mut col, inverse);
        for r in 0..n {
            a[r * n + c] = col[r];
        }
    }
    if inverse {
        let s = 1.0 / (n * n) as f64;
        for v in a.iter_mut() {
            *v = C64::new(v.re * s, v.im * s);
        }
    }
}

/// The signed frequency of DFT bin `k` of `n` (cycles per `n` samples): `k` below `n / 2`,
/// `k − n` above it, 0 at the Nyquist bin (no real derivative).
pub(super) fn signed_frequency(k: usize, n: usize) -> f64 {
    if 2 * k == n {
        0.0
    } else if 2 * k < n {
        k as f64
    } else {
        k as f64 - n as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn direct_dft(x: &[C64], inverse: bool) -> Vec<C64> {
        let n = x.len();
        let sign = if inverse { 1.0 } else { -1.0 };
        (0..n)
            .map(|k| {
                x.iter().enumerate().fold(C64::default(), |acc, (j, &v)| {
                    let w = C64::cis(sign * 2.0 * std::f64::consts::PI * (j * k) as f64 / n as f64);
                    let p = v.mul(w);
                    C64::new(acc.re + p.re, acc.im + p.im)
                })
            })
            .collect()
    }

    #[test]
    fn fft_matches_the_direct_dft_for_power_of_two_and_other_lengths() {
        for n in [1usize, 2, 8, 12, 15, 64] {
            let x: Vec<C64> = (0..n)
                .map(|j| C64::new((j as f64 * 0.7).sin() + 0.1 * j as f64, (j as f64).cos()))
                .collect();
            for inverse in [false, true] {
                let want = direct_dft(&x, inverse);
                let mut got = x.clone();
                fft(&mut got, inverse);
                let err = got
                    .iter()
                    .zip(&want)
                    .map(|(a, b)| (a.re - b.re).hypot(a.im - b.im))
                    .fold(0.0, f64::max);
                assert!(
                    err < 1e-9 * n as f64,
                    "n = {n}, inverse {inverse}: error {err}"
                );
            }
        }
    }
}
