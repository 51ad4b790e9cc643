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
//!   at most [`NEWTON_STEPS`] steps, from the iterate's λ_t put on the disc's edge, on the
//!   friction unknowns alone (below). It stops when a step is within the tolerance, or when
//!   each friction equation's residual is within [`SETTLED`]·`tolerance`: near the answer
//!   Newton's error squares each step, so the step after that one would move λ by far less
//!   than the tolerance. When the line search finds no decrease (the residual at its rounding
//!   floor) the iterate goes to the check.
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
//!   penetrates or an open limit overrun closes. Every violation changes at once, unless that
//!   returns to a guess this solve has tried (the block update cycles): then only the first
//!   violation in row order changes.
//! - The system has one equation and one unknown per row of each pushing contact and active
//!   limit. The zero-velocity rows z (a sticking contact's three, a sliding contact's normal,
//!   an active limit) are linear: K·x_z + A_zf·x_f + w_z = 0, with K = A_zz plus a
//!   regularisation of 1e-11·A_rr on each diagonal entry (dependent rows, e.g. the four corners
//!   of a box face on the rigid trunk, then have the minimum-norm answer). K is positive
//!   definite, so it is factorised once per guess as L·D·Lᵀ without pivoting, and
//!   x_z = y₀ − Y·x_f (y₀ = −K⁻¹·w_z, Y = K⁻¹·A_zf). The friction rows f of the sliding
//!   contacts then see the slip velocity u_f = C·x_f + c₀ (C = A_ff − A_fz·Y, the Schur
//!   complement) and λ_n = y₀ − Y·x_f on their normal rows: Newton's method runs on those two
//!   unknowns per sliding contact (its Jacobian by Gaussian elimination with partial pivoting),
//!   and with none the solve is the linear one alone. A pivot below 1e-15 of the largest entry
//!   rejects the guess, and the check above (with every zero-velocity row's |velocity| ≤
//!   `tolerance`·A_rr) judges the answer's accuracy.

use super::contact::{MAX_CONTACTS, MAX_ROWS};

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
const LINE_SEARCH: usize = 3;
/// The share of the check's friction bound (`tolerance`) within which the friction residual
/// stops Newton's method (module doc); below 1, so that the rounding of the zero-velocity
/// rows' elimination has room inside the check's bounds.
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

/// The most friction unknowns: two per contact.
const MAX_FRICTION: usize = 2 * MAX_CONTACTS;

/// The exact solve's work arrays, written before they are read: the factors of A's
/// regularised block on the zero-velocity unknowns (`nz` × `nz`, row-major), the solves
/// K⁻¹·A_zf against the friction unknowns' columns (`nz` × `nf`), and the reduced system's
/// C (`nf` × `nf`) and Newton Jacobian.
pub(crate) struct Work {
    factors: [f64; MAX_ROWS * MAX_ROWS],
    y: [f64; MAX_ROWS * MAX_FRICTION],
    c: [f64; MAX_FRICTION * MAX_FRICTION],
    jac: [f64; MAX_ROWS * MAX_ROWS],
}

impl Work {
    /// Zeroed work arrays.
    pub(crate) const ZERO: Work = Work {
        factors: [0.0; MAX_ROWS * MAX_ROWS],
        y: [0.0; MAX_ROWS * MAX_FRICTION],
        c: [0.0; MAX_FRICTION * MAX_FRICTION],
        jac: [0.0; MAX_ROWS * MAX_ROWS],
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
    let (mut seen, mut n_seen) = ([g; GUESSES], 1);
    for _ in 0..GUESSES {
        let x = newton(p, g, &start, work)?;
        match check(p, g, &x, false) {
            Ok(()) => return Some(x),
            Err(Some(next)) => {
                // A block update that returns to a guess already tried cycles: take only its
                // first change instead.
                g = if seen[..n_seen].contains(&next) {
                    let Err(Some(first)) = check(p, g, &x, true) else {
                        return None;
                    };
                    first
                } else {
                    next
                };
                if n_seen < GUESSES {
                    seen[n_seen] = g;
                    n_seen += 1;
                }
                start = x;
            }
            Err(None) => return None,
        }
    }
    None
}

/// The sliding contacts' friction equations reduced to their own unknowns x_f (module doc):
/// the slip velocities u_f = C·x_f + c₀ and each sliding contact's normal impulse
/// λ_n = n₀ − Y_n·x_f.
struct Reduced<'a> {
    /// C, `nf` × `nf` row-major.
    c: &'a [f64],
    c0: &'a [f64; MAX_FRICTION],
    /// K⁻¹·A_zf, `nz` × `nf` row-major: row `normal[j]` is Y_n of sliding contact j.
    y: &'a [f64],
    /// K⁻¹·(−w_z): the zero-velocity unknowns at x_f = 0.
    y0: &'a [f64; MAX_ROWS],
    /// Per sliding contact (the friction unknowns 2j, 2j + 1): its normal's zero-velocity
    /// unknown and its slip scale ρ.
    normal: [usize; MAX_CONTACTS],
    rho: [f64; MAX_CONTACTS],
    nf: usize,
    mu: f64,
}

/// A sliding contact's λ_n, ẑ and |z| at an x_f ([`Reduced::residual`]).
type Slip = (f64, [f64; 2], f64);

/// The impulses on the guess `g`, by Newton's method from `lambda`, or `None` if the system is
/// singular or a sliding contact's impulses do not settle in [`NEWTON_STEPS`].
fn newton(
    p: &Problem,
    g: Guess,
    lambda: &[f64; MAX_ROWS],
    work: &mut Work,
) -> Option<[f64; MAX_ROWS]> {
    let rows = p.rows;
    // The unknowns: the zero-velocity rows `zi` (a pushing contact's normal, a sticking
    // contact's three rows, an active limit) and the sliding contacts' friction rows `fi` (with
    // μ = 0 their impulses are zero and no unknowns).
    let (mut zi, mut nz) = ([0usize; MAX_ROWS], 0);
    let (mut fi, mut nf) = ([0usize; MAX_FRICTION], 0);
    let mut normal = [0usize; MAX_CONTACTS];
    for r in 0..rows {
        let zero_velocity = if r < 3 * p.contacts {
            let i = r / 3;
            if g.rows >> (3 * i) & 1 == 0 {
                false
            } else if r % 3 != 0 && g.slide >> i & 1 == 1 {
                if p.mu > 0.0 {
                    fi[nf] = r;
                    nf += 1;
                }
                false
            } else {
                if r % 3 == 0 && g.slide >> i & 1 == 1 && p.mu > 0.0 {
                    normal[nf / 2] = nz;
                }
                true
            }
        } else {
            g.rows >> r & 1 == 1
        };
        if zero_velocity {
            zi[nz] = r;
            nz += 1;
        }
    }
    let (zi, fi) = (&zi[..nz], &fi[..nf]);
    let Work { factors, y, c, jac } = work;
    // K = A_zz + REGULARISATION·diag(A_zz) = L·D·Lᵀ.
    for (e, &re) in zi.iter().enumerate() {
        let row = &p.a[re * rows..(re + 1) * rows];
        for (s, &ru) in factors[e * nz..(e + 1) * nz].iter_mut().zip(zi) {
            *s = row[ru];
        }
        factors[e * nz + e] += REGULARISATION * row[re];
    }
    ldlt(&mut factors[..nz * nz], nz)?;
    let k = &factors[..nz * nz];
    let mut y0 = [0.0; MAX_ROWS];
    for (e, &re) in zi.iter().enumerate() {
        y0[e] = -p.w[re];
    }
    ldlt_solve(k, nz, &mut y0);
    let scatter = |xz: &[f64; MAX_ROWS], xf: &[f64; MAX_FRICTION]| {
        let mut out = [0.0; MAX_ROWS];
        for (e, &re) in zi.iter().enumerate() {
            out[re] = xz[e];
        }
        for (e, &re) in fi.iter().enumerate() {
            out[re] = xf[e];
        }
        Some(out)
    };
    if nf == 0 {
        // Linear: the zero-velocity rows alone.
        return scatter(&y0, &[0.0; MAX_FRICTION]);
    }
    // Y = K⁻¹·A_zf, column by column; C = A_ff − A_fz·Y and c₀ = w_f + A_fz·y₀.
    let mut col = [0.0; MAX_ROWS];
    for (s, &rs) in fi.iter().enumerate() {
        for (e, &re) in zi.iter().enumerate() {
            col[e] = p.a[re * rows + rs];
        }
        ldlt_solve(k, nz, &mut col);
        for e in 0..nz {
            y[e * nf + s] = col[e];
        }
    }
    let y = &y[..nz * nf];
    let mut c0 = [0.0; MAX_FRICTION];
    let mut a_fz = [0.0; MAX_ROWS];
    for (q, &rq) in fi.iter().enumerate() {
        let row = &p.a[rq * rows..(rq + 1) * rows];
        for (e, &re) in zi.iter().enumerate() {
            a_fz[e] = row[re];
        }
        for (s, &rs) in fi.iter().enumerate() {
            let mut v = row[rs];
            for e in 0..nz {
                v -= a_fz[e] * y[e * nf + s];
            }
            c[q * nf + s] = v;
        }
        c0[q] = p.w[rq] + dot(&a_fz[..nz], &y0[..nz]);
    }
    let mut rho = [0.0; MAX_CONTACTS];
    for j in 0..nf / 2 {
        rho[j] = slip_scale(p, fi[2 * j] / 3);
    }
    let sys = Reduced {
        c: &c[..nf * nf],
        c0: &c0,
        y,
        y0: &y0,
        normal,
        rho,
        nf,
        mu: p.mu,
    };
    // A sliding contact starts on the disc's edge, along its iterate's friction.
    let mut x = [0.0; MAX_FRICTION];
    for j in 0..nf / 2 {
        let (ra, rb) = (fi[2 * j], fi[2 * j + 1]);
        let (la, lb) = (lambda[ra], lambda[rb]);
        let norm = (la * la + lb * lb).sqrt();
        if norm.is_nan() || norm <= 0.0 {
            return None;
        }
        let r = p.mu * lambda[ra - 1].max(0.0) / norm;
        x[2 * j] = la * r;
        x[2 * j + 1] = lb * r;
    }
    let mut f = [0.0; MAX_FRICTION];
    let mut slips = [(0.0, [0.0; 2], 0.0); MAX_CONTACTS];
    let mut norm = sys.residual(&x, &mut f, &mut slips)?;
    sys.jacobian(&slips, jac);
    let (mut dx, mut x_try) = ([0.0; MAX_FRICTION], [0.0; MAX_FRICTION]);
    let finish = |xf: &[f64; MAX_FRICTION]| {
        let mut xz = y0;
        for e in 0..nz {
            xz[e] -= dot(&y[e * nf..(e + 1) * nf], &xf[..nf]);
        }
        scatter(&xz, xf)
    };
    for _ in 0..NEWTON_STEPS {
        dx[..nf].copy_from_slice(&f[..nf]);
        lu_solve(jac, &mut dx, nf)?;
        let size = dx[..nf].iter().fold(0.0f64, |m, d| m.max(d.abs()));
        if size <= p.tolerance {
            for q in 0..nf {
                x[q] -= dx[q];
            }
            return finish(&x);
        }
        // Backtracking on |G|² (Armijo), halving the step at most LINE_SEARCH times.
        let mut t = 1.0;
        let mut accepted = None;
        for _ in 0..=LINE_SEARCH {
            for q in 0..nf {
                x_try[q] = x[q] - t * dx[q];
            }
            if let Some(n) = sys.residual(&x_try, &mut f, &mut slips)
                && n <= (1.0 - 1e-4 * t) * norm
            {
                accepted = Some(n);
                break;
            }
            t *= 0.5;
        }
        // No decrease: |G| is at its rounding floor (or the step is poor); `check` judges x.
        let Some(n) = accepted else {
            return finish(&x);
        };
        norm = n;
        x[..nf].copy_from_slice(&x_try[..nf]);
        if f[..nf].iter().all(|v| v.abs() <= SETTLED * p.tolerance) {
            return finish(&x);
        }
        sys.jacobian(&slips, jac);
    }
    None
}

impl Reduced<'_> {
    /// G(x_f) into `f` (each sliding contact's λ_t − μ·λ_n·ẑ, z = λ_t − ρ·u_t) and each
    /// contact's (λ_n, ẑ, |z|) into `slips`; returns |G|², or `None` if a z is zero.
    fn residual(
        &self,
        x: &[f64; MAX_FRICTION],
        f: &mut [f64; MAX_FRICTION],
        slips: &mut [Slip; MAX_CONTACTS],
    ) -> Option<f64> {
        let nf = self.nf;
        for j in 0..nf / 2 {
            let q = 2 * j;
            let u = [
                self.c0[q] + dot(&self.c[q * nf..(q + 1) * nf], &x[..nf]),
                self.c0[q + 1] + dot(&self.c[(q + 1) * nf..(q + 2) * nf], &x[..nf]),
            ];
            let n = self.normal[j];
            let ln = self.y0[n] - dot(&self.y[n * nf..(n + 1) * nf], &x[..nf]);
            let rho = self.rho[j];
            let (za, zb) = (x[q] - rho * u[0], x[q + 1] - rho * u[1]);
            let size = (za * za + zb * zb).sqrt();
            if size.is_nan() || size <= 0.0 {
                return None;
            }
            let inv_size = 1.0 / size;
            let hat = [za * inv_size, zb * inv_size];
            f[q] = x[q] - self.mu * ln * hat[0];
            f[q + 1] = x[q + 1] - self.mu * ln * hat[1];
            slips[j] = (ln, hat, size);
        }
        Some(f[..nf].iter().map(|v| v * v).sum())
    }

    /// G's Jacobian at the x_f whose `slips` [`Reduced::residual`] gave, into `jac` (row-major,
    /// `nf` × `nf`): ∂G/∂x_f = I − μ·(ẑ·∂λ_n/∂x_f + λ_n·∂ẑ/∂x_f), ∂λ_n/∂x_f = −Y_n,
    /// ∂ẑ/∂x_f = (I − ẑ·ẑᵀ)/|z| · (E − ρ·C) on the contact's two rows.
    fn jacobian(&self, slips: &[Slip; MAX_CONTACTS], jac: &mut [f64; MAX_ROWS * MAX_ROWS]) {
        let nf = self.nf;
        for j in 0..nf / 2 {
            let (ln, hat, size) = slips[j];
            let q = 2 * j;
            let (ca, cb) = (
                &self.c[q * nf..(q + 1) * nf],
                &self.c[(q + 1) * nf..(q + 2) * nf],
            );
            let yn = &self.y[self.normal[j] * nf..(self.normal[j] + 1) * nf];
            let (rho, gain) = (self.rho[j], self.mu * ln / size);
            for c in 0..2 {
                let proj = [
                    f64::from(u8::from(c == 0)) - hat[c] * hat[0],
                    f64::from(u8::from(c == 1)) - hat[c] * hat[1],
                ];
                let out = &mut jac[(q + c) * nf..(q + c + 1) * nf];
                for (s, d) in out.iter_mut().enumerate() {
                    let dz = -rho * (proj[0] * ca[s] + proj[1] * cb[s]);
                    *d = self.mu * hat[c] * yn[s] - gain * dz;
                }
                // The contact's own unknowns: ∂z/∂x_f's identity, and G's own x.
                out[q] -= gain * proj[0];
                out[q + 1] -= gain * proj[1];
                out[q + c] += 1.0;
            }
        }
    }
}

/// K = L·D·Lᵀ in place (`k` row-major `n` × `n`, symmetric; L's strict lower triangle and D on
/// the diagonal), without pivoting (K is positive definite: a principal block of the Delassus
/// operator, regularised); `None` if a pivot is below [`PIVOT`] of K's largest entry.
fn ldlt(k: &mut [f64], n: usize) -> Option<()> {
    let scale = k.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    for j in 0..n {
        let mut d = k[j * n + j];
        for m in 0..j {
            d -= k[j * n + m] * k[j * n + m] * k[m * n + m];
        }
        if d.is_nan() || d <= PIVOT * scale {
            return None;
        }
        k[j * n + j] = d;
        let inv_d = 1.0 / d;
        for i in j + 1..n {
            let mut v = k[i * n + j];
            for m in 0..j {
                v -= k[i * n + m] * k[j * n + m] * k[m * n + m];
            }
            k[i * n + j] = v * inv_d;
        }
    }
    Some(())
}

/// Solve K·x = b in place with [`ldlt`]'s factors of K.
fn ldlt_solve(k: &[f64], n: usize, b: &mut [f64; MAX_ROWS]) {
    for i in 0..n {
        let mut v = b[i];
        for m in 0..i {
            v -= k[i * n + m] * b[m];
        }
        b[i] = v;
    }
    for i in 0..n {
        b[i] /= k[i * n + i];
    }
    for i in (0..n).rev() {
        let mut v = b[i];
        for m in i + 1..n {
            v -= k[m * n + i] * b[m];
        }
        b[i] = v;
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
fn lu_solve(s: &mut [f64; MAX_ROWS * MAX_ROWS], b: &mut [f64], k: usize) -> Option<()> {
    let s = &mut s[..k * k];
    let scale = s.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    // 1/pivot, so that the back substitution's chain has no division.
    let mut inv_pivot = [0.0; MAX_ROWS];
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
        inv_pivot[c] = inv;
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
        b[c] = v * inv_pivot[c];
    }
    Some(())
}

/// `Ok` if `x`, solved on `g`, satisfies every condition of the problem, its zero-velocity
/// rows to `tolerance`·A_rr; else `Err` with the next guess (see the module doc), or
/// `Err(None)` if the guess holds but the answer is not accurate.
fn check(
    p: &Problem,
    g: Guess,
    x: &[f64; MAX_ROWS],
    first_only: bool,
) -> Result<(), Option<Guess>> {
    let open_ok = |r: usize| velocity(p, x, r) >= -p.tolerance * p.a[r * p.rows + r];
    let closed_ok = |r: usize| velocity(p, x, r).abs() <= p.tolerance * p.a[r * p.rows + r];
    let mut next = g;
    for i in 0..p.contacts {
        if first_only && next != g {
            return Err(Some(next));
        }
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
        if first_only && next != g {
            return Err(Some(next));
        }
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
