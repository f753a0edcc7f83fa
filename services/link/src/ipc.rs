//! The link's messages: feedback frames out as Feedback messages, Joints messages in as drive
//! frames.

use hexapod_ipc_types as msg;
use hexapod_vehicle::data_link::{Drives, FeedbackScales, FeedbackWords};

use hexapod_vehicle::data_link::wire::DecodeStats;

/// The Feedback message of a feedback frame, decoded with the vehicle's scales.
pub fn feedback(
    words: &FeedbackWords,
    scales: &FeedbackScales,
    stamp: msg::Stamp,
    stats: &DecodeStats,
) -> msg::Feedback {
    let mut out = msg::Feedback::default();
    write_feedback(&mut out, words, scales, stamp, stats);
    out
}

/// Writes the Feedback message of a frame's words into `out` (a loaned sample: in place).
pub fn write_feedback(
    out: &mut msg::Feedback,
    words: &FeedbackWords,
    scales: &FeedbackScales,
    stamp: msg::Stamp,
    stats: &DecodeStats,
) {
    let m = scales.decode(words);
    *out = msg::Feedback {
        stamp,
        joint_position: m.joint_position.map(|q| q.0.into()),
        joint_rate: m.joint_rate.map(|q| q.0.into()),
        foot_force_body_n: m.foot_force_body_n.map(msg::Vec3::from),
        pitch_rad: m.pitch_rad,
        roll_rad: m.roll_rad,
        status_flags: u32::from(m.status_flags),
        words: words.to_words(),
        link_dropped_frames: stats.dropped_frames(),
        link_skipped_bytes: stats.skipped_bytes,
    };
}

/// The drive codes of a Joints message (zero drive when the servo is not enabled).
pub fn drives(j: &msg::Joints) -> Drives {
    if j.enabled == 0 {
        return Drives::STOP;
    }
    Drives(core::array::from_fn(|leg| {
        core::array::from_fn(|k| j.drives[3 * leg + k])
    }))
}
