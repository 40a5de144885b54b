//! The lockstep loop allocates nothing per tick: plant step, our flight software's cycle,
//! the response-time histogram, the timing and intruder bookkeeping (copper-rs's rule,
//! checked with a counting allocator).

use spacehil_config::Scenario;
use spacehil_runtime::lockstep::NodeOptions;
use spacehil_runtime::run_in_process;
use spacehil_testkit::allocations;

#[global_allocator]
static GLOBAL: spacehil_testkit::Counting = spacehil_testkit::Counting;

#[test]
fn a_tick_of_the_lockstep_loop_allocates_nothing() {
    let mut s = Scenario::from_file(spacehil_testkit::cli::shipped("motion_sync")).unwrap();
    s.set_duration_s(3.0).unwrap();
    let mut opts = NodeOptions::in_process("noalloc", &s);
    let (mut first, mut last) = (None, None);
    let out = run_in_process(&s, &mut opts, None, false, &mut |k, n| {
        // From tick 10 (the controller's first cycles warm up) to the last.
        if k == 10 {
            first = Some(allocations());
        }
        if k == n {
            last = Some(allocations());
        }
    })
    .unwrap();
    assert!(out.summary.completed);
    let (first, last) = (first.unwrap(), last.unwrap());
    assert_eq!(
        last - first,
        0,
        "heap allocations in {} ticks",
        s.control_ticks() - 10
    );
    assert!(out
        .summary
        .timing
        .is_some_and(|t| t.response.count == s.control_ticks()));
}
