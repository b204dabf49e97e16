"""The numbers of commonroad-vehicle-models 3.0.2 that symdyn's CommonRoad specs are
checked against: derivatives at seeded random states and inputs (and their unit tests'
points), the zero-initial-velocity runs (scipy's odeint, as their test), and their
parameter sets as symdyn --params files. Run by reference.sh."""

import csv
import json
import math
import os
from pathlib import Path

import numpy as np
from scipy.integrate import odeint

import vehiclemodels
from vehiclemodels.vehicle_parameters import setup_vehicle_parameters
from vehiclemodels.vehicle_dynamics_ks import vehicle_dynamics_ks
from vehiclemodels.vehicle_dynamics_kst import vehicle_dynamics_kst
from vehiclemodels.vehicle_dynamics_st import vehicle_dynamics_st
from vehiclemodels.vehicle_dynamics_std import vehicle_dynamics_std
from vehiclemodels.vehicle_dynamics_mb import vehicle_dynamics_mb
from vehiclemodels.init_ks import init_ks
from vehiclemodels.init_st import init_st
from vehiclemodels.init_std import init_std
from vehiclemodels.init_mb import init_mb

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "tests/data/commonroad"
PARAMS = ROOT / "model-spec/commonroad/params"
G = 9.81

# symdyn's names of every parameter (theirs, groups prefixed) and of every model's states.
BODY = ["a", "b", "m", "m_s", "m_uf", "m_ur", "I_Phi_s", "I_y_s", "I_z", "I_xz_s", "K_sf",
        "K_sdf", "K_sr", "K_sdr", "T_f", "T_r", "K_ras", "K_tsf", "K_tsr", "K_rad", "K_zt",
        "h_raf", "h_rar", "h_s", "I_uf", "I_ur", "I_y_w", "K_lt", "R_w", "T_sb", "T_se", "D_f",
        "D_r", "E_f", "E_r"]
STEER = ["min", "max", "v_min", "v_max"]
LONG = ["a_max", "v_min", "v_max", "v_switch"]
TIRE = ["p_cx1", "p_dx1", "p_dx3", "p_ex1", "p_kx1", "p_hx1", "p_vx1", "r_bx1", "r_bx2",
        "r_cx1", "r_ex1", "r_hx1", "p_cy1", "p_dy1", "p_dy3", "p_ey1", "p_ky1", "p_hy1",
        "p_hy3", "p_vy1", "p_vy3", "r_by1", "r_by2", "r_by3", "r_cy1", "r_ey1", "r_hy1",
        "r_vy1", "r_vy3", "r_vy4", "r_vy5", "r_vy6"]
STATES = {
    "ks": ["x", "y", "delta", "v", "psi"],
    "kst": ["x", "y", "delta", "v", "psi", "alpha"],
    "st": ["x", "y", "delta", "v", "psi", "psi_dot", "beta"],
    "std": ["x", "y", "delta", "v", "psi", "psi_dot", "beta", "omega_f", "omega_r"],
    "mb": ["x", "y", "delta", "v_x", "psi", "psi_dot", "phi", "phi_dot", "theta", "theta_dot",
           "v_y", "z", "v_z", "phi_uf", "phi_uf_dot", "v_y_uf", "z_uf", "v_z_uf", "phi_ur",
           "phi_ur_dot", "v_y_ur", "z_ur", "v_z_ur", "omega_lf", "omega_rf", "omega_lr",
           "omega_rr", "delta_y_f", "delta_y_r"],
}
# Which parameters each model declares.
USES = {
    "ks": ["a", "b"],
    "kst": ["a", "b", "trailer_l_wb"],
    "st": ["a", "b", "m", "I_z", "h_s", "tire_p_dy1", "tire_p_ky1"],
    "std": ["a", "b", "m", "I_z", "h_s", "R_w", "I_y_w", "T_sb", "T_se"] + [f"tire_{k}" for k in TIRE],
    "mb": BODY + [f"tire_{k}" for k in TIRE],
}
FUNCS = {"ks": vehicle_dynamics_ks, "kst": vehicle_dynamics_kst, "st": vehicle_dynamics_st,
         "std": vehicle_dynamics_std, "mb": vehicle_dynamics_mb}


def flat(p):
    out = {k: float(getattr(p, k)) for k in BODY if getattr(p, k) is not None}
    for k in STEER:
        out[f"steering_{k}"] = float(getattr(p.steering, k))
    for k in LONG:
        out[f"longitudinal_{k}"] = float(getattr(p.longitudinal, k))
    for k in TIRE:
        out[f"tire_{k}"] = float(getattr(p.tire, k))
    if p.trailer.l_wb is not None:
        out["trailer_l_wb"] = float(p.trailer.l_wb)
    return out


def params_files():
    PARAMS.mkdir(parents=True, exist_ok=True)
    names = {1: "Ford Escort", 2: "BMW 320i", 3: "VW Vanagon", 4: "semi-trailer truck"}
    for v in (1, 2, 3, 4):
        f = flat(setup_vehicle_parameters(v))
        for model, uses in USES.items():
            keys = uses + [f"steering_{k}" for k in STEER] + [f"longitudinal_{k}" for k in LONG]
            if any(k not in f for k in keys) or (model == "kst") != (v == 4):
                continue
            path = PARAMS / f"vehicle{v}_{model}.toml"
            with open(path, "w") as out:
                out.write(f"# CommonRoad vehicle {v} ({names[v]}) for commonroad_{model}: the values of\n")
                out.write("# commonroad-vehicle-models 3.0.2 (setup_vehicle_parameters), BSD-3-Clause,\n")
                out.write("# TU Munich (tests/data/commonroad/LICENSE). Written by tools/commonroad/reference.py.\n")
                for k in keys:
                    out.write(f"{k} = {f[k]!r}\n")


def sample(rng, model):
    """A random state and input in the ranges the models are used in."""
    n = len(STATES[model])
    x = list(rng.uniform(-1, 1, n) * 0.1)
    x[0], x[1] = rng.uniform(-100, 100, 2)
    x[2] = rng.uniform(-0.9, 0.9)
    # MB divides by the wheel-plane speeds, which it zeroes backwards: forward only.
    lo = 2.0 if model == "mb" else -10.0
    speed = rng.choice([rng.uniform(lo, 45), rng.uniform(-0.09, 0.09)], p=[0.9, 0.1])
    x[3] = speed
    x[4] = rng.uniform(-math.pi, math.pi)
    if model in ("st", "std", "mb"):
        x[5] = rng.uniform(-1, 1)
    if model in ("st", "std"):
        x[6] = rng.uniform(-0.3, 0.3)
    if model == "std":
        x[7], x[8] = rng.uniform(0, 140, 2)
    if model == "kst":
        x[5] = rng.uniform(-2.0, 2.0)
    if model == "mb":
        x[10] = rng.uniform(-2, 2)
        for i in (15, 20):
            x[i] = rng.uniform(-2, 2)
        x[16] = rng.uniform(0.005, 0.03)
        x[21] = rng.uniform(0.005, 0.03)
        x[11] = rng.uniform(-0.02, 0.02)
        for i in range(23, 27):
            x[i] = rng.uniform(0, 140)
        x[27], x[28] = rng.uniform(-0.05, 0.05, 2)
    u = [rng.uniform(-0.6, 0.6), rng.uniform(-12, 12)]
    return x, u


def derivatives():
    rng = np.random.default_rng(20261225)
    for model, f in FUNCS.items():
        p = setup_vehicle_parameters(4 if model == "kst" else 2)
        n = len(STATES[model])
        with open(DATA / f"derivatives_{model}.csv", "w", newline="") as out:
            w = csv.writer(out)
            w.writerow(STATES[model] + ["v_delta", "a_long"] + [f"d_{s}" for s in STATES[model]])
            for _ in range(100):
                x, u = sample(rng, model)
                d = f(list(x), list(u), p)
                w.writerow([repr(float(v)) for v in x + u + list(d)])


# The multi-body model's final states of their zero-initial-velocity test
# (test_zeroInitialVelocity.py of their repository, 2020a; 3.0.2 ships no such test, and
# odeint stops on 3.0.2's MB from rest): their numbers, compared within their 1e-2.
MB_GT_2020A = {
    "rolling": [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -0.0000000003174207, 0.0000000848065981, -0.0013834133396573, -0.0020336367252011, -0.0000000247286655, 0.0176248518072475, 0.0071655470428753, 0.0000000006677358, -0.0000001709775865, 0.0000001839820148, 0.0186763737562366, 0.0003752526345970, 0.0000000006728055, -0.0000001734436431, 0.0000001850020879, 0.0154621865353889, 0.0000251622262094, -0.0000174466440656, -0.0000174466440656, -0.0000014178345014, -0.0000014178345014, 0.0000000008088692, 0.0000000008250785],
    "braking": [3.9830932439714273, -0.0601543816394762, 0.0, -8.0013986587693893, -0.0026467910011602, -0.0053025639381130, -0.0019453336082831, -0.0002270008481486, -0.0431740570135473, -0.0305313864800163, 0.1053033709671264, 0.0185102262795369, 0.0137681838589757, -0.0003400843778018, -0.0000161129034355, 0.0994502177784092, 0.0256268504637763, 0.0034700280714177, -0.0002562443897593, -0.0000034699487925, 0.1128675292571426, 0.0086968977905411, -0.0020987862166353, -0.0000183158385631, -0.0000183158385631, -0.0000095073736467, -0.0000095073736467, -0.0016872664171374, -0.0012652511246015],
    "accelerate_and_steer": [1.6869441956852231, 0.0041579276718349, 0.1500000000000001, 3.1967387404602654, 0.3387575860582390, 0.8921302762726965, -0.0186007698209413, -0.0556855538608812, 0.0141668816602887, 0.0108112584162600, -0.6302339461329982, 0.0172692751292486, 0.0025948291288222, -0.0042209020256358, -0.0115749221900647, 0.4525764527765288, 0.0161366380049974, -0.0012354790918115, -0.0023647389844973, -0.0072210348979615, -1.8660984955372673, 0.0179591511062951, 0.0010254111038481, 11.1322413877606117, 7.5792605585643713, 308.3079237740076906, 310.8801727728298374, -0.0196922024889714, -0.0083685253175425],
    "steer_left": [0.0, 0.0, 0.15, 0.0, 0.0, 0.0, 0.0003021160057306, 0.0115474648881108, -0.0013797955031689, -0.0019233204598741, -0.0065044050021887, 0.0176248291065725, 0.0071641239008779, 0.0001478513434683, 0.0092020911982902, -0.0178028732533553, 0.0186751057310096, 0.0003566948613572, 0.0001674970785214, 0.0015871955172538, -0.0175512251679294, 0.0154636630992985, 0.0000482191918813, -0.0000173442953338, -0.0000174708138706, -0.0000014178345014, -0.0000014178345014, 0.0002293337149155, 0.0003694012334077],
}
# Their published KS and ST finals (the same test; t = 1 s).
GT_2020A = {
    "braking": {"ks": [-3.4335000000000013, 0.0, 0.0, -6.8670000000000018, 0.0],
                "st": [-3.4335000000000013, 0.0, 0.0, -6.8670000000000018, 0.0, 0.0, 0.0]},
    "accelerate_and_steer": {"ks": [3.0845676868494927, 0.1484249221523042, 0.15, 6.1803000000000017, 0.1203664469224163],
                             "st": [3.0731976046859715, 0.2869835398304389, 0.15, 6.1802999999999999, 0.1097747074946325, 0.3248268063223301, 0.0697547542798040]},
}


def zero_velocity():
    """1 s from rest (their test's four inputs): KS and ST by odeint on 3.0.2 to t = 1,
    and their published finals."""
    p = setup_vehicle_parameters(2)
    init = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    x0 = {"ks": init_ks(init), "st": init_st(list(init)), "mb": init_mb(init, p)}
    t = np.linspace(0.0, 1.0, 10001)
    cases = {"rolling": [0.0, 0.0], "braking": [0.0, -0.7 * G],
             "accelerate_and_steer": [0.15, 0.63 * G], "steer_left": [0.15, 0.0]}
    out = {"t_end": 1.0, "x0": {m: [float(v) for v in x] for m, x in x0.items()}, "cases": {}}
    for name, u in cases.items():
        res = {}
        for model in ("ks", "st"):
            f = FUNCS[model]
            x = odeint(lambda x, _t: f(list(x), u, p), x0[model], t, rtol=1e-12, atol=1e-12)
            res[model] = [float(v) for v in x[-1]]
        # MB by classical RK4 at 1e-4 s (odeint stops on it): the final state, or the time
        # a state became non-finite.
        x = np.array(x0["mb"], float)
        h = 1e-4
        stop = None
        f = FUNCS["mb"]
        with np.errstate(all="ignore"):
            for k in range(10000):
                fx = lambda y: np.array(f(list(y), u, p))
                k1 = fx(x)
                k2 = fx(x + 0.5 * h * k1)
                k3 = fx(x + 0.5 * h * k2)
                k4 = fx(x + h * k3)
                x = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
                if not np.all(np.isfinite(x)):
                    stop = (k + 1) * h
                    break
        rk4 = {"non_finite_at": stop} if stop is not None else {"final": [float(v) for v in x]}
        published = dict(GT_2020A.get(name, {}))
        published["mb"] = MB_GT_2020A[name]
        out["cases"][name] = {"u": u, "odeint_3_0_2": res, "mb_rk4_3_0_2": rk4,
                              "published_2020a": published}
    with open(DATA / "zero_velocity.json", "w") as f:
        json.dump(out, f, indent=1)


# Their unit tests' points and published derivatives (test_derivatives.py of 3.0.2;
# vehicle 2, KST vehicle 4, u = [0.15, 0.63 g]).
UNIT = {
    "ks": ([3.9579422297936526, 0.0391650102771405, 0.0378491427211811, 16.3546957860883566, 0.0294717351052816],
           [16.3475935934250209, 0.4819314886013121, 0.15, 5.1464424102339752, 0.2401426578627629]),
    "kst": ([3.9579422297936526, 0.0391650102771405, 0.0378491427211811, 16.3546957860883566, 0.0294717351052816, 0.0294717351052816],
            [16.3475935934250209, 0.4819314886013121, 0.15, 5.501539201758522, 0.1720297150523055, -0.23152742969444276]),
    "st": ([2.0233348142065677, 0.0041907137716636, 0.0197545248559617, 15.7216236334290116, 0.0025857914776859, 0.0529001056654038, 0.0033012170610298],
           [15.7213512030862397, 0.0925527979719355, 0.15, 5.3536773276413925, 0.0529001056654038, 0.6435589397748606, 0.0313297971641291]),
    "std": ([2.0233348142065677, 0.0041907137716636, 0.0197545248559617, 15.7216236334290116, 0.0025857914776859, 0.0529001056654038, 0.0033012170610298, 53.6551710641082451, 56.7917911784219598],
            [15.72135120308624, 0.09255279797193551, 0.15, 11.359186518121511, 0.0529001056654038, 0.5870894694428362, -0.007910389538735838, -1403.4833546513996, 72.25313872307531]),
}


def unit_points():
    """Their unit tests' points: the published derivatives and what 3.0.2 computes there
    (its STD differs from its own published numbers), and MB's point and numbers."""
    import inspect
    import vehiclemodels.unit_tests.test_derivatives as t
    src = inspect.getsource(t)
    out = {}
    for model, (x, gt) in UNIT.items():
        p = setup_vehicle_parameters(4 if model == "kst" else 2)
        out[model] = {"x": x, "u": [0.15, 0.63 * G], "published": gt,
                      "computed_3_0_2": list(FUNCS[model](list(x), [0.15, 0.63 * G], p))}
    # MB: the point and the ground truth as the test file writes them.
    def array_after(name):
        i = src.index(name + " = [")
        j = src.index("]", i)
        return [float(v) for v in src[i + len(name) + 4:j].replace("\n", " ").split(",")]
    x_mb = array_after("x_mb")
    gt_mb = array_after("f_mb_gt")
    p = setup_vehicle_parameters(2)
    out["mb"] = {"x": x_mb, "u": [0.15, 0.63 * G], "published": gt_mb,
                 "computed_3_0_2": list(vehicle_dynamics_mb(list(x_mb), [0.15, 0.63 * G], p))}
    with open(DATA / "unit_tests.json", "w") as f:
        json.dump(out, f, indent=1)


def inits():
    """Their init functions at a few short states (symdyn's `commonroad init` checks)."""
    rows = []
    for v in (1, 2, 3):
        p = setup_vehicle_parameters(v)
        for s in ([0.0, 0.0, 0.0, 15.0, 0.0, 0.0, 0.0], [1.0, -2.0, 0.05, 20.0, 0.3, 0.2, 0.02]):
            rows.append({"vehicle": v, "state": s, "ks": init_ks(s), "st": init_st(list(s)),
                         "std": init_std(list(s), p), "mb": init_mb(s, p)})
    with open(DATA / "init.json", "w") as f:
        json.dump(rows, f, indent=1)


def licence():
    src = Path(vehiclemodels.__file__).resolve().parents[1]
    lic = next(src.glob("commonroad_vehicle_models-3.0.2.dist-info/LICENSE*"))
    text = lic.read_text()
    (DATA / "LICENSE").write_text(
        "The numbers in this folder and in model-spec/commonroad/params/ were computed by\n"
        "commonroad-vehicle-models 3.0.2 (tools/commonroad/reference.py); its licence:\n\n" + text)


if __name__ == "__main__":
    DATA.mkdir(parents=True, exist_ok=True)
    params_files()
    derivatives()
    zero_velocity()
    unit_points()
    inits()
    licence()
    print("wrote", DATA, "and", PARAMS)
