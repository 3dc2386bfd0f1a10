//! Hand-written declarations of the liblcm 1.3.1 C API used by this crate
//! (`/usr/include/lcm/lcm.h`, Debian package liblcm-dev).

#![allow(non_camel_case_types)]

use std::os::raw::{c_char, c_int, c_uint, c_void};

/// Opaque `lcm_t`.
#[repr(C)]
pub struct lcm_t {
    _private: [u8; 0],
}

/// Opaque `lcm_subscription_t`.
#[repr(C)]
pub struct lcm_subscription_t {
    _private: [u8; 0],
}

/// `lcm_recv_buf_t` of liblcm 1.3.1: exactly these four fields, in this order.
/// (Later releases are the same; `lcm` was added in 1.0.)
#[repr(C)]
pub struct lcm_recv_buf_t {
    /// Message payload, `data_size` bytes; valid only during the callback.
    pub data: *mut c_void,
    pub data_size: u32,
    /// Receive time, microseconds since the epoch.
    pub recv_utime: i64,
    pub lcm: *mut lcm_t,
}

/// `lcm_msg_handler_t`.
pub type lcm_msg_handler_t = Option<
    unsafe extern "C" fn(
        rbuf: *const lcm_recv_buf_t,
        channel: *const c_char,
        user_data: *mut c_void,
    ),
>;

/// `LCM_MAX_CHANNEL_NAME_LENGTH`.
pub const LCM_MAX_CHANNEL_NAME_LENGTH: usize = 63;
/// `LCM_MAX_MESSAGE_SIZE`.
pub const LCM_MAX_MESSAGE_SIZE: usize = 1 << 28;

#[link(name = "lcm")]
extern "C" {
    pub fn lcm_create(provider: *const c_char) -> *mut lcm_t;
    pub fn lcm_destroy(lcm: *mut lcm_t);
    pub fn lcm_get_fileno(lcm: *mut lcm_t) -> c_int;
    pub fn lcm_subscribe(
        lcm: *mut lcm_t,
        channel: *const c_char,
        handler: lcm_msg_handler_t,
        userdata: *mut c_void,
    ) -> *mut lcm_subscription_t;
    pub fn lcm_unsubscribe(lcm: *mut lcm_t, handler: *mut lcm_subscription_t) -> c_int;
    pub fn lcm_publish(
        lcm: *mut lcm_t,
        channel: *const c_char,
        data: *const c_void,
        datalen: c_uint,
    ) -> c_int;
    pub fn lcm_handle_timeout(lcm: *mut lcm_t, timeout_millis: c_int) -> c_int;
    pub fn lcm_subscription_set_queue_capacity(
        handler: *mut lcm_subscription_t,
        num_messages: c_int,
    ) -> c_int;
}

/// Layout of the Rust `lcm_recv_buf_t`, checked against the C header by `tests/c_layout.rs`.
pub mod layout {
    use super::lcm_recv_buf_t;
    use std::mem::{offset_of, size_of};
    /// Offsets of `data`, `data_size`, `recv_utime`, `lcm`, bytes.
    pub const RECV_BUF_OFFSETS: [usize; 4] = [
        offset_of!(lcm_recv_buf_t, data),
        offset_of!(lcm_recv_buf_t, data_size),
        offset_of!(lcm_recv_buf_t, recv_utime),
        offset_of!(lcm_recv_buf_t, lcm),
    ];
    /// `sizeof(lcm_recv_buf_t)`.
    pub const RECV_BUF_SIZE: usize = size_of::<lcm_recv_buf_t>();
}
