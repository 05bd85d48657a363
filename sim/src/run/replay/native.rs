//! The parts' own formats as replay streams (docs/replay.md, "Native formats"): DWM1001
//! `lec` and TLV logs through our location engine, radar `.dat` clouds timed by the
//! manifest's clock.

use feel_capture::ParseError;
use feel_capture::inspect::Format;
use feel_capture::radar;
use feel_capture::uwb::{self, PositionMm};
use feel_sensors::radar::{Awr1843Params, RadarCloud, RadarPoint};
use feel_sensors::uwb::{AnchorRange, Dwm1001, Dwm1001Params, UwbMeasurement};
use nalgebra::Point2;

use super::{Recorded, StreamFile, StreamReport};
use crate::error::{LoadError, invalid};
use crate::run::source::RadarInput;

/// The distance quality that marks a range the tag's first-path power gap flagged as NLOS,
/// %: our writer's convention (`feel run --native`; PANS does not document its quality
/// figure). A TLV range of this quality is weighted as flagged; `lec` lines carry none.
pub const NLOS_FLAGGED_QUALITY: u8 = 0;

/// One UWB record of a native log, read: where it is (for errors), its host time, its
/// anchors (address, reported position, distance mm, quality).
struct NativeCycle {
    place: Place,
    t_us: u64,
    anchors: Vec<(u16, PositionMm, u32, Option<u8>)>,
}

/// Where a record is in its file.
#[derive(Clone, Copy)]
enum Place {
    Line(usize),
    Offset(usize),
}

impl Place {
    fn error(self, field: &str, value: String, why: String) -> ParseError {
        match self {
            Self::Line(line) => ParseError::Field {
                line,
                field: field.to_owned(),
                value,
                why,
            },
            Self::Offset(offset) => ParseError::Binary {
                offset,
                why: format!("{field} `{value}` {why}"),
            },
        }
    }
}

/// The cycles of a `lec` log (each line read on its own, for its line number) or a TLV log
/// (offsets by its framing), and how many records were skipped.
fn cycles(file: &StreamFile<'_>) -> Result<(Vec<NativeCycle>, usize), LoadError> {
    let mut out = Vec::new();
    let mut skipped = 0;
    if file.format == Format::Dwm1001Lec {
        for (i, text) in file.text()?.lines().enumerate() {
            let log = uwb::read_lec_log(text);
            skipped += log.bad.len();
            out.extend(log.lines.into_iter().map(|l| {
                NativeCycle {
                    place: Place::Line(i + 1),
                    t_us: l.t_us,
                    anchors: l
                        .anchors
                        .iter()
                        .map(|a| {
                            let [x_mm, y_mm, z_mm] = a.position_mm;
                            let p = PositionMm {
                                x_mm,
                                y_mm,
                                z_mm,
                                quality: 0,
                            };
                            (a.id, p, a.distance_mm.max(0) as u32, None)
                        })
                        .collect(),
                }
            }));
        }
    } else {
        let log = uwb::read_tlv_log(&file.bytes);
        skipped += log.bad.len();
        for (&offset, r) in log.record_offsets.iter().zip(log.records) {
            if r.response.status != 0 {
                skipped += 1;
                continue;
            }
            out.push(NativeCycle {
                place: Place::Offset(offset),
                t_us: r.t_us,
                anchors: r
                    .response
                    .distances
                    .iter()
                    .map(|d| (d.address, d.anchor, d.distance_mm, Some(d.quality)))
                    .collect(),
            });
        }
    }
    Ok((out, skipped))
}

/// The UWB stream from a `lec` or TLV log: per record a cycle measured at its host time less
/// the latency, its ranges to the map's anchors (each reported anchor is the map's nearest,
/// nearer than half the map's closest anchor spacing), located by our engine with the
/// manifest's σ per range.
pub(super) fn read_uwb(
    file: &StreamFile<'_>,
    anchors: &[Point2<f64>],
    params: &Dwm1001Params,
) -> Result<(Vec<Recorded<UwbMeasurement>>, StreamReport), LoadError> {
    let params = Dwm1001Params {
        sigma_los_m: file.spec.sigma_m.unwrap_or(params.sigma_los_m),
        ..*params
    };
    let latency_us = file.latency_us(params.latency_us);
    let mut engine = Dwm1001::new(params, anchors, 0, 0).map_err(|e| {
        invalid(
            file.manifest,
            format!("{}.sigma_m", file.field),
            params.sigma_los_m,
            e.to_string(),
        )
    })?;
    let spacing = anchors
        .iter()
        .enumerate()
        .flat_map(|(i, a)| anchors[i + 1..].iter().map(move |b| (a - b).norm()))
        .fold(f64::INFINITY, f64::min);
    let (cycles, mut skipped) = cycles(file)?;
    let mut out: Vec<Recorded<UwbMeasurement>> = Vec::with_capacity(cycles.len());
    for c in cycles {
        let Some(arrival_us) = file.shift(c.t_us) else {
            skipped += 1;
            continue;
        };
        if out.last().is_some_and(|p| p.arrival_us >= arrival_us) {
            return Err(file.error(c.place.error(
                "t",
                format!("{} µs", c.t_us),
                "does not increase".into(),
            )));
        }
        let mut ranges = Vec::with_capacity(c.anchors.len());
        for (address, p, distance_mm, quality) in c.anchors {
            let at = Point2::new(f64::from(p.x_mm), f64::from(p.y_mm)) / 1000.0;
            let (anchor, d) = anchors.iter().map(|a| (a - at).norm()).enumerate().fold(
                (0, f64::INFINITY),
                |b, (i, d)| if d < b.1 { (i, d) } else { b },
            );
            if d >= spacing / 2.0 {
                return Err(file.error(c.place.error(
                    "anchor",
                    format!("{address:04X} at ({:.3}, {:.3}) m", at.x, at.y),
                    format!(
                        "is no anchor of the map: the nearest is {d:.3} m away, more than half \
                         the map's closest spacing ({:.3} m); give the capture's `anchors`",
                        spacing / 2.0
                    ),
                )));
            }
            ranges.push(AnchorRange {
                anchor,
                range_m: f64::from(distance_mm) / 1000.0,
                nlos: false,
                first_path_gap_db: f64::NAN,
                rx_level_dbm: f64::NAN,
                true_range_m: f64::NAN,
                nlos_suspected: quality == Some(NLOS_FLAGGED_QUALITY),
            });
        }
        let t_meas_us = arrival_us.saturating_sub(latency_us);
        let fix = engine.locate(t_meas_us, &ranges).map(|f| feel_fusion::Fix {
            t_us: arrival_us,
            ..f
        });
        out.push(Recorded {
            t_meas_us,
            arrival_us,
            sample: UwbMeasurement { ranges, fix },
        });
    }
    let times: Vec<u64> = out.iter().map(|r| r.t_meas_us).collect();
    let report = file.report("uwb", &times, skipped);
    Ok((out, report))
}

/// The radar stream from a `.dat`: each frame's cloud (range hypot(x, y), azimuth
/// atan2(−x, y), SNR from the side info or else the manifest's `snr_db`) measured when the
/// manifest's clock says, arriving the latency later. Frames dropped by the reader are skipped.
pub(super) fn read_radar(
    file: &StreamFile<'_>,
    params: &Awr1843Params,
) -> Result<(Vec<Recorded<RadarInput>>, StreamReport), LoadError> {
    let spec = &file.spec;
    let radar_field = |name: &str| format!("{}.{name}", file.field);
    let clock = match (spec.cpu_clock_hz, spec.frame_period_ms) {
        (Some(hz), None) => Clock::Cycles(hz),
        (None, Some(ms)) => Clock::Period(ms),
        (given, _) => {
            let (field, value) = if given.is_some() {
                (radar_field("cpu_clock_hz"), "given with `frame_period_ms`")
            } else {
                (
                    file.field.to_owned(),
                    "no `cpu_clock_hz` or `frame_period_ms`",
                )
            };
            return Err(invalid(
                file.manifest,
                field,
                value,
                "allowed: exactly one of `cpu_clock_hz` (the header's cycle counter; the \
                 AWR1843's R4F runs at 200 MHz) and `frame_period_ms`: a .dat has no host times",
            ));
        }
    };
    let latency_us = file.latency_us(params.latency_us);
    let stream = radar::read_stream(&file.bytes);
    let mut skipped = stream.dropped.len();
    let mut counter = radar::CycleClock::default();
    let mut out: Vec<Recorded<RadarInput>> = Vec::with_capacity(stream.frames.len());
    for (frame, &offset) in stream.frames.iter().zip(&stream.frame_offsets) {
        let h = &frame.header;
        let since_zero_us = match clock {
            Clock::Cycles(hz) => {
                (counter.advance(h.time_cpu_cycles) as f64 * 1e6 / hz).round() as u64
            }
            Clock::Period(ms) => {
                (f64::from(h.frame_number.saturating_sub(1)) * ms * 1e3).round() as u64
            }
        };
        let Some(t_meas_us) = file.shift(since_zero_us) else {
            skipped += 1;
            continue;
        };
        let place = || format!("frame number {}", h.frame_number);
        let located = |why: String| file.error(ParseError::Binary { offset, why });
        if out.last().is_some_and(|p| p.t_meas_us >= t_meas_us) {
            return Err(located(format!(
                "{}: its time {t_meas_us} µs does not increase",
                place()
            )));
        }
        let mut points = Vec::with_capacity(frame.points.len());
        for p in &frame.points {
            // log₁₀ of the linear SNR.
            let snr_bels = match (p.side, spec.snr_db) {
                (Some(side), _) => f64::from(side.snr_01db) / 100.0,
                (None, Some(db)) => db / 10.0,
                (None, None) => {
                    return Err(located(format!(
                        "{}: no side info (TLV 7), and the manifest's `{}` gives no SNR for \
                         its points: the localization weighs points by their SNR. Turn side \
                         info on in the demo's guiMonitor, or declare `snr_db`",
                        place(),
                        file.field
                    )));
                }
            };
            let (x, y) = (f64::from(p.x_m), f64::from(p.y_m));
            points.push(RadarPoint {
                range_m: x.hypot(y),
                azimuth_rad: (-x).atan2(y),
                radial_mps: f64::from(p.radial_mps),
                snr: 10f64.powf(snr_bels),
                ghost: false,
            });
        }
        out.push(Recorded {
            t_meas_us,
            arrival_us: t_meas_us + latency_us,
            sample: RadarInput::Cloud(RadarCloud {
                t_us: t_meas_us,
                points,
            }),
        });
    }
    let times: Vec<u64> = out.iter().map(|r| r.t_meas_us).collect();
    let report = file.report("radar", &times, skipped);
    Ok((out, report))
}

/// How a `.dat`'s frames are timed.
#[derive(Clone, Copy)]
enum Clock {
    /// The header's cycle counter at this clock, Hz.
    Cycles(f64),
    /// Frame number n at (n − 1) × this period, ms.
    Period(f64),
}
