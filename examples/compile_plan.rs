//! Compile an architecture through the library API and print what its plan holds.
//!
//! `cargo run --example compile_plan -- architectures/catching.toml`

fn main() -> std::process::ExitCode {
    let path = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "architectures/catching.toml".into());
    match dfc::compile(&path) {
        Ok(plan) => {
            println!(
                "{}: {} nodes, {} fields ({} samples), {} couplings, {} timing systems, state {}",
                plan.name,
                plan.nodes.len(),
                plan.fields.len(),
                plan.field_len,
                plan.coupling_count(),
                plan.timings.len(),
                plan.state_len()
            );
            std::process::ExitCode::SUCCESS
        }
        Err(d) => {
            eprint!("{}", d.render());
            std::process::ExitCode::FAILURE
        }
    }
}
