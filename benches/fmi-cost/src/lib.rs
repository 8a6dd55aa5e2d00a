//! The per-step work of the two FMUs, as a master does it, and the same work without FMI.
//!
//! One definition of each call sequence serves the instruction-count gate (`scripts/cost-gate`,
//! through the `fmi-cost` binary under callgrind) and the timing benchmark
//! (`cargo bench -p fmi-cost --bench dostep`), so the two measure the same thing:
//!
//! * [`PlantSequence`]: WebPlant `fmi2SetReal(u_u, u_r)` + `fmi2DoStep(1 ms)` + `fmi2GetReal` of
//!   the 5 outputs a master couples (`omega_u`, `omega_r`, `theta_u`, `theta_r`, `tension`);
//! * [`ControllerSequence`]: TensionController `fmi2SetReal` of its 6 inputs + `fmi2GetReal(u_u,
//!   u_r)` + `fmi2DoStep(1 ms)`;
//! * [`PlantPlain`], [`ControllerPlain`]: the models' own work in those calls, plain Rust with
//!   no FMI (the plant's advance over 1 ms and its outputs: radii, speeds, load-cell lag and
//!   noise; the controller's outputs at a sample and the sample itself);
//! * [`PlantC`]: the plant's step written plainly in C (`c/webplant_step.c`), the floor.
//!
//! The FMU sequences drive the shipped linux64 binaries, extracted from `dist/*.fmu`, through
//! their C ABI with `dlopen`, as any host does. Operating points are pinned here: the plant in
//! its moving steady state at the Case 4 set point and final speed (0.5 kgf, 3.5 m/s, rolls
//! sliding, every step doing the full RK4 sub-stepping), the controller in Case 4 during its
//! speed ramp (speed loop and observer busy).

use libloading::Library;
use std::ffi::{c_char, CString};
use std::hint::black_box;
use std::io::Read;
use std::path::{Path, PathBuf};
use webtension::control::{Controller, ControllerInputs, ControllerParams};
use webtension::plant::{LoadCellNoise, Plant, PlantParams};
use webtension_fmi::__fmi_sys::fmi2 as sys;
use webtension_fmi::fmi2::{modeldesc, Model};
use webtension_fmi::models::{controller::TensionController, plant::WebPlant};

/// The communication step of every sequence \[s\].
pub const H: f64 = 1e-3;

/// The Case 4 set point \[N\] (0.5 kgf).
pub const TENSION_REF: f64 = 0.5 * webtension::G0;

/// The value reference of `name` in `M`'s table.
pub fn vr<M: Model>(name: &str) -> u32 {
    M::variables().iter().position(|v| v.name == name).unwrap_or_else(|| panic!("no variable {name}")) as u32
}

/// Writes the linux64 binary of `fmu` (a `.fmu` file) to `dir` and returns its path.
pub fn extract_binary(fmu: &Path, dir: &Path) -> Result<PathBuf, String> {
    let file = std::fs::File::open(fmu).map_err(|e| format!("{}: {e} (run ./build-fmu first)", fmu.display()))?;
    let mut zip = zip::ZipArchive::new(file).map_err(|e| format!("{}: not an FMU: {e}", fmu.display()))?;
    let id = fmu.file_stem().and_then(|s| s.to_str()).ok_or_else(|| format!("{}: no model name", fmu.display()))?;
    let entry = format!("binaries/linux64/{id}.so");
    let mut bin = Vec::new();
    zip.by_name(&entry)
        .map_err(|e| format!("{}: {entry}: {e}", fmu.display()))?
        .read_to_end(&mut bin)
        .map_err(|e| format!("{}: {entry}: {e}", fmu.display()))?;
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let so = dir.join(format!("{id}.so"));
    std::fs::write(&so, bin).map_err(|e| format!("{}: {e}", so.display()))?;
    Ok(so)
}

type SetReal = unsafe extern "C" fn(sys::fmi2Component, *const u32, usize, *const f64) -> sys::fmi2Status;
type GetReal = unsafe extern "C" fn(sys::fmi2Component, *const u32, usize, *mut f64) -> sys::fmi2Status;
type DoStep = unsafe extern "C" fn(sys::fmi2Component, f64, f64, sys::fmi2Boolean) -> sys::fmi2Status;

/// One initialized instance of a shipped FMU binary, with the three functions a master calls
/// every step.
pub struct Fmu {
    c: sys::fmi2Component,
    set: SetReal,
    get: GetReal,
    step: DoStep,
    free: unsafe extern "C" fn(sys::fmi2Component),
    _cb: Box<sys::fmi2CallbackFunctions>,
    _lib: Library,
}

/// `name` of type `T` (an `Option<fn>` alias of fmi-sys) from `lib`.
fn sym<T: Copy>(lib: &Library, name: &[u8]) -> Result<T, String> {
    // SAFETY: `T` is the fmi-sys type of the FMI 2.0 function `name`.
    unsafe { lib.get::<T>(name).map(|s| *s).map_err(|e| format!("{}: {e}", String::from_utf8_lossy(name))) }
}

fn some<T>(f: Option<T>, name: &str) -> Result<T, String> {
    f.ok_or_else(|| format!("{name} is NULL"))
}

impl Fmu {
    /// Loads the binary `so` of model `M`, instantiates it (`loggingOn` false, no logger), sets
    /// `params` before and `inputs` during initialization, and initializes it at t = 0.
    pub fn load<M: Model>(so: &Path, params: &[(&str, f64)], inputs: &[(&str, f64)]) -> Result<Fmu, String> {
        // SAFETY: loading an FMU's binary, as a host does; its initializers are the Rust runtime's.
        let lib = unsafe { Library::new(so) }.map_err(|e| format!("{}: {e}", so.display()))?;
        let inst = some(sym::<sys::fmi2InstantiateTYPE>(&lib, b"fmi2Instantiate")?, "fmi2Instantiate")?;
        let setup = some(sym::<sys::fmi2SetupExperimentTYPE>(&lib, b"fmi2SetupExperiment")?, "setup")?;
        let enter = some(sym::<sys::fmi2EnterInitializationModeTYPE>(&lib, b"fmi2EnterInitializationMode")?, "enter")?;
        let exit = some(sym::<sys::fmi2ExitInitializationModeTYPE>(&lib, b"fmi2ExitInitializationMode")?, "exit")?;
        let set = some(sym::<sys::fmi2SetRealTYPE>(&lib, b"fmi2SetReal")?, "fmi2SetReal")?;
        let get = some(sym::<sys::fmi2GetRealTYPE>(&lib, b"fmi2GetReal")?, "fmi2GetReal")?;
        let step = some(sym::<sys::fmi2DoStepTYPE>(&lib, b"fmi2DoStep")?, "fmi2DoStep")?;
        let free = some(sym::<sys::fmi2FreeInstanceTYPE>(&lib, b"fmi2FreeInstance")?, "fmi2FreeInstance")?;
        let cb = Box::new(sys::fmi2CallbackFunctions {
            logger: None,
            allocateMemory: None,
            freeMemory: None,
            stepFinished: None,
            componentEnvironment: std::ptr::null_mut(),
        });
        let guid = CString::new(modeldesc::guid(M::info(), M::variables())?).map_err(|e| e.to_string())?;
        // SAFETY: the FMI 2.0 calling sequence with valid arguments; `cb` outlives the instance.
        unsafe {
            let c = inst(
                c"cost".as_ptr() as *const c_char,
                sys::fmi2Type_fmi2CoSimulation,
                guid.as_ptr(),
                std::ptr::null(),
                &*cb,
                0,
                0,
            );
            if c.is_null() {
                return Err(format!("{}: fmi2Instantiate failed", so.display()));
            }
            let fmu = Fmu { c, set, get, step, free, _cb: cb, _lib: lib };
            let ok = |s: sys::fmi2Status, what: &str| {
                if s == sys::fmi2Status_fmi2OK {
                    Ok(())
                } else {
                    Err(format!("{}: {what} returned {s}", so.display()))
                }
            };
            ok(setup(c, 0, 0.0, 0.0, 0, 0.0), "fmi2SetupExperiment")?;
            for &(n, x) in params {
                ok(set(c, &vr::<M>(n), 1, &x), n)?;
            }
            ok(enter(c), "fmi2EnterInitializationMode")?;
            for &(n, x) in inputs {
                ok(set(c, &vr::<M>(n), 1, &x), n)?;
            }
            ok(exit(c), "fmi2ExitInitializationMode")?;
            Ok(fmu)
        }
    }
}

impl Fmu {
    /// `fmi2DoStep(t, h)`.
    pub fn do_step(&self, t: f64, h: f64) -> sys::fmi2Status {
        // SAFETY: a live instance of this library.
        unsafe { (self.step)(self.c, t, h, 1) }
    }
}

impl Drop for Fmu {
    fn drop(&mut self) {
        // SAFETY: `c` is a live instance of this library, freed once.
        unsafe { (self.free)(self.c) };
    }
}

/// The plant's moving steady state at the Case 4 set point and final speed: the parameters
/// that differ from the defaults (the web thickness almost 0, so the radii stay put and every
/// step costs the same) and the voltages that hold it.
pub fn plant_operating_point() -> (PlantParams, f64, f64) {
    let p = PlantParams { tension_0: TENSION_REF, h: 1e-12, ..PlantParams::default() };
    let w_u = 3.5 / p.R_u0;
    let v_r = p.R_u0 * w_u / (1.0 - TENSION_REF / (p.K * p.L));
    let u_u = (p.R_u0 * TENSION_REF - p.b_u * w_u - p.C_u) / p.K_u;
    let u_r = (p.R_r0 * TENSION_REF + p.b_r * v_r / p.R_r0 + p.C_r) / p.K_r;
    (p, u_u, u_r)
}

/// WebPlant's binary `so` initialized with the parameters and voltages of
/// [`plant_operating_point`] (at rest, about to break away).
pub fn plant_fmu(so: &Path) -> Result<Fmu, String> {
    let (p, u_u, u_r) = plant_operating_point();
    Fmu::load::<WebPlant>(so, &[("tension_0", p.tension_0), ("h", p.h)], &[("u_u", u_u), ("u_r", u_r)])
}

/// TensionController's binary `so` initialized in Case 4 with the speed ramp of the sequences.
pub fn controller_fmu(so: &Path) -> Result<Fmu, String> {
    let x0 = controller_inputs(0);
    Fmu::load::<TensionController>(so, &controller_ramp(), &[("tension_meas", x0[4]), ("tension_ref", x0[5])])
}

/// The plant state of [`plant_operating_point`]: rolls at their steady speeds.
fn moving(plant: &mut Plant) {
    let p = plant.params().clone();
    plant.state.omega_u = 3.5 / p.R_u0;
    plant.state.omega_r = p.R_u0 * plant.state.omega_u / (1.0 - TENSION_REF / (p.K * p.L)) / p.R_r0;
}

/// WebPlant through its C ABI: set(u_u, u_r) + doStep(1 ms) + get(5 coupled outputs).
pub struct PlantSequence {
    fmu: Fmu,
    k: u64,
    vr_in: [u32; 2],
    u: [f64; 2],
    vr_out: [u32; 5],
    y: [f64; 5],
    failed: bool,
}

impl PlantSequence {
    /// The shipped binary `so`, at the operating point. The FMU starts at rest; it is run
    /// into its moving steady state by [`PlantSequence::warm_up`].
    pub fn new(so: &Path) -> Result<PlantSequence, String> {
        let (_, u_u, u_r) = plant_operating_point();
        let fmu = plant_fmu(so)?;
        let names = ["omega_u", "omega_r", "theta_u", "theta_r", "tension"];
        Ok(PlantSequence {
            fmu,
            k: 0,
            vr_in: [vr::<WebPlant>("u_u"), vr::<WebPlant>("u_r")],
            u: [u_u, u_r],
            vr_out: names.map(vr::<WebPlant>),
            y: [0.0; 5],
            failed: false,
        })
    }

    /// Steps until the rolls have broken away and slide at their steady speeds (6 s).
    pub fn warm_up(&mut self) {
        for _ in 0..6000 {
            self.run();
        }
    }

    /// One set + doStep + get.
    #[inline(never)]
    pub fn run(&mut self) {
        let f = &self.fmu;
        let t = self.k as f64 * H;
        // SAFETY: a live instance; arrays of the stated lengths; steps follow its time.
        let s = unsafe {
            (f.set)(f.c, self.vr_in.as_ptr(), 2, self.u.as_ptr())
                | (f.step)(f.c, t, H, 1)
                | (f.get)(f.c, self.vr_out.as_ptr(), 5, self.y.as_mut_ptr())
        };
        self.failed |= s != sys::fmi2Status_fmi2OK;
        self.k += 1;
    }

    /// The outputs of the last call, or an error if any call failed.
    pub fn outputs(&self) -> Result<[f64; 5], String> {
        if self.failed {
            Err("a WebPlant call did not return fmi2OK".into())
        } else {
            Ok(self.y)
        }
    }
}

/// The controller's inputs at step `k` of the sequences: plausible values of the speed ramp
/// (speeds rising, angles growing quadratically), the set point and a tension at it.
fn controller_inputs(k: u64) -> [f64; 6] {
    let t = k as f64 * H;
    let w = 20.0 * t;
    let th = 10.0 * t * t;
    [w, 2.8 * w, th, 2.8 * th, TENSION_REF, TENSION_REF]
}

/// Case 4 with the speed ramp from t = 0 (`t_hold = 0`) and no end to it within a measurement
/// (`v_final` out of reach), so the speed loop works at every sample.
fn controller_ramp() -> [(&'static str, f64); 2] {
    [("t_hold", 0.0), ("v_final", 1e9)]
}

/// TensionController through its C ABI: set(6 inputs) + get(u_u, u_r) + doStep(1 ms).
pub struct ControllerSequence {
    fmu: Fmu,
    k: u64,
    vr_in: [u32; 6],
    vr_out: [u32; 2],
    y: [f64; 2],
    failed: bool,
}

impl ControllerSequence {
    /// The shipped binary `so`, Case 4, in its speed ramp.
    pub fn new(so: &Path) -> Result<ControllerSequence, String> {
        type C = TensionController;
        let fmu = controller_fmu(so)?;
        let names = ["omega_u", "omega_r", "theta_u", "theta_r", "tension_meas", "tension_ref"];
        Ok(ControllerSequence {
            fmu,
            k: 0,
            vr_in: names.map(vr::<C>),
            vr_out: [vr::<C>("u_u"), vr::<C>("u_r")],
            y: [0.0; 2],
            failed: false,
        })
    }

    /// One set + get + doStep.
    #[inline(never)]
    pub fn run(&mut self) {
        let f = &self.fmu;
        let x = controller_inputs(self.k);
        let t = self.k as f64 * H;
        // SAFETY: a live instance; arrays of the stated lengths; steps follow its time.
        let s = unsafe {
            (f.set)(f.c, self.vr_in.as_ptr(), 6, x.as_ptr())
                | (f.get)(f.c, self.vr_out.as_ptr(), 2, self.y.as_mut_ptr())
                | (f.step)(f.c, t, H, 1)
        };
        self.failed |= s != sys::fmi2Status_fmi2OK;
        self.k += 1;
    }

    /// The voltages of the last call, or an error if any call failed.
    pub fn outputs(&self) -> Result<[f64; 2], String> {
        if self.failed {
            Err("a TensionController call did not return fmi2OK".into())
        } else {
            Ok(self.y)
        }
    }
}

/// The plant's own work in [`PlantSequence`], plain Rust: advance 1 ms with the voltages held,
/// draw the load cell's noise, compute the outputs (radii, speeds, the load-cell reading).
pub struct PlantPlain {
    plant: Plant,
    noise: LoadCellNoise,
    u: [f64; 2],
    y: [f64; 9],
    failed: bool,
}

impl PlantPlain {
    /// At the operating point, rolls already moving.
    pub fn new() -> Result<PlantPlain, String> {
        let (p, u_u, u_r) = plant_operating_point();
        let noise = LoadCellNoise::new(p.noise_lc, p.noise_seed as u64);
        let mut plant = Plant::new(p)?;
        moving(&mut plant);
        Ok(PlantPlain { plant, noise, u: [u_u, u_r], y: [0.0; 9], failed: false })
    }

    /// One step and its outputs.
    #[inline(never)]
    pub fn run(&mut self) {
        let [u_u, u_r] = black_box(self.u);
        self.failed |= self.plant.advance(u_u, u_r, H).is_err();
        self.noise.draw();
        let o = self.plant.outputs();
        let tension = (o.tension + self.noise.sample()).max(0.0);
        self.y = black_box([o.omega_u, o.omega_r, o.theta_u, o.theta_r, tension, o.v_u, o.v_r, o.R_u, o.R_r]);
    }

    /// The outputs of the last step, or an error if a step failed.
    pub fn outputs(&self) -> Result<[f64; 9], String> {
        if self.failed {
            Err("a plant step failed".into())
        } else {
            Ok(self.y)
        }
    }
}

/// The controller's own work in [`ControllerSequence`], plain Rust: its outputs at the sample
/// instant from the inputs, then the sample.
pub struct ControllerPlain {
    ctrl: Controller,
    k: u64,
    y: [f64; 2],
}

impl ControllerPlain {
    /// Case 4, in its speed ramp.
    pub fn new() -> Result<ControllerPlain, String> {
        let [(_, t_hold), (_, v_final)] = controller_ramp();
        let p = ControllerParams { t_hold, v_final, ..ControllerParams::default() };
        let mut ctrl = Controller::new(p)?;
        ctrl.initialize(&inputs(controller_inputs(0)));
        Ok(ControllerPlain { ctrl, k: 0, y: [0.0; 2] })
    }

    /// One sample and its outputs.
    #[inline(never)]
    pub fn run(&mut self) {
        let x = inputs(black_box(controller_inputs(self.k)));
        let o = self.ctrl.outputs(self.k, &x);
        self.ctrl.sample(self.k, &x);
        self.y = black_box([o.u_u, o.u_r]);
        self.k += 1;
    }

    /// The voltages of the last sample.
    pub fn outputs(&self) -> [f64; 2] {
        self.y
    }
}

fn inputs(x: [f64; 6]) -> ControllerInputs {
    ControllerInputs {
        omega_u: x[0],
        omega_r: x[1],
        theta_u: x[2],
        theta_r: x[3],
        tension_meas: x[4],
        tension_ref: x[5],
        speed_ref: 0.0,
    }
}

/// `struct wp_params` of c/webplant_step.c.
#[allow(non_snake_case)] // the paper's symbols
#[repr(C)]
#[derive(Clone, Copy)]
struct WpParams {
    L: f64,
    K: f64,
    R_u0: f64,
    R_r0: f64,
    R_core: f64,
    h: f64,
    J_fix_u: f64,
    J_fix_r: f64,
    wound: f64,
    b_u: f64,
    b_r: f64,
    C_u: f64,
    C_r: f64,
    C_su: f64,
    C_sr: f64,
    K_u: f64,
    K_r: f64,
    W_u: f64,
    e_u: f64,
    phi_u: f64,
    omega_eps: f64,
}

extern "C" {
    /// c/webplant_step.c: advances `x` (tension, ω_u, ω_r, θ_u, θ_r) by `h` in `nsub` RK4
    /// sub-steps and writes the 9 outputs.
    fn webplant_c_step(p: *const WpParams, x: *mut [f64; 5], u_u: f64, u_r: f64, h: f64, nsub: i32, o: *mut [f64; 9]);
}

/// The plant's step in plain C with `nsub` RK4 sub-steps per 1 ms, at the operating point.
pub struct PlantC {
    p: WpParams,
    x: [f64; 5],
    u: [f64; 2],
    nsub: i32,
    y: [f64; 9],
}

impl PlantC {
    /// `nsub` sub-steps per step (WebPlant takes 4 at its default `max_step` of 0.25 ms).
    pub fn new(nsub: i32) -> PlantC {
        let (q, u_u, u_r) = plant_operating_point();
        let mut plant = Plant::new(q.clone()).expect("valid operating point");
        moving(&mut plant);
        let s = plant.state;
        let p = WpParams {
            L: q.L,
            K: q.K,
            R_u0: q.R_u0,
            R_r0: q.R_r0,
            R_core: q.R_core,
            h: q.h,
            J_fix_u: q.J_fix_u,
            J_fix_r: q.J_fix_r,
            wound: 0.5 * std::f64::consts::PI * q.rho * q.w,
            b_u: q.b_u,
            b_r: q.b_r,
            C_u: q.C_u,
            C_r: q.C_r,
            C_su: q.C_su,
            C_sr: q.C_sr,
            K_u: q.K_u,
            K_r: q.K_r,
            W_u: q.W_u,
            e_u: q.e_u,
            phi_u: q.phi_u,
            omega_eps: q.omega_eps,
        };
        PlantC { p, x: [s.tension, s.omega_u, s.omega_r, s.theta_u, s.theta_r], u: [u_u, u_r], nsub, y: [0.0; 9] }
    }

    /// One step and its outputs.
    #[inline(never)]
    pub fn run(&mut self) {
        let [u_u, u_r] = black_box(self.u);
        // SAFETY: valid pointers to a parameter struct, the state and the outputs of the C layout.
        unsafe { webplant_c_step(&self.p, &mut self.x, u_u, u_r, H, self.nsub, &mut self.y) };
        black_box(&self.y);
    }

    /// The outputs of the last step.
    pub fn outputs(&self) -> [f64; 9] {
        self.y
    }
}
