//! A pythonfmu model in a host that is not Python (the Rust master): pythonfmu's binary
//! embeds the interpreter of the process that loads it, so before its first instance the
//! process must hold libpython (loaded with global symbols) and the interpreter must find the
//! environment that has `pythonfmu` (PYTHONHOME, PYTHONPATH).
//!
//! [`ensure`] does that once per process, without flags: it asks the Python environment
//! (`WEBTENSION_PYTHON`, else `$VIRTUAL_ENV/bin/python`, else `python3` on PATH) for its
//! prefix, its module path and its shared libpython, preloads that library and sets
//! PYTHONHOME/PYTHONPATH where they are not set. A host that already has Python (the Python
//! package's core, inside a Python process), or a libpython given with `--preload`, needs
//! nothing. Without a usable environment the run is refused with what to pass instead.

use super::md::ModelDescription;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// Whether the FMU extracted in `dir` with model description `md` is a pythonfmu model (its
/// `generationTool`, or pythonfmu's `resources/slavemodule.txt`).
pub fn is_pythonfmu(md: &ModelDescription, dir: &Path) -> bool {
    md.generation_tool.as_deref().is_some_and(|t| t.to_ascii_lowercase().starts_with("pythonfmu"))
        || dir.join("resources").join("slavemodule.txt").is_file()
}

/// The Python environment a pythonfmu model runs in.
#[derive(Clone, Debug, PartialEq)]
pub struct PythonEnv {
    /// The interpreter asked.
    pub python: PathBuf,
    /// `sys.base_prefix` (PYTHONHOME).
    pub home: String,
    /// `sys.path` (PYTHONPATH).
    pub path: String,
    /// Its shared libpython.
    pub lib: PathBuf,
}

/// The interpreters to ask, in order.
fn candidates() -> Vec<PathBuf> {
    let mut out = Vec::new();
    if let Some(p) = std::env::var_os("WEBTENSION_PYTHON") {
        out.push(PathBuf::from(p));
        return out; // asked for this one
    }
    if let Some(v) = std::env::var_os("VIRTUAL_ENV") {
        out.push(PathBuf::from(v).join("bin").join("python"));
    }
    out.push(PathBuf::from("python3"));
    out
}

const ASK: &str = "import importlib.util, os, sys, sysconfig\n\
from pathlib import Path\n\
names = [sysconfig.get_config_var(v) for v in ('INSTSONAME', 'LDLIBRARY')]\n\
dirs = [sysconfig.get_config_var('LIBDIR'), sys.base_prefix + '/lib', '/usr/lib/x86_64-linux-gnu', '/usr/lib/aarch64-linux-gnu']\n\
libs = [str(Path(d) / n) for d in dirs for n in names if d and n and '.so' in n and (Path(d) / n).exists()]\n\
print(sys.base_prefix)\n\
print(os.pathsep.join(p for p in sys.path if p))\n\
print(libs[0] if libs else '')\n\
print(importlib.util.find_spec('pythonfmu') is not None)\n";

/// Asks `python` for its environment; why not, if it cannot serve a pythonfmu model.
fn ask(python: &Path) -> Result<PythonEnv, String> {
    let out = std::process::Command::new(python)
        .args(["-c", ASK])
        .env_remove("PYTHONHOME")
        .output()
        .map_err(|e| format!("{}: {e}", python.display()))?;
    if !out.status.success() {
        return Err(format!("{}: {}", python.display(), String::from_utf8_lossy(&out.stderr).trim()));
    }
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    let lines: Vec<&str> = text.lines().collect();
    let [home, path, lib, has] = lines[..] else {
        return Err(format!("{}: an unexpected answer: {text:?}", python.display()));
    };
    if lib.is_empty() {
        return Err(format!("{}: no shared libpython (a static build cannot host pythonfmu)", python.display()));
    }
    if has != "True" {
        return Err(format!("{}: has no pythonfmu (pip install pythonfmu in that environment)", python.display()));
    }
    Ok(PythonEnv { python: python.into(), home: home.into(), path: path.into(), lib: PathBuf::from(lib) })
}

/// The first environment (`WEBTENSION_PYTHON`, else `$VIRTUAL_ENV/bin/python`, else `python3`)
/// that can serve a pythonfmu model; every reason why not, otherwise.
pub fn find() -> Result<PythonEnv, Vec<String>> {
    let mut why = Vec::new();
    for c in candidates() {
        match ask(&c) {
            Ok(env) => return Ok(env),
            Err(e) => why.push(e),
        }
    }
    Err(why)
}

/// Makes this process a host for pythonfmu models (once; later calls return the first
/// answer). Nothing to do when the process already has Python's symbols (a Python host, or
/// `--preload`).
pub fn ensure() -> Result<(), String> {
    static DONE: OnceLock<Result<(), String>> = OnceLock::new();
    DONE.get_or_init(|| {
        if super::load::has_symbol("Py_IsInitialized") {
            return Ok(());
        }
        let env = find().map_err(|why| {
            format!(
                "a pythonfmu model needs a Python environment with pythonfmu in this process, and none was \
                 found ({}); set WEBTENSION_PYTHON to that environment's python, or give --preload with its \
                 libpython and PYTHONHOME/PYTHONPATH (docs/rust-master.md)",
                why.join("; ")
            )
        })?;
        super::load::preload(&env.lib)?;
        super::load::set_env_if_unset("PYTHONHOME", &env.home);
        super::load::set_env_if_unset("PYTHONPATH", &env.path);
        Ok(())
    })
    .clone()
}
