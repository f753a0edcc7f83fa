//! A gamepad as a three-axis joystick: the mapping from its sticks and buttons to the stick
//! deflection, the deadman and the keys, kept apart from `gilrs` so it is a pure function of
//! the pad's state (the service feeds it from `gilrs`; tests feed it directly).
//!
//! Default mapping (configurable in the operator file's `[gamepad]`): left stick = lateral and
//! fore/aft, right stick horizontal = twist; the right shoulder button is the deadman (held to
//! move); South/East/West/North = D, H, N, I; Select = next assignment; Start = Stop (X);
//! D-pad up and down raise and lower the step height (+, -).
//! The translation stick has a radial deadzone (a small deflection in any direction is zero, and
//! the rest is rescaled so full deflection stays full); twist a scalar one.

use std::collections::BTreeMap;

use serde::Deserialize;

/// A pad axis (as `gilrs` names them).
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq, PartialOrd, Ord)]
pub enum Axis {
    /// Left stick, horizontal.
    LeftStickX,
    /// Left stick, vertical (up +).
    LeftStickY,
    /// Right stick, horizontal.
    RightStickX,
    /// Right stick, vertical.
    RightStickY,
}

/// A pad button (as `gilrs` names them).
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq, PartialOrd, Ord)]
pub enum Button {
    /// Bottom face button.
    South,
    /// Right face button.
    East,
    /// Left face button.
    West,
    /// Top face button.
    North,
    /// Left shoulder (also spelt `LeftShoulder` in the operator file).
    #[serde(alias = "LeftShoulder")]
    LeftTrigger,
    /// Right shoulder (also spelt `RightShoulder` in the operator file).
    #[serde(alias = "RightShoulder")]
    RightTrigger,
    /// Select / back.
    Select,
    /// Start.
    Start,
    /// D-pad up.
    DPadUp,
    /// D-pad down.
    DPadDown,
    /// D-pad left.
    DPadLeft,
    /// D-pad right.
    DPadRight,
}

/// The mapping.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct PadMap {
    /// The lateral axis (+ right).
    pub lateral: Axis,
    /// The fore/aft axis (+ forward).
    pub fore_aft: Axis,
    /// The twist axis (the pad's + right is clockwise, so it is negated: + = CCW).
    pub twist: Axis,
    /// Held to move.
    pub deadman: Button,
    /// Radial deadzone of the translation stick, and of twist, as a fraction of full deflection.
    pub deadzone: f64,
    /// Buttons that act as keys (the key's character); a button the pad does not have is an
    /// error of the operator file, not a key that never comes.
    pub keys: BTreeMap<Button, char>,
}

impl Default for PadMap {
    fn default() -> PadMap {
        let keys = [
            (Button::South, 'D'),
            (Button::East, 'H'),
            (Button::West, 'N'),
            (Button::North, 'I'),
            (Button::Select, 'J'),
            (Button::Start, 'X'),
            (Button::DPadUp, '+'),
            (Button::DPadDown, '-'),
        ]
        .into_iter()
        .collect();
        PadMap {
            lateral: Axis::LeftStickX,
            fore_aft: Axis::LeftStickY,
            twist: Axis::RightStickX,
            deadman: Button::RightTrigger,
            deadzone: 0.08,
            keys,
        }
    }
}

/// What the pad reports now.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PadState {
    /// Connected at all.
    pub connected: bool,
    /// Axis values as the driver gives them (nominally [-1, 1]; anything may come).
    pub axes: BTreeMap<Axis, f64>,
    /// Buttons held.
    pub held: Vec<Button>,
}

/// What the mapping makes of it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PadReading {
    /// The stick (lateral, fore/aft, twist), deadzoned, in [-1, 1]; zero without the deadman.
    pub stick: [f64; 3],
    /// The deadman is held (and the pad connected).
    pub deadman: bool,
    /// Axis values that were not finite or outside [-1, 1] (clamped or zeroed).
    pub bad_values: u32,
}

impl PadMap {
    /// Reads a pad. A disconnected pad, or a released deadman, is a centred stick.
    pub fn read(&self, pad: &PadState) -> PadReading {
        let mut bad = 0;
        let mut get = |a: Axis| {
            let v = pad.axes.get(&a).copied().unwrap_or(0.0);
            if !v.is_finite() {
                bad += 1;
                0.0
            } else if v.abs() > 1.0 {
                bad += 1;
                v.clamp(-1.0, 1.0)
            } else {
                v
            }
        };
        let (x, y, t) = (get(self.lateral), get(self.fore_aft), -get(self.twist));
        let deadman = pad.connected && pad.held.contains(&self.deadman);
        let dz = self.deadzone.clamp(0.0, 0.9);
        // Radial: the translation stick as one 2-D vector.
        let r = x.hypot(y).min(1.0);
        let (x, y) = if r <= dz || r == 0.0 {
            (0.0, 0.0)
        } else {
            let k = (r - dz) / (1.0 - dz) / r;
            ((x * k).clamp(-1.0, 1.0), (y * k).clamp(-1.0, 1.0))
        };
        let t = if t.abs() <= dz {
            0.0
        } else {
            t.signum() * (t.abs() - dz) / (1.0 - dz)
        };
        PadReading {
            stick: if deadman { [x, y, t] } else { [0.0; 3] },
            deadman,
            bad_values: bad,
        }
    }

    /// The keys of the buttons pressed (newly held) between two states.
    pub fn pressed_keys(&self, before: &PadState, now: &PadState) -> Vec<char> {
        now.held
            .iter()
            .filter(|b| !before.held.contains(b))
            .filter_map(|b| self.keys.get(b).copied())
            .collect()
    }
}

/// The first gamepad's state now (after taking every pending event); disconnected if none.
pub fn read_gilrs(pads: &mut gilrs::Gilrs) -> PadState {
    while pads.next_event().is_some() {}
    let Some((_, pad)) = pads.gamepads().find(|(_, p)| p.is_connected()) else {
        return PadState::default();
    };
    let axes = [
        (Axis::LeftStickX, gilrs::Axis::LeftStickX),
        (Axis::LeftStickY, gilrs::Axis::LeftStickY),
        (Axis::RightStickX, gilrs::Axis::RightStickX),
        (Axis::RightStickY, gilrs::Axis::RightStickY),
    ]
    .into_iter()
    .map(|(ours, theirs)| (ours, f64::from(pad.value(theirs))))
    .collect();
    let held = [
        (Button::South, gilrs::Button::South),
        (Button::East, gilrs::Button::East),
        (Button::West, gilrs::Button::West),
        (Button::North, gilrs::Button::North),
        (Button::LeftTrigger, gilrs::Button::LeftTrigger),
        (Button::RightTrigger, gilrs::Button::RightTrigger),
        (Button::Select, gilrs::Button::Select),
        (Button::Start, gilrs::Button::Start),
        (Button::DPadUp, gilrs::Button::DPadUp),
        (Button::DPadDown, gilrs::Button::DPadDown),
        (Button::DPadLeft, gilrs::Button::DPadLeft),
        (Button::DPadRight, gilrs::Button::DPadRight),
    ]
    .into_iter()
    .filter(|(_, theirs)| pad.is_pressed(*theirs))
    .map(|(ours, _)| ours)
    .collect();
    PadState {
        connected: true,
        axes,
        held,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pad(x: f64, y: f64, t: f64, deadman: bool) -> PadState {
        PadState {
            connected: true,
            axes: [
                (Axis::LeftStickX, x),
                (Axis::LeftStickY, y),
                (Axis::RightStickX, t),
            ]
            .into_iter()
            .collect(),
            held: if deadman {
                vec![Button::RightTrigger]
            } else {
                vec![]
            },
        }
    }

    #[test]
    fn default_mapping_with_deadman_and_radial_deadzone() {
        let m = PadMap::default();
        // Full forward, full right twist (clockwise = negative twist).
        assert_eq!(m.read(&pad(0.0, 1.0, 1.0, true)).stick, [0.0, 1.0, -1.0]);
        // Without the deadman: nothing moves, whatever the stick says.
        let r = m.read(&pad(0.0, 1.0, 1.0, false));
        assert_eq!((r.stick, r.deadman), ([0.0; 3], false));
        // Radial deadzone: small in any direction is zero; just outside it is small, not a jump.
        assert_eq!(m.read(&pad(0.05, 0.05, 0.0, true)).stick, [0.0; 3]);
        let s = m.read(&pad(0.09, 0.0, 0.0, true)).stick;
        assert!(s[0] > 0.0 && s[0] < 0.02, "{s:?}");
        // The direction is kept and full stays full.
        let s = m.read(&pad(0.6, 0.8, 0.0, true)).stick;
        assert!((s[0] / s[1] - 0.75).abs() < 1e-12 && (s[0].hypot(s[1]) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn disconnect_and_nonsense_give_a_centred_or_clamped_stick_and_are_counted() {
        let m = PadMap::default();
        let mut p = pad(1.0, 1.0, 1.0, true);
        p.connected = false;
        let r = m.read(&p);
        assert_eq!(
            (r.stick, r.deadman),
            ([0.0; 3], false),
            "unplugged at full stick"
        );
        let r = m.read(&pad(f64::NAN, 7.0, f64::NEG_INFINITY, true));
        assert_eq!(r.bad_values, 3);
        assert!(
            r.stick.iter().all(|a| a.is_finite() && a.abs() <= 1.0),
            "{r:?}"
        );
        assert_eq!(r.stick[0], 0.0);
    }

    #[test]
    fn buttons_press_keys_once_per_press() {
        let m = PadMap::default();
        let up = pad(0.0, 0.0, 0.0, false);
        let mut down = up.clone();
        down.held.push(Button::South);
        assert_eq!(m.pressed_keys(&up, &down), vec!['D']);
        assert!(
            m.pressed_keys(&down, &down).is_empty(),
            "held is not pressed again"
        );
        let m2: PadMap =
            toml::from_str("deadman = \"LeftTrigger\"\ndeadzone = 0.2\n[keys]\nDPadUp = 'O'\n")
                .unwrap();
        let mut d2 = up.clone();
        d2.held.push(Button::DPadUp);
        assert_eq!(m2.pressed_keys(&up, &d2), vec!['O']);
        assert!(toml::from_str::<PadMap>("deadman = \"Nothing\"\n").is_err());
    }

    #[test]
    fn the_shoulders_answer_to_both_names_and_a_button_the_pad_lacks_is_an_error() {
        let m: PadMap = toml::from_str("deadman = \"RightShoulder\"\n").unwrap();
        assert_eq!(m.deadman, Button::RightTrigger);
        let m: PadMap = toml::from_str("[keys]\nLeftShoulder = 'H'\n").unwrap();
        assert_eq!(m.keys.get(&Button::LeftTrigger), Some(&'H'));
        // A typo in the key table used to be a key that never came.
        let e = toml::from_str::<PadMap>("[keys]\nY = 'D'\n").unwrap_err();
        assert!(e.to_string().contains('Y'), "{e}");
    }
}
