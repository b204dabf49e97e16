//! Replay and fit against measurements: the residual Jacobian from the forward
//! sensitivities against finite differences of the replay, the synthetic recovery of a
//! known car along the measured inputs of the 250 LM (every parameter within 3σ, the σ
//! honest over 20 seeds), and the located errors of bad configs.

use std::path::{Path, PathBuf};

use rand::{rngs::StdRng, Rng, SeedableRng};
use rand_distr::{Distribution, Normal};
use symdyn::fit::{JacobianKind, Problem};
use symdyn::measured::Window;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn data_file() -> PathBuf {
    root().join("assets/data/stanford-250lm/250lm_100hz.csv.gz")
}

/// The shipped config with `[inputs] file` at `data`, `extra` appended and lines
/// containing any of `drop` removed, written into `dir`.
fn config(dir: &Path, data: &Path, drop: &[&str], replace: &[(&str, &str)]) -> PathBuf {
    let text = std::fs::read_to_string(root().join("fits/stanford-250lm.toml")).unwrap();
    let mut out = String::new();
    for line in text.lines() {
        if drop.iter().any(|d| line.contains(d)) {
            continue;
        }
        let mut l = line.to_string();
        if l.starts_with("file = ") {
            l = format!("file = {:?}", data.display().to_string());
        }
        for (a, b) in replace {
            l = l.replace(a, b);
        }
        out.push_str(&l);
        out.push('\n');
    }
    let p = dir.join("c.toml");
    std::fs::write(&p, out).unwrap();
    p
}

fn load(text_replace: &[(&str, &str)], drop: &[&str]) -> Result<Problem, String> {
    let dir = tempfile::tempdir().unwrap();
    let p = config(dir.path(), &data_file(), drop, text_replace);
    Problem::load(&p, None, &[])
}

#[test]
fn the_sensitivity_jacobian_matches_differences_of_the_replay() {
    let mut prob = load(&[], &[]).unwrap();
    let w: Window = "336:346".parse().unwrap();
    prob.fit_windows = vec![w];
    // A restart inside the window, so both segments' sensitivities are checked.
    prob.restart = 6.0;
    let run = prob.run(&prob.params, &[w], true).unwrap();
    let jac = run.jacobian.unwrap();
    let k = prob.fitted.len();
    let rows = run.residuals.len();
    assert_eq!(jac.len(), rows * k);
    for (c, &j) in prob.fitted.iter().enumerate() {
        // Richardson-extrapolated central differences of the whole replay.
        let h = 1e-4 * prob.params[j].abs().max(1e-2);
        let at = |d: f64| {
            let mut p = prob.params.clone();
            p[j] += d;
            prob.run(&p, &[w], false).unwrap().residuals
        };
        let (p1, m1, p2, m2) = (at(h), at(-h), at(h / 2.0), at(-h / 2.0));
        let scale = (0..rows).map(|i| jac[i * k + c].abs()).fold(0.0, f64::max);
        assert!(scale > 0.0, "{}: no sensitivity", prob.info.param_names[j]);
        let mut worst = 0.0f64;
        for i in 0..rows {
            let d1 = (p1[i] - m1[i]) / (2.0 * h);
            let d2 = (p2[i] - m2[i]) / h;
            let fd = (4.0 * d2 - d1) / 3.0;
            worst = worst.max((jac[i * k + c] - fd).abs() / scale);
        }
        assert!(
            worst < 1e-5,
            "{}: sensitivities and differences differ by {worst:e} of the column's scale",
            prob.info.param_names[j]
        );
    }
}

/// What `symdyn fit fits/stanford-250lm.toml` wrote, as shipped.
fn shipped_fit() -> serde_json::Value {
    let text = std::fs::read_to_string(root().join("fits/stanford-250lm.fit.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

/// `prob`'s parameters with the fitted ones of `fit` in place.
fn fitted_params(prob: &Problem, fit: &serde_json::Value) -> Vec<f64> {
    let mut params = prob.params.clone();
    for (name, v) in fit["params"].as_object().unwrap() {
        let j = prob
            .info
            .param_names
            .iter()
            .position(|p| p == name)
            .unwrap();
        params[j] = v.as_f64().unwrap();
    }
    params
}

/// The shipped fit (`fits/stanford-250lm.fit.json`, what `symdyn fit
/// fits/stanford-250lm.toml` wrote) still gives its validation errors with today's model
/// and data, and they meet the measured-case targets on laps 3–5: yaw rate ≤ 1.2 deg/s,
/// a_y ≤ 0.6 m/s², β ≤ 0.4°. A change to the track car or the replay that moves them
/// fails here; refit and commit the new fit.json.
#[test]
fn the_shipped_fit_meets_the_validation_targets() {
    let fit = shipped_fit();
    let mut prob = load(&[], &[]).unwrap();
    prob.params = fitted_params(&prob, &fit);
    let windows = prob.validate_windows.clone();
    let run = prob.run(&prob.params, &windows, false).unwrap();
    let errors = run.errors(prob.outputs.len());
    let target = |column: &str| match column {
        "yaw_rate_radps" => 1.2f64.to_radians(),
        "ay_filt_mps2" => 0.6,
        "beta_rad" => 0.4f64.to_radians(),
        other => panic!("no target for `{other}`"),
    };
    for (o, e) in prob.outputs.iter().zip(&errors) {
        let shipped = fit["validation"][&o.column].as_f64().unwrap();
        assert!(
            (e.rms - shipped).abs() <= 1e-9 * shipped,
            "{}: RMS {} but fit.json says {shipped}",
            o.column,
            e.rms
        );
        assert!(
            e.rms <= target(&o.column),
            "{}: RMS {} over the target",
            o.column,
            e.rms
        );
    }
}

#[test]
fn runs_in_lanes_have_the_bits_of_one_segment_at_a_time() {
    let fit = shipped_fit();
    let mut prob = load(&[], &[]).unwrap();
    assert!(
        prob.info.lanes.is_some(),
        "track_car has no ensemble functions"
    );
    let fitted = fitted_params(&prob, &fit);
    // Windows that are not whole segments, a restart that does not divide them, a
    // window of one segment, and two that overlap.
    prob.restart = 3.7;
    let windows: Vec<Window> = ["336:351.26", "160:162", "438:448", "440:441.5"]
        .iter()
        .map(|w| w.parse().unwrap())
        .collect();
    let mut bad = fitted.clone();
    let j = prob
        .info
        .param_names
        .iter()
        .position(|p| *p == "tau_ay")
        .unwrap();
    // A filter far faster than the step: RK4 blows up in the first segment.
    bad[j] = 1e-5;
    for (params, fails) in [
        (&prob.params.clone(), false),
        (&fitted, false),
        (&bad, true),
    ] {
        prob.lanes = true;
        let lanes = prob.run(params, &windows, false);
        prob.lanes = false;
        let one = prob.run(params, &windows, false);
        assert_eq!(one.is_err(), fails, "{:?}", one.as_ref().err());
        match (lanes, one) {
            (Ok(a), Ok(b)) => {
                assert_eq!(a.residuals.len(), b.residuals.len());
                for (i, (x, y)) in a.residuals.iter().zip(&b.residuals).enumerate() {
                    assert_eq!(x.to_bits(), y.to_bits(), "residual {i}: {x} against {y}");
                }
                for (wa, wb) in a.windows.iter().zip(&b.windows) {
                    assert_eq!(wa.t, wb.t);
                    assert_eq!(wa.predicted, wb.predicted);
                    assert_eq!(wa.measured, wb.measured);
                }
            }
            (Err(a), Err(b)) => {
                assert_eq!(a, b);
                assert!(
                    a.contains("window 336:351.26") && a.contains("non-finite"),
                    "{a}"
                );
            }
            (a, b) => panic!("lanes {:?}, one at a time {:?}", a.err(), b.err()),
        }
    }
}

/// Synthetic measurements: the known car along the measured inputs of `w`, with white
/// noise of the config's sigmas on the compared channels, written as a CSV beside the
/// inputs it was driven by. The initial yaw rate and filtered a_y come from columns that
/// are not compared (`yaw_rate_filt_radps`, `ay_mps2`), so the restarts start where the
/// truth did. `None` when the known car leaves the road along these inputs: a sideslip
/// beyond 0.15 rad (8.6°, half as much again as the largest the real car's sensor read
/// anywhere in the record, 5.5°) is a spin, and no measurement looks like that.
fn synthetic(dir: &Path, truth: &[f64], w: Window, seed: u64) -> Option<(PathBuf, PathBuf)> {
    let win = w.to_string();
    let cfg = config(
        dir,
        &data_file(),
        &["validate =", "long_corner", "s_bend"],
        &[
            (
                "r = { column = \"yaw_rate_radps\" }",
                "r = { column = \"yaw_rate_filt_radps\" }",
            ),
            (
                "a_y_f = { column = \"ay_filt_mps2\" }",
                "a_y_f = { column = \"ay_mps2\" }",
            ),
            ("149.99:379.4", &win),
        ],
    );
    let prob = Problem::load(&cfg, None, &[]).unwrap();
    let run = prob.run(truth, &[w], false).unwrap();
    let wr = &run.windows[0];
    let beta = prob
        .outputs
        .iter()
        .position(|o| o.name == "beta_s")
        .unwrap();
    // A NaN is a spin too.
    if wr.predicted[beta]
        .iter()
        .any(|b| b.is_nan() || b.abs() > 0.15)
    {
        return None;
    }
    let mut rng = StdRng::seed_from_u64(seed);
    let d = &prob.data;
    let keep = [
        "delta_rw_rad",
        "vx_mps",
        "ax_mps2",
        "vy_mps",
        "yaw_rate_filt_radps",
        "ay_mps2",
    ];
    let mut cols: Vec<String> = vec![d.time_name().to_string()];
    cols.extend(keep.iter().map(|s| s.to_string()));
    cols.extend(prob.outputs.iter().map(|o| o.column.clone()));
    let (lo, _) = d.rows(w).unwrap();
    let chans: Vec<_> = keep
        .iter()
        .map(|c| d.channel(c, 1.0, 0.0, d.rows(w).unwrap()).unwrap())
        .collect();
    let mut text = cols.join(",") + "\n";
    for (i, &t) in wr.t.iter().enumerate() {
        let mut row = vec![format!("{t}")];
        row.extend(chans.iter().map(|ch| format!("{:e}", d.value(ch, lo + i))));
        for (o, out) in prob.outputs.iter().enumerate() {
            let noise = Normal::new(0.0, out.sigma / out.scale).unwrap();
            row.push(format!("{:e}", wr.predicted[o][i] + noise.sample(&mut rng)));
        }
        text.push_str(&row.join(","));
        text.push('\n');
    }
    let csv = dir.join("synthetic.csv");
    std::fs::write(&csv, text).unwrap();
    Some((cfg, csv))
}

#[test]
fn a_known_car_is_recovered_within_its_sigma() {
    let names = ["I_z", "ky_f", "ky_r", "mu_f", "mu_r", "c_y"];
    let w: Window = "336:356".parse().unwrap();
    let seeds: Vec<u64> = (0..20).collect();
    // The seeds on every core (each fit is independent); z-scores in seed order.
    let results = symdyn::codegen::build::par_map(&seeds, |&seed| {
        let dir = tempfile::tempdir().unwrap();
        let base = load(&[], &[]).unwrap();
        let mut rng = StdRng::seed_from_u64(1000 + seed);
        // The spec's car moved by up to ±20 %; a car that spins on this S-bend (a rear
        // μ well below the front one does) is drawn again.
        let (truth, (cfg, csv), draws) = (1..=20)
            .find_map(|draw| {
                let mut truth = base.params.clone();
                for n in names {
                    let j = base.info.param_names.iter().position(|p| *p == n).unwrap();
                    truth[j] *= 1.0 + rng.gen_range(-0.2..0.2);
                }
                synthetic(dir.path(), &truth, w, seed).map(|files| (truth, files, draw))
            })
            .expect("20 draws of the known car, each spinning");
        let mut prob = Problem::load(&cfg, Some(&csv), &[]).unwrap();
        // The fit starts from the unmoved car; what it does not fit is the truth's.
        prob.fit_windows = vec![w];
        prob.validate_windows.clear();
        prob.events.clear();
        prob.fitted = names
            .iter()
            .map(|n| prob.info.param_names.iter().position(|p| p == n).unwrap())
            .collect();
        prob.priors = vec![None; names.len()];
        let f = prob.fit(JacobianKind::Sensitivities).unwrap();
        assert!(f.warnings.is_empty(), "{:?}", f.warnings);
        let fitted = prob
            .fitted
            .iter()
            .enumerate()
            .map(|(c, &j)| (f.names[c].clone(), f.values[c], truth[j], f.sigma[c]))
            .collect::<Vec<_>>();
        (draws, fitted)
    });
    let (mut inside1, mut total) = (0, 0);
    let mut beyond3 = Vec::new();
    let spun: usize = results.iter().map(|(draws, _)| draws - 1).sum();
    eprintln!("{spun} known cars spun and were drawn again");
    for (seed, (_, fitted)) in seeds.iter().zip(results) {
        for (name, value, truth, sigma) in fitted {
            let z = (value - truth) / sigma;
            if z.abs() >= 3.0 {
                beyond3.push(format!("seed {seed}: {name} {z:.2}σ"));
            }
            assert!(
                z.abs() < 4.0,
                "seed {seed}: {name} = {value} but the truth is {truth} (σ {sigma}, {z:.1}σ off)"
            );
            total += 1;
            if z.abs() < 1.0 {
                inside1 += 1;
            }
        }
    }
    // Every parameter of every fit within 3σ: of 120 Gaussian draws one lands beyond
    // 3σ a quarter of the time, so one is allowed (and none beyond 4σ, above).
    assert!(beyond3.len() <= 1, "beyond 3σ: {beyond3:?}");
    eprintln!("beyond 3σ: {beyond3:?}");
    let share = inside1 as f64 / total as f64;
    eprintln!(
        "{inside1} of {total} truths inside 1σ ({:.0} %)",
        100.0 * share
    );
    // 68 % expected; over 120 draws the binomial spread is ±4 %, the bound ±13 %.
    assert!(
        (0.55..=0.81).contains(&share),
        "{share}: the σ is not honest"
    );
}

#[test]
fn bad_configs_are_named_errors() {
    let e = load(
        &[("column = \"delta_rw_rad\"", "column = \"delta_rw\"")],
        &[],
    )
    .unwrap_err();
    assert!(
        e.contains("inputs.delta")
            && e.contains("no column `delta_rw`")
            && e.contains("did you mean `delta_rw_rad`"),
        "{e}"
    );
    let e = load(&[("\"I_z\", ", "\"I_zz\", ")], &[]).unwrap_err();
    assert!(
        e.contains("fit.params: the model has no parameter `I_zz`")
            && e.contains("did you mean `I_z`"),
        "{e}"
    );
    let e = load(&[("\"379.4:667.9\"", "\"379.4:767.9\"")], &[]).unwrap_err();
    assert!(
        e.contains("fit.validate") && e.contains("window `379.4:767.9`: outside the data"),
        "{e}"
    );
    let e = load(&[("delta = {", "steer = {")], &[]).unwrap_err();
    assert!(
        e.contains("inputs.steer: the model has no input `steer`"),
        "{e}"
    );
    let e = load(&[("beta_s = {", "beta_x = {")], &[]).unwrap_err();
    assert!(
        e.contains("outputs.beta_x: the model has no output `beta_x`")
            && e.contains("did you mean"),
        "{e}"
    );
    let e = load(&[("sigma = 0.5", "sigma = 0")], &[]).unwrap_err();
    assert!(
        e.contains("outputs.a_y_filt.sigma: must be positive"),
        "{e}"
    );
    let e = load(&[("restart = 10.0", "restart = 10.0\nlanes = 3")], &[]).unwrap_err();
    assert!(e.contains("fit.lanes: 1 or 4, got 3"), "{e}");
    let e = load(&[("restart = 10.0", "restrat = 10.0")], &[]).unwrap_err();
    assert!(e.contains("restrat"), "{e}");
    // x_s only moves beta_s: without it compared, nothing depends on x_s.
    let e = load(&[], &["beta_s = {"]).unwrap_err();
    assert!(e.contains("fit.params: nothing depends on `x_s`"), "{e}");
    let e = load(&[("m = 982.0", "m = -1.0")], &[]).unwrap_err();
    assert!(e.contains("params.m: -1 is outside its bounds"), "{e}");
}

#[test]
fn parameters_the_window_cannot_tell_apart_are_named() {
    // On the straight between two corners the friction coefficients do nothing.
    let mut prob = load(&[], &[]).unwrap();
    prob.fit_windows = vec!["477:479".parse().unwrap()];
    prob.fitted = ["mu_f", "c_y", "e_y"]
        .iter()
        .map(|n| prob.info.param_names.iter().position(|p| p == n).unwrap())
        .collect();
    prob.priors = vec![None; 3];
    match prob.fit(JacobianKind::Sensitivities) {
        Ok(f) => {
            assert!(
                f.warnings
                    .iter()
                    .any(|w| w.contains("`mu_f`") || w.contains("`c_y`")),
                "{:?} {:?} {:?}",
                f.warnings,
                f.sigma,
                f.correlation
            );
        }
        Err(e) => assert!(e.contains("do not depend on `mu_"), "{e}"),
    }
}

#[test]
fn the_14dof_car_takes_measured_steer_speed_and_initial_state() {
    // Paths in a scenario's [inputs] are relative to the working directory, which cargo
    // sets to the package root (no test changes it: they share one process).
    let path = root().join("fits/stanford-250lm-14dof.toml");
    let sc = symdyn::scenario::load(path.to_str().unwrap(), &[]).unwrap();
    let o = symdyn::sim::run(&sc).unwrap();
    let data = symdyn::measured::Data::read(&data_file(), "t_s").unwrap();
    let rows = (0, data.len());
    let delta = data.channel("delta_rw_rad", 1.0, 0.0, rows).unwrap();
    let vx = data.channel("vx_mps", 1.0, 0.0, rows).unwrap();
    let r = data.channel("yaw_rate_radps", 1.0, 0.0, rows).unwrap();
    use symdyn::models::vehicle14_magic_formula as m;
    let i_s = m::Params::default().i_s;
    let tr = &o.trace;
    let mut h = 0;
    assert_eq!(tr.x[0][m::state::v_x], data.at(&vx, 336.0, &mut h));
    assert_eq!(tr.x[0][m::state::r], data.at(&r, 336.0, &mut h));
    for k in (0..tr.t.len()).step_by(37) {
        let want = i_s * data.at(&delta, 336.0 + tr.t[k], &mut h);
        assert!(
            (tr.u[k][m::input::delta_sw] - want).abs() < 1e-12,
            "t = {}",
            tr.t[k]
        );
    }
    // The speed controller follows the profile (drive and brakes) within 1.5 m/s.
    for k in 0..tr.t.len() {
        let want = data.at(&vx, 336.0 + tr.t[k], &mut h);
        let got = tr.x[k][m::state::v_x];
        assert!(
            (got - want).abs() < 1.5,
            "t = {}: v_x {got} vs {want}",
            tr.t[k]
        );
    }
    assert!(tr.u.iter().any(|u| u[m::input::T_b_fl] > 0.0), "it brakes");
    // Errors name the key.
    let bad = |set: &[(&str, &str)]| {
        let set: Vec<(String, String)> = set
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        let sc = symdyn::scenario::load(path.to_str().unwrap(), &set).unwrap();
        symdyn::sim::run(&sc).unwrap_err().to_string()
    };
    let e = bad(&[("inputs.start", "698.0")]);
    assert!(
        e.contains("key `inputs.start`") && e.contains("outside the data"),
        "{e}"
    );
    let e = bad(&[("inputs.speed.column", "vx")]);
    assert!(
        e.contains("key `inputs.speed`") && e.contains("no column `vx`"),
        "{e}"
    );
}

#[test]
fn the_f32_parameter_jacobians_agree_with_f64() {
    use symdyn::models::track_car as double;
    use symdyn_models_twins::f32::track_car as single;
    let x = [24.0, 0.5, 0.35, 8.0];
    let u = [0.05, 24.5, 1.5];
    let (p64, p32) = (double::Params::default(), single::Params::default());
    let mut s64 = [[0.0; double::N_PARAMS]; double::N_STATES];
    let mut s32 = [[0.0f32; double::N_PARAMS]; double::N_STATES];
    double::param_jacobian(0.0, &x, &u, &p64, &mut s64);
    single::param_jacobian(
        0.0,
        &x.map(|v| v as f32),
        &u.map(|v| v as f32),
        &p32,
        &mut s32,
    );
    let mut e64 = [[0.0; double::N_PARAMS]; double::N_OUTPUTS];
    let mut e32 = [[0.0f32; double::N_PARAMS]; double::N_OUTPUTS];
    double::output_param_jacobian(0.0, &x, &u, &p64, &mut e64);
    single::output_param_jacobian(
        0.0,
        &x.map(|v| v as f32),
        &u.map(|v| v as f32),
        &p32,
        &mut e32,
    );
    let pa = p64.to_array();
    let rows64: Vec<&[f64]> = s64.iter().chain(&e64).map(|r| r.as_slice()).collect();
    let rows32: Vec<&[f32]> = s32.iter().chain(&e32).map(|r| r.as_slice()).collect();
    for (i, (r64, r32)) in rows64.iter().zip(&rows32).enumerate() {
        // As ∂/∂ln p, to 1e-4 of the row's largest.
        let scale = (0..pa.len())
            .map(|j| (r64[j] * pa[j]).abs())
            .fold(0.0, f64::max);
        for j in 0..pa.len() {
            let (a, b) = (r64[j] * pa[j], f64::from(r32[j]) * pa[j]);
            assert!(
                (a - b).abs() <= 1e-4 * scale,
                "row {i}, {}: {a} vs {b}",
                double::PARAM_NAMES[j]
            );
        }
    }
}

#[test]
fn a_non_finite_residual_jacobian_is_named_by_window_time_channel_and_parameter() {
    let mut prob = load(&[], &[]).unwrap();
    let w: Window = "336:338".parse().unwrap();
    prob.fit_windows = vec![w];
    let run = prob.run(&prob.params, &[w], true).unwrap();
    let mut jac = run.jacobian.clone().unwrap();
    prob.check_finite(&run, &jac, JacobianKind::Sensitivities)
        .unwrap();
    let k = prob.fitted.len();
    let no = prob.outputs.len();
    // Sample 7 (t = 336.07 s at 100 Hz), the second output, the last fitted parameter.
    let row = 7 * no + 1;
    jac[row * k + k - 1] = f64::NAN;
    let e = prob
        .check_finite(&run, &jac, JacobianKind::Sensitivities)
        .unwrap_err();
    let name = prob.info.param_names[prob.fitted[k - 1]];
    let t = run.windows[0].t[7];
    assert!(
        e.contains(&format!("with respect to `{name}` is NaN"))
            && e.contains(&format!("fit window 336:338, t = {t} s"))
            && e.contains(&format!("channel `{}`", prob.outputs[1].column)),
        "{e}"
    );
    let mut bad = run.clone();
    bad.residuals[no] = f64::INFINITY;
    let e = prob
        .check_finite(&bad, &jac, JacobianKind::Sensitivities)
        .unwrap_err();
    assert!(
        e.contains("the residual is inf at fit window 336:338"),
        "{e}"
    );
}

#[test]
fn an_empty_cell_just_outside_a_measured_run_is_a_located_csv_error() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("m.csv");
    // 100 Hz from 0 to 8 s; the run starts at 1.005 s, between the rows of 1.00 and 1.01 s,
    // and ends at 6.005 s, so the interpolation reads the rows of 1.00 and 6.01 s too.
    let write = |blank_row: usize, col: usize| {
        let mut s = String::from("t_s,delta_rw_rad,vx_mps,vy_mps,yaw_rate_radps\n");
        for i in 0..=800 {
            let mut cells: [String; 5] = [
                format!("{}", i as f64 / 100.0),
                "0.01".into(),
                "20".into(),
                "0".into(),
                "0".into(),
            ];
            if i == blank_row {
                cells[col] = String::new();
            }
            s.push_str(&cells.join(","));
            s.push('\n');
        }
        std::fs::write(&csv, s).unwrap();
    };
    let path = root().join("fits/stanford-250lm-14dof.toml");
    let run = || {
        let set: Vec<(String, String)> = [
            ("inputs.file", csv.to_str().unwrap()),
            ("inputs.start", "1.005"),
        ]
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
        let sc = symdyn::scenario::load(path.to_str().unwrap(), &set).unwrap();
        symdyn::sim::run(&sc).map(|_| ())
    };
    // The row of 1.00 s is file line 102 (a header, then t = 0 on line 2).
    write(100, 1);
    let e = run().unwrap_err().to_string();
    assert!(
        e.contains("key `inputs.road_wheel_steer`")
            && e.contains("m.csv:102: column `delta_rw_rad`: missing"),
        "{e}"
    );
    write(100, 2);
    let e = run().unwrap_err().to_string();
    assert!(e.contains("m.csv:102: column `vx_mps`: missing"), "{e}");
    // The row after the end (6.01 s), which the last interpolation reads.
    write(601, 1);
    let e = run().unwrap_err().to_string();
    assert!(e.contains("m.csv:603: column `delta_rw_rad`"), "{e}");
    // Far outside the run, a blank cell is no error.
    write(700, 1);
    run().unwrap();
}

/// `model = "FILE.model"` (relative to the config): the spec compiled at run time fits as
/// the registry's model does, residuals and sensitivity Jacobian to the bit, and an edited
/// copy of it changes the residuals.
#[test]
fn a_spec_file_in_the_config_runs_as_its_registry_model_does() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::copy(
        root().join("model-spec/fits/track_car.model"),
        dir.path().join("my_car.model"),
    )
    .unwrap();
    let w: Window = "336:346".parse().unwrap();
    let run = |p: &Path| {
        let mut prob = Problem::load(p, None, &[]).unwrap();
        prob.restart = 6.0;
        prob.run(&prob.params, &[w], true).unwrap()
    };
    let built = config(dir.path(), &data_file(), &[], &[]);
    let want = run(&built);
    let spec = config(
        dir.path(),
        &data_file(),
        &[],
        &[("model = \"track_car\"", "model = \"my_car.model\"")],
    );
    assert!(std::fs::read_to_string(&spec)
        .unwrap()
        .contains("my_car.model"));
    let got = run(&spec);
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&got.residuals), bits(&want.residuals));
    assert_eq!(
        bits(got.jacobian.as_deref().unwrap()),
        bits(want.jacobian.as_deref().unwrap())
    );
    // An edited copy: a heavier car (m = 982 is the config's [params] value, which the
    // spec's default is not: the edit is to the rhs).
    let text = std::fs::read_to_string(dir.path().join("my_car.model")).unwrap();
    let (line, edited) = ("m * ", "1.05 * m * ");
    assert!(text.contains(line));
    std::fs::write(
        dir.path().join("my_car.model"),
        text.replacen(line, edited, 1),
    )
    .unwrap();
    let prob = Problem::load(&spec, None, &[]).unwrap();
    let changed = prob.run(&prob.params, &[w], false).unwrap();
    assert_ne!(bits(&changed.residuals), bits(&want.residuals), "{edited}");
}

#[test]
fn a_diverging_segment_is_named_with_its_time() {
    let mut prob = load(&[], &[]).unwrap();
    prob.restart = 10.0;
    let w: Window = "336:376".parse().unwrap();
    let mut run = prob.run(&prob.params, &[w], false).unwrap();
    let segs = run.segments(prob.outputs.len(), prob.restart);
    assert_eq!(segs.len(), 4, "{segs:?}");
    assert!(
        (segs[2].start - 356.0).abs() < 0.02 && segs[2].end < 366.0,
        "{:?}",
        segs[2]
    );
    // The replay as shipped follows the data: nothing diverges.
    assert!(prob.diverged(&run).is_empty(), "{:?}", prob.diverged(&run));
    // A model that spins in the third segment: its first output 50 units off there.
    let (a, b) = (segs[2].start, segs[2].end);
    let wr = &mut run.windows[0];
    for (i, t) in wr.t.clone().iter().enumerate() {
        if *t >= a && *t <= b {
            wr.predicted[0][i] += 50.0;
        }
    }
    let d = prob.diverged(&run);
    assert_eq!(d.len(), 1, "{d:?}");
    assert_eq!((d[0].segment.start, d[0].segment.end), (a, b));
    assert_eq!(d[0].channel, prob.outputs[0].column);
    assert!(d[0].rms > 49.0 && d[0].rms > 10.0 * d[0].median);
    let j = prob.segments_json(&run);
    assert_eq!(j["segments"].as_array().unwrap().len(), 4);
    assert_eq!(j["diverged"][0]["start_s"].as_f64(), Some(a));
}
