//! The stick's envelope for a vehicle whose full stick comes from its legs
//! (`[gait] full_stick = "derived"`, [`crate::walk_limits`]).
//!
//! The seed scales each axis on its own (UpdateVelocity, seed L4683-4685): a full diagonal asks
//! for 1.4 times the full stick, and full twist on top adds the turn's speed at the outer feet.
//! For the OSU Hexapod's listed rates that is what the legs can do. A vehicle walking at its
//! servos' speed cannot: its full stick is already the fastest a support foot keeps up with
//! while the other tripod transfers, so the velocity governor held such a stick back most of
//! the time ("LIMITED"), and the operator's full diagonal asked for a walk that was never
//! there. With this envelope a full deflection in any direction, with any twist, asks no
//! support foot standing at its equilibrium point to move faster than the full stick's
//! straight line moves it: full forward and full twist are unchanged, a full diagonal walks at
//! the full stick's speed, and a stick inside the envelope passes as it is. Like the governor
//! it is a limit and not a filter (no memory, the same stick gives the same command), and the
//! governor still governs what the feet's places ask from tick to tick.

use nalgebra::Point2;

use crate::body_motion::{PlanarVelocity, support_foot_velocity};
use crate::frames::LEG_COUNT;

/// The fastest a support foot at its equilibrium point may be asked to move.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StickEnvelope {
    /// The full stick's straight-line speed, which moves every support foot at that speed, m/s.
    pub foot_speed_m_s: f64,
    /// The equilibrium points, body frame (x, y), m.
    pub equilibrium_xy_m: [[f64; 2]; LEG_COUNT],
}

impl StickEnvelope {
    /// The fastest support foot's speed under `v`, m/s (a ground-fixed foot's body-frame rate,
    /// eq. 4.36).
    pub fn fastest_foot_m_s(&self, v: &PlanarVelocity) -> f64 {
        self.equilibrium_xy_m
            .iter()
            .map(|&[x, y]| support_foot_velocity(&Point2::new(x, y), v).norm())
            .fold(0.0, f64::max)
    }

    /// `v` scaled down, all three rates alike (the stick's direction and its turning centre
    /// kept), until its fastest foot moves at [`StickEnvelope::foot_speed_m_s`]; `v` itself
    /// when it is inside.
    pub fn limit(&self, v: PlanarVelocity) -> PlanarVelocity {
        let fastest = self.fastest_foot_m_s(&v);
        if fastest <= self.foot_speed_m_s {
            return v;
        }
        let k = self.foot_speed_m_s / fastest;
        PlanarVelocity {
            u_m_s: v.u_m_s * k,
            v_m_s: v.v_m_s * k,
            r_rad_s: v.r_rad_s * k,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn envelope() -> StickEnvelope {
        StickEnvelope {
            foot_speed_m_s: 0.08,
            equilibrium_xy_m: [
                [0.12, 0.21],
                [0.12, -0.21],
                [0.0, 0.25],
                [0.0, -0.25],
                [-0.12, 0.21],
                [-0.12, -0.21],
            ],
        }
    }

    fn v(u_m_s: f64, v_m_s: f64, r_rad_s: f64) -> PlanarVelocity {
        PlanarVelocity {
            u_m_s,
            v_m_s,
            r_rad_s,
        }
    }

    #[test]
    fn full_forward_and_full_twist_pass_a_full_diagonal_walks_at_the_full_sticks_speed() {
        let e = envelope();
        // Straight at the full stick, and the turn whose farthest foot moves as fast.
        assert_eq!(e.limit(v(0.08, 0.0, 0.0)), v(0.08, 0.0, 0.0));
        let twist = v(0.0, 0.0, 0.08 / 0.25);
        assert_eq!(e.limit(twist), twist);
        // A full diagonal: the same direction, at the full stick's speed.
        let d = e.limit(v(0.08, -0.08, 0.0));
        assert!((d.u_m_s.hypot(d.v_m_s) - 0.08).abs() < 1e-15, "{d:?}");
        assert!((d.u_m_s + d.v_m_s).abs() < 1e-15, "{d:?}");
        // Every corner of the stick: the fastest foot at the full stick's speed, the turning
        // centre where the stick put it.
        for s in [[1.0, 1.0, 1.0], [1.0, -1.0, 1.0], [-1.0, 0.3, -1.0]] {
            let asked = v(0.08 * s[0], 0.08 * s[1], 0.32 * s[2]);
            let got = e.limit(asked);
            assert!((e.fastest_foot_m_s(&got) - 0.08).abs() < 1e-15, "{got:?}");
            let k = got.r_rad_s / asked.r_rad_s;
            assert!(k < 1.0);
            assert!((got.u_m_s - k * asked.u_m_s).abs() < 1e-15);
            assert!((got.v_m_s - k * asked.v_m_s).abs() < 1e-15);
        }
        // Inside the envelope nothing changes.
        let slow = v(0.02, 0.03, 0.05);
        assert_eq!(e.limit(slow), slow);
    }
}
