//! quadsim: a quadrotor flight-control simulator built around the SMC-IESO controller of
//! Wu et al., "Attitude Control of a Quadcopter UAV Using Sliding Mode Control with an Improved Extended
//! State Observer", Electronics 2025, 14, 4416, and the baselines it is compared with.
//!
//! Layers, each using only those above it:
//! `support` (no physics) · `model` (the plant) · `world` (references, disturbances, wind, faults) ·
//! `sensors`, `estimator` · the loop's two doors, [`sim::measurement`] (what a controller sees) and
//! [`sim::step`] (what a step hands on) · `control` · `scenario` · `metrics` · the loop itself ([`sim`]) ·
//! `record` (the only module that speaks Rerun) · `analysis` · `cli` and `gui` (the only module with a GUI
//! dependency, behind the `gui` feature).
//!
//! One step: the world at t_k → sensors → estimator → [`sim::measurement::Measurement`] → controller →
//! rotors → plant (RK4) → [`StepRecord`] → the sinks (metrics, recording, CSV, the app).

pub mod analysis;
pub mod cli;
pub mod codegen;
pub mod control;
pub mod estimator;
#[cfg(feature = "gui")]
pub mod gui;
pub mod metrics;
pub mod model;
pub mod record;
pub mod scenario;
pub mod sensors;
pub mod sim;
pub mod support;
pub mod world;

/// The crate's version: what a shard, a chunk or a recording says made it.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

pub use control::ControllerKind;
pub use metrics::Metrics;
pub use scenario::Scenario;
pub use sim::{Simulation, StepRecord, Trace};
