//! The codes carried in message fields, as enums: each is written with `as` and read back with
//! `TryFrom`, so a reader names what it got instead of comparing with a bare number, and a code
//! it does not know is an error that says so.

use crate::Source;

/// A field held a code its enum does not have.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{what}: unknown code {code}")]
pub struct UnknownCode {
    /// The field's enum.
    pub what: &'static str,
    /// The code read.
    pub code: u32,
}

/// Declares a `#[repr]` enum with `TryFrom<repr>` from its codes.
macro_rules! wire_enum {
    ($(#[$meta:meta])* $name:ident : $repr:ty { $($(#[$vmeta:meta])* $variant:ident = $code:expr),* $(,)? }) => {
        $(#[$meta])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
        #[repr($repr)]
        pub enum $name {
            $($(#[$vmeta])* $variant = $code,)*
        }

        impl TryFrom<$repr> for $name {
            type Error = UnknownCode;
            fn try_from(code: $repr) -> Result<Self, UnknownCode> {
                $(if code == $code { return Ok($name::$variant); })*
                Err(UnknownCode { what: stringify!($name), code: u32::from(code) })
            }
        }

        impl From<$name> for $repr {
            fn from(v: $name) -> $repr {
                v as $repr
            }
        }
    };
}

wire_enum! {
    /// `Command::mode` and `Plan::mode`: the listing's mode keys (AX 4.4).
    ModeKey: u8 {
        /// 'H' Halt.
        Halt = b'H',
        /// 'N' Normalize Body.
        Normalize = b'N',
        /// 'I' Tripod Initialize.
        TripodInitialize = b'I',
        /// 'D' Dual Tripod (Close Maneuvering).
        DualTripod = b'D',
        /// 'O' Body Stabilization to the Optimally Stable Position.
        Optimize = b'O',
        /// 'M' Manual Tripod.
        ManualTripod = b'M',
        /// 'F' Individual Foot Control, LEG MOTION.
        FootControl = b'F',
        /// 'L' Individual Foot Control, LINEAR MOTION.
        LinearMotion = b'L',
        /// 'A' Individual Foot Control, ANGULAR MOTION.
        AngularMotion = b'A',
    }
}

impl ModeKey {
    /// The key of an operator's mode code, upper or lower case; `None` for any other byte.
    pub fn of_key(key: u8) -> Option<ModeKey> {
        ModeKey::try_from(key.to_ascii_uppercase()).ok()
    }
}

wire_enum! {
    /// `FootPlan::phase`.
    Phase: u8 {
        /// The foot carries the body.
        Support = 0,
        /// The foot is in the air or on its way there.
        Transfer = 1,
    }
}

wire_enum! {
    /// `FootPlan::transfer`: where a transfer foot is in its cycle.
    TransferStage: u8 {
        /// On the ground.
        Ground = 0,
        /// Rising.
        LiftOff = 1,
        /// Moving to its foothold in the air.
        Return = 2,
        /// Coming down on the foothold.
        PlaceDown = 3,
    }
}

wire_enum! {
    /// `Event::kind`: what the launcher (or, for a servo bus, the link) saw.
    EventKind: u32 {
        /// The graph started.
        Started = 1,
        /// A service exited before the end (value: exit code, or -signal).
        ServiceExited = 2,
        /// A service was restarted (value: its restart count).
        ServiceRestarted = 3,
        /// The graph stopped (value: a [`StopReason`]).
        Stopped = 4,
        /// The control path fell behind the vehicle: no Joints for a while (value: ticks
        /// behind; service: the one that stopped answering).
        ServiceLate = 5,
        /// The control path caught up again (value: ticks it was behind at most).
        ServiceRecovered = 6,
        /// The recorder could not write (a full disk, a device gone) and stopped; control went
        /// on (value: the tick from which the recording is lost).
        RecordingFailed = 7,
        /// A service logged a warning or an error (value: 3 warning, 4 error; text: the
        /// service and the message, shortened), for the console's event pane.
        Log = 8,
        /// The machine-stall probe started on the control CPU (value: its interval, us).
        StallProbe = 9,
        /// The machine stalled: the probe woke late (value: how late, ns; the stamp's
        /// `t_pub_ns`: when it woke).
        MachineStall = 10,
        /// A servo on a servo bus began to fail: no answer, a corrupted one, or its error bits
        /// set (value: the servo's ID; service: the link; text: the servo, its joint and the
        /// fault). Sent once when it begins, not every tick; the link's Status counts each.
        ServoFault = 11,
        /// A servo that was failing answers well again (value: its ID).
        ServoRecovered = 12,
        /// The recorder found samples missing from a topic (a sequence number skipped: its
        /// buffer overflowed while it was starved); value: the samples lost; text: the topic
        /// and the ticks.
        RecordingGap = 13,
        /// The link has had no answer from the vehicle (no servo, or the OSU link) for the
        /// stale limit: its Feedback is flagged stale and the planner holds (value: ticks
        /// without an answer).
        FeedbackStale = 14,
        /// The vehicle answers again after stale feedback (value: ticks it was stale).
        FeedbackFresh = 15,
        /// Why the run failed, once, before it stops (text: the cause, as in the summary).
        RunFailed = 16,
        /// The vehicle tipped over (the simulator's truth, or the planner's TIPPED from the
        /// vehicle's status or attitude): its drives are stopped and the run ends (value: the
        /// tick).
        VehicleTipped = 17,
        /// A part of the recording's series was deleted to keep it within its disk budget
        /// (`[recording] max_total_mb`): value: its size, bytes; text: its name.
        RecordingRotated = 18,
        /// The flight recorder wrote a snapshot (`[recording] mode = "snapshot"`): value: its
        /// first replayable tick, or -1 without one; text: the file and its trigger.
        SnapshotWritten = 19,
        /// A servo bus's torque went on (value 1: the servos hold their goals) or off (value 0:
        /// the watchdog, no Joints), for the console to say.
        Torque = 20,
        /// The remote operator's input is older than its deadline: the vehicle is halted
        /// (value: the age, ms). It stays halted until the operator re-arms it.
        LinkLost = 21,
        /// The remote operator's input comes again after a loss; the vehicle stays halted
        /// until it is re-armed (value: how long it was lost, ms).
        LinkReturned = 22,
        /// The remote operator re-armed the vehicle (a mode key, or the deadman pressed
        /// again): its input drives again.
        LinkRearmed = 23,
        /// The bridge's peer on the other computer connected (value 1) or went (value 0);
        /// text: its name.
        LinkPeer = 24,
        /// The robot's bridge listens without credentials, as the user asked (`--insecure`);
        /// text: the address.
        LinkInsecure = 25,
    }
}

wire_enum! {
    /// `Event::value` of [`EventKind::Stopped`].
    StopReason: u32 {
        /// The scenario ended.
        Clean = 0,
        /// A fault stopped the graph.
        Fault = 1,
        /// Ctrl-C, SIGTERM, a closed terminal or console.
        Interrupted = 2,
    }
}

wire_enum! {
    /// `Status::state`.
    ServiceState: u32 {
        /// Starting.
        Starting = 0,
        /// Running.
        Running = 1,
        /// Running with a fault.
        Degraded = 2,
        /// Stopping.
        Stopping = 3,
    }
}

impl TryFrom<u32> for Source {
    type Error = UnknownCode;
    fn try_from(code: u32) -> Result<Source, UnknownCode> {
        Source::ALL
            .into_iter()
            .find(|s| *s as u32 == code)
            .ok_or(UnknownCode {
                what: "Source",
                code,
            })
    }
}

/// `Stamp::flags`: per-topic bits.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct StampFlags(pub u32);

impl StampFlags {
    /// None set.
    pub const NONE: StampFlags = StampFlags(0);
    /// A Plan made without a fresh Command: the planner's real-time fallback (the last
    /// Command kept for a grace period, then Halt).
    pub const NO_FRESH_COMMAND: StampFlags = StampFlags(1);
    /// With [`StampFlags::NO_FRESH_COMMAND`]: the grace period had passed, the plan is Halt's
    /// (else the last Command was kept).
    pub const HALT_FALLBACK: StampFlags = StampFlags(2);
    /// Feedback: the link has had no answer from the vehicle for the stale limit, and this
    /// Feedback repeats its last reading. The planner makes no new motion on it.
    pub const STALE: StampFlags = StampFlags(4);
    /// Command: the remote operator's input is lost (older than its deadline) or not yet
    /// re-armed; the command is Halt with the stick centred (`LINK LOST` on the console).
    pub const LINK_LOST: StampFlags = StampFlags(8);

    /// Both sets of bits.
    pub const fn with(self, other: StampFlags) -> StampFlags {
        StampFlags(self.0 | other.0)
    }

    /// Whether every bit of `other` is set.
    pub const fn contains(self, other: StampFlags) -> bool {
        self.0 & other.0 == other.0
    }
}

wire_enum! {
    /// Who drives the vehicle in a tick (`Command::driver`): the input service's sources in their
    /// order of authority, the script until the operator takes over.
    Driver: u8 {
        /// Not recorded (a recording older than the field).
        Unknown = 0,
        /// The scenario's script.
        Script = 1,
        /// The console's keys (the incremental velocity of the arrows, `<` and `>`).
        Keys = 2,
        /// A gamepad; its deadman is `Command::deadman`.
        Gamepad = 3,
        /// A Foxglove Teleop panel (`/cmd_vel`), while its messages keep coming.
        Teleop = 4,
        /// The operator station on another computer, through the bridge (`Remote`).
        Remote = 5,
    }
}

wire_enum! {
    /// Why a foot motion was refused (`Plan::refusal`, with `Plan::refused_leg`): the reason behind
    /// CRITICAL and KINEMATIC LIMIT, so the operator is told which foot and why.
    RefusalCode: u8 {
        /// Nothing refused (and every plan older than the field).
        None = 0,
        /// CRITICAL: lifting the foot would leave `Plan::refusal_margin_m` of static margin.
        Critical = 1,
        /// CRITICAL: lifting the foot would leave no support area (fewer than three feet).
        CriticalNoArea = 2,
        /// KINEMATIC LIMIT: the foot is at its top and commanded up.
        AtTop = 3,
        /// KINEMATIC LIMIT: the foot is at its lowest and commanded down.
        AtBottom = 4,
        /// KINEMATIC LIMIT: the foot is on its reach circle and commanded outward.
        AtReach = 5,
        /// KINEMATIC LIMIT: lifted to its top and still loaded (the force reading was re-tared).
        Retared = 6,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_code_reads_back_and_unknown_codes_are_named() {
        for m in [ModeKey::Halt, ModeKey::DualTripod, ModeKey::AngularMotion] {
            assert_eq!(ModeKey::try_from(m as u8), Ok(m));
        }
        assert_eq!(ModeKey::of_key(b'd'), Some(ModeKey::DualTripod));
        assert_eq!(ModeKey::of_key(b'?'), None);
        assert_eq!(TransferStage::try_from(3), Ok(TransferStage::PlaceDown));
        let e = TransferStage::try_from(4).unwrap_err();
        assert_eq!(e.to_string(), "TransferStage: unknown code 4");
        assert_eq!(EventKind::try_from(5), Ok(EventKind::ServiceLate));
        assert!(EventKind::try_from(0).is_err());
        assert_eq!(ServiceState::try_from(1), Ok(ServiceState::Running));
        assert_eq!(Source::try_from(4), Ok(Source::Link));
        assert_eq!(Source::try_from(7), Ok(Source::Foxglove));
        assert_eq!(Source::try_from(8), Ok(Source::Bridge));
        assert!(Source::try_from(9).is_err());
        assert!(StampFlags(3).contains(StampFlags::NO_FRESH_COMMAND));
        assert!(!StampFlags::NONE.contains(StampFlags::NO_FRESH_COMMAND));
    }
}
