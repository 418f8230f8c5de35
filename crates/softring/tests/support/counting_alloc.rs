//! A global allocator that counts allocations (and reallocations) per
//! thread, for the allocation test and the benchmark. Include with
//! `#[path]`; it installs itself as the binary's global allocator.
//!
//! Per thread, because the test harness's own thread allocates while a test
//! runs (its bookkeeping for the test it just started): a process-wide
//! count picked those up now and then on a busy machine.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn count() {
    // (During thread teardown the counter may be gone: not counted.)
    let _ = ALLOCATIONS.try_with(|n| n.set(n.get() + 1));
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations so far on this thread.
pub fn allocations() -> usize {
    ALLOCATIONS.with(Cell::get)
}
