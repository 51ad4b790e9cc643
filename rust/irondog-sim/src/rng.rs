//! The per-env random number generator: xoshiro256++ seeded by SplitMix64, so that a seed gives
//! the same stream on every platform, thread count and batch size.

/// A small, fast, seedable generator (xoshiro256++).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Rng {
    s: [u64; 4],
}

fn splitmix64(x: &mut u64) -> u64 {
    *x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *x;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl Rng {
    /// A generator for `seed`.
    pub fn new(seed: u64) -> Rng {
        let mut x = seed;
        Rng {
            s: [
                splitmix64(&mut x),
                splitmix64(&mut x),
                splitmix64(&mut x),
                splitmix64(&mut x),
            ],
        }
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        let s = &mut self.s;
        let out = s[0].wrapping_add(s[3]).rotate_left(23).wrapping_add(s[0]);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        out
    }

    /// Uniform in [0, 1), 53 bits.
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in [lo, hi] (lo when the range is empty).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        if hi > lo {
            lo + (hi - lo) * self.uniform()
        } else {
            lo
        }
    }

    /// Box–Muller's radius ρ and angle θ from two uniforms: ρ·cos θ and ρ·sin θ are two
    /// independent standard normals.
    fn polar(&mut self) -> (f64, f64) {
        let u1 = 1.0 - self.uniform(); // (0, 1]
        let u2 = self.uniform();
        ((-2.0 * u1.ln()).sqrt(), std::f64::consts::TAU * u2)
    }

    /// Standard normal (Box–Muller; one value per call, no cached state).
    pub fn normal(&mut self) -> f64 {
        let (rho, theta) = self.polar();
        rho * theta.cos()
    }

    /// `N` independent standard normals, Box–Muller's both values per pair of uniforms
    /// (entries 2k and 2k + 1: ρ·cos θ and ρ·sin θ; an odd last entry is [`Rng::normal`]'s):
    /// half the logarithms and uniforms of `N` calls to [`Rng::normal`], no cached state.
    pub fn normals<const N: usize>(&mut self) -> [f64; N] {
        let mut out = [0.0; N];
        let mut pairs = out.chunks_exact_mut(2);
        for pair in &mut pairs {
            let (rho, theta) = self.polar();
            let (sin, cos) = theta.sin_cos();
            pair[0] = rho * cos;
            pair[1] = rho * sin;
        }
        if let [last] = pairs.into_remainder() {
            *last = self.normal();
        }
        out
    }
}
