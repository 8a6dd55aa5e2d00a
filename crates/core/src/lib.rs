//! The co-simulation core: a master for FMI 2.0 Co-Simulation FMUs driven by an SSP 1.0 system
//! structure, batch studies, units, the plant contract and its mapping files. `webtension run`
//! and `webtension sweep` (the `webtension-cli` crate) and the Python package (through
//! `webtension-py`) use it; it is never part of an FMU.
//!
//! * [`cache`]: extracted FMUs and SSPs, cached by content hash (an archive is unzipped once).
//! * [`ssp`]: the SSP subset read (`.ssd` variants, components, connectors, connections with
//!   `ssc:LinearTransformation`, `.ssv` parameter sets, units, the default experiment).
//! * [`md`]: what the master reads from each FMU's modelDescription.xml.
//! * [`units`]: unit strings ("0.5 kgf") from the units.toml the Python package reads.
//! * [`system`]: the coupled system and its step loop (the Gauss-Seidel order of the FMPy
//!   harness, `python/webtension_cosim/master.py`, call for call).
//! * [`contract`]: the plant contract and its checker (docs/plant-contract.md), the coupling of a
//!   third-party plant; [`trial`]: the checker's short run of the plant; [`mapping`]: mapping files.
//! * [`pytext`]: Python's text conventions, so that the core's messages are the Python package's.
//! * [`setup`]: an SSP (or `--fmu` FMUs) with overrides turned into a [`system::System`] and
//!   its start values, unit conversions on connections checked before any run.
//! * [`pair`]: the plant and the controller coupled: a run's start values and the whole run as data.
//! * [`spec`]: a coupled run as data: what a master executes (the FMPy engine, the Rust master).
//! * [`output`]: trajectories as CSV or Parquet.
//! * [`system_data`]: the paper's cases, the connections, the record sets, the reference table (data).
//! * [`study`], [`metrics`], [`sweep`]: batch studies (docs/studies.md) and `webtension sweep`.
//! * [`load`]: libraries loaded into the process for an FMU (`--preload`; the only `unsafe`).
//! * [`run`]: `webtension run`: its options and the run.

#![deny(unsafe_code)]
#![warn(missing_docs)]
// The error enums carry the names and values at fault (several Strings per variant): a
// refusal or a failed run builds one once. The step loop's own error, RunError, stays under
// the lint's 128 bytes; the larger ones (a study's problems, the set-up of a run) are
// returned only while a run is prepared.
#![allow(clippy::result_large_err)]

pub mod cache;
pub mod contract;
pub mod exit;
pub mod load;
pub mod log;
pub mod mapping;
pub mod md;
pub mod metrics;
pub mod output;
pub mod pair;
pub mod pyhost;
pub mod pytext;
pub mod run;
pub mod setup;
pub mod spec;
pub mod ssp;
pub mod study;
pub mod sweep;
pub mod system;
pub mod system_data;
pub mod trial;
pub mod units;
