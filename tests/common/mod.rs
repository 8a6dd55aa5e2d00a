//! Shared by the Rust integration tests (of the crates under crates/, each including this file
//! by path) that drive the packaged FMUs in `dist/`.

use std::path::PathBuf;

/// `dist/<name>.fmu`, or `None` with a message on stderr when it has not been built.
///
/// A plain `cargo test` on a fresh clone has no `dist/` (`./build-fmu` makes it), so the FMU
/// tests are skipped there with a message; the README's test command (`scripts/run-tests`)
/// builds the FMUs first and sets `WEBTENSION_REQUIRE_FMUS=1`, which turns a missing FMU into
/// a failure, so nothing is skipped in CI.
pub fn fmu(name: &str) -> Option<PathBuf> {
    let p = repo().join("dist").join(format!("{name}.fmu"));
    if p.exists() {
        return Some(p);
    }
    if std::env::var("WEBTENSION_REQUIRE_FMUS").as_deref() == Ok("1") {
        panic!("{} is missing: run ./build-fmu first", p.display());
    }
    eprintln!("SKIPPED: {} is missing (run ./build-fmu, or the README's test command)", p.display());
    None
}

/// The repository's top folder (the tests' crates lie two levels below it).
#[allow(dead_code)] // not every test uses it
pub fn repo() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
}
