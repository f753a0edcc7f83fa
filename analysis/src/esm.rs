//! `hexapod esm`: the stability of one foot configuration, its Optimally Stable Position and
//! its Level Energy Curves, as a tool engineers use on its own (seed section 5.4.2).
//!
//! Input JSON (lengths in metres, body frame X forward, Y left, Z up; angles in radians, REP 103:
//! positive pitch = nose down, positive roll = right side down):
//!
//! ```json
//! { "feet": [[0.578, 0.61, -0.457], [0.0, -0.61, -0.457], [-0.578, 0.61, -0.457]],
//!   "legs": [1, 4, 5], "pitch": 0.0, "roll": 0.0, "cg": [0, 0, 0],
//!   "vehicle": "configs/vehicles/osu-hexapod.toml", "name": "tripod on level ground" }
//! ```
//!
//! Only `feet` is required. `legs` names the feet (default 1, 2, 3, ...); `cg` defaults to the
//! body origin; `vehicle` (relative to the JSON file) supplies the mass for joules and the OSP
//! search parameters, default the OSU Hexapod.

use std::path::{Path, PathBuf};

use hexapod_planner::stability::{
    LevelCurve, OspParams, OspResult, OspStop, SupportBoundary, find_optimum, trace_level_curve,
};
use hexapod_vehicle::{GRAVITY_M_S2, VehicleConfig};
use nalgebra::{Point3, Vector2};
use serde::{Deserialize, Serialize};

/// The OSU Hexapod file, built in: the default vehicle.
pub const DEFAULT_VEHICLE_TOML: &str = include_str!("../../configs/vehicles/osu-hexapod.toml");

/// The input file.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct EsmInput {
    /// Support feet in the body frame.
    pub feet: Vec<[f64; 3]>,
    /// Names (leg numbers) of the feet, in the same order.
    #[serde(default)]
    pub legs: Option<Vec<u32>>,
    /// Body pitch.
    #[serde(default)]
    pub pitch: f64,
    /// Body roll.
    #[serde(default)]
    pub roll: f64,
    /// The CG in the body frame.
    #[serde(default)]
    pub cg: Option<[f64; 3]>,
    /// A vehicle file for the mass and search parameters.
    #[serde(default)]
    pub vehicle: Option<PathBuf>,
    /// A title for the plot.
    #[serde(default)]
    pub name: Option<String>,
}

/// Why an analysis could not be made.
#[derive(Debug, thiserror::Error)]
pub enum EsmError {
    /// The file could not be read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The JSON is malformed or has wrong or unknown keys.
    #[error("{path}: {source}")]
    Json {
        /// The file.
        path: PathBuf,
        /// The parser's message.
        source: serde_json::Error,
    },
    /// The configuration has no support boundary.
    #[error("{0}")]
    Stability(#[from] hexapod_planner::stability::StabilityError),
    /// `legs` does not match `feet`.
    #[error("`legs` has {legs} entries but `feet` has {feet}")]
    LegCount {
        /// Entries in `legs`.
        legs: usize,
        /// Entries in `feet`.
        feet: usize,
    },
    /// The vehicle file is broken.
    #[error("{0}")]
    Vehicle(#[from] hexapod_vehicle::ConfigError),
}

/// One support-boundary edge in the output.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct EdgeReport {
    /// The two legs the edge joins, counter-clockwise.
    pub legs: [u32; 2],
    /// Signed horizontal CG-to-edge distance, m.
    pub static_margin: f64,
    /// Energy Stability Level, m of CG rise.
    pub energy_level: f64,
}

/// The Optimally Stable Position in the output.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct OspReport {
    /// Body-plane CG displacement along body X, m.
    pub a: f64,
    /// Body-plane CG displacement along body Y, m.
    pub b: f64,
    /// ESM there, m.
    pub esm: f64,
    /// ESM there in joules.
    pub energy_j: f64,
    /// Search steps.
    pub iterations: usize,
    /// Why the search stopped.
    pub stop: String,
}

/// The `--json` output.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct EsmReport {
    /// Plot title or file name.
    pub name: String,
    /// Every support-boundary edge.
    pub edges: Vec<EdgeReport>,
    /// Static stability margin, m.
    pub static_margin: f64,
    /// Energy Stability Margin, m.
    pub esm: f64,
    /// ESM in joules (m g esm).
    pub energy_j: f64,
    /// Mass used for joules, kg.
    pub mass_kg: f64,
    /// The Optimally Stable Position.
    pub osp: OspReport,
}

impl std::fmt::Display for EsmReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(f, "{}", self.name)?;
        writeln!(f, "  edge    static margin   energy level")?;
        for e in &self.edges {
            writeln!(
                f,
                "  {}-{}    {:>10.1} mm   {:>9.1} mm",
                e.legs[0],
                e.legs[1],
                e.static_margin * 1e3,
                e.energy_level * 1e3
            )?;
        }
        writeln!(f, "  static margin {:.1} mm", self.static_margin * 1e3)?;
        writeln!(
            f,
            "  ESM {:.1} mm = {:.1} J (mass {} kg)",
            self.esm * 1e3,
            self.energy_j,
            self.mass_kg
        )?;
        writeln!(
            f,
            "  OSP a {:.1} mm, b {:.1} mm: ESM {:.1} mm = {:.1} J ({} steps, {})",
            self.osp.a * 1e3,
            self.osp.b * 1e3,
            self.osp.esm * 1e3,
            self.osp.energy_j,
            self.osp.iterations,
            self.osp.stop
        )
    }
}

/// A loaded, analysed configuration (everything the report and the plot need).
#[derive(Clone, Debug)]
pub struct Analysis {
    /// The input.
    pub input: EsmInput,
    /// Leg names of the feet.
    pub legs: Vec<u32>,
    /// The support boundary.
    pub boundary: SupportBoundary,
    /// The vehicle whose mass and parameters were used.
    pub vehicle: VehicleConfig,
    /// The search parameters.
    pub params: OspParams,
    /// The search from the present CG.
    pub osp: OspResult,
}

impl Analysis {
    /// Reads and analyses an input file.
    pub fn load(path: &Path) -> Result<Analysis, EsmError> {
        let text =
            hexapod_vehicle::config_file::read_text(path).map_err(|source| EsmError::Io {
                path: path.to_owned(),
                source,
            })?;
        let input: EsmInput = serde_json::from_str(&text).map_err(|source| EsmError::Json {
            path: path.to_owned(),
            source,
        })?;
        let base = path.parent().unwrap_or(Path::new("."));
        Analysis::new(input, base)
    }

    /// Analyses an input; a relative `vehicle` path resolves against `base_dir`.
    pub fn new(input: EsmInput, base_dir: &Path) -> Result<Analysis, EsmError> {
        let vehicle = match &input.vehicle {
            Some(p) => VehicleConfig::load(base_dir.join(p))?,
            None => {
                VehicleConfig::from_toml_str(DEFAULT_VEHICLE_TOML, "built-in osu-hexapod.toml")?
            }
        };
        let legs = match &input.legs {
            Some(l) if l.len() != input.feet.len() => {
                return Err(EsmError::LegCount {
                    legs: l.len(),
                    feet: input.feet.len(),
                });
            }
            Some(l) => l.clone(),
            None => (1..=input.feet.len() as u32).collect(),
        };
        let feet: Vec<Point3<f64>> = input
            .feet
            .iter()
            .map(|&[x, y, z]| Point3::new(x, y, z))
            .collect();
        let cg = input
            .cg
            .map_or(Point3::origin(), |[x, y, z]| Point3::new(x, y, z));
        let boundary = SupportBoundary::new(&feet, &cg, input.pitch, input.roll)?;
        let params = OspParams::from_config(&vehicle.stabilization);
        let osp = find_optimum(&boundary, Vector2::zeros(), &params);
        Ok(Analysis {
            input,
            legs,
            boundary,
            vehicle,
            params,
            osp,
        })
    }

    /// The same without the blending function (seed Figure 5.17): the steepest ascent
    /// follows each ridge by turning sharply from one side of it to the other at every step.
    pub fn without_blending(mut self) -> Analysis {
        self.params.blending = false;
        self.osp = find_optimum(&self.boundary, Vector2::zeros(), &self.params);
        if let Some(name) = &mut self.input.name {
            // Its own figure: the configuration's figure numbers give way to 5.17's.
            let bare = name
                .split(" (seed")
                .next()
                .unwrap_or_default()
                .trim()
                .to_owned();
            *name = format!("{bare}, without blending (seed Figure 5.17)");
        }
        self
    }

    /// The report printed by `--json`.
    pub fn report(&self, name: &str) -> EsmReport {
        let mass = self.vehicle.vehicle.mass_kg;
        let joules = |h: f64| mass * GRAVITY_M_S2 * h;
        let here = Vector2::zeros();
        let esm = self.boundary.esm_m(&here);
        EsmReport {
            name: self.input.name.clone().unwrap_or_else(|| name.to_owned()),
            edges: self
                .boundary
                .levels(&here)
                .iter()
                .map(|l| EdgeReport {
                    legs: [self.legs[l.from], self.legs[l.to]],
                    static_margin: l.static_margin_m,
                    energy_level: l.energy_level_m,
                })
                .collect(),
            static_margin: self.boundary.static_margin_m(&here),
            esm,
            energy_j: joules(esm),
            mass_kg: mass,
            osp: OspReport {
                a: self.osp.ab_m.x,
                b: self.osp.ab_m.y,
                esm: self.osp.esm_m,
                energy_j: joules(self.osp.esm_m),
                iterations: self.osp.iterations,
                stop: match self.osp.stop {
                    OspStop::Converged => "converged",
                    OspStop::ZeroGradient => "zero gradient",
                    OspStop::IterationCap => "iteration cap",
                }
                .to_owned(),
            },
        }
    }

    /// Where each foot appears in the body plane, seen from above (the X's of the seed's
    /// Figures 5.14-5.16: vertical projections of the support feet onto the plane of the body).
    pub fn feet_ab(&self) -> Vec<Vector2<f64>> {
        let o = self.boundary.cg_level_m(&Vector2::zeros());
        let ua = self.boundary.cg_level_m(&Vector2::new(1.0, 0.0)) - o;
        let ub = self.boundary.cg_level_m(&Vector2::new(0.0, 1.0)) - o;
        let m = nalgebra::Matrix2::new(ua.x, ub.x, ua.y, ub.y);
        let inv = m.try_inverse().unwrap_or_else(nalgebra::Matrix2::identity);
        self.boundary
            .feet_level_m()
            .iter()
            .map(|f| inv * Vector2::new(f.x - o.x, f.y - o.y))
            .collect()
    }

    /// A family of Level Energy Curves at `count` levels evenly spaced below the OSP's ESM.
    pub fn level_curves(&self, count: usize) -> Vec<LevelCurve> {
        let top = self.osp.esm_m;
        if top.is_nan() || top <= 0.0 {
            return Vec::new();
        }
        let span = self.span_m();
        (1..=count)
            .filter_map(|k| {
                let level = top * k as f64 / (count + 1) as f64;
                trace_level_curve(
                    &self.boundary,
                    level,
                    self.osp.ab_m,
                    Vector2::new(1.0, 0.2),
                    span / 400.0,
                )
            })
            .collect()
    }

    /// Optimal paths from starting points near each support vertex, halfway to the OSP.
    pub fn optimal_paths(&self) -> Vec<OspResult> {
        let feet = self.feet_ab();
        self.boundary
            .vertex_feet()
            .iter()
            .map(|&i| {
                let start = self.osp.ab_m + (feet[i] - self.osp.ab_m) * 0.7;
                find_optimum(&self.boundary, start, &self.params)
            })
            .collect()
    }

    /// Size of the support pattern in the body plane.
    pub fn span_m(&self) -> f64 {
        let feet = self.feet_ab();
        let (mut lo, mut hi) = (
            Vector2::repeat(f64::INFINITY),
            Vector2::repeat(f64::NEG_INFINITY),
        );
        for f in &feet {
            lo = lo.inf(f);
            hi = hi.sup(f);
        }
        (hi - lo).max().max(1e-9)
    }
}
