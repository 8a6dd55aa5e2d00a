#![allow(non_snake_case)]
//! TensionController.fmu: the observer-based tension controller as an FMI 2.0
//! Co-Simulation binary. All control code is in `webtension::control`, all FMI in
//! `webtension_fmi::fmi2`.
webtension_fmi::export_fmi2!(webtension_fmi::models::controller::TensionController);
