//! Builds the C shim over MuJoCo (see csrc/mujoco_shim.c) and links libmujoco.
fn main() {
    println!("cargo:rerun-if-changed=csrc/mujoco_shim.c");
    let include = std::env::var("MUJOCO_INCLUDE").unwrap_or_else(|_| "/usr/include".to_string());
    cc::Build::new()
        .file("csrc/mujoco_shim.c")
        .include(&include)
        .flag_if_supported("-std=c11")
        .warnings(true)
        .compile("icub_mujoco_shim");
    if let Ok(dir) = std::env::var("MUJOCO_LIB_DIR") {
        println!("cargo:rustc-link-search=native={dir}");
    }
    println!("cargo:rustc-link-lib=dylib=mujoco");
}
