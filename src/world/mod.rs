//! The world the vehicle flies in, all given as functions of time: what it is asked to fly (the reference
//! `trajectory` and the `signal`s added to it for tuning one loop), what pushes it (`disturbance` forces
//! and torques, `wind` through the airframe drag) and what breaks (`fault`s of the rotors).
//!
//! Nothing here knows the vehicle's state: the loop (`sim`) samples these at t_k and hands the values on.

pub mod disturbance;
pub mod fault;
pub mod signal;
pub mod trajectory;
pub mod wind;
