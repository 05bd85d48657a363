//! Recordings made by `feel_sim::io::record` are valid for the Rerun viewer they are written for
//! (`rerun rrd verify`, from `python3 -m pip install rerun-sdk==0.36.3`) and a 60 s run at the
//! maximum sensor rates stays within the 50 MB budget of issue 5.
//!
//! The data are synthetic (no runner): a vehicle going round a race track in a 12 × 8 m room
//! with a few obstacles, estimates wobbling around the truth, UWB ranges with an NLOS episode
//! and a ray-cast radar cloud with ghosts, logged at the rates the runner uses. One test
//! records a real run (the busy office) for what only the runner's observer logs.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "tests fail loudly on unexpected errors"
)]
#![cfg(feature = "rerun")]

use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use std::process::Command;

use feel_sensors::{Circle, GroundTruth, Material, Polygon, Scene, Segment};
use feel_sim::io::record::{RadarPointView, RangeView, Recorder, VIEWER_INSTALL};
use nalgebra::{Matrix2, Point2, Vector2};

const ROOM_M: (f64, f64) = (12.0, 8.0);
/// Race track of DESIGN.md: centre (6, 4), 3 m straights, 1.2 m radius.
const CENTER: (f64, f64) = (6.0, 4.0);
const STRAIGHT_M: f64 = 3.0;
const RADIUS_M: f64 = 1.2;
/// 4 km/h, the vehicle's maximum (DESIGN.md).
const SPEED_MPS: f64 = 4.0 / 3.6;
const FOOTPRINT_M: (f64, f64) = (0.45, 0.35);

fn p(x: f64, y: f64) -> Point2<f64> {
    Point2::new(x, y)
}

fn scene() -> Scene {
    let (w, h) = ROOM_M;
    let corners = [p(0.0, 0.0), p(w, 0.0), p(w, h), p(0.0, h)];
    let mut segments: Vec<Segment> = (0..4)
        .map(|i| Segment {
            a: corners[i],
            b: corners[(i + 1) % 4],
            material: Material::Concrete,
        })
        .collect();
    segments.push(Segment {
        a: p(8.5, 8.0),
        b: p(8.5, 6.2),
        material: Material::Drywall,
    });
    segments.push(Segment {
        a: p(0.0, 6.0),
        b: p(2.0, 6.0),
        material: Material::Glass,
    });
    let rect =
        |x0: f64, y0: f64, x1: f64, y1: f64| vec![p(x0, y0), p(x1, y0), p(x1, y1), p(x0, y1)];
    Scene {
        segments,
        polygons: vec![
            Polygon {
                points: rect(3.2, 0.8, 4.8, 1.6),
                material: Material::Wood,
            },
            Polygon {
                points: rect(10.0, 2.0, 11.4, 3.0),
                material: Material::Metal,
            },
            Polygon {
                points: rect(5.2, 6.3, 6.8, 7.1),
                material: Material::Wood,
            },
        ],
        circles: vec![
            Circle {
                center: p(6.0, 4.0),
                radius_m: 0.3,
                material: Material::Plant,
            },
            Circle {
                center: p(1.2, 1.2),
                radius_m: 0.25,
                material: Material::Plant,
            },
        ],
    }
}

fn anchors() -> Vec<Point2<f64>> {
    vec![p(0.3, 0.3), p(11.7, 0.3), p(11.7, 7.7), p(0.3, 7.7)]
}

/// Position and heading at arc length `s` along the oval (counter-clockwise, starting at the
/// start of the bottom straight).
fn on_track(s: f64) -> (Point2<f64>, f64) {
    let half = STRAIGHT_M / 2.0;
    let arc = PI * RADIUS_M;
    let s = s.rem_euclid(2.0 * (STRAIGHT_M + arc));
    let (cx, cy) = CENTER;
    if s < STRAIGHT_M {
        (p(cx - half + s, cy - RADIUS_M), 0.0)
    } else if s < STRAIGHT_M + arc {
        let a = -PI / 2.0 + (s - STRAIGHT_M) / RADIUS_M;
        (
            p(cx + half + RADIUS_M * a.cos(), cy + RADIUS_M * a.sin()),
            a + PI / 2.0,
        )
    } else if s < 2.0 * STRAIGHT_M + arc {
        (p(cx + half - (s - STRAIGHT_M - arc), cy + RADIUS_M), PI)
    } else {
        let a = PI / 2.0 + (s - 2.0 * STRAIGHT_M - arc) / RADIUS_M;
        (
            p(cx - half + RADIUS_M * a.cos(), cy + RADIUS_M * a.sin()),
            a + PI / 2.0,
        )
    }
}

fn track() -> Vec<Point2<f64>> {
    let length = 2.0 * (STRAIGHT_M + PI * RADIUS_M);
    (0..=200)
        .map(|i| on_track(length * f64::from(i) / 200.0).0)
        .collect()
}

/// Deterministic pseudo-noise in [−1, 1] (a hash of two integers), so no RNG crate is needed.
fn noise(i: u64, k: u64) -> f64 {
    let mut x = i.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ k.wrapping_mul(0xC2B2_AE3D_27D4_EB4F);
    x ^= x >> 31;
    x = x.wrapping_mul(0xBF58_476D_1CE4_E5B9);
    x ^= x >> 29;
    (x >> 11) as f64 / (1u64 << 52) as f64 - 1.0
}

/// Distance along the ray `o + t·d` to the first surface of `scene`, m.
fn ray_cast(scene: &Scene, o: Point2<f64>, d: Vector2<f64>) -> Option<f64> {
    let cross = |a: Vector2<f64>, b: Vector2<f64>| a.x * b.y - a.y * b.x;
    let edges = scene
        .segments
        .iter()
        .map(|s| (s.a, s.b))
        .chain(scene.polygons.iter().flat_map(|pg| {
            (0..pg.points.len()).map(|i| (pg.points[i], pg.points[(i + 1) % pg.points.len()]))
        }));
    let hit_edge = edges.filter_map(|(a, b)| {
        let e = b - a;
        let den = cross(d, e);
        if den.abs() < 1e-12 {
            return None;
        }
        let t = cross(a - o, e) / den;
        let u = cross(a - o, d) / den;
        (t > 1e-6 && (0.0..=1.0).contains(&u)).then_some(t)
    });
    let hit_circle = scene.circles.iter().filter_map(|c| {
        let m = o - c.center;
        let b = m.dot(&d);
        let disc = b * b - (m.norm_squared() - c.radius_m * c.radius_m);
        (disc >= 0.0)
            .then(|| -b - disc.sqrt())
            .filter(|&t| t > 1e-6)
    });
    hit_edge.chain(hit_circle).min_by(f64::total_cmp)
}

/// Logs `seconds` of the synthetic run at the runner's rates: poses and scalars at 100 Hz,
/// UWB at 10 Hz, radar frames of 48 rays at 130 Hz (the maxima of DESIGN.md).
fn record(rec: &mut Recorder, seconds: f64) {
    let scene = scene();
    let anchors = anchors();
    rec.log_static_world(&scene, &anchors, &track(), ROOM_M)
        .unwrap();
    let end_us = (seconds * 1e6) as u64;
    let (mut next_pose, mut next_uwb, mut radar_frames) = (0u64, 0u64, 0u64);
    let mut t_us = 0u64;
    while t_us <= end_us {
        let t = t_us as f64 * 1e-6;
        let (pos, heading) = on_track(SPEED_MPS * t);
        let velocity = Vector2::new(heading.cos(), heading.sin()) * SPEED_MPS;
        rec.set_time(t_us);
        if t_us >= next_pose {
            next_pose += 10_000;
            let truth = GroundTruth {
                t_us,
                position_m: pos,
                heading_rad: heading,
                velocity_mps: velocity,
                accel_body_mps2: Vector2::zeros(),
                yaw_rate_radps: 0.0,
            };
            rec.log_truth(&truth, FOOTPRINT_M).unwrap();
            let i = t_us / 10_000;
            let mut errors = Vec::new();
            for (k, (name, scale_m)) in [("feel", 0.06), ("imu_uwb", 0.13), ("imu_radar", 0.11)]
                .into_iter()
                .enumerate()
            {
                let k = k as u64;
                let phase = t * (0.7 + 0.3 * k as f64);
                let offset = Vector2::new(phase.sin(), (1.3 * phase).cos()) * scale_m;
                let est = pos + offset;
                let (sx, sy) = (scale_m * (1.0 + 0.3 * phase.cos()), scale_m * 0.6);
                let rho = 0.5 * (0.5 * phase).sin();
                let cov = Matrix2::new(sx * sx, rho * sx * sy, rho * sx * sy, sy * sy);
                rec.log_estimate(name, est, cov).unwrap();
                errors.push((name, offset.norm() + 0.005 * noise(i, k)));
            }
            let nearest = ray_cast(&scene, pos, Vector2::new(heading.cos(), heading.sin()));
            rec.log_scalars(&errors, 10.0, 130.0, 0.67 + 1.92, nearest)
                .unwrap();
        }
        if t_us >= next_uwb {
            next_uwb += 100_000;
            let i = t_us / 100_000;
            // Anchor 1 is behind the metal cabinet for part of each lap: NLOS, +0.4 m.
            let ranges: Vec<RangeView> = anchors
                .iter()
                .enumerate()
                .map(|(a, &anchor)| {
                    let nlos = a == 1 && (3.0..6.0).contains(&(t % 12.0));
                    let bias = if nlos { 0.4 } else { 0.0 };
                    RangeView {
                        anchor: a,
                        range_m: (pos - anchor).norm() + bias + 0.05 * noise(i, a as u64),
                        nlos,
                    }
                })
                .collect();
            let fix = pos + Vector2::new(noise(i, 10), noise(i, 11)) * 0.1;
            rec.log_uwb(pos, Some(fix), &ranges).unwrap();
        }
        if t_us >= radar_frames * 1_000_000 / 130 {
            radar_frames += 1;
            let i = t_us;
            let points: Vec<RadarPointView> = (0..48u32)
                .filter_map(|r| {
                    let az = -PI / 3.0
                        + (2.0 * PI / 3.0) * f64::from(r) / 47.0
                        + 0.01 * noise(i, u64::from(r));
                    let world_dir = Vector2::new((heading + az).cos(), (heading + az).sin());
                    let range = ray_cast(&scene, pos, world_dir)?;
                    (range < 8.0).then_some(())?;
                    let ghost = r % 11 == 5;
                    let range = if ghost { 1.4 * range } else { range };
                    Some(RadarPointView {
                        position_m: p(range * az.cos(), range * az.sin()),
                        radial_mps: -velocity.dot(&world_dir),
                        snr_db: 32.0 - 3.0 * range + 2.0 * noise(i, 100 + u64::from(r)),
                        ghost,
                    })
                })
                .collect();
            let fix = (t_us % 200_000 < 150_000)
                .then(|| pos + Vector2::new(noise(i, 20), noise(i, 21)) * 0.08);
            let pairs = Some((points.len() as u32 / 2, 4));
            rec.log_radar(pos, heading, &points, fix, pairs).unwrap();
        }
        t_us += 1_000;
    }
    rec.flush().unwrap();
}

/// Where the recordings are kept after the test (for looking at them in the viewer).
fn out_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_TARGET_TMPDIR")).join(name)
}

/// Runs `rerun rrd COMMAND FILES` (`verify`, `print`, `compare --unordered`); `None` when `rerun`
/// is not installed.
fn rerun_rrd(command: &[&str], files: &[&Path]) -> Option<std::process::Output> {
    match Command::new("rerun")
        .arg("rrd")
        .args(command)
        .args(files)
        .output()
    {
        Ok(out) => Some(out),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            let msg = format!(
                "`rerun` is not on PATH, so the recording cannot be read back; install it with \
                 `{VIEWER_INSTALL}`"
            );
            assert!(std::env::var_os("CI").is_none(), "{msg}");
            eprintln!("\n!!!!!!!! SKIPPED: {msg} !!!!!!!!\n");
            None
        }
        Err(e) => panic!("cannot run `rerun rrd {}`: {e}", command.join(" ")),
    }
}

#[test]
fn recording_of_a_short_run_passes_rrd_verify() {
    let file = out_path("record_short.rrd");
    let mut rec = Recorder::save(&file).unwrap();
    record(&mut rec, 5.0);
    drop(rec);
    let size = std::fs::metadata(&file).unwrap().len();
    assert!(size > 10_000, "suspiciously small recording: {size} B");
    let Some(out) = rerun_rrd(&["verify"], &[&file]) else {
        return;
    };
    assert!(
        out.status.success(),
        "rerun rrd verify failed:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The map view opens framed on the room, not on all its data (the radar's ghosts beyond the
/// walls would make that about twice the room): the layout gives the view named "Map" visual
/// bounds of the world's extent and 0.6 m around it, with y mirrored (the map's transform).
/// Read back with `rerun rrd print -vvv`, which prints the blueprint's tables.
#[test]
fn the_map_view_is_framed_on_the_room() {
    let file = out_path("record_framed.rrd");
    let mut rec = Recorder::save(&file).unwrap();
    record(&mut rec, 0.5);
    drop(rec);
    let Some(out) = rerun_rrd(&["print", "-vvv"], &[&file]) else {
        return;
    };
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let printed = String::from_utf8_lossy(&out.stdout);
    let (w, h) = ROOM_M;
    let bounds = format!(
        "[{{x_range: [{}, {}], y_range: [{}, {}]}}]",
        -0.6,
        w + 0.6,
        -(h + 0.6),
        0.6
    );
    // The bounds' row, and the view they belong to: `/view/<id>/VisualBounds2D`.
    let lines: Vec<&str> = printed.lines().collect();
    let table_of = |entity: &str| -> &str {
        let start = lines
            .iter()
            .position(|l| l.contains(&format!("entity_path: {entity} ")))
            .unwrap_or_else(|| panic!("no table of {entity} in:\n{printed}"));
        lines[start..]
            .iter()
            .find(|l| l.contains("│ row_"))
            .unwrap_or_else(|| panic!("no row in {entity}'s table"))
    };
    let view = lines
        .iter()
        .filter_map(|l| l.split("entity_path: ").nth(1))
        .map(str::trim_end)
        .map(|rest| rest.trim_end_matches(['│', ' ']))
        .find_map(|path| path.strip_suffix("/VisualBounds2D"))
        .unwrap_or_else(|| panic!("no view has visual bounds:\n{printed}"));
    assert!(
        table_of(&format!("{view}/VisualBounds2D")).contains(&bounds),
        "{view}'s bounds are not {bounds}"
    );
    assert!(
        table_of(view).contains("[Map]"),
        "the framed view {view} is not the map: {}",
        table_of(view)
    );
}

/// Issue 5: a 60 s run stays under 50 MB when logging poses at 100 Hz and sensors on their
/// sample events at the maximum rates (10 Hz UWB, 130 Hz radar).
#[test]
fn sixty_seconds_at_maximum_rates_stay_under_50_mb() {
    let file = out_path("record_60s.rrd");
    let mut rec = Recorder::save(&file).unwrap();
    record(&mut rec, 60.0);
    drop(rec);
    let size = std::fs::metadata(&file).unwrap().len();
    eprintln!(
        "60 s recording: {size} B ({:.1} MB) in {}",
        size as f64 / 1e6,
        file.display()
    );
    assert!(
        size < 50_000_000,
        "60 s recording is {size} B, over the 50 MB budget"
    );
    assert!(
        size > 1_000_000,
        "60 s recording is only {size} B: was everything logged?"
    );
    let Some(out) = rerun_rrd(&["verify"], &[&file]) else {
        return;
    };
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn a_range_to_an_unknown_anchor_is_an_error() {
    let file = out_path("record_bad_anchor.rrd");
    let mut rec = Recorder::save(&file).unwrap();
    rec.log_static_world(&scene(), &anchors(), &track(), ROOM_M)
        .unwrap();
    let bad = [RangeView {
        anchor: 4,
        range_m: 3.0,
        nlos: false,
    }];
    let err = rec.log_uwb(p(6.0, 2.8), None, &bad).unwrap_err();
    assert_eq!(
        err.to_string(),
        "UWB range to anchor 4, but the world has 4 anchors (0..4)"
    );
    let nan = rec.log_estimate("feel", p(f64::NAN, 1.0), Matrix2::identity());
    assert!(nan.is_err());
}

/// A run's recording holds what docs/recording.md lists for a site with movers: the map the
/// vehicle holds, the objects it lacks, the movers and the routes they walk, and the radar
/// match's pairs against those a fix needs (the people hide the room from it). Read back with
/// `rerun rrd print`, which names every entity of the file.
#[test]
fn a_run_with_movers_records_the_map_the_unmapped_objects_the_movers_and_their_routes() {
    use feel_sim::io::recording::RecordingObserver;
    let scenario_path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/busy-office.ron");
    let scenario = feel_sim::load_scenario(&scenario_path).unwrap();
    let file = out_path("record_busy_office.rrd");
    let mut observer = RecordingObserver::new(Recorder::save(&file).unwrap());
    feel_sim::run::run(&scenario, &mut [&mut observer]).unwrap();
    drop(observer);
    let Some(out) = rerun_rrd(&["print"], &[&file]) else {
        return;
    };
    let printed = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for entity in [
        "map/world/unmapped",
        "map/movers/routes",
        "map/movers/people",
        "plots/match/paired",
        "plots/match/needed",
    ] {
        assert!(
            printed.contains(entity),
            "{entity} is not in the recording:\n{printed}"
        );
    }
}

/// A run's recording is the same data each time it is made: two recordings of one scenario
/// and seed hold the same chunks (`rerun rrd compare --unordered`: Rerun's data model has no
/// order, and the batcher flushes its last chunks in no fixed one). With Rerun's default
/// batching, which also cuts chunks every 200 ms of wall time, a dozen chunks differ.
#[test]
fn two_recordings_of_one_run_hold_the_same_data() {
    use feel_sim::io::recording::RecordingObserver;
    let scenario_path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/e1-straight-high.ron");
    let scenario = feel_sim::load_scenario(&scenario_path).unwrap();
    let files = ["record_same_a.rrd", "record_same_b.rrd"].map(out_path);
    for file in &files {
        let mut observer = RecordingObserver::new(Recorder::save(file).unwrap());
        feel_sim::run::run(&scenario, &mut [&mut observer]).unwrap();
    }
    let Some(out) = rerun_rrd(&["compare", "--unordered"], &[&files[0], &files[1]]) else {
        return;
    };
    assert!(
        out.status.success(),
        "the two recordings differ:\n{}",
        String::from_utf8_lossy(&out.stderr)
            .lines()
            .filter(|l| !l.starts_with(['│', '└', '┌', '├']))
            .collect::<Vec<_>>()
            .join("\n")
    );
}

/// A recording is written under a temporary name and renamed into place when flushed: until
/// then its destination keeps what it held (an earlier recording), and a recorder dropped
/// unflushed (a run that failed) leaves neither half a file there nor its temporary one.
#[test]
fn a_recording_reaches_its_name_only_when_flushed() {
    let dir = out_path("placing");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("run.rrd");
    std::fs::write(&file, b"earlier").unwrap();
    let names = || -> Vec<String> {
        let mut n: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        n.sort();
        n
    };
    let mut rec = Recorder::save(&file).unwrap();
    rec.log_static_world(&scene(), &anchors(), &track(), ROOM_M)
        .unwrap();
    assert_eq!(std::fs::read(&file).unwrap(), b"earlier");
    assert_eq!(names().len(), 2, "{:?}", names());
    drop(rec);
    assert_eq!(std::fs::read(&file).unwrap(), b"earlier");
    assert_eq!(names(), ["run.rrd"]);
    let mut rec = Recorder::save(&file).unwrap();
    record(&mut rec, 1.0);
    drop(rec);
    assert!(std::fs::metadata(&file).unwrap().len() > 1000);
    assert_eq!(names(), ["run.rrd"]);
    if let Some(out) = rerun_rrd(&["verify"], &[&file]) {
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
}
