//! The select-the-red-object example (issue 26 item 6,
//! `architectures/examples/select_red.toml` in the null world's
//! `worlds/null/select_red.toml`): the sequence of its events.

use dfc::Plan;
use dfc::runtime::Simulation;
use dfc::runtime::bind::bind;
use dfc::runtime::driver::{LockStep, NoObserver};
use dfc::world::null::NullWorld;

use crate::common::repo;

fn example() -> (Plan, NullWorld) {
    let plan = dfc::compile::compile(repo("architectures/examples/select_red.toml"))
        .unwrap_or_else(|d| panic!("{}", d.render()));
    let text = std::fs::read_to_string(repo("worlds/null/select_red.toml")).unwrap();
    let world = NullWorld::with_scenario(&plan, &text, "select_red.toml").expect("scenario");
    (plan, world)
}

/// One sample of the example's run.
struct Sample {
    t: f64,
    int: f64,
    cos: f64,
    /// Position (x, hue) of the scene field's largest activation, and that activation.
    scene_peak: (f64, f64, f64),
    gaze: f64,
}

fn run_example() -> Vec<Sample> {
    let (plan, mut world) = example();
    let node = |n: &str| plan.nodes.iter().position(|p| p.name == n).unwrap();
    let (int, cos) = (node("look.int"), node("look.cos"));
    let scene = plan.fields.iter().position(|f| f.name == "scene").unwrap();
    let gaze = plan.readouts.iter().position(|r| r.name == "gaze").unwrap();
    let axes = plan.fields[scene].axes.clone();
    let mut sim = Simulation::new(&plan, 0).expect("plan");
    let b = bind(&plan, &world).expect("binding");
    let mut io = LockStep::new(&sim, &world);
    let mut out = Vec::new();
    for _ in 0..1000 {
        io.step(&mut sim, &mut world, &b, &mut NoObserver)
            .expect("step");
        let u = sim.field(dfc::plan::FieldId::new(scene));
        let (k, &m) = u
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .unwrap();
        let n_hue = axes[1].samples;
        out.push(Sample {
            t: sim.time(),
            int: sim.node_outputs()[int],
            cos: sim.node_outputs()[cos],
            scene_peak: (axes[0].position(k / n_hue), axes[1].position(k % n_hue), m),
            gaze: sim.readouts()[gaze],
        });
    }
    out
}

/// The example's story (worlds/null/select_red.toml: the red object appears at
/// 0.2 s at x = 0.3 m, moves to 0.7 m between 2.0 and 2.5 s, disappears at 4.0 s;
/// green, blue and yellow objects stay): the scene field peaks at the red one
/// only; the 'look' intention comes on, the gaze reaches the object and the CoS
/// comes on and ends the intention; after the move the peak and the gaze follow;
/// after the disappearance the behaviour ends and stays off.
#[test]
fn select_red_looks_at_the_red_object_follows_it_and_ends_when_it_is_gone() {
    let run = run_example();
    let first = |from: f64, p: &dyn Fn(&Sample) -> bool| {
        run.iter().find(|s| s.t >= from && p(s)).map(|s| s.t)
    };
    let int_on = first(0.0, &|s| s.int > 0.5).expect("the intention comes on");
    assert!((0.2..1.0).contains(&int_on), "intention on at {int_on} s");
    let cos_on = first(int_on, &|s| s.cos > 0.5).expect("the CoS comes on");
    assert!(cos_on < 1.5, "CoS on at {cos_on} s");
    let at_cos = run.iter().find(|s| s.t >= cos_on).unwrap();
    assert!(
        (at_cos.gaze - 0.3).abs() < 0.01,
        "gaze {} m when the CoS came on",
        at_cos.gaze
    );
    let int_off = first(cos_on, &|s| s.int < 0.5).expect("the CoS ends the intention");
    assert!(int_off < 2.0, "intention off at {int_off} s");
    // Before the move: the peak is at the red object, not at another colour.
    for s in run.iter().filter(|s| (0.6..2.0).contains(&s.t)) {
        let (x, hue, u) = s.scene_peak;
        assert!(u > 0.0, "a peak at {} s", s.t);
        assert!(
            (x - 0.3).abs() <= 0.02 && hue.abs() <= 0.04,
            "peak at ({x}, {hue}) at {} s",
            s.t
        );
    }
    // After the move: the peak follows within one sample spacing (0.02 m) and
    // the look is made again at the new place.
    for s in run.iter().filter(|s| (2.8..4.0).contains(&s.t)) {
        let (x, hue, u) = s.scene_peak;
        assert!(
            u > 0.0 && (x - 0.7).abs() <= 0.02 && hue.abs() <= 0.04,
            "peak at ({x}, {hue}) at {} s",
            s.t
        );
    }
    let cos_again = first(2.5, &|s| s.cos > 0.5).expect("the CoS after the move");
    let s = run.iter().find(|s| s.t >= cos_again).unwrap();
    assert!(
        cos_again < 4.0 && (s.gaze - 0.7).abs() < 0.01,
        "gaze {} m at {cos_again} s",
        s.gaze
    );
    // After the disappearance: no peak, and the behaviour is over for good.
    for s in run.iter().filter(|s| s.t >= 4.5) {
        assert!(s.scene_peak.2 < 0.0, "no peak at {} s", s.t);
        assert!(
            s.int < 0.1 && s.cos < 0.1,
            "behaviour off at {} s: int {}, cos {}",
            s.t,
            s.int,
            s.cos
        );
    }
}

/// `dfc events` on a trace of the example gives the colour × space field's
/// peak with a position on both axes (issue 26 item 5): at the red object
/// (x = 0.3 m, hue 0), then at 0.7 m after the move.
#[test]
fn events_give_the_scene_peak_on_every_axis() {
    let trace = crate::common::scratch_path("select_red", "run.mcap");
    let trace = trace.to_str().unwrap();
    let (code, _, err) = crate::common::dfc(&[
        "run",
        repo("architectures/examples/select_red.toml")
            .to_str()
            .unwrap(),
        "--world",
        "null",
        "--scenario",
        repo("worlds/null/select_red.toml").to_str().unwrap(),
        "--out",
        trace,
    ]);
    assert_eq!(code, 0, "{err}");
    let (code, out, err) = crate::common::dfc(&["events", trace]);
    assert_eq!(code, 0, "{err}");
    let scene: Vec<&str> = out.lines().filter(|l| l.contains("  scene  ")).collect();
    assert!(
        scene[0].ends_with("scene  peak (x = 0.300 m, hue = 0.000)"),
        "{scene:?}"
    );
    // Moves are reported in steps of 5 % of each axis's range (0.05 m along x).
    let moves: Vec<f64> = scene
        .iter()
        .filter(|l| l.contains("peak-moved") && l.ends_with("hue = 0.000)"))
        .map(|l| {
            let x = l.split("(x = ").nth(1).unwrap();
            x.split(' ').next().unwrap().parse().unwrap()
        })
        .collect();
    assert!(moves.len() >= 6, "{scene:?}");
    assert!(moves.windows(2).all(|w| w[1] > w[0]), "{moves:?}");
    assert!((moves.last().unwrap() - 0.7).abs() < 0.05, "{moves:?}");
    assert!(scene.last().unwrap().contains("peak-lost"), "{scene:?}");
}
