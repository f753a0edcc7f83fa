//! Where a transfer foot is placed: PlacePointCalculated (seed eqs. 4.83-4.90, L1183-1227;
//! listing L4736-4840, reconstructed in AX 5.7).
//!
//! For a yaw rate r the support feet circle the turning centre O = (-v/r, u/r). The foothold P of
//! a leg with equilibrium point E is where the reach circle (radius R_A about E) meets the arc
//! about O through E, on the side ahead of the motion, so that the foot, once supporting, sweeps
//! through E and leaves the circle at the opposite side: the full stride. In closed form
//! `P = O + Rot(sgn(r) gamma) (E - O)` with `cos gamma = 1 - R_A^2 / (2 RF^2)`, RF = |E - O|.
//! For RF within `small_turn_fraction` R_A of E the arc cannot reach the circle twice; the
//! continuous limit P = 2 O - E is used (docs/decisions.md, "small-RF branch"). Without rotation P is
//! the front edge of the circle along the velocity (eqs. 4.89, 4.90); with no motion at all the
//! foot stays where it is. P's z is the transfer height.

use hexapod_vehicle::body_motion::PlanarVelocity;
use nalgebra::{Point2, Point3, Rotation2, Vector2};

/// Below this |r| the command is a pure translation (the listing's 1e-5, in rad/s).
pub const ZERO_YAW_RATE_RAD_S: f64 = 1e-5;
/// Below this speed a translation is no motion (the listing's 1e-5 in/s).
pub const ZERO_SPEED_M_S: f64 = 1e-5 * 0.0254;

/// The foothold of a leg with equilibrium XY `e` for command `cmd`.
pub fn foothold(
    e: &Point2<f64>,
    cmd: &PlanarVelocity,
    current_xy: &Point2<f64>,
    reach_radius_m: f64,
    small_turn_fraction: f64,
    transfer_z_m: f64,
) -> Point3<f64> {
    let p = if cmd.r_rad_s.abs() >= ZERO_YAW_RATE_RAD_S {
        let o = Point2::new(-cmd.v_m_s / cmd.r_rad_s, cmd.u_m_s / cmd.r_rad_s);
        let from_o: Vector2<f64> = e - o;
        let rf2 = from_o.norm_squared();
        if rf2 <= (small_turn_fraction * reach_radius_m).powi(2) {
            Point2::from(2.0 * o.coords - e.coords)
        } else {
            let ra2 = reach_radius_m * reach_radius_m;
            let cos_g = 1.0 - ra2 / (2.0 * rf2);
            let sin_g = reach_radius_m * (4.0 * rf2 - ra2).max(0.0).sqrt() / (2.0 * rf2);
            let gamma = sin_g.atan2(cos_g) * cmd.r_rad_s.signum();
            o + Rotation2::new(gamma) * from_o
        }
    } else {
        let v = Vector2::new(cmd.u_m_s, cmd.v_m_s);
        let speed = v.norm();
        if speed > ZERO_SPEED_M_S {
            e + v * (reach_radius_m / speed)
        } else {
            *current_xy
        }
    };
    Point3::new(p.x, p.y, transfer_z_m)
}

#[cfg(test)]
mod tests {
    use super::*;
    use hexapod_vehicle::body_motion::support_foot_velocity;

    const RA: f64 = 0.18415;

    fn equilibria() -> [Point2<f64>; 6] {
        [
            (0.57785, 0.6096),
            (0.57785, -0.6096),
            (0.0, 0.6096),
            (0.0, -0.6096),
            (-0.57785, 0.6096),
            (-0.57785, -0.6096),
        ]
        .map(|(x, y)| Point2::new(x, y))
    }

    /// docs/decisions.md, test vector "Foothold": |P - E| = R_A; P lies on the circle about the turning centre
    /// through E; a support foot started at P, moved by the commanded body motion, passes through
    /// E and leaves the reach circle at the opposite intersection (the full stride).
    #[test]
    fn footholds_use_the_full_stride() {
        let commands = [
            (0.028, 0.0, 0.0),
            (0.0, -0.028, 0.0),
            (0.02, 0.02, 0.0),
            (0.028, 0.0, 0.05),
            (0.02, -0.01, -0.075),
            (0.0, 0.0, 0.075),
            (-0.028, 0.01, 0.03),
        ];
        for (u, v, r) in commands {
            let cmd = PlanarVelocity {
                u_m_s: u,
                v_m_s: v,
                r_rad_s: r,
            };
            for e in equilibria() {
                if let Some(o) = cmd.turning_centre()
                    && (e - o).norm() <= 0.5 * RA
                {
                    continue; // the small-RF branch, tested below
                }
                let p = foothold(&e, &cmd, &e, RA, 0.5, -0.254);
                assert!(
                    ((p.xy() - e).norm() - RA).abs() < 1e-12,
                    "{cmd:?} {e}: |P - E| = {}",
                    (p.xy() - e).norm()
                );
                if let Some(o) = cmd.turning_centre() {
                    assert!(((p.xy() - o).norm() - (e - o).norm()).abs() < 1e-9);
                }
                // Integrate the support motion (eq. 4.36) from P: closest approach to E is 0,
                // then it leaves the circle diametrically opposite (for a straight line) or at
                // the other intersection with the arc.
                let dt = 1e-3;
                let mut q = p.xy();
                let mut closest: f64 = f64::INFINITY;
                let mut inside = true;
                let mut steps = 0;
                while inside && steps < 200_000 {
                    q += support_foot_velocity(&q, &cmd) * dt;
                    closest = closest.min((q - e).norm());
                    inside = (q - e).norm() <= RA + 1e-9 || steps < 10;
                    steps += 1;
                }
                assert!(
                    closest < 1e-3,
                    "{cmd:?} {e}: closest approach to E {closest}"
                );
                assert!(!inside, "{cmd:?}: left the circle");
            }
        }
    }

    #[test]
    fn small_turning_radius_and_no_motion() {
        let e = Point2::new(0.0, 0.6096);
        // Turning centre exactly on E's side, closer than R_A / 2: P = 2 O - E.
        let cmd = PlanarVelocity {
            u_m_s: (0.6096 - 0.05) * 0.075,
            v_m_s: 0.0,
            r_rad_s: 0.075,
        };
        let o = cmd.turning_centre().unwrap();
        assert!((e - o).norm() < 0.5 * RA);
        let p = foothold(&e, &cmd, &e, RA, 0.5, -0.254);
        assert!((p.xy() - Point2::from(2.0 * o.coords - e.coords)).norm() < 1e-12);
        // Continuity at RF = R_A / 2 from either branch.
        let at = |rf: f64| {
            let cmd = PlanarVelocity {
                u_m_s: (0.6096 - rf) * 0.05,
                v_m_s: 0.0,
                r_rad_s: 0.05,
            };
            foothold(&e, &cmd, &e, RA, 0.5, -0.254).xy()
        };
        assert!((at(0.5 * RA + 1e-9) - at(0.5 * RA - 1e-9)).norm() < 1e-4);
        // No motion: the foot stays where it is.
        let still = PlanarVelocity::default();
        let here = Point2::new(0.1, 0.65);
        assert_eq!(
            foothold(&e, &still, &here, RA, 0.5, -0.254),
            Point3::new(0.1, 0.65, -0.254)
        );
    }
}
