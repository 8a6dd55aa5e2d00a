//! `cargo bench --bench dostep`: cost of FMI calls through the C ABI of the packaged FMUs
//! (`dist/*.fmu`, as `./build-fmu` writes them: the linux64 binary is extracted and loaded with
//! libloading, exactly as a host loads it). Function types come from fmi-sys (the standard's
//! headers), so they cannot drift from the ABI.
//!
//! * WebPlant at h = 1 ms with the rolls moving (the hand-derived steady state of the
//!   fmu_webplant tests, web thickness 1e-12 m so the rolls never run empty): every step does
//!   the full RK4 sub-stepping with slipping friction.
//! * TensionController at h = T_s = 1 ms in Case 4, ramp phase (speed loop and observer busy),
//!   doStep alone and a full master cycle (set 6 inputs, get 3 outputs, doStep).
//! * The slowest call either FMU accepts: one doStep at the work cap (2e6 RK4 sub-steps, 2e6
//!   controller samples). It must stay well under 0.5 s, the time a host's watchdog tolerates.
//!
//! Prints the median over 7 runs of 200 000 calls each, in ns per call.

use fmi_sys::fmi2 as sys;
use libloading::Library;
use std::ffi::{c_char, CString};
use std::io::Read;
use std::path::PathBuf;
use std::time::Instant;
use webtension::fmi2::{modeldesc, Model, VarDef};
use webtension::models::{controller::TensionController, plant::WebPlant};

struct Fmu {
    _lib: Library,
    _dir: PathBuf,
    c: sys::fmi2Component,
    set: unsafe extern "C" fn(sys::fmi2Component, *const u32, usize, *const f64) -> sys::fmi2Status,
    get: unsafe extern "C" fn(sys::fmi2Component, *const u32, usize, *mut f64) -> sys::fmi2Status,
    step: unsafe extern "C" fn(sys::fmi2Component, f64, f64, sys::fmi2Boolean) -> sys::fmi2Status,
    free: unsafe extern "C" fn(sys::fmi2Component),
    _cb: Box<sys::fmi2CallbackFunctions>,
}

fn vr<M: Model>(name: &str) -> u32 {
    M::variables().iter().position(|v: &VarDef| v.name == name).unwrap_or_else(|| panic!("no {name}")) as u32
}

/// `name` of type `T` (an `Option<fn>` alias of fmi-sys) from `lib`.
fn sym<T: Copy>(lib: &Library, name: &[u8]) -> T {
    // SAFETY: `T` is the fmi-sys type of the FMI 2.0 function `name`.
    unsafe { *lib.get::<T>(name).unwrap_or_else(|e| panic!("{}: {e}", String::from_utf8_lossy(name))) }
}

impl Fmu {
    /// Extracts `dist/<id>.fmu`'s linux64 binary, loads it, instantiates and initializes it.
    fn load<M: Model>(params: &[(&str, f64)], inputs: &[(&str, f64)]) -> Fmu {
        let id = M::info().model_identifier;
        let fmu = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("dist").join(format!("{id}.fmu"));
        let file =
            std::fs::File::open(&fmu).unwrap_or_else(|e| panic!("{}: {e} (run ./build-fmu first)", fmu.display()));
        let mut zip = zip::ZipArchive::new(file).expect("an FMU is a zip");
        let mut bin = Vec::new();
        zip.by_name(&format!("binaries/linux64/{id}.so")).expect("linux64 binary").read_to_end(&mut bin).unwrap();
        let dir = std::env::temp_dir().join(format!("webtension-bench-{id}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let so = dir.join(format!("{id}.so"));
        std::fs::write(&so, bin).unwrap();
        // SAFETY: loading the FMU's own binary, as a host does.
        let lib = unsafe { Library::new(&so) }.unwrap();
        let inst = sym::<sys::fmi2InstantiateTYPE>(&lib, b"fmi2Instantiate").unwrap();
        let setup = sym::<sys::fmi2SetupExperimentTYPE>(&lib, b"fmi2SetupExperiment").unwrap();
        let enter = sym::<sys::fmi2EnterInitializationModeTYPE>(&lib, b"fmi2EnterInitializationMode").unwrap();
        let exit = sym::<sys::fmi2ExitInitializationModeTYPE>(&lib, b"fmi2ExitInitializationMode").unwrap();
        let set = sym::<sys::fmi2SetRealTYPE>(&lib, b"fmi2SetReal").unwrap();
        let get = sym::<sys::fmi2GetRealTYPE>(&lib, b"fmi2GetReal").unwrap();
        let step = sym::<sys::fmi2DoStepTYPE>(&lib, b"fmi2DoStep").unwrap();
        let free = sym::<sys::fmi2FreeInstanceTYPE>(&lib, b"fmi2FreeInstance").unwrap();
        let cb = Box::new(sys::fmi2CallbackFunctions {
            logger: None,
            allocateMemory: None,
            freeMemory: None,
            stepFinished: None,
            componentEnvironment: std::ptr::null_mut(),
        });
        let guid = CString::new(modeldesc::guid(M::info(), M::variables()).unwrap()).unwrap();
        // SAFETY: the FMI 2.0 calling sequence with valid arguments.
        let c = unsafe {
            let c = inst(
                c"bench".as_ptr() as *const c_char,
                sys::fmi2Type_fmi2CoSimulation,
                guid.as_ptr(),
                std::ptr::null(),
                &*cb,
                0,
                0,
            );
            assert!(!c.is_null(), "instantiate failed");
            assert_eq!(setup(c, 0, 0.0, 0.0, 0, 0.0), 0);
            for &(n, x) in params {
                assert_eq!(set(c, &vr::<M>(n), 1, &x), 0, "{n}");
            }
            assert_eq!(enter(c), 0);
            for &(n, x) in inputs {
                assert_eq!(set(c, &vr::<M>(n), 1, &x), 0, "{n}");
            }
            assert_eq!(exit(c), 0);
            c
        };
        Fmu { _lib: lib, _dir: dir, c, set, get, step, free, _cb: cb }
    }
}

impl Drop for Fmu {
    fn drop(&mut self) {
        // SAFETY: `c` is a live instance of this library.
        unsafe { (self.free)(self.c) };
        let _ = std::fs::remove_dir_all(&self._dir);
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

fn bench(label: &str, mut f: impl FnMut(u64)) {
    const N: u64 = 200_000;
    let mut runs = Vec::new();
    let mut k0 = 0;
    for _ in 0..7 {
        let t = Instant::now();
        for k in 0..N {
            f(k0 + k);
        }
        runs.push(t.elapsed().as_nanos() as f64 / N as f64);
        k0 += N;
    }
    println!("{label:<62} {:>8.1} ns/call (median of 7 x {N})", median(runs));
}

/// The plant's hand-derived moving steady state (t = 5 N, omega_u = 50 rad/s).
fn moving_plant() -> Fmu {
    let p = webtension::plant::PlantParams::default();
    let (t_ss, w_u) = (5.0, 50.0);
    let v_r = p.R_u0 * w_u / (1.0 - t_ss / (p.K * p.L));
    let u_u = (p.R_u0 * t_ss - p.b_u * w_u - p.C_u) / p.K_u;
    let u_r = (p.R_r0 * t_ss + p.b_r * v_r / p.R_r0 + p.C_r) / p.K_r;
    Fmu::load::<WebPlant>(&[("tension_0", t_ss), ("h", 1e-12)], &[("u_u", u_u), ("u_r", u_r)])
}

fn main() {
    let h = 1e-3;
    let f = moving_plant();
    bench("WebPlant fmi2DoStep, h = 1 ms (4 RK4 sub-steps), rolls moving", |k| {
        // SAFETY: a live instance; steps follow its time.
        let s = unsafe { (f.step)(f.c, k as f64 * h, h, 1) };
        debug_assert_eq!(s, 0);
    });
    let mut y = [0.0; 3];
    let vr_out = [vr::<WebPlant>("omega_u"), vr::<WebPlant>("theta_u"), vr::<WebPlant>("tension")];
    bench("WebPlant get 3 outputs", |_| {
        // SAFETY: valid arrays of 3.
        unsafe { (f.get)(f.c, vr_out.as_ptr(), 3, y.as_mut_ptr()) };
    });
    drop(f);

    // Controller, Case 4, during the ramp: start at t = 2 s and feed plausible moving inputs.
    type C = TensionController;
    let t_ref = 0.5 * webtension::G0;
    let rest = [("tension_meas", t_ref), ("tension_ref", t_ref)];
    let ramp = [("t_hold", 0.0), ("v_final", 1e9)];
    let c = Fmu::load::<C>(&ramp, &rest);
    let vr_in: Vec<u32> =
        ["omega_u", "omega_r", "theta_u", "theta_r", "tension_meas", "tension_ref"].map(vr::<C>).to_vec();
    let vr_y: Vec<u32> = ["u_u", "u_r", "tension_est"].map(vr::<C>).to_vec();
    bench("TensionController fmi2DoStep, h = T_s = 1 ms (Case 4)", |k| {
        // SAFETY: a live instance; steps follow its time.
        let s = unsafe { (c.step)(c.c, k as f64 * h, h, 1) };
        debug_assert_eq!(s, 0);
    });
    drop(c);
    let c = Fmu::load::<C>(&ramp, &rest);
    let mut out = [0.0; 3];
    bench("TensionController cycle: set 6 inputs, get 3 outputs, doStep", |k| {
        let t = k as f64 * h;
        let w = 20.0 * t;
        let x = [w, 3.0 * w, 10.0 * t * t, 30.0 * t * t, t_ref, t_ref];
        // SAFETY: valid arrays of 6 and 3; steps follow the instance's time.
        unsafe {
            (c.set)(c.c, vr_in.as_ptr(), 6, x.as_ptr());
            (c.get)(c.c, vr_y.as_ptr(), 3, out.as_mut_ptr());
            (c.step)(c.c, t, h, 1);
        }
    });
    drop(c);

    // The slowest accepted calls: one step at each FMU's work cap.
    let f = moving_plant();
    let cap = webtension::plant::MAX_SUBSTEPS_PER_CALL as f64 * webtension::plant::MAX_STEP_DEFAULT;
    let t0 = Instant::now();
    // SAFETY: a live instance at t = 0.
    let s = unsafe { (f.step)(f.c, 0.0, cap, 1) };
    println!("WebPlant slowest accepted call: doStep of {cap} s (status {s}) took {:.3} s", t0.elapsed().as_secs_f64());
    drop(f);
    let c = Fmu::load::<C>(&ramp, &rest);
    let cap = webtension::models::controller::MAX_SAMPLES_PER_CALL as f64 * 1e-3;
    let t0 = Instant::now();
    // SAFETY: a live instance at t = 0.
    let s = unsafe { (c.step)(c.c, 0.0, cap, 1) };
    println!(
        "TensionController slowest accepted call: doStep of {cap} s (status {s}) took {:.3} s",
        t0.elapsed().as_secs_f64()
    );
}
