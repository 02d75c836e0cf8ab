//! The matrices of a step: the mass matrix, diagonal or dense; the damping by its non-zero
//! entries; and the dense product that sums rows side by side.

// The lane loops `for q in 0..W` index several arrays by the same lane.
#![allow(clippy::needless_range_loop)]

use super::*;

/// The rows of `P` that [`WilsonTheta::step`] sums side by side: five independent chains of
/// additions hide an addition's latency, and five divide the truck's 15 DOFs.
const ROW_BLOCK: usize = 5;

/// `out = A x` for the square row-major matrix `a` (`n = x.len()`) and every lane, in blocks
/// of [`ROW_BLOCK`] rows and the rest one by one, each sum taken in column order.
#[inline(always)]
pub(super) fn matrix_times<const W: usize>(a: &[f64], x: &[Lane<W>], out: &mut [Lane<W>]) {
    let n = x.len();
    let blocks = n / ROW_BLOCK;
    for (ys, rows) in out[..blocks * ROW_BLOCK]
        .chunks_exact_mut(ROW_BLOCK)
        .zip(a.chunks_exact(n * ROW_BLOCK))
    {
        rows_times::<W, ROW_BLOCK>(rows, x, ys);
    }
    for (y, row) in out[blocks * ROW_BLOCK..n]
        .chunks_exact_mut(1)
        .zip(a[blocks * ROW_BLOCK * n..].chunks_exact(n))
    {
        rows_times::<W, 1>(row, x, y);
    }
}

/// `out[r] = Σ_k rows[r·n + k] · x[k]` for the `R` rows of `rows` (row-major, `n = x.len()`
/// columns) and every lane, each sum taken in column order.
#[inline(always)]
fn rows_times<const W: usize, const R: usize>(rows: &[f64], x: &[Lane<W>], out: &mut [Lane<W>]) {
    let n = x.len();
    let (rows, out) = (&rows[..R * n], &mut out[..R]);
    let mut sums = [[0.0; W]; R];
    for (k, xk) in x.iter().enumerate() {
        for r in 0..R {
            let p = rows[r * n + k];
            for q in 0..W {
                sums[r][q] += p * xk[q];
            }
        }
    }
    out.copy_from_slice(&sums);
}

/// A mass matrix, diagonal for lumped masses.
#[derive(Debug, Clone, PartialEq)]
pub(super) enum MassMatrix {
    Diagonal(Vec<f64>),
    /// Row-major n×n.
    Dense(Vec<f64>),
}

/// A matrix stored as its non-zero entries row by row.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct SparseRows {
    /// Row `i` holds `entries[starts[i]..starts[i + 1]]`.
    starts: Vec<usize>,
    entries: Vec<(usize, f64)>,
}

impl SparseRows {
    pub(super) fn new(a: &DMatrix<f64>) -> Self {
        let mut starts = vec![0];
        let mut entries = Vec::new();
        for i in 0..a.nrows() {
            entries.extend((0..a.ncols()).filter(|&j| a[(i, j)] != 0.0).map(|j| (j, a[(i, j)])));
            starts.push(entries.len());
        }
        Self { starts, entries }
    }

    /// Row `i`'s non-zero entries, (column, value).
    #[inline]
    pub(super) fn row(&self, i: usize) -> &[(usize, f64)] {
        &self.entries[self.starts[i]..self.starts[i + 1]]
    }
}
