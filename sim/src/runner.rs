//! The closed loop at a fixed 1 ms tick (DESIGN.md "Data flow"):
//! controller → physics → ground truth → IMU sample → fusion (predict, then update with the
//! UWB/radar samples that arrived since the previous tick); UWB and radar sample on their own
//! clocks at the rates ASA sets every period T; metrics, energy and observers along the way.
//!
//! Time is the tick counter, never the wall clock (which is read only to report the run's own
//! speed). Every random draw comes from the scenario seed, split per sensor by the sensors
//! themselves, so one sensor's rate does not change another's noise.

use std::collections::VecDeque;
use std::time::Instant;

use feel_fusion::{Asa, Estimator, EstimatorConfig, GyroErrors, ImuSample, TimeUs};
use feel_sensors::imu::{Mpu6050, Mpu6050Params};
use feel_sensors::power::PowerModel;
use feel_sensors::radar::{Awr1843, Awr1843Params, ImuHeading, RadarFrame};
use feel_sensors::uwb::{Dwm1001, Dwm1001Params, UwbMeasurement};
use feel_sensors::{GroundTruth, Scene};
use nalgebra::{Matrix2, Point2, Vector2};

use crate::metrics::{ErrorStats, Histogram, LatencyStats};
use crate::scenario::{ControlSource, Fault, Scenario};
use crate::summary::{EnergySummary, EstimatorSummary, LatencySummary, RunSummary, SampleCounts};
use crate::vehicle::VehicleSim;

/// The IMU rate and the fusion rate, Hz (§III-B: the EKF runs with the IMU at 1 kHz).
pub const TICK_US: TimeUs = 1000;
/// Observers' pose/plot rate: every 10th tick (100 Hz).
const OBSERVE_EVERY_TICKS: u64 = 10;
/// One in this many fusion steps is timed for the compute-time figure.
const TIME_EVERY_TICKS: u64 = 8;

/// Why a run could not be carried out (as opposed to a run that completed badly, which is a
/// [`RunOutcome`] with `failure` set).
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// A sensor model rejected its parameters.
    #[error("sensor setup: {0}")]
    Sensor(#[from] feel_sensors::SensorError),
    /// The fusion core rejected its parameters.
    #[error("fusion setup: {0}")]
    Fusion(String),
    /// The physics world could not be built.
    #[error("vehicle setup: {0}")]
    Vehicle(String),
    /// An observer (trace, samples, recording) failed to write.
    #[error("{0}")]
    Observer(#[from] ObserveError),
}

/// A failure of an observer: which output and why.
#[derive(Debug, thiserror::Error)]
#[error("{what}: {message}")]
pub struct ObserveError {
    /// The output concerned (a file path or "recording").
    pub what: String,
    /// What went wrong.
    pub message: String,
}

impl ObserveError {
    /// An I/O error on the file at `path`.
    pub fn io(path: &std::path::Path, err: &std::io::Error) -> Self {
        Self {
            what: path.display().to_string(),
            message: err.to_string(),
        }
    }
}

/// One estimator's state as observers see it.
#[derive(Clone, Copy, Debug)]
pub struct EstimateView {
    /// `feel`, `imu_uwb` or `imu_radar`.
    pub name: &'static str,
    /// Estimated position, m.
    pub position_m: Point2<f64>,
    /// Position covariance, m².
    pub covariance_m2: Matrix2<f64>,
    /// Distance to the true position, m.
    pub error_m: f64,
}

/// What observers are shown at 100 Hz.
#[derive(Clone, Copy, Debug)]
pub struct TickView<'a> {
    /// Ground truth at this tick.
    pub truth: &'a GroundTruth,
    /// Every estimator, the primary (ASA-driving) one first.
    pub estimates: &'a [EstimateView],
    /// Heading of the primary estimator (the IMU heading), rad.
    pub heading_est_rad: f64,
    /// Current UWB rate, Hz.
    pub f_uwb_hz: f64,
    /// Current radar rate, Hz.
    pub f_radar_hz: f64,
    /// Current sensing power (IMU + UWB + radar), W.
    pub sensing_power_w: f64,
    /// The radar's latest nearest-obstacle distance, m.
    pub nearest_m: Option<f64>,
}

/// Something that watches a run: the trace writer, the samples writer, the Rerun recorder.
/// Every method has an empty default, so an observer implements only what it needs.
pub trait Observer {
    /// Once, before the first tick.
    fn start(&mut self, _scenario: &Scenario, _scene: &Scene) -> Result<(), ObserveError> {
        Ok(())
    }
    /// Every IMU sample (1 kHz).
    fn imu(&mut self, _sample: &ImuSample<f64>) -> Result<(), ObserveError> {
        Ok(())
    }
    /// A UWB ranging cycle, when it reaches the fusion core at `t_us`; `truth` is the state at
    /// measurement time.
    fn uwb(
        &mut self,
        _t_us: TimeUs,
        _truth: &GroundTruth,
        _measurement: &UwbMeasurement,
    ) -> Result<(), ObserveError> {
        Ok(())
    }
    /// A radar frame, when it reaches the fusion core at `t_us`; `truth` is the state at
    /// measurement time.
    fn radar(
        &mut self,
        _t_us: TimeUs,
        _truth: &GroundTruth,
        _frame: &RadarFrame,
    ) -> Result<(), ObserveError> {
        Ok(())
    }
    /// Every 10 ms of simulated time.
    fn tick(&mut self, _view: &TickView<'_>) -> Result<(), ObserveError> {
        Ok(())
    }
    /// Once, after the last tick: flush and commit outputs.
    fn finish(&mut self) -> Result<(), ObserveError> {
        Ok(())
    }
}

/// A completed run: its summary, and why it counts as failed if it does.
#[derive(Clone, Debug)]
pub struct RunOutcome {
    /// The measured figures.
    pub summary: RunSummary,
    /// Set when the run failed (track not completed, unexpected collision).
    pub failure: Option<String>,
}

/// Wall-clock time spent per part of the loop, s (filled when profiling is asked for).
#[derive(Clone, Debug, Default)]
pub struct Profile {
    /// Vehicle, controller and rapier step.
    pub physics_s: f64,
    /// IMU sampling.
    pub imu_s: f64,
    /// UWB ranging and fix.
    pub uwb_s: f64,
    /// Radar frame and localization.
    pub radar_s: f64,
    /// All estimators' steps.
    pub fusion_s: f64,
    /// Everything else: metrics, energy, ASA, scheduling, observers.
    pub bookkeeping_s: f64,
}

/// A sensor clock that fires at a settable rate; the next firing is scheduled from the last
/// one, in integer microseconds.
#[derive(Clone, Copy, Debug)]
struct SampleClock {
    next_us: TimeUs,
    period_us: TimeUs,
}

impl SampleClock {
    fn new(start_us: TimeUs, rate_hz: f64) -> Self {
        Self {
            next_us: start_us,
            period_us: period_us(rate_hz),
        }
    }

    /// True (and schedules the next firing) when the clock is due at `t_us`.
    fn fire(&mut self, t_us: TimeUs) -> bool {
        if t_us < self.next_us {
            return false;
        }
        self.next_us += self.period_us;
        true
    }

    fn set_rate(&mut self, rate_hz: f64) {
        let period = period_us(rate_hz);
        // The pending firing moves with the new period, counted from the last one.
        self.next_us = self.next_us.saturating_sub(self.period_us) + period;
        self.period_us = period;
    }
}

fn period_us(rate_hz: f64) -> TimeUs {
    (1e6 / rate_hz).round() as TimeUs
}

/// A scheduled change of the world caused by a fault.
#[derive(Clone, Copy, Debug)]
enum FaultAction {
    Anchor {
        anchor: usize,
        enabled: bool,
    },
    NlosBias {
        anchor: usize,
        bias_m: f64,
    },
    ImuBias {
        accel_mps2: Vector2<f64>,
        gyro_radps: f64,
    },
}

fn fault_schedule(faults: &[Fault]) -> Vec<(TimeUs, FaultAction)> {
    let us = |s: f64| (s * 1e6).round() as TimeUs;
    let mut events = Vec::new();
    for fault in faults {
        match *fault {
            Fault::AnchorOutage {
                anchor,
                from_s,
                to_s,
            } => {
                events.push((
                    us(from_s),
                    FaultAction::Anchor {
                        anchor,
                        enabled: false,
                    },
                ));
                events.push((
                    us(to_s),
                    FaultAction::Anchor {
                        anchor,
                        enabled: true,
                    },
                ));
            }
            Fault::NlosBurst {
                anchor,
                from_s,
                to_s,
                bias_m,
            } => {
                events.push((us(from_s), FaultAction::NlosBias { anchor, bias_m }));
                events.push((
                    us(to_s),
                    FaultAction::NlosBias {
                        anchor,
                        bias_m: 0.0,
                    },
                ));
            }
            Fault::ImuBiasStep {
                at_s,
                accel_mps2,
                gyro_dps,
            } => events.push((
                us(at_s),
                FaultAction::ImuBias {
                    accel_mps2: Vector2::new(accel_mps2.0, accel_mps2.1),
                    gyro_radps: gyro_dps.to_radians(),
                },
            )),
            Fault::RadarBlind { .. } => {}
        }
    }
    events.sort_by_key(|(t, _)| *t);
    events
}

fn radar_blind(faults: &[Fault], t_us: TimeUs) -> bool {
    let t_s = t_us as f64 * 1e-6;
    faults
        .iter()
        .any(|f| matches!(*f, Fault::RadarBlind { from_s, to_s } if t_s >= from_s && t_s < to_s))
}

/// Ground truth between two physics states (for physics rates below the 1 kHz IMU rate).
fn interpolate(a: &GroundTruth, b: &GroundTruth, t_us: TimeUs) -> GroundTruth {
    let span = (b.t_us - a.t_us) as f64;
    let s = if span > 0.0 {
        (t_us - a.t_us) as f64 / span
    } else {
        1.0
    };
    let dheading = wrap_angle(b.heading_rad - a.heading_rad);
    GroundTruth {
        t_us,
        position_m: a.position_m + (b.position_m - a.position_m) * s,
        heading_rad: wrap_angle(a.heading_rad + dheading * s),
        velocity_mps: a.velocity_mps.lerp(&b.velocity_mps, s),
        accel_body_mps2: a.accel_body_mps2.lerp(&b.accel_body_mps2, s),
        yaw_rate_radps: a.yaw_rate_radps + (b.yaw_rate_radps - a.yaw_rate_radps) * s,
    }
}

/// The angle in (−π, π], rad.
fn wrap_angle(angle: f64) -> f64 {
    let wrapped =
        (angle + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
    if wrapped <= -std::f64::consts::PI {
        wrapped + std::f64::consts::TAU
    } else {
        wrapped
    }
}

/// Runs `scenario` to the end of its track (or its time limit), feeding `observers`.
pub fn run(
    scenario: &Scenario,
    observers: &mut [&mut dyn Observer],
) -> Result<RunOutcome, RunError> {
    run_profiled(scenario, observers, None)
}

/// [`run`], timing each part of the loop into `profile` when given (costs a few per cent).
pub fn run_profiled(
    scenario: &Scenario,
    observers: &mut [&mut dyn Observer],
    mut profile: Option<&mut Profile>,
) -> Result<RunOutcome, RunError> {
    let wall_start = Instant::now();
    let scene = scenario.world.scene();
    let seed = scenario.seed;
    let (start_position, start_heading) = scenario.track.start_pose();

    let mut vehicle = VehicleSim::new(scenario).map_err(|e| RunError::Vehicle(e.to_string()))?;
    let imu_params = Mpu6050Params::default();
    let mut imu = Mpu6050::new(imu_params, seed)?;
    let uwb_params = Dwm1001Params::default();
    let uwb_latency_us = uwb_params.latency_us;
    let mut uwb = Dwm1001::new(uwb_params, &scenario.world.anchors, seed)?;
    let radar_params = Awr1843Params::default();
    let radar_latency_us = radar_params.latency_us;
    let mut radar = Awr1843::new(radar_params, scene.clone(), start_position, seed)?;
    let power = PowerModel::default();

    // The heading's error model is the simulated gyro's own datasheet (the ± scale tolerance
    // read as uniform), so the two cannot drift apart.
    let config = EstimatorConfig::<f64> {
        gyro: GyroErrors {
            scale_sigma: imu_params.scale_tolerance / 3f64.sqrt(),
            noise_density_radps_rthz: imu_params.gyro_noise_dps_rthz.to_radians(),
        },
        ..EstimatorConfig::default()
    };
    let calibration_us = (scenario.calibration_s * 1e6).round() as TimeUs;
    let mut estimators = scenario
        .estimators
        .iter()
        .map(|&kind| {
            Estimator::new(kind, &config, start_position.coords, start_heading)
                .map_err(|e| RunError::Fusion(e.to_string()))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let names: Vec<&'static str> = scenario.estimators.iter().map(|k| k.name()).collect();

    let mut asa = scenario
        .asa
        .map(|p| Asa::new(p).map_err(|e| RunError::Fusion(e.to_string())))
        .transpose()?;
    let (max_uwb_hz, max_radar_hz) = scenario.asa.map_or((UWB_MAX_HZ, RADAR_MAX_HZ), |p| {
        (p.uwb.max_hz, p.radar.max_hz)
    });
    let (mut f_uwb, mut f_radar) = match &asa {
        Some(a) => (a.uwb_hz(), a.radar_hz()),
        None => (scenario.sensors.uwb_rate_hz, scenario.sensors.radar_rate_hz),
    };
    let asa_period_us = scenario
        .asa
        .map_or(0, |p| (p.period_s * 1e6).round() as TimeUs);
    let mut next_asa_us = calibration_us + asa_period_us;
    let mut heading_at_last_asa = start_heading;

    let mut uwb_clock = SampleClock::new(0, f_uwb);
    let mut radar_clock = SampleClock::new(0, f_radar);
    let mut uwb_in_flight: VecDeque<(TimeUs, GroundTruth, UwbMeasurement)> = VecDeque::new();
    let mut radar_in_flight: VecDeque<(TimeUs, GroundTruth, RadarFrame)> = VecDeque::new();
    let faults = fault_schedule(&scenario.faults);
    let mut next_fault = 0;
    let mut nearest_m: Option<f64> = None;

    let mut errors: Vec<ErrorStats> = vec![ErrorStats::default(); estimators.len()];
    let mut step_ns: Vec<Histogram> = vec![Histogram::new(1.0, 100_000); estimators.len()];
    let mut fusion_errors: Vec<u64> = vec![0; estimators.len()];
    let mut latency = LatencyStats::default();
    let mut samples = SampleCounts::default();
    let (mut imu_j, mut uwb_j, mut radar_j, mut system_j, mut fixed_sensing_j) =
        (0.0, 0.0, 0.0, 0.0, 0.0);
    let tick_s = TICK_US as f64 * 1e-6;
    let fixed_sensing_w = power.sensing_w(max_uwb_hz, max_radar_hz);
    let mut failure: Option<String> = None;
    let mut views: Vec<EstimateView> = Vec::with_capacity(estimators.len());

    let motion_time_s =
        f64::from(scenario.laps) * scenario.track.length_m() / (scenario.speed_kmh / 3.6);
    // Generous: twice the nominal driving time plus slack for start and stop.
    let limit_us = calibration_us + ((2.0 * motion_time_s + 10.0) * 1e6).round() as TimeUs;

    for observer in observers.iter_mut() {
        observer.start(scenario, &scene)?;
    }

    let mut clock = PartClock::new(profile.is_some());
    let mut previous = vehicle.truth();
    let mut latest = previous;
    let mut tick: u64 = 0;
    loop {
        let t_us = tick * TICK_US;

        // Physics (possibly slower than the tick; the IMU then sees interpolated truth).
        let control_pose = match scenario.control {
            ControlSource::Truth => None,
            ControlSource::Estimate => {
                let primary = &estimators[0];
                let p = primary.position_m();
                Some((Point2::new(p.x, p.y), primary.heading_rad()))
            }
        };
        while latest.t_us < t_us {
            previous = latest;
            vehicle.step(control_pose);
            latest = vehicle.truth();
        }
        let truth = if latest.t_us == t_us {
            latest
        } else {
            interpolate(&previous, &latest, t_us)
        };
        clock.lap(&mut profile, |p| &mut p.physics_s);

        // Faults due now.
        while let Some(&(at, action)) = faults.get(next_fault) {
            if at > t_us {
                break;
            }
            match action {
                FaultAction::Anchor { anchor, enabled } => uwb.set_anchor_enabled(anchor, enabled),
                FaultAction::NlosBias { anchor, bias_m } => uwb.set_extra_bias_m(anchor, bias_m),
                FaultAction::ImuBias {
                    accel_mps2,
                    gyro_radps,
                } => {
                    imu.add_bias_step(accel_mps2, gyro_radps);
                }
            }
            next_fault += 1;
        }

        // IMU.
        let imu_sample = imu.sample(&truth);
        samples.imu += 1;
        clock.lap(&mut profile, |p| &mut p.imu_s);

        // Samples that reached the fusion core since the previous tick.
        while uwb_in_flight
            .front()
            .is_some_and(|(arrival, _, _)| *arrival <= t_us)
        {
            let Some((arrival, at, measurement)) = uwb_in_flight.pop_front() else {
                break;
            };
            if let Some(fix) = &measurement.fix {
                for estimator in &mut estimators {
                    estimator.push_uwb(fix);
                }
            }
            samples.uwb += 1;
            for observer in observers.iter_mut() {
                observer.uwb(arrival, &at, &measurement)?;
            }
        }
        while radar_in_flight
            .front()
            .is_some_and(|(arrival, _, _)| *arrival <= t_us)
        {
            let Some((arrival, at, frame)) = radar_in_flight.pop_front() else {
                break;
            };
            if let Some(fix) = &frame.fix {
                for estimator in &mut estimators {
                    estimator.push_radar(fix);
                }
            }
            nearest_m = frame.nearest_m;
            samples.radar += 1;
            for observer in observers.iter_mut() {
                observer.radar(arrival, &at, &frame)?;
            }
        }
        for observer in observers.iter_mut() {
            observer.imu(&imu_sample)?;
        }
        clock.lap(&mut profile, |p| &mut p.bookkeeping_s);

        // Fusion: every estimator on the same IMU sample and the same pushed fixes.
        let timed = tick.is_multiple_of(TIME_EVERY_TICKS);
        for (i, estimator) in estimators.iter_mut().enumerate() {
            let started = timed.then(Instant::now);
            match estimator.on_imu(&imu_sample) {
                Ok(report) => {
                    if i == 0 {
                        for meas in [report.fused_uwb_meas_us, report.fused_radar_meas_us]
                            .into_iter()
                            .flatten()
                        {
                            latency.push_us(t_us.saturating_sub(meas));
                        }
                    }
                }
                // A rejected step leaves the prediction standing (the fusion core's contract);
                // the run goes on and the summary counts it.
                Err(_) => fusion_errors[i] += 1,
            }
            if let Some(started) = started {
                step_ns[i].push(started.elapsed().as_nanos() as f64);
            }
        }
        clock.lap(&mut profile, |p| &mut p.fusion_s);

        // UWB and radar on their own clocks.
        if uwb_clock.fire(t_us) {
            let measurement = uwb.measure(&truth, &scene);
            uwb_in_flight.push_back((t_us + uwb_latency_us, truth, measurement));
        }
        clock.lap(&mut profile, |p| &mut p.uwb_s);
        if radar_clock.fire(t_us) && !radar_blind(&scenario.faults, t_us) {
            let heading = ImuHeading {
                rad: estimators[0].heading_rad(),
                sigma_rad: estimators[0].heading_sigma_rad(),
            };
            let frame = radar.frame(&truth, heading);
            radar_in_flight.push_back((t_us + radar_latency_us, truth, frame));
        }
        clock.lap(&mut profile, |p| &mut p.radar_s);

        // ASA every period T once the vehicle may move (Algorithm 1, "wait for time T").
        if let Some(asa) = asa.as_mut()
            && t_us >= next_asa_us
        {
            let heading = estimators[0].heading_rad();
            let delta_theta = wrap_angle(heading - heading_at_last_asa).abs();
            heading_at_last_asa = heading;
            (f_uwb, f_radar) = asa.step(delta_theta, nearest_m);
            uwb_clock.set_rate(f_uwb);
            radar_clock.set_rate(f_radar);
            next_asa_us += asa_period_us;
        }

        // Energy over this tick.
        let (imu_w, uwb_w, radar_w) = (power.imu_w(), power.uwb_w(f_uwb), power.radar_w(f_radar));
        imu_j += imu_w * tick_s;
        uwb_j += uwb_w * tick_s;
        radar_j += radar_w * tick_s;
        system_j += power.system_w(f_uwb, f_radar) * tick_s;
        fixed_sensing_j += fixed_sensing_w * tick_s;

        // Accuracy, scored once the vehicle may move (the calibration phase is not localization).
        let observe = tick.is_multiple_of(OBSERVE_EVERY_TICKS) && !observers.is_empty();
        if t_us >= calibration_us || observe {
            views.clear();
            for (i, estimator) in estimators.iter().enumerate() {
                let p = estimator.position_m();
                let position_m = Point2::new(p.x, p.y);
                let error_m = (position_m - truth.position_m).norm();
                if t_us >= calibration_us {
                    errors[i].push(error_m);
                }
                views.push(EstimateView {
                    name: names[i],
                    position_m,
                    covariance_m2: estimator.position_covariance_m2(),
                    error_m,
                });
            }
        }
        if observe {
            let view = TickView {
                truth: &truth,
                estimates: &views,
                heading_est_rad: estimators[0].heading_rad(),
                f_uwb_hz: f_uwb,
                f_radar_hz: f_radar,
                sensing_power_w: imu_w + uwb_w + radar_w,
                nearest_m,
            };
            for observer in observers.iter_mut() {
                observer.tick(&view)?;
            }
        }
        clock.lap(&mut profile, |p| &mut p.bookkeeping_s);

        if vehicle.finished() || t_us >= limit_us {
            break;
        }
        tick += 1;
    }
    for observer in observers.iter_mut() {
        observer.finish()?;
    }

    let sim_time_s = (tick * TICK_US) as f64 * 1e-6;
    let completed = vehicle.finished();
    let collisions = vehicle.collisions();
    if !completed {
        failure.get_or_insert_with(|| {
            format!("track not completed within {:.1} s", limit_us as f64 * 1e-6)
        });
    }
    if collisions > 0 && !scenario.collisions_expected {
        failure.get_or_insert_with(|| format!("{collisions} unexpected collision(s)"));
    }
    let wall_time_s = wall_start.elapsed().as_secs_f64();
    let sensing_j = imu_j + uwb_j + radar_j;
    let summary = RunSummary {
        scenario: scenario.name.clone(),
        world: scenario.world.name.clone(),
        track: scenario.track.kind_name().to_string(),
        speed_kmh: scenario.speed_kmh,
        seed,
        sim_time_s,
        wall_time_s,
        realtime_factor: if wall_time_s > 0.0 {
            sim_time_s / wall_time_s
        } else {
            0.0
        },
        collisions,
        track_completed: completed,
        estimators: estimators
            .iter()
            .zip(&errors)
            .zip(&step_ns)
            .zip(&fusion_errors)
            .map(|(((estimator, e), ns), &rejected_steps)| EstimatorSummary {
                name: estimator.kind().name().to_string(),
                rmse_m: e.rmse_m(),
                max_error_m: e.max_m(),
                p95_error_m: e.p95_m(),
                step_ns: ns.quantile(0.5),
                rejected_steps,
            })
            .collect(),
        energy: EnergySummary {
            imu_j,
            uwb_j,
            radar_j,
            sensing_j,
            system_j,
            fixed_rate_sensing_j: fixed_sensing_j,
            sensing_saving: if fixed_sensing_j > 0.0 {
                1.0 - sensing_j / fixed_sensing_j
            } else {
                0.0
            },
            mean_sensing_power_w: if sim_time_s > 0.0 {
                sensing_j / sim_time_s
            } else {
                0.0
            },
        },
        samples,
        latency_ms: LatencySummary {
            mean: latency.mean_ms(),
            p99: latency.p99_ms(),
        },
        faults: scenario.faults.iter().map(ToString::to_string).collect(),
    };
    Ok(RunOutcome { summary, failure })
}

/// DWM1001's maximum position rate, Hz (DESIGN.md "Sensor facts").
const UWB_MAX_HZ: f64 = 10.0;
/// AWR1843's maximum frame rate in the paper's configuration, Hz (§III-A).
const RADAR_MAX_HZ: f64 = 130.0;

/// Splits wall-clock time between the loop's parts; free when not profiling.
struct PartClock {
    last: Option<Instant>,
}

impl PartClock {
    fn new(enabled: bool) -> Self {
        Self {
            last: enabled.then(Instant::now),
        }
    }

    /// Charges the time since the previous lap to the field `part` selects.
    fn lap(&mut self, profile: &mut Option<&mut Profile>, part: impl Fn(&mut Profile) -> &mut f64) {
        if let (Some(last), Some(profile)) = (self.last.as_mut(), profile.as_deref_mut()) {
            let now = Instant::now();
            *part(profile) += (now - *last).as_secs_f64();
            *last = now;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_angle_stays_in_the_half_open_circle() {
        use std::f64::consts::PI;
        assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(-3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(0.5) - 0.5).abs() < 1e-12);
        assert!((wrap_angle(2.0 * PI - 0.1) + 0.1).abs() < 1e-12);
    }

    #[test]
    fn sample_clock_fires_at_its_rate_and_keeps_phase_when_retimed() {
        let mut clock = SampleClock::new(0, 10.0);
        let fired: Vec<TimeUs> = (0..=300)
            .map(|ms| ms * 1000)
            .filter(|&t| clock.fire(t))
            .collect();
        assert_eq!(fired, vec![0, 100_000, 200_000, 300_000]);
        // Slowed to 5 Hz after the firing at 300 ms: next at 500 ms, then 700 ms.
        clock.set_rate(5.0);
        let fired: Vec<TimeUs> = (301..=700)
            .map(|ms| ms * 1000)
            .filter(|&t| clock.fire(t))
            .collect();
        assert_eq!(fired, vec![500_000, 700_000]);
    }

    #[test]
    fn interpolation_halfway_between_two_states() {
        let a = GroundTruth {
            t_us: 0,
            position_m: Point2::new(0.0, 0.0),
            heading_rad: std::f64::consts::PI - 0.1,
            velocity_mps: Vector2::new(1.0, 0.0),
            accel_body_mps2: Vector2::zeros(),
            yaw_rate_radps: 0.0,
        };
        let b = GroundTruth {
            t_us: 4000,
            position_m: Point2::new(0.004, 0.0),
            heading_rad: -std::f64::consts::PI + 0.1,
            ..a
        };
        let mid = interpolate(&a, &b, 2000);
        assert!((mid.position_m.x - 0.002).abs() < 1e-12);
        // Across the ±π seam the short way: halfway is π itself.
        assert!((wrap_angle(mid.heading_rad - std::f64::consts::PI)).abs() < 1e-12);
    }
}
