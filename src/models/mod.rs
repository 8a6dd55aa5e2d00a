//! The FMU models: each binds one plain-Rust model to the export layer through its
//! variable table (the single source of the FMU's interface).

pub mod plant;
pub mod controller;
