//! Stepping a runner never allocates, in 3-D and in any dimension, open loop and closed loop
//! (math.md §11: measured state, phase stopping, coupling, obstacles, goal filter, goal
//! changes): a control loop at 1 kHz must not wait for the allocator. Counted with a global
//! allocator of this test binary.
//!
//! Every case is a closure called once to warm up (the first step checks the step size and
//! caches it; its allocations are reported, not asserted, and are 0 today) and then [`STEPS`]
//! times, counted; the counted calls must not allocate.
//!
//! To see where a case allocates, run with `DMPKIT_ALLOC_TRACE=<part of the case's name>` and
//! `-- --nocapture`: every counted allocation of the matching cases prints a backtrace.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::Arc;

use dmpkit_core::{
    Alloc, CartesianDmp, CartesianFeedback, CartesianRunner, DefaultAllocator, Dim, DmpConfig,
    DynDmp, ExecOptions, Formulation, Integrator, Obstacles, OrientationDmp, OrientationRunner,
    PositionDmp, RotationSpec, Runner,
};
use nalgebra::{DMatrix, Vector3};

struct Counting;

thread_local! {
    // per thread: the test harness runs tests on several threads at once
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
    /// Print a backtrace of every counted allocation (set by [`Cases`], DMPKIT_ALLOC_TRACE).
    static TRACE: Cell<bool> = const { Cell::new(false) };
    /// Inside the tracer, whose own allocations are not counted.
    static IN_TRACE: Cell<bool> = const { Cell::new(false) };
}

fn note_allocation() {
    let _ = IN_TRACE.try_with(|busy| {
        if busy.get() {
            return;
        }
        let _ = ALLOCATIONS.try_with(|a| a.set(a.get() + 1));
        if TRACE.try_with(Cell::get).unwrap_or(false) {
            busy.set(true);
            eprintln!(
                "--- allocation:\n{}",
                std::backtrace::Backtrace::force_capture()
            );
            busy.set(false);
        }
    });
}

unsafe impl GlobalAlloc for Counting {
    // (the default `realloc` and `alloc_zeroed` call `alloc`: counted too)
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note_allocation();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// The number of allocations `f` makes on this thread.
fn allocations_during(f: impl FnOnce()) -> usize {
    let before = ALLOCATIONS.with(Cell::get);
    f();
    ALLOCATIONS.with(Cell::get) - before
}

/// Counted calls of each case (after one call to warm up).
const STEPS: usize = 100;
const DT: f64 = 0.005;
const FORMULATIONS: [Formulation; 3] =
    [Formulation::Original, Formulation::Bio, Formulation::Global];
const INTEGRATORS: [Integrator; 2] = [Integrator::Euler, Integrator::Rk4];
const PHASE_STOP: f64 = 100.0;
const GOAL_FILTER: f64 = 10.0;

/// One counted case: its name, the allocations of its warm-up call (`None`: not warmed up by
/// [`Cases`]), and those of its `steps` counted calls.
struct Row {
    name: String,
    first: Option<usize>,
    steps: usize,
    counted: usize,
}

/// The cases of one test, checked together at its end (so one report lists every allocating
/// case).
#[derive(Default)]
struct Cases(Vec<Row>);

impl Cases {
    /// Counts `step`: one warm-up call (its allocations are reported, not asserted), then
    /// [`STEPS`] counted calls.
    fn count(&mut self, name: String, mut step: impl FnMut()) {
        let trace = traced(&name);
        if trace {
            eprintln!("=== {name}: warm-up call");
        }
        TRACE.with(|t| t.set(trace));
        let first = allocations_during(&mut step);
        TRACE.with(|t| t.set(false));
        self.count_calls(name, Some(first), STEPS, step);
    }

    /// Counts `calls` calls of `step`, without a warm-up (the caller warmed the runner up).
    fn count_calls(
        &mut self,
        name: String,
        first: Option<usize>,
        calls: usize,
        mut step: impl FnMut(),
    ) {
        let trace = traced(&name);
        if trace {
            eprintln!("=== {name}: {calls} counted calls");
        }
        TRACE.with(|t| t.set(trace));
        let counted = allocations_during(|| {
            for _ in 0..calls {
                step();
            }
        });
        TRACE.with(|t| t.set(false));
        self.0.push(Row {
            name,
            first,
            steps: calls,
            counted,
        });
    }

    /// Prints every case (`--nocapture` shows it) and asserts that no counted call allocated.
    fn check(self, what: &str) {
        let mut bad = Vec::new();
        for r in &self.0 {
            let first = r.first.map_or("-".to_string(), |n| n.to_string());
            println!(
                "{what}: {:<70} warm-up {first:>3}, {:>4} in {} calls",
                r.name, r.counted, r.steps
            );
            if r.counted > 0 {
                bad.push(format!(
                    "{}: {} allocations in {} calls ({:.2} per call)",
                    r.name,
                    r.counted,
                    r.steps,
                    r.counted as f64 / r.steps as f64
                ));
            }
        }
        assert!(
            bad.is_empty(),
            "{what}: {} of {} cases:\n{}",
            bad.len(),
            self.0.len(),
            bad.join("\n")
        );
    }
}

/// Whether DMPKIT_ALLOC_TRACE asks for backtraces of the case `name` (read outside the counted
/// calls: reading it allocates).
fn traced(name: &str) -> bool {
    std::env::var("DMPKIT_ALLOC_TRACE").is_ok_and(|p| name.contains(&p))
}

// ----- demonstrations and goals ---------------------------------------------------------------

fn times() -> Vec<f64> {
    (0..400).map(|k| k as f64 * DT).collect()
}

/// A curved `d`-dimensional demonstration (row-major).
fn curve(d: usize) -> Vec<f64> {
    times()
        .iter()
        .flat_map(|&s| (0..d).map(move |j| (j as f64 + 1.0) * s + (s * j as f64).sin()))
        .collect()
}

/// The demonstration's start-to-goal vector (its start is 0).
fn demo_delta(d: usize) -> Vec<f64> {
    let c = curve(d);
    c[c.len() - d..].to_vec()
}

/// The demonstration's axis of rotation (every coordinate of its error non-zero, as
/// `original` needs).
const AXIS: [f64; 3] = [0.3, 1.0, 0.2];

/// A turn about [`AXIS`] by 0.6 rad/s (quaternions `w, x, y, z`).
fn quats() -> Vec<[f64; 4]> {
    times().iter().map(|&s| turn(0.6 * s)).collect()
}

/// The rotation by `angle` about [`AXIS`].
fn turn(angle: f64) -> [f64; 4] {
    let n = AXIS.iter().map(|c| c * c).sum::<f64>().sqrt();
    let (c, s) = ((0.5 * angle).cos(), (0.5 * angle).sin() / n);
    [c, s * AXIS[0], s * AXIS[1], s * AXIS[2]]
}

fn unit(q: [f64; 4]) -> [f64; 4] {
    let n = q.iter().map(|c| c * c).sum::<f64>().sqrt();
    q.map(|c| c / n)
}

fn config(f: Formulation) -> DmpConfig {
    DmpConfig::builder()
        .n_kernels(30)
        .formulation(f)
        .build()
        .unwrap()
}

/// A point runner's start, goal and the two goals `set_goal` alternates between.
struct PointGoals {
    start: Vec<f64>,
    goal: Vec<f64>,
    alt: [Vec<f64>; 2],
}

impl PointGoals {
    /// From 0 to 1 in every coordinate; the other goals differ in every coordinate.
    fn spread(d: usize) -> Self {
        let at = |a: f64| (0..d).map(|j| 1.0 + a * (j as f64 + 1.0).sin()).collect();
        PointGoals {
            start: vec![0.0; d],
            goal: vec![1.0; d],
            alt: [at(0.2), at(-0.3)],
        }
    }

    /// Every goal on the demonstration's start-to-goal ray from 0 (so a custom `R_g = I`
    /// maps the demonstration's direction to every execution's).
    fn on_demo_ray(d: usize) -> Self {
        let delta = demo_delta(d);
        let at = |a: f64| delta.iter().map(|v| a * v).collect();
        PointGoals {
            start: vec![0.0; d],
            goal: at(0.5),
            alt: [at(0.8), at(0.6)],
        }
    }

    fn alt(&self) -> [&[f64]; 2] {
        [&self.alt[0], &self.alt[1]]
    }
}

/// The rotation modes of `global` in 3-D, with the goals each one accepts.
fn rotations_3d() -> Vec<(&'static str, RotationSpec, bool)> {
    // (name, spec, whether the goals must lie on the demonstration's ray)
    vec![
        (
            "workbench",
            RotationSpec::Workbench {
                normal: Vector3::z(),
            },
            false,
        ),
        (
            "planar",
            RotationSpec::Planar {
                exec_normal: Vector3::new(1.0, -1.0, 0.2),
                demo_normal: Some(Vector3::new(1.0, -1.0, 0.0)),
            },
            false,
        ),
        (
            "planar (demo's normal)",
            RotationSpec::Planar {
                exec_normal: Vector3::new(1.0, -1.0, 0.2),
                demo_normal: None,
            },
            false,
        ),
        (
            "custom",
            RotationSpec::Custom(DMatrix::identity(3, 3)),
            true,
        ),
    ]
}

// ----- point runners (3-D position and any dimension) ---------------------------------------

const Y: u8 = 1;
const YD: u8 = 2;
const ACTUAL: u8 = 4;
const COUPLING: u8 = 8;
/// `step` (0) and `step_with` with each input alone and with all.
const POINT_FEEDBACK: [(&str, u8); 6] = [
    ("step", 0),
    ("step_with y", Y),
    ("step_with yd", YD),
    ("step_with actual", ACTUAL),
    ("step_with coupling", COUPLING),
    ("step_with y+yd+actual+coupling", Y | YD | ACTUAL | COUPLING),
];

fn on(mask: u8, bit: u8, v: &[f64]) -> Option<&[f64]> {
    (mask & bit != 0).then_some(v)
}

/// A robot that lags the DMP a little, and the buffers of one closed-loop step (made once).
struct PointRobot {
    out: Vec<f64>,
    y: Vec<f64>,
    yd: Vec<f64>,
    actual: Vec<f64>,
    coupling: Vec<f64>,
}

impl PointRobot {
    fn new(d: usize) -> Self {
        PointRobot {
            out: vec![0.0; 3 * d + 1],
            y: vec![0.0; d],
            yd: vec![0.0; d],
            actual: vec![0.0; d],
            coupling: (0..d).map(|j| 0.1 * (j as f64 - 1.0)).collect(),
        }
    }

    /// Reads the runner's sample (`write_state`) and steps it with the inputs of `mask`
    /// (measured values near its own, so the measured-state paths really change the state).
    fn step<D: Dim>(&mut self, run: &mut Runner<D>, mask: u8)
    where
        DefaultAllocator: Alloc<D>,
    {
        let d = run.dims();
        run.write_state(&mut self.out);
        if mask == 0 {
            run.step(DT).unwrap();
            return;
        }
        for j in 0..d {
            self.y[j] = self.out[j] + 1e-4;
            self.yd[j] = 0.99 * self.out[d + j];
            self.actual[j] = self.out[j] + 0.01;
        }
        run.step_with(
            DT,
            on(mask, Y, &self.y),
            on(mask, YD, &self.yd),
            on(mask, ACTUAL, &self.actual),
            on(mask, COUPLING, &self.coupling),
        )
        .unwrap();
    }
}

/// Every [`POINT_FEEDBACK`] case on a copy of `run`.
fn point_feedback<D: Dim>(cases: &mut Cases, label: &str, run: &Runner<D>)
where
    DefaultAllocator: Alloc<D>,
{
    for (name, mask) in POINT_FEEDBACK {
        let (mut run, mut robot) = (run.clone(), PointRobot::new(run.dims()));
        cases.count(format!("{label}: {name}"), || robot.step(&mut run, mask));
    }
}

/// `set_goal` alone and followed by a step, the goal alternating, on copies of `run`.
fn point_set_goal<D: Dim>(cases: &mut Cases, label: &str, run: &Runner<D>, goals: [&[f64]; 2])
where
    DefaultAllocator: Alloc<D>,
{
    let mut alone = run.clone();
    let mut k = 0;
    cases.count(format!("{label}: set_goal"), || {
        alone.set_goal(goals[k % 2]).unwrap();
        k += 1;
    });
    let (mut run, mut robot) = (run.clone(), PointRobot::new(run.dims()));
    cases.count(format!("{label}: set_goal + step"), || {
        run.set_goal(goals[k % 2]).unwrap();
        k += 1;
        robot.step(&mut run, 0);
    });
}

/// A point runner's cases with `opts`: feedback, goal changes, a goal filter (moving during
/// the counted steps), and obstacles (with a goal filter too) when given. `start` starts the
/// model from `goals.start` to `goals.goal`.
fn point_cases<D: Dim>(
    cases: &mut Cases,
    label: &str,
    start: impl Fn(&ExecOptions) -> Runner<D>,
    opts: &ExecOptions,
    goals: &PointGoals,
    obstacles: Option<&Arc<Obstacles>>,
) where
    DefaultAllocator: Alloc<D>,
{
    let run = start(opts);
    point_feedback(cases, label, &run);
    point_set_goal(cases, label, &run, goals.alt());
    let filtered = ExecOptions {
        goal_filter: Some(GOAL_FILTER),
        ..opts.clone()
    };
    let run = start(&filtered);
    point_set_goal(cases, &format!("{label}, goal filter"), &run, goals.alt());
    let mut moving = run;
    moving.set_goal(goals.alt()[0]).unwrap();
    point_feedback(cases, &format!("{label}, goal filter moving"), &moving);
    if let Some(o) = obstacles {
        let with = ExecOptions {
            obstacles: Some(Arc::clone(o)),
            ..opts.clone()
        };
        let n = o.len();
        point_feedback(cases, &format!("{label}, {n} obstacles"), &start(&with));
        let both = ExecOptions {
            goal_filter: Some(GOAL_FILTER),
            ..with
        };
        let mut moving = start(&both);
        moving.set_goal(goals.alt()[0]).unwrap();
        let label = format!("{label}, {n} obstacles + goal filter moving");
        point_feedback(cases, &label, &moving);
    }
}

fn obstacles() -> Arc<Obstacles> {
    let centers = [0.5, 0.5, 0.6, 0.3, 0.2, 0.35, 0.8, 0.9, 0.7];
    Arc::new(Obstacles::new(&centers, 1000.0, 6.0).unwrap())
}

fn closed_loop_opts(integrator: Integrator) -> ExecOptions {
    ExecOptions {
        integrator,
        phase_stop: PHASE_STOP,
        ..ExecOptions::default()
    }
}

// ----- orientation runners ------------------------------------------------------------------

const Q: u8 = 1;
const OMEGA: u8 = 2;
const ACTUAL_Q: u8 = 4;
const O_COUPLING: u8 = 8;
const ORIENTATION_FEEDBACK: [(&str, u8); 6] = [
    ("step", 0),
    ("step_with q", Q),
    ("step_with omega", OMEGA),
    ("step_with actual_q", ACTUAL_Q),
    ("step_with coupling", O_COUPLING),
    (
        "step_with q+omega+actual_q+coupling",
        Q | OMEGA | ACTUAL_Q | O_COUPLING,
    ),
];

/// The orientation counterpart of [`PointRobot`].
struct OrientationRobot {
    out: [f64; 11],
    coupling: [f64; 3],
}

impl OrientationRobot {
    fn new() -> Self {
        OrientationRobot {
            out: [0.0; 11],
            coupling: [0.1, -0.1, 0.05],
        }
    }

    fn step(&mut self, run: &mut OrientationRunner, mask: u8) {
        run.write_state(&mut self.out);
        if mask == 0 {
            run.step(DT).unwrap();
            return;
        }
        let o = &self.out;
        let q = unit([o[0], o[1] + 1e-4, o[2], o[3]]);
        let omega = [0.99 * o[4], 0.99 * o[5] + 1e-3, 0.99 * o[6]];
        let actual = unit([o[0], o[1] + 0.01, o[2], o[3]]);
        run.step_with(
            DT,
            (mask & Q != 0).then_some(q),
            (mask & OMEGA != 0).then_some(omega),
            (mask & ACTUAL_Q != 0).then_some(actual),
            (mask & O_COUPLING != 0).then_some(&self.coupling[..]),
        )
        .unwrap();
    }
}

fn orientation_feedback(cases: &mut Cases, label: &str, run: &OrientationRunner) {
    for (name, mask) in ORIENTATION_FEEDBACK {
        let (mut run, mut robot) = (run.clone(), OrientationRobot::new());
        cases.count(format!("{label}: {name}"), || robot.step(&mut run, mask));
    }
}

fn orientation_set_goal(
    cases: &mut Cases,
    label: &str,
    run: &OrientationRunner,
    goals: [[f64; 4]; 2],
) {
    let mut alone = run.clone();
    let mut k = 0;
    cases.count(format!("{label}: set_goal"), || {
        alone.set_goal(goals[k % 2]).unwrap();
        k += 1;
    });
    let (mut run, mut robot) = (run.clone(), OrientationRobot::new());
    cases.count(format!("{label}: set_goal + step"), || {
        run.set_goal(goals[k % 2]).unwrap();
        k += 1;
        robot.step(&mut run, 0);
    });
}

/// From the identity to `goal`, `set_goal` alternating between `alt`.
fn orientation_cases(
    cases: &mut Cases,
    label: &str,
    dmp: &OrientationDmp,
    opts: &ExecOptions,
    goal: [f64; 4],
    alt: [[f64; 4]; 2],
) {
    let start = |o: &ExecOptions| dmp.start([1.0, 0.0, 0.0, 0.0], goal, o).unwrap();
    let run = start(opts);
    orientation_feedback(cases, label, &run);
    orientation_set_goal(cases, label, &run, alt);
    let filtered = ExecOptions {
        goal_filter: Some(GOAL_FILTER),
        ..opts.clone()
    };
    let run = start(&filtered);
    orientation_set_goal(cases, &format!("{label}, goal filter"), &run, alt);
    let mut moving = run;
    moving.set_goal(alt[0]).unwrap();
    orientation_feedback(cases, &format!("{label}, goal filter moving"), &moving);
}

// ----- Cartesian runners --------------------------------------------------------------------

const C_Y: u8 = 1;
const C_YD: u8 = 2;
const C_Q: u8 = 4;
const C_OMEGA: u8 = 8;
const C_ACTUAL: u8 = 16;
const C_ACTUAL_Q: u8 = 32;
const C_COUPLING: u8 = 64;
const CARTESIAN_FEEDBACK: [(&str, u8); 9] = [
    ("step", 0),
    ("step_with y", C_Y),
    ("step_with yd", C_YD),
    ("step_with q", C_Q),
    ("step_with omega", C_OMEGA),
    ("step_with actual", C_ACTUAL),
    ("step_with actual_q", C_ACTUAL_Q),
    ("step_with coupling", C_COUPLING),
    ("step_with all feedback", 127),
];

struct CartesianRobot {
    out: [f64; 20],
    y: [f64; 3],
    yd: [f64; 3],
    actual: [f64; 3],
    coupling: [f64; 6],
}

impl CartesianRobot {
    fn new() -> Self {
        CartesianRobot {
            out: [0.0; 20],
            y: [0.0; 3],
            yd: [0.0; 3],
            actual: [0.0; 3],
            coupling: [0.1, -0.2, 0.05, 0.1, -0.1, 0.05],
        }
    }

    fn step(&mut self, run: &mut CartesianRunner, mask: u8) {
        run.write_state(&mut self.out);
        if mask == 0 {
            run.step(DT).unwrap();
            return;
        }
        let o = &self.out;
        for j in 0..3 {
            self.y[j] = o[j] + 1e-4;
            self.yd[j] = 0.99 * o[3 + j];
            self.actual[j] = o[j] + 0.01;
        }
        let q = unit([o[9], o[10] + 1e-4, o[11], o[12]]);
        let omega = [0.99 * o[13], 0.99 * o[14] + 1e-3, 0.99 * o[15]];
        let actual_q = unit([o[9], o[10] + 0.01, o[11], o[12]]);
        let fb = CartesianFeedback {
            y: on(mask, C_Y, &self.y),
            yd: on(mask, C_YD, &self.yd),
            q: (mask & C_Q != 0).then_some(q),
            omega: (mask & C_OMEGA != 0).then_some(omega),
            actual: on(mask, C_ACTUAL, &self.actual),
            actual_q: (mask & C_ACTUAL_Q != 0).then_some(actual_q),
            coupling: on(mask, C_COUPLING, &self.coupling),
        };
        run.step_with(DT, &fb).unwrap();
    }
}

fn cartesian_feedback(cases: &mut Cases, label: &str, run: &CartesianRunner) {
    for (name, mask) in CARTESIAN_FEEDBACK {
        let (mut run, mut robot) = (run.clone(), CartesianRobot::new());
        cases.count(format!("{label}: {name}"), || robot.step(&mut run, mask));
    }
}

fn cartesian_set_goal(
    cases: &mut Cases,
    label: &str,
    run: &CartesianRunner,
    goals: [(&[f64], [f64; 4]); 2],
) {
    let mut alone = run.clone();
    let mut k = 0;
    cases.count(format!("{label}: set_goal"), || {
        let (g, qg) = goals[k % 2];
        alone.set_goal(g, qg).unwrap();
        k += 1;
    });
    let (mut run, mut robot) = (run.clone(), CartesianRobot::new());
    cases.count(format!("{label}: set_goal + step"), || {
        let (g, qg) = goals[k % 2];
        run.set_goal(g, qg).unwrap();
        k += 1;
        robot.step(&mut run, 0);
    });
}

// ----- the tests ----------------------------------------------------------------------------

#[test]
fn stepping_runners_does_not_allocate() {
    let t = times();
    let q = quats();
    let cfg = DmpConfig::builder().n_kernels(30).build().unwrap();
    for integrator in INTEGRATORS {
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
fn position_closed_loop_does_not_allocate() {
    let mut cases = Cases::default();
    let obstacles = obstacles();
    for f in FORMULATIONS {
        let mut dmp = PositionDmp::new(config(f));
        dmp.fit(&times(), &curve(3), None, None, None).unwrap();
        for integrator in INTEGRATORS {
            let opts = closed_loop_opts(integrator);
            let label = format!("3-D {f:?} {integrator:?}");
            let goals = PointGoals::spread(3);
            let start = |o: &_| dmp.start(&goals.start, &goals.goal, o).unwrap();
            point_cases(&mut cases, &label, start, &opts, &goals, Some(&obstacles));
            if f != Formulation::Global {
                continue;
            }
            // the laws of goal changes and of the goal filter under each R_g mode
            for (name, rotation, on_ray) in rotations_3d() {
                let opts = ExecOptions {
                    rotation,
                    ..opts.clone()
                };
                let goals = if on_ray {
                    PointGoals::on_demo_ray(3)
                } else {
                    PointGoals::spread(3)
                };
                let label = format!("{label} rotation {name}");
                let start = |o: &_| dmp.start(&goals.start, &goals.goal, o).unwrap();
                point_cases(&mut cases, &label, start, &opts, &goals, None);
            }
        }
    }
    cases.check("position runner");
}

#[test]
fn any_dimension_closed_loop_does_not_allocate() {
    let mut cases = Cases::default();
    let obstacles = obstacles();
    for f in FORMULATIONS {
        for d in [1, 3, 7] {
            let mut dmp = DynDmp::new(config(f));
            dmp.fit(&times(), &curve(d), None, None, None).unwrap();
            for integrator in INTEGRATORS {
                let opts = closed_loop_opts(integrator);
                let label = format!("Dyn {d}-D {f:?} {integrator:?}");
                // obstacles steer a 3-D position: a 3-D `Dyn` model takes them too
                let o = (d == 3).then_some(&obstacles);
                let goals = PointGoals::spread(d);
                let start = |o: &_| dmp.start(&goals.start, &goals.goal, o).unwrap();
                point_cases(&mut cases, &label, start, &opts, &goals, o);
                if f == Formulation::Global {
                    let opts = ExecOptions {
                        rotation: RotationSpec::Custom(DMatrix::identity(d, d)),
                        ..opts
                    };
                    let label = format!("{label} rotation custom");
                    let goals = PointGoals::on_demo_ray(d);
                    let start = |o: &_| dmp.start(&goals.start, &goals.goal, o).unwrap();
                    point_cases(&mut cases, &label, start, &opts, &goals, None);
                }
            }
        }
    }
    cases.check("Dyn runner");
}

#[test]
fn orientation_closed_loop_does_not_allocate() {
    let mut cases = Cases::default();
    let spread = [unit([0.9, 0.1, 0.4, 0.05]), unit([0.85, -0.05, 0.5, 0.1])];
    // turns about the demonstration's axis: a custom R_g = I maps its direction to theirs
    let about_axis = [turn(0.8), turn(0.5)];
    for f in FORMULATIONS {
        let mut dmp = OrientationDmp::new(config(f));
        dmp.fit(&times(), &quats(), None).unwrap();
        for integrator in INTEGRATORS {
            let opts = closed_loop_opts(integrator);
            let label = format!("orientation {f:?} {integrator:?}");
            orientation_cases(&mut cases, &label, &dmp, &opts, turn(0.6), spread);
            if f != Formulation::Global {
                continue;
            }
            let rotations = [
                (
                    "workbench",
                    RotationSpec::Workbench {
                        normal: Vector3::z(),
                    },
                    spread,
                ),
                (
                    "planar",
                    RotationSpec::Planar {
                        exec_normal: Vector3::x(),
                        demo_normal: Some(Vector3::x()),
                    },
                    about_axis,
                ),
                (
                    "custom",
                    RotationSpec::Custom(DMatrix::identity(3, 3)),
                    about_axis,
                ),
            ];
            for (name, rotation, alt) in rotations {
                let opts = ExecOptions {
                    rotation,
                    ..opts.clone()
                };
                let label = format!("{label} rotation {name}");
                orientation_cases(&mut cases, &label, &dmp, &opts, turn(0.6), alt);
            }
        }
    }
    cases.check("orientation runner");
}

/// A Cartesian runner's cases with `opts`, from 0 and the identity (`start`): feedback, goal
/// changes, a goal filter (moving during the counted steps), and obstacles (with a goal filter
/// too) when given.
fn cartesian_cases(
    cases: &mut Cases,
    label: &str,
    start: impl Fn(&ExecOptions) -> CartesianRunner,
    opts: &ExecOptions,
    goals: [(&[f64], [f64; 4]); 2],
    obstacles: Option<&Arc<Obstacles>>,
) {
    let run = start(opts);
    cartesian_feedback(cases, label, &run);
    cartesian_set_goal(cases, label, &run, goals);
    let filtered = ExecOptions {
        goal_filter: Some(GOAL_FILTER),
        ..opts.clone()
    };
    let run = start(&filtered);
    cartesian_set_goal(cases, &format!("{label}, goal filter"), &run, goals);
    let mut moving = run;
    moving.set_goal(goals[0].0, goals[0].1).unwrap();
    cartesian_feedback(cases, &format!("{label}, goal filter moving"), &moving);
    if let Some(o) = obstacles {
        let with = ExecOptions {
            obstacles: Some(Arc::clone(o)),
            ..opts.clone()
        };
        let n = o.len();
        cartesian_feedback(cases, &format!("{label}, {n} obstacles"), &start(&with));
        let both = ExecOptions {
            goal_filter: Some(GOAL_FILTER),
            ..with
        };
        let mut moving = start(&both);
        moving.set_goal(goals[0].0, goals[0].1).unwrap();
        let label = format!("{label}, {n} obstacles + goal filter moving");
        cartesian_feedback(cases, &label, &moving);
    }
}

#[test]
fn cartesian_closed_loop_does_not_allocate() {
    let mut cases = Cases::default();
    let obstacles = obstacles();
    let q0 = [1.0, 0.0, 0.0, 0.0];
    let goals: [(&[f64], [f64; 4]); 2] = [
        (&[1.2, 0.8, 1.0], unit([0.9, 0.1, 0.4, 0.05])),
        (&[0.9, 1.1, 1.3], unit([0.85, -0.05, 0.5, 0.1])),
    ];
    // custom R_g = I for both parts: the goals on the demonstration's ray and axis
    let ray = PointGoals::on_demo_ray(3);
    let on_ray: [(&[f64], [f64; 4]); 2] = [(&ray.alt[0], turn(0.8)), (&ray.alt[1], turn(0.5))];
    for f in FORMULATIONS {
        let mut dmp = CartesianDmp::new(config(f));
        dmp.fit(&times(), &curve(3), &quats(), None, None, None)
            .unwrap();
        for integrator in INTEGRATORS {
            let opts = closed_loop_opts(integrator);
            let label = format!("Cartesian {f:?} {integrator:?}");
            let start = |o: &_| dmp.start(&[0.0; 3], &[1.0; 3], q0, turn(0.6), o).unwrap();
            cartesian_cases(&mut cases, &label, start, &opts, goals, Some(&obstacles));
            if f == Formulation::Global {
                let opts = ExecOptions {
                    rotation: RotationSpec::Custom(DMatrix::identity(3, 3)),
                    orientation_rotation: RotationSpec::Custom(DMatrix::identity(3, 3)),
                    ..opts
                };
                let label = format!("{label} rotation custom");
                let start = |o: &_| dmp.start(&[0.0; 3], &ray.goal, q0, turn(0.6), o).unwrap();
                cartesian_cases(&mut cases, &label, start, &opts, on_ray, None);
            }
        }
    }
    cases.check("Cartesian runner");
}

/// math.md §11: under `global` a filtered goal passing through the start has no law, and the
/// last one stays in use. The commanded goal is placed so that the first filtered step lands
/// on the start (to round-off): that one step is counted.
#[test]
fn stepping_a_filtered_goal_through_the_start() {
    let mut cases = Cases::default();
    let opts = ExecOptions {
        goal_filter: Some(GOAL_FILTER),
        ..ExecOptions::default()
    };
    let goal = [1.0, 1.0, 1.0];
    // g₁ = g_c + (g₀ − g_c)e^{−α_g dt/τ} = 0 for g_c = −c g₀, c = e/(1 − e)
    let through = |tau: f64| {
        let e = (-GOAL_FILTER * DT / tau).exp();
        goal.map(|g| -g * e / (1.0 - e))
    };
    for integrator in INTEGRATORS {
        let opts = ExecOptions {
            integrator,
            ..opts.clone()
        };
        let mut dmp = PositionDmp::new(config(Formulation::Global));
        dmp.fit(&times(), &curve(3), None, None, None).unwrap();
        let mut run = dmp.start(&[0.0; 3], &goal, &opts).unwrap();
        run.step(DT).unwrap(); // the step size checked
        run.set_goal(&through(run.tau())).unwrap();
        let name = format!("3-D Global {integrator:?}: goal filter step through the start");
        cases.count_calls(name, None, 1, || run.step(DT).unwrap());
        assert_eq!(run.current_goal().as_slice(), goal, "the last law stays");

        let mut dmp = DynDmp::new(config(Formulation::Global));
        dmp.fit(&times(), &curve(3), None, None, None).unwrap();
        let mut run = dmp.start(&[0.0; 3], &goal, &opts).unwrap();
        run.step(DT).unwrap();
        run.set_goal(&through(run.tau())).unwrap();
        let name = format!("Dyn 3-D Global {integrator:?}: goal filter step through the start");
        cases.count_calls(name, None, 1, || run.step(DT).unwrap());
        assert_eq!(run.current_goal().as_slice(), goal, "the last law stays");

        // orientation: from turn(a) toward turn(−b), the first step landing on the identity
        let mut dmp = OrientationDmp::new(config(Formulation::Global));
        dmp.fit(&times(), &quats(), None).unwrap();
        let opts100 = ExecOptions {
            goal_filter: Some(100.0),
            ..opts.clone()
        };
        let a = 0.6;
        let mut run = dmp.start([1.0, 0.0, 0.0, 0.0], turn(a), &opts100).unwrap();
        run.step(DT).unwrap();
        let e = (-100.0 * DT / run.tau()).exp();
        run.set_goal(turn(-a * e / (1.0 - e))).unwrap();
        let name = format!("orientation Global {integrator:?}: goal filter step through the start");
        cases.count_calls(name, None, 1, || run.step(DT).unwrap());
        let kept = run.current_goal().to_array();
        let miss = kept
            .iter()
            .zip(turn(a))
            .map(|(k, g)| (k - g).abs())
            .fold(0.0, f64::max);
        assert!(miss < 1e-15, "the last law stays: {kept:?}");

        let mut dmp = CartesianDmp::new(config(Formulation::Global));
        dmp.fit(&times(), &curve(3), &quats(), None, None, None)
            .unwrap();
        let q0 = [1.0, 0.0, 0.0, 0.0];
        let mut run = dmp.start(&[0.0; 3], &goal, q0, turn(a), &opts).unwrap();
        run.step(DT).unwrap();
        run.set_goal(&through(run.position.tau()), turn(a)).unwrap();
        let name = format!("Cartesian Global {integrator:?}: goal filter step through the start");
        cases.count_calls(name, None, 1, || run.step(DT).unwrap());
        assert_eq!(run.position.current_goal().as_slice(), goal);
    }
    cases.check("goal filter through the start");
}
