//! What loads code into the process beyond the `fmi` crate's own loading of FMU binaries, and
//! what changes the process's environment for it: the one module of the core that needs
//! `unsafe`.
#![allow(unsafe_code)]

/// Loads `lib` into the process for good, its symbols global (the libpython that a
/// pythonfmu binary expects its host process to hold).
pub fn preload(lib: &std::path::Path) -> Result<(), String> {
    #[cfg(unix)]
    {
        use libloading::os::unix::{Library, RTLD_GLOBAL, RTLD_NOW};
        // SAFETY: loading a library runs its initialisers; the user asked for exactly this
        // library (`--preload`), as a host of such an FMU must. It is never unloaded.
        let l = unsafe { Library::open(Some(lib), RTLD_NOW | RTLD_GLOBAL) }
            .map_err(|e| format!("--preload {}: {e}", lib.display()))?;
        std::mem::forget(l);
        Ok(())
    }
    #[cfg(not(unix))]
    {
        let _ = lib;
        Err("--preload is for Unix hosts".into())
    }
}

/// Whether the process already has the global symbol `name` (e.g. Python's, in a Python host
/// or after [`preload`]).
pub fn has_symbol(name: &str) -> bool {
    #[cfg(unix)]
    {
        let this = libloading::os::unix::Library::this();
        let mut c = name.as_bytes().to_vec();
        c.push(0);
        // SAFETY: only the symbol's address is looked up; nothing is called through it.
        let found = unsafe { this.get::<*const ()>(&c) }.is_ok();
        std::mem::forget(this);
        found
    }
    #[cfg(not(unix))]
    {
        let _ = name;
        false
    }
}

/// Sets the environment variable `key` to `value` unless it is set. Called once, before the
/// first instance of a pythonfmu model, from the thread that creates it (the masters start
/// their worker threads after the plant's check has run on the main thread).
pub fn set_env_if_unset(key: &str, value: &str) {
    if std::env::var_os(key).is_none() {
        std::env::set_var(key, value);
    }
}
