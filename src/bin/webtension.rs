//! `webtension`: the project's command-line tool.
//!
//! * `webtension package WebPlant --lib target/release/libWebPlant.so --out dist/WebPlant.fmu`
//!   packages a built FMU binary with the model description generated from the same code;
//!   the binary is instantiated with the description's GUID first, so the two cannot disagree.
//! * `webtension xml WebPlant` prints the model description generated from the variable table.
//! * `webtension design ...` runs the frequency-domain design tool (Section IV of the paper).

use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(name = "webtension", version, about = "Observer-based web tension control (Lin 2003) as FMI 2.0 FMUs")]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Package a built FMU shared library into an .fmu (atomically).
    Package {
        /// The model (WebPlant or TensionController).
        model: String,
        /// The cdylib built by cargo (e.g. target/release/libWebPlant.so).
        #[arg(long)]
        lib: PathBuf,
        /// The .fmu to write.
        #[arg(long)]
        out: PathBuf,
    },
    /// Print the model description of a model (WebPlant or TensionController).
    Xml { model: String },
    /// Frequency-domain design of the tension and speed loops and the observer.
    Design(webtension::design::cli::DesignArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let r = match cli.cmd {
        Cmd::Package { model, lib, out } => webtension::package::package(&model, &lib, &out).map(|p| {
            println!("wrote {}", p.display());
        }),
        Cmd::Xml { model } => webtension::package::model_description_of(&model).map(|x| print!("{x}")),
        Cmd::Design(args) => webtension::design::cli::run(&args),
    };
    match r {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("webtension: {e}");
            ExitCode::FAILURE
        }
    }
}
