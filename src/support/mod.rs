//! Support code with no physics in it, shared by the core, the tools and the app: small linear algebra
//! (`linalg`), a seeded generator stable across platforms (`rng`), one spelling per enum variant (`named`),
//! numbers for people (`format`), outputs that never clobber (`output`), the body mesh (`mesh`), how a
//! run is drawn in 3D (`style`) and the checks of keyed values (`check`).

pub mod check;
pub mod format;
pub mod linalg;
pub mod mesh;
pub mod named;
pub mod output;
pub mod rng;
pub mod style;
