//! Writes the static captures of the worked example in docs/replay.md ("Calibrating from a
//! capture") to standard output, so `feel calibrate` can be tried without hardware:
//!
//! - `imu HOURS RATE_HZ DLPF_CFG SEED`: the MPU6050 model at rest as a raw register CSV
//!   (`mpu6050-raw-csv`), ±2 g and ±250 °/s, as `--native` writes it: gravity +1 g on z, the
//!   die at 25 °C; the model is planar, so accel z, gyro x and y carry no noise.
//! - `uwb SIGMA_M X,Y,Z CYCLES SEED`: `lec` lines at 10 Hz from a tag at X,Y,Z to four anchors
//!   at the corners of a 6 × 4 m room 2.5 m up, with Gaussian range noise of σ SIGMA_M and
//!   biases of +3, −2, 0 and +8 cm, printed to the cm as PANS does.

use std::io::Write as _;
use std::process::ExitCode;

use feel_capture::imu::{AccelRange, GyroRange, RawSample, write_raw_csv};
use feel_capture::uwb::{LecAnchor, LecLine, write_lec_line};
use feel_sensors::GroundTruth;
use feel_sensors::imu::{Mpu6050, Mpu6050Params};
use feel_sensors::rng::Keyed;
use feel_sim::io::native::raw_sample;
use rand_distr::{Distribution, StandardNormal};

const USAGE: &str = "usage: static_capture imu HOURS RATE_HZ DLPF_CFG SEED\n       static_capture uwb SIGMA_M X,Y,Z CYCLES SEED";

fn arg<T: std::str::FromStr>(args: &[String], i: usize, name: &str) -> Result<T, String> {
    let text = args
        .get(i)
        .ok_or_else(|| format!("missing {name}\n{USAGE}"))?;
    text.parse()
        .map_err(|_| format!("{name}: `{text}` is not a valid value\n{USAGE}"))
}

fn imu(args: &[String]) -> Result<String, String> {
    let hours: f64 = arg(args, 1, "HOURS")?;
    let rate: f64 = arg(args, 2, "RATE_HZ")?;
    let dlpf: u8 = arg(args, 3, "DLPF_CFG")?;
    let seed: u64 = arg(args, 4, "SEED")?;
    let p = Mpu6050Params {
        sample_rate_hz: rate,
        dlpf_cfg: dlpf,
        ..Mpu6050Params::default()
    };
    let mut model = Mpu6050::new(p, seed).map_err(|e| e.to_string())?;
    let dt_us = (1e6 / rate).round() as u64;
    let n = (hours * 3600.0 * rate) as u64;
    let samples: Vec<RawSample> = (0..n)
        .map(|k| {
            let s = model.sample(&GroundTruth::at_rest(k * dt_us));
            raw_sample(&s, AccelRange::G2, GyroRange::Dps250)
        })
        .collect();
    Ok(write_raw_csv(&samples))
}

fn uwb(args: &[String]) -> Result<String, String> {
    let sigma: f64 = arg(args, 1, "SIGMA_M")?;
    let tag: Vec<f64> = arg::<String>(args, 2, "X,Y,Z")?
        .split(',')
        .map(|v| {
            v.parse()
                .map_err(|_| format!("X,Y,Z: `{v}` is not a number"))
        })
        .collect::<Result<_, _>>()?;
    let [tx, ty, tz] = tag[..] else {
        return Err(format!("X,Y,Z: three numbers\n{USAGE}"));
    };
    let cycles: u64 = arg(args, 3, "CYCLES")?;
    let seed: u64 = arg(args, 4, "SEED")?;
    let anchors = [
        (0x1A01u16, [0.0, 0.0, 2.5], 0.03),
        (0x1A02, [6.0, 0.0, 2.5], -0.02),
        (0x1A03, [6.0, 4.0, 2.5], 0.0),
        (0x1A04, [0.0, 4.0, 2.5], 0.08),
    ];
    let keyed = Keyed::new(seed, "static-capture-uwb");
    Ok((0..cycles)
        .map(|k| {
            let mut rng = keyed.draws(k, 0);
            let anchors = anchors
                .iter()
                .map(|&(id, a, bias): &(u16, [f64; 3], f64)| {
                    let d =
                        ((a[0] - tx).powi(2) + (a[1] - ty).powi(2) + (a[2] - tz).powi(2)).sqrt();
                    let z: f64 = StandardNormal.sample(&mut rng);
                    LecAnchor {
                        id,
                        position_mm: a.map(|v| (v * 1e3).round() as i32),
                        distance_mm: ((d + bias + sigma * z) * 1e2).round() as i32 * 10,
                    }
                })
                .collect();
            write_lec_line(&LecLine {
                t_us: k * 100_000,
                anchors,
                position: None,
            })
        })
        .collect())
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let out = match args.first().map(String::as_str) {
        Some("imu") => imu(&args),
        Some("uwb") => uwb(&args),
        _ => Err(USAGE.to_owned()),
    };
    match out {
        Ok(text) => {
            let _ = std::io::stdout().write_all(text.as_bytes());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}
