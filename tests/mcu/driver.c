/* Evaluates a generated C model (float build) at one point and prints every value of
   rhs, jacobian, input_jacobian, outputs and output_jacobian as the bits of its float,
   one `TAG INDEX HEX` line each: the same file runs on the host (gcc) and on the
   emulated Cortex-M4F, and tests/mcu.rs compares the two lists. `point.h` (written by
   the test) names the model (MODEL, N_X, N_U, N_Y) and holds the point (X, U). */

#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "model.h"
#include "point.h"

#define CAT2(a, b) a##_##b
#define CAT(a, b) CAT2(a, b)
#define F(x) CAT(MODEL, x)

/* Kept out of line so that -fstack-usage reports each function's stack frame. */
#define NOINLINE __attribute__((noinline))

static float dx[N_X];
static float jac[N_X * N_X];
static float b[N_X * (N_U > 0 ? N_U : 1)];
static float y[N_Y > 0 ? N_Y : 1];
static float c[(N_Y > 0 ? N_Y : 1) * N_X];

NOINLINE static void eval_rhs(const F(params) * p) { F(rhs)(0.0f, X, U, p, dx); }
NOINLINE static void eval_jacobian(const F(params) * p) { F(jacobian)(0.0f, X, U, p, jac); }
NOINLINE static void eval_input_jacobian(const F(params) * p) {
    F(input_jacobian)(0.0f, X, U, p, b);
}
NOINLINE static void eval_outputs(const F(params) * p) { F(outputs)(0.0f, X, U, p, y); }
NOINLINE static void eval_output_jacobian(const F(params) * p) {
    F(output_jacobian)(0.0f, X, U, p, c);
}

static void put(const char *tag, const float *v, int n) {
    for (int i = 0; i < n; i++) {
        uint32_t bits;
        memcpy(&bits, &v[i], sizeof bits);
        printf("%s %d %08lx\n", tag, i, (unsigned long)bits);
    }
}

int main(void) {
    F(params) p;
    F(params_default)(&p);
    eval_rhs(&p);
    eval_jacobian(&p);
    eval_input_jacobian(&p);
    eval_outputs(&p);
    eval_output_jacobian(&p);
    put("rhs", dx, N_X);
    put("jacobian", jac, N_X * N_X);
    put("input_jacobian", b, N_X * N_U);
    put("outputs", y, N_Y);
    put("output_jacobian", c, N_Y * N_X);
    printf("end\n");
    return 0;
}
