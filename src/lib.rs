//! Observer-based web tension control (K. C. Lin, IEEE TCST 11(1), 2003) as FMI 2.0
//! co-simulation units.
//!
//! * [`plant`]: the direct unwind/rewind web transport (MODEL.md §1), plain Rust.
//! * [`control`]: tension observers, PI loops, online radius/inertia (MODEL.md §2-§3).
//! * [`design`]: linearisation, decentralised loops, gain design (MODEL.md §3, Section IV).
//! * [`fmi2`]: the generic FMI 2.0 Co-Simulation export layer every FMU sits on.
//! * [`models`]: the bindings of plant and controller to the export layer (variable tables).
#![allow(non_snake_case)]

pub mod control;
#[cfg(feature = "tools")]
pub mod design;
pub mod fmi2;
pub mod models;
#[cfg(feature = "tools")]
pub mod package;
pub mod plant;

#[doc(hidden)]
pub use fmi_sys as __fmi_sys;

/// Standard gravity [m/s²]; 1 kgf = G0 N. kgf is only ever a display unit.
pub const G0: f64 = 9.80665;
