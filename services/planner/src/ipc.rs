//! The planner's messages: the operator command and the feedback in, the plan out
//! (`hexapod-ipc-types`).

use hexapod_ipc_types as msg;
use hexapod_vehicle::data_link::Measured;
use hexapod_vehicle::{JointPositions, JointRates, LEG_COUNT, LegId};
use nalgebra::Vector3;

use crate::foot::{FootPhase, TransferState};
use crate::mode::ManualSub;
use crate::safeguards::kinematic_limits::KinematicLimit;
use crate::safeguards::refusal::Refusal;
use crate::{Command, Mode, Plan};

/// The mode of a listing key (either case); unknown keys halt.
pub fn mode_of_key(key: u8) -> Mode {
    use msg::ModeKey as K;
    match K::of_key(key) {
        Some(K::Normalize) => Mode::Normalize,
        Some(K::TripodInitialize) => Mode::TripodInitialize,
        Some(K::DualTripod) => Mode::DualTripod,
        Some(K::Optimize) => Mode::Optimize,
        Some(K::ManualTripod) => Mode::ManualTripod,
        Some(K::FootControl) => Mode::FootControl,
        Some(K::LinearMotion) => Mode::LinearMotion,
        Some(K::AngularMotion) => Mode::AngularMotion,
        Some(K::Halt) | None => Mode::Halt,
    }
}

/// The planner's command from a Command message.
pub fn command(m: &msg::Command) -> Command {
    Command {
        mode: mode_of_key(m.mode),
        axes: m.axes,
        sub_mode: match m.sub_mode.to_ascii_uppercase() {
            b'S' => Some(ManualSub::Support),
            b'T' => Some(ManualSub::Transfer),
            _ => None,
        },
        // Keys 1-6 (the Command carries the leg number); anything else selects none.
        leg: (1..=6)
            .contains(&m.leg)
            .then(|| LegId::ALL[usize::from(m.leg) - 1]),
        step_height_m: m.step_height_m,
    }
}

/// The Command message of the planner's `command` for `tick` (the closed-loop harness's
/// operator, as the input service would send it): [`command`] reads it back unchanged.
pub fn command_message(c: &Command, tick: u64) -> msg::Command {
    msg::Command {
        stamp: msg::Stamp {
            tick,
            ..msg::Stamp::default()
        },
        mode: c.mode.key() as u8,
        sub_mode: match c.sub_mode {
            Some(ManualSub::Support) => b'S',
            Some(ManualSub::Transfer) => b'T',
            None => 0,
        },
        leg: c.leg.map_or(0, LegId::number),
        deadman: 1,
        axes: c.axes,
        step_height_m: c.step_height_m,
        stick: c.axes,
        ..msg::Command::default()
    }
}

/// The feedback in physical units from a Feedback message.
pub fn measured(m: &msg::Feedback) -> Measured {
    Measured {
        joint_position: m.joint_position.map(|j| JointPositions(j.into())),
        joint_rate: m.joint_rate.map(|j| JointRates(j.into())),
        foot_force_body_n: m.foot_force_body_n.map(Vector3::from),
        pitch_rad: m.pitch_rad,
        roll_rad: m.roll_rad,
        status_flags: m.status_flags as u16,
    }
}

/// The Plan message of a plan.
pub fn plan(p: &Plan, stamp: msg::Stamp, command_seq: u64, feedback_seq: u64) -> msg::Plan {
    let mut out = msg::Plan::default();
    write_plan(&mut out, p, stamp, command_seq, feedback_seq);
    out
}

/// Writes the Plan message of a plan into `out` (a loaned sample: built in place).
pub fn write_plan(
    out: &mut msg::Plan,
    p: &Plan,
    stamp: msg::Stamp,
    command_seq: u64,
    feedback_seq: u64,
) {
    let (has_osp, osp) = match p.osp {
        Some((o, progress)) => (1, [o.x, o.y, progress.x, progress.y]),
        None => (0, [0.0; 4]),
    };
    let edges = p.support_boundary.as_slice();
    let (refused_leg, refusal, refusal_margin_m) = match p.refusal {
        None => (0, msg::RefusalCode::None, 0.0),
        Some(Refusal::Critical { leg, margin_m }) => match margin_m {
            Some(m) => (leg.number(), msg::RefusalCode::Critical, m),
            None => (leg.number(), msg::RefusalCode::CriticalNoArea, 0.0),
        },
        Some(Refusal::Kinematic { leg, limit }) => (
            leg.number(),
            match limit {
                KinematicLimit::Top => msg::RefusalCode::AtTop,
                KinematicLimit::Bottom => msg::RefusalCode::AtBottom,
                KinematicLimit::Reach => msg::RefusalCode::AtReach,
                KinematicLimit::Retared => msg::RefusalCode::Retared,
            },
            0.0,
        ),
    };
    let refusal = refusal as u8;
    *out = msg::Plan {
        stamp,
        command_seq,
        feedback_seq,
        mode: p.mode.key() as u8,
        normalized: u8::from(p.normalized),
        special_section: u8::from(p.special_section),
        has_stability: u8::from(p.static_margin_m.is_some() && p.esm_m.is_some()),
        warnings: p.warnings.0,
        feet: core::array::from_fn(|i| {
            let f = &p.feet[i];
            msg::FootPlan {
                desired_pos_body_m: f.desired_pos_body_m.into(),
                desired_rate_body_m_s: f.desired_rate_body_m_s.into(),
                phase: match f.phase {
                    FootPhase::Support => msg::Phase::Support,
                    FootPhase::Transfer => msg::Phase::Transfer,
                } as u8,
                transfer: match f.transfer {
                    TransferState::Ground => msg::TransferStage::Ground,
                    TransferState::LiftOff => msg::TransferStage::LiftOff,
                    TransferState::Return => msg::TransferStage::Return,
                    TransferState::PlaceDown => msg::TransferStage::PlaceDown,
                } as u8,
                contact: u8::from(f.contact),
            }
        }),
        body_linear_m_s: p.body.linear_m_s.into(),
        body_angular_rad_s: p.body.angular_rad_s.into(),
        command_velocity: msg::Vec3 {
            x: p.command.u_m_s,
            y: p.command.v_m_s,
            z: p.command.r_rad_s,
        },
        static_margin_m: p.static_margin_m.unwrap_or(0.0),
        esm_m: p.esm_m.unwrap_or(0.0),
        special_count: p.special_count,
        interchange_count: p.interchange_count,
        odometry: msg::Vec3 {
            x: p.odometry.x_m,
            y: p.odometry.y_m,
            z: p.odometry.yaw_rad,
        },
        has_osp,
        osp_ab_m: osp,
        boundary_count: edges.len() as u8,
        boundary_legs: core::array::from_fn(|k| edges.get(k).map_or(0, |e| e.from_leg as u8)),
        energy_level_m: core::array::from_fn(|k| edges.get(k).map_or(0.0, |e| e.energy_level_m)),
        critical_feet: (0..LEG_COUNT)
            .filter(|&i| p.critical_feet[i])
            .fold(0, |bits, i| bits | 1 << i),
        selected_leg: p.selected_leg.map_or(0, |l| l.number()),
        governor_cut: 1.0 - p.speed_factor,
        step_height_m: p.step_height_m,
        lost_foot_count: p.lost_foot_count,
        refused_leg,
        refusal,
        refusal_margin_m,
        t_in_ns: 0,
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_command_goes_through_its_message_unchanged() {
        let modes = [
            Mode::Halt,
            Mode::Normalize,
            Mode::TripodInitialize,
            Mode::DualTripod,
            Mode::Optimize,
            Mode::ManualTripod,
            Mode::FootControl,
            Mode::LinearMotion,
            Mode::AngularMotion,
        ];
        for (i, mode) in modes.into_iter().enumerate() {
            for sub_mode in [None, Some(ManualSub::Support), Some(ManualSub::Transfer)] {
                for leg in [None, Some(LegId::ALL[i % 6])] {
                    let c = Command {
                        mode,
                        axes: [0.25, -0.5, 1.0],
                        sub_mode,
                        leg,
                        step_height_m: 0.05,
                    };
                    let m = command_message(&c, 7);
                    assert_eq!(m.stamp.tick, 7);
                    assert_eq!(command(&m), c);
                }
            }
        }
    }
}
