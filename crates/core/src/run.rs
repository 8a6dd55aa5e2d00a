//! `webtension run`: one run of a system, its trajectory as CSV or Parquet.

use super::exit::CommandError;
use super::output;
use super::setup::{self, Options, SetupError};
use super::units;
use clap::Args;
use std::path::PathBuf;

/// The options of `webtension run`.
#[derive(Args, Debug, Clone)]
#[command(
    after_help = "Examples:\n  webtension run dist/WebTensionSystem.ssp --variant LC --record plant.tension,controller.u_u --out lc.csv\n  webtension run dist/WebTensionSystem.ssp --set controller.tension_ref=\"0.3 kgf\" --stop 5s --out t.parquet\n  webtension run --fmu plant=dist/WebPlant.fmu --fmu controller=dist/TensionController.fmu \\\n      --connect plant.tension=controller.tension_meas ... --stop 1 --step 1ms"
)]
pub struct RunArgs {
    /// The SSP 1.0 archive of the system (.ssp). Without it, give the FMUs with --fmu and
    /// their connections with --connect.
    pub system: Option<PathBuf>,
    /// The .ssd variant to run: `Case4` picks Case4.ssd (or the .ssd named *_Case4)
    /// [default: SystemStructure.ssd].
    #[arg(long)]
    pub variant: Option<String>,
    /// NAME=PATH: the FMU of component NAME (replaces the SSP's, or adds one without an SSP).
    #[arg(long = "fmu", value_name = "NAME=PATH")]
    pub fmus: Vec<String>,
    /// SRC=DST: a connection `<instance>.<output>=<instance>.<input>` (added to the SSP's).
    #[arg(long = "connect", value_name = "SRC=DST")]
    pub connect: Vec<String>,
    /// Take this instance's outputs as free of its inputs, whatever its ModelStructure says
    /// (for FMUs that declare no output dependencies).
    #[arg(long = "assume-no-feedthrough", value_name = "INSTANCE")]
    pub no_feedthrough: Vec<String>,
    /// A plant mapping file (docs/plant-contract.md): the instance `plant` is a third-party roll
    /// model whose names and units it gives; the plant's variables are then named by their
    /// contract names (connections, --set, --record) and their values are in SI.
    #[arg(long = "map", value_name = "MAP.toml")]
    pub map: Option<PathBuf>,
    /// A shared library to load into the process first, its symbols global (RTLD_GLOBAL):
    /// e.g. the libpython that a pythonfmu FMU's binary expects its host to have loaded.
    #[arg(long, value_name = "LIBRARY")]
    pub preload: Vec<PathBuf>,
    /// Stop time, seconds or with a unit ("10", "500 ms") [default: the SSP's DefaultExperiment].
    #[arg(long)]
    pub stop: Option<String>,
    /// Communication step, seconds or with a unit ("1ms") [default: the SSP's fixed-step
    /// annotation].
    #[arg(long)]
    pub step: Option<String>,
    /// INSTANCE.VAR=VALUE: a parameter or an unconnected input, with a unit string as the
    /// Python side takes it ("0.5 kgf", "4.9 N", "1.2x" of the bound value, true, 3).
    #[arg(long = "set", value_name = "INSTANCE.VAR=VALUE")]
    pub sets: Vec<String>,
    /// Comma-separated `<instance>.<variable>` to record [default: every output of every FMU].
    #[arg(long)]
    pub record: Option<String>,
    /// The trajectory file: .csv or .parquet (a `time` column, one per recorded variable).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Seconds from "10", "10 s", "500 ms".
pub fn seconds(flag: &str, text: &str) -> Result<f64, crate::study::StudyProblem> {
    let wrong = |reason: String| crate::study::StudyProblem::Seconds { option: flag.into(), reason };
    let q = units::parse(text).map_err(|e| wrong(e.to_string()))?;
    if q.relative {
        return Err(wrong(format!("{text:?}: cannot be a factor")));
    }
    let s = units::unit("s").map_err(|e| wrong(e.to_string()))?;
    let x = units::si_value(&q, Some(s), None).map_err(|e| wrong(format!("{text:?}: {e}")))?;
    if !(x.is_finite()) {
        return Err(wrong(format!("{text:?}: not a finite number")));
    }
    Ok(x)
}

impl RunArgs {
    /// The system options of these arguments.
    pub fn options(&self) -> Result<Options, SetupError> {
        let fmus = self
            .fmus
            .iter()
            .map(|f| setup::split_eq("--fmu", f).map(|(n, p)| (n, PathBuf::from(p))))
            .collect::<Result<_, _>>()?;
        let connect = self.connect.iter().map(|c| setup::split_eq("--connect", c)).collect::<Result<_, _>>()?;
        let sets = self.sets.iter().map(|s| setup::split_eq("--set", s)).collect::<Result<_, _>>()?;
        if let Some(p) = &self.system {
            if !p.exists() {
                return Err(SetupError::BadOption {
                    option: "--system",
                    value: p.display().to_string(),
                    reason: "no such file".into(),
                });
            }
        }
        Ok(Options {
            ssp: self.system.clone(),
            variant: self.variant.clone(),
            fmus,
            connect,
            no_feedthrough: self.no_feedthrough.clone(),
            sets,
            preload: self.preload.clone(),
            map: self.map.clone(),
        })
    }
}

/// Runs `webtension run`.
pub fn run(args: &RunArgs) -> Result<(), CommandError> {
    use CommandError::Failed;
    let (mut p, stop, step, record) = prepare(args)?;
    let order: Vec<&str> = p.system.order.iter().map(|&i| p.system.components[i].name.as_str()).collect();
    let order = order.join(" -> ");
    let t0 = std::time::Instant::now();
    p.system.initialize(&p.start, p.start_time)?;
    let t1 = std::time::Instant::now();
    let tr = p.system.run(stop, step, false)?;
    let t2 = std::time::Instant::now();
    p.system.terminate();
    println!(
        "ran {}: {} communication points, t = {} .. {} s, step {} s, order {order}",
        args.system.as_ref().map(|s| s.display().to_string()).unwrap_or_else(|| "the FMUs".into())
            + &args.variant.as_ref().map(|v| format!(" ({v})")).unwrap_or_default(),
        tr.rows(),
        p.start_time,
        stop,
        step,
    );
    println!(
        "  load + instantiate + initialize {:.1} ms, {} steps {:.2} ms ({:.0} ns per step)",
        (t1 - t0).as_secs_f64() * 1e3,
        tr.rows() - 1,
        (t2 - t1).as_secs_f64() * 1e3,
        (t2 - t1).as_secs_f64() * 1e9 / (tr.rows().max(2) - 1) as f64
    );
    if let Some(out) = &args.out {
        output::write_trajectory(out, &tr).map_err(Failed)?;
        println!("wrote {}: {} rows, time + {} columns", out.display(), tr.rows(), record.len());
    }
    let last = &tr.data[(tr.rows() - 1) * tr.names.len()..];
    for (name, x) in tr.names.iter().zip(last).skip(1).take(12) {
        println!("  {name:32} {x:>14.6}  (at t = {} s)", last[0]);
    }
    if record.len() > 12 {
        println!("  ... {} more", record.len() - 12);
    }
    Ok(())
}

/// Everything `run` checks and sets up before the first FMU call: a problem here is a refusal.
fn prepare(args: &RunArgs) -> Result<(setup::Prepared, f64, f64, Vec<String>), SetupError> {
    let stop = args.stop.as_deref().map(|s| seconds("--stop", s)).transpose()?;
    let step = args.step.as_deref().map(|s| seconds("--step", s)).transpose()?;
    if let Some(out) = &args.out {
        match out.extension().and_then(|e| e.to_str()) {
            Some("csv" | "parquet") => {}
            _ => {
                return Err(SetupError::BadOption {
                    option: "--out",
                    value: out.display().to_string(),
                    reason: "give a .csv or a .parquet file".into(),
                })
            }
        }
    }
    let opts = args.options()?;
    let mut p = setup::prepare(&opts)?;
    let stop = stop
        .or(p.stop_time)
        .ok_or(SetupError::Missing("no stop time: give --stop (the SSP has no DefaultExperiment stopTime)"))?;
    let step = step
        .or(p.step_size)
        .ok_or(SetupError::Missing("no communication step: give --step (the SSP has no fixed-step annotation)"))?;
    if step.is_nan() || step <= 0.0 {
        return Err(SetupError::BadOption {
            option: "--step",
            value: format!("{step} s"),
            reason: "must be positive".into(),
        });
    }
    if stop < p.start_time {
        return Err(SetupError::BadOption {
            option: "--stop",
            value: format!("{stop} s"),
            reason: format!("before the start time {} s", p.start_time),
        });
    }
    let record: Vec<String> = match &args.record {
        Some(r) => r.split(',').map(|s| s.trim().to_string()).filter(|s| !s.is_empty()).collect(),
        None => p
            .system
            .components
            .iter()
            .flat_map(|c| {
                c.md.variables
                    .iter()
                    .filter(|v| v.causality == "output")
                    .map(move |v| format!("{}.{}", c.name, c.seen_as(&v.name)))
            })
            .collect(),
    };
    p.system.prepare(&record)?;
    Ok((p, stop, step, record))
}
