//! Vehicle-file loading: both bundled files load; broken files name the offending key and value.

use hexapod_vehicle::config::LegConfig;
use hexapod_vehicle::{ConfigError, Vehicle, VehicleConfig, bundled_vehicles_dir};

fn osu_text() -> String {
    std::fs::read_to_string(bundled_vehicles_dir().join("osu-hexapod.toml")).expect("osu file")
}

fn err_text(text: &str) -> String {
    match Vehicle::from_toml_str(text, "test.toml") {
        Ok(_) => panic!("expected an error"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn bundled_files_load_with_the_spec_constants() {
    let osu = Vehicle::load(bundled_vehicles_dir().join("osu-hexapod.toml")).expect("osu");
    let g = &osu.config().geometry;
    const IN: f64 = 0.0254;
    assert!((g.reach_radius_m - 7.25 * IN).abs() < 1e-12);
    assert!((g.transfer_height_m + 10.0 * IN).abs() < 1e-12);
    assert!(
        (g.foot_z_min_m + 27.0 * IN).abs() < 1e-12 && (g.foot_z_max_m + 7.0 * IN).abs() < 1e-12
    );
    assert!((g.normalized_body_height_m - 18.0 * IN).abs() < 1e-12);
    for (leg, [x, y]) in g.equilibrium_xy_m.iter().enumerate() {
        let want = [
            [22.75, 24.0],
            [22.75, -24.0],
            [0.0, 24.0],
            [0.0, -24.0],
            [-22.75, 24.0],
            [-22.75, -24.0],
        ][leg];
        assert!(
            (x - want[0] * IN).abs() < 1e-12 && (y - want[1] * IN).abs() < 1e-12,
            "leg {}",
            leg + 1
        );
    }
    let t = &osu.config().thresholds;
    assert!((t.contact_tripod_n - 25.0 * 4.448222).abs() < 1e-3);
    assert!((t.static_margin_m - 3.0 * IN).abs() < 1e-12);
    assert!(matches!(osu.config().leg, LegConfig::Arthropod(_)));

    let asv = Vehicle::load(bundled_vehicles_dir().join("asv.toml")).expect("asv");
    assert!(matches!(asv.config().leg, LegConfig::Pantograph(_)));
    assert_eq!(asv.config().vehicle.mass_kg, 2700.0);
    // Ratios are identical between the vehicles (docs/decisions.md, "Vehicle models": "keep the ratios").
    let ratio = |v: &Vehicle, x: f64| x / v.config().geometry.reach_radius_m;
    let (o, a) = (osu.config(), asv.config());
    assert!(
        (ratio(&osu, o.rates.arrival_tolerance_m) - ratio(&asv, a.rates.arrival_tolerance_m)).abs()
            < 1e-4
    );
    assert!(
        (ratio(&osu, o.thresholds.static_margin_m) - ratio(&asv, a.thresholds.static_margin_m))
            .abs()
            < 1e-4
    );
    assert_eq!(o.dual_tripod, a.dual_tripod);
}

#[test]
fn missing_key_is_named() {
    let text = osu_text().replace("reach_radius_m = 0.18415", "");
    let e = err_text(&text);
    assert!(e.contains("missing field `reach_radius_m`"), "{e}");
    assert!(e.contains("test.toml"), "{e}");
}

#[test]
fn negative_length_is_named_with_its_value() {
    let text = osu_text().replace("femur_m = 0.381", "femur_m = -0.381");
    let e = err_text(&text);
    assert!(e.contains("leg.femur_m = -0.381: must be positive"), "{e}");
}

#[test]
fn unknown_field_is_named() {
    let text = osu_text().replace("[rates]", "[rates]\nlift_speed_m_s = 1.0");
    let e = err_text(&text);
    assert!(e.contains("unknown field `lift_speed_m_s`"), "{e}");
    // Also inside the tagged leg table.
    let text = osu_text().replace("coxa_m = 0.0508", "coxa_m = 0.0508\nshin_m = 0.1");
    let e = err_text(&text);
    assert!(e.contains("unknown field `shin_m`"), "{e}");
}

#[test]
fn every_problem_is_reported_at_once() {
    let text = osu_text()
        .replace("mass_kg = 136.0", "mass_kg = 0.0")
        .replace("switch_fraction = 0.56", "switch_fraction = 0.97");
    let e = err_text(&text);
    assert!(e.contains("vehicle.mass_kg = 0: must be positive"), "{e}");
    assert!(
        e.contains("dual_tripod.switch_fraction = 0.97: must be below dual_tripod.safety_fraction"),
        "{e}"
    );
}

#[test]
fn wrong_side_hip_and_unreachable_cylinder_are_rejected() {
    let text = osu_text().replace(
        "[0.0, 0.2032], [0.0, -0.2032]",
        "[0.0, -0.2032], [0.0, -0.2032]",
    );
    let e = err_text(&text);
    assert!(e.contains("leg.hip_xy_m[2] (leg 3)"), "{e}");
    // A tibia too short to reach the lowest foot z: validation of the built legs names the leg.
    let text = osu_text().replace("tibia_m = 0.5334", "tibia_m = 0.3");
    let e = err_text(&text);
    assert!(e.contains("reach cylinder point not reachable"), "{e}");
}

#[test]
fn wrong_unknown_kind_and_bad_toml_are_clear() {
    let text = osu_text().replace("kind = \"arthropod\"", "kind = \"wheel\"");
    let e = err_text(&text);
    assert!(e.contains("wheel"), "{e}");
    let e = err_text("this is = not [toml");
    assert!(e.starts_with("vehicle file test.toml:"), "{e}");
    let e = match VehicleConfig::load("/nonexistent/vehicle.toml") {
        Err(e @ ConfigError::Io { .. }) => e.to_string(),
        other => panic!("{other:?}"),
    };
    assert!(e.contains("/nonexistent/vehicle.toml"), "{e}");
    let text = osu_text().replace("mass_kg = 136.0", "mass_kg = nan");
    assert!(err_text(&text).contains("vehicle.mass_kg = NaN: must be a finite number"));
}

#[test]
fn the_step_height_range_holds_the_default_and_fits_the_leg() {
    let osu = Vehicle::load(bundled_vehicles_dir().join("osu-hexapod.toml")).expect("osu");
    let cfg = osu.config();
    let r = cfg.gait.step_height_range(&cfg.geometry);
    assert_eq!((r.default_m, r.min_m, r.max_m), (0.0508, 0.0254, 0.2032));
    assert_eq!(r.clamp(f64::NAN), 0.0508);
    assert_eq!(r.clamp(1.0), 0.2032);
    assert!((r.stepped(0.0508, 2) - 0.0762).abs() < 1e-12);
    // Without the range keys: half to twice the step height, a quarter a press.
    let bare = osu_text()
        .lines()
        .filter(|l| !l.starts_with("step_height_m") || l.starts_with("step_height_m "))
        .filter(|l| {
            !l.starts_with("step_height_min_m")
                && !l.starts_with("step_height_max_m")
                && !l.starts_with("step_height_increment_m")
        })
        .collect::<Vec<_>>()
        .join("\n");
    let v = Vehicle::from_toml_str(&bare, "bare.toml").expect("bare");
    let r = v.config().gait.step_height_range(&v.config().geometry);
    assert_eq!((r.min_m, r.max_m, r.increment_m), (0.0254, 0.1016, 0.0127));
    let e = err_text(&osu_text().replace("step_height_min_m = 0.0254", "step_height_min_m = 0.06"));
    assert!(
        e.contains("gait.step_height_m = 0.0508: must be within gait.step_height_min_m = 0.06"),
        "{e}"
    );
    let e = err_text(&osu_text().replace("step_height_max_m = 0.2032", "step_height_max_m = 0.6"));
    assert!(e.contains("gait.step_height_max_m = 0.6"), "{e}");
}

#[test]
fn a_drive_lead_past_its_bound_or_not_a_number_is_named() {
    for (lead, shown) in [("0.6", "0.6"), ("-0.01", "-0.01"), ("nan", "NaN")] {
        let text = osu_text().replace("[gait]", &format!("[gait]\ndrive_lead_s = {lead}"));
        let e = err_text(&text);
        assert!(
            e.contains(&format!("gait.drive_lead_s = {shown}: must be 0-0.5 s")),
            "{e}"
        );
    }
    let text = osu_text().replace("[gait]", "[gait]\ndrive_lead_s = 0.03");
    let v = Vehicle::from_toml_str(&text, "test.toml").expect("a lead within bounds loads");
    assert_eq!(v.config().gait.drive_lead_s, 0.03);
}

#[test]
fn a_rough_ground_pace_needs_derived_rates_and_a_share_no_faster_than_the_gait_s() {
    // Listed rates have no share to slow.
    let e = err_text(&osu_text().replace("[gait]", "[gait]\nrough_joint_rate_share = 0.3"));
    assert!(
        e.contains("gait.rough_joint_rate_share = 0.3: needs gait.full_stick = \"derived\""),
        "{e}"
    );
    let derived = |extra: &str| {
        osu_text().replace(
            "[gait]",
            &format!("[gait]\nfull_stick = \"derived\"\njoint_rate_share = 0.6\n{extra}"),
        )
    };
    for (share, shown) in [("0.7", "0.7"), ("0", "0"), ("nan", "NaN")] {
        let e = err_text(&derived(&format!("rough_joint_rate_share = {share}")));
        assert!(
            e.contains(&format!(
                "gait.rough_joint_rate_share = {shown}: must be more than 0 and at most gait.joint_rate_share = 0.6"
            )),
            "{e}"
        );
    }
    for slope in ["0", "0.8", "nan"] {
        let e = err_text(&derived(&format!("rough_slope_rad = {slope}")));
        assert!(e.contains("gait.rough_slope_rad"), "{e}");
    }
    // Where it is set, the vehicle on rough ground walks at the slower share; where it is not,
    // there is no other pace.
    let v = Vehicle::from_toml_str(&derived("rough_joint_rate_share = 0.3"), "test.toml")
        .expect("a rough pace within bounds loads");
    let rough = v.on_rough_ground().expect("the rough pace");
    assert_eq!(rough.config().gait.joint_rate_share, 0.3);
    let (a, b) = (&v.config().rates, &rough.config().rates);
    assert!((b.dual_tripod_place_m_s / a.dual_tripod_place_m_s - 0.5).abs() < 1e-12);
    assert!(rough.config().joystick.tripod_linear_m_s < v.config().joystick.tripod_linear_m_s);
    let plain = Vehicle::from_toml_str(&derived(""), "test.toml").unwrap();
    assert!(plain.on_rough_ground().is_none());
    for file in ["osu-hexapod.toml", "asv.toml", "phantomx.toml"] {
        let listed = Vehicle::load(bundled_vehicles_dir().join(file)).unwrap();
        assert!(listed.on_rough_ground().is_none(), "{file}");
    }
}
