//! The blur across the light: the discrete Gaussian kernel (the exact solution of the
//! Laplacian's central differences), applied to a rectangle of the march's grid (light 1
//! beyond it) and to a soft read's square patch (its edge's values beyond it).

use rayon::prelude::*;

/// Kernel taps below this weight are dropped (and the rest renormalised, so a field of ones
/// stays ones): far below what thousands of steps could raise to an 8-bit level.
const KERNEL_CUTOFF: f64 = 1e-10;

/// The discrete Gaussian `e^-t I_n(t)` (I_n the modified Bessel function): the exact solution,
/// after a time t in nodes squared, of diffusion with the Laplacian's central differences, so
/// its variance is exactly t at any t, small or large. Taps `-r..=r`, centre at index r.
pub fn discrete_gaussian(t: f64) -> Vec<f64> {
    if t <= 0.0 {
        return vec![1.0];
    }
    let ln_half = (0.5 * t).ln();
    let tap = |n: usize| {
        // Sum over k of (t/2)^(2k+n) / (k! (k+n)!) e^-t, each term from the last in logs.
        let mut ln_term = n as f64 * ln_half - (1..=n).map(|i| (i as f64).ln()).sum::<f64>() - t;
        let mut sum = 0.0;
        for k in 0.. {
            let term = ln_term.exp();
            sum += term;
            if k as f64 > 0.5 * t && term < 1e-17 * sum.max(1e-300) {
                break;
            }
            ln_term += 2.0 * ln_half - ((k + 1) as f64).ln() - ((k + 1 + n) as f64).ln();
        }
        sum
    };
    let mut side = vec![tap(0)];
    loop {
        let w = tap(side.len());
        if w < KERNEL_CUTOFF || side.len() > 100_000 {
            break;
        }
        side.push(w);
    }
    let mut k: Vec<f64> = side.iter().rev().chain(&side[1..]).copied().collect();
    let total: f64 = k.iter().sum();
    k.iter_mut().for_each(|w| *w /= total);
    k
}

/// Blurs the nodes `[i0, i1) x [j0, j1)` of the row-major field `v` (rows of `nx`) by the
/// kernel along x, then along y, reading 1 beyond the rectangle (the light far from the box).
pub(super) fn blur_rect(
    v: &mut [f64],
    scratch: &mut [f64],
    nx: usize,
    r: [usize; 4],
    kern: &[f64],
) {
    let [i0, i1, j0, j1] = r;
    if i1 <= i0 || j1 <= j0 {
        return;
    }
    let rad = kern.len() / 2;
    let w = i1 - i0;
    // The kernel is symmetric: each pair of taps adds its weight times the two values it
    // takes, whole rows at a time.
    v[j0 * nx..j1 * nx].par_chunks_mut(nx).for_each_init(
        || vec![1.0f64; w + 2 * rad],
        |line, row| {
            line[rad..rad + w].copy_from_slice(&row[i0..i1]);
            let out = &mut row[i0..i1];
            let mid = kern[rad];
            out.iter_mut()
                .zip(&line[rad..rad + w])
                .for_each(|(o, x)| *o = mid * x);
            for (t, &kw) in kern.iter().enumerate().take(rad) {
                let (a, b) = (&line[t..t + w], &line[2 * rad - t..2 * rad - t + w]);
                out.iter_mut()
                    .zip(a.iter().zip(b))
                    .for_each(|(o, (x, y))| *o += kw * (x + y));
            }
        },
    );
    scratch[j0 * nx..j1 * nx].copy_from_slice(&v[j0 * nx..j1 * nx]);
    let src = &*scratch;
    let row_of = |jr: isize| -> Option<&[f64]> {
        (jr >= j0 as isize && jr < j1 as isize)
            .then(|| &src[jr as usize * nx + i0..jr as usize * nx + i1])
    };
    v[j0 * nx..j1 * nx]
        .par_chunks_mut(nx)
        .enumerate()
        .for_each(|(jj, row)| {
            let j = (j0 + jj) as isize;
            let out = &mut row[i0..i1];
            let mid = kern[rad];
            let centre = row_of(j).expect("the row itself is inside");
            out.iter_mut().zip(centre).for_each(|(o, x)| *o = mid * x);
            for (t, &kw) in kern.iter().enumerate().take(rad) {
                let off = (rad - t) as isize;
                match (row_of(j - off), row_of(j + off)) {
                    (Some(a), Some(b)) => out
                        .iter_mut()
                        .zip(a.iter().zip(b))
                        .for_each(|(o, (x, y))| *o += kw * (x + y)),
                    (Some(a), None) | (None, Some(a)) => out
                        .iter_mut()
                        .zip(a)
                        .for_each(|(o, x)| *o += kw * (x + 1.0)),
                    (None, None) => out.iter_mut().for_each(|o| *o += 2.0 * kw),
                }
            }
        });
}

/// Blurs the square `side x side` field `v` by `kern` along both axes, the edge's values taken
/// beyond it.
pub(super) fn blur_clamped(v: &mut [f64], tmp: &mut [f64], side: usize, kern: &[f64]) {
    if kern.len() == 1 {
        return;
    }
    let rad = kern.len() / 2;
    let at = |i: usize, k: usize| (i + k).saturating_sub(rad).min(side - 1);
    for j in 0..side {
        let row = &v[j * side..(j + 1) * side];
        for i in 0..side {
            tmp[j * side + i] = kern
                .iter()
                .enumerate()
                .map(|(k, w)| w * row[at(i, k)])
                .sum();
        }
    }
    for j in 0..side {
        for i in 0..side {
            v[j * side + i] = kern
                .iter()
                .enumerate()
                .map(|(k, w)| w * tmp[at(j, k) * side + i])
                .sum();
        }
    }
}
