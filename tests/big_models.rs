//! Big models: a chain of N coupled quarter cars, written as a spec by [`chain`] (what a
//! tool that writes specs produces), compiled, emitted, and solved stiffly.
//!
//! Neighbouring bodies are coupled by springs and neighbouring wheels by stiff dampers
//! (eigenvalues down to about -2e4 1/s against body modes near 1 Hz), so an explicit
//! method would need tiny steps. A road step of height `H` under every wheel moves the
//! whole chain to `z_s = z_u = H` (every spring and damper relaxed): a closed form to
//! check the solution against.

use std::path::Path;

use symdyn::codegen::emit::{standalone_in, Lang};
use symdyn::codegen::{compile_source, Artifact, CompileOptions, EmitOptions, Model};
use symdyn::runtime::{Integrator, JacobianSource, Radau5, Rosenbrock, System, Tolerances};

const H: f64 = 0.02;

/// The spec of a chain of `n` quarter cars.
pub fn chain(n: usize) -> String {
    let mut s = format!(
        "/// {n} quarter cars in a row.\nmodel chain{n} {{\n    \
         param m_s = 385.8 [kg] in (0, inf);\n    param m_u = 80.0 [kg] in (0, inf);\n    \
         param k_s = 35000.0 [N/m] in (0, inf);\n    param c_s = 2500.0 [N*s/m] in [0, inf);\n    \
         param k_t = 200000.0 [N/m] in (0, inf);\n    param k_c = 20000.0 [N/m] in [0, inf);\n    \
         param c_b = 200000.0 [N*s/m] in [0, inf);\n    input z_r [m];\n"
    );
    for i in 0..n {
        s.push_str(&format!(
            "    state z_s_{i} = 0.0 [m];\n    state dz_s_{i} = 0.0 [m/s];\n    \
             state z_u_{i} = 0.0 [m];\n    state dz_u_{i} = 0.0 [m/s];\n"
        ));
    }
    for i in 0..n {
        let mut coupling = String::from("0.0[N]");
        let mut bushing = String::from("0.0[N]");
        for j in [i.wrapping_sub(1), i + 1] {
            if j < n {
                coupling.push_str(&format!(" + k_c * (z_s_{j} - z_s_{i})"));
                bushing.push_str(&format!(" + c_b * (dz_u_{j} - dz_u_{i})"));
            }
        }
        s.push_str(&format!(
            "    let f_s_{i} = -k_s * (z_s_{i} - z_u_{i}) - c_s * (dz_s_{i} - dz_u_{i});\n    \
             der z_s_{i} = dz_s_{i};\n    der dz_s_{i} = (f_s_{i} + {coupling}) / m_s;\n    \
             der z_u_{i} = dz_u_{i};\n    \
             der dz_u_{i} = (k_t * (z_r - z_u_{i}) - f_s_{i} + {bushing}) / m_u;\n"
        ));
    }
    s.push_str("    output z_s_mean = (0.0[m]");
    for i in 0..n {
        s.push_str(&format!(" + z_s_{i}"));
    }
    s.push_str(&format!(") / {n}.0;\n}}\n"));
    s
}

fn compile(n: usize) -> Model {
    let text = chain(n);
    let c = compile_source(Path::new("chain.model"), &text, &CompileOptions::default())
        .unwrap_or_else(|e| panic!("chain{n}: {e}"));
    c.model.expect("a model")
}

/// A compiled chain run by the IR interpreter (the test cannot compile Rust): rhs and
/// the sparse Jacobian from the emitted artifact, scattered into the dense one.
struct Interp<'m> {
    m: &'m Model,
    u: [f64; 1],
    p: Vec<f64>,
}

impl<const N: usize> System<N> for Interp<'_> {
    fn rhs(&mut self, t: f64, x: &[f64; N], dx: &mut [f64; N]) {
        let v = self.m.eval_artifact(Artifact::Rhs, t, x, &self.u, &self.p);
        dx.copy_from_slice(&v);
    }

    fn jacobian(&mut self, t: f64, x: &[f64; N], jac: &mut [[f64; N]; N]) -> bool {
        let v = self
            .m
            .eval_artifact(Artifact::RhsAndJacobian, t, x, &self.u, &self.p);
        for row in jac.iter_mut() {
            row.fill(0.0);
        }
        for (k, &(i, j, _)) in self.m.jac.iter().enumerate() {
            jac[i][j] = v[N + k];
        }
        true
    }
}

/// Runs `integ` to `t_end` after the road step; the state there.
fn solve<const N: usize, I: Integrator<N>>(m: &Model, integ: &mut I, t_end: f64) -> [f64; N] {
    let mut sys = Interp {
        m,
        u: [H],
        p: m.params.iter().map(|v| v.value).collect(),
    };
    let (mut t, mut x) = (0.0, [0.0; N]);
    while t < t_end {
        integ
            .step(&mut sys, &mut t, &mut x, t_end)
            .expect("the stiff chain solves");
    }
    x
}

/// The largest distance of any position from `H` and of any velocity from 0.
fn off_equilibrium(x: &[f64]) -> f64 {
    x.iter()
        .enumerate()
        .map(|(i, v)| if i % 2 == 0 { (v - H).abs() } else { v.abs() })
        .fold(0.0, f64::max)
}

#[test]
fn chains_of_10_and_100_cars_compile_and_emit() {
    for n in [10, 100] {
        let m = compile(n);
        assert_eq!(m.states.len(), 4 * n);
        // Each car's own 10 entries, plus 2 per neighbour pair in each coupled row.
        assert_eq!(m.jac.len(), 10 * n + 4 * (n - 1));
        for lang in [Lang::Rust, Lang::C] {
            let code = standalone_in(lang, &m, &EmitOptions::default());
            assert!(code.contains(&format!("dz_u_{}", n - 1)), "{lang:?}");
        }
    }
}

/// The 400-state chain (N = 100) with Radau5 and Rosenbrock through the stiff start of
/// the road step (the wheels' bushings): no stack overflow (their N×N workspaces are on
/// the heap), and the two methods agree.
#[test]
fn a_400_state_chain_is_solved_by_radau5_and_rosenbrock_alike() {
    let m = compile(100);
    let tol = Tolerances::uniform(1e-7, 1e-10);
    let t_end = 0.004;
    let a = solve::<400, _>(&m, &mut Radau5::new(tol, JacobianSource::Analytic), t_end);
    let b = solve::<400, _>(
        &m,
        &mut Rosenbrock::new(tol, JacobianSource::Analytic),
        t_end,
    );
    let scale = a.iter().fold(0.0f64, |s, v| s.max(v.abs()));
    assert!(scale > 0.1 * H, "the wheels have moved: {scale}");
    let diff = a
        .iter()
        .zip(&b)
        .fold(0.0f64, |d, (p, q)| d.max((p - q).abs()));
    assert!(diff <= 1e-4 * scale, "{diff} vs {scale}");
}

/// And both settle at the closed-form equilibrium (12 s, ~1,700 factorisations of
/// 400×400 matrices: cheap because the LU works within the chain's band).
#[test]
fn a_400_state_chain_settles_with_radau5_and_rosenbrock() {
    let m = compile(100);
    let tol = Tolerances::uniform(1e-6, 1e-9);
    let mut radau = Radau5::<400>::new(tol, JacobianSource::Analytic);
    let e = off_equilibrium(&solve::<400, _>(&m, &mut radau, 12.0));
    assert!(e < 1e-5, "Radau5: {e}");
    let mut ros = Rosenbrock::<400>::new(tol, JacobianSource::Analytic);
    let e = off_equilibrium(&solve::<400, _>(&m, &mut ros, 12.0));
    assert!(e < 1e-5, "Rosenbrock: {e}");
    eprintln!("radau5 {}\nrosenbrock {}", radau.stats(), ros.stats());
}

/// The C header of a 120-state chain in chunks of 200 statements (the layout of big
/// models: chunk functions, work array, a cleared-by-loop dense Jacobian and its
/// table-driven scatter), compiled by gcc with every warning an error, computes what the
/// IR interpreter computes: rhs, the dense Jacobian (zeros included) and rhs_and_jacobian.
#[test]
fn a_chunked_c_header_of_a_chain_equals_the_interpreter() {
    const N: usize = 120;
    let m = compile(N / 4);
    let opts = EmitOptions {
        chunk: Some(200),
        ..Default::default()
    };
    let header = standalone_in(Lang::C, &m, &opts);
    assert!(header.contains("_chunk_3("), "chunked");
    assert!(
        header.contains("static const long at["),
        "a table-driven scatter"
    );
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("chain.h"), &header).unwrap();
    let x: Vec<f64> = (0..N).map(|i| 0.01 * ((i * 7 % 11) as f64 - 5.0)).collect();
    let xs: Vec<String> = x.iter().map(|v| format!("{v:e}")).collect();
    let main = format!(
        "#include <stdio.h>\n#include \"chain.h\"\n\
         static double jac[{N} * {N}], jac2[{N} * {N}];\n\
         int main(void) {{\n\
         const double x[{N}] = {{{}}};\n\
         const double u[1] = {{{H:e}}};\n\
         double dx[{N}], dx2[{N}];\n\
         int i;\n\
         chain{n}_params p;\n\
         chain{n}_params_default(&p);\n\
         for (i = 0; i < {N} * {N}; ++i) jac[i] = jac2[i] = 7.0;\n\
         chain{n}_rhs(0.0, x, u, &p, dx);\n\
         chain{n}_jacobian(0.0, x, u, &p, jac);\n\
         chain{n}_rhs_and_jacobian(0.0, x, u, &p, dx2, jac2);\n\
         for (i = 0; i < {N}; ++i) printf(\"%.17g %.17g\\n\", dx[i], dx2[i]);\n\
         for (i = 0; i < {N} * {N}; ++i) printf(\"%.17g %.17g\\n\", jac[i], jac2[i]);\n\
         return 0;\n}}\n",
        xs.join(", "),
        n = N / 4,
    );
    std::fs::write(dir.path().join("main.c"), main).unwrap();
    let exe = dir.path().join("main");
    let cc = std::process::Command::new("gcc")
        .args([
            "-std=c99",
            "-O1",
            "-Wall",
            "-Wextra",
            "-Wpedantic",
            "-Werror",
            "-o",
        ])
        .arg(&exe)
        .arg(dir.path().join("main.c"))
        .arg("-lm")
        .output()
        .expect("gcc runs");
    assert!(
        cc.status.success(),
        "{}",
        String::from_utf8_lossy(&cc.stderr)
    );
    let run = std::process::Command::new(&exe).output().unwrap();
    assert!(run.status.success());
    let out = String::from_utf8(run.stdout).unwrap();
    let c: Vec<(f64, f64)> = out
        .lines()
        .map(|l| {
            let mut w = l.split(' ').map(|v| v.parse::<f64>().unwrap());
            (w.next().unwrap(), w.next().unwrap())
        })
        .collect();
    assert_eq!(c.len(), N + N * N);
    let mut sys = Interp {
        m: &m,
        u: [H],
        p: m.params.iter().map(|v| v.value).collect(),
    };
    let xa: [f64; N] = x.try_into().unwrap();
    let mut dx = [0.0; N];
    sys.rhs(0.0, &xa, &mut dx);
    let mut jac = vec![[0.0; N]; N];
    let jac: &mut [[f64; N]; N] = (&mut jac[..]).try_into().unwrap();
    assert!(sys.jacobian(0.0, &xa, jac));
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * a.abs().max(b.abs()).max(1.0);
    for i in 0..N {
        assert!(
            close(c[i].0, dx[i]) && c[i].1 == c[i].0,
            "dx[{i}]: C {:?} vs {}",
            c[i],
            dx[i]
        );
    }
    for i in 0..N {
        for j in 0..N {
            let (a, b) = c[N + i * N + j];
            assert!(
                close(a, jac[i][j]) && a == b,
                "jac[{i}][{j}]: C {a}, {b} vs {}",
                jac[i][j]
            );
        }
    }
}
