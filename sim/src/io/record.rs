//! Rerun recordings of a run: the static world once, then on the `sim_time` timeline the true
//! pose, each estimator's position with its 1-σ ellipse and trail, UWB ranges and fixes, the
//! radar point cloud and fix, and time series of errors, sensor rates, sensing power and the
//! nearest obstacle. docs/recording.md lists every entity, its colour and the size budget.
//!
//! The recorder takes plain data (points, covariances, small view structs), never the runner's
//! types, so it stays usable from any loop. Styles (colours, radii, draw order, series names)
//! are logged once as static data; per-sample logs carry only the changing geometry, which keeps
//! a 60 s run at maximum sensor rates well under 50 MB (docs/recording.md, "Size").
//!
//! Coordinates: world frame, metres, x right, y up (DESIGN.md, world file). The Rerun 2D view
//! draws y down, so the recorder logs a static mirror transform at [`MAP`] and everything
//! under it in true world coordinates: hovering a point shows its world coordinates.

use std::f64::consts::{PI, TAU};
use std::path::Path;
use std::time::Duration;

use crate::io::output::Placement;
use feel_sensors::{GroundTruth, Material, Moving, MovingShape, Scene};
use nalgebra::{Matrix2, Point2, Vector2};
use rerun::blueprint::{
    Blueprint, BlueprintActivation, BlueprintPanel, ContainerLike, Grid, Horizontal,
    SelectionPanel, Spatial2DView, TimePanel, TimeSeriesView, Vertical, components::PanelState,
};
use rerun::components::Radius;
use rerun::datatypes::Range2D;
use rerun::log::{ChunkBatcherConfig, LogMsg};
use rerun::{
    Arrows2D, Clear, Color, ComponentBatch, ComponentDescriptor, Ellipses2D, EntityPath,
    LineStrip2D, LineStrips2D, Points2D, RecordingStream, RecordingStreamBuilder,
    RecordingStreamError, Scalars, SeriesLines, StoreKind, Transform3D,
};

/// Rows of an entity per chunk of a file recording: 10 s of the 100 Hz poses, 7.9 s of the
/// 130 Hz radar's clouds.
const FILE_CHUNK_ROWS: u64 = 1024;

/// A recording to be saved to a file: each entity's rows cut into chunks by count alone, so
/// that two recordings of one run hold the same chunks. Rerun's default also cuts every
/// 200 ms of wall time, and at 2 MiB of an estimate of the rows' memory that varies with
/// what the SDK's threads hold at that moment; a file is read only when complete and needs
/// neither.
fn file_recording() -> RecordingStreamBuilder {
    RecordingStreamBuilder::new(APP_ID).batcher_config(ChunkBatcherConfig {
        flush_tick: Duration::MAX,
        flush_num_bytes: u64::MAX,
        flush_num_rows: FILE_CHUNK_ROWS,
        ..ChunkBatcherConfig::DEFAULT
    })
}

/// Application id of FEEL recordings (the viewer groups recordings by it).
pub const APP_ID: &str = "feel";
/// Name of the simulated-time timeline (a duration timeline).
pub const SIM_TIME: &str = "sim_time";
/// Root entity of everything drawn on the map (the 2D view).
pub const MAP: &str = "map";
/// Root entity of the time series (the plots).
pub const PLOTS: &str = "plots";
/// Viewer version recordings are written for (the SDK is pinned to it in Cargo.toml).
pub const VIEWER_INSTALL: &str = "python3 -m pip install rerun-sdk==0.36.3";

/// Trail points closer than this to the previous one are not added, m. 5 cm is a smooth line
/// on the 1.2 m curve radius of the race track and bounds a trail by distance, not time.
const TRAIL_SPACING_M: f64 = 0.05;
/// The full trail is re-logged this often, µs of simulated time; between two such logs only the
/// part since the last one is, so a trail costs O(n) per period instead of O(n) per point.
const TRAIL_CHECKPOINT_US: u64 = 2_000_000;
/// Vertices of a drawn 1-σ ellipse (the last closes it).
const ELLIPSE_VERTICES: usize = 48;
/// Azimuth half field of view of the AWR1843, rad (datasheet: ±60°; DESIGN.md sensor facts).
const RADAR_FOV_HALF_RAD: f64 = PI / 3.0;
/// Drawn length of the radar's field-of-view wedge, m (an indication of direction only).
const RADAR_FOV_DRAWN_M: f64 = 1.0;
/// Segments of the wedge's arc.
const RADAR_FOV_ARC_STEPS: usize = 12;
/// Doppler speed drawn at full colour, m/s: the vehicle's 4 km/h maximum (DESIGN.md speeds).
const DOPPLER_FULL_SCALE_MPS: f64 = 4.0 / 3.6;
/// SNR range mapped onto the radar point radius, dB (CFAR detections start a few dB up).
const SNR_RANGE_DB: (f64, f64) = (5.0, 30.0);
/// Radar point radius at the bottom and the top of [`SNR_RANGE_DB`], m.
const RADAR_POINT_RADIUS_M: (f64, f64) = (0.025, 0.06);

/// Why recording failed.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// `--spawn` found no `rerun` executable.
    #[error(
        "the Rerun viewer `rerun` is not on PATH; install the matching version with \
         `{VIEWER_INSTALL}` (or record with --rrd FILE and open it later)"
    )]
    ViewerMissing,
    /// The Rerun SDK refused (bad URL, file not writable, viewer did not start, ...).
    #[error("Rerun: {0}")]
    Stream(#[from] RecordingStreamError),
    /// Flushing to the file or viewer failed.
    #[error("Rerun: flushing the recording failed: {0}")]
    Flush(#[from] rerun::sink::SinkFlushError),
    /// The finished recording could not be moved into place.
    #[error("cannot place the recording at {path}: {source}")]
    Place {
        /// Where it was to go.
        path: std::path::PathBuf,
        /// Why not.
        source: std::io::Error,
    },
    /// A UWB range names an anchor the static world does not have.
    #[error("UWB range to anchor {anchor}, but the world has {count} anchors (0..{count})")]
    UnknownAnchor {
        /// Anchor index of the range.
        anchor: usize,
        /// Number of anchors given to [`Recorder::log_static_world`].
        count: usize,
    },
    /// The layout's messages were not as the SDK writes them (a different Rerun version).
    #[error("Rerun: cannot frame the map views of the layout: {0}")]
    Layout(&'static str),
    /// A position or covariance to draw is NaN or infinite (a diverged estimator).
    #[error("cannot draw {what}: it is not finite")]
    NonFinite {
        /// What was to be drawn.
        what: String,
    },
}

/// One UWB range of a sample, as the recorder draws it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RangeView {
    /// Index of the anchor in the world's anchor list.
    pub anchor: usize,
    /// Measured range, m.
    pub range_m: f64,
    /// Whether the path to the anchor is blocked (non-line-of-sight).
    pub nlos: bool,
}

/// One radar detection of a frame, as the recorder draws it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RadarPointView {
    /// Position in the radar frame (x forward, y left), m.
    pub position_m: Point2<f64>,
    /// Radial (Doppler) velocity, m/s, positive moving away from the radar.
    pub radial_mps: f64,
    /// Signal-to-noise ratio, dB.
    pub snr_db: f64,
    /// Whether the point is a multipath ghost (known to the simulator only).
    pub ghost: bool,
}

/// Draws a run into a Rerun recording (a file, a spawned viewer or a running one).
///
/// Call [`Recorder::log_static_world`] once, then per event [`Recorder::set_time`] followed by
/// the `log_*` calls of that instant, all from one thread (Rerun's time is per thread).
/// Log poses at most at 100 Hz and sensors on their sample events, never every physics tick.
pub struct Recorder {
    rec: RecordingStream,
    /// A file recording's temporary file and destination, until [`Recorder::flush`] puts it
    /// in place, so an interrupted or failed run never leaves half a recording there (nor
    /// replaces a whole one).
    file: Option<Placement>,
    /// The layout, until the world's size is known to frame its map views on
    /// ([`Recorder::log_static_world`]); sent unframed at [`Recorder::flush`] if it never is.
    layout: Option<Layout>,
    anchors: Vec<Point2<f64>>,
    t_us: u64,
    truth_trail: Trail,
    estimators: Vec<Estimator>,
}

/// A layout waiting to be sent: the blueprint and the blueprint paths of its 2-D map views.
struct Layout {
    blueprint: Blueprint,
    maps: Vec<EntityPath>,
}

/// Space around the world that a map view shows, m: the anchors' labels and the vehicle's
/// footprint at a wall stay inside.
const MAP_MARGIN_M: f64 = 0.6;

impl Layout {
    /// The layout that `root` builds around `maps`, its 2-D map views (each a
    /// [`ContainerLike::View`]), which are framed on the world when it is sent; the blueprint
    /// and selection panels start collapsed, the time panel as `time_panel` says.
    fn new(
        root: impl FnOnce(Vec<ContainerLike>) -> ContainerLike,
        maps: Vec<ContainerLike>,
        time_panel: TimePanel,
    ) -> Self {
        let paths = maps
            .iter()
            .filter_map(|view| match view {
                ContainerLike::View(view) => Some(view.blueprint_path()),
                _ => None,
            })
            .collect();
        let blueprint = Blueprint::new(root(maps))
            .with_blueprint_panel(BlueprintPanel::new().with_state(PanelState::Collapsed))
            .with_selection_panel(SelectionPanel::new().with_state(PanelState::Collapsed))
            .with_time_panel(time_panel);
        Self {
            blueprint,
            maps: paths,
        }
    }

    /// Sends the layout to `rec`, each map view framed on the world of `world_size_m` (width,
    /// height, m) with [`MAP_MARGIN_M`] around it, if given. Without bounds the viewer fits
    /// a 2-D view to all its data, and the radar's ghosts beyond the walls make that about
    /// twice the room.
    ///
    /// The SDK's blueprint builder sets visual bounds only on graph views, so the layout's
    /// messages are staged in memory, the bounds are logged into the same blueprint store as
    /// each view's `VisualBounds2D` property (the archetype the viewer reads for a 2-D
    /// view), and the whole is sent to `rec` with the layout's own activation.
    fn send(
        self,
        rec: &RecordingStream,
        world_size_m: Option<(f64, f64)>,
    ) -> Result<(), RecordError> {
        let Some((w, h)) = world_size_m else {
            return Ok(self.blueprint.send(rec, BlueprintActivation::default())?);
        };
        let (staging, staged) = RecordingStreamBuilder::new(APP_ID).memory()?;
        self.blueprint
            .send(&staging, BlueprintActivation::default())?;
        let mut msgs = staged.take();
        let store = msgs
            .iter()
            .map(LogMsg::store_id)
            .find(|id| id.kind() == StoreKind::Blueprint)
            .cloned()
            .ok_or(RecordError::Layout("no blueprint store"))?;
        let activation = msgs
            .iter()
            .position(|m| matches!(m, LogMsg::BlueprintActivationCommand(_)))
            .map(|i| msgs.remove(i))
            .and_then(|m| match m {
                LogMsg::BlueprintActivationCommand(cmd) => Some(cmd),
                _ => None,
            })
            .ok_or(RecordError::Layout("no blueprint activation"))?;
        msgs.retain(|m| m.store_id() == &store);
        let (properties, logged) = RecordingStreamBuilder::new(APP_ID)
            .recording_id(store.recording_id().clone())
            .blueprint()
            .memory()?;
        properties.set_time_sequence("blueprint", 0);
        // The map is mirrored (y up, see the module docs): world y ∈ [0, h] is [−h, 0] here.
        let m = MAP_MARGIN_M;
        let bounds = rerun::blueprint::components::VisualBounds2D(Range2D {
            x_range: [-m, w + m].into(),
            y_range: [-h - m, m].into(),
        });
        let batch = [bounds]
            .serialized(ComponentDescriptor {
                archetype: Some("rerun.blueprint.archetypes.VisualBounds2D".into()),
                component: "VisualBounds2D:range".into(),
                component_type: Some("rerun.blueprint.components.VisualBounds2D".into()),
            })
            .ok_or(RecordError::Layout("visual bounds"))?;
        for view in &self.maps {
            properties.log_serialized_batches(
                format!("{view}/VisualBounds2D"),
                false,
                [batch.clone()],
            )?;
        }
        msgs.extend(
            logged
                .take()
                .into_iter()
                .filter(|m| matches!(m, LogMsg::ArrowMsg(..))),
        );
        rec.send_blueprint(msgs, activation);
        Ok(())
    }
}

/// Per-estimator drawing state: colour, trail, whether its error series is styled yet.
struct Estimator {
    name: String,
    color: Color,
    trail: Trail,
    error_styled: bool,
}

/// A trail drawn as two strips: `past` (all points up to the last checkpoint, re-logged every
/// [`TRAIL_CHECKPOINT_US`]) and `recent` (the points since, logged as they come).
struct Trail {
    path: String,
    points: Vec<[f32; 2]>,
    recent_from: usize,
    checkpoint_us: Option<u64>,
}

impl Trail {
    fn new(rec: &RecordingStream, path: String, color: Color) -> Result<Self, RecordError> {
        for part in ["past", "recent"] {
            rec.log_static(
                format!("{path}/{part}"),
                &LineStrips2D::update_fields()
                    .with_colors([color])
                    .with_radii([Radius::new_ui_points(1.5)])
                    .with_draw_order(Layer::Trail.order()),
            )?;
        }
        Ok(Self {
            path,
            points: Vec::new(),
            recent_from: 0,
            checkpoint_us: None,
        })
    }

    /// Adds `p` (at `t_us`) unless it is within [`TRAIL_SPACING_M`] of the last point.
    fn push(
        &mut self,
        rec: &RecordingStream,
        t_us: u64,
        p: Point2<f64>,
    ) -> Result<(), RecordError> {
        let p = to_f32(p);
        if let Some(last) = self.points.last() {
            let d = f64::from(last[0] - p[0]).hypot(f64::from(last[1] - p[1]));
            if d < TRAIL_SPACING_M {
                return Ok(());
            }
        }
        self.points.push(p);
        if self
            .checkpoint_us
            .is_none_or(|c| t_us >= c + TRAIL_CHECKPOINT_US)
        {
            self.checkpoint(rec, t_us)
        } else {
            self.log_recent(rec)
        }
    }

    /// Logs the whole trail as `past` and restarts `recent` at its last point.
    fn checkpoint(&mut self, rec: &RecordingStream, t_us: u64) -> Result<(), RecordError> {
        rec.log(
            format!("{}/past", self.path),
            &LineStrips2D::new([LineStrip2D::from_iter(&self.points)]),
        )?;
        self.recent_from = self.points.len().saturating_sub(1);
        self.checkpoint_us = Some(t_us);
        self.log_recent(rec)
    }

    fn log_recent(&self, rec: &RecordingStream) -> Result<(), RecordError> {
        rec.log(
            format!("{}/recent", self.path),
            &LineStrips2D::new([LineStrip2D::from_iter(&self.points[self.recent_from..])]),
        )?;
        Ok(())
    }
}

/// Drawing layers, bottom to top (Rerun's 2D draw order).
#[derive(Clone, Copy)]
enum Layer {
    Grid,
    Values,
    World,
    Map,
    Track,
    RadarCloud,
    UwbRanges,
    Trail,
    Ellipse,
    Fix,
    Estimate,
    Truth,
}

impl Layer {
    fn order(self) -> f32 {
        f32::from(self as u8) * 10.0
    }
}

/// The outlines of `scene`'s segments and polygons (closed strips) and its circles, of the
/// materials `keep` accepts.
fn outlines(
    scene: &Scene,
    keep: impl Fn(Material) -> bool,
) -> (Vec<Vec<[f32; 2]>>, Vec<&feel_sensors::Circle>) {
    let mut strips: Vec<Vec<[f32; 2]>> = scene
        .segments
        .iter()
        .filter(|s| keep(s.material))
        .map(|s| vec![to_f32(s.a), to_f32(s.b)])
        .collect();
    strips.extend(scene.polygons.iter().filter(|p| keep(p.material)).map(|p| {
        p.points
            .iter()
            .chain(p.points.first())
            .map(|&q| to_f32(q))
            .collect()
    }));
    let circles = scene.circles.iter().filter(|c| keep(c.material)).collect();
    (strips, circles)
}

/// Logs `strips` under `PATH/outlines` and `circles` under `PATH/circles` (each only when
/// there are any), in `color`, lines of `radius`, drawn at `layer`.
fn log_outlines(
    rec: &RecordingStream,
    path: &str,
    (strips, circles): &(Vec<Vec<[f32; 2]>>, Vec<&feel_sensors::Circle>),
    color: Color,
    radius: Radius,
    layer: Layer,
) -> Result<(), RecordError> {
    if !strips.is_empty() {
        rec.log_static(
            format!("{path}/outlines"),
            &LineStrips2D::new(strips.iter().map(LineStrip2D::from_iter))
                .with_colors([color])
                .with_radii([radius])
                .with_draw_order(layer.order()),
        )?;
    }
    if !circles.is_empty() {
        rec.log_static(
            format!("{path}/circles"),
            &Ellipses2D::from_centers_and_half_sizes(
                circles.iter().map(|c| to_f32(c.center)),
                circles
                    .iter()
                    .map(|c| [c.radius_m as f32, c.radius_m as f32]),
            )
            .with_colors([color])
            .with_line_radii([radius])
            .with_draw_order(layer.order()),
        )?;
    }
    Ok(())
}

/// Colours (docs/recording.md lists them).
mod palette {
    use rerun::Color;
    use rerun::datatypes::Rgba32;

    const fn rgb(r: u8, g: u8, b: u8) -> Color {
        Color(Rgba32::from_rgb(r, g, b))
    }

    const fn rgba(r: u8, g: u8, b: u8, a: u8) -> Color {
        Color(Rgba32::from_unmultiplied_rgba(r, g, b, a))
    }

    pub const GRID: Color = rgba(255, 255, 255, 28);
    pub const TRACK: Color = rgba(200, 200, 200, 110);
    /// The map the vehicle holds, over the room as built.
    pub const MAP: Color = rgba(255, 255, 255, 150);
    pub const UNMAPPED: Color = rgb(255, 80, 80);
    pub const MOVER: Color = rgb(64, 224, 208);
    pub const MOVER_ROUTE: Color = rgba(64, 224, 208, 70);
    pub const ANCHOR: Color = rgb(255, 214, 0);
    pub const TRUTH: Color = rgb(245, 245, 245);
    pub const UWB_LOS: Color = rgba(255, 214, 0, 150);
    pub const UWB_NLOS: Color = rgb(255, 59, 48);
    pub const UWB_FIX: Color = rgb(255, 214, 0);
    pub const RADAR_FIX: Color = rgb(0, 200, 255);
    pub const RADAR_FOV: Color = rgba(0, 200, 255, 90);
    pub const GHOST: Color = rgb(255, 0, 220);
    /// Doppler colour map: approaching (negative), still, receding (positive).
    pub const APPROACHING: [u8; 3] = [59, 110, 255];
    pub const STILL: [u8; 3] = [230, 230, 230];
    pub const RECEDING: [u8; 3] = [255, 110, 40];
    /// Estimators in the order of DESIGN.md (`feel`, `imu_uwb`, `imu_radar`).
    pub const ESTIMATORS: [(&str, Color); 3] = [
        ("feel", rgb(0, 230, 118)),
        ("imu_uwb", rgb(255, 145, 0)),
        ("imu_radar", rgb(186, 104, 255)),
    ];
    /// For estimators beyond the three named ones, in order of first appearance.
    pub const MORE: [Color; 3] = [rgb(255, 82, 158), rgb(100, 221, 255), rgb(205, 220, 57)];
    pub const F_UWB: Color = ANCHOR;
    pub const F_RADAR: Color = RADAR_FIX;
    pub const POWER: Color = rgb(255, 120, 120);
    pub const NEAREST: Color = rgb(170, 170, 255);
    /// The radar match's pairs, and the pairs a fix needs.
    pub const MATCH_PAIRED: Color = RADAR_FIX;
    pub const MATCH_NEEDED: Color = rgba(255, 255, 255, 140);
}

/// Colour of a material's walls and obstacles.
fn material_color(material: Material) -> Color {
    match material {
        Material::Concrete => Color::from_rgb(158, 158, 158),
        Material::Drywall => Color::from_rgb(215, 196, 160),
        Material::Wood => Color::from_rgb(176, 112, 56),
        Material::Metal => Color::from_rgb(96, 150, 205),
        Material::Glass => Color::from_rgb(128, 222, 234),
        Material::Plant => Color::from_rgb(76, 160, 76),
        Material::Person => palette::MOVER,
    }
}

/// Entity name of a material.
fn material_name(material: Material) -> &'static str {
    match material {
        Material::Concrete => "concrete",
        Material::Drywall => "drywall",
        Material::Wood => "wood",
        Material::Metal => "metal",
        Material::Glass => "glass",
        Material::Plant => "plant",
        Material::Person => "person",
    }
}

fn to_f32(p: Point2<f64>) -> [f32; 2] {
    [p.x as f32, p.y as f32]
}

fn finite(what: impl FnOnce() -> String, values: &[f64]) -> Result<(), RecordError> {
    if values.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(RecordError::NonFinite { what: what() })
    }
}

/// Unit vector at angle `a`, rad, counter-clockwise from +x.
fn dir(a: f64) -> Vector2<f64> {
    Vector2::new(a.cos(), a.sin())
}

/// The closed outline of the 1-σ ellipse of `covariance` around `center`: the points `p` with
/// (p−c)ᵀ P⁻¹ (p−c) = 1. Semi-axes are √λ of the closed-form 2×2 symmetric eigenvalues
/// λ = (a+c)/2 ± √(((a−c)/2)² + b²), the major axis at ½·atan2(2b, a−c).
fn sigma_ellipse(center: Point2<f64>, covariance: &Matrix2<f64>) -> Vec<[f32; 2]> {
    let (a, c) = (covariance[(0, 0)], covariance[(1, 1)]);
    let b = 0.5 * (covariance[(0, 1)] + covariance[(1, 0)]);
    let mean = 0.5 * (a + c);
    let spread = (0.25 * (a - c) * (a - c) + b * b).sqrt();
    let major = (mean + spread).max(0.0).sqrt();
    let minor = (mean - spread).max(0.0).sqrt();
    let angle = 0.5 * (2.0 * b).atan2(a - c);
    let (u, v) = (dir(angle), dir(angle + PI / 2.0));
    (0..=ELLIPSE_VERTICES)
        .map(|k| {
            let t = TAU * k as f64 / ELLIPSE_VERTICES as f64;
            to_f32(center + u * (major * t.cos()) + v * (minor * t.sin()))
        })
        .collect()
}

/// Closed outline of a `length` × `width` box centred on `center`, heading `heading_rad`.
fn footprint(center: Point2<f64>, heading_rad: f64, (length, width): (f64, f64)) -> Vec<[f32; 2]> {
    let (fwd, left) = (
        dir(heading_rad) * (0.5 * length),
        dir(heading_rad + PI / 2.0) * (0.5 * width),
    );
    [fwd + left, -fwd + left, -fwd - left, fwd - left, fwd + left]
        .into_iter()
        .map(|c| to_f32(center + c))
        .collect()
}

/// Doppler colour: blue approaching, light grey still, orange receding, full at
/// [`DOPPLER_FULL_SCALE_MPS`].
fn doppler_color(radial_mps: f64) -> Color {
    let s = (radial_mps / DOPPLER_FULL_SCALE_MPS).clamp(-1.0, 1.0);
    let end = if s < 0.0 {
        palette::APPROACHING
    } else {
        palette::RECEDING
    };
    let w = s.abs();
    let mix =
        |i: usize| (f64::from(palette::STILL[i]) * (1.0 - w) + f64::from(end[i]) * w).round() as u8;
    Color::from_rgb(mix(0), mix(1), mix(2))
}

/// Radar point radius for `snr_db`, linear over [`SNR_RANGE_DB`], m.
fn snr_radius(snr_db: f64) -> f32 {
    let (lo, hi) = SNR_RANGE_DB;
    let s = ((snr_db - lo) / (hi - lo)).clamp(0.0, 1.0);
    let (r0, r1) = RADAR_POINT_RADIUS_M;
    (r0 + (r1 - r0) * s) as f32
}

impl Recorder {
    /// Records into the file `path` (`--rrd FILE`), written under a temporary name until
    /// [`Recorder::flush`].
    pub fn save(path: &Path) -> Result<Self, RecordError> {
        Self::placed(path, |temp| Self::new(file_recording().save(temp)?))
    }

    /// The recorder `start` makes over a file at the temporary name of `path`, renamed into
    /// place at [`Recorder::flush`].
    fn placed(
        path: &Path,
        start: impl FnOnce(&Path) -> Result<Self, RecordError>,
    ) -> Result<Self, RecordError> {
        let placement = Placement::begin(path);
        let mut recorder = start(placement.temp())?;
        recorder.file = Some(placement);
        Ok(recorder)
    }

    /// Starts a Rerun viewer (`rerun` on PATH, listening on 127.0.0.1 only) and streams to it
    /// (`--spawn`). When `rerun` is missing, the error says how to install it.
    pub fn spawn() -> Result<Self, RecordError> {
        let opts = rerun::SpawnOptions {
            extra_args: vec!["--bind".to_owned(), "127.0.0.1".to_owned()],
            ..rerun::SpawnOptions::default()
        };
        match RecordingStreamBuilder::new(APP_ID).spawn_opts(&opts) {
            Ok(rec) => Self::new(rec),
            Err(RecordingStreamError::SpawnViewer(
                rerun::SpawnError::ExecutableNotFoundInPath { .. },
            )) => Err(RecordError::ViewerMissing),
            Err(e) => Err(e.into()),
        }
    }

    /// Streams to a running viewer (`--connect [URL]`), by default
    /// `rerun+http://127.0.0.1:9876/proxy`.
    pub fn connect(url: Option<&str>) -> Result<Self, RecordError> {
        let builder = RecordingStreamBuilder::new(APP_ID);
        Self::new(match url {
            Some(url) => builder.connect_grpc_opts(url)?,
            None => builder.connect_grpc()?,
        })
    }

    /// Records into the file `path` with a layout of its own: one 2-D map view per `(title,
    /// entities)`, in a grid, each drawing the world (`map/world/**`) and those entities
    /// (paths below [`MAP`]) — for maps of places rather than runs (`feel anchors`).
    pub fn save_maps(path: &Path, views: &[(String, Vec<String>)]) -> Result<Self, RecordError> {
        let maps = views.iter().map(|(title, entities)| {
            let contents = std::iter::once(format!("+ /{MAP}/world/**"))
                .chain(entities.iter().map(|e| format!("+ /{MAP}/{e}")));
            Spatial2DView::new(title.as_str())
                .with_origin("/")
                .with_contents(contents)
                .into()
        });
        let layout = Layout::new(
            |maps| Grid::new(maps).into(),
            maps.collect(),
            TimePanel::new().with_state(PanelState::Hidden),
        );
        Self::placed(path, |temp| {
            Self::with_layout(file_recording().save(temp)?, layout)
        })
    }

    fn new(rec: RecordingStream) -> Result<Self, RecordError> {
        Self::with_layout(rec, Self::layout())
    }

    fn with_layout(rec: RecordingStream, layout: Layout) -> Result<Self, RecordError> {
        // Simulated time is the run's timeline; the wall clock at each log call would only
        // make two recordings of one run differ.
        rec.set_log_time_enabled(false);
        rec.log_static(MAP, &Transform3D::from_scale([1.0_f32, -1.0, 1.0]))?;
        let series = [
            ("rate/f_uwb", "f_uwb (Hz)", palette::F_UWB),
            ("rate/f_radar", "f_radar (Hz)", palette::F_RADAR),
            ("power/sensing", "sensing power (W)", palette::POWER),
            ("nearest/nearest", "nearest obstacle (m)", palette::NEAREST),
            ("match/paired", "pairs", palette::MATCH_PAIRED),
            ("match/needed", "needed for a fix", palette::MATCH_NEEDED),
        ];
        for (path, name, color) in series {
            rec.log_static(
                format!("{PLOTS}/{path}"),
                &SeriesLines::new().with_names([name]).with_colors([color]),
            )?;
        }
        let truth_trail = Trail::new(&rec, format!("{MAP}/truth/trail"), palette::TRUTH)?;
        Ok(Self {
            rec,
            file: None,
            layout: Some(layout),
            anchors: Vec::new(),
            t_us: 0,
            truth_trail,
            estimators: Vec::new(),
        })
    }

    /// The layout the viewer opens with: the map on the left, six plots stacked on the right.
    /// UWB and radar rates get a plot each: on one axis up to the radar's 130 Hz, a UWB step
    /// from 10 to 7 Hz (the paper's γ_u) is a few pixels.
    fn layout() -> Layout {
        let plot = |name: &str, path: &str| -> ContainerLike {
            TimeSeriesView::new(name)
                .with_origin(format!("/{PLOTS}/{path}"))
                .into()
        };
        let map = Spatial2DView::new("Map")
            .with_origin("/")
            .with_contents([format!("+ /{MAP}/**")])
            .into();
        let plots = Vertical::new([
            plot("Position error (m)", "error"),
            plot("UWB rate (Hz)", "rate/f_uwb"),
            plot("Radar rate (Hz)", "rate/f_radar"),
            plot("Sensing power (W)", "power"),
            plot("Nearest obstacle (m)", "nearest"),
            plot("Radar match (points paired)", "match"),
        ]);
        Layout::new(
            |mut maps| {
                maps.push(plots.into());
                Horizontal::new(maps).with_column_shares([3.0, 2.0]).into()
            },
            vec![map],
            TimePanel::new()
                .with_state(PanelState::Collapsed)
                .with_timeline(SIM_TIME),
        )
    }

    /// Logs the static world once: a 1 m grid over `world_size_m` (width, height, m), walls and
    /// obstacle outlines coloured by material, the UWB `anchors` (labelled A0, A1, ...) and
    /// the `track` polyline (repeat the first point to close it). Keeps the anchors for
    /// [`Self::log_uwb`].
    pub fn log_static_world(
        &mut self,
        scene: &Scene,
        anchors: &[Point2<f64>],
        track: &[Point2<f64>],
        world_size_m: (f64, f64),
    ) -> Result<(), RecordError> {
        if let Some(layout) = self.layout.take() {
            layout.send(&self.rec, Some(world_size_m))?;
        }
        let rec = &self.rec;
        let (w, h) = world_size_m;
        let columns = (0..=w.floor() as u32).map(|i| [[i as f32, 0.0], [i as f32, h as f32]]);
        let rows = (0..=h.floor() as u32).map(|j| [[0.0, j as f32], [w as f32, j as f32]]);
        rec.log_static(
            format!("{MAP}/world/grid"),
            &LineStrips2D::new(columns.chain(rows))
                .with_colors([palette::GRID])
                .with_radii([Radius::new_ui_points(0.5)])
                .with_draw_order(Layer::Grid.order()),
        )?;
        for material in Material::ALL {
            log_outlines(
                rec,
                &format!("{MAP}/world/{}", material_name(material)),
                &outlines(scene, |m| m == material),
                material_color(material),
                Radius::new_scene_units(0.04),
                Layer::World,
            )?;
        }
        rec.log_static(
            format!("{MAP}/world/anchors"),
            &Points2D::new(anchors.iter().map(|&a| to_f32(a)))
                .with_radii([0.12_f32])
                .with_colors([palette::ANCHOR])
                .with_labels((0..anchors.len()).map(|i| format!("A{i}")))
                .with_draw_order(Layer::Fix.order()),
        )?;
        rec.log_static(
            format!("{MAP}/world/track"),
            &LineStrips2D::new([LineStrip2D::from_iter(track.iter().map(|&p| to_f32(p)))])
                .with_colors([palette::TRACK])
                .with_radii([Radius::new_ui_points(1.0)])
                .with_draw_order(Layer::Track.order()),
        )?;
        self.anchors = anchors.to_vec();
        Ok(())
    }

    /// Logs the map the vehicle holds (`map`, the plan) over the room as built: thin light
    /// outlines, so that every wall or object the builders moved shows beside its drawn
    /// place; and a marker on each object the map lacks (`unmapped`, centres, m), labelled
    /// on hover.
    pub fn log_static_map(
        &mut self,
        map: &Scene,
        unmapped: &[Point2<f64>],
    ) -> Result<(), RecordError> {
        log_outlines(
            &self.rec,
            &format!("{MAP}/map"),
            &outlines(map, |_| true),
            palette::MAP,
            Radius::new_ui_points(1.0),
            Layer::Map,
        )?;
        if !unmapped.is_empty() {
            self.rec.log_static(
                format!("{MAP}/world/unmapped"),
                &Points2D::new(unmapped.iter().map(|&p| to_f32(p)))
                    .with_radii([Radius::new_ui_points(4.0)])
                    .with_colors([palette::UNMAPPED])
                    .with_labels(unmapped.iter().map(|_| "unmapped"))
                    // Shown on hover only: ten of them in view hid the anchors' range labels.
                    .with_show_labels(false)
                    .with_draw_order(Layer::Map.order()),
            )?;
        }
        Ok(())
    }

    /// Logs static coloured dots at `places` (m) under the map as `entity` (a path below
    /// [`MAP`]), each of `radius_m` and its colour (RGB) from `colors`, one per place, with
    /// optional labels (empty: none), drawn under the world's outlines (maps of a planned
    /// anchor layout, `feel anchors`).
    pub fn log_static_places(
        &mut self,
        entity: &str,
        places: &[Point2<f64>],
        colors: &[[u8; 3]],
        radius_m: f32,
        labels: &[String],
    ) -> Result<(), RecordError> {
        let mut points = Points2D::new(places.iter().map(|&p| to_f32(p)))
            .with_colors(colors.iter().map(|&[r, g, b]| Color::from_rgb(r, g, b)))
            .with_radii([radius_m])
            .with_draw_order(Layer::Values.order());
        if !labels.is_empty() {
            points = points.with_labels(labels.iter().map(String::as_str));
        }
        self.rec.log_static(format!("{MAP}/{entity}"), &points)?;
        Ok(())
    }

    /// Sets the simulated time of the following `log_*` calls, µs since the start of the run.
    pub fn set_time(&mut self, t_us: u64) {
        self.t_us = t_us;
        self.rec.set_time(SIM_TIME, Duration::from_micros(t_us));
    }

    /// Logs the movers' routes once, as faint polylines (each the line its walker follows,
    /// m; see [`crate::site::movers::Route::walked_line`]).
    pub fn log_mover_routes(&mut self, routes: &[Vec<Point2<f64>>]) -> Result<(), RecordError> {
        if routes.is_empty() {
            return Ok(());
        }
        self.rec.log_static(
            format!("{MAP}/movers/routes"),
            &LineStrips2D::new(
                routes
                    .iter()
                    .map(|r| LineStrip2D::from_iter(r.iter().map(|&p| to_f32(p)))),
            )
            .with_colors([palette::MOVER_ROUTE])
            .with_radii([Radius::new_ui_points(1.0)])
            .with_draw_order(Layer::Track.order()),
        )?;
        Ok(())
    }

    /// Logs where the movers are now: people as discs, carts as outlines.
    pub fn log_movers(&mut self, movers: &[Moving]) -> Result<(), RecordError> {
        let mut strips: Vec<Vec<[f32; 2]>> = Vec::new();
        let (mut centres, mut radii) = (Vec::new(), Vec::new());
        for mover in movers {
            match &mover.shape {
                MovingShape::Circle { center, radius_m } => {
                    centres.push(to_f32(*center));
                    radii.push([*radius_m as f32, *radius_m as f32]);
                }
                MovingShape::Polygon { points } => strips.push(
                    points
                        .iter()
                        .chain(points.first())
                        .map(|&p| to_f32(p))
                        .collect(),
                ),
            }
        }
        self.rec.log(
            format!("{MAP}/movers/people"),
            &Ellipses2D::from_centers_and_half_sizes(centres, radii)
                .with_colors([palette::MOVER])
                .with_line_radii([Radius::new_ui_points(2.0)])
                .with_draw_order(Layer::Truth.order()),
        )?;
        self.rec.log(
            format!("{MAP}/movers/carts"),
            &LineStrips2D::new(strips.iter().map(LineStrip2D::from_iter))
                .with_colors([palette::MOVER])
                .with_radii([Radius::new_ui_points(2.0)])
                .with_draw_order(Layer::Truth.order()),
        )?;
        Ok(())
    }

    /// Logs the true pose: the `footprint_m` (length, width, m) box centred on the reference
    /// point, a heading arrow, and the true trail.
    pub fn log_truth(
        &mut self,
        truth: &GroundTruth,
        footprint_m: (f64, f64),
    ) -> Result<(), RecordError> {
        let p = truth.position_m;
        finite(
            || "the true pose".to_owned(),
            &[p.x, p.y, truth.heading_rad],
        )?;
        let path = format!("{MAP}/truth");
        self.rec.log(
            format!("{path}/footprint"),
            &LineStrips2D::new([footprint(p, truth.heading_rad, footprint_m)])
                .with_colors([palette::TRUTH])
                .with_radii([Radius::new_ui_points(2.0)])
                .with_draw_order(Layer::Truth.order()),
        )?;
        let arrow = dir(truth.heading_rad) * (0.6 * footprint_m.0);
        self.rec.log(
            format!("{path}/heading"),
            &Arrows2D::from_vectors([[arrow.x as f32, arrow.y as f32]])
                .with_origins([to_f32(p)])
                .with_colors([palette::TRUTH])
                .with_radii([Radius::new_ui_points(2.0)])
                .with_draw_order(Layer::Truth.order()),
        )?;
        self.truth_trail.push(&self.rec, self.t_us, p)
    }

    /// Index of estimator `name`'s drawing state, created (and its styles logged) on first use.
    fn estimator(&mut self, name: &str) -> Result<usize, RecordError> {
        if let Some(i) = self.estimators.iter().position(|e| e.name == name) {
            return Ok(i);
        }
        let extra = self
            .estimators
            .len()
            .saturating_sub(palette::ESTIMATORS.len());
        let color = palette::ESTIMATORS
            .iter()
            .find(|(n, _)| *n == name)
            .map_or(palette::MORE[extra % palette::MORE.len()], |&(_, c)| c);
        let path = format!("{MAP}/estimates/{name}");
        self.rec.log_static(
            format!("{path}/position"),
            &Points2D::update_fields()
                .with_colors([color])
                .with_radii([0.06_f32])
                .with_draw_order(Layer::Estimate.order()),
        )?;
        self.rec.log_static(
            format!("{path}/sigma"),
            &LineStrips2D::update_fields()
                .with_colors([color])
                .with_radii([Radius::new_ui_points(1.5)])
                .with_draw_order(Layer::Ellipse.order()),
        )?;
        let trail = Trail::new(&self.rec, format!("{path}/trail"), color)?;
        self.estimators.push(Estimator {
            name: name.to_owned(),
            color,
            trail,
            error_styled: false,
        });
        Ok(self.estimators.len() - 1)
    }

    /// Logs estimator `name`'s position (m), its 1-σ ellipse from the 2×2 position
    /// `covariance` (m²) and its trail. Colours: feel green, imu_uwb orange, imu_radar violet.
    pub fn log_estimate(
        &mut self,
        name: &str,
        position: Point2<f64>,
        covariance: Matrix2<f64>,
    ) -> Result<(), RecordError> {
        finite(
            || format!("the estimate of {name}"),
            &[
                position.x,
                position.y,
                covariance[0],
                covariance[1],
                covariance[2],
                covariance[3],
            ],
        )?;
        let path = format!("{MAP}/estimates/{name}");
        self.rec.log(
            format!("{path}/position"),
            &Points2D::new([to_f32(position)]),
        )?;
        self.rec.log(
            format!("{path}/sigma"),
            &LineStrips2D::new([sigma_ellipse(position, &covariance)]),
        )?;
        let i = self.estimator(name)?;
        self.estimators[i]
            .trail
            .push(&self.rec, self.t_us, position)
    }

    /// Logs a UWB sample: per range a line from its anchor towards `position` (the vehicle's
    /// true position) of the measured length, so a range error shows as a gap or an overshoot
    /// at the vehicle; NLOS ranges red and labelled, others yellow; and the tag's `fix`
    /// (cleared when `None`).
    pub fn log_uwb(
        &self,
        position: Point2<f64>,
        fix: Option<Point2<f64>>,
        ranges: &[RangeView],
    ) -> Result<(), RecordError> {
        let path = format!("{MAP}/uwb");
        let mut strips = Vec::with_capacity(ranges.len());
        let mut colors = Vec::with_capacity(ranges.len());
        let mut labels = Vec::with_capacity(ranges.len());
        for r in ranges {
            let anchor = *self
                .anchors
                .get(r.anchor)
                .ok_or(RecordError::UnknownAnchor {
                    anchor: r.anchor,
                    count: self.anchors.len(),
                })?;
            let towards = (position - anchor)
                .try_normalize(f64::EPSILON)
                .unwrap_or_else(Vector2::x);
            strips.push([to_f32(anchor), to_f32(anchor + towards * r.range_m)]);
            colors.push(if r.nlos {
                palette::UWB_NLOS
            } else {
                palette::UWB_LOS
            });
            labels.push(if r.nlos {
                format!("A{} NLOS {:.2} m", r.anchor, r.range_m)
            } else {
                format!("A{} {:.2} m", r.anchor, r.range_m)
            });
        }
        self.rec.log(
            format!("{path}/ranges"),
            &LineStrips2D::new(strips)
                .with_colors(colors)
                .with_labels(labels)
                .with_radii([Radius::new_ui_points(1.5)])
                .with_draw_order(Layer::UwbRanges.order()),
        )?;
        self.log_fix(&format!("{path}/fix"), fix, palette::UWB_FIX, "uwb")
    }

    /// Logs (or clears, for `None`) a sensor's position fix at `path`.
    fn log_fix(
        &self,
        path: &str,
        fix: Option<Point2<f64>>,
        color: Color,
        label: &str,
    ) -> Result<(), RecordError> {
        match fix {
            Some(f) => self.rec.log(
                path,
                &Points2D::new([to_f32(f)])
                    .with_colors([color])
                    .with_radii([0.05_f32])
                    .with_labels([label])
                    .with_draw_order(Layer::Fix.order()),
            )?,
            None => self.rec.log(path, &Clear::flat())?,
        }
        Ok(())
    }

    /// Logs a radar frame taken at `position` (m) and `heading_rad` (the radar's pose in the
    /// world): the points in the world frame coloured by Doppler (blue approaching, grey still,
    /// orange receding) with radius growing with SNR, ghosts magenta, the ±60° field of view
    /// and the radar `fix` (cleared when `None`); and, with `pairs` = (paired, needed), how
    /// many points the map match paired in its last iteration against how many a fix needs,
    /// as two series of the "Radar match" plot.
    pub fn log_radar(
        &self,
        position: Point2<f64>,
        heading_rad: f64,
        points: &[RadarPointView],
        fix: Option<Point2<f64>>,
        pairs: Option<(u32, u32)>,
    ) -> Result<(), RecordError> {
        if let Some((paired, needed)) = pairs {
            for (series, value) in [("paired", paired), ("needed", needed)] {
                self.rec.log(
                    format!("{PLOTS}/match/{series}"),
                    &Scalars::single(f64::from(value)),
                )?;
            }
        }
        finite(
            || "the radar pose".to_owned(),
            &[position.x, position.y, heading_rad],
        )?;
        let path = format!("{MAP}/radar");
        let (c, s) = (heading_rad.cos(), heading_rad.sin());
        let world = |q: &RadarPointView| {
            let p = q.position_m;
            to_f32(position + Vector2::new(c * p.x - s * p.y, s * p.x + c * p.y))
        };
        let (ghosts, real): (Vec<_>, Vec<_>) = points.iter().partition(|q| q.ghost);
        self.rec.log(
            format!("{path}/points"),
            &Points2D::new(real.iter().map(|&q| world(q)))
                .with_colors(real.iter().map(|q| doppler_color(q.radial_mps)))
                .with_radii(real.iter().map(|q| snr_radius(q.snr_db)))
                .with_draw_order(Layer::RadarCloud.order()),
        )?;
        self.rec.log(
            format!("{path}/ghosts"),
            &Points2D::new(ghosts.iter().map(|&q| world(q)))
                .with_colors([palette::GHOST])
                .with_radii(ghosts.iter().map(|q| snr_radius(q.snr_db)))
                .with_draw_order(Layer::RadarCloud.order()),
        )?;
        let arc = (0..=RADAR_FOV_ARC_STEPS).map(|k| {
            let a = heading_rad - RADAR_FOV_HALF_RAD
                + 2.0 * RADAR_FOV_HALF_RAD * k as f64 / RADAR_FOV_ARC_STEPS as f64;
            to_f32(position + dir(a) * RADAR_FOV_DRAWN_M)
        });
        let wedge: Vec<[f32; 2]> = std::iter::once(to_f32(position))
            .chain(arc)
            .chain(std::iter::once(to_f32(position)))
            .collect();
        self.rec.log(
            format!("{path}/fov"),
            &LineStrips2D::new([wedge])
                .with_colors([palette::RADAR_FOV])
                .with_radii([Radius::new_ui_points(1.0)])
                .with_draw_order(Layer::Track.order()),
        )?;
        self.log_fix(&format!("{path}/fix"), fix, palette::RADAR_FIX, "radar")
    }

    /// Logs the time series: position error per estimator (name, m), the UWB and radar rates
    /// (Hz), the sensing power (W) and the distance to the nearest obstacle (m; not logged when
    /// `None`). Call at most at 100 Hz.
    pub fn log_scalars(
        &mut self,
        errors_m: &[(&str, f64)],
        f_uwb_hz: f64,
        f_radar_hz: f64,
        sensing_power_w: f64,
        nearest_m: Option<f64>,
    ) -> Result<(), RecordError> {
        for &(name, error) in errors_m {
            let i = self.estimator(name)?;
            let estimator = &mut self.estimators[i];
            let path = format!("{PLOTS}/error/{name}");
            if !estimator.error_styled {
                estimator.error_styled = true;
                let color = estimator.color;
                self.rec.log_static(
                    path.as_str(),
                    &SeriesLines::new().with_names([name]).with_colors([color]),
                )?;
            }
            self.rec.log(path, &Scalars::single(error))?;
        }
        let series = [
            ("rate/f_uwb", Some(f_uwb_hz)),
            ("rate/f_radar", Some(f_radar_hz)),
            ("power/sensing", Some(sensing_power_w)),
            ("nearest/nearest", nearest_m),
        ];
        for (path, value) in series {
            if let Some(v) = value {
                self.rec
                    .log(format!("{PLOTS}/{path}"), &Scalars::single(v))?;
            }
        }
        Ok(())
    }

    /// Waits until everything logged so far reached the file or viewer; a file recording is
    /// then renamed into place (so flush once, at the end).
    pub fn flush(&mut self) -> Result<(), RecordError> {
        if let Some(layout) = self.layout.take() {
            layout.send(&self.rec, None)?;
        }
        self.rec.flush_blocking()?;
        match self.file.take() {
            Some(mut placement) => placement.place().map_err(|source| RecordError::Place {
                path: placement.path().to_path_buf(),
                source,
            }),
            None => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The ellipse's vertices satisfy (p−c)ᵀ P⁻¹ (p−c) = 1, with P⁻¹ from the 2×2 adjugate.
    #[test]
    fn sigma_ellipse_lies_on_the_one_sigma_contour() {
        // Semi-axes 0.3 m and 0.1 m, major axis at 30°: P = R diag(0.09, 0.01) Rᵀ.
        let (ca, sa) = (30f64.to_radians().cos(), 30f64.to_radians().sin());
        let (l1, l2) = (0.09, 0.01);
        let p = Matrix2::new(
            l1 * ca * ca + l2 * sa * sa,
            (l1 - l2) * ca * sa,
            (l1 - l2) * ca * sa,
            l1 * sa * sa + l2 * ca * ca,
        );
        let det = p[(0, 0)] * p[(1, 1)] - p[(0, 1)] * p[(1, 0)];
        let inv = Matrix2::new(p[(1, 1)], -p[(0, 1)], -p[(1, 0)], p[(0, 0)]) / det;
        let c = Point2::new(2.0, 3.0);
        let pts = sigma_ellipse(c, &p);
        assert_eq!(pts.len(), ELLIPSE_VERTICES + 1);
        let mut max_r: f64 = 0.0;
        for q in &pts {
            let d = Vector2::new(f64::from(q[0]) - c.x, f64::from(q[1]) - c.y);
            let m = (d.transpose() * inv * d)[0];
            assert!((m - 1.0).abs() < 1e-4, "Mahalanobis² {m}");
            max_r = max_r.max(d.norm());
        }
        // The first vertex is the end of the major axis: 0.3 m along 30°.
        assert!((max_r - 0.3).abs() < 1e-6);
        assert!((f64::from(pts[0][0]) - (2.0 + 0.3 * ca)).abs() < 1e-6);
    }

    #[test]
    fn footprint_corners_span_length_and_width() {
        // Heading 90°: forward is +y, the 0.4 m length runs along y, the 0.3 m width along x.
        let f = footprint(Point2::new(1.0, 1.0), PI / 2.0, (0.4, 0.3));
        assert_eq!(f.first(), f.last());
        let xs: Vec<f32> = f.iter().map(|p| p[0]).collect();
        let ys: Vec<f32> = f.iter().map(|p| p[1]).collect();
        let span = |v: &[f32]| {
            v.iter().copied().fold(f32::MIN, f32::max) - v.iter().copied().fold(f32::MAX, f32::min)
        };
        assert!((span(&xs) - 0.3).abs() < 1e-6);
        assert!((span(&ys) - 0.4).abs() < 1e-6);
        // The first corner is front-left: front is +y, left of +y is −x.
        assert!((f[0][0] - 0.85).abs() < 1e-6 && (f[0][1] - 1.2).abs() < 1e-6);
    }

    #[test]
    fn doppler_colours_run_from_blue_through_grey_to_orange() {
        assert_eq!(doppler_color(-5.0), Color::from_rgb(59, 110, 255));
        assert_eq!(doppler_color(0.0), Color::from_rgb(230, 230, 230));
        assert_eq!(doppler_color(5.0), Color::from_rgb(255, 110, 40));
        // Half of 4 km/h receding: halfway from grey (230, 230, 230) to orange (255, 110, 40).
        let [r, g, b, a] = doppler_color(2.0 / 3.6).0.0.to_be_bytes();
        assert!((242..=243).contains(&r) && (169..=171).contains(&g) && (134..=136).contains(&b));
        assert_eq!(a, 255);
    }

    #[test]
    fn snr_radius_grows_linearly_between_the_limits() {
        assert_eq!(snr_radius(0.0), 0.025);
        assert_eq!(snr_radius(100.0), 0.06);
        assert!((snr_radius(17.5) - 0.0425).abs() < 1e-7);
    }
}
