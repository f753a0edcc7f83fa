//! What the operator can do in each mode (the listing's keys, AX 4.5; the stick's meaning per
//! mode, AX 4.6 and services/planner mode.rs): the console's input line names what the stick
//! drives now, the mode-help pane says what the stick and the keys do and what can come next,
//! and the key help line is shortened per mode to the width it has, so it never wraps.

use hexapod_vehicle::config::JoystickScale;

/// What the stick drives in a mode (and sub-mode, and selected leg), with its rate at full
/// deflection from the vehicle's `[joystick]` table.
pub fn stick_drives(mode: char, sub_mode: u8, leg: u8, scale: &JoystickScale) -> String {
    let mm_s = |v: f64| format!("{:.0} mm/s", v * 1e3);
    match (mode, sub_mode) {
        // The body frame's signs said where the stick's are: its right is the body's -v.
        ('D', _) | ('M', b'S') => format!(
            "{}: fwd u, right -v, twist r; full stick {} {:.3} rad/s",
            if mode == 'D' { "D" } else { "M/S" },
            mm_s(scale.tripod_linear_m_s),
            scale.tripod_angular_rad_s
        ),
        ('M', b'T') => format!(
            "M/T: transfer tripod x y z, full stick {}",
            mm_s(scale.tripod_linear_m_s)
        ),
        ('M', _) => "M: nothing until S (support) or T (transfer)".to_owned(),
        ('F', _) if (1..=6).contains(&leg) => format!(
            "F {leg}: foot {leg} x y, < up > down, full stick {}",
            mm_s(scale.foot_m_s)
        ),
        ('F', _) => "F: nothing until a foot is chosen (1-6)".to_owned(),
        ('L', _) => format!(
            "L: body linear x y, twist = altitude, full stick {}",
            mm_s(scale.body_linear_m_s)
        ),
        ('A', _) => format!(
            "A: body roll pitch yaw, full stick {:.2} rad/s",
            scale.body_angular_rad_s
        ),
        ('N', _) => "N: nothing (the body is being normalized)".to_owned(),
        ('I', _) => "I: nothing (the tripods are being placed)".to_owned(),
        ('O', _) => "O: nothing (the body moves to the OSP)".to_owned(),
        _ => "H: nothing (held)".to_owned(),
    }
}

/// The mode-help pane: for the mode in force, what the stick and the keys do, and what the
/// operator can do next. `normalized`: Normalize Body has completed (Tripod Initialize needs
/// it).
pub fn pane(mode: char, sub_mode: u8, leg: u8, normalized: bool) -> Vec<String> {
    let mut out: Vec<String> = match mode {
        'H' => vec![
            "Halt: the vehicle stands still; the stick is held, not zeroed.".into(),
            "D walks again at the held stick; X zeroes it.".into(),
        ],
        'N' => vec![
            "Normalize Body: the body levels and each foot is centred in turn.".into(),
            "Ends in Halt by itself; then I, Tripod Initialize.".into(),
        ],
        'I' => vec![
            "Tripod Initialize: the feet step to the two tripods' places.".into(),
            "Ends in Halt by itself; then D walks.".into(),
        ],
        'D' => vec![
            "Dual Tripod: the stick walks the body, fore/aft u, lateral v, twist r.".into(),
            "In the body frame u is + forward, v + left (the stick's right is -v), r + turning left."
                .into(),
            "Arrows and < > step the stick, space centres it; + - step height.".into(),
            "J changes the joystick assignment (velocity, turning centre, Vertut).".into(),
        ],
        'O' => vec![
            "Body Stabilization: the body moves to the Optimally Stable Position (+OSP).".into(),
            "Ends in Halt by itself; BODY LIMIT stops it at a foot's reach.".into(),
        ],
        'M' => {
            let mut m = vec![
                "Manual Tripod: S walks the body on the support tripod (stick u v r);".into(),
                "T moves the lifted tripod (stick x y, twist z). S after T interchanges.".into(),
            ];
            if sub_mode == 0 {
                m.push("Press S or T.".into());
            }
            m
        }
        'F' => {
            let mut f = vec![
                "Foot Control: 1-6 choose the foot; the stick moves it x y, < up > down.".into(),
                "A critical foot may not be lifted (CRITICAL); L and A move the body.".into(),
            ];
            if !(1..=6).contains(&leg) {
                f.push("Press 1-6 for a foot.".into());
            }
            f
        }
        'L' => vec![
            "Linear Motion: the stick moves the body x y; twist raises or lowers it.".into(),
            "Every foot holds; AT-LIMIT names a foot at the end of its reach.".into(),
        ],
        'A' => vec![
            "Angular Motion: the stick rolls (lateral), pitches (fore/aft), yaws (twist).".into(),
            "Every foot holds; AT-LIMIT names a foot at the end of its reach.".into(),
        ],
        _ => vec![],
    };
    // Before Normalize Body: what it means for the mode at hand (D walks anyway, from the feet
    // as they stand; I is refused).
    if !normalized {
        match mode {
            'N' => {}
            'D' | 'M' => out.push(
                "Not normalized: it walks from the feet as they stand; N, then I, level the body and place the tripods first."
                    .into(),
            ),
            _ => out.push("Next: N first (I needs a normalized body).".into()),
        }
    }
    out
}

/// One item of the key help line: its text and how much it matters (0 is kept longest).
struct Item(&'static str, u8);

/// The key help line for a mode, as much of it as fits in `width` columns (items dropped
/// least important first, the order kept): it never wraps.
pub fn help_line(mode: char, width: usize) -> String {
    let mut items = vec![Item("q quit", 0), Item("H halt, holds stick", 0)];
    items.push(Item("X stop, zeroes stick", 0));
    match mode {
        'D' | 'H' => {
            items.push(Item("arrows < > stick", 0));
            items.push(Item("space centre", 2));
            items.push(Item("+ - step", 2));
            items.push(Item("J joystick", 1));
        }
        'M' => {
            items.push(Item("S support  T transfer", 0));
            items.push(Item("arrows < > stick", 1));
            items.push(Item("space centre", 2));
        }
        'F' => {
            items.push(Item("1-6 foot", 0));
            items.push(Item("arrows, < up > down", 1));
            items.push(Item("space centre", 2));
        }
        'L' | 'A' => {
            items.push(Item("arrows < > stick", 0));
            items.push(Item("space centre", 2));
        }
        _ => {}
    }
    items.push(Item("modes N I D O M F L A", 2));
    let fits = |keep: &dyn Fn(&Item) -> bool| {
        items
            .iter()
            .filter(|i| keep(i))
            .map(|i| i.0)
            .collect::<Vec<_>>()
            .join("  ")
    };
    for max in (0..=2).rev() {
        let line = fits(&|i: &Item| i.1 <= max);
        if line.chars().count() <= width {
            return line;
        }
    }
    fits(&|i: &Item| i.1 == 0).chars().take(width).collect()
}

#[cfg(test)]
mod tests {

    #[test]
    fn before_normalize_d_says_it_walks_as_the_feet_stand_and_i_says_n_first() {
        let d = pane('D', 0, 0, false).join(" ");
        assert!(
            d.contains("walks from the feet as they stand") && !d.contains("N first"),
            "{d}"
        );
        let i = pane('I', 0, 0, false).join(" ");
        assert!(i.contains("N first"), "{i}");
        assert!(!pane('D', 0, 0, true).join(" ").contains("Not normalized"));
    }

    use super::*;

    fn scale() -> JoystickScale {
        JoystickScale {
            tripod_linear_m_s: 0.02794,
            tripod_angular_rad_s: 0.075,
            body_linear_m_s: 0.0508,
            body_angular_rad_s: 0.1,
            foot_m_s: 0.1524,
            tripod_envelope: None,
        }
    }

    #[test]
    fn the_stick_is_named_for_what_it_drives_in_each_mode() {
        let s = scale();
        assert_eq!(
            stick_drives('M', b'T', 0, &s),
            "M/T: transfer tripod x y z, full stick 28 mm/s"
        );
        assert!(stick_drives('F', 0, 1, &s).starts_with("F 1: foot 1 x y, < up > down"));
        assert!(stick_drives('L', 0, 0, &s).starts_with("L: body linear x y, twist = altitude"));
        assert!(stick_drives('D', 0, 0, &s).contains("fwd u, right -v, twist r"));
        assert!(stick_drives('H', 0, 0, &s).contains("held"));
    }

    #[test]
    fn the_help_line_never_wraps_and_keeps_quit_and_halt() {
        for mode in "HNIDOMFLA".chars() {
            for width in [40, 60, 78, 100, 200] {
                let l = help_line(mode, width);
                assert!(l.chars().count() <= width, "{mode} {width}: {l}");
                if width >= 60 {
                    assert!(l.contains("q quit") && l.contains("H halt, holds"), "{l}");
                }
            }
            assert!(
                help_line(mode, 78).contains("X stop, zeroes stick"),
                "{mode}"
            );
        }
        assert!(help_line('F', 78).contains("1-6 foot"));
        assert!(help_line('M', 78).contains("S support"));
    }

    #[test]
    fn the_pane_says_what_comes_next() {
        assert!(
            pane('H', 0, 0, false)
                .iter()
                .any(|l| l.contains("I needs a normalized body"))
        );
        assert!(!pane('H', 0, 0, true).iter().any(|l| l.contains("I needs")));
        assert!(pane('F', 0, 0, true).iter().any(|l| l.contains("1-6")));
    }
}
