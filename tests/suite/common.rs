//! What the tests share: a run that checks the solver's invariants after every iteration, and
//! a scratch folder that is removed when the test ends, pass or fail.

use glam::DVec3;
use grouprad::solver::{Solver, StopReason};

/// Runs `solver` to its stop, checking the invariants after every iteration (the vertex
/// values, which cost a pass over the mesh, every 64th and at the end).
pub fn run_checked(solver: &mut Solver) -> StopReason {
    let scene = solver.scene().clone();
    let max_rho = scene.patches.iter().map(|p| p.reflectance.max_element() as f64).fold(0.0, f64::max);
    let bound = solver.power().emitted / (1.0 - max_rho);
    // An overshot patch owes power: its unshot radiosity is negative until the light it was
    // promised arrives. Radiosities never are.
    let overshooting = solver.overshooting();
    let check = |what: &str, values: &[DVec3], iteration: u32, signed: bool| {
        for (i, b) in values.iter().enumerate() {
            assert!(b.is_finite() && (signed || b.min_element() >= 0.0), "iteration {iteration}: {what} {i} is {b}");
        }
    };
    let finite = |what: &str, values: &[DVec3], iteration: u32| check(what, values, iteration, false);
    let stopped = solver.run(|solver, report| {
        let i = report.iteration;
        finite("patch radiosity", solver.patch_radiosity(), i);
        check("unshot radiosity", solver.patch_unshot(), i, overshooting);
        if i % 64 == 0 {
            finite("vertex radiosity", &solver.vertex_radiosity(), i);
        }
        let power = solver.power();
        assert!(
            power.imbalance().abs() < 1e-9,
            "{:?} iteration {i} ({}): ledger off by {:e}",
            solver.settings().mode,
            report.shooter,
            power.imbalance()
        );
        assert!(
            power.unshot.cmple(bound * (1.0 + 1e-9)).all(),
            "iteration {i}: unshot {} above emitted / (1 - max rho) = {bound}",
            power.unshot
        );
        std::ops::ControlFlow::Continue(())
    });
    finite("vertex radiosity", &solver.vertex_radiosity(), solver.iteration());
    assert!(solver.ambient().is_finite());
    stopped
}

/// Sum of B A (first channel), and the same with the ambient term: the final total it implies.
pub fn kept(solver: &Solver) -> (f64, f64) {
    let scene = solver.scene();
    let ambient = solver.ambient().x;
    scene.patches.iter().zip(solver.patch_radiosity()).fold((0.0, 0.0), |(plain, with), (p, b)| {
        let a = p.area as f64;
        (plain + b.x * a, with + (b.x + p.reflectance.x as f64 * ambient) * a)
    })
}

/// A fresh folder for one test's files, removed when it is dropped (also when the test
/// panics); it reads as the folder's path.
pub struct Scratch(tempfile::TempDir);

impl std::ops::Deref for Scratch {
    type Target = std::path::Path;
    fn deref(&self) -> &std::path::Path {
        self.0.path()
    }
}

impl AsRef<std::path::Path> for Scratch {
    fn as_ref(&self) -> &std::path::Path {
        self.0.path()
    }
}

/// A scratch folder named after `test`, to tell its files apart when one is kept to look at.
pub fn scratch(test: &str) -> Scratch {
    Scratch(tempfile::Builder::new().prefix(&format!("grouprad-{test}-")).tempdir().expect("a temporary folder"))
}
