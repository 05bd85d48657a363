//! Helpers the end-to-end test binaries share: running `feel`, scratch folders, and the JSON
//! summary without its wall-clock fields.
#![allow(
    dead_code,
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "each test binary uses its own subset; tests fail loudly on unexpected errors"
)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Runs the `feel` binary of this build in the repository root.
pub fn feel(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_feel"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("feel runs")
}

/// A fresh, empty scratch folder for the test `name`.
pub fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("feel-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Lossy UTF-8 text of a process's output.
pub fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// The JSON summary with its wall-clock fields (the only ones allowed to differ) removed.
pub fn without_wall_time(json: &str) -> serde_json::Value {
    let mut v: serde_json::Value = serde_json::from_str(json).unwrap();
    let obj = v.as_object_mut().unwrap();
    obj.remove("wall_time_s");
    obj.remove("realtime_factor");
    for e in obj["estimators"].as_array_mut().unwrap() {
        e.as_object_mut().unwrap().remove("step_ns");
    }
    v
}

/// Runs `feel` and asserts it succeeded; its standard output.
pub fn ok(args: &[&str]) -> String {
    let out = feel(args);
    assert!(out.status.success(), "feel {args:?}: {}", text(&out.stderr));
    text(&out.stdout)
}

/// The JSON file at `path`.
pub fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// Each estimator's RMSE, m, from a summary JSON.
pub fn rmse(summary: &serde_json::Value) -> Vec<f64> {
    summary["estimators"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["rmse_m"].as_f64().unwrap())
        .collect()
}
