//! The outputs place the radar's points from the radar's true pose: the vehicle's pose with the
//! mount as installed (lever arm and installed yaw), not the vehicle's reference point.
#![allow(clippy::unwrap_used, reason = "tests fail loudly on unexpected errors")]

use std::path::Path;

use feel_fusion::TimeUs;
use feel_sensors::radar::RadarFrame;
use feel_sensors::{GroundTruth, Scene};
use feel_sim::run::{ObserveError, Observer, run};
use feel_sim::{Scenario, load_scenario};
use nalgebra::{Point2, Vector2};

/// Per real (not ghost) point ahead (|azimuth| < 0.3 rad) of every frame, its distance to the
/// room's nearest surface placed from the radar's pose and from the vehicle's, m.
#[derive(Default)]
struct Placements {
    scene: Scene,
    from_radar: Vec<f64>,
    from_vehicle: Vec<f64>,
}

impl Observer for Placements {
    fn start(&mut self, _: &Scenario, scene: &Scene) -> Result<(), ObserveError> {
        self.scene = scene.clone();
        Ok(())
    }
    fn radar(
        &mut self,
        _: TimeUs,
        at: &GroundTruth,
        (position, heading): (Point2<f64>, f64),
        frame: &RadarFrame,
    ) -> Result<(), ObserveError> {
        for p in frame
            .points
            .iter()
            .filter(|p| !p.ghost && p.azimuth_rad.abs() < 0.3)
        {
            let radar = p.world_position(position, heading);
            let vehicle = p.world_position(at.position_m, at.heading_rad);
            self.from_radar.push(self.scene.distance_to_surface(radar));
            self.from_vehicle
                .push(self.scene.distance_to_surface(vehicle));
        }
        Ok(())
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

#[test]
fn radar_points_are_placed_from_the_radar_not_the_vehicle() {
    // E1's straight drives at the office's end wall with the radar 0.15 m ahead of the axle
    // (the default lever arm): points ahead placed from the axle land 0.15 m short of the
    // surfaces they came from; from the radar, within the range bins (3.9 cm) and the angle
    // noise of a surface.
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/e1-straight-high.ron");
    let scenario = load_scenario(&path).unwrap();
    let lever = scenario.parameters.sensors.mount.lever_arm_m.0;
    assert!((lever - 0.15).abs() < 1e-12, "the default lever arm");
    let mut placed = Placements::default();
    run(&scenario, &mut [&mut placed]).unwrap();
    let n = placed.from_radar.len();
    let (radar, vehicle) = (median(placed.from_radar), median(placed.from_vehicle));
    println!(
        "{n} points ahead: median distance to a surface {radar:.4} m from the radar's pose, {vehicle:.4} m from the vehicle's"
    );
    assert!(n > 1000, "{n} points");
    assert!(radar < 0.03, "{radar} m");
    assert!(
        vehicle > radar + 0.5 * lever,
        "{vehicle} m against {radar} m"
    );
}

/// The vehicle's truth and the radar's pose of every frame.
struct Poses(Vec<(GroundTruth, (Point2<f64>, f64))>);
impl Observer for Poses {
    fn radar(
        &mut self,
        _: TimeUs,
        at: &GroundTruth,
        pose: (Point2<f64>, f64),
        _: &RadarFrame,
    ) -> Result<(), ObserveError> {
        self.0.push((*at, pose));
        Ok(())
    }
}

#[test]
fn the_radar_pose_is_the_vehicle_pose_with_the_installed_mount() {
    // Checked against the mount's own installed pose, whose yaw is drawn per site.
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/e1-straight-high.ron");
    let scenario = load_scenario(&path).unwrap();
    let installed = scenario
        .parameters
        .sensors
        .mount
        .installed(scenario.site_key());
    assert!(
        installed.yaw_rad != 0.0,
        "the installed yaw is off the calibrated 0"
    );
    let mut poses = Poses(Vec::new());
    run(&scenario, &mut [&mut poses]).unwrap();
    assert!(!poses.0.is_empty());
    for (truth, (position, heading)) in poses.0 {
        let (c, s) = (truth.heading_rad.cos(), truth.heading_rad.sin());
        let (x, y) = (installed.lever_arm_m.x, installed.lever_arm_m.y);
        let expected = truth.position_m + Vector2::new(c * x - s * y, s * x + c * y);
        assert!((position - expected).norm() < 1e-12);
        assert!((heading - truth.heading_rad - installed.yaw_rad).abs() < 1e-12);
    }
}
