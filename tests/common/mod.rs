//! Shared checks of generated code against independent references: the IR interpreter
//! (values) and central finite differences of the generated `rhs` (Jacobians).

#![allow(dead_code)]

use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use symdyn::codegen::ir::{Id, Node, Op1, Op2};
use symdyn::codegen::{compile_file, CompileOptions, Model};
use symdyn::models::ModelInfo;

/// The workspace root.
pub fn root() -> std::path::PathBuf {
    std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Every `*.model` under `dir` (recursively), sorted.
pub fn specs(dir: &std::path::Path) -> Vec<std::path::PathBuf> {
    fn walk(dir: &std::path::Path, out: &mut Vec<std::path::PathBuf>) {
        for e in std::fs::read_dir(dir).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(&p, out);
            } else if p.extension().is_some_and(|x| x == "model") {
                out.push(p);
            }
        }
    }
    let mut out = Vec::new();
    walk(dir, &mut out);
    out.sort();
    out
}

/// Compiles a spec relative to the workspace root; panics with the diagnostics.
pub fn compile(rel: &str) -> Model {
    match compile_file(&root().join(rel), &CompileOptions::default()) {
        Ok(c) => c.model.expect("the spec holds a model"),
        Err(e) => panic!("{rel} does not compile:\n{e}"),
    }
}

fn close(a: f64, b: f64, rel: f64, scale: f64) -> bool {
    if a == b || (a.is_nan() && b.is_nan()) {
        return true;
    }
    (a - b).abs() <= rel * a.abs().max(b.abs()).max(scale)
}

/// A random point: states and inputs in `[-range, range]`, parameters at their default
/// times a factor in [0.8, 1.2].
pub struct Point {
    pub t: f64,
    pub x: Vec<f64>,
    pub u: Vec<f64>,
    pub p: Vec<f64>,
}

/// What a derivative is taken with respect to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Wrt {
    State,
    Input,
    Param,
}

impl Wrt {
    fn letter(self) -> &'static str {
        match self {
            Wrt::State => "x",
            Wrt::Input => "u",
            Wrt::Param => "p",
        }
    }
}

impl Point {
    /// `(x, u, p)` with component `j` of x (u, p) set to `v`.
    pub fn moved(&self, j: usize, wrt: Wrt, v: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let (mut x, mut u, mut p) = (self.x.clone(), self.u.clone(), self.p.clone());
        match wrt {
            Wrt::State => x[j] = v,
            Wrt::Input => u[j] = v,
            Wrt::Param => p[j] = v,
        }
        (x, u, p)
    }

    /// Component `j` of x (u, p).
    pub fn at(&self, j: usize, wrt: Wrt) -> f64 {
        match wrt {
            Wrt::State => self.x[j],
            Wrt::Input => self.u[j],
            Wrt::Param => self.p[j],
        }
    }
}

pub fn point(rng: &mut StdRng, info: &ModelInfo, range: f64) -> Point {
    Point {
        t: rng.gen_range(0.0..10.0),
        x: (0..info.n_states())
            .map(|_| rng.gen_range(-range..range))
            .collect(),
        u: (0..info.n_inputs())
            .map(|_| rng.gen_range(-range..range))
            .collect(),
        p: info
            .param_defaults
            .iter()
            .map(|v| v * rng.gen_range(0.8..1.2))
            .collect(),
    }
}

/// Evaluates `rhs` (or the outputs) with component `j` of x (or u) set to `v`.
fn eval_at(info: &ModelInfo, pt: &Point, j: usize, wrt: Wrt, outputs: bool, v: f64) -> Vec<f64> {
    let (x, u, p) = pt.moved(j, wrt, v);
    let mut f = vec![
        0.0;
        if outputs {
            info.n_outputs()
        } else {
            info.n_states()
        }
    ];
    if outputs {
        (info.outputs)(pt.t, &x, &u, &p, &mut f).unwrap();
    } else {
        (info.rhs)(pt.t, &x, &u, &p, &mut f).unwrap();
    }
    f
}

/// One column of finite differences of the generated `rhs` (the outputs, when
/// `outputs`) w.r.t. component `j` of x (u, when `wrt_input`): Richardson-extrapolated
/// central differences of steps `h` and `h/2` (error O(h⁴)), and per entry the size of
/// their own error, estimated from the data: the two differences' disagreement (their
/// truncation and rounding, which cancellation inside `f` can make much larger than the
/// ulps of |f|) plus a few ulps of |f| over the step.
pub struct FdColumn {
    /// The extrapolated derivative.
    pub d: Vec<f64>,
    /// How far from the true derivative `d` may be.
    pub err: Vec<f64>,
    /// The step `h` (the stencil spans base ± h).
    pub h: f64,
}

pub fn fd(info: &ModelInfo, pt: &Point, j: usize, wrt: Wrt, outputs: bool) -> FdColumn {
    let base = pt.at(j, wrt);
    let h = 1e-4 * base.abs().max(1.0);
    let central = |h: f64| {
        let (fp, fm) = (
            eval_at(info, pt, j, wrt, outputs, base + h),
            eval_at(info, pt, j, wrt, outputs, base - h),
        );
        // The step actually taken, after rounding of base ± h.
        let h2 = (base + h) - (base - h);
        let d: Vec<f64> = fp.iter().zip(&fm).map(|(a, b)| (a - b) / h2).collect();
        let ulps: Vec<f64> = fp
            .iter()
            .zip(&fm)
            .map(|(a, b)| 8.0 * f64::EPSILON * a.abs().max(b.abs()) / h2)
            .collect();
        (d, ulps)
    };
    let (d1, _) = central(h);
    let (d2, ulps) = central(0.5 * h);
    let d: Vec<f64> = d1
        .iter()
        .zip(&d2)
        .map(|(a, b)| (4.0 * b - a) / 3.0)
        .collect();
    // Truncation (from the two step sizes) plus rounding: the Richardson combination
    // carries about 1.5 times the rounding of one difference, and a long sum's values
    // more than the 8 ulp assumed above, hence 4 of them.
    let err = d1
        .iter()
        .zip(&d2)
        .zip(&ulps)
        .map(|((a, b), u)| 2.0 * (a - b).abs() + 4.0 * u)
        .collect();
    FdColumn { d, err, h }
}

/// The places where the function of `roots` is not smooth, as listed by its IR: the
/// conditions of selects, the arguments of `abs` and `signum`, both sides of `min` and
/// `max`, and `atan2` (its branch cut: y = 0 with x < 0). A difference stencil across
/// one of them does not measure the derivative.
pub struct Kinks {
    ids: Vec<Id>,
    tests: Vec<Kink>,
}

enum Kink {
    /// The sign of node `k` (a condition: 0 or 1).
    Sign(usize),
    /// The sign of node `a` minus node `b`.
    Diff(usize, usize),
    /// atan2(y = node `y`, x = node `x`): the sign of y, where x < 0.
    Cut(usize, usize),
}

impl Kinks {
    pub fn of(model: &Model, roots: &[Id]) -> Kinks {
        let g = &model.graph;
        let (mut ids, mut tests) = (Vec::new(), Vec::new());
        let slot = |id: Id, ids: &mut Vec<Id>| {
            ids.push(id);
            ids.len() - 1
        };
        for id in g.reachable(roots) {
            match g.node(id) {
                Node::Select(c, _, _) => {
                    let k = slot(c, &mut ids);
                    tests.push(Kink::Sign(k));
                }
                Node::Un(Op1::Abs | Op1::Signum, a) => {
                    let k = slot(a, &mut ids);
                    tests.push(Kink::Sign(k));
                }
                Node::Bin(Op2::Min | Op2::Max, a, b) => {
                    let (a, b) = (slot(a, &mut ids), slot(b, &mut ids));
                    tests.push(Kink::Diff(a, b));
                }
                Node::Bin(Op2::Atan2, y, x) => {
                    let (y, x) = (slot(y, &mut ids), slot(x, &mut ids));
                    tests.push(Kink::Cut(y, x));
                }
                _ => {}
            }
        }
        Kinks { ids, tests }
    }

    /// Whether moving component `j` of x (u, p) from `lo` through the point to `hi`
    /// crosses a kink.
    pub fn crossed(&self, model: &Model, pt: &Point, j: usize, wrt: Wrt, lo: f64, hi: f64) -> bool {
        let at = |v: f64| {
            let (x, u, p) = pt.moved(j, wrt, v);
            model.eval(&self.ids, pt.t, &x, &u, &p)
        };
        let base = pt.at(j, wrt);
        let ends = [at(lo), at(base), at(hi)];
        let sign = |v: f64| {
            if v > 0.0 {
                1
            } else if v < 0.0 {
                -1
            } else {
                0
            }
        };
        self.tests.iter().any(|t| {
            let s: Vec<i32> = ends
                .iter()
                .map(|e| match *t {
                    Kink::Sign(k) => sign(e[k]),
                    Kink::Diff(a, b) => sign(e[a] - e[b]),
                    Kink::Cut(y, x) => {
                        if e[x] < 0.0 {
                            sign(e[y])
                        } else {
                            2
                        }
                    }
                })
                .collect();
            s.windows(2).any(|w| w[0] != w[1])
        })
    }
}

/// Checks one generated model against its IR at `points` random points:
/// `rhs` and `outputs` vs the interpreter (relative 1e-12), `jacobian` and
/// every Jacobian vs finite differences, entry by entry (relative 1e-6 plus the
/// differences' own error estimate), sparse vs dense. A column is skipped only where
/// its stencil crosses a kink the IR lists ([`Kinks`]), and at most one in five may be.
pub fn check_model(info: &ModelInfo, model: &Model, points: usize, range: f64, seed: u64) {
    let (n, m) = (info.n_states(), info.n_inputs());
    assert_eq!(model.states.len(), n);
    assert_eq!(model.jac.len(), info.jac_pattern.len());
    let mut rng = StdRng::seed_from_u64(seed);
    let kinks = [
        Kinks::of(model, &model.rhs),
        Kinks::of(model, &model.output_ids),
    ];
    let (mut columns_checked, mut columns_skipped) = (0usize, 0usize);
    for at in 0..points {
        let pt = point(&mut rng, info, range);
        let mut dx = vec![0.0; n];
        (info.rhs)(pt.t, &pt.x, &pt.u, &pt.p, &mut dx).unwrap();
        if dx.iter().any(|v| !v.is_finite()) {
            panic!("{}: non-finite rhs {dx:?} at x = {:?}", info.name, pt.x);
        }
        // Generated code equals the interpretation of the IR it was emitted from...
        let oracle = model.eval_artifact(symdyn::codegen::Artifact::Rhs, pt.t, &pt.x, &pt.u, &pt.p);
        let unsimplified = model.eval(&model.rhs, pt.t, &pt.x, &pt.u, &pt.p);
        for i in 0..n {
            assert!(
                close(dx[i], oracle[i], 1e-12, 1e-300),
                "{}: rhs[{i}] = {} but the IR gives {} at x = {:?}",
                info.name,
                dx[i],
                oracle[i],
                pt.x
            );
            // ...and simplification changed it by rounding only.
            assert!(
                close(dx[i], unsimplified[i], 1e-9, 1.0),
                "{}: simplified rhs[{i}] = {} but the spec gives {} at x = {:?}",
                info.name,
                dx[i],
                unsimplified[i],
                pt.x
            );
        }
        let mut y = vec![0.0; info.n_outputs()];
        (info.outputs)(pt.t, &pt.x, &pt.u, &pt.p, &mut y).unwrap();
        let oy = model.eval_artifact(
            symdyn::codegen::Artifact::Outputs,
            pt.t,
            &pt.x,
            &pt.u,
            &pt.p,
        );
        for i in 0..y.len() {
            assert!(
                close(y[i], oy[i], 1e-12, 1e-300),
                "{}: output {} = {} but the IR gives {}",
                info.name,
                info.output_names[i],
                y[i],
                oy[i]
            );
        }
        let mut jac = vec![0.0; n * n];
        (info.jacobian)(pt.t, &pt.x, &pt.u, &pt.p, &mut jac).unwrap();
        let mut vals = vec![0.0; info.jac_pattern.len()];
        (info.jacobian_sparse)(pt.t, &pt.x, &pt.u, &pt.p, &mut vals).unwrap();
        let mut b = vec![0.0; n * m];
        (info.input_jacobian)(pt.t, &pt.x, &pt.u, &pt.p, &mut b).unwrap();
        // Sparse equals dense; entries outside the pattern are exactly zero.
        let mut dense_from_sparse = vec![0.0; n * n];
        for (k, &(i, j)) in info.jac_pattern.iter().enumerate() {
            dense_from_sparse[i * n + j] = vals[k];
        }
        for k in 0..n * n {
            assert_eq!(
                jac[k].to_bits(),
                dense_from_sparse[k].to_bits(),
                "{}: sparse and dense Jacobians differ at ({}, {})",
                info.name,
                k / n,
                k % n
            );
        }
        // The fused functions equal the interpretation of their own (fused) artifact.
        let (mut dx2, mut jac2, mut dx3) = (vec![0.0; n], vec![0.0; n * n], vec![0.0; n]);
        let mut vals2 = vec![0.0; vals.len()];
        (info.rhs_and_jacobian)(pt.t, &pt.x, &pt.u, &pt.p, &mut dx2, &mut jac2).unwrap();
        (info.rhs_and_jacobian_sparse)(pt.t, &pt.x, &pt.u, &pt.p, &mut dx3, &mut vals2).unwrap();
        let fused = model.eval_artifact(
            symdyn::codegen::Artifact::RhsAndJacobian,
            pt.t,
            &pt.x,
            &pt.u,
            &pt.p,
        );
        let jac_scale = vals.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let bits = |v: &[f64]| v.iter().map(|f| f.to_bits()).collect::<Vec<_>>();
        assert_eq!(
            bits(&dx2),
            bits(&dx3),
            "{}: the two fused functions differ",
            info.name
        );
        let mut fused_jac = vec![0.0; n * n];
        for (k, &(i, j)) in info.jac_pattern.iter().enumerate() {
            fused_jac[i * n + j] = fused[n + k];
            assert!(
                close(vals2[k], fused[n + k], 1e-12, 1e-300),
                "{}: fused vals[{k}]",
                info.name
            );
            assert!(
                // Entries that cancel to ~0 differ by rounding relative to the Jacobian's
                // scale, not their own.
                close(vals2[k], vals[k], 1e-9, 1e-6 * jac_scale.max(1.0)),
                "{}: fused vals[{k}] = {} vs jacobian_sparse {}",
                info.name,
                vals2[k],
                vals[k]
            );
        }
        for i in 0..n {
            assert!(
                close(dx2[i], fused[i], 1e-12, 1e-300),
                "{}: fused dx[{i}]",
                info.name
            );
            assert!(
                close(dx2[i], dx[i], 1e-9, 1.0),
                "{}: fused dx[{i}] vs rhs",
                info.name
            );
        }
        for k in 0..n * n {
            assert!(
                close(jac2[k], fused_jac[k], 1e-12, 1e-300),
                "{}: fused dense vs sparse",
                info.name
            );
        }
        let ny = info.n_outputs();
        let mut c = vec![0.0; ny * n];
        (info.output_jacobian)(pt.t, &pt.x, &pt.u, &pt.p, &mut c).unwrap();
        let mut d = vec![0.0; ny * m];
        (info.output_input_jacobian)(pt.t, &pt.x, &pt.u, &pt.p, &mut d).unwrap();
        // Entries outside the patterns are exactly zero.
        for (pattern, mat, cols, what) in [
            (info.input_jac_pattern, &b, m, "input_jacobian"),
            (info.output_jac_pattern, &c, n, "output_jacobian"),
            (
                info.output_input_jac_pattern,
                &d,
                m,
                "output_input_jacobian",
            ),
        ] {
            for (k, v) in mat.iter().enumerate() {
                if *v != 0.0 {
                    assert!(
                        pattern.contains(&(k / cols, k % cols)),
                        "{}: {what} ({}, {}) = {v} is outside its pattern",
                        info.name,
                        k / cols,
                        k % cols
                    );
                }
            }
        }
        let kinks_rhs = &kinks[0];
        let kinks_out = &kinks[1];
        let np = info.n_params();
        let (mut sp, mut ep) = (vec![0.0; n * np], vec![0.0; ny * np]);
        let mut matrices = vec![
            (Wrt::State, false, n, n, &jac),
            (Wrt::Input, false, m, n, &b),
            (Wrt::State, true, n, ny, &c),
            (Wrt::Input, true, m, ny, &d),
        ];
        // The parameter columns at the first point only: a car has 80 parameters, and
        // their differences at every point would triple the test's time.
        if let Some(pj) = info.param_jacobians.as_ref().filter(|_| at == 0) {
            (pj.param_jacobian)(pt.t, &pt.x, &pt.u, &pt.p, &mut sp).unwrap();
            (pj.output_param_jacobian)(pt.t, &pt.x, &pt.u, &pt.p, &mut ep).unwrap();
            for (pattern, mat, rows, what) in [
                (pj.pattern, &sp, n, "param_jacobian"),
                (pj.output_pattern, &ep, ny, "output_param_jacobian"),
            ] {
                assert_eq!(mat.len(), rows * np);
                for (k, v) in mat.iter().enumerate() {
                    if *v != 0.0 {
                        assert!(
                            pattern.contains(&(k / np, k % np)),
                            "{}: {what} ({}, {}) = {v} is outside its pattern",
                            info.name,
                            k / np,
                            k % np
                        );
                    }
                }
            }
            matrices.push((Wrt::Param, false, np, n, &sp));
            matrices.push((Wrt::Param, true, np, ny, &ep));
        }
        for (wrt, outputs, cols, rows, mat) in matrices {
            for j in 0..cols {
                let col = fd(info, &pt, j, wrt, outputs);
                let base = pt.at(j, wrt);
                let k = if outputs { kinks_out } else { kinks_rhs };
                if k.crossed(model, &pt, j, wrt, base - col.h, base + col.h) {
                    columns_skipped += 1;
                    continue;
                }
                columns_checked += 1;
                for i in 0..rows {
                    let a = mat[i * cols + j];
                    // Terms that cancel analytically (t_f/2 (F_fl - F_fr) in a roll
                    // equation) leave rounding of the size of the terms, not of the
                    // result: entries below 1e-9 of the row's largest are zero at the
                    // differences' resolution.
                    // Parameters span orders of magnitude (a mass of 1400 kg, a
                    // height of 0.5 m), so their columns are compared as ∂/∂ln p.
                    let unit = |c: usize| match wrt {
                        Wrt::Param => pt.p[c].abs().max(1e-300),
                        _ => 1.0,
                    };
                    let row = (0..cols)
                        .map(|c| mat[i * cols + c].abs() * unit(c))
                        .fold(0.0, f64::max)
                        / unit(j);
                    let bound =
                        1e-6 * a.abs().max(col.d[i].abs()) + col.err[i] + 1e-9 * row + 1e-12;
                    assert!(
                        (a - col.d[i]).abs() <= bound,
                        "{}: d {}[{i}] / d {}[{j}] = {a:e} but finite differences give {:e} (within {:e}) at t = {}, x = {:?}, u = {:?}",
                        info.name,
                        if outputs { "y" } else { "rhs" },
                        wrt.letter(),
                        col.d[i],
                        bound,
                        pt.t,
                        pt.x,
                        pt.u
                    );
                }
            }
        }
    }
    // Only columns whose stencil crosses a listed kink are skipped; they must stay rare,
    // or the check would say little.
    assert!(
        columns_skipped * 4 <= columns_checked,
        "{}: {columns_skipped} columns crossed a kink, {columns_checked} were checked",
        info.name
    );
}
