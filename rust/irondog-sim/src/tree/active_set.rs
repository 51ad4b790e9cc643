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
//!   at most [`NEWTON_STEPS`] steps, from the iterate's λ_t put on the disc's edge; when the
//!   line search finds no decrease (|F| at its rounding floor) the iterate goes to the check.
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

/// The solution from the guess `g` of the iterate `lambda`, or `None` if no guess within
/// [`GUESSES`] is right (see the module doc); `work` holds the Newton Jacobian.
pub(crate) fn solve(
    p: &Problem,
    g: Guess,
    lambda: &[f64; MAX_ROWS],
    work: &mut [f64; MAX_ROWS * MAX_ROWS],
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

/// The impulses on the guess `g`, by Newton's method from `lambda`, or `None` if the system is
/// singular or a sliding contact's impulses do not settle in [`NEWTON_STEPS`].
fn newton(
    p: &Problem,
    g: Guess,
    lambda: &[f64; MAX_ROWS],
    jac: &mut [f64; MAX_ROWS * MAX_ROWS],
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
    let mut x = [0.0; MAX_ROWS];
    if k == 0 {
        return Some(x);
    }
    for &r in &idx[..k] {
        x[r] = lambda[r];
    }
    // A sliding contact starts on the disc's edge, along its iterate's friction.
    for i in 0..p.contacts {
        if g.slide >> i & 1 == 1 && p.mu > 0.0 {
            let (ra, rb) = (3 * i + 1, 3 * i + 2);
            let norm = (x[ra] * x[ra] + x[rb] * x[rb]).sqrt();
            if norm.is_nan() || norm <= 0.0 {
                return None;
            }
            let r = p.mu * x[3 * i].max(0.0) / norm;
            x[ra] *= r;
            x[rb] *= r;
        }
    }
    let sliding = g.slide != 0 && p.mu > 0.0;
    let idx = &idx[..k];
    let mut f = [0.0; MAX_ROWS];
    let mut norm = system(p, g, idx, &x, Some(jac), &mut f)?;
    for _ in 0..NEWTON_STEPS {
        let mut rhs = f;
        let dx = lu_solve(jac, &mut rhs, k)?;
        let size = dx[..k].iter().fold(0.0f64, |m, d| m.max(d.abs()));
        if !sliding || size <= p.tolerance {
            // Linear (one step is the solution), or converged.
            for (u, &ru) in idx.iter().enumerate() {
                x[ru] -= dx[u];
            }
            return Some(x);
        }
        // Backtracking on |F|² (Armijo), halving the step at most LINE_SEARCH times.
        let mut t = 1.0;
        let mut x_try = x;
        let mut accepted = None;
        for _ in 0..=LINE_SEARCH {
            for (u, &ru) in idx.iter().enumerate() {
                x_try[ru] = x[ru] - t * dx[u];
            }
            if let Some(n) = system(p, g, idx, &x_try, None, &mut f)
                && n <= (1.0 - 1e-4 * t) * norm
            {
                accepted = Some(n);
                break;
            }
            t *= 0.5;
        }
        // No decrease: |F| is at its rounding floor (or the step is poor); `check` judges x.
        let Some(n) = accepted else {
            return Some(x);
        };
        norm = n;
        x = x_try;
        system(p, g, idx, &x, Some(jac), &mut f)?;
    }
    None
}

/// F(x) of the guess `g` on the unknowns `idx` (a zero velocity per row, a sliding contact's
/// friction rows λ_t − μ·λ_n·ẑ = 0 with z = λ_t − ρ·u_t, ẑ = z/|z|) into `f`, its Jacobian
/// into `jac` if given (row-major, `idx.len()` square); returns |F|², or `None` if a sliding
/// contact's z is zero.
fn system(
    p: &Problem,
    g: Guess,
    idx: &[usize],
    x: &[f64; MAX_ROWS],
    mut jac: Option<&mut [f64; MAX_ROWS * MAX_ROWS]>,
    f: &mut [f64; MAX_ROWS],
) -> Option<f64> {
    let (rows, k) = (p.rows, idx.len());
    for (e, &re) in idx.iter().enumerate() {
        let contact = re / 3;
        let friction = re < 3 * p.contacts && re % 3 != 0 && g.slide >> contact & 1 == 1;
        if !friction {
            // A zero velocity, regularised by REGULARISATION·A_rr·λ_r.
            let arow = &p.a[re * rows..(re + 1) * rows];
            let soft = REGULARISATION * arow[re];
            f[e] = velocity(p, x, re) + soft * x[re];
            if let Some(jac) = jac.as_deref_mut() {
                for (u, &ru) in idx.iter().enumerate() {
                    jac[e * k + u] = arow[ru];
                }
                jac[e * k + e] += soft;
            }
            continue;
        }
        if p.mu == 0.0 {
            f[e] = x[re];
            if let Some(jac) = jac.as_deref_mut() {
                for (u, &ru) in idx.iter().enumerate() {
                    jac[e * k + u] = if ru == re { 1.0 } else { 0.0 };
                }
            }
            continue;
        }
        let (rn, ra, rb) = (3 * contact, 3 * contact + 1, 3 * contact + 2);
        let rho = slip_scale(p, contact);
        let (za, zb) = (
            x[ra] - rho * velocity(p, x, ra),
            x[rb] - rho * velocity(p, x, rb),
        );
        let size = (za * za + zb * zb).sqrt();
        if size.is_nan() || size <= 0.0 {
            return None;
        }
        let hat = [za / size, zb / size];
        let c = if re == ra { 0 } else { 1 };
        let ln = x[rn];
        f[e] = x[re] - p.mu * ln * hat[c];
        let Some(jac) = jac.as_deref_mut() else {
            continue;
        };
        // ∂ẑ_c/∂λ = (δ_cd − ẑ_c·ẑ_d)/|z| · ∂z_d/∂λ, ∂z_d/∂λ = e_(t_d) − ρ·A_(t_d),·
        let proj = [
            f64::from(u8::from(c == 0)) - hat[c] * hat[0],
            f64::from(u8::from(c == 1)) - hat[c] * hat[1],
        ];
        let (rowa, rowb) = (
            &p.a[ra * rows..(ra + 1) * rows],
            &p.a[rb * rows..(rb + 1) * rows],
        );
        let gain = p.mu * ln / size;
        for (u, &ru) in idx.iter().enumerate() {
            let mut dz = -rho * (proj[0] * rowa[ru] + proj[1] * rowb[ru]);
            if ru == ra {
                dz += proj[0];
            }
            if ru == rb {
                dz += proj[1];
            }
            let mut d = -gain * dz;
            if ru == re {
                d += 1.0;
            }
            if ru == rn {
                d -= p.mu * hat[c];
            }
            jac[e * k + u] = d;
        }
    }
    Some(f[..k].iter().map(|v| v * v).sum())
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
    let row = &p.a[r * p.rows..(r + 1) * p.rows];
    let mut u = p.w[r];
    for (a, l) in row.iter().zip(x.iter()) {
        u += a * l;
    }
    u
}

/// The solution of S·y = b (S row-major k × k, both overwritten) by Gaussian elimination with
/// partial pivoting; `None` if a pivot is below [`PIVOT`] of S's largest entry.
fn lu_solve(
    s: &mut [f64; MAX_ROWS * MAX_ROWS],
    b: &mut [f64; MAX_ROWS],
    k: usize,
) -> Option<[f64; MAX_ROWS]> {
    let scale = s[..k * k].iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let mut perm: [usize; MAX_ROWS] = std::array::from_fn(|i| i);
    for c in 0..k {
        let mut best = c;
        for r in c + 1..k {
            if s[perm[r] * k + c].abs() > s[perm[best] * k + c].abs() {
                best = r;
            }
        }
        perm.swap(c, best);
        let pr = perm[c];
        let piv = s[pr * k + c];
        if piv.is_nan() || piv.abs() <= PIVOT * scale {
            return None;
        }
        for r in c + 1..k {
            let rr = perm[r];
            let f = s[rr * k + c] / piv;
            if f != 0.0 {
                for m in c + 1..k {
                    s[rr * k + m] -= f * s[pr * k + m];
                }
                b[rr] -= f * b[pr];
            }
        }
    }
    let mut y = [0.0; MAX_ROWS];
    for c in (0..k).rev() {
        let pr = perm[c];
        let mut v = b[pr];
        for m in c + 1..k {
            v -= s[pr * k + m] * y[m];
        }
        y[c] = v / s[pr * k + c];
    }
    Some(y)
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
