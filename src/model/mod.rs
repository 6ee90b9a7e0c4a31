//! The quadrotor plant of the paper (eqs. 1–4): parameters, state, rigid-body dynamics, the rotor mixer
//! (eq. 3) and the fixed-step integrator.

pub mod dynamics;
pub mod integrator;
pub mod params;
pub mod rotor;
pub mod state;

pub use dynamics::{Plant, PlantInput};
pub use integrator::{OdeState, rk4, rk4_from};
pub use params::{RotorParams, VehicleParams};
pub use rotor::Mixer;
pub use state::State;
