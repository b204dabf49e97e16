//! Every registered model's Jacobians are finite at rest: its initial state with every
//! speed (states in m/s and rad/s) zero, where slips are 0/0 unless a spec guards them. A
//! non-finite entry there breaks `linearize` at standstill and an implicit method started
//! from it.

use symdyn::models::MODELS;

#[test]
fn every_registered_jacobian_is_finite_with_zero_speed() {
    let mut vehicles = 0;
    for m in MODELS.iter() {
        let mut x = m.x0.to_vec();
        let mut zeroed = 0;
        for (xi, u) in x.iter_mut().zip(m.state_units) {
            if matches!(*u, "m/s" | "rad/s") {
                *xi = 0.0;
                zeroed += 1;
            }
        }
        if m.name.starts_with("vehicle14") {
            assert!(zeroed >= 10, "{}: {zeroed} speeds", m.name);
            vehicles += 1;
        }
        let u = vec![0.0; m.n_inputs()];
        let p = m.param_defaults;
        let (n, ni) = (m.n_states(), m.n_inputs());
        for (what, f, len) in [
            ("rhs", m.rhs, n),
            ("jacobian", m.jacobian, n * n),
            ("input_jacobian", m.input_jacobian, n * ni),
        ] {
            let mut out = vec![0.0; len];
            f(0.0, &x, &u, p, &mut out).unwrap();
            if let Some(i) = out.iter().position(|v| !v.is_finite()) {
                let (r, c) = match what {
                    "rhs" => (i, 0),
                    "jacobian" => (i / n, i % n),
                    _ => (i / ni, i % ni),
                };
                let col = match what {
                    "jacobian" => m.state_names[c],
                    "input_jacobian" => m.input_names[c],
                    _ => "",
                };
                panic!(
                    "{}: {what} [{} / {col}] = {} at rest",
                    m.name,
                    m.state_names[r.min(n - 1)],
                    out[i]
                );
            }
        }
    }
    // Six vehicle14 variants, two of them on .tir tyres.
    assert!(vehicles >= 6, "{vehicles}");
}
