//! Compiles the plain C reference of WebPlant's step with the C compiler's usual release flags.
fn main() {
    println!("cargo:rerun-if-changed=c/webplant_step.c");
    cc::Build::new().file("c/webplant_step.c").opt_level(2).warnings(true).compile("webplant_step");
}
