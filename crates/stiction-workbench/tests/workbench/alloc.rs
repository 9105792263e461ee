//! No allocation inside the stepping loop: the number of heap allocations of a run does not depend
//! on its length (the `Trace` is allocated once, before the loop). Counted per thread by the test
//! binary's global allocator, so tests running in parallel do not disturb each other.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use stiction_design::{DesignRequest, Drive, EstimatorKind, LoopMode, Structure, design};
use stiction_sim::{
    CascadeController, Engine, EngineConfig, FrictionModel, LuGre, Plant, Signal, Stribeck,
};

struct Counting;

thread_local! {
    // `const` initialisation: no lazy init and no destructor, so the allocator may touch it.
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations_of_a_run(friction: FrictionModel, structure: Structure, duration: f64) -> usize {
    let drive = Drive::default();
    let d = design(&DesignRequest::new(drive, LoopMode::Position, structure)).unwrap();
    let plant = Plant {
        load: Signal::Step {
            amplitude: 0.03,
            start: 0.2003,
        },
        ..Plant::default()
    };
    let engine = Engine::new(plant, friction, EngineConfig::default()).unwrap();
    let mut controller = CascadeController::try_new(d.cascade).unwrap();
    let reference = Signal::Sine {
        amplitude: 0.01,
        frequency_hz: 2.0,
        phase: 0.0,
        offset: 0.0,
    };
    let before = ALLOCATIONS.with(Cell::get);
    let trace = engine.run(&mut controller, &reference, duration).unwrap();
    let after = ALLOCATIONS.with(Cell::get);
    assert!(trace.len() > 100);
    after - before
}

#[test]
fn a_run_allocates_the_same_whatever_its_length() {
    for (friction, structure) in [
        (
            FrictionModel::Stribeck(Stribeck::default()),
            Structure::Standard,
        ),
        (
            FrictionModel::LuGre(LuGre::default()),
            Structure::AccelerationFeedback(EstimatorKind::Observer),
        ),
        (
            FrictionModel::Stribeck(Stribeck::default()),
            Structure::DisturbanceObserver,
        ),
    ] {
        let short = allocations_of_a_run(friction, structure, 0.3);
        let long = allocations_of_a_run(friction, structure, 1.5);
        // Stick-slip and reversals happen throughout both runs (2 Hz sine through zero), so a
        // per-step or per-event allocation would make the long run allocate more.
        assert_eq!(
            short, long,
            "{structure:?}: allocations grow with the run length"
        );
        assert!(short < 64, "{structure:?}: {short} allocations for one run");
    }
}

/// The same with every compensation method on A (the controller's step and its breakdown
/// channels): a scenario run designs, builds and simulates; only the simulation depends on the
/// run length.
#[test]
fn a_compensated_run_allocates_the_same_whatever_its_length() {
    let allocations = |duration: f64| {
        let src = format!(
            "name = \"all\"\nduration = {duration}\n[drive]\nencoder_resolution = 1e-6\n\
             [friction]\nmodel = \"stribeck\"\n\
             [reference]\nmode = \"position\"\nshape = \"sine\"\namplitude = 0.01\nfrequency = 2.0\n\
             [[structure]]\nname = \"all\"\nkind = \"standard\"\n\
             [structure.friction_feedforward]\nsource = \"measured\"\n\
             [structure.lugre_observer]\n[structure.reference_feedforward]\n\
             [structure.hunting]\nmeasure = \"knock\"\n\
             [structure.dither]\namplitude = 0.01\nfrequency = 50.0\n"
        );
        let sc = stiction_workbench::parse("all", &src, None).unwrap();
        let before = ALLOCATIONS.with(Cell::get);
        let run = sc.run(0).unwrap();
        let after = ALLOCATIONS.with(Cell::get);
        assert!(run.trace.len() > 100);
        after - before
    };
    assert_eq!(allocations(0.3), allocations(1.5));
}
