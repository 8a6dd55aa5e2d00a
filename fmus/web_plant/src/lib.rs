#![allow(non_snake_case)]
//! WebPlant.fmu: the web transport plant as an FMI 2.0 Co-Simulation binary.
//! All physics is in `webtension::plant`, all FMI in `webtension_fmi::fmi2`.
webtension_fmi::export_fmi2!(webtension_fmi::models::plant::WebPlant);
