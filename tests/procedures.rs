//! The standard procedures (`symdyn procedure`): their inputs against their definitions,
//! the metric code on synthetic signals with known answers, the ISO 2631 weightings
//! against the standard's table, the ISO 8608 roads against their class, ISO 4138 and
//! ISO 7401 on the linear car against closed forms and the linearisation, the ESC
//! against the car without it, the named errors and the files of the command.

use std::process::Command;

use symdyn::procedures::signal::{Butterworth, WD, WK};
use symdyn::procedures::swd::{self, Processed};
use symdyn::procedures::{self, Options};
use symdyn::road::{self, Track};
use symdyn::steer::SineWithDwell;
use symdyn::vehicle::Variant;

fn swd_input(amplitude: f64) -> SineWithDwell {
    SineWithDwell {
        amplitude_deg: amplitude,
        t_start: 0.0,
        frequency_hz: 0.7,
        dwell: 0.5,
    }
}

#[test]
fn sine_with_dwell_input_is_its_definition_at_the_breakpoints() {
    let s = swd_input(200.0);
    let a = 200f64.to_radians();
    let period: f64 = 1.0 / 0.7;
    // The exact breakpoints, and the rounded ones of the regulation's text.
    let (t1, t2, t3) = (0.75 * period, 0.75 * period + 0.5, period + 0.5);
    assert!((t1 - 1.071429).abs() < 5e-7 && (t2 - 1.571429).abs() < 5e-7);
    assert!((t3 - 1.928571).abs() < 5e-7 && (s.completion() - t3).abs() < 1e-15);
    assert!((s.angle(t1) + a).abs() < 1e-9);
    assert!((s.angle(t2) + a).abs() < 1e-9);
    assert!(s.angle(t3).abs() < 1e-9);
    assert!(
        (s.angle(1.071429) + a).abs() < 1e-9,
        "{}",
        s.angle(1.071429) + a
    );
    assert!((s.angle(1.571429) + a).abs() < 1e-9);
    // Continuous slope at the dwell's edges (zero on both sides), zero after COS.
    let h = 1e-6;
    for t in [t1, t2] {
        let left = (s.angle(t) - s.angle(t - h)) / h;
        let right = (s.angle(t + h) - s.angle(t)) / h;
        assert!(
            left.abs() < 1e-4 && right.abs() < 1e-4,
            "{t}: {left} {right}"
        );
    }
    assert_eq!(s.angle(t3 + 0.1), 0.0);
    // The first peak at T/4.
    assert!((s.angle(0.25 * period) - a).abs() < 1e-12);
}

#[test]
fn amplitude_series_follows_the_regulation() {
    let v = swd::amplitudes(20.0);
    assert_eq!(v[0], 30.0);
    assert_eq!(v[1], 40.0);
    assert_eq!(*v.last().unwrap(), 270.0);
    assert!(v.windows(2).all(|w| w[1] > w[0]));
    // 6.5A above 270 but at most 300: it is the last.
    assert_eq!(*swd::amplitudes(44.0).last().unwrap(), 6.5 * 44.0);
    // 6.5A above 300: the last is 300 and none above it.
    let w = swd::amplitudes(50.0);
    assert_eq!(*w.last().unwrap(), 300.0);
    assert!(w.iter().all(|x| *x <= 300.0));
}

/// A synthetic processed run: the steer of the definition (dir = +1), a yaw rate that
/// peaks at -10 deg/s after the reversal and decays, a constant a_y.
fn synthetic(a0: f64) -> (Processed, f64) {
    let s = SineWithDwell {
        amplitude_deg: 100.0,
        t_start: 1.0,
        frequency_hz: 0.7,
        dwell: 0.5,
    };
    let t: Vec<f64> = (0..1400).map(|i| i as f64 * 0.005).collect();
    let steer: Vec<f64> = t.iter().map(|&x| s.angle(x).to_degrees()).collect();
    // BOS: the angle reaches 5 deg: 100 sin(2π 0.7 τ) = 5.
    let bos = 1.0 + (0.05f64).asin() / (2.0 * std::f64::consts::PI * 0.7);
    let cos = s.completion();
    // The yaw rate after the reversal: -10 deg/s peak at COS, then an exponential decay
    // with a 1 s time constant (ratios e^-1 = 0.368 and e^-1.75 = 0.174).
    let yaw: Vec<f64> = t
        .iter()
        .map(|&x| {
            if x < cos - 0.5 {
                0.0
            } else if x < cos {
                -10.0 * (1.0 - ((cos - x) / 0.5).powi(2))
            } else {
                -10.0 * (-(x - cos)).exp()
            }
        })
        .collect();
    // Constant throughout: the double integral starts at BOS with v_y = Y = 0 there.
    let a_y: Vec<f64> = vec![a0; t.len()];
    (
        Processed {
            t,
            steer,
            yaw_rate: yaw,
            a_y,
        },
        bos,
    )
}

#[test]
fn metrics_on_synthetic_signals() {
    let (p, bos) = synthetic(3.0);
    let dwell_end = 1.0 + 0.75 / 0.7 + 0.5;
    let m = swd::swd_metrics(&p, 1.0, dwell_end).unwrap();
    assert!((m.bos - bos).abs() < 1e-4, "BOS {} vs {bos}", m.bos);
    // The angle sits at zero from COS on: its crossing is found at the first sample there.
    assert!(
        (m.cos - (1.0 + 1.0 / 0.7 + 0.5)).abs() <= 0.005,
        "COS {}",
        m.cos
    );
    // The peak at COS, between two samples.
    assert!((m.peak - 10.0).abs() < 1e-3, "peak {}", m.peak);
    assert!(
        (m.ratio_100 - (-1.0f64).exp()).abs() < 1e-3,
        "{}",
        m.ratio_100
    );
    assert!(
        (m.ratio_175 - (-1.75f64).exp()).abs() < 1e-3,
        "{}",
        m.ratio_175
    );
    // Constant a_y from BOS: Y(BOS + 1.07) = a0 1.07² / 2.
    let want = 3.0 * 1.07 * 1.07 / 2.0;
    assert!(
        (m.displacement - want).abs() < 1e-12,
        "{} vs {want}",
        m.displacement
    );
}

#[test]
fn zero_phase_filter_keeps_timing() {
    // NHTSA's 12-pole filter: a 6th-order Butterworth run both ways; a step's 50 % point
    // stays where it is.
    let fs = 200.0;
    let f = Butterworth::low_pass(6, 6.0, fs).unwrap();
    let x: Vec<f64> = (0..2000)
        .map(|i| if i >= 1000 { 1.0 } else { 0.0 })
        .collect();
    let y = f.filtfilt(&x);
    assert!(
        (y[999] + y[1000] - 1.0).abs() < 0.05,
        "{} {}",
        y[999],
        y[1000]
    );
    assert!((y[1500] - 1.0).abs() < 1e-6 && y[500].abs() < 1e-6);
}

#[test]
fn iso2631_weightings_match_the_standards_table() {
    // ISO 2631-1 Table 3 (one-third-octave values x 1000).
    for (f, want) in [
        (0.5, 418.0),
        (1.0, 482.0),
        (2.0, 531.0),
        (4.0, 967.0),
        (8.0, 1036.0),
        (16.0, 768.0),
    ] {
        let g = WK.at(f).norm() * 1000.0;
        assert!((g / want - 1.0).abs() < 0.02, "Wk {f} Hz: {g:.1} vs {want}");
    }
    for (f, want) in [
        (0.5, 853.0),
        (1.0, 1011.0),
        (2.0, 890.0),
        (4.0, 512.0),
        (8.0, 253.0),
    ] {
        let g = WD.at(f).norm() * 1000.0;
        assert!((g / want - 1.0).abs() < 0.02, "Wd {f} Hz: {g:.1} vs {want}");
    }
    // Applied to a sampled sine, the weighting scales its RMS by |W|.
    let fs = 500.0;
    let x: Vec<f64> = (0..20_000)
        .map(|i| (2.0 * std::f64::consts::PI * 4.0 * i as f64 / fs).sin())
        .collect();
    let y = WK.apply(&x, fs);
    let rms = |v: &[f64]| (v.iter().map(|a| a * a).sum::<f64>() / v.len() as f64).sqrt();
    let ratio = rms(&y[5000..15000]) / rms(&x[5000..15000]);
    assert!((ratio / WK.at(4.0).norm() - 1.0).abs() < 1e-3, "{ratio}");
}

#[test]
fn iso8608_profiles_have_their_class_psd_and_rms() {
    let gd0 = road::class_value("C").unwrap();
    let (n1, n2) = (0.011, 2.83);
    let dx = 0.02;
    let nseg = 8192;
    let mut sum: Option<Vec<f64>> = None;
    let mut f = Vec::new();
    for seed in 0..10 {
        let t = Track::synthesize(gd0, n1, n2, 1000.0, dx, seed);
        // The RMS over the band is the analytic one, σ² = Gd(n0) n0² (1/n1 - 1/n2), over
        // the band its spectral lines cover (each line stands for Δn around it).
        let ms = t.z.iter().map(|z| z * z).sum::<f64>() / t.z.len() as f64;
        let (lo, hi) = road::covered(n1, n2, t.length());
        let want = road::rms(gd0, lo, hi);
        assert!(
            (ms.sqrt() / want - 1.0).abs() < 0.01,
            "seed {seed}: {} vs {want}",
            ms.sqrt()
        );
        let (nf, g) = symdyn::procedures::signal::psd(&t.z, dx, nseg).unwrap();
        f = nf;
        sum = Some(match sum {
            None => g,
            Some(s) => s.iter().zip(&g).map(|(a, b)| a + b).collect(),
        });
    }
    let mean: Vec<f64> = sum.unwrap().iter().map(|v| v / 10.0).collect();
    // Octave bands across the band (the Welch resolution is 1/163.84 cycles/m): the mean
    // PSD within 10 % of the class line.
    let mut lo = 0.05;
    while lo * 2.0 <= 2.5 {
        let hi = lo * 2.0;
        let bins: Vec<usize> = (0..f.len()).filter(|&k| f[k] >= lo && f[k] < hi).collect();
        let got: f64 = bins.iter().map(|&k| mean[k]).sum::<f64>() / bins.len() as f64;
        let want: f64 = bins.iter().map(|&k| road::psd(gd0, f[k])).sum::<f64>() / bins.len() as f64;
        assert!(
            (got / want - 1.0).abs() < 0.10,
            "{lo}-{hi} cycles/m: {got:e} vs {want:e}"
        );
        lo = hi;
    }
    // Classes and their errors.
    assert_eq!(road::class_value("a").unwrap(), 16e-6);
    assert_eq!(road::class_value("H").unwrap(), 262144e-6);
    assert!(road::class_value("I").unwrap_err().contains("A..H"));
}

#[test]
fn iso4138_on_the_linear_car_is_the_closed_form() {
    // The closed form (m/l)(b/C_af - a/C_ar), axle stiffnesses twice the tyres', holds
    // for a car without drive forces: drag and rolling resistance off (the drive that
    // balances them turns the front forces by the steer angle: 0.5 % here).
    let o = Options {
        variant: Some(Variant::Linear),
        set: vec![("CdA".into(), "0".into()), ("f_r".into(), "0".into())],
        max_a_y: 4.0,
        ..Options::default()
    };
    let r = procedures::run("iso4138", &o).unwrap();
    let p = &r.runs[0].1.params;
    let ix = r.runs[0].1.ix;
    let (a, b) = (p[ix.p_a], p[ix.p_b]);
    let m = p[ix.p_m_s] + 4.0 * p[ix.p_m_u];
    let (cf, cr) = (2.0 * p[ix.p_c_alpha_f], 2.0 * p[ix.p_c_alpha_r]);
    let u = m / (a + b) * (b / cf - a / cr);
    let want = u * p[ix.p_g] * 180.0 / std::f64::consts::PI;
    let got = r.result["understeer_gradient_deg_per_g"].as_f64().unwrap();
    assert!((got / want - 1.0).abs() < 0.01, "{got} vs {want} deg/g");
    assert_eq!(r.result["units"]["understeer_gradient_deg_per_g"], "deg/g");
    for k in [
        "sideslip_gradient_deg_per_g",
        "roll_gradient_deg_per_g",
        "max_lateral_acceleration_mps2",
    ] {
        assert!(r.result[k].as_f64().unwrap().is_finite(), "{k}");
    }
    // Roll gradient: m_s h_phi g / (K_phi - m_s h_phi g), K_phi from each axle's spring
    // in series with its tyres (the model's load transfer goes through both).
    let name = |n: &str| {
        let veh = symdyn::vehicle::Vehicle::new(Variant::Linear);
        p[veh.info.param_names.iter().position(|k| *k == n).unwrap()]
    };
    let series = |k: f64| k * name("k_t") / (k + name("k_t"));
    let k_phi = 0.5 * series(name("k_s_f")) * name("t_f").powi(2)
        + 0.5 * series(name("k_s_r")) * name("t_r").powi(2);
    let w = name("m_s") * (name("h") - name("h_rc")) * name("g");
    let roll = (w / (k_phi - w)).to_degrees();
    let got = r.result["roll_gradient_deg_per_g"].as_f64().unwrap();
    assert!(
        (got / roll - 1.0).abs() < 0.01,
        "roll {got} vs {roll} deg/g"
    );
}

#[test]
fn iso7401_small_amplitude_response_is_the_linearisations() {
    let o = Options {
        variant: Some(Variant::Linear),
        rms_deg: 0.5,
        ..Options::default()
    };
    let r = procedures::run("iso7401", &o).unwrap();
    let fr = r.result["frequency_response"].as_array().unwrap();
    assert!(fr.len() > 30, "{} bins", fr.len());
    for x in fr {
        let f = x["f_hz"].as_f64().unwrap();
        for (g, lg, p, lp) in [
            (
                "yaw_rate_gain",
                "linear_yaw_rate_gain",
                "yaw_rate_phase_deg",
                "linear_yaw_rate_phase_deg",
            ),
            (
                "a_y_gain",
                "linear_a_y_gain",
                "a_y_phase_deg",
                "linear_a_y_phase_deg",
            ),
        ] {
            let (g, lg) = (x[g].as_f64().unwrap(), x[lg].as_f64().unwrap());
            let (p, lp) = (x[p].as_f64().unwrap(), x[lp].as_f64().unwrap());
            assert!((g / lg - 1.0).abs() < 0.02, "{f} Hz: gain {g} vs {lg}");
            assert!((p - lp).abs() < 2.0, "{f} Hz: phase {p} vs {lp}");
        }
    }
    // The step reached its 4 m/s², and its figures are there with their units.
    let a = r.result["steady_a_y_mps2"].as_f64().unwrap();
    assert!((a - 4.0).abs() < 0.03, "{a}");
    for k in [
        "yaw_rate_response_time_s",
        "yaw_rate_overshoot",
        "a_y_response_time_s",
        "yaw_rate_gain_static",
        "yaw_rate_resonance_hz",
        "yaw_rate_phase_1hz_deg",
    ] {
        assert!(r.result[k].as_f64().is_some(), "{k}");
        assert!(r.result["units"][k].is_string(), "{k}");
    }
    // The steady yaw-rate gain of the linear single track: v / (l + K v²) / i_s.
    let o = &r.runs.last().unwrap().1;
    let p = &o.params;
    let ix = o.ix;
    let (a, b) = (p[ix.p_a], p[ix.p_b]);
    let m = p[ix.p_m_s] + 4.0 * p[ix.p_m_u];
    let k = m / (a + b) * (b / (2.0 * p[ix.p_c_alpha_f]) - a / (2.0 * p[ix.p_c_alpha_r]));
    let v = 80.0 / 3.6;
    let want = v / (a + b + k * v * v) / p[ix.p_i_s];
    let got = r.result["yaw_rate_gain_static"].as_f64().unwrap();
    assert!((got / want - 1.0).abs() < 0.02, "{got} vs {want}");
}

#[test]
fn esc_makes_a_car_that_spins_pass() {
    // The Magic Formula car at 270 deg: without ESC it spins (yaw ratio far above 0.35),
    // with it the yaw rate dies out and the displacement criterion still holds.
    let mut ratios = Vec::new();
    for esc in [false, true] {
        let o = Options {
            esc: Some(esc),
            ..Options::default()
        };
        let text = "duration = 5.2\nspeed_kmh = 80.0\n[integrator]\nmethod = \"rk4\"\ndt = 0.0005\n[cruise]\ncoast_from = 1.0\n[steer]\nkind = \"sine_with_dwell\"\namplitude_deg = 270.0\nt_start = 1.0\n";
        let sc = procedures::scenario(&o, "swd_270", text, None).unwrap();
        let out = symdyn::sim::run(&sc).unwrap();
        let p = swd::process(&out, 1.0).unwrap();
        let m = swd::swd_metrics(&p, 1.0, 1.0 + 0.75 / 0.7 + 0.5).unwrap();
        ratios.push((m.ratio_100, m.ratio_175, m.displacement));
    }
    let (off, on) = (ratios[0], ratios[1]);
    assert!(off.0 > swd::RATIO_100_MAX, "without ESC: {off:?}");
    assert!(
        on.0 <= swd::RATIO_100_MAX && on.1 <= swd::RATIO_175_MAX,
        "with ESC: {on:?}"
    );
    assert!(on.2 >= swd::DISPLACEMENT_MIN, "with ESC: {on:?}");
}

#[test]
fn bad_input_gets_named_errors() {
    let e = procedures::run("sine-with-dwel", &Options::default()).unwrap_err();
    assert!(
        e.contains("unknown procedure `sine-with-dwel`") && e.contains("sine-with-dwell"),
        "{e}"
    );
    let o = Options {
        radius: 0.0,
        ..Options::default()
    };
    let e = procedures::run("iso4138", &o).unwrap_err();
    assert!(e.contains("--radius 0"), "{e}");
    let o = Options {
        class: "J".into(),
        ..Options::default()
    };
    let e = procedures::run("ride", &o).unwrap_err();
    assert!(e.contains("--class") && e.contains("A..H"), "{e}");
    for p in ["iso7401", "ride"] {
        let o = Options {
            speed_kmh: Some(500.0),
            ..Options::default()
        };
        let e = procedures::run(p, &o).unwrap_err();
        assert!(
            e.contains("--speed-kmh 500") && e.contains("cannot reach"),
            "{p}: {e}"
        );
    }
    // A scenario key of --set that does not exist names itself.
    let o = Options {
        set: vec![("params.no_such".into(), "1".into())],
        ..Options::default()
    };
    let e = procedures::run("sis", &o).unwrap_err();
    assert!(e.contains("no_such"), "{e}");
}

#[test]
fn command_writes_result_csvs_plots_and_report() {
    let dir = tempfile::tempdir().unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_symdyn"))
        .args(["procedure", "--list"])
        .output()
        .unwrap();
    let list = String::from_utf8_lossy(&out.stdout);
    for n in [
        "sis",
        "sine-with-dwell",
        "fishhook",
        "iso4138",
        "iso7401",
        "ride",
    ] {
        assert!(list.contains(n), "{list}");
    }
    let out = Command::new(env!("CARGO_BIN_EXE_symdyn"))
        .args(["procedure", "sis", "-o"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("result.json")).unwrap())
            .unwrap();
    let a = r["A_deg"].as_f64().unwrap();
    assert!(a > 5.0 && a < 90.0, "{a}");
    assert_eq!(r["units"]["A_deg"], "deg");
    assert_eq!(r["runs"].as_array().unwrap().len(), 6);
    for f in ["sis_ccw_1.csv", "sis_cw_3.csv", "sis.png", "report.html"] {
        assert!(dir.path().join(f).is_file(), "{f}");
    }
    let bad = Command::new(env!("CARGO_BIN_EXE_symdyn"))
        .args(["procedure", "ride", "--class", "Z", "-o"])
        .arg(dir.path().join("bad"))
        .output()
        .unwrap();
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("A..H"));
    assert!(
        !dir.path().join("bad").exists(),
        "nothing written on an error"
    );
}
