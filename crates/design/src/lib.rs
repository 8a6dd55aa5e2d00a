//! Frequency-domain design tool: Section IV of Lin (2003) as a tool an engineer runs when
//! the line changes (new web, new rolls, new motors).
//!
//! From plant parameters to controller parameters, with the numbers and plots that
//! justify them:
//! * [`linear`]: linearisation (23) about an operating point, analytic and numerical;
//! * [`loops`]: decentralised loops (27), (28) and the closed MIMO loop (26);
//! * [`poly`], [`tf`], [`margins`]: polynomials, transfer functions, frequency responses,
//!   gain/phase/stability margins and every crossing, as values;
//! * [`gains`]: PI gains by phase margin (docs/model.md §3), observer gains (docs/model.md §2);
//! * [`analysis`]: the whole design, roll-life and eccentricity robustness views;
//! * [`friction`]: friction identification (31), Fig. 10, through WebPlant.fmu;
//! * [`report`], [`plot`], [`ssv`]: text/JSON report, PNG plots, SSP parameter file;
//! * [`cli`]: the `webtension design` command.
#![allow(non_snake_case)] // the paper's symbols (R_u, J_u, K_pt, T_s, ...)
#![forbid(unsafe_code)]
#![allow(missing_docs)] // report structs: their fields are described in the design report

pub mod adaptation;
pub mod analysis;
pub mod cli;
pub mod error;
pub mod friction;
pub mod gains;
pub mod linear;
pub mod loops;
pub mod margins;
pub mod params;
pub mod plot;
pub mod poly;
pub mod report;
pub mod ssv;
pub mod tf;

pub use analysis::{design, Design};
pub use error::DesignError;
pub use params::DesignConfig;
