//! The `vehicle14` variants behind one type: they share one body spec, so their states,
//! inputs and outputs are the same, and a scenario picks the tyre at run time. Their
//! parameters are the body's (the same indices in every variant) followed by the tyre
//! records of the variant (none, or a .tir file's coefficients per axle), so a parameter
//! vector is a slice of the variant's length. Indices of the names the controllers use are resolved once, by name, so a
//! renamed state in the spec is an error here, not a silent wrong column.

use serde::Deserialize;
use symdyn_models::{
    vehicle14_calspan, vehicle14_dugoff, vehicle14_linear, vehicle14_magic_formula, vehicle14_tir,
    vehicle14_tir52, ModelInfo,
};

/// States of `vehicle14`.
pub const N_STATES: usize = vehicle14_linear::N_STATES;
/// Inputs.
pub const N_INPUTS: usize = vehicle14_linear::N_INPUTS;
/// Parameters of the body (every variant's first parameters; a .tir variant has its
/// tyre records after them).
pub const N_BODY_PARAMS: usize = vehicle14_linear::N_PARAMS;
/// Outputs.
pub const N_OUTPUTS: usize = vehicle14_linear::N_OUTPUTS;

/// The tyre model of a variant.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Variant {
    /// Linear tyre (checks only: no saturation).
    Linear,
    /// Dugoff.
    Dugoff,
    /// Magic Formula (Bakker 1987 set).
    MagicFormula,
    /// Calspan.
    Calspan,
    /// Magic Formula 6.1/6.2 from .tir files (`[tyres]`), coefficients at run time.
    Tir,
    /// Magic Formula 5.2 or PAC2002 from .tir files.
    Tir52,
}

impl Variant {
    /// All variants.
    pub const ALL: [Variant; 6] = [
        Variant::Linear,
        Variant::Dugoff,
        Variant::MagicFormula,
        Variant::Calspan,
        Variant::Tir,
        Variant::Tir52,
    ];

    /// As scenario files and the CLI spell it.
    pub fn name(self) -> &'static str {
        match self {
            Variant::Linear => "linear",
            Variant::Dugoff => "dugoff",
            Variant::MagicFormula => "magic_formula",
            Variant::Calspan => "calspan",
            Variant::Tir => "tir",
            Variant::Tir52 => "tir52",
        }
    }

    /// Whether its tyre coefficients come from .tir files.
    pub fn is_tir(self) -> bool {
        matches!(self, Variant::Tir | Variant::Tir52)
    }
}

impl std::fmt::Display for Variant {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Variant {
    type Err = String;

    /// By [`Variant::name`]; the error lists the valid names.
    fn from_str(s: &str) -> Result<Self, String> {
        Variant::ALL
            .into_iter()
            .find(|v| v.name() == s)
            .ok_or_else(|| {
                let names: Vec<&str> = Variant::ALL.iter().map(|v| v.name()).collect();
                format!("unknown variant `{s}`; valid: {}", names.join(", "))
            })
    }
}

/// `rhs` of a variant with its parameters bound.
pub type Rhs =
    Box<dyn Fn(f64, &[f64; N_STATES], &[f64; N_INPUTS], &mut [f64; N_STATES]) + Send + Sync>;
/// `jacobian` with the parameters bound.
pub type Jac = Box<
    dyn Fn(f64, &[f64; N_STATES], &[f64; N_INPUTS], &mut [[f64; N_STATES]; N_STATES]) + Send + Sync,
>;
/// `outputs` with the parameters bound.
pub type Outs =
    Box<dyn Fn(f64, &[f64; N_STATES], &[f64; N_INPUTS], &mut [f64; N_OUTPUTS]) + Send + Sync>;

/// A variant's functions with one parameter vector bound (converted to the generated
/// `Params` once, not at every call).
pub struct Bound {
    /// Right-hand side.
    pub rhs: Rhs,
    /// State Jacobian.
    pub jacobian: Jac,
    /// Outputs.
    pub outputs: Outs,
}

/// Cars per call of the lane functions (`NAME::lanes`: four f64 lanes, one AVX2 register).
pub const LANES: usize = 4;

/// A state (or input) vector of every lane: `x[i][l]` is entry `i` of lane `l`.
pub type Lanes<const N: usize> = symdyn_runtime::ensemble::Lanes<N, LANES>;

/// `lanes::rhs` of a variant with one parameter vector bound per lane.
pub type LaneRhs =
    Box<dyn Fn(f64, &Lanes<N_STATES>, &Lanes<N_INPUTS>, &mut Lanes<N_STATES>) + Send + Sync>;
/// `lanes::rhs_and_jacobian` with the parameters bound: `dx` and `jac[i][j][l]`.
pub type LaneJac = Box<
    dyn Fn(
            f64,
            &Lanes<N_STATES>,
            &Lanes<N_INPUTS>,
            &mut Lanes<N_STATES>,
            &mut [Lanes<N_STATES>; N_STATES],
        ) + Send
        + Sync,
>;

/// A variant's lane functions with each lane's parameter vector bound.
pub struct BoundLanes {
    /// Right-hand side of every lane.
    pub rhs: LaneRhs,
    /// Right-hand side and state Jacobian of every lane.
    pub jacobian: LaneJac,
}

/// One variant's generated functions.
#[derive(Clone, Copy)]
pub struct Vehicle {
    /// Which one.
    pub variant: Variant,
    /// Names and units.
    pub info: &'static ModelInfo,
    /// Initial state (static equilibrium at rest).
    pub x0: [f64; N_STATES],
    /// Default parameters (the variant's length: `info.n_params()`).
    pub p0: &'static [f64],
    /// The functions with the parameters `p` (of length `p0.len()`) bound; `None` for a
    /// vector of another length.
    pub bind: Binder,
    /// The lane functions with one parameter vector per lane bound (`LANES` of them,
    /// each of the variant's length); `None` for a variant generated without them (the
    /// .tir cars, whose tyre records would double the crate) or a wrong length.
    pub bind_lanes: fn(&[&[f64]]) -> Option<BoundLanes>,
    /// The indices of the names the scenarios use: [`IX`], with the parameters' found by
    /// name in a model from a file.
    pub ix: Ix,
}

/// How a [`Vehicle`] binds its parameters.
#[derive(Clone, Copy)]
pub enum Binder {
    /// The registry's typed functions of a variant.
    Typed(fn(&[f64]) -> Option<Bound>),
    /// Any model through its `ModelInfo`'s slice functions (a spec compiled at run time).
    Info(&'static ModelInfo),
}

fn bind_info(info: &'static ModelInfo, p: &[f64]) -> Option<Bound> {
    if p.len() != info.n_params() {
        return None;
    }
    let p: std::sync::Arc<[f64]> = p.into();
    let (p1, p2) = (p.clone(), p.clone());
    // The shapes are the car's, checked when the model was taken: the calls cannot fail.
    Some(Bound {
        rhs: Box::new(move |t, x, u, dx| {
            let _ = (info.rhs)(t, x, u, &p, dx);
        }),
        jacobian: Box::new(move |t, x, u, j| {
            let _ = (info.jacobian)(t, x, u, &p1, j.as_flattened_mut());
        }),
        outputs: Box::new(move |t, x, u, y| {
            let _ = (info.outputs)(t, x, u, &p2, y);
        }),
    })
}

macro_rules! vehicle {
    ($v:expr, $m:ident) => {
        vehicle!($v, $m, |ps| {
            let ps: Vec<$m::Params> = ps
                .iter()
                .map(|p| Some($m::Params::from_array((*p).try_into().ok()?)))
                .collect::<Option<_>>()?;
            let ps: [$m::Params; LANES] = ps.try_into().ok()?;
            let pj = ps;
            Some(BoundLanes {
                rhs: Box::new(move |t, x, u, dx| $m::lanes::rhs(&[t; LANES], x, u, &ps, dx)),
                jacobian: Box::new(move |t, x, u, dx, j| {
                    $m::lanes::rhs_and_jacobian(&[t; LANES], x, u, &pj, dx, j)
                }),
            })
        })
    };
    ($v:expr, $m:ident, $lanes:expr) => {
        Vehicle {
            variant: $v,
            info: symdyn_models::find(stringify!($m)).expect("variant is registered"),
            x0: $m::X0,
            p0: &$m::PARAM_DEFAULTS,
            ix: IX,
            bind: Binder::Typed(|p| {
                let p = $m::Params::from_array(p.try_into().ok()?);
                let (p1, p2) = (p.clone(), p.clone());
                Some(Bound {
                    rhs: Box::new(move |t, x, u, dx| $m::rhs(t, x, u, &p, dx)),
                    jacobian: Box::new(move |t, x, u, j| $m::jacobian(t, x, u, &p1, j)),
                    outputs: Box::new(move |t, x, u, y| $m::outputs(t, x, u, &p2, y)),
                })
            }),
            bind_lanes: $lanes,
        }
    };
}

impl Vehicle {
    /// The generated code of `variant`.
    pub fn new(variant: Variant) -> Vehicle {
        match variant {
            Variant::Linear => vehicle!(variant, vehicle14_linear),
            Variant::Dugoff => vehicle!(variant, vehicle14_dugoff),
            Variant::MagicFormula => vehicle!(variant, vehicle14_magic_formula),
            Variant::Calspan => vehicle!(variant, vehicle14_calspan),
            Variant::Tir => vehicle!(variant, vehicle14_tir, |_| None),
            Variant::Tir52 => vehicle!(variant, vehicle14_tir52, |_| None),
        }
    }

    /// A model from a file in the place of `variant`'s car: its states, inputs and
    /// outputs must be the car's, in the car's order (what the scenario engine indexes),
    /// its parameters are found by name (a copy of the body may add, drop or reorder
    /// them). The error names the model's and the car's name where they differ.
    pub fn from_info(variant: Variant, info: &'static ModelInfo) -> Result<Vehicle, String> {
        let car = Vehicle::new(variant);
        let kinds = [
            ("state", info.state_names, car.info.state_names),
            ("input", info.input_names, car.info.input_names),
            ("output", info.output_names, car.info.output_names),
        ];
        for (kind, have, want) in kinds {
            for (k, w) in want.iter().enumerate() {
                match have.get(k) {
                    Some(h) if h == w => {}
                    Some(h) => {
                        return Err(format!(
                            "model `{}` ({}): {kind} {k} is `{h}`, where the scenario's car \
                             (`{}`) has `{w}`: a model in the car's place declares the car's \
                             {kind}s in the car's order",
                            info.name, info.spec, car.info.name
                        ))
                    }
                    None => {
                        return Err(format!(
                            "model `{}` ({}) has no {kind} `{w}`, which the scenario's car \
                             (`{}`) has as {kind} {k}",
                            info.name, info.spec, car.info.name
                        ))
                    }
                }
            }
            if have.len() > want.len() {
                return Err(format!(
                    "model `{}` ({}) has {kind} `{}`, which the scenario's car (`{}`) has not",
                    info.name,
                    info.spec,
                    have[want.len()],
                    car.info.name
                ));
            }
        }
        let param = |i: usize| -> Result<usize, String> {
            let w = car.info.param_names[i];
            info.param_names
                .iter()
                .position(|n| *n == w)
                .ok_or_else(|| {
                    format!(
                        "model `{}` ({}) has no parameter `{w}`, which the scenario's car (`{}`) \
                     needs",
                        info.name, info.spec, car.info.name
                    )
                })
        };
        let mut ix = IX;
        for f in [
            &mut ix.p_m_s,
            &mut ix.p_m_u,
            &mut ix.p_a,
            &mut ix.p_b,
            &mut ix.p_t_f,
            &mut ix.p_t_r,
            &mut ix.p_h,
            &mut ix.p_h_rc,
            &mut ix.p_r_e,
            &mut ix.p_i_s,
            &mut ix.p_mu,
            &mut ix.p_i_zz,
            &mut ix.p_c_alpha_f,
            &mut ix.p_c_alpha_r,
            &mut ix.p_c_kappa,
            &mut ix.p_g,
        ] {
            *f = param(*f)?;
        }
        let x0: [f64; N_STATES] = info
            .x0
            .try_into()
            .map_err(|_| format!("model `{}`: X0 has {} values", info.name, info.x0.len()))?;
        Ok(Vehicle {
            variant,
            info,
            x0,
            p0: info.param_defaults,
            bind: Binder::Info(info),
            bind_lanes: |_| None,
            ix,
        })
    }

    /// The car of `sc`: its model from a file, or its variant's.
    pub fn of(sc: &crate::scenario::Scenario) -> Vehicle {
        match &sc.car {
            Some(c) => c.0,
            None => Vehicle::new(sc.variant),
        }
    }

    /// `bind` for a vector known to be the variant's (a scenario's parameters).
    pub fn bound(&self, p: &[f64]) -> Bound {
        self.bind(p)
            .expect("a parameter vector of the variant's length")
    }

    /// The functions with the parameters `p` bound; `None` for a vector of another
    /// length.
    pub fn bind(&self, p: &[f64]) -> Option<Bound> {
        match self.bind {
            Binder::Typed(f) => f(p),
            Binder::Info(info) => bind_info(info, p),
        }
    }

    /// Names of the states as a fixed-size array (for the runtime's error messages).
    pub fn state_names(&self) -> &'static [&'static str; N_STATES] {
        self.info
            .state_names
            .try_into()
            .expect("every variant has N states")
    }
}

/// Corner order of every per-corner array: fl, fr, rl, rr.
pub const CORNERS: [&str; 4] = ["fl", "fr", "rl", "rr"];

/// Indices of the names the scenarios and controllers use.
#[derive(Clone, Copy, Debug)]
pub struct Ix {
    /// States: v_x, v_y, r, psi, x, y, phi, dphi, theta.
    pub v_x: usize,
    /// Lateral speed.
    pub v_y: usize,
    /// Yaw rate.
    pub r: usize,
    /// Yaw angle.
    pub psi: usize,
    /// Position x.
    pub x: usize,
    /// Position y.
    pub y: usize,
    /// Roll angle.
    pub phi: usize,
    /// Roll rate.
    pub dphi: usize,
    /// Pitch angle.
    pub theta: usize,
    /// Wheel spins.
    pub omega: [usize; 4],
    /// Input: steering-wheel angle.
    pub delta_sw: usize,
    /// Inputs: drive torques.
    pub t_d: [usize; 4],
    /// Inputs: brake torques.
    pub t_b: [usize; 4],
    /// Inputs: road heights.
    pub z_r: [usize; 4],
    /// Inputs: actuator forces.
    pub f_a: [usize; 4],
    /// Outputs: accelerations and sideslip.
    pub a_x: usize,
    /// Lateral acceleration.
    pub a_y: usize,
    /// Sideslip angle.
    pub beta: usize,
    /// Slip angles.
    pub alpha: [usize; 4],
    /// Slip ratios.
    pub kappa: [usize; 4],
    /// Tyre forces.
    pub f_x: [usize; 4],
    /// Lateral tyre forces.
    pub f_y: [usize; 4],
    /// Normal forces.
    pub f_z: [usize; 4],
    /// Aligning moments.
    pub m_z: [usize; 4],
    /// Parameters used by the controllers and the path geometry.
    pub p_m_s: usize,
    /// Unsprung mass.
    pub p_m_u: usize,
    /// CG to front axle.
    pub p_a: usize,
    /// CG to rear axle.
    pub p_b: usize,
    /// Track widths.
    pub p_t_f: usize,
    /// Rear track.
    pub p_t_r: usize,
    /// CG height.
    pub p_h: usize,
    /// Roll-centre height.
    pub p_h_rc: usize,
    /// Rolling radius.
    pub p_r_e: usize,
    /// Steering ratio.
    pub p_i_s: usize,
    /// Road friction.
    pub p_mu: usize,
    /// Yaw inertia.
    pub p_i_zz: usize,
    /// Cornering stiffness of one front tyre.
    pub p_c_alpha_f: usize,
    /// Cornering stiffness of one rear tyre.
    pub p_c_alpha_r: usize,
    /// Longitudinal slip stiffness.
    pub p_c_kappa: usize,
    /// Gravity.
    pub p_g: usize,
}

/// The indices of the car: the generated index modules of the body that every variant
/// shares (so a name removed from the spec fails this build, not a run).
pub const IX: Ix = {
    use symdyn_models::vehicle14_linear::{input, output, param, state};
    Ix {
        v_x: state::v_x,
        v_y: state::v_y,
        r: state::r,
        psi: state::psi,
        x: state::x,
        y: state::y,
        phi: state::phi,
        dphi: state::dphi,
        theta: state::theta,
        omega: [
            state::omega_fl,
            state::omega_fr,
            state::omega_rl,
            state::omega_rr,
        ],
        delta_sw: input::delta_sw,
        t_d: [input::T_d_fl, input::T_d_fr, input::T_d_rl, input::T_d_rr],
        t_b: [input::T_b_fl, input::T_b_fr, input::T_b_rl, input::T_b_rr],
        z_r: [input::z_r_fl, input::z_r_fr, input::z_r_rl, input::z_r_rr],
        f_a: [input::F_a_fl, input::F_a_fr, input::F_a_rl, input::F_a_rr],
        a_x: output::a_x,
        a_y: output::a_y,
        beta: output::beta,
        alpha: [
            output::alpha_fl,
            output::alpha_fr,
            output::alpha_rl,
            output::alpha_rr,
        ],
        kappa: [
            output::kappa_fl,
            output::kappa_fr,
            output::kappa_rl,
            output::kappa_rr,
        ],
        f_x: [
            output::F_x_fl,
            output::F_x_fr,
            output::F_x_rl,
            output::F_x_rr,
        ],
        f_y: [
            output::F_y_fl,
            output::F_y_fr,
            output::F_y_rl,
            output::F_y_rr,
        ],
        f_z: [
            output::F_z_fl,
            output::F_z_fr,
            output::F_z_rl,
            output::F_z_rr,
        ],
        m_z: [
            output::M_z_fl,
            output::M_z_fr,
            output::M_z_rl,
            output::M_z_rr,
        ],
        p_m_s: param::m_s,
        p_m_u: param::m_u,
        p_a: param::a,
        p_b: param::b,
        p_t_f: param::t_f,
        p_t_r: param::t_r,
        p_h: param::h,
        p_h_rc: param::h_rc,
        p_r_e: param::R_e,
        p_i_s: param::i_s,
        p_mu: param::mu,
        p_i_zz: param::I_zz,
        p_c_alpha_f: param::C_alpha_f,
        p_c_alpha_r: param::C_alpha_r,
        p_c_kappa: param::C_kappa,
        p_g: param::g,
    }
};

/// The plausible magnitude of each state of a passenger car: far beyond any manoeuvre
/// (200 m/s, 1 m of suspension travel, 90 deg of roll or pitch, 1000 rad/s of wheel
/// spin), so only a numerical blow-up reaches them.
pub fn state_limits(info: &ModelInfo) -> [f64; N_STATES] {
    let mut l = [f64::INFINITY; N_STATES];
    for (k, n) in info.state_names.iter().enumerate().take(N_STATES) {
        l[k] = match *n {
            "v_x" | "v_y" => 200.0,
            "r" | "dtheta" | "dphi" => 50.0,
            "theta" | "phi" => std::f64::consts::FRAC_PI_2,
            "z_s" => 1.0,
            "dz_s" => 50.0,
            n if n.starts_with("z_u") => 1.0,
            n if n.starts_with("dz_u") => 100.0,
            n if n.starts_with("omega") => 1000.0,
            _ => f64::INFINITY,
        };
    }
    l
}
