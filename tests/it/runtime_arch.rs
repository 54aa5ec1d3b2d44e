//! The runtime on the compiled architectures of the repository.

use dfc::runtime::Simulation;
use dfc::runtime::bind::bind;
use dfc::runtime::driver::{NoObserver, run_lockstep};
use dfc::world::registry;

#[test]
fn catching_architecture_runs_against_null_and_catching_worlds() {
    let plan = dfc::compile("architectures/catching.toml").expect("compiles");
    for world in ["null", "catching"] {
        let mut w = registry::open(
            world,
            &registry::WorldArgs {
                seed: 1,
                ..Default::default()
            },
            &plan,
        )
        .expect("world");
        let b = bind(&plan, w.as_ref()).unwrap_or_else(|e| panic!("{world}: {e}"));
        let mut sim = Simulation::new(&plan, 1).expect("plan");
        let steps = (5.0 / plan.dt) as u64;
        let s = run_lockstep(&mut sim, w.as_mut(), &b, steps, &mut NoObserver)
            .unwrap_or_else(|e| panic!("{world}: {e}"));
        assert_eq!(s.steps, steps);
        assert!(
            sim.motors().iter().all(|m| m.is_finite()),
            "{world}: {:?}",
            sim.motors()
        );
    }
}

/// `dfc run`'s exit codes: 0 for a run, 2 for a file that is not there and for a
/// world that does not exist.
#[test]
fn dfc_run_exit_codes() {
    let run = |file: &str, world: &str| {
        let (code, _, err) = crate::common::dfc(&[
            "run",
            file,
            "--world",
            world,
            "--duration",
            "1",
            "--encoding",
            "json",
        ]);
        (code, err)
    };
    let (code, err) = run("architectures/catching.toml", "catching");
    assert_eq!(code, 0, "{err}");
    let (code, err) = run("architectures/none.toml", "null");
    assert_eq!(code, 2, "{err}");
    let (code, err) = run("architectures/catching.toml", "mars");
    assert_eq!(code, 2, "{err}");
}
