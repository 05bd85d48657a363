//! Readers on byte fixtures built by hand from the documented layouts (TI's frame header and
//! TLVs, the DWM1001 API guide's TLVs, the MPU6050 register map), not with our writers; and
//! streams corrupted the ways a serial line corrupts them, with exact counts of what was
//! recovered.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "tests fail loudly on unexpected errors"
)]

use feel_capture::ParseError;
use feel_capture::imu::{self, AccelRange, GyroRange};
use feel_capture::radar::{self, DropReason};
use feel_capture::samples::{self, RadarFixRow, RangeRow, TruthRow, UwbFixRow};
use feel_capture::uwb;

/// A tiny little-endian packer, independent of the crate.
#[derive(Default)]
struct Pack(Vec<u8>);

impl Pack {
    fn u8(mut self, v: u8) -> Self {
        self.0.push(v);
        self
    }
    fn u16(mut self, v: u16) -> Self {
        self.0.extend(v.to_le_bytes());
        self
    }
    fn u32(mut self, v: u32) -> Self {
        self.0.extend(v.to_le_bytes());
        self
    }
    fn i32(mut self, v: i32) -> Self {
        self.0.extend(v.to_le_bytes());
        self
    }
    fn i16(mut self, v: i16) -> Self {
        self.0.extend(v.to_le_bytes());
        self
    }
    fn f32(mut self, v: f32) -> Self {
        self.0.extend(v.to_le_bytes());
        self
    }
    fn u64(mut self, v: u64) -> Self {
        self.0.extend(v.to_le_bytes());
        self
    }
    fn bytes(mut self, b: &[u8]) -> Self {
        self.0.extend_from_slice(b);
        self
    }
}

/// A TI out-of-box demo packet for frame `n` with `points` (x, y, z, v) and, if given, side
/// info (snr, noise) per point, plus one TLV of type 6 (stats, 24 bytes) to be skipped. Header
/// per TI: magic, version, total length, platform, frame number, CPU cycles, objects, TLVs,
/// subframe; TLV length = payload only; zero padding to 32 bytes.
fn ti_packet(n: u32, points: &[[f32; 4]], side: Option<&[[i16; 2]]>) -> Vec<u8> {
    let mut tlvs = Pack::default();
    let mut count = 0;
    if !points.is_empty() {
        tlvs = tlvs.u32(1).u32(16 * points.len() as u32);
        for p in points {
            tlvs = tlvs.f32(p[0]).f32(p[1]).f32(p[2]).f32(p[3]);
        }
        count += 1;
    }
    tlvs = tlvs.u32(6).u32(24).bytes(&[0xAB; 24]);
    count += 1;
    if let Some(side) = side {
        tlvs = tlvs.u32(7).u32(4 * side.len() as u32);
        for s in side {
            tlvs = tlvs.i16(s[0]).i16(s[1]);
        }
        count += 1;
    }
    let body = tlvs.0;
    let unpadded = 40 + body.len();
    let total = unpadded.div_ceil(32) * 32;
    let mut p = Pack::default()
        .bytes(&[0x02, 0x01, 0x04, 0x03, 0x06, 0x05, 0x08, 0x07])
        .u32(0x0305_0004)
        .u32(total as u32)
        .u32(0xA1843)
        .u32(n)
        .u32(1_000_000 * n)
        .u32(points.len() as u32)
        .u32(count)
        .u32(0)
        .bytes(&body)
        .0;
    p.resize(total, 0);
    p
}

/// Five frames: 1, 2, 0, 3 and 1 points; frames 0 and 3 with side info.
fn five_frames() -> Vec<Vec<u8>> {
    let pts = |k: usize| -> Vec<[f32; 4]> {
        (0..k)
            .map(|i| [i as f32 * 0.5, 2.0 + i as f32, -0.25, -0.75])
            .collect()
    };
    vec![
        ti_packet(10, &pts(1), Some(&[[125, 300]])),
        ti_packet(11, &pts(2), None),
        ti_packet(12, &[], None),
        ti_packet(13, &pts(3), Some(&[[10, 20], [30, 40], [-50, 60]])),
        ti_packet(14, &pts(1), None),
    ]
}

#[test]
fn radar_fixture_reads_every_field() {
    let frames = five_frames();
    // Sizes from the layout: 40 + (8 + 16) + (8 + 24) + (8 + 4) = 108 → 128.
    assert_eq!(frames[0].len(), 128);
    let s = radar::read_stream(&frames.concat());
    assert_eq!(s.frames.len(), 5);
    assert_eq!(s.skipped_bytes, 0);
    assert!(s.dropped.is_empty());
    assert_eq!(s.skipped_tlvs, 5);
    let n: Vec<usize> = s.frames.iter().map(|f| f.points.len()).collect();
    assert_eq!(n, [1, 2, 0, 3, 1]);
    let f0 = &s.frames[0];
    assert_eq!(f0.header.version, 0x0305_0004);
    assert_eq!(f0.header.platform, 0xA1843);
    assert_eq!(f0.header.frame_number, 10);
    assert_eq!(f0.header.time_cpu_cycles, 10_000_000);
    assert_eq!(f0.header.subframe_number, 0);
    let p = f0.points[0];
    assert_eq!(
        (p.x_m, p.y_m, p.z_m, p.radial_mps),
        (0.0, 2.0, -0.25, -0.75)
    );
    let side = p.side.unwrap();
    assert_eq!((side.snr_01db, side.noise_01db), (125, 300));
    assert!(s.frames[1].points.iter().all(|p| p.side.is_none()));
    let f3 = &s.frames[3];
    assert_eq!(f3.points[2].side.unwrap().snr_01db, -50);
    assert_eq!(f3.points[2].x_m, 1.0);
}

#[test]
fn radar_garbage_between_frames_is_skipped_and_counted() {
    let f = five_frames();
    // Garbage before, between and after; one byte of it a lone start of the magic word.
    let garbage = [0x02, 0x01, 0x04, 0xFF, 0x00, 0x13];
    let stream = [
        &garbage[..],
        &f[0],
        &garbage[..3],
        &f[1],
        &f[2],
        &[0u8; 100][..],
        &f[3],
        &f[4],
        &garbage[..],
    ]
    .concat();
    let s = radar::read_stream(&stream);
    assert_eq!(s.frames.len(), 5);
    assert_eq!(s.skipped_bytes, 6 + 3 + 100 + 6);
    assert!(s.dropped.is_empty());
    // Where each frame starts: after the garbage and the frames before it.
    let len = |i: usize| f[i].len();
    assert_eq!(
        s.frame_offsets,
        [
            6,
            6 + len(0) + 3,
            6 + len(0) + 3 + len(1),
            6 + len(0) + 3 + len(1) + len(2) + 100,
            6 + len(0) + 3 + len(1) + len(2) + 100 + len(3),
        ]
    );
}

#[test]
fn radar_dropped_bytes_drop_that_frame_only() {
    let f = five_frames();
    // Lose 5 bytes in the middle of frame 1 (inside its points) and 1 byte of frame 3's magic.
    let mut f1 = f[1].clone();
    f1.drain(50..55);
    let mut f3 = f[3].clone();
    f3.remove(3);
    let stream = [&f[0][..], &f1, &f[2], &f3, &f[4]].concat();
    let s = radar::read_stream(&stream);
    let numbers: Vec<u32> = s.frames.iter().map(|x| x.header.frame_number).collect();
    assert_eq!(numbers, [10, 12, 14]);
    // Frame 1 began with a magic word and was dropped: frame 2's magic starts inside it.
    assert_eq!(s.dropped.len(), 1, "{:?}", s.dropped);
    assert_eq!(s.dropped[0].offset, 128);
    assert!(
        matches!(s.dropped[0].reason, DropReason::Interrupted { at, .. } if at == f1.len()),
        "{:?}",
        s.dropped[0]
    );
    // Frame 3 lost its magic word: never seen as a packet, all its bytes skipped.
    assert_eq!(s.skipped_bytes, f1.len() + f3.len());
}

#[test]
fn radar_truncated_last_frame_is_dropped_and_counted() {
    let f = five_frames();
    for cut in [1, 20, 39, 40, 64, f[4].len() - 1] {
        let stream = [&f[0][..], &f[1], &f[4][..cut]].concat();
        let s = radar::read_stream(&stream);
        assert_eq!(s.frames.len(), 2, "cut at {cut}");
        assert_eq!(s.skipped_bytes, cut, "cut at {cut}");
        // Fewer than 8 bytes do not even hold the magic word: not seen as a packet.
        let dropped = usize::from(cut >= 8);
        assert_eq!(s.dropped.len(), dropped, "cut at {cut}");
        if dropped == 1 {
            assert!(matches!(s.dropped[0].reason, DropReason::Truncated { .. }));
        }
    }
}

#[test]
fn radar_wrong_length_fields_drop_the_frame_and_resync() {
    let f = five_frames();
    let set_u32 =
        |p: &mut Vec<u8>, at: usize, v: u32| p[at..at + 4].copy_from_slice(&v.to_le_bytes());
    // Total length 32 too long: the next frame's magic lies inside it.
    let mut long = f[1].clone();
    set_u32(&mut long, 12, f[1].len() as u32 + 32);
    // Total length 32 too short: the TLVs run past its end.
    let mut short = f[2].clone();
    set_u32(&mut short, 12, f[2].len() as u32 - 32);
    // Total length not a multiple of 32.
    let mut odd = f[3].clone();
    set_u32(&mut odd, 12, 100);
    // Points TLV length not the objects × 16 (TLV header at 40, length at 44).
    let mut tlv = f[4].clone();
    set_u32(&mut tlv, 44, 15);
    let stream = [&f[0][..], &long, &short, &odd, &tlv, &f[0]].concat();
    let s = radar::read_stream(&stream);
    assert_eq!(s.frames.len(), 2);
    let reasons: Vec<DropReason> = s.dropped.iter().map(|d| d.reason).collect();
    assert_eq!(reasons.len(), 4);
    assert_eq!(
        reasons[0],
        DropReason::Interrupted {
            at: 128,
            total: 160
        }
    );
    // 64 − 40 = 24 bytes for the stats TLV's 8 + 24: it overruns.
    assert_eq!(reasons[1], DropReason::TlvOverrun { index: 0 });
    assert_eq!(reasons[2], DropReason::BadLength { total: 100 });
    assert!(matches!(
        reasons[3],
        DropReason::TlvLength {
            tlv_type: 1,
            length: 15,
            ..
        }
    ));
    assert_eq!(
        s.skipped_bytes,
        long.len() + short.len() + odd.len() + tlv.len()
    );
}

#[test]
fn radar_last_frame_with_too_long_length_is_dropped_by_its_padding() {
    let f = five_frames();
    let mut last = f[1].clone();
    last[12..16].copy_from_slice(&(f[1].len() as u32 + 32).to_le_bytes());
    last.extend([0u8; 32]);
    let s = radar::read_stream(&[&f[0][..], &last].concat());
    assert_eq!(s.frames.len(), 1);
    // Its own 16 bytes of padding (40 + 8 + 32 + 8 + 24 = 112 of 128) and the 32 added.
    assert_eq!(
        s.dropped[0].reason,
        DropReason::Trailing { trailing: 16 + 32 }
    );
}

/// Frames 10 ms apart at 200 MHz (2·10⁶ cycles) from 2³² − 3·10⁶ cycles: the counter wraps
/// between the second and the third, and the unwrapped counts still step by 2·10⁶.
#[test]
fn radar_cycle_clock_unwraps_the_32_bit_counter() {
    let start = (1u64 << 32) - 3_000_000;
    let mut clock = radar::CycleClock::default();
    for k in 0..5u64 {
        let raw = ((start + k * 2_000_000) % (1 << 32)) as u32;
        assert_eq!(clock.advance(raw), start + k * 2_000_000, "frame {k}");
    }
}

/// A `dwm_loc_get` response per the API guide: 0x40 status, 0x41 position (13 bytes), 0x49
/// with a count and 20 bytes per anchor (address u16, distance u32 mm, quality u8, position).
fn loc_response(status: u8, anchors: &[(u16, u32, u8, [i32; 3])]) -> Vec<u8> {
    let mut p = Pack::default().u8(0x40).u8(1).u8(status);
    p = p.u8(0x41).u8(13).i32(1520).i32(-2340).i32(550).u8(88);
    p = p
        .u8(0x49)
        .u8(1 + 20 * anchors.len() as u8)
        .u8(anchors.len() as u8);
    for &(addr, d, q, [x, y, z]) in anchors {
        p = p.u16(addr).u32(d).u8(q).i32(x).i32(y).i32(z).u8(100);
    }
    p.0
}

fn record(t_us: u64, body: &[u8]) -> Vec<u8> {
    Pack::default()
        .u64(t_us)
        .u16(body.len() as u16)
        .bytes(body)
        .0
}

const ANCHORS: [(u16, u32, u8, [i32; 3]); 3] = [
    (0x0C2A, 2850, 95, [0, 0, 0]),
    (0x1151, 6480, 90, [5000, 8000, 2250]),
    (0x111C, 3180, 80, [5000, 0, 2250]),
];

#[test]
fn uwb_tlv_fixture_reads_every_field() {
    let body = loc_response(0, &ANCHORS);
    assert_eq!(body.len(), 3 + 15 + 2 + 1 + 60);
    let log = uwb::read_tlv_log(&[record(100_000, &body), record(200_000, &body)].concat());
    assert_eq!(log.records.len(), 2);
    assert!(log.bad.is_empty());
    assert_eq!(log.truncated_bytes, 0);
    let r = &log.records[1];
    assert_eq!(r.t_us, 200_000);
    assert_eq!(r.response.status, 0);
    let p = r.response.position.unwrap();
    assert_eq!((p.x_mm, p.y_mm, p.z_mm, p.quality), (1520, -2340, 550, 88));
    let d = &r.response.distances;
    assert_eq!(d.len(), 3);
    assert_eq!(
        (d[1].address, d[1].distance_mm, d[1].quality),
        (0x1151, 6480, 90)
    );
    assert_eq!(
        (d[1].anchor.x_mm, d[1].anchor.y_mm, d[1].anchor.z_mm),
        (5000, 8000, 2250)
    );
    assert_eq!(d[1].anchor.quality, 100);
}

#[test]
fn uwb_tlv_broken_responses_and_truncated_tail_are_counted() {
    let good = loc_response(0, &ANCHORS);
    // 0x49 length byte one short: its count no longer matches.
    let mut bad_len = good.clone();
    bad_len[19] -= 1;
    bad_len.pop();
    // A response without its status TLV.
    let no_status = good[3..].to_vec();
    // An unknown TLV type (skipped by its length) in an otherwise good response.
    let extra = [&good[..], &[0x55, 2, 9, 9]].concat();
    let tail = record(500_000, &good);
    let stream = [
        record(100_000, &good),
        record(200_000, &bad_len),
        record(300_000, &no_status),
        record(400_000, &extra),
        tail[..tail.len() - 7].to_vec(),
    ]
    .concat();
    let log = uwb::read_tlv_log(&stream);
    let times: Vec<u64> = log.records.iter().map(|r| r.t_us).collect();
    assert_eq!(times, [100_000, 400_000]);
    // Each record read starts after the framing (10 bytes) and responses before it.
    let fourth = 3 * 10 + good.len() + bad_len.len() + no_status.len();
    assert_eq!(log.record_offsets, [0, fourth]);
    assert_eq!(log.bad.len(), 2);
    let second = 10 + good.len();
    assert_eq!(log.bad[0].offset, second);
    // The 0x49 TLV follows status (3 bytes) and position (15) in the response.
    assert_eq!(
        log.bad[0].error,
        ParseError::Binary {
            offset: second + 10 + 18,
            why: "TLV 0x49 has 60 bytes, expected 1 + 20 per anchor, the count in its first byte"
                .into()
        }
    );
    assert_eq!(log.skipped_tlvs, 1);
    assert_eq!(log.truncated_bytes, tail.len() - 7);
}

#[test]
fn lec_fixture_reads_every_field_and_skips_shell_noise() {
    let text = "dwm> lec\r\n\
        12.345678,DIST,3,AN0,0C2A,0.00,0.00,0.00,2.85,AN1,1151,5.00,8.00,2.25,6.48,AN2,111C,5.00,0.00,2.25,3.18,POS,1.52,-2.34,0.55,88\r\n\
        12.445678,DIST,1,AN0,0C2A,0.00,0.00,0.00,2.86\r\n\
        12.5,DIST,2,AN0,0C2A,0.00,0.00,0.00,2.8\n";
    let log = uwb::read_lec_log(text);
    assert_eq!(log.other_lines, 1);
    assert_eq!(log.lines.len(), 2);
    assert_eq!(log.bad.len(), 1);
    assert_eq!(
        log.bad[0],
        ParseError::Line {
            line: 4,
            why: "ends after 9 fields, before AN1".into()
        }
    );
    let l = &log.lines[0];
    assert_eq!(l.t_us, 12_345_678);
    assert_eq!(l.anchors.len(), 3);
    assert_eq!(l.anchors[1].id, 0x1151);
    assert_eq!(l.anchors[1].position_mm, [5000, 8000, 2250]);
    assert_eq!(l.anchors[1].distance_mm, 6480);
    let p = l.position.unwrap();
    assert_eq!((p.x_mm, p.y_mm, p.z_mm, p.quality), (1520, -2340, 550, 88));
    assert!(log.lines[1].position.is_none());
}

#[test]
fn lec_bad_fields_name_line_field_and_value() {
    let log =
        uwb::read_lec_log("1.0,DIST,1,AN0,0C2A,0.00,abc,0.00,2.85\n1.1,DIST,1,AN0,XYZ,0,0,0,1\n");
    assert_eq!(
        log.bad[0].to_string(),
        "line 1, field `y`: `abc` is not a decimal number with at most 3 digits after the point"
    );
    assert_eq!(
        log.bad[1].to_string(),
        "line 2, field `id`: `XYZ` is not 4 hex digits"
    );
}

#[test]
fn mpu6050_raw_fixture_scales_per_register_map() {
    // accel x = 16384 (1 g at ±2 g), y = −8192, z = 0x7FFF; temp = −521 (≈ 35.0 °C);
    // gyro x = 131 (1 °/s at ±250 °/s), y = −131, z = 0x8000. Big endian, high byte first.
    let regs = "4000E0007FFFFDF70083FF7D8000";
    let text = format!(
        "{}\n1000,2,250,{regs}\n2000,16,2000,{regs}\n",
        "t_us,accel_fs_g,gyro_fs_dps,regs"
    );
    let raw = imu::read_raw_csv(&text).unwrap();
    assert_eq!(raw.len(), 2);
    assert_eq!(raw[0].accel, [16384, -8192, 32767]);
    assert_eq!(raw[0].temp, -521);
    assert_eq!(raw[0].gyro, [131, -131, -32768]);
    assert_eq!(raw[1].accel_range, AccelRange::G16);
    assert_eq!(raw[1].gyro_range, GyroRange::Dps2000);
    let p = raw[0].to_physical();
    assert!((p.accel_mps2[0].unwrap() - 9.806_65).abs() < 1e-12);
    assert!((p.gyro_radps[0].unwrap() - 1f64.to_radians()).abs() < 1e-12);
    assert!((p.temp_c.unwrap() - (-521.0 / 340.0 + 36.53)).abs() < 1e-12);
    let p16 = raw[1].to_physical();
    assert!((p16.accel_mps2[0].unwrap() - 8.0 * 9.806_65).abs() < 1e-9);
    assert!((p16.gyro_radps[0].unwrap() - (131.0 / 16.4_f64).to_radians()).abs() < 1e-12);
}

/// Physical values back to registers: the fixture's words from their register-map values,
/// rounding to the nearest LSB, and saturation at full scale, as the ADC holds.
#[test]
fn mpu6050_registers_from_physical_values_invert_the_scaling() {
    let g = 9.806_65;
    let dps = 1f64.to_radians();
    let raw = imu::RawSample::from_physical(
        1000,
        AccelRange::G2,
        GyroRange::Dps250,
        // 1 g, −0.5 g, 3 g (past ±2 g); 1 °/s, −1 °/s + 0.4 LSB, −300 °/s (past ±250 °/s).
        [g, -0.5 * g, 3.0 * g],
        [dps, -dps * (1.0 - 0.4 / 131.0), -300.0 * dps],
        -521.0 / 340.0 + 36.53,
    );
    assert_eq!(raw.accel, [16384, -8192, 32767]);
    assert_eq!(raw.gyro, [131, -131, -32768]);
    assert_eq!(raw.temp, -521);
    assert_eq!(
        raw.registers(),
        imu::read_raw_csv(
            "t_us,accel_fs_g,gyro_fs_dps,regs\n1000,2,250,4000E0007FFFFDF70083FF7D8000\n"
        )
        .unwrap()[0]
            .registers()
    );
}

#[test]
fn mpu6050_raw_errors_name_line_field_and_value() {
    let bad_fs = format!(
        "{}\n1000,3,250,4000E0007FFFFDF70083FF7D8000\n",
        "t_us,accel_fs_g,gyro_fs_dps,regs"
    );
    assert_eq!(
        imu::read_raw_csv(&bad_fs).unwrap_err().to_string(),
        "line 2, field `accel_fs_g`: `3` is not 2, 4, 8 or 16"
    );
    let short = format!("{}\n1000,2,250,4000\n", "t_us,accel_fs_g,gyro_fs_dps,regs");
    let err = imu::read_raw_csv(&short).unwrap_err().to_string();
    assert!(err.starts_with("line 2, field `regs`: `4000`"), "{err}");
}

#[test]
fn physical_imu_csv_with_declared_units() {
    let text = "t_s,ax_g,ay_mps2,gz_dps,temp_c\n0.001,1,2.5,90,25\n0.002,0,0,0,25.5\n";
    let s = imu::read_imu_csv(text).unwrap();
    assert_eq!(s[0].t_us, 1000);
    assert!((s[0].accel_mps2[0].unwrap() - 9.806_65).abs() < 1e-12);
    assert_eq!(s[0].accel_mps2[1], Some(2.5));
    assert_eq!(s[0].accel_mps2[2], None);
    assert!((s[0].gyro_radps[2].unwrap() - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    assert_eq!(s[1].temp_c, Some(25.5));
    let err = imu::read_imu_csv("t_us,ax_furlong\n1,2\n").unwrap_err();
    assert!(
        err.to_string()
            .starts_with("line 1, field `#2`: `ax_furlong`"),
        "{err}"
    );
}

#[test]
fn samples_csvs_as_sim_writes_them() {
    // Headers and number formats of sim/src/io/output.rs.
    let imu = "t_us,ax_mps2,ay_mps2,gz_radps\n0,0.012345,-0.000100,0.0001234\n1000,0.1,0.2,0.3\n";
    let s = imu::read_imu_csv(imu).unwrap();
    assert_eq!(s.len(), 2);
    assert_eq!(s[0].gyro_radps[2], Some(0.000_123_4));
    let uwb = format!(
        "{}\n109460,100000,1.5000,4.0000,0.3300,0.0000,0.010000,0.020000,0.004000,0.005000,4\n",
        "t_us,t_meas_us,x_m,y_m,vx_mps,vy_mps,var_x,var_y,var_vx,var_vy,n_ranges"
    );
    let u = samples::read::<UwbFixRow>(&uwb).unwrap();
    assert_eq!(
        (u[0].fix.t_us, u[0].fix.t_meas_us, u[0].n_ranges),
        (109_460, 100_000, 4)
    );
    assert_eq!((u[0].fix.var_y, u[0].fix.var_vy), (0.02, 0.005));
    let radar = format!(
        "{}\n2000,0,1.0,2.0,0.1,0.2,0.001,0.002,0.01,0.02,,12\n3000,1000,1.0,2.0,0.1,0.2,0.001,0.002,0.01,0.02,0.850,7\n",
        "t_us,t_meas_us,x_m,y_m,vx_mps,vy_mps,var_x,var_y,var_vx,var_vy,nearest_m,n_points"
    );
    let r = samples::read::<RadarFixRow>(&radar).unwrap();
    assert_eq!(r[0].nearest_m, None);
    assert_eq!(r[1].nearest_m, Some(0.85));
    let ranges = format!(
        "{}\n109460,0,3.1234,0\n109460,3,5.0000,1\n",
        "t_us,anchor,range_m,nlos"
    );
    let g = samples::read::<RangeRow>(&ranges).unwrap();
    assert_eq!((g[1].anchor, g[1].nlos), (3, true));
    let truth = format!("{}\n0.5,1.0,2.0,0.1\n", "t_s,x_m,y_m,theta_rad");
    assert_eq!(samples::read::<TruthRow>(&truth).unwrap()[0].t_us, 500_000);
    let bad = format!("{}\n109460,0,3.1234,2\n", "t_us,anchor,range_m,nlos");
    assert_eq!(
        samples::read::<RangeRow>(&bad).unwrap_err().to_string(),
        "line 2, field `nlos`: `2` is not 0 or 1"
    );
    let wrong_header = samples::read::<RangeRow>("t_us,anchor\n").unwrap_err();
    assert!(
        wrong_header
            .to_string()
            .starts_with("line 1: header `t_us,anchor`")
    );
}
