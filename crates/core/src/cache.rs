//! Extracted archives (FMUs, SSPs), cached by content hash in a per-user folder, so that an
//! archive is unzipped at most once: the first run that needs it extracts it, every later run
//! (and every other thread and process) uses the extraction.
//!
//! The folder is `$WEBTENSION_CACHE_DIR`, else `$XDG_CACHE_HOME/webtension/extracted`, else
//! `~/.cache/webtension/extracted`. Each archive's extraction is the folder named by the
//! SHA-256 of its bytes (its first 32 hex digits). It is safe against concurrent runs and
//! against a half-written extraction: an archive is extracted into a private temporary folder
//! beside the final one and then renamed into place in one step, so the final folder either
//! does not exist or is complete; of two runs that extract the same archive at once, one
//! rename wins and the other run uses its result. Deleting the folder at any time (between
//! runs) is safe: it is filled again on demand.
//!
//! An import of an FMU ([`import_dir`]) is a fresh temporary folder of symbolic links to the
//! cached extraction (the `fmi` crate removes it when the import is dropped; the links go, the
//! cache stays). An FMU that says `canBeInstantiatedOnlyOncePerProcess` gets a copy of its
//! binaries instead, so that each import loads a library of its own, as with a plain unzip.

use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};

/// The cache folder (see the module's text).
pub fn root() -> PathBuf {
    if let Some(d) = std::env::var_os("WEBTENSION_CACHE_DIR").filter(|d| !d.is_empty()) {
        return PathBuf::from(d);
    }
    let base = std::env::var_os("XDG_CACHE_HOME")
        .filter(|d| !d.is_empty())
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").filter(|d| !d.is_empty()).map(|h| PathBuf::from(h).join(".cache")))
        .unwrap_or_else(std::env::temp_dir);
    base.join("webtension").join("extracted")
}

/// The folder holding the extracted contents of the zip archive `path` (an FMU or an SSP),
/// extracting it first if no run has.
pub fn extracted(path: &Path) -> Result<PathBuf, String> {
    extracted_in(&root(), path)
}

/// [`extracted`] with the cache in `dir`.
fn extracted_in(dir: &Path, path: &Path) -> Result<PathBuf, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let hash = Sha256::digest(&bytes);
    let key: String = hash.iter().take(16).map(|b| format!("{b:02x}")).collect();
    let target = dir.join(&key);
    if target.is_dir() {
        return Ok(target);
    }
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create the cache folder {}: {e}", dir.display()))?;
    let tmp = dir.join(format!(".tmp-{key}-{}-{}", std::process::id(), unique()));
    let extract = || -> Result<(), String> {
        let mut zip = zip::ZipArchive::new(std::io::Cursor::new(&bytes))
            .map_err(|e| format!("{}: not a zip archive: {e}", path.display()))?;
        zip.extract(&tmp).map_err(|e| format!("{}: cannot extract into {}: {e}", path.display(), tmp.display()))
    };
    if let Err(e) = extract() {
        let _ = std::fs::remove_dir_all(&tmp);
        return Err(e);
    }
    match std::fs::rename(&tmp, &target) {
        Ok(()) => Ok(target),
        // another run put its (complete) extraction there first
        Err(_) if target.is_dir() => {
            let _ = std::fs::remove_dir_all(&tmp);
            Ok(target)
        }
        Err(e) => {
            let _ = std::fs::remove_dir_all(&tmp);
            Err(format!("cannot move the extraction of {} into {}: {e}", path.display(), target.display()))
        }
    }
}

/// A number that differs between calls in one process.
fn unique() -> u128 {
    use std::sync::atomic::{AtomicU64, Ordering};
    static N: AtomicU64 = AtomicU64::new(0);
    let nanos = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_nanos()).unwrap_or(0);
    nanos.wrapping_mul(1_000_003) ^ u128::from(N.fetch_add(1, Ordering::Relaxed))
}

/// A fresh temporary folder that looks like the unzipped FMU of the cached extraction `dir`
/// (symbolic links to its entries; a copy of `binaries/` with `copy_binaries`), for one
/// import by the `fmi` crate, which removes it when the import is dropped.
pub fn import_dir(dir: &Path, copy_binaries: bool) -> Result<tempfile::TempDir, String> {
    let tmp = tempfile::Builder::new()
        .prefix("webtension-fmu-")
        .tempdir()
        .map_err(|e| format!("cannot create a temporary folder: {e}"))?;
    let entries = std::fs::read_dir(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    for entry in entries {
        let entry = entry.map_err(|e| format!("{}: {e}", dir.display()))?;
        let name = entry.file_name();
        let to = tmp.path().join(&name);
        let made = if copy_binaries && name == "binaries" {
            copy_tree(&entry.path(), &to)
        } else {
            std::os::unix::fs::symlink(entry.path(), &to)
        };
        made.map_err(|e| format!("cannot link {} into {}: {e}", entry.path().display(), tmp.path().display()))?;
    }
    Ok(tmp)
}

fn copy_tree(from: &Path, to: &Path) -> std::io::Result<()> {
    std::fs::create_dir_all(to)?;
    for entry in std::fs::read_dir(from)? {
        let entry = entry?;
        let dest = to.join(entry.file_name());
        if entry.file_type()?.is_dir() {
            copy_tree(&entry.path(), &dest)?;
        } else {
            std::fs::copy(entry.path(), dest)?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    fn zip_with(dir: &Path, name: &str, text: &str) -> PathBuf {
        let path = dir.join(name);
        let mut w = zip::ZipWriter::new(std::fs::File::create(&path).unwrap());
        w.start_file("modelDescription.xml", zip::write::SimpleFileOptions::default()).unwrap();
        w.write_all(text.as_bytes()).unwrap();
        w.add_directory("binaries/linux64", zip::write::SimpleFileOptions::default()).unwrap();
        w.start_file("binaries/linux64/m.so", zip::write::SimpleFileOptions::default()).unwrap();
        w.write_all(b"not a library").unwrap();
        w.finish().unwrap();
        path
    }

    /// One extraction per content, shared by concurrent callers, never seen half-written; a
    /// changed archive (same path) gets its own.
    #[test]
    fn archives_are_extracted_once_per_content_and_atomically() {
        let tmp = tempfile::tempdir().unwrap();
        let cache = tmp.path().join("cache");
        let fmu = zip_with(tmp.path(), "a.fmu", "<one/>");
        let dirs: Vec<PathBuf> = std::thread::scope(|s| {
            let hs: Vec<_> = (0..8).map(|_| s.spawn(|| extracted_in(&cache, &fmu).unwrap())).collect();
            hs.into_iter().map(|h| h.join().unwrap()).collect()
        });
        assert!(dirs.iter().all(|d| d == &dirs[0]), "{dirs:?}");
        assert_eq!(std::fs::read_to_string(dirs[0].join("modelDescription.xml")).unwrap(), "<one/>");
        let names: Vec<String> =
            std::fs::read_dir(&cache).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
        assert_eq!(names.len(), 1, "no temporary folder left behind: {names:?}");
        // a second call does not extract again (its files are the same files)
        let before = std::fs::metadata(dirs[0].join("modelDescription.xml")).unwrap().modified().unwrap();
        assert_eq!(extracted_in(&cache, &fmu).unwrap(), dirs[0]);
        assert_eq!(std::fs::metadata(dirs[0].join("modelDescription.xml")).unwrap().modified().unwrap(), before);
        // the same path with other content
        let fmu = zip_with(tmp.path(), "a.fmu", "<two/>");
        let other = extracted_in(&cache, &fmu).unwrap();
        assert_ne!(other, dirs[0]);
        assert_eq!(std::fs::read_to_string(other.join("modelDescription.xml")).unwrap(), "<two/>");
        // an import folder: links (or a copy of the binaries), removed with the import, the cache kept
        for copy in [false, true] {
            let imp = import_dir(&other, copy).unwrap();
            let bin = imp.path().join("binaries");
            assert_eq!(std::fs::symlink_metadata(&bin).unwrap().file_type().is_symlink(), !copy);
            assert_eq!(std::fs::read(bin.join("linux64/m.so")).unwrap(), b"not a library");
            let p = imp.path().to_path_buf();
            drop(imp);
            assert!(!p.exists());
            assert!(other.join("binaries/linux64/m.so").is_file());
        }
        // a file that is not a zip: an error naming it, nothing left in the cache
        let bad = tmp.path().join("bad.fmu");
        std::fs::write(&bad, b"PK but no").unwrap();
        let e = extracted_in(&cache, &bad).unwrap_err();
        assert!(e.contains("bad.fmu") && e.contains("not a zip"), "{e}");
        assert_eq!(std::fs::read_dir(&cache).unwrap().count(), 2);
    }
}
