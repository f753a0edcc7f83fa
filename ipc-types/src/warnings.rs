//! The warnings a Plan carries to the operator (seed L1447-1461, AX 11.4), as a bit set so the
//! plan stays fixed-size. The planner sets them; the console and the rendered frames show them
//! with the seed's texts ([`Warnings::texts`]).

/// A set of warnings (`Plan::warnings`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct Warnings(pub u32);

impl Warnings {
    /// Tripod Initialize was asked for before Normalize Body ("Body must first be normalized").
    pub const NOT_NORMALIZED: u32 = 1 << 0;
    /// A SpecialSection (forced tripod interchange with the body stopped) is running.
    pub const SPECIAL_SECTION: u32 = 1 << 1;
    /// Body Stabilization stopped early: a support foot would have left its reach cylinder.
    pub const BODY_LIMIT: u32 = 1 << 2;
    /// A motion was refused: it would have taken the static margin of the predicted support
    /// polygon below the threshold, or lowered it further (CheckBodyStability, seed L3654-3757).
    pub const UNSTABLE: u32 = 1 << 3;
    /// The selected foot is critical and may not be lifted (seed L3153-3169, AX 7.5).
    pub const CRITICAL: u32 = 1 << 4;
    /// The controlled foot is held at a kinematic limit (its height, depth or reach circle) and
    /// the body cannot accommodate (KinematicLimits, seed L3931-4110).
    pub const KINEMATIC_LIMIT: u32 = 1 << 5;
    /// The vehicle has tipped over (its attitude sensor, or the vehicle's own status word): the
    /// planner halts, the servo stage stops the drives, for the rest of the run.
    pub const TIPPED: u32 = 1 << 6;
    /// First bit of the per-leg "descending foot found no ground by the lower z limit" bits.
    const NO_GROUND_LEG0: u32 = 8;
    /// First bit of the per-leg "support leg at the end of its reach" bits ("AT-LIMIT n",
    /// BodyLimit L3401-3540 and Manual Tripod's BodyMotion L5491-5622).
    const AT_LIMIT_LEG0: u32 = 16;
    /// First bit of the per-leg "support foot lost its ground and is being searched for" bits
    /// ("LOST FOOT n", Dual Tripod).
    const LOST_FOOT_LEG0: u32 = 24;

    /// The flags with their operator texts, in display order.
    const TEXTS: [(u32, &'static str); 7] = [
        (Self::TIPPED, "TIPPED"),
        (Self::NOT_NORMALIZED, "BODY MUST FIRST BE NORMALIZED"),
        (Self::SPECIAL_SECTION, "SPECIAL SECTION"),
        (Self::BODY_LIMIT, "BODY LIMIT"),
        (Self::UNSTABLE, "UNSTABLE"),
        (Self::CRITICAL, "CRITICAL"),
        (Self::KINEMATIC_LIMIT, "KINEMATIC LIMIT"),
    ];

    /// Every word a warning can show, per-leg ones without their leg number ("AT-LIMIT" for
    /// "AT-LIMIT 2"): what the operator's glossary must explain.
    pub fn every_word() -> Vec<&'static str> {
        let mut out: Vec<&'static str> = Self::TEXTS.iter().map(|(_, t)| *t).collect();
        out.extend(["NO GROUND", "AT-LIMIT", "LOST FOOT"]);
        out
    }

    /// Sets a flag.
    pub fn set(&mut self, flag: u32) {
        self.0 |= flag;
    }

    /// Whether a flag is set.
    pub fn has(&self, flag: u32) -> bool {
        self.0 & flag != 0
    }

    /// The "no ground" bit of a leg (index 0-5).
    pub fn no_ground(leg_index: usize) -> u32 {
        1 << (Self::NO_GROUND_LEG0 + leg_index as u32)
    }

    /// The "AT-LIMIT" bit of a leg (index 0-5).
    pub fn at_limit(leg_index: usize) -> u32 {
        1 << (Self::AT_LIMIT_LEG0 + leg_index as u32)
    }

    /// The "LOST FOOT" bit of a leg (index 0-5).
    pub fn lost_foot(leg_index: usize) -> u32 {
        1 << (Self::LOST_FOOT_LEG0 + leg_index as u32)
    }

    /// The operator's texts of every warning set, in display order (legs numbered 1-6).
    pub fn texts(&self) -> Vec<String> {
        let mut out: Vec<String> = Self::TEXTS
            .iter()
            .filter(|(flag, _)| self.has(*flag))
            .map(|(_, text)| (*text).to_owned())
            .collect();
        out.extend(
            (0..6)
                .filter(|&i| self.has(Self::no_ground(i)))
                .map(|i| format!("NO GROUND {}", i + 1)),
        );
        out.extend(
            (0..6)
                .filter(|&i| self.has(Self::at_limit(i)))
                .map(|i| format!("AT-LIMIT {}", i + 1)),
        );
        out.extend(
            (0..6)
                .filter(|&i| self.has(Self::lost_foot(i)))
                .map(|i| format!("LOST FOOT {}", i + 1)),
        );
        out
    }
}

use crate::wire::RefusalCode;

impl RefusalCode {
    /// The refusal of a `Plan::refusal` code (an unknown code: [`RefusalCode::None`]).
    pub fn from_code(code: u8) -> RefusalCode {
        RefusalCode::try_from(code).unwrap_or(RefusalCode::None)
    }

    /// The operator's sentence for foot `leg` (1-6), with the margin it would leave and the
    /// vehicle's threshold for a CRITICAL one: "CRITICAL: foot 2, lifting it leaves 61 mm <
    /// 76 mm". None for [`RefusalCode::None`].
    pub fn text(self, leg: u8, margin_m: f64, threshold_m: f64) -> Option<String> {
        let mm = |m: f64| format!("{:.0} mm", m * 1e3);
        Some(match self {
            RefusalCode::None => return None,
            RefusalCode::Critical => format!(
                "CRITICAL: foot {leg}, lifting it leaves {} < {}",
                mm(margin_m),
                mm(threshold_m)
            ),
            RefusalCode::CriticalNoArea => {
                format!("CRITICAL: foot {leg}, lifting it leaves no support area")
            }
            RefusalCode::AtTop => format!("KINEMATIC LIMIT: foot {leg} at its top, cannot rise"),
            RefusalCode::AtBottom => {
                format!("KINEMATIC LIMIT: foot {leg} at its lowest, cannot descend")
            }
            RefusalCode::AtReach => {
                format!("KINEMATIC LIMIT: foot {leg} on its reach circle, cannot go further out")
            }
            RefusalCode::Retared => {
                format!("KINEMATIC LIMIT: foot {leg} at its top and still loaded, force re-tared")
            }
        })
    }

    /// The warning flag the refusal explains.
    pub fn flag(self) -> u32 {
        match self {
            RefusalCode::None => 0,
            RefusalCode::Critical | RefusalCode::CriticalNoArea => Warnings::CRITICAL,
            _ => Warnings::KINEMATIC_LIMIT,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_flag_has_its_own_bit_and_text() {
        let mut w = Warnings::default();
        assert!(w.texts().is_empty());
        w.set(Warnings::BODY_LIMIT);
        w.set(Warnings::no_ground(4));
        w.set(Warnings::at_limit(1));
        w.set(Warnings::UNSTABLE);
        w.set(Warnings::lost_foot(5));
        assert_eq!(
            w.texts(),
            [
                "BODY LIMIT",
                "UNSTABLE",
                "NO GROUND 5",
                "AT-LIMIT 2",
                "LOST FOOT 6"
            ]
        );
        let all = [
            Warnings::NOT_NORMALIZED,
            Warnings::SPECIAL_SECTION,
            Warnings::BODY_LIMIT,
            Warnings::UNSTABLE,
            Warnings::CRITICAL,
            Warnings::KINEMATIC_LIMIT,
        ]
        .into_iter()
        .chain((0..6).map(Warnings::no_ground))
        .chain((0..6).map(Warnings::at_limit))
        .chain((0..6).map(Warnings::lost_foot));
        assert_eq!(all.fold(0, |acc, b| acc | b).count_ones(), 24);
    }

    #[test]
    fn a_refusal_names_the_foot_and_the_reason() {
        assert_eq!(
            RefusalCode::Critical.text(2, 0.0612, 0.0762).as_deref(),
            Some("CRITICAL: foot 2, lifting it leaves 61 mm < 76 mm")
        );
        for code in 0..=7u8 {
            let r = RefusalCode::from_code(code);
            assert_eq!(r as u8, if code <= 6 { code } else { 0 });
            let text = r.text(4, 0.01, 0.0762);
            assert_eq!(text.is_some(), r != RefusalCode::None);
            if let Some(t) = text {
                assert!(t.contains("foot 4"), "{t}");
                let word = Warnings(r.flag()).texts().remove(0);
                assert!(t.starts_with(&word), "{t} under {word}");
            }
        }
    }
}
