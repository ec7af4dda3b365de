//! Stepping a runner never allocates, in 3-D and in any dimension: a control loop at 1 kHz must
//! not wait for the allocator. Counted with a global allocator of this test binary.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use dmpkit_core::{
    CartesianDmp, DmpConfig, DynDmp, ExecOptions, Integrator, OrientationDmp, PositionDmp,
};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations_during(f: impl FnOnce()) -> usize {
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    f();
    ALLOCATIONS.load(Ordering::SeqCst) - before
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
                &opts.rotation,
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
