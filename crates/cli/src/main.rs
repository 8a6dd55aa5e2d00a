//! `webtension`: the project's command-line tool.
//!
//! * `webtension package WebPlant --linux64 libWebPlant.so --win64 WebPlant.dll --out dist/WebPlant.fmu`
//!   packages the built FMU binaries with the model description generated from the same code;
//!   each binary is checked first (exports, platform needs; the linux64 one is instantiated
//!   with the description's GUID), so they cannot disagree. `generationDateAndTime` and the
//!   zip's entry times come from `--date` or `SOURCE_DATE_EPOCH` (reproducible builds).
//! * `webtension xml WebPlant` prints the model description generated from the variable table.
//! * `webtension design ...` runs the frequency-domain design tool (Section IV of the paper).
//! * `webtension check-plant MODEL.fmu [--map MAP.toml] [--assume-no-feedthrough] [--no-trial]`
//!   checks a roll model against the plant contract (docs/plant-contract.md) and prints the
//!   report of `webtension-cosim check-plant`: exit 0 when it meets the contract, 1 when it
//!   does not, 2 for a file that does not exist or cannot be read.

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
    /// Check a roll model (an FMU) against the plant contract: names, units, causality, timing, signs.
    ///
    /// Per contract variable found / mapped / missing, causality, variability, unit and its
    /// conversion to ours, the declared output dependencies; then a short trial of the model
    /// alone (initial state, sign conventions). Exits with 1 and every problem listed when the
    /// model does not meet the contract (docs/plant-contract.md), 2 when a file does not exist.
    CheckPlant(CheckPlantArgs),
}

/// The options of `webtension check-plant` (those of `webtension-cosim check-plant`, and
/// `--preload`).
#[derive(clap::Args)]
struct CheckPlantArgs {
    /// The plant FMU.
    fmu: PathBuf,
    /// The plant's mapping file: its names and units as the contract's.
    #[arg(long = "map", value_name = "MAP.toml")]
    map: Option<PathBuf>,
    /// Take the plant's outputs as depending on none of its inputs, whatever its ModelStructure says.
    #[arg(long)]
    assume_no_feedthrough: bool,
    /// Read the model description only; do not run the model.
    #[arg(long)]
    no_trial: bool,
    /// The controller FMU for the trial's start values [default: DIST/TensionController.fmu].
    #[arg(long)]
    controller: Option<PathBuf>,
    /// Folder with TensionController.fmu [default: $WEBTENSION_DIST or dist/].
    #[arg(long)]
    dist: Option<PathBuf>,
    /// A shared library to load into the process before the trial, its symbols global: the
    /// libpython that a pythonfmu FMU's binary expects its host to have loaded.
    #[arg(long, value_name = "LIBRARY")]
    preload: Vec<PathBuf>,
}

/// `webtension check-plant`: the report on stdout; exit 0 (meets the contract), 2 (does not: a
/// run of it would be refused; a file that does not exist or cannot be read, a library that
/// cannot be loaded).
fn check_plant(args: &CheckPlantArgs) -> ExitCode {
    use webtension_core::{contract, trial};
    let fail = |e: &dyn std::fmt::Display| {
        eprintln!("webtension check-plant: {e}");
        ExitCode::from(2)
    };
    let mut report = match contract::check_plant(&args.fmu, args.map.as_deref(), args.assume_no_feedthrough) {
        Ok(r) => r,
        Err(e) => return fail(&e),
    };
    if report.ok() && !args.no_trial {
        for lib in &args.preload {
            if let Err(e) = webtension_core::load::preload(lib) {
                return fail(&e);
            }
        }
        let controller = args.controller.clone().or_else(|| {
            let dist = args
                .dist
                .clone()
                .or_else(|| std::env::var_os("WEBTENSION_DIST").map(PathBuf::from))
                .unwrap_or_else(|| PathBuf::from("dist"));
            Some(dist.join("TensionController.fmu")).filter(|p| p.is_file())
        });
        trial::run_trial(&mut report, &args.fmu, controller.as_deref());
    }
    println!("{}", report.text());
    if report.ok() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(2)
    }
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
    if let Cmd::CheckPlant(args) = &cli.cmd {
        return check_plant(args);
    }
    // the master's commands: exit status 2 for a refusal before any run, 1 for a run that
    // failed (webtension_core::exit, README "Exit status"), the message on stderr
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
                ExitCode::from(e.exit_status())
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
        Cmd::Design(args) => {
            return match webtension_design::cli::run(&args) {
                Ok(()) => ExitCode::SUCCESS,
                Err(e) => {
                    eprintln!("webtension design: {e}");
                    ExitCode::from(e.exit_status())
                }
            }
        }
        Cmd::Run(_) | Cmd::Sweep(_) | Cmd::CheckPlant(_) => unreachable!("handled above"),
    };
    match r {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("webtension: {e}");
            ExitCode::FAILURE
        }
    }
}
