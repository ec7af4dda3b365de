//! Stepping a runner never allocates, in 3-D and in any dimension: a control loop at 1 kHz must
//! not wait for the allocator. Counted with a global allocator of this test binary.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use dmpkit_core::{
    CartesianDmp, DmpConfig, DynDmp, ExecOptions, Integrator, OrientationDmp, PositionDmp,
};

struct Counting;

thread_local! {
    // per thread: the test harness runs tests on several threads at once
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|a| a.set(a.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations_during(f: impl FnOnce()) -> usize {
    let before = ALLOCATIONS.with(Cell::get);
    f();
    ALLOCATIONS.with(Cell::get) - before
}

#[test]
fn stepping_runners_does_not_allocate() {
    let t: Vec<f64> = (0..400).map(|k| k as f64 * 0.005).collect();
    let curve = |d: usize| -> Vec<f64> {
        t.iter()
            .flat_map(|&s| (0..d).map(move |j| (j as f64 + 1.0) * s + (s * j as f64).sin()))
            .collect()
    };
    let q: Vec<[f64; 4]> = t
        .iter()
        .map(|&s| [(0.3 * s).cos(), 0.0, (0.3 * s).sin(), 0.0])
        .collect();
    let cfg = DmpConfig::builder().n_kernels(30).build().unwrap();
    for integrator in [Integrator::Euler, Integrator::Rk4] {
        let opts = ExecOptions {
            integrator,
            ..ExecOptions::default()
        };
        let mut any = DynDmp::new(cfg);
        any.fit(&t, &curve(7), None, None, None).unwrap();
        let mut run = any.start(&[0.0; 7], &[1.0; 7], &opts).unwrap();
        let mut out = vec![0.0; 22];
        run.step(0.005).unwrap(); // the first step checks the step size once
        assert_eq!(
            allocations_during(|| {
                for _ in 0..500 {
                    run.step(0.005).unwrap();
                    run.write_state(&mut out);
                }
            }),
            0,
            "7-D {integrator:?}"
        );
        let mut pos = PositionDmp::new(cfg);
        pos.fit(&t, &curve(3), None, None, None).unwrap();
        let mut prun = pos.start(&[0.0; 3], &[1.0; 3], &opts).unwrap();
        prun.step(0.005).unwrap();
        assert_eq!(
            allocations_during(|| {
                for _ in 0..500 {
                    prun.step(0.005).unwrap();
                }
            }),
            0
        );
        let mut ori = OrientationDmp::new(cfg);
        ori.fit(&t, &q, None).unwrap();
        let mut orun = ori
            .start([1.0, 0.0, 0.0, 0.0], [0.8, 0.0, 0.6, 0.0], &opts)
            .unwrap();
        orun.step(0.005).unwrap();
        let mut o11 = [0.0; 11];
        assert_eq!(
            allocations_during(|| {
                for _ in 0..500 {
                    orun.step(0.005).unwrap();
                    orun.write_state(&mut o11);
                }
            }),
            0
        );
        let mut cart = CartesianDmp::new(cfg);
        cart.fit(&t, &curve(3), &q, None, None, None).unwrap();
        let mut crun = cart
            .start(
                &[0.0; 3],
                &[1.0; 3],
                [1.0, 0.0, 0.0, 0.0],
                [0.8, 0.0, 0.6, 0.0],
                &opts,
            )
            .unwrap();
        crun.step(0.005).unwrap();
        let mut o20 = [0.0; 20];
        assert_eq!(
            allocations_during(|| {
                for _ in 0..500 {
                    crun.step(0.005).unwrap();
                    crun.write_state(&mut o20);
                }
            }),
            0
        );
    }
}

#[test]
fn closed_loop_steps_do_not_allocate() {
    let t: Vec<f64> = (0..400).map(|k| k as f64 * 0.005).collect();
    let curve = |d: usize| -> Vec<f64> {
        t.iter()
            .flat_map(|&s| (0..d).map(move |j| (j as f64 + 1.0) * s + (s * j as f64).sin()))
            .collect()
    };
    let cfg = DmpConfig::builder().n_kernels(30).build().unwrap();
    let obstacles = dmpkit_core::Obstacles::new(&[0.5, 0.5, 0.6, 1.0, 1.2, 0.9], 1000.0, 6.0)
        .map(std::sync::Arc::new)
        .unwrap();
    for integrator in [Integrator::Euler, Integrator::Rk4] {
        let opts = ExecOptions {
            integrator,
            phase_stop: 100.0,
            goal_filter: Some(10.0),
            ..ExecOptions::default()
        };
        let mut any = DynDmp::new(cfg);
        any.fit(&t, &curve(7), None, None, None).unwrap();
        let mut run = any.start(&[0.0; 7], &[1.0; 7], &opts).unwrap();
        run.step(0.005).unwrap();
        // the goal moves under the filter during every counted step
        run.set_goal(&[1.5, 0.5, 1.2, 0.8, 1.0, 1.3, 0.7]).unwrap();
        let (mut y, mut yd, mut out) = ([0.0; 7], [0.0; 7], [0.0; 22]);
        let c = [0.1; 7];
        assert_eq!(
            allocations_during(|| {
                for _ in 0..500 {
                    run.write_state(&mut out);
                    y.copy_from_slice(&out[..7]);
                    yd.copy_from_slice(&out[7..14]);
                    y[0] += 1e-4;
                    run.step_with(0.005, Some(&y), Some(&yd), Some(&y), Some(&c))
                        .unwrap();
                }
            }),
            0,
            "7-D {integrator:?}"
        );
        let mut pos = PositionDmp::new(cfg);
        pos.fit(&t, &curve(3), None, None, None).unwrap();
        let popts = ExecOptions {
            obstacles: Some(obstacles.clone()),
            goal_filter: Some(10.0),
            ..opts.clone()
        };
        let mut prun = pos.start(&[0.0; 3], &[1.0; 3], &popts).unwrap();
        prun.step(0.005).unwrap();
        prun.set_goal(&[1.2, 0.8, 1.0]).unwrap();
        let actual = [0.01, 0.0, 0.0];
        assert_eq!(
            allocations_during(|| {
                for _ in 0..500 {
                    prun.step_with(0.005, None, None, Some(&actual), Some(&[0.0, 0.1, 0.0]))
                        .unwrap();
                }
            }),
            0,
            "3-D {integrator:?}"
        );
    }
}
