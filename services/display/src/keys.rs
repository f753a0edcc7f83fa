//! The console's keyboard: which terminal keys become samples on the `key` topic (the input
//! service gives them their meaning, services/input keyboard.rs) and which belong to the console
//! itself. Only keys with a meaning are published: any published key takes the vehicle over
//! from the script, so a stray key must not.

use hexapod_ipc_types::key_codes;
use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyEventKind, KeyModifiers};

/// The characters the input service reads (upper case; letters are published upper case): the
/// listing's mode keys (AX 4.5), S and T, legs 1-6, X, J, the velocity steps, and the step
/// height's `+` (or `=`) and `-`. (R, the flight recorder's, is published too: the launcher's
/// recorder reads it.)
pub const OPERATOR_KEYS: &str = "DMFLAONIHST123456XJ <>+=-";

/// What a key press does at the console.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum KeyInput {
    /// Publish this code on the `key` topic.
    Publish(char),
    /// A character with no meaning: not published (a stray key must not take the vehicle
    /// over), but answered on the console.
    Ignored(char),
    /// Close the console (q, Esc, Ctrl-C): the launcher then stops the run.
    Quit,
}

/// The meaning of a terminal key event at the console, if any (releases and repeats of other
/// kinds are ignored; a held key repeats as presses).
pub fn key_input(k: &KeyEvent) -> Option<KeyInput> {
    if k.kind == KeyEventKind::Release {
        return None;
    }
    match k.code {
        KeyCode::Char('c') if k.modifiers.contains(KeyModifiers::CONTROL) => Some(KeyInput::Quit),
        KeyCode::Char('q' | 'Q') | KeyCode::Esc => Some(KeyInput::Quit),
        KeyCode::Up => Some(KeyInput::Publish(key_codes::UP)),
        KeyCode::Down => Some(KeyInput::Publish(key_codes::DOWN)),
        KeyCode::Left => Some(KeyInput::Publish(key_codes::LEFT)),
        KeyCode::Right => Some(KeyInput::Publish(key_codes::RIGHT)),
        KeyCode::Char(c) if !k.modifiers.contains(KeyModifiers::CONTROL) => {
            let c = c.to_ascii_uppercase();
            Some(if OPERATOR_KEYS.contains(c) || c == key_codes::SNAPSHOT {
                KeyInput::Publish(c)
            } else {
                KeyInput::Ignored(c)
            })
        }
        _ => None,
    }
}

/// The terminal's keys until `deadline`: each key to publish is handed to `publish` on the
/// way, each character without a meaning to `ignored`; returns whether the operator closed the
/// console (then at once).
pub fn keys_until<E: From<std::io::Error>>(
    deadline: std::time::Instant,
    mut publish: impl FnMut(char) -> Result<(), E>,
    mut ignored: impl FnMut(char),
) -> Result<bool, E> {
    use ratatui::crossterm::event::{self, Event};
    while let Some(left) = deadline.checked_duration_since(std::time::Instant::now()) {
        if !event::poll(left)? {
            break;
        }
        let Event::Key(k) = event::read()? else {
            continue;
        };
        match key_input(&k) {
            Some(KeyInput::Quit) => return Ok(true),
            Some(KeyInput::Publish(c)) => publish(c)?,
            Some(KeyInput::Ignored(c)) => ignored(c),
            None => {}
        }
    }
    Ok(false)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn press(code: KeyCode) -> KeyEvent {
        KeyEvent::new(code, KeyModifiers::NONE)
    }

    #[test]
    fn mode_keys_are_published_upper_case_and_arrows_as_arrows() {
        for c in "dmflaonihst123456xj <>+=-".chars() {
            assert_eq!(
                key_input(&press(KeyCode::Char(c))),
                Some(KeyInput::Publish(c.to_ascii_uppercase())),
                "{c:?}"
            );
        }
        assert_eq!(
            key_input(&press(KeyCode::Up)),
            Some(KeyInput::Publish(key_codes::UP))
        );
        assert_eq!(
            key_input(&press(KeyCode::Left)),
            Some(KeyInput::Publish(key_codes::LEFT))
        );
    }

    #[test]
    fn quit_keys_close_and_stray_keys_are_answered_but_never_published() {
        for code in [KeyCode::Char('q'), KeyCode::Esc] {
            assert_eq!(key_input(&press(code)), Some(KeyInput::Quit));
        }
        let ctrl_c = KeyEvent::new(KeyCode::Char('c'), KeyModifiers::CONTROL);
        assert_eq!(key_input(&ctrl_c), Some(KeyInput::Quit));
        // A character without a meaning: the console answers it, nothing is published.
        for (c, shown) in [('z', 'Z'), ('7', '7')] {
            assert_eq!(
                key_input(&press(KeyCode::Char(c))),
                Some(KeyInput::Ignored(shown))
            );
        }
        // The flight recorder's key is the recorder's, published for it to read.
        assert_eq!(
            key_input(&press(KeyCode::Char('r'))),
            Some(KeyInput::Publish(key_codes::SNAPSHOT))
        );
        for code in [KeyCode::Tab, KeyCode::F(1)] {
            assert_eq!(key_input(&press(code)), None, "{code:?}");
        }
        let ctrl_d = KeyEvent::new(KeyCode::Char('d'), KeyModifiers::CONTROL);
        assert_eq!(key_input(&ctrl_d), None);
        let mut release = press(KeyCode::Char('d'));
        release.kind = KeyEventKind::Release;
        assert_eq!(key_input(&release), None);
    }
}
