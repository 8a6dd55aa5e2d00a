#![allow(non_snake_case)]
//! TensionController.fmu: the observer-based tension controller as an FMI 2.0
//! Co-Simulation binary. All control code is in `webtension::control`, all FMI in
//! `webtension::fmi2`.
webtension::export_fmi2!(webtension::models::controller::TensionController);
