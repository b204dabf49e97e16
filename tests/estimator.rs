//! The sideslip EKF (crate `symdyn-estimator`) on the 14-DOF car's simulated sensors: the
//! targets of the estimator issue, against the car's own sideslip as truth.

use symdyn::scenario;
use symdyn::sim;

/// RMS and peak |β̂ − β| [deg] of `name` with the estimator's `key=value` settings.
fn errors(name: &str, settings: &[(&str, &str)]) -> (f64, f64) {
    let mut set = vec![("estimator.enabled".to_string(), "true".to_string())];
    set.extend(settings.iter().map(|(k, v)| (k.to_string(), v.to_string())));
    let sc = scenario::load(name, &set).unwrap();
    let out = sim::run(&sc).unwrap();
    assert_eq!(out.trace.beta_est.len(), out.trace.t.len());
    (
        out.metric("beta_rms_error").unwrap(),
        out.metric("beta_peak_error").unwrap(),
    )
}

#[test]
fn sideslip_error_is_small_with_default_noise() {
    for name in ["dlc80", "sine_steer"] {
        let (rms, peak) = errors(name, &[]);
        eprintln!("{name}: beta RMS error {rms:.3} deg, peak {peak:.3} deg");
        assert!(rms <= 0.3, "{name}: RMS {rms} deg");
    }
}

#[test]
fn updates_beat_the_open_loop_model_with_wrong_cornering_stiffness() {
    for name in ["dlc80", "sine_steer"] {
        for err in ["0.2", "-0.2"] {
            let (ekf, _) = errors(name, &[("estimator.stiffness_error", err)]);
            let (open, _) = errors(
                name,
                &[
                    ("estimator.stiffness_error", err),
                    ("estimator.updates", "false"),
                ],
            );
            eprintln!("{name} C_alpha {err}: EKF {ekf:.3} deg, open loop {open:.3} deg");
            assert!(
                ekf * 2.0 <= open,
                "{name} {err}: EKF {ekf} vs open loop {open}"
            );
        }
    }
}

#[test]
fn noise_is_seeded_and_bad_settings_are_key_errors() {
    assert_eq!(
        errors("dlc80", &[("estimator.seed", "7")]),
        errors("dlc80", &[("estimator.seed", "7")])
    );
    let set = vec![("estimator.noise_scale".to_string(), "-1".to_string())];
    let e = match scenario::load("dlc80", &set) {
        Err(e) => e.to_string(),
        Ok(sc) => sim::run(&sc)
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default(),
    };
    assert!(e.contains("estimator.noise_scale"), "{e}");
}
