//! Print the event timeline of every catching scenario (worlds/catching/*.toml)
//! with a scripted arm that goes for the predicted catch point while the ball is
//! catchable and returns to base otherwise — no architecture involved.
//!
//! Run with `cargo run --example catching_timeline`.

use dfc::world::World;
use dfc::world::catching;
use dfc::world::files::CATCHING;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dt = 0.02;
    for name in CATCHING.scenario_names() {
        let mut w = catching::open(Some(name), 0)?;
        let base = w.params().arm.base_x;
        let mut s = vec![0.0; w.sensors().len()];
        let steps = (w.scenario().duration / dt).round() as usize;
        let mut events = Vec::new();
        for _ in 0..steps {
            w.sense(&mut s);
            let cmd = if s[2] > 0.0 { s[0] } else { base };
            w.act(&[cmd]);
            w.advance(dt)?;
        }
        w.drain_events(&mut events);
        println!("{name}: {}", w.scenario().description);
        for e in events {
            println!("  {:6.3} s  {:<11} {}", e.t, e.name(), e.detail());
        }
    }
    Ok(())
}
