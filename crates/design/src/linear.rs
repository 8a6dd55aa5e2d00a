//! Linearisation (23) about an operating point, analytic and numerical.
//!
//! x = (Δt, Δω_u, Δω_r), u = (Δu_u, Δu_r); radii (and so inertias) are frozen at the
//! operating point, as in the paper.
//!
//! docs/model.md §3 states (23) with `A[0][2] = K R_r`. The exact Jacobian of (3),
//! `dt/dt = K (R_r ω_r − R_u ω_u) − t R_r ω_r / L`, has `A[0][2] = K R_r − t̄ R_r / L`;
//! the two differ by the relative amount `t̄ / (K L)` (0.17 % at the defaults).
//! [`model23`] is the form of docs/model.md §3 and is what the gain design uses (it reproduces the
//! gains of docs/model.md §4); [`jacobian_exact`] is the exact one, which the numerical
//! Jacobian of the plant's own right-hand side must match.

use crate::error::DesignError;
use nalgebra::{Matrix3, Matrix3x2};
use serde::Serialize;
use std::f64::consts::PI;
use webtension::plant::{Plant, PlantParams, PlantState};

/// An operating point: speed, radii, inertias, tension.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct OpPoint {
    /// rewind surface speed V̄_r \[m/s\]
    pub V_r: f64,
    pub R_u: f64,
    pub R_r: f64,
    /// J_u(R_u), J_r(R_r) \[kg m²\]
    pub J_u: f64,
    pub J_r: f64,
    /// operating tension \[N\]
    pub tension: f64,
}

impl OpPoint {
    pub fn new(p: &PlantParams, V_r: f64, R_u: f64, R_r: f64, tension: f64) -> Result<OpPoint, DesignError> {
        if !(R_u > 0.0 && R_r > 0.0 && V_r.is_finite() && tension.is_finite()) {
            return Err(DesignError::infeasible(
                "operating point",
                format!("needs R_u, R_r > 0 and finite V_r, t (got R_u={R_u}, R_r={R_r}, V_r={V_r}, t={tension})"),
            ));
        }
        Ok(OpPoint { V_r, R_u, R_r, J_u: p.inertia_u(R_u), J_r: p.inertia_r(R_r), tension })
    }

    /// Rewind radius when the unwind roll is at `R_u`, all web moved from one roll to the
    /// other (equal wound cross-section): `R_r² = R_r0² + R_u0² − R_u²`.
    pub fn rewind_radius_for(p: &PlantParams, R_u: f64) -> f64 {
        (p.R_r0 * p.R_r0 + p.R_u0 * p.R_u0 - R_u * R_u).max(0.0).sqrt()
    }
}

/// `ẋ = A x + B u`.
#[derive(Debug, Clone, Copy)]
pub struct LinearModel {
    pub A: Matrix3<f64>,
    pub B: Matrix3x2<f64>,
    pub op: OpPoint,
}

fn b_matrix(p: &PlantParams, op: &OpPoint) -> Matrix3x2<f64> {
    Matrix3x2::new(0.0, 0.0, -p.K_u / op.J_u, 0.0, 0.0, p.K_r / op.J_r)
}

/// (23) as stated in docs/model.md §3.
pub fn model23(p: &PlantParams, op: &OpPoint) -> LinearModel {
    let A = Matrix3::new(
        -op.V_r / p.L,
        -p.K * op.R_u,
        p.K * op.R_r,
        op.R_u / op.J_u,
        -p.b_u / op.J_u,
        0.0,
        -op.R_r / op.J_r,
        0.0,
        -p.b_r / op.J_r,
    );
    LinearModel { A, B: b_matrix(p, op), op: *op }
}

/// The exact Jacobian of (1)-(5) in the slipping regime at the operating point.
pub fn jacobian_exact(p: &PlantParams, op: &OpPoint) -> LinearModel {
    let mut m = model23(p, op);
    m.A[(0, 2)] = p.K * op.R_r - op.tension * op.R_r / p.L;
    m
}

/// The steady state of the nonlinear plant at the operating point: the state (roll angles
/// that give the radii, speeds with `dt/dt = 0`) and the voltages that balance both rolls.
pub fn equilibrium(p: &PlantParams, op: &OpPoint) -> Result<(PlantState, f64, f64), DesignError> {
    if p.h.is_nan() || p.h <= 0.0 {
        return Err(DesignError::infeasible("equilibrium", "needs web thickness h > 0 to place the radii"));
    }
    let omega_r = op.V_r / op.R_r;
    let omega_u = op.V_r * (1.0 - op.tension / (p.K * p.L)) / op.R_u;
    let theta_u = 2.0 * PI * (p.R_u0 - op.R_u) / p.h;
    let theta_r = 2.0 * PI * (op.R_r - p.R_r0) / p.h;
    let ecc = p.W_u * p.e_u * (theta_u + p.phi_u).sin();
    let sgn = |w: f64| if w >= 0.0 { 1.0 } else { -1.0 };
    let u_u = (op.R_u * op.tension - p.b_u * omega_u - p.C_u * sgn(omega_u) - ecc) / p.K_u;
    let u_r = (op.R_r * op.tension + p.b_r * omega_r + p.C_r * sgn(omega_r)) / p.K_r;
    let s = PlantState { tension: op.tension, omega_u, omega_r, theta_u, theta_r, tension_lc: op.tension };
    Ok((s, u_u, u_r))
}

/// (A, B, the right-hand side at the equilibrium) of [`numerical_jacobian`].
pub type NumericalJacobian = (Matrix3<f64>, Matrix3x2<f64>, [f64; 3]);

/// Central-difference Jacobian of the plant's own right-hand side
/// ([`Plant::derivatives`]) with respect to (t, ω_u, ω_r) and (u_u, u_r), at the
/// equilibrium of `op`. Returns (A, B, the residual derivative at the equilibrium).
pub fn numerical_jacobian(p: &PlantParams, op: &OpPoint) -> Result<NumericalJacobian, DesignError> {
    let plant = Plant::new(p.clone()).map_err(|rule| DesignError::parameter("plant", rule))?;
    let (s0, u_u, u_r) = equilibrium(p, op)?;
    if s0.omega_u.abs() <= 100.0 * p.omega_eps || s0.omega_r.abs() <= 100.0 * p.omega_eps {
        return Err(DesignError::infeasible(
            "numerical Jacobian",
            "needs both rolls slipping (|ω| well above omega_eps)",
        ));
    }
    let f = |s: &PlantState, uu: f64, ur: f64| -> Result<[f64; 3], DesignError> {
        let d = plant.derivatives(s, uu, ur).map_err(DesignError::simulation("linearisation"))?;
        Ok([d[0], d[1], d[2]])
    };
    let f0 = f(&s0, u_u, u_r)?;
    let mut A = Matrix3::zeros();
    for j in 0..3 {
        let x = [s0.tension, s0.omega_u, s0.omega_r][j];
        let d = 1e-5 * x.abs().max(1.0);
        let mut sp = s0;
        let mut sm = s0;
        match j {
            0 => {
                sp.tension += d;
                sm.tension -= d;
            }
            1 => {
                sp.omega_u += d;
                sm.omega_u -= d;
            }
            _ => {
                sp.omega_r += d;
                sm.omega_r -= d;
            }
        }
        let (fp, fm) = (f(&sp, u_u, u_r)?, f(&sm, u_u, u_r)?);
        for i in 0..3 {
            A[(i, j)] = (fp[i] - fm[i]) / (2.0 * d);
        }
    }
    let mut B = Matrix3x2::zeros();
    for j in 0..2 {
        let d = 1e-4;
        let (fp, fm) = if j == 0 {
            (f(&s0, u_u + d, u_r)?, f(&s0, u_u - d, u_r)?)
        } else {
            (f(&s0, u_u, u_r + d)?, f(&s0, u_u, u_r - d)?)
        };
        for i in 0..3 {
            B[(i, j)] = (fp[i] - fm[i]) / (2.0 * d);
        }
    }
    Ok((A, B, f0))
}
