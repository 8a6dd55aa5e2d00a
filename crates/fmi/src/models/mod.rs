//! The two FMU models: each binds one plain-Rust model to the export layer through its
//! variable table (inputs and outputs, then its parameter table), the single source of the
//! FMU's interface.

pub mod controller;
pub mod plant;
