//! Body motion on a circular arc and the motion of ground-fixed support feet (seed section 4.2-4.3,
//! eqs. 4.15-4.36).
//!
//! Frame: body frame X forward, Y left, Z up; positive yaw rate r is counter-clockwise seen from
//! above (decision D1). The seed's prose writes the same formulas in its Z-down frame with |r|
//! (L789-792); in this frame they read, for body velocity (u, v) and yaw rate r held for t:
//!
//! ```text
//! dx = (u sin rt + v (cos rt - 1)) / r        (4.15)
//! dy = (u (1 - cos rt) + v sin rt) / r        (4.16)
//! ```
//!
//! with the r -> 0 limits dx = u t (4.19) and dy = v t (4.22). The planner integrates rates per tick
//! (decision D3); these closed forms serve predictions over a horizon and tests.

use nalgebra::{Point2, Point3, Rotation2, Vector2, Vector3};

/// A commanded planar body velocity: the seed's `Vector2` record (u, v, r), in the body frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PlanarVelocity {
    /// Forward velocity.
    pub u_m_s: f64,
    /// Leftward velocity.
    pub v_m_s: f64,
    /// Yaw rate, positive counter-clockwise seen from above.
    pub r_rad_s: f64,
}

/// A planar displacement of the body, expressed in the body frame at its start.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PlanarDisplacement {
    /// Forward displacement of the body origin.
    pub dx_m: f64,
    /// Leftward displacement of the body origin.
    pub dy_m: f64,
    /// Heading change.
    pub dpsi_rad: f64,
}

impl PlanarVelocity {
    /// The turning centre (-v/r, u/r) in the body frame; `None` for r = 0 (straight motion).
    pub fn turning_centre(&self) -> Option<Point2<f64>> {
        (self.r_rad_s != 0.0)
            .then(|| Point2::new(-self.v_m_s / self.r_rad_s, self.u_m_s / self.r_rad_s))
    }

    /// The body displacement after holding this velocity for `t_s` (eqs. 4.15, 4.16; exactly
    /// eqs. 4.19, 4.22 at r = 0, and continuous in r through r = 0).
    pub fn arc_displacement(&self, t_s: f64) -> PlanarDisplacement {
        let a = self.r_rad_s * t_s;
        // sin(a)/r = t sinc(a) and (1 - cos a)/r = t sin(a/2) sinc(a/2): no division by r.
        let straight = t_s * sinc(a);
        let across = t_s * (a / 2.0).sin() * sinc(a / 2.0);
        PlanarDisplacement {
            dx_m: self.u_m_s * straight - self.v_m_s * across,
            dy_m: self.u_m_s * across + self.v_m_s * straight,
            dpsi_rad: a,
        }
    }
}

/// sin(x)/x, with its Taylor series near zero.
fn sinc(x: f64) -> f64 {
    if x.abs() < 1e-4 {
        let x2 = x * x;
        1.0 - x2 / 6.0 + x2 * x2 / 120.0
    } else {
        x.sin() / x
    }
}

/// Where a ground-fixed foot at `foot_xy_body_m` (body frame at the start) appears in the body
/// frame after the body moved by `d` (eq. 4.27): p' = R(-dpsi) (p - (dx, dy)).
pub fn support_foot_after(foot_xy_body_m: &Point2<f64>, d: &PlanarDisplacement) -> Point2<f64> {
    let shifted = foot_xy_body_m - Vector2::new(d.dx_m, d.dy_m);
    Rotation2::new(-d.dpsi_rad) * shifted
}

/// The body-frame velocity of a ground-fixed foot at `foot_xy_body_m` while the body moves with
/// `vel` (eq. 4.36): (r y' - u, -r x' - v).
pub fn support_foot_velocity(foot_xy_body_m: &Point2<f64>, vel: &PlanarVelocity) -> Vector2<f64> {
    Vector2::new(
        vel.r_rad_s * foot_xy_body_m.y - vel.u_m_s,
        -vel.r_rad_s * foot_xy_body_m.x - vel.v_m_s,
    )
}

/// The 3-D form used by the listing's body servo (AX 3.4, seed L2926-2936): the body-frame rate
/// of a ground-fixed foot at `p` for body linear rate `v` and angular rate `w`, p x w - v.
pub fn ground_fixed_foot_rate(
    foot_pos_body_m: &Point3<f64>,
    body_rate_m_s: &Vector3<f64>,
    body_rate_rad_s: &Vector3<f64>,
) -> Vector3<f64> {
    foot_pos_body_m.coords.cross(body_rate_rad_s) - body_rate_m_s
}

#[cfg(test)]
mod tests {
    use super::*;

    const U: PlanarVelocity = PlanarVelocity {
        u_m_s: 0.1,
        v_m_s: 0.0,
        r_rad_s: 0.2,
    };

    /// docs/decisions.md, test vector "Body motion on an arc": quarter and half turn.
    #[test]
    fn reproduces_the_external_arc_numbers() {
        let q = U.arc_displacement(7.853982);
        assert!(
            (q.dx_m - 0.5).abs() < 1e-6 && (q.dy_m - 0.5).abs() < 1e-6,
            "{q:?}"
        );
        assert!((q.dpsi_rad.to_degrees() - 90.0).abs() < 1e-5);
        let h = U.arc_displacement(15.707963);
        assert!(h.dx_m.abs() < 1e-6 && (h.dy_m - 1.0).abs() < 1e-6, "{h:?}");
        assert!((h.dpsi_rad.to_degrees() - 180.0).abs() < 1e-5);
        let c = U.turning_centre().expect("r != 0");
        assert!((c - Point2::new(0.0, 0.5)).norm() < 1e-15);
    }

    /// A ground-fixed foot circles the turning centre at constant radius in the body frame.
    #[test]
    fn ground_foot_circles_the_turning_centre() {
        let c = U.turning_centre().expect("r != 0");
        let p0 = Point2::new(0.15, 0.2);
        for k in 0..=40 {
            let p = support_foot_after(&p0, &U.arc_displacement(k as f64 * 0.5));
            assert!(
                ((p - c).norm() - 0.335410).abs() < 1e-6,
                "t={} r={}",
                k as f64 * 0.5,
                (p - c).norm()
            );
        }
    }

    /// r = 0 is eqs. 4.19 and 4.22 exactly, and the closed form is continuous through it.
    #[test]
    fn straight_limit_and_continuity() {
        let v = PlanarVelocity {
            u_m_s: 0.3,
            v_m_s: -0.2,
            r_rad_s: 0.0,
        };
        let d = v.arc_displacement(4.0);
        assert_eq!((d.dx_m, d.dy_m, d.dpsi_rad), (1.2, -0.8, 0.0));
        assert_eq!(v.turning_centre(), None);
        for r in [1e-12, 1e-8, 1e-5, -1e-5] {
            let e = PlanarVelocity { r_rad_s: r, ..v }.arc_displacement(4.0);
            assert!(
                (e.dx_m - 1.2).abs() < 1e-4 && (e.dy_m + 0.8).abs() < 1e-4,
                "r={r}: {e:?}"
            );
        }
        // Either side of the series switch-over agrees with the direct formula.
        for r in [0.99e-4 / 4.0, 1.01e-4 / 4.0, 0.05, -0.3] {
            let w = PlanarVelocity { r_rad_s: r, ..v };
            let d = w.arc_displacement(4.0);
            let a = r * 4.0;
            let dx = (0.3 * a.sin() + -0.2 * (a.cos() - 1.0)) / r;
            let dy = (0.3 * (1.0 - a.cos()) + -0.2 * a.sin()) / r;
            assert!(
                (d.dx_m - dx).abs() < 1e-9 && (d.dy_m - dy).abs() < 1e-9,
                "r={r}"
            );
        }
    }

    /// Euler integration of eq. 4.36 converges (first order) to the closed form eq. 4.27.
    #[test]
    fn euler_of_eq_4_36_converges_to_eq_4_27() {
        let vel = PlanarVelocity {
            u_m_s: 0.08,
            v_m_s: -0.05,
            r_rad_s: -0.15,
        };
        let p0 = Point2::new(0.6, -0.4);
        let t_end = 6.0;
        let exact = support_foot_after(&p0, &vel.arc_displacement(t_end));
        let mut errors = Vec::new();
        for steps in [100usize, 1000, 10_000, 100_000] {
            let dt = t_end / steps as f64;
            let mut p = p0;
            for _ in 0..steps {
                p += support_foot_velocity(&p, &vel) * dt;
            }
            errors.push((p - exact).norm());
        }
        for w in errors.windows(2) {
            let ratio = w[0] / w[1];
            assert!(
                (8.0..12.5).contains(&ratio),
                "first-order convergence, errors {errors:?}"
            );
        }
        // 100 000 steps of 60 us leave a few micrometres after 6 s.
        assert!(errors[3] < 1e-5, "{errors:?}");
    }

    /// The 3-D body-servo form reduces to eq. 4.36 for planar motion.
    #[test]
    fn three_d_form_matches_eq_4_36() {
        let vel = PlanarVelocity {
            u_m_s: 0.1,
            v_m_s: 0.04,
            r_rad_s: 0.3,
        };
        let p = Point3::new(0.5, -0.6, -0.45);
        let f = ground_fixed_foot_rate(
            &p,
            &Vector3::new(vel.u_m_s, vel.v_m_s, 0.0),
            &Vector3::new(0.0, 0.0, vel.r_rad_s),
        );
        let g = support_foot_velocity(&p.xy(), &vel);
        assert!((f.xy() - g).norm() < 1e-15 && f.z == 0.0);
    }
}
