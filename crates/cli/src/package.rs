//! The FMU packager: writes an `.fmu` from a model of this crate and its built binaries, one per
//! platform (`binaries/linux64/<id>.so`, `binaries/win64/<id>.dll`).
//!
//! The model description and the documentation are generated from the model's variable table
//! (the same code the binaries were compiled from); one description serves every platform.
//! Before anything is written each binary is checked:
//!
//! * a linux64 binary is loaded with `libloading` and instantiated with the description's GUID
//!   (the binary computes its own GUID from its own table at `fmi2Instantiate` and refuses a
//!   different one), so an `.fmu` whose XML and binary disagree cannot be produced; its ELF
//!   dynamic symbol table must define exactly the FMI 2.0 Co-Simulation functions
//!   ([`FMI2_FUNCTIONS`]) and its symbol versions must not need more than GLIBC 2.17;
//! * a win64 binary (which cannot be loaded here) must be a PE32+ x86-64 DLL whose export
//!   table is exactly [`FMI2_FUNCTIONS`] and which imports only DLLs that every Windows 10
//!   has ([`WIN64_SYSTEM_DLLS`]); its GUID is proven by the wine test
//!   (`tests/test_platforms.py`), which instantiates it with the packaged description's GUID.
//!
//! `generationDateAndTime` comes from the `date` argument (the build passes `SOURCE_DATE_EPOCH`
//! or the commit time): it is added to the description after the GUID is computed, so the GUID
//! (and the binaries, which compute it) do not depend on the date. The zip is reproducible: a
//! fixed entry order, every entry's time set to that date, fixed permissions and compression.
//! It is written atomically (a temporary file in the target folder, renamed when complete).

use fmi_sys::fmi2 as sys;
use std::ffi::{c_char, c_void, CString};
use std::io::Write;
use std::path::{Path, PathBuf};
use webtension_fmi::fmi2::{abi, Model};
use webtension_fmi::models::{controller::TensionController, plant::WebPlant};

/// The functions every FMU binary of this project exports, and the only ones: FMI 2.0
/// Co-Simulation, common and CS-specific functions (`fmi2Functions.h`). The linker lists
/// `fmus/exports/fmi2.map` and `fmus/exports/fmi2.def` name the same set.
pub const FMI2_FUNCTIONS: [&str; 34] = [
    "fmi2GetTypesPlatform",
    "fmi2GetVersion",
    "fmi2SetDebugLogging",
    "fmi2Instantiate",
    "fmi2FreeInstance",
    "fmi2SetupExperiment",
    "fmi2EnterInitializationMode",
    "fmi2ExitInitializationMode",
    "fmi2Terminate",
    "fmi2Reset",
    "fmi2GetReal",
    "fmi2GetInteger",
    "fmi2GetBoolean",
    "fmi2GetString",
    "fmi2SetReal",
    "fmi2SetInteger",
    "fmi2SetBoolean",
    "fmi2SetString",
    "fmi2GetFMUstate",
    "fmi2SetFMUstate",
    "fmi2FreeFMUstate",
    "fmi2SerializedFMUstateSize",
    "fmi2SerializeFMUstate",
    "fmi2DeSerializeFMUstate",
    "fmi2GetDirectionalDerivative",
    "fmi2SetRealInputDerivatives",
    "fmi2GetRealOutputDerivatives",
    "fmi2DoStep",
    "fmi2CancelStep",
    "fmi2GetStatus",
    "fmi2GetRealStatus",
    "fmi2GetIntegerStatus",
    "fmi2GetBooleanStatus",
    "fmi2GetStringStatus",
];

/// The DLLs a win64 binary may import (compared case-insensitively): Windows system DLLs
/// present on every Windows 10 and later (`api-ms-win-core-*` are API sets of the OS).
/// The Rust runtime and the mingw runtime are linked statically, so no `libgcc_s_seh-1.dll`,
/// `libwinpthread-1.dll` or MSVC redistributable is needed.
pub const WIN64_SYSTEM_DLLS: [&str; 8] = [
    "kernel32.dll",
    "ntdll.dll",
    "msvcrt.dll",
    "userenv.dll",
    "ws2_32.dll",
    "advapi32.dll",
    "bcryptprimitives.dll",
    "api-ms-win-core-synch-l1-2-0.dll",
];

/// The newest glibc symbol version a linux64 binary may need (manylinux2014, RHEL/CentOS 7).
pub const GLIBC_MAX: (u32, u32) = (2, 17);

/// A platform folder of an FMU's `binaries/`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Platform {
    /// `binaries/linux64/<id>.so`: x86-64 Linux, glibc 2.17 or later.
    Linux64,
    /// `binaries/win64/<id>.dll`: x86-64 Windows 10 or later.
    Win64,
}

impl Platform {
    /// The folder name under `binaries/` (FMI 2.0 §2.3).
    pub fn folder(self) -> &'static str {
        match self {
            Platform::Linux64 => "linux64",
            Platform::Win64 => "win64",
        }
    }

    /// The file extension of the shared library.
    pub fn extension(self) -> &'static str {
        match self {
            Platform::Linux64 => "so",
            Platform::Win64 => "dll",
        }
    }

    /// The zip entry of the binary of `model` for this platform.
    pub fn entry(self, model: &str) -> String {
        format!("binaries/{}/{model}.{}", self.folder(), self.extension())
    }
}

/// The model description generated from the variable table of a model of this crate (without
/// `generationDateAndTime`: this is the text the GUID is computed from and the one kept in
/// `modelDescription/`).
pub fn model_description_of(model: &str) -> Result<String, String> {
    match model {
        "WebPlant" => abi::model_description::<WebPlant>(),
        "TensionController" => abi::model_description::<TensionController>(),
        other => Err(format!("unknown model {other} (WebPlant or TensionController)")),
    }
}

/// The `modelDescription.xml` that goes into the FMU: [`model_description_of`] with
/// `generationDateAndTime` set to `date` (seconds since 1970-01-01 UTC). The GUID is unchanged
/// by the date.
pub fn dated_model_description(model: &str, date: i64) -> Result<String, String> {
    let xml = model_description_of(model)?;
    let key = " generationTool=\"";
    let start =
        xml.find(key).ok_or_else(|| format!("{model}: the model description has no generationTool attribute"))?;
    let end = xml[start + key.len()..]
        .find('"')
        .map(|i| start + key.len() + i + 1)
        .ok_or_else(|| format!("{model}: unterminated generationTool attribute"))?;
    if xml.contains("generationDateAndTime=") {
        return Err(format!("{model}: the generated description already has a generationDateAndTime"));
    }
    Ok(format!("{} generationDateAndTime=\"{}\"{}", &xml[..end], xs_date_time(date), &xml[end..]))
}

/// The texts each FMU carries in `documentation/` beside `index.html` (the repository's docs as
/// they were when it was built): the interface and the import guides, so that the FMU alone is
/// enough to wire it.
pub const DOCUMENTS: [(&str, &str); 3] = [
    ("interface.md", include_str!("../../../docs/interface.md")),
    ("simulink.md", include_str!("../../../docs/simulink.md")),
    ("modelica.md", include_str!("../../../docs/modelica.md")),
];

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
        "WebPlant" => webtension_fmi::fmi2::modeldesc::guid(WebPlant::info(), WebPlant::variables()),
        "TensionController" => {
            webtension_fmi::fmi2::modeldesc::guid(TensionController::info(), TensionController::variables())
        }
        other => Err(format!("unknown model {other} (WebPlant or TensionController)")),
    }
}

/// Civil date (proleptic Gregorian, UTC) of `secs` since 1970-01-01:
/// (year, month, day, hour, minute, second).
pub fn utc_civil(secs: i64) -> (i64, u32, u32, u32, u32, u32) {
    let days = secs.div_euclid(86_400);
    let rem = secs.rem_euclid(86_400);
    // Days to civil date (H. Hinnant's algorithm), era of 400 years starting 0000-03-01.
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let month = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    let year = yoe + era * 400 + i64::from(month <= 2);
    (year, month, day, (rem / 3600) as u32, (rem % 3600 / 60) as u32, (rem % 60) as u32)
}

/// `secs` since 1970-01-01 as an `xs:dateTime` in UTC, e.g. `2026-12-15T20:00:00Z`.
pub fn xs_date_time(secs: i64) -> String {
    let (y, mo, d, h, mi, s) = utc_civil(secs);
    format!("{y:04}-{mo:02}-{d:02}T{h:02}:{mi:02}:{s:02}Z")
}

/// The zip entry time for `secs`: DOS time holds 1980-2107 with even seconds, so earlier
/// dates become 1980-01-01 00:00:00 (as reproducible-builds tools do) and odd seconds round down.
fn zip_time(secs: i64) -> Result<zip::DateTime, String> {
    let (y, mo, d, h, mi, s) = utc_civil(secs);
    if y < 1980 {
        return Ok(zip::DateTime::default());
    }
    let y = u16::try_from(y).map_err(|_| format!("date {secs} is beyond what a zip can hold"))?;
    zip::DateTime::from_date_and_time(y, mo as u8, d as u8, h as u8, mi as u8, s as u8)
        .map_err(|_| format!("date {secs} is beyond what a zip can hold (1980-2107)"))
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

/// Bounds-checked little-endian reads from a binary file.
struct Bytes<'a>(&'a [u8]);

impl Bytes<'_> {
    fn get(&self, off: u64, n: usize) -> Result<&[u8], String> {
        let off = usize::try_from(off).map_err(|_| "offset out of range".to_string())?;
        self.0.get(off..off.checked_add(n).ok_or("offset out of range")?).ok_or_else(|| format!("truncated at {off}"))
    }
    fn u16(&self, off: u64) -> Result<u16, String> {
        let b = self.get(off, 2)?;
        Ok(u16::from_le_bytes([b[0], b[1]]))
    }
    fn u32(&self, off: u64) -> Result<u32, String> {
        let b = self.get(off, 4)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }
    fn u64(&self, off: u64) -> Result<u64, String> {
        let b = self.get(off, 8)?;
        Ok(u64::from_le_bytes(b.try_into().map_err(|_| "truncated")?))
    }
    /// A NUL-terminated string at `off` (at most 4096 bytes).
    fn cstr(&self, off: u64) -> Result<String, String> {
        let start = usize::try_from(off).map_err(|_| "offset out of range".to_string())?;
        let tail = self.0.get(start..).ok_or_else(|| format!("string at {off} out of range"))?;
        let len =
            tail.iter().take(4096).position(|&b| b == 0).ok_or_else(|| format!("unterminated string at {off}"))?;
        Ok(String::from_utf8_lossy(&tail[..len]).into_owned())
    }
}

/// What the packager reads from a PE file: its exported names and imported DLLs.
#[derive(Debug, Default, PartialEq, Eq)]
pub struct PeInfo {
    /// Names in the export table.
    pub exports: Vec<String>,
    /// DLLs in the import table.
    pub imports: Vec<String>,
}

/// Reads the export and import tables of a PE32+ x86-64 DLL.
pub fn pe_info(data: &[u8]) -> Result<PeInfo, String> {
    let b = Bytes(data);
    if b.get(0, 2)? != b"MZ" {
        return Err("not a PE file (no MZ header)".into());
    }
    let pe = u64::from(b.u32(0x3c)?);
    if b.get(pe, 4)? != b"PE\0\0" {
        return Err("not a PE file (no PE signature)".into());
    }
    let coff = pe + 4;
    let machine = b.u16(coff)?;
    if machine != 0x8664 {
        return Err(format!("machine {machine:#06x}, not x86-64 (0x8664)"));
    }
    let n_sections = u64::from(b.u16(coff + 2)?);
    let opt_size = u64::from(b.u16(coff + 16)?);
    if b.u16(coff + 18)? & 0x2000 == 0 {
        return Err("not a DLL (IMAGE_FILE_DLL not set)".into());
    }
    let opt = coff + 20;
    if b.u16(opt)? != 0x20b {
        return Err("not PE32+ (64-bit) optional header".into());
    }
    let n_dirs = b.u32(opt + 108)?;
    let dir = |i: u32| -> Result<(u32, u32), String> {
        if i >= n_dirs {
            return Ok((0, 0));
        }
        let at = opt + 112 + 8 * u64::from(i);
        Ok((b.u32(at)?, b.u32(at + 4)?))
    };
    let sections = opt + opt_size;
    let to_offset = |rva: u32| -> Result<u64, String> {
        for s in 0..n_sections {
            let h = sections + 40 * s;
            let (vsize, va, raw_size, raw) = (b.u32(h + 8)?, b.u32(h + 12)?, b.u32(h + 16)?, b.u32(h + 20)?);
            let size = vsize.max(raw_size);
            if rva >= va && rva - va < size {
                return Ok(u64::from(raw) + u64::from(rva - va));
            }
        }
        Err(format!("RVA {rva:#x} is in no section"))
    };
    let mut info = PeInfo::default();
    let (export_rva, _) = dir(0)?;
    if export_rva != 0 {
        let e = to_offset(export_rva)?;
        let n_names = b.u32(e + 24)?;
        let names = to_offset(b.u32(e + 32)?)?;
        for i in 0..u64::from(n_names) {
            info.exports.push(b.cstr(to_offset(b.u32(names + 4 * i)?)?)?);
        }
    }
    let (import_rva, _) = dir(1)?;
    if import_rva != 0 {
        let mut d = to_offset(import_rva)?;
        loop {
            let name_rva = b.u32(d + 12)?;
            if name_rva == 0 && b.u32(d)? == 0 {
                break;
            }
            info.imports.push(b.cstr(to_offset(name_rva)?)?);
            d += 20;
        }
    }
    Ok(info)
}

/// What the packager reads from an ELF shared object: its defined dynamic symbols (global or
/// weak) and the symbol versions it needs (e.g. `GLIBC_2.14`).
#[derive(Debug, Default, PartialEq, Eq)]
pub struct ElfInfo {
    /// Defined global or weak dynamic symbols.
    pub exports: Vec<String>,
    /// Symbol versions needed (e.g. `GLIBC_2.14`).
    pub version_needs: Vec<String>,
}

/// Reads the dynamic symbol table and the version needs of an x86-64 ELF shared object.
pub fn elf_info(data: &[u8]) -> Result<ElfInfo, String> {
    let b = Bytes(data);
    if b.get(0, 4)? != b"\x7fELF" {
        return Err("not an ELF file".into());
    }
    if b.get(4, 2)? != [2, 1] {
        return Err("not a 64-bit little-endian ELF file".into());
    }
    if b.u16(16)? != 3 {
        return Err("not a shared object (e_type != ET_DYN)".into());
    }
    if b.u16(18)? != 62 {
        return Err("not x86-64 (e_machine != EM_X86_64)".into());
    }
    let (shoff, shentsize, shnum) = (b.u64(0x28)?, u64::from(b.u16(0x3a)?), u64::from(b.u16(0x3c)?));
    let section = |i: u64| -> Result<(u32, u64, u64, u32, u64), String> {
        let h = shoff + i * shentsize;
        // sh_type, sh_offset, sh_size, sh_link, sh_entsize
        Ok((b.u32(h + 4)?, b.u64(h + 24)?, b.u64(h + 32)?, b.u32(h + 40)?, b.u64(h + 56)?))
    };
    let mut info = ElfInfo::default();
    for i in 0..shnum {
        let (ty, off, size, link, entsize) = section(i)?;
        let (_, str_off, _, _, _) = section(u64::from(link))?;
        match ty {
            // SHT_DYNSYM
            11 => {
                let entsize = if entsize == 0 { 24 } else { entsize };
                for k in 1..size / entsize {
                    let s = off + k * entsize;
                    let (name, st_info, shndx) = (b.u32(s)?, b.get(s + 4, 1)?[0], b.u16(s + 6)?);
                    let binding = st_info >> 4;
                    if shndx != 0 && (binding == 1 || binding == 2) {
                        info.exports.push(b.cstr(str_off + u64::from(name))?);
                    }
                }
            }
            // SHT_GNU_verneed: Elf64_Verneed records, each with a list of Elf64_Vernaux.
            0x6fff_fffe => {
                let mut need = off;
                loop {
                    let (cnt, aux, next) = (b.u16(need + 2)?, b.u32(need + 8)?, b.u32(need + 12)?);
                    let mut a = need + u64::from(aux);
                    for _ in 0..cnt {
                        info.version_needs.push(b.cstr(str_off + u64::from(b.u32(a + 8)?))?);
                        let next_aux = b.u32(a + 12)?;
                        if next_aux == 0 {
                            break;
                        }
                        a += u64::from(next_aux);
                    }
                    if next == 0 {
                        break;
                    }
                    need += u64::from(next);
                }
            }
            _ => {}
        }
    }
    Ok(info)
}

/// `GLIBC_2.14` → (2, 14); other version names → None.
pub fn glibc_version(name: &str) -> Option<(u32, u32)> {
    let v = name.strip_prefix("GLIBC_")?;
    let mut parts = v.split('.').map(str::parse::<u32>);
    match (parts.next(), parts.next()) {
        (Some(Ok(major)), Some(Ok(minor))) => Some((major, minor)),
        (Some(Ok(major)), None) => Some((major, 0)),
        _ => None,
    }
}

/// Compares an export list with [`FMI2_FUNCTIONS`]: Err names what is extra and what is missing.
fn check_exports(what: &str, exports: &[String]) -> Result<(), String> {
    let extra: Vec<&str> = exports.iter().map(String::as_str).filter(|e| !FMI2_FUNCTIONS.contains(e)).collect();
    let missing: Vec<&str> = FMI2_FUNCTIONS.iter().copied().filter(|f| !exports.iter().any(|e| e == f)).collect();
    if extra.is_empty() && missing.is_empty() {
        Ok(())
    } else {
        Err(format!("{what} must export exactly the FMI 2.0 functions; extra: {extra:?}, missing: {missing:?}"))
    }
}

/// The static checks of a binary for `platform` (see the module documentation).
pub fn check_platform_binary(platform: Platform, data: &[u8], what: &str) -> Result<(), String> {
    match platform {
        Platform::Linux64 => {
            let elf = elf_info(data).map_err(|e| format!("{what}: {e}"))?;
            check_exports(what, &elf.exports)?;
            let too_new: Vec<&String> =
                elf.version_needs.iter().filter(|v| glibc_version(v).is_some_and(|g| g > GLIBC_MAX)).collect();
            if !too_new.is_empty() {
                return Err(format!("{what} needs {too_new:?}, newer than GLIBC_{}.{}", GLIBC_MAX.0, GLIBC_MAX.1));
            }
            Ok(())
        }
        Platform::Win64 => {
            let pe = pe_info(data).map_err(|e| format!("{what}: {e}"))?;
            check_exports(what, &pe.exports)?;
            let foreign: Vec<&String> =
                pe.imports.iter().filter(|d| !WIN64_SYSTEM_DLLS.iter().any(|s| s.eq_ignore_ascii_case(d))).collect();
            if !foreign.is_empty() {
                return Err(format!("{what} imports {foreign:?}, which are not Windows system DLLs"));
            }
            Ok(())
        }
    }
}

/// Packages the built `binaries` of `model` (one per platform, at least one) into `out`, with
/// `generationDateAndTime` and every zip entry's time set to `date` (seconds since 1970 UTC);
/// returns the path written.
pub fn package(model: &str, binaries: &[(Platform, PathBuf)], out: &Path, date: i64) -> Result<PathBuf, String> {
    if binaries.is_empty() {
        return Err("no binary given (--linux64 and/or --win64)".into());
    }
    for (i, (p, _)) in binaries.iter().enumerate() {
        if binaries[..i].iter().any(|(q, _)| q == p) {
            return Err(format!("two binaries for {}", p.folder()));
        }
    }
    let xml = dated_model_description(model, date)?;
    let html = documentation_of(model)?;
    let guid = guid_of(model)?;
    let mut files: Vec<(Platform, Vec<u8>)> = Vec::new();
    for (platform, lib) in binaries {
        let data = std::fs::read(lib).map_err(|e| format!("cannot read {}: {e}", lib.display()))?;
        check_platform_binary(*platform, &data, &lib.display().to_string())?;
        if *platform == Platform::Linux64 {
            if cfg!(all(target_os = "linux", target_arch = "x86_64")) {
                check_binary(lib, model, &guid)?;
            } else {
                return Err(
                    "a linux64 binary can only be packaged on x86-64 Linux (it is loaded to check its GUID)".into()
                );
            }
        }
        files.push((*platform, data));
    }
    // A fixed order: the description, the binaries by platform, the documentation.
    files.sort_by_key(|(p, _)| p.folder());
    let time = zip_time(date)?;

    let dir = out.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let tmp =
        dir.join(format!(".{}.tmp-{}", out.file_name().and_then(|s| s.to_str()).unwrap_or("fmu"), std::process::id()));
    let write = || -> Result<(), String> {
        let f = std::fs::File::create(&tmp).map_err(|e| format!("cannot create {}: {e}", tmp.display()))?;
        let mut z = zip::ZipWriter::new(f);
        let opts = zip::write::SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Deflated)
            .compression_level(Some(9))
            .last_modified_time(time)
            .large_file(false);
        let mut entries: Vec<(String, &[u8], u32)> = vec![("modelDescription.xml".into(), xml.as_bytes(), 0o644)];
        for (platform, data) in &files {
            entries.push((platform.entry(model), data, 0o755));
        }
        entries.push(("documentation/index.html".into(), html.as_bytes(), 0o644));
        for (name, text) in DOCUMENTS {
            entries.push((format!("documentation/{name}"), text.as_bytes(), 0o644));
        }
        for (name, data, mode) in entries {
            z.start_file(name.as_str(), opts.unix_permissions(mode)).map_err(|e| format!("zip {name}: {e}"))?;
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn civil_dates() {
        assert_eq!(xs_date_time(0), "1970-01-01T00:00:00Z");
        assert_eq!(xs_date_time(951_782_400), "2000-02-29T00:00:00Z");
        assert_eq!(xs_date_time(1_700_000_000), "2023-11-14T22:13:20Z");
        assert_eq!(xs_date_time(4_102_444_799), "2099-12-31T23:59:59Z");
        assert_eq!(xs_date_time(-1), "1969-12-31T23:59:59Z");
    }

    #[test]
    fn zip_times() {
        assert_eq!(zip_time(0).unwrap(), zip::DateTime::default());
        let t = zip_time(1_700_000_001).unwrap();
        assert_eq!((t.year(), t.month(), t.day(), t.hour(), t.minute(), t.second()), (2023, 11, 14, 22, 13, 20));
        assert!(zip_time(5_000_000_000).is_err());
    }

    #[test]
    fn date_goes_into_the_description_but_not_into_the_guid() {
        let plain = model_description_of("WebPlant").unwrap();
        let dated = dated_model_description("WebPlant", 1_700_000_000).unwrap();
        assert!(dated.contains(r#"generationDateAndTime="2023-11-14T22:13:20Z""#));
        assert_eq!(dated.replace(r#" generationDateAndTime="2023-11-14T22:13:20Z""#, ""), plain);
        let guid = guid_of("WebPlant").unwrap();
        assert!(dated.contains(&format!("guid=\"{guid}\"")));
    }

    #[test]
    fn glibc_versions() {
        assert_eq!(glibc_version("GLIBC_2.17"), Some((2, 17)));
        assert_eq!(glibc_version("GLIBC_2.2.5"), Some((2, 2)));
        assert_eq!(glibc_version("GLIBC_2.34"), Some((2, 34)));
        assert_eq!(glibc_version("GCC_3.0"), None);
        assert!(glibc_version("GLIBC_2.34").unwrap() > GLIBC_MAX);
        assert!(glibc_version("GLIBC_2.3.4").unwrap() <= GLIBC_MAX);
    }

    #[test]
    fn export_check_names_extra_and_missing() {
        let mut names: Vec<String> = FMI2_FUNCTIONS.iter().map(|s| s.to_string()).collect();
        assert!(check_exports("x", &names).is_ok());
        names.push("callback_log".into());
        let e = check_exports("x", &names).unwrap_err();
        assert!(e.contains("callback_log"), "{e}");
        names.retain(|n| n != "fmi2DoStep" && n != "callback_log");
        let e = check_exports("x", &names).unwrap_err();
        assert!(e.contains("fmi2DoStep"), "{e}");
    }

    #[test]
    fn garbage_is_no_binary() {
        assert!(pe_info(b"hello").is_err());
        assert!(elf_info(b"\x7fELF").is_err());
        assert!(check_platform_binary(Platform::Win64, &[0u8; 512], "zeros").is_err());
        assert!(check_platform_binary(Platform::Linux64, &[0u8; 512], "zeros").is_err());
    }
}
