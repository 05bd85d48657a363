//! FEEL sensor models. Ground truth in, noisy samples out, each model with its own RNG stream
//! derived from the scenario seed and the sensor's name. Geometry comes through
//! [`geometry::Geometry`], defined here, so this crate knows nothing of the physics engine.

pub mod geometry;
pub mod truth;

pub use geometry::{Circle, Geometry, Material, Polygon, RayHit, Scene, Segment};
pub use truth::GroundTruth;
