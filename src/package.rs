//! The FMU packager: reads the model description and documentation out of a built
//! cdylib (through its `webtension_*` symbols, with `libloading`) and writes the .fmu zip
//! atomically (a temporary file in the target folder, renamed when complete).

use crate::fmi2::abi;
use crate::models::{controller::TensionController, plant::WebPlant};
use std::ffi::c_char;
use std::io::Write;
use std::path::{Path, PathBuf};

type MetaFn = unsafe extern "C" fn(*mut c_char, usize) -> isize;

/// The model description generated from the variable table of a model of this crate.
pub fn model_description_of(model: &str) -> Result<String, String> {
    match model {
        "WebPlant" => abi::model_description::<WebPlant>(),
        "TensionController" => abi::model_description::<TensionController>(),
        other => Err(format!("unknown model {other} (WebPlant or TensionController)")),
    }
}

fn read_meta(lib: &libloading::Library, symbol: &[u8]) -> Result<String, String> {
    let name = String::from_utf8_lossy(symbol).into_owned();
    // SAFETY: the symbol is defined by export_fmi2! with exactly this signature.
    let f: libloading::Symbol<MetaFn> = unsafe { lib.get(symbol) }.map_err(|e| format!("{name} not found in the library: {e}"))?;
    let n = unsafe { f(std::ptr::null_mut(), 0) };
    if n < 0 {
        return Err(format!("{name} failed (invalid variable table)"));
    }
    let mut buf = vec![0u8; n as usize + 1];
    let m = unsafe { f(buf.as_mut_ptr() as *mut c_char, buf.len()) };
    if m != n {
        return Err(format!("{name} changed length between calls"));
    }
    buf.truncate(n as usize);
    String::from_utf8(buf).map_err(|e| format!("{name}: not UTF-8: {e}"))
}

fn attr<'a>(xml: &'a str, name: &str) -> Option<&'a str> {
    let key = format!(" {name}=\"");
    let i = xml.find(&key)? + key.len();
    let j = xml[i..].find('"')? + i;
    Some(&xml[i..j])
}

/// Packages `lib` into `out`; returns the path written.
pub fn package(lib: &Path, out: &Path) -> Result<PathBuf, String> {
    // SAFETY: loading our own cdylib; its initialisers are Rust's (none with side effects).
    let library = unsafe { libloading::Library::new(lib) }.map_err(|e| format!("cannot load {}: {e}", lib.display()))?;
    let xml = read_meta(&library, b"webtension_model_description")?;
    let html = read_meta(&library, b"webtension_documentation")?;
    drop(library);
    let id = attr(&xml, "modelIdentifier").ok_or("model description has no modelIdentifier")?;
    let binary = std::fs::read(lib).map_err(|e| format!("cannot read {}: {e}", lib.display()))?;

    let dir = out.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let tmp = dir.join(format!(".{}.tmp-{}", out.file_name().and_then(|s| s.to_str()).unwrap_or("fmu"), std::process::id()));
    let write = || -> Result<(), String> {
        let f = std::fs::File::create(&tmp).map_err(|e| format!("cannot create {}: {e}", tmp.display()))?;
        let mut z = zip::ZipWriter::new(f);
        let opts = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
        let entries: [(String, &[u8]); 3] = [
            ("modelDescription.xml".into(), xml.as_bytes()),
            (format!("binaries/linux64/{id}.so"), &binary),
            ("documentation/index.html".into(), html.as_bytes()),
        ];
        for (name, data) in entries {
            z.start_file(name.as_str(), opts).map_err(|e| format!("zip {name}: {e}"))?;
            z.write_all(data).map_err(|e| format!("zip {name}: {e}"))?;
        }
        z.finish().map_err(|e| format!("zip: {e}"))?.sync_all().map_err(|e| format!("sync: {e}"))?;
        Ok(())
    };
    match write().and_then(|()| std::fs::rename(&tmp, out).map_err(|e| format!("cannot move into {}: {e}", out.display()))) {
        Ok(()) => Ok(out.to_path_buf()),
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            Err(e)
        }
    }
}
