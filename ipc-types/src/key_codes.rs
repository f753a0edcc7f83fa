//! The codes of the `key` topic's samples that are not plain characters: the console publishes
//! the arrow keys as the Unicode arrows, the input service reads them as velocity steps (the
//! prose's incremental velocity keys, seed L603-615).

/// Forward.
pub const UP: char = '\u{2191}';
/// Backward.
pub const DOWN: char = '\u{2193}';
/// Left.
pub const LEFT: char = '\u{2190}';
/// Right.
pub const RIGHT: char = '\u{2192}';

/// The key that asks the flight recorder for a snapshot (`[recording] mode = "snapshot"`): the
/// launcher's recorder reads it, the input service has no meaning for it (no take-over).
pub const SNAPSHOT: char = 'R';

/// The key that switches to the next joystick assignment.
pub const NEXT_ASSIGNMENT: char = 'J';

/// Whether `code` is a key the console can send: a printable character (a letter, a digit,
/// a sign, an arrow), not a control code and not a number that is no character.
pub fn is_key(code: u32) -> bool {
    char::from_u32(code).is_some_and(|c| !c.is_control())
}

/// Why the next joystick assignment is refused now, if it is, for the operator (the input
/// service refuses it, the console says why). The assignments are Dual Tripod's: the key table
/// says D. And a new one takes the stick over only while it is centred: switched under a held
/// stick, the same deflection would at once mean another motion (a forward stick under the
/// velocity assignment turning into a sideways one under the turning centre's).
pub fn assignment_switch_refused(mode: u8, stick: [f64; 3]) -> Option<&'static str> {
    if mode != b'D' {
        Some("only in Dual Tripod (D)")
    } else if stick.iter().any(|a| *a != 0.0) {
        Some("centre the stick first")
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_assignment_switches_in_dual_tripod_with_the_stick_centred_only() {
        assert_eq!(assignment_switch_refused(b'D', [0.0; 3]), None);
        assert!(assignment_switch_refused(b'H', [0.0; 3]).is_some_and(|r| r.contains("(D)")));
        assert!(
            assignment_switch_refused(b'D', [0.0, 0.4, 0.0]).is_some_and(|r| r.contains("centre"))
        );
    }
}
