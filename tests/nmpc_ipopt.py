"""The NMPC's nonlinear program solved by CasADi + IPOPT, for tests/nmpc.rs.

Usage: python nmpc_ipopt.py MODEL_SX.py PROBLEM.json SOLUTION.json

MODEL_SX.py is `symdyn codegen --lang casadi` of the controller's model (its equations as
symdyn lowers them, no symdyn derivatives). PROBLEM.json is one horizon as symdyn-nmpc
states it: the initial state, the RK4 step, the parameters, and per stage the
least-squares weights and references and the bounds (soft ones with their L1 and L2
prices). The same multiple-shooting NLP is built here with CasADi's own RK4 over the
model, soft bounds as explicit slacks, and solved by IPOPT from the same initial guess;
SOLUTION.json gets the states and inputs.
"""

import importlib.util
import json
import sys

import casadi as ca

BIG = 1e299


def bound(v):
    """JSON has no infinity: the Rust side writes +-1e300."""
    if v >= BIG:
        return float("inf")
    if v <= -BIG:
        return float("-inf")
    return v


def main() -> int:
    model_py, problem, solution = sys.argv[1], sys.argv[2], sys.argv[3]
    spec = importlib.util.spec_from_file_location("model_sx", model_py)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    t, x, u, p, rhs, y = mod.build()
    pb = json.load(open(problem))
    nx, nu, n, h = pb["nx"], pb["nu"], pb["n"], pb["h"]
    rows = pb["rows"]  # output indices of the constraint rows
    params = ca.DM(pb["params"])
    f = ca.Function("f", [x, u], [ca.substitute(rhs, ca.vertcat(t, p), ca.vertcat(0, params))])
    g_out = ca.Function("g", [x, u], [ca.substitute(y, ca.vertcat(t, p), ca.vertcat(0, params))])

    def rk4(xk, uk):
        k1 = f(xk, uk)
        k2 = f(xk + h / 2 * k1, uk)
        k3 = f(xk + h / 2 * k2, uk)
        k4 = f(xk + h * k3, uk)
        return xk + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)

    X = [ca.SX.sym(f"x{k}", nx) for k in range(n + 1)]
    U = [ca.SX.sym(f"u{k}", nu) for k in range(n)]
    w, w0, lbw, ubw = [], [], [], []
    g, lbg, ubg = [], [], []
    J = 0
    for k in range(n + 1):
        w.append(X[k])
        w0 += pb["x_init"][k]
        lbw += [-ca.inf] * nx
        ubw += [ca.inf] * nx
        if k < n:
            w.append(U[k])
            w0 += pb["u_init"][k]
            st = pb["stages"][k]
            lbw += [bound(v) for v in st["lbu"]]
            ubw += [bound(v) for v in st["ubu"]]
    g.append(X[0] - ca.DM(pb["x0"]))
    lbg += [0.0] * nx
    ubg += [0.0] * nx
    for k in range(n + 1):
        st = pb["stages"][k]
        uk = U[k] if k < n else U[n - 1]
        for i in range(nx):
            J += 0.5 * st["wx"][i] * (X[k][i] - st["x_ref"][i]) ** 2
        if k < n:
            for i in range(nu):
                J += 0.5 * st["wu"][i] * (U[k][i] - st["u_ref"][i]) ** 2
            g.append(X[k + 1] - rk4(X[k], U[k]))
            lbg += [0.0] * nx
            ubg += [0.0] * nx
        yk = g_out(X[k], uk)
        values = []
        # State bounds (not at the first stage), then the constraint rows.
        if k > 0:
            for i in range(nx):
                values.append((X[k][i], st["lbx"][i], st["ubx"][i], st["soft_x"][i]))
        for r, o in enumerate(rows):
            J += 0.5 * st["wg"][r] * (yk[o] - st["g_ref"][r]) ** 2
            values.append((yk[o], st["lg"][r], st["ug"][r], st["soft_g"][r]))
        for v, lo, hi, soft in values:
            for sgn, b in ((1.0, bound(lo)), (-1.0, bound(hi))):
                if abs(b) == float("inf"):
                    continue
                if soft is None:
                    g.append(sgn * (v - b))
                else:
                    s = ca.SX.sym("s")
                    w.append(s)
                    w0.append(0.0)
                    lbw.append(0.0)
                    ubw.append(ca.inf)
                    J += 0.5 * soft["l2"] * s * s + soft["l1"] * s
                    g.append(sgn * (v - b) + s)
                lbg.append(0.0)
                ubg.append(ca.inf)
    nlp = {"x": ca.vertcat(*w), "f": J, "g": ca.vertcat(*g)}
    opts = {
        "ipopt.tol": 1e-12,
        "ipopt.constr_viol_tol": 1e-12,
        "ipopt.print_level": 0,
        "ipopt.max_iter": 500,
        "print_time": False,
    }
    solver = ca.nlpsol("solver", "ipopt", nlp, opts)
    sol = solver(x0=w0, lbx=lbw, ubx=ubw, lbg=lbg, ubg=ubg)
    status = solver.stats()["return_status"]
    z = sol["x"].full().ravel().tolist()
    xs, us, i = [], [], 0
    for k in range(n + 1):
        xs.append(z[i : i + nx])
        i += nx
        if k < n:
            us.append(z[i : i + nu])
            i += nu
    # The slacks follow all states and inputs in w; they are not read back.
    json.dump(
        {"status": status, "x": xs, "u": us, "cost": float(sol["f"])},
        open(solution, "w"),
    )
    print(f"IPOPT: {status}, cost {float(sol['f']):.12g}, {solver.stats()['iter_count']} iterations")
    return 0


if __name__ == "__main__":
    sys.exit(main())
