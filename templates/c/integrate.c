/* gearsym integrators: whole time spans in C, with event location and saltation.
 *
 * Shipped with gearsym and compiled beside every generated model.c. They take
 * the model's table (gearsym_model.h) and know nothing else of it: no mesh
 * layout, no gear. No global state: the work arrays are allocated once per
 * call, never inside the step loop.
 *
 *   int gs_rk4 (GS_INTEGRATOR_PARAMS)   (gearsym_model.h: the arguments, each with its meaning)
 *   int gs_dp45(GS_INTEGRATOR_PARAMS)   (nsteps is the recording grid)
 *   int gs_rk4_lanes(...)               (gs_rk4 on a block of lanes; see the end of this file)
 *   int gs_layout(const char **fingerprint)
 *
 * Regions come from the surfaces. The integrator keeps one side per switching
 * surface and evaluates the model's field for those sides, so a Runge-Kutta
 * step never mixes two fields; only a located crossing switches a side.
 *
 * Events. After each step the surfaces are checked at the step's end (a sign
 * change) and inside it: where side*dh/dt turns from negative to positive
 * within the step and the cubic Hermite of side*h (from its values and rates
 * at the ends) dips below half its distance at the nearer end, the minimum of
 * side*h is found on the step's cubic Hermite interpolant of the state and h
 * is evaluated there on the step map, so that a surface crossed and
 * recrossed inside one step is found. A crossing is
 * located by Illinois regula falsi on the step map to 1e-12 relative in time;
 * the integrator steps exactly to it and switches the side. With Phi, the
 * saltation matrix S = I + (F+ - F-) n^T / (n^T F- + dh/dt) is applied there,
 * F- and F+ being the fields of the two sides at the crossing point. Where the
 * field of the far side points back into the surface, the motion would slide
 * along it (Filippov), which is not supported: the call stops with
 * GS_SLIDING. A step with more than opt[GS_OPT_EVENTS_PER_STEP] crossings
 * (chattering), or events that stop time from advancing, stop it too. Every
 * exit returns a status.
 *
 * Mode 1 (opt[GS_OPT_MODE]) is the papers' method: a step whose end lies on
 * the other side of a surface is redone as ten steps of a tenth, inside which
 * the field is a plain piecewise function of each stage's own state, as in
 * the papers' codes; no location, no saltation.
 *
 * Known time discontinuities (rate*t = offset + 2 pi k) are stepped to
 * exactly, and the stages next to them take the one-sided limits.
 *
 * Tabulated forcing. On gs_rk4's fixed grid the excitations at each grid
 * step's stage times are computed once and read from a table: over the first
 * forcing period and reused in the later ones when the grid fits the period
 * and the excitations repeat over it (checked at a few times), else over the
 * span (up to GS_TABLE_SPAN steps). Steps split by an event or a time
 * discontinuity compute theirs directly.
 *
 * The glide. Compiled in one unit with a model of at most 16 states (templates/c/unit.c), gs_rk4
 * runs the tabulated whole steps between events through a loop whose arrays have the model's size,
 * kept in registers; it calls the general loop's step code (one RK4 step, one field evaluation, one
 * look at the surfaces), so the results are bit-identical (tested with opt[GS_OPT_PLAIN] = 1, which
 * turns it off), and hands every step that needs a look at a surface back to the general loop.
 *
 * Renormalisation (Lyapunov exponents). With Phi and opt[GS_OPT_RENORM] = r > 0 (nsteps a multiple
 * of r), the columns of Phi are orthonormalised (modified Gram-Schmidt, in order) at every r-th grid
 * point, and the logs of the norms they had there written to logs (nsteps / r rows of n): Phi(t0) = Q
 * (orthonormal) gives the Benettin/QR method's increments over each interval, saltation included,
 * in one call.
 *
 * Phi (n x n, row-major), when not NULL, is integrated with Phi' = J Phi from
 * its given value. rec, when not NULL, receives the state at the nsteps+1
 * grid points (gs_dp45: from its dense output), or with opt[GS_OPT_RECORD_EVERY] = e > 1 (a divisor
 * of nsteps) at every e-th of them: nsteps / e + 1 rows, grid point j in row j / e. elog, when not NULL, receives
 * up to elog_cap events as rows (time, surface, new side, state[0..n-1]).
 * side, when not NULL, holds one side (+1/-1) per surface: taken as the start's
 * sides when its first entry is not 0 (else read from y), and set to the sides
 * at the end, so that a span integrated in pieces keeps its sides.
 */
#include "gearsym_model.h"

#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

/* How the integrators call the model: through its table by default. templates/c/unit.c compiles a
 * model and these integrators as one translation unit, with these calls made directly to the
 * model's static functions, so that the compiler can inline them into the step loop. */
#ifndef GS_FIELD
#define GS_EXCITE(m, t, p, ex) (m)->excite(t, p, ex)
#define GS_FIELD(m, t, y, p, ex, side, dy, J) (m)->field(t, y, p, ex, side, dy, J)
#define GS_SWITCHING(m, t, y, p, ex, h) (m)->switching(t, y, p, ex, h)
#define GS_SWITCHING_JAC(m, t, y, p, ex, dhdy, dhdt) (m)->switching_jac(t, y, p, ex, dhdy, dhdt)
#define GS_RATES(m, t, y, p, ex, f, h, r) (m)->rates(t, y, p, ex, f, h, r)
#endif

/* The statuses (GS_OK ...), the opt[] and info[] slots (GS_OPT_*, GS_INFO_*) and the integrators'
 * argument list (GS_INTEGRATOR_PARAMS) come from gearsym_model.h, rendered from gearsym/abi.py. */

#define GS_LOCATE_TOL 1e-12

/* the helpers of the step loop, inlined into it */
#if defined(__GNUC__) || defined(__clang__)
#define GS_HOT static inline __attribute__((always_inline))
#else
#define GS_HOT static inline
#endif
#define GS_STALL_LIMIT 8

/* the definition this library was built from, for the loader to check before it reads the table */
int gs_layout(const char **fingerprint)
{
    if (fingerprint) *fingerprint = GS_ABI_FINGERPRINT;
    return GS_ABI_VERSION;
}

typedef struct {
    const gs_model *m;
    const double *p;
    int n, ns, nn;                 /* nn = n*n when Phi is integrated, else 0 */
    int mode, saltation, budget, plain, renorm, rec_every;
    double grazing_tol;
    long evals, glided;
    int events, grazing, step_events, stalls;
    int fail_surface;
    double fail_time;
    double *elog;
    int elog_cap, logged;
    int *side, *side_old;
    double *k[7], *K[7];           /* stage derivatives of y and Phi */
    double *q[7];                  /* stages of probing steps (q[0] is k[0]) */
    double *ys, *Ps, *J, *yt, *yn, *Pn, *f1, *F1, *err, *row, *fm, *fp;
    double *hA, *hB, *hC, *dC, *tC;  /* h at the step's start and end, scratch; dh/dy, dh/dt scratch */
    double *rA, *rB;               /* dh/dt along the trajectory at the step's start and end */
    double *mem;
    /* tabulated excitations: two stage times (start, middle) of each grid step of one period */
    int tab_n, nex;
    double *tab;
} gs_ctx;

/* A count of grid steps from opt[] (GS_OPT_RENORM, GS_OPT_RECORD_EVERY): v as an int when it is one in
 * [1, INT_MAX], else none */
static int gs_opt_steps(double v, int none)
{
    return v >= 1.0 && v <= 2147483647.0 ? (int)v : none;
}

static int gs_open(gs_ctx *c, const gs_model *m, const double *p, double t0, const double *y, int variational,
                   const double *opt, double *elog, int elog_cap, const int *side_in)
{
    memset(c, 0, sizeof *c);
    c->m = m;
    c->p = p;
    c->n = m->n_state;
    c->ns = m->n_switching;
    c->nn = variational ? c->n * c->n : 0;
    c->mode = (int)opt[GS_OPT_MODE];
    c->saltation = opt[GS_OPT_SALTATION] != 0.0;
    c->budget = (int)opt[GS_OPT_EVENTS_PER_STEP];
    c->plain = opt[GS_OPT_PLAIN] != 0.0;
    c->renorm = gs_opt_steps(opt[GS_OPT_RENORM], 0);
    c->rec_every = gs_opt_steps(opt[GS_OPT_RECORD_EVERY], 1);
    c->grazing_tol = opt[GS_OPT_GRAZING];
    c->elog = elog;
    c->elog_cap = elog ? elog_cap : 0;
    c->fail_surface = -1;
    c->fail_time = t0;
    if (m->abi_version != GS_ABI_VERSION || c->n < 1 || c->ns < 0 || c->budget < 1) return GS_BAD_ARGUMENTS;
    int n = c->n, nn = c->nn, ns = c->ns;
    size_t total = 7 * (size_t)n + 7 * (size_t)nn      /* k, K */
                   + 6 * (size_t)n                      /* q[1..6] */
                   + 2 * (size_t)n + 2 * (size_t)nn     /* ys, Ps; yn, Pn */
                   + (size_t)n * n                      /* J */
                   + 6 * (size_t)n + (size_t)nn         /* yt, f1, err, row, fm, fp; F1 */
                   + 6 * (size_t)ns + (size_t)ns * n + 1;
    c->mem = (double *)calloc(total, sizeof(double));
    c->side = (int *)calloc(2 * (size_t)ns + 1, sizeof(int));
    if (!c->mem || !c->side) return GS_NO_MEMORY;
    c->side_old = c->side + ns;
    double *w = c->mem;
    for (int s = 0; s < 7; ++s) { c->k[s] = w; w += n; }
    for (int s = 0; s < 7; ++s) { c->K[s] = w; w += nn; }
    for (int s = 1; s < 7; ++s) { c->q[s] = w; w += n; }
    c->ys = w; w += n;  c->Ps = w; w += nn;
    c->yn = w; w += n;  c->Pn = w; w += nn;
    c->J = w; w += (size_t)n * n;
    c->yt = w; w += n;  c->f1 = w; w += n;  c->err = w; w += n;
    c->row = w; w += n; c->fm = w; w += n;  c->fp = w; w += n;
    c->F1 = w; w += nn;
    c->hA = w; w += ns; c->hB = w; w += ns; c->hC = w; w += ns;
    c->dC = w; w += (size_t)ns * n; c->tC = w; w += ns;
    c->rA = w; w += ns; c->rB = w; w += ns;
    if (ns && side_in && side_in[0] != 0) {
        for (int i = 0; i < ns; ++i) c->side[i] = side_in[i] > 0 ? 1 : -1;
    } else if (ns) {
        GS_SWITCHING(m, t0, y, p, NULL, c->hA);
        for (int i = 0; i < ns; ++i) c->side[i] = c->hA[i] >= 0.0 ? 1 : -1;
    }
    return GS_OK;
}

static int gs_finish(gs_ctx *c, int status, double *info, int *side_out)
{
    if (side_out && c->side)
        for (int i = 0; i < c->ns; ++i) side_out[i] = c->side[i];
    info[GS_INFO_STATUS] = status;
    info[GS_INFO_EVENTS] = c->events;
    info[GS_INFO_EVALS] = (double)c->evals;
    info[GS_INFO_SURFACE] = c->fail_surface;
    info[GS_INFO_TIME] = c->fail_time;
    info[GS_INFO_GRAZING] = c->grazing;
    info[GS_INFO_LOGGED] = c->logged;
    info[GS_INFO_GLIDED] = (double)c->glided;
    free(c->mem);
    free(c->side);
    free(c->tab);
    c->mem = NULL;
    c->side = NULL;
    c->tab = NULL;
    return status;
}

static void gs_read_sides(gs_ctx *c, double t, const double *y)
{
    if (!c->ns) return;
    GS_SWITCHING(c->m, t, y, c->p, NULL, c->hC);
    for (int i = 0; i < c->ns; ++i) c->side[i] = c->hC[i] >= 0.0 ? 1 : -1;
}

/* out = J Phi (n x n, row-major); the glide calls it with n the model's size, a constant */
GS_HOT void gs_jphi(int n, const double *J, const double *Phi, double *out)
{
    for (int i = 0; i < n; ++i) {
        const double *const Ji = J + (size_t)i * n;
        double *const row = out + (size_t)i * n;
        for (int k = 0; k < n; ++k) {
            double acc = 0.0;
            for (int m = 0; m < n; ++m) acc += Ji[m] * Phi[(size_t)m * n + k];
            row[k] = acc;
        }
    }
}

/* The step code of both RK4 loops. The general loop calls these with n = c->n; the glide (below) with
 * n = GS_N_STATE, a constant, on arrays of that size, so that the compiler can keep them in registers.
 * Being one code, the two give the same numbers to the bit (tests/engine/test_glide.py). */

/* F (and, with Phi, J Phi) at (t, y) for the sides side (NULL: the state's own); ex: the excitations at t,
 * or NULL; J: n x n scratch */
GS_HOT void gs_field_at(const gs_model *m, const double *p, const int *side, int n, double t, const double *ex,
                        const double *y, const double *Phi, double *J, double *dy, double *dPhi)
{
    GS_FIELD(m, t, y, p, ex, side, dy, Phi ? J : NULL);
    if (Phi) gs_jphi(n, J, Phi, dPhi);
}

/* One stage of RK4: F (and J Phi) at (ts, y + w kp) (and Phi + w Kp) into ko (Ko); ys, Ps, J: scratch */
GS_HOT void gs_rk4_stage(const gs_model *m, const double *p, const int *side, int n, int var, double ts,
                         const double *ex, double w, const double *y, const double *Phi, const double *kp,
                         const double *Kp, double *ys, double *Ps, double *J, double *ko, double *Ko)
{
    for (int i = 0; i < n; ++i) ys[i] = y[i] + w * kp[i];
    if (var)
        for (int i = 0; i < n * n; ++i) Ps[i] = Phi[i] + w * Kp[i];
    gs_field_at(m, p, side, n, ts, ex, ys, var ? Ps : NULL, J, ko, var ? Ko : NULL);
}

/* the RK4 step's end: yo = y + w (k0 + 2 k1 + 2 k2 + k3) */
GS_HOT void gs_rk4_sum(int n, double w, const double *y, const double *k0, const double *k1, const double *k2,
                       const double *k3, double *yo)
{
    for (int i = 0; i < n; ++i) yo[i] = y[i] + w * (k0[i] + 2 * k1[i] + 2 * k2[i] + k3[i]);
}

/* One classical RK4 step of size h from (t, y, Phi), with var = Phi is integrated: k[0] (and K[0]) hold
 * F (and J Phi) at (t + lo, y); the stages go to k[1..3] (K[1..3]), the result to (yo, Phio). The last
 * stage sits hi before t + h (and the first, k[0], lo after t): one-sided limits next to a time
 * discontinuity. exm and ex1: the excitations at the middle and the end of the step, or NULL. ys, Ps,
 * J: scratch. The stages are written out (not a loop), so that the glide's arrays stay in registers. */
GS_HOT void gs_rk4_core(const gs_model *m, const double *p, const int *side, int n, int var, double t, double h,
                        double hi, const double *exm, const double *ex1, const double *y, const double *Phi,
                        double *const *k, double *const *K, double *ys, double *Ps, double *J, double *yo,
                        double *Phio)
{
    gs_rk4_stage(m, p, side, n, var, t + 0.5 * h, exm, 0.5 * h, y, Phi, k[0], K[0], ys, Ps, J, k[1], K[1]);
    gs_rk4_stage(m, p, side, n, var, t + 0.5 * h, exm, 0.5 * h, y, Phi, k[1], K[1], ys, Ps, J, k[2], K[2]);
    gs_rk4_stage(m, p, side, n, var, t + h - hi, ex1, 1.0 * h, y, Phi, k[2], K[2], ys, Ps, J, k[3], K[3]);
    const double w = h / 6.0;
    gs_rk4_sum(n, w, y, k[0], k[1], k[2], k[3], yo);
    if (var) {
        const double *const K0 = K[0], *const K1 = K[1], *const K2 = K[2], *const K3 = K[3];
        for (int i = 0; i < n * n; ++i) Phio[i] = Phi[i] + w * (K0[i] + 2 * K1[i] + 2 * K2[i] + K3[i]);
    }
}

/* F (and J Phi) at (t, y) for the current sides, counted; ex: the excitations at t, or NULL */
GS_HOT void gs_eval(gs_ctx *c, double t, const double *ex, const double *y, const double *Phi, double *dy,
                    double *dPhi)
{
    gs_field_at(c->m, c->p, c->side, c->n, t, ex, y, Phi, c->J, dy, dPhi);
    c->evals++;
}

GS_HOT int gs_finite(const double *v, int n)
{
    for (int i = 0; i < n; ++i)
        if (!isfinite(v[i])) return 0;
    return 1;
}


#if defined(GS_N_STATE) && GS_N_STATE <= 16
#define GS_GLIDE 1
#define GS_GN GS_N_STATE
#define GS_GS (GS_N_SWITCHING + 1)
#endif

/* ------------------------------------------------------------------ steppers */

/* One step of size h from (t, y, Phi) with the stage arrays k (and K when Phi); k[0] (and K[0]) must
 * hold F at (t + lo, y). The first and last stages sit lo after t and hi before t + h: one-sided
 * limits next to a time discontinuity. ex, when not NULL, holds the excitations at the middle
 * (ex[0]) and the end (ex[1]) of the step. */
typedef void (*gs_stepper)(gs_ctx *, double **k, double **K, double t, double h, const double *y,
                           const double *Phi, double *yo, double *Phio, double lo, double hi,
                           const double *const *ex);

/* gs_rk4_core on the context's arrays, counted */
GS_HOT void gs_rk4_step(gs_ctx *c, double **k, double **K, double t, double h, const double *y,
                        const double *Phi, double *yo, double *Phio, double lo, double hi, const double *const *ex)
{
    (void)lo;   /* k[0] holds the first stage, at t + lo */
    gs_rk4_core(c->m, c->p, c->side, c->n, Phi != NULL, t, h, hi, ex ? ex[0] : NULL, ex ? ex[1] : NULL, y, Phi, k, K,
                c->ys, c->Ps, c->J, yo, Phio);
    c->evals += 3;
}

static const double DP_C[7] = {0.0, 1.0 / 5, 3.0 / 10, 4.0 / 5, 8.0 / 9, 1.0, 1.0};
static const double DP_A[7][6] = {
    {0},
    {1.0 / 5},
    {3.0 / 40, 9.0 / 40},
    {44.0 / 45, -56.0 / 15, 32.0 / 9},
    {19372.0 / 6561, -25360.0 / 2187, 64448.0 / 6561, -212.0 / 729},
    {9017.0 / 3168, -355.0 / 33, 46732.0 / 5247, 49.0 / 176, -5103.0 / 18656},
    {35.0 / 384, 0.0, 500.0 / 1113, 125.0 / 192, -2187.0 / 6784, 11.0 / 84},
};
static const double DP_E[7] = {71.0 / 57600, 0.0, -71.0 / 16695, 71.0 / 1920, -17253.0 / 339200, 22.0 / 525, -1.0 / 40};
/* Shampine's quartic continuous extension: y(t + th h) = y + h sum_s k_s sum_j DP_P[s][j] th^(j+1) */
static const double DP_P[7][4] = {
    {1.0, -8048581381.0 / 2820520608, 8663915743.0 / 2820520608, -12715105075.0 / 11282082432},
    {0.0, 0.0, 0.0, 0.0},
    {0.0, 131558114200.0 / 32700410799, -68118460800.0 / 10900136933, 87487479700.0 / 32700410799},
    {0.0, -1754552775.0 / 470086768, 14199869525.0 / 1410260304, -10690763975.0 / 1880347072},
    {0.0, 127303824393.0 / 49829197408, -318862633887.0 / 49829197408, 701980252875.0 / 199316789632},
    {0.0, -282668133.0 / 205662961, 2019193451.0 / 616988883, -1453857185.0 / 822651844},
    {0.0, 40617522.0 / 29380423, -110615467.0 / 29380423, 69997945.0 / 29380423},
};

/* one Dormand-Prince step; stage 7, at t + h with the 5th-order state, is k[6] (first same as last),
 * and c->err receives y5 - y4 */
static void gs_dp_step(gs_ctx *c, double **k, double **K, double t, double h, const double *y,
                       const double *Phi, double *yo, double *Phio, double lo, double hi, const double *const *ex)
{
    int n = c->n, nn = Phi ? c->nn : 0;
    (void)lo;
    (void)ex;
    for (int s = 1; s < 7; ++s) {
        for (int i = 0; i < n; ++i) {
            double acc = 0.0;
            for (int j = 0; j < s; ++j) acc += DP_A[s][j] * k[j][i];
            c->ys[i] = y[i] + h * acc;
        }
        for (int i = 0; i < nn; ++i) {
            double acc = 0.0;
            for (int j = 0; j < s; ++j) acc += DP_A[s][j] * K[j][i];
            c->Ps[i] = Phi[i] + h * acc;
        }
        gs_eval(c, t + DP_C[s] * h - (s >= 5 ? hi : 0.0), NULL, c->ys, Phi ? c->Ps : NULL, k[s], Phi ? K[s] : NULL);
    }
    memcpy(yo, c->ys, sizeof(double) * n);
    if (nn) memcpy(Phio, c->Ps, sizeof(double) * nn);
    for (int i = 0; i < n; ++i) {
        double acc = 0.0;
        for (int j = 0; j < 7; ++j) acc += DP_E[j] * k[j][i];
        c->err[i] = h * acc;
    }
}

/* the dense-output state at t + th h of the last Dormand-Prince step (stages k) from y */
static void gs_dp_dense(gs_ctx *c, double h, const double *y, double th, double *out)
{
    double w[7];
    for (int s = 0; s < 7; ++s) {
        const double *P = DP_P[s];
        w[s] = th * (P[0] + th * (P[1] + th * (P[2] + th * P[3])));
    }
    for (int i = 0; i < c->n; ++i) {
        double acc = 0.0;
        for (int s = 0; s < 7; ++s) acc += w[s] * c->k[s][i];
        out[i] = y[i] + h * acc;
    }
}

/* ------------------------------------------------------------------ events */

static void gs_log(gs_ctx *c, double t, int i, const double *y)
{
    if (c->logged < c->elog_cap) {
        double *row = c->elog + (size_t)c->logged * (3 + c->n);
        row[0] = t;
        row[1] = i;
        row[2] = c->side[i];
        memcpy(row + 3, y, sizeof(double) * c->n);
        c->logged++;
    }
}

/* side * h_i on the step map at fraction th of the step (probing stages: k[0] is kept) */
static double gs_g(gs_ctx *c, gs_stepper step, int i, double t, double h, const double *y, double lo, double th)
{
    c->q[0] = c->k[0];
    step(c, c->q, c->K, t, th * h, y, NULL, c->yt, NULL, lo, 0.0, NULL);
    GS_SWITCHING(c->m, t + th * h, c->yt, c->p, NULL, c->hC);
    return c->side[i] * c->hC[i];
}

/* Illinois regula falsi: the first th in (a, b] with g(th) <= 0, given g(a) >= 0 > g(b) */
static double gs_root(gs_ctx *c, gs_stepper step, int i, double t, double h, const double *y, double lo,
                      double a, double ga, double b, double gb)
{
    int keep = 0;
    if (ga < 0.0) ga = 0.0;
    for (int it = 0; it < 200 && (b - a) * fabs(h) > GS_LOCATE_TOL * fmax(1.0, fabs(t)); ++it) {
        double m = (ga - gb) != 0.0 ? a + (b - a) * ga / (ga - gb) : 0.5 * (a + b);
        if (!(m > a && m < b)) m = 0.5 * (a + b);
        double gm = gs_g(c, step, i, t, h, y, lo, m);
        if (gm == 0.0) return m;   /* on the surface: the crossing itself (regula falsi would stall on it) */
        if (gm > 0.0) { a = m; ga = gm; if (keep == -1) gb *= 0.5; keep = -1; }
        else { b = m; gb = gm; if (keep == 1) ga *= 0.5; keep = 1; }
    }
    return b;
}

/* side * dh_i/dt along the cubic Hermite interpolant of the step (y0, f0) -> (y1, f1), at fraction th */
static double gs_rate_on_interpolant(gs_ctx *c, int i, double t, double h, const double *y0, const double *f0,
                                     const double *y1, const double *f1, double th)
{
    int n = c->n;
    double t2 = th * th, t3 = t2 * th;
    double h00 = 2 * t3 - 3 * t2 + 1, h10 = t3 - 2 * t2 + th, h01 = 3 * t2 - 2 * t3, h11 = t3 - t2;
    double d00 = 6 * t2 - 6 * th, d10 = 3 * t2 - 4 * th + 1, d11 = 3 * t2 - 2 * th;
    for (int k = 0; k < n; ++k) c->yt[k] = h00 * y0[k] + h10 * h * f0[k] + h01 * y1[k] + h11 * h * f1[k];
    GS_SWITCHING_JAC(c->m, t + th * h, c->yt, c->p, NULL, c->dC, c->tC);
    const double *nv = c->dC + (size_t)i * n;
    double rate = c->tC[i];
    for (int k = 0; k < n; ++k) rate += nv[k] * (d00 * (y0[k] - y1[k]) / h + d10 * f0[k] + d11 * f1[k]);
    return c->side[i] * rate;
}

/* Could side*h reach the surface inside a step that ends on its side at both ends, with a rate that turns
 * from approaching (ra < 0) to receding (rb > 0)? The cubic Hermite of side*h through the ends' values a,
 * b >= 0 and rates says: its minimum below half the nearer end's distance asks for a look (the cubic's
 * error is of fourth order in the step h); a turning point far from the surface is left alone. */
GS_HOT int gs_may_recross(double a, double ra, double b, double rb, double h)
{
    const double ma = ra * h, mb = rb * h;   /* the rates per unit fraction of the step */
    const double A = 6 * a + 3 * ma - 6 * b + 3 * mb, B = -6 * a - 4 * ma + 6 * b - 2 * mb;
    double lo = 0.0, hi = 1.0;               /* p'(th) = A th^2 + B th + ma turns from < 0 to > 0 */
    for (int k = 0; k < 40; ++k) {
        const double m = 0.5 * (lo + hi);
        if ((A * m + B) * m + ma < 0.0) lo = m; else hi = m;
    }
    const double th = 0.5 * (lo + hi), t2 = th * th, t3 = t2 * th;
    const double p = a * (2 * t3 - 3 * t2 + 1) + ma * (t3 - 2 * t2 + th) + b * (3 * t2 - 2 * t3) + mb * (t3 - t2);
    return !(p > 0.5 * fmin(a, b));
}

/* Does a surface on side s need a look in a step of size h, with h and its rate along the trajectory
 * hA, rA at the step's start and hB, rB at its end? It does when side*h is negative at the end, or
 * (locate: events located, not the papers' method) when its rate turns from approaching to receding
 * and gs_may_recross says the surface may have been crossed and recrossed. Both loops ask this. */
GS_HOT int gs_needs_look(int side, int locate, double hA, double hB, double rA, double rB, double h)
{
    const double s = side;   /* +1 or -1: the products below are exact */
    return s * hB < 0.0
           || (locate && s * rA < 0.0 && s * rB > 0.0 && gs_may_recross(s * hA, s * rA, s * hB, s * rB, h));
}

/* The earliest crossing inside the step (t, y) -> (t + h, yn) of a surface flagged by gs_detect: its
 * index (or -1) and fraction *theta. */
static int gs_locate(gs_ctx *c, gs_stepper step, double t, double h, const double *y, const double *yn,
                     double lo, double *theta)
{
    int best = -1;
    double best_theta = 2.0;
    for (int i = 0; i < c->ns; ++i) {
        int s = c->side[i];
        double g1 = s * c->hB[i];
        if (g1 < 0.0) {
            double th = gs_root(c, step, i, t, h, y, lo, 0.0, s * c->hA[i], 1.0, g1);
            if (th < best_theta) { best_theta = th; best = i; }
            continue;
        }
        /* the same side at both ends: is the surface crossed and recrossed inside the step? */
        if (!gs_needs_look(s, c->mode == 0, c->hA[i], c->hB[i], c->rA[i], c->rB[i], h)) continue;
        double a = 0.0, b = 1.0;   /* the minimum of side*h on the interpolant */
        while (b - a > 1e-8) {
            double m = 0.5 * (a + b);
            if (gs_rate_on_interpolant(c, i, t, h, y, c->k[0], yn, c->f1, m) < 0.0) a = m; else b = m;
        }
        double th = 0.5 * (a + b);
        if (th >= best_theta) continue;
        double gm = gs_g(c, step, i, t, h, y, lo, th);
        if (gm < 0.0) {
            th = gs_root(c, step, i, t, h, y, lo, 0.0, s * c->hA[i], th, gm);
            if (th < best_theta) { best_theta = th; best = i; }
        }
    }
    *theta = best_theta;
    return best;
}

/* The earliest crossing inside the step: a surface whose sign changed over the step, or (locate mode)
 * whose rate along the trajectory turned from approaching to receding inside it, is located; -1 when
 * no surface needs a look. hA/rA hold h and its rate at the start, hB/rB at the end. */
GS_HOT int gs_detect(gs_ctx *c, gs_stepper step, double t, double h, const double *y, const double *yn,
                     double lo, double *theta)
{
    int look = 0;
    for (int i = 0; i < c->ns; ++i)
        look |= gs_needs_look(c->side[i], c->mode == 0, c->hA[i], c->hB[i], c->rA[i], c->rB[i], h);
    *theta = 2.0;
    return look ? gs_locate(c, step, t, h, y, yn, lo, theta) : -1;
}

/* At a located crossing of surface i at (t, y): the sliding check, the grazing count, the saltation
 * matrix applied to Phi, and the switch of side. Returns a status. */
static int gs_cross(gs_ctx *c, int i, double t, const double *y, double *Phi)
{
    int n = c->n, s = c->side[i];
    GS_SWITCHING_JAC(c->m, t, y, c->p, NULL, c->dC, c->tC);
    const double *nv = c->dC + (size_t)i * n;
    gs_eval(c, t, NULL, y, NULL, c->fm, NULL);
    c->side[i] = -s;
    gs_eval(c, t, NULL, y, NULL, c->fp, NULL);
    double rm = c->tC[i], rp = c->tC[i], nn2 = 0.0, fm2 = 0.0, fp2 = 0.0;
    for (int k = 0; k < n; ++k) {
        rm += nv[k] * c->fm[k];
        rp += nv[k] * c->fp[k];
        nn2 += nv[k] * nv[k];
        fm2 += c->fm[k] * c->fm[k];
        fp2 += c->fp[k] * c->fp[k];
    }
    /* the far side's field drives the state back into the surface: the motion would slide along it */
    if (s * rp > 1e-12 * sqrt(nn2 * fp2) && s * rm < 0.0) {
        c->side[i] = s;
        c->fail_surface = i;
        c->fail_time = t;
        return GS_SLIDING;
    }
    if (fabs(rm) < c->grazing_tol * sqrt(nn2 * fm2)) c->grazing++;
    if (Phi && c->saltation && fabs(rm) > 1e-300) {
        for (int k = 0; k < n; ++k) {       /* row = n^T Phi */
            double acc = 0.0;
            for (int m = 0; m < n; ++m) acc += nv[m] * Phi[(size_t)m * n + k];
            c->row[k] = acc;
        }
        for (int r = 0; r < n; ++r) {
            double coef = (c->fp[r] - c->fm[r]) / rm;
            if (coef == 0.0) continue;
            for (int k = 0; k < n; ++k) Phi[(size_t)r * n + k] += coef * c->row[k];
        }
    }
    c->events++;
    c->step_events++;
    gs_log(c, t, i, y);
    return GS_OK;
}

static int gs_stalled(gs_ctx *c, double t_old, double t_new, int i)
{
    if (t_new > t_old) { c->stalls = 0; return 0; }
    if (++c->stalls < GS_STALL_LIMIT) return 0;
    c->fail_surface = i;
    c->fail_time = t_new;
    return 1;
}

/* ------------------------------------------------------------------ time discontinuities */

static int gs_cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static int gs_same_time(double a, double b) { return fabs(a - b) <= 1e-14 * (1.0 + fabs(a)); }

/* known time discontinuities in [t0, t1] (those within rounding of t0 or t1 snapped onto them),
 * sorted; *count < 0 when out of memory */
static double *gs_instants(const gs_model *m, const double *p, double t0, double t1, int *count)
{
    int ne = m->n_time_events, ni = 0, cap = 64;
    *count = 0;
    if (ne <= 0) return NULL;
    double *ev = (double *)malloc(sizeof(double) * 2 * (size_t)ne);
    double *instants = (double *)malloc(sizeof(double) * cap);
    if (!ev || !instants) { free(ev); free(instants); *count = -1; return NULL; }
    m->time_events(p, ev);
    for (int e = 0; e < ne; ++e) {
        double rate = ev[2 * e], off = ev[2 * e + 1];
        if (!(rate > 0) || !isfinite(rate) || !isfinite(off)) continue;
        for (double kk = floor((rate * t0 - off) / (2 * M_PI));; kk += 1.0) {
            double ti = (off + 2 * M_PI * kk) / rate;
            if (gs_same_time(ti, t0)) ti = t0;
            if (gs_same_time(ti, t1)) ti = t1;
            if (ti > t1) break;
            if (ti < t0) continue;
            if (ni == cap) {
                double *grown = (double *)realloc(instants, sizeof(double) * 2 * cap);
                if (!grown) { free(ev); free(instants); *count = -1; return NULL; }
                instants = grown;
                cap *= 2;
            }
            instants[ni++] = ti;
        }
    }
    free(ev);
    qsort(instants, ni, sizeof(double), gs_cmp);
    *count = ni;
    return instants;
}

static double gs_nudge(double t, double h)
{
    double e = 1e-13 * (1.0 + fabs(t));
    return e > 0.25 * fabs(h) ? 0.0 : e;
}

/* ------------------------------------------------------------------ renormalisation */

/* Orthonormalise the columns of Phi (n x n, row-major) in place by modified Gram-Schmidt; the log of
 * each column's norm (after the projections) into out[0..n) */
static void gs_renormalise(int n, double *Phi, double *out)
{
    for (int j = 0; j < n; ++j) {
        for (int i = 0; i < j; ++i) {
            double dot = 0.0;
            for (int r = 0; r < n; ++r) dot += Phi[(size_t)r * n + i] * Phi[(size_t)r * n + j];
            for (int r = 0; r < n; ++r) Phi[(size_t)r * n + j] -= dot * Phi[(size_t)r * n + i];
        }
        double norm = 0.0;
        for (int r = 0; r < n; ++r) norm += Phi[(size_t)r * n + j] * Phi[(size_t)r * n + j];
        norm = sqrt(norm);
        out[j] = log(norm);
        if (norm > 0.0)
            for (int r = 0; r < n; ++r) Phi[(size_t)r * n + j] /= norm;
    }
}

/* ------------------------------------------------------------------ the loops */

/* Set up the table of excitations, one entry per stage time of each grid step (its start and middle):
 * over one forcing period and reused in every later one when the grid fits the period and the
 * excitations repeat over it; else over the span itself when it is at most GS_TABLE_SPAN steps (the
 * table then costs two evaluations per step, where the stages would take four). Returns a status
 * (GS_NO_MEMORY) or GS_OK. */
#define GS_TABLE_SPAN 16384
static int gs_table_open(gs_ctx *c, double t0, double H, int nsteps)
{
    const gs_model *m = c->m;
    double T = m->period(c->p);
    c->nex = m->n_excite;
    if (c->nex < 1) return GS_OK;
    double np = T > 0 && isfinite(T) ? floor(T / H + 0.5) : 0.0;
    int periodic = np >= 1 && np < nsteps && fabs(np * H - T) <= 1e-9 * H;
    if (periodic) {
        double *a = (double *)malloc(sizeof(double) * 2 * (size_t)c->nex), *b = a ? a + c->nex : NULL;
        if (!a) return GS_NO_MEMORY;
        for (int j = 0; j < 4 && periodic; ++j) {
            double ta = t0 + (j + 0.3715) * T / 4;
            GS_EXCITE(m, ta, c->p, a);
            GS_EXCITE(m, ta + T, c->p, b);
            for (int e = 0; e < c->nex; ++e)
                if (!(fabs(a[e] - b[e]) <= 1e-11 * (1.0 + fabs(a[e])))) periodic = 0;
        }
        free(a);
    }
    int n_per = periodic ? (int)np : nsteps <= GS_TABLE_SPAN ? nsteps : 0;
    if (!n_per) return GS_OK;
    c->tab = (double *)malloc(sizeof(double) * 2 * (size_t)n_per * c->nex);
    if (!c->tab) return GS_NO_MEMORY;
    for (int k = 0; k < n_per; ++k) {
        GS_EXCITE(m, t0 + k * H, c->p, c->tab + (2 * (size_t)k) * c->nex);
        GS_EXCITE(m, t0 + k * H + 0.5 * H, c->p, c->tab + (2 * (size_t)k + 1) * c->nex);
    }
    c->tab_n = n_per;
    return GS_OK;
}

/* the excitations at the start (which = 0) or middle (which = 1) of grid step kt of the period */
GS_HOT const double *gs_table(const gs_ctx *c, int kt, int which)
{
    return c->tab + (2 * (size_t)kt + (size_t)which) * c->nex;
}

GS_HOT void gs_swap(double **a, double **b)
{
    double *t = *a;
    *a = *b;
    *b = t;
}

/* The papers' method on one step: ten steps of a tenth, the field evaluated as a plain piecewise
 * function of each stage's own state (the sides read again at every stage); no location. */
static void gs_paper_step(gs_ctx *c, double t, double h, double *y, double *Phi)
{
    int n = c->n;
    int *sides = c->side;
    c->side = NULL;   /* gs_eval now reads the sides of each stage's state */
    for (int s = 0; s < 10; ++s) {
        double ts = t + s * h / 10;
        gs_eval(c, ts, NULL, y, Phi, c->k[0], c->K[0]);
        gs_rk4_step(c, c->k, c->K, ts, h / 10, y, Phi, c->yn, c->Pn, 0.0, 0.0, NULL);
        memcpy(y, c->yn, sizeof(double) * n);
        if (Phi) memcpy(Phi, c->Pn, sizeof(double) * c->nn);
    }
    c->side = sides;
    memcpy(c->side_old, c->side, sizeof(int) * c->ns);
    gs_read_sides(c, t + h, y);
    for (int i = 0; i < c->ns; ++i)
        if (c->side[i] != c->side_old[i]) { c->events++; gs_log(c, t + h, i, y); }
}

/* the step is over: carry the end values (field, surfaces) into the next step's start */
GS_HOT int gs_carry(gs_ctx *c, double **f_end, double **F_end, int carry_field)
{
    if (carry_field) {
        gs_swap(&c->k[0], f_end);
        if (c->nn) gs_swap(&c->K[0], F_end);
    }
    gs_swap(&c->hA, &c->hB);
    gs_swap(&c->rA, &c->rB);
    return carry_field;
}

#ifdef GS_GLIDE
/* ------------------------------------------------------------------ the glide
 *
 * The fast path of gs_rk4, compiled when the model's sizes are known (templates/c/unit.c) and small:
 * whole grid steps on the table of excitations, with the state, the stages and Phi in local arrays
 * of the model's size, so that the compiler keeps them in registers. It runs the general loop's own
 * step code (gs_rk4_core, gs_field_at, gs_needs_look) with n the model's size, so the results are the
 * same to the bit, and stops before the first step that needs more than a plain step: one whose end
 * has a surface to look at (gs_needs_look), or a state that is not finite, or that reaches the time discontinuity at
 * `limit`, or lies beyond step kmax. The general loop then takes that step. On entry and exit
 * c->k[0] (and c->K[0]) hold the field at (t0 + k H, y) and c->hA, c->rA the surfaces and their
 * rates there. Returns the number of steps taken.
 */

/* the glide with (var = 1) or without (var = 0) Phi, inlined twice with var a constant */
GS_HOT int gs_glide_with(gs_ctx *c, double t0, double H, int k0, int kt, int kmax, double limit, double *y,
                         double *Phi, double *rec, const int var)
{
    const int locate = c->mode == 0, nex = c->nex;
    double hA[GS_GS], hB[GS_GS], rA[GS_GS], rB[GS_GS];
    memcpy(hA, c->hA, sizeof(double) * GS_N_SWITCHING);
    memcpy(rA, c->rA, sizeof(double) * GS_N_SWITCHING);
    double Y[GS_GN], F[5][GS_GN], P[GS_GN * GS_GN], K[5][GS_GN * GS_GN], Yn[GS_GN], Pn[GS_GN * GS_GN];
    double ys[GS_GN], Ps[GS_GN * GS_GN], J[GS_GN * GS_GN];   /* the stages' scratch */
    double *const k4[4] = {F[0], F[1], F[2], F[3]}, *const K4[4] = {K[0], K[1], K[2], K[3]};
    memcpy(Y, y, sizeof Y);
    memcpy(F[0], c->k[0], sizeof F[0]);
    if (var) {
        memcpy(P, Phi, sizeof P);
        memcpy(K[0], c->K[0], sizeof K[0]);
    }
    /* the excitations from the table (a model without excitations has none: NULL) */
    const double *const tab = c->tab, *const tab_end = tab ? tab + 2 * (size_t)c->tab_n * nex : NULL;
    const double *e0 = tab ? tab + 2 * (size_t)kt * nex : NULL;
    int k = k0;
    for (; k <= kmax; ++k) {
        const double t = t0 + k * H, tb = t0 + (k + 1) * H, h = tb - t;
        if (limit <= tb) break;
        const double *const em = tab ? e0 + nex : NULL;
        const double *const e1 = !tab ? NULL : e0 + 2 * nex == tab_end ? tab : e0 + 2 * nex;
        gs_rk4_core(c->m, c->p, c->side, GS_GN, var, t, h, 0.0, em, e1, Y, var ? P : NULL, k4, K4, ys, Ps, J, Yn,
                    Pn);
        if (!gs_finite(Yn, GS_GN)) break;   /* the general loop takes the step, and stops */
        /* the field at the end: the next step's first stage */
        gs_field_at(c->m, c->p, c->side, GS_GN, tb, e1, Yn, var ? Pn : NULL, J, F[4], K[4]);
        int look = 0;
        if (GS_N_SWITCHING) {
            GS_RATES(c->m, tb, Yn, c->p, e1, F[4], hB, rB);
            for (int i = 0; i < GS_N_SWITCHING; ++i)
                look |= gs_needs_look(c->side[i], locate, hA[i], hB[i], rA[i], rB[i], h);
        }
        if (look) break;
        memcpy(Y, Yn, sizeof Y);
        memcpy(F[0], F[4], sizeof F[0]);
        memcpy(hA, hB, sizeof hA);
        memcpy(rA, rB, sizeof rA);
        if (var) {
            memcpy(P, Pn, sizeof P);
            memcpy(K[0], K[4], sizeof K[0]);
        }
        if (rec && (k + 1) % c->rec_every == 0)
            memcpy(rec + (size_t)((k + 1) / c->rec_every) * GS_GN, Y, sizeof Y);
        e0 = e1;
    }
    if (k == k0) return 0;
    memcpy(y, Y, sizeof Y);
    memcpy(c->k[0], F[0], sizeof F[0]);
    memcpy(c->hA, hA, sizeof(double) * GS_N_SWITCHING);
    memcpy(c->rA, rA, sizeof(double) * GS_N_SWITCHING);
    if (var) {
        memcpy(Phi, P, sizeof P);
        memcpy(c->K[0], K[0], sizeof K[0]);
    }
    c->evals += 4L * (k - k0);
    c->glided += k - k0;
    return k - k0;
}

static int gs_glide(gs_ctx *c, double t0, double H, int k0, int kt, int kmax, double limit, double *y, double *Phi,
                    double *rec)
{
    return Phi ? gs_glide_with(c, t0, H, k0, kt, kmax, limit, y, Phi, rec, 1)
               : gs_glide_with(c, t0, H, k0, kt, kmax, limit, y, NULL, rec, 0);
}
#endif

/* One gs_rk4 run, held between its steps: the context, the grid, the loop's state. gs_rk4 and gs_rk4_lanes both
 * run it: gs_rk4_begin, then gs_rk4_step for each grid step k (the glide may take whole steps between), then
 * gs_rk4_end. */
typedef struct {
    gs_ctx c;
    double t0, t1, H;
    int nsteps, ni, next, have_k1, have_h, at_jump, kt, status, open;
    long budget;
    double *instants, *y, *Phi, *rec, *logs, *info;
    int *side;
} gs_run;

/* Open run r (the arguments of gs_rk4); when r->open is 0 the run is over already and the status returned */
static int gs_rk4_begin(gs_run *r, GS_INTEGRATOR_PARAMS)
{
    gs_ctx *c = &r->c;
    memset(r, 0, sizeof *r);
    r->info = info;
    r->side = side;
    int status = gs_open(c, m, p, t0, y, Phi != NULL, opt, elog, elog_cap, side);
    if (status) return gs_finish(c, status, info, side);
    if (!(nsteps >= 1) || !isfinite(t0) || !isfinite(t1) || !(t1 > t0) || !gs_finite(y, c->n)
        || (c->renorm && (!Phi || !logs || nsteps % c->renorm)) || nsteps % c->rec_every)
        return gs_finish(c, GS_BAD_ARGUMENTS, info, side);
    r->t0 = t0;
    r->t1 = t1;
    r->nsteps = nsteps;
    r->H = (t1 - t0) / nsteps;
    if ((status = gs_table_open(c, t0, r->H, nsteps))) return gs_finish(c, status, info, side);
    r->instants = gs_instants(m, p, t0, t1, &r->ni);
    if (r->ni < 0) return gs_finish(c, GS_NO_MEMORY, info, side);
    r->at_jump = r->ni > 0 && r->instants[0] == t0;
    r->budget = (long)c->budget * nsteps;
    r->y = y;
    r->Phi = Phi;
    r->rec = rec;
    r->logs = logs;
    if (rec) memcpy(rec, y, sizeof(double) * c->n);
    r->open = 1;
    return GS_OK;
}

/* grid step k of run r through the general loop (events, time discontinuities, the record, renormalisation) */
static void gs_rk4_step_general(gs_run *r, int k)
{
    gs_ctx *const c = &r->c;
    const gs_model *const m = c->m;
    const double *const p = c->p, t0 = r->t0, t1 = r->t1, H = r->H;
    const int n = c->n, nn = c->nn, nsteps = r->nsteps, ni = r->ni, kt = r->kt;
    double *const y = r->y, *const Phi = r->Phi, *const rec = r->rec, *const logs = r->logs;
    const double *const instants = r->instants;
    int status = GS_OK, next = r->next, have_k1 = r->have_k1, have_h = r->have_h, at_jump = r->at_jump;
    const long budget = r->budget;
    double t = t0 + k * H, tend = (k == nsteps - 1) ? t1 : t0 + (k + 1) * H;
    c->step_events = 0;
    while (t < tend) {
        while (next < ni && instants[next] <= t) next++;
        int to_jump = next < ni && instants[next] <= tend;
        double tb = to_jump ? instants[next] : tend, h = tb - t;
        double lo = at_jump ? gs_nudge(t, h) : 0.0, hi = to_jump ? gs_nudge(tb, h) : 0.0;
        /* a whole grid step away from any jump reads its excitations from the table */
        int whole = c->tab && !at_jump && !to_jump && t == t0 + k * H && k < nsteps - 1;
        const double *ex0 = whole ? gs_table(c, kt, 0) : NULL;
        const double *exs[2] = {whole ? gs_table(c, kt, 1) : NULL,
                                whole ? gs_table(c, kt + 1 == c->tab_n ? 0 : kt + 1, 0) : NULL};
        const double *const *ex = whole ? exs : NULL;
        if (!have_k1) gs_eval(c, t + lo, ex0, y, Phi, c->k[0], c->K[0]);
        if (c->ns && !have_h) GS_RATES(m, t, y, p, ex0, c->k[0], c->hA, c->rA);
        gs_rk4_step(c, c->k, c->K, t, h, y, Phi, c->yn, c->Pn, lo, hi, ex);
        if (!gs_finite(c->yn, n)) { status = GS_DIVERGED; c->fail_time = t; break; }
        /* the field at the end: the end rate of h, and the next step's first stage */
        gs_eval(c, tb - hi, exs[1], c->yn, Phi ? c->Pn : NULL, c->f1, c->F1);
        double theta = 2.0;
        int i = -1;
        if (c->ns) {
            GS_RATES(m, tb, c->yn, p, exs[1], c->f1, c->hB, c->rB);
            i = gs_detect(c, gs_rk4_step, t, h, y, c->yn, lo, &theta);
        }
        if (i >= 0 && c->mode == 1) {
            gs_paper_step(c, t, h, y, Phi);
            have_k1 = have_h = 0;
            at_jump = to_jump;
            t = tb;
            continue;
        }
        if (i >= 0) {
            double ts = t + theta * h;
            gs_rk4_step(c, c->k, c->K, t, theta * h, y, Phi, c->yn, c->Pn, lo, 0.0, NULL);
            memcpy(y, c->yn, sizeof(double) * n);
            if (Phi) memcpy(Phi, c->Pn, sizeof(double) * nn);
            if ((status = gs_cross(c, i, ts, y, Phi))) break;
            if (c->step_events > c->budget || c->events > budget) {
                status = GS_CHATTER; c->fail_surface = i; c->fail_time = ts; break;
            }
            if (gs_stalled(c, t, ts, i)) { status = GS_STALLED; break; }
            have_k1 = have_h = at_jump = 0;
            t = ts;
            continue;
        }
        for (int j = 0; j < n; ++j) y[j] = c->yn[j];
        for (int j = 0; j < (Phi ? nn : 0); ++j) Phi[j] = c->Pn[j];
        have_k1 = gs_carry(c, &c->f1, &c->F1, !to_jump);
        have_h = c->ns > 0;
        at_jump = to_jump;
        t = tb;
    }
    if (rec && !status && (k + 1) % c->rec_every == 0)
        memcpy(rec + (size_t)((k + 1) / c->rec_every) * n, y, sizeof(double) * n);
    if (c->renorm && !status && (k + 1) % c->renorm == 0) {
        gs_renormalise(n, Phi, logs + (size_t)((k + 1) / c->renorm - 1) * n);
        have_k1 = 0;
    }
    r->status = status;
    r->next = next;
    r->have_k1 = have_k1;
    r->have_h = have_h;
    r->at_jump = at_jump;
}

/* the table entry after grid step k's: the next step's */
GS_HOT void gs_rk4_advance(gs_run *r) { r->kt = (r->kt + 1 == r->c.tab_n) ? 0 : r->kt + 1; }

static int gs_rk4_end(gs_run *r)
{
    free(r->instants);
    r->instants = NULL;
    r->info[GS_INFO_STEPS] = r->nsteps;
    r->open = 0;
    return gs_finish(&r->c, r->status, r->info, r->side);
}

#ifdef GS_GLIDE
/* Whether run r's grid step k may be glided (the glide's own conditions), and the last step it may glide to */
GS_HOT int gs_may_glide(const gs_run *r, int k, int *kmax)
{
    const gs_ctx *c = &r->c;
    if (!(r->have_k1 && (r->have_h || !c->ns) && (c->tab || c->m->n_excite == 0) && !r->at_jump && !c->plain
          && k < r->nsteps - 1))
        return 0;
    int last = c->renorm ? (k / c->renorm + 1) * c->renorm - 1 : r->nsteps;   /* an interval's last step */
    *kmax = last < r->nsteps - 2 ? last : r->nsteps - 2;
    return 1;
}
#endif

int gs_rk4(GS_INTEGRATOR_PARAMS)
{
    gs_run run, *r = &run;
    int status = gs_rk4_begin(r, m, t0, t1, nsteps, y, p, Phi, rec, logs, elog, elog_cap, side, opt, info);
    if (!r->open) return status;
    for (int k = 0; k < nsteps && !r->status; ++k, gs_rk4_advance(r)) {
#ifdef GS_GLIDE
        int kmax;
        if (gs_may_glide(r, k, &kmax)) {
            gs_ctx *c = &r->c;
            int done = gs_glide(c, t0, r->H, k, r->kt, kmax, r->next < r->ni ? r->instants[r->next] : INFINITY, y,
                                Phi, rec);
            k += done;
            if (c->tab) r->kt = (int)((r->kt + (long)done) % c->tab_n);
            if (done && c->renorm && k % c->renorm == 0) {
                gs_renormalise(c->n, Phi, logs + (size_t)(k / c->renorm - 1) * c->n);
                r->have_k1 = 0;   /* J Phi at the step's start is J of the old Phi */
            }
        }
#endif
        gs_rk4_step_general(r, k);
    }
    return gs_rk4_end(r);
}

int gs_dp45(GS_INTEGRATOR_PARAMS)
{
    gs_ctx c;
    int status = gs_open(&c, m, p, t0, y, Phi != NULL, opt, elog, elog_cap, side);
    if (status) return gs_finish(&c, status, info, side);
    double rtol = opt[GS_OPT_RTOL], atol = opt[GS_OPT_ATOL];
    if (!(nsteps >= 1) || !isfinite(t0) || !isfinite(t1) || !(t1 > t0) || !gs_finite(y, c.n) || !(rtol > 0)
        || !(atol > 0) || c.mode != 0 || (c.renorm && (!Phi || !logs || nsteps % c.renorm))
        || nsteps % c.rec_every)
        return gs_finish(&c, GS_BAD_ARGUMENTS, info, side);
    int n = c.n, nn = c.nn, ni = 0, next = 0, have_k1 = 0, have_h = 0, accepted = 0, irec = 1, ir = 1;
    double *instants = gs_instants(m, p, t0, t1, &ni);
    if (ni < 0) return gs_finish(&c, GS_NO_MEMORY, info, side);
    int at_jump = ni > 0 && instants[0] == t0;
    double G = (t1 - t0) / nsteps, t = t0, h = G;
    long budget = (long)c.budget * nsteps;
    if (rec) memcpy(rec, y, sizeof(double) * n);
    while (t < t1) {
        while (next < ni && instants[next] <= t) next++;
        int has_jump = next < ni;
        /* the next stop: a time discontinuity, a renormalisation (grid point ir * renorm) or t1 */
        double tr = !c.renorm || (long)ir * c.renorm >= nsteps ? t1 : t0 + (double)ir * c.renorm * G;
        double limit = has_jump && instants[next] < tr ? instants[next] : tr, wanted = h;
        int to_limit = t + h >= limit, to_jump = to_limit && has_jump && instants[next] <= limit;
        int to_renorm = to_limit && c.renorm && limit == tr;
        if (to_limit) h = limit - t;
        /* a step below rounding of t underflows, unless it is all that is left to the limit */
        if (!(h >= 1e-14 * (1.0 + fabs(t))) && !(to_limit && h > 0.0)) { status = GS_UNDERFLOW; c.fail_time = t; break; }
        double lo = at_jump ? gs_nudge(t, h) : 0.0, hi = to_jump ? gs_nudge(limit, h) : 0.0;
        if (!have_k1) gs_eval(&c, t + lo, NULL, y, Phi, c.k[0], c.K[0]);
        if (c.ns && !have_h) GS_RATES(m, t, y, p, NULL, c.k[0], c.hA, c.rA);
        have_k1 = have_h = 1;
        gs_dp_step(&c, c.k, c.K, t, h, y, Phi, c.yn, c.Pn, lo, hi, NULL);
        double e2 = 0.0;
        for (int i = 0; i < n; ++i) {
            double sc = atol + rtol * fmax(fabs(y[i]), fabs(c.yn[i]));
            e2 += (c.err[i] / sc) * (c.err[i] / sc);
        }
        double e = sqrt(e2 / n);
        if (!(e <= 1.0)) {   /* rejected (or not finite): a smaller step from the same start */
            h *= fmax(0.2, 0.9 * pow(isfinite(e) ? e : 1e10, -0.2));
            continue;
        }
        memcpy(c.f1, c.k[6], sizeof(double) * n);
        double tb = to_limit ? limit : t + h, theta = 2.0;
        int i = -1;
        if (c.ns) {
            GS_RATES(m, tb, c.yn, p, NULL, c.f1, c.hB, c.rB);
            i = gs_detect(&c, gs_dp_step, t, h, y, c.yn, lo, &theta);
        }
        double hstep = h, tnew = tb;
        if (i >= 0) {
            hstep = theta * h;
            tnew = t + hstep;
            gs_dp_step(&c, c.k, c.K, t, hstep, y, Phi, c.yn, c.Pn, lo, 0.0, NULL);
        }
        for (; rec && irec <= nsteps; ++irec) {   /* grid points reached by this step, from its dense output */
            double tg = irec == nsteps ? t1 : t0 + irec * G;
            if (tg > tnew) break;
            if (irec % c.rec_every == 0)
                gs_dp_dense(&c, hstep, y, (tg - t) / hstep, rec + (size_t)(irec / c.rec_every) * n);
        }
        memcpy(y, c.yn, sizeof(double) * n);
        if (Phi) memcpy(Phi, c.Pn, sizeof(double) * nn);
        accepted++;
        if (!gs_finite(y, n)) { status = GS_DIVERGED; c.fail_time = tnew; break; }
        if (i >= 0) {
            if ((status = gs_cross(&c, i, tnew, y, Phi))) break;
            if (c.step_events > c.budget || c.events > budget) {
                status = GS_CHATTER; c.fail_surface = i; c.fail_time = tnew; break;
            }
            if (gs_stalled(&c, t, tnew, i)) { status = GS_STALLED; break; }
            have_k1 = have_h = at_jump = 0;
            t = tnew;
            if (to_renorm && t >= limit) {   /* the crossing lies on the renormalisation stop itself */
                gs_renormalise(n, Phi, logs + (size_t)(ir - 1) * n);
                ir++;
            }
            continue;
        }
        c.step_events = 0;
        have_k1 = gs_carry(&c, &c.k[6], &c.K[6], !to_jump);
        at_jump = to_jump;
        t = tb;
        h *= fmin(5.0, fmax(0.2, 0.9 * pow(e > 1e-300 ? e : 1e-300, -0.2)));
        if (to_renorm) {   /* on from the step the controller wanted before the stop */
            gs_renormalise(n, Phi, logs + (size_t)(ir - 1) * n);
            ir++;
            have_k1 = 0;
            h = fmax(h, wanted);
        }
    }
    if (rec && !status) memcpy(rec + (size_t)(nsteps / c.rec_every) * n, y, sizeof(double) * n);
    free(instants);
    info[GS_INFO_STEPS] = accepted;
    return gs_finish(&c, status, info, side);
}

/* ------------------------------------------------------------------ lanes
 *
 * gs_rk4 on a block of lanes (gearsym_model.h: gs_rk4_lanes's arguments). Each lane is its own
 * integration: its start time and end time, start state, parameters (p_stride apart, or all the same
 * with p_stride = 0), sides, Phi, records, events and status (in its info[GS_INFO_STATUS]); the lanes
 * share the model, the number of grid steps and opt[]. Each lane is a run of gs_rk4 (gs_rk4_begin,
 * its grid steps, gs_rk4_end), so its results are those of a gs_rk4 call on that lane to the bit
 * (tests/engine/test_lanes.py), and a lane that stops (diverged, sliding, ...) leaves the others to
 * finish. State only, with the glide compiled in (templates/c/unit.c), the runs go in blocks of GS_LW
 * in lockstep (gs_rk4_lockstep: the glide of the whole block, on the model's lane functions, while every
 * lane may glide; the general loop's step for the lanes that need a look, or for each); a block of
 * GS_LANES_ALONE lanes or fewer (a call's last), and every lane with Phi, one after the other through gs_rk4.
 * Returns the number of
 * lanes that did not end GS_OK, or -GS_BAD_ARGUMENTS when the block itself is malformed (then no lane
 * has run).
 */
#if defined(GS_GLIDE) && defined(GS_LW)
/* The glide of GS_LW runs R[0..GS_LW) at once, state only, from grid step k0 (every run at k0, each allowed to
 * glide there, up to step kmax). The lanes' states, stages, parameters, excitations and sides lie in structure
 * of arrays (entry i of lane l at [i][l]), and each stage is one call of the model's lane field
 * (gs_field_lanes, generated with gs_field in model.c), the surfaces' values and rates one of gs_rates_lanes:
 * each lane's step is the glide's own arithmetic (gs_rk4_stage, gs_rk4_sum, gs_field_at and the rates with the
 * same operands in the same order; the sides' branches as selects; gs_needs_look on that lane's numbers), so
 * the same bits as gs_rk4, while the loops over the lanes have no branches and may be vectorised. It stops
 * at the first step at which any lane needs more than a plain step. At a look at a surface, the lanes that need
 * none keep that step (ahead[l] = 1: the glide's step, which gs_rk4's own glide takes for them) and the others
 * (need[l] = 1) are left at its start, for the general loop; at a time discontinuity or a state that is not
 * finite, every lane is left at its start and takes the step through the general loop, which gives the same
 * numbers as the glide. A run may be given twice (to fill the block); it is written once. Returns the steps
 * every lane took. */
typedef double gs_pair __attribute__((vector_size(16)));   /* two lanes' numbers, as the lane functions read them */
typedef long long gs_pmask __attribute__((vector_size(16)));   /* their comparisons: -1 true, 0 false */
GS_HOT gs_pair gs_pget(const double *a) { gs_pair v; memcpy(&v, a, sizeof v); return v; }
GS_HOT void gs_pput(double *a, gs_pair v) { memcpy(a, &v, sizeof v); }

static int gs_glide_lanes(gs_run *const *R, int k0, int kmax, int *need, int *ahead)
{
    double Y[GS_GN][GS_LW], F[5][GS_GN][GS_LW], Yn[GS_GN][GS_LW], ys[GS_GN][GS_LW];
    double P[GS_N_P][GS_LW], S[GS_GS][GS_LW], EM[GS_N_EX][GS_LW], E1[GS_N_EX][GS_LW];
    double hA[GS_GS][GS_LW], hB[GS_GS][GS_LW], rA[GS_GS][GS_LW], rB[GS_GS][GS_LW];
    double t0[GS_LW], H[GS_LW], limit[GS_LW];
    const double *e0[GS_LW], *tab[GS_LW], *tab_end[GS_LW];
    const int nex = R[0]->c.nex, np = R[0]->c.m->n_param + R[0]->c.m->n_derived, locate = R[0]->c.mode == 0;
    int recording = 0;
    for (int l = 0; l < GS_LW; ++l) need[l] = ahead[l] = 0;
    memset(EM, 0, sizeof EM);
    memset(E1, 0, sizeof E1);
    memset(P, 0, sizeof P);
    for (int l = 0; l < GS_LW; ++l) {
        const gs_run *r = R[l];
        const gs_ctx *c = &r->c;
        for (int i = 0; i < GS_GN; ++i) {
            Y[i][l] = r->y[i];
            F[0][i][l] = c->k[0][i];
        }
        for (int i = 0; i < GS_N_SWITCHING; ++i) {
            hA[i][l] = c->hA[i];
            rA[i][l] = c->rA[i];
            S[i][l] = c->side[i];
        }
        for (int j = 0; j < np && j < GS_N_P; ++j) P[j][l] = c->p[j];
        t0[l] = r->t0;
        H[l] = r->H;
        limit[l] = r->next < r->ni ? r->instants[r->next] : INFINITY;
        tab[l] = c->tab;
        tab_end[l] = c->tab ? c->tab + 2 * (size_t)c->tab_n * nex : NULL;
        e0[l] = c->tab ? c->tab + 2 * (size_t)r->kt * nex : NULL;
        recording |= r->rec != NULL;
    }
    /* Lanes with the same parameters, grid and place in it have the same table, computed alike (a basin map's):
     * their excitations are read from the first lane's */
    int shared = GS_N_EXCITE > 0;
    for (int l = 1; l < GS_LW && shared; ++l)
        shared = t0[l] == t0[0] && H[l] == H[0] && R[l]->kt == R[0]->kt && R[l]->c.tab_n == R[0]->c.tab_n
                 && memcmp(R[l]->c.p, R[0]->c.p, sizeof(double) * (size_t)np) == 0;
    int k = k0;
    for (; k <= kmax; ++k) {
        double t[GS_LW], tm[GS_LW], t3[GS_LW], tb[GS_LW], h[GS_LW], hh[GS_LW], w[GS_LW];
        const double *e1[GS_LW];
        int stop = 0;
        gs_pmask beyond = {0};
        const double kd = k, kn = k + 1;
        for (int l = 0; l < GS_LW; l += 2) {   /* the step's times, as the glide's: t0 + k H, t0 + (k + 1) H */
            const gs_pair a = gs_pget(t0 + l) + kd * gs_pget(H + l), b = gs_pget(t0 + l) + kn * gs_pget(H + l);
            gs_pput(t + l, a);
            gs_pput(tb + l, b);
            gs_pput(h + l, b - a);
            beyond |= gs_pget(limit + l) <= b;
        }
        if (beyond[0] | beyond[1]) break;
        for (int l = 0; l < GS_LW; l += 2) {
            const gs_pair a = gs_pget(t + l), d = gs_pget(h + l);
            gs_pput(hh + l, 0.5 * d);
            gs_pput(tm + l, a + 0.5 * d);
            gs_pput(t3 + l, a + d - 0.0);
            gs_pput(w + l, d / 6.0);
        }
        if (shared) {
            e1[0] = e0[0] + 2 * GS_N_EXCITE == tab_end[0] ? tab[0] : e0[0] + 2 * GS_N_EXCITE;
            for (int e = 0; e < GS_N_EXCITE; ++e) {
                const gs_pair a = {e0[0][GS_N_EXCITE + e], e0[0][GS_N_EXCITE + e]}, b = {e1[0][e], e1[0][e]};
                for (int l = 0; l < GS_LW; l += 2) {
                    memcpy(&EM[e][l], &a, sizeof a);
                    memcpy(&E1[e][l], &b, sizeof b);
                }
            }
            e0[0] = e1[0];
        } else if (GS_N_EXCITE) {   /* the excitations at the step's middle and end, from each lane's table */
            for (int l = 0; l < GS_LW; ++l)
                e1[l] = e0[l] + 2 * GS_N_EXCITE == tab_end[l] ? tab[l] : e0[l] + 2 * GS_N_EXCITE;
            for (int e = 0; e < GS_N_EXCITE; ++e)
                for (int l = 0; l < GS_LW; l += 2) {   /* pairs stored whole: the lane functions read pairs */
                    const gs_pair a = {e0[l][GS_N_EXCITE + e], e0[l + 1][GS_N_EXCITE + e]}, b = {e1[l][e], e1[l + 1][e]};
                    memcpy(&EM[e][l], &a, sizeof a);
                    memcpy(&E1[e][l], &b, sizeof b);
                }
        }
        /* gs_rk4_core's stages, each across the lanes */
        for (int i = 0; i < GS_GN; ++i)
            for (int l = 0; l < GS_LW; l += 2) gs_pput(ys[i] + l, gs_pget(Y[i] + l) + gs_pget(hh + l) * gs_pget(F[0][i] + l));
        gs_field_lanes(tm, ys[0], P[0], EM[0], S[0], F[1][0]);
        for (int i = 0; i < GS_GN; ++i)
            for (int l = 0; l < GS_LW; l += 2) gs_pput(ys[i] + l, gs_pget(Y[i] + l) + gs_pget(hh + l) * gs_pget(F[1][i] + l));
        gs_field_lanes(tm, ys[0], P[0], EM[0], S[0], F[2][0]);
        for (int i = 0; i < GS_GN; ++i)
            for (int l = 0; l < GS_LW; l += 2)
                gs_pput(ys[i] + l, gs_pget(Y[i] + l) + 1.0 * gs_pget(h + l) * gs_pget(F[2][i] + l));
        gs_field_lanes(t3, ys[0], P[0], E1[0], S[0], F[3][0]);
        for (int i = 0; i < GS_GN; ++i)
            for (int l = 0; l < GS_LW; l += 2)
                gs_pput(Yn[i] + l, gs_pget(Y[i] + l) + gs_pget(w + l) * (gs_pget(F[0][i] + l) + 2.0 * gs_pget(F[1][i] + l)
                                                                      + 2.0 * gs_pget(F[2][i] + l) + gs_pget(F[3][i] + l)));
        gs_pmask bad = {0};   /* x - x is 0 exactly when x is finite (isfinite, on pairs of lanes) */
        for (int i = 0; i < GS_GN; ++i)
            for (int l = 0; l < GS_LW; l += 2) {
                const gs_pair v = gs_pget(Yn[i] + l);
                bad |= v - v != 0.0;
            }
        if (bad[0] | bad[1]) break;   /* the general loop takes the step, and stops that lane */
        gs_field_lanes(tb, Yn[0], P[0], E1[0], S[0], F[4][0]);
        if (GS_N_SWITCHING) {
            gs_rates_lanes(tb, Yn[0], P[0], E1[0], F[4][0], hB[0], rB[0]);
            /* gs_needs_look's first tests on every lane without a branch; where one holds, gs_needs_look itself */
            gs_pmask maybe = {0};
            const gs_pmask loc = {-(long long)locate, -(long long)locate};
            for (int i = 0; i < GS_N_SWITCHING; ++i)
                for (int l = 0; l < GS_LW; l += 2) {
                    const gs_pair si = gs_pget(S[i] + l);
                    maybe |= (si * gs_pget(hB[i] + l) < 0.0)
                             | (loc & (si * gs_pget(rA[i] + l) < 0.0) & (si * gs_pget(rB[i] + l) > 0.0));
                }
            if (maybe[0] | maybe[1]) {
                for (int l = 0; l < GS_LW; ++l)
                    for (int i = 0; i < GS_N_SWITCHING; ++i)
                        need[l] |= gs_needs_look((int)S[i][l], locate, hA[i][l], hB[i][l], rA[i][l], rB[i][l], h[l]);
                for (int l = 0; l < GS_LW; ++l) stop |= need[l];
            }
            if (stop) {   /* the lanes with nothing to look at keep this step (the glide's, so gs_rk4's) */
                for (int l = 0; l < GS_LW; ++l) {
                    if (need[l]) continue;
                    ahead[l] = 1;
                    for (int i = 0; i < GS_GN; ++i) {
                        Y[i][l] = Yn[i][l];
                        F[0][i][l] = F[4][i][l];
                    }
                    for (int i = 0; i < GS_N_SWITCHING; ++i) {
                        hA[i][l] = hB[i][l];
                        rA[i][l] = rB[i][l];
                    }
                    if (R[l]->rec && (k + 1) % R[l]->c.rec_every == 0)
                        for (int i = 0; i < GS_GN; ++i)
                            R[l]->rec[(size_t)((k + 1) / R[l]->c.rec_every) * GS_GN + i] = Y[i][l];
                }
                break;
            }
        }
        memcpy(Y, Yn, sizeof Y);
        memcpy(F[0], F[4], sizeof F[0]);
        memcpy(hA, hB, sizeof hA);
        memcpy(rA, rB, sizeof rA);
        if (recording)
            for (int l = 0; l < GS_LW; ++l)
                if (R[l]->rec && (k + 1) % R[l]->c.rec_every == 0)
                    for (int i = 0; i < GS_GN; ++i)
                        R[l]->rec[(size_t)((k + 1) / R[l]->c.rec_every) * GS_GN + i] = Y[i][l];
        if (GS_N_EXCITE && !shared) memcpy(e0, e1, sizeof e0);
    }
    const int done = k - k0;
    int any_ahead = 0;
    for (int l = 0; l < GS_LW; ++l) any_ahead |= ahead[l];
    if (!done && !any_ahead) return 0;
    for (int l = 0; l < GS_LW; ++l) {
        gs_run *r = R[l];
        gs_ctx *c = &r->c;
        if (l && R[l] == R[l - 1]) continue;   /* a run given again, to fill the block */
        const int steps = done + ahead[l];
        for (int i = 0; i < GS_GN; ++i) {
            r->y[i] = Y[i][l];
            c->k[0][i] = F[0][i][l];
        }
        for (int i = 0; i < GS_N_SWITCHING; ++i) {
            c->hA[i] = hA[i][l];
            c->rA[i] = rA[i][l];
        }
        c->evals += 4L * steps;
        c->glided += steps;
        if (c->tab) r->kt = (int)((r->kt + (long)steps) % c->tab_n);
    }
    return done;
}

/* gs_rk4 on the runs R[0..count) (count <= GS_LW), state only, in lockstep: at each grid step, the glide of all
 * of them together while every one may glide, else (or for the lanes the glide left at a step) the general
 * loop's step for each */
static void gs_rk4_lockstep(gs_run **R, int count)
{
    gs_run *block[GS_LW];
    const int nsteps = R[0]->nsteps;
    for (int k = 0; k < nsteps; ++k) {
        int live = 0, all = 1, kmax = nsteps;
        for (int l = 0; l < count; ++l) {
            if (!R[l]->open || R[l]->status) continue;
            int km = nsteps;
            all &= gs_may_glide(R[l], k, &km);
            kmax = km < kmax ? km : kmax;
            block[live++] = R[l];
        }
        if (!live) break;
        int need[GS_LW], ahead[GS_LW] = {0};
        if (all) {
            for (int l = live; l < GS_LW; ++l) block[l] = block[live - 1];
            k += gs_glide_lanes(block, k, kmax, need, ahead);
        }
        for (int l = 0; l < live; ++l) {
            if (ahead[l]) continue;   /* the glide took this lane's step k already */
            gs_rk4_step_general(block[l], k);
            gs_rk4_advance(block[l]);
        }
    }
}
#endif

/* A block of this many lanes or fewer runs each lane through gs_rk4 alone: the lockstep glide computes all GS_LW
 * lanes whatever the block holds (the last run given again), about as long as 4 lanes alone (neither_shaft: about
 * 40 ns a step alone, 17-22 ns a lane-step in a full block) */
#define GS_LANES_ALONE 3

int gs_rk4_lanes(const gs_model *m, int lanes, const double *t0, const double *t1, int nsteps, double *y,
                 const double *p, int p_stride, double *Phi, double *rec, double *logs, double *elog, int elog_cap,
                 int *side, const double *opt, double *info)
{
    if (!m || !t0 || !t1 || !y || !p || !side || !opt || !info || lanes < 1 || p_stride < 0 || nsteps < 1
        || elog_cap < 0 || m->n_state < 1 || m->n_switching < 0)
        return -GS_BAD_ARGUMENTS;
    const int renorm = gs_opt_steps(opt[GS_OPT_RENORM], 0);
    const size_t n = (size_t)m->n_state, ns = m->n_switching > 0 ? (size_t)m->n_switching : 1;
    const size_t n_logs = renorm ? (size_t)(nsteps / renorm) : 0;
    const size_t rec_rows = (size_t)(nsteps / gs_opt_steps(opt[GS_OPT_RECORD_EVERY], 1)) + 1;   /* per lane */
    int failed = 0, alone = 0;   /* alone: the first lane that runs through gs_rk4 by itself (below) */
#ifdef GS_GLIDE
    if (!Phi && !(opt[GS_OPT_PLAIN] != 0.0)) {   /* state only: blocks of GS_LW lanes in lockstep */
        for (int a = 0; a < lanes; a += GS_LW) {
            gs_run runs[GS_LW], *R[GS_LW];
            const int count = lanes - a < GS_LW ? lanes - a : GS_LW;
            if (count <= GS_LANES_ALONE)   /* too few to fill the block (the call's last): each its own gs_rk4 */
                break;
            for (int j = 0; j < count; ++j) {
                const size_t L = (size_t)(a + j);
                R[j] = &runs[j];
                gs_rk4_begin(R[j], m, t0[L], t1[L], nsteps, y + L * n, p + L * (size_t)p_stride, NULL,
                             rec ? rec + L * rec_rows * n : NULL, NULL,
                             elog ? elog + L * (size_t)elog_cap * (3 + n) : NULL, elog_cap, side + L * ns, opt,
                             info + L * GS_N_INFO);
            }
            gs_rk4_lockstep(R, count);
            for (int j = 0; j < count; ++j) {
                if (R[j]->open) gs_rk4_end(R[j]);
                failed += info[(size_t)(a + j) * GS_N_INFO + GS_INFO_STATUS] != GS_OK;
            }
            alone = a + count;
        }
    }
#endif
    for (int l = alone; l < lanes; ++l) {
        const size_t L = (size_t)l;
        int status = gs_rk4(m, t0[l], t1[l], nsteps, y + L * n, p + L * (size_t)p_stride,
                            Phi ? Phi + L * n * n : NULL, rec ? rec + L * rec_rows * n : NULL,
                            logs ? logs + L * n_logs * n : NULL, elog ? elog + L * (size_t)elog_cap * (3 + n) : NULL,
                            elog_cap, side + L * ns, opt, info + L * GS_N_INFO);
        failed += status != GS_OK;
    }
    return failed;
}
