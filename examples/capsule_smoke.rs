use capsule_lbm::scene::Scene;
use capsule_lbm::sim::Simulation;
use std::time::Instant;
fn main() {
    let text = std::fs::read_to_string(std::env::args().nth(1).unwrap()).unwrap();
    let scene = Scene::from_toml(&text).unwrap();
    let mut sim = Simulation::new(&scene).unwrap();
    let u = &sim.units;
    eprintln!("{:?}", u);
    let every = (0.25 / u.k).round() as u64;
    let t0 = Instant::now();
    while sim.step < sim.total_steps() {
        sim.advance().unwrap();
        if sim.step % every == 0 {
            let s = sim.sample();
            sim.check(&s).unwrap();
            println!(
                "kt {:.2} {} D {:.4} theta/pi {:.4} V/V0 {:.5} A/A0 {:.5} [{:.1}s]",
                s.kt,
                s.phase.name(),
                s.d_xy,
                s.theta / std::f64::consts::PI,
                s.volume / sim.volume0,
                s.area / sim.area0,
                t0.elapsed().as_secs_f64()
            );
        }
    }
}
