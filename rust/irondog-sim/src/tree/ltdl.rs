//! The sparse LᵀDL factorisation of a joint-space mass matrix along the tree's DoF parent
//! array, and the solve (Featherstone, *Rigid Body Dynamics Algorithms*, §6.5, tables 6.3–6.4).
//!
//! M = Lᵀ·D·L with L unit lower triangular and D diagonal. Because λ(i) < i and L keeps the
//! branch-induced sparsity of M, the factorisation touches only the entries (i, j) with j an
//! ancestor of i: no fill-in, no pivoting, in place, no heap.
//!
//! The factorisation and the solve have a fast path for the robot's own λ ([`FLOATING_LEGS`]:
//! the six trunk DoFs as a chain, then four chains of three joints on the last trunk DoF): the
//! same operations with each row's ancestors as constants (the factors are the general path's,
//! bit for bit; the solve sums its 99 entries of L each way in another order and multiplies by a
//! stored 1/D), in place of following λ entry by entry. Any other λ takes the general path.

use super::model::{BASE_DOFS, GenMat, GenVec, NV};
use crate::error::{Error, Result};

/// The tree's DoF parent array (`TreeModel::dof_parent`): the trunk's six DoFs as a chain and
/// each leg's coxa, femur and knee as a chain on the last trunk DoF.
pub const FLOATING_LEGS: [Option<usize>; NV] = {
    let mut p = [None; NV];
    let mut i = 1;
    while i < NV {
        p[i] = Some(if i < BASE_DOFS {
            i - 1
        } else if (i - BASE_DOFS).is_multiple_of(3) {
            BASE_DOFS - 1
        } else {
            i - 1
        });
        i += 1;
    }
    p
};

/// The factors of M = Lᵀ·D·L: the strict lower triangle of `l` is L (the unit diagonal is
/// implied) and its diagonal is D.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ltdl {
    /// L below the diagonal, D on it; above the diagonal is not used.
    pub l: GenMat,
    /// The DoF parent array the factors follow.
    pub parent: [Option<usize>; NV],
    /// 1/D.
    inv_d: GenVec,
    /// Whether `parent` is [`FLOATING_LEGS`] (the fast paths).
    floating_legs: bool,
}

impl Ltdl {
    /// The factors of the identity matrix (L = I, D = I) along [`FLOATING_LEGS`]: a buffer for
    /// [`Ltdl::factor_in_place`].
    pub const IDENTITY: Ltdl = {
        let mut l = [[0.0; NV]; NV];
        let mut i = 0;
        while i < NV {
            l[i][i] = 1.0;
            i += 1;
        }
        Ltdl {
            l,
            parent: FLOATING_LEGS,
            inv_d: [1.0; NV],
            floating_legs: true,
        }
    };

    /// Factorise `m` along the DoF parent array `parent` (λ(i) < i). Only the lower triangle's
    /// ancestor entries of `m` are read. An error if a pivot is not positive (M not positive
    /// definite).
    pub fn factor(m: &GenMat, parent: &[Option<usize>; NV]) -> Result<Ltdl> {
        let mut f = Ltdl {
            l: *m,
            ..Ltdl::IDENTITY
        };
        f.factor_in_place(parent)?;
        Ok(f)
    }

    /// Factorise the matrix held in [`Ltdl::l`] (its lower triangle's ancestor entries) along
    /// `parent`, in place: [`Ltdl::factor`] without copying the matrix in and the factors out.
    /// On an error the factors are not usable.
    pub fn factor_in_place(&mut self, parent: &[Option<usize>; NV]) -> Result<()> {
        self.floating_legs = *parent == FLOATING_LEGS;
        self.parent = *parent;
        if self.floating_legs {
            factor_floating_legs(&mut self.l)?;
        } else {
            factor_general(&mut self.l, parent)?;
        }
        for (i, d) in self.inv_d.iter_mut().enumerate() {
            *d = 1.0 / self.l[i][i];
        }
        Ok(())
    }

    /// Solve M·x = b: [`Ltdl::finish`] of [`Ltdl::half_solve`].
    pub fn solve(&self, b: &GenVec) -> GenVec {
        self.finish(&self.half_solve(b))
    }

    /// y = L⁻ᵀ·b, the first half of a solve: M⁻¹·b = L⁻¹·D⁻¹·y ([`Ltdl::finish`]), and
    /// bᵀ·M⁻¹·c = yᵀ·D⁻¹·z for z = L⁻ᵀ·c ([`Ltdl::inverse_d`]). With λ = [`FLOATING_LEGS`] a
    /// leg whose three entries of b are zero is skipped: its entries of y stay zero (y has the
    /// support of b and its ancestors).
    pub fn half_solve(&self, b: &GenVec) -> GenVec {
        let mut x = *b;
        self.half_solve_in_place(&mut x);
        x
    }

    /// [`Ltdl::half_solve`] in place: `x` holds b and becomes y.
    pub fn half_solve_in_place(&self, x: &mut GenVec) {
        if self.floating_legs {
            const T: usize = BASE_DOFS;
            let l = &self.l;
            for leg in 0..4 {
                let (c, f, k) = (T + 3 * leg, T + 3 * leg + 1, T + 3 * leg + 2);
                if x[c] == 0.0 && x[f] == 0.0 && x[k] == 0.0 {
                    continue;
                }
                let xk = x[k];
                x[f] -= l[k][f] * xk;
                let xf = x[f];
                x[c] -= l[k][c] * xk + l[f][c] * xf;
                let xc = x[c];
                let (lk, lf, lc) = (&l[k], &l[f], &l[c]);
                for j in 0..T {
                    x[j] -= lk[j] * xk + lf[j] * xf + lc[j] * xc;
                }
            }
            for i in (1..T).rev() {
                let xi = x[i];
                let li = &l[i];
                for j in 0..i {
                    x[j] -= li[j] * xi;
                }
            }
            return;
        }
        for i in (0..NV).rev() {
            let mut j = self.parent[i];
            while let Some(jj) = j {
                x[jj] -= self.l[i][jj] * x[i];
                j = self.parent[jj];
            }
        }
    }

    /// x = L⁻¹·D⁻¹·y, the second half of a solve (see [`Ltdl::half_solve`]).
    pub fn finish(&self, y: &GenVec) -> GenVec {
        let mut x: GenVec = std::array::from_fn(|i| y[i] * self.inv_d[i]);
        if self.floating_legs {
            const T: usize = BASE_DOFS;
            let l = &self.l;
            for i in 1..T {
                let li = &l[i];
                let mut s = 0.0;
                for j in 0..i {
                    s += li[j] * x[j];
                }
                x[i] -= s;
            }
            let base: [f64; T] = std::array::from_fn(|j| x[j]);
            for leg in 0..4 {
                let (c, f, k) = (T + 3 * leg, T + 3 * leg + 1, T + 3 * leg + 2);
                let (mut sc, mut sf, mut sk) = (0.0, 0.0, 0.0);
                for j in 0..T {
                    sc += l[c][j] * base[j];
                    sf += l[f][j] * base[j];
                    sk += l[k][j] * base[j];
                }
                x[c] -= sc;
                x[f] -= sf + l[f][c] * x[c];
                x[k] -= sk + l[k][c] * x[c] + l[k][f] * x[f];
            }
            return x;
        }
        for i in 0..NV {
            let mut j = self.parent[i];
            while let Some(jj) = j {
                x[i] -= self.l[i][jj] * x[jj];
                j = self.parent[jj];
            }
        }
        x
    }

    /// 1/D, the diagonal of D⁻¹.
    pub fn inverse_d(&self) -> &GenVec {
        &self.inv_d
    }

    /// Whether the factors follow λ = [`FLOATING_LEGS`], where [`Ltdl::half_solve`] keeps a
    /// right-hand side's legs apart.
    pub fn is_floating_legs(&self) -> bool {
        self.floating_legs
    }
}

fn pivot_error(k: usize, hkk: f64) -> Error {
    Error::Unstable {
        message: format!("mass matrix pivot {k} is {hkk}, not positive"),
    }
}

/// Table 6.3 in place along any λ.
fn factor_general(h: &mut GenMat, parent: &[Option<usize>; NV]) -> Result<()> {
    for k in (0..NV).rev() {
        let hkk = h[k][k];
        if !(hkk.is_finite() && hkk > 0.0) {
            return Err(pivot_error(k, hkk));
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
    Ok(())
}

/// Row k's step of table 6.3 when its ancestors are `anc` (nearest first; the ancestors of
/// `anc[m]` are `anc[m + 1..]`, as on a chain).
#[inline(always)]
fn eliminate<const A: usize>(h: &mut GenMat, k: usize, anc: [usize; A]) -> Result<()> {
    let hkk = h[k][k];
    if !(hkk.is_finite() && hkk > 0.0) {
        return Err(pivot_error(k, hkk));
    }
    for m in 0..A {
        let i = anc[m];
        let a = h[k][i] / hkk;
        for &j in &anc[m..] {
            h[i][j] -= a * h[k][j];
        }
        h[k][i] = a;
    }
    Ok(())
}

/// Table 6.3 for λ = [`FLOATING_LEGS`], rows in the same order (the legs from the last, each
/// knee, femur, coxa; then the trunk), with each row's ancestors as constants.
fn factor_floating_legs(h: &mut GenMat) -> Result<()> {
    const T: usize = BASE_DOFS;
    for leg in (0..4).rev() {
        let (c, f, k) = (T + 3 * leg, T + 3 * leg + 1, T + 3 * leg + 2);
        eliminate(h, k, [f, c, 5, 4, 3, 2, 1, 0])?;
        eliminate(h, f, [c, 5, 4, 3, 2, 1, 0])?;
        eliminate(h, c, [5, 4, 3, 2, 1, 0])?;
    }
    eliminate(h, 5, [4, 3, 2, 1, 0])?;
    eliminate(h, 4, [3, 2, 1, 0])?;
    eliminate(h, 3, [2, 1, 0])?;
    eliminate(h, 2, [1, 0])?;
    eliminate(h, 1, [0])?;
    eliminate(h, 0, [])
}
