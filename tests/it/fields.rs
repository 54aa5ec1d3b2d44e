//! Fields over several axes and projections between them (issue 26): the
//! compiled colour × space architecture against an independent NumPy
//! implementation, and the behaviour of ridges, readouts along an axis and
//! projections on small plans.

use std::process::Command;

use dfc::runtime::Simulation;

use crate::common;

fn index(names: impl Iterator<Item = String>, name: &str) -> usize {
    names
        .enumerate()
        .find_map(|(i, n)| (n == name).then_some(i))
        .unwrap_or_else(|| panic!("no {name}"))
}

#[derive(serde::Deserialize)]
struct Reference {
    step: u64,
    scene: Vec<f64>,
    space: Vec<f64>,
    colour: Vec<f64>,
    seen: f64,
    readouts: Vec<f64>,
}

fn close(what: &str, got: &[f64], want: &[f64], tol: f64) {
    assert_eq!(got.len(), want.len(), "{what}: lengths");
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert!(
            (g - w).abs() <= tol,
            "{what}[{i}]: dfc {g} vs NumPy {w} (|Δ| = {:e})",
            (g - w).abs()
        );
    }
}

/// tests/field2d_reference.py computes the same architecture with the 2-D
/// kernel built whole and convolved by shifts, the projections with NumPy's
/// sum, max, interp and broadcasting; dfc's state agrees to 1e-9 after 1, 100
/// and 500 steps.
#[test]
fn field2d_with_projections_matches_numpy_over_500_steps() {
    let plan = common::compile("tests/arch/field2d_projection.toml");
    let fields = || plan.fields.iter().map(|f| f.name.clone());
    let (scene, space, colour) = (
        index(fields(), "scene"),
        index(fields(), "space"),
        index(fields(), "colour"),
    );
    assert_eq!(plan.fields[scene].shape(), vec![41, 30]);
    assert_eq!(plan.couplings.projections.len(), 3);
    let readouts = || plan.readouts.iter().map(|r| r.name.clone());
    let (r_where, r_which) = (index(readouts(), "where"), index(readouts(), "which"));

    let out = Command::new(common::python::python())
        .arg(common::repo("tests/field2d_reference.py"))
        .args(["1", "100", "500"])
        .output()
        .expect("python runs");
    assert!(
        out.status.success(),
        "reference failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let refs: Vec<Reference> = String::from_utf8(out.stdout)
        .expect("utf-8")
        .lines()
        .map(|l| serde_json::from_str(l).expect("json"))
        .collect();
    assert_eq!(refs.len(), 3);

    let mut sim = Simulation::new(&plan, 1).expect("plan");
    let mut moved = 0.0f64;
    for r in &refs {
        while sim.steps() < r.step {
            sim.step().expect("step");
        }
        let what = |s: &str| format!("{s} after {} steps", r.step);
        close(&what("scene"), sim.field(scene), &r.scene, 1e-9);
        close(&what("space"), sim.field(space), &r.space, 1e-9);
        close(&what("colour"), sim.field(colour), &r.colour, 1e-9);
        close(&what("seen"), &sim.node_activations()[..1], &[r.seen], 1e-9);
        let ro = sim.readouts();
        close(
            &what("readouts"),
            &[ro[r_where], ro[r_which]],
            &r.readouts,
            1e-9,
        );
        moved = moved.max((ro[r_where] - 0.5).abs());
    }
    // Not a comparison of two resting fields: a peak formed and was read out.
    let u = sim.field(scene);
    let max = u.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    assert!(max > 0.5, "the scene field formed a peak (max u = {max})");
    assert!(moved > 0.1, "the readout along x moved towards the peak");
}
