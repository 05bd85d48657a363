//! `feel import ros-map` on maps made here: a room with a pillar, a 2 × 2 post, an unknown
//! pocket and three specks inside a wide unknown border, written as P5 (8 and 16 bit), P2
//! and PNG in every mode and both negate settings. The walls come back within one cell of
//! the drawn outlines, the specks are counted, the border is cropped, the origin and the
//! regions land in the map frame; and a closed-loop run drives around the pillar of an
//! imported room.

#![allow(clippy::unwrap_used, reason = "tests fail loudly on unexpected errors")]

use std::path::{Path, PathBuf};

use feel_sensors::Material;
use feel_sim::site::import::ros_map::{RosMapOptions, UnknownAs, import_ros_map};
use feel_sim::site::spec::MaterialSpec;
use feel_sim::{Shape, World, load_scenario, load_world};

/// Cell states of a test map.
#[derive(Clone, Copy, PartialEq)]
enum Cell {
    Free,
    Occupied,
    Unknown,
}

/// A rectangle of image cells: columns [c0, c1), rows [r0, r1) counted from the top.
#[derive(Clone, Copy)]
struct Cells {
    c0: usize,
    c1: usize,
    r0: usize,
    r1: usize,
}

/// A test map: its cells, row 0 at the top.
struct Map {
    width: usize,
    height: usize,
    cells: Vec<Cell>,
}

impl Map {
    fn fill(&mut self, r: Cells, cell: Cell) {
        for row in r.r0..r.r1 {
            for col in r.c0..r.c1 {
                self.cells[row * self.width + col] = cell;
            }
        }
    }
}

const RES: f64 = 0.05;
const BORDER: usize = 40;
/// The known part: 120 × 80 cells (6 × 4 m) inside a 40-cell unknown border.
const KNOWN: Cells = Cells {
    c0: BORDER,
    c1: BORDER + 120,
    r0: BORDER,
    r1: BORDER + 80,
};
const PILLAR: Cells = Cells {
    c0: BORDER + 56,
    c1: BORDER + 64,
    r0: BORDER + 36,
    r1: BORDER + 44,
};
const POST: Cells = Cells {
    c0: BORDER + 20,
    c1: BORDER + 22,
    r0: BORDER + 20,
    r1: BORDER + 22,
};
const POCKET: Cells = Cells {
    c0: BORDER + 90,
    c1: BORDER + 95,
    r0: BORDER + 55,
    r1: BORDER + 60,
};

/// Specks of 1, 2 and 3 cells (dropped by the default of 4).
const SPECKS: [Cells; 3] = [
    Cells {
        c0: BORDER + 70,
        c1: BORDER + 71,
        r0: BORDER + 10,
        r1: BORDER + 11,
    },
    Cells {
        c0: BORDER + 30,
        c1: BORDER + 32,
        r0: BORDER + 60,
        r1: BORDER + 61,
    },
    Cells {
        c0: BORDER + 100,
        c1: BORDER + 101,
        r0: BORDER + 20,
        r1: BORDER + 23,
    },
];

/// The room: a 2-cell wall around the known area, the pillar, the post (4 cells: kept),
/// the pocket of unknown cells, and specks of 1, 2 and 3 cells.
fn room_map() -> Map {
    let (width, height) = (KNOWN.c1 + BORDER, KNOWN.r1 + BORDER);
    let mut map = Map {
        width,
        height,
        cells: vec![Cell::Unknown; width * height],
    };
    map.fill(KNOWN, Cell::Occupied);
    map.fill(
        Cells {
            c0: KNOWN.c0 + 2,
            c1: KNOWN.c1 - 2,
            r0: KNOWN.r0 + 2,
            r1: KNOWN.r1 - 2,
        },
        Cell::Free,
    );
    map.fill(PILLAR, Cell::Occupied);
    map.fill(POST, Cell::Occupied);
    map.fill(POCKET, Cell::Unknown);
    for speck in SPECKS {
        map.fill(speck, Cell::Occupied);
    }
    map
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Mode {
    Trinary,
    Scale,
    Raw,
}

#[derive(Clone, Copy, Debug)]
enum Format {
    P5,
    P5Wide,
    P2,
    Png,
}

/// Grey level of a cell, 0–255: map_server's p = (255 − x)/255, or x/255 negated; raw
/// mode writes the occupancy in per cent and 255 for unknown.
fn grey(cell: Cell, mode: Mode, negate: bool) -> u8 {
    match (mode, cell) {
        (Mode::Raw, Cell::Free) => 0,
        (Mode::Raw, Cell::Occupied) => 100,
        (Mode::Raw, Cell::Unknown) => 255,
        (_, Cell::Unknown) => 128,
        (_, Cell::Occupied) => {
            if negate {
                255
            } else {
                0
            }
        }
        (_, Cell::Free) => {
            if negate {
                1
            } else {
                254
            }
        }
    }
}

fn png_bytes(width: usize, height: usize, grey_alpha: &[[u8; 2]]) -> Vec<u8> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, width as u32, height as u32);
        enc.set_color(png::ColorType::GrayscaleAlpha);
        enc.set_depth(png::BitDepth::Eight);
        let mut w = enc.write_header().unwrap();
        w.write_image_data(grey_alpha.as_flattened()).unwrap();
    }
    out
}

/// The image file's bytes. In scale mode a PNG marks unknown cells by transparency (a
/// free grey level under alpha 0), as map_server documents.
fn image_bytes(map: &Map, mode: Mode, negate: bool, format: Format) -> Vec<u8> {
    let levels: Vec<u8> = map.cells.iter().map(|&c| grey(c, mode, negate)).collect();
    let (w, h) = (map.width, map.height);
    match format {
        Format::P5 => {
            let mut out = format!("P5\n# CREATOR: test\n{w} {h}\n255\n").into_bytes();
            out.extend(&levels);
            out
        }
        Format::P5Wide => {
            let mut out = format!("P5 {w}\n{h} # sixteen bits\n65535\n").into_bytes();
            for &v in &levels {
                out.extend((u16::from(v) * 257).to_be_bytes());
            }
            out
        }
        Format::P2 => {
            let mut out = format!("P2\n# ascii\n{w} {h}\n255\n");
            for row in levels.chunks(w) {
                let row: Vec<String> = row.iter().map(u8::to_string).collect();
                out.push_str(&row.join(" "));
                out.push_str("\n# a comment between rows\n");
            }
            out.into_bytes()
        }
        Format::Png => {
            let px: Vec<[u8; 2]> = map
                .cells
                .iter()
                .zip(&levels)
                .map(|(&c, &v)| {
                    if mode == Mode::Scale && c == Cell::Unknown {
                        [grey(Cell::Free, mode, negate), 0]
                    } else {
                        [v, 255]
                    }
                })
                .collect();
            png_bytes(w, h, &px)
        }
    }
}

fn dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("feel-import-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Writes the map's YAML and image into `dir` and returns the YAML's path.
fn write_map(dir: &Path, image: &[u8], yaml_fields: &str) -> PathBuf {
    std::fs::write(dir.join("map.img"), image).unwrap();
    let yaml = dir.join("map.yaml");
    std::fs::write(
        &yaml,
        format!("image: map.img # relative to this file\nresolution: {RES}\n{yaml_fields}\n"),
    )
    .unwrap();
    yaml
}

/// Imports, writes the world beside the map and loads it.
fn import(yaml: &Path, options: &RosMapOptions) -> (World, usize, Vec<String>) {
    let imported = import_ros_map(yaml, options).unwrap_or_else(|e| panic!("{e}"));
    let out = yaml.with_file_name("site.ron");
    std::fs::write(&out, &imported.ron).unwrap();
    let world = load_world(&out).unwrap_or_else(|e| panic!("{e}\n{}", imported.ron));
    (world, imported.specks_dropped, imported.notes)
}

/// World rectangle (x0, y0, x1, y1) of image cells, with `margin` around the known crop.
fn world_rect(r: Cells, margin: f64) -> (f64, f64, f64, f64) {
    let x = |c: usize| margin + (c - KNOWN.c0) as f64 * RES;
    let y = |row: usize| margin + (KNOWN.r1 - row) as f64 * RES;
    (x(r.c0), y(r.r1), x(r.c1), y(r.r0))
}

/// Distance from `p` to the outline of the rectangle.
fn to_outline(p: (f64, f64), (x0, y0, x1, y1): (f64, f64, f64, f64)) -> f64 {
    let inside = (x0..=x1).contains(&p.0) && (y0..=y1).contains(&p.1);
    let dx = (x0 - p.0).max(p.0 - x1).max(0.0);
    let dy = (y0 - p.1).max(p.1 - y1).max(0.0);
    if inside {
        (p.0 - x0).min(x1 - p.0).min(p.1 - y0).min(y1 - p.1)
    } else {
        dx.hypot(dy)
    }
}

/// A wall as its two ends and its material.
type WallEnds = ((f64, f64), (f64, f64), Material);

fn walls(world: &World) -> Vec<WallEnds> {
    world
        .obstacles
        .iter()
        .map(|o| match o.shape {
            Shape::Wall { to } => ((o.at.x, o.at.y), (to.x, to.y), o.material),
            ref s => panic!("a ROS import makes walls only, not a {}", s.kind_name()),
        })
        .collect()
}

/// Every wall end lies within one cell of an expected outline, and every expected
/// outline's corners are wall ends within one cell.
fn assert_outlines(world: &World, outlines: &[(f64, f64, f64, f64)], what: &str) {
    let ends: Vec<(f64, f64)> = walls(world).iter().flat_map(|&(a, b, _)| [a, b]).collect();
    for &p in &ends {
        let d = outlines
            .iter()
            .map(|&r| to_outline(p, r))
            .fold(f64::INFINITY, f64::min);
        assert!(
            d <= RES + 1e-9,
            "{what}: wall end {p:?} is {d} m from every outline"
        );
    }
    for &(x0, y0, x1, y1) in outlines {
        for corner in [(x0, y0), (x1, y0), (x1, y1), (x0, y1)] {
            let near = ends
                .iter()
                .any(|e| (e.0 - corner.0).hypot(e.1 - corner.1) <= RES + 1e-9);
            assert!(near, "{what}: no wall end near the corner {corner:?}");
        }
    }
}

fn expected_outlines(margin: f64, pocket: bool) -> Vec<(f64, f64, f64, f64)> {
    let inner = Cells {
        c0: KNOWN.c0 + 2,
        c1: KNOWN.c1 - 2,
        r0: KNOWN.r0 + 2,
        r1: KNOWN.r1 - 2,
    };
    let mut out: Vec<_> = [KNOWN, inner, PILLAR, POST]
        .iter()
        .map(|&r| world_rect(r, margin))
        .collect();
    if pocket {
        out.push(world_rect(POCKET, margin));
    }
    out
}

#[test]
fn import_every_mode_negate_and_format_gives_the_room_within_one_cell() {
    let map = room_map();
    let options = RosMapOptions::default();
    let formats = [Format::P5, Format::P5Wide, Format::P2, Format::Png];
    for mode in [Mode::Trinary, Mode::Scale, Mode::Raw] {
        for negate in [false, true] {
            for format in formats {
                let what = format!("{mode:?}, negate {negate}, {format:?}");
                let d = dir(&format!("{mode:?}-{negate}-{format:?}"));
                let image = image_bytes(&map, mode, negate, format);
                let fields = format!(
                    "origin: [0.0, 0.0, 0.0]\nnegate: {}\noccupied_thresh: 0.65\nfree_thresh: 0.196\nmode: {}",
                    u8::from(negate),
                    format!("{mode:?}").to_lowercase()
                );
                let (world, specks, _) = import(&write_map(&d, &image, &fields), &options);
                // 40 unknown cells on every side cropped away; 0.5 m of margin added.
                assert_eq!(world.size_m, (7.0, 5.0), "{what}");
                assert_eq!(specks, 3, "{what}");
                assert!(world.anchors.is_empty(), "{what}");
                // Each rectangle comes back as one loop of four walls.
                assert_eq!(world.obstacles.len(), 5 * 4, "{what}");
                assert_outlines(&world, &expected_outlines(0.5, true), &what);
            }
        }
    }
}

#[test]
fn import_unknown_cells_as_free_leave_the_pocket_out() {
    let d = dir("unknown-free");
    let image = image_bytes(&room_map(), Mode::Trinary, false, Format::P5);
    let yaml = write_map(&d, &image, "origin: [0.0, 0.0, 0.0]");
    let options = RosMapOptions {
        unknown: UnknownAs::Free,
        min_speck_cells: 1,
        ..RosMapOptions::default()
    };
    let (world, specks, _) = import(&yaml, &options);
    assert_eq!(specks, 0);
    // Four rectangles and three kept specks of four walls each.
    assert_eq!(world.obstacles.len(), (4 + 3) * 4);
    let mut outlines = expected_outlines(0.5, false);
    outlines.extend(SPECKS.iter().map(|&r| world_rect(r, 0.5)));
    assert_outlines(&world, &outlines, "unknown as free");
    let pocket = world_rect(POCKET, 0.5);
    let ends: Vec<_> = walls(&world).iter().flat_map(|&(a, b, _)| [a, b]).collect();
    assert!(
        ends.iter().all(|&p| to_outline(p, pocket) > RES),
        "the unknown pocket is floor"
    );
}

#[test]
fn import_non_zero_origin_places_regions_in_the_map_frame() {
    let d = dir("origin");
    let image = image_bytes(&room_map(), Mode::Trinary, false, Format::P5);
    let (ox, oy) = (-12.5, 3.25);
    let yaml = write_map(&d, &image, &format!("origin: [{ox}, {oy}, 0.0]"));
    // The pillar in the map frame: image column c is x = ox + c·res, image row r (top) is
    // y = oy + (height − r)·res at its top edge.
    let height = room_map().height;
    let px = |c: usize| ox + c as f64 * RES;
    let py = |r: usize| oy + (height - r) as f64 * RES;
    let region = format!(
        "{},{},{},{}=Metal",
        px(PILLAR.c0) - 0.01,
        py(PILLAR.r1) - 0.01,
        px(PILLAR.c1) + 0.01,
        py(PILLAR.r0) + 0.01
    );
    let options = RosMapOptions {
        regions: vec![region.parse().unwrap()],
        material: "Drywall".parse::<MaterialSpec>().unwrap(),
        ..RosMapOptions::default()
    };
    let (world, _, notes) = import(&yaml, &options);
    let pillar = world_rect(PILLAR, 0.5);
    for (a, b, material) in walls(&world) {
        let mid = (f64::midpoint(a.0, b.0), f64::midpoint(a.1, b.1));
        let on_pillar = to_outline(mid, pillar) < 1e-9;
        let expected = if on_pillar {
            Material::Metal
        } else {
            Material::Drywall
        };
        assert_eq!(material, expected, "wall {a:?}–{b:?}");
    }
    // The note gives the map frame of a world point: X = x + (ox + c0·res − margin).
    let dx = ox + KNOWN.c0 as f64 * RES - 0.5;
    let dy = oy + (height - KNOWN.r1) as f64 * RES - 0.5;
    let expected = format!("map frame (X, Y) = (x − {:.4}, y + {:.4})", dx.abs(), dy);
    assert!(
        notes.iter().any(|n| n.starts_with(&expected)),
        "{expected} in {notes:?}"
    );
}

#[test]
fn import_errors_name_the_file_line_and_value() {
    let d = dir("errors");
    let image = image_bytes(&room_map(), Mode::Trinary, false, Format::P5);
    let cases = [
        ("origin: [0.0, 0.0]", "map.yaml:3", "origin"),
        ("origin: [0, 0, 0]\nnegate: maybe", "map.yaml:4", "negate"),
        (
            "origin: [0, 0, 0]\nmode: fuzzy",
            "map.yaml:4",
            "trinary, scale or raw",
        ),
        (
            "origin: [0, 0, 0]\nfree_thresh: 0.9",
            "map.yaml:4",
            "free_thresh ≤ occupied_thresh",
        ),
        ("  origin: [0, 0, 0]", "map.yaml:3", "indented"),
        ("negate: 0", "map.yaml", "`origin`"),
    ];
    for (fields, place, what) in cases {
        let yaml = write_map(&d, &image, fields);
        let msg = import_ros_map(&yaml, &RosMapOptions::default())
            .unwrap_err()
            .to_string();
        assert!(msg.contains(place) && msg.contains(what), "{fields}: {msg}");
    }
    let bad_pgm = [
        (&b"P5\n10 x\n255\n"[..], "map.img:2", "height"),
        // The raster is reported at the line of the maximum value that precedes it.
        (b"P5\n# c\n2 2\n255\n\x00\x01\x02", "map.img:4", "raster"),
        (
            b"P2\n2 2\n9\n0 1\n2 10\n",
            "map.img:5",
            "at most the maximum value 9",
        ),
        (b"GIF89a", "map.img", "PGM (P2 or P5) or PNG"),
        // The magic number run into the width is no P5 of width 5.
        (
            b"P55 5\n255\n",
            "map.img:1:",
            "PGM magic number: value \"P55\"",
        ),
        // The size at its own line, not the maximum value's after it.
        (
            b"P5\n# c\n0 3\n255\n",
            "map.img:3:",
            "PGM size: value 0 × 3",
        ),
        (
            b"P2\n100000\n100000\n# c\n255\n",
            "map.img:3:",
            "PGM size: value 100000 × 100000",
        ),
    ];
    for (bytes, place, what) in bad_pgm {
        let yaml = write_map(&d, bytes, "origin: [0, 0, 0]");
        let msg = import_ros_map(&yaml, &RosMapOptions::default())
            .unwrap_err()
            .to_string();
        assert!(msg.contains(place) && msg.contains(what), "{msg}");
    }
    // A binary file given as the YAML, and a control character in one: the first says where
    // the text stops being UTF-8, the second shows the line escaped, not raw to the terminal.
    let yaml = d.join("binary.yaml");
    std::fs::write(&yaml, b"image: map.img\n\xff\xfe\x00garbage").unwrap();
    let msg = import_ros_map(&yaml, &RosMapOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("binary.yaml")
            && msg.ends_with("a byte that is not UTF-8 at offset 15: allowed: a map YAML in UTF-8"),
        "{msg}"
    );
    std::fs::write(&yaml, b"image: map.img\n\x01 garbage\n").unwrap();
    let msg = import_ros_map(&yaml, &RosMapOptions::default())
        .unwrap_err()
        .to_string();
    assert!(msg.contains("binary.yaml:2: \"\\u{1} garbage\""), "{msg}");
    let all_unknown = write_map(&d, b"P2 2 1 255 128 128", "origin: [0, 0, 0]");
    let msg = import_ros_map(&all_unknown, &RosMapOptions::default())
        .unwrap_err()
        .to_string();
    assert!(msg.contains("every one unknown"), "{msg}");
}

/// An 8 × 6 m room with a 2-cell wall and a 0.6 m pillar in its middle, imported into the
/// folder `tag`: the world file's text, anchors not yet placed. The room spans 0.5 m +
/// (0, 0)–(8, 6): the map origin (−4, −3) lands at (0.5, 0.5).
fn pillar_room(tag: &str) -> (PathBuf, String) {
    let (w, h) = (160, 120);
    let mut map = Map {
        width: w,
        height: h,
        cells: vec![Cell::Occupied; w * h],
    };
    map.fill(
        Cells {
            c0: 2,
            c1: w - 2,
            r0: 2,
            r1: h - 2,
        },
        Cell::Free,
    );
    map.fill(
        Cells {
            c0: 74,
            c1: 86,
            r0: 54,
            r1: 66,
        },
        Cell::Occupied,
    );
    let d = dir(tag);
    let image = image_bytes(&map, Mode::Trinary, false, Format::P5);
    let yaml = write_map(&d, &image, "origin: [-4.0, -3.0, 0.0]");
    let imported = import_ros_map(&yaml, &RosMapOptions::default()).unwrap();
    (d, imported.ron)
}

/// The lap around the pillar, a closed `Path`, on the world file `world`.
const PILLAR_LAP: &str = "track: Path(points: [(2.5, 2.0), (6.5, 2.0), (6.5, 5.0), (2.5, 5.0)], closed: true), \
     corner_radius_m: 0.5, speed_kmh: 4.0, laps: 1, calibration_s: 0.0, control: Estimate";

/// Drives the lap once in closed loop on `world` (in `d`): it completes with no collision.
fn drive_pillar_lap(d: &Path, world: &str) {
    let scenario = d.join("lap.ron");
    std::fs::write(
        &scenario,
        format!("Scenario(world: \"{world}\", {PILLAR_LAP})"),
    )
    .unwrap();
    let scenario = load_scenario(&scenario).unwrap_or_else(|e| panic!("{e}"));
    let outcome = feel_sim::run::run(&scenario, &mut []).unwrap();
    // One lap of the rounded 4 × 3 m rectangle, 13.1 m, takes 11.8 s at 4 km/h.
    assert!(
        outcome.summary.sim_time_s > 11.0,
        "{}",
        outcome.summary.sim_time_s
    );
    assert_eq!(outcome.summary.collisions, 0);
    assert!(outcome.summary.track_completed, "{:?}", outcome.failure);
    assert!(outcome.failure.is_none(), "{:?}", outcome.failure);
}

/// The pillar room with anchors in its corners; the lap around the pillar driven once at
/// 4 km/h in closed loop.
#[test]
fn import_closed_loop_run_around_the_pillar_of_an_imported_room() {
    let (d, ron) = pillar_room("closed-loop");
    let anchored = ron.replace(
        "anchors: []",
        "anchors: [(0.9, 0.9), (8.1, 0.9), (8.1, 6.1), (0.9, 6.1)]",
    );
    std::fs::write(d.join("room.ron"), anchored).unwrap();
    drive_pillar_lap(&d, "room.ron");
}

/// The pillar room as imported, no anchors; four anchors planned along the lap (the
/// scenario's track read from a file whose world has none yet), written into a copy of the
/// world file; the lap driven on the copy in closed loop.
#[test]
fn import_closed_loop_run_with_planned_anchors_completes_without_collision() {
    use feel_sim::study::anchors::{
        CANDIDATE_SPACING_M, STANDOFF_M, TRACK_STEP_M, candidates, plan, track_places, with_anchors,
    };
    let (d, ron) = pillar_room("planned");
    std::fs::write(d.join("room.ron"), &ron).unwrap();
    let plan_file = d.join("plan.ron");
    std::fs::write(
        &plan_file,
        format!("Scenario(world: \"room.ron\", {PILLAR_LAP})"),
    )
    .unwrap();
    let (track, world) = feel_sim::scenario::load_track(&plan_file).unwrap();
    assert!(world.anchors.is_empty());
    let uwb = feel_sensors::uwb::Dwm1001Params::default();
    let proposal = plan(
        &world.scene(),
        &uwb,
        &candidates(&world, STANDOFF_M, CANDIDATE_SPACING_M),
        &track_places(&track, TRACK_STEP_M),
        4,
    )
    .unwrap();
    println!("{:?}: {:?}", proposal.anchors, proposal.score);
    assert!(proposal.score.p95_m.is_finite(), "{:?}", proposal.score);
    let planned = with_anchors(&ron, &proposal.anchors, "planned", &d.join("room.ron")).unwrap();
    std::fs::write(d.join("room-planned.ron"), planned).unwrap();
    // Written to the millimetre.
    let written = load_world(&d.join("room-planned.ron")).unwrap().anchors;
    assert_eq!(written.len(), 4);
    for (w, p) in written.iter().zip(&proposal.anchors) {
        assert!((w - p).norm() < 1e-3, "{w} vs {p}");
    }
    drive_pillar_lap(&d, "room-planned.ron");
}

#[test]
fn import_without_anchors_loads_but_a_scenario_on_it_does_not() {
    let d = dir("no-anchors");
    let image = image_bytes(&room_map(), Mode::Trinary, false, Format::P5);
    let yaml = write_map(&d, &image, "origin: [0, 0, 0]");
    let imported = import_ros_map(&yaml, &RosMapOptions::default()).unwrap();
    std::fs::write(d.join("site.ron"), &imported.ron).unwrap();
    let summary = feel_sim::check_file(&d.join("site.ron"), None, false).unwrap();
    assert!(summary.contains("warning: no UWB anchors"), "{summary}");
    let scenario = d.join("s.ron");
    std::fs::write(
        &scenario,
        "Scenario(world: \"site.ron\", track: Straight(from: (1.0, 1.0), to: (2.0, 1.0)))",
    )
    .unwrap();
    let msg = load_scenario(&scenario).unwrap_err().to_string();
    assert!(
        msg.contains("field `world`") && msg.contains("at least 3 UWB anchors"),
        "{msg}"
    );
}
