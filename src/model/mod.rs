//! The multirotor plant (the paper's eqs. 1–4, generalised to n rotors): parameters, the airframe's layout,
//! state (attitude as a quaternion), rigid-body dynamics, the Euler-angle view of the attitude, the rotor
//! mixer (eq. 3) and the fixed-step integrator.

pub mod battery;
pub mod dynamics;
pub mod euler;
pub mod figures;
pub mod frame;
pub mod ground;
pub mod integrator;
pub mod params;
pub mod quaternion;
pub mod rotor;
pub mod state;

pub use dynamics::{Environment, Plant, PlantInput};
pub use frame::{Frame, MAX_ROTORS, PerRotor};
pub use integrator::{OdeState, rk4, rk4_from};
pub use params::{Actuation, DragParams, RotorParams, VehicleParams};
pub use rotor::Mixer;
pub use state::State;
