//! `Simulation::step` does not allocate (a counting global allocator; the counter is
//! per thread so other tests cannot disturb it).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use dfc::Plan;
use dfc::plan::{
    ArrayId, ArraySensorPlan, AxisKernel, Boundary, Contract, ConvMethod, DimPlan, Dynamics,
    FieldId, GaussAxis, InputPlan, KernelPlan, MAX_AXES, NodeId, PatternInput, ProjectedAxis,
    Signal,
};
use dfc::runtime::Simulation;

struct Counting;

thread_local! {
    static ALLOCS: Cell<u64> = const { Cell::new(0) };
    static LARGEST: Cell<usize> = const { Cell::new(0) };
}

fn note(size: usize) {
    let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
    let _ = LARGEST.try_with(|c| c.set(c.get().max(size)));
}

/// The largest single allocation this thread made since the last call, bytes
/// (the trace fuzzer's bound on what a damaged file can make the reader take).
pub fn largest_allocation_since_last() -> usize {
    LARGEST.with(|c| c.replace(0))
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        note(l.size());
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        note(n);
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static A: Counting = Counting;

fn allocs() -> u64 {
    ALLOCS.with(Cell::get)
}

fn plan() -> Plan {
    let mut p = Plan::builder("alloc", 0.01);
    let taps = || -> Vec<f64> {
        (0..21)
            .map(|k| (-(f64::from(k) - 10.0).powi(2) / 8.0).exp())
            .collect()
    };
    let kernel = |method, boundary| KernelPlan::one(taps(), 0.1, boundary, Some(method));
    let nodes: Vec<NodeId> = (0..10)
        .map(|i| p.node(&format!("n{i}"), Dynamics::new(0.1, -2.0, 4.0, 0.05)))
        .collect();
    let dim = || DimPlan::new("x", 0.0, 1.0, 64, "m");
    let dyn_ = Dynamics::new(0.1, -2.0, 4.0, 0.1);
    let a = p.field(
        "a",
        dim(),
        dyn_,
        Some(kernel(ConvMethod::Direct, Boundary::Zero)),
    );
    let b = p.field(
        "b",
        dim(),
        dyn_,
        Some(kernel(ConvMethod::Fft, Boundary::Circular)),
    );
    p.field_input(
        a,
        InputPlan::Gauss {
            // A moving centre: the cached profile is recomputed every step.
            center: Signal::NodeActivation(nodes[0]),
            amplitude: 3.0,
            sigma: 2.0,
            circular: false,
            gain: Some(Signal::NodeOutput(nodes[1])),
        },
    );
    for &i in &nodes {
        for &j in &nodes {
            p.node_node(j, i, 0.1);
        }
    }
    p.node_field(nodes[2], b, 1.0);
    p.field_node(a, nodes[3], 0.5);
    let resample = (0..64)
        .map(|i| Some((i / 2, 0.5 * f64::from((i % 2) as u8))))
        .collect();
    p.field_field(a, b, 1.0, Some(resample));
    p.readout("r", a, 0.1, 0.0);
    // A 2-D field (separable kernel, slabs and FFT lines), its Gaussian ridge
    // following a node, projections to and from the 1-D fields, and a readout
    // along its second axis.
    let hue = DimPlan::new("hue", 0.0, 1.0, 24, "1");
    let axes = |method| {
        vec![
            AxisKernel {
                taps: taps(),
                boundary: Boundary::Zero,
            },
            AxisKernel {
                taps: taps(),
                boundary: Boundary::Circular,
            },
        ]
        .into_iter()
        .map(|a| (a, method))
        .collect::<Vec<_>>()
    };
    for (name, method) in [("s", ConvMethod::Direct), ("t", ConvMethod::Fft)] {
        let k = KernelPlan {
            axes: axes(method).into_iter().map(|(a, _)| a).collect(),
            global: 0.05,
            method: Some(method),
        };
        let s = p.field_over(name, vec![dim(), hue.clone()], dyn_, Some(k));
        let mut g = [None; MAX_AXES];
        g[0] = Some(GaussAxis {
            center: Signal::NodeActivation(nodes[4]),
            sigma: 2.0,
            circular: false,
        });
        p.field_input(
            s,
            InputPlan::GaussAxes {
                axes: g,
                amplitude: 2.0,
                gain: None,
            },
        );
        p.projection(
            a,
            s,
            0.5,
            vec![
                Some(ProjectedAxis {
                    source: 0,
                    resample: None,
                }),
                None,
            ],
            Contract::Sum,
        );
        p.projection(
            s,
            b,
            0.2,
            vec![Some(ProjectedAxis {
                source: 0,
                resample: Some((0..64).map(|i| Some((i / 2, 0.5))).collect()),
            })],
            Contract::Max,
        );
        p.field_node(s, nodes[5], 0.1);
        p.readout_along(&format!("{name}.hue"), s, 1, 0.1, 0.5);
    }
    let mut plan = p.finish();
    // An array sensor over (x at 32 samples, hue): its pattern enters `s`
    // (x resampled onto 64 samples) and `a` (hue contracted by max), with a
    // gain from a node.
    let sensor_x = DimPlan::new("x", 0.0, 1.0, 32, "m");
    plan.arrays.push(ArraySensorPlan {
        name: "cam".into(),
        unit: "1".into(),
        axes: vec![sensor_x, hue],
    });
    let onto_64: Vec<Option<(usize, f64)>> = (0..64)
        .map(|i| {
            let s = f64::from(i as u8) * 31.0 / 63.0;
            let i0 = (s.floor() as usize).min(30);
            Some((i0, s - i0 as f64))
        })
        .collect();
    let x = || ProjectedAxis {
        source: 0,
        resample: Some(onto_64.clone()),
    };
    let same_hue = ProjectedAxis {
        source: 1,
        resample: None,
    };
    plan.pattern_inputs.push(PatternInput {
        sensor: ArrayId::new(0),
        to: FieldId::new(2),
        weight: 2.0,
        gain: Some(Signal::NodeOutput(NodeId::new(6))),
        axes: vec![Some(x()), Some(same_hue)],
        contract: Contract::Sum,
    });
    plan.pattern_inputs.push(PatternInput {
        sensor: ArrayId::new(0),
        to: FieldId::new(0),
        weight: 1.0,
        gain: None,
        axes: vec![Some(x())],
        contract: Contract::Max,
    });
    plan
}

#[test]
fn a_step_allocates_nothing() {
    let mut sim = Simulation::new(&plan(), 1).expect("plan");
    // A moving blob on the array sensor, computed before counting.
    let frames: Vec<Vec<f64>> = (0..8)
        .map(|k| {
            (0..32 * 24)
                .map(|s| {
                    let d = (s / 24) as f64 - 4.0 * f64::from(k as u8);
                    (-d * d / 8.0).exp()
                })
                .collect()
        })
        .collect();
    sim.set_array(0, &frames[0]).expect("pattern");
    sim.step().expect("warm-up");
    let before = allocs();
    for k in 0..500 {
        sim.set_array(0, &frames[k % 8]).expect("pattern");
        sim.step().expect("step");
    }
    assert_eq!(allocs() - before, 0, "allocations during 500 steps");
    // The counter works: cloning a simulation allocates.
    let c = sim.clone();
    assert!(allocs() > before);
    drop(c);
}

/// Recording a step allocates nothing on the run's thread once every batch of
/// the recorder has been filled once (the writer thread's allocations are its
/// own; the counter is per thread).
#[test]
fn recording_a_step_allocates_nothing() {
    use dfc::trace::{ChannelSpec, Encoding, Group, Metadata, Options, Recorder};
    let mut specs: Vec<ChannelSpec> = (0..16)
        .map(|i| ChannelSpec::scalar(format!("n.node{i}"), "1", Group::NODE))
        .collect();
    specs.extend((0..8).map(|i| ChannelSpec::vector(format!("field{i}"), 80, 0.0, 1.0)));
    let field = [0.25; 80];
    for encoding in [Encoding::Binary, Encoding::Json] {
        let path = crate::common::scratch_path("alloc", &format!("{encoding:?}.mcap"));
        let options = Options {
            encoding,
            ..Options::default()
        };
        let mut rec = Recorder::create(&path, &Metadata::default(), specs.clone(), options)
            .expect("recorder");
        let step = |rec: &mut Recorder, k: usize| {
            rec.record(k as f64 * 0.02, |i| {
                if i < 16 { &field[..1] } else { &field[..] }
            })
            .expect("record");
        };
        // Enough steps for every batch to go round at least once (JSON: ~4 kB a
        // step, compact: ~1.4 kB; eight batches of 64 KiB).
        for k in 0..2000 {
            step(&mut rec, k);
        }
        let before = allocs();
        for k in 2000..6000 {
            step(&mut rec, k);
        }
        assert_eq!(
            allocs() - before,
            0,
            "{encoding:?}: allocations in 4000 recorded steps"
        );
        rec.finish().expect("finish");
    }
}
