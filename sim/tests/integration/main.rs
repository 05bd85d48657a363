//! The simulator's integration tests, in one binary: each test binary links the physics and
//! viewer stacks, so one link instead of fifteen saves minutes and gigabytes per build.

mod anchors_plan;
mod batch_outputs;
mod import_robust;
mod import_ros_map;
mod import_svg;
mod load_anchor_hull;
mod load_errors;
mod load_files;
mod load_params;
mod load_robust;
mod mutation;
mod paper_real;
mod paper_report;
mod record_rrd_verify;
mod run_common_random;
mod run_faults;
mod run_fusion_stage;
mod run_movers;
mod run_radar_pose;
mod run_scenarios;
mod site_as_built;
mod sweep_characterize;
mod sweep_grid;
mod sweep_shards;
mod sweep_support;
mod vehicle_drive;
mod vehicle_motor;
mod vehicle_path;
