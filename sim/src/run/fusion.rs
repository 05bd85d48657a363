//! The second stage: the radar's localization on the host, the estimators side by side on the
//! same samples, and ASA, whose rate commands go back to the source. It sees samples only,
//! never the world: what a simulated source or a recorded capture delivers is handled alike.

use std::collections::VecDeque;
use std::time::Instant;

use feel_fusion::{
    Asa, AsaParams, Estimator, EstimatorConfig, EstimatorKind, FusionError, ImuSample, StepReport,
    TimeUs,
};
use feel_sensors::radar::{ImuHeading, RadarFrame, RadarLocalizer};
use feel_sensors::uwb::UwbMeasurement;
use nalgebra::{Point2, Vector2};

use super::RunError;
use super::source::RadarInput;
use crate::angle::wrap_angle;

/// One estimator's last step: what it fused, or that it rejected the sample, and how long the
/// step took when it was timed.
#[derive(Clone, Copy, Debug)]
pub struct EstimatorStep {
    /// The step's report, or the fusion core's reason for rejecting it (the prediction then
    /// stands: the fusion core's contract).
    pub outcome: Result<StepReport, FusionError>,
    /// Wall-clock time of the step, ns, when it was timed.
    pub elapsed_ns: Option<f64>,
}

/// How far back the primary heading is kept for radar clouds still in flight, µs: well beyond
/// the AWR1843's 2 ms from frame to host.
const HEADING_HISTORY_US: TimeUs = 100_000;

/// The radar's localization, the estimators and ASA.
pub struct FusionStage {
    radar: RadarLocalizer,
    /// The last radar frame localized (for the observers).
    frame: RadarFrame,
    /// (tick, primary heading after that tick's step and the tick's gyro yaw rate less the
    /// primary's bias), oldest first, over the last [`HEADING_HISTORY_US`]: a cloud is
    /// localized when it arrives, with the heading and yaw rate of the instant it was
    /// measured.
    headings: VecDeque<(TimeUs, ImuHeading)>,
    estimators: Vec<Estimator<f64>>,
    steps: Vec<EstimatorStep>,
    asa: Option<Asa>,
    asa_period_us: TimeUs,
    next_asa_us: TimeUs,
    heading_at_last_asa: f64,
    rates_hz: (f64, f64),
}

impl FusionStage {
    /// `kinds` side by side (the first drives ASA and control), each built from `config` and
    /// starting at `start` (position m, heading rad), with `radar` localizing the clouds. With
    /// `asa`, rates start at its maxima and ASA steps every period once `calibration_us` has
    /// passed; without, the rates stay `fixed_rates_hz` (UWB, radar).
    pub fn new(
        radar: RadarLocalizer,
        kinds: &[EstimatorKind],
        config: &EstimatorConfig<f64>,
        start: (Point2<f64>, f64),
        asa: Option<AsaParams>,
        fixed_rates_hz: (f64, f64),
        calibration_us: TimeUs,
    ) -> Result<Self, RunError> {
        let (start_position, start_heading) = start;
        let estimators = kinds
            .iter()
            .map(|&kind| {
                Estimator::new(kind, config, start_position.coords, start_heading)
                    .map_err(|e| RunError::Fusion(e.to_string()))
            })
            .collect::<Result<Vec<_>, _>>()?;
        let asa_period_us = asa.map_or(0, |p| (p.period_s * 1e6).round() as TimeUs);
        let asa = asa
            .map(|p| Asa::new(p).map_err(|e| RunError::Fusion(e.to_string())))
            .transpose()?;
        let rates_hz = asa
            .as_ref()
            .map_or(fixed_rates_hz, |a| (a.uwb_hz(), a.radar_hz()));
        Ok(Self {
            radar,
            frame: RadarFrame {
                points: Vec::new(),
                fix: None,
                nearest_m: None,
                nearest_moving_m: None,
                position_cov_m2: None,
                velocity_mps: None,
                match_summary: None,
            },
            headings: VecDeque::new(),
            steps: vec![
                EstimatorStep {
                    outcome: Ok(StepReport::default()),
                    elapsed_ns: None,
                };
                estimators.len()
            ],
            estimators,
            asa,
            asa_period_us,
            next_asa_us: calibration_us + asa_period_us,
            heading_at_last_asa: start_heading,
            rates_hz,
        })
    }

    /// A UWB cycle that reached the fusion core: its fix, if the tag computed one, goes to
    /// every estimator for the next step.
    pub fn on_uwb(&mut self, measurement: &UwbMeasurement) {
        if let Some(fix) = &measurement.fix {
            for estimator in &mut self.estimators {
                estimator.push_uwb(fix);
            }
        }
    }

    /// A radar sample that reached the fusion core: a cloud is localized with the primary
    /// heading of its measurement instant; the frame's fix goes to every estimator, its
    /// nearest distance to ASA (the last frame's is ASA's `d`). Returns the localized frame.
    pub fn on_radar(&mut self, input: RadarInput) -> &RadarFrame {
        self.frame = match input {
            RadarInput::Cloud(cloud) => {
                let heading = self.heading_at(cloud.t_us);
                self.radar.process(cloud, heading)
            }
            RadarInput::Localized(frame) => *frame,
        };
        if let Some(fix) = &self.frame.fix {
            for estimator in &mut self.estimators {
                estimator.push_radar(fix);
            }
        }
        &self.frame
    }

    /// The primary heading after the last step at or before `t_us` (the oldest kept, or the
    /// current one, when there is none).
    fn heading_at(&self, t_us: TimeUs) -> ImuHeading {
        self.headings
            .iter()
            .rev()
            .find(|(t, _)| *t <= t_us)
            .or(self.headings.front())
            .map_or_else(|| self.heading(), |(_, h)| *h)
    }

    /// Every estimator's step on the IMU sample `imu`, each timed when `timed`; the results
    /// are in [`FusionStage::steps`].
    pub fn step(&mut self, imu: &ImuSample<f64>, timed: bool) {
        for (estimator, step) in self.estimators.iter_mut().zip(&mut self.steps) {
            let started = timed.then(Instant::now);
            step.outcome = estimator.on_imu(imu);
            step.elapsed_ns = started.map(|s| s.elapsed().as_nanos() as f64);
        }
        let heading = ImuHeading {
            yaw_rate_radps: imu.gyro_z_radps - self.estimators[0].gyro_bias_radps(),
            ..self.heading()
        };
        self.headings.push_back((imu.t_us, heading));
        while self
            .headings
            .front()
            .is_some_and(|(t, _)| t + HEADING_HISTORY_US < imu.t_us)
        {
            self.headings.pop_front();
        }
    }

    /// Every estimator's last step, in the order of the kinds.
    pub fn steps(&self) -> &[EstimatorStep] {
        &self.steps
    }

    /// ASA's step when one is due at `t_us` (Algorithm 1, "wait for time T"): the new UWB and
    /// radar rates, Hz, for the source.
    pub fn adapt(&mut self, t_us: TimeUs) -> Option<(f64, f64)> {
        let asa = self.asa.as_mut()?;
        if t_us < self.next_asa_us {
            return None;
        }
        let heading = self.estimators[0].heading_rad();
        let delta_theta = wrap_angle(heading - self.heading_at_last_asa).abs();
        self.heading_at_last_asa = heading;
        self.rates_hz = asa.step(delta_theta, self.frame.nearest_m);
        self.next_asa_us += self.asa_period_us;
        Some(self.rates_hz)
    }

    /// The UWB and radar rates in force, Hz.
    pub fn rates_hz(&self) -> (f64, f64) {
        self.rates_hz
    }

    /// The latest nearest-obstacle distance from the radar, m.
    pub fn nearest_m(&self) -> Option<f64> {
        self.frame.nearest_m
    }

    /// The estimators, the primary first.
    pub fn estimators(&self) -> &[Estimator<f64>] {
        &self.estimators
    }

    /// The primary estimator's pose: position m, heading rad (what the vehicle steers by when
    /// control follows the estimate).
    pub fn primary_pose(&self) -> (Point2<f64>, f64) {
        let primary = &self.estimators[0];
        let p: Vector2<f64> = primary.position_m();
        (Point2::new(p.x, p.y), primary.heading_rad())
    }

    /// The primary estimator's heading with its σ: what the radar's map match holds fixed
    /// (the yaw rate is left 0: [`FusionStage::step`] records the gyro's for each tick).
    pub fn heading(&self) -> ImuHeading {
        ImuHeading {
            rad: self.estimators[0].heading_rad(),
            sigma_rad: self.estimators[0].heading_sigma_rad(),
            yaw_rate_radps: 0.0,
        }
    }
}
