use softring::StepError;
use softring::advance::TimeStepController;
use softring::scene::Scene;
use std::time::Instant;
fn main() {
    let path = std::env::args().nth(1).unwrap();
    let reuse = std::env::args().nth(2).map_or(true, |a| a != "off");
    let mut scene = Scene::load(&path).unwrap();
    scene.solver.jacobian_reuse = reuse;
    let settings = scene.settings().unwrap();
    let mut best = [f64::INFINITY; 4];
    let mut counts = [0usize; 4];
    let mut its = [0usize; 4];
    let mut cheap = 0;
    for _rep in 0..7 {
        let mut sims = scene.build().unwrap();
        let sim = &mut sims[0];
        let mut ctl = TimeStepController::new(&settings);
        let mut times = [0.0f64; 4];
        counts = [0; 4];
        its = [0; 4];
        let mut t = 0.0;
        cheap = 0;
        let total = Instant::now();
        while t < scene.duration {
            let dt = ctl.dt.min(scene.duration - t);
            let in_contact = sim.state.contacts.iter().any(|c| c.surface().is_some());
            let start = Instant::now();
            let r = sim.step(dt);
            let el = start.elapsed().as_secs_f64();
            match r {
                Ok(rep) => {
                    let k = if in_contact || rep.contact_nodes > 0 { 1 } else { 0 };
                    times[k] += el;
                    counts[k] += 1;
                    its[k] += rep.iterations;
                    t += dt;
                    ctl.accept(
                        settings.impulse_limit.map(|l| l / rep.max_contact_impulse),
                        &settings,
                    );
                }
                Err(e) => {
                    let k = if matches!(e, StepError::ImpulseTooLarge { .. }) {
                        2
                    } else {
                        3
                    };
                    times[k] += el;
                    counts[k] += 1;
                    if el < 2e-6 {
                        cheap += 1;
                    }
                    ctl.reject(dt, &e, &settings);
                }
            }
        }
        let _ = total;
        for k in 0..4 {
            best[k] = best[k].min(times[k]);
        }
    }
    let names = ["flight", "contact", "rejected(impulse)", "rejected(other)"];
    for k in 0..4 {
        println!(
            "{:>18}: {:5} steps  {:7.3} ms  {:6.2} us/step  its/step {:.2}",
            names[k],
            counts[k],
            best[k] * 1e3,
            best[k] * 1e6 / counts[k].max(1) as f64,
            its[k] as f64 / counts[k].max(1) as f64
        );
    }
    println!("cheap rejections {cheap}");
    println!("total {:.3} ms", best.iter().sum::<f64>() * 1e3);
}
