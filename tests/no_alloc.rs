//! The control hot path allocates nothing in steady state, in both nodes, counted by a global
//! allocator that counts every allocation of the thread that runs it (not the process's: libtest's
//! main thread, still reporting the test it has just started, allocated 4 times inside the
//! measured window of one run under load):
//! - the controller: a state in, the answer out, whole (`ControllerLogic::measurement`, what
//!   `dynamic_joint_states` gives) and as three parts (`ControllerLogic::input`), the unified law
//!   Eqs.(6)–(25) with its observer and adaptation, through a force event;
//! - the plant: a command in, one control period integrated (RK4 substeps, force schedule, joint
//!   limits, watchdog), and its latency accounted (`AnswerTracker`, the fixed histograms).
//!
//! Both run in one test, one after the other. The wire side
//! (message structs with `Vec`/`String` fields, RustDDS serialization) is not covered: it still
//! allocates per sample.

use fjr_controller_node::logic::{ControllerLogic, Part};
use fjr_core::config::{CONTROLLER_PARAMS, PLANT_PARAMS};
use fjr_core::controller::Measurement;
use fjr_core::nalgebra::Vector2;
use fjr_core::params::{ParamSet, ParamValue};
use fjr_plant_node::latency::AnswerTracker;
use fjr_plant_node::logic::PlantLogic;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    // const-initialised and without a destructor: reading it never allocates
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

fn count() {
    // try_with: a thread being torn down has no counter left, and is not the test's
    let _ = ALLOCATIONS.try_with(|n| n.set(n.get() + 1));
}

/// Allocations made so far by the calling thread.
fn allocations() -> u64 {
    ALLOCATIONS.with(Cell::get)
}

// SAFETY: delegates to the system allocator; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        count();
        System.alloc(l)
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        System.dealloc(p, l)
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        count();
        System.realloc(p, l, n)
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn the_hot_path_of_both_nodes_allocates_nothing_in_steady_state() {
    answering_a_state_allocates_nothing_in_steady_state(true);
    answering_a_state_allocates_nothing_in_steady_state(false);
    a_control_period_allocates_nothing_in_steady_state();
}

fn answering_a_state_allocates_nothing_in_steady_state(whole: bool) {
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
        if whole {
            let m = Measurement {
                q,
                dq: q * 0.5,
                theta: q * 1.01,
                dtheta: q * 0.5,
                f_e: f,
            };
            assert!(
                logic.measurement(stamp, m, t).is_some(),
                "state {k} answered"
            );
            return;
        }
        let mut answer = None;
        for i in 0..3 {
            answer = logic
                .input(stamp, parts[(i + k as usize) % 3], t)
                .or(answer);
        }
        assert!(answer.is_some(), "state {k} answered");
    };
    for k in 0..1000 {
        period(k, &mut logic); // warm-up: first answers, mode changes
    }
    let before = allocations();
    for k in 1000..5000 {
        period(k, &mut logic); // through a force event (compliance and back)
    }
    let allocated = allocations() - before;
    assert_eq!(
        allocated, 0,
        "allocations in 4000 answered states (whole: {whole})"
    );
}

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
    let before = allocations();
    for k in 1000..5000 {
        period(k, &mut logic, &mut answers);
    }
    let allocated = allocations() - before;
    assert_eq!(allocated, 0, "allocations in 4000 control periods");
}
