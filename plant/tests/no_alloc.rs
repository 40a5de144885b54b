//! A plant step allocates nothing on the heap (counted by a global allocator).

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use spacehil_bridge::msg::Command;
use spacehil_plant::Plant;

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn plant_step_does_not_allocate() {
    let s = common::default_scenario("alloc", &|t| {
        t + "\n[[disturbances]]\nlink = \"link3\"\nframe = \"body\"\nforce_n = [1.0, 0.0, 0.0]\n"
    });
    let mut plant = Plant::new(&s).unwrap();
    let n = plant.model().n_joints();
    let mut cmd = Command::zero(0, n);
    cmd.joint_effort[0] = 500.0; // saturates: an event is recorded too
    plant.step(&cmd);
    let before = ALLOCS.load(Ordering::SeqCst);
    for k in 0..200 {
        cmd.header.tick = k;
        plant.step(&cmd);
        std::hint::black_box(plant.measurement());
    }
    assert_eq!(
        ALLOCS.load(Ordering::SeqCst) - before,
        0,
        "heap allocations in Plant::step"
    );
}
