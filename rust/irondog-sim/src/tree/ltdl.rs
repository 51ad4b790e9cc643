//! The sparse LᵀDL factorisation of a joint-space mass matrix along the tree's DoF parent
//! array, and the solve (Featherstone, *Rigid Body Dynamics Algorithms*, §6.5, tables 6.3–6.4).
//!
//! M = Lᵀ·D·L with L unit lower triangular and D diagonal. Because λ(i) < i and L keeps the
//! branch-induced sparsity of M, the factorisation touches only the entries (i, j) with j an
//! ancestor of i: no fill-in, no pivoting, in place, no heap.

use super::model::{GenMat, GenVec, NV};
use crate::error::{Error, Result};

/// The factors of M = Lᵀ·D·L: the strict lower triangle of `l` is L (the unit diagonal is
/// implied) and its diagonal is D.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ltdl {
    /// L below the diagonal, D on it; above the diagonal is not used.
    pub l: GenMat,
    /// The DoF parent array the factors follow.
    pub parent: [Option<usize>; NV],
}

impl Ltdl {
    /// Factorise `m` along the DoF parent array `parent` (λ(i) < i). Only the lower triangle's
    /// ancestor entries of `m` are read. An error if a pivot is not positive (M not positive
    /// definite).
    pub fn factor(m: &GenMat, parent: &[Option<usize>; NV]) -> Result<Ltdl> {
        let mut h = *m;
        for k in (0..NV).rev() {
            let hkk = h[k][k];
            if !(hkk.is_finite() && hkk > 0.0) {
                return Err(Error::Unstable {
                    message: format!("mass matrix pivot {k} is {hkk}, not positive"),
                });
            }
            let mut i = parent[k];
            while let Some(ii) = i {
                let a = h[k][ii] / hkk;
                let mut j = Some(ii);
                while let Some(jj) = j {
                    h[ii][jj] -= a * h[k][jj];
                    j = parent[jj];
                }
                h[k][ii] = a;
                i = parent[ii];
            }
        }
        Ok(Ltdl {
            l: h,
            parent: *parent,
        })
    }

    /// Solve M·x = b.
    pub fn solve(&self, b: &GenVec) -> GenVec {
        let mut x = *b;
        // Lᵀ·y = b.
        for i in (0..NV).rev() {
            let mut j = self.parent[i];
            while let Some(jj) = j {
                x[jj] -= self.l[i][jj] * x[i];
                j = self.parent[jj];
            }
        }
        for (i, xi) in x.iter_mut().enumerate() {
            *xi /= self.l[i][i];
        }
        // L·x = y.
        for i in 0..NV {
            let mut j = self.parent[i];
            while let Some(jj) = j {
                x[i] -= self.l[i][jj] * x[jj];
                j = self.parent[jj];
            }
        }
        x
    }
}
