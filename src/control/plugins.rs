//! Plug-in controllers by name: a program that links quadsim registers its own controller once
//! ([`register`]) and every part of quadsim can then fly it — the app's menu, preview, band and exports, and
//! the command line's `run`, sweeps, Monte Carlo and tuning — when a scenario names it
//! (`controller.plugin = "NAME"`, [`Simulation::new`](crate::Simulation::new) honours it).
//!
//! Contract: a name is registered once per process (a second registration of it is refused); the factory
//! is called once per run with the scenario and the measurement the run starts on, and returns the
//! controller that flies it. A scenario that names an unregistered plug-in does not load: the error names
//! the plug-ins this program has.

use std::sync::{Arc, RwLock};

use serde::{Deserialize, Deserializer, Serialize, Serializer};

use super::Controller;
use crate::scenario::Scenario;
use crate::sim::measurement::Measurement;

/// What makes a plug-in's controller for a run: the scenario (its `model` is what the controller should
/// believe) and the measurement at t = 0.
pub type Factory = dyn Fn(&Scenario, &Measurement) -> Box<dyn Controller> + Send + Sync;

static REGISTRY: RwLock<Vec<(&'static str, Arc<Factory>)>> = RwLock::new(Vec::new());

/// A registered plug-in's name, as a scenario holds it (`controller.plugin`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PluginName(&'static str);

impl PluginName {
    /// The name.
    pub fn name(self) -> &'static str {
        self.0
    }

    /// The registered plug-in called `name`; an error naming the registered ones otherwise.
    pub fn find(name: &str) -> Result<Self, String> {
        let registry = REGISTRY.read().unwrap_or_else(std::sync::PoisonError::into_inner);
        match registry.iter().find(|(n, _)| *n == name) {
            Some((n, _)) => Ok(Self(n)),
            None if registry.is_empty() => Err(format!(
                "no plug-in named {name:?}: this program registers none (quadsim::control::plugins::register)"
            )),
            None => {
                let names: Vec<&str> = registry.iter().map(|(n, _)| *n).collect();
                Err(format!("no plug-in named {name:?}; this program registers {}", names.join(", ")))
            }
        }
    }

    /// A name for the key template (the shape of `controller.plugin`), registered or not.
    pub(crate) const TEMPLATE: Self = Self("NAME");
}

impl Serialize for PluginName {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.0)
    }
}

impl<'de> Deserialize<'de> for PluginName {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let name = String::deserialize(d)?;
        Self::find(&name).map_err(serde::de::Error::custom)
    }
}

/// Registers the controller `make` builds under `name`, for every run of this process whose scenario
/// names it. One call; a name already registered is refused.
pub fn register(
    name: &str,
    make: impl Fn(&Scenario, &Measurement) -> Box<dyn Controller> + Send + Sync + 'static,
) -> Result<PluginName, String> {
    let mut registry = REGISTRY.write().unwrap_or_else(std::sync::PoisonError::into_inner);
    if registry.iter().any(|(n, _)| *n == name) {
        return Err(format!("a plug-in named {name:?} is already registered"));
    }
    if name.is_empty() || name.chars().any(|c| c.is_control()) {
        return Err(format!("{name:?} is not a plug-in name"));
    }
    let name: &'static str = Box::leak(name.to_string().into_boxed_str());
    registry.push((name, Arc::new(make)));
    Ok(PluginName(name))
}

/// True once any plug-in is registered (the app asks every frame; [`registered`] makes a list).
pub fn any() -> bool {
    !REGISTRY.read().unwrap_or_else(std::sync::PoisonError::into_inner).is_empty()
}

/// The registered plug-ins' names, in registration order.
pub fn registered() -> Vec<PluginName> {
    let registry = REGISTRY.read().unwrap_or_else(std::sync::PoisonError::into_inner);
    registry.iter().map(|(n, _)| PluginName(n)).collect()
}

/// The controller of the plug-in `name` for a run of `scenario` starting on `initial`.
pub fn build(name: PluginName, scenario: &Scenario, initial: &Measurement) -> Box<dyn Controller> {
    let factory = {
        let registry = REGISTRY.read().unwrap_or_else(std::sync::PoisonError::into_inner);
        let (_, f) = registry.iter().find(|(n, _)| *n == name.0).expect("a PluginName is registered");
        Arc::clone(f)
    };
    factory(scenario, initial)
}
