//! `webtension design`'s failures under the project's exit-status rule (README, "Exit
//! status"): a parameter file the design refuses is 2, with the typed error's text.

use std::process::Command;

fn design(args: &[&std::ffi::OsStr]) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_webtension")).arg("design").args(args).output().unwrap();
    (out.status.code().unwrap(), String::from_utf8(out.stderr).unwrap())
}

#[test]
fn a_refused_parameter_file_exits_with_2_and_names_the_parameter() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let typo = dir.path().join("typo.toml");
    std::fs::write(&typo, "[plant]\nbu = 1e-3\n").unwrap();
    let (code, err) = design(&["--params".as_ref(), typo.as_os_str(), "--out".as_ref(), out.as_os_str()]);
    assert_eq!((code, err.as_str()), (2, "webtension design: unknown parameter `plant.bu`\n"));
    let margin = dir.path().join("margin.toml");
    std::fs::write(&margin, "[tension_loop]\nphase_margin_deg = 190.0\n").unwrap();
    let (code, err) = design(&["--params".as_ref(), margin.as_os_str(), "--out".as_ref(), out.as_os_str()]);
    assert_eq!(code, 2, "{err}");
    assert_eq!(err, "webtension design: `tension_loop.phase_margin_deg` must be in (0, 180) (got 190)\n");
    let missing = dir.path().join("nope.toml");
    let (code, err) = design(&["--params".as_ref(), missing.as_os_str(), "--out".as_ref(), out.as_os_str()]);
    assert_eq!(code, 2, "{err}");
    assert!(err.starts_with(&format!("webtension design: cannot read {}: ", missing.display())), "{err}");
    assert!(!out.exists(), "nothing written for a refused design");
}
