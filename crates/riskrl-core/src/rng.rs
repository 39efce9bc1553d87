//! A small seeded generator (SplitMix64): the same seed gives the same samples on
//! every machine, which keeps reports and tests reproducible.

#[derive(Debug, Clone)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    pub fn new(seed: u64) -> Self {
        SplitMix64 { state: seed }
    }

    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
}

impl SplitMix64 {
    /// A standard normal draw (Box–Muller).
    pub fn normal(&mut self) -> f64 {
        let u1 = self.next_f64().max(f64::MIN_POSITIVE);
        let u2 = self.next_f64();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }

    /// An index drawn with probability proportional to `weights[i]` among the allowed
    /// ones (`allowed[i]`); `None` when no index is allowed.
    pub fn categorical(&mut self, weights: &[f64], allowed: &[bool]) -> Option<usize> {
        let valid = || (0..weights.len()).filter(|&i| allowed[i]);
        let total: f64 = valid().map(|i| weights[i]).sum();
        let mut u = self.next_f64() * total;
        let mut last = None;
        for i in valid() {
            last = Some(i);
            if u < weights[i] {
                return last;
            }
            u -= weights[i];
        }
        // Rounding left u just above the last allowed index's share.
        last
    }
}
