//! `webtension sweep`: a batch study (docs/studies.md) run in parallel on worker threads,
//! with the result table of `webtension-cosim sweep` (same columns, run ids, parts and
//! resume rule), so that a study started by one master can be finished by the other.
//!
//! Each worker thread owns its own two FMU instances and reuses them from run to run with
//! `fmi2Reset` (a failed run drops them: the next run starts on fresh ones). Only the main
//! thread writes results, as they arrive: a part file every `--flush-rows` rows or 2 s.

use super::contract::ContractError;
use super::exit::CommandError;
use super::metrics;
use super::output::{self, Column, Named};
use super::pair::{as_f64, Pair};
use super::study::{self, Infos, Run, Study, StudyError, Val};
use super::system::System;
use clap::Args;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// The options of `webtension sweep` (those of `webtension-cosim sweep`, `--threads` for
/// `--workers`).
#[derive(Args, Debug, Clone)]
#[command(
    after_help = "Examples:\n  webtension sweep --case Case4 --set controller.C_hat=0.8x,1.0x,1.2x --set controller.tension_ref=\"0.3 kgf,0.5 kgf\" --out s.parquet\n  webtension sweep study.toml --threads 2 --out study.parquet      (run again to resume)"
)]
pub struct SweepArgs {
    /// Study file (TOML, docs/studies.md); inline options add to it.
    pub study: Option<PathBuf>,
    /// Base case: Case1 Case2 Case3 Case4 LC Case5 [default: Case4].
    #[arg(long)]
    pub case: Option<String>,
    /// NAME=VALUE (fixed) or NAME=V1,V2,... (a grid axis); values with units ("0.5 kgf", "1.2x").
    #[arg(long = "set", value_name = "NAME=VALUE[,VALUE...]")]
    pub sets: Vec<String>,
    /// NAME=LOW..HIGH: a sampled axis (with --samples).
    #[arg(long = "sample", value_name = "NAME=LOW..HIGH")]
    pub sample: Vec<String>,
    /// Number of samples of the sampled axes.
    #[arg(long)]
    pub samples: Option<i64>,
    /// Sampling: lhs (Latin hypercube, default) or mc (Monte Carlo).
    #[arg(long)]
    pub method: Option<String>,
    /// Seed of the samples [default: 0].
    #[arg(long)]
    pub seed: Option<u64>,
    /// Stop time, s or with a unit [default: the study file or 10 s].
    #[arg(long)]
    pub stop: Option<String>,
    /// Communication step [default: the study file or 1 ms].
    #[arg(long)]
    pub step: Option<String>,
    /// Trajectories to keep per run (comma-separated), in OUT.trajectories/.
    #[arg(long)]
    pub record: Option<String>,
    /// Result table, .parquet.
    #[arg(long, default_value = "study.parquet")]
    pub out: PathBuf,
    /// Worker threads [default: one per core].
    #[arg(long)]
    pub threads: Option<usize>,
    /// Write the rows every N runs (or 2 s).
    #[arg(long, default_value_t = 16)]
    pub flush_rows: usize,
    /// Run the failed runs of an earlier attempt again.
    #[arg(long)]
    pub retry_failed: bool,
    /// List the runs and their ids, run nothing.
    #[arg(long)]
    pub dry_run: bool,
    /// No progress bar (it is off anyway when stderr is not a terminal).
    #[arg(long)]
    pub quiet: bool,
    /// The plant FMU [default: DIST/WebPlant.fmu].
    #[arg(long)]
    pub plant: Option<PathBuf>,
    /// The controller FMU [default: DIST/TensionController.fmu].
    #[arg(long)]
    pub controller: Option<PathBuf>,
    /// Folder of the FMUs [default: $WEBTENSION_DIST or dist/].
    #[arg(long)]
    pub dist: Option<PathBuf>,
    /// A plant mapping file (docs/plant-contract.md): the plant's names and units as the
    /// contract's [default: the study's `plant_map`].
    #[arg(long = "map", value_name = "MAP.toml")]
    pub map: Option<PathBuf>,
    /// Take the plant's outputs as free of its inputs (a plant that declares no dependencies).
    #[arg(long)]
    pub assume_no_feedthrough: bool,
    /// A shared library to load first with RTLD_GLOBAL (the libpython of a pythonfmu plant).
    #[arg(long, value_name = "LIBRARY")]
    pub preload: Vec<PathBuf>,
}

fn study_of(args: &SweepArgs) -> Result<Study, StudyError> {
    let one = StudyError::one;
    let mut study = match &args.study {
        Some(p) => study::load_study(p)?,
        None => Study {
            name: args.out.file_stem().and_then(|s| s.to_str()).unwrap_or("study").to_string(),
            ..Default::default()
        },
    };
    let (fixed, axes) = study::inline(&args.sets, &args.sample)?;
    if let Some(c) = &args.case {
        study.case = c.clone();
    }
    for (k, v) in fixed {
        match study.set.iter_mut().find(|(n, _)| *n == k) {
            Some(slot) => slot.1 = v,
            None => study.set.push((k, v)),
        }
    }
    study.axes.extend(axes);
    if let Some(n) = args.samples {
        study.samples = n;
    }
    if let Some(m) = &args.method {
        study.method = m.clone();
    }
    if let Some(s) = args.seed {
        study.seed = s;
    }
    if let Some(s) = &args.stop {
        study.stop_time = crate::run::seconds("--stop", s).map_err(one)?;
    }
    if let Some(s) = &args.step {
        study.step_size = crate::run::seconds("--step", s).map_err(one)?;
    }
    if let Some(r) = &args.record {
        study.record = r.split(',').map(|s| s.trim().to_string()).filter(|s| !s.is_empty()).collect();
    }
    if args.assume_no_feedthrough {
        study.assume_no_feedthrough = true;
    }
    Ok(study)
}

fn fmu_paths(args: &SweepArgs, study: &Study) -> Result<(PathBuf, PathBuf), String> {
    let dist = args
        .dist
        .clone()
        .or_else(|| std::env::var_os("WEBTENSION_DIST").map(PathBuf::from))
        .unwrap_or_else(|| "dist".into());
    let plant = args.plant.clone().or_else(|| study.plant.clone()).unwrap_or_else(|| dist.join("WebPlant.fmu"));
    let controller = args
        .controller
        .clone()
        .or_else(|| study.controller.clone())
        .unwrap_or_else(|| dist.join("TensionController.fmu"));
    let missing: Vec<String> =
        [&plant, &controller].iter().filter(|p| !p.exists()).map(|p| p.display().to_string()).collect();
    if !missing.is_empty() {
        return Err(format!(
            "{} not found; build the FMUs with ./build-fmu, or pass --plant/--controller or --dist",
            missing.join(", ")
        ));
    }
    Ok((plant, controller))
}

// ------------------------------------------------------------------------------ a run

/// What every worker needs to run a study's runs.
#[derive(Clone, Debug)]
pub struct Settings {
    /// The plant FMU.
    pub plant: PathBuf,
    /// The controller FMU.
    pub controller: PathBuf,
    /// Take the plant's outputs as free of its inputs.
    pub no_feedthrough: bool,
    /// The plant's mapping onto the contract.
    pub coupling: super::contract::Aliases,
    /// The study's case.
    pub case: String,
    /// Stop time \[s\].
    pub stop_time: f64,
    /// Communication step \[s\].
    pub step_size: f64,
    /// Settling band \[N\].
    pub settle_band: f64,
    /// Trajectories to keep.
    pub record: Vec<String>,
}

impl Settings {
    /// The settings of `study` on the pair `pair`.
    pub fn of(study: &Study, pair: &Pair) -> Settings {
        Settings {
            plant: pair.plant.clone(),
            controller: pair.controller.clone(),
            no_feedthrough: pair.no_feedthrough,
            coupling: pair.coupling.clone(),
            case: study.case.clone(),
            stop_time: study.stop_time,
            step_size: study.step_size,
            settle_band: study.settle_band,
            record: study.record.clone(),
        }
    }
}

/// A result-table row (docs/studies.md, "The result table").
#[derive(Clone, Debug, Default)]
pub struct Row {
    /// The run's id.
    pub run_id: String,
    /// Its position in the study.
    pub run_index: i64,
    /// Its axis values.
    pub axes: Vec<(String, Val)>,
    /// The metrics, in the order of [`metrics::COLUMNS`].
    pub metrics: [Option<f64>; 9],
    /// "ok" or "failed".
    pub status: String,
    /// Why a failed run failed (the FMU's message).
    pub error: Option<String>,
    /// Wall time of the run \[s\].
    pub wall_s: Option<f64>,
    /// Of which the set-up (reset, start values, initialization) \[s\].
    pub setup_s: Option<f64>,
    /// host:pid:thread of the worker.
    pub worker: Option<String>,
}

fn hostname() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .or_else(|_| std::fs::read_to_string("/etc/hostname"))
        .map(|s| s.trim().to_string())
        .unwrap_or_else(|_| "localhost".into())
}

/// One worker's FMUs, reused from run to run.
pub struct Runner {
    s: Settings,
    system: Option<System>,
    pair: Pair,
    worker: String,
}

impl Runner {
    /// A runner of the study of `s`, named `worker` in the rows.
    pub fn new(s: Settings, worker: String) -> Result<Self, String> {
        let pair = Pair::open(&s.plant, &s.controller, s.coupling.clone(), s.no_feedthrough)?;
        Ok(Runner { s, system: None, pair, worker })
    }

    /// What a run records: what the metrics need, then the study's record.
    fn record(&self) -> Vec<String> {
        let mut record: Vec<String> = metrics::NEEDS.iter().map(|s| s.to_string()).collect();
        for r in &self.s.record {
            if !record.contains(r) {
                record.push(r.clone());
            }
        }
        record
    }

    /// The run's trajectory (what the metrics need, then the study's record) and its set-up time.
    fn simulate(&mut self, run: &Run) -> Result<(super::system::Trajectory, f64), String> {
        let t0 = Instant::now();
        let starts = self.pair.starts(&self.s.case, run);
        if self.system.is_none() {
            self.system = Some(self.pair.system(&self.record())?);
        }
        let sys = self.system.as_mut().expect("made above");
        sys.initialize(&self.pair.fmu_starts(&starts), 0.0)?;
        let setup = t0.elapsed().as_secs_f64();
        Ok((sys.run(self.s.stop_time, self.s.step_size, false)?, setup))
    }

    /// Runs `run` (a failure is a failed row with the FMU's message; the next run then starts
    /// on fresh instances).
    pub fn run(&mut self, run: &Run) -> (Row, Option<super::system::Trajectory>) {
        let t0 = Instant::now();
        let result = self.simulate(run).map_err(|e| format!("MasterError: {e}"));
        if result.is_err() {
            self.system = None; // the next run starts on fresh instances
        }
        let profile = self.pair.profile(&self.pair.starts(&self.s.case, run), self.s.settle_band);
        let (mut row, traj) = outcome(run, result, &profile, &self.s.record);
        row.wall_s = Some(t0.elapsed().as_secs_f64());
        row.worker = Some(self.worker.clone());
        (row, traj)
    }
}

/// The row of a run (docs/studies.md, "What a run does" and "Metrics") from what its engine
/// gave: the trajectory of what the metrics need (tension, u_u, u_r) and then `record`, and
/// the set-up time; or the engine's error (`"<kind>: <message>"`). A tension that is not finite
/// fails the run. The trajectory returned is `time` and `record` (None without a record).
/// `wall_s` and `worker` are the caller's to fill in.
pub fn outcome(
    run: &Run,
    result: Result<(super::system::Trajectory, f64), String>,
    profile: &metrics::Profile,
    record: &[String],
) -> (Row, Option<super::system::Trajectory>) {
    let mut row =
        Row { run_id: run.run_id.clone(), run_index: run.index as i64, axes: run.axes.clone(), ..Default::default() };
    let checked = result.and_then(|(tr, setup)| {
        let tension = tr.column(1);
        match tension.iter().position(|x| !x.is_finite()) {
            Some(bad) => Err(format!(
                "FloatingPointError: the tension diverged (not finite at t = {} s)",
                study::py_float(tr.data[bad * tr.names.len()])
            )),
            None => Ok((tr, tension, setup)),
        }
    });
    match checked {
        Ok((tr, tension, setup)) => {
            row.metrics = metrics::metrics(&tr.column(0), &tension, &tr.column(2), &tr.column(3), profile).map(Some);
            row.status = "ok".into();
            row.setup_s = Some(setup);
            if record.is_empty() {
                return (row, None);
            }
            // time + the recorded names (columns after the three the metrics need)
            let mut names = vec!["time".to_string()];
            let mut cols = vec![0];
            for r in record {
                names.push(r.clone());
                cols.push(1 + tr.names[1..].iter().position(|n| n == r).unwrap_or(0));
            }
            let w = tr.names.len();
            let data = tr.data.chunks_exact(w).flat_map(|row| cols.iter().map(move |&j| row[j])).collect();
            (row, Some(super::system::Trajectory { names, data }))
        }
        Err(e) => {
            row.metrics = [Some(f64::NAN); 9];
            row.status = "failed".into();
            row.error = Some(e);
            row.setup_s = Some(f64::NAN);
            (row, None)
        }
    }
}

// ------------------------------------------------------------------------------ the table

/// A problem of a result table (docs/studies.md, "The result table"): its files, or a table
/// whose runs belong to another study.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum TableError {
    /// A file or folder of the table that cannot be read or written.
    #[error("{}: {reason}", path.display())]
    File {
        /// The file or folder.
        path: PathBuf,
        /// The system's or the parser's message.
        reason: String,
    },
    /// The Parquet (or CSV) reader or writer failed; its message names the file.
    #[error("{0}")]
    Output(String),
    /// The parts folder holds the runs of another study (resuming would mix two studies).
    #[error(
        "{}: its runs so far belong to another study ({} differ: {}); give another --out or remove {}",
        out.display(),
        keys.join(", "),
        changes.join("; "),
        parts.display()
    )]
    OtherStudy {
        /// The table.
        out: PathBuf,
        /// Its parts folder.
        parts: PathBuf,
        /// The keys of the study's description that differ.
        keys: Vec<String>,
        /// "key was X, now Y" for each.
        changes: Vec<String>,
    },
}

impl From<TableError> for String {
    fn from(e: TableError) -> String {
        e.to_string()
    }
}

fn file_error(path: &std::path::Path) -> impl Fn(std::io::Error) -> TableError + '_ {
    move |e| TableError::File { path: path.to_path_buf(), reason: e.to_string() }
}

/// The result table of a study: its parts folder, what it is for, its schema.
pub struct Store {
    out: PathBuf,
    parts: PathBuf,
    trajectories: PathBuf,
    axis_types: Vec<(String, super::md::VarType)>,
    description: serde_json::Value,
    metadata: Vec<(String, String)>,
    pending: Vec<Row>,
    /// Rows written to parts by this store.
    pub rows_written: usize,
    last_flush: Instant,
}

fn with_suffix(p: &Path, suffix: &str) -> PathBuf {
    let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("study.parquet");
    p.with_file_name(format!("{name}{suffix}"))
}

fn json_sorted(v: &serde_json::Value) -> String {
    // serde_json's maps are sorted (BTreeMap), as Python's sort_keys=True
    serde_json::to_string(v).expect("json")
}

fn same_number(a: &serde_json::Value, b: &serde_json::Value) -> bool {
    match (a.as_f64(), b.as_f64()) {
        (Some(x), Some(y)) => x == y,
        _ => a == b,
    }
}

impl Store {
    /// The table `out` (.parquet) of `study` planned as `runs` on `pair`: its schema (axis
    /// columns typed as their variables) and what identifies it (kept as metadata, checked on
    /// resume). Nothing is read or written yet ([`Store::open`]).
    pub fn new(out: &Path, study: &Study, pair: &Pair, runs: &[Run]) -> Store {
        let names = study::axis_names(study);
        let md_of = |n: &str| if n.starts_with("plant.") { &pair.plant_md } else { &pair.controller_md };
        let var_of = |n: &str| md_of(n).variable(n.split_once('.').map(|x| x.1).unwrap_or(n));
        let axis_types: Vec<(String, super::md::VarType)> =
            names.iter().filter_map(|n| Some((n.clone(), var_of(n)?.ty))).collect();
        let mut units: BTreeMap<String, String> =
            metrics::COLUMNS.iter().map(|(n, u)| (n.to_string(), u.to_string())).collect();
        units.insert("wall_s".into(), "s".into());
        units.insert("setup_s".into(), "s".into());
        for n in &names {
            units.insert(n.clone(), var_of(n).and_then(|v| v.unit.clone()).unwrap_or_default());
        }
        let fixed: BTreeMap<String, serde_json::Value> = runs
            .first()
            .map(|r| {
                r.values
                    .iter()
                    .filter(|(k, _)| !r.axes.iter().any(|(a, _)| a == k))
                    .map(|(k, v)| (k.clone(), val_json(v)))
                    .collect()
            })
            .unwrap_or_default();
        let description = study::describe(study);
        let metadata = vec![
            ("webtension.study".to_string(), json_sorted(&description)),
            ("webtension.units".to_string(), serde_json::to_string(&units).expect("json")),
            ("webtension.fixed".to_string(), serde_json::to_string(&fixed).expect("json")),
        ];
        Store {
            out: out.to_path_buf(),
            parts: with_suffix(out, ".parts"),
            trajectories: with_suffix(out, ".trajectories"),
            axis_types,
            description,
            metadata,
            pending: Vec::new(),
            rows_written: 0,
            last_flush: Instant::now(),
        }
    }

    /// The folder of the parts (rows written as they arrive).
    pub fn parts(&self) -> &Path {
        &self.parts
    }

    /// Keeps `row` (and the trajectory of its run, written now) until the next flush.
    pub fn add(&mut self, row: Row, trajectory: Option<&super::system::Trajectory>) -> Result<(), TableError> {
        if let Some(tr) = trajectory {
            self.write_trajectory(&row.run_id, tr)?;
        }
        self.pending.push(row);
        Ok(())
    }

    fn columns(&self, rows: &[Row]) -> Vec<Named> {
        let mut cols = vec![
            Named {
                name: "run_id".into(),
                required: true,
                column: Column::Str(rows.iter().map(|r| Some(r.run_id.clone())).collect()),
            },
            Named {
                name: "run_index".into(),
                required: false,
                column: Column::I64(rows.iter().map(|r| Some(r.run_index)).collect()),
            },
        ];
        for (name, ty) in &self.axis_types {
            let get = |r: &Row| r.axes.iter().find(|(n, _)| n == name).map(|(_, v)| *v);
            let column = match ty {
                super::md::VarType::Boolean => Column::Bool(
                    rows.iter()
                        .map(|r| match get(r) {
                            Some(Val::Bool(b)) => Some(b),
                            _ => None,
                        })
                        .collect(),
                ),
                super::md::VarType::Integer | super::md::VarType::Enumeration => Column::I64(
                    rows.iter()
                        .map(|r| match get(r) {
                            Some(Val::Int(i)) => Some(i),
                            _ => None,
                        })
                        .collect(),
                ),
                _ => Column::F64(rows.iter().map(|r| as_f64(get(r))).collect()),
            };
            cols.push(Named { name: name.clone(), required: false, column });
        }
        for (j, (name, _)) in metrics::COLUMNS.iter().enumerate() {
            cols.push(Named {
                name: name.to_string(),
                required: false,
                column: Column::F64(rows.iter().map(|r| r.metrics[j]).collect()),
            });
        }
        let s = |f: fn(&Row) -> Option<String>| Column::Str(rows.iter().map(f).collect());
        cols.push(Named { name: "status".into(), required: false, column: s(|r| Some(r.status.clone())) });
        cols.push(Named { name: "error".into(), required: false, column: s(|r| r.error.clone()) });
        cols.push(Named {
            name: "wall_s".into(),
            required: false,
            column: Column::F64(rows.iter().map(|r| r.wall_s).collect()),
        });
        cols.push(Named {
            name: "setup_s".into(),
            required: false,
            column: Column::F64(rows.iter().map(|r| r.setup_s).collect()),
        });
        cols.push(Named { name: "worker".into(), required: false, column: s(|r| r.worker.clone()) });
        cols
    }

    /// Creates or checks the parts folder (a folder of another study is refused, naming what
    /// differs); the rows already there.
    pub fn open(&self) -> Result<Vec<Row>, TableError> {
        std::fs::create_dir_all(&self.parts).map_err(file_error(&self.parts))?;
        for e in std::fs::read_dir(&self.parts).map_err(file_error(&self.parts))?.flatten() {
            let n = e.file_name().to_string_lossy().to_string();
            if n.starts_with('.') && n.ends_with(".tmp") {
                let _ = std::fs::remove_file(e.path());
            }
        }
        let marker = self.parts.join("study.json");
        if marker.exists() {
            let old: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(&marker).map_err(file_error(&marker))?)
                    .map_err(|e| TableError::File { path: marker.clone(), reason: e.to_string() })?;
            let keys = ["case", "axes", "stop_time", "step_size", "settle_band", "record"];
            let null = serde_json::Value::Null;
            let diff: Vec<String> = keys
                .iter()
                .copied()
                .filter(|k| !same_number(old.get(k).unwrap_or(&null), self.description.get(k).unwrap_or(&null)))
                .map(String::from)
                .collect();
            if !diff.is_empty() {
                let what: Vec<String> = diff
                    .iter()
                    .map(|k| {
                        format!(
                            "{k} was {}, now {}",
                            old.get(k.as_str()).unwrap_or(&null),
                            self.description.get(k.as_str()).unwrap_or(&null)
                        )
                    })
                    .collect();
                return Err(TableError::OtherStudy {
                    out: self.out.clone(),
                    parts: self.parts.clone(),
                    keys: diff,
                    changes: what,
                });
            }
        } else {
            if self.out.exists() {
                // a finished table without its parts: its rows count
                let (cols, kv) = output::read_parquet(&self.out).map_err(TableError::Output)?;
                let imported = self.parts.join(format!("part-{:020}-imported.parquet", 0));
                output::write_parquet(&imported, &cols, &kv).map_err(TableError::Output)?;
            }
            let text = serde_json::to_string_pretty(&self.description)
                .map_err(|e| TableError::File { path: marker.clone(), reason: e.to_string() })?
                + "\n";
            let tmp = self.parts.join(format!(".study.json.{}.tmp", std::process::id()));
            std::fs::write(&tmp, text).and_then(|_| std::fs::rename(&tmp, &marker)).map_err(file_error(&marker))?;
        }
        self.read_parts()
    }

    fn part_files(&self) -> Vec<PathBuf> {
        let mut v: Vec<PathBuf> = std::fs::read_dir(&self.parts)
            .map(|d| {
                d.flatten()
                    .map(|e| e.path())
                    .filter(|p| {
                        p.file_name()
                            .and_then(|n| n.to_str())
                            .is_some_and(|n| n.starts_with("part-") && n.ends_with(".parquet"))
                    })
                    .collect()
            })
            .unwrap_or_default();
        v.sort();
        v
    }

    fn read_parts(&self) -> Result<Vec<Row>, TableError> {
        let mut rows = Vec::new();
        for file in self.part_files() {
            let (cols, _) = output::read_parquet(&file).map_err(TableError::Output)?;
            let col = |n: &str| cols.iter().find(|c| c.name == n).map(|c| &c.column);
            let n = cols.first().map(|c| c.column.len()).unwrap_or(0);
            for i in 0..n {
                let s = |name: &str| match col(name) {
                    Some(Column::Str(v)) => v[i].clone(),
                    _ => None,
                };
                let f = |name: &str| match col(name) {
                    Some(Column::F64(v)) => v[i],
                    Some(Column::I64(v)) => v[i].map(|x| x as f64),
                    _ => None,
                };
                let mut row = Row {
                    run_id: s("run_id").ok_or_else(|| TableError::File {
                        path: file.clone(),
                        reason: "a row without a run_id".into(),
                    })?,
                    run_index: match col("run_index") {
                        Some(Column::I64(v)) => v[i].unwrap_or(-1),
                        _ => -1,
                    },
                    status: s("status").unwrap_or_default(),
                    error: s("error"),
                    wall_s: f("wall_s"),
                    setup_s: f("setup_s"),
                    worker: s("worker"),
                    ..Default::default()
                };
                for (j, (m, _)) in metrics::COLUMNS.iter().enumerate() {
                    row.metrics[j] = f(m);
                }
                for (name, _) in &self.axis_types {
                    let v = match col(name) {
                        Some(Column::F64(v)) => v[i].map(Val::Real),
                        Some(Column::I64(v)) => v[i].map(Val::Int),
                        Some(Column::Bool(v)) => v[i].map(Val::Bool),
                        _ => None,
                    };
                    if let Some(v) = v {
                        row.axes.push((name.clone(), v));
                    }
                }
                rows.push(row);
            }
        }
        Ok(rows)
    }

    /// Whether the rows kept should be written: `every_rows` of them, or some for `every_s`.
    pub fn due(&self, every_rows: usize, every_s: f64) -> bool {
        self.pending.len() >= every_rows
            || (!self.pending.is_empty() && self.last_flush.elapsed() >= Duration::from_secs_f64(every_s))
    }

    /// Writes the rows kept as a new part (atomically).
    pub fn flush(&mut self) -> Result<(), TableError> {
        if self.pending.is_empty() {
            return Ok(());
        }
        let ns = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_nanos()).unwrap_or(0);
        let name = format!("part-{ns:020}-{}.parquet", std::process::id());
        output::write_parquet(&self.parts.join(name), &self.columns(&self.pending), &self.metadata)
            .map_err(TableError::Output)?;
        self.rows_written += self.pending.len();
        self.pending.clear();
        self.last_flush = Instant::now();
        Ok(())
    }

    fn write_trajectory(&self, run_id: &str, tr: &super::system::Trajectory) -> Result<(), TableError> {
        std::fs::create_dir_all(&self.trajectories).map_err(file_error(&self.trajectories))?;
        output::write_trajectory(&self.trajectories.join(format!("{run_id}.parquet")), tr).map_err(TableError::Output)
    }

    /// One row per run of `run_ids` (in that order), the last written of each; written to `out`.
    pub fn consolidate(&self, run_ids: &[String]) -> Result<Vec<Row>, TableError> {
        let rows = self.read_parts()?;
        let mut last: BTreeMap<&str, usize> = BTreeMap::new();
        for (i, r) in rows.iter().enumerate() {
            last.insert(&r.run_id, i);
        }
        let table: Vec<Row> = run_ids.iter().filter_map(|id| last.get(id.as_str()).map(|&i| rows[i].clone())).collect();
        output::write_parquet(&self.out, &self.columns(&table), &self.metadata).map_err(TableError::Output)?;
        Ok(table)
    }
}

// ------------------------------------------------------------------------------ the sweep

/// What a sweep did.
pub struct Summary {
    /// Rows of the table (one per run of the study).
    pub rows: usize,
    /// Runs made by this call.
    pub ran: usize,
    /// Of which failed.
    pub failed: usize,
    /// Rows of the table with status "failed" (this call's and earlier ones').
    pub failed_rows: usize,
    /// Wall time of the runs, s.
    pub seconds: f64,
    /// Worker threads.
    pub threads: usize,
}

/// Runs `webtension sweep`: refused before any run ([`CommandError::Refused`], exit status
/// 2), or a table that could not be kept once runs were made ([`CommandError::Failed`], 1).
pub fn sweep(args: &SweepArgs) -> Result<Summary, CommandError> {
    use CommandError::{Failed, Refused};
    let refused = |e: StudyError| {
        let lines: Vec<String> = e.problems.iter().map(|p| format!("  {p}")).collect();
        format!("the study was refused before any run:\n{}", lines.join("\n"))
    };
    let study = study_of(args).map_err(|e| Refused(refused(e)))?;
    if args.out.extension().and_then(|e| e.to_str()) != Some("parquet") {
        return Err(Refused(format!(
            "--out {}: the result table is Parquet; give a name ending in .parquet",
            args.out.display()
        )));
    }
    super::log::install();
    for lib in &args.preload {
        crate::load::preload(lib).map_err(Refused)?;
    }
    let (plant, controller) = fmu_paths(args, &study).map_err(Refused)?;
    let map = args.map.as_ref().or(study.plant_map.as_ref());
    let (pair, report) = Pair::checked(&plant, &controller, map.map(|m| m.as_path()), study.assume_no_feedthrough)
        .map_err(|e| {
            Refused(match e {
                super::pair::PairError::Contract(ContractError::Refused { .. }) => {
                    let lines: Vec<String> = e.to_string().lines().map(|l| format!("  {l}")).collect();
                    format!("the study was refused before any run:\n{}", lines.join("\n"))
                }
                e => e.to_string(),
            })
        })?;
    if !report.summary().is_empty() && !args.quiet {
        eprintln!("{}", report.summary());
    }
    let infos = Infos { plant: &pair.plant_md, controller: &pair.controller_md, coupling: &pair.coupling };
    let runs = study::plan(&study, &infos).map_err(|e| Refused(refused(e)))?;
    if runs.is_empty() {
        return Err(Refused(refused(StudyError::one(study::StudyProblem::NoRuns))));
    }
    if args.dry_run {
        for r in &runs {
            let axes: Vec<String> = r.axes.iter().map(|(k, v)| format!("{k}={}", val_repr(v))).collect();
            println!("{} {}", r.run_id, axes.join(" "));
        }
        eprintln!("{} runs", runs.len());
        return Ok(Summary { rows: 0, ran: 0, failed: 0, failed_rows: 0, seconds: 0.0, threads: 0 });
    }
    let mut store = Store::new(&args.out, &study, &pair, &runs);
    let have = store.open().map_err(|e| Refused(e.to_string()))?;
    let done: BTreeSet<String> =
        have.iter().filter(|r| !args.retry_failed || r.status == "ok").map(|r| r.run_id.clone()).collect();
    let todo: Vec<Run> = runs.iter().filter(|r| !done.contains(&r.run_id)).cloned().collect();
    let n_done = runs.len() - todo.len();
    if n_done > 0 {
        eprintln!(
            "{}: {n_done} of {} runs have a row already; running the other {}",
            args.out.display(),
            runs.len(),
            todo.len()
        );
    }
    let threads =
        args.threads.unwrap_or_else(|| std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)).max(1);
    let settings = Settings::of(&study, &pair);
    let t0 = Instant::now();
    let mut failed = 0;
    if !todo.is_empty() {
        let bar = if args.quiet || !std::io::IsTerminal::is_terminal(&std::io::stderr()) {
            indicatif::ProgressBar::hidden()
        } else {
            indicatif::ProgressBar::new(runs.len() as u64)
        };
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "runs {bar:30} {pos}/{len} [{elapsed_precise}<{eta_precise}, {per_sec}] {msg}",
            )
            .expect("template"),
        );
        bar.set_position(n_done as u64);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .thread_name(|i| format!("webtension-sweep-{i}"))
            .build()
            .map_err(|e| Refused(format!("cannot start {threads} worker threads: {e}")))?;
        let next = AtomicUsize::new(0);
        let stop = AtomicBool::new(false);
        let (tx, rx) = mpsc::channel::<Result<(Row, Option<super::system::Trajectory>), String>>();
        let host = hostname();
        let mut result: Result<(), String> = Ok(());
        pool.in_place_scope(|scope| {
            for w in 0..threads {
                let tx = tx.clone();
                let (next, stop, todo, settings) = (&next, &stop, &todo, &settings);
                let worker = format!("{host}:{}:{w}", std::process::id());
                scope.spawn(move |_| {
                    let mut runner = match Runner::new(settings.clone(), worker) {
                        Ok(r) => r,
                        Err(e) => {
                            let _ = tx.send(Err(e));
                            return;
                        }
                    };
                    while !stop.load(Ordering::Relaxed) {
                        let i = next.fetch_add(1, Ordering::Relaxed);
                        let Some(run) = todo.get(i) else { break };
                        if tx.send(Ok(runner.run(run))).is_err() {
                            break;
                        }
                    }
                });
            }
            drop(tx);
            for msg in rx.iter() {
                let step = (|| -> Result<(), String> {
                    let (row, traj) = msg?;
                    failed += (row.status != "ok") as usize;
                    store.add(row, traj.as_ref()).map_err(String::from)?;
                    bar.inc(1);
                    if failed > 0 {
                        bar.set_message(format!("failed={failed}"));
                    }
                    if store.due(args.flush_rows.max(1), 2.0) {
                        store.flush().map_err(String::from)?;
                    }
                    Ok(())
                })();
                if let Err(e) = step {
                    stop.store(true, Ordering::Relaxed);
                    result = Err(e);
                    break;
                }
            }
        });
        bar.finish_and_clear();
        store.flush().map_err(|e| Failed(e.to_string()))?;
        result.map_err(Failed)?;
    }
    let seconds = t0.elapsed().as_secs_f64();
    let ids: Vec<String> = runs.iter().map(|r| r.run_id.clone()).collect();
    let table = store.consolidate(&ids).map_err(|e| Failed(e.to_string()))?;
    let failed_rows = table.iter().filter(|r| r.status != "ok").count();
    Ok(Summary { rows: table.len(), ran: todo.len(), failed, failed_rows, seconds, threads })
}

fn val_repr(v: &Val) -> String {
    match v {
        Val::Real(x) => study::py_float(*x),
        Val::Int(i) => i.to_string(),
        Val::Bool(b) => if *b { "True" } else { "False" }.into(),
    }
}

fn val_json(v: &Val) -> serde_json::Value {
    match v {
        Val::Real(x) => serde_json::json!(x),
        Val::Int(i) => serde_json::json!(i),
        Val::Bool(b) => serde_json::json!(b),
    }
}

/// `webtension sweep` as the command line runs it.
pub fn main(args: &SweepArgs) -> Result<(), crate::exit::CommandError> {
    let s = sweep(args)?;
    if s.threads > 0 {
        println!(
            "wrote {}: {} rows ({} run now on {} threads in {:.2} s, {:.0} runs/s, {} failed)",
            args.out.display(),
            s.rows,
            s.ran,
            s.threads,
            s.seconds,
            if s.seconds > 0.0 { s.ran as f64 / s.seconds } else { 0.0 },
            s.failed
        );
    }
    // as webtension-cosim sweep: the table is not all "ok" (this call's runs or earlier ones')
    if s.failed_rows > 0 {
        return Err(crate::exit::CommandError::Failed(format!(
            "{} of {} runs failed (their rows in {} say why; --retry-failed runs them again)",
            s.failed_rows,
            s.rows,
            args.out.display()
        )));
    }
    Ok(())
}
