//! `feel calibrate imu|uwb|radar CAPTURE...`: reads the captures, runs
//! `feel_sim::study::calibrate`, prints the report, writes the parameter file, JSON and plots.

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use feel_capture::inspect::{Format, detect};
use feel_capture::{CaptureError, ParseError};
use feel_sim::io::output::AtomicFile;
use feel_sim::study::calibrate::{self, CalibrateError, Calibration, imu, radar, uwb};

/// What every calibration takes.
#[derive(clap::Args, Debug)]
pub struct Common {
    /// Write the fitted model parameters to FILE: `(imu: (field: value, ...))` with the Rust
    /// field names, each under a comment with its 1σ uncertainty and source; a scenario
    /// names it in `sensors: (file: "...")`. An existing FILE keeps its other sections (so
    /// `calibrate imu` and `calibrate uwb` into one FILE make one parameter file) and, in this
    /// sensor's section, every field the calibration does not determine; the output says
    /// which fields were replaced.
    #[arg(long, value_name = "PARAMS.ron")]
    pub out: Option<PathBuf>,
    /// Write the report (every figure, the fields, what was not determined) as JSON to FILE.
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
}

/// The sensor to calibrate, and its captures.
#[derive(clap::Subcommand, Debug)]
pub enum CalibrateCommand {
    /// MPU6050 from static logs (raw register CSV or physical-units CSV, at rest, ideally ≥ 1 h):
    /// Allan deviation per axis (IEEE Std 952) → noise densities, bias instability and its
    /// correlation time, turn-on biases.
    Imu {
        /// Static IMU logs (`mpu6050-raw-csv` or `imu-csv`, see `feel inspect`).
        #[arg(required = true, value_name = "CAPTURE")]
        captures: Vec<PathBuf>,
        /// DLPF_CFG the logs were recorded with, 0–6 (the fit models its low-pass).
        #[arg(long, value_name = "N", default_value_t = 2)]
        dlpf: u8,
        /// Shortest cluster time the fit uses, s (default: 20 samples or 3 DLPF time constants).
        #[arg(long, value_name = "S")]
        tau_min: Option<f64>,
        /// Use only the samples from this log time on, s (the times the motion error and
        /// `feel inspect` give): the still part of a log begun while the IMU was set down.
        #[arg(long, value_name = "S")]
        from: Option<f64>,
        /// Use only the samples before this log time, s.
        #[arg(long, value_name = "S")]
        to: Option<f64>,
        /// Write the Allan plot of each log as DIR/allan-<capture>.png.
        #[arg(long, value_name = "DIR")]
        plot: Option<PathBuf>,
        #[command(flatten)]
        common: Common,
    },
    /// DWM1001 from static logs at surveyed places (`lec` lines or `dwm_loc_get` TLV logs):
    /// range residuals → LOS σ and the bias per anchor.
    Uwb {
        /// Static UWB logs, one per tag place.
        #[arg(required = true, value_name = "CAPTURE")]
        captures: Vec<PathBuf>,
        /// The tag's surveyed position, m: one per capture in order, or one for all.
        #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true)]
        tag: Vec<Position>,
        /// A survey RON: `(anchors: {"1A2B": (x, y, z)}, tags: {"capture.lec": (x, y, z)})`,
        /// m; anchors it lists replace the positions the lines give.
        #[arg(long, value_name = "FILE.ron")]
        survey: Option<PathBuf>,
        #[command(flatten)]
        common: Common,
    },
    /// AWR1843 from TI mmWave SDK UART captures (`.dat`): static ones → points per frame,
    /// SNR, Doppler noise at rest, range and Doppler bins; a moving one with ground truth →
    /// the ego-velocity error.
    Radar {
        /// Static captures (the radar at rest).
        #[arg(value_name = "CAPTURE")]
        captures: Vec<PathBuf>,
        /// A capture while moving; needs --truth and --frame-period-ms.
        #[arg(long, value_name = "CAPTURE.dat", requires_all = ["truth", "frame_period_ms"])]
        moving: Option<PathBuf>,
        /// Ground truth of the moving capture: CSV `t_s,x_m,y_m,theta_rad`.
        #[arg(long, value_name = "GT.csv", requires = "moving")]
        truth: Option<PathBuf>,
        /// Frame period of the moving capture, ms (`frameCfg` periodicity).
        #[arg(long, value_name = "MS", requires = "moving")]
        frame_period_ms: Option<f64>,
        /// Ground-truth time of the moving capture's first frame, s.
        #[arg(
            long,
            value_name = "S",
            default_value_t = 0.0,
            allow_hyphen_values = true
        )]
        t0: f64,
        #[command(flatten)]
        common: Common,
    },
}

/// A position `X,Y,Z` (or `X,Y` at z = 0), m.
#[derive(Clone, Copy, Debug)]
pub struct Position(pub [f64; 3]);

impl std::str::FromStr for Position {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let v: Result<Vec<f64>, _> = s.split(',').map(|p| p.trim().parse::<f64>()).collect();
        match v.as_deref() {
            Ok([x, y]) if x.is_finite() && y.is_finite() => Ok(Self([*x, *y, 0.0])),
            Ok([x, y, z]) if [x, y, z].iter().all(|v| v.is_finite()) => Ok(Self([*x, *y, *z])),
            _ => Err(format!("`{s}` is not X,Y,Z in m (e.g. 2.0,1.5,0.3)")),
        }
    }
}

/// Reads `path` whole; an unreadable file names itself.
fn bytes(path: &Path) -> Result<Vec<u8>, CalibrateError> {
    std::fs::read(path).map_err(|source| {
        CaptureError::Io {
            file: path.to_path_buf(),
            source,
        }
        .into()
    })
}

/// The file's format, which must be one of `wanted`.
fn format_of(
    path: &Path,
    data: &[u8],
    wanted: &[Format],
    what: &str,
) -> Result<Format, CalibrateError> {
    let found = detect(data).map_err(|hint| CaptureError::Unknown {
        file: path.to_path_buf(),
        hint,
    })?;
    if wanted.contains(&found) {
        Ok(found)
    } else {
        Err(CalibrateError::Unusable {
            file: path.to_path_buf(),
            why: format!(
                "is a `{}` capture, not {what} ({})",
                found.name(),
                wanted
                    .iter()
                    .map(|f| f.name())
                    .collect::<Vec<_>>()
                    .join(" or ")
            ),
        })
    }
}

fn text(path: &Path, data: &[u8]) -> Result<String, CalibrateError> {
    String::from_utf8(data.to_vec()).map_err(|e| {
        CaptureError::Parse {
            file: path.to_path_buf(),
            source: ParseError::Binary {
                offset: e.utf8_error().valid_up_to(),
                why: "not UTF-8 text".into(),
            },
        }
        .into()
    })
}

fn parse_error(path: &Path) -> impl Fn(ParseError) -> CalibrateError + '_ {
    move |source| {
        CaptureError::Parse {
            file: path.to_path_buf(),
            source,
        }
        .into()
    }
}

fn imu_log(path: &Path) -> Result<imu::ImuLog, CalibrateError> {
    let data = bytes(path)?;
    let format = format_of(
        path,
        &data,
        &[Format::Mpu6050RawCsv, Format::ImuCsv],
        "an IMU log",
    )?;
    let text = text(path, &data)?;
    let samples = if format == Format::Mpu6050RawCsv {
        feel_capture::imu::read_raw_csv(&text)
            .map_err(parse_error(path))?
            .iter()
            .map(feel_capture::imu::RawSample::to_physical)
            .collect()
    } else {
        feel_capture::imu::read_imu_csv(&text).map_err(parse_error(path))?
    };
    Ok(imu::ImuLog {
        file: path.to_path_buf(),
        samples,
    })
}

fn uwb_log(path: &Path) -> Result<uwb::UwbLog, CalibrateError> {
    let data = bytes(path)?;
    let format = format_of(
        path,
        &data,
        &[Format::Dwm1001Lec, Format::Dwm1001TlvLog],
        "a UWB log",
    )?;
    Ok(if format == Format::Dwm1001Lec {
        uwb::UwbLog::from_lec(path, &feel_capture::uwb::read_lec_log(&text(path, &data)?))
    } else {
        uwb::UwbLog::from_tlv(path, &feel_capture::uwb::read_tlv_log(&data))
    })
}

fn radar_capture(path: &Path) -> Result<radar::RadarCapture, CalibrateError> {
    let data = bytes(path)?;
    format_of(path, &data, &[Format::TiMmwaveUart], "a radar capture")?;
    Ok(radar::RadarCapture {
        file: path.to_path_buf(),
        stream: feel_capture::radar::read_stream(&data),
    })
}

fn motion(truth: &Path, frame_period_ms: f64, t0: f64) -> Result<radar::Motion, CalibrateError> {
    if !(frame_period_ms.is_finite() && frame_period_ms > 0.0) {
        return Err(CalibrateError::Input(format!(
            "--frame-period-ms {frame_period_ms}: must be a positive number of ms"
        )));
    }
    let data = bytes(truth)?;
    format_of(truth, &data, &[Format::GroundTruthCsv], "ground truth")?;
    let rows = feel_capture::samples::read::<feel_capture::samples::TruthRow>(&text(truth, &data)?)
        .map_err(parse_error(truth))?;
    Ok(radar::Motion {
        truth_file: truth.to_path_buf(),
        truth: rows,
        frame_period_s: frame_period_ms * 1e-3,
        t0_s: t0,
    })
}

/// The parameter file to write at `path` for `cal`, and for an existing file what became of
/// its section: a new file, or the existing one with `cal`'s fields put in (the section's
/// other fields, the file's other sections and its comments kept as written); an error names
/// the file that cannot be read or is not a parameter file.
fn params_text(path: &Path, cal: &Calibration) -> Result<(String, Option<String>), String> {
    let line: Vec<String> = std::iter::once("feel".to_owned())
        .chain(std::env::args().skip(1))
        .collect();
    let command = line.join(" ");
    match std::fs::read_to_string(path) {
        Ok(existing) => calibrate::merge_params_ron(&existing, cal, &command)
            .map(|merged| {
                let summary = merged.summary();
                (merged.text, Some(summary))
            })
            .map_err(|why| format!("{}: {why}; left as it is", path.display())),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok((
            calibrate::params_ron(std::slice::from_ref(cal), &command),
            None,
        )),
        Err(e) => Err(format!("{}: {e}", path.display())),
    }
}

/// Runs `feel calibrate`: 0 on success, 2 on bad input, 1 when an output cannot be written.
pub fn calibrate(command: &CalibrateCommand) -> ExitCode {
    let (CalibrateCommand::Imu { common, .. }
    | CalibrateCommand::Uwb { common, .. }
    | CalibrateCommand::Radar { common, .. }) = command;
    let outputs = [("--out", &common.out), ("--json", &common.json)];
    if let Some(why) = outputs.iter().find_map(|(flag, path)| {
        path.as_deref()
            .and_then(|p| crate::file_unwritable(flag, p))
    }) {
        return crate::bad_input(why);
    }
    let analysed = analyse(command);
    let (cal, common, plot) = match analysed {
        Ok(done) => done,
        Err(err) => {
            eprintln!("error: {err}");
            return ExitCode::from(2);
        }
    };
    // The parameter file's text first: an existing file that is not a parameter file is bad
    // input, refused before anything is written.
    let params = match common
        .out
        .as_deref()
        .map(|path| params_text(path, &cal))
        .transpose()
    {
        Ok(params) => params,
        Err(err) => {
            eprintln!("error: {err}");
            return ExitCode::from(2);
        }
    };
    // A reader who has gone (`| head`) ends the output quietly.
    let _ = write!(std::io::stdout(), "{}", cal.text());
    // Each file written, and for an existing parameter file what became of its section.
    let write = || -> Result<Vec<(PathBuf, Option<String>)>, String> {
        let mut written = Vec::new();
        if let Some(dir) = plot {
            let plots = imu::plot(&cal, dir).map_err(|e| e.to_string())?;
            written.extend(plots.into_iter().map(|p| (p, None)));
        }
        if let (Some(path), Some((ron, merged))) = (&common.out, &params) {
            AtomicFile::write_all(path, ron.as_bytes()).map_err(|e| e.to_string())?;
            written.push((path.clone(), merged.clone()));
        }
        if let Some(path) = &common.json {
            let mut json = serde_json::to_string_pretty(&cal).map_err(|e| e.to_string())?;
            json.push('\n');
            AtomicFile::write_all(path, json.as_bytes()).map_err(|e| e.to_string())?;
            written.push((path.clone(), None));
        }
        Ok(written)
    };
    match write() {
        Ok(written) => {
            for (w, merged) in written {
                let _ = writeln!(std::io::stdout(), "wrote {}", w.display());
                if let Some(merged) = merged {
                    let _ = writeln!(std::io::stdout(), "  {merged}");
                }
            }
            ExitCode::SUCCESS
        }
        Err(err) => {
            eprintln!("error: {err}");
            ExitCode::from(1)
        }
    }
}

type Analysed<'a> = (Calibration, &'a Common, Option<&'a Path>);

fn analyse(command: &CalibrateCommand) -> Result<Analysed<'_>, CalibrateError> {
    Ok(match command {
        CalibrateCommand::Imu {
            captures,
            dlpf,
            tau_min,
            from,
            to,
            plot,
            common,
        } => {
            if let Some(t) = tau_min.filter(|t| !(t.is_finite() && *t > 0.0)) {
                return Err(CalibrateError::Input(format!(
                    "--tau-min {t}: must be a positive number of s"
                )));
            }
            let (from_s, to_s) = (from.unwrap_or(0.0), to.unwrap_or(f64::INFINITY));
            if from_s.is_nan() || to_s.is_nan() || from_s >= to_s {
                return Err(CalibrateError::Input(format!(
                    "--from {from_s} --to {to_s}: --from must come before --to (log times, s)"
                )));
            }
            let logs = captures
                .iter()
                .map(|p| {
                    let log = imu_log(p)?;
                    if from.is_some() || to.is_some() {
                        log.window(from_s, to_s)
                    } else {
                        Ok(log)
                    }
                })
                .collect::<Result<Vec<_>, _>>()?;
            let opts = imu::ImuOptions {
                dlpf_cfg: *dlpf,
                tau_min_s: *tau_min,
            };
            (imu::calibrate(&logs, opts)?, common, plot.as_deref())
        }
        CalibrateCommand::Uwb {
            captures,
            tag,
            survey,
            common,
        } => {
            if tag.len() > 1 && tag.len() != captures.len() {
                return Err(CalibrateError::Input(format!(
                    "{} --tag for {} captures: give one per capture, in order, or one for all",
                    tag.len(),
                    captures.len()
                )));
            }
            let survey = survey
                .as_deref()
                .map(uwb::Survey::load)
                .transpose()?
                .unwrap_or_default();
            let logs = captures
                .iter()
                .map(|p| uwb_log(p))
                .collect::<Result<Vec<_>, _>>()?;
            let tags: Vec<[f64; 3]> = tag.iter().map(|t| t.0).collect();
            (uwb::calibrate(&logs, &tags, &survey)?, common, None)
        }
        CalibrateCommand::Radar {
            captures,
            moving,
            truth,
            frame_period_ms,
            t0,
            common,
        } => {
            if captures.is_empty() && moving.is_none() {
                return Err(CalibrateError::Input(
                    "give static captures, or --moving with --truth and --frame-period-ms".into(),
                ));
            }
            let statics = captures
                .iter()
                .map(|p| radar_capture(p))
                .collect::<Result<Vec<_>, _>>()?;
            let moving = match (moving, truth, frame_period_ms) {
                (Some(m), Some(t), Some(ms)) => Some((radar_capture(m)?, motion(t, *ms, *t0)?)),
                _ => None,
            };
            (
                radar::calibrate(&statics, moving.as_ref().map(|(c, m)| (c, m)))?,
                common,
                None,
            )
        }
    })
}
