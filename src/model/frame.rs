//! The airframe's geometry (`vehicle.frame`, `vehicle.rotor_layout`): how many rotors, where they sit
//! and which way each turns. Its own module so that the parameters (`params`) and the mixer (`rotor`)
//! both depend on it and not on each other.
//!
//! A named frame puts its n rotors on arms of length l at α_i = α_0 − i · 360°/n (numbered clockwise
//! seen from above, rotor 1 at α_0 from body x towards body y), turning clockwise and anticlockwise by
//! turns (c_i = +1, −1, +1, …, with c = +1 clockwise seen from above):
//!
//! | frame | n | α_0 |
//! |---|---|---|
//! | `plus` (the paper's) | 4 | 0° |
//! | `x` | 4 | 45° |
//! | `hexa_plus` | 6 | 0° |
//! | `hexa_x` | 6 | 30° |
//! | `octo_plus` | 8 | 0° |
//! | `octo_x` | 8 | 22.5° |
//!
//! `custom` takes the rotors from `vehicle.rotor_layout`: each one's hub (x, y) in the body frame and its
//! spin, in any number from 4 to [`MAX_ROTORS`].

use serde::{Deserialize, Serialize};

/// The most rotors a vehicle may have.
pub const MAX_ROTORS: usize = 8;

/// One value per rotor; entries past the vehicle's rotor count are unused (and zero, or one for an
/// effectiveness), so that per-rotor quantities are plain arrays that never allocate.
pub type PerRotor = [f64; MAX_ROTORS];

/// `values`, one per rotor, padded with zeros to [`MAX_ROTORS`] (at most that many are kept).
pub fn per_rotor(values: &[f64]) -> PerRotor {
    std::array::from_fn(|i| values.get(i).copied().unwrap_or(0.0))
}

crate::named_enum! {
    /// Where the rotors sit (`vehicle.frame`).
    pub enum Frame {
        /// The paper's: four rotors on the body axes.
        Plus => "plus",
        /// Four rotors between the body axes (45° from them).
        X => "x",
        /// Six rotors, the first on body x.
        HexaPlus => "hexa_plus",
        /// Six rotors, the first 30° from body x.
        HexaX => "hexa_x",
        /// Eight rotors, the first on body x.
        OctoPlus => "octo_plus",
        /// Eight rotors, the first 22.5° from body x.
        OctoX => "octo_x",
        /// The rotors of `vehicle.rotor_layout`.
        Custom => "custom",
    }
}

crate::named_enum! {
    /// Which way a rotor turns, seen from above (`vehicle.rotor_layout[i].spin`).
    #[derive(Default)]
    pub enum Spin {
        /// Clockwise: its reaction torque on the airframe is about +z (c_i = +1).
        #[default]
        Cw => "cw",
        /// Anticlockwise: about −z (c_i = −1).
        Ccw => "ccw",
    }
}

impl Spin {
    /// c_i: +1 clockwise, −1 anticlockwise.
    pub fn sign(self) -> f64 {
        match self {
            Self::Cw => 1.0,
            Self::Ccw => -1.0,
        }
    }
}

/// One rotor of a custom layout (`[[vehicle.rotor_layout]]`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RotorPlace {
    /// The hub's (x, y) in the body frame (m), in the plane of the centre of mass.
    pub position: [f64; 2],
    pub spin: Spin,
}

/// A list of at most [`MAX_ROTORS`] values, one per rotor, that stays `Copy` (a TOML array of any length
/// up to that; a longer one is refused when read).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RotorList<T> {
    len: usize,
    items: [T; MAX_ROTORS],
}

impl<T: Copy + Default> RotorList<T> {
    /// The list of `items` (at most [`MAX_ROTORS`] are kept).
    pub fn new(items: &[T]) -> Self {
        let mut list = Self { len: items.len().min(MAX_ROTORS), items: [T::default(); MAX_ROTORS] };
        list.items[..list.len].copy_from_slice(&items[..list.len]);
        list
    }

    pub fn as_slice(&self) -> &[T] {
        &self.items[..self.len]
    }

    pub fn as_mut_slice(&mut self) -> &mut [T] {
        &mut self.items[..self.len]
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Entry `i`, or the default (zero) past the list's end.
    #[inline]
    pub fn get(&self, i: usize) -> T {
        if i < self.len { self.items[i] } else { T::default() }
    }
}

impl<T: Copy + Default> Default for RotorList<T> {
    fn default() -> Self {
        Self::new(&[])
    }
}

impl<T: Serialize> Serialize for RotorList<T> {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.collect_seq(&self.items[..self.len])
    }
}

impl<'de, T: Deserialize<'de> + Copy + Default> Deserialize<'de> for RotorList<T> {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let items = Vec::<T>::deserialize(deserializer)?;
        if items.len() > MAX_ROTORS {
            return Err(serde::de::Error::custom(format!(
                "{} entries, one per rotor: a vehicle has at most {MAX_ROTORS} rotors",
                items.len()
            )));
        }
        Ok(Self::new(&items))
    }
}

/// Where n rotors sit and how they turn: what the mixer, the rotor drag, the rotors' inertia and the
/// ground contact read.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Layout {
    /// How many rotors (4 to [`MAX_ROTORS`]).
    pub count: usize,
    /// Each hub's (x, y) in the body frame (m); zero past `count`.
    pub hubs: [(f64, f64); MAX_ROTORS],
    /// c_i: +1 for a rotor turning clockwise seen from above; zero past `count`.
    pub spins: PerRotor,
    /// Rotor 1's arm angle from body x (deg).
    first_arm_deg: f64,
}

impl Layout {
    /// The rotors of a named frame with arms `arm_length` long, or of `custom` (taken as given: a custom
    /// layout with more than [`MAX_ROTORS`] entries is refused by the scenario's checks).
    pub fn of(frame: Frame, arm_length: f64, custom: &[RotorPlace]) -> Self {
        let mut layout =
            Self { count: 0, hubs: [(0.0, 0.0); MAX_ROTORS], spins: [0.0; MAX_ROTORS], first_arm_deg: 0.0 };
        let (count, first) = match frame {
            Frame::Plus => (4, 0.0),
            Frame::X => (4, 45.0),
            Frame::HexaPlus => (6, 0.0),
            Frame::HexaX => (6, 30.0),
            Frame::OctoPlus => (8, 0.0),
            Frame::OctoX => (8, 22.5),
            Frame::Custom => {
                for (i, place) in custom.iter().take(MAX_ROTORS).enumerate() {
                    layout.hubs[i] = (place.position[0], place.position[1]);
                    layout.spins[i] = place.spin.sign();
                }
                layout.count = custom.len().min(MAX_ROTORS);
                let (x, y) = layout.hubs[0];
                layout.first_arm_deg = y.atan2(x).to_degrees();
                return layout;
            }
        };
        layout.count = count;
        layout.first_arm_deg = first;
        for i in 0..count {
            // Wrapped into (−90°, 270°]: the angles the four-rotor frames always had, to the last bit.
            let mut angle = first - 360.0 / count as f64 * i as f64;
            if angle <= -90.0 {
                angle += 360.0;
            }
            let (cos, sin) = arm_direction(angle);
            layout.hubs[i] = (arm_length * cos, arm_length * sin);
            layout.spins[i] = if i % 2 == 0 { 1.0 } else { -1.0 };
        }
        layout
    }

    /// The hubs r_i = (x_i, y_i, 0) (m, body frame); zero past `count`.
    pub fn hubs3(&self) -> [glam::DVec3; MAX_ROTORS] {
        self.hubs.map(|(x, y)| glam::DVec3::new(x, y, 0.0))
    }

    /// The angle of rotor 1's arm from body x (deg), which the drawn airframe turns by.
    pub fn first_arm_deg(&self) -> f64 {
        self.first_arm_deg
    }
}

/// (cos α, sin α) of an angle in degrees, exact at multiples of 90° (so the "+" frame's zeros are zeros).
fn arm_direction(deg: f64) -> (f64, f64) {
    let quarter = (deg / 90.0).round();
    let (s, c) = (deg - 90.0 * quarter).to_radians().sin_cos();
    match (quarter as i64).rem_euclid(4) {
        0 => (c, s),
        1 => (-s, c),
        2 => (-c, -s),
        _ => (s, -c),
    }
}
