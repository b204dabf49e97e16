// A C interface to a copy of the UW-SBEL Lower Fidelity Dynamic Models' half-implicit
// solvers (uwsbel/low-fidelity-dynamic-models, MIT), for symdyn's peer bench. Written
// for symdyn; none of their code is in this repository: build.rs compiles theirs from
// the copy that SYMDYN_LFDM_SRC names.
#include <string>
#include <cstdio>

#include "dof18_halfImplicit.h"
#include "dof24_halfImplicit.h"

namespace {
struct Run18 {
    d18SolverHalfImplicit solver;
    bool nr;
};
struct Run24 {
    d24SolverHalfImplicit solver;
    bool nr;
};
}  // namespace

extern "C" {

// A solver of their 18-DOF car on `veh` and `tire` (TMeasyNr when `nr`) driven by the
// input file `driver`, at 1 ms.
void* lfdm18_new(const char* veh, const char* tire, const char* driver, int nr) {
    Run18* r = new Run18();
    r->nr = nr != 0;
    r->solver.Construct(veh, tire, driver, r->nr ? d18::TireType::TMeasyNr : d18::TireType::TMeasy);
    r->solver.SetTimeStep(1e-3);
    return r;
}

// From rest to the end of the driver file, as their `Solve` (no output); returns the
// final longitudinal speed so that the work is not optimised away.
double lfdm18_solve(void* p) {
    Run18* r = static_cast<Run18*>(p);
    d18::VehicleState v;
    if (r->nr) {
        d18::TMeasyNrState a, b, c, d;
        r->solver.Initialize(v, a, b, c, d);
    } else {
        d18::TMeasyState a, b, c, d;
        r->solver.Initialize(v, a, b, c, d);
    }
    r->solver.Solve();
    return r->solver.m_veh_state._u;
}

void lfdm18_free(void* p) { delete static_cast<Run18*>(p); }

void* lfdm24_new(const char* veh, const char* tire, const char* sus, const char* driver, int nr) {
    Run24* r = new Run24();
    r->nr = nr != 0;
    r->solver.Construct(veh, tire, sus, driver, r->nr ? d24::TireType::TMeasyNr : d24::TireType::TMeasy);
    r->solver.SetTimeStep(1e-3);
    return r;
}

double lfdm24_solve(void* p) {
    Run24* r = static_cast<Run24*>(p);
    d24::VehicleState v;
    d24::SuspensionState s1, s2, s3, s4;
    if (r->nr) {
        d24::TMeasyNrState a, b, c, d;
        r->solver.Initialize(v, a, b, c, d, s1, s2, s3, s4);
    } else {
        d24::TMeasyState a, b, c, d;
        r->solver.Initialize(v, a, b, c, d, s1, s2, s3, s4);
    }
    r->solver.Solve();
    return r->solver.m_veh_state._u;
}

void lfdm24_free(void* p) { delete static_cast<Run24*>(p); }
}
