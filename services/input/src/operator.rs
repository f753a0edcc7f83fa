//! The operator: every input source merged into one command per tick (docs/architecture.md,
//! tick step 2). Sources, in order of authority:
//!
//! 1. a gamepad with its deadman held: its stick, through the joystick assignment;
//! 2. a Foxglove Teleop panel while its Twists keep coming: a body velocity (u, v, r), so the
//!    velocity assignment whatever the one in force;
//!    (a remote station's stick with its deadman ranks with the gamepad's, after it:
//!    [`crate::remote`]);
//! 3. the keyboard's incremental velocity (once a velocity key was used);
//! 4. the scenario's script, until the operator takes over (the first key, the deadman, or a
//!    Teleop Twist; the operator then starts from the script's mode).
//!
//! Mode keys come from the keyboard and from the pad's buttons. Two rules keep contradictions
//! safe: within one tick Halt (H) and Stop (X) win over any other mode key; otherwise the last
//! key pressed wins. Whatever comes in, the axes that leave are finite and within [-1, 1], and
//! every value that had to be repaired is counted.

use hexapod_ipc_types::Driver;
use hexapod_ipc_types::key_codes::assignment_switch_refused;
use hexapod_vehicle::StepHeightRange;
use serde::Deserialize;

use crate::assignment::{Assignment, Scale, Stick, axes};
use crate::gamepad::{PadMap, PadState};
use crate::keyboard::{KeyAction, action};
use crate::timeline::Input;
use crate::vertut::{Pose, Vertut, VertutScale};

/// The operator file (`configs/operator.toml`); every key optional.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct OperatorConfig {
    /// The joystick assignment at start (J or the pad's Select cycles through them).
    pub assignment: Assignment,
    /// Turning-centre assignment: full fore/aft puts the centre this far ahead, m.
    pub centre_range_m: f64,
    /// Vertut controller: full left/right puts the centre this close, m.
    pub centre_min_m: f64,
    /// Vertut controller: full twist sets the heading this far from the heading at entry, rad.
    pub vertut_heading_range_rad: f64,
    /// Vertut controller: within this of the set heading the turn slows in proportion, rad.
    pub vertut_heading_band_rad: f64,
    /// One velocity key press, as a fraction of full stick.
    pub velocity_step: f64,
    /// The gamepad mapping.
    pub gamepad: PadMap,
    /// A Foxglove Teleop panel's Twist holds the stick this long after it came, s (like the
    /// gamepad's deadman: when they stop coming, the stick is centred).
    pub teleop_hold_s: f64,
    /// A remote station's input older than this halts the vehicle (`LINK LOST`), s.
    pub remote_deadline_s: f64,
}

impl Default for OperatorConfig {
    fn default() -> OperatorConfig {
        OperatorConfig {
            assignment: Assignment::Velocity,
            centre_range_m: 1.0,
            centre_min_m: 0.5,
            vertut_heading_range_rad: std::f64::consts::FRAC_PI_2,
            vertut_heading_band_rad: 0.1,
            velocity_step: 0.1,
            gamepad: PadMap::default(),
            teleop_hold_s: 0.25,
            remote_deadline_s: 0.2,
        }
    }
}

/// One tick's command (the fields of the Command message).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OperatorCommand {
    /// Mode key.
    pub mode: u8,
    /// Sub-command key (S, T) or 0.
    pub sub_mode: u8,
    /// Selected leg 1-6 or 0.
    pub leg: u8,
    /// The deadman: 1 when motion is allowed (the script, the keyboard, or the pad's button).
    pub deadman: u8,
    /// Lateral, fore/aft, twist in [-1, 1].
    pub axes: [f64; 3],
    /// The stick as held (lateral, fore/aft, twist in [-1, 1]), before the assignment.
    pub stick: [f64; 3],
    /// The assignment in force (1-3).
    pub assignment: u8,
    /// Who drives this tick.
    pub driver: Driver,
    /// The step height the operator chose, m (the vehicle file's until + or - is pressed).
    pub step_height_m: f64,
    /// Vertut: the heading the twist sets, rad in the odometry frame (0 otherwise).
    pub heading_set_rad: f64,
}

/// The operator's state across ticks.
pub struct Operator {
    config: OperatorConfig,
    scale: Scale,
    vertut_scale: VertutScale,
    assignment: Assignment,
    mode: u8,
    sub_mode: u8,
    leg: u8,
    keyboard: [f64; 3],
    keyboard_used: bool,
    taken_over: bool,
    pad_before: PadState,
    repaired: u64,
    step_heights: StepHeightRange,
    step_height_m: f64,
    /// The Teleop stick in force this tick (a fresh Twist), if any.
    teleop: Option<Stick>,
    /// The remote station's stick and deadman this tick (a fresh sample), if any.
    remote: Option<(Stick, bool)>,
    /// The vehicle's pose for this tick's command (the planner's odometry), once known.
    pose: Option<Pose>,
    /// Vertut's controller, from the first pose since the assignment was entered.
    vertut: Option<Vertut>,
}

impl Operator {
    /// Starts in Halt with the stick centred, at the vehicle's joystick rates and step height.
    pub fn new(
        config: OperatorConfig,
        linear_m_s: f64,
        angular_rad_s: f64,
        step_heights: StepHeightRange,
    ) -> Operator {
        let scale = Scale {
            linear_m_s,
            angular_rad_s,
            centre_range_m: config.centre_range_m,
        };
        let vertut_scale = VertutScale {
            centre_min_m: config.centre_min_m,
            heading_range_rad: config.vertut_heading_range_rad,
            heading_band_rad: config.vertut_heading_band_rad,
        };
        Operator {
            vertut_scale,
            assignment: config.assignment,
            config,
            scale,
            mode: b'H',
            sub_mode: 0,
            leg: 0,
            keyboard: [0.0; 3],
            keyboard_used: false,
            taken_over: false,
            pad_before: PadState::default(),
            repaired: 0,
            step_height_m: step_heights.default_m,
            step_heights,
            teleop: None,
            remote: None,
            pose: None,
            vertut: None,
        }
    }

    /// The vehicle's pose for the next command (the Vertut assignment closes its loop on it).
    pub fn set_pose(&mut self, pose: Option<Pose>) {
        self.pose = pose;
    }

    /// The stick of a Teleop Twist: the body velocity over the full-stick rates (lateral +
    /// right is the Twist's -y), each axis within [-1, 1]; a non-finite value is centred.
    pub fn teleop_stick(
        &self,
        linear_x_m_s: f64,
        linear_y_m_s: f64,
        angular_z_rad_s: f64,
    ) -> Stick {
        let axis = |v: f64, full: f64| {
            let a = v / full;
            if a.is_finite() {
                a.clamp(-1.0, 1.0)
            } else {
                0.0
            }
        };
        [
            axis(-linear_y_m_s, self.scale.linear_m_s),
            axis(linear_x_m_s, self.scale.linear_m_s),
            axis(angular_z_rad_s, self.scale.angular_rad_s),
        ]
    }

    /// The Teleop stick for the next command: a fresh Twist's, or none (they stopped).
    pub fn set_teleop(&mut self, stick: Option<Stick>) {
        self.teleop = stick;
    }

    /// The remote station's stick and deadman for the next command: a fresh sample's, or none.
    pub fn set_remote(&mut self, remote: Option<(Stick, bool)>) {
        self.remote = remote;
    }

    /// How long a remote station's input may be old before it halts the vehicle, s.
    pub fn remote_deadline_s(&self) -> f64 {
        self.config.remote_deadline_s
    }

    /// How long a Teleop Twist holds, s.
    pub fn teleop_hold_s(&self) -> f64 {
        self.config.teleop_hold_s
    }

    /// Values repaired so far (non-finite or out of range, from any source).
    pub fn repaired(&self) -> u64 {
        self.repaired
    }

    /// The command of one tick from the keys pressed since the last one, the pad as it is now
    /// (`None`: no pad), and the script's input for the tick.
    pub fn command(
        &mut self,
        keys: &[char],
        pad: Option<&PadState>,
        script: &Input,
    ) -> OperatorCommand {
        let idle = PadState::default();
        let pad_now = pad.unwrap_or(&idle);
        let mut pressed: Vec<char> = keys.to_vec();
        pressed.extend(self.config.gamepad.pressed_keys(&self.pad_before, pad_now));
        let reading = self.config.gamepad.read(pad_now);
        self.repaired += u64::from(reading.bad_values);
        self.pad_before = pad_now.clone();

        let mut modes = Vec::new();
        let mut next_assignment = false;
        for key in pressed {
            let Some(act) = action(key) else { continue };
            if let KeyAction::StepHeight(steps) = act {
                // Not a take-over: the script may go on driving at the new height.
                self.step_height_m = self
                    .step_heights
                    .stepped(self.step_height_m, i32::from(steps));
                continue;
            }
            self.taken_over = true;
            match act {
                KeyAction::Mode(m) => modes.push(m),
                KeyAction::SubMode(s) => self.sub_mode = s,
                KeyAction::Leg(l) => self.leg = l,
                KeyAction::Step(step) => {
                    self.keyboard_used = true;
                    for (v, s) in self.keyboard.iter_mut().zip(step) {
                        *v = (*v + f64::from(s) * self.config.velocity_step).clamp(-1.0, 1.0);
                    }
                }
                KeyAction::Zero => self.keyboard = [0.0; 3],
                KeyAction::Stop => {
                    self.keyboard = [0.0; 3];
                    modes.push(b'H');
                }
                // Judged below, with this tick's mode and stick.
                KeyAction::NextAssignment => next_assignment = true,
                KeyAction::StepHeight(_) => {}
            }
        }
        if modes.contains(&b'H') {
            self.mode = b'H'; // Halt (or Stop) in the same tick as anything else: Halt
        } else if let Some(&m) = modes.last() {
            self.mode = m;
        }
        if self.teleop.is_some() && !self.taken_over {
            // A Teleop panel has no mode keys: it drives on in the script's mode, sub-command
            // and leg (a gamepad's deadman takes over in the operator's, Halt until a key).
            self.taken_over = true;
            if modes.is_empty() {
                self.mode = script.mode;
            }
            self.sub_mode = script.sub_mode;
            self.leg = script.leg;
        }
        let remote_deadman = self.remote.is_some_and(|(_, held)| held);
        if reading.deadman || remote_deadman {
            self.taken_over = true;
        }

        let no_pad = pad.is_none_or(|p| !p.connected);
        let (mode, stick, deadman, driver) = if !self.taken_over {
            // The script's sub-command and leg hold until the operator takes over; the
            // operator's keys then start from them.
            self.sub_mode = script.sub_mode;
            self.leg = script.leg;
            (script.mode, script.axes, 1, Driver::Script)
        } else if reading.deadman {
            (self.mode, reading.stick, 1, Driver::Gamepad)
        } else if let Some((stick, true)) = self.remote {
            (self.mode, stick, 1, Driver::Remote)
        } else if self.remote.is_some() {
            // A station without its deadman held: centred, as a pad's.
            (self.mode, [0.0; 3], 0, Driver::Remote)
        } else if let Some(stick) = self.teleop {
            (self.mode, stick, 1, Driver::Teleop)
        } else if no_pad {
            // The keys drive: their velocity once one was used (centred before).
            let held = if self.keyboard_used {
                self.keyboard
            } else {
                [0.0; 3]
            };
            (self.mode, held, 1, Driver::Keys)
        } else {
            // A pad without its deadman: centred, whatever else was asked.
            (self.mode, [0.0; 3], 0, Driver::Gamepad)
        };
        let bad = stick
            .iter()
            .filter(|a| !a.is_finite() || a.abs() > 1.0)
            .count();
        self.repaired += bad as u64;
        let held = stick.map(|a| {
            if a.is_finite() {
                a.clamp(-1.0, 1.0)
            } else {
                0.0
            }
        });
        // J switches only in Dual Tripod and with the stick centred (the console says why not).
        if next_assignment && assignment_switch_refused(mode, held).is_none() {
            self.assignment = self.assignment.next();
            self.vertut = None; // entered anew: the heading reference is the pose's
        }
        OperatorCommand {
            mode,
            sub_mode: self.sub_mode,
            leg: self.leg,
            deadman,
            axes: self.axes(driver, held),
            stick: held,
            assignment: self.assignment.number(),
            driver,
            step_height_m: self.step_height_m,
            heading_set_rad: match (self.assignment, &self.vertut) {
                (Assignment::Vertut, Some(v)) => v.set_heading_rad(held[2], &self.vertut_scale),
                _ => 0.0,
            },
        }
    }

    /// The planner's axes for the held stick (finite, within [-1, 1]).
    fn axes(&mut self, driver: Driver, held: Stick) -> [f64; 3] {
        match (driver, self.assignment, self.pose) {
            // A Teleop Twist is a body velocity: the velocity assignment.
            (Driver::Teleop, _, _) => axes(Assignment::Velocity, held, &self.scale),
            (_, Assignment::Vertut, Some(pose)) => self
                .vertut
                .get_or_insert_with(|| Vertut::entered_at(pose))
                .axes(held, pose, &self.vertut_scale),
            (_, assignment, _) => axes(assignment, held, &self.scale),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gamepad::{Axis, Button};

    fn script() -> Input {
        Input {
            mode: b'D',
            axes: [0.0, 1.0, 0.0],
            ..Input::HALT
        }
    }

    fn pad(y: f64, deadman: bool, held: &[Button]) -> PadState {
        let mut h = held.to_vec();
        if deadman {
            h.push(Button::RightTrigger);
        }
        PadState {
            connected: true,
            axes: [(Axis::LeftStickY, y)].into_iter().collect(),
            held: h,
        }
    }

    const STEPS: StepHeightRange = StepHeightRange {
        default_m: 0.05,
        min_m: 0.025,
        max_m: 0.1,
        increment_m: 0.0125,
    };

    fn op() -> Operator {
        Operator::new(OperatorConfig::default(), 0.1, 0.2, STEPS)
    }

    #[test]
    fn plus_and_minus_step_the_height_within_its_range_without_taking_over() {
        let mut o = op();
        assert_eq!(o.command(&[], None, &script()).step_height_m, 0.05);
        let c = o.command(&['+', '='], None, &script());
        assert!((c.step_height_m - 0.075).abs() < 1e-12, "{c:?}");
        // The script still drives: a step-height key is not a take-over.
        assert_eq!((c.mode, c.axes), (b'D', [0.0, 1.0, 0.0]));
        let c = o.command(&['+'; 9], None, &script());
        assert_eq!(c.step_height_m, 0.1, "held at the top");
        let c = o.command(&['-'; 20], None, &script());
        assert_eq!(c.step_height_m, 0.025, "held at the bottom");
        // The pad's D-pad does the same (on the press, not while held).
        let up = PadState {
            connected: true,
            held: vec![Button::DPadUp],
            ..PadState::default()
        };
        let c = o.command(&[], Some(&up), &script());
        assert!((c.step_height_m - 0.0375).abs() < 1e-12, "{c:?}");
        let c = o.command(&[], Some(&up), &script());
        assert!(
            (c.step_height_m - 0.0375).abs() < 1e-12,
            "held is one press"
        );
    }

    #[test]
    fn the_script_drives_until_the_operator_takes_over() {
        let mut o = op();
        let c = o.command(&[], None, &script());
        assert_eq!((c.mode, c.axes, c.deadman), (b'D', [0.0, 1.0, 0.0], 1));
        // A connected pad without its deadman does not take over.
        let c = o.command(&[], Some(&pad(0.5, false, &[])), &script());
        assert_eq!(c.mode, b'D');
        // The deadman does: the pad's stick, in the operator's mode (still Halt).
        let c = o.command(&[], Some(&pad(0.5, true, &[])), &script());
        assert_eq!(c.mode, b'H');
        assert!(c.axes[1] > 0.4 && c.deadman == 1, "{c:?}");
    }

    #[test]
    fn the_command_says_who_drives_and_what_stick_is_held() {
        let mut o = op();
        let c = o.command(&[], None, &script());
        assert_eq!((c.driver, c.stick), (Driver::Script, [0.0, 1.0, 0.0]));
        // The keys take over; H halts and the stick stays held (X would zero it).
        let c = o.command(&['d', keys_up()], None, &script());
        assert_eq!((c.driver, c.stick[1]), (Driver::Keys, 0.1));
        let c = o.command(&['h'], None, &script());
        assert_eq!((c.mode, c.driver, c.stick[1]), (b'H', Driver::Keys, 0.1));
        let c = o.command(&['x'], None, &script());
        assert_eq!(c.stick, [0.0; 3]);
        // J: refused in Halt; in D with the stick centred the assignment's number follows.
        assert_eq!(o.command(&['j'], None, &script()).assignment, 1);
        assert_eq!(o.command(&['d', 'j'], None, &script()).assignment, 2);
        // A pad: its deadman as it is, its stick only while held.
        let c = o.command(&[], Some(&pad(0.5, false, &[])), &script());
        assert_eq!(
            (c.driver, c.deadman, c.stick),
            (Driver::Gamepad, 0, [0.0; 3])
        );
        let c = o.command(&[], Some(&pad(0.5, true, &[])), &script());
        assert_eq!((c.driver, c.deadman), (Driver::Gamepad, 1));
        assert!(c.stick[1] > 0.4, "{c:?}");
    }

    #[test]
    fn a_teleop_twist_drives_in_the_script_s_mode_while_it_is_fresh() {
        let mut o = op();
        // Full forward (the vehicle's full-stick rate) and a little twist, to the left.
        let stick = o.teleop_stick(2.0, 0.5, 0.1);
        assert_eq!(stick[1], 1.0, "clamped to full");
        assert!(stick[0] < 0.0, "+y (left) is a left stick");
        o.set_teleop(Some([0.0, 0.5, 0.0]));
        let c = o.command(&[], None, &script());
        assert_eq!(
            (c.mode, c.driver, c.stick[1], c.axes[1]),
            (b'D', Driver::Teleop, 0.5, 0.5)
        );
        // The Twists stop: the stick is centred in that tick; the mode stays.
        o.set_teleop(None);
        let c = o.command(&[], None, &script());
        assert_eq!((c.mode, c.stick, c.axes), (b'D', [0.0; 3], [0.0; 3]));
        assert_eq!(o.teleop_stick(f64::NAN, 0.0, 0.0), [0.0; 3]);
    }

    #[test]
    fn keyboard_modes_subcommands_legs_and_increments() {
        let mut o = op();
        let c = o.command(&['m', 't', '4'], None, &script());
        assert_eq!((c.mode, c.sub_mode, c.leg), (b'M', b'T', 4));
        let c = o.command(&['d', keys_up(), keys_up(), '<'], None, &script());
        assert_eq!(c.mode, b'D');
        assert!(
            (c.axes[1] - 0.2).abs() < 1e-12 && (c.axes[2] - 0.1).abs() < 1e-12,
            "{c:?}"
        );
        // Increments saturate at full stick.
        let many: Vec<char> = std::iter::repeat_n(keys_up(), 40).collect();
        assert_eq!(o.command(&many, None, &script()).axes[1], 1.0);
        let c = o.command(&[' '], None, &script());
        assert_eq!(c.axes, [0.0; 3]);
        let c = o.command(&[keys_up(), 'x'], None, &script());
        assert_eq!((c.mode, c.axes), (b'H', [0.0; 3]), "X: halt and zero");
    }

    fn keys_up() -> char {
        crate::keyboard::keys::UP
    }

    #[test]
    fn contradictory_keys_in_one_tick_resolve_to_halt() {
        let mut o = op();
        assert_eq!(o.command(&['d', 'h', 'n'], None, &script()).mode, b'H');
        assert_eq!(
            o.command(&['d', 'n'], None, &script()).mode,
            b'N',
            "else the last"
        );
        // A pad button and a key in the same tick: halt still wins.
        let c = o.command(&['d'], Some(&pad(0.0, false, &[Button::East])), &script());
        assert_eq!(c.mode, b'H');
    }

    #[test]
    fn a_pad_unplugged_at_full_stick_is_a_centred_stick_in_that_very_tick() {
        let mut o = op();
        let c = o.command(&['d'], Some(&pad(1.0, true, &[])), &script());
        assert_eq!(c.axes[1], 1.0);
        let mut gone = pad(1.0, true, &[]);
        gone.connected = false; // the driver's last values are still full stick
        let c = o.command(&[], Some(&gone), &script());
        assert_eq!(c.axes, [0.0; 3]);
        // Releasing the deadman does the same.
        let c = o.command(&[], Some(&pad(1.0, false, &[])), &script());
        assert_eq!((c.axes, c.deadman), ([0.0; 3], 0));
    }

    #[test]
    fn the_assignment_switches_at_run_time_in_dual_tripod_with_the_stick_centred() {
        let mut o = op();
        // In Halt J does nothing (the key table says D).
        let c = o.command(&['j'], Some(&pad(0.0, true, &[])), &script());
        assert_eq!((c.mode, c.assignment), (b'H', 1));
        let c = o.command(&['d'], Some(&pad(0.5, true, &[])), &script());
        assert_eq!(c.assignment, 1);
        // Under a held stick J does nothing: the same deflection would at once mean another
        // motion.
        let c = o.command(&['j'], Some(&pad(0.5, true, &[])), &script());
        assert_eq!(c.assignment, 1);
        let c = o.command(&['j'], Some(&pad(0.0, true, &[])), &script());
        assert_eq!(c.assignment, 2);
        // Turning centre, no twist: the centre is placed, but nothing turns.
        let c = o.command(&[], Some(&pad(0.5, true, &[])), &script());
        assert_eq!((c.assignment, c.axes), (2, [0.0; 3]));
        let c = o.command(&[], Some(&pad(0.0, true, &[Button::Select])), &script());
        assert_eq!(c.assignment, 3);
        let c = o.command(&[], Some(&pad(0.5, true, &[])), &script());
        assert!(c.axes[1] > 0.4, "Vertut: fore/aft is the speed");
        // With a pose, the heading the twist sets is in the command, for the console to draw:
        // centred, the heading at entry.
        o.set_pose(Some(Pose {
            yaw_rad: 0.3,
            ..Pose::default()
        }));
        let c = o.command(&[], Some(&pad(0.0, true, &[])), &script());
        assert_eq!((c.assignment, c.heading_set_rad), (3, 0.3));
    }

    #[test]
    fn nonsense_is_repaired_and_counted_and_never_leaves() {
        let mut o = op();
        let mut p = pad(f64::NAN, true, &[]);
        p.axes.insert(Axis::LeftStickX, f64::INFINITY);
        p.axes.insert(Axis::RightStickX, -1e300);
        let c = o.command(&['d'], Some(&p), &script());
        assert!(
            c.axes.iter().all(|a| a.is_finite() && a.abs() <= 1.0),
            "{c:?}"
        );
        assert_eq!(o.repaired(), 3);
        let bad_script = Input {
            mode: b'D',
            axes: [f64::NAN, 9.0, 0.0],
            ..Input::HALT
        };
        let c = Operator::new(OperatorConfig::default(), 0.1, 0.2, STEPS).command(
            &[],
            None,
            &bad_script,
        );
        assert!(
            c.axes.iter().all(|a| a.is_finite() && a.abs() <= 1.0),
            "{c:?}"
        );
    }
}

#[cfg(test)]
mod file_tests {
    use super::*;

    #[test]
    fn the_bundled_operator_file_is_the_defaults_and_bad_ones_are_named() {
        let text = std::fs::read_to_string(
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/operator.toml"),
        )
        .unwrap();
        assert_eq!(
            toml::from_str::<OperatorConfig>(&text).unwrap(),
            OperatorConfig::default()
        );
        let err = toml::from_str::<OperatorConfig>("assignment = \"joystick\"\n").unwrap_err();
        assert!(err.to_string().contains("joystick"), "{err}");
        let err = toml::from_str::<OperatorConfig>("[gamepad]\nspeed = 2\n").unwrap_err();
        assert!(err.to_string().contains("speed"), "{err}");
    }
}
