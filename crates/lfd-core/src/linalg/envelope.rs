//! Cholesky factor of a symmetric matrix stored by its envelope (profile): row `i` keeps the
//! columns `first[i] ..= i`. Fill-in of a Cholesky factor stays inside the envelope, so a
//! matrix whose entries vanish away from the diagonal — a narrow kernel's Gram matrix with its
//! points ordered by coordinate — factors in `Σ_i len_i² / 2` multiply-adds instead of `n³/6`.

use super::small::dot;

/// The lower triangle of a symmetric matrix, row by row inside its envelope; factored in place.
#[derive(Clone, Debug)]
pub struct Envelope {
    /// First stored column of each row (non-decreasing, `first[i] <= i`).
    first: Vec<usize>,
    /// Where row `i`'s entries start in `values`.
    offsets: Vec<usize>,
    values: Vec<f64>,
}

impl Envelope {
    /// An all-zero matrix with envelope `first` (`first[i] <= i`, non-decreasing).
    pub fn zeros(first: Vec<usize>) -> Self {
        debug_assert!(first.iter().enumerate().all(|(i, &f)| f <= i));
        debug_assert!(first.windows(2).all(|w| w[0] <= w[1]));
        let mut offsets = Vec::with_capacity(first.len() + 1);
        let mut total = 0;
        for (i, &f) in first.iter().enumerate() {
            offsets.push(total);
            total += i + 1 - f;
        }
        offsets.push(total);
        Envelope {
            first,
            offsets,
            values: vec![0.0; total],
        }
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.first.len()
    }

    /// Whether the matrix has no rows.
    pub fn is_empty(&self) -> bool {
        self.first.is_empty()
    }

    /// First stored column of row `i`.
    pub fn first(&self, i: usize) -> usize {
        self.first[i]
    }

    /// Row `i`'s stored entries, columns `first(i) ..= i`.
    pub fn row_mut(&mut self, i: usize) -> &mut [f64] {
        &mut self.values[self.offsets[i]..self.offsets[i + 1]]
    }

    fn row(&self, i: usize) -> &[f64] {
        &self.values[self.offsets[i]..self.offsets[i + 1]]
    }

    /// Multiply-adds of a Cholesky factor of a matrix with envelope `first`.
    pub fn factor_cost(first: &[usize]) -> f64 {
        first
            .iter()
            .enumerate()
            .map(|(i, &f)| {
                let len = (i + 1 - f) as f64;
                len * len / 2.0
            })
            .sum()
    }

    /// Replaces the matrix by its Cholesky factor `L` (`A = L Lᵀ`); `Err(row)` names the first
    /// row whose pivot was not positive.
    pub fn factor_in_place(&mut self) -> Result<(), usize> {
        for i in 0..self.len() {
            let fi = self.first[i];
            let (head, tail) = self.values.split_at_mut(self.offsets[i]);
            let row_i = &mut tail[..i + 1 - fi];
            for j in fi..=i {
                let fj = self.first[j];
                let start = fi.max(fj);
                let s = if j < i {
                    let row_j = &head[self.offsets[j]..self.offsets[j + 1]];
                    row_i[j - fi] - dot(&row_i[start - fi..j - fi], &row_j[start - fj..j - fj])
                } else {
                    let own = &row_i[start - fi..i - fi];
                    row_i[i - fi] - dot(own, own)
                };
                if j < i {
                    let pivot = head[self.offsets[j + 1] - 1];
                    row_i[j - fi] = s / pivot;
                } else if s > 0.0 && s.is_finite() {
                    row_i[i - fi] = s.sqrt();
                } else {
                    return Err(i);
                }
            }
        }
        Ok(())
    }

    /// `A^-1 x` in place, after [`Envelope::factor_in_place`].
    pub fn solve_in_place(&self, x: &mut [f64]) {
        let n = self.len();
        for i in 0..n {
            let fi = self.first[i];
            let row = self.row(i);
            x[i] = (x[i] - dot(&row[..i - fi], &x[fi..i])) / row[i - fi];
        }
        for i in (0..n).rev() {
            let fi = self.first[i];
            let row = self.row(i);
            x[i] /= row[i - fi];
            let xi = x[i];
            for (xk, l) in x[fi..i].iter_mut().zip(&row[..i - fi]) {
                *xk -= l * xi;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn envelope_factor_solves_a_banded_system() {
        // tridiagonal plus a denser tail: first = [0,0,1,1,1,3]
        let first = vec![0, 0, 1, 1, 1, 3];
        let n = first.len();
        let dense = |i: usize, j: usize| -> f64 {
            let (r, c) = if i >= j { (i, j) } else { (j, i) };
            if c < first[r] {
                0.0
            } else if r == c {
                4.0 + r as f64
            } else {
                1.0 / (1.0 + (r - c) as f64)
            }
        };
        let mut env = Envelope::zeros(first.clone());
        for i in 0..n {
            let fi = env.first(i);
            for (k, v) in env.row_mut(i).iter_mut().enumerate() {
                *v = dense(i, fi + k);
            }
        }
        env.factor_in_place().expect("spd");
        let b: Vec<f64> = (0..n).map(|i| (i as f64).sin() + 2.0).collect();
        let mut x = b.clone();
        env.solve_in_place(&mut x);
        for i in 0..n {
            let ax: f64 = (0..n).map(|j| dense(i, j) * x[j]).sum();
            assert!((ax - b[i]).abs() < 1e-13, "row {i}: {ax} vs {}", b[i]);
        }
    }

    #[test]
    fn an_indefinite_matrix_names_its_row() {
        let mut env = Envelope::zeros(vec![0, 0]);
        env.row_mut(0)[0] = 1.0;
        env.row_mut(1).copy_from_slice(&[2.0, 1.0]);
        assert_eq!(env.factor_in_place(), Err(1));
    }
}
