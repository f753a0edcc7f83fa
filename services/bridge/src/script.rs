//! A scripted operator for a station: what a person at the laptop would do, at set times after
//! the robot first answers (so the script does not depend on how long the network took to
//! connect). Used by the two-computer test and for demonstrations.
//!
//! ```toml
//! end_s = 12.0                 # the station ends this long after the robot first answered
//! [[at]]
//! t_s = 1.0
//! keys = "d"                   # pressed at that moment (each once)
//! stick = [0.0, 1.0, 0.0]      # held from then on: lateral, fore/aft, twist in [-1, 1]
//! deadman = true               # held from then on
//! ```

use std::path::Path;

use anyhow::Context as _;

/// One moment of the script.
#[derive(Clone, Debug, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Moment {
    /// Seconds after the robot first answered.
    pub t_s: f64,
    /// Keys pressed then.
    #[serde(default)]
    pub keys: String,
    /// The stick held from then on (default: as before).
    #[serde(default)]
    pub stick: Option<[f64; 3]>,
    /// The deadman held from then on (default: as before).
    #[serde(default)]
    pub deadman: Option<bool>,
}

/// The script.
#[derive(Clone, Debug, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Script {
    /// The station ends this long after the robot first answered, s.
    pub end_s: f64,
    /// The moments, in time order.
    #[serde(default)]
    pub at: Vec<Moment>,
}

/// What the scripted operator does at one time.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Held {
    /// The stick.
    pub stick: [f64; 3],
    /// The deadman.
    pub deadman: bool,
}

impl Script {
    /// The script in `path`, checked: moments in order, within the end, the stick in range.
    pub fn load(path: &Path) -> anyhow::Result<Script> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("reading the script {}", path.display()))?;
        let s: Script =
            toml::from_str(&text).with_context(|| format!("script {}", path.display()))?;
        let ordered = s.at.windows(2).all(|w| w[0].t_s <= w[1].t_s);
        let finite = s.end_s.is_finite() && s.end_s > 0.0;
        let sticks =
            s.at.iter()
                .filter_map(|m| m.stick)
                .flatten()
                .all(|a| a.abs() <= 1.0);
        anyhow::ensure!(
            ordered && finite && sticks,
            "script {}: moments in time order, end_s > 0, each stick axis in [-1, 1]",
            path.display()
        );
        Ok(s)
    }

    /// The keys pressed in `(from_s, to_s]` and what is held at `to_s`.
    pub fn between(&self, from_s: f64, to_s: f64) -> (Vec<char>, Held) {
        let mut held = Held::default();
        let mut keys = Vec::new();
        for m in self.at.iter().take_while(|m| m.t_s <= to_s) {
            if m.t_s > from_s {
                keys.extend(m.keys.chars());
            }
            if let Some(s) = m.stick {
                held.stick = s;
            }
            if let Some(d) = m.deadman {
                held.deadman = d;
            }
        }
        (keys, held)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_come_once_and_the_stick_holds() {
        let s: Script = toml::from_str(
            "end_s = 5\n[[at]]\nt_s = 1\nkeys = \"d\"\nstick = [0, 1, 0]\ndeadman = true\n\
             [[at]]\nt_s = 3\ndeadman = false\n",
        )
        .unwrap();
        assert_eq!(s.between(0.0, 0.5), (vec![], Held::default()));
        let (k, h) = s.between(0.5, 1.0);
        assert_eq!((k, h.deadman, h.stick), (vec!['d'], true, [0.0, 1.0, 0.0]));
        assert!(s.between(1.0, 2.0).0.is_empty(), "a key comes once");
        assert_eq!(s.between(2.0, 3.5).1.stick, [0.0, 1.0, 0.0]);
        assert!(!s.between(2.0, 3.5).1.deadman);
    }
}
