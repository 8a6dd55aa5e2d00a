//! The fuzz harness (fuzz/src/harness.rs, docs/fuzzing.md) on the stable toolchain: the seed
//! corpus and every input the fuzzers found a bug with replay through the same code and hold
//! the same invariants (no fmi2Fatal, finite and bounded values with fmi2OK, states the FMU
//! hands out restore, accepted states restore again). No time limits here: behaviour only.

#[allow(dead_code)] // the fuzz targets' time limits are not used here
#[path = "../../../fuzz/src/harness.rs"]
mod harness;

use harness::{At, Host, Limits, Op};
use webtension_fmi::fmi2::VarType;
use webtension_fmi::models::controller::TensionController;
use webtension_fmi::models::plant::WebPlant;

/// The FMUs' log lines (through fmi-sys's C logger shim) on stderr, shown with a failure.
struct Stderr;
impl log::Log for Stderr {
    fn enabled(&self, m: &log::Metadata) -> bool {
        m.level() <= log::Level::Warn
    }
    fn log(&self, r: &log::Record) {
        if self.enabled(r.metadata()) {
            eprintln!("{}", r.args());
        }
    }
    fn flush(&self) {}
}

fn replay(target: &str, input: &[u8]) {
    let _ = log::set_logger(&Stderr);
    log::set_max_level(log::LevelFilter::Warn);
    match target {
        "deserialize_state" => {
            let (sel, rest) = input.split_first().expect("a selector byte");
            if sel & 1 == 0 {
                harness::run_deserialize::<WebPlant>(rest, Limits::NONE)
            } else {
                harness::run_deserialize::<TensionController>(rest, Limits::NONE)
            }
        }
        "calls_plant" => harness::run_calls::<WebPlant>(input, Limits::NONE),
        "calls_controller" => harness::run_calls::<TensionController>(input, Limits::NONE),
        _ => panic!("unknown target {target}"),
    }
}

/// The seed corpus replays without a finding, and each target has seeds that decode to what
/// they were made from. With WEBTENSION_FUZZ_SEEDS=DIR set, the seeds are written to
/// DIR/<target>/<name> (scripts/fuzz does this before fuzzing).
#[test]
fn seed_corpus_replays_clean() {
    let seeds = harness::seeds();
    for target in ["deserialize_state", "calls_plant", "calls_controller"] {
        assert!(seeds.iter().filter(|s| s.0 == target).count() >= 3, "seeds of {target}");
    }
    for (target, name, input) in &seeds {
        replay(target, input);
        if target.starts_with("calls_") {
            let ops = if *target == "calls_plant" {
                harness::decode_ops::<WebPlant>(input)
            } else {
                harness::decode_ops::<TensionController>(input)
            };
            let again = if *target == "calls_plant" {
                harness::encode_ops::<WebPlant>(&ops)
            } else {
                harness::encode_ops::<TensionController>(&ops)
            };
            assert_eq!(again, *input, "{target}/{name} decodes to what it was made from");
        }
    }
    if let Some(dir) = std::env::var_os("WEBTENSION_FUZZ_SEEDS") {
        for (target, name, input) in &seeds {
            let d = std::path::Path::new(&dir).join(target);
            std::fs::create_dir_all(&d).unwrap();
            std::fs::write(d.join(name), input).unwrap();
        }
    }
}

/// Every accepted state restores again: a real controller state restored into a fresh instance
/// (the deserialize target's path), stepped and checked.
#[test]
fn a_real_state_passes_the_deserialize_target() {
    let mut h = Host::<TensionController>::initialized(Limits::NONE, 0.0, None);
    for k in 0..20 {
        assert_eq!(h.do_step(k as f64 * 1e-3, 1e-3), 0);
    }
    let state = h.snapshot().unwrap();
    let mut input = vec![1u8];
    input.extend(harness::deserialize_input(4, 2, 0, &state));
    replay("deserialize_state", &input);
}

/// calls_controller: a roll turning backwards (theta_u < 0) and a lowered u_max gave held
/// outputs that the controller's own restore refused (fixed in check_held, crates/fmi/src/models/controller.rs).
#[test]
fn calls_controller_backward_turn_and_lowered_u_max_round_trip() {
    let theta_u = harness::vr_of::<TensionController>("theta_u");
    let u_max = harness::vr_of::<TensionController>("u_max");
    let ops = vec![
        Op::Setup { tolerance: None, start: 0.0, stop: None },
        Op::EnterInit,
        Op::Set { ty: VarType::Real, vrs: vec![theta_u], values: vec![-1e3] },
        Op::ExitInit,
        Op::DoStep { at: At::Now, h: 1e-3 },
        Op::DoStep { at: At::Now, h: 0.5e-3 },
        Op::SaveState,
        Op::Set { ty: VarType::Real, vrs: vec![u_max], values: vec![0.01] },
        Op::SaveState,
    ];
    replay("calls_controller", &harness::encode_ops::<TensionController>(&ops));
}

/// calls_*: an input that makes an output infinite (a plant driven by 1e300 V, a controller
/// fed theta_u = -1e300 whose inertia estimate overflows) gave fmi2OK with Inf or NaN values
/// (fixed in refresh_outputs, crates/fmi/src/fmi2/instance.rs).
#[test]
fn calls_with_huge_inputs_never_return_infinite_outputs_with_ok() {
    let u_u = harness::vr_of::<WebPlant>("u_u");
    let plant = vec![
        Op::Setup { tolerance: None, start: 0.0, stop: None },
        Op::EnterInit,
        Op::ExitInit,
        Op::Set { ty: VarType::Real, vrs: vec![u_u], values: vec![1e300] },
        Op::DoStep { at: At::Now, h: 1e-3 },
        Op::SaveState,
        Op::Reset,
    ];
    replay("calls_plant", &harness::encode_ops::<WebPlant>(&plant));
    let theta_u = harness::vr_of::<TensionController>("theta_u");
    let ctrl = vec![
        Op::Setup { tolerance: None, start: 0.0, stop: None },
        Op::EnterInit,
        Op::Set { ty: VarType::Real, vrs: vec![theta_u], values: vec![-1e300] },
        Op::Get { ty: VarType::Real, vrs: vec![harness::vr_of::<TensionController>("J_u_est")] },
        Op::ExitInit,
        Op::DoStep { at: At::Now, h: 1e-3 },
        Op::SaveState,
    ];
    replay("calls_controller", &harness::encode_ops::<TensionController>(&ctrl));
}

/// calls_*: a step starting 3 ulp before the instance's time and 2 ulp long was accepted and
/// set the time back (fixed in do_step, crates/fmi/src/fmi2/instance.rs); and a step a little past
/// stopTime gave a state fmi2DeSerializeFMUstate refused (fixed in decode).
#[test]
fn calls_with_steps_at_the_edges_of_the_time_tolerance() {
    let ulp = f64::from_bits(1f64.to_bits() + 1) - 1.0;
    let ops = vec![
        Op::Setup { tolerance: None, start: 0.0, stop: Some(1.0) },
        Op::EnterInit,
        Op::ExitInit,
        Op::DoStep { at: At::Now, h: 1.0 - 1e-3 },
        Op::DoStep { at: At::Now, h: 1e-3 + 0.5e-9 },
        Op::SaveState,
        Op::DoStep { at: At::NowPlus(-3.0 * ulp), h: 2.0 * ulp },
        Op::SaveState,
    ];
    replay("calls_plant", &harness::encode_ops::<WebPlant>(&ops));
    replay("calls_controller", &harness::encode_ops::<TensionController>(&ops));
}
