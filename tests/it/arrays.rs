//! Array sensors (issue 26 item 3): a pattern enters a field resampled onto
//! its axes; errors in a delivered pattern stop the run naming the port and
//! the step; a world without the port, or with another grid, is refused before
//! the run. The example that needs them is tested in `select_red.rs`.

use dfc::Plan;
use dfc::plan::{ArrayPortDecl, DimPlan, PortDecl};
use dfc::runtime::Simulation;
use dfc::runtime::StepError;
use dfc::runtime::bind::{BindIssue, PortKind, bind, bind_ports};
use dfc::runtime::driver::{NoObserver, RunError, run_lockstep};
use dfc::world::{World, WorldError};

/// A world with one array port over x (11 samples) that delivers what it is told.
struct Camera {
    arrays: Vec<ArrayPortDecl>,
    frame: Vec<f64>,
    t: f64,
}

impl World for Camera {
    fn name(&self) -> &str {
        "camera"
    }
    fn sensors(&self) -> &[PortDecl] {
        &[]
    }
    fn motors(&self) -> &[PortDecl] {
        &[]
    }
    fn arrays(&self) -> &[ArrayPortDecl] {
        &self.arrays
    }
    fn sense(&mut self, _: &mut [f64]) {}
    fn sense_array(&mut self, _: usize) -> &[f64] {
        &self.frame
    }
    fn act(&mut self, _: &[f64]) {}
    fn advance(&mut self, dt: f64) -> Result<(), WorldError> {
        self.t += dt;
        Ok(())
    }
    fn time(&self) -> f64 {
        self.t
    }
}

const CAMERA_ARCH: &str = r#"
[architecture]
name = "camera"
dt = 0.01

[dimension.x]
range = [0.0, 1.0]
samples = 21
unit = "m"

[sensor."cam.row"]
over = "x"
samples = 11

[field.f]
over = "x"
inputs = [{ pattern = "cam.row", weight = 6.0 }]
"#;

fn camera_plan() -> Plan {
    let (c, d) = dfc::compile::check_source(
        std::path::Path::new("camera.toml"),
        CAMERA_ARCH.into(),
        None,
    );
    c.unwrap_or_else(|| panic!("{}", d.render())).plan
}

fn camera(frame: Vec<f64>) -> Camera {
    Camera {
        arrays: vec![ArrayPortDecl {
            name: "cam.row".into(),
            unit: "1".into(),
            axes: vec![DimPlan::new("x", 0.0, 1.0, 11, "m")],
            doc: String::new(),
        }],
        frame,
        t: 0.0,
    }
}

/// The pattern on the sensor's 11 samples is resampled onto the field's 21: a
/// spike at sensor sample 5 (x = 0.5) drives field samples 9..=11, the middle
/// one fully and its neighbours half (linear interpolation).
#[test]
fn a_pattern_is_resampled_onto_the_field() {
    let plan = camera_plan();
    let mut frame = vec![0.0; 11];
    frame[5] = 1.0;
    let mut w = camera(frame);
    let mut sim = Simulation::new(&plan, 0).unwrap();
    let b = bind(&plan, &w).expect("binding");
    run_lockstep(&mut sim, &mut w, &b, 300, &mut NoObserver).expect("run");
    let u = sim.field(dfc::plan::FieldId::new(0));
    // Relaxed to h + input: -5 + 6 at the centre, -5 + 3 beside it, -5 elsewhere.
    assert!((u[10] - 1.0).abs() < 1e-3, "{}", u[10]);
    assert!(
        (u[9] + 2.0).abs() < 1e-3 && (u[11] + 2.0).abs() < 1e-3,
        "{} {}",
        u[9],
        u[11]
    );
    assert!((u[0] + 5.0).abs() < 1e-3 && (u[20] + 5.0).abs() < 1e-3);
}

#[test]
fn a_pattern_of_the_wrong_length_or_with_nan_stops_the_run_naming_port_and_step() {
    let plan = camera_plan();
    let mut w = camera(vec![0.0; 7]);
    let mut sim = Simulation::new(&plan, 0).unwrap();
    let b = bind(&plan, &w).expect("binding");
    let e = run_lockstep(&mut sim, &mut w, &b, 10, &mut NoObserver).expect_err("wrong length");
    let RunError::Step(StepError::PatternLength {
        name,
        got,
        expected,
        step,
        ..
    }) = &e.error
    else {
        panic!("{e}");
    };
    assert_eq!(
        (name.as_str(), *got, *expected, *step),
        ("cam.row", 7, 11, 0)
    );
    assert!(
        e.to_string()
            .contains("`cam.row` delivered 7 values at step 0"),
        "{e}"
    );

    let mut frame = vec![0.0; 11];
    frame[3] = f64::NAN;
    let mut w = camera(vec![0.0; 11]);
    let mut sim = Simulation::new(&plan, 0).unwrap();
    run_lockstep(&mut sim, &mut w, &b, 4, &mut NoObserver).expect("good frames");
    w.frame = frame;
    let e = run_lockstep(&mut sim, &mut w, &b, 4, &mut NoObserver).expect_err("NaN");
    let RunError::Step(StepError::PatternNonFinite {
        name, sample, step, ..
    }) = &e.error
    else {
        panic!("{e}");
    };
    assert_eq!((name.as_str(), *sample, *step), ("cam.row", 3, 4));
    assert!(e.to_string().contains("at sample 3 at step 4"), "{e}");
}

#[test]
fn a_world_without_the_port_or_with_another_grid_is_refused_before_the_run() {
    let plan = camera_plan();
    let e = bind_ports(&plan, "catching", &[], &[], &[]).expect_err("no array ports");
    assert_eq!(
        e.issues,
        [BindIssue::Missing {
            kind: PortKind::Array,
            name: "cam.row".into(),
            unit: "1".into()
        }]
    );
    assert!(
        e.to_string()
            .contains("array sensor `cam.row` [1] is not provided"),
        "{e}"
    );
    let mut w = camera(vec![0.0; 11]);
    w.arrays[0].axes[0].samples = 12;
    let e = bind(&plan, &w).expect_err("another grid");
    assert!(
        matches!(&e.issues[..], [BindIssue::Grid { name, .. }] if name == "cam.row"),
        "{e}"
    );
    assert!(
        e.to_string()
            .contains("x[11 over 0..1] in the architecture but x[12 over 0..1]"),
        "{e}"
    );
    // The shipped worlds deliver no patterns: `dfc check --world catching` says so.
    let dfc::world::Ports {
        sensors: s,
        motors: m,
        arrays: a,
        ..
    } = dfc::world::ports_of("catching").expect("ports");
    let ports = dfc::compile::WorldPorts {
        name: "catching",
        sensors: &s,
        motors: &m,
        arrays: &a,
    };
    let (_, d) = dfc::compile::check_source(
        std::path::Path::new("camera.toml"),
        CAMERA_ARCH.into(),
        Some(ports),
    );
    assert!(
        d.render()
            .contains("world 'catching' has no array sensor 'cam.row'"),
        "{}",
        d.render()
    );
}
