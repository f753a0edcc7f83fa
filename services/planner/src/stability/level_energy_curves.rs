//! Level Energy Curves: the loci of constant Energy Stability Margin in the body plane (seed
//! section 5.4.2.3, Figures 5.14-5.16), traced by eq. 5.67:
//!
//! ```text
//! P = P0 + alpha rot90(grad E) / |grad E| + (A - E(P0)) grad E / |grad E|^2
//! ```
//!
//! a step of length alpha along the curve (orthogonal to the gradient of the lowest edge level)
//! plus a Newton correction back onto the level A. Each recorded point gets one more correction,
//! so it lies on its level to second order even where the curve turns a corner at a ridge.
//! The listing has no tracer (it was the dissertation's offline tool, AX 8.5).

use nalgebra::Vector2;

use super::energy_stability::SupportBoundary;

/// A traced curve.
#[derive(Clone, Debug, PartialEq)]
pub struct LevelCurve {
    /// Its ESM level.
    pub level_m: f64,
    /// Body-plane points (a, b), counter-clockwise.
    pub points: Vec<Vector2<f64>>,
    /// Whether it came back to its start.
    pub closed: bool,
}

/// Newton corrections of `p` onto ESM `level`, each along the gradient of the edge that is lowest
/// at the current point (the ESM is piecewise smooth, so a corner may need more than one).
/// Returns the point and the last gradient used.
fn correct(
    b: &SupportBoundary,
    p: Vector2<f64>,
    level: f64,
) -> Option<(Vector2<f64>, Vector2<f64>)> {
    let mut p = p;
    let mut g = Vector2::zeros();
    for _ in 0..8 {
        let (e1, _) = b.two_lowest(&p);
        g = e1.gradient;
        let g2 = g.norm_squared();
        if g2.is_nan() || g2 <= 1e-24 {
            return None;
        }
        let error = level - e1.energy_level_m;
        if error.abs() < 1e-13 {
            break;
        }
        p += g * (error / g2);
    }
    Some((p, g))
}

/// One step of eq. 5.67 from `p`, then a correction. At a corner of the curve (a ridge, where
/// the lowest edge changes) a step along the old edge's tangent is pulled back by the new edge's
/// correction; when the step makes less than half its length of progress, it is retried along
/// the tangent of the next lowest edge, the one that takes over past the corner.
fn advance(b: &SupportBoundary, p: Vector2<f64>, level: f64, step: f64) -> Option<Vector2<f64>> {
    let (e1, e2) = b.two_lowest(&p);
    let mut last = None;
    for edge in [e1, e2] {
        let g = edge.gradient;
        let g2 = g.norm_squared();
        if g2.is_nan() || g2 <= 1e-24 {
            continue;
        }
        let tangent = Vector2::new(-g.y, g.x) / g2.sqrt();
        // Eq. 5.67: along the curve, plus the correction back onto the level.
        let q = p + tangent * step + g * ((level - edge.energy_level_m) / g2);
        let (q, _) = correct(b, q, level)?;
        if (q - p).dot(&tangent) > 0.5 * step {
            return Some(q);
        }
        last = Some(q);
    }
    last
}

/// Traces the curve of ESM `level_m` through the point found from `inside_ab_m` (a point of ESM
/// above the level, e.g. the OSP) towards `outward` (any direction), with steps of `step_m`.
/// Returns `None` when no such curve exists there (the level is above the ESM at `inside_ab_m`).
pub fn trace_level_curve(
    b: &SupportBoundary,
    level_m: f64,
    inside_ab_m: Vector2<f64>,
    outward: Vector2<f64>,
    step_m: f64,
) -> Option<LevelCurve> {
    let above = b.esm_m(&inside_ab_m) - level_m;
    if above.is_nan() || above <= 0.0 || step_m.is_nan() || step_m <= 0.0 || outward.norm() == 0.0 {
        return None;
    }
    // Bisection along the ray for the crossing of the level (the ESM falls below zero outside).
    let dir = outward.normalize();
    let mut far = 1.0;
    while b.esm_m(&(inside_ab_m + dir * far)) > level_m {
        far *= 2.0;
        if far > 1e6 {
            return None;
        }
    }
    let (mut lo, mut hi) = (0.0, far);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if b.esm_m(&(inside_ab_m + dir * mid)) > level_m {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let start = inside_ab_m + dir * (0.5 * (lo + hi));
    let mut points = vec![start];
    let mut p = start;
    let mut travelled = 0.0;
    let max_steps = 200_000;
    for _ in 0..max_steps {
        let next = advance(b, p, level_m, step_m)?;
        travelled += (next - p).norm();
        p = next;
        if travelled > 4.0 * step_m && (p - start).norm() < step_m {
            return Some(LevelCurve {
                level_m,
                points,
                closed: true,
            });
        }
        points.push(p);
    }
    Some(LevelCurve {
        level_m,
        points,
        closed: false,
    })
}
