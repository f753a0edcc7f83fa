//! The reach volume of a foot: a vertical cylinder of radius R_A about the equilibrium XY,
//! between the foot z limits (prose L932, L1469; limits seed L3424).
//!
//! Reach tests are in the horizontal plane of the body frame, as the listing does (AX 5.4): the
//! Dual Tripod switch and safety points are fractions of R_A measured from the equilibrium point.

use nalgebra::{Point2, Point3};

/// A foot's reach cylinder in the body frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReachCylinder {
    /// Equilibrium foot XY (centre of the circle).
    pub centre_xy_m: Point2<f64>,
    /// Radius R_A.
    pub radius_m: f64,
    /// Lowest allowed body-frame foot z.
    pub z_min_m: f64,
    /// Highest allowed body-frame foot z.
    pub z_max_m: f64,
}

impl ReachCylinder {
    /// Horizontal distance of a foot from the equilibrium point.
    pub fn radius_from_centre_m(&self, foot_pos_body_m: &Point3<f64>) -> f64 {
        (foot_pos_body_m.xy() - self.centre_xy_m).norm()
    }

    /// That distance as a fraction of R_A (0 at the centre, 1 on the circle).
    pub fn radius_fraction(&self, foot_pos_body_m: &Point3<f64>) -> f64 {
        self.radius_from_centre_m(foot_pos_body_m) / self.radius_m
    }

    /// Whether the foot's XY is inside (or on) the reach circle.
    pub fn contains_xy(&self, foot_pos_body_m: &Point3<f64>) -> bool {
        self.radius_from_centre_m(foot_pos_body_m) <= self.radius_m
    }

    /// Whether the foot's z is within the z limits.
    pub fn contains_z(&self, foot_pos_body_m: &Point3<f64>) -> bool {
        (self.z_min_m..=self.z_max_m).contains(&foot_pos_body_m.z)
    }

    /// Whether the foot is inside (or on) the whole cylinder.
    pub fn contains(&self, foot_pos_body_m: &Point3<f64>) -> bool {
        self.contains_xy(foot_pos_body_m) && self.contains_z(foot_pos_body_m)
    }

    /// Whether the foot is beyond `fraction` of R_A and moved outward since `previous`: the
    /// listing's trigger for the switch and safety points ("moving outward" = radius grew).
    pub fn crossed_outward(
        &self,
        previous: &Point3<f64>,
        now: &Point3<f64>,
        fraction: f64,
    ) -> bool {
        let r_now = self.radius_from_centre_m(now);
        r_now >= fraction * self.radius_m && r_now > self.radius_from_centre_m(previous)
    }

    /// The nearest point of the cylinder: XY pulled onto the circle, z clamped to the limits.
    pub fn clamp(&self, foot_pos_body_m: &Point3<f64>) -> Point3<f64> {
        let d = foot_pos_body_m.xy() - self.centre_xy_m;
        let r = d.norm();
        let xy = if r > self.radius_m {
            self.centre_xy_m + d * (self.radius_m / r)
        } else {
            foot_pos_body_m.xy()
        };
        Point3::new(
            xy.x,
            xy.y,
            foot_pos_body_m.z.clamp(self.z_min_m, self.z_max_m),
        )
    }

    /// A grid over the whole closed cylinder: `rings` radii from the centre to R_A (the centre
    /// once, then `spokes` points on each further ring), at `levels` heights from z_min to z_max.
    pub fn grid(&self, rings: usize, spokes: usize, levels: usize) -> Vec<Point3<f64>> {
        let (rings, spokes, levels) = (rings.max(1), spokes.max(1), levels.max(2));
        let mut points = Vec::with_capacity((1 + rings * spokes) * levels);
        for k in 0..levels {
            // The last level is exactly z_max, not z_min plus a rounded span.
            let z = if k == levels - 1 {
                self.z_max_m
            } else {
                self.z_min_m + (self.z_max_m - self.z_min_m) * k as f64 / (levels - 1) as f64
            };
            points.push(Point3::new(self.centre_xy_m.x, self.centre_xy_m.y, z));
            for i in 1..=rings {
                let r = self.radius_m * i as f64 / rings as f64;
                for j in 0..spokes {
                    let a = core::f64::consts::TAU * j as f64 / spokes as f64;
                    points.push(Point3::new(
                        self.centre_xy_m.x + r * a.cos(),
                        self.centre_xy_m.y + r * a.sin(),
                        z,
                    ));
                }
            }
        }
        points
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cyl() -> ReachCylinder {
        ReachCylinder {
            centre_xy_m: Point2::new(1.0, 2.0),
            radius_m: 0.5,
            z_min_m: -1.0,
            z_max_m: -0.2,
        }
    }

    #[test]
    fn inside_outside() {
        let c = cyl();
        assert!(c.contains(&Point3::new(1.0, 2.0, -0.5)));
        assert!(c.contains(&Point3::new(1.5, 2.0, -0.2)));
        assert!(!c.contains(&Point3::new(1.51, 2.0, -0.5)));
        assert!(!c.contains(&Point3::new(1.0, 2.0, -0.19)));
        assert!(!c.contains(&Point3::new(1.0, 2.0, -1.01)));
        assert!(!c.contains(&Point3::new(f64::NAN, 2.0, -0.5)));
        assert!((c.radius_fraction(&Point3::new(1.0, 2.25, 0.0)) - 0.5).abs() < 1e-15);
    }

    #[test]
    fn crossed_outward_needs_growth_and_threshold() {
        let c = cyl();
        let p = |r: f64| Point3::new(1.0 + r, 2.0, -0.5);
        assert!(c.crossed_outward(&p(0.27), &p(0.29), 0.56));
        assert!(
            !c.crossed_outward(&p(0.29), &p(0.27), 0.56),
            "moving inward"
        );
        assert!(
            !c.crossed_outward(&p(0.20), &p(0.25), 0.56),
            "below the switch point"
        );
        assert!(!c.crossed_outward(&p(0.3), &p(0.3), 0.56), "not moving");
    }

    #[test]
    fn clamp_projects_onto_the_cylinder() {
        let c = cyl();
        let q = c.clamp(&Point3::new(3.0, 2.0, 0.5));
        assert!((q - Point3::new(1.5, 2.0, -0.2)).norm() < 1e-15);
        let inside = Point3::new(1.1, 2.1, -0.5);
        assert_eq!(c.clamp(&inside), inside);
    }

    #[test]
    fn grid_covers_centre_rim_and_both_limits() {
        let c = cyl();
        let g = c.grid(3, 8, 4);
        assert_eq!(g.len(), (1 + 3 * 8) * 4);
        assert!(
            g.iter()
                .all(|p| c.radius_from_centre_m(p) <= c.radius_m + 1e-12)
        );
        assert!(g.iter().any(|p| p.z == c.z_min_m) && g.iter().any(|p| p.z == c.z_max_m));
        let rim = g
            .iter()
            .filter(|p| (c.radius_from_centre_m(p) - c.radius_m).abs() < 1e-12)
            .count();
        assert_eq!(rim, 8 * 4);
    }
}
