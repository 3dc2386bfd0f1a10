//! A global allocator wrapper that records, per thread, the number of allocations and the
//! largest single allocation request, so tests can assert "no allocation" and "allocation
//! bounded by the input size".
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

pub struct Counting;

thread_local! {
    static COUNT: Cell<usize> = const { Cell::new(0) };
    static LARGEST: Cell<usize> = const { Cell::new(0) };
}

fn note(size: usize) {
    let _ = COUNT.try_with(|c| c.set(c.get() + 1));
    let _ = LARGEST.try_with(|l| l.set(l.get().max(size)));
}

// SAFETY: every method forwards its arguments unchanged to the system allocator, so the
// GlobalAlloc contract holds; the counting only touches atomics or thread-locals.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note(layout.size());
        // SAFETY: the caller's arguments, forwarded unchanged (GlobalAlloc contract).
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: the caller's arguments, forwarded unchanged (GlobalAlloc contract).
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note(layout.size());
        // SAFETY: the caller's arguments, forwarded unchanged (GlobalAlloc contract).
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note(new_size);
        // SAFETY: the caller's arguments, forwarded unchanged (GlobalAlloc contract).
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

/// Resets this thread's counters.
pub fn reset() {
    COUNT.with(|c| c.set(0));
    LARGEST.with(|l| l.set(0));
}

/// (allocations, largest request in bytes) on this thread since `reset`.
pub fn stats() -> (usize, usize) {
    (COUNT.with(|c| c.get()), LARGEST.with(|l| l.get()))
}
