//! The FMU packager: writes an `.fmu` from a model of this crate and its built binary.
//!
//! The model description and the documentation are generated from the model's variable table
//! (the same code the binary was compiled from). Before anything is written, the binary is
//! loaded with `libloading` and instantiated with the description's GUID: the binary computes
//! its own GUID from its own table at `fmi2Instantiate` and refuses a different one, so an
//! `.fmu` whose XML and binary disagree cannot be produced. The zip is written atomically (a
//! temporary file in the target folder, renamed when complete).

use crate::fmi2::{abi, Model};
use crate::models::{controller::TensionController, plant::WebPlant};
use fmi_sys::fmi2 as sys;
use std::ffi::{c_char, c_void, CString};
use std::io::Write;
use std::path::{Path, PathBuf};

/// The model description generated from the variable table of a model of this crate.
pub fn model_description_of(model: &str) -> Result<String, String> {
    match model {
        "WebPlant" => abi::model_description::<WebPlant>(),
        "TensionController" => abi::model_description::<TensionController>(),
        other => Err(format!("unknown model {other} (WebPlant or TensionController)")),
    }
}

/// The `documentation/index.html` of a model of this crate.
pub fn documentation_of(model: &str) -> Result<String, String> {
    match model {
        "WebPlant" => abi::documentation::<WebPlant>(),
        "TensionController" => abi::documentation::<TensionController>(),
        other => Err(format!("unknown model {other} (WebPlant or TensionController)")),
    }
}

fn guid_of(model: &str) -> Result<String, String> {
    match model {
        "WebPlant" => crate::fmi2::modeldesc::guid(WebPlant::info(), WebPlant::variables()),
        "TensionController" => crate::fmi2::modeldesc::guid(TensionController::info(), TensionController::variables()),
        other => Err(format!("unknown model {other} (WebPlant or TensionController)")),
    }
}

unsafe extern "C" fn no_alloc(_n: usize, _size: usize) -> *mut c_void {
    std::ptr::null_mut()
}

unsafe extern "C" fn no_free(_p: *mut c_void) {}

/// Loads `lib` and instantiates it with `guid`: succeeds only if the binary was built from the
/// same variable table (the binary checks the GUID against its own).
pub fn check_binary(lib: &Path, model: &str, guid: &str) -> Result<(), String> {
    type Instantiate = unsafe extern "C" fn(
        sys::fmi2String,
        sys::fmi2Type,
        sys::fmi2String,
        sys::fmi2String,
        *const sys::fmi2CallbackFunctions,
        sys::fmi2Boolean,
        sys::fmi2Boolean,
    ) -> sys::fmi2Component;
    type Free = unsafe extern "C" fn(sys::fmi2Component);
    // SAFETY: loading a cdylib of this workspace; its initialisers are Rust's (none with side
    // effects beyond the runtime's own).
    let library =
        unsafe { libloading::Library::new(lib) }.map_err(|e| format!("cannot load {}: {e}", lib.display()))?;
    // SAFETY: fmi2Instantiate and fmi2FreeInstance have these signatures (FMI 2.0 headers; the
    // export macro checks them against fmi-sys at compile time).
    let (inst, free) = unsafe {
        let inst: libloading::Symbol<Instantiate> =
            library.get(b"fmi2Instantiate").map_err(|e| format!("{}: no fmi2Instantiate: {e}", lib.display()))?;
        let free: libloading::Symbol<Free> =
            library.get(b"fmi2FreeInstance").map_err(|e| format!("{}: no fmi2FreeInstance: {e}", lib.display()))?;
        (*inst, *free)
    };
    let callbacks = sys::fmi2CallbackFunctions {
        // No logger: a C-variadic callback cannot be defined in stable Rust, and this FMU
        // accepts a NULL logger (it then stays silent).
        logger: None,
        allocateMemory: Some(no_alloc),
        freeMemory: Some(no_free),
        stepFinished: None,
        componentEnvironment: std::ptr::null_mut(),
    };
    let name = CString::new("packager-check").map_err(|e| e.to_string())?;
    let cguid = CString::new(guid).map_err(|e| e.to_string())?;
    // SAFETY: valid NUL-terminated strings and a callback struct that outlive the call.
    let c = unsafe {
        inst(
            name.as_ptr(),
            sys::fmi2Type_fmi2CoSimulation,
            cguid.as_ptr(),
            c"file:///".as_ptr() as *const c_char,
            &callbacks,
            0,
            0,
        )
    };
    if c.is_null() {
        return Err(format!(
            "{} refuses GUID {guid} of the {model} description: the binary was built from another version of the code",
            lib.display()
        ));
    }
    // SAFETY: `c` was just returned by this library's fmi2Instantiate.
    unsafe { free(c) };
    Ok(())
}

/// Packages the built binary `lib` of `model` into `out`; returns the path written.
pub fn package(model: &str, lib: &Path, out: &Path) -> Result<PathBuf, String> {
    let xml = model_description_of(model)?;
    let html = documentation_of(model)?;
    check_binary(lib, model, &guid_of(model)?)?;
    let binary = std::fs::read(lib).map_err(|e| format!("cannot read {}: {e}", lib.display()))?;

    let dir = out.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let tmp =
        dir.join(format!(".{}.tmp-{}", out.file_name().and_then(|s| s.to_str()).unwrap_or("fmu"), std::process::id()));
    let write = || -> Result<(), String> {
        let f = std::fs::File::create(&tmp).map_err(|e| format!("cannot create {}: {e}", tmp.display()))?;
        let mut z = zip::ZipWriter::new(f);
        let opts = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
        let entries: [(String, &[u8]); 3] = [
            ("modelDescription.xml".into(), xml.as_bytes()),
            (format!("binaries/linux64/{model}.so"), &binary),
            ("documentation/index.html".into(), html.as_bytes()),
        ];
        for (name, data) in entries {
            z.start_file(name.as_str(), opts).map_err(|e| format!("zip {name}: {e}"))?;
            z.write_all(data).map_err(|e| format!("zip {name}: {e}"))?;
        }
        z.finish().map_err(|e| format!("zip: {e}"))?.sync_all().map_err(|e| format!("sync: {e}"))?;
        Ok(())
    };
    match write()
        .and_then(|()| std::fs::rename(&tmp, out).map_err(|e| format!("cannot move into {}: {e}", out.display())))
    {
        Ok(()) => Ok(out.to_path_buf()),
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            Err(e)
        }
    }
}
