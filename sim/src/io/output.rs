//! Files a run writes: the trace (`--trace`), every sensor sample (`--samples DIR`), and the
//! atomic-write helper they and the JSON summary share. Formats: docs/formats.md.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use feel_fusion::{Fix, ImuSample, TimeUs, seconds};
use feel_sensors::GroundTruth;
use feel_sensors::radar::RadarFrame;
use feel_sensors::uwb::UwbMeasurement;
use nalgebra::Point2;

use feel_capture::samples::{Record, TruthRow};
use feel_sensors::Scene;

use crate::run::replay::manifest::{manifest_text, relative_path};
use crate::run::{ObserveError, Observer, TickView};
use crate::scenario::Scenario;

/// The temporary files of this process's outputs still being written: what
/// [`remove_unfinished_and_exit`] removes when the process is interrupted.
static UNFINISHED: std::sync::Mutex<Vec<PathBuf>> = std::sync::Mutex::new(Vec::new());

/// The temporary name an output `path` is written under until it is complete: beside it,
/// hidden, marked with the process id (`.trace.csv.tmp1234`).
fn temp_beside(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map_or_else(|| "out".into(), |n| n.to_string_lossy().into_owned());
    path.with_file_name(format!(".{name}.tmp{}", std::process::id()))
}

/// Starts an output at `path`: removes what killed runs left in its folder, the first time
/// this process writes there (see [`remove_stale_temps`]), then lists its temporary name as
/// unfinished and returns it.
fn begin_temp(path: &Path) -> PathBuf {
    let dir = match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => dir,
        _ => Path::new("."),
    };
    let swept = SWEPT
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
        .iter()
        .any(|d| d == dir);
    if !swept {
        remove_stale_temps(dir);
    }
    let temp = temp_beside(path);
    mark_unfinished(&temp, true);
    temp
}

/// The folders [`remove_stale_temps`] has swept in this process.
static SWEPT: std::sync::Mutex<Vec<PathBuf>> = std::sync::Mutex::new(Vec::new());

/// Removes the temporary files in `dir` (`.NAME.tmpPID`, see [`temp_beside`]) whose process
/// no longer runs: what a run killed without the chance to clean up (SIGKILL, a power cut)
/// left. A live process's (another run writing there now) stays. Where processes cannot be
/// looked up (no `/proc`), nothing is removed.
pub(crate) fn remove_stale_temps(dir: &Path) {
    if !Path::new("/proc/self").exists() {
        return;
    }
    {
        let mut swept = SWEPT
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        if !swept.iter().any(|d| d == dir) {
            swept.push(dir.to_path_buf());
        }
    }
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let name = entry.file_name();
        let pid = name
            .to_str()
            .and_then(|n| n.strip_prefix('.'))
            .and_then(|n| n.rsplit_once(".tmp"))
            .filter(|(stem, _)| !stem.is_empty())
            .and_then(|(_, pid)| pid.parse::<u32>().ok());
        if let Some(pid) = pid
            && pid != std::process::id()
            && !Path::new(&format!("/proc/{pid}")).exists()
        {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

/// Notes `temp` as an output being written (`true`) or done with (`false`).
pub(crate) fn mark_unfinished(temp: &Path, unfinished: bool) {
    let mut list = UNFINISHED
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    if unfinished {
        list.push(temp.to_path_buf());
    } else if let Some(i) = list.iter().position(|p| p == temp) {
        list.swap_remove(i);
    }
}

/// Removes the temporary files of every output still being written and exits with `code`,
/// for Ctrl-C or SIGTERM (finished outputs, and a batch's finished jobs, stay). The list stays
/// locked until the exit, and an output is listed before its file is made, so none made
/// meanwhile is missed.
pub fn remove_unfinished_and_exit(code: i32) -> ! {
    let list = UNFINISHED
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    for temp in list.iter() {
        let _ = std::fs::remove_file(temp);
    }
    std::process::exit(code)
}

/// An output's temporary name beside its destination ([`begin_temp`]), renamed into place by
/// [`Placement::place`]; dropped unplaced, the temporary file is removed. What an
/// [`AtomicFile`] and a recording (whose file Rerun writes) share.
pub(crate) struct Placement {
    path: PathBuf,
    temp: PathBuf,
    /// Whether the temporary file is gone: renamed into place or removed.
    done: bool,
}

impl Placement {
    /// Starts an output at `path`.
    pub(crate) fn begin(path: &Path) -> Self {
        Self {
            temp: begin_temp(path),
            path: path.to_path_buf(),
            done: false,
        }
    }

    /// The destination.
    pub(crate) fn path(&self) -> &Path {
        &self.path
    }

    /// The temporary name to write under.
    pub(crate) fn temp(&self) -> &Path {
        &self.temp
    }

    /// Renames the temporary file into place (nothing once done); if it fails, the temporary
    /// file is removed.
    pub(crate) fn place(&mut self) -> std::io::Result<()> {
        if self.done {
            return Ok(());
        }
        let placed = std::fs::rename(&self.temp, &self.path);
        if placed.is_err() {
            self.abandon();
        } else {
            self.done = true;
            mark_unfinished(&self.temp, false);
        }
        placed
    }

    /// Removes the temporary file: nothing of it reaches the destination.
    pub(crate) fn abandon(&mut self) {
        if !self.done {
            self.done = true;
            let _ = std::fs::remove_file(&self.temp);
            mark_unfinished(&self.temp, false);
        }
    }
}

impl Drop for Placement {
    fn drop(&mut self) {
        self.abandon();
    }
}

/// A file written beside its destination under a temporary name and renamed into place on
/// [`AtomicFile::commit`], so a reader (or a crash) never sees half a file. Dropped without a
/// commit, the temporary file is removed.
pub struct AtomicFile {
    /// The file being written (`None` once flushed and synced); dropped before `placement`,
    /// so that its last bytes go to the temporary file before that is removed.
    writer: Option<BufWriter<File>>,
    placement: Placement,
}

impl AtomicFile {
    /// Starts writing `path` (its folder must exist).
    pub fn create(path: &Path) -> Result<Self, ObserveError> {
        let placement = Placement::begin(path);
        let file = File::create(placement.temp()).map_err(|e| ObserveError::io(path, &e))?;
        Ok(Self {
            writer: Some(BufWriter::new(file)),
            placement,
        })
    }

    /// Writes `bytes` to `path` atomically in one go.
    pub fn write_all(path: &Path, bytes: &[u8]) -> Result<(), ObserveError> {
        let mut file = Self::create(path)?;
        file.bytes(bytes)?;
        file.commit()
    }

    /// The buffered writer (an error once prepared).
    pub fn writer(&mut self) -> Result<&mut BufWriter<File>, ObserveError> {
        self.writer
            .as_mut()
            .ok_or_else(|| already_committed(self.placement.path()))
    }

    /// Flushes, syncs and renames the file into place; if any of it fails, the temporary
    /// file is removed.
    pub fn commit(&mut self) -> Result<(), ObserveError> {
        self.prepare()?;
        self.place()
    }

    /// Flushes and syncs the file under its temporary name, the part of a commit that can
    /// run out of disk; if it fails, the temporary file is removed.
    fn prepare(&mut self) -> Result<(), ObserveError> {
        let Some(writer) = self.writer.take() else {
            return Ok(());
        };
        let path = self.placement.path();
        let synced = writer
            .into_inner()
            .map_err(|e| ObserveError::io(path, e.error()))
            .and_then(|file| file.sync_all().map_err(|e| ObserveError::io(path, &e)));
        if synced.is_err() {
            self.placement.abandon();
        }
        synced
    }

    /// Renames the prepared file into place; if it fails, the temporary file is removed.
    fn place(&mut self) -> Result<(), ObserveError> {
        self.placement
            .place()
            .map_err(|e| ObserveError::io(self.placement.path(), &e))
    }

    pub(super) fn line(&mut self, args: std::fmt::Arguments<'_>) -> Result<(), ObserveError> {
        self.write_with(|w| w.write_fmt(args))
    }

    /// Appends `bytes`.
    pub(super) fn bytes(&mut self, bytes: &[u8]) -> Result<(), ObserveError> {
        self.write_with(|w| w.write_all(bytes))
    }

    /// Runs `write` on the buffered writer, its error naming the destination (borrowed, not
    /// copied: this runs for every line of every output).
    fn write_with(
        &mut self,
        write: impl FnOnce(&mut BufWriter<File>) -> std::io::Result<()>,
    ) -> Result<(), ObserveError> {
        let Self { writer, placement } = self;
        let writer = writer
            .as_mut()
            .ok_or_else(|| already_committed(placement.path()))?;
        write(writer).map_err(|e| ObserveError::io(placement.path(), &e))
    }
}

/// The error for a write to an [`AtomicFile`] after its commit.
fn already_committed(path: &Path) -> ObserveError {
    ObserveError {
        what: path.display().to_string(),
        message: "already committed".into(),
    }
}

/// `--trace FILE.csv`: one row per 10 ms of the primary estimator against the truth.
pub struct TraceWriter {
    file: AtomicFile,
}

/// The trace's header (DESIGN.md "Command line").
pub const TRACE_HEADER: &str = "t_s,x_true_m,y_true_m,theta_true_rad,x_est_m,y_est_m,err_m,f_uwb_hz,f_radar_hz,sensing_power_w,nearest_m";

impl TraceWriter {
    /// Starts the trace at `path`.
    pub fn create(path: &Path) -> Result<Self, ObserveError> {
        let mut file = AtomicFile::create(path)?;
        file.line(format_args!("{TRACE_HEADER}\n"))?;
        Ok(Self { file })
    }
}

impl Observer for TraceWriter {
    fn tick(&mut self, view: &TickView<'_>) -> Result<(), ObserveError> {
        let truth = view.truth;
        let Some(primary) = view.estimates.first() else {
            return Ok(());
        };
        // Without ground truth (a replay of a capture without it) its columns stay empty.
        let known = |v: f64| {
            if v.is_finite() {
                format!("{v:.4}")
            } else {
                String::new()
            }
        };
        self.file.line(format_args!(
            "{:.3},{},{},{},{:.4},{:.4},{},{},{},{:.4},{}\n",
            seconds(truth.t_us),
            known(truth.position_m.x),
            known(truth.position_m.y),
            known(truth.heading_rad),
            primary.position_m.x,
            primary.position_m.y,
            known(primary.error_m),
            view.f_uwb_hz,
            view.f_radar_hz,
            view.sensing_power_w,
            view.nearest_m
                .map_or_else(String::new, |d| format!("{d:.3}")),
        ))
    }

    fn finish(&mut self) -> Result<(), ObserveError> {
        self.file.commit()
    }
}

/// The streams of a capture as a [`CaptureWriter`] writes them: our CSVs ([`CsvStreams`],
/// `--samples`) or the parts' own formats ([`NativeStreams`](super::native::NativeStreams),
/// `--native`).
pub trait StreamFiles: Sized {
    /// Starts the stream files in `dir` (which exists).
    fn create(dir: &Path) -> Result<Self, ObserveError>;
    /// Takes the run's settings from `scenario`; returns the manifest's stream fields
    /// (`imu`, `uwb`, …, without `truth`) with their values as RON text.
    fn start(&mut self, scenario: &Scenario) -> Vec<(&'static str, String)>;
    /// An IMU sample (1 kHz).
    fn imu(&mut self, sample: &ImuSample<f64>) -> Result<(), ObserveError>;
    /// A UWB cycle reaching the fusion core at `t_us`.
    fn uwb(&mut self, t_us: TimeUs, m: &UwbMeasurement) -> Result<(), ObserveError>;
    /// A radar frame reaching the fusion core at `t_us`, measured at `truth.t_us` by the radar
    /// at `radar_pose` (see [`Observer::radar`]).
    fn radar(
        &mut self,
        t_us: TimeUs,
        truth: &GroundTruth,
        radar_pose: (Point2<f64>, f64),
        frame: &RadarFrame,
    ) -> Result<(), ObserveError>;
    /// The stream files, to commit at the end.
    fn files(&mut self) -> Vec<&mut AtomicFile>;
}

/// A capture of a run in `DIR`: its streams as `S` writes them, the ground truth every 10 ms
/// (`truth.csv`), and a capture manifest (`capture.ron`) that replays them.
pub struct CaptureWriter<S> {
    dir: PathBuf,
    manifest: Option<String>,
    truth: AtomicFile,
    streams: S,
}

/// `--samples DIR`: every sample the estimators saw as our CSVs, for users' own filters.
pub type SamplesWriter = CaptureWriter<CsvStreams>;

impl<S: StreamFiles> CaptureWriter<S> {
    /// Creates `dir` if needed and starts its files.
    pub fn create(dir: &Path) -> Result<Self, ObserveError> {
        std::fs::create_dir_all(dir).map_err(|e| ObserveError::io(dir, &e))?;
        let mut truth = AtomicFile::create(&dir.join("truth.csv"))?;
        truth.line(format_args!("{}\n", TruthRow::HEADER))?;
        Ok(Self {
            dir: dir.to_path_buf(),
            manifest: None,
            truth,
            streams: S::create(dir)?,
        })
    }
}

impl<S: StreamFiles> Observer for CaptureWriter<S> {
    fn start(&mut self, scenario: &Scenario, _scene: &Scene) -> Result<(), ObserveError> {
        let world = relative_path(&self.dir, &scenario.plan.path);
        let mut streams = self.streams.start(scenario);
        streams.push(("truth", r#"(file: "truth.csv")"#.to_owned()));
        self.manifest = Some(manifest_text(scenario, &world, &streams));
        Ok(())
    }

    fn tick(&mut self, view: &TickView<'_>) -> Result<(), ObserveError> {
        let t = view.truth;
        self.truth.line(format_args!(
            "{:.6},{:.6},{:.6},{:.6}\n",
            seconds(t.t_us),
            t.position_m.x,
            t.position_m.y,
            t.heading_rad
        ))
    }

    fn imu(&mut self, s: &ImuSample<f64>) -> Result<(), ObserveError> {
        self.streams.imu(s)
    }

    fn uwb(
        &mut self,
        t_us: TimeUs,
        _truth: &GroundTruth,
        m: &UwbMeasurement,
    ) -> Result<(), ObserveError> {
        self.streams.uwb(t_us, m)
    }

    fn radar(
        &mut self,
        t_us: TimeUs,
        truth: &GroundTruth,
        radar_pose: (Point2<f64>, f64),
        frame: &RadarFrame,
    ) -> Result<(), ObserveError> {
        self.streams.radar(t_us, truth, radar_pose, frame)
    }

    /// Writes every file to the disk, then renames them into place with the manifest last,
    /// so a full disk leaves the folder as it was.
    /// An older capture's manifest is removed before the first rename: were one to fail, no
    /// manifest would pair the older capture's streams with this one's.
    fn finish(&mut self) -> Result<(), ObserveError> {
        let manifest_path = self.dir.join("capture.ron");
        let mut manifest = match &self.manifest {
            Some(text) => {
                let mut file = AtomicFile::create(&manifest_path)?;
                file.bytes(text.as_bytes())?;
                Some(file)
            }
            None => None,
        };
        let mut files: Vec<&mut AtomicFile> = std::iter::once(&mut self.truth)
            .chain(self.streams.files())
            .chain(manifest.as_mut())
            .collect();
        for file in &mut files {
            file.prepare()?;
        }
        match std::fs::remove_file(&manifest_path) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                return Err(ObserveError::io(&manifest_path, &e));
            }
            _ => {}
        }
        for file in &mut files {
            file.place()?;
        }
        Ok(())
    }
}

/// Our CSVs (`--samples`, docs/formats.md): `imu.csv`, `uwb.csv`, `uwb_ranges.csv`,
/// `radar.csv`, `radar_points.csv`, `radar_match.csv`.
pub struct CsvStreams {
    imu: AtomicFile,
    uwb: AtomicFile,
    uwb_ranges: AtomicFile,
    radar: AtomicFile,
    radar_points: AtomicFile,
    radar_match: AtomicFile,
}

impl StreamFiles for CsvStreams {
    fn create(dir: &Path) -> Result<Self, ObserveError> {
        let start = |name: &str, header: &str| -> Result<AtomicFile, ObserveError> {
            let mut file = AtomicFile::create(&dir.join(name))?;
            file.line(format_args!("{header}\n"))?;
            Ok(file)
        };
        Ok(Self {
            imu: start("imu.csv", "t_us,ax_mps2,ay_mps2,gz_radps")?,
            uwb: start(
                "uwb.csv",
                "t_us,t_meas_us,x_m,y_m,vx_mps,vy_mps,var_x,var_y,var_vx,var_vy,n_ranges",
            )?,
            uwb_ranges: start("uwb_ranges.csv", "t_us,anchor,range_m,nlos")?,
            radar: start(
                "radar.csv",
                "t_us,t_meas_us,x_m,y_m,vx_mps,vy_mps,var_x,var_y,var_vx,var_vy,nearest_m,n_points",
            )?,
            radar_points: start("radar_points.csv", "t_us,x_m,y_m,radial_mps,snr_db,ghost")?,
            radar_match: start(
                "radar_match.csv",
                "t_us,offered,needed,gate_m,iterations,paired,last_step_m,fix",
            )?,
        })
    }

    fn start(&mut self, _scenario: &Scenario) -> Vec<(&'static str, String)> {
        [
            ("imu", "imu.csv"),
            ("uwb", "uwb.csv"),
            ("uwb_ranges", "uwb_ranges.csv"),
            ("radar", "radar.csv"),
        ]
        .into_iter()
        .map(|(field, file)| (field, format!("(file: {file:?})")))
        .collect()
    }

    fn imu(&mut self, s: &ImuSample<f64>) -> Result<(), ObserveError> {
        self.imu.line(format_args!(
            "{},{:.6},{:.6},{:.7}\n",
            s.t_us, s.accel_body_mps2.x, s.accel_body_mps2.y, s.gyro_z_radps
        ))
    }

    fn uwb(&mut self, t_us: TimeUs, m: &UwbMeasurement) -> Result<(), ObserveError> {
        for r in &m.ranges {
            self.uwb_ranges.line(format_args!(
                "{t_us},{},{:.4},{}\n",
                r.anchor,
                r.range_m,
                u8::from(r.nlos)
            ))?;
        }
        if let Some(f) = &m.fix {
            let fields = FixFields(f);
            self.uwb
                .line(format_args!("{fields},{}\n", m.ranges.len()))?;
        }
        Ok(())
    }

    fn radar(
        &mut self,
        t_us: TimeUs,
        _truth: &GroundTruth,
        (radar_position, radar_heading): (Point2<f64>, f64),
        frame: &RadarFrame,
    ) -> Result<(), ObserveError> {
        // Points in the world frame, placed with the radar's true pose at measurement time.
        for p in &frame.points {
            let w = p.world_position(radar_position, radar_heading);
            self.radar_points.line(format_args!(
                "{t_us},{:.4},{:.4},{:.4},{:.1},{}\n",
                w.x,
                w.y,
                p.radial_mps,
                p.snr_db(),
                u8::from(p.ghost)
            ))?;
        }
        if let Some(f) = &frame.fix {
            let fields = FixFields(f);
            self.radar.line(format_args!(
                "{fields},{},{}\n",
                frame
                    .nearest_m
                    .map_or_else(String::new, |d| format!("{d:.3}")),
                frame.points.len()
            ))?;
        }
        if let Some(m) = &frame.match_summary {
            self.radar_match.line(format_args!(
                "{t_us},{},{},{:.3},{},{},{:.4},{}\n",
                m.offered,
                m.needed,
                m.gate_m,
                m.iterations,
                m.paired,
                m.last_step_m,
                u8::from(frame.fix.is_some())
            ))?;
        }
        Ok(())
    }

    fn files(&mut self) -> Vec<&mut AtomicFile> {
        vec![
            &mut self.imu,
            &mut self.uwb,
            &mut self.uwb_ranges,
            &mut self.radar,
            &mut self.radar_points,
            &mut self.radar_match,
        ]
    }
}

/// The columns a UWB and a radar fix share: `t_us,t_meas_us,x_m,y_m,vx_mps,vy_mps,var_x,var_y,var_vx,var_vy`.
struct FixFields<'a>(&'a Fix<f64>);

impl std::fmt::Display for FixFields<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let Fix {
            t_us,
            t_meas_us,
            position_m: p,
            velocity_mps: v,
            position_var_m2: var,
            velocity_var_m2ps2: var_v,
        } = self.0;
        write!(
            f,
            "{t_us},{t_meas_us},{:.4},{:.4},{:.4},{:.4},{:.6},{:.6},{:.6},{:.6}",
            p.x, p.y, v.x, v.y, var.x, var.y, var_v.x, var_v.y
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A file that cannot be renamed into place (a folder stands there) leaves nothing
    /// behind: neither the destination nor its temporary file.
    #[test]
    fn a_failed_commit_removes_the_temporary_file() {
        let dir = std::env::temp_dir().join(format!("feel-atomic-{}", std::process::id()));
        let target = dir.join("taken");
        std::fs::create_dir_all(&target).unwrap();
        let err = AtomicFile::write_all(&target, b"data").unwrap_err();
        assert!(err.to_string().contains("taken"), "{err}");
        let left: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(left, ["taken"], "{left:?}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
