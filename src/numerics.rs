//! Numerics shared by the plant, the controller and the design tool: one classical RK4 step
//! and the eigenvalues (spectral radius) of a real square matrix.

use nalgebra::{Complex, DMatrix};

/// One classical fourth-order Runge-Kutta step of `dx/dt = f(t, x)` from `(t, x)` by `h`:
///
/// ```text
/// k1 = f(t, x),            k2 = f(t + h/2, x + h/2 k1),
/// k3 = f(t + h/2, x + h/2 k2),   k4 = f(t + h, x + h k3),
/// x(t + h) = x + h/6 (k1 + 2 (k2 + k3) + k4)
/// ```
///
/// The right-hand side may fail (a state leaves the model's domain); the error is passed on.
/// The arithmetic is written out in this order once, so every user gets the same doubles.
///
/// ```
/// // dx/dt = -x from x = 1: one step of 0.1 is exp(-0.1) to 4th order
/// let x = webtension::numerics::rk4_step(0.0, &[1.0], 0.1, |_, x| Ok::<_, ()>([-x[0]])).unwrap();
/// assert!((x[0] - (-0.1f64).exp()).abs() < 1e-7);
/// ```
#[inline(always)]
pub fn rk4_step<const N: usize, E>(
    t: f64,
    x: &[f64; N],
    h: f64,
    mut f: impl FnMut(f64, &[f64; N]) -> Result<[f64; N], E>,
) -> Result<[f64; N], E> {
    let half = 0.5 * h;
    let k1 = f(t, x)?;
    let k2 = f(t + half, &axpy(x, half, &k1))?;
    let k3 = f(t + half, &axpy(x, half, &k2))?;
    let k4 = f(t + h, &axpy(x, h, &k3))?;
    let c = h / 6.0;
    let mut out = [0.0; N];
    for i in 0..N {
        out[i] = x[i] + c * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
    }
    Ok(out)
}

#[inline(always)]
fn axpy<const N: usize>(x: &[f64; N], a: f64, k: &[f64; N]) -> [f64; N] {
    let mut y = [0.0; N];
    for i in 0..N {
        y[i] = x[i] + a * k[i];
    }
    y
}

/// `x.ceil()`, computed inline: `f64::ceil` is a call into libm on x86-64 without SSE4.1 (the
/// baseline the FMU binaries are built for), and the step functions of both models take a
/// ceiling on every call. Bit for bit the IEEE result, signed zero and NaN included.
///
/// ```
/// use webtension::numerics::ceil;
/// for x in [0.0, -0.0, 0.3, -0.3, 1.0, 2.5, -2.5, 4.000000001, 1e300, f64::INFINITY] {
///     assert_eq!(ceil(x).to_bits(), x.ceil().to_bits(), "{x}");
/// }
/// assert!(ceil(f64::NAN).is_nan());
/// ```
#[inline]
pub fn ceil(x: f64) -> f64 {
    // |x| >= 2^52 (or infinite, or NaN): already integral (or NaN)
    if x.is_nan() || x.abs() >= 4_503_599_627_370_496.0 {
        return x;
    }
    let t = x as i64 as f64; // truncated toward zero, exactly
    let c = if t < x { t + 1.0 } else { t };
    if c == 0.0 {
        0.0f64.copysign(x)
    } else {
        c
    }
}

/// The eigenvalues of a real square matrix (from its real Schur form), unsorted.
/// An error if the matrix is not square, has a non-finite entry, or the iteration fails.
pub fn eigenvalues(m: &DMatrix<f64>) -> Result<Vec<Complex<f64>>, String> {
    if !m.is_square() {
        return Err(format!("eigenvalues of a non-square {}x{} matrix", m.nrows(), m.ncols()));
    }
    if m.iter().any(|x| !x.is_finite()) {
        return Err("matrix has a non-finite entry".into());
    }
    let schur = nalgebra::linalg::Schur::try_new(m.clone(), f64::EPSILON, 100_000)
        .ok_or_else(|| "eigenvalue iteration did not converge".to_string())?;
    Ok(schur.complex_eigenvalues().iter().copied().collect())
}

/// The spectral radius `max |λ|` of a real square matrix.
pub fn spectral_radius(m: &DMatrix<f64>) -> Result<f64, String> {
    Ok(eigenvalues(m)?.iter().map(|z| z.norm()).fold(0.0, f64::max))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rk4_is_fourth_order() {
        // dx/dt = t x from x(0) = 1: x(1) = e^{1/2}; halving h divides the error by ~16
        let run = |n: usize| {
            let h = 1.0 / n as f64;
            let mut x = [1.0];
            for k in 0..n {
                x = rk4_step(k as f64 * h, &x, h, |t, x| Ok::<_, ()>([t * x[0]])).unwrap();
            }
            (x[0] - 0.5f64.exp()).abs()
        };
        let ratio = run(20) / run(40);
        assert!(ratio > 14.0 && ratio < 18.0, "{ratio}");
    }

    #[test]
    fn rk4_passes_errors_on() {
        let r = rk4_step(0.0, &[1.0, 2.0], 0.1, |_, x| if x[0] > 1.0 { Err("left") } else { Ok([0.1, 0.0]) });
        assert_eq!(r, Err("left"));
    }

    #[test]
    fn spectral_radius_of_a_rotation_and_bad_input() {
        let m = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -1.0, 0.0]);
        assert!((spectral_radius(&m).unwrap() - 1.0).abs() < 1e-12);
        let m = DMatrix::from_row_slice(2, 2, &[1.0, f64::NAN, 0.0, 1.0]);
        assert!(spectral_radius(&m).is_err());
        assert!(eigenvalues(&DMatrix::zeros(2, 3)).is_err());
    }
}
