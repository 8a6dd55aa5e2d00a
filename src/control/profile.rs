//! Start-up speed reference V_ref(t) (MODEL.md §4).

use serde::{Deserialize, Serialize};

/// Trapezoidal start-up profile of the web (rewind surface) speed:
/// `V_ref = 0` for `t < t_hold`, then `accel · (t − t_hold)`, capped at `v_final`.
///
/// Paper defaults: 0 m/s for 0-2 s, +0.7 m/s² for 2-7 s, 3.5 m/s afterwards.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SpeedProfile {
    /// Time at rest before the ramp starts \[s\].
    pub t_hold: f64,
    /// Ramp acceleration \[m/s²\] (≥ 0).
    pub accel: f64,
    /// Final speed \[m/s\] (≥ 0).
    pub v_final: f64,
}

impl Default for SpeedProfile {
    fn default() -> Self {
        SpeedProfile { t_hold: 2.0, accel: 0.7, v_final: 3.5 }
    }
}

impl SpeedProfile {
    /// Reference surface speed at time `t` \[m/s\].
    pub fn velocity(&self, t: f64) -> f64 {
        if t <= self.t_hold {
            0.0
        } else {
            (self.accel * (t - self.t_hold)).min(self.v_final)
        }
    }

    /// Reference surface acceleration at time `t` \[m/s²\] (right derivative).
    pub fn acceleration(&self, t: f64) -> f64 {
        if t < self.t_hold || self.accel * (t - self.t_hold) >= self.v_final {
            0.0
        } else {
            self.accel
        }
    }

    /// Time at which the ramp reaches `v_final` \[s\] (`t_hold` if `v_final = 0`,
    /// infinite if `accel = 0` and `v_final > 0`).
    pub fn ramp_end(&self) -> f64 {
        if self.v_final <= 0.0 {
            self.t_hold
        } else {
            self.t_hold + self.v_final / self.accel
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_profile_values() {
        let p = SpeedProfile::default();
        assert_eq!(p.velocity(0.0), 0.0);
        assert_eq!(p.velocity(1.999), 0.0);
        assert_eq!(p.velocity(2.0), 0.0);
        assert!((p.velocity(4.5) - 1.75).abs() < 1e-12);
        assert!((p.velocity(7.0) - 3.5).abs() < 1e-12);
        assert_eq!(p.velocity(8.0), 3.5);
        assert_eq!(p.velocity(10.0), 3.5);
        assert!((p.ramp_end() - 7.0).abs() < 1e-12);
        assert_eq!(p.acceleration(1.0), 0.0);
        assert_eq!(p.acceleration(3.0), 0.7);
        assert_eq!(p.acceleration(7.5), 0.0);
    }

    #[test]
    fn zero_acceleration_stays_at_rest() {
        let p = SpeedProfile { t_hold: 0.0, accel: 0.0, v_final: 3.5 };
        assert_eq!(p.velocity(100.0), 0.0);
        assert!(p.ramp_end().is_infinite());
    }
}
