//! The capture manifest (`CAPTURE.ron`, docs/replay.md): which files hold the recorded
//! streams, their clocks, the map, and how to fuse them. Parsed into [`CaptureSpec`], then
//! loaded by [`super::load_capture`].

use serde::Deserialize;

use crate::scenario::spec::{AsaSpec, EstimatorSpec};
use crate::site::spec::Xy;

/// `Capture(...)`: the recorded streams and how to replay them.
#[derive(Debug, Deserialize)]
#[serde(rename = "Capture", deny_unknown_fields)]
pub struct CaptureSpec {
    /// Short name; default: the manifest's file name without `.ron`.
    #[serde(default)]
    pub name: Option<String>,
    /// The map: a world file, relative to the manifest. Its anchors are where they were
    /// surveyed, unless `anchors` is given.
    pub world: String,
    /// The anchors as surveyed, m, in the order of the UWB stream's anchor indices (our CSVs),
    /// replacing the world file's.
    #[serde(default)]
    pub anchors: Option<Vec<Xy>>,
    /// The vehicle's pose at the capture's time 0: x m, y m, heading rad (default: the ground
    /// truth's first row; one of the two is needed).
    #[serde(default)]
    pub start: Option<(f64, f64, f64)>,
    /// Standstill at the start (gyro calibration), s (default 1, as a scenario's).
    #[serde(default)]
    pub calibration_s: Option<f64>,
    /// Estimators run side by side, the first primary (default all three, as a scenario's).
    #[serde(default)]
    pub estimators: Option<Vec<EstimatorSpec>>,
    /// Adaptive sensing: decimates the recorded UWB and radar streams to ASA's rates.
    #[serde(default)]
    pub asa: Option<AsaSpec>,
    /// Seed of the radar localization's random draws (RANSAC), default 1 (a scenario's).
    #[serde(default)]
    pub seed: Option<u64>,
    /// The rates the UWB tag and the radar were set to, Hz: what the energy of a replay
    /// without ASA is counted at (default: measured from the streams, their samples per second).
    #[serde(default)]
    pub rates_hz: Option<(f64, f64)>,
    /// The IMU: an MPU6050 raw register CSV or a physical-units IMU CSV (our `imu.csv`).
    pub imu: StreamSpec,
    /// The UWB tag: our `uwb.csv`, or a DWM1001 `lec` or TLV log (located by our engine).
    #[serde(default)]
    pub uwb: Option<StreamSpec>,
    /// The ranges of our `uwb.csv` (`uwb_ranges.csv`), optional.
    #[serde(default)]
    pub uwb_ranges: Option<StreamSpec>,
    /// The radar: our `radar.csv` (fixes localized already), or a TI mmWave UART `.dat`
    /// (clouds, localized in the replay).
    #[serde(default)]
    pub radar: Option<StreamSpec>,
    /// Ground truth `t_s,x_m,y_m,theta_rad` (motion capture), optional.
    #[serde(default)]
    pub truth: Option<StreamSpec>,
}

/// One recorded stream.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StreamSpec {
    /// The file, relative to the manifest; its format is detected from its content.
    pub file: String,
    /// Added to the file's times to put them on the capture's clock, s (default 0). For a
    /// radar `.dat`: the capture's time of the radar's time 0 (see `cpu_clock_hz`,
    /// `frame_period_ms`).
    #[serde(default)]
    pub offset_s: f64,
    /// A `lec` or TLV log: the σ of a range for our location engine, m (default the
    /// parameters' `sigma_los_m`, the DWM1001's datasheet "±10 cm" read as 2σ: 0.05 m).
    #[serde(default)]
    pub sigma_m: Option<f64>,
    /// A `lec` or TLV log: the host time less this is when the cycle was measured; a radar
    /// `.dat`: a frame reaches the host this long after it was measured, ms (default the
    /// parameters' `latency_us`: UWB 9.46 ms, radar 2 ms).
    #[serde(default)]
    pub latency_ms: Option<f64>,
    /// A radar `.dat`: the clock of the header's cycle counter, Hz (the AWR1843's R4F: 200
    /// MHz); frame times are `offset_s` + the counter, unwrapped, over this clock.
    #[serde(default)]
    pub cpu_clock_hz: Option<f64>,
    /// A radar `.dat` (instead of `cpu_clock_hz`): the configured frame period, ms; frame
    /// number n is measured at `offset_s` + (n − 1) × the period.
    #[serde(default)]
    pub frame_period_ms: Option<f64>,
    /// A radar `.dat` whose frames lack side info (TLV 7, off in the demo's guiMonitor): the
    /// SNR given to their points, dB, so that the localization weighs them alike. Points with
    /// side info keep their own.
    #[serde(default)]
    pub snr_db: Option<f64>,
}

impl StreamSpec {
    /// The native-format fields given, by name.
    pub fn native_fields(&self) -> [(&'static str, Option<f64>); 5] {
        [
            ("sigma_m", self.sigma_m),
            ("latency_ms", self.latency_ms),
            ("cpu_clock_hz", self.cpu_clock_hz),
            ("frame_period_ms", self.frame_period_ms),
            ("snr_db", self.snr_db),
        ]
    }
}

/// The manifest of a capture `feel run` wrote of `scenario`: its world at `world` (relative
/// to the manifest), its start pose, the fusion settings, and its `streams`: each a field
/// (`imu`, `uwb`, `uwb_ranges`, `radar`, `truth`) with its value as RON text
/// (`(file: "imu.csv")`). Numbers are written exactly (shortest round-trip form), so the
/// replay starts where the run did.
pub fn manifest_text(
    scenario: &crate::scenario::Scenario,
    world: &str,
    streams: &[(&str, String)],
) -> String {
    use std::fmt::Write as _;
    let (start, heading) = scenario.track.start_pose();
    let estimators: Vec<String> = scenario
        .estimators
        .iter()
        .map(|e| format!("{e:?}"))
        .collect();
    let asa = scenario.asa.map_or_else(
        || "None".to_owned(),
        |a| {
            let rate = |r: feel_fusion::RateParams| {
                format!(
                    "(min_hz: {:?}, gamma_hz: {:?}, max_hz: {:?}, m: {:?}, c_hz: {:?})",
                    r.min_hz, r.gamma_hz, r.max_hz, r.m, r.c_hz
                )
            };
            format!(
                "Some((theta_deg: {:?}, near_m: {:?}, period_s: {:?}, uwb: {}, radar: {}))",
                a.theta_deg,
                a.near_m,
                a.period_s,
                rate(a.uwb),
                rate(a.radar)
            )
        },
    );
    let mut out = String::new();
    let _ = writeln!(
        out,
        "// Written by `feel run`; replay with `feel replay` on this file (docs/replay.md)."
    );
    let _ = writeln!(out, "Capture(");
    let _ = writeln!(out, "    name: {:?},", scenario.name);
    let _ = writeln!(out, "    world: {world:?},");
    let _ = writeln!(
        out,
        "    start: ({:?}, {:?}, {:?}),",
        start.x, start.y, heading
    );
    let _ = writeln!(out, "    calibration_s: {:?},", scenario.calibration_s);
    let _ = writeln!(out, "    estimators: [{}],", estimators.join(", "));
    let _ = writeln!(out, "    asa: {asa},");
    let _ = writeln!(out, "    seed: {},", scenario.seed);
    let _ = writeln!(
        out,
        "    rates_hz: ({:?}, {:?}),",
        scenario.sensors.uwb_rate_hz, scenario.sensors.radar_rate_hz
    );
    for (field, value) in streams {
        let _ = writeln!(out, "    {field}: {value},");
    }
    let _ = writeln!(out, ")");
    out
}

/// `target` relative to the folder `from` (both made absolute first), with `/` separators;
/// `target` as given when they share no root.
pub fn relative_path(from: &std::path::Path, target: &std::path::Path) -> String {
    use std::path::Component;
    let absolute = |p: &std::path::Path| std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
    let normal = |p: std::path::PathBuf| -> Vec<String> {
        let mut parts: Vec<String> = Vec::new();
        for c in p.components() {
            match c {
                Component::ParentDir => {
                    parts.pop();
                }
                Component::CurDir => {}
                other => parts.push(other.as_os_str().to_string_lossy().into_owned()),
            }
        }
        parts
    };
    let (from, to) = (normal(absolute(from)), normal(absolute(target)));
    if from.first() != to.first() {
        return target.display().to_string();
    }
    let common = from.iter().zip(&to).take_while(|(a, b)| a == b).count();
    let mut parts: Vec<String> = vec!["..".into(); from.len() - common];
    parts.extend(to[common..].iter().cloned());
    parts.join("/")
}
