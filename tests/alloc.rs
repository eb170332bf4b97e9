//! The frame loop allocates nothing in steady state: a counting global allocator watches the
//! thread that steps the retargeter through real motion, on a puppet (transfer mode, with
//! options, limits, a spread run and both filters) and on a human rig (match mode).

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use common::*;
use rigmap::config::{Config, Overrides};
use rigmap::mapping;
use rigmap::retarget::{Mode, Plan, Retargeter};
use rigmap::source::{bvh, kinect_csv};

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn count() {
    // `try_with`: the thread's own counter may be gone while the thread shuts down.
    let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc_zeroed(layout) }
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

fn allocations() -> usize {
    ALLOCATIONS.with(Cell::get)
}

fn config(text: &str) -> Config {
    Config::from_str(
        text,
        std::path::Path::new("alloc.toml"),
        &Overrides::default(),
    )
    .unwrap()
}

#[test]
fn stepping_the_retargeter_allocates_nothing() {
    let dog = armature("dog.toml");
    let puppet = config(&format!(
        "[armature]\nfile = \"{}\"\n[mapping]\nspread = true\n[retarget]\nmode = \"transfer\"\n[retarget.filter]\nrotations = true\n[retarget.bone.\"front_leg.L\"]\naxes = \"x,-z,y\"\nscale = 0.8\noffset_deg = [5.0, 0.0, 0.0]\n",
        dog.display()
    ));
    let human = config(&format!(
        "[armature]\nfile = \"{}\"\n[retarget]\nmode = \"match\"\n",
        shared("gltf/CesiumMan.glb").display()
    ));
    let walk = bvh::read(
        &shared("bvh/cmu_131_01_start_walk_stop.bvh"),
        bvh::Units::Auto,
    )
    .unwrap();
    let wave = kinect_csv::read(&shared("kinect-v2/Ges01_wavehand.csv")).unwrap();
    for (c, motion) in [(&puppet, &walk), (&human, &walk), (&puppet, &wave)] {
        let m = mapping::map(
            &c.armature,
            motion.profile.skeleton(),
            &c.settings,
            &c.choices,
        );
        let mut r = Retargeter::new(Plan::new(&c.armature, &m, &c.retarget, &c.bone_options));
        assert!(matches!(c.retarget.mode, Mode::Transfer | Mode::Match));
        for frame in motion.frames.iter().take(10) {
            r.step(frame);
        }
        let before = allocations();
        let mut checksum = 0.0;
        for frame in &motion.frames[10..] {
            let pose = r.step(frame);
            checksum += pose.bones[0].rotation.w;
        }
        let after = allocations();
        assert!(checksum.is_finite());
        assert_eq!(
            after - before,
            0,
            "{} frames of {} allocated",
            motion.frames.len() - 10,
            motion.path.display()
        );
    }
    // The counter does count: building a plan allocates.
    let before = allocations();
    let m = mapping::map(
        &puppet.armature,
        walk.profile.skeleton(),
        &puppet.settings,
        &puppet.choices,
    );
    let _plan = Plan::new(&puppet.armature, &m, &puppet.retarget, &puppet.bone_options);
    assert!(allocations() > before);
}
