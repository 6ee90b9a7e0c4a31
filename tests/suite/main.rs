//! quadsim's test suite, one binary: math (integrator, trajectories, mixer, observers), physics (the plant
//! against closed forms and finite differences), the paper's experiment, scenarios and bad input,
//! recordings read back with Rerun's decoder, and the command line end to end.

mod actuation;
mod analysis;
mod audit;
mod band;
mod battery;
mod cli;
mod codegen;
mod common;
mod design;
mod docs;
mod estimation;
mod experiment;
mod frames;
mod geometric;
#[cfg(feature = "gui")]
mod gui;
mod live;
mod margins;
mod math;
mod metric_table;
mod multirotor;
mod outputs;
mod paper_like;
mod physics;
mod plugin;
mod properties;
mod propulsion;
mod px4;
mod recording;
mod scenarios;
mod sensing;
mod shard;
mod signal_table;
mod signals;
mod vehicles;
#[cfg(feature = "gui")]
mod workbench;
mod world;
