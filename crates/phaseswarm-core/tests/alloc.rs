//! No heap allocation per step once the buffers have grown: a counting global allocator.

// A global allocator needs `unsafe`; this test binary is the only place in the workspace that has any.
#![allow(unsafe_code)]

use phaseswarm_core::scenario::{narrow_passage, scaled_passage};
use phaseswarm_core::{Method, Scenario, Simulation};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicU64, Ordering};

struct Counting;
static ALLOCATIONS: AtomicU64 = AtomicU64::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations made by `steps` steps (decide, measure, apply) after `warmup` steps: the fewest
/// over three fresh simulations. The counter is process-wide, so the test harness's own threads
/// (spawning, reporting) can allocate a few times while a fast (release) build measures; a
/// simulation that allocates per step would still count at least `steps` in every attempt.
fn allocations_per_steps(s: &Scenario, threads: usize, warmup: usize, steps: usize) -> u64 {
    (0..3)
        .map(|_| allocations_once(s, threads, warmup, steps))
        .min()
        .expect("three attempts")
}

fn allocations_once(s: &Scenario, threads: usize, warmup: usize, steps: usize) -> u64 {
    let mut sim = Simulation::new(s).unwrap();
    sim.set_threads(threads).unwrap();
    for _ in 0..warmup {
        sim.decide();
        std::hint::black_box(sim.measure());
        sim.apply();
    }
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    for _ in 0..steps {
        sim.decide();
        std::hint::black_box(sim.measure());
        sim.apply();
    }
    ALLOCATIONS.load(Ordering::Relaxed) - before
}

#[test]
fn steps_allocate_nothing_after_warmup() {
    // One test function: the counter is global, and tests in one binary run in parallel.
    for m in [
        Method::Forces,
        Method::Cbf,
        Method::CbfCos,
        Method::CbfPerturb,
        Method::CbfRobust,
    ] {
        let mut s = narrow_passage();
        s.method = m;
        assert_eq!(
            allocations_per_steps(&s, 1, 200, 300),
            0,
            "narrow passage, {m}"
        );
    }
    let big = scaled_passage(2_000);
    assert_eq!(
        allocations_per_steps(&big, 1, 20, 30),
        0,
        "2,000 robots, 1 thread"
    );
    // With a thread pool: rayon's fork-join itself runs on stack-allocated jobs.
    let a = allocations_per_steps(&big, 2, 20, 30);
    assert_eq!(a, 0, "2,000 robots, 2 threads: {a} allocations in 30 steps");
}
