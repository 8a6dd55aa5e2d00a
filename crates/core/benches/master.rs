//! `cargo bench --bench master`: the co-simulation master of `webtension run` (crates/core) on
//! the 10 s Case 4 start-up of dist/WebTensionSystem.ssp (10 000 coupled steps of 1 ms).
//!
//! * **master**: `System::initialize` (fmi2Reset, start values, initialization) + `run` of
//!   10 s recording the 16 outputs of `webtension run`'s default, on instances made once;
//! * **FMU floor**: the same FMI calls with the same values on instances of their own, made
//!   straight through the `fmi` crate by a hand-written loop that does nothing else (per
//!   step: fmi2GetReal of the plant's 5 connected outputs, fmi2SetReal of them into the
//!   controller, fmi2GetReal of its 2, fmi2SetReal into the plant, two fmi2DoStep): the FMUs'
//!   own fmi2DoStep + get/set time. The master's overhead is master / floor - 1;
//! * **process**: the wall time of the whole `webtension run dist/WebTensionSystem.ssp
//!   --out <tmp>.parquet` process (start, unzip, load, instantiate, run, write);
//! * **sweep**: the 200-run study of benches/sweep_fmpy.py (b_hat x C_hat x t_ref, 5 x 5 x 8)
//!   through `webtension sweep` with 1 and 2 threads (process wall time, runs/s, speedup).
//!
//! Medians over repetitions; the load average is printed with them (the machine is shared).
//! `cargo bench --bench master -- --no-sweep` skips the sweep.

use fmi::fmi2::import::Fmi2Import;
use fmi::fmi2::instance::{CoSimulation, Common, InstanceCS};
use fmi::traits::FmiImport;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;
use webtension_core::setup::{self, Options};
use webtension_core::system::Value;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

fn loadavg() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_default()
}

/// dist/ of the repository, or $WEBTENSION_DIST.
fn dist() -> PathBuf {
    std::env::var_os("WEBTENSION_DIST")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../..")).join("dist"))
}

const STOP: f64 = 10.0;
const H: f64 = 1e-3;

fn vr(imp: &Fmi2Import, name: &str) -> u32 {
    imp.model_description().model_variable_by_name(name).unwrap_or_else(|_| panic!("no {name}")).value_reference
}

fn set_starts(inst: &mut InstanceCS, imp: &Fmi2Import, starts: &[(String, Value)]) {
    for (n, v) in starts {
        let r = [vr(imp, n)];
        match v {
            Value::Real(x) => inst.set_real(&r, &[*x]).map(|_| ()),
            Value::Integer(i) => inst.set_integer(&r, &[*i]).map(|_| ()),
            Value::Boolean(b) => inst.set_boolean(&r, &[*b as i32]).map(|_| ()),
            Value::String(_) => Ok(()),
        }
        .expect("start value");
    }
}

/// The floor: the FMI calls of one 10 s run and nothing else; returns (seconds, final tension).
fn floor_run(plant: &Fmi2Import, controller: &Fmi2Import, starts: &[Vec<(String, Value)>]) -> (f64, f64) {
    let p_out: Vec<u32> =
        ["omega_u", "omega_r", "theta_u", "theta_r", "tension"].iter().map(|n| vr(plant, n)).collect();
    let c_in: Vec<u32> =
        ["omega_u", "omega_r", "theta_u", "theta_r", "tension_meas"].iter().map(|n| vr(controller, n)).collect();
    let c_out: Vec<u32> = ["u_u", "u_r"].iter().map(|n| vr(controller, n)).collect();
    let p_in: Vec<u32> = ["u_u", "u_r"].iter().map(|n| vr(plant, n)).collect();
    let mut p = plant.instantiate_cs("plant", false, false).expect("plant");
    let mut c = controller.instantiate_cs("controller", false, false).expect("controller");
    let (mut a, mut b) = ([0.0; 5], [0.0; 2]);
    let t0 = Instant::now();
    p.setup_experiment(None, 0.0, None).expect("setup");
    set_starts(&mut p, plant, &starts[0]);
    c.setup_experiment(None, 0.0, None).expect("setup");
    set_starts(&mut c, controller, &starts[1]);
    p.enter_initialization_mode().expect("init");
    c.enter_initialization_mode().expect("init");
    p.get_real(&p_out, &mut a).expect("get");
    c.set_real(&c_in, &a).expect("set");
    c.get_real(&c_out, &mut b).expect("get");
    p.set_real(&p_in, &b).expect("set");
    p.exit_initialization_mode().expect("exit");
    c.exit_initialization_mode().expect("exit");
    let n = (STOP / H).round() as usize;
    for k in 0..=n {
        let t = k as f64 * H;
        p.get_real(&p_out, &mut a).expect("get");
        c.set_real(&c_in, &a).expect("set");
        c.get_real(&c_out, &mut b).expect("get");
        p.set_real(&p_in, &b).expect("set");
        if k == n {
            break;
        }
        p.do_step(t, H, false).expect("step");
        c.do_step(t, H, false).expect("step");
    }
    (t0.elapsed().as_secs_f64(), a[4])
}

fn startup(reps: usize) {
    let ssp = dist().join("WebTensionSystem.ssp");
    let opts = Options { ssp: Some(ssp.clone()), ..Default::default() };
    let mut p = setup::prepare(&opts).expect("the SSP");
    let record: Vec<String> = p
        .system
        .components
        .iter()
        .flat_map(|c| {
            c.md.variables.iter().filter(|v| v.causality == "output").map(move |v| format!("{}.{}", c.name, v.name))
        })
        .collect();
    p.system.prepare(&record).expect("record");
    let plant: Fmi2Import = fmi::import::from_path(dist().join("WebPlant.fmu")).expect("plant");
    let controller: Fmi2Import = fmi::import::from_path(dist().join("TensionController.fmu")).expect("controller");
    let (mut master, mut floor) = (Vec::new(), Vec::new());
    let (mut t_master, mut t_floor) = (0.0, 0.0);
    for _ in 0..reps {
        let t0 = Instant::now();
        p.system.initialize(&p.start, 0.0).expect("initialize");
        let tr = p.system.run(STOP, H, false).expect("run");
        master.push(t0.elapsed().as_secs_f64());
        t_master = tr.data
            [(tr.rows() - 1) * tr.names.len() + 1 + record.iter().position(|r| r == "plant.tension").expect("tension")];
        let (s, t) = floor_run(&plant, &controller, &p.start);
        floor.push(s);
        t_floor = t;
    }
    assert_eq!(t_master.to_bits(), t_floor.to_bits(), "the floor makes the same run");
    let (m, f) = (median(master), median(floor));
    println!("10 s Case 4 start-up, 10 000 steps of 1 ms, {reps} repetitions (load average {}):", loadavg());
    println!("  master (initialize + run, 16 outputs recorded)  {:8.3} ms   {:6.0} ns/step", m * 1e3, m / 1e4 * 1e9);
    println!("  FMU floor (the same FMI calls, nothing else)     {:8.3} ms   {:6.0} ns/step", f * 1e3, f / 1e4 * 1e9);
    println!(
        "  master overhead beyond the FMUs' own time        {:8.1} %    {:6.0} ns/step",
        (m / f - 1.0) * 100.0,
        (m - f) / 1e4 * 1e9
    );
    let bin = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../..")).join("target/release/webtension");
    if bin.exists() {
        let out = std::env::temp_dir().join(format!("webtension-bench-{}.parquet", std::process::id()));
        let mut walls = Vec::new();
        for _ in 0..reps.min(7) {
            let t0 = Instant::now();
            let s = Command::new(&bin).arg("run").arg(&ssp).arg("--out").arg(&out).output().expect("webtension run");
            walls.push(t0.elapsed().as_secs_f64());
            assert!(s.status.success(), "{}", String::from_utf8_lossy(&s.stderr));
        }
        let _ = std::fs::remove_file(&out);
        println!(
            "  `webtension run WebTensionSystem.ssp --out x.parquet`, whole process: {:.1} ms",
            median(walls) * 1e3
        );
    }
}

fn sweep(bin: &Path) {
    let factors = ["0.6x", "0.8x", "1x", "1.2x", "1.4x"];
    let t_refs: Vec<String> = (0..8).map(|i| format!("{} kgf", fmt4g(0.3 + 0.5 * i as f64 / 7.0))).collect();
    let args = [
        format!("controller.b_hat={}", factors.join(",")),
        format!("controller.C_hat={}", factors.join(",")),
        format!("controller.tension_ref={}", t_refs.join(",")),
    ];
    println!("200-run study of benches/sweep_fmpy.py (b_hat x C_hat x t_ref = 5 x 5 x 8, 10 s Case 4 each):");
    let mut rate1 = 0.0;
    for threads in [1, 2] {
        let mut walls = Vec::new();
        for _ in 0..3 {
            let dir = std::env::temp_dir().join(format!("webtension-bench-sweep-{}-{threads}", std::process::id()));
            let _ = std::fs::remove_dir_all(&dir);
            std::fs::create_dir_all(&dir).expect("tmp");
            let mut cmd = Command::new(bin);
            cmd.arg("sweep").arg("--case").arg("Case4").arg("--quiet").arg("--threads").arg(threads.to_string());
            for a in &args {
                cmd.arg("--set").arg(a);
            }
            cmd.arg("--out").arg(dir.join("s.parquet")).arg("--dist").arg(dist());
            let t0 = Instant::now();
            let s = cmd.output().expect("webtension sweep");
            walls.push(t0.elapsed().as_secs_f64());
            assert!(s.status.success(), "{}", String::from_utf8_lossy(&s.stderr));
            let _ = std::fs::remove_dir_all(&dir);
        }
        let w = median(walls);
        let rate = 200.0 / w;
        if threads == 1 {
            rate1 = rate;
        }
        println!(
            "  {threads} thread(s): {:6.2} s for 200 runs, {:6.1} runs/s{}   (whole process; load average {})",
            w,
            rate,
            if threads > 1 { format!(", {:.2}x of 1 thread", rate / rate1) } else { String::new() },
            loadavg()
        );
    }
}

/// Python's "%.4g" for the t_ref values of sweep_fmpy.py.
fn fmt4g(x: f64) -> String {
    let decimals = (3 - x.abs().log10().floor() as i32).max(0) as usize;
    let s = format!("{x:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

fn main() {
    if !dist().join("WebTensionSystem.ssp").exists() {
        eprintln!("dist/WebTensionSystem.ssp is missing: run ./build-fmu first");
        return;
    }
    let args: Vec<String> = std::env::args().collect();
    startup(15);
    let bin = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../..")).join("target/release/webtension");
    if !args.iter().any(|a| a == "--no-sweep") && bin.exists() {
        sweep(&bin);
    }
}
