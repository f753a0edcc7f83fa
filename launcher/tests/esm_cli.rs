//! `hexapod esm` end to end: the real binary on the bundled configurations and on bad input.
#![allow(clippy::unwrap_used)] // test helpers: a panic is the test failing

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

fn hexapod() -> Command {
    Command::new(env!("CARGO_BIN_EXE_hexapod"))
}

fn configs() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/esm")
}

/// A private scratch directory, removed when dropped.
struct Scratch(PathBuf);

impl Scratch {
    fn new(test: &str) -> Scratch {
        let dir = std::env::temp_dir().join(format!("hexapod-esm-{test}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        Scratch(dir)
    }
    fn path(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

#[test]
fn json_report_has_the_documented_fields_and_values() {
    let out = hexapod()
        .args(["esm", "--json"])
        .arg(configs().join("incline-20.json"))
        .output()
        .unwrap();
    common::assert_success(&out);
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let edges = r["edges"].as_array().unwrap();
    assert_eq!(edges.len(), 4);
    for e in edges {
        assert_eq!(e["legs"].as_array().unwrap().len(), 2);
        assert!(
            e["static_margin"].as_f64().unwrap() > 0.0 && e["energy_level"].as_f64().unwrap() > 0.0
        );
    }
    // The rear (downhill) edge 5-6 is the weakest on a 20 deg incline facing uphill.
    let weakest = edges
        .iter()
        .min_by(|a, b| {
            a["energy_level"]
                .as_f64()
                .partial_cmp(&b["energy_level"].as_f64())
                .unwrap()
        })
        .unwrap();
    let mut legs: Vec<u64> = weakest["legs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap())
        .collect();
    legs.sort();
    assert_eq!(legs, vec![5, 6]);
    let esm = r["esm"].as_f64().unwrap();
    assert!((r["energy_j"].as_f64().unwrap() - 136.0 * 9.80665 * esm).abs() < 1e-6);
    assert!((r["static_margin"].as_f64().unwrap() - 0.57785).abs() < 1e-9);
    let osp = &r["osp"];
    assert!(osp["a"].as_f64().unwrap() > 0.05, "uphill: {osp}");
    assert!(osp["b"].as_f64().unwrap().abs() < 1e-6);
    assert!(osp["esm"].as_f64().unwrap() > esm);
    assert!(osp["iterations"].as_u64().unwrap() > 0);
}

#[test]
fn every_seed_configuration_plots_and_its_paths_reach_the_optimum() {
    let mut files: Vec<PathBuf> = std::fs::read_dir(configs())
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    assert_eq!(files.len(), 6);
    let scratch = Scratch::new("plots");
    for f in files {
        let a = hexapod_analysis::esm::Analysis::load(&f).unwrap();
        for p in a.optimal_paths() {
            assert!(
                p.esm_m > 0.995 * a.osp.esm_m,
                "{}: a path ended at {} of {}",
                f.display(),
                p.esm_m,
                a.osp.esm_m
            );
        }
        let curves = a.level_curves(6);
        assert_eq!(curves.len(), 6, "{}", f.display());
        assert!(curves.iter().all(|c| c.closed), "{}", f.display());
        for ext in ["svg", "png"] {
            let out = scratch.path(&format!(
                "{}.{ext}",
                f.file_stem().unwrap().to_string_lossy()
            ));
            let status = hexapod()
                .args(["esm"])
                .arg(&f)
                .arg("--plot")
                .arg(&out)
                .output()
                .unwrap();
            common::assert_success(&status);
            let bytes = std::fs::read(&out).unwrap();
            match ext {
                "png" => assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n"),
                _ => {
                    let svg = String::from_utf8(bytes).unwrap();
                    assert!(
                        svg.starts_with("<svg")
                            && svg.contains("stroke-dasharray")
                            && svg.contains("Optimally Stable Position")
                    );
                }
            }
        }
    }
}

fn fails_with(scratch: &Scratch, json: &str, needle: &str) {
    let f = scratch.path(&format!("bad-{}.json", needle.len()));
    std::fs::write(&f, json).unwrap();
    let out = hexapod().args(["esm"]).arg(&f).output().unwrap();
    assert!(!out.status.success(), "{json} should fail");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains(needle), "{json}: stderr {err}");
    assert!(!err.contains("panicked"));
}

#[test]
fn bad_input_gives_a_clear_error_and_a_non_zero_exit() {
    let scratch = Scratch::new("bad");
    let fails_with = |json: &str, needle: &str| fails_with(&scratch, json, needle);
    fails_with(
        r#"{"feet": [[0.5, 0.5, -0.4], [-0.5, 0.5, -0.4]]}"#,
        "need at least 3 support feet, got 2",
    );
    fails_with(
        r#"{"feet": [[0.0, 0.0, -0.4], [0.5, 0.0, -0.4], [1.0, 0.0, -0.4]]}"#,
        "collinear",
    );
    fails_with(
        r#"{"feet": [[NaN, 0.0, -0.4], [0.5, 0.0, -0.4], [1.0, 1.0, -0.4]]}"#,
        "expected value",
    );
    fails_with(
        r#"{"feet": [[1e999, 0.0, -0.4], [0.5, 0.0, -0.4], [1.0, 1.0, -0.4]]}"#,
        "number out of range",
    );
    fails_with(
        r#"{"feet": [[0.5, 0.5, -0.4], [-0.5, 0.5, -0.4], [0.0, -0.5, -0.4]], "pich": 0.1}"#,
        "unknown field `pich`",
    );
    fails_with(
        r#"{"feet": [[0.5, 0.5, -0.4], [-0.5, 0.5, -0.4], [0.0, -0.5, -0.4]], "legs": [1, 2]}"#,
        "`legs` has 2 entries but `feet` has 3",
    );
    fails_with(
        r#"{"feet": [[0.5, 0.5, -0.4], [-0.5, 0.5, -0.4], [0.0, -0.5, -0.4]], "vehicle": "nope.toml"}"#,
        "nope.toml",
    );
    fails_with(
        r#"{"feet": [[0.5, 0.5], [-0.5, 0.5, -0.4], [0.0, -0.5, -0.4]]}"#,
        "invalid length 2",
    );
    let out = hexapod()
        .args(["esm", "/nonexistent/x.json"])
        .output()
        .unwrap();
    assert!(
        !out.status.success()
            && String::from_utf8_lossy(&out.stderr).contains("/nonexistent/x.json")
    );
    let ok = scratch.path("ok.json");
    std::fs::write(
        &ok,
        r#"{"feet": [[0.5, 0.5, -0.4], [-0.5, 0.5, -0.4], [0.0, -0.5, -0.4]]}"#,
    )
    .unwrap();
    let out = hexapod()
        .args(["esm"])
        .arg(&ok)
        .args(["--plot", "figure.gif"])
        .output()
        .unwrap();
    assert!(
        !out.status.success()
            && String::from_utf8_lossy(&out.stderr).contains("must end in .svg or .png")
    );
}

/// Each configuration names the seed's figures it reproduces, as the seed's list of figures
/// numbers them (5.14-5.16 the Level Energy Curves, 5.20-5.25 the optimal paths).
#[test]
fn every_seed_configuration_names_its_figures_as_the_seed_numbers_them() {
    for (file, figures) in [
        ("level-ground.json", "Figure 5.14"),
        ("incline-20.json", "Figures 5.15, 5.21"),
        ("incline-20-left-front-lifted.json", "Figures 5.16, 5.22"),
        ("incline-20-rocks.json", "Figure 5.23"),
        ("incline-20-body-pitched.json", "Figure 5.24"),
        ("tripod-level.json", "Figure 5.25"),
    ] {
        let a = hexapod_analysis::esm::Analysis::load(&configs().join(file)).unwrap();
        let name = a.input.name.unwrap_or_default();
        assert!(name.contains(&format!("seed {figures}")), "{file}: {name}");
    }
}

/// Sharp turns along a path: consecutive steps more than 90 degrees apart.
fn sharp_turns(path: &[nalgebra::Vector2<f64>]) -> usize {
    path.windows(3)
        .filter(|w| (w[1] - w[0]).dot(&(w[2] - w[1])) < 0.0)
        .count()
}

/// Figure 5.17: without the blending function the steepest ascent zig-zags along each ridge;
/// with it, it follows the ridge smoothly. `--no-blend` draws it.
#[test]
fn without_blending_the_optimal_paths_oscillate_on_the_ridges() {
    let a = hexapod_analysis::esm::Analysis::load(&configs().join("incline-20.json")).unwrap();
    let smooth: usize = a.optimal_paths().iter().map(|p| sharp_turns(&p.path)).sum();
    let b = a.without_blending();
    let zigzag: usize = b.optimal_paths().iter().map(|p| sharp_turns(&p.path)).sum();
    assert!(
        zigzag > 10 * smooth.max(1),
        "sharp turns: {zigzag} without blending, {smooth} with"
    );
    let scratch = Scratch::new("noblend");
    let out = scratch.path("figure-5-17.svg");
    let status = hexapod()
        .args(["esm"])
        .arg(configs().join("incline-20.json"))
        .args(["--no-blend", "--plot"])
        .arg(&out)
        .output()
        .unwrap();
    common::assert_success(&status);
    let svg = std::fs::read_to_string(&out).unwrap();
    assert!(svg.contains("without blending (seed Figure 5.17)"));
}
