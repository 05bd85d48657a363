//! The estimators the simulator runs side by side on identical inputs.

/// Which measurements an estimator fuses on top of the shared IMU prediction.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum EstimatorKind {
    /// The paper's FEEL: IMU prediction, α/β-weighted UWB + radar update (§III-B).
    Feel,
    /// Baseline: IMU prediction, UWB update only (Fig. 4a).
    ImuUwb,
    /// Baseline: IMU prediction, radar update only (Fig. 4a).
    ImuRadar,
}

impl EstimatorKind {
    /// Every kind, in the order the paper lists them.
    pub const ALL: [EstimatorKind; 3] = [
        EstimatorKind::Feel,
        EstimatorKind::ImuUwb,
        EstimatorKind::ImuRadar,
    ];

    /// The name used in JSON and CSV outputs: `feel`, `imu_uwb`, `imu_radar`.
    pub const fn name(self) -> &'static str {
        match self {
            EstimatorKind::Feel => "feel",
            EstimatorKind::ImuUwb => "imu_uwb",
            EstimatorKind::ImuRadar => "imu_radar",
        }
    }
}
