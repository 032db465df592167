use std::time::Instant;
use steertune::analysis::sensitivity::levels;
use steertune::model::{Params, TABLE5};
use steertune::sim::{simulate_course, Course, SimConfig};
fn main() {
    let mut sets = vec![Params::nominal()];
    for p in TABLE5 { for &l in levels(p) { let mut q = Params::nominal(); q[p] *= 1.0 + l / 100.0; sets.push(q); } }
    let cfg = SimConfig::default();
    for rep in 0..3 {
    let (mut tsim, mut tmet) = (0.0, 0.0);
    let mut by_speed = [0.0f64; 5];
    for p in &sets { for b in [35.0, 55.0] { for (i, v) in [10.0, 20.0, 30.0, 40.0, 50.0].iter().enumerate() {
        let t0 = Instant::now();
        let run = simulate_course(p, &Course::paper(b), v / 3.6, &cfg).unwrap();
        let t1 = Instant::now();
        steertune::metrics::of_course_run(&run).unwrap();
        let t2 = Instant::now();
        tsim += (t1 - t0).as_secs_f64(); tmet += (t2 - t1).as_secs_f64();
        by_speed[i] += (t1 - t0).as_secs_f64();
    }}}
    println!("rep {rep}: sim {tsim:.3} s, metrics {tmet:.3} s, sim by speed {:?}", by_speed.map(|x| (x * 1e3).round()));
    }
}
