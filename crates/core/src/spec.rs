//! A coupled run as data ([`SystemSpec`]): what a master needs, nothing it has to work out
//! itself. The core derives it (from the plant–controller pair and a run of a study,
//! [`crate::pair::Pair::spec`], or from any FMUs and connections, [`SystemSpec::generic`]); a
//! master executes it: the Rust master through [`System`], the Python package's FMPy engine
//! directly. Both then make the same FMI calls with the same values.

use crate::contract::{Alias, Aliases};
use crate::md::ModelDescription;
use crate::system::{resolve_in, Component, Conversion, Link, RunError, System, Value};
use std::path::PathBuf;

/// A conversion `factor * x + offset` as (factor, offset).
pub type Affine = (f64, f64);

/// A recorded name: (name as asked, component, the model's variable, conversion to the
/// name's unit, if any).
pub type Recorded = (String, usize, String, Option<Affine>);

/// What a name resolves to: (component, the model's variable, conversion to the name's unit).
pub type Resolved = (usize, String, Option<Affine>);

/// One coupled run.
#[derive(Clone, Debug)]
pub struct SystemSpec {
    /// (instance name, FMU path, outputs taken as free of inputs), in the system's order.
    pub components: Vec<(String, PathBuf, bool)>,
    /// Each component's model description and aliases (contract names of a mapped plant), to
    /// resolve names ([`SystemSpec::resolve`]).
    pub views: Vec<(ModelDescription, Aliases)>,
    /// The connections: (source component, its variable, destination component, its
    /// variable, conversion), the variables the models' own.
    pub links: Vec<(usize, String, usize, String, Conversion)>,
    /// Component indices in the order of the step loop (Gauss-Seidel, docs/interface.md §4).
    pub order: Vec<usize>,
    /// Start values per component (index as `components`): the models' names and units.
    pub starts: Vec<Vec<(String, Value)>>,
    /// What to record: (name as asked, component, the model's variable, conversion to the
    /// name's unit `factor * x + offset`, if any).
    pub record: Vec<Recorded>,
    /// Communication points `start + k step` up to `stop` \[s\].
    pub start_time: f64,
    /// See `start_time`.
    pub stop_time: f64,
    /// See `start_time`.
    pub step_size: f64,
}

fn split_name(n: &str) -> Result<(&str, &str), RunError> {
    n.split_once('.')
        .filter(|(a, b)| !a.is_empty() && !b.is_empty())
        .ok_or_else(|| RunError::BadName { name: n.into() })
}

fn alias_conversion(alias: Option<&Alias>) -> Option<(f64, f64)> {
    alias.filter(|a| a.converts()).map(|a| (a.factor, a.offset))
}

impl SystemSpec {
    /// The spec of a checked system `sys`, with start values `starts` (per component, the
    /// models' names and units), recording `record`, on the grid `times` = (start, stop, step).
    pub fn of_system(
        sys: &System,
        starts: Vec<Vec<(String, Value)>>,
        record: &[String],
        (start_time, stop_time, step_size): (f64, f64, f64),
    ) -> Result<SystemSpec, RunError> {
        let recorded = sys.check_record(record)?;
        Ok(SystemSpec {
            components: sys.components.iter().map(|c| (c.name.clone(), c.path.clone(), c.no_feedthrough)).collect(),
            views: sys.components.iter().map(|c| (c.md.clone(), c.aliases.clone())).collect(),
            links: sys
                .links
                .iter()
                .map(|l| (l.src.0, l.src.1.clone(), l.dst.0, l.dst.1.clone(), l.conversion))
                .collect(),
            order: sys.order.clone(),
            starts,
            record: record.iter().cloned().zip(recorded).map(|(name, (c, var, conv))| (name, c, var, conv)).collect(),
            start_time,
            stop_time,
            step_size,
        })
    }

    /// Any FMUs `fmus` (instance, path) connected by name, `src` output to `dst` input
    /// (`<instance>.<variable>`; an alias of `aliases` for an instance names the model's
    /// variable with a conversion, as a mapping file does); `no_feedthrough` instances' outputs
    /// taken as free of their inputs. Checked as [`System::new`] checks: variables exist,
    /// outputs feed inputs, each input once, Real only, no algebraic loop.
    pub fn generic(
        fmus: &[(String, PathBuf)],
        connections: &[(String, String)],
        aliases: &[(String, Aliases)],
        no_feedthrough: &[String],
    ) -> Result<SystemSpec, RunError> {
        let known = || fmus.iter().map(|(n, _)| n.as_str()).collect::<Vec<_>>().join(", ");
        for name in aliases.iter().map(|(n, _)| n).chain(no_feedthrough) {
            if !fmus.iter().any(|(n, _)| n == name) {
                return Err(RunError::NoInstance { instance: name.clone(), known: known() });
            }
        }
        let mut components = Vec::new();
        for (name, path) in fmus {
            let mut c = Component::open(name, path)?;
            c.no_feedthrough = no_feedthrough.contains(name);
            if let Some((_, a)) = aliases.iter().find(|(n, _)| n == name) {
                for (alias, target) in a {
                    c.variable(&target.name)
                        .map_err(|e| RunError::InAlias { alias: format!("{name}.{alias}"), source: Box::new(e) })?;
                    if target.factor == 0.0 {
                        return Err(RunError::ZeroFactor { alias: format!("{name}.{alias}") });
                    }
                }
                c.aliases = a.clone();
            }
            components.push(c);
        }
        let within =
            |label: &str, e: RunError| RunError::InConnection { connection: label.into(), source: Box::new(e) };
        let index = |inst: &str, label: &str| {
            components
                .iter()
                .position(|c| c.name == inst)
                .ok_or_else(|| within(label, RunError::NoInstance { instance: inst.into(), known: known() }))
        };
        let mut links = Vec::new();
        for (src, dst) in connections {
            let label = format!("{src} -> {dst}");
            let ((si, sv), (di, dv)) = (split_name(src)?, split_name(dst)?);
            let (s, d) = (index(si, &label)?, index(di, &label)?);
            let (svar, salias) = components[s].resolve(sv).map_err(|e| within(&label, e))?;
            let (dvar, dalias) = components[d].resolve(dv).map_err(|e| within(&label, e))?;
            let conversion = Conversion { to_base: alias_conversion(salias), from_base: alias_conversion(dalias) };
            links.push(Link { src: (s, svar.name.clone()), dst: (d, dvar.name.clone()), conversion, label });
        }
        let sys = System::new(components, links)?;
        SystemSpec::of_system(&sys, vec![Vec::new(); fmus.len()], &[], (0.0, 0.0, 0.0))
    }

    /// The system that runs this spec in the Rust master (prepared to record its names).
    pub fn system(&self) -> Result<System, RunError> {
        let mut components = Vec::new();
        for ((name, path, no_feedthrough), (_, aliases)) in self.components.iter().zip(&self.views) {
            let mut c = Component::open(name, path)?;
            c.no_feedthrough = *no_feedthrough;
            c.aliases = aliases.clone();
            components.push(c);
        }
        let links = self
            .links
            .iter()
            .map(|(s, sv, d, dv, conversion)| Link {
                label: format!("{}.{sv} -> {}.{dv}", self.components[*s].0, self.components[*d].0),
                src: (*s, sv.clone()),
                dst: (*d, dv.clone()),
                conversion: *conversion,
            })
            .collect();
        let mut sys = System::new(components, links)?;
        let record: Vec<String> = self.record.iter().map(|r| r.0.clone()).collect();
        sys.prepare(&record)?;
        Ok(sys)
    }

    /// Runs the spec in the Rust master from its start values over its time grid.
    pub fn run(&self) -> Result<crate::system::Trajectory, RunError> {
        let mut sys = self.system()?;
        sys.initialize(&self.starts, self.start_time)?;
        sys.run(self.stop_time, self.step_size, false)
    }

    /// The component, the model's variable and the conversion to the name's unit behind
    /// `<instance>.<name>` (an alias, or the model's own name).
    pub fn resolve(&self, qualified: &str) -> Result<Resolved, RunError> {
        let (inst, name) = split_name(qualified)?;
        let c = self.components.iter().position(|(n, _, _)| n == inst).ok_or_else(|| {
            let names: Vec<&str> = self.components.iter().map(|(n, _, _)| n.as_str()).collect();
            RunError::ForName {
                name: qualified.into(),
                source: Box::new(RunError::NoInstance { instance: inst.into(), known: names.join(", ") }),
            }
        })?;
        let (md, aliases) = &self.views[c];
        let (v, alias) = resolve_in(inst, md, aliases, name)?;
        Ok((c, v.name.clone(), alias_conversion(alias)))
    }
}
