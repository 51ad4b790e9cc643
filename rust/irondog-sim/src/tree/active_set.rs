//! The exact solve of the contact problem on a guessed active set: given the projected
//! Gauss–Seidel iterate of [`super::contact`], the linear system its active constraints would
//! satisfy at the solution, solved directly, and the check that its answer is the solution.
//!
//! # Conventions
//! - The problem is the solver's: A = J·M⁻¹·Jᵀ (`rows` × `rows`, row-major), the free velocity
//!   w (bias included), `contacts` contacts of three rows (normal, t₁, t₂) first, then one row
//!   per joint limit, and the Coulomb disc |λ_t| ≤ μ·λ_n.
//! - The guess, from the iterate: a contact with λ_n = 0 is open (its impulses zero); one with
//!   λ_n > 0 and λ_t strictly inside the disc sticks (its three velocities zero); one on the
//!   disc's edge slides (λ_t = μ·λ_n·s, s a unit direction, its normal velocity zero); with
//!   μ = 0 a pushing contact slides frictionless (λ_t = 0). A limit with λ > 0 is active (its
//!   velocity zero), else open.
//! - A sliding contact's friction rows solve λ_t = μ·λ_n·z/|z| with z = λ_t − ρ·u_t (u_t its
//!   slip velocity, ρ the inverse of its tangential block's mean diagonal): the sliding branch
//!   of Alart and Curnier's function, smooth where the answer slips slowly, unlike
//!   λ_t = −μ·λ_n·u_t/|u_t|. It is solved by Newton's method with a backtracking line search,
//!   at most [`NEWTON_STEPS`] steps, from the iterate's λ_t put on the disc's edge. It stops
//!   when a step is within the tolerance, or when F after a step is within [`SETTLED`] of the
//!   check's bounds (each zero-velocity row |F_r| ≤ SETTLED·`tolerance`·A_rr, each friction row
//!   |F_r| ≤ SETTLED·`tolerance`): near the answer Newton's error squares each step, so the
//!   step after that one would move λ by far less than the tolerance. When the line search
//!   finds no decrease (|F| at its rounding floor) the iterate goes to the check.
//! - The answer is accepted only if it satisfies every condition of the problem: the active
//!   normal and limit impulses ≥ 0, the sticking impulses inside the disc, each sliding
//!   contact's friction opposing its slip and within the tolerance of μ·λ_n·z/|z|, and every
//!   open row's velocity ≥ −`tolerance`·A_rr (the impulse that would remove the violation is
//!   within the solver's tolerance). It is then the solution to the tolerance, whatever the
//!   sweep order.
//! - A violation changes the guess: a pushing contact or limit whose impulse turns negative
//!   opens, except that a sticking contact slides first (its friction may be what pulls it:
//!   otherwise stick and open can alternate forever); a sticking contact outside the disc
//!   slides; a sliding contact whose slip runs along its friction sticks; an open contact that
//!   penetrates or an open limit overrun closes.
//! - The system (one equation and one unknown per row of each pushing contact and active
//!   limit) is solved by Gaussian elimination with partial pivoting, each zero-velocity row
//!   regularised by 1e-11·A_rr (dependent rows, e.g. the four corners of a box face on the rigid
//!   trunk, then have the minimum-norm answer); a pivot below 1e-15 of the largest entry rejects
//!   the guess, and the check above (with every zero-velocity row's |velocity| ≤
//!   `tolerance`·A_rr) judges the answer's accuracy.

use super::contact::MAX_ROWS;

/// The relative pivot below which the system counts as singular.
const PIVOT: f64 = 1e-15;
/// The regularisation of each zero-velocity row, relative to its A_rr: it makes dependent rows
/// (four corners of a box face on a rigid trunk) solvable, at the minimum-norm split of their
/// impulse in the limit, and moves the velocities by REGULARISATION·λ·A_rr, within the
/// check's tolerance·A_rr for impulses up to 10 N·s.
const REGULARISATION: f64 = 1e-11;
/// The most Newton steps on one guess.
const NEWTON_STEPS: usize = 12;
/// The most halvings of a Newton step.
const LINE_SEARCH: usize = 6;
/// The share of the check's bounds within which F stops Newton's method (module doc); below 1,
/// so that the zero-velocity rows' regularisation, up to REGULARISATION·λ·A_rr, stays inside
/// the check's bound.
const SETTLED: f64 = 0.1;
/// The most guesses one exact solve tries.
const GUESSES: usize = 6;

const _: () = assert!(MAX_ROWS <= 64, "a guess is a 64-bit row mask");

/// The contact problem of one solve (see the module doc).
pub(crate) struct Problem<'a> {
    /// A, row-major with stride `rows`.
    pub a: &'a [f64],
    /// The rows in the solve.
    pub rows: usize,
    /// The free velocities, bias included.
    pub w: &'a [f64; MAX_ROWS],
    /// The contacts (three rows each, first).
    pub contacts: usize,
    /// The friction coefficient.
    pub mu: f64,
    /// The solver's impulse tolerance (N·s, N·m·s).
    pub tolerance: f64,
}

/// An active-set guess: the rows whose velocity is zero (a sliding contact's normal row only)
/// and the sliding contacts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Guess {
    rows: u64,
    slide: u64,
}

/// The guess of an iterate (see the module doc).
pub(crate) fn guess(p: &Problem, lambda: &[f64; MAX_ROWS]) -> Guess {
    let mut g = Guess { rows: 0, slide: 0 };
    for i in 0..p.contacts {
        let (ln, la, lb) = (lambda[3 * i], lambda[3 * i + 1], lambda[3 * i + 2]);
        if ln <= 0.0 {
            continue;
        }
        g.rows |= 1 << (3 * i);
        let r = p.mu * ln;
        if p.mu > 0.0 && la * la + lb * lb < r * r * (1.0 - 1e-9) {
            g.rows |= 0b110 << (3 * i);
        } else {
            g.slide |= 1 << i;
        }
    }
    for r in 3 * p.contacts..p.rows {
        if lambda[r] > 0.0 {
            g.rows |= 1 << r;
        }
    }
    g
}

/// The exact solve's work arrays: the Newton Jacobian and A's block on the unknowns, `k` × `k`
/// row-major each (their first k² entries), written before they are read.
pub(crate) struct Work {
    jac: [f64; MAX_ROWS * MAX_ROWS],
    sub: [f64; MAX_ROWS * MAX_ROWS],
}

impl Work {
    /// Zeroed work arrays.
    pub(crate) const ZERO: Work = Work {
        jac: [0.0; MAX_ROWS * MAX_ROWS],
        sub: [0.0; MAX_ROWS * MAX_ROWS],
    };
}

/// The solution from the guess `g` of the iterate `lambda`, or `None` if no guess within
/// [`GUESSES`] is right (see the module doc).
pub(crate) fn solve(
    p: &Problem,
    g: Guess,
    lambda: &[f64; MAX_ROWS],
    work: &mut Work,
) -> Option<[f64; MAX_ROWS]> {
    let (mut g, mut start) = (g, *lambda);
    for _ in 0..GUESSES {
        let x = newton(p, g, &start, work)?;
        match check(p, g, &x) {
            Ok(()) => return Some(x),
            Err(Some(next)) => {
                g = next;
                start = x;
            }
            Err(None) => return None,
        }
    }
    None
}

/// A sliding contact's slip scale ρ, ẑ and |z| ([`System::direction`]).
type Slip = (f64, [f64; 2], f64);

/// The system of one guess on its `k` unknowns (rows `idx`, ascending): A's block `sub`, the
/// free velocities `w`, and each unknown's equation.
struct System<'a> {
    sub: &'a [f64],
    w: [f64; MAX_ROWS],
    /// Per unknown: `None` for a zero velocity, else `Some(e_a)` for a sliding contact's
    /// friction row, e_a the position of its t₁ row (t₂ at e_a + 1, the normal at e_a − 1).
    friction: [Option<usize>; MAX_ROWS],
    k: usize,
    mu: f64,
}

/// The impulses on the guess `g`, by Newton's method from `lambda`, or `None` if the system is
/// singular or a sliding contact's impulses do not settle in [`NEWTON_STEPS`].
fn newton(
    p: &Problem,
    g: Guess,
    lambda: &[f64; MAX_ROWS],
    work: &mut Work,
) -> Option<[f64; MAX_ROWS]> {
    let rows = p.rows;
    // The unknowns: each row of a pushing contact (its three impulses) and each active limit.
    let mut idx = [0usize; MAX_ROWS];
    let mut k = 0;
    for r in 0..rows {
        let pushing = r < 3 * p.contacts && g.rows >> (r - r % 3) & 1 == 1;
        if pushing || (r >= 3 * p.contacts && g.rows >> r & 1 == 1) {
            idx[k] = r;
            k += 1;
        }
    }
    if k == 0 {
        return Some([0.0; MAX_ROWS]);
    }
    let idx = &idx[..k];
    // The impulses of the unknowns `x`, on the problem's rows.
    let scatter = |x: &[f64; MAX_ROWS]| {
        let mut out = [0.0; MAX_ROWS];
        for (e, &re) in idx.iter().enumerate() {
            out[re] = x[e];
        }
        Some(out)
    };
    let Work { jac, sub } = work;
    for (e, &re) in idx.iter().enumerate() {
        let row = &p.a[re * rows..(re + 1) * rows];
        for (s, &ru) in sub[e * k..(e + 1) * k].iter_mut().zip(idx) {
            *s = row[ru];
        }
    }
    let mut sys = System {
        sub: &sub[..k * k],
        w: [0.0; MAX_ROWS],
        friction: [None; MAX_ROWS],
        k,
        mu: p.mu,
    };
    let mut x = [0.0; MAX_ROWS];
    for (e, &re) in idx.iter().enumerate() {
        sys.w[e] = p.w[re];
        x[e] = lambda[re];
        let contact = re / 3;
        if re < 3 * p.contacts && re % 3 != 0 && g.slide >> contact & 1 == 1 {
            sys.friction[e] = Some(e + 1 - re % 3);
        }
    }
    // A sliding contact starts on the disc's edge, along its iterate's friction.
    if p.mu > 0.0 {
        for e in 0..k {
            if sys.friction[e] == Some(e) {
                let norm = (x[e] * x[e] + x[e + 1] * x[e + 1]).sqrt();
                if norm.is_nan() || norm <= 0.0 {
                    return None;
                }
                let r = p.mu * x[e - 1].max(0.0) / norm;
                x[e] *= r;
                x[e + 1] *= r;
            }
        }
    }
    let sliding = g.slide != 0 && p.mu > 0.0;
    let (mut f, mut u) = ([0.0; MAX_ROWS], [0.0; MAX_ROWS]);
    let mut norm = sys.residual(&x, &mut u, &mut f)?;
    sys.jacobian(&x, &u, jac)?;
    let (mut dx, mut x_try) = ([0.0; MAX_ROWS], [0.0; MAX_ROWS]);
    for _ in 0..NEWTON_STEPS {
        dx[..k].copy_from_slice(&f[..k]);
        lu_solve(jac, &mut dx, k)?;
        let size = dx[..k].iter().fold(0.0f64, |m, d| m.max(d.abs()));
        if !sliding || size <= p.tolerance {
            // Linear (one step is the solution), or converged.
            for e in 0..k {
                x[e] -= dx[e];
            }
            return scatter(&x);
        }
        // Backtracking on |F|² (Armijo), halving the step at most LINE_SEARCH times.
        let mut t = 1.0;
        let mut accepted = None;
        for _ in 0..=LINE_SEARCH {
            for e in 0..k {
                x_try[e] = x[e] - t * dx[e];
            }
            if let Some(n) = sys.residual(&x_try, &mut u, &mut f)
                && n <= (1.0 - 1e-4 * t) * norm
            {
                accepted = Some(n);
                break;
            }
            t *= 0.5;
        }
        // No decrease: |F| is at its rounding floor (or the step is poor); `check` judges x.
        let Some(n) = accepted else {
            return scatter(&x);
        };
        norm = n;
        x[..k].copy_from_slice(&x_try[..k]);
        if sys.settled(&f, p.tolerance) {
            return scatter(&x);
        }
        sys.jacobian(&x, &u, jac)?;
    }
    None
}

impl System<'_> {
    /// The velocities A·x + w of the unknowns into `u` and F(x) into `f` (a zero velocity per
    /// row, regularised by REGULARISATION·A_rr·λ_r; a sliding contact's friction rows
    /// λ_t − μ·λ_n·ẑ = 0 with z = λ_t − ρ·u_t, ẑ = z/|z|); returns |F|², or `None` if a
    /// sliding contact's z is zero.
    fn residual(
        &self,
        x: &[f64; MAX_ROWS],
        u: &mut [f64; MAX_ROWS],
        f: &mut [f64; MAX_ROWS],
    ) -> Option<f64> {
        let k = self.k;
        for e in 0..k {
            u[e] = self.w[e] + dot(&self.sub[e * k..(e + 1) * k], &x[..k]);
        }
        for e in 0..k {
            let Some(ea) = self.friction[e] else {
                f[e] = u[e] + REGULARISATION * self.sub[e * k + e] * x[e];
                continue;
            };
            if self.mu == 0.0 {
                f[e] = x[e];
                continue;
            }
            if e != ea {
                // The t₂ row: done with its t₁ row.
                continue;
            }
            let (_, hat, _) = self.direction(x, u, ea)?;
            for c in 0..2 {
                f[e + c] = x[e + c] - self.mu * x[ea - 1] * hat[c];
            }
        }
        Some(f[..k].iter().map(|v| v * v).sum())
    }

    /// Whether F (`f`, from [`System::residual`]) is within [`SETTLED`] of the check's bounds
    /// (module doc).
    fn settled(&self, f: &[f64; MAX_ROWS], tolerance: f64) -> bool {
        let k = self.k;
        (0..k).all(|e| {
            let bound = match self.friction[e] {
                Some(_) => tolerance,
                None => tolerance * self.sub[e * k + e],
            };
            f[e].abs() <= SETTLED * bound
        })
    }

    /// The slip scale ρ (the inverse of the tangential block's mean diagonal), ẑ and |z| of
    /// the sliding contact whose t₁ row is at `ea`; `None` if z is zero.
    fn direction(&self, x: &[f64; MAX_ROWS], u: &[f64; MAX_ROWS], ea: usize) -> Option<Slip> {
        let (k, eb) = (self.k, ea + 1);
        let rho = 2.0 / (self.sub[ea * k + ea] + self.sub[eb * k + eb]);
        let (za, zb) = (x[ea] - rho * u[ea], x[eb] - rho * u[eb]);
        let size = (za * za + zb * zb).sqrt();
        if size.is_nan() || size <= 0.0 {
            return None;
        }
        Some((rho, [za / size, zb / size], size))
    }

    /// F's Jacobian at `x` (`u` its velocities from [`System::residual`]) into `jac`
    /// (row-major, k × k); `None` where [`System::residual`] is.
    fn jacobian(
        &self,
        x: &[f64; MAX_ROWS],
        u: &[f64; MAX_ROWS],
        jac: &mut [f64; MAX_ROWS * MAX_ROWS],
    ) -> Option<()> {
        let k = self.k;
        // The sliding contact of the last t₁ row and its (ρ, ẑ, |z|), for its t₂ row next.
        let mut last: Option<(usize, Slip)> = None;
        for e in 0..k {
            let out = &mut jac[e * k..(e + 1) * k];
            let Some(ea) = self.friction[e] else {
                out.copy_from_slice(&self.sub[e * k..(e + 1) * k]);
                out[e] += REGULARISATION * self.sub[e * k + e];
                continue;
            };
            if self.mu == 0.0 {
                out.fill(0.0);
                out[e] = 1.0;
                continue;
            }
            let (rho, hat, size) = match last {
                Some((a, d)) if a == ea => d,
                _ => {
                    let d = self.direction(x, u, ea)?;
                    last = Some((ea, d));
                    d
                }
            };
            let (eb, en, c) = (ea + 1, ea - 1, e - ea);
            // ∂ẑ_c/∂λ = (δ_cd − ẑ_c·ẑ_d)/|z| · ∂z_d/∂λ, ∂z_d/∂λ = e_(t_d) − ρ·A_(t_d),·
            let proj = [
                f64::from(u8::from(c == 0)) - hat[c] * hat[0],
                f64::from(u8::from(c == 1)) - hat[c] * hat[1],
            ];
            let (rowa, rowb) = (
                &self.sub[ea * k..(ea + 1) * k],
                &self.sub[eb * k..(eb + 1) * k],
            );
            let gain = self.mu * x[en] / size;
            let dz = |v: usize| -rho * (proj[0] * rowa[v] + proj[1] * rowb[v]);
            for (v, d) in out.iter_mut().enumerate() {
                *d = -gain * dz(v);
            }
            // The contact's own rows: the identity's terms (in the same order of operations).
            out[ea] = -gain * (dz(ea) + proj[0]);
            out[eb] = -gain * (dz(eb) + proj[1]);
            out[e] += 1.0;
            out[en] -= self.mu * hat[c];
        }
        Some(())
    }
}

/// ρ of contact `i`'s sliding equation: the inverse of its tangential block's mean diagonal,
/// so that ρ·u_t is an impulse (N·s).
fn slip_scale(p: &Problem, i: usize) -> f64 {
    let (ra, rb) = (3 * i + 1, 3 * i + 2);
    2.0 / (p.a[ra * p.rows + ra] + p.a[rb * p.rows + rb])
}

/// Whether sliding contact `i`'s friction impulse is within the tolerance of μ·λ_n·ẑ.
fn friction_ok(p: &Problem, x: &[f64; MAX_ROWS], i: usize) -> bool {
    let (rn, ra, rb) = (3 * i, 3 * i + 1, 3 * i + 2);
    if p.mu == 0.0 {
        return x[ra].abs() <= p.tolerance && x[rb].abs() <= p.tolerance;
    }
    let rho = slip_scale(p, i);
    let (za, zb) = (
        x[ra] - rho * velocity(p, x, ra),
        x[rb] - rho * velocity(p, x, rb),
    );
    let size = (za * za + zb * zb).sqrt();
    if size.is_nan() || size <= 0.0 {
        return false;
    }
    let r = p.mu * x[rn] / size;
    (x[ra] - r * za).abs() <= p.tolerance && (x[rb] - r * zb).abs() <= p.tolerance
}

/// The velocity of row `r` under the impulses `x`, A·x + w.
pub(crate) fn velocity(p: &Problem, x: &[f64; MAX_ROWS], r: usize) -> f64 {
    p.w[r] + dot(&p.a[r * p.rows..(r + 1) * p.rows], &x[..p.rows])
}

/// Σ aᵢ·bᵢ over the shorter of the two, in four interleaved partial sums (i mod 4) added
/// pairwise at the end: a fixed order, so the same inputs give the same bits, and four
/// independent additions in flight instead of one chain.
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut s = [0.0; 4];
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for i in 0..4 {
            s[i] += x[i] * y[i];
        }
    }
    for (i, (x, y)) in ra.iter().zip(rb).enumerate() {
        s[i] += x * y;
    }
    (s[0] + s[1]) + (s[2] + s[3])
}

/// Solve S·y = b in place (S row-major k × k, overwritten; `b` becomes y) by Gaussian
/// elimination with partial pivoting, rows swapped in place; `None` if a pivot is below
/// [`PIVOT`] of S's largest entry.
fn lu_solve(s: &mut [f64; MAX_ROWS * MAX_ROWS], b: &mut [f64; MAX_ROWS], k: usize) -> Option<()> {
    let s = &mut s[..k * k];
    let scale = s.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    for c in 0..k {
        let mut best = c;
        for r in c + 1..k {
            if s[r * k + c].abs() > s[best * k + c].abs() {
                best = r;
            }
        }
        if best != c {
            let (top, bottom) = s.split_at_mut(best * k);
            top[c * k..(c + 1) * k].swap_with_slice(&mut bottom[..k]);
            b.swap(c, best);
        }
        let (top, bottom) = s.split_at_mut((c + 1) * k);
        let pivot_row = &top[c * k + c..];
        let piv = pivot_row[0];
        if piv.is_nan() || piv.abs() <= PIVOT * scale {
            return None;
        }
        let (inv, bc) = (1.0 / piv, b[c]);
        for (row, br) in bottom.chunks_exact_mut(k).zip(&mut b[c + 1..k]) {
            let row = &mut row[c..];
            let f = row[0] * inv;
            if f != 0.0 {
                for (v, pv) in row[1..].iter_mut().zip(&pivot_row[1..]) {
                    *v -= f * pv;
                }
                *br -= f * bc;
            }
        }
    }
    for c in (0..k).rev() {
        let row = &s[c * k..(c + 1) * k];
        let mut v = b[c];
        for (a, ym) in row[c + 1..].iter().zip(&b[c + 1..k]) {
            v -= a * ym;
        }
        b[c] = v / row[c];
    }
    Some(())
}

/// `Ok` if `x`, solved on `g`, satisfies every condition of the problem, its zero-velocity
/// rows to `tolerance`·A_rr; else `Err` with the next guess (see the module doc), or
/// `Err(None)` if the guess holds but the answer is not accurate.
fn check(p: &Problem, g: Guess, x: &[f64; MAX_ROWS]) -> Result<(), Option<Guess>> {
    let open_ok = |r: usize| velocity(p, x, r) >= -p.tolerance * p.a[r * p.rows + r];
    let closed_ok = |r: usize| velocity(p, x, r).abs() <= p.tolerance * p.a[r * p.rows + r];
    let mut next = g;
    for i in 0..p.contacts {
        let rn = 3 * i;
        let three = 0b111u64 << rn;
        if g.rows >> rn & 1 == 0 {
            if !open_ok(rn) {
                // It closes sticking, or frictionless (sliding) with μ = 0.
                if p.mu > 0.0 {
                    next.rows |= three;
                } else {
                    next.rows |= 1 << rn;
                    next.slide |= 1 << i;
                }
            }
            continue;
        }
        let (ln, la, lb) = (x[rn], x[rn + 1], x[rn + 2]);
        if ln < 0.0 && g.slide >> i & 1 == 0 && p.mu > 0.0 {
            // A sticking contact that pulls slides first: its friction may be what pulls.
            next.rows = next.rows & !three | 1 << rn;
            next.slide |= 1 << i;
        } else if ln < 0.0 {
            next.rows &= !three;
            next.slide &= !(1 << i);
        } else if g.slide >> i & 1 == 1 && p.mu > 0.0 && ln > 0.0 {
            // Friction must oppose the slip: a slip along it (beyond the tolerance) sticks.
            let along = velocity(p, x, rn + 1) * la + velocity(p, x, rn + 2) * lb;
            if along > p.tolerance * (la * la + lb * lb).sqrt() / slip_scale(p, i) {
                next.rows |= three;
                next.slide &= !(1 << i);
            }
        } else if g.slide >> i & 1 == 0 && (la * la + lb * lb).sqrt() > p.mu * ln + p.tolerance {
            next.rows = next.rows & !three | 1 << rn;
            next.slide |= 1 << i;
        }
    }
    for r in 3 * p.contacts..p.rows {
        if g.rows >> r & 1 == 1 {
            if x[r] < 0.0 {
                next.rows &= !(1 << r);
            }
        } else if !open_ok(r) {
            next.rows |= 1 << r;
        }
    }
    if next != g {
        return Err(Some(next));
    }
    // The guess holds: the answer must also be accurate.
    let accurate = (0..p.rows).all(|r| g.rows >> r & 1 == 0 || closed_ok(r))
        && (0..p.contacts).all(|i| g.slide >> i & 1 == 0 || friction_ok(p, x, i));
    if accurate { Ok(()) } else { Err(None) }
}
