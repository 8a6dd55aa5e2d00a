//! Load-cell noise: white Gaussian noise of a given standard deviation, one draw per
//! communication step, from a seeded generator whose whole state is one `u64`, so the noise
//! is part of the FMU state (save/restore and serialization replay it).

use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// The noise source of the load cell.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LoadCellNoise {
    /// Standard deviation \[N\]; 0 = off.
    sd: f64,
    /// Generator state (splitmix64).
    rng: u64,
    /// The current sample \[N\].
    sample: f64,
}

impl LoadCellNoise {
    /// A noise source of standard deviation `sd` \[N\] seeded with `seed`, with its first sample drawn.
    pub fn new(sd: f64, seed: u64) -> LoadCellNoise {
        let mut n = LoadCellNoise { sd, rng: seed, sample: 0.0 };
        n.draw();
        n
    }

    /// Draws the next sample.
    pub fn draw(&mut self) {
        self.sample = if self.sd > 0.0 { self.sd * gaussian(&mut self.rng) } else { 0.0 };
    }

    /// The current sample \[N\].
    pub fn sample(&self) -> f64 {
        self.sample
    }

    /// The standard deviation \[N\].
    pub fn sd(&self) -> f64 {
        self.sd
    }

    /// A copy with another standard deviation (a tuned `noise_lc`), same generator state.
    pub fn with_sd(&self, sd: f64) -> LoadCellNoise {
        LoadCellNoise { sd, ..self.clone() }
    }

    /// Whether the sample is one this source can produce (finite; 0 when off).
    pub fn is_consistent(&self) -> bool {
        self.sample.is_finite() && (self.sd > 0.0 || self.sample == 0.0)
    }
}

/// splitmix64: a small, well-known generator.
fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A standard normal draw (Box-Muller) from two uniform draws in (0, 1].
fn gaussian(state: &mut u64) -> f64 {
    let u = |s: &mut u64| ((splitmix64(s) >> 11) as f64 + 1.0) / (1u64 << 53) as f64;
    let (u1, u2) = (u(state), u(state));
    (-2.0 * u1.ln()).sqrt() * (2.0 * PI * u2).cos()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeded_noise_has_its_standard_deviation_and_repeats() {
        let mut a = LoadCellNoise::new(0.05, 7);
        let mut b = LoadCellNoise::new(0.05, 7);
        let (mut s, mut s2) = (0.0, 0.0);
        let n = 200_000;
        for _ in 0..n {
            assert_eq!(a.sample(), b.sample());
            s += a.sample();
            s2 += a.sample() * a.sample();
            a.draw();
            b.draw();
        }
        let mean = s / n as f64;
        let sd = (s2 / n as f64 - mean * mean).sqrt();
        assert!(mean.abs() < 4.0 * 0.05 / (n as f64).sqrt(), "{mean}");
        assert!((sd / 0.05 - 1.0).abs() < 0.01, "{sd}");
        let off = LoadCellNoise::new(0.0, 7);
        assert_eq!(off.sample(), 0.0);
        assert!(off.is_consistent());
    }
}
