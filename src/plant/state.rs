//! The plant's state, what it shows to the outside, and its errors.

use serde::{Deserialize, Serialize};
use std::fmt;

/// Plant state (all SI).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlantState {
    /// Web tension \[N\], never negative.
    pub tension: f64,
    /// Unwind roll speed \[rad/s\].
    pub omega_u: f64,
    /// Rewind roll speed \[rad/s\].
    pub omega_r: f64,
    /// Unwind roll angle since start \[rad\].
    pub theta_u: f64,
    /// Rewind roll angle since start \[rad\].
    pub theta_r: f64,
    /// Load-cell lag state \[N\]; equals `tension` when `tau_lc = 0`.
    pub tension_lc: f64,
}

impl PlantState {
    /// Rolls at rest, angles 0, tension (and load cell) `tension`.
    pub fn at_rest(tension: f64) -> PlantState {
        PlantState { tension, omega_u: 0.0, omega_r: 0.0, theta_u: 0.0, theta_r: 0.0, tension_lc: tension }
    }

    /// The state as the integrator's vector `(t, ω_u, ω_r, θ_u, θ_r, t_lc)`.
    #[inline(always)]
    pub fn to_array(self) -> [f64; 6] {
        [self.tension, self.omega_u, self.omega_r, self.theta_u, self.theta_r, self.tension_lc]
    }

    /// The state from the integrator's vector.
    #[inline(always)]
    pub fn from_array(a: [f64; 6]) -> PlantState {
        PlantState { tension: a[0], omega_u: a[1], omega_r: a[2], theta_u: a[3], theta_r: a[4], tension_lc: a[5] }
    }

    /// `true` when every component is finite.
    pub fn is_finite(&self) -> bool {
        self.to_array().iter().all(|v| v.is_finite())
    }
}

/// What the plant shows to the outside (the WebPlant FMU outputs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantOutputs {
    /// Unwind roll speed \[rad/s\].
    pub omega_u: f64,
    /// Rewind roll speed \[rad/s\].
    pub omega_r: f64,
    /// Unwind roll angle since start \[rad\].
    pub theta_u: f64,
    /// Rewind roll angle since start \[rad\].
    pub theta_r: f64,
    /// Load-cell reading \[N\] (the lag state when `tau_lc > 0`).
    pub tension: f64,
    /// Unwind surface speed \[m/s\].
    pub v_u: f64,
    /// Rewind surface speed \[m/s\].
    pub v_r: f64,
    /// Unwind radius \[m\].
    pub R_u: f64,
    /// Rewind radius \[m\].
    pub R_r: f64,
}

/// Errors of the plant integration.
#[derive(Clone, Debug, PartialEq)]
pub enum PlantError {
    /// The unwind roll ran out of web: `R_u <= R_core`. `time_hint` is the time \[s\] from the
    /// start of the failing `advance` call to the start of the sub-step in which it happened
    /// (0 from `derivatives`).
    UnwindCoreReached {
        /// Time into the step \[s\].
        time_hint: f64,
        /// The radius reached \[m\].
        radius: f64,
    },
    /// The rewind roll turned backwards more than one turn past its core:
    /// `R_r0 + h θ_r/2π < R_core − h`.
    RewindCoreReached {
        /// Time into the step \[s\].
        time_hint: f64,
        /// The spiral radius reached \[m\].
        radius: f64,
    },
    /// A NaN/infinite input, or the state stopped being finite.
    NonFinite(String),
    /// A bad argument, e.g. a negative step size, or a step needing too much work.
    InvalidArgument(String),
}

impl fmt::Display for PlantError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PlantError::UnwindCoreReached { time_hint, radius } => write!(
                f,
                "unwind roll reached its core: R_u = {radius} m <= R_core ({time_hint} s into the step)"
            ),
            PlantError::RewindCoreReached { time_hint, radius } => write!(
                f,
                "rewind roll turned back more than one turn past its core: R_r0 + h theta_r/2pi = {radius} m < R_core - h ({time_hint} s into the step)"
            ),
            PlantError::NonFinite(s) => write!(f, "non-finite value: {s}"),
            PlantError::InvalidArgument(s) => write!(f, "invalid argument: {s}"),
        }
    }
}

impl std::error::Error for PlantError {}
