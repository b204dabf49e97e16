//! symdyn's generated vehicle14_magic_formula beside CasADi's generated C of the same
//! equations (see `casadi_peer.py` and `build.rs`): safe wrappers of CasADi's functions,
//! the state distribution both are timed on, and the agreement check that must pass
//! before anything is timed.

use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
pub use symdyn_models::vehicle14_magic_formula as mf;

/// The same model with other maths tiers (`build.rs`: std calls without and with lane
/// groups `std`, `std_lanes`; the kernels without lane groups `std_inline`; `libm`,
/// `libm_lanes`, `libm_inline`, `libm_inline_lanes`; the default without the wide copy
/// `narrow`), for the bench.
pub mod variants {
    include!(concat!(env!("OUT_DIR"), "/variants.rs"));
}

/// Why the CasADi peer is missing (Python or casadi not found when this was built), or
/// `None` when it is here.
pub fn missing() -> Option<&'static str> {
    let why = include_str!(concat!(env!("OUT_DIR"), "/skip.txt"));
    (!why.is_empty()).then_some(why)
}

/// One input point: `t`, `x`, `u`, `p` in symdyn's order (CasADi's inputs are the same).
#[derive(Clone, Debug)]
pub struct Point {
    /// Time.
    pub t: f64,
    /// State.
    pub x: [f64; mf::N_STATES],
    /// Inputs.
    pub u: [f64; mf::N_INPUTS],
    /// Parameters (`Params::to_array` order).
    pub p: [f64; mf::N_PARAMS],
}

/// `n` random states of a car in motion, seeded: 5–40 m/s, sideslip, yaw rate, small ride
/// motions, wheels near free rolling, steering, torques, road and actuator inputs of
/// plausible size, parameters within ±10% of their defaults.
pub fn points(n: usize, seed: u64) -> Vec<Point> {
    let mut rng = StdRng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            let v_x: f64 = rng.gen_range(5.0..40.0);
            let x = core::array::from_fn(|i| match mf::STATE_NAMES[i] {
                "v_x" => v_x,
                "v_y" => rng.gen_range(-1.5..1.5),
                "r" => rng.gen_range(-0.6..0.6),
                "psi" => rng.gen_range(-3.0..3.0),
                "x" | "y" => rng.gen_range(-100.0..100.0),
                s if s.starts_with("omega") => v_x / 0.285 * rng.gen_range(0.95..1.05),
                s if s.starts_with('d') => rng.gen_range(-0.3..0.3),
                _ => rng.gen_range(-0.03..0.03),
            });
            let u = core::array::from_fn(|i| match mf::INPUT_NAMES[i] {
                "delta_sw" => rng.gen_range(-1.5..1.5),
                s if s.starts_with("T_") => rng.gen_range(0.0..400.0),
                s if s.starts_with("z_r") => rng.gen_range(-0.02..0.02),
                _ => rng.gen_range(-500.0..500.0),
            });
            let p = mf::PARAM_DEFAULTS.map(|v| v * rng.gen_range(0.9..1.1));
            Point {
                t: rng.gen_range(0.0..10.0),
                x,
                u,
                p,
            }
        })
        .collect()
}

/// The symdyn parameters of a point.
pub fn params(pt: &Point) -> mf::Params {
    mf::Params::from_array(&pt.p)
}

#[cfg(casadi)]
mod ffi {
    pub type CasadiInt = core::ffi::c_longlong;
    pub type Eval = unsafe extern "C" fn(
        arg: *const *const f64,
        res: *const *mut f64,
        iw: *mut CasadiInt,
        w: *mut f64,
        mem: core::ffi::c_int,
    ) -> core::ffi::c_int;
    pub type Work = unsafe extern "C" fn(
        *mut CasadiInt,
        *mut CasadiInt,
        *mut CasadiInt,
        *mut CasadiInt,
    ) -> core::ffi::c_int;
    pub type Sparsity = unsafe extern "C" fn(CasadiInt) -> *const CasadiInt;
    extern "C" {
        pub fn cas_rhs(
            arg: *const *const f64,
            res: *const *mut f64,
            iw: *mut CasadiInt,
            w: *mut f64,
            mem: core::ffi::c_int,
        ) -> core::ffi::c_int;
        pub fn cas_rhs_work(
            a: *mut CasadiInt,
            r: *mut CasadiInt,
            iw: *mut CasadiInt,
            w: *mut CasadiInt,
        ) -> core::ffi::c_int;
        pub fn cas_jacobian(
            arg: *const *const f64,
            res: *const *mut f64,
            iw: *mut CasadiInt,
            w: *mut f64,
            mem: core::ffi::c_int,
        ) -> core::ffi::c_int;
        pub fn cas_jacobian_work(
            a: *mut CasadiInt,
            r: *mut CasadiInt,
            iw: *mut CasadiInt,
            w: *mut CasadiInt,
        ) -> core::ffi::c_int;
        pub fn cas_jacobian_sparsity_out(i: CasadiInt) -> *const CasadiInt;
        pub fn cas_rhs_jacobian(
            arg: *const *const f64,
            res: *const *mut f64,
            iw: *mut CasadiInt,
            w: *mut f64,
            mem: core::ffi::c_int,
        ) -> core::ffi::c_int;
        pub fn cas_rhs_jacobian_work(
            a: *mut CasadiInt,
            r: *mut CasadiInt,
            iw: *mut CasadiInt,
            w: *mut CasadiInt,
        ) -> core::ffi::c_int;
    }
}

/// CasADi's generated functions with their work arrays, allocated once.
#[cfg(casadi)]
pub struct Casadi {
    iw: Vec<ffi::CasadiInt>,
    w: Vec<f64>,
    /// `(row, column)` of each Jacobian non-zero, in CasADi's (column-major) order.
    pub pattern: Vec<(usize, usize)>,
}

#[cfg(casadi)]
impl Default for Casadi {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(casadi)]
impl Casadi {
    /// The work arrays for all three functions and the Jacobian's sparsity.
    pub fn new() -> Self {
        let works: [ffi::Work; 3] = [
            ffi::cas_rhs_work,
            ffi::cas_jacobian_work,
            ffi::cas_rhs_jacobian_work,
        ];
        let (mut niw, mut nw) = (0, 0);
        for f in works {
            let (mut a, mut r, mut iw, mut w) = (0, 0, 0, 0);
            // SAFETY: the work-size queries only write their four arguments.
            unsafe { f(&mut a, &mut r, &mut iw, &mut w) };
            assert!(
                a <= 4 && r <= 2,
                "CasADi's functions take 4 inputs, give <= 2"
            );
            niw = niw.max(iw as usize);
            nw = nw.max(w as usize);
        }
        // CasADi's compressed column storage: nrow, ncol, colind[ncol + 1], row[nnz].
        let f: ffi::Sparsity = ffi::cas_jacobian_sparsity_out;
        // SAFETY: output 0 exists; the array is static and as long as its header says.
        let pattern = unsafe {
            let s = f(0);
            let (nrow, ncol) = (*s as usize, *s.add(1) as usize);
            assert_eq!((nrow, ncol), (mf::N_STATES, mf::N_STATES));
            let colind = core::slice::from_raw_parts(s.add(2), ncol + 1);
            let nnz = colind[ncol] as usize;
            let rows = core::slice::from_raw_parts(s.add(3 + ncol), nnz);
            let mut v = Vec::with_capacity(nnz);
            for c in 0..ncol {
                let (lo, hi) = (colind[c] as usize, colind[c + 1] as usize);
                v.extend(rows[lo..hi].iter().map(|&r| (r as usize, c)));
            }
            v
        };
        Casadi {
            iw: vec![0; niw.max(1)],
            w: vec![0.0; nw.max(1)],
            pattern,
        }
    }

    fn call(&mut self, f: ffi::Eval, pt: (f64, &[f64], &[f64], &[f64]), res: [*mut f64; 2]) {
        let t = [pt.0];
        let arg = [t.as_ptr(), pt.1.as_ptr(), pt.2.as_ptr(), pt.3.as_ptr()];
        // SAFETY: inputs and outputs have the sizes the functions were generated for
        // (checked by the callers' array types), work arrays as `*_work` asked.
        let rc = unsafe {
            f(
                arg.as_ptr(),
                res.as_ptr(),
                self.iw.as_mut_ptr(),
                self.w.as_mut_ptr(),
                0,
            )
        };
        debug_assert_eq!(rc, 0);
    }

    /// `dx = f(t, x, u, p)`.
    pub fn rhs(&mut self, pt: &Point, dx: &mut [f64; mf::N_STATES]) {
        self.call(
            ffi::cas_rhs,
            (pt.t, &pt.x, &pt.u, &pt.p),
            [dx.as_mut_ptr(), core::ptr::null_mut()],
        );
    }

    /// The Jacobian's non-zeros in the order of [`Casadi::pattern`].
    pub fn jacobian(&mut self, pt: &Point, vals: &mut [f64]) {
        assert_eq!(vals.len(), self.pattern.len());
        self.call(
            ffi::cas_jacobian,
            (pt.t, &pt.x, &pt.u, &pt.p),
            [vals.as_mut_ptr(), core::ptr::null_mut()],
        );
    }

    /// Both in one call.
    pub fn rhs_and_jacobian(&mut self, pt: &Point, dx: &mut [f64; mf::N_STATES], vals: &mut [f64]) {
        assert_eq!(vals.len(), self.pattern.len());
        self.call(
            ffi::cas_rhs_jacobian,
            (pt.t, &pt.x, &pt.u, &pt.p),
            [dx.as_mut_ptr(), vals.as_mut_ptr()],
        );
    }
}

/// The largest disagreement between symdyn and CasADi over `pts`, relative to each
/// value's magnitude (at least 1e-300): rhs, and every Jacobian entry (both patterns
/// scattered into a dense matrix, so a structural non-zero one side misses counts).
#[cfg(casadi)]
pub fn disagreement(cas: &mut Casadi, pts: &[Point]) -> Disagreement {
    let mut d = Disagreement::default();
    let mut vals = vec![0.0; cas.pattern.len()];
    for (k, pt) in pts.iter().enumerate() {
        let p = params(pt);
        let (mut a, mut b) = ([0.0; mf::N_STATES], [0.0; mf::N_STATES]);
        mf::rhs(pt.t, &pt.x, &pt.u, &p, &mut a);
        cas.rhs(pt, &mut b);
        for i in 0..mf::N_STATES {
            d.note(k, format!("rhs[{}]", mf::STATE_NAMES[i]), a[i], b[i]);
        }
        let mut ja = [[0.0; mf::N_STATES]; mf::N_STATES];
        mf::jacobian(pt.t, &pt.x, &pt.u, &p, &mut ja);
        cas.jacobian(pt, &mut vals);
        let mut jb = [[0.0; mf::N_STATES]; mf::N_STATES];
        for (&(i, j), &v) in cas.pattern.iter().zip(&vals) {
            jb[i][j] = v;
        }
        for i in 0..mf::N_STATES {
            for j in 0..mf::N_STATES {
                let what = format!("d {}/d {}", mf::STATE_NAMES[i], mf::STATE_NAMES[j]);
                d.note(k, what, ja[i][j], jb[i][j]);
            }
        }
    }
    d
}

/// The worst relative difference found and where.
#[derive(Clone, Debug, Default)]
pub struct Disagreement {
    /// `|a - b| / max(|a|, |b|)`, largest over all values.
    pub worst: f64,
    /// Which value, at which point, symdyn's and CasADi's.
    pub at: Option<(usize, String, f64, f64)>,
}

#[cfg(casadi)]
impl Disagreement {
    fn note(&mut self, k: usize, what: String, a: f64, b: f64) {
        let r = if a == b {
            0.0
        } else {
            (a - b).abs() / a.abs().max(b.abs()).max(1e-300)
        };
        // A NaN on either side is the worst.
        if r.is_nan() || r > self.worst {
            self.worst = r;
            self.at = Some((k, what, a, b));
        }
    }
}

/// Their 18- and 24-DOF solvers through `lfdm/shim.cpp` (built when `SYMDYN_LFDM_SRC`
/// names a copy of their code, see build.rs).
#[cfg(lfdm)]
pub mod lfdm_peer {
    use std::ffi::{c_char, c_void, CString};

    extern "C" {
        fn lfdm18_new(
            veh: *const c_char,
            tire: *const c_char,
            driver: *const c_char,
            nr: i32,
        ) -> *mut c_void;
        fn lfdm18_solve(p: *mut c_void) -> f64;
        fn lfdm18_free(p: *mut c_void);
        fn lfdm24_new(
            veh: *const c_char,
            tire: *const c_char,
            sus: *const c_char,
            driver: *const c_char,
            nr: i32,
        ) -> *mut c_void;
        fn lfdm24_solve(p: *mut c_void) -> f64;
        fn lfdm24_free(p: *mut c_void);
    }

    /// One of their solvers, constructed (JSON read) once.
    pub struct Peer {
        p: *mut c_void,
        dof24: bool,
    }

    fn c(s: &str) -> CString {
        CString::new(s).expect("no NUL in a path")
    }

    impl Peer {
        /// Their solver of the `dof`-DOF `car` (`Sedan` or `HMMWV`, as their folders) on the
        /// driver file `driver`.
        pub fn new(dof: u32, car: &str, driver: &str) -> Peer {
            let src = include_str!(concat!(env!("OUT_DIR"), "/lfdm_src.txt"));
            let j = format!("{src}/{dof}dof/data/json/{car}/");
            let nr = car == "Sedan";
            let tire = if nr { "tmeasyNr.json" } else { "tmeasy.json" };
            let (veh, tire, sus, drv) = (
                c(&format!("{j}vehicle.json")),
                c(&format!("{j}{tire}")),
                c(&format!("{j}suspension.json")),
                c(driver),
            );
            // SAFETY: NUL-terminated paths that outlive the call; the C++ copies them.
            let p = unsafe {
                if dof == 24 {
                    lfdm24_new(
                        veh.as_ptr(),
                        tire.as_ptr(),
                        sus.as_ptr(),
                        drv.as_ptr(),
                        i32::from(nr),
                    )
                } else {
                    lfdm18_new(veh.as_ptr(), tire.as_ptr(), drv.as_ptr(), i32::from(nr))
                }
            };
            Peer {
                p,
                dof24: dof == 24,
            }
        }

        /// Their whole run from rest; the final speed.
        pub fn solve(&mut self) -> f64 {
            // SAFETY: `p` is a live solver of the right kind.
            unsafe {
                if self.dof24 {
                    lfdm24_solve(self.p)
                } else {
                    lfdm18_solve(self.p)
                }
            }
        }
    }

    impl Drop for Peer {
        fn drop(&mut self) {
            // SAFETY: made by the matching `_new`, freed once.
            unsafe {
                if self.dof24 {
                    lfdm24_free(self.p)
                } else {
                    lfdm18_free(self.p)
                }
            }
        }
    }
}
