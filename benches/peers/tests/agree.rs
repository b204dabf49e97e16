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

/// The maths tiers of `symdyn_peers::variants` against the default build (the inline
/// kernels in lane groups): lane groups change no bit (lane kernels against the scalar
/// kernels, or calls side by side), and the kernels stay within their contract's reach
/// of the platform's maths (2 ulp per call; 1e-12 of each row's scale through the whole
/// model).
#[test]
fn maths_tiers_agree_and_lanes_change_no_bit() {
    use symdyn_peers::{mf, variants as v};
    let pts = symdyn_peers::points(1000, 11);
    macro_rules! eval {
        ($m:path, $pt:expr) => {{
            use $m as m;
            let p = m::Params::from_array(&$pt.p);
            let mut dx = [0.0; mf::N_STATES];
            let mut vals = [0.0; mf::JAC_NNZ];
            m::rhs($pt.t, &$pt.x, &$pt.u, &p, &mut dx);
            // The fused function's own rhs (egg extracts each artifact on its own, so
            // its bits may differ from `rhs`'s): compared through the Jacobian values.
            let mut dx2 = [0.0; mf::N_STATES];
            m::rhs_and_jacobian_sparse($pt.t, &$pt.x, &$pt.u, &p, &mut dx2, &mut vals);
            (dx, vals)
        }};
    }
    let bits = |a: &(_, _)| -> (Vec<u64>, Vec<u64>) {
        let (dx, vals): &([f64; mf::N_STATES], [f64; mf::JAC_NNZ]) = a;
        (
            dx.iter().map(|v| v.to_bits()).collect(),
            vals.iter().map(|v| v.to_bits()).collect(),
        )
    };
    #[cfg(target_arch = "x86_64")]
    eprintln!(
        "the wide (AVX2) copy is {} on this CPU",
        if std::is_x86_feature_detected!("avx2") {
            "taken"
        } else {
            "not taken"
        }
    );
    let mut worst: f64 = 0.0;
    for pt in &pts {
        let inline = eval!(mf, pt);
        assert_eq!(
            bits(&eval!(v::narrow, pt)),
            bits(&inline),
            "the wide copy changed a bit at {pt:?}"
        );
        assert_eq!(
            bits(&eval!(v::std_inline, pt)),
            bits(&inline),
            "inline lanes off at {pt:?}"
        );
        let base = eval!(v::std, pt);
        assert_eq!(bits(&eval!(v::std_lanes, pt)), bits(&base), "std lanes");
        let libm = eval!(v::libm, pt);
        assert_eq!(bits(&eval!(v::libm_lanes, pt)), bits(&libm), "libm lanes");
        let li = eval!(v::libm_inline, pt);
        assert_eq!(
            bits(&li),
            bits(&inline),
            "the kernels are the kernels with either far path"
        );
        assert_eq!(
            bits(&eval!(v::libm_inline_lanes, pt)),
            bits(&li),
            "libm inline lanes"
        );
        for other in [&libm, &inline] {
            for (a, b) in base.0.iter().zip(&other.0) {
                let scale = base.0.iter().fold(1.0f64, |m, v| m.max(v.abs()));
                worst = worst.max((a - b).abs() / scale);
            }
        }
    }
    eprintln!("worst rhs difference of libm or inline maths from std: {worst:e} of the scale");
    assert!(worst <= 1e-12, "{worst:e}");
}
