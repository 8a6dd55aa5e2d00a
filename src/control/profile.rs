//! Start-up speed reference V_ref(t) (docs/model.md §4).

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

/// Where the ramp of a [`SpeedProfile`] starts: at `t` with speed `v`. A profile starts at
/// `(t_hold, 0)`; when its `accel` or `v_final` is changed during a run, the controller
/// re-anchors the ramp at the speed it had reached, so the reference never jumps.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RampStart {
    /// Time \[s\].
    pub t: f64,
    /// Speed \[m/s\].
    pub v: f64,
}

impl SpeedProfile {
    /// The ramp's start before any change: `(t_hold, 0)`.
    pub fn start(&self) -> RampStart {
        RampStart { t: self.t_hold, v: 0.0 }
    }

    /// Reference surface speed at time `t` \[m/s\].
    pub fn velocity(&self, t: f64) -> f64 {
        self.velocity_from(self.start(), t)
    }

    /// Reference surface speed at time `t` \[m/s\] of the ramp that starts at `s`: constant
    /// `s.v` until `s.t`, then towards `v_final` at `accel` (up or down), held there.
    pub fn velocity_from(&self, s: RampStart, t: f64) -> f64 {
        if t <= s.t {
            return s.v;
        }
        let d = self.accel * (t - s.t);
        if self.v_final >= s.v {
            (s.v + d).min(self.v_final)
        } else {
            (s.v - d).max(self.v_final)
        }
    }

    /// The start of the ramp that continues, from time `t` on, where the ramp from `s` of
    /// `previous` has got to (a retuned `accel` or `v_final` takes effect without a jump).
    pub fn restart(&self, previous: &SpeedProfile, s: RampStart, t: f64) -> RampStart {
        if t <= s.t {
            s
        } else {
            RampStart { t, v: previous.velocity_from(s, t) }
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
    fn a_retuned_ramp_continues_from_where_it_was() {
        let p = SpeedProfile::default();
        let slower = SpeedProfile { accel: 0.35, ..p };
        let s = slower.restart(&p, p.start(), 4.0); // 1.4 m/s at 4 s
        assert_eq!(s, RampStart { t: 4.0, v: p.velocity(4.0) });
        assert!((slower.velocity_from(s, 6.0) - (1.4 + 0.7)).abs() < 1e-12);
        assert_eq!(slower.velocity_from(s, 100.0), 3.5);
        // a lower final speed, after it was passed: the reference ramps down to it
        let lower = SpeedProfile { v_final: 2.0, ..p };
        let s = lower.restart(&p, p.start(), 8.0);
        assert!((lower.velocity_from(s, 9.0) - (3.5 - 0.7)).abs() < 1e-12);
        assert_eq!(lower.velocity_from(s, 20.0), 2.0);
        // before the ramp starts nothing is re-anchored
        assert_eq!(slower.restart(&p, p.start(), 1.0), p.start());
    }

    #[test]
    fn zero_acceleration_stays_at_rest() {
        let p = SpeedProfile { t_hold: 0.0, accel: 0.0, v_final: 3.5 };
        assert_eq!(p.velocity(100.0), 0.0);
        assert!(p.ramp_end().is_infinite());
    }
}
