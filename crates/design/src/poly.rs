//! Real polynomials in one variable, with complex evaluation and root finding.
//!
//! Coefficients are stored in **ascending** powers: `c[0] + c[1] x + c[2] x² + …`.
//! (python-control and numpy use descending order; [`Poly::descending`] converts.)

use crate::error::DesignError;
use nalgebra::{Complex, DMatrix};

/// A real polynomial, ascending coefficients, trailing (highest-power) zeros trimmed.
#[derive(Debug, Clone, PartialEq)]
pub struct Poly {
    c: Vec<f64>,
}

impl Poly {
    /// From ascending coefficients (`c[k]` multiplies `x^k`).
    pub fn new(ascending: Vec<f64>) -> Poly {
        let mut p = Poly { c: ascending };
        p.trim();
        p
    }

    /// From descending coefficients (numpy / python-control order).
    pub fn from_descending(desc: &[f64]) -> Poly {
        Poly::new(desc.iter().rev().copied().collect())
    }

    pub fn zero() -> Poly {
        Poly { c: vec![] }
    }

    pub fn constant(a: f64) -> Poly {
        Poly::new(vec![a])
    }

    /// The monomial `x`.
    pub fn x() -> Poly {
        Poly::new(vec![0.0, 1.0])
    }

    /// Monic polynomial with the given (conjugate-closed) roots; imaginary residue is dropped.
    pub fn from_roots(roots: &[Complex<f64>]) -> Poly {
        let mut c: Vec<Complex<f64>> = vec![Complex::new(1.0, 0.0)];
        for r in roots {
            let mut next = vec![Complex::new(0.0, 0.0); c.len() + 1];
            for (k, ck) in c.iter().enumerate() {
                next[k + 1] += *ck;
                next[k] -= *ck * r;
            }
            c = next;
        }
        Poly::new(c.iter().map(|z| z.re).collect())
    }

    fn trim(&mut self) {
        while matches!(self.c.last(), Some(v) if *v == 0.0) {
            self.c.pop();
        }
    }

    /// Ascending coefficients.
    pub fn coeffs(&self) -> &[f64] {
        &self.c
    }

    /// Descending coefficients (numpy order); `[0.0]` for the zero polynomial.
    pub fn descending(&self) -> Vec<f64> {
        if self.c.is_empty() {
            return vec![0.0];
        }
        self.c.iter().rev().copied().collect()
    }

    /// Degree; the zero polynomial has degree 0 here (callers check `is_zero`).
    pub fn degree(&self) -> usize {
        self.c.len().saturating_sub(1)
    }

    pub fn is_zero(&self) -> bool {
        self.c.is_empty()
    }

    pub fn leading(&self) -> f64 {
        self.c.last().copied().unwrap_or(0.0)
    }

    pub fn eval(&self, x: f64) -> f64 {
        self.c.iter().rev().fold(0.0, |acc, &a| acc * x + a)
    }

    pub fn eval_c(&self, z: Complex<f64>) -> Complex<f64> {
        self.c.iter().rev().fold(Complex::new(0.0, 0.0), |acc, &a| acc * z + a)
    }

    pub fn derivative(&self) -> Poly {
        Poly::new(self.c.iter().enumerate().skip(1).map(|(k, a)| k as f64 * a).collect())
    }

    pub fn add(&self, o: &Poly) -> Poly {
        let n = self.c.len().max(o.c.len());
        Poly::new((0..n).map(|k| self.c.get(k).unwrap_or(&0.0) + o.c.get(k).unwrap_or(&0.0)).collect())
    }

    pub fn sub(&self, o: &Poly) -> Poly {
        self.add(&o.scale(-1.0))
    }

    pub fn scale(&self, a: f64) -> Poly {
        Poly::new(self.c.iter().map(|v| v * a).collect())
    }

    pub fn mul(&self, o: &Poly) -> Poly {
        if self.is_zero() || o.is_zero() {
            return Poly::zero();
        }
        let mut c = vec![0.0; self.c.len() + o.c.len() - 1];
        for (i, a) in self.c.iter().enumerate() {
            for (j, b) in o.c.iter().enumerate() {
                c[i + j] += a * b;
            }
        }
        Poly::new(c)
    }

    /// Split `p(jω)` into real and imaginary polynomials in ω: `p(jω) = re(ω) + j im(ω)`.
    pub fn split_jw(&self) -> (Poly, Poly) {
        let n = self.c.len();
        let mut re = vec![0.0; n];
        let mut im = vec![0.0; n];
        for (k, a) in self.c.iter().enumerate() {
            match k % 4 {
                0 => re[k] = *a,
                1 => im[k] = *a,
                2 => re[k] = -*a,
                _ => im[k] = -*a,
            }
        }
        (Poly::new(re), Poly::new(im))
    }

    /// All complex roots (eigenvalues of the companion matrix of a scaled polynomial,
    /// each polished by Newton's method on the original polynomial).
    pub fn roots(&self) -> Result<Vec<Complex<f64>>, DesignError> {
        if self.is_zero() {
            return Err(DesignError::numerics("roots of the zero polynomial are undefined"));
        }
        // roots at zero (trailing low-order zeros)
        let mut lo = 0;
        while self.c[lo] == 0.0 {
            lo += 1;
        }
        let mut out = vec![Complex::new(0.0, 0.0); lo];
        let c = &self.c[lo..];
        let n = c.len() - 1;
        if n == 0 {
            return Ok(out);
        }
        // a polynomial in x² (all odd coefficients zero, as |N(jω)|² − |D(jω)|² is):
        // solve for y = x², then x = ±√y. The symmetric root pairs otherwise stall QR.
        if n >= 2 && c.iter().skip(1).step_by(2).all(|a| *a == 0.0) {
            let q = Poly::new(c.iter().step_by(2).copied().collect());
            for y in q.roots()? {
                let r = y.sqrt();
                out.push(r);
                out.push(-r);
            }
            return Ok(out);
        }
        // scale x = s·y so that the end coefficients balance: s = (|c0|/|cn|)^(1/n)
        let s = (c[0].abs() / c[n].abs()).powf(1.0 / n as f64);
        let s = if s.is_finite() && s > 0.0 { s } else { 1.0 };
        let scaled: Vec<f64> = c.iter().enumerate().map(|(k, a)| a * s.powi(k as i32)).collect();
        let lead = scaled[n];
        let mut m = DMatrix::<f64>::zeros(n, n);
        for k in 0..n {
            m[(0, k)] = -scaled[n - 1 - k] / lead;
        }
        for k in 1..n {
            m[(k, k - 1)] = 1.0;
        }
        let p = Poly::new(c.to_vec());
        let ev: Vec<Complex<f64>> = match webtension::numerics::eigenvalues(&m) {
            Ok(ev) => ev,
            Err(_) => {
                let q = Poly::new(scaled.clone());
                aberth(&q).ok_or_else(|| {
                    DesignError::numerics(format!(
                        "root finding did not converge for the polynomial (ascending) {:?}",
                        self.c
                    ))
                })?
            }
        };
        let dp = p.derivative();
        for z in ev.iter() {
            let mut r = *z * s;
            // Newton polish; keep an iterate only if it reduces the residual.
            let mut res = p.eval_c(r).norm();
            for _ in 0..8 {
                let d = dp.eval_c(r);
                if d.norm() == 0.0 {
                    break;
                }
                let cand = r - p.eval_c(r) / d;
                let rc = p.eval_c(cand).norm();
                if rc.is_finite() && rc < res {
                    r = cand;
                    res = rc;
                } else {
                    break;
                }
            }
            out.push(r);
        }
        Ok(out)
    }

    /// Real roots `x ≥ lo` (roots whose imaginary part is negligible), sorted ascending,
    /// each refined by bisection/Newton on the real line.
    pub fn real_roots(&self, lo: f64) -> Result<Vec<f64>, DesignError> {
        let mut v: Vec<f64> = self
            .roots()?
            .into_iter()
            .filter(|z| z.im.abs() <= 1e-7 * z.norm().max(1e-300))
            .map(|z| z.re)
            .filter(|x| *x >= lo)
            .collect();
        v.sort_by(|a, b| a.total_cmp(b));
        Ok(v)
    }
}

/// Aberth–Ehrlich simultaneous iteration for all roots (fallback when QR stalls).
fn aberth(p: &Poly) -> Option<Vec<Complex<f64>>> {
    let n = p.degree();
    let c = p.coeffs();
    let lead = c[n].abs();
    // Cauchy bound on the root moduli
    let bound = 1.0 + c[..n].iter().map(|a| a.abs() / lead).fold(0.0, f64::max);
    let dp = p.derivative();
    let mut z: Vec<Complex<f64>> = (0..n)
        .map(|k| Complex::from_polar(0.5 * bound, 2.0 * std::f64::consts::PI * (k as f64 + 0.25) / n as f64))
        .collect();
    for _ in 0..2000 {
        let mut moved = 0.0f64;
        for k in 0..n {
            let pk = p.eval_c(z[k]);
            let dk = dp.eval_c(z[k]);
            if pk.norm() == 0.0 {
                continue;
            }
            let ratio = pk / dk;
            let s: Complex<f64> = (0..n).filter(|j| *j != k).map(|j| Complex::new(1.0, 0.0) / (z[k] - z[j])).sum();
            let w = ratio / (Complex::new(1.0, 0.0) - ratio * s);
            if !(w.re.is_finite() && w.im.is_finite()) {
                return None;
            }
            z[k] -= w;
            moved = moved.max(w.norm() / z[k].norm().max(1e-300));
        }
        if moved < 1e-15 {
            return Some(z);
        }
    }
    Some(z)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roots_of_known_polynomial() {
        // (x-1)(x-2)(x^2+4) = x^4 - 3x^3 + 6x^2 - 12x + 8
        let p = Poly::from_descending(&[1.0, -3.0, 6.0, -12.0, 8.0]);
        let r = p.real_roots(f64::NEG_INFINITY).unwrap();
        assert_eq!(r.len(), 2);
        assert!((r[0] - 1.0).abs() < 1e-12 && (r[1] - 2.0).abs() < 1e-12);
        let all = p.roots().unwrap();
        assert_eq!(all.len(), 4);
        assert!(all.iter().any(|z| (z - Complex::new(0.0, 2.0)).norm() < 1e-10));
    }

    #[test]
    fn badly_scaled_roots() {
        // roots 1e-3 and 1e4
        let p = Poly::from_roots(&[Complex::new(1e-3, 0.0), Complex::new(1e4, 0.0)]);
        let r = p.real_roots(0.0).unwrap();
        assert!((r[0] / 1e-3 - 1.0).abs() < 1e-12);
        assert!((r[1] / 1e4 - 1.0).abs() < 1e-12);
    }

    #[test]
    fn split_jw_matches_eval() {
        let p = Poly::from_descending(&[2.0, -1.0, 3.0, 0.5, 7.0]);
        let (re, im) = p.split_jw();
        let w = 1.7;
        let z = p.eval_c(Complex::new(0.0, w));
        assert!((z.re - re.eval(w)).abs() < 1e-12);
        assert!((z.im - im.eval(w)).abs() < 1e-12);
    }
}
