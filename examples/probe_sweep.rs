use std::time::Instant;
fn main() {
    let n: usize = std::env::args().nth(1).map(|v| v.parse().unwrap()).unwrap_or(8);
    let scs: Vec<_> = (0..n).map(|i| {
        let o = symdyn::scenario::Overrides { set: vec![("speed_kmh".into(), format!("{}", 60.0 + i as f64))], ..Default::default() };
        symdyn::scenario::load_with("dlc80", &o).unwrap()
    }).collect();
    let t0 = Instant::now();
    let one: Vec<_> = scs.iter().map(symdyn::sim::run).collect();
    let t1 = t0.elapsed().as_secs_f64();
    let t0 = Instant::now();
    let lanes = symdyn::sim::run_lanes(&scs);
    let t2 = t0.elapsed().as_secs_f64();
    let mut same = 0;
    for (a, b) in one.iter().zip(&lanes) {
        let (a, b) = (a.as_ref().unwrap(), b.as_ref().unwrap());
        let eq = a.trace.x.len() == b.trace.x.len() && a.trace.x.iter().zip(&b.trace.x).all(|(p, q)| p.iter().zip(q).all(|(u, v)| u.to_bits() == v.to_bits()));
        if eq { same += 1 } else { println!("differs: {:?} {:?}", a.trace.x.last().unwrap()[0], b.trace.x.last().unwrap()[0]); }
    }
    println!("one-lane {t1:.3} s, lanes {t2:.3} s, speedup {:.2}, identical {same}/{n}", t1 / t2);
}
