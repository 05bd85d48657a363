//! `feel serve DIR`: plays the native files of DIR (`feel run --native`) on pseudo-terminals,
//! one per part, paced by the files' own times, so that tools written for the real parts can
//! open them (docs/replay.md, "`feel serve`").
//!
//! - radar data port: `radar.dat`, one UART packet at a time, at its frame's time (the
//!   header's R4F cycle counter, 200 MHz, unwrapped; its zero at time 0);
//! - UWB shell: `uwb.lec`, one line at a time, at its host time;
//! - IMU: `imu_raw.csv`, the header first, then one line at a time, at its `t_us`;
//! - UWB UART API (`uwb.tlv`): answers each `dwm_loc_get` request (type 0x0C, length 0) with
//!   the latest response the log holds by now, as the tag answers its host; any other
//!   request with status 1 (unknown command), as PANS does.
//!
//! Each pty is in raw mode (no echo, no line editing, bytes as they are). Writes block while
//! a reader's buffer is full, as a pty does, so no byte is lost; at the end of the files the
//! server waits until every byte queued has been read, then removes the symlinks. Ctrl-C
//! (SIGINT) or SIGTERM ends it at once, also removing them.

use std::io::Write as _;
use std::os::fd::{AsFd, OwnedFd};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::mpsc;
use std::time::{Duration, Instant};

use feel_capture::radar;
use feel_capture::uwb;
use feel_sim::io::native::R4F_CYCLES_PER_US;
use nix::poll::{PollFd, PollFlags, PollTimeout, poll};
use nix::pty::openpty;
use nix::sys::signal::{SigSet, Signal};
use nix::sys::termios::{SetArg, cfmakeraw, tcgetattr, tcsetattr};

/// With `--loop`, the next lap starts this long after the last chunk of the one before, µs:
/// one IMU period (1 kHz), so that no two chunks of a part are due at the same instant.
const LAP_GAP_US: u64 = 1000;

/// Bytes and the capture time they are due, µs.
type Timed = (u64, Vec<u8>);

/// A part's stream: its name, its file and symlink names, and its chunks of bytes with the
/// time each is sent, µs on the capture's clock.
struct Part {
    name: &'static str,
    file: PathBuf,
    link: PathBuf,
    chunks: Vec<Timed>,
}

/// A pty: the master written to, the slave kept open (so that bytes queue until a reader
/// takes them), and the slave's path.
struct Pty {
    master: OwnedFd,
    slave: OwnedFd,
    path: PathBuf,
}

/// Why serving failed: a bad file (exit 2) or the system refused (exit 1).
enum ServeError {
    Input(String),
    System(String),
}

/// Splits `bytes` at each magic word: each chunk is a packet (bytes before the first magic
/// word go with the first), timed by its header's cycle counter, unwrapped across its 32-bit
/// wraps (frames < 21.47 s apart). A chunk whose header cannot be read keeps the last time.
fn radar_chunks(bytes: &[u8]) -> Vec<Timed> {
    let mut starts: Vec<usize> = bytes
        .windows(radar::MAGIC.len())
        .enumerate()
        .filter(|(_, w)| *w == radar::MAGIC)
        .map(|(i, _)| i)
        .collect();
    if starts.first() != Some(&0) {
        starts.insert(0, 0);
    }
    starts.push(bytes.len());
    let (mut counter, mut cycles) = (radar::CycleClock::default(), 0);
    starts
        .windows(2)
        .map(|w| {
            let chunk = &bytes[w[0]..w[1]];
            if let Some(f) = radar::read_stream(chunk).frames.first() {
                cycles = counter.advance(f.header.time_cpu_cycles);
            }
            (cycles / R4F_CYCLES_PER_US, chunk.to_vec())
        })
        .collect()
}

/// Lines of `text` with their line ends, each timed by `time` (a line without one keeps the
/// last time).
fn line_chunks(text: &str, time: impl Fn(&str) -> Option<u64>) -> Vec<Timed> {
    let mut t = 0;
    text.split_inclusive('\n')
        .map(|line| {
            if let Some(v) = time(line) {
                t = v;
            }
            (t, line.as_bytes().to_vec())
        })
        .collect()
}

/// The bytes of `path`; `None` when there is no such file (that part is left out).
fn read_if_there(path: &Path) -> Result<Option<Vec<u8>>, ServeError> {
    match std::fs::read(path) {
        Ok(b) => Ok(Some(b)),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(ServeError::Input(format!("{}: {e}", path.display()))),
    }
}

/// The parts whose files DIR holds.
fn parts(dir: &Path) -> Result<Vec<Part>, ServeError> {
    let mut out = Vec::new();
    for (name, file, link) in [
        ("radar", "radar.dat", "radar.tty"),
        ("uwb", "uwb.lec", "uwb.tty"),
        ("imu", "imu_raw.csv", "imu.tty"),
    ] {
        let path = dir.join(file);
        let Some(bytes) = read_if_there(&path)? else {
            continue;
        };
        let text = || {
            String::from_utf8(bytes.clone()).map_err(|e| {
                ServeError::Input(format!(
                    "{}: byte {}: not UTF-8 text",
                    path.display(),
                    e.utf8_error().valid_up_to()
                ))
            })
        };
        let chunks = match name {
            "radar" => radar_chunks(&bytes),
            "uwb" => line_chunks(&text()?, |l| {
                uwb::read_lec_log(l).lines.first().map(|d| d.t_us)
            }),
            _ => line_chunks(&text()?, |l| l.split(',').next()?.trim().parse().ok()),
        };
        out.push(Part {
            name,
            file: path,
            link: dir.join(link),
            chunks,
        });
    }
    if out.is_empty() {
        return Err(ServeError::Input(format!(
            "{}: none of radar.dat, uwb.lec, imu_raw.csv (write them with `feel run --native {}`)",
            dir.display(),
            dir.display()
        )));
    }
    Ok(out)
}

/// TLV request type of `dwm_loc_get` (DWM1001 Firmware API Guide, the `dwm_loc_get` entry of
/// its TLV API: type 0x0C, no value).
const DWM_LOC_GET: u8 = 0x0C;

/// The UART API's `dwm_loc_get` responses of DIR's `uwb.tlv` with their host times, µs, in
/// time order (`None`: no TLV log).
fn api_responses(dir: &Path) -> Result<Option<(PathBuf, Vec<Timed>)>, ServeError> {
    let path = dir.join("uwb.tlv");
    let Some(bytes) = read_if_there(&path)? else {
        return Ok(None);
    };
    let log = uwb::read_tlv_log(&bytes);
    if let Some(bad) = log.bad.first() {
        return Err(ServeError::Input(format!(
            "{}: byte {}: {}",
            path.display(),
            bad.offset,
            bad.error
        )));
    }
    let responses = log
        .records
        .iter()
        .map(|r| {
            uwb::write_loc_response(&r.response)
                .map(|bytes| (r.t_us, bytes))
                .map_err(|e| ServeError::Input(format!("{}: {e}", path.display())))
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(Some((path, responses)))
}

/// The answer to one UART API request of type `kind`: `dwm_loc_get` gets the latest of
/// `responses` at or before `now_us` (status 0 and nothing else before the first), any other
/// request status 1.
fn api_answer(kind: u8, responses: &[Timed], now_us: u64) -> Vec<u8> {
    if kind != DWM_LOC_GET {
        return vec![uwb::TLV_STATUS, 1, 1];
    }
    match responses.partition_point(|r| r.0 <= now_us).checked_sub(1) {
        Some(i) => responses[i].1.clone(),
        None => vec![uwb::TLV_STATUS, 1, 0],
    }
}

/// Answers the UART API requests read from `master` with [`api_answer`] at the capture time
/// `now_us()`, until the pty fails.
fn answer_api(master: &OwnedFd, responses: &[Timed], now_us: impl Fn() -> u64) {
    let mut pending = Vec::new();
    let mut buf = [0u8; 256];
    loop {
        match nix::unistd::read(master, &mut buf) {
            Ok(0) => return,
            Ok(n) => pending.extend_from_slice(&buf[..n]),
            Err(nix::errno::Errno::EINTR | nix::errno::Errno::EAGAIN) => continue,
            // EIO: no reader has the slave open (yet, or any more); wait for one.
            Err(nix::errno::Errno::EIO) => {
                std::thread::sleep(Duration::from_millis(10));
                continue;
            }
            Err(_) => return,
        }
        // Whole requests: a type byte, a length byte, the value.
        while pending.len() >= 2 && pending.len() >= 2 + usize::from(pending[1]) {
            let answer = api_answer(pending[0], responses, now_us());
            pending.drain(..2 + usize::from(pending[1]));
            if write_all(master, &answer).is_err() {
                return;
            }
        }
    }
}

/// A raw-mode pty.
fn raw_pty() -> nix::Result<Pty> {
    let pty = openpty(None, None)?;
    let mut mode = tcgetattr(&pty.slave)?;
    cfmakeraw(&mut mode);
    tcsetattr(&pty.slave, SetArg::TCSANOW, &mode)?;
    let path = nix::unistd::ttyname(&pty.slave)?;
    Ok(Pty {
        master: pty.master,
        slave: pty.slave,
        path,
    })
}

/// Writes all of `bytes` to `fd` (blocking while the reader's buffer is full).
fn write_all(fd: &OwnedFd, mut bytes: &[u8]) -> nix::Result<()> {
    while !bytes.is_empty() {
        match nix::unistd::write(fd, bytes) {
            Ok(n) => bytes = &bytes[n..],
            Err(nix::errno::Errno::EINTR) => {}
            Err(e) => return Err(e),
        }
    }
    Ok(())
}

/// Whether bytes wait in the slave's input queue (nobody has read them yet).
fn queued(slave: &OwnedFd) -> bool {
    let mut fds = [PollFd::new(slave.as_fd(), PollFlags::POLLIN)];
    poll(&mut fds, PollTimeout::ZERO).is_ok_and(|n| n > 0)
}

/// What the threads tell the main thread.
enum Event {
    /// A part has sent its last chunk; its master, kept open so that queued bytes stay
    /// readable.
    Done(OwnedFd),
    /// Writing to a part's pty failed.
    Failed(String),
    /// SIGINT or SIGTERM.
    Stop,
}

/// `feel serve DIR [--speed X] [--loop]`: 0 at the end of the files or on Ctrl-C, 2 for bad
/// input, 1 when the system refuses a pty or a symlink.
pub fn serve(dir: &Path, speed: f64, looped: bool) -> ExitCode {
    if !(speed.is_finite() && speed > 0.0) {
        eprintln!("error: --speed {speed}: allowed: a finite factor > 0 (1: real time)");
        return ExitCode::from(2);
    }
    match run(dir, speed, looped) {
        Ok(()) => ExitCode::SUCCESS,
        Err(ServeError::Input(m)) => {
            eprintln!("error: {m}");
            ExitCode::from(2)
        }
        Err(ServeError::System(m)) => {
            eprintln!("error: {m}");
            ExitCode::from(1)
        }
    }
}

fn run(dir: &Path, speed: f64, looped: bool) -> Result<(), ServeError> {
    let parts = parts(dir)?;
    let api = api_responses(dir)?;
    let streams = parts.len();
    let system = |what: &str, e: &dyn std::fmt::Display| ServeError::System(format!("{what}: {e}"));
    // Block the signals in every thread (the ones spawned below inherit the mask); one thread
    // waits for them.
    let mut signals = SigSet::empty();
    signals.add(Signal::SIGINT);
    signals.add(Signal::SIGTERM);
    signals
        .thread_block()
        .map_err(|e| system("blocking SIGINT", &e))?;
    let (tx, rx) = mpsc::channel();
    {
        let tx = tx.clone();
        std::thread::spawn(move || {
            if signals.wait().is_ok() {
                let _ = tx.send(Event::Stop);
            }
        });
    }
    let first_us = parts
        .iter()
        .filter_map(|p| p.chunks.first().map(|c| c.0))
        .min()
        .unwrap_or(0);
    let span_us = parts
        .iter()
        .filter_map(|p| p.chunks.last().map(|c| c.0))
        .max()
        .unwrap_or(0)
        - first_us;
    let mut slaves = Vec::new();
    let mut links = Vec::new();
    let remove = |links: &[PathBuf]| {
        for l in links {
            let _ = std::fs::remove_file(l);
        }
    };
    let start = Instant::now();
    for part in parts {
        let pty = raw_pty().map_err(|e| system("opening a pseudo-terminal", &e))?;
        let _ = std::fs::remove_file(&part.link);
        if let Err(e) = std::os::unix::fs::symlink(&pty.path, &part.link) {
            remove(&links);
            return Err(system(&part.link.display().to_string(), &e));
        }
        links.push(part.link.clone());
        // A reader of the listing who has gone (`| head`) does not stop the serving.
        let _ = writeln!(
            std::io::stdout(),
            "{:<6} {}  {}  ({}, {} chunk(s))",
            part.name,
            pty.path.display(),
            part.link.display(),
            part.file.display(),
            part.chunks.len()
        );
        slaves.push(pty.slave);
        let tx = tx.clone();
        let master = pty.master;
        std::thread::spawn(move || {
            let mut lap = 0u64;
            loop {
                for (t_us, bytes) in &part.chunks {
                    let due_us = (lap * (span_us + LAP_GAP_US) + t_us.saturating_sub(first_us))
                        as f64
                        / speed;
                    let due = start + Duration::from_secs_f64(due_us * 1e-6);
                    if let Some(wait) = due.checked_duration_since(Instant::now()) {
                        std::thread::sleep(wait);
                    }
                    if let Err(e) = write_all(&master, bytes) {
                        let _ = tx.send(Event::Failed(format!("{}: {e}", part.name)));
                        return;
                    }
                }
                if !looped {
                    break;
                }
                lap += 1;
            }
            let _ = tx.send(Event::Done(master));
        });
    }
    if let Some((file, responses)) = api {
        let pty = raw_pty().map_err(|e| system("opening a pseudo-terminal", &e))?;
        let link = dir.join("uwb-api.tty");
        let _ = std::fs::remove_file(&link);
        if let Err(e) = std::os::unix::fs::symlink(&pty.path, &link) {
            remove(&links);
            return Err(system(&link.display().to_string(), &e));
        }
        links.push(link.clone());
        let _ = writeln!(
            std::io::stdout(),
            "{:<6} {}  {}  ({}, {} response(s), answered on request)",
            "uwb-api",
            pty.path.display(),
            link.display(),
            file.display(),
            responses.len()
        );
        slaves.push(pty.slave);
        let lap_us = span_us + LAP_GAP_US;
        std::thread::spawn(move || {
            let now_us = || {
                let elapsed = (start.elapsed().as_secs_f64() * 1e6 * speed) as u64;
                first_us + if looped { elapsed % lap_us } else { elapsed }
            };
            answer_api(&pty.master, &responses, now_us);
        });
    }
    let _ = std::io::Write::flush(&mut std::io::stdout());
    let mut masters = Vec::new();
    let outcome = loop {
        match rx.recv() {
            Ok(Event::Done(master)) => {
                masters.push(master);
                if masters.len() == streams {
                    break Ok(true);
                }
            }
            Ok(Event::Failed(m)) => break Err(ServeError::System(m)),
            Ok(Event::Stop) | Err(_) => break Ok(false),
        }
    };
    if let Ok(true) = outcome {
        // End of the files: wait for the readers to take what is queued (Ctrl-C ends).
        while slaves.iter().any(queued) {
            if let Ok(Event::Stop) = rx.recv_timeout(Duration::from_millis(10)) {
                break;
            }
        }
    }
    remove(&links);
    outcome.map(|_| ())
}
