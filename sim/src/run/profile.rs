//! Where a run's wall-clock time goes, part by part (`feel bench`); free when not asked for.

use std::time::Instant;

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

/// A part of the loop that [`Profiler::lap`] charges time to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Part {
    /// [`Profile::physics_s`].
    Physics,
    /// [`Profile::imu_s`].
    Imu,
    /// [`Profile::uwb_s`].
    Uwb,
    /// [`Profile::radar_s`].
    Radar,
    /// [`Profile::fusion_s`].
    Fusion,
    /// [`Profile::bookkeeping_s`].
    Bookkeeping,
}

/// Splits wall-clock time between the loop's parts into a [`Profile`]; does nothing (and reads
/// no clock) without one.
pub struct Profiler<'a> {
    last: Option<Instant>,
    profile: Option<&'a mut Profile>,
}

impl<'a> Profiler<'a> {
    /// Charges time to `profile` when given.
    pub fn new(profile: Option<&'a mut Profile>) -> Self {
        Self {
            last: profile.is_some().then(Instant::now),
            profile,
        }
    }

    /// Charges the time since the previous lap to `part`.
    #[inline]
    pub fn lap(&mut self, part: Part) {
        if let (Some(last), Some(profile)) = (self.last.as_mut(), self.profile.as_deref_mut()) {
            let now = Instant::now();
            let seconds = (now - *last).as_secs_f64();
            *last = now;
            *match part {
                Part::Physics => &mut profile.physics_s,
                Part::Imu => &mut profile.imu_s,
                Part::Uwb => &mut profile.uwb_s,
                Part::Radar => &mut profile.radar_s,
                Part::Fusion => &mut profile.fusion_s,
                Part::Bookkeeping => &mut profile.bookkeeping_s,
            } += seconds;
        }
    }
}
