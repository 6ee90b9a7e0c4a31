//! A small, stable pseudo-random generator (SplitMix64), so that seeded runs repeat exactly on every
//! platform and every version of quadsim, whatever the dependencies do.

/// SplitMix64 (Steele, Lea and Flood, 2014): 64-bit state, passes BigCrush, trivially seedable.
#[derive(Clone, Debug)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    /// A generator whose sequence is fixed by `seed`.
    pub fn new(seed: u64) -> Self {
        Self { state: seed }
    }

    /// A generator for the sub-stream `stream` of `seed`, independent of the other streams.
    pub fn stream(seed: u64, stream: u64) -> Self {
        let mut g = Self::new(seed ^ stream.wrapping_mul(0xD6E8_FEB8_6659_FD93));
        g.next_u64();
        g
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// A uniform draw from [0, 1) with 53 random bits.
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// A standard normal draw (Box–Muller): the first of [`SplitMix64::normal_pair`].
    pub fn normal(&mut self) -> f64 {
        self.normal_pair().0
    }

    /// Two independent standard normal draws by Marsaglia's polar method: a uniform point in the unit disc
    /// (rejecting the 21 % outside), scaled by √(−2 ln s / s). No trigonometry, for the sensors' many
    /// draws a step; the disturbances and the wind keep their Box–Muller streams.
    pub fn polar_pair(&mut self) -> (f64, f64) {
        loop {
            let u = 2.0 * self.uniform() - 1.0;
            let v = 2.0 * self.uniform() - 1.0;
            let s = u * u + v * v;
            if s > 0.0 && s < 1.0 {
                let f = (-2.0 * s.ln() / s).sqrt();
                return (u * f, v * f);
            }
        }
    }

    /// Two independent standard normal draws from two uniforms (Box–Muller).
    pub fn normal_pair(&mut self) -> (f64, f64) {
        let u1 = 1.0 - self.uniform(); // in (0, 1], so the logarithm is finite
        let (s, c) = (std::f64::consts::TAU * self.uniform()).sin_cos();
        let r = (-2.0 * u1.ln()).sqrt();
        (r * c, r * s)
    }
}
