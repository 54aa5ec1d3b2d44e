//! `Simulation::step` does not allocate (a counting global allocator; the counter is
//! per thread so other tests cannot disturb it).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use dfc::Plan;
use dfc::plan::{
    Boundary, ConvMethod, Coupling, Couplings, DimPlan, Dynamics, FieldPlan, InputPlan, KernelPlan,
    NodePlan, ReadoutPlan, Sigmoid, Signal, TargetedInput,
};
use dfc::runtime::Simulation;

struct Counting;

thread_local! {
    static ALLOCS: Cell<u64> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static A: Counting = Counting;

fn allocs() -> u64 {
    ALLOCS.with(Cell::get)
}

fn plan() -> Plan {
    let dyn_ = |noise| Dynamics {
        tau: 0.1,
        bias: -2.0,
        sigmoid: Sigmoid { beta: 4.0, x0: 0.0 },
        noise,
    };
    let field = |name: &str, offset, method, boundary| FieldPlan {
        name: name.into(),
        offset,
        dim: DimPlan {
            name: "x".into(),
            min: 0.0,
            max: 1.0,
            samples: 64,
            unit: "m".into(),
        },
        dyn_: dyn_(0.1),
        kernel: Some(KernelPlan {
            taps: (0..21)
                .map(|k| (-(f64::from(k) - 10.0).powi(2) / 8.0).exp())
                .collect(),
            global: 0.1,
            boundary,
            method,
        }),
        u0: -2.0,
    };
    Plan {
        name: "alloc".into(),
        dt: 0.01,
        nodes: (0..10)
            .map(|i| NodePlan {
                name: format!("n{i}"),
                dyn_: dyn_(0.05),
                u0: -2.0,
            })
            .collect(),
        fields: vec![
            field("a", 0, ConvMethod::Direct, Boundary::Zero),
            field("b", 64, ConvMethod::Fft, Boundary::Circular),
        ],
        field_len: 128,
        node_inputs: vec![],
        field_inputs: vec![TargetedInput {
            target: 0,
            input: InputPlan::Gauss {
                // A moving centre: the cached profile is recomputed every step.
                center: Signal::NodeActivation(0),
                amplitude: 3.0,
                sigma: 2.0,
                circular: false,
                gain: Some(Signal::NodeOutput(1)),
            },
        }],
        couplings: Couplings {
            node_node: (0..10)
                .flat_map(|i| {
                    (0..10).map(move |j| Coupling {
                        from: j,
                        to: i,
                        weight: 0.1,
                    })
                })
                .collect(),
            node_field: vec![Coupling {
                from: 2,
                to: 1,
                weight: 1.0,
            }],
            field_node: vec![Coupling {
                from: 0,
                to: 3,
                weight: 0.5,
            }],
            field_field: vec![dfc::plan::FieldCoupling {
                from: 0,
                to: 1,
                weight: 1.0,
                resample: Some(
                    (0..64)
                        .map(|i| (i / 2, 0.5 * f64::from((i % 2) as u8)))
                        .collect(),
                ),
            }],
        },
        readouts: vec![ReadoutPlan {
            name: "r".into(),
            field: 0,
            tau: 0.1,
            init: 0.0,
        }],
        timings: vec![],
        selects: vec![],
        sensors: vec![],
        motors: vec![],
        sources: vec![],
    }
}

#[test]
fn a_step_allocates_nothing() {
    let mut sim = Simulation::new(&plan(), 1).expect("plan");
    sim.step().expect("warm-up");
    let before = allocs();
    for _ in 0..500 {
        sim.step().expect("step");
    }
    assert_eq!(allocs() - before, 0, "allocations during 500 steps");
    // The counter works: cloning a simulation allocates.
    let c = sim.clone();
    assert!(allocs() > before);
    drop(c);
}
