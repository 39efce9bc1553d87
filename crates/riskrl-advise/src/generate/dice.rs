//! The random stream of one generated cell, with the draws the generator needs.

use super::layout::{SIDES, Side};
use riskrl_core::rng::SplitMix64;

/// Draws of one cell, from its own SplitMix64 stream.
pub(super) struct Dice(SplitMix64);

impl Dice {
    /// The stream of cell `k` of `seed`: mixing the cell number into the seed gives
    /// every cell its own stream, so cell k is the same whatever the count.
    pub(super) fn for_cell(seed: u64, k: usize) -> Dice {
        let mut dice = Dice(SplitMix64::new(seed ^ (k as u64 + 1).wrapping_mul(0xD1B5_4A32_D192_ED03)));
        dice.0.next_u64();
        dice
    }
    /// Uniform in [lo, hi).
    pub(super) fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.0.next_f64()
    }
    /// Uniform in [lo, hi), rounded to `step` (the decimals the cell file shows).
    pub(super) fn stepped(&mut self, lo: f64, hi: f64, step: f64) -> f64 {
        (self.range(lo, hi) / step).round() * step
    }
    /// Uniform in 0..n.
    pub(super) fn below(&mut self, n: usize) -> usize {
        (self.0.next_u64() % n as u64) as usize
    }
    pub(super) fn chance(&mut self, p: f64) -> bool {
        self.0.next_f64() < p
    }
    /// One of `items`, with even odds.
    pub(super) fn pick<T: Copy>(&mut self, items: &[T]) -> T {
        items[self.below(items.len())]
    }
    /// The four sides in random order (Fisher-Yates).
    pub(super) fn shuffled_sides(&mut self) -> [Side; 4] {
        let mut sides = SIDES;
        for i in (1..sides.len()).rev() {
            sides.swap(i, self.below(i + 1));
        }
        sides
    }
}
