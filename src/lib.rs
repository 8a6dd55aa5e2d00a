//! The models of K. C. Lin, *Observer-Based Tension Feedback Control With Friction and Inertia
//! Compensation* (IEEE TCST 11(1), 2003), in plain Rust: no FMI, no `unsafe`.
//!
//! * [`plant`]: the direct unwind/rewind web transport (docs/model.md §1).
//! * [`control`]: tension observers, PI loops, online radius/inertia (docs/model.md §2-§3).
//! * [`params`]: the parameter tables both are declared with (one definition per parameter).
//! * [`numerics`]: RK4 and eigenvalues, shared by plant, controller and design.
//! * [`sim`]: the two coupled directly in plain Rust, as the FMUs are coupled.
//!
//! The rest of the workspace builds on this crate (README "Architecture"): `webtension-fmi`
//! exports the models as FMUs, `webtension-core` is the co-simulation core (SSP, studies,
//! the Rust master), `webtension-design` the Section IV design tool, `webtension-cli` the
//! `webtension` command, `webtension-py` the core as the Python module of `webtension_cosim`.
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
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod control;
pub mod numerics;
pub mod params;
pub mod plant;
pub mod sim;

/// Standard gravity \[m/s²\]; 1 kgf = G0 N. kgf is only ever a display unit.
pub const G0: f64 = 9.80665;
