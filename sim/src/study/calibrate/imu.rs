//! IMU calibration from static logs: Allan deviation per axis (IEEE Std 952) → the
//! [`Mpu6050Params`](feel_sensors::imu::Mpu6050Params) noise, bias-instability and offset
//! fields, as the inverse of the model:
//!
//! - `*_noise_*`: the white term N (σ(τ) = N/√τ at τ = 1 s), which is how the model reads
//!   its densities (sensors/src/imu.rs);
//! - `*_bias_instability_*`: the fitted Gauss–Markov σ_b divided by
//!   [`GM_SIGMA_PER_INSTABILITY`], the factor the model multiplies by; `bias_correlation_s`
//!   its T_c. The IEEE reading σ_min/0.664 is reported beside it;
//! - `*_offset_*`: the model draws the turn-on offset uniformly within ±bound per seed, so n
//!   measured offsets b give the bound's unbiased estimate (n + 1)/n·max|b|, σ bound/√(n(n + 2)).
//!
//! The model is planar: accelerometer x, y and gyro z. Other axes are reported, not mapped.
//! A log in which the IMU moves is refused, with where and by how much ([`MOTION_SIGMAS`]).

use std::path::PathBuf;

use feel_capture::imu::{ImuSample, STANDARD_GRAVITY_MPS2};
use feel_capture::timeline::Timeline;
use feel_sensors::imu::{GM_SIGMA_PER_INSTABILITY, dlpf_bandwidth_hz};

use super::allan::{self, AllanFit, AllanPoint};
use super::{CalibrateError, Calibration, Estimate, Figure, Param, name_of};
use crate::study::plot::{self, Guide, Mark, Panel, Series};

/// Options of an IMU calibration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImuOptions {
    /// DLPF_CFG the log was recorded with (0–6): the fit models its low-pass.
    pub dlpf_cfg: u8,
    /// Shortest τ the fit uses, s (`None`: 20 samples or three DLPF time constants).
    pub tau_min_s: Option<f64>,
}

impl Default for ImuOptions {
    fn default() -> Self {
        Self {
            // The model's default, DLPF_CFG 2.
            dlpf_cfg: 2,
            tau_min_s: None,
        }
    }
}

/// One axis of one capture: its Allan curve and what the fit found.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct AxisCurve {
    /// The capture's file name.
    pub capture: String,
    /// `ax`, `ay`, `az`, `gx`, `gy`, `gz`.
    pub axis: &'static str,
    /// Unit of `points`' σ: m/s² or rad/s.
    pub unit: &'static str,
    /// The Allan deviation.
    pub points: Vec<AllanPoint>,
    /// The fit.
    pub fit: AllanFit,
    /// The DLPF time constant the fit modelled, s.
    pub lowpass_s: f64,
    /// Mean of the axis with gravity removed (the turn-on bias), SI units.
    pub bias: Estimate,
    /// The gravity removed from the mean, m/s² (±g on the axis it lies on, else 0).
    pub gravity_mps2: f64,
}

/// Axis names, accelerometer then gyro.
const AXES: [&str; 6] = ["ax", "ay", "az", "gx", "gy", "gz"];

/// A static log: its file and samples.
pub struct ImuLog {
    /// The file.
    pub file: PathBuf,
    /// Its samples.
    pub samples: Vec<ImuSample>,
}

impl ImuLog {
    /// The log cut to the samples at log times from `from_s` (inclusive) to `to_s`
    /// (exclusive), s, as the motion error and `feel inspect` give them: the still part of a
    /// log in which the IMU was picked up or set down. An error when none is left.
    pub fn window(mut self, from_s: f64, to_s: f64) -> Result<Self, CalibrateError> {
        let span = match (self.samples.first(), self.samples.last()) {
            (Some(a), Some(b)) => format!(
                "the log runs from t = {:.2} s to {:.2} s",
                a.t_us as f64 * 1e-6,
                b.t_us as f64 * 1e-6
            ),
            _ => "the log has no samples".to_owned(),
        };
        self.samples.retain(|s| {
            let t = s.t_us as f64 * 1e-6;
            (from_s..to_s).contains(&t)
        });
        if self.samples.is_empty() {
            return Err(CalibrateError::Unusable {
                file: self.file,
                why: if to_s.is_finite() {
                    format!("no samples from t = {from_s} s to {to_s} s ({span})")
                } else {
                    format!("no samples from t = {from_s} s on ({span})")
                },
            });
        }
        Ok(self)
    }
}

/// Analyses every axis of every log; the calibration maps accel x, y and gyro z.
pub fn calibrate(logs: &[ImuLog], opts: ImuOptions) -> Result<Calibration, CalibrateError> {
    let (accel_bw, gyro_bw) = dlpf_bandwidth_hz(opts.dlpf_cfg).ok_or_else(|| {
        CalibrateError::Input(format!(
            "--dlpf {}: DLPF_CFG is 0–6 (register 26 CONFIG)",
            opts.dlpf_cfg
        ))
    })?;
    let mut cal = Calibration::new(
        "imu",
        "Mpu6050Params",
        logs.iter().map(|l| l.file.as_path()),
    );
    for log in logs {
        let name = name_of(&log.file);
        let unusable = |why: String| CalibrateError::Unusable {
            file: log.file.clone(),
            why,
        };
        let times: Vec<u64> = log.samples.iter().map(|s| s.t_us).collect();
        let timeline = Timeline::of(&times);
        let dt = timeline
            .median_interval_s
            .filter(|d| *d > 0.0)
            .ok_or_else(|| unusable("fewer than two samples with increasing times".into()))?;
        let fs = 1.0 / dt;
        if timeline.gaps > 0 || timeline.backwards > 0 {
            cal.notes.push(format!(
                "{name}: {} gap(s) and {} step(s) back in time; the Allan deviation assumes \
                 even sampling at {fs:.1} Hz",
                timeline.gaps, timeline.backwards
            ));
        }
        if let Some(moving) = motion(&log.samples, fs) {
            return Err(unusable(moving.why()));
        }
        let duration = log.samples.len() as f64 * dt;
        let mut any = false;
        for (k, axis) in AXES.iter().enumerate() {
            let Some(values) = axis_values(&log.samples, k) else {
                continue;
            };
            if values.windows(2).all(|w| w[0] == w[1]) {
                cal.notes.push(format!(
                    "{name}: {axis} is constant (a channel not recorded?); skipped"
                ));
                continue;
            }
            any = true;
            let is_accel = k < 3;
            let lowpass_s =
                1.0 / (2.0 * std::f64::consts::PI * if is_accel { accel_bw } else { gyro_bw });
            let tau_min = opts.tau_min_s.unwrap_or((20.0 * dt).max(3.0 * lowpass_s));
            let points = allan::allan_deviation(&values, fs);
            let fit = allan::fit(&points, lowpass_s, tau_min, duration);
            let mean = values.iter().sum::<f64>() / values.len() as f64;
            // Gravity lies on the accelerometer axis that reads more than half a g.
            let gravity = if is_accel && mean.abs() > 0.5 * STANDARD_GRAVITY_MPS2 {
                STANDARD_GRAVITY_MPS2.copysign(mean)
            } else {
                0.0
            };
            if gravity != 0.0 {
                cal.notes.push(format!(
                    "{name}: gravity ({:+.0} g) removed from the mean of {axis}",
                    gravity / STANDARD_GRAVITY_MPS2
                ));
            }
            let bias = Estimate::new(mean - gravity, mean_sigma(&fit, &points, duration));
            for u in &fit.undetermined {
                cal.undetermined.push(format!("{name} {axis}: {u}"));
            }
            cal.allan.push(AxisCurve {
                capture: name.clone(),
                axis,
                unit: if is_accel { "m/s²" } else { "rad/s" },
                points,
                fit,
                lowpass_s,
                bias,
                gravity_mps2: gravity,
            });
        }
        if !any {
            return Err(unusable("no complete accelerometer or gyro channel".into()));
        }
    }
    figures(&mut cal);
    params(&mut cal);
    cal.undetermined.extend(
        [
            "scale_tolerance, cross_axis_tolerance: a static log has one attitude (a multi-position or rate-table test would show them)",
            "gyro_g_sensitivity_dps_per_g: needs the IMU in several orientations",
            "dlpf_cfg, sample_rate_hz, ranges: settings of the part, not measured (given with --dlpf, read from the log)",
        ]
        .map(String::from),
    );
    Ok(cal)
}

/// The values of axis `k` of [`AXES`] (accelerometer x, y, z in m/s², then gyro x, y, z in
/// rad/s) over `samples`; `None` when the log does not record it.
fn axis_values(samples: &[ImuSample], k: usize) -> Option<Vec<f64>> {
    samples
        .iter()
        .map(|s| {
            if k < 3 {
                s.accel_mps2[k]
            } else {
                s.gyro_radps[k - 3]
            }
        })
        .collect()
}

/// The motion test: the mean of an axis over 1 s against its mean over the next second, at
/// every sample. At rest only the noise moves it: white noise of density N gives a 1 s mean
/// σ = N·√(1 Hz), so the change between two adjacent ones has σ = √2·N; the bias instability
/// adds nothing in 1 s (σ_b·√(2 s/T_c) ≈ 0.0002 °/s and 9 µg at the model's 4.6 °/h, 60 µg,
/// T_c = 100 s). The threshold is 20 such σ at the datasheet's densities (MPU-6000/6050
/// spec. Tables 6.1, 6.2: 0.005 °/s/√Hz, 400 µg/√Hz): 0.14 °/s and 11.3 mg. A part three
/// times noisier than typical stays below 6.7σ, never crossed by chance in a day of
/// windows; a turn at 0.14 °/s for a second, or a tilt of 0.65°, crosses it.
const MOTION_SIGMAS: f64 = 20.0;
/// Datasheet gyro rate noise density, rad/s/√Hz (0.005 °/s/√Hz).
const DATASHEET_GYRO_NOISE: f64 = 0.005 * std::f64::consts::PI / 180.0;
/// Datasheet accelerometer noise density, m/s²/√Hz (400 µg/√Hz).
const DATASHEET_ACCEL_NOISE: f64 = 400e-6 * STANDARD_GRAVITY_MPS2;

/// Where a log shows the IMU moving (see [`MOTION_SIGMAS`]).
#[derive(Clone, Debug, PartialEq)]
struct Moving {
    /// The axis with the largest change against its threshold.
    axis: &'static str,
    /// Its largest change between adjacent 1 s means, SI units.
    change: f64,
    /// The threshold it crossed, SI units.
    threshold: f64,
    /// The log's time of that change (the boundary of the two seconds), s.
    at_s: f64,
    /// The log's time of the first moving sample on any axis (as the windows place it), s.
    from_s: f64,
    /// The log's time of the last moving sample on any axis, s.
    to_s: f64,
}

impl Moving {
    fn why(&self) -> String {
        let (k, unit, density) = if self.axis.starts_with('a') {
            (1e3 / STANDARD_GRAVITY_MPS2, "mg", "400 µg/√Hz")
        } else {
            (180.0 / std::f64::consts::PI, "°/s", "0.005 °/s/√Hz")
        };
        format!(
            "the IMU moves between t = {:.2} s and {:.2} s: the mean of {} over 1 s changes by \
             {:.3} {unit} from one second to the next at t = {:.2} s, more than the {:.3} {unit} \
             a part at rest stays within ({MOTION_SIGMAS:.0}× the σ of that change for the \
             datasheet's {density}); the calibration needs the IMU at rest: give the still part \
             with --from and --to (s)",
            self.from_s,
            self.to_s,
            self.axis,
            self.change * k,
            self.at_s,
            self.threshold * k,
        )
    }
}

/// The motion in `samples` (at `fs` Hz), if any: every complete axis's mean over 1 s against
/// its mean over the next second, one sample apart; `None` for a log at rest or shorter than
/// 2 s.
fn motion(samples: &[ImuSample], fs: f64) -> Option<Moving> {
    let w = (fs.round() as usize).max(1);
    let n = samples.len();
    if n < 2 * w {
        return None;
    }
    let time = |i: usize| samples[i].t_us as f64 * 1e-6;
    let mut found: Option<Moving> = None;
    let (mut from, mut to) = (usize::MAX, 0);
    for (k, axis) in AXES.iter().enumerate() {
        let Some(values) = axis_values(samples, k) else {
            continue;
        };
        let threshold = MOTION_SIGMAS
            * std::f64::consts::SQRT_2
            * if k < 3 {
                DATASHEET_ACCEL_NOISE
            } else {
                DATASHEET_GYRO_NOISE
            };
        // Prefix sums about the first value (small sums, no lost digits).
        let mut sum = Vec::with_capacity(n + 1);
        sum.push(0.0);
        let mut acc = 0.0;
        for v in &values {
            acc += v - values[0];
            sum.push(acc);
        }
        let mut largest: Option<(f64, usize)> = None;
        for i in 0..=n - 2 * w {
            let change = (sum[i + 2 * w] - 2.0 * sum[i + w] + sum[i]) / w as f64;
            if change.abs() > threshold {
                // The later second first holds the motion at its end; the earlier one last
                // holds it at its start.
                from = from.min(i + 2 * w - 1);
                to = to.max(i);
                if largest.is_none_or(|(c, _)| change.abs() > c.abs()) {
                    largest = Some((change, i + w));
                }
            }
        }
        if let Some((change, at)) = largest
            && found
                .as_ref()
                .is_none_or(|f| change.abs() / threshold > f.change.abs() / f.threshold)
        {
            found = Some(Moving {
                axis,
                change,
                threshold,
                at_s: time(at),
                from_s: 0.0,
                to_s: 0.0,
            });
        }
    }
    found.map(|f| Moving {
        from_s: time(from.min(to)),
        to_s: time(from.max(to)),
        ..f
    })
}

/// σ of the log's mean: from the fit, √(N²/T + the Gauss–Markov mean's variance
/// 2σ_b²T_c/T·(1 − T_c/T·(1 − e^(−T/T_c)))); without a fitted Gauss–Markov term, the larger
/// of N/√T and the Allan deviation at the longest τ (a drift the fit did not name).
fn mean_sigma(fit: &AllanFit, points: &[AllanPoint], duration: f64) -> f64 {
    let white = fit
        .noise_density
        .map_or(0.0, |n| n.value * n.value / duration);
    match fit.markov {
        Some(m) => {
            let (s, t) = (m.sigma.value, m.correlation_s.value);
            let gm =
                2.0 * s * s * t / duration * (1.0 - t / duration * (1.0 - (-duration / t).exp()));
            (white + gm).sqrt()
        }
        None => white
            .sqrt()
            .max(points.last().map_or(f64::INFINITY, |p| p.adev)),
    }
}

/// Display units: (factor from SI, unit) of densities, instabilities and offsets.
struct Units {
    density: (f64, &'static str),
    instability: (f64, &'static str),
    offset: (f64, &'static str),
}

fn units(is_accel: bool) -> Units {
    let deg = 180.0 / std::f64::consts::PI;
    let g = STANDARD_GRAVITY_MPS2;
    if is_accel {
        Units {
            density: (1e6 / g, "µg/√Hz"),
            instability: (1e6 / g, "µg"),
            offset: (1e3 / g, "mg"),
        }
    } else {
        Units {
            density: (deg, "°/s/√Hz"),
            instability: (deg * 3600.0, "°/h"),
            offset: (deg, "°/s"),
        }
    }
}

fn figures(cal: &mut Calibration) {
    for c in &cal.allan {
        let u = units(c.axis.starts_with('a'));
        let src = |what: &str| format!("{} {}: {what}", c.capture, c.axis);
        let mut push = |name: &str, e: Estimate, unit: &'static str, how: &str| {
            cal.figures.push(Figure {
                name: format!("{} {name}", c.axis),
                estimate: e,
                unit,
                source: src(how),
            });
        };
        if let Some(n) = c.fit.noise_density {
            push(
                "noise density",
                n.scaled(u.density.0),
                u.density.1,
                "Allan white-noise line at τ = 1 s",
            );
        }
        if let Some(m) = c.fit.markov {
            push(
                "bias instability (model)",
                m.sigma.scaled(u.instability.0 / GM_SIGMA_PER_INSTABILITY),
                u.instability.1,
                "Gauss–Markov fit σ_b / 1.07",
            );
            push(
                "Gauss–Markov σ_b",
                m.sigma.scaled(u.instability.0),
                u.instability.1,
                "Allan fit",
            );
            push(
                "bias correlation time",
                m.correlation_s,
                "s",
                "Allan fit, χ² profile",
            );
        }
        if let Some(f) = c.fit.floor {
            push(
                "bias instability (IEEE 952)",
                f.instability.scaled(u.instability.0),
                u.instability.1,
                &format!("σ_min/0.664 at τ = {:.0} s", f.tau_s),
            );
        }
        push(
            "turn-on bias",
            c.bias.scaled(u.offset.0),
            u.offset.1,
            if c.gravity_mps2 == 0.0 {
                "mean"
            } else {
                "mean − gravity"
            },
        );
    }
}

/// The model fields from accel x, y and gyro z of every log.
fn params(cal: &mut Calibration) {
    let pick = |axes: &[&str]| -> Vec<&AxisCurve> {
        cal.allan
            .iter()
            .filter(|c| axes.contains(&c.axis))
            .collect()
    };
    let sources = |curves: &[&AxisCurve]| -> String {
        curves
            .iter()
            .map(|c| format!("{} {}", c.capture, c.axis))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let mut out = Vec::new();
    let mut correlation = Vec::new();
    for (axes, is_accel, noise, instability, offset) in [
        (
            &["ax", "ay"][..],
            true,
            "accel_noise_ug_rthz",
            "accel_bias_instability_ug",
            "accel_offset_mg",
        ),
        (
            &["gz"][..],
            false,
            "gyro_noise_dps_rthz",
            "gyro_bias_instability_dph",
            "gyro_offset_dps",
        ),
    ] {
        let curves = pick(axes);
        if curves.is_empty() {
            continue;
        }
        let u = units(is_accel);
        let with_noise: Vec<&AxisCurve> = curves
            .iter()
            .copied()
            .filter(|c| c.fit.noise_density.is_some())
            .collect();
        let densities: Vec<Estimate> = with_noise
            .iter()
            .filter_map(|c| c.fit.noise_density)
            .collect();
        if let Some(n) = Estimate::combine(&densities) {
            out.push(Param {
                field: noise,
                estimate: n.scaled(u.density.0),
                unit: u.density.1,
                source: format!(
                    "{}: Allan white-noise line at τ = 1 s",
                    sources(&with_noise)
                ),
            });
        }
        let with_gm: Vec<&AxisCurve> = curves
            .iter()
            .copied()
            .filter(|c| c.fit.markov.is_some())
            .collect();
        let sigmas: Vec<Estimate> = with_gm
            .iter()
            .filter_map(|c| c.fit.markov.map(|m| m.sigma))
            .collect();
        if let Some(s) = Estimate::combine(&sigmas) {
            out.push(Param {
                field: instability,
                estimate: s.scaled(u.instability.0 / GM_SIGMA_PER_INSTABILITY),
                unit: u.instability.1,
                source: format!(
                    "{}: Gauss–Markov σ_b of the Allan fit / 1.07, the model's factor",
                    sources(&with_gm)
                ),
            });
            correlation.extend(with_gm.iter().copied());
        }
        // Offsets: n draws of the uniform ±bound.
        let n = curves.len() as f64;
        let max = curves
            .iter()
            .map(|c| c.bias.value.abs())
            .fold(0.0, f64::max);
        let bound = (n + 1.0) / n * max;
        out.push(Param {
            field: offset,
            estimate: Estimate::new(bound, bound / (n * (n + 2.0)).sqrt()).scaled(u.offset.0),
            unit: u.offset.1,
            source: format!(
                "{}: bound of the uniform turn-on offset from {} measured (n + 1)/n·max|b|",
                sources(&curves),
                curves.len()
            ),
        });
    }
    let times: Vec<Estimate> = correlation
        .iter()
        .filter_map(|c| c.fit.markov.map(|m| m.correlation_s))
        .collect();
    if let Some(t) = Estimate::combine(&times) {
        out.push(Param {
            field: "bias_correlation_s",
            estimate: t,
            unit: "s",
            source: format!(
                "{}: Gauss–Markov T_c of the Allan fit",
                sources(&correlation)
            ),
        });
    }
    cal.params = out;
}

/// The Allan plot of each capture in `dir` (`allan-<capture>.png`): one panel per axis with
/// the measured deviation (95 % bars), the fit and its white-noise and Gauss–Markov parts,
/// and the IEEE floor. Returns the files written.
pub fn plot(cal: &Calibration, dir: &std::path::Path) -> Result<Vec<PathBuf>, CalibrateError> {
    std::fs::create_dir_all(dir)
        .map_err(|e| CalibrateError::Input(format!("--plot {}: {e}", dir.display())))?;
    let mut written = Vec::new();
    for capture in &cal.captures {
        let curves: Vec<&AxisCurve> = cal.allan.iter().filter(|c| &c.capture == capture).collect();
        let panels: Vec<Panel> = curves.iter().map(|c| panel(c)).collect();
        let stem = capture
            .rsplit_once('.')
            .map_or(capture.as_str(), |(s, _)| s);
        let path = dir.join(format!("allan-{stem}.png"));
        let cols = panels.len().clamp(1, 3);
        let rows = panels.len().div_ceil(cols) as u32;
        plot::panels_png(
            &path,
            &format!("Allan deviation, {capture} (IEEE Std 952)"),
            cols,
            &panels,
            (560 * cols as u32, 80 + 440 * rows),
        )?;
        written.push(path);
    }
    Ok(written)
}

/// `v` with three significant digits.
fn sig3(v: f64) -> String {
    let d = if v == 0.0 || !v.is_finite() {
        0
    } else {
        (2.0 - v.abs().log10().floor()).clamp(0.0, 9.0) as usize
    };
    format!("{v:.d$}")
}

fn panel(c: &AxisCurve) -> Panel {
    let u = units(c.axis.starts_with('a'));
    let k = u.instability.0;
    let measured = Series {
        label: "measured (95 % bars)".into(),
        points: c.points.iter().map(|p| (p.tau_s, p.adev * k)).collect(),
        color: 0,
        mark: Mark::Points,
        y_err: c
            .points
            .iter()
            .map(|p| 1.96 * p.rel_err() * p.adev * k)
            .collect(),
    };
    let (lo, hi) = (
        c.points.first().map_or(1e-3, |p| p.tau_s),
        c.points.last().map_or(1.0, |p| p.tau_s),
    );
    let taus: Vec<f64> = (0..=80)
        .map(|i| lo * (hi / lo).powf(f64::from(i) / 80.0))
        .collect();
    let line = |label: String, color: usize, f: &dyn Fn(f64) -> f64| Series {
        label,
        points: taus.iter().map(|&t| (t, f(t).sqrt() * k)).collect(),
        color,
        mark: Mark::Line,
        y_err: Vec::new(),
    };
    let mut series = vec![measured];
    let n = c.fit.noise_density.map_or(0.0, |n| n.value);
    let markov = c.fit.markov;
    let white = move |t: f64| allan::white_avar(t, c.lowpass_s, n);
    let gm = move |t: f64| {
        markov.map_or(0.0, |m| {
            allan::markov_avar(t, m.correlation_s.value, m.sigma.value)
        })
    };
    if c.fit.noise_density.is_some() {
        series.push(line(
            format!("white, N = {} {}", sig3(n * u.density.0), u.density.1),
            1,
            &white,
        ));
    }
    if let Some(m) = markov {
        series.push(line(
            format!(
                "Gauss–Markov, σ_b = {} {u} (B = {} {u}), T_c = {:.0} s",
                sig3(m.sigma.value * k),
                sig3(m.sigma.value * k / GM_SIGMA_PER_INSTABILITY),
                m.correlation_s.value,
                u = u.instability.1,
            ),
            2,
            &gm,
        ));
        series.push(line("fit, sum".into(), 3, &|t| white(t) + gm(t)));
    }
    let hlines = c
        .fit
        .floor
        .map(|f| Guide {
            label: format!(
                "IEEE floor 0.664·B, B = {} {}",
                sig3(f.instability.value * k),
                u.instability.1
            ),
            at: f.instability.value * allan::FLICKER_FLOOR * k,
            color: plot::color(6),
            dashed: true,
        })
        .into_iter()
        .collect();
    Panel {
        title: c.axis.to_owned(),
        x_label: "τ, s".into(),
        y_label: format!("σ(τ), {}", u.instability.1),
        x_log: true,
        y_log: true,
        series,
        hlines,
        ..Panel::default()
    }
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeMap;

    use super::*;
    use feel_sensors::GroundTruth;
    use feel_sensors::imu::{Mpu6050, Mpu6050Params};
    use nalgebra::Vector2;

    /// A static log of `hours` at `fs` Hz from the model with `p`, with the known turn-on
    /// biases `accel` (m/s²) and `gyro` (rad/s) added as a bias step at the start.
    fn simulated(
        p: Mpu6050Params,
        hours: f64,
        accel: Vector2<f64>,
        gyro: f64,
        seed: u64,
    ) -> ImuLog {
        let mut imu = Mpu6050::new(p, seed).unwrap();
        imu.add_bias_step(accel, gyro);
        let dt_us = (1e6 / p.sample_rate_hz) as u64;
        let n = (hours * 3600.0 * p.sample_rate_hz) as u64;
        let samples = (0..n)
            .map(|k| {
                let s = imu.sample(&GroundTruth::at_rest(k * dt_us));
                ImuSample {
                    t_us: s.t_us,
                    accel_mps2: [Some(s.accel_body_mps2.x), Some(s.accel_body_mps2.y), None],
                    gyro_radps: [None, None, Some(s.gyro_z_radps)],
                    temp_c: None,
                }
            })
            .collect();
        ImuLog {
            file: "sim.csv".into(),
            samples,
        }
    }

    /// A log of `minutes` at 100 Hz from the model at its defaults (DLPF_CFG 5) at rest, but
    /// turning at `rate` rad/s for `turn_s` (start, end) s, and with `tilt` m/s² added to
    /// accel x from `tilt_s` on (the IMU tipped over).
    fn with_motion(minutes: f64, rate: f64, turn_s: (f64, f64), tilt: f64, tilt_s: f64) -> ImuLog {
        let p = at_100_hz();
        let mut imu = Mpu6050::new(p, 5).unwrap();
        let n = (minutes * 60.0 * p.sample_rate_hz) as u64;
        let samples = (0..n)
            .map(|k| {
                let t = k as f64 / p.sample_rate_hz;
                let truth = GroundTruth {
                    yaw_rate_radps: if (turn_s.0..turn_s.1).contains(&t) {
                        rate
                    } else {
                        0.0
                    },
                    ..GroundTruth::at_rest(k * 10_000)
                };
                let s = imu.sample(&truth);
                let tipped = if t >= tilt_s { tilt } else { 0.0 };
                ImuSample {
                    t_us: s.t_us,
                    accel_mps2: [
                        Some(s.accel_body_mps2.x + tipped),
                        Some(s.accel_body_mps2.y),
                        None,
                    ],
                    gyro_radps: [None, None, Some(s.gyro_z_radps)],
                    temp_c: None,
                }
            })
            .collect();
        ImuLog {
            file: "moved.csv".into(),
            samples,
        }
    }

    #[test]
    fn a_log_in_which_the_imu_moves_is_refused_with_where_and_how_much() {
        let opts = ImuOptions {
            dlpf_cfg: 5,
            tau_min_s: None,
        };
        let refused = |log: ImuLog| match calibrate(&[log], opts) {
            Err(e @ CalibrateError::Unusable { .. }) => e.to_string(),
            other => panic!("not refused: {other:?}"),
        };
        // At rest, 10 min: accepted.
        let still = with_motion(10.0, 0.0, (0.0, 0.0), 0.0, f64::INFINITY);
        assert!(calibrate(&[still], opts).is_ok());
        // The number after `prefix` in `err`.
        let after = |err: &str, prefix: &str| -> f64 {
            let at = err
                .find(prefix)
                .unwrap_or_else(|| panic!("no {prefix:?}: {err}"));
            let rest = &err[at + prefix.len()..];
            rest[..rest.find(' ').unwrap()].parse().unwrap()
        };
        // A quarter turn at 30 °/s from 200 s to 203 s: the gyro names it, and where (within
        // the DLPF's delay and rise).
        let err = refused(with_motion(
            10.0,
            30f64.to_radians(),
            (200.0, 203.0),
            0.0,
            f64::INFINITY,
        ));
        assert!(
            err.starts_with("moved.csv: the IMU moves between t = "),
            "{err}"
        );
        assert!((after(&err, "between t = ") - 200.0).abs() < 0.05, "{err}");
        assert!((after(&err, " s and ") - 203.0).abs() < 0.05, "{err}");
        assert!(err.contains("the mean of gz over 1 s changes by"), "{err}");
        assert!(
            (after(&err, "changes by ").abs() - 30.0).abs() < 1.5,
            "{err}"
        );
        assert!(err.contains("more than the 0.141 °/s"), "{err}");
        // Tipped by 1.5° at 300 s (26 mg on x), no turn: the accelerometer names it.
        let tilt = 1.5f64.to_radians().sin() * STANDARD_GRAVITY_MPS2;
        let err = refused(with_motion(10.0, 0.0, (0.0, 0.0), tilt, 300.0));
        // (A step crosses while it is within 0.57 s of the two seconds' boundary.)
        assert!(
            (299.0..=300.0).contains(&after(&err, "between t = ")),
            "{err}"
        );
        assert!((300.0..=301.0).contains(&after(&err, " s and ")), "{err}");
        assert!(err.contains("the mean of ax over 1 s changes by"), "{err}");
        assert!((after(&err, "changes by ") - 26.2).abs() < 1.0, "{err}");
        assert!(err.contains("more than the 11.314 mg"), "{err}");
    }

    /// The calibration of a 2 h log of [`simulated`], with the DLPF_CFG of `p`.
    fn calibrated(p: Mpu6050Params, accel: Vector2<f64>, gyro: f64, seed: u64) -> Calibration {
        let opts = ImuOptions {
            dlpf_cfg: p.dlpf_cfg,
            tau_min_s: None,
        };
        calibrate(&[simulated(p, 2.0, accel, gyro, seed)], opts).unwrap()
    }

    /// The model's defaults at 100 Hz with DLPF_CFG 5 (10 Hz): a 2 h log in a second.
    fn at_100_hz() -> Mpu6050Params {
        Mpu6050Params {
            sample_rate_hz: 100.0,
            dlpf_cfg: 5,
            ..Mpu6050Params::default()
        }
    }

    fn param<'a>(cal: &'a Calibration, field: &str) -> &'a Param {
        cal.params
            .iter()
            .find(|p| p.field == field)
            .unwrap_or_else(|| panic!("{field} not determined: {}", cal.text()))
    }

    #[test]
    fn stated_uncertainties_match_the_scatter_over_seeds() {
        // Twelve 2 h logs: the errors of N and B in units of their stated σ should scatter
        // with an RMS near 1 (N's σ is the conservative single-point one, so below), and
        // centre near 0 (no bias of the fit).
        let p = at_100_hz();
        let mut z: BTreeMap<&str, Vec<f64>> = BTreeMap::new();
        for seed in 1..13 {
            let cal = calibrated(p, Vector2::zeros(), 0.0, seed);
            for (name, truth) in [
                ("ax noise density", p.accel_noise_ug_rthz),
                ("gz noise density", p.gyro_noise_dps_rthz),
                ("ax bias instability (model)", p.accel_bias_instability_ug),
                ("ay bias instability (model)", p.accel_bias_instability_ug),
                ("gz bias instability (model)", p.gyro_bias_instability_dph),
            ] {
                let f = cal.figures.iter().find(|f| f.name == name).unwrap();
                z.entry(name)
                    .or_default()
                    .push((f.estimate.value - truth) / f.estimate.sigma);
            }
        }
        for (name, z) in &z {
            let n = z.len() as f64;
            let mean = z.iter().sum::<f64>() / n;
            let rms = (z.iter().map(|v| v * v).sum::<f64>() / n).sqrt();
            assert!(
                mean.abs() < 1.0 && rms < 1.5,
                "{name}: z mean {mean:.2}, RMS {rms:.2}: {z:?}"
            );
        }
    }

    #[test]
    fn allan_fit_recovers_the_models_parameters_within_their_uncertainty() {
        // 2 h at 100 Hz with DLPF_CFG 5 (10 Hz): long enough to pass the Gauss–Markov peak
        // (1.89·T_c = 189 s) with ≥ 38 clusters. The model's defaults otherwise; turn-on
        // offsets and g-sensitivity off, known biases added instead.
        let p = Mpu6050Params {
            accel_offset_mg: 0.0,
            gyro_offset_dps: 0.0,
            gyro_g_sensitivity_dps_per_g: 0.0,
            ..at_100_hz()
        };
        let (accel, gyro) = (Vector2::new(0.2, -0.3), 0.01);
        let cal = calibrated(p, accel, gyro, 2024);
        let within = |field: &str, truth: f64, k: f64, max_rel: f64| {
            let e = param(&cal, field).estimate;
            assert!(
                (e.value - truth).abs() <= k * e.sigma,
                "{field}: {} vs {truth} (k = {k})\n{}",
                e.text(),
                cal.text()
            );
            // And the uncertainty says something.
            assert!(e.sigma < max_rel * truth, "{field}: {}", e.text());
        };
        // One realization: within 2σ (a 1σ bound fails one log in three by chance; the
        // seed ensemble above checks that the σ themselves are right).
        within("accel_noise_ug_rthz", p.accel_noise_ug_rthz, 2.0, 0.02);
        within("gyro_noise_dps_rthz", p.gyro_noise_dps_rthz, 2.0, 0.02);
        within(
            "gyro_bias_instability_dph",
            p.gyro_bias_instability_dph,
            2.0,
            0.2,
        );
        within(
            "accel_bias_instability_ug",
            p.accel_bias_instability_ug,
            2.0,
            0.2,
        );
        // T_c's σ (χ² profile) understates its scatter over seeds (docs/replay.md): 2σ.
        within("bias_correlation_s", p.bias_correlation_s, 2.0, 0.3);
        // Turn-on biases: each axis's mean, within its σ (2σ for three figures at once).
        let g = STANDARD_GRAVITY_MPS2;
        for (axis, truth) in [("ax", accel.x), ("ay", accel.y), ("gz", gyro)] {
            let c = cal.allan.iter().find(|c| c.axis == axis).unwrap();
            assert!(
                (c.bias.value - truth).abs() <= 2.0 * c.bias.sigma,
                "{axis}: {} vs {truth}",
                c.bias.text()
            );
            assert!(c.bias.sigma < 1e-4 * if axis == "gz" { 1.0 } else { g });
        }
    }
}
