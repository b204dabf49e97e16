//! `symdyn._native`: the compiled half of the Python package.
//!
//! Thin: every number comes from the symdyn library (the generated models through
//! `symdyn_models::ModelInfo`, the runtime integrators, scenarios and sweeps), so Python
//! gets what the CLI computes, to the bit. Arrays come in as numpy views (no copy when
//! C-contiguous) and go out as numpy arrays that own the Rust buffers; the GIL is
//! released around native work, except while a Python input callable is integrated.

use std::cell::RefCell;

use numpy::ndarray::{ArrayD, IxDyn};
use numpy::{IntoPyArray, PyArrayDyn, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use rayon::prelude::*;
use symdyn::any_model::sized::{InfoSystem, StatesVisitor};
use symdyn::models::{ModelInfo, ModelVisitor, SliceFn, TypedModel, MODELS};
use symdyn::runtime::{
    simulate as integrate, AnyIntegrator, JacobianSource, Method, MethodSpec, Output,
};
use symdyn::scenario::Overrides;
use symdyn::sweep::{Axis, Grid};

fn value_error(msg: impl Into<String>) -> PyErr {
    PyValueError::new_err(msg.into())
}

/// The integrator of `simulate` and `simulate_batch`: the method by name, its default
/// tolerances unless given (atol 1e-9 for the adaptive ones), checked.
fn method_spec(
    integrator: &str,
    dt: Option<f64>,
    rtol: Option<f64>,
    atol: Option<f64>,
) -> PyResult<MethodSpec> {
    let method: Method = integrator
        .parse()
        .map_err(|e: symdyn::runtime::UnknownMethod| value_error(e.to_string()))?;
    let (rt, at) = method.default_tolerances();
    let spec = MethodSpec {
        method,
        dt,
        rtol: rtol.unwrap_or(rt),
        atol: atol.unwrap_or(if method.is_monitored() { at } else { 1e-9 }),
        jacobian: JacobianSource::Analytic,
    };
    spec.validate().map_err(|e| value_error(e.to_string()))?;
    Ok(spec)
}

/// A run's end time: a positive number of seconds.
fn check_t_end(t_end: f64) -> PyResult<()> {
    if !(t_end.is_finite() && t_end > 0.0) {
        return Err(value_error(format!(
            "t_end must be a positive number of seconds, got {t_end}"
        )));
    }
    Ok(())
}

/// The names of the generated models.
#[pyfunction]
fn models() -> Vec<&'static str> {
    MODELS.iter().map(|m| m.name).collect()
}

/// A generated model of model-spec/, by name.
#[pyclass(frozen, module = "symdyn._native")]
struct Model {
    info: &'static ModelInfo,
}

/// A batch argument: `rows` rows of `width`, or one row for every case (`rows` = 1).
struct Batch {
    data: Vec<f64>,
    rows: usize,
}

/// `x`, `u` or `p` as one row (shape `(width,)`) or `k` rows (shape `(k, width)`).
fn batch(a: &PyReadonlyArrayDyn<'_, f64>, width: usize, what: &str) -> PyResult<Batch> {
    let shape = a.shape().to_vec();
    let rows = match shape.as_slice() {
        [w] if *w == width => 1,
        [k, w] if *w == width => *k,
        _ => {
            return Err(value_error(format!(
                "{what} has shape {shape:?}, expected ({width},) or (k, {width})"
            )))
        }
    };
    // Zero-copy when C-contiguous; a strided view is copied once.
    let data = match a.as_slice() {
        Ok(s) => s.to_vec(),
        Err(_) => a.as_array().iter().copied().collect(),
    };
    Ok(Batch { data, rows })
}

/// An optional batch argument; `None` is one row of `default`.
fn batch_or(
    a: Option<PyReadonlyArrayDyn<'_, f64>>,
    width: usize,
    default: &[f64],
    what: &str,
) -> PyResult<Batch> {
    match a {
        Some(a) => batch(&a, width, what),
        None => Ok(Batch {
            data: default.to_vec(),
            rows: 1,
        }),
    }
}

impl Model {
    /// The parameter Jacobians, or a ValueError naming the model.
    fn param_jacobians(&self) -> PyResult<&'static symdyn::models::ParamJacobians> {
        self.info.param_jacobians.as_ref().ok_or_else(|| {
            value_error(format!(
                "model `{}` was generated without parameter Jacobians",
                self.info.name
            ))
        })
    }

    /// Evaluates `f` on every row of the batch in parallel (GIL released). `out` is the
    /// shape of one result; the result has a leading `k` axis when any argument had one.
    #[allow(clippy::too_many_arguments)]
    fn eval<'py>(
        &self,
        py: Python<'py>,
        f: SliceFn,
        out: &[usize],
        x: PyReadonlyArrayDyn<'py, f64>,
        u: Option<PyReadonlyArrayDyn<'py, f64>>,
        p: Option<PyReadonlyArrayDyn<'py, f64>>,
        t: f64,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let i = self.info;
        let (n, m, np) = (i.n_states(), i.n_inputs(), i.n_params());
        let batched = x.ndim() == 2
            || u.as_ref().is_some_and(|u| u.ndim() == 2)
            || p.as_ref().is_some_and(|p| p.ndim() == 2);
        let x = batch(&x, n, "x")?;
        let u = batch_or(u, m, &vec![0.0; m], "u")?;
        let p = batch_or(p, np, i.param_defaults, "p")?;
        let k = [x.rows, u.rows, p.rows].into_iter().max().unwrap_or(1);
        for (b, what) in [(&x, "x"), (&u, "u"), (&p, "p")] {
            if b.rows != 1 && b.rows != k {
                return Err(value_error(format!(
                    "{what} has {} rows, the batch has {k}",
                    b.rows
                )));
            }
        }
        let size: usize = out.iter().product();
        let mut result = vec![0.0; k * size];
        let row = |b: &Batch, w: usize, r: usize| -> std::ops::Range<usize> {
            let r = if b.rows == 1 { 0 } else { r };
            r * w..(r + 1) * w
        };
        let failed = py.detach(|| {
            let work = |(r, dst): (usize, &mut [f64])| {
                f(
                    t,
                    &x.data[row(&x, n, r)],
                    &u.data[row(&u, m, r)],
                    &p.data[row(&p, np, r)],
                    dst,
                )
                .err()
            };
            // Rows in parallel above a size where threads pay; each row is computed by
            // the same generated function either way.
            if k >= 256 && size > 0 {
                result
                    .par_chunks_mut(size)
                    .enumerate()
                    .map(work)
                    .find_any(Option::is_some)
                    .flatten()
            } else if size > 0 {
                result.chunks_mut(size).enumerate().find_map(work)
            } else {
                None
            }
        });
        if let Some(e) = failed {
            return Err(PyRuntimeError::new_err(e.to_string()));
        }
        let mut shape = Vec::with_capacity(out.len() + 1);
        if batched {
            shape.push(k);
        }
        shape.extend_from_slice(out);
        let a = ArrayD::from_shape_vec(IxDyn(&shape), result)
            .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        Ok(a.into_pyarray(py))
    }
}

#[pymethods]
impl Model {
    #[new]
    fn new(name: &str) -> PyResult<Self> {
        symdyn::models::find(name)
            .map(|info| Model { info })
            .ok_or_else(|| {
                let names: Vec<&str> = MODELS.iter().map(|m| m.name).collect();
                value_error(format!(
                    "unknown model `{name}`; valid: {}",
                    names.join(", ")
                ))
            })
    }

    /// A model compiled from a spec file now (in-process, with Cranelift), with every
    /// method of `Model(name)`; `name` checks which model the file holds. A spec with
    /// errors raises ValueError with its `file:line:col` diagnostics.
    #[staticmethod]
    #[pyo3(signature = (path, name=None))]
    fn from_spec(py: Python<'_>, path: std::path::PathBuf, name: Option<String>) -> PyResult<Self> {
        let compiled = py.detach(|| symdyn_jit_model(&path, name));
        compiled.map(|info| Model { info }).map_err(value_error)
    }

    /// The model's name.
    #[getter]
    fn name(&self) -> &'static str {
        self.info.name
    }
    /// The spec file, relative to model-spec/.
    #[getter]
    fn spec(&self) -> &'static str {
        self.info.spec
    }
    /// State names, in the order of `x`.
    #[getter]
    fn state_names(&self) -> Vec<&'static str> {
        self.info.state_names.to_vec()
    }
    /// Input names, in the order of `u`.
    #[getter]
    fn input_names(&self) -> Vec<&'static str> {
        self.info.input_names.to_vec()
    }
    /// Parameter names, in the order of `p`.
    #[getter]
    fn param_names(&self) -> Vec<&'static str> {
        self.info.param_names.to_vec()
    }
    /// Output names, in the order of `y`.
    #[getter]
    fn output_names(&self) -> Vec<&'static str> {
        self.info.output_names.to_vec()
    }
    /// State units.
    #[getter]
    fn state_units(&self) -> Vec<&'static str> {
        self.info.state_units.to_vec()
    }
    /// Input units.
    #[getter]
    fn input_units(&self) -> Vec<&'static str> {
        self.info.input_units.to_vec()
    }
    /// Parameter units.
    #[getter]
    fn param_units(&self) -> Vec<&'static str> {
        self.info.param_units.to_vec()
    }
    /// Output units.
    #[getter]
    fn output_units(&self) -> Vec<&'static str> {
        self.info.output_units.to_vec()
    }
    /// The spec's initial state.
    #[getter]
    fn x0<'py>(&self, py: Python<'py>) -> Bound<'py, PyArrayDyn<f64>> {
        ArrayD::from_shape_vec(IxDyn(&[self.info.n_states()]), self.info.x0.to_vec())
            .expect("one axis")
            .into_pyarray(py)
    }
    /// Structural non-zeros `(row, column)` of the state Jacobian.
    #[getter]
    fn jac_pattern(&self) -> Vec<(usize, usize)> {
        self.info.jac_pattern.to_vec()
    }

    /// The spec's default parameters, in the order of `param_names`.
    fn default_params<'py>(&self, py: Python<'py>) -> Bound<'py, PyArrayDyn<f64>> {
        ArrayD::from_shape_vec(
            IxDyn(&[self.info.n_params()]),
            self.info.param_defaults.to_vec(),
        )
        .expect("one axis")
        .into_pyarray(py)
    }

    /// Raises ValueError naming the first parameter outside its spec bounds.
    fn validate_params(&self, p: PyReadonlyArrayDyn<'_, f64>) -> PyResult<()> {
        let b = batch(&p, self.info.n_params(), "p")?;
        for r in 0..b.rows {
            let row = &b.data[r * self.info.n_params()..(r + 1) * self.info.n_params()];
            match (self.info.validate_params)(row) {
                Ok(None) => {}
                Ok(Some(e)) => return Err(value_error(e.to_string())),
                Err(e) => return Err(value_error(e.to_string())),
            }
        }
        Ok(())
    }

    /// dx/dt: shape (n,) for one state, (k, n) for k.
    #[pyo3(signature = (x, u=None, p=None, t=0.0))]
    fn rhs<'py>(
        &self,
        py: Python<'py>,
        x: PyReadonlyArrayDyn<'py, f64>,
        u: Option<PyReadonlyArrayDyn<'py, f64>>,
        p: Option<PyReadonlyArrayDyn<'py, f64>>,
        t: f64,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let n = self.info.n_states();
        self.eval(py, self.info.rhs, &[n], x, u, p, t)
    }

    /// ∂f/∂x: shape (n, n), or (k, n, n).
    #[pyo3(signature = (x, u=None, p=None, t=0.0))]
    fn jacobian<'py>(
        &self,
        py: Python<'py>,
        x: PyReadonlyArrayDyn<'py, f64>,
        u: Option<PyReadonlyArrayDyn<'py, f64>>,
        p: Option<PyReadonlyArrayDyn<'py, f64>>,
        t: f64,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let n = self.info.n_states();
        self.eval(py, self.info.jacobian, &[n, n], x, u, p, t)
    }

    /// ∂f/∂u: shape (n, m), or (k, n, m).
    #[pyo3(signature = (x, u=None, p=None, t=0.0))]
    fn input_jacobian<'py>(
        &self,
        py: Python<'py>,
        x: PyReadonlyArrayDyn<'py, f64>,
        u: Option<PyReadonlyArrayDyn<'py, f64>>,
        p: Option<PyReadonlyArrayDyn<'py, f64>>,
        t: f64,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let (n, m) = (self.info.n_states(), self.info.n_inputs());
        self.eval(py, self.info.input_jacobian, &[n, m], x, u, p, t)
    }

    /// y: shape (n_outputs,), or (k, n_outputs).
    #[pyo3(signature = (x, u=None, p=None, t=0.0))]
    fn outputs<'py>(
        &self,
        py: Python<'py>,
        x: PyReadonlyArrayDyn<'py, f64>,
        u: Option<PyReadonlyArrayDyn<'py, f64>>,
        p: Option<PyReadonlyArrayDyn<'py, f64>>,
        t: f64,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let ny = self.info.n_outputs();
        self.eval(py, self.info.outputs, &[ny], x, u, p, t)
    }

    /// ∂y/∂x: shape (n_outputs, n), or (k, n_outputs, n).
    #[pyo3(signature = (x, u=None, p=None, t=0.0))]
    fn output_jacobian<'py>(
        &self,
        py: Python<'py>,
        x: PyReadonlyArrayDyn<'py, f64>,
        u: Option<PyReadonlyArrayDyn<'py, f64>>,
        p: Option<PyReadonlyArrayDyn<'py, f64>>,
        t: f64,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let (n, ny) = (self.info.n_states(), self.info.n_outputs());
        self.eval(py, self.info.output_jacobian, &[ny, n], x, u, p, t)
    }

    /// ∂dx/∂p: shape (n, n_params), or (k, n, n_params). ValueError for a model
    /// generated without parameter Jacobians.
    #[pyo3(signature = (x, u=None, p=None, t=0.0))]
    fn param_jacobian<'py>(
        &self,
        py: Python<'py>,
        x: PyReadonlyArrayDyn<'py, f64>,
        u: Option<PyReadonlyArrayDyn<'py, f64>>,
        p: Option<PyReadonlyArrayDyn<'py, f64>>,
        t: f64,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let pj = self.param_jacobians()?;
        let (n, np) = (self.info.n_states(), self.info.n_params());
        self.eval(py, pj.param_jacobian, &[n, np], x, u, p, t)
    }

    /// ∂y/∂p: shape (n_outputs, n_params), or (k, n_outputs, n_params).
    #[pyo3(signature = (x, u=None, p=None, t=0.0))]
    fn output_param_jacobian<'py>(
        &self,
        py: Python<'py>,
        x: PyReadonlyArrayDyn<'py, f64>,
        u: Option<PyReadonlyArrayDyn<'py, f64>>,
        p: Option<PyReadonlyArrayDyn<'py, f64>>,
        t: f64,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let pj = self.param_jacobians()?;
        let (ny, np) = (self.info.n_outputs(), self.info.n_params());
        self.eval(py, pj.output_param_jacobian, &[ny, np], x, u, p, t)
    }

    /// Integrates from `x0` to `t_end`. `inputs`: None (zeros), a sequence of
    /// n_inputs values held constant, or a callable `f(t, x) -> inputs`. Returns
    /// `(t, x, u, y, stats)` arrays of every accepted step (or of the `output_dt` grid).
    #[allow(clippy::too_many_arguments)]
    #[pyo3(signature = (t_end, x0=None, inputs=None, params=None, integrator="rosenbrock", dt=None, rtol=None, atol=None, output_dt=None, max_steps=10_000_000))]
    fn simulate<'py>(
        &self,
        py: Python<'py>,
        t_end: f64,
        x0: Option<PyReadonlyArrayDyn<'py, f64>>,
        inputs: Option<Bound<'py, PyAny>>,
        params: Option<PyReadonlyArrayDyn<'py, f64>>,
        integrator: &str,
        dt: Option<f64>,
        rtol: Option<f64>,
        atol: Option<f64>,
        output_dt: Option<f64>,
        max_steps: u64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let info = self.info;
        let (n, m, np) = (info.n_states(), info.n_inputs(), info.n_params());
        check_t_end(t_end)?;
        let x0 = batch_or(x0, n, info.x0, "x0")?;
        let p = batch_or(params, np, info.param_defaults, "params")?;
        if x0.rows != 1 || p.rows != 1 {
            return Err(value_error(
                "simulate takes one x0 and one parameter vector",
            ));
        }
        if let Some(e) = (info.validate_params)(&p.data).map_err(|e| value_error(e.to_string()))? {
            return Err(value_error(e.to_string()));
        }
        let spec = method_spec(integrator, dt, rtol, atol)?;
        if let Some(h) = output_dt {
            if !(h.is_finite() && h > 0.0) {
                return Err(value_error(format!("output_dt must be positive, got {h}")));
            }
        }
        let law = match &inputs {
            None => Law::Constant(vec![0.0; m]),
            Some(f) if f.is_callable() => Law::Callable(f.clone().unbind()),
            Some(v) => {
                let u: Vec<f64> = v.extract().map_err(|_| {
                    value_error(format!(
                        "inputs must be None, {m} numbers, or a callable f(t, x) -> {m} numbers"
                    ))
                })?;
                if u.len() != m {
                    return Err(value_error(format!(
                        "inputs has {} values, the model has {m} inputs ({})",
                        u.len(),
                        info.input_names.join(", ")
                    )));
                }
                Law::Constant(u)
            }
        };
        let run = Run {
            x0: x0.data,
            p: p.data,
            law,
            spec,
            t_end,
            output_dt,
            max_steps,
        };
        let trace = match &run.law {
            // Python is called from the integration: keep the GIL.
            Law::Callable(_) => symdyn::any_model::sized::visit(info, &run),
            Law::Constant(_) => py.detach(|| symdyn::any_model::sized::visit(info, &run)),
        }
        .map_err(value_error)??;
        let d = PyDict::new(py);
        let arr = |v: Vec<f64>, shape: &[usize]| {
            ArrayD::from_shape_vec(IxDyn(shape), v)
                .map(|a| a.into_pyarray(py))
                .map_err(|e| PyRuntimeError::new_err(e.to_string()))
        };
        let k = trace.t.len();
        d.set_item("t", arr(trace.t, &[k])?)?;
        d.set_item("x", arr(trace.x, &[k, n])?)?;
        d.set_item("u", arr(trace.u, &[k, m])?)?;
        d.set_item("y", arr(trace.y, &[k, info.n_outputs()])?)?;
        let stats = PyDict::new(py);
        stats.set_item("steps", trace.stats.steps)?;
        stats.set_item("rejected", trace.stats.rejected)?;
        stats.set_item("rhs_evaluations", trace.stats.rhs_evals)?;
        stats.set_item("jacobians", trace.stats.jac_evals)?;
        stats.set_item("lu_factorisations", trace.stats.lu_decomps)?;
        stats.set_item("newton_iterations", trace.stats.newton_iters)?;
        d.set_item("stats", stats)?;
        Ok(d)
    }

    /// Integrates `k` cases at once, four per call of the model's generated lane
    /// functions (SIMD across cases): `x0` of shape `(k, n_states)` (or one row for
    /// all), `params` `(k, n_params)` (or one row, or None for the defaults), `inputs`
    /// None (zeros), `n_inputs` values for all, or `(k, n_inputs)` held constant.
    /// Methods: euler and rk4 (fixed `dt`; each case bit for bit its `simulate`),
    /// dopri5 and rosenbrock (one step for every case of a block, from the worst).
    /// Returns `t` of shape `(T,)` (the `output_dt` grid, default t_end/100), `x` of
    /// `(k, T, n_states)` (NaN after a case failed), `error` (one `None` or message per
    /// case: a failing case stops alone) and `stats` (per block of four).
    #[allow(clippy::too_many_arguments)]
    #[pyo3(signature = (t_end, x0=None, params=None, inputs=None, integrator="rk4", dt=None, rtol=None, atol=None, output_dt=None, max_steps=10_000_000))]
    fn simulate_batch<'py>(
        &self,
        py: Python<'py>,
        t_end: f64,
        x0: Option<PyReadonlyArrayDyn<'py, f64>>,
        params: Option<PyReadonlyArrayDyn<'py, f64>>,
        inputs: Option<PyReadonlyArrayDyn<'py, f64>>,
        integrator: &str,
        dt: Option<f64>,
        rtol: Option<f64>,
        atol: Option<f64>,
        output_dt: Option<f64>,
        max_steps: u64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let info = self.info;
        let lanes = info.lanes.ok_or_else(|| {
            value_error(format!(
                "model `{}` is generated without ensemble functions (the .tir cars are): use simulate per case",
                info.name
            ))
        })?;
        let (n, m, np) = (info.n_states(), info.n_inputs(), info.n_params());
        check_t_end(t_end)?;
        let x0 = batch_or(x0, n, info.x0, "x0")?;
        let p = batch_or(params, np, info.param_defaults, "params")?;
        let u = batch_or(inputs, m, &vec![0.0; m], "inputs")?;
        let k = [x0.rows, p.rows, u.rows].into_iter().max().unwrap_or(1);
        for (b, what) in [(&x0, "x0"), (&p, "params"), (&u, "inputs")] {
            if b.rows != 1 && b.rows != k {
                return Err(value_error(format!(
                    "{what} has {} rows, the batch {k} (one row is used for every case)",
                    b.rows
                )));
            }
        }
        let row = |b: &Batch, width: usize, c: usize| -> Vec<f64> {
            let r = if b.rows == 1 { 0 } else { c };
            b.data[r * width..(r + 1) * width].to_vec()
        };
        for c in 0..k {
            if let Some(e) =
                (info.validate_params)(&row(&p, np, c)).map_err(|e| value_error(e.to_string()))?
            {
                return Err(value_error(format!("case {c}: {e}")));
            }
        }
        let spec = method_spec(integrator, dt, rtol, atol)?;
        let h = output_dt.unwrap_or(t_end / 100.0);
        if !(h.is_finite() && h > 0.0) {
            return Err(value_error(format!("output_dt must be positive, got {h}")));
        }
        let cases: Vec<Case> = (0..k)
            .map(|c| Case {
                x0: row(&x0, n, c),
                p: row(&p, np, c),
                u: row(&u, m, c),
            })
            .collect();
        let job = Batched {
            lanes,
            cases,
            spec,
            t_end,
            h,
            max_steps,
        };
        let out = py
            .detach(|| symdyn::models::visit(info.name, &job))
            .ok_or_else(|| PyRuntimeError::new_err("the model registry lost a model"))??;
        let d = PyDict::new(py);
        let arr = |v: Vec<f64>, shape: &[usize]| {
            ArrayD::from_shape_vec(IxDyn(shape), v)
                .map(|a| a.into_pyarray(py))
                .map_err(|e| PyRuntimeError::new_err(e.to_string()))
        };
        let nt = out.t.len();
        d.set_item("t", arr(out.t, &[nt])?)?;
        d.set_item("x", arr(out.x, &[k, nt, n])?)?;
        d.set_item("error", out.errors)?;
        let stats = PyDict::new(py);
        stats.set_item("steps", out.stats.steps)?;
        stats.set_item("rejected", out.stats.rejected)?;
        stats.set_item("rhs_evaluations", out.stats.rhs_evals)?;
        stats.set_item("lanes", lanes.lanes)?;
        d.set_item("stats", stats)?;
        Ok(d)
    }

    fn __repr__(&self) -> String {
        format!(
            "Model('{}': {} states, {} inputs, {} params, {} outputs)",
            self.info.name,
            self.info.n_states(),
            self.info.n_inputs(),
            self.info.n_params(),
            self.info.n_outputs()
        )
    }
}

/// A spec file compiled at run time, as a registry entry.
fn symdyn_jit_model(
    path: &std::path::Path,
    name: Option<String>,
) -> Result<&'static ModelInfo, String> {
    let m = symdyn::jit::JitModel::compile(
        path,
        &symdyn::jit::JitOptions {
            name,
            ..Default::default()
        },
    )
    .map_err(|e| e.to_string())?;
    m.info()
}

/// The input law of a simulation.
enum Law {
    Constant(Vec<f64>),
    Callable(Py<PyAny>),
}

/// A simulation request, run on the model with its sizes as constants.
struct Run {
    x0: Vec<f64>,
    p: Vec<f64>,
    law: Law,
    spec: MethodSpec,
    t_end: f64,
    output_dt: Option<f64>,
    max_steps: u64,
}

/// The recorded trajectory, flat row-major.
struct Trace {
    t: Vec<f64>,
    x: Vec<f64>,
    u: Vec<f64>,
    y: Vec<f64>,
    stats: symdyn::runtime::Stats,
}

impl StatesVisitor for &Run {
    type Output = PyResult<Trace>;

    fn visit<const N: usize>(self, info: &'static ModelInfo) -> PyResult<Trace> {
        let m = info.n_inputs();
        let mut x: [f64; N] = self
            .x0
            .as_slice()
            .try_into()
            .map_err(|_| value_error("x0 length"))?;
        let failure: RefCell<Option<PyErr>> = RefCell::new(None);
        let law = |t: f64, x: &[f64; N], u: &mut [f64]| match &self.law {
            Law::Constant(c) => u.copy_from_slice(c),
            Law::Callable(f) => Python::attach(|py| {
                let call = || -> PyResult<Vec<f64>> {
                    let v: Vec<f64> = f.call1(py, (t, x.to_vec()))?.extract(py)?;
                    if v.len() != m {
                        return Err(value_error(format!(
                            "the inputs callable returned {} values at t = {t}, the model has {m} inputs",
                            v.len()
                        )));
                    }
                    Ok(v)
                };
                match call() {
                    Ok(v) => u.copy_from_slice(&v),
                    Err(e) => {
                        failure.borrow_mut().get_or_insert(e);
                        // NaN inputs stop the integration at this step.
                        u.fill(f64::NAN);
                    }
                }
            }),
        };
        let mut sys = InfoSystem::new(info, self.p.clone(), law).map_err(value_error)?;
        let mut integ =
            AnyIntegrator::<N>::new(&self.spec).map_err(|e| value_error(e.to_string()))?;
        let mut tr = Trace {
            t: Vec::new(),
            x: Vec::new(),
            u: Vec::new(),
            y: Vec::new(),
            stats: Default::default(),
        };
        let mut rows: Vec<(f64, [f64; N])> = Vec::new();
        let output = match self.output_dt {
            Some(h) => Output::Grid(h),
            None => Output::EveryStep,
        };
        let result = integrate(
            &mut integ,
            &mut sys,
            0.0,
            &mut x,
            self.t_end,
            output,
            &[],
            self.max_steps,
            |t, x| rows.push((t, *x)),
        );
        if let Some(e) = failure.borrow_mut().take() {
            return Err(e);
        }
        tr.stats = result.map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        // Inputs and outputs at the recorded points, as the CSV of `symdyn run` has them.
        let mut y = vec![0.0; info.n_outputs()];
        for (t, x) in rows {
            let u = sys.input(t, &x).to_vec();
            if let Some(e) = failure.borrow_mut().take() {
                return Err(e);
            }
            (info.outputs)(t, &x, &u, &self.p, &mut y)
                .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
            tr.t.push(t);
            tr.x.extend_from_slice(&x);
            tr.u.extend_from_slice(&u);
            tr.y.extend_from_slice(&y);
        }
        Ok(tr)
    }
}

/// One case of a batch.
struct Case {
    x0: Vec<f64>,
    p: Vec<f64>,
    u: Vec<f64>,
}

/// A batch request, run on the model with its sizes as constants.
struct Batched {
    lanes: symdyn::models::LaneFns,
    cases: Vec<Case>,
    spec: MethodSpec,
    t_end: f64,
    h: f64,
    max_steps: u64,
}

/// What a batch gives: the grid, `x` as `(k, T, n)` flat, one error per case, and the
/// counts summed over the blocks.
struct BatchOut {
    t: Vec<f64>,
    x: Vec<f64>,
    errors: Vec<Option<String>>,
    stats: symdyn::runtime::Stats,
}

/// Four cases of a batch as a runtime lane system, through the slice-based lane
/// functions of the registry.
struct LaneCases<'a, const N: usize> {
    f: &'a symdyn::models::LaneFns,
    names: &'static [&'static str],
    /// Inputs and parameters, lanes innermost / lane by lane.
    u: Vec<f64>,
    p: Vec<f64>,
    nnz: &'static [(usize, usize)],
    dx: Vec<f64>,
    vals: Vec<f64>,
}

const W: usize = 4;

impl<const N: usize> symdyn::runtime::ensemble::LaneSystem<N, W> for LaneCases<'_, N> {
    fn rhs(&mut self, t: f64, x: &[[f64; W]; N], dx: &mut [[f64; W]; N]) {
        if (self.f.rhs)(
            &[t; W],
            x.as_flattened(),
            &self.u,
            &self.p,
            dx.as_flattened_mut(),
        )
        .is_err()
        {
            *dx = [[f64::NAN; W]; N];
        }
    }

    fn jacobian(&mut self, t: f64, x: &[[f64; W]; N], jac: &mut [[[f64; W]; N]; N]) -> bool {
        let ok = (self.f.rhs_and_jacobian_sparse)(
            &[t; W],
            x.as_flattened(),
            &self.u,
            &self.p,
            &mut self.dx,
            &mut self.vals,
        );
        if ok.is_err() {
            return false;
        }
        *jac = [[[0.0; W]; N]; N];
        for (k, &(i, j)) in self.nnz.iter().enumerate() {
            jac[i][j].copy_from_slice(&self.vals[k * W..(k + 1) * W]);
        }
        true
    }

    fn state_name(&self, i: usize) -> Option<&'static str> {
        self.names.get(i).copied()
    }
}

impl ModelVisitor for &Batched {
    type Output = PyResult<BatchOut>;

    fn visit<const N: usize, const M: usize, const P: usize>(
        self,
        model: TypedModel<N, M, P>,
    ) -> PyResult<BatchOut> {
        use symdyn::runtime::ensemble::{lane, set_lane, Ensemble};
        if self.lanes.lanes != W {
            return Err(PyRuntimeError::new_err("the lane width is not four"));
        }
        let info = model.info;
        let nt = (self.t_end / self.h).ceil() as usize + 1;
        let grid: Vec<f64> = (0..nt)
            .map(|i| (i as f64 * self.h).min(self.t_end))
            .collect();
        let k = self.cases.len();
        let mut out = BatchOut {
            t: grid.clone(),
            x: vec![f64::NAN; k * nt * N],
            errors: vec![None; k],
            stats: Default::default(),
        };
        for block in (0..k).step_by(W) {
            let lane_case = |l: usize| &self.cases[(block + l).min(k - 1)];
            let mut sys = LaneCases::<N> {
                f: &self.lanes,
                names: info.state_names,
                u: (0..M * W).map(|i| lane_case(i % W).u[i / W]).collect(),
                p: (0..W).flat_map(|l| lane_case(l).p.clone()).collect(),
                nnz: info.jac_pattern,
                dx: vec![0.0; N * W],
                vals: vec![0.0; info.jac_pattern.len() * W],
            };
            let mut x = [[0.0; W]; N];
            for l in 0..W {
                let v: [f64; N] = lane_case(l)
                    .x0
                    .as_slice()
                    .try_into()
                    .map_err(|_| value_error("x0 length"))?;
                set_lane(&mut x, l, &v);
            }
            let mut ens =
                Ensemble::<N, W>::new(&self.spec).map_err(|e| value_error(e.to_string()))?;
            let mut t = 0.0;
            for (i, &ti) in grid.iter().enumerate() {
                while t < ti {
                    ens.step(&mut sys, &mut t, &mut x, ti)
                        .map_err(|e| value_error(e.to_string()))?;
                    if ens.stats().steps > self.max_steps {
                        for l in 0..W {
                            ens.fail(
                                l,
                                symdyn::runtime::SimError::MaxSteps {
                                    t,
                                    steps: ens.stats().steps,
                                },
                            );
                        }
                    }
                }
                for l in 0..W.min(k - block) {
                    if ens.is_active(l) {
                        let c = block + l;
                        out.x[(c * nt + i) * N..(c * nt + i + 1) * N].copy_from_slice(&lane(&x, l));
                    }
                }
            }
            for l in 0..W.min(k - block) {
                out.errors[block + l] = ens.failure(l).map(|e| e.to_string());
            }
            let s = ens.stats();
            out.stats.steps += s.steps;
            out.stats.rejected += s.rejected;
            out.stats.rhs_evals += s.rhs_evals;
        }
        Ok(out)
    }
}

/// `key=value` overrides from a Python dict: numbers and booleans as TOML literals,
/// strings as written (the text `--set` takes).
fn overrides(d: Option<&Bound<'_, PyDict>>) -> PyResult<Vec<(String, String)>> {
    let mut set = Vec::new();
    if let Some(d) = d {
        for (k, v) in d.iter() {
            let k: String = k.extract()?;
            let v = if let Ok(b) = v.extract::<bool>() {
                b.to_string()
            } else if let Ok(i) = v.extract::<i64>() {
                i.to_string()
            } else if let Ok(f) = v.extract::<f64>() {
                format!("{f:?}")
            } else if let Ok(s) = v.extract::<String>() {
                s
            } else {
                return Err(value_error(format!(
                    "override `{k}`: a number, a boolean or a string, got {}",
                    v.get_type().name()?
                )));
            };
            set.push((k, v));
        }
    }
    Ok(set)
}

fn scenario_overrides(
    overrides_: Option<&Bound<'_, PyDict>>,
    variant: Option<&str>,
    arc: Option<bool>,
    integrator: Option<&str>,
    dt: Option<f64>,
) -> PyResult<Overrides> {
    Ok(Overrides {
        variant: variant
            .map(|v| v.parse().map_err(|e: String| value_error(e)))
            .transpose()?,
        integrator: integrator
            .map(|m| m.parse::<Method>().map_err(|e| value_error(e.to_string())))
            .transpose()?,
        dt,
        set: overrides(overrides_)?,
        arc,
        estimator: None,
        driver: None,
        model: None,
    })
}

/// Runs a scenario (embedded name or TOML file) as `symdyn simulate` does. Returns
/// `(columns, rows, metrics, summary, warnings)`: the CSV's header and rows, the summary
/// metrics as `{name: (value, unit)}`, the printed summary, and the file readers'
/// warnings (the CLI prints them on stderr).
#[pyfunction]
#[pyo3(signature = (scenario, variant=None, overrides=None, arc=None, integrator=None, dt=None))]
#[allow(clippy::type_complexity)]
fn simulate_scenario<'py>(
    py: Python<'py>,
    scenario: &str,
    variant: Option<&str>,
    overrides: Option<&Bound<'py, PyDict>>,
    arc: Option<bool>,
    integrator: Option<&str>,
    dt: Option<f64>,
) -> PyResult<(
    Vec<String>,
    Bound<'py, PyArrayDyn<f64>>,
    Bound<'py, PyDict>,
    String,
    Vec<String>,
)> {
    let o = scenario_overrides(overrides, variant, arc, integrator, dt)?;
    let sc = symdyn::scenario::load_with(scenario, &o).map_err(value_error)?;
    let out = py
        .detach(|| symdyn::sim::run(&sc))
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    let columns = out.columns();
    let rows = out.rows();
    let width = columns.len();
    let flat: Vec<f64> = rows.iter().flatten().copied().collect();
    let data = ArrayD::from_shape_vec(IxDyn(&[rows.len(), width]), flat)
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))?
        .into_pyarray(py);
    let metrics = PyDict::new(py);
    for m in out.metrics() {
        metrics.set_item(m.name, (m.value, m.unit))?;
    }
    Ok((columns, data, metrics, out.summary(), out.warnings.clone()))
}

/// A tyre's coefficients as `(parameter name, value)` pairs.
type Coefficients = Vec<(String, f64)>;

/// The coefficients of a tyre property file (.tir) as parameters of a record: `{prefix +
/// KEY: value}` for every key of the spec's Magic Formula set (`tyre_f_` fills the front
/// axle of `vehicle14_tir`, `tyre_r_` the rear, `tyre_` the evaluator `mf_tyre_eval`),
/// and the reader's warnings. A bad file raises ValueError naming the line and key.
#[pyfunction]
#[pyo3(signature = (path, prefix="tyre_f_"))]
fn read_tir(path: &str, prefix: &str) -> PyResult<(Coefficients, Vec<String>)> {
    let t =
        symdyn::tyre::load(std::path::Path::new(path)).map_err(|e| value_error(e.to_string()))?;
    let params = t
        .coefficients
        .iter()
        .map(|(k, v)| (format!("{prefix}{k}"), *v))
        .collect();
    Ok((params, t.warnings))
}

/// CommonRoad's `init_<model>` (`symdyn::commonroad::init`): the full initial state of
/// `model` (ks, kst, st, std, mb) from the short state, with CommonRoad vehicle
/// `vehicle`'s parameters (the spec's defaults without it) and `params` by name over them.
#[pyfunction]
#[pyo3(signature = (model, state, alpha=None, vehicle=None, params=None))]
fn commonroad_init(
    model: &str,
    state: Vec<f64>,
    alpha: Option<f64>,
    vehicle: Option<u32>,
    params: Option<Vec<(String, f64)>>,
) -> PyResult<Vec<f64>> {
    let info = symdyn::commonroad::model(model).map_err(value_error)?;
    let mut p = match vehicle {
        Some(v) => symdyn::commonroad::vehicle_params(v, model).map_err(value_error)?,
        None => info.param_defaults.to_vec(),
    };
    for (k, v) in params.unwrap_or_default() {
        let i = info
            .param_names
            .iter()
            .position(|n| *n == k)
            .ok_or_else(|| value_error(format!("{}: no parameter `{k}`", info.name)))?;
        p[i] = v;
    }
    symdyn::commonroad::init(model, &state, alpha, &p).map_err(value_error)
}

/// The grid of `axes` (`[(key, [values])]`), checked.
fn grid(axes: Vec<(String, Vec<f64>)>) -> PyResult<Grid> {
    Grid::new(
        axes.into_iter()
            .map(|(key, values)| Axis { key, values })
            .collect(),
    )
    .map_err(value_error)
}

/// The cases of a grid `[(key, [values])]`: `[[(key, value), ...], ...]`, the same list
/// `symdyn sweep` runs (the first key slowest).
#[pyfunction]
fn sweep_cases(axes: Vec<(String, Vec<f64>)>) -> PyResult<Vec<Vec<(String, f64)>>> {
    let g = grid(axes)?;
    Ok((0..g.len()).map(|i| g.case(i)).collect())
}

/// Checks a sweep before it runs (scenario, overrides, every key, by loading case 0);
/// returns the scenario's name. Raises ValueError with the CLI's message.
#[pyfunction]
#[pyo3(signature = (scenario, axes, variant=None, overrides=None))]
fn sweep_check(
    scenario: &str,
    axes: Vec<(String, Vec<f64>)>,
    variant: Option<&str>,
    overrides: Option<&Bound<'_, PyDict>>,
) -> PyResult<String> {
    let g = grid(axes)?;
    let o = scenario_overrides(overrides, variant, None, None, None)?;
    symdyn::sweep::check(scenario, &o, &g).map_err(value_error)
}

/// Runs cases `first..end` of a sweep (in parallel, GIL released) and returns their CSV
/// text, the rows `symdyn sweep` writes for them.
#[pyfunction]
#[pyo3(signature = (scenario, axes, first, end, variant=None, overrides=None))]
fn sweep_run(
    py: Python<'_>,
    scenario: &str,
    axes: Vec<(String, Vec<f64>)>,
    first: usize,
    end: usize,
    variant: Option<&str>,
    overrides: Option<&Bound<'_, PyDict>>,
) -> PyResult<String> {
    let g = grid(axes)?;
    if first > end || end > g.len() {
        return Err(value_error(format!(
            "cases {first}..{end} are not within the grid's {} cases",
            g.len()
        )));
    }
    let o = scenario_overrides(overrides, variant, None, None, None)?;
    let bytes = py.detach(|| {
        let results: Vec<_> = (first..end)
            .into_par_iter()
            .map(|i| symdyn::sweep::run_case(scenario, &o, &g, i))
            .collect();
        symdyn::sweep::csv(&g, first, &results)
    });
    let bytes = bytes.map_err(PyRuntimeError::new_err)?;
    String::from_utf8(bytes).map_err(|e| PyRuntimeError::new_err(e.to_string()))
}

/// Joins the CSV texts of consecutive blocks `[(first, end, text)]` into the CSV of the
/// whole sweep (as `symdyn sweep-merge` does with shards).
#[pyfunction]
fn sweep_join(n_axes: usize, parts: &Bound<'_, PyList>) -> PyResult<String> {
    let mut ps = Vec::with_capacity(parts.len());
    for (k, item) in parts.iter().enumerate() {
        let (first, end, text): (usize, usize, String) = item.extract()?;
        ps.push(symdyn::sweep::Part {
            name: format!("block {k}"),
            first,
            end,
            csv: text.into_bytes(),
        });
    }
    let bytes = symdyn::sweep::join(n_axes, &ps).map_err(PyRuntimeError::new_err)?;
    String::from_utf8(bytes).map_err(|e| PyRuntimeError::new_err(e.to_string()))
}

/// `symdyn fit` without the pictures: loads the config, fits, validates, and returns
/// fit.json's text (also written to `out/fit.json` when `out` is given).
#[pyfunction]
#[pyo3(signature = (config, data=None, fit_windows=None, validate_windows=None, set=None, jacobian="sensitivities", out=None))]
#[allow(clippy::too_many_arguments)]
fn fit(
    py: Python<'_>,
    config: std::path::PathBuf,
    data: Option<std::path::PathBuf>,
    fit_windows: Option<Vec<String>>,
    validate_windows: Option<Vec<String>>,
    set: Option<Vec<(String, f64)>>,
    jacobian: &str,
    out: Option<std::path::PathBuf>,
) -> PyResult<String> {
    use symdyn::fit::{JacobianKind, Problem};
    let kind = match jacobian {
        "sensitivities" => JacobianKind::Sensitivities,
        "fd" | "finite-differences" => JacobianKind::FiniteDifferences,
        j => {
            return Err(value_error(format!(
                "jacobian: `{j}` is not one of sensitivities, fd"
            )))
        }
    };
    let set = set.unwrap_or_default();
    let text = py.detach(|| -> Result<String, String> {
        let mut prob = Problem::load(&config, data.as_deref(), &set)?;
        prob.override_windows(
            &fit_windows.unwrap_or_default(),
            &validate_windows.unwrap_or_default(),
            ("fit_windows", "validate_windows"),
        )?;
        let (_, _, _, json) = prob.fit_and_validate(kind)?;
        let text = serde_json::to_string_pretty(&json).map_err(|e| e.to_string())?;
        if let Some(dir) = &out {
            std::fs::create_dir_all(dir)
                .map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
            let p = dir.join("fit.json");
            symdyn::output::write_atomic(&p, text.as_bytes())
                .map_err(|e| format!("cannot write {}: {e}", p.display()))?;
        }
        Ok(text)
    });
    text.map_err(value_error)
}

/// The names of the embedded scenarios.
#[pyfunction]
fn scenarios() -> Vec<&'static str> {
    symdyn::scenario::names()
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Model>()?;
    m.add_function(wrap_pyfunction!(models, m)?)?;
    m.add_function(wrap_pyfunction!(scenarios, m)?)?;
    m.add_function(wrap_pyfunction!(simulate_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(read_tir, m)?)?;
    m.add_function(wrap_pyfunction!(commonroad_init, m)?)?;
    m.add_function(wrap_pyfunction!(fit, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_cases, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_check, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_run, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_join, m)?)?;
    Ok(())
}
