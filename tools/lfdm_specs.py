#!/usr/bin/env python3
"""Writes the four UW-SBEL car files of model-spec/lfdm/ ({sedan,hmmwv}{18,24}.model) and
the parameter files of assets/lfdm/params/ from the JSON files of a copy of
uwsbel/low-fidelity-dynamic-models (MIT): their maps become tables, their scalars the
records' defaults, so the numbers in those files are theirs, copied by a program.

    python3 tools/lfdm_specs.py PATH/wheeled_vehicle_models .

The library files (tmeasy.model, powertrain.model, dof18.model, dof24.model) are
written by hand; this script reads their parameter bounds.
"""
import json, re, sys, textwrap

SRC = sys.argv[1] if len(sys.argv) > 1 else 'wheeled_vehicle_models'
ROOT = sys.argv[2] if len(sys.argv) > 2 else '.'
J = SRC + '/18dof/data/json/'
J18 = J
J24 = SRC + '/24dof/data/json/'
def num(v):
    s=repr(float(v))
    return s
def arr(vals, indent='        '):
    s=', '.join(num(v) for v in vals)
    return '\n'.join(textwrap.wrap(s, 80, initial_indent=indent, subsequent_indent=indent))
def table(name, doc, pairs, scale=None):
    xs=[p[0] for p in pairs]; ys=[p[1] for p in pairs]
    sc=' * RPM' if scale else ''
    return f"""/// {doc}
table {name} {{
    x = [
{arr(xs)}
    ]{sc};
    y = [
{arr(ys)}
    ];
}}
"""
def gear_table(r):
    return table('gear_ratio', 'Gear ratio (wheel to crank speed, the final drive included) over the gear index (0 = first).', [(i, v) for i, v in enumerate(r)])
VEH_FIELDS=[('a','a'),('b','b'),('m','m'),('h','h'),('jz','jz'),('jx','jx'),('jxz','jxz'),('cf','cf'),('cr','cr'),('muf','muf'),('mur','mur'),('hrcf','hrcf'),('hrcr','hrcr'),('krof','krof'),('kror','kror'),('brof','brof'),('bror','bror'),('max_steer','maxSteer'),('max_brake_torque','maxBrakeTorque'),('crank_inertia','crankInertia')]
def veh_values(car):
    d=json.load(open(J+car+'/vehicle.json'))
    return {k: d[j] for k,j in VEH_FIELDS}
def maps(car, tc, jdir=None):
    d=json.load(open((jdir or J)+car+'/vehicle.json'))
    out = "const RPM = PI / 30.0;\n\n"
    out += table('torque_map', 'Full-load engine torque [N m] over crank speed (their map in rpm).', d['torqueMap'], True) + "\n"
    out += table('losses_map', 'Engine losses [N m] over crank speed (their map in rpm), added to the torque.', d['lossesMap'], True) + "\n"
    out += gear_table(d['gearRatios']) + "\n"
    if tc:
        out += table('capacity_factor_map', 'Torque converter capacity factor over the speed ratio.', d['capacityFactorMap']) + "\n"
        out += table('torque_ratio_map', 'Torque converter torque ratio over the speed ratio.', d['torqueRatioMap']) + "\n"
    return out
W = ['lf', 'rf', 'lr', 'rr']
NAMES = {'lf': 'left front', 'rf': 'right front', 'lr': 'left rear', 'rr': 'right rear'}

HEADER = """/// {title}
///
/// Numbers from their `{dof}dof/data/json/{car}/` files (uwsbel/low-fidelity-dynamic-models,
/// MIT licence, Copyright (c) 2023 Simulation-Based Engineering Laboratory): the maps
/// here, the scalars as the defaults of the records (`--params` replaces them).
use "{lib}";

"""

def inputs_block(lags):
    s = """    /// Steering input in [-1, 1] (their sign: -1 is a full left turn).
    input steering;
    /// Throttle in [0, 1].
    input throttle;
    /// Brake in [0, 1].
    input braking;
    /// The gear index (0 = first), set by the shift controller between steps.
    input gear;
"""
    for name, doc in lags:
        s += f"    /// {doc}\n    input {name};\n"
    return s

def nr_consts(jdir, car):
    t = json.load(open(jdir + car + '/tmeasyNr.json'))
    return f"""/// The tyre's size and load index (their `tmeasyNr.json`): codegen-time constants, so
/// that the curve parameters they give are folded into the code.
const TYRE_LOAD_INDEX = {num(t['loadIndex'])};
/// Tyre width [m].
const TYRE_WIDTH = {num(t['width'])};
/// Rim radius [m].
const TYRE_RIM_RADIUS = {num(t['rimRadius'])};
/// Inflation pressures at the load index and in use (their file gives none: 1 and 1).
const TYRE_P_LI = 1.0;
const TYRE_P_USE = 1.0;

"""

def veh_record(name, car, fields, lib_text, jdir, doc):
    d = json.load(open(jdir + car + '/vehicle.json'))
    lines = [f"/// {doc}", f"params {name} {{"]
    for k, j in fields:
        m = re.search(r"param " + k + r" = [^ ]+ (in [^;]+);", lib_text)
        lines.append(f"    param {k} = {num(d[j])} {m.group(1)};")
    lines.append("}")
    return "\n".join(lines) + "\n"

PT_NO_TC = """    let ratio = gear_ratio(gear);
    let w_crank = 0.25 * (w_lf + w_rf + w_lr + w_rr) / ratio;
    let engine = drive_torque(throttle, torque_map(w_crank), losses_map(w_crank));
    let torque_t = no_reverse_at_rest(u, engine / ratio);
    let w_out = w_crank;
"""
PT_TC = """    let ratio = gear_ratio(gear);
    let w_wheels = 0.25 * (w_lf + w_rf + w_lr + w_rr);
    let w_out = w_wheels / ratio;
    let sr = tc_speed_ratio(w_crank, w_out);
    let sr_map = tc_map_ratio(sr);
    let (t_in, t_out) =
        torque_converter(w_crank, sr, capacity_factor_map(sr_map), torque_ratio_map(sr_map));
    let torque_t = no_reverse_at_rest(u, t_out / ratio);
    let engine = drive_torque(throttle, torque_map(w_crank), losses_map(w_crank));
    der w_crank = (1.0 / veh.crank_inertia) * (engine + t_in);
"""
WHEELS = """    // Four-wheel drive: half the torque to each axle, then a limited-slip split.
    let (tq_lf, tq_rf) = differential_split(torque_t * 0.5, 2.0, w_lf, w_rf);
    let (tq_lr, tq_rr) = differential_split(torque_t * 0.5, 2.0, w_lr, w_rr);
    let brake = veh.max_brake_torque * braking;
    der w_lf = wheel_accel(tyre.jw, tq_lf, my_lf, brake, w_lf, fx_lf, rs_lf);
    der w_rf = wheel_accel(tyre.jw, tq_rf, my_rf, brake, w_rf, fx_rf, rs_rf);
    der w_lr = wheel_accel(tyre.jw, tq_lr, my_lr, brake, w_lr, fx_lr, rs_lr);
    der w_rr = wheel_accel(tyre.jw, tq_rr, my_rr, brake, w_rr, fx_rr, rs_rr);
    // The front tyres' forces into the body frame.
    let fxb_lf = fx_lf * delta.cos() - fy_lf * delta.sin();
    let fyb_lf = fx_lf * delta.sin() + fy_lf * delta.cos();
    let fxb_rf = fx_rf * delta.cos() - fy_rf * delta.sin();
    let fyb_rf = fx_rf * delta.sin() + fy_rf * delta.cos();
"""
OUTS = """    /// Crank speed [rad/s].
    output engine_omega = w_crank;
    /// The speed the shift logic compares with its map: the gearbox input [rad/s].
    output shift_speed = w_out;
"""

def tyre_call(kind, w, fz, rs, vsx, vsy, d):
    if kind == 'nr':
        return f"    let (fx_{w}, fy_{w}, my_{w}) = tmeasy_nr(tyre, pn, pnmax, {fz}, {rs}, {vsx}, {vsy}, w_{w}, {d});\n"
    return (f"    let (fx_{w}, fy_{w}, my_{w}, xed_{w}, yed_{w}) =\n        tmeasy(tyre, {fz}, {rs}, {vsx}, {vsy}, w_{w}, {d}, xe_{w}, ye_{w});\n"
            f"    der xe_{w} = xed_{w};\n    der ye_{w} = yed_{w};\n")

def tyre_states(kind):
    s = ""
    if kind == 'tm':
        for w in W:
            s += f"    /// Contact patch deflection along the wheel, {NAMES[w]} [m].\n    state xe_{w} = 0.0;\n    /// Contact patch deflection across the wheel, {NAMES[w]} [m].\n    state ye_{w} = 0.0;\n"
    return s

def wheel_states():
    s = ""
    for w in W:
        s += f"    /// Wheel spin, {NAMES[w]} [rad/s].\n    state w_{w} = 0.0;\n"
    return s

def car18(car, model, kind, tc, demo):
    title = {"Sedan": "The UW-SBEL 18-DOF Sedan on TMeasyNr tyres (no torque converter, four-wheel drive).",
             "HMMWV": "The UW-SBEL 18-DOF HMMWV on TMeasy tyres with relaxation (torque converter, automatic gearbox, four-wheel drive)."}[car]
    out = HEADER.format(title=title, dof=18, car=car, lib="dof18.model")
    out += maps(car, tc) + "\n"
    if kind == 'nr':
        out += nr_consts(J18, car)
    lib = open(ROOT + '/model-spec/lfdm/dof18.model').read()
    if car == 'Sedan':
        vrec = 'lfdm_vehicle'
    else:
        vrec = 'hmmwv_vehicle'
        out += veh_record(vrec, car, VEH_FIELDS, lib, J18, "The HMMWV's `vehicle.json`.") + "\n"
    trec = 'tmeasy_nr' if kind == 'nr' else 'tmeasy'
    out += f"/// The 18-DOF {car} (their `{demo}`; the records' defaults are their JSON files).\nmodel {model} {{\n    param veh: {vrec};\n    param tyre: {trec};\n"
    out += inputs_block([("lag_der_u", "`udot` of the step before (their quasi-static loads read it) [m/s^2]."),
                         ("lag_der_v", "`vdot` of the step before [m/s^2].")])
    out += """    /// Position east [m].
    #[position]
    state x = 0.0;
    /// Position north [m].
    #[position]
    state y = 0.0;
    /// Yaw angle [rad].
    #[position]
    state psi = 0.0;
    /// Roll angle [rad].
    #[position]
    state phi = 0.0;
    /// Longitudinal velocity (body frame) [m/s].
    state u = 0.0;
    /// Lateral velocity (body frame) [m/s].
    state v = 0.0;
    /// Yaw rate [rad/s].
    state wz = 0.0;
    /// Roll rate [rad/s].
    state wx = 0.0;
"""
    out += wheel_states()
    if tc:
        out += "    /// Crank speed [rad/s].\n    state w_crank = 0.0;\n"
    out += tyre_states(kind)
    out += """    der x = u * psi.cos() - v * psi.sin();
    der y = u * psi.sin() + v * psi.cos();
    der psi = wz;
    der phi = wx;
    let delta = steering * veh.max_steer;
    let (fz_lf, fz_rf, fz_lr, fz_rr) = loads18(veh, tyre.r0, phi, wx, wz, u, v, lag_der_u, lag_der_v);
    let (vsx_lf, vsx_rf, vsx_lr, vsx_rr, vsy_f, vsy_r) = patch_velocities18(veh, delta, u, v, wz);
"""
    kt = "kt" if kind == 'nr' else "tyre.kt"
    if kind == 'nr':
        out += "    let (pn, pnmax, kt) =\n        tm_nr_size(tyre.r0, TYRE_LOAD_INDEX, TYRE_WIDTH, TYRE_RIM_RADIUS, TYRE_P_LI, TYRE_P_USE);\n"
    for w in W:
        out += f"    let rs_{w} = tm_static_radius(tyre.r0, {kt}, fz_{w});\n"
    for w in W:
        vsy = 'vsy_f' if w[1] == 'f' else 'vsy_r'
        d = 'delta' if w[1] == 'f' else '0.0'
        out += tyre_call(kind, w, f"fz_{w}", f"rs_{w}", f"vsx_{w}", vsy, d)
    out += PT_TC if tc else PT_NO_TC
    out += WHEELS
    out += """    let (udot, vdot, wxdot, wzdot) =
        body18(veh, u, v, wx, wz, phi, fxb_lf, fxb_rf, fx_lr, fx_rr, fyb_lf, fyb_rf, fy_lr, fy_rr);
    der u = udot;
    der v = vdot;
    der wx = wxdot;
    der wz = wzdot;
"""
    out += OUTS
    out += resets(kind, False)
    out += "}\n"
    return out

def resets(kind, dof24):
    names = ['w'] + (['xe', 'ye'] if kind == 'tm' else []) + (['xt'] if dof24 else [])
    s = ""
    for w in W:
        for n in names:
            s += (f"    /// 1 when the {NAMES[w]} wheel is off the ground: their tyre function then zeroes\n"
                  f"    /// `{n}_{w}` (the loop does it before the step).\n"
                  f"    output reset_{n}_{w} = if fz_{w} > 0.0 {{ 0.0 }} else {{ 1.0 }};\n")
    return s

VEH24 = [('a','a'),('b','b'),('m','m'),('h','h'),('jx','jx'),('jy','jy'),('jz','jz'),('cf','cf'),('cr','cr'),('muf','muf'),('mur','mur'),('hrcf','hrcf'),('hrcr','hrcr'),('max_steer','maxSteer'),('max_brake_torque','maxBrakeTorque'),('crank_inertia','crankInertia')]

def car24(car, model, kind, tc, demo):
    title = {"Sedan": "The UW-SBEL 24-DOF Sedan on TMeasyNr tyres (no torque converter, four-wheel drive).",
             "HMMWV": "The UW-SBEL 24-DOF HMMWV on TMeasy tyres with relaxation (torque converter, automatic gearbox, four-wheel drive)."}[car]
    out = HEADER.format(title=title, dof=24, car=car, lib="dof24.model")
    out += maps(car, tc, J24) + "\n"
    if kind == 'nr':
        out += nr_consts(J24, car)
    lib = open(ROOT + '/model-spec/lfdm/dof24.model').read()
    vrec = car.lower() + '24_vehicle'
    out += veh_record(vrec, car, VEH24, lib, J24, f"The {car}'s `vehicle.json` (24-DOF).") + "\n"
    sus = json.load(open(J24 + car + '/suspension.json'))
    out += f"/// The {car}'s `suspension.json`.\nparams {car.lower()}_suspension {{\n    /// Spring stiffness [N/m].\n    param ks = {num(sus['ks'])} in (0, inf);\n    /// Damping [N s/m].\n    param bs = {num(sus['bs'])} in [0, inf);\n}}\n\n"
    trec = 'tmeasy_nr' if kind == 'nr' else 'tmeasy'
    out += f"/// The 24-DOF {car} (their `{demo}`; the records' defaults are their JSON files).\nmodel {model} {{\n    param veh: {vrec};\n    param tyre: {trec};\n    param sus: {car.lower()}_suspension;\n"
    lags = [("lag_der_u", "`udot` of the step before (their strut accelerations read it) [m/s^2]."),
            ("lag_der_v", "`vdot` of the step before [m/s^2]."),
            ("lag_der_wx", "Roll acceleration of the step before [rad/s^2]."),
            ("lag_der_wy", "Pitch acceleration of the step before [rad/s^2]."),
            ("lag_der_wz", "Yaw acceleration of the step before [rad/s^2].")]
    for w in W:
        lags.append((f"lag_der_xs_{w}", f"Spring compression rate of the step before, {NAMES[w]} [m/s]."))
    for w in W:
        lags.append((f"lag_r_stat_{w}", f"Loaded radius of the step before, {NAMES[w]} (their tyre velocities read it) [m]."))
    lags.append(("lag_fzd_rf", "Jacking force of the step before, front axle [N]."))
    lags.append(("lag_fzd_rr", "Jacking force of the step before, rear axle [N]."))
    out += inputs_block(lags)
    out += """    /// Position east [m].
    #[position(2)]
    state x = 0.0;
    /// Position north [m].
    #[position(2)]
    state y = 0.0;
    /// Yaw angle [rad].
    #[position]
    state psi = 0.0;
    /// Roll angle [rad].
    #[position]
    state phi = 0.0;
    /// Pitch angle [rad].
    #[position]
    state theta = 0.0;
    /// Longitudinal velocity (body frame) [m/s].
    state u = 0.0;
    /// Lateral velocity (body frame) [m/s].
    state v = 0.0;
    /// Vertical velocity (body frame) [m/s].
    state w = 0.0;
    /// Roll rate [rad/s].
    state wx = 0.0;
    /// Pitch rate [rad/s].
    state wy = 0.0;
    /// Yaw rate [rad/s].
    state wz = 0.0;
"""
    out += wheel_states()
    if tc:
        out += "    /// Crank speed [rad/s].\n    state w_crank = 0.0;\n"
    out += tyre_states(kind)
    for w in W:
        out += f"    /// Tyre compression, {NAMES[w]} [m] (initial: static, `init_xt_{w}`).\n    state xt_{w} = 0.0;\n"
        out += f"    /// Spring compression, {NAMES[w]} [m] (initial: static, `init_xs_{w}`).\n    state xs_{w} = 0.0;\n"
        out += f"    /// Unsprung mass vertical velocity, {NAMES[w]} [m/s].\n    state wu_{w} = 0.0;\n"
    out += """    der theta = wy * phi.cos() - wz * phi.sin();
    der psi = (wy * phi.sin() / theta.cos()) + (wz * phi.cos() / theta.cos());
    der phi = wx + wy * phi.sin() * theta.tan() + wz * phi.cos() * theta.tan();
    der x = u * psi.cos() - v * psi.sin();
    der y = u * psi.sin() + v * psi.cos();
    let delta = steering * veh.max_steer;
"""
    if kind == 'nr':
        out += "    let (pn, pnmax, kt) =\n        tm_nr_size(tyre.r0, TYRE_LOAD_INDEX, TYRE_WIDTH, TYRE_RIM_RADIUS, TYRE_P_LI, TYRE_P_USE);\n"
        kt = "kt"
    else:
        kt = "tyre.kt"
    out += f"    let (fz0_f, fz0_r) = static_loads24(veh);\n"
    out += f"    let (xsi_f, xsi_r) = static_springs24(veh, sus.ks);\n"
    out += f"    let lsi_f = veh.h - (tyre.r0 - fz0_f / {kt});\n    let lsi_r = veh.h - (tyre.r0 - fz0_r / {kt});\n"
    geo = {'lf': ('-1.0', 'veh.cf', 'veh.a', 'f'), 'rf': ('1.0', 'veh.cf', 'veh.a', 'f'),
           'lr': ('-1.0', 'veh.cr', '-veh.b', 'r'), 'rr': ('1.0', 'veh.cr', '-veh.b', 'r')}
    for w in W:
        s, tr, lx, ax = geo[w]
        out += (f"    let (uu_{w}, vu_{w}, ws_{w}, ls_{w}, duu_{w}, dvu_{w}) = strut24({s}, {tr}, {lx}, lsi_{ax}, xsi_{ax}, xs_{w},\n"
                f"        u, v, w, wx, wy, wz, lag_der_u, lag_der_v, lag_der_wx, lag_der_wy, lag_der_wz, lag_der_xs_{w});\n")
    for w in W:
        d = 'delta' if w[1] == 'f' else '0.0'
        out += f"    let (vsx_{w}, vsy_{w}) = patch_velocities24(theta, phi, uu_{w}, vu_{w}, wu_{w}, wx, wy, lag_r_stat_{w}, {d});\n"
    for w in W:
        out += f"    let (fz_{w}, rs_{w}) = tyre_load24(tyre.r0, {kt}, xt_{w}, theta, phi);\n"
    for w in W:
        d = 'delta' if w[1] == 'f' else '0.0'
        out += tyre_call(kind, w, f"fz_{w}", f"rs_{w}", f"vsx_{w}", f"vsy_{w}", d)
    for w in W:
        out += f"    der xt_{w} = tyre_compression_rate24(theta, phi, uu_{w}, vu_{w}, wu_{w});\n"
    out += PT_TC if tc else PT_NO_TC
    out += WHEELS
    out += "    // Rear forces are already in the body frame (no rear steer).\n"
    out += "    let (fxb_lr, fyb_lr, fxb_rr, fyb_rr) = (fx_lr, fy_lr, fx_rr, fy_rr);\n"
    for w in W:
        out += f"    let (fxg_{w}, fyg_{w}) = ground_forces24(theta, phi, fxb_{w}, fyb_{w}, fz_{w});\n"
    for w in W:
        mu = 'veh.muf' if w[1] == 'f' else 'veh.mur'
        fzd = {'lf': '-lag_fzd_rf', 'rf': 'lag_fzd_rf', 'lr': '-lag_fzd_rr', 'rr': 'lag_fzd_rr'}[w]
        out += (f"    der wu_{w} = unsprung_accel24({mu}, sus, theta, phi, wx, wy, fz_{w}, fxb_{w}, fyb_{w}, {fzd}, xs_{w},\n"
                f"        lag_der_xs_{w}, uu_{w}, vu_{w});\n")
        out += f"    let dxs_{w} = -ws_{w} + wu_{w};\n    der xs_{w} = dxs_{w};\n"
    for w in W:
        mu = 'veh.muf' if w[1] == 'f' else 'veh.mur'
        cos_fix = 'theta' if w != 'rr' else '0.0'
        out += (f"    let (fxs_{w}, fys_{w}, fzs_{w}) = strut_forces24({mu}, sus, theta, phi, {cos_fix}, wx, wy, wz, fxg_{w}, fyg_{w},\n"
                f"        duu_{w}, dvu_{w}, uu_{w}, vu_{w}, wu_{w}, xs_{w}, dxs_{w});\n")
    out += """    let fzd_rf = jacking24(veh.cf, veh.hrcf, fyg_rf, rs_rf, fys_rf, ls_rf, fyg_lf, rs_lf, fys_lf, ls_lf);
    let fzd_rr = jacking24(veh.cr, veh.hrcr, fyg_rr, rs_rr, fys_rr, ls_rr, fyg_lr, rs_lr, fys_lr, ls_lr);
    let (udot, vdot, wdot, wxdot, wydot, wzdot) = body24(veh, theta, phi, u, v, w, wx, wy, wz,
        fxs_lf, fxs_rf, fxs_lr, fxs_rr, fys_lf, fys_rf, fys_lr, fys_rr, fzs_lf, fzs_rf, fzs_lr, fzs_rr,
        -fzd_rf, fzd_rf, -fzd_rr, fzd_rr,
        -(fxg_lf * rs_lf + fxs_lf * ls_lf), -(fxg_rf * rs_rf + fxs_rf * ls_rf),
        -(fxg_lr * rs_lr + fxs_lr * ls_lr), -(fxg_rr * rs_rr + fxs_rr * ls_rr));
    der u = udot;
    der v = vdot;
    der w = wdot;
    der wx = wxdot;
    der wy = wydot;
    der wz = wzdot;
"""
    out += OUTS
    for w in W:
        out += f"    /// Loaded radius, {NAMES[w]} (fed back as `lag_r_stat_{w}`) [m].\n    output r_stat_{w} = rs_{w};\n"
    out += "    /// Jacking force, front axle (fed back as `lag_fzd_rf`) [N].\n    output fzd_rf = fzd_rf;\n"
    out += "    /// Jacking force, rear axle (fed back as `lag_fzd_rr`) [N].\n    output fzd_rr = fzd_rr;\n"
    for w in W:
        ax = w[1]
        out += f"    /// The static tyre compression, {NAMES[w]}: the initial `xt_{w}` [m].\n    output init_xt_{w} = fz0_{ax} / {kt};\n"
        out += f"    /// The static spring compression, {NAMES[w]}: the initial `xs_{w}` [m].\n    output init_xs_{w} = xsi_{ax};\n"
    out += resets(kind, True)
    out += "}\n"
    return out


def params_files():
    J = {18: J18, 24: J24}
    NR = [('jw','jw'),('rr','rr'),('mu','mu'),('r0','r0'),('rdyn_pn','rdyncoPn'),('rdyn_p2n','rdyncoP2n'),('v_coulomb','vCoulomb'),('frblend_begin','frblendBegin'),('frblend_end','frblendEnd')]
    TM = [(f, f) for f in ['jw','rr','r0','pn','pnmax','cx','cy','kt','dx','dy']] + [('rdyn_pn','rdyncoPn'),('rdyn_p2n','rdyncoP2n')]
    for c in ['dfx0','fxm','fxs','sxm','sxs','dfy0','fym','fys','sym','sys']:
        TM += [(c+'_pn', c+'Pn'), (c+'_p2n', c+'P2n')]
    for dof in (18, 24):
        for car, tyre, fields in (('Sedan', 'tmeasyNr', NR), ('HMMWV', 'tmeasy', TM)):
            d = J[dof] + car + '/'
            v = json.load(open(d + 'vehicle.json'))
            t = json.load(open(d + tyre + '.json'))
            out = {"veh": {k: v[j] for k, j in (VEH_FIELDS if dof == 18 else VEH24)},
                   "tyre": {k: t[j] for k, j in fields}}
            if dof == 24:
                s = json.load(open(d + 'suspension.json'))
                out["sus"] = {"ks": s["ks"], "bs": s["bs"]}
            name = f"{car.lower()}{dof}.json"
            open(ROOT + '/assets/lfdm/params/' + name, 'w').write(json.dumps(out, indent=2) + "\n")
            print(name)

if __name__ == '__main__':
    d = ROOT + '/model-spec/lfdm/'
    open(d + 'sedan18.model', 'w').write(car18('Sedan', 'lfdm18_sedan', 'nr', False, 'demo_sedanNr_hi_18'))
    open(d + 'hmmwv18.model', 'w').write(car18('HMMWV', 'lfdm18_hmmwv', 'tm', True, 'demo_hmmwv_hi_18'))
    open(d + 'sedan24.model', 'w').write(car24('Sedan', 'lfdm24_sedan', 'nr', False, 'demo_sedanNr_hi_24'))
    open(d + 'hmmwv24.model', 'w').write(car24('HMMWV', 'lfdm24_hmmwv', 'tm', True, 'demo_hmmwv_hi_24'))
    params_files()
