//! `cargo bench -p fmi-cost --bench dostep`: the time of the cost gate's call sequences
//! (scripts/cost-gate counts their instructions), timed in one run on the shipped binaries of
//! `dist/` (or `$WEBTENSION_DIST`), beside the models' plain steps and the plain C plant step:
//!
//! * WebPlant set(u_u, u_r) + doStep(1 ms) + get(5 coupled outputs), moving steady state;
//! * TensionController set(6 inputs) + get(u_u, u_r) + doStep(1 ms), Case 4 speed ramp;
//! * the same work without FMI (plain Rust), and the plant's step in plain C with 4 RK4
//!   sub-steps per 1 ms (WebPlant's own number at its default `max_step`) and with 10;
//! * the slowest call either FMU accepts: one doStep at the work cap (2e6 RK4 sub-steps, 2e6
//!   controller samples), which must stay well under the 0.5 s a host's watchdog tolerates.
//!
//! Each figure is the median over 7 rounds of 200 000 calls, in ns per call, the rounds
//! interleaving the entries; the load average is printed with them (timings on a shared machine
//! vary; instruction counts do not).

use fmi_cost::{
    controller_fmu, extract_binary, plant_fmu, ControllerPlain, ControllerSequence, PlantC, PlantPlain, PlantSequence,
};
use std::path::PathBuf;
use std::time::Instant;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

/// ns per call of each entry, the median of 7 rounds of 200 000 calls; the rounds interleave
/// the entries (each round times every entry once), so that a drift of the machine's speed
/// during the run falls on all of them alike and their ratios stay fair.
fn time_all(entries: &mut [(&str, &mut dyn FnMut())]) -> Vec<f64> {
    const N: u32 = 200_000;
    let mut runs = vec![Vec::new(); entries.len()];
    for _ in 0..7 {
        for (i, (_, f)) in entries.iter_mut().enumerate() {
            let t = Instant::now();
            for _ in 0..N {
                f();
            }
            runs[i].push(t.elapsed().as_nanos() as f64 / f64::from(N));
        }
    }
    let medians: Vec<f64> = runs.into_iter().map(median).collect();
    for ((label, _), m) in entries.iter().zip(&medians) {
        println!("{label:<70} {m:>8.1} ns/call");
    }
    medians
}

fn loadavg() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_default()
}

fn main() -> Result<(), String> {
    let dist = std::env::var_os("WEBTENSION_DIST")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../dist"));
    let tmp = std::env::temp_dir().join(format!("fmi-cost-bench-{}", std::process::id()));
    let plant_so = extract_binary(&dist.join("WebPlant.fmu"), &tmp)?;
    let ctrl_so = extract_binary(&dist.join("TensionController.fmu"), &tmp)?;
    println!("load average {} (before)", loadavg());

    // Each sequence runs on without a reset: a step's cost at the operating point does not
    // depend on how many came before (the plant is in a steady state, the ramp never ends).
    let mut plant = PlantSequence::new(&plant_so)?;
    plant.warm_up();
    let mut ctrl = ControllerSequence::new(&ctrl_so)?;
    let mut pp = PlantPlain::new()?;
    let mut cp = ControllerPlain::new()?;
    let mut c4 = PlantC::new(4);
    let mut c10 = PlantC::new(10);
    let t = time_all(&mut [
        ("WebPlant set(u_u, u_r) + doStep(1 ms) + get(5 outputs)", &mut || plant.run()),
        ("TensionController set(6 inputs) + get(u_u, u_r) + doStep(1 ms)", &mut || ctrl.run()),
        ("plant advance(1 ms) + outputs, plain Rust", &mut || pp.run()),
        ("controller outputs + sample, plain Rust", &mut || cp.run()),
        ("plant step in plain C, 4 RK4 sub-steps per 1 ms", &mut || c4.run()),
        ("plant step in plain C, 10 RK4 sub-steps per 1 ms", &mut || c10.run()),
    ]);
    plant.outputs()?;
    ctrl.outputs()?;
    pp.outputs()?;
    let [t_plant, t_ctrl, t_pp, t_cp, t_c4, t_c10] = t[..] else { unreachable!("six entries") };
    println!("WebPlant sequence / plain Rust step:        {:.2}x", t_plant / t_pp);
    println!("WebPlant sequence / plain C, 4 sub-steps:   {:.2}x", t_plant / t_c4);
    println!("WebPlant sequence / plain C, 10 sub-steps:  {:.2}x", t_plant / t_c10);
    println!("TensionController sequence / plain Rust:    {:.2}x", t_ctrl / t_cp);
    println!("load average {} (after)", loadavg());

    // The slowest accepted calls: one step at each FMU's work cap.
    let f = plant_fmu(&plant_so)?;
    let cap = webtension::plant::MAX_SUBSTEPS_PER_CALL as f64 * webtension::plant::MAX_STEP_DEFAULT;
    let t0 = Instant::now();
    let s = f.do_step(0.0, cap);
    println!("WebPlant slowest accepted call: doStep of {cap} s (status {s}) took {:.3} s", t0.elapsed().as_secs_f64());
    let c = controller_fmu(&ctrl_so)?;
    let cap = webtension_fmi::models::controller::MAX_SAMPLES_PER_CALL as f64 * 1e-3;
    let t0 = Instant::now();
    let s = c.do_step(0.0, cap);
    println!(
        "TensionController slowest accepted call: doStep of {cap} s (status {s}) took {:.3} s",
        t0.elapsed().as_secs_f64()
    );
    drop((f, c, plant, ctrl));
    let _ = std::fs::remove_dir_all(&tmp);
    Ok(())
}
