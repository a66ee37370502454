/* The C ABI between a generated gearsym model and the integrators.
 *
 * Generated from gearsym/abi.py (ABI version 10); do not edit. Every build
 * renders it afresh from that definition; `gearsym generate` writes the copy
 * committed as generated/gearsym_model.h, which `gearsym generate --check`
 * keeps current.
 *
 * A generated model.c exports exactly one symbol, `gearsym_<model>_model`,
 * returning a table of this type; every function in it is static in that
 * file, so several models link into one program. The integrators
 * (templates/c/integrate.c) take such a table and know nothing else of the
 * model. Nothing here holds global state: every buffer comes from the caller.
 *
 * Sides: a model with n_switching surfaces h_k(t, y) is evaluated for a side
 * vector side[k] = +1 (h_k > 0 side) or -1, never from the state of a
 * Runge-Kutta stage. Passing side = NULL reads the sides from the state.
 *
 * Excitations: the time functions of a model (stiffness shape, errors, torque
 * fluctuation) are the n_excite values that excite(t, p, ex) computes. The
 * field and surface functions take them precomputed (an integrator on a fixed
 * grid tabulates them once per forcing period); ex = NULL computes them at t.
 *
 * gs_layout reports GS_ABI_FINGERPRINT, the digest of the whole definition
 * (names, order and types); the loader refuses a library whose fingerprint is
 * not its own before it reads the table.
 */
#ifndef GEARSYM_MODEL_H
#define GEARSYM_MODEL_H

#define GS_ABI_VERSION 10
#define GS_ABI_FINGERPRINT "10:1c81999b70330f09d1f73cab8d4795fde59cdc86fb95183590bfb625131459bd"

/* how an integration ends: the integrators' return codes */
#define GS_OK 0  /* ok */
#define GS_DIVERGED 1  /* diverged */
#define GS_NO_MEMORY 2  /* no memory */
#define GS_UNDERFLOW 3  /* step size underflow */
#define GS_SLIDING 4  /* sliding */
#define GS_CHATTER 5  /* chattering */
#define GS_STALLED 6  /* stalled */
#define GS_BAD_ARGUMENTS 7  /* bad arguments */

/* opt[]: the run settings */
#define GS_OPT_MODE 0  /* 0: located events; 1: the papers' step/10 method */
#define GS_OPT_SALTATION 1  /* 1: apply the saltation matrix to Phi at a crossing */
#define GS_OPT_RTOL 2  /* gs_dp45's relative tolerance */
#define GS_OPT_ATOL 3  /* gs_dp45's absolute tolerance */
#define GS_OPT_EVENTS_PER_STEP 4  /* crossings allowed in one step before the run stops as chattering */
#define GS_OPT_GRAZING 5  /* a crossing with |n.F| < this |n| |F| is counted as grazing */
#define GS_OPT_PLAIN 6  /* 1: every step through the general loop (no glide), for tests */
#define GS_OPT_RENORM 7  /* grid steps per renormalisation of Phi; 0: none */
#define GS_OPT_RECORD_EVERY 8  /* grid steps between two recorded points (a divisor of nsteps); 0 or 1: every point */
#define GS_N_OPT 9

/* info[]: what happened */
#define GS_INFO_STATUS 0  /* the status returned */
#define GS_INFO_EVENTS 1  /* located crossings */
#define GS_INFO_EVALS 2  /* field evaluations */
#define GS_INFO_STEPS 3  /* steps (gs_dp45: accepted steps) */
#define GS_INFO_SURFACE 4  /* the surface of a failure, or -1 */
#define GS_INFO_TIME 5  /* the time of a failure */
#define GS_INFO_GRAZING 6  /* near-grazing crossings */
#define GS_INFO_LOGGED 7  /* rows written to elog */
#define GS_INFO_GLIDED 8  /* steps taken by the glide */
#define GS_N_INFO 9

typedef struct gs_model {
    /* GS_ABI_VERSION of the generator (always the first field) */
    int abi_version;
    /* states */
    int n_state;
    /* parameters */
    int n_param;
    /* derived constants, after the parameters in p */
    int n_derived;
    /* switching surfaces */
    int n_switching;
    /* families of known time discontinuities */
    int n_time_events;
    /* excitations (time functions) */
    int n_excite;
    /* frequency ratios of the time dependence (see ratios) */
    int n_ratios;
    /* the model's name */
    const char *name;
    /* the model hash (see docs/codegen.md) */
    const char *model_hash;
    /* {"state": [...], "param": [...], "derived": [...], "switching": [...], "mesh": [...]} */
    const char *names_json;
    /* fill p[n_param .. n_param + n_derived) from p[0 .. n_param) */
    void (*prepare)(double *p);
    /* the excitations at t (length n_excite) */
    void (*excite)(double t, const double *p, double *ex);
    /* F (dy, length n_state) and/or dF/dy (J, row-major), either may be NULL, for the sides of the surfaces (side[k] = +1 or -1; NULL: read from the state) */
    void (*field)(double t, const double *y, const double *p, const double *ex, const int *side, double *dy, double *J);
    /* the switching functions h (length n_switching) */
    void (*switching)(double t, const double *y, const double *p, const double *ex, double *h);
    /* dh/dy (row-major, n_switching x n_state) and the total dh/dt */
    void (*switching_jac)(double t, const double *y, const double *p, const double *ex, double *dhdy, double *dhdt);
    /* h and its rate r = dh/dt + dh/dy f along a field f (the integrators' check after every step) */
    void (*rates)(double t, const double *y, const double *p, const double *ex, const double *f, double *h, double *r);
    /* the reference period T (one period of the first mesh, or an ode model's declared period), or 0 for an autonomous model */
    double (*period)(const double *p);
    /* the frequencies of the time dependence over 2 pi / T (length n_ratios); the common period, Q T, follows from them by the rule of gearsym/periods.py */
    void (*ratios)(const double *p, double *out);
    /* pairs (rate, offset): the known time discontinuities at rate*t = offset + 2 pi k */
    void (*time_events)(const double *p, double *out);
    /* meshes of a gear train (0 for a model without meshes) */
    int n_mesh;
    /* coordinates of the mean system's equilibrium (0 without meshes) */
    int n_static;
    /* per mesh j (length 3 n_mesh): out[3j] the mesh force, out[3j+1] the dynamic transmission error, out[3j+2] the contact state (+1 drive side, 0 separated, -1 back side), for the sides of the surfaces (NULL: read from the state) */
    void (*mesh)(double t, const double *y, const double *p, const double *ex, const int *side, double *out);
    /* the mean system's equilibrium as linear data, n = n_static, m = n_mesh: out = [M (n x n, row-major), r (n), A (m x n), a (m)]; the rest state q solves M q = r, the static mesh forces are A q + a */
    void (*static_load)(const double *p, double *out);
} gs_model;

/* the integrators' arguments, as integrate.c defines gs_rk4 and gs_dp45: */
/*   const gs_model *m: the model's table */
/*   double t0: start time */
/*   double t1: end time (> t0) */
/*   int nsteps: equal grid steps over [t0, t1] (gs_dp45: the recording grid) */
/*   double *y: n_state: the start state in, the end state out */
/*   const double *p: n_param + n_derived: the parameters, prepared */
/*   double *Phi: n_state x n_state row-major: Phi(t0) in, Phi(t1) out; NULL: no variational equations */
/*   double *rec: (nsteps / e + 1) x n_state, e = opt[GS_OPT_RECORD_EVERY] (1 unless set): the state at every e-th grid point; NULL: none */
/*   double *logs: (nsteps / opt[GS_OPT_RENORM]) x n_state: the renormalisation logs; NULL: none */
/*   double *elog: elog_cap x (3 + n_state): one row (time, surface, new side, state) per crossing */
/*   int elog_cap: rows of elog */
/*   int *side: n_switching: the start's sides in when side[0] != 0 (else read from y), the end's out */
/*   const double *opt: GS_N_OPT run settings (GS_OPT_*) */
/*   double *info: GS_N_INFO results (GS_INFO_*) */
#define GS_INTEGRATOR_PARAMS const gs_model *m, double t0, double t1, int nsteps, double *y, const double *p, double *Phi, double *rec, double *logs, double *elog, int elog_cap, int *side, const double *opt, double *info

/* gs_rk4_lanes's arguments: */
/*   const gs_model *m: the model's table */
/*   int lanes: lanes in the block (>= 1) */
/*   const double *t0: lanes: each lane's start time */
/*   const double *t1: lanes: each lane's end time (> its t0) */
/*   int nsteps: equal grid steps over each lane's [t0, t1] */
/*   double *y: lanes x n_state: the start states in, the end states out */
/*   const double *p: lanes x p_stride: each lane's parameters, prepared */
/*   int p_stride: doubles from one lane's p to the next (0: every lane reads the same p) */
/*   double *Phi: lanes x n_state x n_state: as gs_rk4's, per lane; NULL: no variational equations */
/*   double *rec: lanes x (nsteps / e + 1) x n_state, e as gs_rk4's; NULL: none */
/*   double *logs: lanes x (nsteps / opt[GS_OPT_RENORM]) x n_state; NULL: none */
/*   double *elog: lanes x elog_cap x (3 + n_state); NULL: none */
/*   int elog_cap: rows of elog per lane */
/*   int *side: lanes x max(n_switching, 1): as gs_rk4's side, per lane */
/*   const double *opt: GS_N_OPT run settings, shared by the lanes */
/*   double *info: lanes x GS_N_INFO: each lane's results (its status in GS_INFO_STATUS) */

/* the functions the integrators export */
/* the definition the library was built from: returns GS_ABI_VERSION */
int gs_layout(const char **fingerprint);
/* fixed-step RK4 with located events and saltation; returns a status (GS_OK ...) */
int gs_rk4(GS_INTEGRATOR_PARAMS);
/* adaptive Dormand-Prince 5(4) with the same events; returns a status */
int gs_dp45(GS_INTEGRATOR_PARAMS);
/* gs_rk4 on each of a block of lanes (each its own start, parameters, sides, events and status, the same grid steps); returns the number of lanes that did not end GS_OK, or -GS_BAD_ARGUMENTS */
int gs_rk4_lanes(const gs_model *m, int lanes, const double *t0, const double *t1, int nsteps, double *y, const double *p, int p_stride, double *Phi, double *rec, double *logs, double *elog, int elog_cap, int *side, const double *opt, double *info);

#endif
