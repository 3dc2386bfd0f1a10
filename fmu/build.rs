// The FMU's shared library finds the libraries bundled next to it (binaries/<platform>/, e.g.
// liblcm.so.1 and its GLib): RPATH $ORIGIN. DT_RPATH (not RUNPATH) so that it also serves the
// bundled libraries' own dependencies (glibc searches the loader chain's DT_RPATH).
fn main() {
    println!("cargo:rustc-cdylib-link-arg=-Wl,-rpath,$ORIGIN");
    println!("cargo:rustc-cdylib-link-arg=-Wl,--disable-new-dtags");
}
