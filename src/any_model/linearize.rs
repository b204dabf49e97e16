//! `symdyn linearize MODEL`: the continuous linearisation `A, B, C, D` of any model (a
//! registry name or a spec file, `FILE.model`) at a point, from its generated Jacobians; with a step, the discrete `A_d, B_d`
//! of a runtime method (exact sensitivities, see `symdyn_runtime::discrete`); and the
//! modes of `A` (eigenvalue, natural frequency, damping ratio, the states that carry
//! each).

use nalgebra::{Complex, DMatrix, DVector};
use serde::Serialize;
use symdyn_models::ModelInfo;
use symdyn_runtime::discrete::{Discrete, DiscreteMethod, InputModel, ParamModel};
use symdyn_runtime::Method;

use crate::any_model::sized::StatesVisitor;
use crate::error::RunError;
use crate::run::point;

/// Where and how to linearise.
#[derive(Clone, Debug)]
pub struct LinearizeArgs {
    /// Model name, or a spec file (`FILE.model`).
    pub model: String,
    /// State overrides of X0.
    pub x0: Vec<(String, f64)>,
    /// Inputs (zero when not given).
    pub input: Vec<(String, f64)>,
    /// Parameter overrides.
    pub set: Vec<(String, f64)>,
    /// Step of the discrete map, if wanted.
    pub dt: Option<f64>,
    /// The method of the discrete map: euler, rk4 or backward-euler.
    pub method: Method,
}

/// One mode of `A`: an eigenvalue (a complex pair listed once, `im > 0`).
#[derive(Clone, Debug, Serialize)]
pub struct Mode {
    /// Real part [1/s].
    pub re: f64,
    /// Imaginary part [rad/s].
    pub im: f64,
    /// Natural frequency |λ|/2π \[Hz\].
    pub freq_hz: f64,
    /// Damping ratio −re/|λ| (`null` in JSON for λ = 0).
    pub zeta: Option<f64>,
    /// The states with the largest shares of the eigenvector (|v_i| / Σ|v_j|).
    pub states: Vec<(String, f64)>,
}

/// A linearisation at a point.
#[derive(Clone, Debug, Serialize)]
#[allow(non_snake_case)]
pub struct Linearization {
    /// The model.
    pub model: String,
    /// State names (rows and columns of `A`).
    pub states: Vec<String>,
    /// Input names (columns of `B`, `D`).
    pub inputs: Vec<String>,
    /// Output names (rows of `C`, `D`).
    pub outputs: Vec<String>,
    /// The point.
    pub x: Vec<f64>,
    /// The inputs at the point.
    pub u: Vec<f64>,
    /// f at the point (the affine term of the linearisation).
    pub f: Vec<f64>,
    /// The outputs at the point.
    pub y: Vec<f64>,
    /// ∂f/∂x.
    pub A: Vec<Vec<f64>>,
    /// ∂f/∂u.
    pub B: Vec<Vec<f64>>,
    /// ∂y/∂x.
    pub C: Vec<Vec<f64>>,
    /// ∂y/∂u.
    pub D: Vec<Vec<f64>>,
    /// The discrete step and method, with `--dt`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dt: Option<f64>,
    /// The discrete method's name.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub method: Option<&'static str>,
    /// ∂Φ/∂x of the step map.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub Ad: Option<Vec<Vec<f64>>>,
    /// ∂Φ/∂u of the step map.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub Bd: Option<Vec<Vec<f64>>>,
    /// The modes of `A`, by natural frequency.
    pub modes: Vec<Mode>,
}

/// How many states a mode lists.
const SHARES: usize = 3;

/// Linearises `args.model` at its point.
pub fn linearize(args: &LinearizeArgs) -> Result<Linearization, RunError> {
    lin(args).map_err(RunError::Model)
}

fn lin(args: &LinearizeArgs) -> Result<Linearization, String> {
    if let Some(h) = args.dt {
        if !(h.is_finite() && h > 0.0) {
            return Err(format!(
                "the step must be a positive number of seconds, got {h}"
            ));
        }
        if DiscreteMethod::of(args.method).is_none() {
            return Err(format!(
                "`{}` has no discrete map here; valid: euler, rk4, backward-euler",
                args.method
            ));
        }
    }
    let info = crate::any_model::spec::find(&args.model, false)?;
    let (p, x, u) = point(info, &args.set, &args.x0, &args.input)?;
    let (n, m, no) = (info.n_states(), info.n_inputs(), info.n_outputs());
    let e = |e: symdyn_models::ShapeError| e.to_string();
    let (mut am, mut bm) = (vec![0.0; n * n], vec![0.0; n * m]);
    let (mut c, mut d) = (vec![0.0; no * n], vec![0.0; no * m]);
    let (mut f, mut y) = (vec![0.0; n], vec![0.0; no]);
    (info.jacobian)(0.0, &x, &u, &p, &mut am).map_err(e)?;
    (info.input_jacobian)(0.0, &x, &u, &p, &mut bm).map_err(e)?;
    (info.output_jacobian)(0.0, &x, &u, &p, &mut c).map_err(e)?;
    (info.output_input_jacobian)(0.0, &x, &u, &p, &mut d).map_err(e)?;
    (info.rhs)(0.0, &x, &u, &p, &mut f).map_err(e)?;
    (info.outputs)(0.0, &x, &u, &p, &mut y).map_err(e)?;
    if let Some(i) = am.iter().position(|v| !v.is_finite()) {
        return Err(format!(
            "∂f/∂x is not finite at this point (d {}/dt by {}): check the state and inputs",
            info.state_names[i / n],
            info.state_names[i % n]
        ));
    }
    let (mut ad, mut bd, mut method) = (None, None, None);
    if let Some(h) = args.dt {
        if m > INPUT_COLUMNS {
            return Err(format!(
                "--dt: model `{}` has {m} inputs; the discrete map takes at most {INPUT_COLUMNS}",
                info.name
            ));
        }
        let dm = DiscreteMethod::of(args.method).ok_or("no discrete map")?;
        let step = Step {
            dm,
            h,
            p: &p,
            x: &x,
            u: &u,
        };
        let (a_d, b_d) = crate::any_model::sized::visit(info, step)??;
        ad = Some(a_d);
        bd = Some(b_d);
        method = Some(args.method.name());
    }
    let names: Vec<String> = info.state_names.iter().map(|s| s.to_string()).collect();
    let a_mat = DMatrix::from_row_slice(n, n, &am);
    Ok(Linearization {
        model: info.name.to_string(),
        modes: modes(&a_mat, &names)?,
        states: names,
        inputs: info.input_names.iter().map(|s| s.to_string()).collect(),
        outputs: info.output_names.iter().map(|s| s.to_string()).collect(),
        x,
        u,
        f,
        y,
        A: split(&am, n),
        B: split(&bm, m),
        C: split(&c, n),
        D: split(&d, m),
        dt: args.dt,
        method,
        Ad: ad,
        Bd: bd,
    })
}

/// The most inputs of a model whose discrete map `--dt` gives: `B_d` is computed as the
/// sensitivity to this many quantities held over the step (the inputs', the rest zero).
const INPUT_COLUMNS: usize = 32;

/// One step of a discrete map at a point, with its sensitivities.
struct Step<'a> {
    dm: DiscreteMethod,
    h: f64,
    p: &'a [f64],
    x: &'a [f64],
    u: &'a [f64],
}

/// A model with its parameters and inputs bound, for the runtime's discrete map: the
/// inputs are held inside it, and its "parameter" Jacobian is ∂f/∂u ([`INPUT_COLUMNS`]
/// columns), so the map's sensitivity to what is held is `B_d`.
struct Held<'a> {
    info: &'static ModelInfo,
    p: &'a [f64],
    u: &'a [f64],
}

// The slices have the model's lengths (checked by `point`): the calls cannot fail.
impl<const N: usize> InputModel<N, 0> for Held<'_> {
    fn rhs(&self, t: f64, x: &[f64; N], _: &[f64; 0], dx: &mut [f64; N]) {
        let _ = (self.info.rhs)(t, x, self.u, self.p, dx);
    }
    fn jacobian(&self, t: f64, x: &[f64; N], _: &[f64; 0], jac: &mut [[f64; N]; N]) {
        let _ = (self.info.jacobian)(t, x, self.u, self.p, jac.as_flattened_mut());
    }
    fn input_jacobian(&self, _: f64, _: &[f64; N], _: &[f64; 0], _: &mut [[f64; 0]; N]) {}
}

impl<const N: usize> ParamModel<N, 0, INPUT_COLUMNS> for Held<'_> {
    fn param_jacobian(
        &self,
        t: f64,
        x: &[f64; N],
        _: &[f64; 0],
        s: &mut [[f64; INPUT_COLUMNS]; N],
    ) {
        let m = self.u.len();
        let mut b = vec![0.0; N * m];
        let _ = (self.info.input_jacobian)(t, x, self.u, self.p, &mut b);
        for (i, row) in s.iter_mut().enumerate() {
            *row = [0.0; INPUT_COLUMNS];
            row[..m].copy_from_slice(&b[i * m..(i + 1) * m]);
        }
    }
}

impl StatesVisitor for Step<'_> {
    type Output = Result<(Vec<Vec<f64>>, Vec<Vec<f64>>), String>;

    fn visit<const N: usize>(self, info: &'static ModelInfo) -> Self::Output {
        let x: [f64; N] = self
            .x
            .try_into()
            .map_err(|_| "the point has the model's sizes".to_string())?;
        let model = Held {
            info,
            p: self.p,
            u: self.u,
        };
        let disc = Discrete::new(model, self.dm, self.h).map_err(|e| e.to_string())?;
        let mut x1 = [0.0; N];
        let mut adm = [[0.0; N]; N];
        let mut bdm = vec![[0.0; INPUT_COLUMNS]; N];
        let bdm_arr: &mut [[f64; INPUT_COLUMNS]; N] = bdm
            .as_mut_slice()
            .try_into()
            .map_err(|_| "B_d has N rows".to_string())?;
        disc.step_with_param_sensitivities(0.0, &x, &[], &mut x1, &mut adm, bdm_arr)
            .map_err(|e| e.to_string())?;
        let m = self.u.len();
        Ok((
            adm.iter().map(|r| r.to_vec()).collect(),
            bdm.iter().map(|r| r[..m].to_vec()).collect(),
        ))
    }
}

/// A row-major `r × c` slice as rows.
fn split(v: &[f64], c: usize) -> Vec<Vec<f64>> {
    if c == 0 {
        return v.iter().map(|_| Vec::new()).collect();
    }
    v.chunks(c).map(<[f64]>::to_vec).collect()
}

/// The eigenvalues of `a` with their eigenvectors' largest shares.
fn modes(a: &DMatrix<f64>, names: &[String]) -> Result<Vec<Mode>, String> {
    let n = a.nrows();
    if n == 0 {
        return Ok(Vec::new());
    }
    let m = a.clone();
    let schur = nalgebra::linalg::Schur::try_new(m.clone(), 1e-14, 100_000)
        .ok_or("the eigenvalue iteration of A did not converge")?;
    let eig = schur.complex_eigenvalues();
    let scale = m.amax().max(1.0);
    let tol = 1e-9 * scale;
    // Zero eigenvalues are the integrators (positions, heading): their eigenvectors are
    // the states nothing depends on, then (a Jordan chain) the states that feed only
    // those; inverse iteration would give the same vector for all of them.
    let mut integrators: Vec<usize> = Vec::new();
    loop {
        let next = (0..n).find(|&j| {
            !integrators.contains(&j)
                && (0..n).all(|i| a[(i, j)] == 0.0 || integrators.contains(&i))
        });
        match next {
            Some(j) => integrators.push(j),
            None => break,
        }
    }
    let mut integrators = integrators.into_iter();
    let mut out = Vec::new();
    for lambda in eig.iter() {
        let real = lambda.im.abs() <= tol;
        // A complex pair is listed once, by its upper member.
        if !real && lambda.im < 0.0 {
            continue;
        }
        let (re, im) = (lambda.re, if real { 0.0 } else { lambda.im });
        let mag = (re * re + im * im).sqrt();
        let zero = mag <= tol;
        let shares: Vec<(String, f64)> = match (zero, zero.then(|| integrators.next()).flatten()) {
            (true, Some(j)) => vec![(names[j].clone(), 1.0)],
            _ => {
                let v = eigenvector(&m, Complex::new(re, im), scale);
                let total: f64 = v.iter().map(|c| c.norm()).sum();
                let mut shares: Vec<(String, f64)> = v
                    .iter()
                    .zip(names)
                    .map(|(c, n)| (n.clone(), if total > 0.0 { c.norm() / total } else { 0.0 }))
                    .collect();
                shares.sort_by(|x, y| y.1.total_cmp(&x.1));
                shares.truncate(SHARES);
                shares
            }
        };
        out.push(Mode {
            re: if zero { 0.0 } else { re },
            im,
            freq_hz: if zero {
                0.0
            } else {
                mag / std::f64::consts::TAU
            },
            zeta: (!zero).then(|| -re / mag),
            states: shares,
        });
    }
    out.sort_by(|x, y| x.freq_hz.total_cmp(&y.freq_hz).then(x.re.total_cmp(&y.re)));
    Ok(out)
}

/// The eigenvector of `λ` by inverse iteration with a slightly shifted `λ` (the shift
/// keeps `A − μI` invertible; a few iterations converge since `λ` is already exact).
fn eigenvector(m: &DMatrix<f64>, lambda: Complex<f64>, scale: f64) -> DVector<Complex<f64>> {
    let n = m.nrows();
    let mu = lambda + Complex::new(1e-9 * scale, 1e-9 * scale);
    let shifted = DMatrix::from_fn(n, n, |i, j| {
        Complex::new(m[(i, j)], 0.0) - if i == j { mu } else { Complex::new(0.0, 0.0) }
    });
    let lu = shifted.lu();
    let mut v = DVector::from_element(n, Complex::new(1.0, 0.0));
    for _ in 0..3 {
        match lu.solve(&v) {
            Some(w) => {
                let norm = w.iter().map(|c| c.norm_sqr()).sum::<f64>().sqrt();
                if !(norm.is_finite() && norm > 0.0) {
                    break;
                }
                v = w / Complex::new(norm, 0.0);
            }
            None => break,
        }
    }
    v
}

impl Linearization {
    /// The matrices as non-zero entries by name, then the modes table.
    pub fn render_text(&self) -> String {
        let mut s = format!(
            "linearisation of {} ({} states, {} inputs, {} outputs)\n",
            self.model,
            self.states.len(),
            self.inputs.len(),
            self.outputs.len()
        );
        let point: Vec<String> = self
            .states
            .iter()
            .zip(&self.x)
            .filter(|(_, v)| **v != 0.0)
            .map(|(n, v)| format!("{n} = {v}"))
            .chain(
                self.inputs
                    .iter()
                    .zip(&self.u)
                    .filter(|(_, v)| **v != 0.0)
                    .map(|(n, v)| format!("{n} = {v}")),
            )
            .collect();
        s.push_str(&format!(
            "at: {}\n",
            if point.is_empty() {
                "X0, zero inputs".to_string()
            } else {
                format!("X0 with {}", point.join(", "))
            }
        ));
        let mat = |s: &mut String,
                   title: &str,
                   m: &[Vec<f64>],
                   rows: &[String],
                   cols: &[String],
                   row: &dyn Fn(&str) -> String| {
            s.push_str(&format!("\n{title} (non-zero entries)\n"));
            for (r, vals) in rows.iter().zip(m) {
                let entries: Vec<String> = cols
                    .iter()
                    .zip(vals)
                    .filter(|(_, v)| **v != 0.0)
                    .map(|(c, v)| format!("{c} {v:.6e}"))
                    .collect();
                if !entries.is_empty() {
                    s.push_str(&format!("  {:<16} {}\n", row(r), entries.join(", ")));
                }
            }
        };
        let der = |r: &str| format!("d/dt {r}:");
        let out = |r: &str| format!("{r}:");
        mat(
            &mut s,
            "A = ∂f/∂x",
            &self.A,
            &self.states,
            &self.states,
            &der,
        );
        mat(
            &mut s,
            "B = ∂f/∂u",
            &self.B,
            &self.states,
            &self.inputs,
            &der,
        );
        mat(
            &mut s,
            "C = ∂y/∂x",
            &self.C,
            &self.outputs,
            &self.states,
            &out,
        );
        mat(
            &mut s,
            "D = ∂y/∂u",
            &self.D,
            &self.outputs,
            &self.inputs,
            &out,
        );
        if let (Some(ad), Some(bd), Some(h), Some(method)) =
            (&self.Ad, &self.Bd, self.dt, self.method)
        {
            let next = |r: &str| format!("{r}⁺:");
            mat(
                &mut s,
                &format!("A_d = ∂Φ/∂x ({method}, h = {h} s)"),
                ad,
                &self.states,
                &self.states,
                &next,
            );
            mat(
                &mut s,
                &format!("B_d = ∂Φ/∂u ({method}, h = {h} s)"),
                bd,
                &self.states,
                &self.inputs,
                &next,
            );
        }
        s.push_str("\nmodes of A\n");
        s.push_str(&format!(
            "  {:>3}  {:>26}  {:>10}  {:>8}  {}\n",
            "#", "eigenvalue [1/s]", "freq [Hz]", "zeta", "largest shares"
        ));
        for (k, m) in self.modes.iter().enumerate() {
            let ev = if m.im > 0.0 {
                format!("{:.4} ± {:.4}i", m.re, m.im)
            } else {
                format!("{:.4}", m.re)
            };
            // −0.0000 for an undamped mode reads as a sign error.
            let zeta = m.zeta.map_or("-".to_string(), |z| {
                format!("{:.4}", if z.abs() < 5e-5 { 0.0 } else { z })
            });
            let shares: Vec<String> = m
                .states
                .iter()
                .map(|(n, v)| format!("{n} {:.0}%", v * 100.0))
                .collect();
            s.push_str(&format!(
                "  {:>3}  {:>26}  {:>10.4}  {:>8}  {}\n",
                k + 1,
                ev,
                m.freq_hz,
                zeta,
                shares.join(", ")
            ));
        }
        s
    }

    /// JSON with the keys `states`, `inputs`, `outputs`, `A`, `B`, `C`, `D`, `Ad`, `Bd`
    /// (with a step), `modes`.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("plain data serialises")
    }
}
