/* The C ABI between a generated gearsym model and the integrators.
 *
 * A generated model.c exports exactly one symbol, `gearsym_<model>_model`,
 * returning a table of this type; every function in it is static in that
 * file, so several models link into one program. The integrators
 * (integrate.c) take such a table and know nothing else of the model.
 * Nothing here holds global state: every buffer comes from the caller.
 *
 * Sides: a model with n_switching surfaces h_k(t, y) is evaluated for a side
 * vector side[k] = +1 (h_k > 0 side) or -1, never from the state of a
 * Runge-Kutta stage. Passing side = NULL reads the sides from the state.
 *
 * Excitations: the time functions of a model (stiffness shape, errors, torque
 * fluctuation) are the n_excite values that excite(t, p, ex) computes. The
 * field and surface functions take them precomputed (an integrator on a fixed
 * grid tabulates them once per forcing period); ex = NULL computes them at t.
 */
#ifndef GEARSYM_MODEL_H
#define GEARSYM_MODEL_H

#define GS_ABI_VERSION 4

typedef struct gs_model {
    int abi_version;                 /* GS_ABI_VERSION of the generator */
    int n_state, n_param, n_derived, n_switching, n_time_events, n_excite;
    const char *name;                /* the model's name */
    const char *model_hash;          /* the model hash (see docs/codegen.md) */
    const char *names_json;          /* {"state": [...], "param": [...], "derived": [...], "switching": [...]} */
    /* fill p[n_param .. n_param + n_derived) from p[0 .. n_param) */
    void (*prepare)(double *p);
    /* the excitations at t (length n_excite) */
    void (*excite)(double t, const double *p, double *ex);
    /* F (dy, length n_state) and/or dF/dy (J, row-major), either may be NULL */
    void (*field)(double t, const double *y, const double *p, const double *ex, const int *side, double *dy,
                  double *J);
    /* the switching functions h (length n_switching) */
    void (*switching)(double t, const double *y, const double *p, const double *ex, double *h);
    /* dh/dy (row-major, n_switching x n_state) and the total dh/dt */
    void (*switching_jac)(double t, const double *y, const double *p, const double *ex, double *dhdy, double *dhdt);
    /* h and its rate r = dh/dt + dh/dy f along a field f (the integrators' check after every step) */
    void (*rates)(double t, const double *y, const double *p, const double *ex, const double *f, double *h,
                  double *r);
    /* the forcing period, or 0 for an autonomous model */
    double (*period)(const double *p);
    /* pairs (rate, offset): the known time discontinuities at rate*t = offset + 2 pi k */
    void (*time_events)(const double *p, double *out);
} gs_model;

#endif
