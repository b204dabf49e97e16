//! symdyn's generated vehicle14_magic_formula and CasADi's C of the same equations (its
//! own differentiation, CSE on) agree on rhs and Jacobian at 1,000 random physical
//! states to 1e-10 relative; without Python or casadi the test says why and passes (CI
//! installs casadi, so there it runs).

#[test]
fn symdyn_and_casadi_agree_at_1000_physical_states() {
    #[cfg(casadi)]
    {
        let mut cas = symdyn_peers::Casadi::new();
        let d = symdyn_peers::disagreement(&mut cas, &symdyn_peers::points(1000, 7));
        eprintln!("worst relative difference {:e} at {:?}", d.worst, d.at);
        assert!(d.worst <= 1e-10, "{:e} at {:?}", d.worst, d.at);
    }
    #[cfg(not(casadi))]
    eprintln!(
        "skipped: no CasADi peer: {}",
        symdyn_peers::missing().unwrap_or("not built")
    );
}
