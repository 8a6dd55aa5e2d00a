//! The `webtension` command's own parts beside the core and the design tool: the FMU packager
//! ([`package`]), which checks each built binary against the model description generated
//! from the same code before it writes an `.fmu`.

pub mod package;
