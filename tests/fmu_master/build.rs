// The FMI logger is variadic (printf-style); Rust cannot define C-variadic functions on stable,
// so a 10-line C trampoline formats the message and forwards it to a Rust callback.
fn main() {
    println!("cargo:rerun-if-changed=csrc/logger.c");
    cc::Build::new()
        .file("csrc/logger.c")
        .warnings(true)
        .compile("fmu_master_logger");
}
