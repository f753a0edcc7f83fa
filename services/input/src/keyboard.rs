//! The keyboard (key events published by the console on the `key` topic). Two kinds of key:
//!
//! * the listing's mode keys (AX 4.5): D, M (with S and T), F (with 1-6), L, A, O, N, I, H, and X
//!   (the listing's exit; here: halt and zero every velocity);
//! * the prose's incremental velocity keys (L603-615: "pressing the F key increments the forward
//!   velocity by a fixed increment"). F and L are mode keys in the listing, so the increments
//!   are on the arrows (fore/aft, lateral), `<` and `>` (twist) and space (all to zero);
//! * the step height of the default gait, raised with `+` (or `=`) and lowered with `-`, one
//!   `[gait] step_height_increment_m` a press: high steps for rocks, low ones for flat ground.

/// Arrow keys as the console publishes them (Unicode arrows; the `key` topic's contract).
pub use hexapod_ipc_types::key_codes as keys;

/// What one key means.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum KeyAction {
    /// A mode key (its letter, upper case: the Command's `mode`).
    Mode(u8),
    /// A Manual Tripod sub-command, S or T (the Command's `sub_mode`).
    SubMode(u8),
    /// A leg for Individual Foot Control, 1-6.
    Leg(u8),
    /// Add a step to the velocity: (lateral, fore/aft, twist) in steps.
    Step([i8; 3]),
    /// Every velocity to zero.
    Zero,
    /// Halt and zero (X).
    Stop,
    /// Switch to the next joystick assignment (J).
    NextAssignment,
    /// Raise (+1) or lower (-1) the step height by one increment.
    StepHeight(i8),
}

/// The meaning of a key, if it has one (letters in either case).
pub fn action(key: char) -> Option<KeyAction> {
    Some(match key.to_ascii_uppercase() {
        c @ ('D' | 'M' | 'F' | 'L' | 'A' | 'O' | 'N' | 'I' | 'H') => KeyAction::Mode(c as u8),
        c @ ('S' | 'T') => KeyAction::SubMode(c as u8),
        c @ '1'..='6' => KeyAction::Leg(c as u8 - b'0'),
        'X' => KeyAction::Stop,
        'J' => KeyAction::NextAssignment,
        ' ' => KeyAction::Zero,
        '+' | '=' => KeyAction::StepHeight(1),
        '-' => KeyAction::StepHeight(-1),
        keys::UP => KeyAction::Step([0, 1, 0]),
        keys::DOWN => KeyAction::Step([0, -1, 0]),
        keys::LEFT => KeyAction::Step([-1, 0, 0]),
        keys::RIGHT => KeyAction::Step([1, 0, 0]),
        '<' => KeyAction::Step([0, 0, 1]),
        '>' => KeyAction::Step([0, 0, -1]),
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_listing_key_and_increment_has_its_meaning() {
        for c in "DMFLAONIH".chars() {
            assert_eq!(action(c), Some(KeyAction::Mode(c as u8)));
            assert_eq!(
                action(c.to_ascii_lowercase()),
                Some(KeyAction::Mode(c as u8))
            );
        }
        assert_eq!(action('s'), Some(KeyAction::SubMode(b'S')));
        assert_eq!(action('T'), Some(KeyAction::SubMode(b'T')));
        for leg in 1..=6u8 {
            assert_eq!(action((b'0' + leg) as char), Some(KeyAction::Leg(leg)));
        }
        assert_eq!(action('7'), None);
        assert_eq!(action('x'), Some(KeyAction::Stop));
        assert_eq!(action(keys::UP), Some(KeyAction::Step([0, 1, 0])));
        assert_eq!(action('>'), Some(KeyAction::Step([0, 0, -1])));
        assert_eq!(action(' '), Some(KeyAction::Zero));
        assert_eq!(action('+'), Some(KeyAction::StepHeight(1)));
        assert_eq!(action('='), Some(KeyAction::StepHeight(1)));
        assert_eq!(action('-'), Some(KeyAction::StepHeight(-1)));
        assert_eq!(action('q'), None);
    }
}
