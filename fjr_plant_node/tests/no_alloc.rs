//! The plant's hot path allocates nothing in steady state: a command in, one control period
//! integrated (RK4 substeps, force schedule, joint limits, watchdog), and its latency accounted
//! (`AnswerTracker`, the fixed histograms), counted by a global allocator that counts every
//! allocation of this test binary. One test per binary on purpose: the count is process-wide.

use fjr_core::config::PLANT_PARAMS;
use fjr_core::nalgebra::Vector2;
use fjr_core::params::{ParamSet, ParamValue};
use fjr_plant_node::latency::AnswerTracker;
use fjr_plant_node::logic::PlantLogic;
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
fn a_control_period_allocates_nothing_in_steady_state() {
    let mut p = ParamSet::defaults(PLANT_PARAMS);
    // one scheduled push during the measured periods
    for (name, v) in [
        ("force_events.start", 2.0),
        ("force_events.end", 3.0),
        ("force_events.ramp", 0.05),
        ("force_events.fx", 3.0),
        ("force_events.fy", 0.0),
    ] {
        p.set(name, &ParamValue::DoubleArray(vec![v])).unwrap();
    }
    let mut logic = PlantLogic::new(&p).unwrap();
    let mut answers = AnswerTracker::default();
    let period = |k: u64, logic: &mut PlantLogic, answers: &mut AnswerTracker| {
        let now = k as f64 * 1e-3;
        let at = k * 1_000_000;
        answers.publishing(k as i64, at);
        answers.answered(k as i64, at + 300_000);
        logic.command(Vector2::new(1.0, -0.5) * now.sin(), now);
        std::hint::black_box(logic.step(now));
        if k % 1000 == 0 {
            std::hint::black_box(answers.take_window()); // a diagnostics window
        }
    };
    for k in 0..1000 {
        period(k, &mut logic, &mut answers);
    }
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    for k in 1000..5000 {
        period(k, &mut logic, &mut answers);
    }
    let allocated = ALLOCATIONS.load(Ordering::Relaxed) - before;
    assert_eq!(allocated, 0, "allocations in 4000 control periods");
}
