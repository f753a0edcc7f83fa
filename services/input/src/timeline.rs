//! The scenario timeline: timed operator inputs (mode keys and joystick deflections) from the
//! scenario file's `duration_s` and `[[inputs]]` entries. Each entry holds from its time until
//! the next; ticks are `round(at_s / dt)`.
//!
//! ```toml
//! duration_s = 120.0
//! [[inputs]]
//! at_s = 0.0
//! mode = "N"               # a mode key: H, N, I, D, O, M, F, L, A
//! axes = [0.0, 1.0, 0.0]   # lateral (+ right), fore/aft (+ forward), twist (+ CCW), in [-1, 1]
//! sub_mode = "T"           # Manual Tripod's S or T (optional)
//! leg = 1                  # the leg of Individual Foot Control, 1-6 (optional)
//! ```

use serde::Deserialize;

/// Mode keys the planner implements.
pub const MODE_KEYS: &str = "HNIDOMFLA";

/// A scenario's longest duration, s (a week: a field robot's run is hours; a duration past
/// this is a typing error).
pub const MAX_DURATION_S: f64 = 7.0 * 86_400.0;

fn no_axes() -> Vec<f64> {
    vec![0.0; 3]
}

#[derive(Deserialize)]
struct TimelineFile {
    #[serde(default)]
    duration_s: Option<f64>,
    #[serde(default)]
    inputs: Vec<InputEntry>,
}

/// One `[[inputs]]` entry.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct InputEntry {
    /// When it starts, s from the start of the run.
    pub at_s: f64,
    /// The mode key.
    pub mode: String,
    /// Joystick deflections.
    #[serde(default = "no_axes")]
    pub axes: Vec<f64>,
    /// Manual Tripod's sub-command, "S" or "T".
    #[serde(default)]
    pub sub_mode: Option<String>,
    /// The leg for Individual Foot Control, 1-6.
    #[serde(default)]
    pub leg: Option<u8>,
}

/// Why a timeline is unusable.
#[derive(Debug, thiserror::Error)]
pub enum TimelineError {
    /// Malformed TOML or a wrong or unknown key.
    #[error("scenario inputs: {0}")]
    Parse(String),
    /// A value that cannot be used.
    #[error("scenario inputs[{index}]: {problem}")]
    Invalid {
        /// The entry.
        index: usize,
        /// What is wrong.
        problem: String,
    },
}

/// The operator's command at one tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Input {
    /// Mode key.
    pub mode: u8,
    /// Joystick deflections.
    pub axes: [f64; 3],
    /// Sub-command key (b'S' or b'T'), 0 for none.
    pub sub_mode: u8,
    /// Selected leg 1-6, 0 for none.
    pub leg: u8,
}

impl Input {
    /// Halt with the stick centred.
    pub const HALT: Input = Input {
        mode: b'H',
        axes: [0.0; 3],
        sub_mode: 0,
        leg: 0,
    };
}

/// A validated timeline.
#[derive(Clone, Debug, PartialEq)]
pub struct Timeline {
    entries: Vec<(u64, Input)>,
    /// The tick at which the scenario ends.
    pub end_tick: u64,
}

impl Timeline {
    /// The timeline of a scenario file's text, at tick period `dt_s`.
    pub fn parse(text: &str, dt_s: f64) -> Result<Timeline, TimelineError> {
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return Err(TimelineError::Parse(format!(
                "the tick period {dt_s} s must be positive"
            )));
        }
        let file: TimelineFile =
            toml::from_str(text).map_err(|e| TimelineError::Parse(e.to_string()))?;
        let mut entries = Vec::new();
        let mut last = 0.0;
        for (index, e) in file.inputs.iter().enumerate() {
            let bad = |problem: String| TimelineError::Invalid { index, problem };
            if !(e.at_s.is_finite() && e.at_s >= last) {
                return Err(bad(format!(
                    "at_s = {} must be finite and not before the previous entry",
                    e.at_s
                )));
            }
            last = e.at_s;
            let key = match e.mode.as_bytes() {
                [k] if MODE_KEYS.as_bytes().contains(&k.to_ascii_uppercase()) => {
                    k.to_ascii_uppercase()
                }
                _ => {
                    return Err(bad(format!(
                        "mode = {:?} is not one of the keys {MODE_KEYS}",
                        e.mode
                    )));
                }
            };
            let Ok(axes) = <[f64; 3]>::try_from(e.axes.as_slice()) else {
                return Err(bad(format!(
                    "axes = {:?} must be three values (lateral, fore/aft, twist)",
                    e.axes
                )));
            };
            if axes
                .iter()
                .any(|a| !(a.is_finite() && (-1.0..=1.0).contains(a)))
            {
                return Err(bad(format!(
                    "axes = {:?} must be finite and within [-1, 1]",
                    e.axes
                )));
            }
            let sub_mode = match e.sub_mode.as_deref() {
                None => 0,
                Some(s) if s.eq_ignore_ascii_case("S") => b'S',
                Some(s) if s.eq_ignore_ascii_case("T") => b'T',
                Some(s) => return Err(bad(format!("sub_mode = {s:?} must be \"S\" or \"T\""))),
            };
            let leg = match e.leg {
                None => 0,
                Some(l @ 1..=6) if key == b'F' => l,
                Some(l @ 1..=6) => {
                    return Err(bad(format!(
                        "leg = {l} is only for mode \"F\" (Individual Foot Control), not {:?}",
                        e.mode
                    )));
                }
                Some(l) => return Err(bad(format!("leg = {l} must be 1-6"))),
            };
            if let Some(d) = file.duration_s
                && e.at_s > d
            {
                return Err(bad(format!(
                    "at_s = {} is past the scenario's end (duration_s = {d})",
                    e.at_s
                )));
            }
            entries.push((
                (e.at_s / dt_s).round() as u64,
                Input {
                    mode: key,
                    axes,
                    sub_mode,
                    leg,
                },
            ));
        }
        let duration = file.duration_s.unwrap_or(last + 10.0);
        if !(duration.is_finite() && duration > 0.0 && duration <= MAX_DURATION_S) {
            return Err(TimelineError::Parse(format!(
                "duration_s = {duration:?} must be positive and at most {MAX_DURATION_S} s (a week)"
            )));
        }
        Ok(Timeline {
            entries,
            end_tick: (duration / dt_s).round() as u64,
        })
    }

    /// The command in force at `tick` (Halt with the stick centred before the first entry).
    pub fn at(&self, tick: u64) -> Input {
        self.entries
            .iter()
            .take_while(|(t, _)| *t <= tick)
            .last()
            .map_or(Input::HALT, |(_, i)| *i)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn entries_hold_until_the_next() {
        let t = Timeline::parse(
            "vehicle = \"x\"\nduration_s = 3.0\n[[inputs]]\nat_s = 0.5\nmode = \"n\"\n[[inputs]]\nat_s = 1.0\nmode = \"D\"\naxes = [0.0, 1.0, 0.0]\n",
            0.01,
        )
        .unwrap();
        assert_eq!(t.end_tick, 300);
        assert_eq!(t.at(0), Input::HALT);
        assert_eq!(t.at(50).mode, b'N');
        assert_eq!(t.at(99).mode, b'N');
        assert_eq!(
            t.at(100),
            Input {
                mode: b'D',
                axes: [0.0, 1.0, 0.0],
                ..Input::HALT
            }
        );
        assert_eq!(t.at(10_000).mode, b'D');
    }

    #[test]
    fn bad_entries_are_named() {
        let e = |s: &str| Timeline::parse(s, 0.01).unwrap_err().to_string();
        assert!(e("[[inputs]]\nat_s = 1.0\nmode = \"Q\"\n").contains("inputs[0]: mode = \"Q\""));
        assert!(
            e("[[inputs]]\nat_s = 1.0\nmode = \"D\"\naxes = [0.0, 2.0, 0.0]\n")
                .contains("within [-1, 1]")
        );
        assert!(
            e("[[inputs]]\nat_s = 2.0\nmode = \"D\"\n[[inputs]]\nat_s = 1.0\nmode = \"H\"\n")
                .contains("inputs[1]")
        );
        assert!(
            e("[[inputs]]\nat_s = 1.0\nmode = \"D\"\nspeed = 3\n")
                .contains("unknown field `speed`")
        );
        assert!(e("duration_s = -1\n").contains("must be positive"));
        assert!(
            e("[[inputs]]\nat_s = 1.0\nmode = \"M\"\nsub_mode = \"X\"\n")
                .contains("sub_mode = \"X\" must be")
        );
        assert!(
            e("[[inputs]]\nat_s = 1.0\nmode = \"F\"\nleg = 7\n").contains("leg = 7 must be 1-6")
        );
        // Exactly three axes, a leg only for F, and no entry past the end.
        for axes in ["[1.0]", "[0.0, 1.0, 0.0, 0.5]"] {
            assert!(
                e(&format!(
                    "[[inputs]]\nat_s = 1.0\nmode = \"D\"\naxes = {axes}\n"
                ))
                .contains("must be three values"),
                "{axes}"
            );
        }
        assert!(
            e("[[inputs]]\nat_s = 1.0\nmode = \"D\"\nleg = 2\n").contains("only for mode \"F\"")
        );
        assert!(
            e("duration_s = 5.0\n[[inputs]]\nat_s = 6.0\nmode = \"D\"\n")
                .contains("past the scenario's end")
        );
    }

    #[test]
    fn sub_commands_and_legs_are_read() {
        let t = Timeline::parse(
            "[[inputs]]\nat_s = 0.0\nmode = \"m\"\nsub_mode = \"t\"\n[[inputs]]\nat_s = 1.0\nmode = \"F\"\nleg = 3\n",
            0.01,
        )
        .unwrap();
        assert_eq!(
            (t.at(0).mode, t.at(0).sub_mode, t.at(0).leg),
            (b'M', b'T', 0)
        );
        assert_eq!(
            (t.at(100).mode, t.at(100).sub_mode, t.at(100).leg),
            (b'F', 0, 3)
        );
    }
}
