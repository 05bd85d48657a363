//! A recorded capture as a [`Source`]: `feel replay CAPTURE.ron` (docs/replay.md). The manifest
//! names the recorded files (read with feel-capture), the map and how to fuse; the samples go
//! through the same fusion stage, ASA and metrics as a simulated run's. The parts' own formats
//! (`lec` and TLV logs, radar `.dat`) are read in `native.rs`, with what the manifest declares
//! for them (a range σ, latencies, the radar's clock).
//!
//! Time: tick 0 is the capture's time 0 (every file's times plus its `offset_s`). The IMU
//! sample of a tick is the latest recorded at or before it (held over a gap, which is
//! counted). Without ASA every recorded UWB cycle and radar frame reaches the fusion core when
//! it arrived; with ASA, at each firing of a rate's clock the source takes the latest sample
//! measured at or before that instant that it has not taken yet, never one from the future.

pub mod manifest;
mod native;

pub use native::NLOS_FLAGGED_QUALITY;

use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::time::Instant;

use feel_capture::inspect::{Format, detect};
use feel_capture::samples::{self, RadarFixRow, RangeRow, TruthRow, UwbFixRow};
use feel_capture::timeline::Timeline;
use feel_capture::{CaptureError, ParseError, imu};
use feel_fusion::{Fix, ImuSample, TimeUs, seconds};
use feel_sensors::radar::{MountPose, RadarFrame};
use feel_sensors::uwb::{AnchorRange, UwbMeasurement};
use feel_sensors::{GroundTruth, Moving, Scene};
use nalgebra::{Point2, Vector2};

use super::metrics::ConsistencySummary;
use super::profile::Profiler;
use super::simulated::{SampleClock, due, interpolate};
use super::source::{Arrival, Now, RadarInput, Source};
use super::summary::RunSummary;
use super::summary::SafetySummary;
use super::{Observer, Profile, RunError, Stages, drive};
use crate::error::{LoadError, invalid, parse_ron, read_text};
use crate::scenario::{
    ControlSource, RADAR_MAX_HZ, Scenario, SensorSettings, UWB_MAX_HZ, part_rate, validate_asa,
};
use crate::site::as_built::Site;
use crate::site::load_world;
use crate::vehicle::Track;
use crate::vehicle::physics::Stepping;
use manifest::{CaptureSpec, StreamSpec};

/// A recorded sample: when it was measured and when it reached the host, on the capture's
/// clock, µs.
#[derive(Clone, Debug)]
struct Recorded<T> {
    t_meas_us: TimeUs,
    arrival_us: TimeUs,
    sample: T,
}

/// What one recorded stream held.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct StreamReport {
    /// `imu`, `uwb`, `radar` or `truth`.
    pub stream: &'static str,
    /// The file, as resolved.
    pub file: String,
    /// The format detected (`feel inspect`'s names).
    pub format: &'static str,
    /// Its records' times (measurement times), gaps included.
    pub timeline: Timeline,
    /// Records the reader skipped (broken serial data) or dropped (before time 0).
    pub skipped: usize,
}

/// A capture loaded from its manifest: the streams on one clock and the replay's settings.
#[derive(Clone, Debug)]
pub struct Capture {
    /// The replay's settings in a scenario's shape: its name, the map (`site.map` and
    /// `site.built`: the capture has no other room), the estimators, ASA, the calibration
    /// standstill, the seed, and the recorded rates as `sensors` (ASA off). Its track is a
    /// straight line from the start to the last truth position (for display only).
    pub scenario: Scenario,
    /// The estimators' start: position m, heading rad.
    pub start: (Point2<f64>, f64),
    /// What each stream held.
    pub streams: Vec<StreamReport>,
    imu: Vec<ImuSample<f64>>,
    uwb: Vec<Recorded<UwbMeasurement>>,
    radar: Vec<Recorded<RadarInput>>,
    truth: Vec<GroundTruth>,
}

/// The replay's outcome: the run's summary as `feel run` gives it, and what the replay adds.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ReplayOutcome {
    /// Summary (RMSE against the ground truth when the capture has one, else 0 with no
    /// samples scored), as `feel run --json` writes it.
    #[serde(flatten)]
    pub summary: RunSummary,
    /// What only a replay has.
    pub replay: ReplayReport,
}

/// What a replay reports besides a run's summary.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ReplayReport {
    /// Whether the capture has ground truth (without, the RMSE figures are 0: nothing scored).
    pub has_truth: bool,
    /// What each stream held.
    pub streams: Vec<StreamReport>,
    /// Ticks whose IMU sample was held from an earlier one (gaps in the IMU stream).
    pub imu_held_ticks: u64,
    /// Measures that need no ground truth: NIS per sensor, the estimators' disagreement.
    pub consistency: ConsistencySummary,
}

impl ReplayOutcome {
    /// What was replayed, the summary's results, then a line per stream and what the replay
    /// could not score. (A run's header would speak of a track, a speed and collisions, which
    /// a recording does not have.)
    pub fn table(&self) -> String {
        use std::fmt::Write as _;
        let s = &self.summary;
        let mut out = format!(
            "replay {}  (map {}, seed {})\nreplayed {:.2} s of capture in {:.3} s ({:.0}x real time)\n",
            s.scenario, s.world, s.seed, s.sim_time_s, s.wall_time_s, s.realtime_factor
        );
        out += &s.results();
        for s in &self.replay.streams {
            let _ = writeln!(
                out,
                "{} {} ({}): {}{}",
                s.stream,
                s.file,
                s.format,
                s.timeline.line(),
                if s.skipped > 0 {
                    format!(", {} record(s) skipped", s.skipped)
                } else {
                    String::new()
                }
            );
        }
        if self.replay.imu_held_ticks > 0 {
            let _ = writeln!(
                out,
                "imu: {} tick(s) without a new sample held the last one",
                self.replay.imu_held_ticks
            );
        }
        for n in &self.replay.consistency.nis {
            let _ = writeln!(
                out,
                "NIS {:<6} {} fixes, mean {:.2} (χ²(2): 2), {:.1} % below {:.3}, {:.1} % above {:.3} (2.5 % each when consistent)",
                n.sensor,
                n.fixes,
                n.mean,
                n.below * 100.0,
                n.bounds.0,
                n.above * 100.0,
                n.bounds.1
            );
        }
        for (name, d) in &self.replay.consistency.disagreement_m {
            let _ = writeln!(
                out,
                "disagreement {name} − primary: {:.2} cm RMS",
                d * 100.0
            );
        }
        if !self.replay.has_truth {
            let _ = writeln!(out, "no ground truth: the RMSE figures are not scored");
        }
        out
    }
}

/// A stream file's error, naming the manifest, its field and the file's own place.
fn stream_error(manifest: &Path, field: &str, file: &Path, source: ParseError) -> LoadError {
    LoadError::Capture {
        path: manifest.to_path_buf(),
        field: field.to_owned(),
        source: Box::new(CaptureError::Parse {
            file: file.to_path_buf(),
            source,
        }),
    }
}

/// A stream file, read and its format detected.
struct StreamFile<'a> {
    manifest: &'a Path,
    field: &'static str,
    spec: StreamSpec,
    path: PathBuf,
    bytes: Vec<u8>,
    format: Format,
    offset_us: i64,
}

impl<'a> StreamFile<'a> {
    fn open(manifest: &'a Path, field: &'static str, spec: &StreamSpec) -> Result<Self, LoadError> {
        let path = manifest
            .parent()
            .map_or_else(|| PathBuf::from(&spec.file), |d| d.join(&spec.file));
        let capture = |source| LoadError::Capture {
            path: manifest.to_path_buf(),
            field: format!("{field}.file"),
            source: Box::new(source),
        };
        let bytes = std::fs::read(&path).map_err(|source| {
            capture(CaptureError::Io {
                file: path.clone(),
                source,
            })
        })?;
        let format = detect(&bytes).map_err(|hint| {
            capture(CaptureError::Unknown {
                file: path.clone(),
                hint,
            })
        })?;
        if !spec.offset_s.is_finite() {
            return Err(invalid(
                manifest,
                format!("{field}.offset_s"),
                spec.offset_s,
                "allowed: a finite number of seconds",
            ));
        }
        let allowed: &[&str] = match (field, format) {
            ("uwb", Format::Dwm1001Lec | Format::Dwm1001TlvLog) => &["sigma_m", "latency_ms"],
            ("radar", Format::TiMmwaveUart) => {
                &["latency_ms", "cpu_clock_hz", "frame_period_ms", "snr_db"]
            }
            _ => &[],
        };
        let quoted = |names: &mut dyn Iterator<Item = &str>| {
            names
                .map(|a| format!("`{a}`"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        for (name, value) in spec.native_fields() {
            let Some(v) = value else { continue };
            if !allowed.contains(&name) {
                return Err(invalid(
                    manifest,
                    format!("{field}.{name}"),
                    v,
                    format!(
                        "not for a {} file as `{field}`: allowed there: {}",
                        format.name(),
                        if allowed.is_empty() {
                            format!(
                                "none of {}",
                                quoted(&mut spec.native_fields().iter().map(|(n, _)| *n))
                            )
                        } else {
                            quoted(&mut allowed.iter().copied())
                        }
                    ),
                ));
            }
            let (in_range, allowed_values) = match name {
                "latency_ms" => (v >= 0.0, "allowed: a finite number ≥ 0"),
                "snr_db" => (true, "allowed: a finite number of dB"),
                _ => (v > 0.0, "allowed: a finite number > 0"),
            };
            if !(v.is_finite() && in_range) {
                return Err(invalid(
                    manifest,
                    format!("{field}.{name}"),
                    v,
                    allowed_values,
                ));
            }
        }
        Ok(Self {
            manifest,
            field,
            spec: spec.clone(),
            path,
            bytes,
            format,
            offset_us: (spec.offset_s * 1e6).round() as i64,
        })
    }

    fn text(&self) -> Result<&str, LoadError> {
        std::str::from_utf8(&self.bytes).map_err(|e| {
            self.error(ParseError::Binary {
                offset: e.valid_up_to(),
                why: "not UTF-8 text".into(),
            })
        })
    }

    fn error(&self, source: ParseError) -> LoadError {
        stream_error(self.manifest, self.field, &self.path, source)
    }

    /// An error for a format this stream cannot be.
    fn wrong_format(&self, allowed: &str) -> LoadError {
        LoadError::Capture {
            path: self.manifest.to_path_buf(),
            field: format!("{}.file", self.field),
            source: Box::new(CaptureError::Unknown {
                file: self.path.clone(),
                hint: format!("it is {}; allowed here: {allowed}", self.format.name()),
            }),
        }
    }

    /// The stream's latency, µs: the manifest's `latency_ms`, else the part's `default_us`.
    fn latency_us(&self, default_us: TimeUs) -> TimeUs {
        self.spec
            .latency_ms
            .map_or(default_us, |ms| (ms * 1e3).round() as TimeUs)
    }

    /// `t_us` on the capture's clock (`None`: before its time 0).
    fn shift(&self, t_us: u64) -> Option<TimeUs> {
        TimeUs::try_from(t_us as i64 + self.offset_us).ok()
    }

    fn report(&self, stream: &'static str, times_us: &[u64], skipped: usize) -> StreamReport {
        StreamReport {
            stream,
            file: self.path.display().to_string(),
            format: self.format.name(),
            timeline: Timeline::of(times_us),
            skipped,
        }
    }
}

/// Loads the capture manifest at `path` and every file it names. `fusion`, when given,
/// replaces the manifest's estimators, ASA, calibration standstill and seed with a
/// scenario's (to replay a capture as that scenario would fuse it).
pub fn load_capture(path: &Path, fusion: Option<&Scenario>) -> Result<Capture, LoadError> {
    let text = read_text(path)?;
    let spec: CaptureSpec = parse_ron(path, &text)?;
    load_spec(path, spec, fusion).map_err(|e| e.located(path, &text))
}

/// [`load_capture`] of the parsed manifest.
fn load_spec(
    path: &Path,
    spec: CaptureSpec,
    fusion: Option<&Scenario>,
) -> Result<Capture, LoadError> {
    let world_path = path
        .parent()
        .map_or_else(|| PathBuf::from(&spec.world), |d| d.join(&spec.world));
    let world = load_world(&world_path).map_err(|e| LoadError::Inside {
        path: path.to_path_buf(),
        field: "world".into(),
        inner: Box::new(e),
    })?;
    // What the vehicle holds as its map, as a site built from this plan holds it.
    let mut map = match &world.map {
        Some(map) => (**map).clone(),
        None => crate::site::World {
            unmapped: Vec::new(),
            clutter: None,
            map: None,
            ..world
        },
    };
    if let Some(anchors) = &spec.anchors {
        if let Some(i) = anchors
            .iter()
            .position(|&(x, y)| !(x.is_finite() && y.is_finite()))
        {
            return Err(invalid(
                path,
                format!("anchors[{i}]"),
                format!("{:?}", anchors[i]),
                "allowed: finite coordinates, m",
            ));
        }
        map.anchors = anchors.iter().map(|&(x, y)| Point2::new(x, y)).collect();
    }

    let imu_file = StreamFile::open(path, "imu", &spec.imu)?;
    let (imu, imu_report) = read_imu(&imu_file)?;
    let (truth, truth_report) = optional(path, "truth", spec.truth.as_ref(), read_truth)?;
    let defaults: CaptureDefaults = match fusion {
        Some(s) => CaptureDefaults {
            estimators: s.estimators.clone(),
            asa: s.asa,
            calibration_s: s.calibration_s,
            seed: s.seed,
            parameters: s.parameters.clone(),
        },
        None => CaptureDefaults::from_spec(path, &spec)?,
    };
    // The standstill must end within the IMU log, or nothing after it is scored.
    let imu_span_s = match (imu.first(), imu.last()) {
        (Some(a), Some(b)) => (b.t_us - a.t_us) as f64 * 1e-6,
        _ => 0.0,
    };
    if defaults.calibration_s >= imu_span_s {
        return Err(invalid(
            path,
            "calibration_s",
            defaults.calibration_s,
            format!("allowed: shorter than the IMU log ({imu_span_s:.2} s)"),
        ));
    }
    let (ranges, _) = optional(path, "uwb_ranges", spec.uwb_ranges.as_ref(), |f| {
        read_ranges(f, map.anchors.len())
    })?;
    let parts = &defaults.parameters.sensors;
    let (uwb, uwb_report) = optional(path, "uwb", spec.uwb.as_ref(), |f| match f.format {
        Format::Dwm1001Lec | Format::Dwm1001TlvLog => {
            if spec.uwb_ranges.is_some() {
                return Err(invalid(
                    path,
                    "uwb_ranges",
                    "given",
                    "allowed: none with a lec or TLV `uwb`, whose records hold the ranges",
                ));
            }
            native::read_uwb(f, &map.anchors, &parts.uwb)
        }
        _ => read_uwb(f, &ranges, parts.uwb.latency_us),
    })?;
    let (radar, radar_report) = optional(path, "radar", spec.radar.as_ref(), |f| {
        if f.format == Format::TiMmwaveUart {
            native::read_radar(f, &parts.radar)
        } else {
            read_radar(f)
        }
    })?;

    let start = match (spec.start, truth.first()) {
        (Some((x, y, heading)), _) => {
            if !(x.is_finite() && y.is_finite() && heading.is_finite()) {
                return Err(invalid(
                    path,
                    "start",
                    format!("({x}, {y}, {heading})"),
                    "allowed: finite x m, y m, heading rad",
                ));
            }
            (Point2::new(x, y), heading)
        }
        (None, Some(t)) => (t.position_m, t.heading_rad),
        (None, None) => {
            return Err(invalid(
                path,
                "start",
                "none",
                "allowed: (x_m, y_m, heading_rad), needed when the capture has no `truth`",
            ));
        }
    };

    let rates = match spec.rates_hz {
        Some((uwb_rate_hz, radar_rate_hz)) => {
            part_rate(path, "rates_hz.0", uwb_rate_hz, UWB_MAX_HZ, "DWM1001")?;
            part_rate(path, "rates_hz.1", radar_rate_hz, RADAR_MAX_HZ, "AWR1843")?;
            SensorSettings {
                uwb_rate_hz,
                radar_rate_hz,
            }
        }
        None => SensorSettings {
            uwb_rate_hz: recorded_rate_hz(&uwb, UWB_MAX_HZ),
            radar_rate_hz: recorded_rate_hz(&radar, RADAR_MAX_HZ),
        },
    };
    let end = truth.last().map_or(start.0, |t| t.position_m);
    let name = spec.name.unwrap_or_else(|| {
        path.file_stem()
            .map_or_else(|| "capture".into(), |s| s.to_string_lossy().into_owned())
    });
    let scenario = Scenario {
        name,
        path: path.to_path_buf(),
        site: Site {
            map: map.clone(),
            built: map.clone(),
            deviations: Vec::new(),
            as_built: None,
        },
        plan: map,
        movers: Vec::new(),
        safety: None,
        track: Track::Straight {
            from: start.0,
            to: end,
        },
        speed_kmh: 0.0,
        laps: 1,
        seed: defaults.seed,
        estimators: defaults.estimators,
        asa: defaults.asa,
        sensors: rates,
        faults: Vec::new(),
        control: ControlSource::Truth,
        physics_hz: 1000.0,
        physics_stepping: Stepping::default(),
        calibration_s: defaults.calibration_s,
        collisions_expected: false,
        parameters: defaults.parameters,
    };
    let streams = std::iter::once(imu_report)
        .chain(uwb_report)
        .chain(radar_report)
        .chain(truth_report)
        .collect();
    Ok(Capture {
        scenario,
        start,
        streams,
        imu,
        uwb,
        radar,
        truth,
    })
}

/// The manifest's optional stream `field` read with `read` (nothing when not given).
fn optional<T>(
    manifest: &Path,
    field: &'static str,
    spec: Option<&StreamSpec>,
    read: impl FnOnce(&StreamFile<'_>) -> Result<(Vec<T>, StreamReport), LoadError>,
) -> Result<(Vec<T>, Option<StreamReport>), LoadError> {
    match spec {
        Some(s) => {
            let (records, report) = read(&StreamFile::open(manifest, field, s)?)?;
            Ok((records, Some(report)))
        }
        None => Ok((Vec::new(), None)),
    }
}

/// The fusion settings a manifest gives (or a scenario's defaults).
struct CaptureDefaults {
    estimators: Vec<feel_fusion::EstimatorKind>,
    asa: Option<feel_fusion::AsaParams>,
    calibration_s: f64,
    seed: u64,
    /// The parts' and the EKF's parameters: the `--fusion` scenario's, else the defaults.
    parameters: crate::scenario::params::Parameters,
}

impl CaptureDefaults {
    fn from_spec(path: &Path, spec: &CaptureSpec) -> Result<Self, LoadError> {
        let estimators: Vec<feel_fusion::EstimatorKind> = match &spec.estimators {
            Some(list) if list.is_empty() => {
                return Err(invalid(
                    path,
                    "estimators",
                    "[]",
                    "allowed: at least one of Feel, ImuUwb, ImuRadar, FeelAdaptive",
                ));
            }
            Some(list) => list.iter().map(|&e| e.into()).collect(),
            None => crate::scenario::spec::default_estimators()
                .into_iter()
                .map(Into::into)
                .collect(),
        };
        if let Some(i) = (1..estimators.len()).find(|&i| estimators[..i].contains(&estimators[i])) {
            return Err(invalid(
                path,
                format!("estimators[{i}]"),
                estimators[i].name(),
                "allowed: each estimator once",
            ));
        }
        let calibration_s = spec
            .calibration_s
            .unwrap_or_else(crate::scenario::spec::default_calibration_s);
        if !(calibration_s.is_finite() && calibration_s >= 0.0) {
            return Err(invalid(
                path,
                "calibration_s",
                calibration_s,
                "allowed: ≥ 0 s",
            ));
        }
        Ok(Self {
            estimators,
            asa: spec
                .asa
                .as_ref()
                .map(|a| validate_asa(path, a))
                .transpose()?,
            calibration_s,
            seed: spec
                .seed
                .unwrap_or_else(crate::scenario::spec::default_seed),
            parameters: crate::scenario::params::Parameters::default(),
        })
    }
}

/// The rate a stream was recorded at: its intervals between measurements per second, at most
/// `max_hz` (`max_hz` for fewer than two samples). The mean, not the median: a clock's
/// period is rounded to whole ticks, 130 Hz to intervals of 7 and 8 ms.
fn recorded_rate_hz<T>(stream: &[Recorded<T>], max_hz: f64) -> f64 {
    match (stream.first(), stream.last()) {
        (Some(a), Some(b)) if b.t_meas_us > a.t_meas_us => {
            ((stream.len() - 1) as f64 / ((b.t_meas_us - a.t_meas_us) as f64 * 1e-6)).min(max_hz)
        }
        _ => max_hz,
    }
}

/// The IMU stream: body x, y specific force and z rate (the chip's axes taken as the body's).
fn read_imu(file: &StreamFile<'_>) -> Result<(Vec<ImuSample<f64>>, StreamReport), LoadError> {
    let text = file.text()?;
    let physical: Vec<imu::ImuSample> = match file.format {
        Format::ImuCsv => imu::read_imu_csv(text).map_err(|e| file.error(e))?,
        Format::Mpu6050RawCsv => imu::read_raw_csv(text)
            .map_err(|e| file.error(e))?
            .iter()
            .map(imu::RawSample::to_physical)
            .collect(),
        _ => return Err(file.wrong_format("an IMU CSV (raw MPU6050 or physical units)")),
    };
    let mut out = Vec::with_capacity(physical.len());
    let mut skipped = 0;
    for (i, s) in physical.iter().enumerate() {
        let (Some(ax), Some(ay), Some(gz)) = (s.accel_mps2[0], s.accel_mps2[1], s.gyro_radps[2])
        else {
            return Err(file.error(ParseError::Line {
                line: 2 + i,
                why: "the replay needs the x and y accelerations and the z rate".into(),
            }));
        };
        let Some(t_us) = file.shift(s.t_us) else {
            skipped += 1;
            continue;
        };
        if out.last().is_some_and(|p: &ImuSample<f64>| p.t_us >= t_us) {
            return Err(file.error(ParseError::Line {
                line: 2 + i,
                why: format!("time {} µs does not increase", s.t_us),
            }));
        }
        out.push(ImuSample {
            t_us,
            accel_body_mps2: Vector2::new(ax, ay),
            gyro_z_radps: gz,
        });
    }
    if out.is_empty() {
        return Err(file.error(ParseError::Line {
            line: 1,
            why: "no IMU sample at or after the capture's time 0".into(),
        }));
    }
    let times: Vec<u64> = out.iter().map(|s| s.t_us).collect();
    let report = file.report("imu", &times, skipped);
    Ok((out, report))
}

/// Ground truth, velocity and yaw rate by central differences.
fn read_truth(file: &StreamFile<'_>) -> Result<(Vec<GroundTruth>, StreamReport), LoadError> {
    if file.format != Format::GroundTruthCsv {
        return Err(file.wrong_format("a ground-truth CSV `t_s,x_m,y_m,theta_rad`"));
    }
    let rows: Vec<TruthRow> = samples::read(file.text()?).map_err(|e| file.error(e))?;
    let mut out: Vec<GroundTruth> = Vec::with_capacity(rows.len());
    let mut skipped = 0;
    for (i, r) in rows.iter().enumerate() {
        let Some(t_us) = file.shift(r.t_us) else {
            skipped += 1;
            continue;
        };
        if out.last().is_some_and(|p| p.t_us >= t_us) {
            return Err(file.error(ParseError::Line {
                line: 2 + i,
                why: format!("time {} s does not increase", seconds(r.t_us)),
            }));
        }
        out.push(GroundTruth {
            t_us,
            position_m: Point2::new(r.x_m, r.y_m),
            heading_rad: r.theta_rad,
            velocity_mps: Vector2::zeros(),
            accel_body_mps2: Vector2::zeros(),
            yaw_rate_radps: 0.0,
        });
    }
    for i in 0..out.len() {
        let (a, b) = (out[i.saturating_sub(1)], out[(i + 1).min(out.len() - 1)]);
        let dt = (b.t_us - a.t_us) as f64 * 1e-6;
        if dt > 0.0 {
            out[i].velocity_mps = (b.position_m - a.position_m) / dt;
            out[i].yaw_rate_radps = crate::angle::wrap_angle(b.heading_rad - a.heading_rad) / dt;
        }
    }
    let times: Vec<u64> = out.iter().map(|t| t.t_us).collect();
    let report = file.report("truth", &times, skipped);
    Ok((out, report))
}

/// Our `uwb_ranges.csv`: (arrival µs, range), anchors checked against the map's.
fn read_ranges(
    file: &StreamFile<'_>,
    anchors: usize,
) -> Result<(Vec<(TimeUs, AnchorRange)>, StreamReport), LoadError> {
    if file.format != Format::FeelUwbRangesCsv {
        return Err(file.wrong_format("our `uwb_ranges.csv`"));
    }
    let rows: Vec<RangeRow> = samples::read(file.text()?).map_err(|e| file.error(e))?;
    let mut out = Vec::with_capacity(rows.len());
    for (i, r) in rows.iter().enumerate() {
        let anchor = r.anchor as usize;
        if anchor >= anchors {
            return Err(file.error(ParseError::Field {
                line: 2 + i,
                field: "anchor".into(),
                value: r.anchor.to_string(),
                why: format!("is not an anchor of the map (it has {anchors})"),
            }));
        }
        let Some(t_us) = file.shift(r.t_us) else {
            continue;
        };
        out.push((
            t_us,
            AnchorRange {
                anchor,
                range_m: r.range_m,
                nlos: r.nlos,
                first_path_gap_db: f64::NAN,
                rx_level_dbm: f64::NAN,
                true_range_m: f64::NAN,
                nlos_suspected: false,
            },
        ));
    }
    let times: Vec<u64> = out.iter().map(|r| r.0).collect();
    let report = file.report("uwb_ranges", &times, rows.len() - out.len());
    Ok((out, report))
}

/// A fix row on the capture's clock (`None`: before time 0).
fn fix_of(file: &StreamFile<'_>, row: &samples::FixRow) -> Option<Fix<f64>> {
    Some(Fix {
        t_us: file.shift(row.t_us)?,
        t_meas_us: file.shift(row.t_meas_us)?,
        position_m: Vector2::new(row.x_m, row.y_m),
        velocity_mps: Vector2::new(row.vx_mps, row.vy_mps),
        position_var_m2: Vector2::new(row.var_x, row.var_y),
        velocity_var_m2ps2: Vector2::new(row.var_vx, row.var_vy),
    })
}

/// An error unless the fix rows' measurement times increase.
fn check_increasing<'r>(
    file: &StreamFile<'_>,
    rows: impl Iterator<Item = &'r samples::FixRow>,
) -> Result<(), LoadError> {
    let times: Vec<(u64, u64)> = rows.map(|r| (r.t_meas_us, r.t_us)).collect();
    match times
        .windows(2)
        .position(|w| w[1].0 <= w[0].0 || w[1].1 < w[0].1)
    {
        Some(i) => Err(file.error(ParseError::Line {
            line: 3 + i,
            why: "measurement or arrival time does not increase".into(),
        })),
        None => Ok(()),
    }
}

/// The UWB stream: our `uwb.csv` with the ranges of `uwb_ranges.csv` by arrival time (a cycle
/// with ranges and no fix is a measurement without a fix, measured when its arrival says
/// less the tag's latency `latency_us`, µs, the capture's parameters').
fn read_uwb(
    file: &StreamFile<'_>,
    ranges: &[(TimeUs, AnchorRange)],
    latency_us: TimeUs,
) -> Result<(Vec<Recorded<UwbMeasurement>>, StreamReport), LoadError> {
    if file.format != Format::FeelUwbCsv {
        return Err(file.wrong_format("our `uwb.csv`, a DWM1001 `lec` or TLV log"));
    }
    let rows: Vec<UwbFixRow> = samples::read(file.text()?).map_err(|e| file.error(e))?;
    check_increasing(file, rows.iter().map(|r| &r.fix))?;
    let mut fixes: Vec<Fix<f64>> = Vec::with_capacity(rows.len());
    let mut skipped = 0;
    for r in &rows {
        match fix_of(file, &r.fix) {
            Some(f) => fixes.push(f),
            None => skipped += 1,
        }
    }
    // Cycles by arrival time: every fix, and every arrival of ranges.
    let mut arrivals: Vec<TimeUs> = fixes
        .iter()
        .map(|f| f.t_us)
        .chain(ranges.iter().map(|r| r.0))
        .collect();
    arrivals.sort_unstable();
    arrivals.dedup();
    let (mut fi, mut ri) = (0, 0);
    let mut out = Vec::with_capacity(arrivals.len());
    for t in arrivals {
        let fix = fixes.get(fi).filter(|f| f.t_us == t).copied();
        fi += usize::from(fix.is_some());
        let mut cycle = Vec::new();
        while let Some(&(_, r)) = ranges.get(ri).filter(|r| r.0 == t) {
            cycle.push(r);
            ri += 1;
        }
        out.push(Recorded {
            t_meas_us: fix.map_or(t.saturating_sub(latency_us), |f| f.t_meas_us),
            arrival_us: t,
            sample: UwbMeasurement { ranges: cycle, fix },
        });
    }
    let times: Vec<u64> = out.iter().map(|r| r.t_meas_us).collect();
    let report = file.report("uwb", &times, skipped);
    Ok((out, report))
}

/// The radar stream: our `radar.csv`, frames localized already (no points: `radar.csv` holds
/// none in the sensor frame).
fn read_radar(
    file: &StreamFile<'_>,
) -> Result<(Vec<Recorded<RadarInput>>, StreamReport), LoadError> {
    if file.format != Format::FeelRadarCsv {
        return Err(file.wrong_format("our `radar.csv`, a TI mmWave UART `.dat`"));
    }
    let rows: Vec<RadarFixRow> = samples::read(file.text()?).map_err(|e| file.error(e))?;
    check_increasing(file, rows.iter().map(|r| &r.fix))?;
    let mut out = Vec::with_capacity(rows.len());
    let mut skipped = 0;
    for r in &rows {
        let Some(fix) = fix_of(file, &r.fix) else {
            skipped += 1;
            continue;
        };
        out.push(Recorded {
            t_meas_us: fix.t_meas_us,
            arrival_us: fix.t_us,
            sample: RadarInput::Localized(Box::new(RadarFrame {
                points: Vec::new(),
                fix: Some(fix),
                nearest_m: r.nearest_m,
                nearest_moving_m: None,
                position_cov_m2: None,
                velocity_mps: Some(fix.velocity_mps),
                match_summary: None,
            })),
        });
    }
    let times: Vec<u64> = out.iter().map(|r| r.t_meas_us).collect();
    let report = file.report("radar", &times, skipped);
    Ok((out, report))
}

/// One recorded stream being replayed: what is left of it, the clock that decimates it (ASA
/// on), and the samples taken and in flight.
struct Replayed<'a, T> {
    recorded: &'a [Recorded<T>],
    next: usize,
    clock: Option<SampleClock>,
    in_flight: VecDeque<Arrival<T>>,
}

impl<'a, T: Clone> Replayed<'a, T> {
    fn new(recorded: &'a [Recorded<T>], clock: Option<SampleClock>) -> Self {
        Self {
            recorded,
            next: 0,
            clock,
            in_flight: VecDeque::new(),
        }
    }

    /// The samples measured by `t_us`: all of them without a clock; with one, when it fires,
    /// the latest not taken yet (the others are passed over).
    fn sample(&mut self, t_us: TimeUs, truth: impl Fn(TimeUs) -> GroundTruth) {
        let mut take = |r: &Recorded<T>| {
            self.in_flight.push_back(Arrival {
                arrival_us: r.arrival_us,
                truth: truth(r.t_meas_us),
                sample: r.sample.clone(),
            });
        };
        let measured = self.recorded[self.next..].partition_point(|r| r.t_meas_us <= t_us);
        match &mut self.clock {
            None => self.recorded[self.next..self.next + measured]
                .iter()
                .for_each(&mut take),
            Some(clock) => {
                if !clock.fire(t_us) {
                    return;
                }
                if let Some(latest) = self.recorded[self.next..self.next + measured].last() {
                    take(latest);
                }
            }
        }
        self.next += measured;
    }
}

/// A capture as the loop's source.
pub struct ReplaySource<'a> {
    capture: &'a Capture,
    scene: Scene,
    imu_next: usize,
    imu_held_ticks: u64,
    uwb: Replayed<'a, UwbMeasurement>,
    radar: Replayed<'a, RadarInput>,
    end_us: TimeUs,
    now_us: TimeUs,
}

impl<'a> ReplaySource<'a> {
    /// `capture` replayed, decimated by clocks starting at `rates_hz` (UWB, radar) when its
    /// scenario has ASA.
    pub fn new(capture: &'a Capture, (uwb_hz, radar_hz): (f64, f64)) -> Self {
        let asa = capture.scenario.asa.is_some();
        let clock = |hz| asa.then(|| SampleClock::new(0, hz));
        Self {
            capture,
            scene: capture.scenario.site.map.scene(),
            imu_next: 0,
            imu_held_ticks: 0,
            uwb: Replayed::new(&capture.uwb, clock(uwb_hz)),
            radar: Replayed::new(&capture.radar, clock(radar_hz)),
            end_us: capture.imu.last().map_or(0, |s| s.t_us),
            now_us: 0,
        }
    }

    /// Ticks whose IMU sample was held from an earlier tick.
    pub fn imu_held_ticks(&self) -> u64 {
        self.imu_held_ticks
    }

    /// Ground truth at `t_us`, linear between the recorded rows (the first or last row outside
    /// them; not a number without truth).
    fn truth_at(&self, t_us: TimeUs) -> GroundTruth {
        truth_at(&self.capture.truth, t_us)
    }
}

/// Ground truth at `t_us` from the rows `truth` (see [`ReplaySource`]).
fn truth_at(truth: &[GroundTruth], t_us: TimeUs) -> GroundTruth {
    let i = truth.partition_point(|t| t.t_us <= t_us);
    match (i.checked_sub(1).and_then(|j| truth.get(j)), truth.get(i)) {
        (Some(a), Some(b)) => interpolate(a, b, t_us),
        (Some(a), None) => GroundTruth { t_us, ..*a },
        (None, Some(b)) => GroundTruth { t_us, ..*b },
        (None, None) => GroundTruth {
            t_us,
            position_m: Point2::new(f64::NAN, f64::NAN),
            heading_rad: f64::NAN,
            velocity_mps: Vector2::new(f64::NAN, f64::NAN),
            accel_body_mps2: Vector2::new(f64::NAN, f64::NAN),
            yaw_rate_radps: f64::NAN,
        },
    }
}

impl Source for ReplaySource<'_> {
    fn advance(
        &mut self,
        t_us: TimeUs,
        _control_pose: Option<(Point2<f64>, f64)>,
        _profiler: &mut Profiler<'_>,
    ) -> Now {
        self.now_us = t_us;
        let imu = &self.capture.imu;
        let measured = imu[self.imu_next..].partition_point(|s| s.t_us <= t_us);
        if measured == 0 && self.imu_next > 0 {
            self.imu_held_ticks += 1;
        }
        self.imu_next += measured;
        let recorded = imu[self.imu_next.saturating_sub(1)];
        Now {
            truth: self.truth_at(t_us),
            imu: ImuSample { t_us, ..recorded },
        }
    }

    fn next_uwb(&mut self, t_us: TimeUs) -> Option<Arrival<UwbMeasurement>> {
        due(&mut self.uwb.in_flight, t_us)
    }

    fn next_radar(&mut self, t_us: TimeUs) -> Option<Arrival<RadarInput>> {
        due(&mut self.radar.in_flight, t_us)
    }

    fn sample(&mut self, t_us: TimeUs, _profiler: &mut Profiler<'_>) {
        let truth = &self.capture.truth;
        self.uwb.sample(t_us, |t| truth_at(truth, t));
        self.radar.sample(t_us, |t| truth_at(truth, t));
    }

    fn set_rates(&mut self, uwb_hz: f64, radar_hz: f64) {
        for (clock, hz) in [
            (&mut self.uwb.clock, uwb_hz),
            (&mut self.radar.clock, radar_hz),
        ] {
            if let Some(c) = clock {
                c.set_rate(hz);
            }
        }
    }

    fn finished(&self) -> bool {
        self.now_us >= self.end_us
    }

    fn scene(&self) -> &Scene {
        &self.scene
    }

    fn radar_mount(&self) -> MountPose {
        self.capture.scenario.parameters.sensors.mount.calibrated()
    }

    fn collisions(&self) -> u32 {
        0
    }

    fn movers(&self) -> &[Moving] {
        &[]
    }

    fn safety(&self) -> Option<SafetySummary> {
        None
    }

    fn has_truth(&self) -> bool {
        !self.capture.truth.is_empty()
    }
}

/// Replays `capture` through the fusion stage and metrics with its scenario's parameters
/// (the power model, the radar's processing and mount among them), feeding `observers`.
pub fn replay(
    capture: &Capture,
    observers: &mut [&mut dyn Observer],
    profile: Option<&mut Profile>,
) -> Result<ReplayOutcome, RunError> {
    let wall_start = Instant::now();
    let scenario = &capture.scenario;
    let mut stages = Stages::new(scenario, &scenario.parameters.sensors, capture.start)?;
    let mut source = ReplaySource::new(capture, stages.fusion.rates_hz());
    let limit_us = source.end_us;
    let run = drive(
        scenario,
        &mut source,
        &mut stages,
        observers,
        profile,
        (limit_us, wall_start),
    )?;
    Ok(ReplayOutcome {
        summary: run.summary,
        replay: ReplayReport {
            has_truth: source.has_truth(),
            streams: capture.streams.clone(),
            imu_held_ticks: source.imu_held_ticks(),
            consistency: stages.metrics.consistency(),
        },
    })
}
