//! Spatial algebra in f64 with fixed sizes (no heap): motion and force vectors, Plücker
//! transforms, rigid-body and articulated-body inertias, and the two cross products.
//!
//! Conventions are Featherstone's (*Rigid Body Dynamics Algorithms*, ch. 2). A spatial vector
//! is expressed in one frame's coordinates, about that frame's origin O: a motion is
//! (ω; v_O), the angular velocity and the velocity of the body-fixed point at O; a force is
//! (n_O; f), the moment about O and the resultant. A transform `X = (E, r)` maps coordinates
//! from frame A to frame B, where `E` rotates A-coordinates into B-coordinates and `r` is B's
//! origin in A-coordinates: ω_B = E·ω_A, v_B = E·(v_A − r × ω_A). Forces map with the dual
//! (X*): n_B = E·(n_A − r × f_A), f_B = E·f_A. As 6-vectors and 6×6 matrices
//! ([`Motion::to_vector`], [`Transform::to_matrix`]) the order is (angular; linear).

use std::ops::{Add, AddAssign, Mul, Neg, Sub, SubAssign};

use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

/// A 3-vector.
pub type Vec3 = Vector3<f64>;
/// A 3×3 matrix.
pub type Mat3 = Matrix3<f64>;

/// The cross-product matrix `[a]×`, with `[a]×·b = a × b`.
pub fn skew(a: &Vec3) -> Mat3 {
    Mat3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}

/// The rotation by `angle` (rad) about the unit `axis` (Rodrigues: c·1 + s·[a]× + (1 − c)·a·aᵀ).
pub fn rotation(axis: &Vec3, angle: f64) -> Mat3 {
    let (s, c) = angle.sin_cos();
    let (x, y, z, t) = (axis.x, axis.y, axis.z, 1.0 - c);
    Mat3::new(
        c + t * x * x,
        t * x * y - s * z,
        t * x * z + s * y,
        t * x * y + s * z,
        c + t * y * y,
        t * y * z - s * x,
        t * x * z - s * y,
        t * y * z + s * x,
        c + t * z * z,
    )
}

/// A spatial motion vector (velocity or acceleration): angular part `w`, linear part `v`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Motion {
    /// Angular part (rad/s or rad/s²).
    pub w: Vec3,
    /// Linear part at the frame origin (m/s or m/s²).
    pub v: Vec3,
}

/// A spatial force vector: moment `n` about the frame origin, resultant `f`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Force {
    /// Moment about the frame origin (N·m).
    pub n: Vec3,
    /// Resultant (N).
    pub f: Vec3,
}

impl Motion {
    /// The zero motion.
    pub const ZERO: Motion = Motion {
        w: Vec3::new(0.0, 0.0, 0.0),
        v: Vec3::new(0.0, 0.0, 0.0),
    };

    /// A motion from its angular and linear parts.
    pub fn new(w: Vec3, v: Vec3) -> Motion {
        Motion { w, v }
    }

    /// The motion cross product `self × m` (Featherstone's ×): (ω×ω_m, ω×v_m + v×ω_m).
    pub fn cross_motion(&self, m: &Motion) -> Motion {
        Motion {
            w: self.w.cross(&m.w),
            v: self.w.cross(&m.v) + self.v.cross(&m.w),
        }
    }

    /// The force cross product `self ×* f` (Featherstone's ×*): (ω×n + v×f, ω×f).
    pub fn cross_force(&self, f: &Force) -> Force {
        Force {
            n: self.w.cross(&f.n) + self.v.cross(&f.f),
            f: self.w.cross(&f.f),
        }
    }

    /// The power `self · f` (W).
    pub fn dot(&self, f: &Force) -> f64 {
        self.w.dot(&f.n) + self.v.dot(&f.f)
    }

    /// As a 6-vector (angular; linear).
    pub fn to_vector(&self) -> Vector6<f64> {
        Vector6::new(self.w.x, self.w.y, self.w.z, self.v.x, self.v.y, self.v.z)
    }

    /// From a 6-vector (angular; linear).
    pub fn from_vector(x: &Vector6<f64>) -> Motion {
        Motion {
            w: Vec3::new(x[0], x[1], x[2]),
            v: Vec3::new(x[3], x[4], x[5]),
        }
    }
}

impl Force {
    /// The zero force.
    pub const ZERO: Force = Force {
        n: Vec3::new(0.0, 0.0, 0.0),
        f: Vec3::new(0.0, 0.0, 0.0),
    };

    /// A force from its moment and resultant.
    pub fn new(n: Vec3, f: Vec3) -> Force {
        Force { n, f }
    }

    /// As a 6-vector (moment; resultant).
    pub fn to_vector(&self) -> Vector6<f64> {
        Vector6::new(self.n.x, self.n.y, self.n.z, self.f.x, self.f.y, self.f.z)
    }
}

macro_rules! linear_ops {
    ($t:ident, $a:ident, $b:ident) => {
        impl Add for $t {
            type Output = $t;
            fn add(self, o: $t) -> $t {
                $t {
                    $a: self.$a + o.$a,
                    $b: self.$b + o.$b,
                }
            }
        }
        impl Sub for $t {
            type Output = $t;
            fn sub(self, o: $t) -> $t {
                $t {
                    $a: self.$a - o.$a,
                    $b: self.$b - o.$b,
                }
            }
        }
        impl Neg for $t {
            type Output = $t;
            fn neg(self) -> $t {
                $t {
                    $a: -self.$a,
                    $b: -self.$b,
                }
            }
        }
        impl Mul<f64> for $t {
            type Output = $t;
            fn mul(self, s: f64) -> $t {
                $t {
                    $a: self.$a * s,
                    $b: self.$b * s,
                }
            }
        }
        impl AddAssign for $t {
            fn add_assign(&mut self, o: $t) {
                self.$a += o.$a;
                self.$b += o.$b;
            }
        }
        impl SubAssign for $t {
            fn sub_assign(&mut self, o: $t) {
                self.$a -= o.$a;
                self.$b -= o.$b;
            }
        }
    };
}
linear_ops!(Motion, w, v);
linear_ops!(Force, n, f);

/// A Plücker transform from frame A to frame B: `rot` = E (A-coordinates to B-coordinates),
/// `trans` = r (B's origin in A-coordinates).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transform {
    /// E: rotates A-coordinates into B-coordinates.
    pub rot: Mat3,
    /// r: the origin of B in A-coordinates (m).
    pub trans: Vec3,
}

impl Default for Transform {
    fn default() -> Self {
        Transform::IDENTITY
    }
}

impl Transform {
    /// The identity.
    pub const IDENTITY: Transform = Transform {
        rot: Mat3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0),
        trans: Vec3::new(0.0, 0.0, 0.0),
    };

    /// The transform from a parent frame to a child frame whose pose in the parent is the
    /// rotation `r_child` (child axes in parent coordinates) at `origin`: E = r_childᵀ.
    pub fn from_pose(r_child: &Mat3, origin: &Vec3) -> Transform {
        Transform {
            rot: r_child.transpose(),
            trans: *origin,
        }
    }

    /// Motion from A- to B-coordinates: (E·ω, E·(v − r × ω)).
    pub fn apply_motion(&self, m: &Motion) -> Motion {
        Motion {
            w: self.rot * m.w,
            v: self.rot * (m.v - self.trans.cross(&m.w)),
        }
    }

    /// Motion from B- back to A-coordinates: (Eᵀ·ω, Eᵀ·v + r × Eᵀ·ω).
    pub fn inv_apply_motion(&self, m: &Motion) -> Motion {
        let w = self.rot.tr_mul(&m.w);
        Motion {
            w,
            v: self.rot.tr_mul(&m.v) + self.trans.cross(&w),
        }
    }

    /// Force from A- to B-coordinates: (E·(n − r × f), E·f).
    pub fn apply_force(&self, f: &Force) -> Force {
        Force {
            n: self.rot * (f.n - self.trans.cross(&f.f)),
            f: self.rot * f.f,
        }
    }

    /// Force from B- back to A-coordinates (Xᵀ·f): (Eᵀ·n + r × Eᵀ·f, Eᵀ·f).
    pub fn inv_apply_force(&self, f: &Force) -> Force {
        let ff = self.rot.tr_mul(&f.f);
        Force {
            n: self.rot.tr_mul(&f.n) + self.trans.cross(&ff),
            f: ff,
        }
    }

    /// The composition `self ∘ first`: first A → B (`first`), then B → C (`self`).
    pub fn compose(&self, first: &Transform) -> Transform {
        Transform {
            rot: self.rot * first.rot,
            trans: first.trans + first.rot.tr_mul(&self.trans),
        }
    }

    /// The inverse, B → A.
    pub fn inverse(&self) -> Transform {
        Transform {
            rot: self.rot.transpose(),
            trans: -(self.rot * self.trans),
        }
    }

    /// The 6×6 motion-transform matrix \[\[E, 0\], \[−E·\[r\]×, E\]\].
    pub fn to_matrix(&self) -> Matrix6<f64> {
        let mut x = Matrix6::zeros();
        let lower = -self.rot * skew(&self.trans);
        x.fixed_view_mut::<3, 3>(0, 0).copy_from(&self.rot);
        x.fixed_view_mut::<3, 3>(3, 3).copy_from(&self.rot);
        x.fixed_view_mut::<3, 3>(3, 0).copy_from(&lower);
        x
    }
}

/// A rigid body's spatial inertia about a frame's origin: mass m, first moment h = m·c (c the
/// centre of mass) and rotational inertia `i` about the origin.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RigidInertia {
    /// Mass (kg).
    pub mass: f64,
    /// First moment m·c (kg·m).
    pub h: Vec3,
    /// Rotational inertia about the frame origin (kg·m²).
    pub i: Mat3,
}

impl RigidInertia {
    /// From the mass, the centre of mass `com` and the rotational inertia `i_com` about it:
    /// I_O = I_c − m·\[c\]×\[c\]× (parallel axes).
    pub fn from_com(mass: f64, com: &Vec3, i_com: &Mat3) -> RigidInertia {
        let c = skew(com);
        RigidInertia {
            mass,
            h: com * mass,
            i: i_com - c * c * mass,
        }
    }

    /// The force `I·m`: (I_O·ω + h × v, m·v − h × ω).
    pub fn mul_motion(&self, m: &Motion) -> Force {
        Force {
            n: self.i * m.w + self.h.cross(&m.v),
            f: m.v * self.mass - self.h.cross(&m.w),
        }
    }

    /// The inertia expressed in A-coordinates, `Xᵀ·I·X`, for `x` the transform A → B and `self`
    /// in B-coordinates: rotate into A, then shift the origin by r (parallel axes).
    pub fn to_parent(&self, x: &Transform) -> RigidInertia {
        let rt = x.rot.transpose();
        let h = rt * self.h;
        let i = rt * self.i * x.rot;
        let (r, m) = (x.trans, self.mass);
        // I − [r]×[h]× − [h]×[r]× − m·[r]×², with [a]×[b]× = b·aᵀ − (a·b)·1.
        let mut out = i;
        for a in 0..3 {
            for b in 0..3 {
                out[(a, b)] -= h[a] * r[b] + r[a] * h[b] + m * r[a] * r[b];
            }
        }
        let d = 2.0 * r.dot(&h) + m * r.dot(&r);
        for a in 0..3 {
            out[(a, a)] += d;
        }
        RigidInertia {
            mass: m,
            h: h + r * m,
            i: out,
        }
    }

    /// The kinetic energy ½·vᵀ·I·v (J) at spatial velocity `v`.
    pub fn kinetic_energy(&self, v: &Motion) -> f64 {
        0.5 * v.dot(&self.mul_motion(v))
    }

    /// As an articulated-body inertia.
    pub fn to_articulated(&self) -> ArticulatedInertia {
        ArticulatedInertia {
            a: self.i,
            b: skew(&self.h),
            c: Mat3::identity() * self.mass,
        }
    }

    /// The 6×6 matrix (angular; linear order).
    pub fn to_matrix(&self) -> Matrix6<f64> {
        self.to_articulated().to_matrix()
    }
}

impl Add for RigidInertia {
    type Output = RigidInertia;
    fn add(self, o: RigidInertia) -> RigidInertia {
        RigidInertia {
            mass: self.mass + o.mass,
            h: self.h + o.h,
            i: self.i + o.i,
        }
    }
}

impl AddAssign for RigidInertia {
    fn add_assign(&mut self, o: RigidInertia) {
        self.mass += o.mass;
        self.h += o.h;
        self.i += o.i;
    }
}

/// A symmetric 6×6 articulated-body inertia in blocks: [[a, b], [bᵀ, c]] (angular; linear),
/// `a` and `c` symmetric.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ArticulatedInertia {
    /// Angular–angular block (kg·m²).
    pub a: Mat3,
    /// Angular–linear block (kg·m).
    pub b: Mat3,
    /// Linear–linear block (kg).
    pub c: Mat3,
}

impl ArticulatedInertia {
    /// The force `I·m`: (a·ω + b·v, bᵀ·ω + c·v).
    pub fn mul_motion(&self, m: &Motion) -> Force {
        Force {
            n: self.a * m.w + self.b * m.v,
            f: self.b.tr_mul(&m.w) + self.c * m.v,
        }
    }

    /// `self − u·uᵀ/d` for a force-like column `u` (the ABA's rank-one update).
    pub fn sub_rank_one(&self, u: &Force, d: f64) -> ArticulatedInertia {
        let inv = 1.0 / d;
        ArticulatedInertia {
            a: self.a - u.n * u.n.transpose() * inv,
            b: self.b - u.n * u.f.transpose() * inv,
            c: self.c - u.f * u.f.transpose() * inv,
        }
    }

    /// The inertia in A-coordinates, `Xᵀ·I·X`, for `x` the transform A → B and `self` in
    /// B-coordinates.
    pub fn to_parent(&self, x: &Transform) -> ArticulatedInertia {
        let e = &x.rot;
        let a = e.tr_mul(&(self.a * e));
        let b = e.tr_mul(&(self.b * e));
        let c = e.tr_mul(&(self.c * e));
        let sr = skew(&x.trans);
        // [[I, [r]×], [0, I]] · [[a, b], [bᵀ, c]] · [[I, 0], [−[r]×, I]].
        let b_top = b + sr * c;
        ArticulatedInertia {
            a: a + sr * b.transpose() - b_top * sr,
            b: b_top,
            c,
        }
    }

    /// The 6×6 matrix (angular; linear order).
    pub fn to_matrix(&self) -> Matrix6<f64> {
        let mut m = Matrix6::zeros();
        m.fixed_view_mut::<3, 3>(0, 0).copy_from(&self.a);
        m.fixed_view_mut::<3, 3>(0, 3).copy_from(&self.b);
        m.fixed_view_mut::<3, 3>(3, 0)
            .copy_from(&self.b.transpose());
        m.fixed_view_mut::<3, 3>(3, 3).copy_from(&self.c);
        m
    }
}

impl AddAssign for ArticulatedInertia {
    fn add_assign(&mut self, o: ArticulatedInertia) {
        self.a += o.a;
        self.b += o.b;
        self.c += o.c;
    }
}
