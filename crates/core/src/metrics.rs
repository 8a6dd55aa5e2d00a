//! The metrics of one start-up run (docs/studies.md, "Metrics"), for both faces (the
//! `webtension` command and the Python package). Sums are numpy's pairwise summation (the
//! first element, then the pairwise sum of the rest, as `np.add.reduce` does) and means divide
//! by n, as the project's first, numpy implementation computed them: result tables written
//! before hold the same doubles as the ones written now, and pairwise summation is the more
//! accurate one over 10,001 points anyway.

/// s: the web resonance rung by a corner of the profile has decayed (MODEL.md §5 E4).
pub const TRANSIENT: f64 = 2.0;
/// Relative tolerance of the saturation test.
pub const SATURATION_TOLERANCE: f64 = 1e-9;
/// Relative to the step: t_k >= c is t_k >= c - 1e-6 h.
pub const TIME_TOLERANCE: f64 = 1e-6;

/// The metric columns of the result table, in order, with their SI unit.
pub const COLUMNS: [(&str, &str); 9] = [
    ("max_abs_dev", "N"),
    ("rms_dev", "N"),
    ("max_abs_dev_steady", "N"),
    ("rms_dev_steady", "N"),
    ("final_tension", "N"),
    ("max_abs_u", "V"),
    ("saturation_time", "s"),
    ("settling_time_ramp_start", "s"),
    ("settling_time_ramp_end", "s"),
];

/// What a run records for its metrics.
pub const NEEDS: [&str; 3] = ["plant.tension", "controller.u_u", "controller.u_r"];

/// numpy's pairwise summation of `a` (`pairwise_sum_DOUBLE`, blocks of 128, 8 accumulators).
fn pairwise(a: &[f64]) -> f64 {
    let n = a.len();
    if n < 8 {
        let mut res = 0.0;
        for x in a {
            res += *x;
        }
        res
    } else if n <= 128 {
        let mut r = [0.0; 8];
        r.copy_from_slice(&a[..8]);
        let mut i = 8;
        while i < n - (n % 8) {
            for j in 0..8 {
                r[j] += a[i + j];
            }
            i += 8;
        }
        let mut res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
        while i < n {
            res += a[i];
            i += 1;
        }
        res
    } else {
        let mut n2 = n / 2;
        n2 -= n2 % 8;
        pairwise(&a[..n2]) + pairwise(&a[n2..])
    }
}

/// `np.add.reduce(a)` of a contiguous float64 array.
pub fn np_sum(a: &[f64]) -> f64 {
    match a.split_first() {
        None => 0.0,
        Some((first, rest)) => *first + pairwise(rest),
    }
}

fn np_max(a: impl Iterator<Item = f64>) -> f64 {
    // np.max propagates NaN
    let mut m = f64::NEG_INFINITY;
    for x in a {
        if x.is_nan() {
            return f64::NAN;
        }
        if x > m {
            m = x;
        }
    }
    m
}

fn settling(t: &[f64], dev: &[f64], c: f64, e: f64, band: f64, h: f64) -> f64 {
    let tol = TIME_TOLERANCE * h;
    if c > t[t.len() - 1] + tol {
        return f64::NAN;
    }
    let idx: Vec<usize> = (0..t.len()).filter(|&k| t[k] >= c - tol && t[k] <= e + tol).collect();
    let Some(&last) = idx.last() else { return f64::NAN };
    match idx.iter().rev().find(|&&k| dev[k].abs() > band) {
        None => 0.0,
        Some(&j) if j == last => f64::NAN,
        Some(&j) => t[j + 1] - c,
    }
}

/// The controller values the metrics need.
#[derive(Clone, Copy, Debug)]
pub struct Profile {
    /// Set point, N.
    pub t_ref: f64,
    /// Drive saturation, V.
    pub u_max: f64,
    /// Hold time before the ramp, s.
    pub t_hold: f64,
    /// Final line speed, m/s.
    pub v_final: f64,
    /// Ramp acceleration, m/s².
    pub accel: f64,
    /// Settling band, N.
    pub band: f64,
}

/// The metrics of one run, in [`COLUMNS`] order, from its time, tension, u_u and u_r.
pub fn metrics(t: &[f64], tension: &[f64], u_u: &[f64], u_r: &[f64], p: &Profile) -> [f64; 9] {
    let n = t.len();
    let dev: Vec<f64> = tension.iter().map(|x| x - p.t_ref).collect();
    let h = if n > 1 { t[1] - t[0] } else { 0.0 };
    let (c1, c2) = (p.t_hold, p.t_hold + p.v_final / p.accel);
    let steady_from = c2 + TRANSIENT - TIME_TOLERANCE * h;
    let steady: Vec<f64> = (0..n).filter(|&k| t[k] >= steady_from).map(|k| dev[k]).collect();
    let u: Vec<f64> = u_u.iter().zip(u_r).map(|(a, b)| np_maximum(a.abs(), b.abs())).collect();
    let limit = p.u_max * (1.0 - SATURATION_TOLERANCE);
    let saturated = u[..n.saturating_sub(1)].iter().filter(|x| **x >= limit).count();
    let rms = |d: &[f64]| {
        let sq: Vec<f64> = d.iter().map(|x| x * x).collect();
        (np_sum(&sq) / d.len() as f64).sqrt()
    };
    let (max_steady, rms_steady) =
        if steady.is_empty() { (f64::NAN, f64::NAN) } else { (np_max(steady.iter().map(|x| x.abs())), rms(&steady)) };
    [
        np_max(dev.iter().map(|x| x.abs())),
        rms(&dev),
        max_steady,
        rms_steady,
        tension[n - 1],
        np_max(u.iter().copied()),
        saturated as f64 * h,
        settling(t, &dev, c1, c2, p.band, h),
        settling(t, &dev, c2, t[n - 1], p.band, h),
    ]
}

fn np_maximum(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else if a >= b {
        a
    } else {
        b
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pairwise_sum_of_small_integers_is_exact() {
        let a: Vec<f64> = (1..=1000).map(|i| i as f64).collect();
        assert_eq!(np_sum(&a), 500500.0);
        assert_eq!(np_sum(&[]), 0.0);
        assert_eq!(np_sum(&[2.0]), 2.0);
    }

    /// t = 0, 0.5, ..., 0.5 (n - 1) s; u_r = -u_u / 2.
    fn synthetic(tension: &[f64], u_u: &[f64]) -> (Vec<f64>, Vec<f64>) {
        ((0..tension.len()).map(|k| k as f64 * 0.5).collect(), u_u.iter().map(|u| -u / 2.0).collect())
    }

    fn profile(t_hold: f64, v_final: f64) -> Profile {
        Profile { t_ref: 10.0, u_max: 2.0, t_hold, v_final, accel: 1.0, band: 0.3 }
    }

    #[test]
    fn metrics_follow_their_definitions() {
        // corners at 1.0 and 2.0 s; t_ref = 10 N; band 0.3 N
        let tension = [10.0, 10.0, 11.0, 10.5, 10.2, 10.0, 9.5, 9.9, 10.1, 10.0, 10.0];
        let u_u = [0.0, 1.0, 2.0, 2.0, 2.0, 1.0, 0.0, 0.0, 0.0, 0.0, 2.0];
        let (t, u_r) = synthetic(&tension, &u_u);
        let m = metrics(&t, &tension, &u_u, &u_r, &profile(1.0, 1.0));
        let dev: Vec<f64> = tension.iter().map(|x| x - 10.0).collect();
        let rms = (dev.iter().map(|d| d * d).sum::<f64>() / dev.len() as f64).sqrt();
        assert_eq!(m[0], 1.0, "max_abs_dev");
        assert!((m[1] - rms).abs() <= 1e-15 * rms, "rms_dev {} {rms}", m[1]);
        // after the transient: t >= 2.0 + 2.0 = 4.0 s: 10.1, 10.0, 10.0
        assert_eq!(m[2], (10.1f64 - 10.0).abs(), "max_abs_dev_steady");
        let rms_steady = ((10.1f64 - 10.0).powi(2) / 3.0).sqrt();
        assert!((m[3] - rms_steady).abs() <= 1e-15 * rms_steady, "rms_dev_steady");
        assert_eq!((m[4], m[5]), (10.0, 2.0), "final_tension, max_abs_u");
        // steps starting saturated: k = 2, 3, 4 (u_u = 2); k = 10 is the last point, no step after it
        assert_eq!(m[6], 3.0 * 0.5, "saturation_time");
        // after c1 = 1.0 over [1.0, 2.0]: |dev| = 1.0, 0.5, 0.2: last outside at 1.5, settles at 2.0
        assert_eq!(m[7], 1.0, "settling_time_ramp_start");
        // after c2 = 2.0 over [2.0, 5.0]: 0.2, 0.0, 0.5, 0.1, 0.1, 0, 0: last outside 3.0, settles 3.5
        assert_eq!(m[8], 1.5, "settling_time_ramp_end");
    }

    #[test]
    fn metrics_not_settled_and_after_the_stop_are_nan() {
        let inside = [10.0, 10.0, 10.0, 10.1, 10.0]; // t = 0 ... 2 s
        let (t, u_r) = synthetic(&inside, &[0.0; 5]);
        let m = metrics(&t, &inside, &[0.0; 5], &u_r, &profile(1.0, 5.0));
        assert_eq!(m[7], 0.0, "inside the band over [1.0, 2.0]");
        assert!(m[8].is_nan(), "c2 = 6.0 s, after the stop");
        assert!(m[2].is_nan(), "no steady part");
        let late = [10.0, 10.0, 10.0, 10.0, 11.0];
        let m = metrics(&t, &late, &[0.0; 5], &u_r, &profile(0.5, 0.5));
        assert!(m[8].is_nan(), "still outside the band at the last point");
    }
}
