//! People and carts moving through the room: colliders in the physics, seen by the sensors,
//! stopping the vehicle through its safety field.
#![allow(clippy::unwrap_used, reason = "tests fail loudly on unexpected errors")]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use feel_fusion::TimeUs;
use feel_sensors::GroundTruth;
use feel_sensors::radar::RadarFrame;
use feel_sensors::uwb::UwbMeasurement;
use feel_sim::run::{ObserveError, Observer, run};
use feel_sim::scenario::{MoverPlan, Scenario, load_scenario};
use feel_sim::site::movers::{Mover, MoverKind, Route};
use feel_sim::vehicle::safety::SafetyField;
use nalgebra::Point2;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn scenario(name: &str) -> Scenario {
    load_scenario(&root().join(format!("scenarios/{name}.ron"))).unwrap()
}

/// Someone who does not look out for the vehicle (`yields: false`).
fn person(points: &[(f64, f64)], speed_mps: f64, start_s: f64) -> MoverPlan {
    MoverPlan::Route(Mover {
        yields: false,
        kind: MoverKind::Person,
        route: Route::new(
            points.iter().map(|&(x, y)| Point2::new(x, y)).collect(),
            speed_mps,
            start_s,
            false,
        ),
    })
}

/// The corridor of E3, built exactly to plan, with `movers` and the safety field `safety`.
fn corridor(movers: Vec<MoverPlan>, safety: Option<SafetyField>) -> Scenario {
    let mut s = scenario("e3-straight-high").rebuilt(None).unwrap();
    s.movers = movers;
    s.safety = safety;
    s
}

/// Someone crossing the corridor at x = 8 m just as the vehicle gets there (it reaches x = 8
/// about 8.4 s in: 1 s standstill, 2.2 s speeding up over 1.23 m, then 4 km/h), and standing
/// at the far side afterwards, clear of the vehicle's path.
fn crossing() -> MoverPlan {
    person(&[(8.0, 0.3), (8.0, 1.5)], 0.5, 7.2)
}

#[test]
fn a_person_crossing_is_a_collision_without_the_safety_field_and_a_stop_with_it() {
    let without = run(&corridor(vec![crossing()], None), &mut []).unwrap();
    assert!(
        without.summary.collisions >= 1,
        "the person walks into the vehicle"
    );
    assert!(without.summary.safety.is_none());

    let with = run(
        &corridor(vec![crossing()], Some(SafetyField::default())),
        &mut [],
    )
    .unwrap();
    let safety = with.summary.safety.unwrap();
    println!(
        "safety field: {} stop(s), {:.2} s stopped, {} collision(s)",
        safety.stops, safety.stopped_s, with.summary.collisions
    );
    assert!(safety.stops >= 1 && safety.stopped_s > 0.5);
    assert_eq!(with.summary.collisions, 0);
    assert!(with.summary.track_completed, "{:?}", with.failure);
    // The stop costs time: the run lasts longer than without the person.
    let free = run(&corridor(Vec::new(), None), &mut []).unwrap();
    assert!(with.summary.sim_time_s > free.summary.sim_time_s + 0.5);
}

/// UWB ranges by measurement instant.
#[derive(Default)]
struct Ranges(BTreeMap<TimeUs, (GroundTruth, UwbMeasurement)>);

impl Observer for Ranges {
    fn uwb(&mut self, _: TimeUs, at: &GroundTruth, m: &UwbMeasurement) -> Result<(), ObserveError> {
        self.0.insert(at.t_us, (*at, m.clone()));
        Ok(())
    }
}

#[test]
fn a_person_on_an_anchors_line_of_sight_changes_that_anchors_ranges_and_no_others() {
    // Standing 0.4 m off the corridor's lower wall at x = 3 m, 0.25 m from the vehicle's
    // path: the line from anchor 0 at (0.3, 0.3) to the tag at (x, 0.9) passes within the
    // body's 0.25 m once x > 4.93 m, and no other anchor's line comes near it.
    let standing = person(&[(3.0, 0.4), (3.0, 0.3)], 0.5, 1e6);
    let mut with = Ranges::default();
    run(&corridor(vec![standing], None), &mut [&mut with]).unwrap();
    let mut without = Ranges::default();
    run(&corridor(Vec::new(), None), &mut [&mut without]).unwrap();
    let (mut blocked, mut clear) = (0, 0);
    for (t, (truth, m)) in &with.0 {
        let (truth_free, free) = &without.0[t];
        assert_eq!(truth, truth_free, "the same drive");
        let range =
            |m: &UwbMeasurement, anchor| m.ranges.iter().find(|r| r.anchor == anchor).copied();
        for anchor in 1..4 {
            assert_eq!(
                range(m, anchor),
                range(free, anchor),
                "anchor {anchor} at {t} µs"
            );
        }
        let x = truth.position_m.x;
        if x < 4.5 {
            assert_eq!(range(m, 0), range(free, 0), "anchor 0 in sight at x {x:.2}");
            clear += 1;
        } else if x > 6.0 && range(free, 0).is_some() {
            // Behind the body the cycle is NLOS (its first path 15 dB weaker, its range with
            // the body's bias), or lost. From x = 6 m the chord through the body is longer
            // than its nominal 0.3 m depth (2·√(0.25² − 0.18²) = 0.34 m), so the full 15 dB;
            // nearer 4.93 m it grazes the body and is attenuated less (at 5.53 m the chord is
            // 0.28 m, 13.9 dB: earlier outage draws happened to drop those cycles).
            let (blocked_range, clear_range) = (range(m, 0), range(free, 0).unwrap());
            assert!(!clear_range.nlos);
            assert!(
                blocked_range.is_none_or(|r| r.nlos
                    && (r.first_path_gap_db - clear_range.first_path_gap_db - 15.0).abs() < 1.0),
                "anchor 0 behind the body at x {x:.2}"
            );
            blocked += 1;
        }
    }
    assert!(
        clear > 10 && blocked > 100,
        "{clear} clear, {blocked} blocked cycles"
    );
}

/// The radar's Doppler ego-velocity error, m/s, per frame.
#[derive(Default)]
struct EgoErrors(Vec<f64>);

impl Observer for EgoErrors {
    fn radar(
        &mut self,
        _: TimeUs,
        at: &GroundTruth,
        _: (Point2<f64>, f64),
        f: &RadarFrame,
    ) -> Result<(), ObserveError> {
        if let Some(v) = f.velocity_mps {
            self.0.push((v - at.velocity_mps).norm());
        }
        Ok(())
    }
}

#[test]
fn a_forklift_passing_leaves_the_ego_velocity_within_its_noise() {
    let aisle = scenario("warehouse-aisle");
    let mut empty = aisle.clone();
    empty.movers.clear();
    let (mut with, mut without) = (EgoErrors::default(), EgoErrors::default());
    run(&aisle, &mut [&mut with]).unwrap();
    run(&empty, &mut [&mut without]).unwrap();
    // Median, and the share of frames more than 0.1 m/s off (the RANSAC band is 0.12 m/s).
    let stats = |v: &[f64]| {
        let mut sorted = v.to_vec();
        sorted.sort_by(f64::total_cmp);
        let off = v.iter().filter(|e| **e > 0.1).count() as f64 / v.len() as f64;
        (sorted[sorted.len() / 2], off)
    };
    let ((median1, off1), (median0, off0)) = (stats(&with.0), stats(&without.0));
    println!(
        "ego-velocity error: median {:.1} mm/s with the forklift, {:.1} without; frames > 0.1 m/s off: {:.2} % / {:.2} %",
        median1 * 1e3,
        median0 * 1e3,
        off1 * 100.0,
        off0 * 100.0
    );
    // The forklift's returns are Doppler outliers in nearly every frame: the median moves by
    // under 2 mm/s, and at most 2 % of frames lock on the forklift's motion instead.
    assert!((median1 - median0).abs() < 0.002);
    assert!(off1 < 0.02, "{:.2} % of frames off", off1 * 100.0);
}
