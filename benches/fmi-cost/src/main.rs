//! `fmi-cost SEQUENCE [N] [DIST]`: runs one call sequence of the cost gate N times (default
//! 1000) inside `fmi_cost_measure`, the only function whose instructions callgrind counts
//! (`--collect-atstart=no --toggle-collect=fmi_cost_measure`, scripts/cost-gate). Anything
//! before it (loading, initialization, the warm-up into the operating point) is not counted.
//!
//! Sequences: `plant`, `controller` (the shipped binaries of DIST, default `dist/`, through
//! their C ABI; DIST may hold `WebPlant.so` and `TensionController.so` instead, to profile
//! binaries built with symbols), `plant-plain`, `controller-plain` (the models' own work without FMI),
//! `plant-c4`, `plant-c10` (the plant's step in plain C with 4 and 10 RK4 sub-steps per 1 ms).
//!
//! Prints the sequence's last outputs, so that the gate can check that it measured the
//! operating point and not an error path; exits 1 if any call failed.

use fmi_cost::{extract_binary, ControllerPlain, ControllerSequence, PlantC, PlantPlain, PlantSequence};
use std::path::PathBuf;

/// Runs `f` `n` times. The symbol name is fixed so that callgrind can toggle on it.
#[no_mangle]
#[inline(never)]
pub fn fmi_cost_measure(f: &mut dyn FnMut(), n: u64) {
    for _ in 0..n {
        f();
    }
}

fn main() {
    if let Err(e) = run() {
        eprintln!("fmi-cost: {e}");
        std::process::exit(1);
    }
}

fn run() -> Result<(), String> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.is_empty() || args.iter().any(|a| a == "--help" || a == "-h") {
        println!("usage: fmi-cost SEQUENCE [N] [DIST]");
        println!("  SEQUENCE  plant | controller | plant-plain | controller-plain | plant-c4 | plant-c10");
        println!("  N         repetitions inside fmi_cost_measure (default 1000)");
        println!("  DIST      folder with WebPlant.fmu and TensionController.fmu (default dist), or with");
        println!("            WebPlant.so and TensionController.so (binaries with symbols, to profile)");
        return Ok(());
    }
    let n: u64 = match args.get(1) {
        Some(s) => s.parse().map_err(|_| format!("N = {s:?} is not a count"))?,
        None => 1000,
    };
    let dist = PathBuf::from(args.get(2).map(String::as_str).unwrap_or("dist"));
    let tmp = std::env::temp_dir().join(format!("fmi-cost-{}", std::process::id()));
    // DIST may also hold the binaries themselves (<id>.so, e.g. a build with symbols, to profile)
    let so = |id: &str| {
        let bare = dist.join(format!("{id}.so"));
        if bare.is_file() {
            Ok(bare)
        } else {
            extract_binary(&dist.join(format!("{id}.fmu")), &tmp)
        }
    };
    let result = match args[0].as_str() {
        "plant" => {
            let mut s = PlantSequence::new(&so("WebPlant")?)?;
            s.warm_up();
            fmi_cost_measure(&mut || s.run(), n);
            s.outputs().map(|y| format!("omega_u omega_r theta_u theta_r tension = {y:?}"))
        }
        "controller" => {
            let mut s = ControllerSequence::new(&so("TensionController")?)?;
            fmi_cost_measure(&mut || s.run(), n);
            s.outputs().map(|y| format!("u_u u_r = {y:?}"))
        }
        "plant-plain" => {
            let mut s = PlantPlain::new()?;
            fmi_cost_measure(&mut || s.run(), n);
            s.outputs().map(|y| format!("omega_u omega_r theta_u theta_r tension = {:?}", &y[..5]))
        }
        "controller-plain" => {
            let mut s = ControllerPlain::new()?;
            fmi_cost_measure(&mut || s.run(), n);
            Ok(format!("u_u u_r = {:?}", s.outputs()))
        }
        c @ ("plant-c4" | "plant-c10") => {
            let mut s = PlantC::new(if c == "plant-c4" { 4 } else { 10 });
            fmi_cost_measure(&mut || s.run(), n);
            Ok(format!("omega_u omega_r theta_u theta_r tension = {:?}", &s.outputs()[..5]))
        }
        other => Err(format!("unknown sequence {other:?} (see --help)")),
    };
    let _ = std::fs::remove_dir_all(&tmp);
    println!("{}", result?);
    Ok(())
}
