//! A random FMI call sequence against one WebPlant instance (webtension_fuzz::harness).
#![no_main]
use webtension_fmi::models::plant::WebPlant;
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    webtension_fuzz::harness::run_calls::<WebPlant>(data, webtension_fuzz::LIMITS)
});
