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
        close(
            &what("scene"),
            sim.field(dfc::plan::FieldId::new(scene)),
            &r.scene,
            1e-9,
        );
        close(
            &what("space"),
            sim.field(dfc::plan::FieldId::new(space)),
            &r.space,
            1e-9,
        );
        close(
            &what("colour"),
            sim.field(dfc::plan::FieldId::new(colour)),
            &r.colour,
            1e-9,
        );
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
    let u = sim.field(dfc::plan::FieldId::new(scene));
    let max = u.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    assert!(max > 0.5, "the scene field formed a peak (max u = {max})");
    assert!(moved > 0.1, "the readout along x moved towards the peak");
}

/// A noisy field over three axes with a separable kernel (slabs and lines,
/// circular along one axis), a Gaussian input and a projection to a 2-D field:
/// every instruction set computes the same bits, and a second run with the
/// same seed repeats them.
#[test]
fn multi_axis_fields_are_bit_identical_across_instruction_sets() {
    use dfc::runtime::Isa;
    let path = common::scratch_file(
        "fields-isa",
        "f3.toml",
        r#"
[architecture]
name = "f3"
dt = 0.01

[dimension.x]
range = [0.0, 1.0]
samples = 12

[dimension.y]
range = [0.0, 1.0]
samples = 9

[dimension.hue]
range = [0.0, 1.0]
samples = 7

[field.f]
over = ["x", "y", "hue"]
tau = 0.05
h = -2.0
noise = 0.3
kernel = { c_exc = 3.0, c_inh = 0.01, sigma = { x = 1.5, y = 1.0, hue = 1.0 } }
boundary = { hue = "circular" }
inputs = [{ gauss = { x = 0.4, hue = 0.6 }, amplitude = 4.0, sigma = 1.5 }]

[field.g]
over = ["y", "x"]
tau = 0.05
h = -2.0
noise = 0.1

[[couple]]
from = "f"
to = "g"
weight = 0.5
"#,
    );
    let plan = common::compile(&path);
    let run = |isa, seed| {
        let mut sim = Simulation::new(&plan, seed).expect("plan");
        sim.set_isa(isa);
        for _ in 0..200 {
            sim.step().expect("step");
        }
        (sim.isa(), sim.state_bits())
    };
    let (_, base) = run(Isa::Baseline, 3);
    for isa in [Isa::Avx2, Isa::Avx512] {
        let (used, bits) = run(isa, 3);
        assert_eq!(bits, base, "{used:?} differs from the baseline");
    }
    assert_eq!(run(Isa::detect(), 3).1, base, "same seed, same bits");
    assert_ne!(run(Isa::detect(), 4).1, base, "the seed matters");
}

/// A Gaussian with a centre on one axis only is a ridge: constant along the
/// other axis, bit for bit; a readout along each axis settles at the peak's
/// position on that axis.
#[test]
fn a_gaussian_without_a_centre_on_an_axis_is_a_ridge_and_readouts_follow_each_axis() {
    let path = common::scratch_file(
        "fields-ridge",
        "ridge.toml",
        r#"
[architecture]
name = "ridge"
dt = 0.01

[dimension.x]
range = [0.0, 2.0]
samples = 21
unit = "m"

[dimension.hue]
range = [0.0, 1.0]
samples = 11

[field.ridge]
over = ["x", "hue"]
tau = 0.05
h = -3.0
inputs = [{ gauss = { hue = 0.3 }, amplitude = 5.0, sigma = 1.0 }]

[field.peak]
over = ["x", "hue"]
tau = 0.05
h = -3.0
kernel = { c_exc = 2.0, c_inh = 0.01, sigma = 1.5 }
inputs = [{ gauss = { x = 1.5, hue = 0.7 }, amplitude = 6.0, width = { x = 0.15, hue = 0.1 } }]

[readout.px]
field = "peak"
axis = "x"
tau = 0.1

[readout.ph]
field = "peak"
axis = "hue"
tau = 0.1
"#,
    );
    let plan = common::compile(&path);
    let i = index(plan.fields.iter().map(|f| f.name.clone()), "ridge");
    let mut sim = Simulation::new(&plan, 1).expect("plan");
    for _ in 0..300 {
        sim.step().expect("step");
    }
    let u = sim.field(dfc::plan::FieldId::new(i));
    let row = &u[..11];
    for x in 1..21 {
        assert_eq!(&u[x * 11..(x + 1) * 11], row, "row {x} differs from row 0");
    }
    // Along hue: highest at 0.3 (sample 3), above threshold there only.
    let best = (0..11).max_by(|&a, &b| row[a].total_cmp(&row[b])).unwrap();
    assert_eq!(best, 3, "{row:?}");
    assert!(row[3] > 0.0 && row[8] < -2.5, "{row:?}");
    let r = |name: &str| sim.readouts()[index(plan.readouts.iter().map(|r| r.name.clone()), name)];
    assert!((r("px") - 1.5).abs() < 0.02, "px = {}", r("px"));
    assert!((r("ph") - 0.7).abs() < 0.02, "ph = {}", r("ph"));
}

/// The NumPy FFT implementation of workload F2 that the benchmark compares
/// with (benches/f2_numpy.py) computes dfc's state to 1e-9 with noise off.
#[test]
fn the_numpy_f2_peer_computes_dfcs_state() {
    let mut plan = common::compile("benches/workloads/f2_100x100.toml");
    plan.fields[0].dyn_.noise = 0.0;
    let out = Command::new(common::python::python())
        .arg(common::repo("benches/f2_numpy.py"))
        .args(["state", "60"])
        .output()
        .expect("python runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let want: Vec<f64> = serde_json::from_slice(&out.stdout).expect("json");
    let mut sim = Simulation::new(&plan, 1).expect("plan");
    for _ in 0..60 {
        sim.step().expect("step");
    }
    close(
        "F2 after 60 steps",
        sim.field(dfc::plan::FieldId::new(0)),
        &want,
        1e-9,
    );
    let max = sim
        .field(dfc::plan::FieldId::new(0))
        .iter()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(max > 0.0, "a peak formed (max u = {max})");
}
