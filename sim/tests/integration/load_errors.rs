//! Every kind of bad input is an error value that names the file, the place, the field, the
//! value and what is allowed; nothing panics.

// Helpers outside #[test] functions: a failed unwrap is a failed test.
#![allow(clippy::unwrap_used)]

use std::path::PathBuf;

use feel_sim::{LoadError, check_file, load_scenario, load_world};

const WORLD: &str = "World(name: \"w\", size: (12.0, 8.0), obstacles: [(shape: Box(size: (1.0, 1.0)), at: (6.0, 6.0), material: Wood)], anchors: [(0.3, 0.3), (11.7, 0.3), (11.7, 7.7), (0.3, 7.7)])";
const TRACK: &str = "Straight(from: (1.5, 4.0), to: (10.5, 4.0))";

/// A fresh folder holding `world.ron` (the good world unless given) and `file` = `text`.
fn write(tag: &str, file: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("feel-load-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("world.ron"), WORLD).unwrap();
    let path = dir.join(file);
    std::fs::write(&path, text).unwrap();
    path
}

fn scenario_error(tag: &str, fields: &str) -> String {
    let text = format!("Scenario(world: \"world.ron\", track: {TRACK}, {fields})");
    let path = write(tag, "s.ron", &text);
    let err = load_scenario(&path).unwrap_err();
    let msg = err.to_string();
    assert!(
        msg.contains(&path.display().to_string()),
        "names the file: {msg}"
    );
    msg
}

fn world_error(tag: &str, text: &str) -> String {
    let path = write(tag, "w2.ron", text);
    let msg = load_world(&path).unwrap_err().to_string();
    assert!(msg.contains("w2.ron"), "names the file: {msg}");
    msg
}

#[test]
fn syntax_error_gives_line_and_column() {
    let path = write(
        "syntax",
        "s.ron",
        "Scenario(\n  world: \"world.ron\",\n  track: Straight(from: (1.5, 4.0) to: (10.5, 4.0)),\n)",
    );
    let err = load_scenario(&path).unwrap_err();
    match &err {
        LoadError::Parse { line, .. } => assert_eq!(*line, 3),
        other => panic!("expected a parse error, got {other:?}"),
    }
    assert!(err.to_string().contains("s.ron:3:"), "{err}");
}

#[test]
fn unknown_field_is_an_error() {
    let msg = scenario_error("unknown", "sped_kmh: 1.0");
    assert!(
        msg.contains("sped_kmh") && msg.contains("speed_kmh"),
        "{msg}"
    );
}

#[test]
fn missing_required_field_is_an_error() {
    let path = write("missing", "s.ron", "Scenario(world: \"world.ron\")");
    let msg = load_scenario(&path).unwrap_err().to_string();
    assert!(msg.contains("track"), "{msg}");
}

#[test]
fn missing_world_file_shows_written_and_resolved_path() {
    let path = write(
        "noworld",
        "s.ron",
        &format!("Scenario(world: \"../nowhere/office.ron\", track: {TRACK})"),
    );
    let err = load_scenario(&path).unwrap_err();
    let msg = err.to_string();
    assert!(matches!(err, LoadError::WorldNotFound { .. }), "{msg}");
    assert!(
        msg.contains("\"../nowhere/office.ron\""),
        "as written: {msg}"
    );
    let resolved = path.parent().unwrap().join("../nowhere/office.ron");
    assert!(
        msg.contains(&resolved.display().to_string()),
        "as resolved: {msg}"
    );
}

#[test]
fn zero_world_size_is_an_error() {
    let msg = world_error(
        "size",
        "World(size: (0.0, 8.0), anchors: [(0.3, 0.3), (1.0, 0.3), (1.0, 1.0)])",
    );
    assert!(msg.contains("size.0") && msg.contains("> 0"), "{msg}");
}

#[test]
fn negative_radius_is_an_error() {
    let msg = world_error(
        "radius",
        "World(size: (12.0, 8.0), obstacles: [(shape: Circle(radius: -0.2), at: (6.0, 6.0), material: Plant)], anchors: [(0.3, 0.3), (11.7, 0.3), (11.7, 7.7)])",
    );
    assert!(
        msg.contains("obstacles[0].shape.radius") && msg.contains("-0.2"),
        "{msg}"
    );
}

#[test]
fn nan_speed_is_an_error() {
    let msg = scenario_error("nan", "speed_kmh: NaN");
    assert!(msg.contains("speed_kmh") && msg.contains("NaN"), "{msg}");
}

/// A negative seed is out of a whole number's range: the error names the field and value and
/// says what is allowed, not only the parser's "Integer is out of bounds".
#[test]
fn a_negative_seed_names_the_field_and_what_is_allowed() {
    let msg = scenario_error("negseed", "seed: -1");
    assert!(
        msg.contains("field `seed`: value -1")
            && msg.ends_with("allowed: a whole number, 0 or more, in its type's range"),
        "{msg}"
    );
}

/// Rates below the paper's 1 Hz are refused, fixed or as ASA's minimum: at 1e-9 Hz the
/// radar's power model (a + b·ln f) gave −1457 J of radar energy and a 5019 % saving.
#[test]
fn a_rate_below_one_hz_is_an_error() {
    for (tag, fields, field) in [
        (
            "rate0",
            "sensors: (uwb: (rate_hz: 0.0))",
            "sensors.uwb.rate_hz",
        ),
        (
            "rate-tiny",
            "sensors: (radar: (rate_hz: 1e-9))",
            "sensors.radar.rate_hz",
        ),
        (
            "asa-min",
            "asa: Some((radar: (min_hz: 0.5, gamma_hz: 16.0, max_hz: 130.0)))",
            "asa.radar.min_hz",
        ),
    ] {
        let msg = scenario_error(tag, fields);
        assert!(
            msg.contains(field) && msg.contains("allowed: 1 to"),
            "{msg}"
        );
    }
}

#[test]
fn speed_above_the_vehicle_maximum_says_so() {
    let msg = scenario_error("fast", "speed_kmh: 4.5");
    assert!(
        msg.contains("4.5") && msg.contains("maximum") && msg.contains('4'),
        "{msg}"
    );
}

#[test]
fn sensor_rate_above_the_part_maximum_is_an_error() {
    let msg = scenario_error("radarfast", "sensors: (radar: (rate_hz: 200.0))");
    assert!(msg.contains("AWR1843") && msg.contains("130"), "{msg}");
}

#[test]
fn fewer_than_three_anchors_is_an_error() {
    let msg = world_error(
        "anchors",
        "World(size: (12.0, 8.0), anchors: [(0.3, 0.3), (11.7, 0.3)])",
    );
    assert!(
        msg.contains("anchors") && msg.contains("at least 3"),
        "{msg}"
    );
}

#[test]
fn anchor_outside_the_world_is_an_error() {
    let msg = world_error(
        "anchorout",
        "World(size: (12.0, 8.0), anchors: [(0.3, 0.3), (11.7, 0.3), (12.5, 7.7)])",
    );
    assert!(msg.contains("anchors[2]") && msg.contains("12.5"), "{msg}");
}

#[test]
fn track_point_outside_the_world_is_an_error() {
    let path = write(
        "trackout",
        "s.ron",
        "Scenario(world: \"world.ron\", track: Straight(from: (1.5, 4.0), to: (13.0, 4.0)))",
    );
    let msg = load_scenario(&path).unwrap_err().to_string();
    assert!(msg.contains("track") && msg.contains("13.000"), "{msg}");
}

#[test]
fn asa_rates_out_of_order_are_an_error() {
    let msg = scenario_error(
        "asa",
        "asa: Some((uwb: (min_hz: 8.0, gamma_hz: 7.0, max_hz: 10.0)))",
    );
    assert!(
        msg.contains("asa.uwb") && msg.contains("min_hz < gamma_hz < max_hz"),
        "{msg}"
    );
}

#[test]
fn unknown_material_is_an_error() {
    let msg = world_error(
        "material",
        "World(size: (12.0, 8.0), obstacles: [(shape: Circle(radius: 0.2), at: (6.0, 6.0), material: Cheese)], anchors: [(0.3, 0.3), (11.7, 0.3), (11.7, 7.7)])",
    );
    assert!(msg.contains("Cheese") && msg.contains("Plant"), "{msg}");
}

#[test]
fn unknown_estimator_is_an_error() {
    let msg = scenario_error("estimator", "estimators: [Feel, Magic]");
    assert!(msg.contains("Magic") && msg.contains("ImuUwb"), "{msg}");
}

#[test]
fn empty_file_is_an_error() {
    let path = write("empty", "s.ron", "  // nothing here\n\n");
    assert!(matches!(
        check_file(&path, None, false),
        Err(LoadError::Empty { .. })
    ));
}

/// A file saved in another encoding (here Latin-1's "°" in a comment) is refused at its first
/// byte that is not UTF-8, by offset, rather than with the reader's bare "not valid UTF-8".
#[test]
fn a_file_that_is_not_utf8_names_the_first_bad_byte() {
    let path = write("latin1", "s.ron", "");
    std::fs::write(&path, b"// 90\xb0 turn\nScenario()").unwrap();
    let msg = check_file(&path, None, false).unwrap_err().to_string();
    assert!(
        msg.starts_with(&path.display().to_string())
            && msg.ends_with("field `file`: value a byte that is not UTF-8 at offset 5: allowed: a RON file in UTF-8"),
        "{msg}"
    );
}

#[test]
fn track_through_an_obstacle_names_the_place() {
    // The box at (6, 6) is 1 m square; a track at y = 6 runs through it.
    let path = write(
        "through",
        "s.ron",
        "Scenario(world: \"world.ron\", track: Straight(from: (1.5, 6.0), to: (10.5, 6.0)))",
    );
    let msg = load_scenario(&path).unwrap_err().to_string();
    assert!(
        msg.contains("obstacles[0]") && msg.contains("collisions_expected"),
        "{msg}"
    );
    // The vehicle's front reaches the box's left face (x = 5.5) when its reference point
    // is 0.18 m before it; the report is at the first 5 cm sample past that.
    assert!(msg.contains("(5.35, 6.00)"), "{msg}");
    let allowed = write(
        "through-ok",
        "s.ron",
        "Scenario(world: \"world.ron\", track: Straight(from: (1.5, 6.0), to: (10.5, 6.0)), collisions_expected: true)",
    );
    assert!(load_scenario(&allowed).is_ok());
}

#[test]
fn check_tells_world_from_scenario() {
    let world = write("check", "world2.ron", WORLD);
    assert!(
        check_file(&world, None, false)
            .unwrap()
            .starts_with("world \"w\"")
    );
    let scenario = write(
        "check",
        "s.ron",
        &format!("Scenario(world: \"world.ron\", track: {TRACK})"),
    );
    assert!(
        check_file(&scenario, None, false)
            .unwrap()
            .starts_with("scenario \"s\"")
    );
}

#[test]
fn regression_huge_race_radius_is_an_error_not_an_abort() {
    // Found by load_robust: a mutated radius of 1e12 m once built a polyline of 10¹⁴ points.
    let path = write(
        "hugeradius",
        "s.ron",
        "Scenario(world: \"world.ron\", track: Race(center: (6.0, 4.0), straight: 3.0, radius: 1e12))",
    );
    let msg = load_scenario(&path).unwrap_err().to_string();
    assert!(
        msg.contains("track") && msg.contains("inside the room"),
        "{msg}"
    );
}

#[test]
fn room_larger_than_an_indoor_world_is_an_error() {
    let msg = world_error(
        "hugeroom",
        "World(size: (1e9, 8.0), anchors: [(0.3, 0.3), (1.0, 0.3), (1.0, 1.0)])",
    );
    assert!(
        msg.contains("size.0") && msg.contains("at most 1000"),
        "{msg}"
    );
}

#[test]
fn physics_rate_must_be_an_allowed_divisor_of_1_khz() {
    let msg = scenario_error("physics", "physics_hz: 300.0");
    assert!(
        msg.contains("physics_hz") && msg.contains("250.0, 500.0, 1000.0"),
        "{msg}"
    );
}

#[test]
fn corner_radius_must_be_finite_and_positive() {
    for (tag, value) in [
        ("radius-neg", "-0.5"),
        ("radius-nan", "NaN"),
        ("radius-inf", "inf"),
        ("radius-zero", "0.0"),
    ] {
        let msg = scenario_error(tag, &format!("corner_radius_m: {value}"));
        assert!(
            msg.contains("corner_radius_m")
                && msg.contains(value.trim_end_matches(".0"))
                && msg.contains("> 0"),
            "{msg}"
        );
    }
}

#[test]
fn unknown_physics_stepping_names_the_choices() {
    let msg = scenario_error("stepping", "physics_stepping: Sometimes");
    assert!(
        msg.contains("Sometimes") && msg.contains("ContactAware") && msg.contains("EveryStep"),
        "{msg}"
    );
}

#[test]
fn measured_anchor_places_must_match_the_anchors_one_to_one() {
    let msg = world_error(
        "anchors-as-built",
        "World(size: (12.0, 8.0), anchors: [(0.3, 0.3), (11.7, 0.3), (11.7, 7.7)], anchors_as_built: Some([(0.3, 0.3), (11.7, 0.3)]))",
    );
    assert!(
        msg.contains("anchors_as_built") && msg.contains("2 places") && msg.contains("(3)"),
        "{msg}"
    );
    let msg = world_error(
        "anchors-as-built-outside",
        "World(size: (12.0, 8.0), anchors: [(0.3, 0.3), (11.7, 0.3), (11.7, 7.7)], anchors_as_built: Some([(0.3, 0.3), (11.7, 0.3), (12.5, 7.7)]))",
    );
    assert!(
        msg.contains("anchors_as_built[2]") && msg.contains("inside the room"),
        "{msg}"
    );
}

/// A `map` that names itself, or two worlds naming each other, is refused by name; it used to
/// be loaded without end until the stack overflowed.
#[test]
fn a_map_that_names_a_map_is_refused_before_it_is_loaded() {
    let with_map =
        |map: &str| WORLD.replacen("anchors:", &format!("map: Some(\"{map}\"), anchors:"), 1);
    let own = world_error("map-self", &with_map("w2.ron"));
    assert!(
        own.contains("field `map`") && own.contains("names a map of its own"),
        "{own}"
    );
    let path = write("map-pair", "a.ron", &with_map("b.ron"));
    std::fs::write(path.with_file_name("b.ron"), with_map("a.ron")).unwrap();
    let pair = load_world(&path).unwrap_err().to_string();
    assert!(
        pair.contains("a.ron") && pair.contains("names a map of its own"),
        "{pair}"
    );
}

/// The map is the plan of the same site: its anchors are this world's surveyed places, each
/// one; a map whose anchor stands elsewhere is refused, naming the anchor and both places.
#[test]
fn a_map_with_its_anchors_elsewhere_is_refused() {
    let path = write(
        "map-anchors",
        "plan.ron",
        &WORLD.replace("(11.7, 7.7)", "(5.0, 7.7)"),
    );
    let world = WORLD.replacen("anchors:", "map: Some(\"plan.ron\"), anchors:", 1);
    std::fs::write(path.with_file_name("w3.ron"), world).unwrap();
    let msg = load_world(&path.with_file_name("w3.ron"))
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("field `map`")
            && msg.contains("anchors[2] at (5, 7.7)")
            && msg.contains("world's (11.7, 7.7)"),
        "{msg}"
    );
}

/// Values that are finite but cannot be meant are refused by name: an obstacle turned by
/// 10³⁰⁰° (its f32 collider's angle became NaN, so physics and sensors disagreed), a drive of
/// 4·10⁹ laps (the run never ended), a calibration standstill of 10¹⁵ s.
#[test]
fn values_beyond_any_use_are_errors() {
    let turned = WORLD.replace("at: (6.0, 6.0),", "at: (6.0, 6.0), angle_deg: 1e300,");
    assert_ne!(turned, WORLD);
    let msg = world_error("angle", &turned);
    assert!(
        msg.contains("obstacles[0].angle_deg") && msg.contains("360"),
        "{msg}"
    );
    let race = "Race(center: (6.0, 4.0), straight: 3.0, radius: 1.2)";
    let text = format!("Scenario(world: \"world.ron\", track: {race}, laps: 4294967295)");
    let path = write("laps", "s.ron", &text);
    let msg = load_scenario(&path).unwrap_err().to_string();
    assert!(
        msg.contains("field `laps`") && msg.contains("100000 m"),
        "{msg}"
    );
    let msg = scenario_error("calibration", "calibration_s: 1e15");
    assert!(
        msg.contains("calibration_s") && msg.contains("3600"),
        "{msg}"
    );
    // A latency of u64::MAX µs wrapped the fix's arrival round to before its measurement; a
    // tag at −1000 °C is below absolute zero and the DW1000's −40 °C.
    for (tag, fields, field) in [
        (
            "latency",
            "sensors: (radar: (latency_us: 18446744073709551615))",
            "latency_us",
        ),
        (
            "cold",
            "sensors: (uwb: (temperature_c: -1000.0))",
            "temperature_c",
        ),
    ] {
        let msg = scenario_error(tag, fields);
        assert!(
            msg.contains(field) && msg.contains("allowed"),
            "{tag}: {msg}"
        );
    }
}

/// `feel check --site` of a scenario built exactly to plan is refused: it used to print the
/// deviations of a site that the scenario's runs never have.
#[test]
fn a_site_of_a_scenario_built_to_plan_is_an_error() {
    let text = format!("Scenario(world: \"world.ron\", track: {TRACK}, as_built: None)");
    let path = write("check-plain-site", "s.ron", &text);
    assert!(check_file(&path, None, false).is_ok());
    let msg = check_file(&path, Some(3), false).unwrap_err().to_string();
    assert!(
        msg.contains("field `as_built`") && msg.contains("--site"),
        "{msg}"
    );
}

/// Anchors on one line (or at one place) give no 2D fix: refused by name. They used to load,
/// and the location engine then gave no fix at all (FEEL ran as IMU-radar).
#[test]
fn anchors_on_one_line_are_an_error() {
    let anchors = "anchors: [(0.3, 0.3), (11.7, 0.3), (11.7, 7.7), (0.3, 7.7)]";
    assert!(WORLD.contains(anchors));
    for (tag, placed) in [
        (
            "collinear",
            "anchors: [(0.3, 0.3), (5.0, 0.3), (11.7, 0.3)]",
        ),
        (
            "coincident",
            "anchors: [(0.3, 0.3), (0.3, 0.3), (0.3, 0.3), (0.3, 0.3)]",
        ),
        // 2 cm off the line: within the 3 cm survey error of it.
        ("nearly", "anchors: [(0.3, 0.3), (5.0, 0.32), (11.7, 0.3)]"),
    ] {
        let msg = world_error(tag, &WORLD.replace(anchors, placed));
        assert!(
            msg.contains("field `anchors`") && msg.contains("one line"),
            "{tag}: {msg}"
        );
    }
    let spread = WORLD.replace(anchors, "anchors: [(0.3, 0.3), (5.0, 0.34), (11.7, 0.3)]");
    let path = write("spread", "w2.ron", &spread);
    assert!(load_world(&path).is_ok());
}

/// A value of the wrong type names its field and value beside the parser's words (it used to
/// say only `7:10: Expected integer`), and a byte-order mark before the text is skipped.
#[test]
fn a_value_of_the_wrong_type_names_its_field_and_value() {
    let text = format!(
        "Scenario(\n  world: \"world.ron\", // note: the world\n  track: {TRACK},\n  seed: \"abc\",\n)"
    );
    let path = write("wrong-type", "s.ron", &text);
    let msg = load_scenario(&path).unwrap_err().to_string();
    assert!(
        msg.contains("s.ron:4:") && msg.contains("field `seed`: value \"abc\""),
        "{msg}"
    );
    let fraction = text.replace("\"abc\"", "1.5");
    let path = write("fraction", "s.ron", &fraction);
    let msg = load_scenario(&path).unwrap_err().to_string();
    assert!(msg.contains("field `seed`: value 1.5"), "{msg}");
    let good = text.replace("\"abc\"", "7");
    let path = write("bom", "s.ron", &format!("\u{feff}{good}"));
    assert_eq!(load_scenario(&path).unwrap().seed, 7);
}

/// An object must fit in the room as a whole, not only its place: a polygon 100 m across at
/// (6, 6) and a 3 m circle at (1, 7) used to load, standing far outside the walls.
#[test]
fn an_object_reaching_out_of_the_room_is_an_error() {
    let placed = "(shape: Box(size: (1.0, 1.0)), at: (6.0, 6.0), material: Wood)";
    assert!(WORLD.contains(placed));
    for (tag, object) in [
        (
            "polygon",
            "(shape: Polygon(points: [(0.0, 0.0), (100.0, 0.0), (0.0, 100.0)]), at: (6.0, 6.0), material: Wood)",
        ),
        (
            "circle",
            "(shape: Circle(radius: 3.0), at: (1.0, 7.0), material: Plant)",
        ),
        // Turned by 45°, a 3 m box at 1.5 m from a wall reaches 2.1 m: 0.6 m out.
        (
            "turned",
            "(shape: Box(size: (3.0, 3.0)), at: (1.5, 4.0), angle_deg: 45.0, material: Wood)",
        ),
    ] {
        let msg = world_error(tag, &WORLD.replace(placed, object));
        assert!(
            msg.contains("obstacles[0].shape") && msg.contains("inside the room"),
            "{tag}: {msg}"
        );
    }
}

/// A cart must fit in the room: 100 m × 100 m in a 12 × 8 m room loaded, and its run then
/// failed on the road ("track not completed").
#[test]
fn a_cart_larger_than_the_room_is_an_error() {
    let cart = |size: &str| {
        format!("movers: [Cart(path: [(2.0, 1.0), (10.0, 1.0)], size: {size}, speed_mps: 1.0)]")
    };
    let msg = scenario_error("big-cart", &cart("(100.0, 100.0)"));
    assert!(
        msg.contains("movers[0].size") && msg.contains("fits in the room"),
        "{msg}"
    );
    // Longer than the room is high, but along its length: it fits.
    let text = format!(
        "Scenario(world: \"world.ron\", track: {TRACK}, {})",
        cart("(9.0, 1.0)")
    );
    let path = write("long-cart", "s.ron", &text);
    assert!(load_scenario(&path).is_ok());
}

/// Values inside an explicit `Some(...)` name their line: a world's `anchors_as_built:
/// Some([...])` entry and its `clutter: Some(Clutter(count: ...))` had none (the search for
/// the field's line stopped at the `Some`).
#[test]
fn a_bad_value_inside_some_names_its_line() {
    let anchors =
        "World(\n    size: (12.0, 8.0),\n    anchors: [(0.3, 0.3), (11.7, 0.3), (11.7, 7.7)],\n";
    let msg = world_error(
        "as-built-line",
        &format!(
            "{anchors}    anchors_as_built: Some([\n        (0.3, 0.3),\n        (11.7, 0.3),\n        (12.5, 7.7),\n    ]),\n)"
        ),
    );
    assert!(
        msg.contains(
            "w2.ron:7: field `anchors_as_built[2]`: value (12.5, 7.7): allowed: inside the room"
        ),
        "{msg}"
    );
    let msg = world_error(
        "clutter-line",
        &format!(
            "{anchors}    clutter: Some(Clutter(\n        clear_of_track_m: 0.3,\n        count: 5000,\n    )),\n)"
        ),
    );
    assert!(
        msg.contains("w2.ron:6: field `clutter.count`: value 5000: allowed: at most 1000"),
        "{msg}"
    );
}

/// Clutter that a scenario cannot place clear of its track is an error of the world's
/// `clutter.count`, on its line (it had none).
#[test]
fn clutter_that_cannot_be_placed_names_its_line_in_the_world() {
    let path = write(
        "clutter-placed",
        "s.ron",
        &format!("Scenario(world: \"world.ron\", track: {TRACK})"),
    );
    let world = WORLD.replacen(
        "anchors:",
        "\n    clutter: Some(Clutter(count: 1000)),\n    anchors:",
        1,
    );
    std::fs::write(path.with_file_name("world.ron"), world).unwrap();
    let msg = load_scenario(&path).unwrap_err().to_string();
    assert!(
        msg.contains("world.ron:2: field `clutter.count`: value 1000: placed"),
        "{msg}"
    );
}

/// An NLOS burst only lengthens the path: a negative bias, or one longer than any DW1000
/// link, is refused on its line.
#[test]
fn an_nlos_burst_bias_is_between_zero_and_the_longest_link() {
    for (tag, bias) in [("nlos-negative", "-0.4"), ("nlos-huge", "1e9")] {
        let text = format!(
            "Scenario(world: \"world.ron\", track: {TRACK},\n  faults: [\n    NlosBurst(anchor: 2, from_s: 1.0, to_s: 2.0, bias_m: {bias}),\n  ],\n)"
        );
        let path = write(tag, "s.ron", &text);
        let msg = load_scenario(&path).unwrap_err().to_string();
        let value: f64 = bias.parse().unwrap();
        assert!(
            msg.contains(&format!(
                "s.ron:3: field `faults[0].bias_m`: value {value}: allowed: 0 to 290 m"
            )),
            "{tag}: {msg}"
        );
    }
    let text = format!(
        "Scenario(world: \"world.ron\", track: {TRACK}, faults: [NlosBurst(anchor: 2, from_s: 1.0, to_s: 2.0, bias_m: 0.4)])"
    );
    assert!(load_scenario(&write("nlos-ok", "s.ron", &text)).is_ok());
}

/// A UWB parameter out of its physical bounds is refused on its line with the sensor's
/// reason: a clock offset beyond any crystal's, an EIRP a UWB transmitter cannot give. A
/// huge value is shown in exponent form.
#[test]
fn uwb_clock_offset_and_eirp_are_physically_bounded() {
    for (field, value) in [
        ("clock_offset_ppm", "1000.0"),
        ("clock_offset_ppm", "-0.1"),
        ("tx_eirp_dbm", "30.0"),
        ("tx_eirp_dbm", "-200.0"),
        // Shown as written, not as 301 digits.
        ("tx_eirp_dbm", "1e300"),
    ] {
        let text = format!(
            "Scenario(world: \"world.ron\", track: {TRACK},\n  sensors: (uwb: ({field}: {value})),\n)"
        );
        let path = write(&format!("uwb-{field}{value}"), "s.ron", &text);
        let msg = load_scenario(&path).unwrap_err().to_string();
        let shown = value.trim_end_matches(".0");
        assert!(
            msg.contains("s.ron:2:")
                && msg.contains(&format!(
                    "field `sensors.uwb.{field}`: value {shown}: allowed"
                )),
            "{field} {value}: {msg}"
        );
    }
}

/// A lap shorter than the vehicle is refused: an oval of 0.1 mm straights and radius (a lap
/// of 2·0.0001 + 2π·0.0001 = 0.00083 m) used to "complete" at t = 0 with every RMSE 0.00.
/// One just longer than the 0.30 m vehicle loads.
#[test]
fn a_lap_shorter_than_the_vehicle_is_an_error() {
    let race = |straight: f64, radius: f64| {
        format!(
            "Scenario(world: \"world.ron\", track: Race(center: (6.0, 3.0), straight: {straight}, radius: {radius}))"
        )
    };
    let path = write("tiny-race", "s.ron", &race(0.0001, 0.0001));
    let msg = load_scenario(&path).unwrap_err().to_string();
    assert!(
        msg.contains("field `track`: value a lap of 0.0008 m: allowed: a lap at least as long as the vehicle (0.3 m)"),
        "{msg}"
    );
    // 2·0.1 + 2π·0.02 = 0.326 m.
    assert!(load_scenario(&write("short-race", "s.ron", &race(0.1, 0.02))).is_ok());
}

/// A misspelt field or name is answered with the one it most likely meant, after the list of
/// those allowed; a name near none of them gets the list alone.
#[test]
fn a_misspelt_field_or_name_suggests_the_nearest() {
    for (i, (fields, near)) in [
        ("sped_kmh: 4.0", Some("speed_kmh")),
        ("estimators: [Feel, ImuUbw]", Some("ImuUwb")),
        // Inside a parameter override, read by its own parser.
        ("sensors: (uwb: (prf: Mhz65))", Some("Mhz64")),
        // 46 is as near 16 as 64: no guess.
        ("sensors: (uwb: (prf: Mhz46))", None),
        ("colour: 4.0", None),
    ]
    .into_iter()
    .enumerate()
    {
        let msg = scenario_error(&format!("near-{i}"), fields);
        match near {
            Some(n) => assert!(msg.ends_with(&format!("; did you mean `{n}`?")), "{msg}"),
            None => assert!(!msg.contains("did you mean"), "{msg}"),
        }
    }
}
