//! The controller's hot path allocates nothing in steady state: a state's three parts in, the
//! answer out (`ControllerLogic::input`, the unified law Eqs.(6)–(25) with its observer and
//! adaptation), counted by a global allocator that counts every allocation of this test binary.
//!
//! One test per binary on purpose: the count is process-wide.

use fjr_controller_node::logic::{ControllerLogic, Part};
use fjr_core::config::CONTROLLER_PARAMS;
use fjr_core::nalgebra::Vector2;
use fjr_core::params::ParamSet;
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicU64, Ordering};

struct Counting;
static ALLOCATIONS: AtomicU64 = AtomicU64::new(0);

// SAFETY: delegates to the system allocator; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        System.alloc(l)
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        System.dealloc(p, l)
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        System.realloc(p, l, n)
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn answering_a_state_allocates_nothing_in_steady_state() {
    let mut logic = ControllerLogic::new(&ParamSet::defaults(CONTROLLER_PARAMS)).unwrap();
    let period = |k: i64, logic: &mut ControllerLogic| {
        let t = k as f64 * 1e-3;
        let q = Vector2::new(0.1 * t.sin(), 0.05 * t.cos());
        let f = Vector2::new(if (2.0..3.0).contains(&t) { 3.0 } else { 0.0 }, 0.0);
        let stamp = k * 1_000_000;
        // the parts in varying order, as they come off the wire
        let parts = [
            Part::Motor(q * 1.01, q * 0.5),
            Part::Wrench(f),
            Part::Link(q, q * 0.5),
        ];
        let mut answer = None;
        for i in 0..3 {
            answer = logic.input(stamp, parts[(i + k as usize) % 3], t).or(answer);
        }
        assert!(answer.is_some(), "state {k} answered");
    };
    for k in 0..1000 {
        period(k, &mut logic); // warm-up: first answers, mode changes
    }
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    for k in 1000..5000 {
        period(k, &mut logic); // through a force event (compliance and back)
    }
    let allocated = ALLOCATIONS.load(Ordering::Relaxed) - before;
    assert_eq!(allocated, 0, "allocations in 4000 answered states");
}
