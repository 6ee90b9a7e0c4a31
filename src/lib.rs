//! quadsim: a quadrotor flight-control simulator built around the SMC-IESO controller of
//! Wu et al., "Attitude Control of a Quadcopter UAV Using Sliding Mode Control with an Improved Extended
//! State Observer", Electronics 2025, 14, 4416, and the baselines it is compared with.
//!
//! The core (everything but `gui`) has no GUI dependency: `model` (the plant), `observer` (ESOs),
//! `measurement` (what the controller sees of the truth), `control` (controllers), `trajectory`, `disturbance`, `sim` (the loop), `metrics`, `scenario` and
//! `record` (the only module that speaks Rerun).

pub mod analysis;
pub mod band;
pub mod cli;
pub mod control;
pub mod disturbance;
pub mod estimator;
pub mod fault;
pub mod format;
#[cfg(feature = "gui")]
pub mod gui;
pub mod linalg;
pub mod measurement;
pub mod mesh;
pub mod metrics;
pub mod model;
pub mod named;
pub mod observer;
pub mod output;
pub mod paper;
pub mod phase;
pub mod record;
pub mod rng;
pub mod scenario;
pub mod sensing;
pub mod sensors;
pub mod signal;
pub mod sim;
pub mod step;
pub mod trajectory;
pub mod wind;

/// The crate's version: what a shard, a chunk or a recording says made it.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

pub use control::ControllerKind;
pub use metrics::Metrics;
pub use scenario::Scenario;
pub use sim::{Simulation, StepRecord, Trace};
