//! `feel`: the FEEL simulator's command line. Thin: parsing, terminal output, exit codes;
//! the work is done in feel-sim.

mod calibrate;
mod progress;
#[cfg(unix)]
mod serve;

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;
use clap::{Parser, Subcommand};
use feel_sim::io::native::NativeWriter;
use feel_sim::io::output::{AtomicFile, SamplesWriter, TraceWriter};
use feel_sim::run::{self, Observer};
use feel_sim::site::as_built::AsBuilt;
use feel_sim::site::import::ros_map::{Region, UnknownAs};
use feel_sim::site::import::svg::MaterialMap;
use feel_sim::site::spec::MaterialSpec;
use feel_sim::study::batch::{self, BatchOptions, Shard};

/// `println!` to standard output, except that a reader who has gone (`feel check FILE | head`)
/// ends the program quietly, as the Unix tools do, instead of in a panic.
macro_rules! outln {
    ($($arg:tt)*) => {
        if writeln!(std::io::stdout(), $($arg)*).is_err() {
            std::process::exit(0)
        }
    };
}

/// `print!` to standard output, as [`outln!`].
macro_rules! out {
    ($($arg:tt)*) => {
        if write!(std::io::stdout(), $($arg)*).is_err() {
            std::process::exit(0)
        }
    };
}

/// FEEL simulator: energy-aware indoor-vehicle localization (IMU + UWB + radar, EKF, ASA).
///
/// With no command, runs the default scenario (E1, straight track, 4 km/h) and prints its
/// results table.
#[derive(Parser, Debug)]
#[command(name = "feel", version, about, long_about)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run one scenario headless and print its results table.
    Run(RunArgs),
    /// Validate a world or scenario file and print what it holds, and how the room is built:
    /// every deviation from the plan (DIN 18202 tolerances, furniture off its place) and every
    /// object the map lacks. A sweep or characterization file is checked as `feel sweep` loads
    /// it: its grid, runs, scenarios and budget.
    Check {
        /// A world (`worlds/*.ron`), scenario (`scenarios/*.ron`), sweep or characterization
        /// (`scenarios/sweeps/*.ron`) file.
        file: PathBuf,
        /// The site seed to build (default: the scenario's `as_built.site_seed`, or 0).
        #[arg(long, value_name = "SEED")]
        site: Option<u64>,
        /// List every parameter of a scenario with its origin, defaults included (without:
        /// only those a parameter file or the scenario sets).
        #[arg(long)]
        all: bool,
    },
    /// Run scenarios × seeds in parallel; write runs.csv, runs.jsonl, summary.csv/.md.
    ///
    /// Each job's seed comes from the scenario name and the seed index, so the rows are the
    /// same whatever --threads and however the batch is sharded. Finished jobs are kept
    /// (DIR/jobs/); --resume continues a killed batch.
    Batch(BatchArgs),
    /// Measure the simulator's speed: real-time factor, per-part breakdown, the same loop
    /// with rapier stepping the vehicle every step, and the bare physics loop over the same
    /// world (build with --release).
    Bench {
        /// Scenario to time (default: E2 straight at 4 km/h, three estimators, maximum rates).
        #[arg(default_value = "scenarios/e2-straight-high.ron")]
        scenario: PathBuf,
        /// Runs to take the median of.
        #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u16).range(1..))]
        repeats: u16,
    },
    /// Tune ASA: run a grid of ASA settings or fixed rates, write every point, the
    /// energy-vs-RMSE Pareto front (CSV, PNG) and the cheapest setting within the budget.
    ///
    /// With --characterize, FILE is a characterization (paper Fig. 5): RMSE and power
    /// against f_u and f_r at fixed rates, and γ_u, γ_r as a ready `asa:` block.
    Sweep {
        /// A sweep file (`scenarios/sweeps/*.ron`).
        file: PathBuf,
        /// FILE is a `Characterize(...)` file: reproduce Fig. 5 and derive γ_u, γ_r.
        #[arg(long)]
        characterize: bool,
        /// Output folder.
        #[arg(long, value_name = "DIR", default_value = "out/sweep")]
        out: PathBuf,
        /// Worker threads (0: one per core).
        #[arg(long, default_value_t = 0)]
        threads: usize,
        /// With --characterize: double the seeds until γ is resolved (every rate's 95 %
        /// interval of the paired RMSE change lies wholly below or wholly above the
        /// tolerance), or --max-seeds is reached. Not with --shard: each round's seeds
        /// depend on the results of the last.
        #[arg(long, requires = "characterize", conflicts_with = "shard")]
        until_resolved: bool,
        /// The cap of --until-resolved, seeds per scenario and rate.
        #[arg(
            long,
            default_value_t = 64,
            requires = "until_resolved",
            value_parser = clap::value_parser!(u32).range(1..)
        )]
        max_seeds: u32,
        /// Run only shard I of N (0 ≤ I < N) of the settings × scenarios × seeds, keeping
        /// each finished job in DIR/jobs/; join the shards' folders with `feel merge`.
        #[arg(long, value_name = "I/N")]
        shard: Option<Shard>,
        /// With --shard: continue the shard in --out, skipping the jobs finished there.
        #[arg(long, requires = "shard")]
        resume: bool,
    },
    /// Reproduce the paper's evaluation: DIR/report.md with Fig. 4a-c, 5, 6 and Table I,
    /// each beside the paper's numbers.
    Paper {
        /// Output folder.
        #[arg(long, value_name = "DIR", default_value = "out/paper")]
        out: PathBuf,
        /// Runs per scenario.
        #[arg(long, default_value_t = feel_sim::study::paper::DEFAULT_SEEDS)]
        seeds: u32,
        /// Worker threads (0: one per core).
        #[arg(long, default_value_t = 0)]
        threads: usize,
        /// Folder holding the paper's scenario files.
        #[arg(long, value_name = "DIR", default_value = "scenarios")]
        scenarios: PathBuf,
        /// Fig. 5: double the seeds until γ_u and γ_r are resolved (every rate's 95 %
        /// interval of the paired RMSE change wholly below or above 1 cm), or --max-seeds is
        /// reached.
        #[arg(long)]
        until_resolved: bool,
        /// The cap of --until-resolved, seeds per rate.
        #[arg(
            long,
            default_value_t = 64,
            requires = "until_resolved",
            value_parser = clap::value_parser!(u32).range(1..)
        )]
        max_seeds: u32,
    },
    /// Name the format of a capture (radar .dat, UWB lec or TLV log, IMU CSV, --samples CSV)
    /// and summarise it: records per frame, anchor or axis, time span, gaps, what was skipped.
    Inspect {
        /// The capture file (formats: docs/replay.md).
        file: PathBuf,
        /// Write the summary as JSON to FILE.
        #[arg(long, value_name = "FILE")]
        json: Option<PathBuf>,
    },
    /// Play the native files of DIR (`feel run --native DIR`) on pseudo-terminals, one per
    /// part (radar data port, UWB shell, IMU), paced by their own times; prints each pty's
    /// path and links it as DIR/radar.tty, DIR/uwb.tty, DIR/imu.tty. Ctrl-C ends.
    #[cfg(unix)]
    Serve {
        /// The folder `feel run --native` wrote.
        dir: PathBuf,
        /// Play X times faster than real time.
        #[arg(long, default_value_t = 1.0, value_name = "X")]
        speed: f64,
        /// Start again at the end of the files, until Ctrl-C.
        #[arg(long = "loop")]
        looped: bool,
    },
    /// Replay a capture (recorded files named by a manifest) through the estimators, ASA and
    /// the radar's localization; print the run's table and what each stream held.
    Replay(ReplayArgs),
    /// Turn a floor plan into a world file (docs/sites.md): walls and obstacles, no anchors.
    #[command(subcommand)]
    Import(ImportCommand),
    /// Plan UWB anchors (docs/sites.md, "Planning the anchors"): over the drivable area (or
    /// along a track) maps of GDOP, anchors in line of sight and the expected UWB position
    /// error, and a layout of --count anchors on the walls that minimizes its 95th percentile.
    ///
    /// Writes into --out: <layout>-error.png, -gdop.png, -los.png for the proposal
    /// (`planned`) and the world's own anchors (`world`, when it has three or more),
    /// maps.csv, anchors.rrd (Rerun builds) and a copy of the world file with the proposed
    /// anchors (or --world-out FILE); prints both layouts' measures.
    Anchors(AnchorsArgs),
    /// Merge the output folders of a sharded batch, sweep or characterization into one: a
    /// batch's runs.csv and summaries, or exactly the files the unsharded `feel sweep` writes.
    Merge {
        /// Where the merged outputs go (must not hold job files yet).
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        /// The shards' output folders.
        #[arg(required = true, value_name = "SHARD_DIR")]
        inputs: Vec<PathBuf>,
    },
    /// Fit the sensor models' parameters from captures of the real parts and write a
    /// parameter file (docs/replay.md, "Calibrating from a capture").
    Calibrate {
        #[command(subcommand)]
        sensor: calibrate::CalibrateCommand,
    },
}

#[derive(Subcommand, Debug)]
enum ImportCommand {
    /// A ROS map_server map: MAP.yaml and its PGM or PNG image; occupied cells become walls.
    RosMap {
        /// The map's YAML (it names the image, relative to the YAML's folder).
        map: PathBuf,
        /// The world file to write.
        #[arg(long, value_name = "FILE.ron")]
        out: PathBuf,
        /// Material of the walls outside every --region.
        #[arg(long, default_value = "Concrete")]
        material: MaterialSpec,
        /// A rectangle of the map frame (m) whose walls are of MATERIAL; repeatable.
        #[arg(long, value_name = "X0,Y0,X1,Y1=MATERIAL", allow_hyphen_values = true)]
        region: Vec<Region>,
        /// What cells neither free nor occupied become: occupied or free.
        #[arg(long, default_value = "occupied")]
        unknown: UnknownAs,
        /// Occupied groups of fewer cells are dropped as specks.
        #[arg(long, default_value_t = 4)]
        min_speck: usize,
        /// Free floor around the known cells, m.
        #[arg(long, default_value_t = 0.5)]
        margin: f64,
    },
    /// An SVG plan: lines, polylines, paths become walls; rects, polygons, circles obstacles.
    Svg {
        /// The drawing.
        plan: PathBuf,
        /// The world file to write.
        #[arg(long, value_name = "FILE.ron")]
        out: PathBuf,
        /// Metres per user unit (default: from the root's width with a unit and viewBox).
        #[arg(long, value_name = "M_PER_UNIT")]
        scale: Option<f64>,
        /// Material of what --material-map does not name.
        #[arg(long, default_value = "Concrete")]
        material: MaterialSpec,
        /// Classes and stroke colours to materials: '#ff0000=Metal,wall=Concrete'.
        #[arg(long, value_name = "KEY=MATERIAL,...", default_value = "")]
        material_map: MaterialMap,
        /// Free floor around the drawing, m.
        #[arg(long, default_value_t = 0.5)]
        margin: f64,
    },
}

#[derive(clap::Args, Debug)]
struct BatchArgs {
    /// Scenario files (`scenarios/*.ron`).
    #[arg(required = true)]
    scenarios: Vec<PathBuf>,
    /// Seeds per scenario.
    #[arg(long, default_value_t = 10)]
    seeds: u32,
    /// Run every scenario at N as-built sites (site seeds 0 .. N-1, the same run seeds at
    /// each), instead of at the scenario's own site; runs.csv's `site` column says which.
    #[arg(long, value_name = "N")]
    sites: Option<u32>,
    /// Worker threads (0: one per core).
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Output folder.
    #[arg(long, value_name = "DIR", default_value = "out/batch")]
    out: PathBuf,
    /// Run only shard I of N (0 ≤ I < N), e.g. from SLURM_ARRAY_TASK_ID or
    /// JOB_COMPLETION_INDEX; merge the shards' folders with `feel merge`.
    #[arg(long, value_name = "I/N")]
    shard: Option<Shard>,
    /// Continue the batch in --out: skip the jobs already finished there.
    #[arg(long)]
    resume: bool,
}

/// `feel anchors` (docs/sites.md, "Planning the anchors").
#[derive(clap::Args, Debug)]
struct AnchorsArgs {
    /// The world file (`worlds/*.ron`, or one `feel import` wrote; anchors not needed).
    world: PathBuf,
    /// Anchors to place, 3 to 8.
    #[arg(long, value_parser = clap::value_parser!(u8).range(3..=8))]
    count: u8,
    /// Evaluate along this scenario file's track instead of over the drivable area (only
    /// its `track` and `corner_radius_m` are read; the world is WORLD).
    #[arg(long, value_name = "SCENARIO.ron")]
    track: Option<PathBuf>,
    /// Output folder.
    #[arg(long, value_name = "DIR", default_value = "out/anchors")]
    out: PathBuf,
    /// Where to write the world file with the proposed anchors (default:
    /// DIR/<world>-planned.ron). Keep it beside the original when the world names a `map`.
    #[arg(long, value_name = "FILE.ron")]
    world_out: Option<PathBuf>,
    /// Grid spacing over the drivable area, m.
    #[arg(long, value_name = "M", default_value_t = feel_sim::study::anchors::GRID_M)]
    grid: f64,
    /// Spacing of the candidate positions along the walls, m.
    #[arg(long, value_name = "M", default_value_t = feel_sim::study::anchors::CANDIDATE_SPACING_M)]
    spacing: f64,
    /// Distance of the candidates from their wall, m.
    #[arg(long, value_name = "M", default_value_t = feel_sim::study::anchors::STANDOFF_M)]
    standoff: f64,
}

#[derive(clap::Args, Debug, Default)]
struct RunArgs {
    /// The scenario file (`scenarios/*.ron`).
    scenario: PathBuf,
    /// Seed for every random draw (overrides the scenario's `seed`).
    #[arg(long)]
    seed: Option<u64>,
    #[command(flatten)]
    out: OutputArgs,
}

#[derive(clap::Args, Debug)]
struct ReplayArgs {
    /// The capture manifest (`Capture(...)`, docs/replay.md).
    capture: PathBuf,
    /// Fuse as this scenario does: its estimators, ASA, calibration standstill and seed
    /// replace the manifest's.
    #[arg(long, value_name = "SCENARIO.ron")]
    fusion: Option<PathBuf>,
    #[command(flatten)]
    out: OutputArgs,
}

/// What a run or a replay writes besides its table.
#[derive(clap::Args, Debug, Default)]
struct OutputArgs {
    /// Write the run summary as JSON to FILE.
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
    /// Write one CSV row per 10 ms (truth, estimate, error, rates, power) to FILE.
    #[arg(long, value_name = "FILE.csv")]
    trace: Option<PathBuf>,
    /// Write every sensor sample the estimators saw as CSV files into DIR, and what the
    /// radar's map match did in each frame (radar_match.csv; docs/formats.md).
    #[arg(long, value_name = "DIR")]
    samples: Option<PathBuf>,
    /// Write the sensor streams as the parts would have sent them into DIR: radar.dat (TI
    /// mmWave UART), uwb.lec and uwb.tlv (DWM1001), imu_raw.csv (MPU6050 registers), with
    /// truth.csv and a capture.ron that replays them.
    #[arg(long, value_name = "DIR")]
    native: Option<PathBuf>,
    /// Save a Rerun recording to FILE (open it with `rerun FILE`).
    #[arg(long, value_name = "FILE")]
    rrd: Option<PathBuf>,
    /// Start a Rerun viewer and stream the run to it (`pip install rerun-sdk==0.36.3`).
    #[arg(long)]
    spawn: bool,
    /// Stream the run to a running Rerun viewer (default: the local viewer's address).
    #[arg(long, value_name = "URL", num_args = 0..=1, default_missing_value = "")]
    connect: Option<String>,
}

impl OutputArgs {
    /// Why the outputs cannot be written, found before a run rather than after it: a file's
    /// folder that does not exist, a file where a folder stands or a folder where a file
    /// stands, or two outputs at one place (one would overwrite the other).
    fn unwritable(&self) -> Option<String> {
        let files = [
            ("--json", &self.json),
            ("--trace", &self.trace),
            ("--rrd", &self.rrd),
        ];
        let dirs = [("--samples", &self.samples), ("--native", &self.native)];
        let given: Vec<(&str, &PathBuf, PathBuf)> = files
            .iter()
            .chain(&dirs)
            .filter_map(|(flag, p)| p.as_ref().map(|p| (*flag, p)))
            .map(|(flag, p)| {
                (
                    flag,
                    p,
                    std::path::absolute(p).unwrap_or_else(|_| p.clone()),
                )
            })
            .collect();
        for (i, (flag, path, place)) in given.iter().enumerate() {
            if let Some((other, ..)) = given[..i].iter().find(|(.., q)| q == place) {
                return Some(format!("{other} and {flag} both name {}", path.display()));
            }
        }
        for (flag, path) in files.iter().filter_map(|(f, p)| p.as_ref().map(|p| (f, p))) {
            if let Some(why) = file_unwritable(flag, path) {
                return Some(why);
            }
        }
        dirs.iter()
            .filter_map(|(f, p)| p.as_ref().map(|p| (f, p)))
            .find_map(|(flag, path)| dir_unwritable(flag, path))
    }
}

/// Why the output file `path` (given with `flag`) cannot be written, found before the work
/// that makes it: a folder stands there, or its folder does not exist.
fn file_unwritable(flag: &str, path: &Path) -> Option<String> {
    if path.is_dir() {
        return Some(format!("{flag} {}: a folder stands there", path.display()));
    }
    let folder = path.parent().filter(|d| !d.as_os_str().is_empty())?;
    (!folder.is_dir()).then(|| {
        format!(
            "{flag} {}: the folder {} does not exist",
            path.display(),
            folder.display()
        )
    })
}

/// Why the output folder `path` (given with `flag`) cannot be written, found before the work
/// that fills it: a file stands there.
fn dir_unwritable(flag: &str, path: &Path) -> Option<String> {
    (path.exists() && !path.is_dir()).then(|| {
        format!(
            "{flag} {}: a file stands there, not a folder",
            path.display()
        )
    })
}

/// Says `why` the input is bad; exit status 2.
fn bad_input(why: impl std::fmt::Display) -> ExitCode {
    eprintln!("error: {why}");
    ExitCode::from(2)
}

/// Whether `a` and `b` are one existing file (by their resolved paths).
fn same_file(a: &Path, b: &Path) -> bool {
    matches!((a.canonicalize(), b.canonicalize()), (Ok(a), Ok(b)) if a == b)
}

/// The scenario `feel` runs with no arguments.
const DEFAULT_SCENARIO: &str = "scenarios/e1-straight-high.ron";

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(err) => {
            let _ = err.print();
            return if err.use_stderr() {
                ExitCode::from(2)
            } else {
                ExitCode::SUCCESS
            };
        }
    };
    // `serve` waits for the signals itself, to remove its links.
    if !matches!(cli.command, Some(Command::Serve { .. })) {
        remove_unfinished_on_interrupt();
    }
    match cli.command {
        Some(Command::Run(args)) => run(&args),
        Some(Command::Check { file, site, all }) => check(&file, site, all),
        Some(Command::Batch(args)) => run_batch(&args),
        Some(Command::Merge { out, inputs }) => merge(&inputs, &out),
        Some(Command::Inspect { file, json }) => inspect(&file, json.as_deref()),
        #[cfg(unix)]
        Some(Command::Serve { dir, speed, looped }) => serve::serve(&dir, speed, looped),
        Some(Command::Calibrate { sensor }) => calibrate::calibrate(&sensor),
        Some(Command::Import(command)) => import(command),
        Some(Command::Anchors(args)) => anchors(&args),
        Some(Command::Replay(args)) => replay(&args),
        Some(Command::Bench { scenario, repeats }) => bench(&scenario, usize::from(repeats)),
        Some(Command::Sweep {
            file,
            characterize,
            out,
            threads,
            until_resolved,
            max_seeds,
            shard,
            resume,
        }) => sweep(
            &file,
            characterize,
            &out,
            threads,
            until_resolved.then_some(max_seeds),
            shard.map(|shard| BatchOptions {
                threads,
                out_dir: out.clone(),
                shard: Some(shard),
                resume,
            }),
        ),
        Some(Command::Paper {
            out,
            seeds,
            threads,
            scenarios,
            until_resolved,
            max_seeds,
        }) => paper(
            &out,
            seeds,
            if until_resolved { max_seeds } else { seeds },
            threads,
            &scenarios,
        ),
        None => run(&RunArgs {
            scenario: default_scenario(),
            ..RunArgs::default()
        }),
    }
}

/// On Ctrl-C or SIGTERM: the outputs still being written are removed (finished ones stay, and
/// a batch's finished jobs, for `--resume`), and the process exits with status 130.
fn remove_unfinished_on_interrupt() {
    let installed = ctrlc::set_handler(|| {
        eprintln!(
            "\ninterrupted: outputs not finished are removed (a batch goes on with --resume)"
        );
        feel_sim::io::output::remove_unfinished_and_exit(130);
    });
    if let Err(e) = installed {
        eprintln!("warning: an interrupted run may leave hidden .*.tmp files: {e}");
    }
}

/// The default scenario from the working directory, else from the source tree it was built in.
fn default_scenario() -> PathBuf {
    let here = PathBuf::from(DEFAULT_SCENARIO);
    if here.exists() {
        here
    } else {
        Path::new(env!("CARGO_MANIFEST_DIR")).join(DEFAULT_SCENARIO)
    }
}

fn check(file: &Path, site: Option<u64>, all: bool) -> ExitCode {
    let checked = match feel_sim::study::sweep::check_study_file(file) {
        Some(_) if site.is_some() || all => {
            return bad_input(format!(
                "{}: --site and --all apply to worlds and scenarios, not to a sweep or \
                 characterization file",
                file.display()
            ));
        }
        Some(study) => study.map_err(|e| e.to_string()),
        None => feel_sim::check_file(file, site, all).map_err(|e| e.to_string()),
    };
    match checked {
        Ok(summary) => {
            outln!("{summary}");
            ExitCode::SUCCESS
        }
        Err(err) => bad_input(err),
    }
}

/// `feel inspect`: exit 2 for an unreadable capture, 1 when the JSON cannot be written.
fn inspect(file: &Path, json: Option<&Path>) -> ExitCode {
    if let Some(why) = json.and_then(|path| file_unwritable("--json", path)) {
        return bad_input(why);
    }
    let found = match feel_capture::inspect::inspect_file(file) {
        Ok(found) => found,
        Err(err) => {
            eprintln!("error: {err}");
            return ExitCode::from(2);
        }
    };
    out!("{}", found.text);
    if let Some(path) = json {
        let written = serde_json::to_string_pretty(&found.json)
            .map_err(|e| e.to_string())
            .and_then(|text| {
                AtomicFile::write_all(path, format!("{text}\n").as_bytes())
                    .map_err(|e| e.to_string())
            });
        if let Err(err) = written {
            eprintln!("error: {err}");
            return ExitCode::from(1);
        }
    }
    ExitCode::SUCCESS
}

fn import(command: ImportCommand) -> ExitCode {
    use feel_sim::site::import::{ros_map, svg};
    let (ImportCommand::RosMap { out, .. } | ImportCommand::Svg { out, .. }) = &command;
    if let Some(why) = file_unwritable("--out", out) {
        return bad_input(why);
    }
    let (imported, out) = match command {
        ImportCommand::RosMap {
            map,
            out,
            material,
            region,
            unknown,
            min_speck,
            margin,
        } => {
            let options = ros_map::RosMapOptions {
                material,
                regions: region,
                unknown,
                min_speck_cells: min_speck,
                margin_m: margin,
            };
            (ros_map::import_ros_map(&map, &options), out)
        }
        ImportCommand::Svg {
            plan,
            out,
            scale,
            material,
            material_map,
            margin,
        } => {
            let options = svg::SvgOptions {
                scale_m_per_unit: scale,
                material,
                material_map,
                margin_m: margin,
            };
            (svg::import_svg(&plan, &options), out)
        }
    };
    let imported = match imported {
        Ok(i) => i,
        Err(err) => {
            eprintln!("error: {err}");
            return ExitCode::from(2);
        }
    };
    if let Some(input) = imported.inputs.iter().find(|p| same_file(p, &out)) {
        eprintln!(
            "error: --out {}: that is the input {}; give another path",
            out.display(),
            input.display()
        );
        return ExitCode::from(2);
    }
    if let Err(err) = AtomicFile::write_all(&out, imported.ron.as_bytes()) {
        eprintln!("error: {err}");
        return ExitCode::from(1);
    }
    for note in &imported.notes {
        outln!("{note}");
    }
    outln!("wrote {}", out.display());
    check(&out, None, false)
}

/// `feel anchors`: exit 2 for bad input (the files, the options), 1 when an output cannot
/// be written.
fn anchors(args: &AnchorsArgs) -> ExitCode {
    use feel_sim::study::anchors::{self as plan, Layout, Maps};
    if let Some(why) = dir_unwritable("--out", &args.out) {
        return bad_input(why);
    }
    for (name, value, least) in [
        ("--grid", args.grid, 0.05),
        ("--spacing", args.spacing, 0.05),
        ("--standoff", args.standoff, 0.0),
    ] {
        if !(value.is_finite() && value > least && value <= 10.0) {
            return bad_input(format!(
                "option `{name}`: value {value}: allowed: more than {least} m and at most 10 m"
            ));
        }
    }
    let world = match feel_sim::load_world(&args.world) {
        Ok(w) => w,
        Err(err) => return bad_input(err.to_string()),
    };
    if let Some(copy) = args
        .world_out
        .as_deref()
        .filter(|c| same_file(c, &args.world))
    {
        return bad_input(format!(
            "--world-out {}: that is the input world; give another path (its surveyed anchors would be replaced)",
            copy.display()
        ));
    }
    let track = match &args.track {
        Some(path) => match feel_sim::scenario::load_track(path) {
            Ok((track, _)) => {
                if let Some(p) = track.polyline().into_iter().find(|p| !world.contains(*p)) {
                    return bad_input(format!(
                        "{}: field `track`: the point ({:.3}, {:.3}) lies outside world \"{}\" ({}), [0, {}] × [0, {}] m",
                        path.display(),
                        p.x,
                        p.y,
                        world.name,
                        args.world.display(),
                        world.size_m.0,
                        world.size_m.1
                    ));
                }
                Some(track)
            }
            Err(err) => return bad_input(err.to_string()),
        },
        None => None,
    };
    let places = match &track {
        Some(t) => plan::track_places(t, plan::TRACK_STEP_M),
        None => match plan::drivable_area(&world, args.grid) {
            Ok(p) => p,
            Err(err) => return bad_input(format!("{}: {err}", args.world.display())),
        },
    };
    let scene = world.scene();
    let uwb = feel_sensors::uwb::Dwm1001Params::default();
    let candidates = plan::candidates(&world, args.standoff, args.spacing);
    let proposal = match plan::plan(&scene, &uwb, &candidates, &places, usize::from(args.count)) {
        Ok(p) => p,
        Err(err) => return bad_input(format!("{}: {err}", args.world.display())),
    };
    let over = if track.is_some() {
        "along the track"
    } else {
        "over the drivable area"
    };
    let mut layouts = vec![Layout {
        name: "planned".into(),
        maps: Maps::of(&scene, &uwb, &proposal.anchors, &places),
        anchors: proposal.anchors.clone(),
    }];
    if world.anchors.len() >= 3 {
        layouts.push(Layout {
            name: "world".into(),
            maps: Maps::of(&scene, &uwb, &world.anchors, &places),
            anchors: world.anchors.clone(),
        });
    }
    outln!(
        "world \"{}\": {} places {over}, {} candidate positions on the walls, {} layouts evaluated, {} improving swaps",
        world.name,
        places.points.len(),
        proposal.candidates,
        proposal.evaluations,
        proposal.swaps
    );
    out!("{}", plan::score_table(&layouts));
    let write = || -> anyhow::Result<Vec<PathBuf>> {
        std::fs::create_dir_all(&args.out)
            .with_context(|| format!("cannot make the folder {}", args.out.display()))?;
        let mut files = plan::write_figures(&args.out, &world, track.as_ref(), &places, &layouts)?;
        let csv = args.out.join("maps.csv");
        AtomicFile::write_all(&csv, plan::maps_csv(&places, &layouts).as_bytes())?;
        files.push(csv);
        #[cfg(feature = "rerun")]
        {
            let rrd = args.out.join("anchors.rrd");
            plan::write_recording(&rrd, &world, track.as_ref(), &places, &layouts)?;
            files.push(rrd);
        }
        let copy = args.world_out.clone().unwrap_or_else(|| {
            let stem = args.world.file_stem().unwrap_or_default().to_string_lossy();
            args.out.join(format!("{stem}-planned.ron"))
        });
        let text = std::fs::read_to_string(&args.world)
            .with_context(|| format!("cannot read {}", args.world.display()))?;
        let own = layouts.get(1).map_or_else(String::new, |l| {
            format!(" (the original anchors: {:.3} m)", l.maps.score().p95_m)
        });
        let comment = format!(
            "Planned by `feel anchors --count {}` {over}: expected UWB error p95 {:.3} m{own}",
            args.count, proposal.score.p95_m
        );
        AtomicFile::write_all(
            &copy,
            plan::with_anchors(&text, &proposal.anchors, &comment, &args.world)?.as_bytes(),
        )?;
        feel_sim::load_world(&copy)?;
        files.push(copy);
        Ok(files)
    };
    outln!("proposed anchors (m):");
    for (i, a) in proposal.anchors.iter().enumerate() {
        outln!("  A{i} ({:.3}, {:.3})", a.x, a.y);
    }
    match write() {
        Ok(files) => {
            for f in files {
                outln!("wrote {}", f.display());
            }
            ExitCode::SUCCESS
        }
        Err(err) => {
            eprintln!("error: {err:#}");
            ExitCode::from(1)
        }
    }
}

fn run(args: &RunArgs) -> ExitCode {
    let mut scenario = match feel_sim::load_scenario(&args.scenario) {
        Ok(s) => s,
        Err(err) => {
            eprintln!("error: {err}");
            return ExitCode::from(2);
        }
    };
    if let Some(seed) = args.seed {
        scenario.seed = seed;
    }
    if let Some(why) = args.out.unwritable() {
        return bad_input(why);
    }
    match run_loaded(&scenario, args) {
        Ok(code) => code,
        Err(err) => {
            eprintln!("error: {err:#}");
            ExitCode::from(1)
        }
    }
}

/// The observers `args` asks for: the trace, the samples and the recordings.
fn observers(args: &OutputArgs) -> anyhow::Result<Vec<Box<dyn Observer>>> {
    let mut out: Vec<Box<dyn Observer>> = Vec::new();
    if let Some(path) = &args.trace {
        out.push(Box::new(TraceWriter::create(path)?));
    }
    if let Some(dir) = &args.samples {
        out.push(Box::new(SamplesWriter::create(dir)?));
    }
    if let Some(dir) = &args.native {
        out.push(Box::new(NativeWriter::create(dir)?));
    }
    out.extend(recorders(args)?);
    Ok(out)
}

/// Writes `json` and a newline to `path`, when given.
fn write_json(path: Option<&Path>, json: serde_json::Result<String>) -> anyhow::Result<()> {
    if let Some(path) = path {
        let mut json = json?;
        json.push('\n');
        AtomicFile::write_all(path, json.as_bytes())?;
    }
    Ok(())
}

/// `feel replay`: exit 2 for a bad manifest or capture, 1 when the replay cannot be carried
/// out or its outputs written.
fn replay(args: &ReplayArgs) -> ExitCode {
    let loaded = args
        .fusion
        .as_deref()
        .map(feel_sim::load_scenario)
        .transpose()
        .and_then(|fusion| run::replay::load_capture(&args.capture, fusion.as_ref()));
    let capture = match loaded {
        Ok(c) => c,
        Err(err) => {
            eprintln!("error: {err}");
            return ExitCode::from(2);
        }
    };
    if let Some(why) = args.out.unwritable() {
        return bad_input(why);
    }
    let replayed = (|| -> anyhow::Result<()> {
        let mut boxed = observers(&args.out)?;
        let mut observers: Vec<&mut dyn Observer> = Vec::new();
        for o in &mut boxed {
            observers.push(o.as_mut());
        }
        let outcome = run::replay::replay(&capture, &mut observers, None)?;
        out!("{}", outcome.table());
        write_json(
            args.out.json.as_deref(),
            serde_json::to_string_pretty(&outcome),
        )
    })();
    match replayed {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {err:#}");
            ExitCode::from(1)
        }
    }
}

fn run_loaded(scenario: &feel_sim::Scenario, args: &RunArgs) -> anyhow::Result<ExitCode> {
    let mut boxed = observers(&args.out)?;
    let mut observers: Vec<&mut dyn Observer> = Vec::new();
    for o in &mut boxed {
        observers.push(o.as_mut());
    }
    let outcome = run::run(scenario, &mut observers)?;
    out!("{}", outcome.summary.table());
    write_json(
        args.out.json.as_deref(),
        serde_json::to_string_pretty(&outcome.summary),
    )?;
    Ok(match outcome.failure {
        Some(why) => {
            eprintln!("run failed: {why}");
            ExitCode::from(1)
        }
        None => ExitCode::SUCCESS,
    })
}

fn run_batch(args: &BatchArgs) -> ExitCode {
    if let Some(why) = dir_unwritable("--out", &args.out) {
        return bad_input(why);
    }
    let mut scenarios = Vec::with_capacity(args.scenarios.len());
    for path in &args.scenarios {
        match feel_sim::load_scenario(path) {
            Ok(s) => scenarios.push(s),
            Err(err) => {
                eprintln!("error: {err}");
                return ExitCode::from(2);
            }
        }
    }
    if args.sites.is_some()
        && let Some(plain) = scenarios.iter().find(|s| s.site.as_built.is_none())
    {
        eprintln!(
            "error: {}: as_built: None builds the room exactly to plan, so it has no sites to \
             vary: drop --sites or give the scenario an as_built",
            plain.path.display()
        );
        return ExitCode::from(2);
    }
    let named: Vec<(PathBuf, String)> = scenarios
        .iter()
        .map(|s| (s.path.clone(), s.name.clone()))
        .collect();
    let opts = BatchOptions {
        threads: args.threads,
        out_dir: args.out.clone(),
        shard: args.shard,
        resume: args.resume,
    };
    let outcome = batch::plan_jobs(&named, args.seeds, args.sites).and_then(|jobs| {
        batch::run_batch(&jobs, &opts, &progress::BatchProgress::stderr(), |job| {
            let template = scenarios
                .iter()
                .find(|s| s.name == job.scenario_name)
                .ok_or_else(|| format!("scenario {} not loaded", job.scenario_name))?;
            let mut scenario = match (job.site, template.site.as_built) {
                (Some(site_seed), Some(as_built)) => template
                    .rebuilt(Some(AsBuilt {
                        site_seed,
                        ..as_built
                    }))
                    .map_err(|e| format!("site {site_seed}: {e}"))?,
                _ => template.clone(),
            };
            scenario.seed = job.seed;
            run::run(&scenario, &mut [])
                .map(|o| o.summary)
                .map_err(|e| e.to_string())
        })
    });
    report_batch(outcome)
}

/// Merges shards: a batch's are reported as a batch, a sweep's or characterization's as the
/// unsharded study's text.
fn merge(inputs: &[PathBuf], out: &Path) -> ExitCode {
    if let Some(why) = dir_unwritable("--out", out) {
        return bad_input(why);
    }
    match batch::merge(inputs, out) {
        Ok(merged) => match &merged.study {
            Some(study) => report_sweep(
                feel_sim::study::sweep::write_merged(study, &merged, out),
                out,
            ),
            None => report_batch(Ok(merged.report)),
        },
        Err(err) => report_batch(Err(err)),
    }
}

/// Prints where a batch's outputs are and what is missing; the exit status says whether
/// every planned job has its result (0), some failed (1), or the input was bad (2).
fn report_batch(outcome: Result<batch::BatchReport, batch::BatchError>) -> ExitCode {
    report_jobs(outcome.map(|r| {
        let rows = format!("{} row(s) in runs.csv", r.rows);
        (r, rows)
    }))
}

/// [`report_batch`] of a sweep's or characterization's shard, which has no rows of its own.
fn report_study_shard(outcome: batch::BatchReport) -> ExitCode {
    report_jobs(Ok((outcome, "join the shards with `feel merge`".into())))
}

/// Prints a job store's report and `what` it wrote, or its error, with the exit status of
/// [`report_batch`].
fn report_jobs(outcome: Result<(batch::BatchReport, String), batch::BatchError>) -> ExitCode {
    match outcome {
        Ok((report, what)) => {
            outln!(
                "{}: {} job(s) planned, {} run now, {} already done, {what}",
                report.out_dir.display(),
                report.planned,
                report.ran,
                report.skipped,
            );
            for failure in &report.failed {
                eprintln!("failed: {}: {}", failure.job, failure.error);
            }
            for job in &report.missing {
                eprintln!("missing: {job}");
            }
            if report.is_complete() {
                ExitCode::SUCCESS
            } else {
                ExitCode::from(1)
            }
        }
        Err(err) => {
            eprintln!("error: {err}");
            ExitCode::from(if err.is_bad_input() { 2 } else { 1 })
        }
    }
}

fn bench(path: &Path, repeats: usize) -> ExitCode {
    let scenario = match feel_sim::load_scenario(path) {
        Ok(s) => s,
        Err(err) => {
            eprintln!("error: {err}");
            return ExitCode::from(2);
        }
    };
    if cfg!(debug_assertions) {
        eprintln!("note: a debug build; measure with `cargo run --release -- bench`");
    }
    let report = match feel_sim::study::bench::bench(&scenario, repeats) {
        Ok(r) => r,
        Err(err) => {
            eprintln!("error: {err}");
            return ExitCode::from(1);
        }
    };
    let p = &report.profile;
    let parts = [
        ("physics", p.physics_s),
        ("IMU", p.imu_s),
        ("UWB", p.uwb_s),
        ("radar", p.radar_s),
        ("fusion", p.fusion_s),
        ("bookkeeping", p.bookkeeping_s),
    ];
    let total: f64 = parts.iter().map(|(_, s)| s).sum();
    let sim_s = report.summary.sim_time_s;
    outln!(
        "{}: {:.2} s simulated, {} estimator(s), one thread",
        report.summary.scenario,
        sim_s,
        report.summary.estimators.len()
    );
    outln!(
        "whole loop     {:>8.0}x real time (median of {repeats})",
        report.realtime_factor
    );
    outln!(
        "every step     {:>8.0}x real time (physics_stepping: EveryStep, rapier steps the vehicle throughout)",
        report.every_step_realtime_factor
    );
    outln!(
        "bare physics   {:>8.0}x real time (rapier step over the same colliders)",
        report.bare_physics_realtime_factor
    );
    outln!(
        "ratio          {:>8.2} of the bare-physics rate",
        report.realtime_factor / report.bare_physics_realtime_factor
    );
    outln!("breakdown (profiled run, µs per simulated second):");
    for (name, seconds) in parts {
        outln!(
            "  {name:<12} {:>8.0} µs  {:>5.1} %",
            seconds / sim_s * 1e6,
            100.0 * seconds / total
        );
    }
    ExitCode::SUCCESS
}

/// `feel sweep`: the whole study, or with `shard` (the job store's options) only a shard's
/// jobs, reported as a batch shard.
fn sweep(
    file: &Path,
    characterize: bool,
    out: &Path,
    threads: usize,
    max_seeds: Option<u32>,
    shard: Option<BatchOptions>,
) -> ExitCode {
    use feel_sim::study::sweep;
    if let Some(why) = dir_unwritable("--out", out) {
        return bad_input(why);
    }
    if let Some(opts) = shard {
        let progress = progress::BatchProgress::stderr();
        let simulate = feel_sim::study::paper::simulate;
        let result = if characterize {
            sweep::load_characterize(file)
                .and_then(|spec| sweep::characterize_shard(&spec, file, &opts, &progress, simulate))
        } else {
            sweep::load_sweep(file)
                .and_then(|spec| sweep::run_sweep_shard(&spec, &opts, &progress, simulate))
        };
        return match result {
            Ok(report) => report_study_shard(report),
            Err(err) => report_sweep(Err(err), out),
        };
    }
    let result = if characterize {
        sweep::load_characterize(file)
            .and_then(|spec| {
                let spec = sweep::CharacterizeSpec {
                    max_seeds: max_seeds.unwrap_or(spec.seeds),
                    ..spec
                };
                sweep::characterize(&spec, out, threads, feel_sim::study::paper::simulate)
            })
            .map(|c| c.text())
    } else {
        sweep::load_sweep(file).and_then(|spec| {
            sweep::run_sweep(&spec, out, threads, feel_sim::study::paper::simulate)
                .map(|report| sweep::report_text(&spec, &report))
        })
    };
    report_sweep(result, out)
}

fn paper(
    out: &Path,
    seeds: u32,
    fig5_max_seeds: u32,
    threads: usize,
    scenarios: &Path,
) -> ExitCode {
    if let Some(why) = dir_unwritable("--out", out) {
        return bad_input(why);
    }
    let result = feel_sim::study::paper::paper(
        out,
        seeds,
        fig5_max_seeds,
        threads,
        scenarios,
        feel_sim::study::paper::simulate,
        feel_sim::study::paper::simulate_traced,
    )
    .map(|report| {
        let t = &report.table;
        format!(
            "Table I, FEEL row (simulated; paper: 4 km/h, 6.94 cm, 3.15 ms, 4.19 W):\n  \
             speed {:.1} km/h, max accuracy {:.2} cm, mean latency {:.2} ms, power {:.2} W\n\
             {}\nreport: {}",
            t.speed_kmh,
            t.max_accuracy_m * 100.0,
            t.latency_ms,
            t.power_w,
            report.characterization.text(),
            report.report.display()
        )
    });
    report_sweep(result, out)
}

/// Prints a sweep's or the paper's text, or its error: exit 2 for bad input, 1 for a run
/// that failed.
fn report_sweep(
    result: Result<String, feel_sim::study::sweep::SweepError>,
    out: &Path,
) -> ExitCode {
    match result {
        Ok(text) => {
            outln!("{text}");
            outln!("outputs in {}", out.display());
            ExitCode::SUCCESS
        }
        Err(err) => {
            eprintln!("error: {err}");
            ExitCode::from(if err.is_bad_input() { 2 } else { 1 })
        }
    }
}

/// The Rerun recordings `--rrd`, `--spawn` and `--connect` ask for.
#[cfg(feature = "rerun")]
fn recorders(args: &OutputArgs) -> anyhow::Result<Vec<Box<dyn Observer>>> {
    use feel_sim::io::record::Recorder;
    use feel_sim::io::recording::RecordingObserver;
    let mut out: Vec<Box<dyn Observer>> = Vec::new();
    if let Some(path) = &args.rrd {
        out.push(Box::new(RecordingObserver::new(Recorder::save(path)?)));
    }
    if args.spawn {
        out.push(Box::new(RecordingObserver::new(Recorder::spawn()?)));
    }
    if let Some(url) = &args.connect {
        let url = (!url.is_empty()).then_some(url.as_str());
        out.push(Box::new(RecordingObserver::new(Recorder::connect(url)?)));
    }
    Ok(out)
}

/// Without the `rerun` feature, asking for a recording is an error that says how to get one.
#[cfg(not(feature = "rerun"))]
fn recorders(args: &OutputArgs) -> anyhow::Result<Vec<Box<dyn Observer>>> {
    if args.rrd.is_some() || args.spawn || args.connect.is_some() {
        anyhow::bail!("this build has no Rerun support: rebuild with the default `rerun` feature");
    }
    Ok(Vec::new())
}
