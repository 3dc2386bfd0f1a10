//! The hand-written `lcm_recv_buf_t` matches the installed `/usr/include/lcm/lcm.h`:
//! compiles a C program with the system compiler and compares `offsetof`/`sizeof`.

use std::process::Command;

#[test]
fn recv_buf_layout_matches_the_installed_header() {
    let dir = std::env::temp_dir().join(format!("lcm_transport_layout_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let src = dir.join("layout.c");
    let exe = dir.join("layout");
    std::fs::write(
        &src,
        r#"#include <stddef.h>
#include <stdio.h>
#include <lcm/lcm.h>
int main(void) {
    printf("%zu %zu %zu %zu %zu %d %d\n", offsetof(lcm_recv_buf_t, data), offsetof(lcm_recv_buf_t, data_size),
           offsetof(lcm_recv_buf_t, recv_utime), offsetof(lcm_recv_buf_t, lcm), sizeof(lcm_recv_buf_t),
           LCM_MAX_CHANNEL_NAME_LENGTH, LCM_MAX_MESSAGE_SIZE);
    return 0;
}
"#,
    )
    .unwrap();
    let cc = Command::new("cc")
        .arg(&src)
        .arg("-o")
        .arg(&exe)
        .output()
        .expect("run the C compiler `cc`");
    assert!(
        cc.status.success(),
        "cc failed: {}",
        String::from_utf8_lossy(&cc.stderr)
    );
    let out = Command::new(&exe).output().unwrap();
    let c_side = String::from_utf8(out.stdout).unwrap();
    let rust_side = format!(
        "{} {} {} {} {} {} {}\n",
        lcm_transport::ffi_layout::RECV_BUF_OFFSETS[0],
        lcm_transport::ffi_layout::RECV_BUF_OFFSETS[1],
        lcm_transport::ffi_layout::RECV_BUF_OFFSETS[2],
        lcm_transport::ffi_layout::RECV_BUF_OFFSETS[3],
        lcm_transport::ffi_layout::RECV_BUF_SIZE,
        lcm_transport::MAX_CHANNEL_NAME_LENGTH,
        lcm_transport::MAX_MESSAGE_SIZE,
    );
    assert_eq!(rust_side, c_side);
    let _ = std::fs::remove_dir_all(&dir);
}
