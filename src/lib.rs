//! Observer-based web tension control (K. C. Lin, IEEE TCST 11(1), 2003) as FMI 2.0
//! co-simulation units.
//!
//! * [`plant`]: the direct unwind/rewind web transport (docs/model.md §1), plain Rust.
//! * [`control`]: tension observers, PI loops, online radius/inertia (docs/model.md §2-§3).
//! * [`params`]: the parameter tables both are declared with (one definition per parameter).
//! * [`numerics`]: RK4 and eigenvalues, shared by plant, controller and design.
//! * [`fmi2`]: the generic FMI 2.0 Co-Simulation export layer every FMU sits on.
//! * [`models`]: the bindings of plant and controller to the export layer (variable tables).
//! * [`sim`]: the two coupled directly in plain Rust, as the FMUs are coupled.
//! * `design` and `package` (feature `tools`, on by default): the Section IV design tool and
//!   the FMU packager, used by the `webtension` command; never part of an FMU binary.
//! * `master` (feature `tools`): the co-simulation master of `webtension run` and
//!   `webtension sweep` (any FMI 2.0 CS FMUs, an SSP 1.0 system structure).
//!
//! The physics and the controller are plain Rust. The paper's Case 4 start-up at 0.5 kgf, the
//! controller sampled every 1 ms, without any FMI:
//!
//! ```
//! use webtension::control::ControllerParams;
//! use webtension::plant::PlantParams;
//! use webtension::sim::ClosedLoop;
//!
//! let t_ref = 0.5 * webtension::G0; // 4.903 N
//! let mut run = ClosedLoop::startup(PlantParams::default(), ControllerParams::case(4).unwrap(), t_ref).unwrap();
//! while run.time() < 9.9 {
//!     run.step().unwrap();
//! }
//! let t_kgf = run.plant.outputs().tension / webtension::G0;
//! assert!((t_kgf - 0.509).abs() < 0.002, "{t_kgf}"); // docs/model.md §5.4: 0.509 kgf at 9.9 s
//! ```
#![allow(non_snake_case)]
#![deny(unsafe_op_in_unsafe_fn)]
#![warn(missing_docs, clippy::undocumented_unsafe_blocks)]

pub mod control;
#[cfg(feature = "tools")]
#[allow(missing_docs)] // report structs: their fields are described in the design report
pub mod design;
pub mod fmi2;
#[cfg(feature = "tools")]
pub mod master;
pub mod models;
pub mod numerics;
#[cfg(feature = "tools")]
pub mod package;
pub mod params;
pub mod plant;
pub mod sim;

#[doc(hidden)]
pub use fmi_sys as __fmi_sys;

/// Standard gravity \[m/s²\]; 1 kgf = G0 N. kgf is only ever a display unit.
pub const G0: f64 = 9.80665;
