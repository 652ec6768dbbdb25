//! The heap in use, and its peak, for measuring what one plan takes (`forage-lab scale`).
//!
//! forage-lab's global allocator is the system's, counting the bytes it hands out. No
//! maintained crate offers a peak that can be reset around one computation at the cost
//! of two relaxed atomics per allocation; this one is thirty lines. It is declared in the
//! library, so every binary that links forage-lab counts (and none of them may declare
//! another global allocator).

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

static IN_USE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

/// The system allocator, counting.
pub struct Counting;

fn grew(bytes: usize) {
    let now = IN_USE.fetch_add(bytes, Ordering::Relaxed) + bytes;
    PEAK.fetch_max(now, Ordering::Relaxed);
}

// SAFETY: every call is passed to the system allocator unchanged; only counters move.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        // SAFETY: the caller's contract for `alloc`, passed on.
        let block = unsafe { System.alloc(layout) };
        if !block.is_null() {
            grew(layout.size());
        }
        block
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        // SAFETY: as for `alloc`.
        let block = unsafe { System.alloc_zeroed(layout) };
        if !block.is_null() {
            grew(layout.size());
        }
        block
    }

    unsafe fn dealloc(&self, block: *mut u8, layout: Layout) {
        // SAFETY: `block` came from this allocator with `layout`.
        unsafe { System.dealloc(block, layout) };
        IN_USE.fetch_sub(layout.size(), Ordering::Relaxed);
    }

    unsafe fn realloc(&self, block: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        // SAFETY: the caller's contract for `realloc`, passed on.
        let moved = unsafe { System.realloc(block, layout, new_size) };
        if !moved.is_null() {
            IN_USE.fetch_sub(layout.size(), Ordering::Relaxed);
            grew(new_size);
        }
        moved
    }
}

#[global_allocator]
static COUNTING: Counting = Counting;

/// The peak heap, bytes, while `work` runs, above what was in use when it began (exact
/// only while no other thread allocates).
pub fn peak_of<R>(work: impl FnOnce() -> R) -> (R, usize) {
    let base = IN_USE.load(Ordering::Relaxed);
    PEAK.store(base, Ordering::Relaxed);
    let result = work();
    let peak = PEAK.load(Ordering::Relaxed).saturating_sub(base);
    (result, peak)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_peak_counts_what_the_work_held_at_once() {
        const BLOCK: usize = 64 << 20;
        let ((), peak) = peak_of(|| {
            let a = vec![1u8; BLOCK];
            drop(std::hint::black_box(a));
            let b = vec![1u8; BLOCK / 2];
            drop(std::hint::black_box(b));
        });
        // Other test threads allocate and free meanwhile, by far less than the block: the
        // peak is the larger block, give or take their noise, and not the two together.
        assert!(peak > BLOCK / 2 && peak < BLOCK + BLOCK / 2, "peak {peak}");
    }
}
