//! The parts' and the estimators' parameters of a scenario (docs/formats.md "Parameters"):
//! `sensors:` overrides any field of [`SensorParams`], from a shared parameter file and
//! inline (inline fields take precedence), beside the fixed rates; `fusion:` any field of the
//! EKF's [`EkfParams`]. Each value keeps its origin for `feel check`.

use std::path::{Path, PathBuf};

use feel_fusion::{
    ControlInput, EkfParams, FusionError, MeasurementNoise, MeasurementPolicy, ProcessNoise,
};
use feel_sensors::SensorError;
use feel_sensors::imu::Mpu6050Params;
use feel_sensors::power::PowerModel;
use feel_sensors::radar::{Awr1843Params, RadarMount, RadarProcessingParams};
use feel_sensors::uwb::Dwm1001Params;
use nalgebra::{Vector2, Vector4};
use ron::value::RawValue;
use serde::{Deserialize, Serialize};

use super::overlay::{Layer, Node, Rejected, Setting, overlay, read_value};
use crate::error::{LoadError, read_text, readable};

/// The parts' parameters a run is built with: one section per part, named as in the
/// scenario's `sensors:` and in a parameter file. `Default`: each part's datasheet defaults
/// (see the parameter types). A new section is a field here (and a line in
/// [`SensorParams::validate`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorParams {
    /// The IMU.
    pub imu: Mpu6050Params,
    /// UWB ranging and the tag's location engine.
    pub uwb: Dwm1001Params,
    /// The radar (the part).
    pub radar: Awr1843Params,
    /// The radar's pose on the vehicle: calibrated, and the σ of its installation.
    pub mount: RadarMount,
    /// The radar's localization on the host (what our processing chooses).
    pub radar_processing: RadarProcessingParams,
    /// Sensing power against rates.
    pub power: PowerModel,
}

impl SensorParams {
    /// Checks every section; the error names the section and its first bad field.
    pub fn validate(&self) -> Result<(), (&'static str, SensorError)> {
        self.imu.validate().map_err(|e| ("imu", e))?;
        self.uwb.validate().map_err(|e| ("uwb", e))?;
        self.radar.validate().map_err(|e| ("radar", e))?;
        self.mount.validate().map_err(|e| ("mount", e))?;
        self.radar_processing
            .validate()
            .map_err(|e| ("radar_processing", e))?;
        self.power.validate().map_err(|e| ("power", e))
    }
}

/// The effective parameters of a scenario and where each came from.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Parameters {
    /// The parts.
    pub sensors: SensorParams,
    /// The estimators' EKF (every estimator of the run shares it).
    pub ekf: EkfParams<f64>,
    /// Every field of both, in order (`sensors.…`, then `fusion.…`), with its origin.
    pub settings: Vec<Setting>,
}

/// The fixed rates a scenario's `sensors:` gives (`None`: not given).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct Rates {
    pub uwb_hz: Option<f64>,
    pub radar_hz: Option<f64>,
}

/// The file-format view of [`EkfParams`] (feel-fusion knows no serde): the same fields, with
/// vectors written as tuples, `q_diag: (2.31e-3, 0.6e-3, 0.32e-3, 0.65e-3)`.
#[derive(Serialize, Deserialize)]
#[serde(remote = "EkfParams<f64>", deny_unknown_fields)]
struct EkfSpec {
    #[serde(with = "vector4")]
    q_diag: Vector4<f64>,
    #[serde(with = "vector2")]
    alpha: Vector2<f64>,
    #[serde(with = "vector2")]
    beta: Vector2<f64>,
    #[serde(with = "vector4")]
    r_diag: Vector4<f64>,
    #[serde(with = "vector4")]
    p0_diag: Vector4<f64>,
    #[serde(with = "ControlInputSpec")]
    control: ControlInput,
    #[serde(with = "ProcessNoiseSpec")]
    process_noise: ProcessNoise,
    #[serde(with = "MeasurementPolicySpec")]
    measurement: MeasurementPolicy,
    #[serde(with = "MeasurementNoiseSpec")]
    measurement_noise: MeasurementNoise,
    gate_chi2: f64,
}

#[derive(Serialize, Deserialize)]
#[serde(remote = "ControlInput")]
enum ControlInputSpec {
    World,
    PaperLiteral,
}

#[derive(Serialize, Deserialize)]
#[serde(remote = "ProcessNoise")]
enum ProcessNoiseSpec {
    State,
    ThroughControl,
}

#[derive(Serialize, Deserialize)]
#[serde(remote = "MeasurementPolicy", deny_unknown_fields)]
enum MeasurementPolicySpec {
    Fresh,
    Carried {
        uwb_max_age_us: u64,
        radar_max_age_us: u64,
    },
}

#[derive(Serialize, Deserialize)]
#[serde(remote = "MeasurementNoise")]
enum MeasurementNoiseSpec {
    FromFixes,
    Fixed,
}

/// `(x, y, z, w)` for a `Vector4`.
mod vector4 {
    use nalgebra::Vector4;
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    pub fn serialize<S: Serializer>(v: &Vector4<f64>, s: S) -> Result<S::Ok, S::Error> {
        (v.x, v.y, v.z, v.w).serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vector4<f64>, D::Error> {
        let (x, y, z, w) = Deserialize::deserialize(d)?;
        Ok(Vector4::new(x, y, z, w))
    }
}

/// `(x, y)` for a `Vector2`.
mod vector2 {
    use nalgebra::Vector2;
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    pub fn serialize<S: Serializer>(v: &Vector2<f64>, s: S) -> Result<S::Ok, S::Error> {
        (v.x, v.y).serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vector2<f64>, D::Error> {
        let (x, y) = Deserialize::deserialize(d)?;
        Ok(Vector2::new(x, y))
    }
}

/// [`EkfParams`] as serde sees it, through [`EkfSpec`].
#[derive(Serialize, Deserialize)]
#[serde(transparent)]
struct Fusion(#[serde(with = "EkfSpec")] EkfParams<f64>);

/// What a parameter file's errors are reported under in the scenario.
const FILE_FIELD: &str = "sensors.file";

/// The parameters and fixed rates of the scenario at `path` (whole text `text`) from its
/// `sensors:` and `fusion:` values as written (`None`: not given).
pub(crate) fn load(
    path: &Path,
    text: &str,
    sensors: Option<&RawValue>,
    fusion: Option<&RawValue>,
) -> Result<(Rates, Parameters), LoadError> {
    let mut rates = Rates::default();
    let mut file = None;
    let mut inline = None;
    if let Some(raw) = sensors {
        let mut layer = in_scenario(path, text, "sensors", raw);
        // Before `file` and the rates are taken out, which would leave a first copy behind
        // to be reported as an unknown field.
        if let Some((key, field)) = layer.node.duplicate("") {
            return Err(layer.error(key, &field, "given twice"));
        }
        if let Ok(written) = read_value::<String>(layer.node.text) {
            file = Some(read_parameter_file(path, &written)?);
        } else if layer.node.fields.is_none() {
            return Err(layer.error(
                layer.node.text,
                "",
                format_args!(
                    "value {}: allowed: a parameter file (\"../hardware/my-aiv.ron\") or \
                     (file: \"...\", imu: (...), uwb: (...), radar: (...), ...)",
                    layer.node.text
                ),
            ));
        } else {
            if let Some(f) = layer.node.take("file") {
                let written = read_value::<String>(f.text).map_err(|_| {
                    layer.error(
                        f.text,
                        "file",
                        format_args!("value {}: allowed: a file path in quotes", f.text),
                    )
                })?;
                file = Some(read_parameter_file(path, &written)?);
            }
            rates.uwb_hz = take_rate(&mut layer, "uwb")?;
            rates.radar_hz = take_rate(&mut layer, "radar")?;
            inline = Some(layer);
        }
    }
    let mut layers = Vec::new();
    if let Some((resolved, file_text)) = &file {
        layers.push(parameter_file_layer(path, resolved, file_text)?);
    }
    layers.extend(inline);
    let (sensor_params, mut settings) = overlay(
        &SensorParams::default(),
        "sensors",
        &layers,
        |p: &SensorParams| {
            p.validate().map_err(|(section, e)| {
                let SensorError::InvalidParameter {
                    field,
                    value,
                    allowed,
                    ..
                } = e;
                Rejected {
                    field: format!("{section}.{field}"),
                    value: readable(value),
                    allowed: allowed.to_owned(),
                }
            })
        },
        path,
    )?;
    let fusion_layers: Vec<Layer<'_>> = fusion
        .map(|raw| in_scenario(path, text, "fusion", raw))
        .into_iter()
        .collect();
    let (Fusion(ekf), fusion_settings) = overlay(
        &Fusion(EkfParams::default()),
        "fusion",
        &fusion_layers,
        |f: &Fusion| match f.0.validate() {
            Err(FusionError::InvalidParameter {
                field,
                value,
                allowed,
            }) => Err(Rejected {
                field: field.strip_prefix("ekf.").unwrap_or(field).to_owned(),
                value: readable(value),
                allowed: allowed.to_owned(),
            }),
            _ => Ok(()),
        },
        path,
    )?;
    settings.extend(fusion_settings);
    Ok((
        rates,
        Parameters {
            sensors: sensor_params,
            ekf,
            settings,
        },
    ))
}

/// The value `raw` of the scenario's field `root` as a layer.
fn in_scenario<'a>(path: &'a Path, text: &'a str, root: &'a str, raw: &'a RawValue) -> Layer<'a> {
    Layer {
        path,
        text,
        node: Node::parse(raw.get_ron()),
        root,
        named_by: None,
    }
}

/// The parameter file `written` (relative to the scenario at `scenario`): its resolved path
/// and text.
fn read_parameter_file(scenario: &Path, written: &str) -> Result<(PathBuf, String), LoadError> {
    let resolved = scenario
        .parent()
        .map_or_else(|| PathBuf::from(written), |dir| dir.join(written));
    let text = read_text(&resolved).map_err(|e| LoadError::Inside {
        path: scenario.to_path_buf(),
        field: FILE_FIELD.to_owned(),
        inner: Box::new(e),
    })?;
    Ok((resolved, text))
}

/// The parameter file at `resolved` (text `text`), named by the scenario at `scenario`, as a
/// layer; a syntax error, or a value other than `(section: (...), ...)`, is an error of both.
fn parameter_file_layer<'a>(
    scenario: &'a Path,
    resolved: &'a Path,
    text: &'a str,
) -> Result<Layer<'a>, LoadError> {
    let mut layer = Layer {
        path: resolved,
        text,
        node: Node::parse(""),
        root: "",
        named_by: Some((scenario, FILE_FIELD)),
    };
    let root = RawValue::from_ron(text).map_err(|e| {
        layer.wrap(LoadError::Parse {
            path: resolved.to_path_buf(),
            line: e.span.start.line,
            column: e.span.start.col,
            message: e.code.to_string(),
        })
    })?;
    layer.node = Node::parse(root.get_ron());
    if layer.node.fields.is_none() {
        return Err(layer.error(
            layer.node.text,
            "",
            "allowed: a parameter file of the form (imu: (...), uwb: (...), radar: (...), ...)",
        ));
    }
    Ok(layer)
}

/// Removes `rate_hz` from the section `part` of the scenario's `sensors:` and reads it.
fn take_rate(layer: &mut Layer<'_>, part: &str) -> Result<Option<f64>, LoadError> {
    let Some(rate) = layer
        .node
        .fields
        .as_mut()
        .and_then(|f| f.iter_mut().rev().find(|(k, _)| *k == part))
        .and_then(|(_, section)| section.take("rate_hz"))
    else {
        return Ok(None);
    };
    read_value::<f64>(rate.text)
        .map(Some)
        .map_err(|e| layer.error(rate.text, &format!("{part}.rate_hz"), e))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::overlay::Origin;

    const SCENARIO: &str = "s.ron";

    /// The two fields of a test's text, as written.
    #[derive(Deserialize)]
    struct Both<'a> {
        #[serde(borrow)]
        sensors: &'a RawValue,
        #[serde(borrow)]
        fusion: &'a RawValue,
    }

    /// `load` of a scenario text whose `sensors:` and `fusion:` are `sensors` and `fusion`
    /// (RON values as written; `None`: left out).
    fn load_text(
        sensors: Option<&str>,
        fusion: Option<&str>,
    ) -> Result<(Rates, Parameters), LoadError> {
        let text = format!(
            "(\nsensors: {},\nfusion: {},\n)",
            sensors.unwrap_or("()"),
            fusion.unwrap_or("()")
        );
        let both: Both<'_> = ron::from_str(&text).unwrap();
        load(
            Path::new(SCENARIO),
            &text,
            sensors.map(|_| both.sensors),
            fusion.map(|_| both.fusion),
        )
    }

    #[test]
    fn without_overrides_every_value_is_the_default_exactly() {
        // The defaults go through RON text and back: every f64 must survive bit for bit (the
        // golden outputs of scenarios without overrides depend on it).
        let (rates, p) = load_text(None, None).unwrap();
        assert_eq!(rates, Rates::default());
        assert_eq!(p.sensors, SensorParams::default());
        assert_eq!(p.ekf, EkfParams::default());
        assert!(p.settings.iter().all(|s| s.origin == Origin::Default));
        // And with every section given but empty.
        let (_, q) = load_text(
            Some("(imu: (), uwb: (rate_hz: 5.0), radar: (), radar_processing: (), power: ())"),
            Some("()"),
        )
        .unwrap();
        assert_eq!((q.sensors, q.ekf), (p.sensors, p.ekf));
    }

    #[test]
    fn an_override_changes_its_field_only_and_records_its_place() {
        let (rates, p) = load_text(
            Some("(uwb: (rate_hz: 8.0, sigma_los_m: 0.2), imu: (gyro_range: Dps500))"),
            Some("(q_diag: (1e-3, 2e-3, 3e-3, 4e-3), measurement: Fresh)"),
        )
        .unwrap();
        assert_eq!(rates.uwb_hz, Some(8.0));
        let d = SensorParams::default();
        let expected = SensorParams {
            uwb: Dwm1001Params {
                sigma_los_m: 0.2,
                ..d.uwb
            },
            imu: Mpu6050Params {
                gyro_range: feel_sensors::imu::GyroRange::Dps500,
                ..d.imu
            },
            ..d
        };
        assert_eq!(p.sensors, expected);
        assert_eq!(p.ekf.q_diag, Vector4::new(1e-3, 2e-3, 3e-3, 4e-3));
        assert_eq!(p.ekf.measurement, MeasurementPolicy::Fresh);
        assert_eq!(
            EkfParams {
                q_diag: EkfParams::default().q_diag,
                measurement: MeasurementPolicy::default(),
                ..p.ekf
            },
            EkfParams::default()
        );
        let sigma = p
            .settings
            .iter()
            .find(|s| s.field == "sensors.uwb.sigma_los_m")
            .unwrap();
        // Line 2 of the text, after the 43 characters of "sensors: (uwb: (rate_hz: 8.0,
        // sigma_los_m: ".
        assert_eq!(
            sigma.origin,
            Origin::Scenario(super::super::overlay::Place {
                path: PathBuf::from(SCENARIO),
                line: 2,
                column: 44,
            })
        );
        assert_eq!(sigma.value, "0.2");
        let changed: Vec<&str> = p
            .settings
            .iter()
            .filter(|s| s.origin != Origin::Default)
            .map(|s| s.field.as_str())
            .collect();
        assert_eq!(
            changed,
            [
                "sensors.imu.gyro_range",
                "sensors.uwb.sigma_los_m",
                "fusion.q_diag",
                "fusion.measurement"
            ]
        );
    }

    #[test]
    fn errors_name_the_place_the_field_and_the_value() {
        let msg = |sensors: Option<&str>, fusion: Option<&str>| {
            load_text(sensors, fusion).unwrap_err().to_string()
        };
        assert_eq!(
            msg(Some("(uwb: (sigma_los_m: -0.2))"), None),
            "s.ron:2:30: field `sensors.uwb.sigma_los_m`: value -0.2: allowed: a finite number > 0"
        );
        let unknown = msg(Some("(uwb: (sigma_los: 0.2))"), None);
        assert!(
            unknown.starts_with(
                "s.ron:2:17: field `sensors.uwb.sigma_los`: unknown field (did you mean \
                 `sigma_los_m`?); allowed: `sigma_los_m`,"
            ),
            "{unknown}"
        );
        let wrong_type = msg(Some("(radar: (rays: 1.5))"), None);
        assert!(
            wrong_type.starts_with("s.ron:2:25: field `sensors.radar.rays`: value 1.5: Expected"),
            "{wrong_type}"
        );
        assert_eq!(
            msg(None, Some("(beta: (0.4, 2.0))")),
            "s.ron:3:16: field `fusion.beta`: value 2: allowed: in [0, 1]"
        );
        assert_eq!(
            msg(Some("(imu: (), imu: ())"), None),
            "s.ron:2:20: field `sensors.imu`: given twice"
        );
        // Also where the rate or the file is taken out first: their first copy used to be
        // reported as an unknown field.
        for (sensors, field) in [
            ("(uwb: (rate_hz: 10.0), uwb: (rate_hz: 5.0))", "sensors.uwb"),
            (
                "(uwb: (rate_hz: 10.0, rate_hz: 5.0))",
                "sensors.uwb.rate_hz",
            ),
            ("(file: \"a.ron\", file: \"b.ron\")", "sensors.file"),
        ] {
            let m = msg(Some(sensors), None);
            assert!(m.contains(&format!("field `{field}`: given twice")), "{m}");
        }
    }
}
