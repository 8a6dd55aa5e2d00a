//! `webtension design`: parameter file in, design report, plots and controller parameters out.

use super::analysis::design;
use super::friction::{identify_fmu, identify_plant, FrictionId};
use super::params::DesignConfig;
use super::{plot, report, ssv};
use crate::error::DesignError;
use clap::{Args, ValueEnum};
use std::path::PathBuf;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum FrictionMode {
    /// through the WebPlant FMU if it exists, else the Rust plant model
    Auto,
    /// through the WebPlant FMU (error if missing)
    Fmu,
    /// through the Rust plant model
    Model,
    /// skip the friction identification
    Off,
}

/// Frequency-domain design of the tension and speed loops and the tension observer
/// (Lin 2003, Section IV) from plant parameters.
#[derive(Debug, Clone, Args)]
pub struct DesignArgs {
    /// Parameter file (.toml or .json) over the defaults of docs/model.md §4; omit for the defaults.
    #[arg(short, long)]
    pub params: Option<PathBuf>,
    /// Output directory for the report, plots and parameter file.
    #[arg(short, long, default_value = "design-out")]
    pub out: PathBuf,
    /// Also write the full design (transfer functions, responses, margins, ...) as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Controller parameter file (SSP .ssv); default `<out>/TensionController.ssv`.
    #[arg(long)]
    pub ssv: Option<PathBuf>,
    /// Do not write PNG plots.
    #[arg(long)]
    pub no_plots: bool,
    /// Friction identification (31), Fig. 10.
    #[arg(long, value_enum, default_value_t = FrictionMode::Auto)]
    pub friction: FrictionMode,
    /// WebPlant FMU used for the friction identification.
    #[arg(long, default_value = "dist/WebPlant.fmu")]
    pub fmu: PathBuf,
    /// Print the default parameter file (TOML) and exit.
    #[arg(long)]
    pub print_defaults: bool,
}

/// Run the design command.
pub fn run(args: &DesignArgs) -> Result<(), DesignError> {
    if args.print_defaults {
        let t = toml::to_string_pretty(&DesignConfig::default())
            .map_err(|e| DesignError::Serialize { what: "the defaults as TOML", reason: e.to_string() })?;
        print!("{t}");
        return Ok(());
    }
    let cfg = match &args.params {
        Some(p) => DesignConfig::from_file(p)?,
        None => DesignConfig::default(),
    };
    let d = design(&cfg)?;

    let friction: Option<FrictionId> = match args.friction {
        FrictionMode::Off => None,
        FrictionMode::Model => Some(identify_plant(&cfg.plant, &cfg.friction_id)?),
        FrictionMode::Fmu => Some(identify_fmu(&args.fmu, &cfg.plant, &cfg.friction_id)?),
        FrictionMode::Auto => {
            if args.fmu.exists() {
                Some(identify_fmu(&args.fmu, &cfg.plant, &cfg.friction_id)?)
            } else {
                eprintln!(
                    "note: {} not found; friction identification runs on the Rust plant model",
                    args.fmu.display()
                );
                Some(identify_plant(&cfg.plant, &cfg.friction_id)?)
            }
        }
    };

    std::fs::create_dir_all(&args.out).map_err(DesignError::io("create", &args.out))?;
    let text = report::text(&d, friction.as_ref());
    print!("{text}");
    let rpath = args.out.join("design_report.txt");
    std::fs::write(&rpath, &text).map_err(DesignError::io("write", &rpath))?;

    let cp = ssv::controller_params(&d);
    let doc = ssv::ssv_document("TensionController design (Lin 2003, Section IV)", &cp)?;
    let spath = args.ssv.clone().unwrap_or_else(|| args.out.join("TensionController.ssv"));
    if let Some(parent) = spath.parent() {
        if !parent.as_os_str().is_empty() {
            std::fs::create_dir_all(parent).map_err(DesignError::io("create", parent))?;
        }
    }
    std::fs::write(&spath, doc).map_err(DesignError::io("write", &spath))?;
    println!("\nwrote {}", rpath.display());
    println!("wrote {}", spath.display());

    if !args.no_plots {
        for p in plot::write_all(&args.out, &d, friction.as_ref())? {
            println!("wrote {}", p.display());
        }
    }
    if let Some(j) = &args.json {
        let v = serde_json::json!({
            "design": &d,
            "friction": &friction,
            "controller_params": &cp,
        });
        let s = serde_json::to_string(&v)
            .map_err(|e| DesignError::Serialize { what: "the design as JSON", reason: e.to_string() })?;
        std::fs::write(j, s).map_err(DesignError::io("write", j))?;
        println!("wrote {}", j.display());
    }
    Ok(())
}
