//! Generates the Rust message types from `lcm/*.lcm` into `$OUT_DIR/lcm_generated.rs`, and
//! the synthetic test types from `tests/lcm/*.lcm` into `$OUT_DIR/lcm_synthetic.rs`.

use std::path::{Path, PathBuf};

fn lcm_files(dir: &Path) -> Vec<PathBuf> {
    println!("cargo:rerun-if-changed={}", dir.display());
    let mut files: Vec<PathBuf> = match std::fs::read_dir(dir) {
        Ok(rd) => rd
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "lcm"))
            .collect(),
        Err(_) => Vec::new(),
    };
    files.sort();
    for f in &files {
        println!("cargo:rerun-if-changed={}", f.display());
    }
    files
}

fn generate(files: &[PathBuf], out: &Path) {
    match lcm_codegen::generate(files, &lcm_codegen::GenOptions::default()) {
        Ok(code) => {
            if let Err(e) = std::fs::write(out, code) {
                eprintln!("error: cannot write {}: {e}", out.display());
                std::process::exit(1);
            }
        }
        Err(e) => {
            eprintln!("error: {e}");
            println!("cargo:warning=lcm_codegen: {e}");
            std::process::exit(1);
        }
    }
}

fn main() {
    let manifest = PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").unwrap_or_default());
    let out_dir = PathBuf::from(std::env::var_os("OUT_DIR").unwrap_or_default());
    let files = lcm_files(&manifest.join("lcm"));
    if files.is_empty() {
        eprintln!("error: no .lcm files in {}", manifest.join("lcm").display());
        std::process::exit(1);
    }
    generate(&files, &out_dir.join("lcm_generated.rs"));
    generate(
        &lcm_files(&manifest.join("tests/lcm")),
        &out_dir.join("lcm_synthetic.rs"),
    );
}
