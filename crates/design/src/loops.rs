//! Decentralised loops (27), (28) and the closed MIMO loop (26).

use super::linear::LinearModel;
use super::poly::Poly;
use super::tf::Tf;
use crate::error::DesignError;
use nalgebra::{Complex, DMatrix, DVector};
use serde::Serialize;
use webtension::plant::PlantParams;

/// PI gains of both loops.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct PiGains {
    /// V/N, V/(N s)
    pub K_pt: f64,
    pub K_it: f64,
    /// V s/rad, V/rad
    pub K_ps: f64,
    pub K_is: f64,
}

/// `G_t(s) = Δt/Δu_u` with `Δω_r = 0` (the rewind speed change as a disturbance, Fig. 7).
pub fn tension_plant(m: &LinearModel) -> Result<Tf, DesignError> {
    // sub-system (Δt, Δω_u) driven by Δu_u
    let a = DMatrix::from_row_slice(2, 2, &[m.A[(0, 0)], m.A[(0, 1)], m.A[(1, 0)], m.A[(1, 1)]]);
    let b = DVector::from_vec(vec![m.B[(0, 0)], m.B[(1, 0)]]);
    let c = DVector::from_vec(vec![1.0, 0.0]);
    Tf::from_state_space(&a, &b, &c, 0.0)
}

/// `G_s(s) = Δω_r/Δu_r` with `Δω_u = 0` (Fig. 8).
pub fn speed_plant(m: &LinearModel) -> Result<Tf, DesignError> {
    // sub-system (Δt, Δω_r) driven by Δu_r
    let a = DMatrix::from_row_slice(2, 2, &[m.A[(0, 0)], m.A[(0, 2)], m.A[(2, 0)], m.A[(2, 2)]]);
    let b = DVector::from_vec(vec![m.B[(0, 1)], m.B[(2, 1)]]);
    let c = DVector::from_vec(vec![0.0, 1.0]);
    Tf::from_state_space(&a, &b, &c, 0.0)
}

/// (27) in the closed form of docs/model.md §3 (for checking [`tension_plant`]).
pub fn tension_plant_formula(p: &PlantParams, m: &LinearModel) -> Result<Tf, DesignError> {
    let o = &m.op;
    Tf::from_descending(
        &[p.K * p.K_u * p.L * o.R_u],
        &[o.J_u * p.L, o.J_u * o.V_r + p.L * p.b_u, p.K * p.L * o.R_u * o.R_u + o.V_r * p.b_u],
    )
}

/// (28) in the closed form of docs/model.md §3.
pub fn speed_plant_formula(p: &PlantParams, m: &LinearModel) -> Result<Tf, DesignError> {
    let o = &m.op;
    Tf::from_descending(
        &[p.K_r * p.L, p.K_r * o.V_r],
        &[o.J_r * p.L, o.J_r * o.V_r + p.L * p.b_r, p.K * p.L * o.R_r * o.R_r + o.V_r * p.b_r],
    )
}

/// The closed MIMO loop (26) with the PI laws (24), (25) on measured tension and speed.
/// State `(Δt, Δω_u, Δω_r, ∫e_t, ∫e_s)`, inputs `(Δt_ref, Δω_r,ref, d_u)` where `d_u` is a
/// torque disturbance on the unwind shaft (the eccentricity torque `W_u e_u sin(θ_u+φ_u)`,
/// entering (1) with a minus sign), outputs `(Δt, Δω_r)`.
#[derive(Debug, Clone)]
pub struct ClosedLoop {
    pub A: DMatrix<f64>,
    pub B: DMatrix<f64>,
    pub C: DMatrix<f64>,
}

pub const IN_T_REF: usize = 0;
pub const IN_W_REF: usize = 1;
pub const IN_ECC: usize = 2;
pub const OUT_T: usize = 0;
pub const OUT_W_R: usize = 1;

impl ClosedLoop {
    pub fn new(m: &LinearModel, g: &PiGains) -> ClosedLoop {
        let mut a = DMatrix::<f64>::zeros(5, 5);
        let mut b = DMatrix::<f64>::zeros(5, 3);
        for i in 0..3 {
            for j in 0..3 {
                a[(i, j)] = m.A[(i, j)];
            }
        }
        // u = F x + G r,  u_u = K_pt (t_ref − t) + K_it z_t,  u_r = K_ps (w_ref − ω_r) + K_is z_s
        let f = DMatrix::from_row_slice(2, 5, &[-g.K_pt, 0.0, 0.0, g.K_it, 0.0, 0.0, 0.0, -g.K_ps, 0.0, g.K_is]);
        let gr = DMatrix::from_row_slice(2, 2, &[g.K_pt, 0.0, 0.0, g.K_ps]);
        let bp = DMatrix::from_fn(3, 2, |i, j| m.B[(i, j)]);
        let bf = &bp * f;
        let bg = &bp * gr;
        for i in 0..3 {
            for j in 0..5 {
                a[(i, j)] += bf[(i, j)];
            }
            for j in 0..2 {
                b[(i, j)] = bg[(i, j)];
            }
        }
        a[(3, 0)] = -1.0;
        a[(4, 2)] = -1.0;
        b[(3, IN_T_REF)] = 1.0;
        b[(4, IN_W_REF)] = 1.0;
        b[(1, IN_ECC)] = -1.0 / m.op.J_u;
        let mut c = DMatrix::<f64>::zeros(2, 5);
        c[(OUT_T, 0)] = 1.0;
        c[(OUT_W_R, 2)] = 1.0;
        ClosedLoop { A: a, B: b, C: c }
    }

    /// Transfer function from input `i` to output `o`.
    pub fn channel(&self, o: usize, i: usize) -> Result<Tf, DesignError> {
        let b = self.B.column(i).into_owned();
        let c = self.C.row(o).transpose().into_owned();
        Tf::from_state_space(&self.A, &b, &c, 0.0)
    }

    pub fn eigenvalues(&self) -> Result<Vec<Complex<f64>>, DesignError> {
        eigenvalues(&self.A)
    }
}

/// Eigenvalues of a square matrix, sorted by imaginary part (descending) then real part.
pub fn eigenvalues(a: &DMatrix<f64>) -> Result<Vec<Complex<f64>>, DesignError> {
    let mut v = webtension::numerics::eigenvalues(a).map_err(|e| DesignError::numerics(format!("eigenvalues: {e}")))?;
    sort_roots(&mut v);
    Ok(v)
}

pub fn sort_roots(v: &mut [Complex<f64>]) {
    v.sort_by(|x, y| y.im.total_cmp(&x.im).then(y.re.total_cmp(&x.re)));
}

/// Characteristic polynomial of a closed SISO loop `1 + L`.
pub fn closed_loop_poly(l: &Tf) -> Poly {
    l.den.add(&l.num)
}
