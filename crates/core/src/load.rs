//! What loads code into the process beyond the `fmi` crate's own loading of FMU binaries: the
//! one module of the core that needs `unsafe`.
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
