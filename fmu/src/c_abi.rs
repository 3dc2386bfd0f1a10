//! Helpers shared by the FMI 2.0 and 3.0 C entry points.

use std::any::Any;
use std::panic::{catch_unwind, AssertUnwindSafe};

use crate::instance::{Instance, Status};

/// Runs `body` on `instance`, catching panics: a panic marks the instance broken (logged with
/// `function`) and returns [`Status::Error`]. Shared by every FMI 2 and FMI 3 entry point.
pub(crate) fn guarded(
    instance: &mut Instance,
    function: &str,
    body: impl FnOnce(&mut Instance) -> Status,
) -> Status {
    match catch_unwind(AssertUnwindSafe(|| body(&mut *instance))) {
        Ok(status) => status,
        Err(payload) => {
            let what = panic_text(payload.as_ref());
            // The instance is in an unknown state: report it broken (that may panic again).
            let _ = catch_unwind(AssertUnwindSafe(|| instance.on_panic(function, &what)));
            Status::Error
        }
    }
}

/// The message of a caught panic.
pub(crate) fn panic_text(payload: &(dyn Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| (*s).to_owned())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "non-string panic payload".to_owned())
}

/// A slice from a C (pointer, length) pair; None when the pointer is null and n > 0.
///
/// # Safety
/// When non-null, `p` must point to `n` valid elements that outlive `'a`.
pub(crate) unsafe fn slice<'a, T>(p: *const T, n: usize) -> Option<&'a [T]> {
    if n == 0 {
        Some(&[])
    } else if p.is_null() {
        None
    } else {
        Some(std::slice::from_raw_parts(p, n))
    }
}

/// The mutable counterpart of [`slice`].
///
/// # Safety
/// As [`slice`], and nothing else may alias the elements during `'a`.
pub(crate) unsafe fn slice_mut<'a, T>(p: *mut T, n: usize) -> Option<&'a mut [T]> {
    if n == 0 {
        Some(&mut [])
    } else if p.is_null() {
        None
    } else {
        Some(std::slice::from_raw_parts_mut(p, n))
    }
}
