//! `webtension`: the project's command-line tool.
//!
//! * `webtension package WebPlant --linux64 libWebPlant.so --win64 WebPlant.dll --out dist/WebPlant.fmu`
//!   packages the built FMU binaries with the model description generated from the same code;
//!   each binary is checked first (exports, platform needs; the linux64 one is instantiated
//!   with the description's GUID), so they cannot disagree. `generationDateAndTime` and the
//!   zip's entry times come from `--date` or `SOURCE_DATE_EPOCH` (reproducible builds).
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
    /// Package built FMU shared libraries into an .fmu (atomically).
    Package {
        /// The model (WebPlant or TensionController).
        model: String,
        /// The x86-64 Linux cdylib (binaries/linux64/MODEL.so).
        #[arg(long, alias = "lib", required_unless_present = "win64")]
        linux64: Option<PathBuf>,
        /// The x86-64 Windows DLL (binaries/win64/MODEL.dll).
        #[arg(long)]
        win64: Option<PathBuf>,
        /// The .fmu to write.
        #[arg(long)]
        out: PathBuf,
        /// generationDateAndTime and zip entry times, in seconds since 1970-01-01 UTC
        /// [default: $SOURCE_DATE_EPOCH, else the current time].
        #[arg(long)]
        date: Option<i64>,
    },
    /// Print the model description of a model (WebPlant or TensionController).
    Xml { model: String },
    /// Frequency-domain design of the tension and speed loops and the observer.
    Design(webtension_design::cli::DesignArgs),
    /// Run a system of FMI 2.0 Co-Simulation FMUs (an SSP, or --fmu/--connect) once.
    Run(webtension_core::run::RunArgs),
    /// A batch study (docs/studies.md) in parallel, resumable: the result table of webtension-cosim sweep.
    Sweep(webtension_core::sweep::SweepArgs),
}

/// The build date: `--date`, else `SOURCE_DATE_EPOCH` (reproducible-builds.org), else now.
fn source_date(date: Option<i64>) -> Result<i64, String> {
    if let Some(d) = date {
        return Ok(d);
    }
    match std::env::var("SOURCE_DATE_EPOCH") {
        Ok(s) => s.trim().parse().map_err(|_| format!("SOURCE_DATE_EPOCH={s:?} is not a number of seconds")),
        Err(_) => std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_secs() as i64)
            .map_err(|e| e.to_string()),
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    // the master's commands: a refused input or a failed run is exit code 2, its message on stderr
    let master = match &cli.cmd {
        Cmd::Run(args) => Some(("run", webtension_core::run::run(args))),
        Cmd::Sweep(args) => Some(("sweep", webtension_core::sweep::main(args))),
        _ => None,
    };
    if let Some((name, r)) = master {
        return match r {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("webtension {name}: {e}");
                ExitCode::from(2)
            }
        };
    }
    let r = match cli.cmd {
        Cmd::Package { model, linux64, win64, out, date } => source_date(date).and_then(|date| {
            use webtension_cli::package::Platform;
            let binaries: Vec<(Platform, PathBuf)> = [(Platform::Linux64, linux64), (Platform::Win64, win64)]
                .into_iter()
                .filter_map(|(p, path)| path.map(|path| (p, path)))
                .collect();
            webtension_cli::package::package(&model, &binaries, &out, date).map(|p| {
                println!("wrote {}", p.display());
            })
        }),
        Cmd::Xml { model } => webtension_cli::package::model_description_of(&model).map(|x| print!("{x}")),
        Cmd::Design(args) => webtension_design::cli::run(&args),
        Cmd::Run(_) | Cmd::Sweep(_) => unreachable!("handled above"),
    };
    match r {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("webtension: {e}");
            ExitCode::FAILURE
        }
    }
}
