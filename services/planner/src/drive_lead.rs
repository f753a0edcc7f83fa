//! A foot's rate led by its drives' lag (`[gait] drive_lead_s`, the default profile only).
//!
//! The joint drives follow a commanded rate with a first-order lag (the seed's drill motors,
//! L474; a hobby servo's loop). A rate that steps, as a swing's return ends and its place-down
//! begins, leaves the foot behind its plan by the step times the lag for good, and the servo's
//! position loop (5/s) takes a fifth of a second to make it up. At a servo kit's full speed that
//! is millimetres at touchdown: the servo then drags the anchored foot to where it was planned,
//! and it slips, or presses a foot into the ground it has found. The rate sent to the servo
//! gets the step again, spread over one tick, so the drives have moved as far as planned once
//! they have caught up (a velocity lead). Only within the joints' rate limits: the lead is cut
//! to what the slowest joint has left of its share (`gait.joint_rate_share`), and the servo
//! never has to slow a leg for it.
//!
//! Not in the seed, whose rates change slowly enough (and the listed vehicles' do not set it).

use hexapod_vehicle::{GaitProfile, LegKinematics, VehicleConfig};
use nalgebra::{Point3, Vector3};

/// The rate to send for a foot planned at `rate` (body frame, m/s) at `pos` by `leg`, whose
/// rate was `before` a tick of `dt_s` ago: `rate` plus `drive_lead_s` times the change over the
/// tick, the lead cut to the joints' shares of their rate limits. `rate` itself where the vehicle does not lead,
/// in the seed's profile, or where the leg's joints cannot be solved there.
pub fn led_rate(
    leg: &impl LegKinematics,
    cfg: &VehicleConfig,
    pos: &Point3<f64>,
    rate: Vector3<f64>,
    before: Vector3<f64>,
    dt_s: f64,
) -> Vector3<f64> {
    let lead_s = cfg.gait.drive_lead_s;
    // A steady rate has nothing to lead (and needs no joint solution).
    if lead_s <= 0.0 || dt_s <= 0.0 || cfg.gait.profile == GaitProfile::Seed || rate == before {
        return rate;
    }
    let lead = (rate - before) * (lead_s / dt_s);
    let Some((planned, led)) = leg.inverse(pos).ok().and_then(|q| {
        let a = leg.joint_rates(&q, &rate).ok()?;
        let b = leg.joint_rates(&q, &lead).ok()?;
        Some((a, b))
    }) else {
        return rate;
    };
    // The share of each limit a transfer may use: the servo's position correction needs the
    // rest (led to the whole limit, the servo had to slow a leg 700 ticks a drive).
    let limit = leg.limits().rate.map(|l| l * cfg.gait.joint_rate_share);
    // The largest share s in [0, 1] of the lead with |planned + s led| within each joint's
    // limit (each bound is positive: the planned rate is inside it).
    let share = (0..3).fold(1.0_f64, |s, j| {
        let (a, b, l) = (planned.0[j], led.0[j], limit[j]);
        if a.abs() >= l {
            0.0
        } else if b > 0.0 {
            s.min((l - a) / b)
        } else if b < 0.0 {
            s.min((-l - a) / b)
        } else {
            s
        }
    });
    rate + lead * share
}

#[cfg(test)]
mod tests {
    use super::*;
    use hexapod_vehicle::{LegId, Vehicle, bundled_vehicles_dir};

    fn phantomx(lead_s: f64) -> Vehicle {
        let v = Vehicle::load(bundled_vehicles_dir().join("phantomx.toml")).unwrap();
        let mut c = v.config().clone();
        c.gait.drive_lead_s = lead_s;
        Vehicle::from_config(c).unwrap()
    }

    #[test]
    fn a_rate_step_is_sent_again_over_one_tick_and_a_steady_rate_as_it_is() {
        let v = phantomx(0.03);
        let leg = &v.legs()[0];
        let pos = v.stance_foot_body_m(LegId::ALL[0]);
        let before = Vector3::new(0.01, 0.0, 0.0);
        let rate = Vector3::new(0.0, 0.0, -0.01);
        let sent = led_rate(leg, v.config(), &pos, rate, before, 0.01);
        assert!((sent - (rate + (rate - before) * 3.0)).norm() < 1e-12);
        assert_eq!(led_rate(leg, v.config(), &pos, rate, rate, 0.01), rate);
        // Not led: the listed file, and the seed's profile.
        assert_eq!(
            led_rate(leg, phantomx(0.0).config(), &pos, rate, before, 0.01),
            rate
        );
        let mut seed = v.config().clone();
        seed.gait.profile = GaitProfile::Seed;
        assert_eq!(led_rate(leg, &seed, &pos, rate, before, 0.01), rate);
    }

    #[test]
    fn the_lead_is_cut_to_what_the_joints_have_left() {
        let v = phantomx(0.5);
        let leg = &v.legs()[2];
        let pos = v.stance_foot_body_m(LegId::ALL[2]);
        let q = leg.inverse(&pos).unwrap();
        let limit = leg
            .limits()
            .rate
            .map(|l| l * v.config().gait.joint_rate_share);
        let rate = Vector3::new(0.05, 0.0, 0.0);
        let sent = led_rate(leg, v.config(), &pos, rate, Vector3::zeros(), 0.01);
        let qd = leg.joint_rates(&q, &sent).unwrap();
        // Asked for 50 times the step: the slowest joint ends at its share, no further.
        assert!((0..3).all(|j| qd.0[j].abs() <= limit[j] * (1.0 + 1e-9)));
        assert!((0..3).any(|j| (qd.0[j].abs() - limit[j]).abs() < 1e-9));
        assert!(sent.norm() > rate.norm());
        // A rate already past a share gets no lead.
        let fast = rate * 1e3;
        assert_eq!(
            led_rate(leg, v.config(), &pos, fast, Vector3::zeros(), 0.01),
            fast
        );
    }
}
