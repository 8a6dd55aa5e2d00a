//! The plant and the controller coupled as docs/interface.md §4 says: what one run of the
//! pair is, as data, for any master.
//!
//! A [`Pair`] is the two FMUs (the plant possibly a third-party model seen through its
//! mapping, [`crate::contract`]). For a run of a study ([`crate::study::Run`]) it gives the
//! start values (docs/studies.md "What a run does": the case's controller values, the run's
//! values, the set point, the initial tension of docs/model.md §5.2), both in SI by contract
//! name ([`Starts`]) and as each FMU takes them ([`Pair::fmu_starts`]: the model's names and
//! declared units), and the whole coupled run as a [`SystemSpec`]. The Rust master builds its
//! [`System`] from the same parts; the Python package's FMPy engine executes the spec. One
//! definition, two engines, the same doubles.

use crate::contract::{self, Aliases, ContractError, Report};
use crate::md::ModelDescription;
use crate::metrics::Profile;
use crate::spec::SystemSpec;
use crate::study::{self, Run, Val, Values};
use crate::system::{Component, Conversion, Link, RunError, System, Value};
use crate::system_data;
use std::path::{Path, PathBuf};

/// The plant and the controller, their model descriptions read (the plant's through its
/// mapping: contract names, SI units).
#[derive(Clone, Debug)]
pub struct Pair {
    /// The plant FMU.
    pub plant: PathBuf,
    /// The controller FMU.
    pub controller: PathBuf,
    /// Take the plant's outputs as free of its inputs (a plant without dependencies declared).
    pub no_feedthrough: bool,
    /// The plant's mapping onto the contract (empty: its own names are the contract's).
    pub coupling: Aliases,
    /// The plant as the rest of the core sees it ([`contract::view`]).
    pub plant_md: ModelDescription,
    /// The controller's model description.
    pub controller_md: ModelDescription,
}

/// The start values of one run, SI, by contract name, per instance, in the order they are
/// set; and the set point.
#[derive(Clone, Debug, PartialEq)]
pub struct Starts {
    /// The plant's.
    pub plant: Values<Val>,
    /// The controller's.
    pub controller: Values<Val>,
    /// `tension_ref` \[N\].
    pub t_ref: f64,
}

fn get(list: &[(String, Val)], name: &str) -> Option<Val> {
    list.iter().find(|(k, _)| k == name).map(|(_, v)| *v)
}

fn put(list: &mut Values<Val>, name: &str, v: Val) {
    match list.iter_mut().find(|(k, _)| k == name) {
        Some(slot) => slot.1 = v,
        None => list.push((name.to_string(), v)),
    }
}

/// A run value as a number (a Boolean is none).
pub fn as_f64(v: Option<Val>) -> Option<f64> {
    match v? {
        Val::Real(x) => Some(x),
        Val::Int(i) => Some(i as f64),
        Val::Bool(_) => None,
    }
}

/// Why a pair could not be made ([`Pair::checked`]).
#[derive(Debug, thiserror::Error)]
pub enum PairError {
    /// The plant does not meet the plant contract ([`ContractError::Refused`], every problem),
    /// or its FMU or mapping file cannot be read.
    #[error(transparent)]
    Contract(#[from] ContractError),
    /// An FMU that cannot be opened.
    #[error(transparent)]
    Fmu(#[from] RunError),
}

impl Pair {
    /// The pair of `plant` (checked against the plant contract, through the mapping file `map`
    /// if given, as every study and run is; a plant other than WebPlant also by the trial,
    /// [`crate::trial::couple_tried`]) and `controller`, with the check's report (its
    /// [`Report::summary`] is what to tell people about a third-party plant).
    pub fn checked(
        plant: &Path,
        controller: &Path,
        map: Option<&Path>,
        assume_no_feedthrough: bool,
    ) -> Result<(Pair, Report), PairError> {
        let (coupling, report) = crate::trial::couple_tried(plant, map, assume_no_feedthrough, controller)?;
        let pair = Pair::open(plant, controller, coupling.master_aliases(), coupling.no_feedthrough)?;
        Ok((pair, report))
    }

    /// The pair of these FMUs (their model descriptions read from the extraction cache).
    pub fn open(plant: &Path, controller: &Path, coupling: Aliases, no_feedthrough: bool) -> Result<Pair, RunError> {
        let plant_md = contract::view(&Component::open("plant", plant)?.md, &coupling);
        let controller_md = Component::open("controller", controller)?.md;
        Ok(Pair {
            plant: plant.into(),
            controller: controller.into(),
            no_feedthrough,
            coupling,
            plant_md,
            controller_md,
        })
    }

    /// The components and connections of the pair (the plant's ends of a mapped plant are the
    /// model's variables, with the conversion from and to the contract's units).
    fn parts(&self) -> Result<(Vec<Component>, Vec<Link>), RunError> {
        let mut plant = Component::open("plant", &self.plant)?;
        plant.no_feedthrough = self.no_feedthrough;
        plant.aliases = self.coupling.clone();
        let controller = Component::open("controller", &self.controller)?;
        let links = system_data::data()
            .connections
            .iter()
            .map(|(a, b)| {
                let (si, sv) = a.split_once('.').expect("instance.var");
                let (di, dv) = b.split_once('.').expect("instance.var");
                let idx = |n: &str| if n == "plant" { 0 } else { 1 };
                let end = |inst: &str, var: &str| match self.coupling.get(var).filter(|_| inst == "plant") {
                    Some(a) => (a.name.clone(), a.converts().then_some((a.factor, a.offset))),
                    None => (var.to_string(), None),
                };
                let ((sv, sc), (dv, dc)) = (end(si, sv), end(di, dv));
                Link {
                    src: (idx(si), sv),
                    dst: (idx(di), dv),
                    conversion: Conversion { to_base: sc, from_base: dc },
                    label: format!("{a} -> {b}"),
                }
            })
            .collect();
        Ok((vec![plant, controller], links))
    }

    /// The coupled system, ready to initialise, recording `record`.
    pub fn system(&self, record: &[String]) -> Result<System, RunError> {
        let (components, links) = self.parts()?;
        let mut sys = System::new(components, links)?;
        sys.prepare(record)?;
        Ok(sys)
    }

    /// The start values of `run` of a study of `case` (docs/studies.md, "What a run does").
    pub fn starts(&self, case: &str, run: &Run) -> Starts {
        let (p, c) = (&self.plant_md, &self.controller_md);
        let start = |md: &ModelDescription, n: &str| md.variable(n).and_then(|v| study::start_si(md, v));
        let run_value = |n: &str| get(&run.values, n);
        let t_ref =
            as_f64(run_value("controller.tension_ref")).or_else(|| as_f64(start(c, "tension_ref"))).unwrap_or(0.0);
        let mut controller = system_data::case(case).map(|k| study::case_si(k, p)).unwrap_or_default();
        let mut plant: Values<Val> = Vec::new();
        for (k, v) in &run.values {
            if let Some(n) = k.strip_prefix("controller.") {
                if n != "tension_ref" {
                    put(&mut controller, n, *v);
                }
            } else if let Some(n) = k.strip_prefix("plant.") {
                put(&mut plant, n, *v);
            }
        }
        controller.retain(|(k, _)| k != "tension_ref");
        controller.push(("tension_ref".into(), Val::Real(t_ref)));
        // docs/model.md §5.2: the plant starts where the controller's bumpless start expects it
        let c_hat = as_f64(get(&controller, "C_hat").or_else(|| start(c, "C_hat"))).unwrap_or(0.0);
        let c_s = as_f64(get(&plant, "C_su").or_else(|| start(p, "C_su"))).unwrap_or(c_hat);
        let r_u0 = as_f64(get(&plant, "R_u0").or_else(|| start(p, "R_u0")).or_else(|| start(c, "R_u0"))).unwrap_or(1.0);
        let feedback = get(&controller, "feedback").or_else(|| start(c, "feedback"));
        let load_cell = feedback == Some(Val::Int(system_data::data().load_cell_feedback));
        let mut t0 = if load_cell { t_ref } else { t_ref + (c_s - c_hat) / r_u0 };
        if let Some(x) = as_f64(get(&plant, "tension_0")) {
            t0 = x;
        } else if p.variable("tension_0").is_some() {
            plant.push(("tension_0".into(), Val::Real(t0)));
        }
        // the controller's load-cell input at the start, for masters that do not pass the
        // connected values on during initialization
        if get(&controller, "tension_meas").is_none() {
            controller.push(("tension_meas".into(), Val::Real(t0)));
        }
        Starts { plant, controller, t_ref }
    }

    /// `starts` as each FMU takes them: a mapped plant's contract names become the model's
    /// variables, `(x - offset) / factor`; every Real in the FMU's declared unit.
    pub fn fmu_starts(&self, starts: &Starts) -> Vec<Vec<(String, Value)>> {
        let declared = |md: &ModelDescription, var: &str, v: Val| match v {
            Val::Real(x) => {
                Value::Real(md.variable(var).and_then(|v| md.declared_unit(v)).map(|u| u.from_si(x)).unwrap_or(x))
            }
            Val::Int(i) => Value::Integer(i as i32),
            Val::Bool(b) => Value::Boolean(b),
        };
        vec![
            starts
                .plant
                .iter()
                .map(|(n, v)| match (self.coupling.get(n), v) {
                    (Some(a), Val::Real(x)) => (a.name.clone(), Value::Real(a.as_unit().from_si(*x))),
                    _ => (n.clone(), declared(&self.plant_md, n, *v)),
                })
                .collect(),
            starts.controller.iter().map(|(n, v)| (n.clone(), declared(&self.controller_md, n, *v))).collect(),
        ]
    }

    /// The controller's value of `name` in a run: its start value there, else its default.
    pub fn effective(&self, starts: &Starts, name: &str) -> f64 {
        let v = get(&starts.controller, name)
            .or_else(|| self.controller_md.variable(name).and_then(|v| study::start_si(&self.controller_md, v)));
        as_f64(v).unwrap_or(f64::NAN)
    }

    /// The speed profile and limits of a run (what the metrics need), settling band `band` \[N\].
    pub fn profile(&self, starts: &Starts, band: f64) -> Profile {
        Profile {
            t_ref: starts.t_ref,
            u_max: self.effective(starts, "u_max"),
            t_hold: self.effective(starts, "t_hold"),
            v_final: self.effective(starts, "v_final"),
            accel: self.effective(starts, "accel"),
            band,
        }
    }

    /// The names of `record` this plant has: a third-party plant may lack the optional
    /// outputs of a start-up's record (v_u, R_u, ...); those are left out.
    pub fn available(&self, record: &[String]) -> Vec<String> {
        record
            .iter()
            .filter(|r| r.strip_prefix("plant.").is_none_or(|v| self.plant_md.variable(v).is_some()))
            .cloned()
            .collect()
    }

    /// One run as data: `run` of a study of `case`, on the grid `t0 + k step` to `stop`,
    /// recording `record`.
    pub fn spec(
        &self,
        case: &str,
        run: &Run,
        record: &[String],
        times: (f64, f64, f64),
    ) -> Result<SystemSpec, RunError> {
        let (components, links) = self.parts()?;
        let sys = System::new(components, links)?;
        SystemSpec::of_system(&sys, self.fmu_starts(&self.starts(case, run)), record, times)
    }
}
