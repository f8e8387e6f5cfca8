//! Deterministic sampling of a box: its corners, its centre, then uniform points from a
//! counter-based generator (SplitMix64 of the seed and the sample index), so that sample
//! `i` is the same point whatever the thread count or batch size.

/// Corners are enumerated only when the box has at most this many non-degenerate axes.
pub const MAX_CORNER_AXES: usize = 16;

/// SplitMix64's output function applied to `z + golden gamma`.
pub fn splitmix64(z: u64) -> u64 {
    let mut z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A uniform number in `[0, 1)` for `(seed, index, axis)` (53 random bits).
pub fn uniform(seed: u64, index: u64, axis: u64) -> f64 {
    let key = splitmix64(seed ^ splitmix64(index));
    let bits = splitmix64(key.wrapping_add(axis.wrapping_mul(0xD1B5_4A32_D192_ED03)));
    (bits >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

#[derive(Debug, Clone)]
pub struct Sampler {
    pub bounds: Vec<(f64, f64)>,
    /// Axes of non-zero width.
    free: Vec<usize>,
    pub corners: u64,
    pub seed: u64,
    /// Axes from here on are signal values (noise per step, disturbance per piece): drawn
    /// per sample from one of four families, so that the worst cases a constant reading
    /// misses are among the samples: all at the low end, all at the high end, bang-bang
    /// (each value at an end, at random) or uniform.
    pub signal_from: usize,
}

/// The axis key of a sample's signal family (no state axis uses it).
const FAMILY_AXIS: u64 = u64::MAX;

impl Sampler {
    pub fn new(bounds: Vec<(f64, f64)>, seed: u64) -> Sampler {
        Sampler::with_signals(bounds, seed, usize::MAX)
    }

    /// A sampler whose axes from `signal_from` on are signal values.
    pub fn with_signals(bounds: Vec<(f64, f64)>, seed: u64, signal_from: usize) -> Sampler {
        let signal_from = signal_from.min(bounds.len());
        let free: Vec<usize> = (0..signal_from).filter(|&j| bounds[j].0 != bounds[j].1).collect();
        let corners = if free.is_empty() {
            0
        } else if free.len() <= MAX_CORNER_AXES {
            1u64 << free.len()
        } else {
            0
        };
        Sampler { bounds, free, corners, seed, signal_from }
    }

    pub fn dim(&self) -> usize {
        self.bounds.len()
    }

    /// Axes of non-zero width.
    pub fn free_axes(&self) -> &[usize] {
        &self.free
    }

    /// Sample `index`: corner `index` (bit `b` selects the upper end of the `b`-th
    /// non-degenerate axis) for `index < corners`, then the centre, then uniform points.
    pub fn point(&self, index: u64, out: &mut [f64]) {
        let family = (uniform(self.seed, index, FAMILY_AXIS) * 4.0) as u8;
        for (j, (o, &(lo, hi))) in out.iter_mut().zip(&self.bounds).enumerate() {
            *o = if lo == hi {
                lo
            } else if j >= self.signal_from {
                let u = uniform(self.seed, index, j as u64);
                match family {
                    0 => lo,
                    1 => hi,
                    2 if u < 0.5 => lo,
                    2 => hi,
                    _ => (lo + (hi - lo) * u).min(hi),
                }
            } else if index < self.corners {
                let bit = self.free.iter().position(|&f| f == j).unwrap_or(0);
                if (index >> bit) & 1 == 1 { hi } else { lo }
            } else if index == self.corners {
                lo + 0.5 * (hi - lo)
            } else {
                (lo + (hi - lo) * uniform(self.seed, index, j as u64)).min(hi)
            };
        }
    }
}
