//! SISO continuous-time transfer functions and their frequency responses, as values.

use super::poly::Poly;
use crate::error::DesignError;
use nalgebra::{Complex, DMatrix, DVector};
use serde::Serialize;

/// `G(s) = num(s) / den(s)`.
#[derive(Debug, Clone, PartialEq)]
pub struct Tf {
    pub num: Poly,
    pub den: Poly,
}

/// A frequency response on a grid: complex values, magnitude, unwrapped phase.
#[derive(Debug, Clone, Serialize)]
pub struct FreqResponse {
    /// rad/s
    pub omega: Vec<f64>,
    pub re: Vec<f64>,
    pub im: Vec<f64>,
    /// |G(jω)|
    pub mag: Vec<f64>,
    /// 20 log10 |G(jω)|
    pub mag_db: Vec<f64>,
    /// ∠G(jω) in degrees, unwrapped along the grid starting in (−180°, 180°]
    pub phase_deg: Vec<f64>,
}

impl Tf {
    pub fn new(num: Poly, den: Poly) -> Result<Tf, DesignError> {
        if den.is_zero() {
            return Err(DesignError::numerics("transfer function with zero denominator"));
        }
        Ok(Tf { num, den })
    }

    /// From descending coefficients (python-control order).
    pub fn from_descending(num: &[f64], den: &[f64]) -> Result<Tf, DesignError> {
        Tf::new(Poly::from_descending(num), Poly::from_descending(den))
    }

    /// PI controller `K_p + K_i / s = (K_p s + K_i) / s`.
    pub fn pi(kp: f64, ki: f64) -> Tf {
        Tf { num: Poly::new(vec![ki, kp]), den: Poly::x() }
    }

    pub fn eval(&self, s: Complex<f64>) -> Complex<f64> {
        self.num.eval_c(s) / self.den.eval_c(s)
    }

    pub fn eval_jw(&self, w: f64) -> Complex<f64> {
        self.eval(Complex::new(0.0, w))
    }

    pub fn mul(&self, o: &Tf) -> Tf {
        Tf { num: self.num.mul(&o.num), den: self.den.mul(&o.den) }
    }

    /// Unity negative feedback of a loop gain: `L / (1 + L)`.
    pub fn feedback_unity(&self) -> Tf {
        Tf { num: self.num.clone(), den: self.den.add(&self.num) }
    }

    pub fn poles(&self) -> Result<Vec<Complex<f64>>, DesignError> {
        self.den.roots()
    }

    pub fn zeros(&self) -> Result<Vec<Complex<f64>>, DesignError> {
        if self.num.is_zero() {
            return Ok(vec![]);
        }
        self.num.roots()
    }

    /// `G(0)`; infinite for a pole at the origin.
    pub fn dc_gain(&self) -> f64 {
        self.num.eval(0.0) / self.den.eval(0.0)
    }

    /// Frequency response on a grid of frequencies (rad/s).
    pub fn freq_response(&self, omega: &[f64]) -> FreqResponse {
        let vals: Vec<Complex<f64>> = omega.iter().map(|w| self.eval_jw(*w)).collect();
        FreqResponse::from_values(omega, &vals)
    }

    /// Transfer function `c (sI − A)⁻¹ b + d` of a SISO channel of a state-space model,
    /// by the Faddeev–LeVerrier recursion (characteristic polynomial and adjugate together).
    pub fn from_state_space(a: &DMatrix<f64>, b: &DVector<f64>, c: &DVector<f64>, d: f64) -> Result<Tf, DesignError> {
        let n = a.nrows();
        if a.ncols() != n || b.len() != n || c.len() != n {
            return Err(DesignError::numerics("state-space dimensions do not agree"));
        }
        // det(sI − A) = s^n + a1 s^{n-1} + … + an ; adj(sI − A) = Σ_k M_k s^{n-1-k}
        let mut m = DMatrix::<f64>::identity(n, n);
        let mut charp = vec![1.0]; // descending
        let mut numd = Vec::with_capacity(n); // descending, degree n-1
        for k in 1..=n {
            numd.push((c.transpose() * &m * b)[(0, 0)]);
            let am = a * &m;
            let ak = -am.trace() / k as f64;
            charp.push(ak);
            m = am + DMatrix::<f64>::identity(n, n) * ak;
        }
        let den = Poly::from_descending(&charp);
        let mut num = Poly::from_descending(&numd);
        if d != 0.0 {
            num = num.add(&den.scale(d));
        }
        Tf::new(num, den)
    }
}

impl FreqResponse {
    pub fn from_values(omega: &[f64], vals: &[Complex<f64>]) -> FreqResponse {
        let mut phase = Vec::with_capacity(vals.len());
        let mut prev: Option<f64> = None;
        for z in vals {
            let mut p = z.im.atan2(z.re).to_degrees();
            if let Some(q) = prev {
                while p - q > 180.0 {
                    p -= 360.0;
                }
                while p - q < -180.0 {
                    p += 360.0;
                }
            }
            prev = Some(p);
            phase.push(p);
        }
        FreqResponse {
            omega: omega.to_vec(),
            re: vals.iter().map(|z| z.re).collect(),
            im: vals.iter().map(|z| z.im).collect(),
            mag: vals.iter().map(|z| z.norm()).collect(),
            mag_db: vals.iter().map(|z| 20.0 * z.norm().log10()).collect(),
            phase_deg: phase,
        }
    }

    /// Peak magnitude and the frequency where it occurs (on the grid).
    pub fn peak(&self) -> (f64, f64) {
        let mut best = (f64::NEG_INFINITY, f64::NAN);
        for (m, w) in self.mag.iter().zip(&self.omega) {
            if *m > best.0 {
                best = (*m, *w);
            }
        }
        best
    }
}

/// `n` logarithmically spaced frequencies from `w_min` to `w_max` inclusive.
pub fn logspace(w_min: f64, w_max: f64, n: usize) -> Vec<f64> {
    if n < 2 {
        return vec![w_min];
    }
    let (a, b) = (w_min.log10(), w_max.log10());
    (0..n).map(|k| 10f64.powf(a + (b - a) * k as f64 / (n - 1) as f64)).collect()
}

/// Complex frequency response of a state-space channel by direct solve of `(jωI − A) x = b`
/// (an independent check of [`Tf::from_state_space`]).
pub fn ss_response(a: &DMatrix<f64>, b: &DVector<f64>, c: &DVector<f64>, w: f64) -> Result<Complex<f64>, DesignError> {
    let n = a.nrows();
    let m = DMatrix::<Complex<f64>>::from_fn(n, n, |i, j| {
        let diag = if i == j { Complex::new(0.0, w) } else { Complex::new(0.0, 0.0) };
        diag - Complex::new(a[(i, j)], 0.0)
    });
    let bc = DVector::<Complex<f64>>::from_fn(n, |i, _| Complex::new(b[i], 0.0));
    let x = m.lu().solve(&bc).ok_or_else(|| DesignError::numerics(format!("jωI − A is singular at ω = {w} rad/s")))?;
    Ok((0..n).map(|i| x[i] * c[i]).sum())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn state_space_to_tf_matches_direct_solve() {
        let a = DMatrix::from_row_slice(3, 3, &[-1.0, 2.0, 0.0, -3.0, -0.5, 1.0, 0.0, -1.0, -4.0]);
        let b = DVector::from_vec(vec![0.0, 1.0, 2.0]);
        let c = DVector::from_vec(vec![1.0, 0.0, 0.5]);
        let g = Tf::from_state_space(&a, &b, &c, 0.0).unwrap();
        for w in [0.1, 1.0, 3.0, 50.0] {
            let z1 = g.eval_jw(w);
            let z2 = ss_response(&a, &b, &c, w).unwrap();
            assert!((z1 - z2).norm() < 1e-12 * z2.norm().max(1.0));
        }
    }

    #[test]
    fn pi_phase_is_minus_atan() {
        let c = Tf::pi(2.0, 1.0);
        let z = c.eval_jw(0.5);
        assert!((z.arg().to_degrees() + 45.0).abs() < 1e-12);
    }
}
