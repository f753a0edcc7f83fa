//! Vehicle modes, the operator command, and the mode sequencer (seed L2728-2754, AX 4.4).

use hexapod_vehicle::LegId;
use hexapod_vehicle::body_motion::PlanarVelocity;
use hexapod_vehicle::config::JoystickScale;
use nalgebra::Vector3;

/// A vehicle mode, named after the listing's mode keys.
#[derive(serde::Serialize, serde::Deserialize, Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Mode {
    /// 'H': halt; every foot holds still and the body does not move.
    Halt,
    /// 'N': Normalize Body (Erection, Move1, Move2, Elevation), then Halt.
    Normalize,
    /// 'I': Tripod Initialize (tripod A down, B lifted), then Halt.
    TripodInitialize,
    /// 'D': Close Maneuvering with the Dual Tripod gait.
    DualTripod,
    /// 'O': Body Stabilization to the Optimally Stable Position, then Halt.
    Optimize,
    /// 'M': Manual Tripod (Precision Footing, seed section 5.2): the operator moves the transfer
    /// tripod (T) and interchanges the tripods, then moves the body (S).
    ManualTripod,
    /// 'F': Individual Foot Control, LEG MOTION: the selected foot under rate control.
    FootControl,
    /// 'L': Individual Foot Control, LINEAR MOTION: body linear rates, altitude included.
    LinearMotion,
    /// 'A': Individual Foot Control, ANGULAR MOTION: body roll, pitch and yaw rates.
    AngularMotion,
}

impl Mode {
    /// The listing's key for this mode.
    pub const fn key(self) -> char {
        match self {
            Mode::Halt => 'H',
            Mode::Normalize => 'N',
            Mode::TripodInitialize => 'I',
            Mode::DualTripod => 'D',
            Mode::Optimize => 'O',
            Mode::ManualTripod => 'M',
            Mode::FootControl => 'F',
            Mode::LinearMotion => 'L',
            Mode::AngularMotion => 'A',
        }
    }

    /// Sequences (N, I, O) run until done and then return to Halt whatever is commanded.
    pub const fn is_sequence(self) -> bool {
        matches!(
            self,
            Mode::Normalize | Mode::TripodInitialize | Mode::Optimize
        )
    }

    /// Modes with the tripod contact threshold (25 lb); others use 10 lb (seed L2954-2956).
    pub const fn uses_tripod_contact_threshold(self) -> bool {
        matches!(self, Mode::DualTripod | Mode::ManualTripod)
    }
}

/// Manual Tripod's sub-commands (AX 6.1).
#[derive(serde::Serialize, serde::Deserialize, Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ManualSub {
    /// 'T': move the transfer tripod relative to the body.
    Transfer,
    /// 'S': interchange the tripods (on the first S after a T), then move the body.
    Support,
}

/// What the operator commands for one tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Command {
    /// The commanded mode.
    pub mode: Mode,
    /// Joystick deflections in [-1, 1]: `[0]` lateral (+ = right), `[1]` fore/aft
    /// (+ = forward), `[2]` twist (+ = counter-clockwise seen from above) (AX 4.6).
    pub axes: [f64; 3],
    /// Manual Tripod's sub-command (S or T), if one was given.
    pub sub_mode: Option<ManualSub>,
    /// The leg selected for Individual Foot Control (keys 1-6), if any.
    pub leg: Option<LegId>,
    /// The operator's step height, m; 0 (or anything not a positive number) is the vehicle
    /// file's, and the planner keeps it within `[gait]`'s range.
    pub step_height_m: f64,
}

impl Command {
    /// Halt with the stick centred.
    pub const HALT: Command = Command {
        mode: Mode::Halt,
        axes: [0.0; 3],
        sub_mode: None,
        leg: None,
        step_height_m: 0.0,
    };

    /// A mode with the stick at `axes`, no sub-command and no leg selected.
    pub const fn new(mode: Mode, axes: [f64; 3]) -> Command {
        Command {
            mode,
            axes,
            sub_mode: None,
            leg: None,
            step_height_m: 0.0,
        }
    }

    /// The axes clamped to [-1, 1], with non-finite values read as 0: a broken input never
    /// becomes a motion command.
    pub fn clean_axes(&self) -> [f64; 3] {
        self.axes.map(|a| {
            if a.is_finite() {
                a.clamp(-1.0, 1.0)
            } else {
                0.0
            }
        })
    }

    /// The Dual/Manual Tripod velocity command (UpdateVelocity, seed L4683-4685): u from fore/aft,
    /// v from lateral (right = -Y), r from twist. No input filtering (L951); for a full stick
    /// derived from the legs, held inside their envelope (`hexapod_vehicle::stick_envelope`).
    pub fn tripod_velocity(&self, scale: &JoystickScale) -> PlanarVelocity {
        let [lateral, fore_aft, twist] = self.clean_axes();
        let v = PlanarVelocity {
            u_m_s: fore_aft * scale.tripod_linear_m_s,
            v_m_s: -lateral * scale.tripod_linear_m_s,
            r_rad_s: twist * scale.tripod_angular_rad_s,
        };
        // A full stick derived from the legs asks for no more than they allow, in any direction.
        match &scale.tripod_envelope {
            Some(envelope) => envelope.limit(v),
            None => v,
        }
    }
}

impl Command {
    /// Manual Tripod's transfer-tripod rate (ManualTripod 'T', L5735-5768): (u, v) from the
    /// stick as UpdateVelocity, and the vertical rate from twist on the same linear scale
    /// (docs/decisions.md: not the listing's reuse of the yaw scale, AX 6.2). Body-frame, m/s.
    pub fn manual_foot_rate(&self, scale: &JoystickScale) -> Vector3<f64> {
        let [lateral, fore_aft, twist] = self.clean_axes();
        Vector3::new(fore_aft, -lateral, twist) * scale.tripod_linear_m_s
    }

    /// LEG MOTION's foot rate (LegMotion, L3285-3327): resolved-motion rate control of the
    /// selected foot, (fore/aft, -lateral, twist) at the foot scale (6 in/s). Body-frame, m/s.
    pub fn foot_rate(&self, scale: &JoystickScale) -> Vector3<f64> {
        let [lateral, fore_aft, twist] = self.clean_axes();
        Vector3::new(fore_aft, -lateral, twist) * scale.foot_m_s
    }

    /// LINEAR MOTION's body rate (L3216-3249): (fore/aft, -lateral, twist) at 2 in/s; twist
    /// is the altitude. Body-frame, m/s.
    pub fn body_linear_rate(&self, scale: &JoystickScale) -> Vector3<f64> {
        let [lateral, fore_aft, twist] = self.clean_axes();
        Vector3::new(fore_aft, -lateral, twist) * scale.body_linear_m_s
    }

    /// ANGULAR MOTION's body rate (L3250-3284): roll from lateral, pitch from fore/aft, yaw
    /// from twist, at 0.1 rad/s. Body-frame, rad/s.
    pub fn body_angular_rate(&self, scale: &JoystickScale) -> Vector3<f64> {
        Vector3::from(self.clean_axes()) * scale.body_angular_rad_s
    }
}

/// The mode for this tick (AX 4.4): a running sequence stays until it is done (then Halt); any
/// other mode follows the command at once.
pub fn sequence(current: Mode, commanded: Mode, sequence_done: bool) -> Mode {
    if current.is_sequence() {
        if sequence_done { Mode::Halt } else { current }
    } else {
        commanded
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sequences_run_to_completion_then_halt() {
        assert_eq!(
            sequence(Mode::Halt, Mode::Normalize, false),
            Mode::Normalize
        );
        assert_eq!(
            sequence(Mode::Normalize, Mode::DualTripod, false),
            Mode::Normalize
        );
        assert_eq!(
            sequence(Mode::Normalize, Mode::DualTripod, true),
            Mode::Halt
        );
        assert_eq!(sequence(Mode::DualTripod, Mode::Halt, false), Mode::Halt);
        assert_eq!(
            sequence(Mode::TripodInitialize, Mode::Halt, true),
            Mode::Halt
        );
    }

    #[test]
    fn axes_are_cleaned_and_mapped_as_the_listing() {
        let scale = JoystickScale {
            tripod_linear_m_s: 0.02794,
            tripod_angular_rad_s: 0.075,
            body_linear_m_s: 0.0508,
            body_angular_rad_s: 0.1,
            foot_m_s: 0.1524,
            tripod_envelope: None,
        };
        let c = Command {
            mode: Mode::DualTripod,
            axes: [0.5, 1.0, -1.0],
            ..Command::HALT
        };
        let v = c.tripod_velocity(&scale);
        assert_eq!(
            (v.u_m_s, v.v_m_s, v.r_rad_s),
            (0.02794, -0.5 * 0.02794, -0.075)
        );
        let bad = Command {
            mode: Mode::DualTripod,
            axes: [f64::NAN, 7.0, f64::NEG_INFINITY],
            ..Command::HALT
        };
        assert_eq!(bad.clean_axes(), [0.0, 1.0, 0.0]);
    }
}
