//! UWB calibration from static logs at surveyed places: per anchor and place, the range
//! residuals r = d_reported − |anchor − tag| → bias (mean) and σ; pooled over all → the
//! [`Dwm1001Params`] `sigma_los_m`.
//!
//! The model draws a range as d + bias + N(0, σ_los²), rounded to its `quantum_m`; PANS then
//! prints it to the cm in `lec` lines. So σ_los² = s² − Δ²/12 − quantum²/12 (Sheppard's
//! correction for both roundings), s the pooled residual σ and Δ the log's printing step
//! (found from the values: 10 mm when every distance is a whole cm). Per-anchor biases are
//! reported, not mapped: the model makes them from the received level (APS011) and the
//! clock offset, not from a per-anchor field.
//!
//! Uncertainties use the effective sample count n·(1 − ρ)/(1 + ρ), ρ the lag-1
//! autocorrelation of the residuals when positive (ranges at one place repeat their error).
//! Outliers (NLOS moments, misreads) beyond 5 robust σ (1.4826·MAD) of the median are left
//! out and counted.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use feel_capture::uwb::{LecLog, TlvLog};
use feel_sensors::uwb::Dwm1001Params;

use super::{CalibrateError, Calibration, Estimate, Figure, Param, mean_sd, name_of, quantile};

/// One range of a log: anchor, the anchor's position as the line gives it, distance.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Range {
    /// The anchor's short address.
    pub anchor: u16,
    /// Its configured position, mm.
    pub anchor_mm: [i32; 3],
    /// Reported distance, mm.
    pub distance_mm: i64,
}

/// A static log: every range it holds, and what its reader skipped.
#[derive(Clone, Debug, PartialEq)]
pub struct UwbLog {
    /// The file.
    pub file: PathBuf,
    /// Every range, in log order.
    pub ranges: Vec<Range>,
    /// Lines or records the reader could not read.
    pub bad: usize,
}

impl UwbLog {
    /// The ranges of a `lec` log.
    pub fn from_lec(file: &Path, log: &LecLog) -> Self {
        Self {
            file: file.to_path_buf(),
            ranges: log
                .lines
                .iter()
                .flat_map(|l| &l.anchors)
                .map(|a| Range {
                    anchor: a.id,
                    anchor_mm: a.position_mm,
                    distance_mm: i64::from(a.distance_mm),
                })
                .collect(),
            bad: log.bad.len(),
        }
    }

    /// The ranges of a `dwm_loc_get` TLV log.
    pub fn from_tlv(file: &Path, log: &TlvLog) -> Self {
        Self {
            file: file.to_path_buf(),
            ranges: log
                .records
                .iter()
                .flat_map(|r| &r.response.distances)
                .map(|d| Range {
                    anchor: d.address,
                    anchor_mm: [d.anchor.x_mm, d.anchor.y_mm, d.anchor.z_mm],
                    distance_mm: i64::from(d.distance_mm),
                })
                .collect(),
            bad: log.bad.len(),
        }
    }
}

/// Where the tag stood for each log, and where the anchors really are.
#[derive(Clone, Debug, Default, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Survey {
    /// Surveyed anchor positions, m, by short address in hex (`"1A2B"`); an anchor not
    /// listed is taken where its lines say.
    #[serde(default)]
    pub anchors: BTreeMap<String, (f64, f64, f64)>,
    /// The tag's surveyed position, m, by capture file name.
    #[serde(default)]
    pub tags: BTreeMap<String, (f64, f64, f64)>,
}

impl Survey {
    /// Reads a survey RON file; errors name file, line and column.
    pub fn load(path: &Path) -> Result<Self, CalibrateError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| CalibrateError::Input(format!("{}: {e}", path.display())))?;
        ron::from_str(&text).map_err(|e| {
            CalibrateError::Input(format!(
                "{}:{}:{}: {} (a survey is `(anchors: {{\"1A2B\": (x, y, z)}}, tags: {{\"capture.lec\": (x, y, z)}})`, m)",
                path.display(),
                e.span.start.line,
                e.span.start.col,
                crate::error::ron_reason(&e.code)
            ))
        })
    }

    /// The surveyed anchors by address; a key that is not 1–4 hex digits is an error.
    fn anchor_positions(&self) -> Result<BTreeMap<u16, [f64; 3]>, CalibrateError> {
        self.anchors
            .iter()
            .map(|(k, &(x, y, z))| {
                u16::from_str_radix(k.trim_start_matches("0x"), 16)
                    .map(|id| (id, [x, y, z]))
                    .map_err(|_| {
                        CalibrateError::Input(format!(
                            "survey anchors: `{k}` is not a 16-bit short address in hex (e.g. \"1A2B\")"
                        ))
                    })
            })
            .collect()
    }
}

/// The residual statistics of one anchor at one place.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct AnchorStats {
    /// The capture's file name.
    pub capture: String,
    /// The anchor's address, 4 hex digits.
    pub anchor: String,
    /// True distance, m.
    pub distance_m: f64,
    /// Ranges used, and left out as outliers.
    pub ranges: usize,
    /// Outliers left out.
    pub outliers: usize,
    /// Lag-1 autocorrelation of the residuals.
    pub rho1: f64,
    /// Mean residual (bias), m.
    pub bias: Estimate,
    /// Residual σ, m.
    pub sigma: Estimate,
}

/// Effective independent samples of `n` with lag-1 autocorrelation `rho` (AR(1) reading).
fn effective(n: usize, rho: f64) -> f64 {
    let rho = rho.clamp(0.0, 0.99);
    (n as f64 * (1.0 - rho) / (1.0 + rho)).max(1.0)
}

/// Residual statistics of `r` (m, in log order).
fn stats(r: &[f64]) -> Option<(usize, usize, f64, f64, f64)> {
    let mut sorted = r.to_vec();
    sorted.sort_by(f64::total_cmp);
    let med = quantile(&sorted, 0.5);
    let mut dev: Vec<f64> = r.iter().map(|x| (x - med).abs()).collect();
    dev.sort_by(f64::total_cmp);
    let robust = 1.4826 * quantile(&dev, 0.5);
    let kept: Vec<f64> = if robust > 0.0 {
        r.iter()
            .copied()
            .filter(|x| (x - med).abs() <= 5.0 * robust)
            .collect()
    } else {
        r.to_vec()
    };
    if kept.len() < 3 {
        return None;
    }
    let (mean, sd) = mean_sd(&kept);
    let num: f64 = kept.windows(2).map(|w| (w[0] - mean) * (w[1] - mean)).sum();
    let den: f64 = kept.iter().map(|x| (x - mean).powi(2)).sum();
    let rho = if den > 0.0 { num / den } else { 0.0 };
    Some((kept.len(), r.len() - kept.len(), mean, sd, rho))
}

/// Fits σ_los and the per-anchor biases; `tags[i]` is where the tag stood for `logs[i]`
/// (m; one entry serves all logs), unless `survey.tags` names the log's file.
pub fn calibrate(
    logs: &[UwbLog],
    tags: &[[f64; 3]],
    survey: &Survey,
) -> Result<Calibration, CalibrateError> {
    let anchors = survey.anchor_positions()?;
    let mut cal = Calibration::new(
        "uwb",
        "Dwm1001Params",
        logs.iter().map(|l| l.file.as_path()),
    );
    let mut per = Vec::new();
    let mut step_mm = 10;
    for (i, log) in logs.iter().enumerate() {
        let name = name_of(&log.file);
        let tag = match (survey.tags.get(&name), tags.get(i), tags) {
            (Some(&(x, y, z)), _, _) => [x, y, z],
            (None, Some(t), _) | (None, None, [t]) => *t,
            _ => {
                return Err(CalibrateError::Input(format!(
                    "{name}: no tag position: give one --tag X,Y,Z per capture (or one for all), or `tags: {{\"{name}\": (x, y, z)}}` in --survey"
                )));
            }
        };
        if log.bad > 0 {
            cal.notes.push(format!(
                "{name}: {} unreadable line(s) or record(s) skipped",
                log.bad
            ));
        }
        if log.ranges.is_empty() {
            return Err(CalibrateError::Unusable {
                file: log.file.clone(),
                why: "holds no ranges".into(),
            });
        }
        let mut by_anchor: BTreeMap<u16, (Vec<f64>, [i32; 3])> = BTreeMap::new();
        for r in &log.ranges {
            if r.distance_mm % 10 != 0 {
                step_mm = 1;
            }
            let e = by_anchor
                .entry(r.anchor)
                .or_insert_with(|| (Vec::new(), r.anchor_mm));
            e.0.push(r.distance_mm as f64 * 1e-3);
        }
        for (id, (d, at_mm)) in by_anchor {
            let at = anchors
                .get(&id)
                .copied()
                .unwrap_or(at_mm.map(|v| f64::from(v) * 1e-3));
            let truth =
                ((at[0] - tag[0]).powi(2) + (at[1] - tag[1]).powi(2) + (at[2] - tag[2]).powi(2))
                    .sqrt();
            let r: Vec<f64> = d.iter().map(|d| d - truth).collect();
            let Some((n, outliers, mean, sd, rho)) = stats(&r) else {
                cal.undetermined.push(format!(
                    "{name} anchor {id:04X}: fewer than 3 ranges after outliers"
                ));
                continue;
            };
            let ne = effective(n, rho);
            per.push(AnchorStats {
                capture: name.clone(),
                anchor: format!("{id:04X}"),
                distance_m: truth,
                ranges: n,
                outliers,
                rho1: rho,
                bias: Estimate::new(mean, sd / ne.sqrt()),
                sigma: Estimate::new(sd, sd / (2.0 * (ne - 1.0).max(1.0)).sqrt()),
            });
        }
    }
    for s in &per {
        let src = format!("{} anchor {}", s.capture, s.anchor);
        cal.figures.push(Figure {
            name: format!("{} bias at {:.2} m", s.anchor, s.distance_m),
            estimate: s.bias,
            unit: "m",
            source: format!("{src}: mean residual of {} ranges", s.ranges),
        });
        cal.figures.push(Figure {
            name: format!("{} σ at {:.2} m", s.anchor, s.distance_m),
            estimate: s.sigma,
            unit: "m",
            source: format!("{src}: residual σ, lag-1 ρ = {:.2}", s.rho1),
        });
        if s.outliers > 0 {
            cal.notes.push(format!(
                "{src}: {} outlier(s) beyond 5 robust σ left out",
                s.outliers
            ));
        }
    }
    // Per anchor over places.
    let ids: std::collections::BTreeSet<&str> = per.iter().map(|s| s.anchor.as_str()).collect();
    if logs.len() > 1 {
        for id in ids {
            let biases: Vec<Estimate> = per
                .iter()
                .filter(|s| s.anchor == id)
                .map(|s| s.bias)
                .collect();
            if let Some(b) = Estimate::combine(&biases) {
                cal.figures.push(Figure {
                    name: format!("{id} bias, all places"),
                    estimate: b,
                    unit: "m",
                    source: format!("weighted mean over {} places", biases.len()),
                });
            }
        }
    }
    // Pooled σ.
    let dof: f64 = per.iter().map(|s| (s.ranges - 1) as f64).sum();
    let eff: f64 = per
        .iter()
        .map(|s| effective(s.ranges, s.rho1) - 1.0)
        .sum::<f64>()
        .max(1.0);
    if dof > 0.0 {
        let s2 = per
            .iter()
            .map(|s| (s.ranges - 1) as f64 * s.sigma.value.powi(2))
            .sum::<f64>()
            / dof;
        let s = s2.sqrt();
        let quantum = Dwm1001Params::default().quantum_m;
        let step = step_mm as f64 * 1e-3;
        let los2 = s2 - step * step / 12.0 - quantum * quantum / 12.0;
        let u_s = s / (2.0 * eff).sqrt();
        cal.figures.push(Figure {
            name: "pooled residual σ".into(),
            estimate: Estimate::new(s, u_s),
            unit: "m",
            source: format!(
                "{} anchor-places, {} ranges",
                per.len(),
                dof as usize + per.len()
            ),
        });
        let sources = cal.captures.join(", ");
        if los2 > 0.0 {
            let los = los2.sqrt();
            cal.params.push(Param {
                field: "sigma_los_m",
                estimate: Estimate::new(los, s * u_s / los),
                unit: "m",
                source: format!(
                    "{sources}: pooled residual σ {s:.4} m less the {step_mm} mm printing step and the model's {:.2} mm quantum (Sheppard)",
                    quantum * 1e3
                ),
            });
        } else {
            cal.undetermined.push(format!(
                "sigma_los_m: the residual σ {s:.4} m is within the roundings ({step_mm} mm print, {:.2} mm quantum)",
                quantum * 1e3
            ));
        }
    }
    cal.undetermined.extend(
        [
            "per-anchor biases: reported, not mapped (the model's biases come from the received level, APS011, and the clock offset)",
            "NLOS parameters, dropouts, first-path gap: static LOS logs do not show them",
        ]
        .map(String::from),
    );
    Ok(cal)
}

#[cfg(test)]
mod tests {
    use super::*;
    use feel_capture::uwb::{LecAnchor, LecLine, read_lec_log, write_lec_line};
    use feel_sensors::rng::Keyed;
    use rand_distr::{Distribution, StandardNormal};

    /// Four anchors at the corners of a 6 × 4 m room, 2.5 m up.
    const ANCHORS: [(u16, [f64; 3]); 4] = [
        (0x1A01, [0.0, 0.0, 2.5]),
        (0x1A02, [6.0, 0.0, 2.5]),
        (0x1A03, [6.0, 4.0, 2.5]),
        (0x1A04, [0.0, 4.0, 2.5]),
    ];

    /// A `lec` log of `cycles` at `tag` with range noise σ `sigma` and per-anchor `bias`,
    /// printed to the cm as PANS does.
    fn lec_log(tag: [f64; 3], sigma: f64, bias: [f64; 4], cycles: u64, seed: u64) -> String {
        let keyed = Keyed::new(seed, "uwb-calibrate-test");
        (0..cycles)
            .map(|k| {
                let mut rng = keyed.draws(k, 0);
                let anchors = ANCHORS
                    .iter()
                    .zip(bias)
                    .map(|(&(id, a), b)| {
                        let d = ((a[0] - tag[0]).powi(2)
                            + (a[1] - tag[1]).powi(2)
                            + (a[2] - tag[2]).powi(2))
                        .sqrt();
                        let z: f64 = StandardNormal.sample(&mut rng);
                        let raw = d + b + sigma * z;
                        LecAnchor {
                            id,
                            position_mm: a.map(|v| (v * 1e3).round() as i32),
                            // PANS's cm, rounded once (the writer then prints it exactly).
                            distance_mm: (raw * 1e2).round() as i32 * 10,
                        }
                    })
                    .collect();
                write_lec_line(&LecLine {
                    t_us: k * 100_000,
                    anchors,
                    position: None,
                })
            })
            .collect()
    }

    #[test]
    fn sigma_and_biases_are_recovered_from_synthetic_lec_lines() {
        // σ 1 cm (the cm print matters: s = 1.04 cm before the correction) and 5 cm; biases
        // of either sign; two places. The model adds its quantum q to σ_los, so the σ_los
        // that reproduces these ranges is √(σ² − q²/12).
        let q = Dwm1001Params::default().quantum_m;
        for sigma in [0.01, 0.05] {
            let model_sigma = (sigma * sigma - q * q / 12.0).sqrt();
            let bias = [0.03, -0.02, 0.0, 0.08];
            let tags = [[2.0, 1.5, 0.3], [4.5, 3.0, 0.3]];
            let logs: Vec<UwbLog> = tags
                .iter()
                .enumerate()
                .map(|(i, &t)| {
                    let text = lec_log(t, sigma, bias, 1500, i as u64);
                    let log = read_lec_log(&text);
                    assert!(log.bad.is_empty());
                    UwbLog::from_lec(Path::new(&format!("place{i}.lec")), &log)
                })
                .collect();
            let cal = calibrate(&logs, &tags, &Survey::default()).unwrap();
            let p = &cal.params[0];
            assert_eq!(p.field, "sigma_los_m");
            assert!(
                (p.estimate.value - model_sigma).abs() <= 2.0 * p.estimate.sigma,
                "σ {sigma}: {} vs {model_sigma}\n{}",
                p.estimate.text(),
                cal.text()
            );
            // Biases per anchor and place.
            for f in cal.figures.iter().filter(|f| f.name.contains("bias at")) {
                let k = ANCHORS
                    .iter()
                    .position(|(id, _)| f.name.starts_with(&format!("{id:04X}")))
                    .unwrap();
                assert!(
                    (f.estimate.value - bias[k]).abs() <= 3.0 * f.estimate.sigma,
                    "{}: {} vs {}",
                    f.name,
                    f.estimate.text(),
                    bias[k]
                );
            }
        }
    }

    #[test]
    fn survey_overrides_the_lines_and_bad_input_is_named() {
        let tag = [2.0, 1.5, 0.3];
        // The lines say anchor 1A01 is at the origin; the survey puts it 0.1 m along x, so its
        // true distance and hence its bias change by the difference.
        let text = lec_log(tag, 0.02, [0.0; 4], 400, 3);
        let log = UwbLog::from_lec(Path::new("a.lec"), &read_lec_log(&text));
        let survey: Survey = ron::from_str(
            "(anchors: {\"1A01\": (0.1, 0.0, 2.5)}, tags: {\"a.lec\": (2.0, 1.5, 0.3)})",
        )
        .unwrap();
        let cal = calibrate(std::slice::from_ref(&log), &[], &survey).unwrap();
        let d = |x: f64| ((2.0 - x).powi(2) + 1.5f64.powi(2) + 2.2f64.powi(2)).sqrt();
        let f = cal
            .figures
            .iter()
            .find(|f| f.name.starts_with("1A01 bias"))
            .unwrap();
        assert!((f.estimate.value - (d(0.0) - d(0.1))).abs() <= 3.0 * f.estimate.sigma);
        // No tag anywhere: an error naming the capture.
        let err = calibrate(&[log], &[], &Survey::default())
            .unwrap_err()
            .to_string();
        assert!(err.contains("a.lec") && err.contains("--tag"), "{err}");
        let bad = Survey {
            anchors: [("XYZ".to_owned(), (0.0, 0.0, 0.0))].into(),
            ..Survey::default()
        };
        let err = calibrate(&[], &[], &bad).unwrap_err().to_string();
        assert!(err.contains("`XYZ`"), "{err}");
    }
}
