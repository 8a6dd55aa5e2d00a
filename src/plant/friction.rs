//! Karnopp stick-slip friction of one roll (docs/model.md §1, (6)-(8)): viscous (bearing)
//! `b ω` plus Coulomb `C sgn ω` while sliding; held by static friction up to `C_s` at rest.

/// Relative slack of the stick test, see [`is_stuck_torque`].
pub const STICK_REL_TOL: f64 = 1e-12;
/// Absolute slack of the stick test \[N·m\], see [`is_stuck_torque`].
pub const STICK_ABS_TOL: f64 = 1e-15;

/// The Karnopp stick test: a roll inside the speed window with external torque `t_ext` is
/// held by static friction `c_s` iff `|t_ext| <= c_s`.
///
/// The comparison carries a tiny slack, `c_s (1 + 1e-12) + 1e-15 N·m`, because the paper's
/// initial condition (docs/model.md §5) puts the unwind exactly on the verge of slip,
/// `R_u0 t(0) − K_u u_u(0) = C_s`, with `u_u(0)` computed by other code (the controller) from
/// the same numbers in a different order. The two sides then differ by a few ulps, and
/// without the slack the roll would randomly break away (and the E1 plateau would be lost)
/// depending on rounding. The slack is far below any physically meaningful torque.
#[inline]
pub fn is_stuck_torque(t_ext: f64, c_s: f64) -> bool {
    t_ext.abs() <= c_s * (1.0 + STICK_REL_TOL) + STICK_ABS_TOL
}

/// Friction data of one roll.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Roll {
    /// Viscous coefficient \[N·m·s/rad\].
    pub b: f64,
    /// Coulomb torque \[N·m\].
    pub c: f64,
    /// Static (breakaway) torque \[N·m\].
    pub c_s: f64,
}

/// Acceleration of one roll of inertia `j` under Karnopp friction. `frozen` is the sign of the
/// kinetic friction fixed for a whole sub-step (a roll that started the sub-step sliding),
/// `None` for the instantaneous Karnopp rule.
#[inline(always)]
pub(crate) fn roll_accel(j: f64, omega: f64, t_ext: f64, roll: &Roll, eps: f64, frozen: Option<f64>) -> f64 {
    let sgn = match frozen {
        Some(sg) => sg,
        None => {
            if omega.abs() < eps {
                if is_stuck_torque(t_ext, roll.c_s) {
                    return 0.0; // stuck: static friction balances t_ext
                }
                t_ext.signum()
            } else {
                omega.signum()
            }
        }
    };
    (t_ext - roll.b * omega - roll.c * sgn) / j
}

/// Friction sign to freeze over a sub-step starting at speed `omega`.
#[inline(always)]
pub(crate) fn frozen_sign(omega: f64, eps: f64) -> Option<f64> {
    if omega.abs() >= eps {
        Some(omega.signum())
    } else {
        None
    }
}

/// Speed of a roll after a sub-step: a roll that slid with friction sign `sg` and reached or
/// crossed zero speed is stopped at exactly 0 (the crossing is an event at the sub-step
/// boundary; the next sub-step decides from the torque whether it stays stuck or breaks away
/// the other way); a roll inside the stick window whose external torque is within static
/// friction is set to exactly 0.
#[inline(always)]
pub(crate) fn post_step_speed(omega: f64, sg: Option<f64>, t_ext: f64, c_s: f64, eps: f64) -> f64 {
    if let Some(sg) = sg {
        if omega * sg <= 0.0 {
            return 0.0;
        }
    }
    if omega.abs() < eps && is_stuck_torque(t_ext, c_s) {
        0.0
    } else {
        omega
    }
}
