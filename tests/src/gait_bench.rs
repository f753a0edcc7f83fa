//! `hexapod gait-bench`: how well the walking follows the stick. Each scenario of a suite drives
//! the closed loop (normalize, tripod-initialize, then Dual Tripod under a stick program) on
//! flat ground, a seeded rock field or an incline, and is judged from the simulator's truth:
//! travel, yaw and path against the stick's, SpecialSections, standing still while asked to
//! move, tips, slipped feet, support feet that lost contact, the smallest margins and joint-limit
//! ticks. Deterministic: the same suite gives the same numbers.
//!
//! "Commanded" is always the operator's stick, before any limiting, integrated in the world
//! frame as if the body followed it exactly.

use std::path::{Path, PathBuf};

use hexapod_planner::foot::FootPhase;
use hexapod_planner::modes::lost_foot::LOST_AFTER_TICKS;
use hexapod_planner::{Command, Mode, Planner};
use hexapod_sim::Scenario;
use hexapod_vehicle::data_link::STATUS_JOINT_AT_LIMIT;
use hexapod_vehicle::{FootholdRule, GaitProfile, LEG_COUNT, SpecialSectionRule, Vehicle};
use serde::{Deserialize, Serialize};

use crate::ClosedLoop;

/// The true path is measured between samples this many ticks apart (the body's sway within a
/// step is not travel).
const SAMPLE_TICKS: u64 = 10;

/// The default suite's file, in `configs/`.
pub const DEFAULT_SUITE: &str = "gait-suite.toml";

/// The suite of the seed's design comparisons (`hexapod gait-bench --designs`), in `configs/`.
pub const DESIGNS_SUITE: &str = "gait-designs.toml";

/// The seed's two design alternatives, as the vehicle file's `[gait]` switches them.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Design {
    /// SpecialSection's return: the revised subroutine or the original (L1303-1306).
    pub special_section: SpecialSectionRule,
    /// The foothold: on the arc, or at the reach area's centre (L961).
    pub foothold: FootholdRule,
}

impl Design {
    /// The comparisons the seed makes in words: ours (revised, arc), the original SpecialSection,
    /// and the centre foothold.
    pub const SEED_COMPARISON: [Design; 3] = [
        Design {
            special_section: SpecialSectionRule::Revised,
            foothold: FootholdRule::Arc,
        },
        Design {
            special_section: SpecialSectionRule::Original,
            foothold: FootholdRule::Arc,
        },
        Design {
            special_section: SpecialSectionRule::Revised,
            foothold: FootholdRule::ReachCentre,
        },
    ];

    /// Its name in the report: `special_section/foothold` as the vehicle file spells them.
    pub fn name(self) -> &'static str {
        match (self.special_section, self.foothold) {
            (SpecialSectionRule::Revised, FootholdRule::Arc) => "revised/arc",
            (SpecialSectionRule::Original, FootholdRule::Arc) => "original/arc",
            (SpecialSectionRule::Revised, FootholdRule::ReachCentre) => "revised/centre",
            (SpecialSectionRule::Original, FootholdRule::ReachCentre) => "original/centre",
        }
    }
}

/// A suite of driving scenarios.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Suite {
    /// Tick period, s.
    #[serde(default = "default_dt")]
    pub dt_s: f64,
    /// The scenarios.
    pub scenario: Vec<Drive>,
}

fn default_dt() -> f64 {
    0.01
}

/// One driving scenario.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Drive {
    /// Its name in the report.
    pub name: String,
    /// The vehicle file, relative to the suite's folder.
    pub vehicle: PathBuf,
    /// The ground.
    #[serde(default)]
    pub ground: Ground,
    /// The stick.
    pub stick: Stick,
    /// How long the stick drives, s (after the vehicle is normalized and initialized).
    pub duration_s: f64,
}

/// The ground of a scenario.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum Ground {
    /// Flat.
    #[default]
    Flat,
    /// A field of seeded rocks around the start.
    Rocks {
        /// The field's seed.
        seed: u64,
        /// Rock heights, m: [lowest, highest].
        height_m: [f64; 2],
        /// Rock footprint radii, m: [smallest, largest].
        radius_m: [f64; 2],
        /// Rocks per square metre.
        per_m2: f64,
        /// The field covers the square of this half-width about the start, m.
        half_width_m: f64,
    },
    /// A plane.
    Incline {
        /// Its slope, deg.
        slope_deg: f64,
        /// Its uphill direction against the vehicle's heading, deg (0: straight ahead).
        uphill_deg: f64,
    },
    /// A flight of steps across the path ahead (+X): up from the ground, or (`down`) from a
    /// landing the vehicle starts on, down to the ground.
    Steps {
        /// Each step's rise, m.
        rise_m: f64,
        /// Each step's tread (its depth along the path), m.
        run_m: f64,
        /// Steps in the flight.
        count: u32,
        /// Where the first riser is, m ahead of the start.
        at_m: f64,
        /// Down the flight instead of up.
        #[serde(default)]
        down: bool,
    },
    /// A ditch across the path ahead (+X).
    Ditch {
        /// Its width along the path, m.
        width_m: f64,
        /// Its depth, m.
        depth_m: f64,
        /// Where its near edge is, m ahead of the start.
        at_m: f64,
    },
}

/// How far the steps and ditches reach across the path (and a down flight's landing behind
/// the start), m: past any vehicle's feet.
const ACROSS_M: f64 = 50.0;

/// What the stick does.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum Stick {
    /// One deflection (lateral, fore/aft, twist; each -1..1) all the time.
    Constant {
        /// The axes.
        axes: [f64; 3],
    },
    /// `axes`, then their opposite, switching every `every_s` (reversals).
    Reversals {
        /// The first deflection.
        axes: [f64; 3],
        /// Seconds between reversals.
        every_s: f64,
    },
    /// A new seeded deflection every `every_s`.
    Random {
        /// The seed.
        seed: u64,
        /// Seconds between deflections.
        every_s: f64,
    },
}

/// A deterministic generator (SplitMix64): the suite's randomness, the same on every machine.
#[derive(Clone, Debug)]
pub struct SplitMix(u64);

impl SplitMix {
    /// A generator from `seed`.
    pub fn new(seed: u64) -> SplitMix {
        SplitMix(seed)
    }

    /// The next value in [0, 1).
    pub fn unit(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }

    /// The next value in [lo, hi).
    pub fn range(&mut self, [lo, hi]: [f64; 2]) -> f64 {
        lo + (hi - lo) * self.unit()
    }
}

/// What one scenario measured.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct DriveReport {
    /// The scenario.
    pub name: String,
    /// The gait profile.
    pub profile: String,
    /// The seed's design alternatives ([`Design::name`]).
    pub design: String,
    /// Seconds driven.
    pub duration_s: f64,
    /// The stick's displacement, m.
    pub commanded_travel_m: f64,
    /// The body's displacement, m.
    pub true_travel_m: f64,
    /// True travel along the commanded displacement over the commanded (None: no travel asked).
    pub travel_ratio: Option<f64>,
    /// The stick's heading change, rad.
    pub commanded_yaw_rad: f64,
    /// The body's heading change, rad.
    pub true_yaw_rad: f64,
    /// True over commanded yaw (None: no turn asked).
    pub yaw_ratio: Option<f64>,
    /// The stick's path length, m (a turn counts by its front feet's arc: yaw times the front
    /// foot radius).
    pub commanded_path_m: f64,
    /// The body's path length, m (the same measure).
    pub true_path_m: f64,
    /// True over commanded path.
    pub path_ratio: Option<f64>,
    /// SpecialSections in all.
    pub special_sections: u64,
    /// SpecialSections after the first support cycle (the first tripod change).
    pub special_sections_after_first_cycle: u64,
    /// SpecialSections per minute.
    pub special_sections_per_min: f64,
    /// SpecialSections that followed another with no normal interchange between: the seed's
    /// complaint of the original subroutine, "for several consecutive cycles" (L1305).
    pub special_sections_in_a_row: u64,
    /// The mean length of a SpecialSection, s (None: there was none).
    pub mean_special_section_s: Option<f64>,
    /// Support cycles (two tripod interchanges, a SpecialSection's included) per metre of true
    /// path (None: no path).
    pub cycles_per_m: Option<f64>,
    /// The fraction of the time the stick asked for motion while the body stood still.
    pub still_fraction: f64,
    /// The vehicle tipped over.
    pub tipped: bool,
    /// Foot slips (feet, ticks).
    pub slipped_feet: u64,
    /// Times a support foot (planned) was without ground contact (truth) for longer than the
    /// planner takes to see a lost foot: a loss left unhandled.
    pub lost_contacts: u64,
    /// Support feet the planner found lost and searched for (LOST FOOT).
    pub lost_feet: u64,
    /// The smallest static margin of the plans, m.
    pub min_static_margin_m: f64,
    /// The smallest ESM of the plans, m.
    pub min_esm_m: f64,
    /// Ticks with a joint against its limit.
    pub joint_limit_ticks: u64,
    /// Ticks the servo had to slow a leg's joint rates to their limits (the plan asked a foot
    /// to move faster than its joints can).
    pub rate_limited_ticks: u64,
    /// The vehicle could not stand up for the drive (it tipped in Normalize Body or Tripod
    /// Initialize): nothing was driven.
    pub setup_failed: Option<String>,
    /// The true path in the world (x, y), every [`SAMPLE_TICKS`] ticks.
    #[serde(skip)]
    pub true_xy: Vec<(f64, f64)>,
    /// The commanded path, likewise.
    #[serde(skip)]
    pub commanded_xy: Vec<(f64, f64)>,
}

/// A suite's report.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct BenchReport {
    /// Each scenario, per profile.
    pub scenarios: Vec<DriveReport>,
}

/// Why a suite cannot run.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    /// The suite file.
    #[error("{path}: {message}")]
    Suite {
        /// The file.
        path: String,
        /// What is wrong.
        message: String,
    },
    /// A scenario's vehicle or terrain.
    #[error("gait-bench scenario {name}: {message}")]
    Scenario {
        /// The scenario.
        name: String,
        /// What is wrong.
        message: String,
    },
}

impl Suite {
    /// Reads a suite file.
    pub fn load(path: &Path) -> Result<(Suite, PathBuf), BenchError> {
        let err = |message: String| BenchError::Suite {
            path: path.display().to_string(),
            message,
        };
        let text = std::fs::read_to_string(path).map_err(|e| err(e.to_string()))?;
        let suite: Suite = toml::from_str(&text).map_err(|e| err(e.to_string()))?;
        if !(suite.dt_s.is_finite() && suite.dt_s > 0.0 && suite.dt_s <= 0.1) {
            return Err(err(format!("dt_s must be in (0, 0.1], not {}", suite.dt_s)));
        }
        for d in &suite.scenario {
            if !(d.duration_s.is_finite() && d.duration_s > 0.0) {
                return Err(err(format!(
                    "{}: duration_s must be positive, not {}",
                    d.name, d.duration_s
                )));
            }
            if let Stick::Random { every_s, .. } | Stick::Reversals { every_s, .. } = d.stick
                && !(every_s.is_finite() && every_s > 0.0)
            {
                return Err(err(format!("{}: every_s must be positive", d.name)));
            }
        }
        Ok((suite, path.parent().unwrap_or(Path::new(".")).to_path_buf()))
    }
}

impl Drive {
    /// The drive's scenario: its vehicle (relative to `base`) on its ground.
    pub fn scenario(&self, base: &Path) -> Result<Scenario, BenchError> {
        Scenario::from_toml_str(&self.scenario_text(base), &self.name, Path::new(".")).map_err(
            |e| BenchError::Scenario {
                name: self.name.clone(),
                message: e.to_string(),
            },
        )
    }

    /// The scenario file text of this drive (vehicle, terrain).
    fn scenario_text(&self, base: &Path) -> String {
        let vehicle = base.join(&self.vehicle);
        let mut text = format!("vehicle = {:?}\n", vehicle.display().to_string());
        match &self.ground {
            Ground::Flat => {}
            Ground::Incline {
                slope_deg,
                uphill_deg,
            } => {
                text.push_str(&format!(
                    "[terrain.base]\nkind = \"incline\"\nslope_rad = {}\nuphill_heading_rad = {}\n",
                    slope_deg.to_radians(),
                    uphill_deg.to_radians()
                ));
            }
            Ground::Steps {
                rise_m,
                run_m,
                count,
                at_m,
                down,
            } => {
                // Platforms combine by their highest: step k covers from its riser onward (up),
                // or from behind the start to its riser (down).
                for k in 0..*count {
                    let riser = at_m + f64::from(k) * run_m;
                    let (x, height) = if *down {
                        ([-ACROSS_M, riser], f64::from(count - k) * rise_m)
                    } else {
                        ([riser, ACROSS_M], f64::from(k + 1) * rise_m)
                    };
                    text.push_str(&format!(
                        "[[terrain.platforms]]\nx_m = [{}, {}]\ny_m = [{}, {}]\nheight_m = {height}\n",
                        x[0], x[1], -ACROSS_M, ACROSS_M
                    ));
                }
            }
            Ground::Ditch {
                width_m,
                depth_m,
                at_m,
            } => {
                text.push_str(&format!(
                    "[[terrain.ditches]]\nx_m = [{at_m}, {}]\ny_m = [{}, {}]\ndepth_m = {depth_m}\n",
                    at_m + width_m,
                    -ACROSS_M,
                    ACROSS_M
                ));
            }
            Ground::Rocks {
                seed,
                height_m,
                radius_m,
                per_m2,
                half_width_m,
            } => {
                let mut rng = SplitMix::new(*seed);
                let area = (2.0 * half_width_m).powi(2);
                let n = (area * per_m2).round() as usize;
                for _ in 0..n {
                    let x = rng.range([-half_width_m, *half_width_m]);
                    let y = rng.range([-half_width_m, *half_width_m]);
                    text.push_str(&format!(
                        "[[terrain.rocks]]\nat_m = [{x}, {y}]\nradius_m = {}\nheight_m = {}\n",
                        rng.range(*radius_m),
                        rng.range(*height_m)
                    ));
                }
            }
        }
        text
    }
}

/// The stick of tick `t` of a drive.
pub struct StickProgram {
    stick: Stick,
    rng: SplitMix,
    every_ticks: u64,
    axes: [f64; 3],
}

impl StickProgram {
    /// The program of `stick` at a tick of `dt_s`.
    pub fn new(stick: &Stick, dt_s: f64) -> StickProgram {
        let (rng, every_ticks) = match *stick {
            Stick::Constant { .. } => (SplitMix::new(0), u64::MAX),
            Stick::Random { seed, every_s } => (
                SplitMix::new(seed),
                ((every_s / dt_s).round() as u64).max(1),
            ),
            Stick::Reversals { every_s, .. } => {
                (SplitMix::new(0), ((every_s / dt_s).round() as u64).max(1))
            }
        };
        StickProgram {
            stick: stick.clone(),
            rng,
            every_ticks,
            axes: [0.0; 3],
        }
    }

    /// The stick's axes at tick `t` (ticks asked in order).
    pub fn axes(&mut self, t: u64) -> [f64; 3] {
        match self.stick {
            Stick::Constant { axes } => axes,
            Stick::Reversals { axes, .. } => {
                if (t / self.every_ticks).is_multiple_of(2) {
                    axes
                } else {
                    axes.map(|a| -a)
                }
            }
            Stick::Random { .. } => {
                if t.is_multiple_of(self.every_ticks) {
                    self.axes = core::array::from_fn(|_| self.rng.range([-1.0, 1.0]));
                }
                self.axes
            }
        }
    }
}

/// Runs a sequence mode (N, I) until it ends in Halt.
pub fn sequence(cl: &mut ClosedLoop, mode: Mode, max_ticks: u64) -> Result<(), String> {
    for t in 0..max_ticks {
        let tick = cl.step(&Command::new(mode, [0.0; 3]));
        if tick.truth.tipped_over {
            return Err(format!("tipped during {mode:?}"));
        }
        if t > 0 && tick.plan.mode == Mode::Halt {
            return Ok(());
        }
    }
    Err(format!("{mode:?} did not finish"))
}

/// The drive of one scenario written as a suite's `lines` (its ground and stick), on the vehicle
/// file `vehicle` for `seconds`, in the default profile with today's designs: a test's drive on a
/// vehicle file of its own.
pub fn run_drive_on(
    vehicle: &Path,
    lines: &str,
    seconds: f64,
    dt_s: f64,
) -> Result<DriveReport, BenchError> {
    let name = vehicle.file_name().unwrap_or_default().to_string_lossy();
    let text = format!("name = \"drive\"\nvehicle = {name:?}\n{lines}\nduration_s = {seconds}\n");
    let drive: Drive = toml::from_str(&text).map_err(|e| BenchError::Scenario {
        name: "drive".into(),
        message: e.to_string(),
    })?;
    let base = vehicle.parent().unwrap_or(Path::new("."));
    run_drive(&drive, base, dt_s, GaitProfile::Governed, Design::default())
}

/// Runs one drive with `profile` and the seed's alternatives of `design`.
pub fn run_drive(
    drive: &Drive,
    base: &Path,
    dt_s: f64,
    profile: GaitProfile,
    design: Design,
) -> Result<DriveReport, BenchError> {
    let err = |message: String| BenchError::Scenario {
        name: drive.name.clone(),
        message,
    };
    let scenario = drive.scenario(base)?;
    let mut config = scenario.simulator.vehicle().config().clone();
    config.gait.profile = profile;
    config.gait.special_section = design.special_section;
    config.gait.foothold = design.foothold;
    let vehicle = Vehicle::from_config(config).map_err(|e| err(e.to_string()))?;
    let front_radius_m = vehicle
        .reach(hexapod_vehicle::LegId::ALL[0])
        .centre_xy_m
        .coords
        .norm();
    let joystick = vehicle.config().joystick.clone();
    let mut cl = ClosedLoop::with_planner(scenario, Planner::new(vehicle), dt_s);
    let mut r = DriveReport {
        name: drive.name.clone(),
        profile: profile.name().to_owned(),
        design: design.name().to_owned(),
        duration_s: drive.duration_s,
        min_static_margin_m: f64::INFINITY,
        min_esm_m: f64::INFINITY,
        ..DriveReport::default()
    };
    // A vehicle that tips while it stands up (a slope steeper than it can stand on) is a
    // result, not an error of the suite: the row says so.
    let stood = sequence(&mut cl, Mode::Normalize, 60_000)
        .and_then(|()| sequence(&mut cl, Mode::TripodInitialize, 10_000));
    match stood {
        Ok(()) => {}
        Err(why) if why.starts_with("tipped") => {
            r.tipped = true;
            r.setup_failed = Some(why);
            return Ok(r);
        }
        Err(why) => return Err(err(why)),
    }

    let start = cl.simulator().truth(cl.sim_state()).pose;
    let mut program = StickProgram::new(&drive.stick, dt_s);
    let (mut cx, mut cy, mut cyaw) = (start.position_world_m.x, start.position_world_m.y, 0.0);
    let mut last = start;
    let (mut asked, mut still) = (0u64, 0u64);
    let mut unloaded = [0u32; LEG_COUNT];
    let mut first_cycle_specials: Option<u64> = None;
    let mut special_ticks = 0u64;
    let mut first_interchange: Option<u64> = None;
    let (mut specials_seen, mut normal_seen) = (0u64, 0u64);
    let mut last_was_special = false;
    let ticks = (drive.duration_s / dt_s).round() as u64;
    let mut interchanges = 0u64;
    for t in 0..ticks {
        let command = Command::new(Mode::DualTripod, program.axes(t));
        let tick = cl.step(&command);
        let v = command.tripod_velocity(&joystick);
        // The stick, integrated as if the body followed it (world frame of the start).
        let heading = start.yaw_rad + cyaw;
        let (s, c) = heading.sin_cos();
        let (dx, dy) = (
            (c * v.u_m_s - s * v.v_m_s) * dt_s,
            (s * v.u_m_s + c * v.v_m_s) * dt_s,
        );
        cx += dx;
        cy += dy;
        cyaw += v.r_rad_s * dt_s;
        r.commanded_path_m += dx.hypot(dy) + (v.r_rad_s * dt_s).abs() * front_radius_m;
        let pose = tick.truth.pose;
        let step_m = (pose.position_world_m.x - last.position_world_m.x)
            .hypot(pose.position_world_m.y - last.position_world_m.y);
        let turn = wrap(pose.yaw_rad - last.yaw_rad);
        r.true_path_m += turn.abs() * front_radius_m;
        r.true_yaw_rad += turn;
        last = pose;
        let moving_asked = v.u_m_s != 0.0 || v.v_m_s != 0.0 || v.r_rad_s != 0.0;
        if moving_asked {
            asked += 1;
            // Still: under a twentieth of the asked speed (a stopped body, not a slow one).
            let asked_speed = v.u_m_s.hypot(v.v_m_s) + v.r_rad_s.abs() * front_radius_m;
            if (step_m + turn.abs() * front_radius_m) / dt_s < 0.05 * asked_speed {
                still += 1;
            }
        }
        r.tipped |= tick.truth.tipped_over;
        r.slipped_feet += tick.truth.slipped.iter().filter(|&&s| s).count() as u64;
        for (i, n) in unloaded.iter_mut().enumerate() {
            let support = tick.plan.feet[i].phase == FootPhase::Support;
            if support && !tick.truth.contact[i] {
                *n += 1;
                // Within the detection time (and the feedback's tick of delay) a lost foot is
                // still planned as support.
                if *n == u32::from(LOST_AFTER_TICKS) + 2 {
                    r.lost_contacts += 1;
                }
            } else {
                *n = 0;
            }
        }
        if let Some(m) = tick.plan.static_margin_m {
            r.min_static_margin_m = r.min_static_margin_m.min(m);
        }
        if let Some(m) = tick.plan.esm_m {
            r.min_esm_m = r.min_esm_m.min(m);
        }
        let status = cl.simulator().scales().decode(&tick.feedback).status_flags;
        if status & STATUS_JOINT_AT_LIMIT != 0 {
            r.joint_limit_ticks += 1;
        }
        r.rate_limited_ticks += u64::from(tick.servo.rate_limited.iter().any(|&l| l));
        if first_cycle_specials.is_none() && tick.plan.interchange_count >= 2 {
            first_cycle_specials = Some(tick.plan.special_count);
        }
        r.special_sections = tick.plan.special_count;
        special_ticks += u64::from(tick.plan.special_section);
        let (n, sp) = (tick.plan.interchange_count, tick.plan.special_count);
        let first = *first_interchange.get_or_insert(n + sp);
        interchanges = n + sp - first;
        if sp > specials_seen {
            if last_was_special && n == normal_seen {
                r.special_sections_in_a_row += sp - specials_seen;
            }
            last_was_special = true;
        } else if n > normal_seen {
            last_was_special = false;
        }
        (specials_seen, normal_seen) = (sp, n);
        r.lost_feet = tick.plan.lost_foot_count;
        if t.is_multiple_of(SAMPLE_TICKS) {
            let (x, y) = (pose.position_world_m.x, pose.position_world_m.y);
            if let Some(&(px, py)) = r.true_xy.last() {
                r.true_path_m += (x - px).hypot(y - py);
            }
            r.true_xy.push((x, y));
            r.commanded_xy.push((cx, cy));
        }
        if r.tipped {
            break;
        }
    }
    let (sx, sy) = (start.position_world_m.x, start.position_world_m.y);
    let (ax, ay) = (cx - sx, cy - sy);
    r.commanded_travel_m = ax.hypot(ay);
    let (tx, ty) = (last.position_world_m.x - sx, last.position_world_m.y - sy);
    r.true_travel_m = tx.hypot(ty);
    // Travel is judged along the commanded displacement (not where the stick's own travel
    // cancels out, as under reversals: then the path is the measure).
    r.travel_ratio = (r.commanded_travel_m > 1e-6
        && r.commanded_travel_m > 0.05 * r.commanded_path_m)
        .then(|| (tx * ax + ty * ay) / (r.commanded_travel_m * r.commanded_travel_m));
    r.commanded_yaw_rad = cyaw;
    r.yaw_ratio = (cyaw.abs() > 1e-6).then(|| r.true_yaw_rad / cyaw);
    r.path_ratio = (r.commanded_path_m > 1e-6).then(|| r.true_path_m / r.commanded_path_m);
    r.special_sections_after_first_cycle =
        r.special_sections - first_cycle_specials.unwrap_or(r.special_sections);
    r.special_sections_per_min = r.special_sections as f64 / (drive.duration_s / 60.0);
    r.mean_special_section_s =
        (r.special_sections > 0).then(|| special_ticks as f64 * dt_s / r.special_sections as f64);
    r.cycles_per_m = (r.true_path_m > 0.05).then(|| interchanges as f64 / 2.0 / r.true_path_m);
    r.still_fraction = if asked > 0 {
        still as f64 / asked as f64
    } else {
        0.0
    };
    Ok(r)
}

/// An angle in [-pi, pi).
pub(crate) fn wrap(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    a - t * ((a + std::f64::consts::PI) / t).floor()
}

/// Runs every drive of a suite with each profile and each design.
pub fn run_suite(
    suite: &Suite,
    base: &Path,
    profiles: &[GaitProfile],
    designs: &[Design],
) -> Result<BenchReport, BenchError> {
    let mut out = BenchReport::default();
    for d in &suite.scenario {
        for &p in profiles {
            for &design in designs {
                out.scenarios
                    .push(run_drive(d, base, suite.dt_s, p, design)?);
            }
        }
    }
    Ok(out)
}

fn pct(x: Option<f64>) -> String {
    x.map_or_else(|| "-".to_owned(), |x| format!("{:.0}%", x * 100.0))
}

fn secs(x: Option<f64>) -> String {
    x.map_or_else(|| "-".to_owned(), |x| format!("{x:.1}"))
}

impl std::fmt::Display for BenchReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "{:<28} {:<7} {:<14} {:>7} {:>6} {:>6} {:>5} {:>5} {:>5} {:>5} {:>5} {:>6} {:>4} {:>4} {:>4} {:>4} {:>7} {:>6} {:>6}",
            "scenario",
            "profile",
            "design",
            "travel",
            "yaw",
            "path",
            "SS",
            "SS/m",
            "again",
            "SS s",
            "cyc/m",
            "still",
            "tip",
            "slip",
            "lost",
            "LOST",
            "SM mm",
            "limit",
            "rate"
        )?;
        for r in &self.scenarios {
            writeln!(
                f,
                "{:<28} {:<7} {:<14} {:>7} {:>6} {:>6} {:>5} {:>5.1} {:>5} {:>5} {:>5} {:>5.0}% {:>4} {:>4} {:>4} {:>4} {:>7.1} {:>6} {:>6}",
                r.name,
                r.profile,
                r.design,
                pct(r.travel_ratio),
                pct(r.yaw_ratio),
                pct(r.path_ratio),
                r.special_sections,
                r.special_sections_per_min,
                r.special_sections_in_a_row,
                secs(r.mean_special_section_s),
                r.cycles_per_m
                    .map_or_else(|| "-".to_owned(), |c| format!("{c:.2}")),
                r.still_fraction * 100.0,
                if r.tipped { "TIP" } else { "no" },
                r.slipped_feet,
                r.lost_contacts,
                r.lost_feet,
                r.min_static_margin_m * 1e3,
                r.joint_limit_ticks,
                r.rate_limited_ticks
            )?;
        }
        let mut groups: Vec<(&str, &str)> = self
            .scenarios
            .iter()
            .map(|r| (r.profile.as_str(), r.design.as_str()))
            .collect();
        groups.sort_unstable();
        groups.dedup();
        let one_design = groups.iter().all(|g| g.1 == groups[0].1);
        for (p, d) in groups {
            let rs: Vec<&DriveReport> = self
                .scenarios
                .iter()
                .filter(|r| r.profile == p && r.design == d)
                .collect();
            let mean = |f: fn(&DriveReport) -> Option<f64>| {
                let v: Vec<f64> = rs.iter().filter_map(|r| f(r)).collect();
                (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
            };
            let name = if one_design {
                p.to_owned()
            } else {
                format!("{p} {d}")
            };
            writeln!(
                f,
                "summary {name}: mean path {}, SpecialSections {} ({} in a row, mean {} s), cycles per metre {}, tips {}, slips {}, unhandled lost contacts {}, LOST FOOT {}",
                pct(mean(|r| r.path_ratio)),
                rs.iter().map(|r| r.special_sections).sum::<u64>(),
                rs.iter().map(|r| r.special_sections_in_a_row).sum::<u64>(),
                secs(mean(|r| r.mean_special_section_s)),
                mean(|r| r.cycles_per_m).map_or_else(|| "-".to_owned(), |c| format!("{c:.2}")),
                rs.iter().filter(|r| r.tipped).count(),
                rs.iter().map(|r| r.slipped_feet).sum::<u64>(),
                rs.iter().map(|r| r.lost_contacts).sum::<u64>(),
                rs.iter().map(|r| r.lost_feet).sum::<u64>(),
            )?;
        }
        Ok(())
    }
}

impl BenchReport {
    /// Each scenario's commanded (dashed) and true path as an SVG figure, one panel each.
    pub fn svg(&self) -> String {
        let (cols, panel) = (4usize, 220.0);
        let rows = self.scenarios.len().div_ceil(cols).max(1);
        let (w, h) = (cols as f64 * panel, rows as f64 * panel);
        let mut s = format!(
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="DejaVu Sans, sans-serif"><rect width="100%" height="100%" fill="white"/>"#
        );
        for (k, r) in self.scenarios.iter().enumerate() {
            let (ox, oy) = ((k % cols) as f64 * panel, (k / cols) as f64 * panel);
            let all = r.true_xy.iter().chain(&r.commanded_xy);
            let (mut lo, mut hi) = (
                (f64::INFINITY, f64::INFINITY),
                (f64::NEG_INFINITY, f64::NEG_INFINITY),
            );
            for &(x, y) in all {
                lo = (lo.0.min(x), lo.1.min(y));
                hi = (hi.0.max(x), hi.1.max(y));
            }
            let span = (hi.0 - lo.0).max(hi.1 - lo.1).max(0.1);
            let scale = (panel - 40.0) / span;
            let map = |&(x, y): &(f64, f64)| {
                (
                    ox + 20.0 + (x - lo.0) * scale,
                    oy + panel - 20.0 - (y - lo.1) * scale,
                )
            };
            let line = |pts: &[(f64, f64)], style: &str| {
                let p: Vec<String> = pts
                    .iter()
                    .map(|q| {
                        let (x, y) = map(q);
                        format!("{x:.1},{y:.1}")
                    })
                    .collect();
                format!(
                    r#"<polyline points="{}" fill="none" {style}/>"#,
                    p.join(" ")
                )
            };
            s.push_str(&line(
                &r.commanded_xy,
                r#"stroke="gray" stroke-dasharray="4 3""#,
            ));
            s.push_str(&line(&r.true_xy, r#"stroke="black" stroke-width="1.5""#));
            s.push_str(&format!(
                r#"<text x="{}" y="{}" font-size="11">{} ({} {}) path {}</text>"#,
                ox + 6.0,
                oy + 14.0,
                r.name,
                r.profile,
                r.design,
                pct(r.path_ratio)
            ));
        }
        s.push_str("</svg>");
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_generator_is_deterministic_and_in_range() {
        let mut a = SplitMix::new(7);
        let mut b = SplitMix::new(7);
        for _ in 0..1000 {
            let x = a.range([-1.0, 1.0]);
            assert_eq!(x, b.range([-1.0, 1.0]));
            assert!((-1.0..1.0).contains(&x));
        }
        assert_ne!(SplitMix::new(8).unit(), SplitMix::new(7).unit());
    }

    #[test]
    fn angles_wrap_into_one_turn() {
        assert!((wrap(3.0 * std::f64::consts::PI) + std::f64::consts::PI).abs() < 1e-12);
        assert!((wrap(2.5) - 2.5).abs() < 1e-12);
        assert!((wrap(-0.1) + 0.1).abs() < 1e-12);
    }

    #[test]
    fn a_rock_field_has_the_asked_density_and_sizes() {
        let d = Drive {
            name: "r".into(),
            vehicle: "v.toml".into(),
            ground: Ground::Rocks {
                seed: 3,
                height_m: [0.01, 0.04],
                radius_m: [0.05, 0.15],
                per_m2: 0.5,
                half_width_m: 2.0,
            },
            stick: Stick::Constant { axes: [0.0; 3] },
            duration_s: 1.0,
        };
        let text = d.scenario_text(Path::new("."));
        assert_eq!(text.matches("[[terrain.rocks]]").count(), 8);
        assert_eq!(text, d.scenario_text(Path::new(".")), "seeded");
    }

    /// The ground a drive of `ground` stands on, sampled along the path.
    fn heights(ground: Ground, xs: &[f64]) -> Vec<f64> {
        let d = Drive {
            name: "g".into(),
            vehicle: "vehicles/osu-hexapod.toml".into(),
            ground,
            stick: Stick::Constant { axes: [0.0; 3] },
            duration_s: 1.0,
        };
        let configs = Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs");
        let scenario = d.scenario(&configs).unwrap_or_else(|e| panic!("{e}"));
        let terrain = scenario.simulator.terrain().clone();
        xs.iter().map(|&x| terrain.height_m(x, 0.3)).collect()
    }

    #[test]
    fn a_flight_of_steps_rises_or_falls_a_rise_each_tread_and_a_ditch_sinks() {
        let xs = [0.0, 1.1, 1.6, 2.1, 3.0];
        let up = heights(
            Ground::Steps {
                rise_m: 0.05,
                run_m: 0.5,
                count: 3,
                at_m: 1.0,
                down: false,
            },
            &xs,
        );
        let round = |v: Vec<f64>| {
            v.iter()
                .map(|h| (h * 1e6).round() / 1e6)
                .collect::<Vec<_>>()
        };
        assert_eq!(round(up), [0.0, 0.05, 0.1, 0.15, 0.15]);
        let down = heights(
            Ground::Steps {
                rise_m: 0.05,
                run_m: 0.5,
                count: 3,
                at_m: 1.0,
                down: true,
            },
            &xs,
        );
        assert_eq!(round(down), [0.15, 0.1, 0.05, 0.0, 0.0]);
        let ditch = heights(
            Ground::Ditch {
                width_m: 0.12,
                depth_m: 0.2,
                at_m: 1.0,
            },
            &[0.9, 1.05, 1.2],
        );
        assert_eq!(round(ditch), [0.0, -0.2, 0.0]);
    }
}
