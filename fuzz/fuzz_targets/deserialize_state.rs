//! A state payload, mutated by the fuzzer, framed with a valid header, length and CRC-32 and
//! restored into WebPlant or TensionController, then stepped (webtension_fuzz::harness).
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| webtension_fuzz::deserialize_state(data));
