//! A co-simulation master for FMI 2.0 Co-Simulation FMUs, driven by an SSP 1.0 system
//! structure: `webtension run` and `webtension sweep` (feature `tools`; never part of an FMU).
//!
//! * [`cache`]: extracted FMUs and SSPs, cached by content hash (an archive is unzipped once).
//! * [`ssp`]: the SSP subset read (`.ssd` variants, components, connectors, connections with
//!   `ssc:LinearTransformation`, `.ssv` parameter sets, units, the default experiment).
//! * [`md`]: what the master reads from each FMU's modelDescription.xml.
//! * [`units`]: unit strings ("0.5 kgf") from the units.toml the Python package reads.
//! * [`system`]: the coupled system and its step loop (the Gauss-Seidel order of the FMPy
//!   harness, `python/webtension_cosim/master.py`, call for call).
//! * [`mapping`]: plant mapping files (docs/plant-contract.md) and the coupling of a mapped plant.
//! * [`setup`]: an SSP (or `--fmu` FMUs) with overrides turned into a [`system::System`] and
//!   its start values, unit conversions on connections checked before any run.
//! * [`output`]: trajectories as CSV or Parquet.
//! * [`study`], [`metrics`], [`sweep`]: batch studies (docs/studies.md) and `webtension sweep`.
//! * [`cli`]: the `run` subcommand.

pub mod cache;
pub mod cli;
pub mod log;
pub mod mapping;
pub mod md;
pub mod metrics;
pub mod output;
pub mod setup;
pub mod ssp;
pub mod study;
pub mod sweep;
pub mod system;
pub mod units;
