//! The FMI 2.0 Co-Simulation export layer and the two FMU models bound to it.
//!
//! * [`fmi2`]: the generic export layer every FMU sits on (C ABI, state machine, checks,
//!   logging, FMU states, the model description from the variable table). The only `unsafe`
//!   of the workspace that exports anything is here, in [`fmi2::abi`].
//! * [`models`]: WebPlant and TensionController: the models of the `webtension` crate bound
//!   to the layer through their variable tables, the single source of each FMU's interface.
//!
//! An FMU binary is a cdylib crate (`fmus/<name>/`) that holds one line,
//! `webtension_fmi::export_fmi2!(webtension_fmi::models::plant::WebPlant);`, and links only
//! this crate and the models.
#![deny(unsafe_op_in_unsafe_fn)]
#![warn(missing_docs, clippy::undocumented_unsafe_blocks)]

pub mod fmi2;
pub mod models;

#[doc(hidden)]
pub use fmi_sys as __fmi_sys;
