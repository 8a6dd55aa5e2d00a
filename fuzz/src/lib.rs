//! The fuzz harness of the WebPlant and TensionController FMUs (docs/fuzzing.md). The harness
//! itself is [`harness`] (also compiled into the stable regression tests); this crate adds the
//! clock and the limits the fuzz targets run with.

pub mod harness;

use std::time::Duration;
use webtension_fmi::models::controller::TensionController;
use webtension_fmi::models::plant::WebPlant;

/// The CPU time of the calling thread (a loaded machine does not make a call look slow).
pub fn thread_cpu_time() -> Duration {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime writes one timespec into a variable of ours.
    let r = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    assert_eq!(r, 0, "clock_gettime(CLOCK_THREAD_CPUTIME_ID)");
    Duration::new(ts.tv_sec as u64, ts.tv_nsec as u32)
}

/// How much slower the fuzz targets run than the shipped FMUs: AddressSanitizer, debug
/// assertions and coverage instrumentation. Measured on the slowest accepted call (a WebPlant
/// step at the 2e6 sub-step cap): about 0.15 s in the release build, 0.55 s here.
pub const INSTRUMENTATION_SLOWDOWN: u32 = 3;

/// The limits of the fuzz targets: no call may take more than 0.5 s of CPU time of the shipped
/// build, that is [`INSTRUMENTATION_SLOWDOWN`] times 0.5 s here; an input stops
/// after 0.2 s in all, so with libFuzzer's `-timeout=3` (scripts/fuzz) only a hang is a timeout.
pub const LIMITS: harness::Limits = harness::Limits {
    clock: Some(thread_cpu_time),
    call_limit: Duration::from_millis(500 * INSTRUMENTATION_SLOWDOWN as u64),
    input_budget: Duration::from_millis(200),
};

/// The `deserialize_state` target: bit 0 of the first byte picks the model, the rest is the
/// input of [`harness::run_deserialize`].
pub fn deserialize_state(data: &[u8]) {
    let Some((&sel, rest)) = data.split_first() else { return };
    if sel & 1 == 0 {
        harness::run_deserialize::<WebPlant>(rest, LIMITS)
    } else {
        harness::run_deserialize::<TensionController>(rest, LIMITS)
    }
}
