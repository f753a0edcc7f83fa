//! The ground as the support feet see it: the least-squares plane through their desired
//! positions in the body frame. It tells the body servo its height over the ground whichever
//! tripod stands (on an incline the mean depth of a tripod with two uphill feet is not the
//! other's), and the default gait how high the ground is under a foothold not yet reached.

use hexapod_vehicle::LEG_COUNT;
use nalgebra::{Matrix3, Point2, Point3, UnitVector3, Vector2, Vector3};

use crate::foot::{Foot, FootPhase};

/// z = a + b x + c y in the body frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GroundPlane {
    abc: Vector3<f64>,
}

/// Below this determinant of the normal equations (a sliver, nearly collinear feet) there is
/// no trustworthy plane.
const MIN_DETERMINANT: f64 = 1e-9;

impl GroundPlane {
    /// The plane through `points` (`None` when they do not span one).
    pub fn through(points: &[Point3<f64>]) -> Option<GroundPlane> {
        if points.len() < 3 {
            return None;
        }
        let mut m = Matrix3::zeros();
        let mut rhs = Vector3::zeros();
        for p in points {
            let row = Vector3::new(1.0, p.x, p.y);
            m += row * row.transpose();
            rhs += row * p.z;
        }
        if m.determinant().abs() < MIN_DETERMINANT {
            return None;
        }
        m.lu().solve(&rhs).map(|abc| GroundPlane { abc })
    }

    /// The plane of the support feet.
    pub fn of_support(feet: &[Foot; LEG_COUNT]) -> Option<GroundPlane> {
        let support: hexapod_vehicle::few::Few<Point3<f64>> = feet
            .iter()
            .filter(|f| f.phase == FootPhase::Support)
            .map(|f| f.desired_pos_body_m)
            .collect();
        GroundPlane::through(&support)
    }

    /// The plane of the whole stance: the support feet where they stand, each transfer foot
    /// at the height it left the ground. On a flight of steps it is the flight's mean slope,
    /// not the tilt of whichever tripod happens to stand across a riser.
    pub fn of_stance(feet: &[Foot; LEG_COUNT]) -> Option<GroundPlane> {
        let stance = feet.map(|f| match f.phase {
            FootPhase::Support => f.desired_pos_body_m,
            // A swing the elevator reflex raised met a face it has not cleared: its ground
            // ahead is at least as high as the foot is now.
            FootPhase::Transfer => {
                let p = f.desired_pos_body_m;
                let raised = f.clearance_m > 0.0;
                let z = if raised {
                    f.lift_from_z_m.max(p.z)
                } else {
                    f.lift_from_z_m
                };
                Point3::new(p.x, p.y, z)
            }
        });
        GroundPlane::through(&stance)
    }

    /// Its height at `xy`.
    pub fn z_at(&self, xy: &Point2<f64>) -> f64 {
        self.abc.x + self.abc.y * xy.x + self.abc.z * xy.y
    }

    /// Its rise per metre along body x and y: the uphill direction, as steep as it is long.
    pub fn slope(&self) -> Vector2<f64> {
        Vector2::new(self.abc.y, self.abc.z)
    }

    /// Its upward unit normal in the body frame.
    pub fn normal(&self) -> UnitVector3<f64> {
        let slope = self.slope();
        UnitVector3::new_normalize(Vector3::new(-slope.x, -slope.y, 1.0))
    }

    /// How far below the body origin it is.
    pub fn depth_m(&self) -> f64 {
        -self.abc.x
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_swing_raised_at_a_face_counts_at_its_height_in_the_stance() {
        let xy = [
            (0.1, 0.2),
            (0.1, -0.2),
            (0.0, 0.25),
            (0.0, -0.25),
            (-0.1, 0.2),
            (-0.1, -0.2),
        ];
        let mut feet = xy.map(|(x, y)| Foot::standing(Point3::new(x, y, -0.1)));
        for i in [0, 1] {
            feet[i].phase = FootPhase::Transfer;
            feet[i].lift_from_z_m = -0.1;
            feet[i].desired_pos_body_m.z = -0.06;
        }
        // Swinging freely, the front feet count where they left: level.
        let level = GroundPlane::of_stance(&feet).unwrap();
        assert!(level.slope().norm() < 1e-12);
        // Raised by the elevator reflex at a riser, where they are: the ground rises ahead.
        for f in &mut feet[..2] {
            f.clearance_m = 0.01;
        }
        let ahead = GroundPlane::of_stance(&feet).unwrap();
        assert!(ahead.slope().x > 0.1, "{:?}", ahead.slope());
    }

    #[test]
    fn the_depth_is_the_same_for_either_tripod_on_an_incline() {
        // A 10 deg cross slope (rising to +y), the body 0.45 m above the ground at its origin.
        let z = |y: f64| -0.45 + y * 10f64.to_radians().tan();
        let a = [(0.58, 0.61), (0.0, -0.61), (-0.58, 0.61)].map(|(x, y)| Point3::new(x, y, z(y)));
        let b = [(0.58, -0.61), (0.0, 0.61), (-0.58, -0.61)].map(|(x, y)| Point3::new(x, y, z(y)));
        let (pa, pb) = (
            GroundPlane::through(&a).unwrap(),
            GroundPlane::through(&b).unwrap(),
        );
        assert!((pa.depth_m() - 0.45).abs() < 1e-12);
        assert!((pb.depth_m() - 0.45).abs() < 1e-12);
        assert!((pa.z_at(&Point2::new(0.3, 0.4)) - z(0.4)).abs() < 1e-12);
        // The mean depths differ by a third of the cross-slope's rise.
        let mean = |p: &[Point3<f64>]| -p.iter().map(|q| q.z).sum::<f64>() / 3.0;
        assert!((mean(&a) - mean(&b)).abs() > 0.07);
        // Collinear feet span no plane.
        let line = [0.0, 0.1, 0.2].map(|x| Point3::new(x, 0.0, -0.45));
        assert_eq!(GroundPlane::through(&line), None);
    }
}
