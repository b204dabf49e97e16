"""Writes a symdyn model as CasADi SX and generates its C with CasADi's code generator.

Usage: python casadi_peer.py MODEL_SX.py OUT_DIR

MODEL_SX.py is `symdyn codegen --lang casadi` of the model. It holds the model's equations
as symdyn lowers them (constants folded, shared sub-expressions), before symdyn's
simplification and without its derivatives. From them CasADi builds three functions,
all with CSE on, and writes OUT_DIR/casadi_model.c:
  cas_rhs(t, x, u, p) -> dx
  cas_jacobian(t, x, u, p) -> d dx / d x  (CasADi's own reverse/forward AD; sparse)
  cas_rhs_jacobian(t, x, u, p) -> (dx, d dx / d x)
CasADi's Jacobian has its own sparsity. OUT_DIR/casadi_model.txt lists each nonzero's
(row, column) in CasADi's column-major order, for the Rust side to compare entries.
"""

import importlib.util
import os
import sys

import casadi as ca


def main() -> int:
    model_py, out_dir = sys.argv[1], sys.argv[2]
    spec = importlib.util.spec_from_file_location("model_sx", model_py)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    t, x, u, p, rhs, _y = mod.build()
    jac = ca.jacobian(rhs, x)
    opts = {"cse": True}
    fns = [
        ca.Function("cas_rhs", [t, x, u, p], [rhs], opts),
        ca.Function("cas_jacobian", [t, x, u, p], [jac], opts),
        ca.Function("cas_rhs_jacobian", [t, x, u, p], [rhs, jac], opts),
    ]
    os.makedirs(out_dir, exist_ok=True)
    cwd = os.getcwd()
    os.chdir(out_dir)
    try:
        cg = ca.CodeGenerator("casadi_model.c", {"with_header": True})
        for f in fns:
            cg.add(f)
        cg.generate()
    finally:
        os.chdir(cwd)
    sp = jac.sparsity()
    rows, cols = sp.get_triplet()
    with open(os.path.join(out_dir, "casadi_model.txt"), "w") as fh:
        fh.write(f"{mod.NAME} casadi {ca.__version__} nnz {sp.nnz()}\n")
        for r, c in zip(rows, cols):
            fh.write(f"{r} {c}\n")
    print(f"{mod.NAME}: CasADi {ca.__version__}, {fns[0].n_instructions()} rhs instructions, "
          f"Jacobian nnz {sp.nnz()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
