//! `cargo bench --bench dostep`: cost of one `fmi2DoStep` through the C ABI of the built
//! FMU binaries (target/release/lib{WebPlant,TensionController}.so, as packaged by ./build-fmu),
//! loaded with libloading exactly as a host loads them.
//!
//! * WebPlant at h = 1 ms with the rolls moving (the hand-derived steady state of the
//!   fmu_webplant tests, web thickness 1e-12 m so the rolls never run empty): every step does
//!   the full RK4 sub-stepping with slipping friction.
//! * TensionController at h = T_s = 1 ms in Case 4, ramp phase (speed loop and observer busy),
//!   both doStep alone and a full master cycle (set 6 inputs, get 3 outputs, doStep).
//!
//! Prints the median over 7 runs of 200 000 steps each, in ns per call.

use fmi_sys::fmi2 as sys;
use libloading::Library;
use std::ffi::{c_char, CString};
use std::time::Instant;
use webtension::fmi2::modeldesc;
use webtension::fmi2::Model;
use webtension::models::{controller, plant};

type Instantiate = unsafe extern "C" fn(sys::fmi2String, sys::fmi2Type, sys::fmi2String, sys::fmi2String, *const sys::fmi2CallbackFunctions, sys::fmi2Boolean, sys::fmi2Boolean) -> sys::fmi2Component;
type Comp = unsafe extern "C" fn(sys::fmi2Component) -> sys::fmi2Status;
type Setup = unsafe extern "C" fn(sys::fmi2Component, sys::fmi2Boolean, f64, f64, sys::fmi2Boolean, f64) -> sys::fmi2Status;
type SetReal = unsafe extern "C" fn(sys::fmi2Component, *const u32, usize, *const f64) -> sys::fmi2Status;
type GetReal = unsafe extern "C" fn(sys::fmi2Component, *const u32, usize, *mut f64) -> sys::fmi2Status;
type DoStep = unsafe extern "C" fn(sys::fmi2Component, f64, f64, sys::fmi2Boolean) -> sys::fmi2Status;
type Free = unsafe extern "C" fn(sys::fmi2Component);

struct Fmu {
    _lib: Library,
    c: sys::fmi2Component,
    set: SetReal,
    get: GetReal,
    step: DoStep,
    free: Free,
    _cb: Box<sys::fmi2CallbackFunctions>,
}

impl Fmu {
    fn load<M: Model>(so: &str, params: &[(usize, f64)], inputs: &[(usize, f64)]) -> Fmu {
        let path = format!("{}/target/release/{so}", env!("CARGO_MANIFEST_DIR"));
        unsafe {
            let lib = Library::new(&path).unwrap_or_else(|e| panic!("{path}: {e} (run ./build-fmu first)"));
            let sym = |n: &[u8]| -> *const () { *lib.get::<*const ()>(n).unwrap() };
            let inst: Instantiate = std::mem::transmute(sym(b"fmi2Instantiate"));
            let setup: Setup = std::mem::transmute(sym(b"fmi2SetupExperiment"));
            let enter: Comp = std::mem::transmute(sym(b"fmi2EnterInitializationMode"));
            let exit: Comp = std::mem::transmute(sym(b"fmi2ExitInitializationMode"));
            let set: SetReal = std::mem::transmute(sym(b"fmi2SetReal"));
            let get: GetReal = std::mem::transmute(sym(b"fmi2GetReal"));
            let step: DoStep = std::mem::transmute(sym(b"fmi2DoStep"));
            let free: Free = std::mem::transmute(sym(b"fmi2FreeInstance"));
            let cb = Box::new(sys::fmi2CallbackFunctions { logger: None, allocateMemory: None, freeMemory: None, stepFinished: None, componentEnvironment: std::ptr::null_mut() });
            let guid = CString::new(modeldesc::guid(M::info(), M::variables()).unwrap()).unwrap();
            let c = inst(c"bench".as_ptr() as *const c_char, sys::fmi2Type_fmi2CoSimulation, guid.as_ptr(), std::ptr::null(), &*cb, 0, 0);
            assert!(!c.is_null(), "instantiate failed");
            assert_eq!(setup(c, 0, 0.0, 0.0, 0, 0.0), 0);
            for &(vr, x) in params {
                assert_eq!(set(c, &(vr as u32), 1, &x), 0);
            }
            assert_eq!(enter(c), 0);
            for &(vr, x) in inputs {
                assert_eq!(set(c, &(vr as u32), 1, &x), 0);
            }
            assert_eq!(exit(c), 0);
            Fmu { _lib: lib, c, set, get, step, free, _cb: cb }
        }
    }
}

impl Drop for Fmu {
    fn drop(&mut self) {
        unsafe { (self.free)(self.c) }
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
    println!("{label:<58} {:>8.1} ns/call (median of 7 x {N})", median(runs));
}

fn main() {
    let h = 1e-3;
    // Plant: the hand-derived moving steady state (t = 5 N, omega_u = 50 rad/s).
    let p = webtension::plant::PlantParams::default();
    let (t_ss, w_u) = (5.0, 50.0);
    let v_r = p.R_u0 * w_u / (1.0 - t_ss / (p.K * p.L));
    let u_u = (p.R_u0 * t_ss - p.b_u * w_u - p.C_u) / p.K_u;
    let u_r = (p.R_r0 * t_ss + p.b_r * v_r / p.R_r0 + p.C_r) / p.K_r;
    use plant::V as P;
    let f = Fmu::load::<plant::WebPlant>(
        "libWebPlant.so",
        &[(P::tension_0 as usize, t_ss), (P::h as usize, 1e-12)],
        &[(P::u_u as usize, u_u), (P::u_r as usize, u_r)],
    );
    bench("WebPlant fmi2DoStep, h = 1 ms (4 RK4 sub-steps), rolls moving", |k| unsafe {
        let s = (f.step)(f.c, k as f64 * h, h, 1);
        debug_assert_eq!(s, 0);
    });
    let mut y = [0.0; 3];
    let vr_out = [P::omega_u as u32, P::theta_u as u32, P::tension as u32];
    bench("WebPlant get 3 outputs", |_| unsafe {
        (f.get)(f.c, vr_out.as_ptr(), 3, y.as_mut_ptr());
    });
    drop(f);

    // Controller, Case 4, during the ramp: start at t = 2 s and feed plausible moving inputs.
    use controller::V as Cv;
    let t_ref = 0.5 * webtension::G0;
    let rest = [(Cv::tension_meas as usize, t_ref), (Cv::tension_ref as usize, t_ref)];
    let c = Fmu::load::<controller::TensionController>("libTensionController.so", &[(Cv::t_hold as usize, 0.0), (Cv::v_final as usize, 1e9)], &rest);
    let vr_in = [Cv::omega_u as u32, Cv::omega_r as u32, Cv::theta_u as u32, Cv::theta_r as u32, Cv::tension_meas as u32, Cv::tension_ref as u32];
    let vr_y = [Cv::u_u as u32, Cv::u_r as u32, Cv::tension_est as u32];
    bench("TensionController fmi2DoStep, h = T_s = 1 ms (Case 4)", |k| unsafe {
        let s = (c.step)(c.c, k as f64 * h, h, 1);
        debug_assert_eq!(s, 0);
    });
    drop(c);
    let c = Fmu::load::<controller::TensionController>("libTensionController.so", &[(Cv::t_hold as usize, 0.0), (Cv::v_final as usize, 1e9)], &rest);
    let mut out = [0.0; 3];
    bench("TensionController cycle: set 6 inputs, get 3 outputs, doStep", |k| unsafe {
        let t = k as f64 * h;
        let w = 20.0 * t;
        let x = [w, 3.0 * w, 10.0 * t * t, 30.0 * t * t, t_ref, t_ref];
        (c.set)(c.c, vr_in.as_ptr(), 6, x.as_ptr());
        (c.get)(c.c, vr_y.as_ptr(), 3, out.as_mut_ptr());
        (c.step)(c.c, t, h, 1);
    });
}
