//! A random FMI call sequence against one TensionController instance (webtension_fuzz::harness).
#![no_main]
use webtension_fmi::models::controller::TensionController;
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    webtension_fuzz::harness::run_calls::<TensionController>(data, webtension_fuzz::LIMITS)
});
