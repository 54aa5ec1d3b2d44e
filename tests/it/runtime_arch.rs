//! The runtime on the compiled architectures of the repository.

use dfc::cli::run::{RunArgs, run};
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

#[test]
fn dfc_run_exit_codes() {
    let args = |file: &str, world: &str| RunArgs {
        file: file.into(),
        world: world.into(),
        scenario: None,
        world_file: None,
        duration: Some(1.0),
        seed: None,
        out: None,
        record: Vec::new(),
        encoding: dfc::cli::run::EncodingArg::Json,
        compression: None,
        every: 1,
        plot: None,
        realtime: false,
        live: None,
        live_rate: None,
        live_origin: Vec::new(),
        live_read_only: false,
        watch: false,
        robot: Default::default(),
    };
    assert_eq!(
        run(&args("architectures/catching.toml", "catching")),
        std::process::ExitCode::SUCCESS
    );
    assert_eq!(
        run(&args("architectures/none.toml", "null")),
        std::process::ExitCode::from(2)
    );
    assert_eq!(
        run(&args("architectures/catching.toml", "mars")),
        std::process::ExitCode::from(2)
    );
}
