#![allow(non_snake_case)]
//! WebPlant.fmu: the web transport plant as an FMI 2.0 Co-Simulation binary.
//! All physics is in `webtension::plant`, all FMI in `webtension::fmi2`.
webtension::export_fmi2!(webtension::models::plant::WebPlant);
