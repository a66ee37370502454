/* gearsym integrators: whole time spans in C, with event location and saltation.
 *
 * Shipped with gearsym and compiled together with a generated model.c; it uses
 * only that file's ABI. No global state: every buffer comes from the caller.
 *
 *   int gs_rk4(double t0, double t1, int nsteps, int mode, double *y, const double *p,
 *              double *Phi, int saltation, double *rec, double *info)
 *
 * Fixed-step RK4 with nsteps equal steps over [t0, t1]. It steps exactly to
 * every known time discontinuity and, in mode 0, locates every crossing of a
 * switching surface inside a step (Illinois root finding on the step map, to
 * 1e-12 relative in time), steps exactly to it, applies the saltation matrix
 * S = I + (F+ - F-) n^T / (n^T F- + dh/dt) to Phi and continues. Between
 * events the vector field of the current region is used (regions are forced
 * from the known sides of the surfaces), so RK4 stages never mix two fields.
 * Mode 1 is the papers' method: a step in which a surface is crossed is redone
 * as 10 steps of a tenth, with no location and no saltation.
 *
 * Phi (n x n, row-major) is integrated with Phi' = J Phi when not NULL; the
 * caller sets it (usually to I). rec, when not NULL, receives the state at
 * each of the nsteps+1 grid points (row-major, (nsteps+1) x n). info receives: [0] status (0 ok, 1 not
 * finite), [1] events located, [2] right-hand-side evaluations.
 */
#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

int gearsym_n_state(void);
int gearsym_n_switching(void);
int gearsym_n_meshes(void);
int gearsym_n_time_events(void);
void rhs_jac_forced(double t, const double *y, const double *p, const int *force, double *dy, double *J);
void switching(double t, const double *y, const double *p, double *h);
void switching_jac(double t, const double *y, const double *p, double *dhdy, double *dhdt);
void time_events(const double *p, double *out);

#define GS_MAXN 64
#define GS_MAXS 32

typedef struct {
    int n, ns, nm;
    const double *p;
    int force[GS_MAXS];   /* region of each mesh, from the sides */
    int side[GS_MAXS];    /* +1 / -1: which side of each surface we are on */
    long evals;
} gs_ctx;

static void gs_force_from_sides(gs_ctx *c)
{
    for (int j = 0; j < c->nm; ++j) {
        if (c->side[2 * j] > 0) c->force[j] = 0;          /* drive contact */
        else if (c->side[2 * j + 1] < 0) c->force[j] = 2; /* back contact */
        else c->force[j] = 1;                             /* separated */
    }
}

/* the sides of every surface, and the mesh regions, from the state itself */
static void gs_sides(gs_ctx *c, double t, const double *y)
{
    double hv[GS_MAXS];
    switching(t, y, c->p, hv);
    for (int i = 0; i < c->ns; ++i) c->side[i] = hv[i] >= 0.0 ? 1 : -1;
    gs_force_from_sides(c);
}

/* set up the context; 0 on success, 2 if the system is too large for the fixed buffers */
static int gs_init(gs_ctx *c, double t0, const double *y, const double *p)
{
    c->n = gearsym_n_state();
    c->ns = gearsym_n_switching();
    c->nm = gearsym_n_meshes();
    c->p = p;
    c->evals = 0;
    if (c->n > GS_MAXN || c->ns > GS_MAXS) return 2;
    gs_sides(c, t0, y);
    return 0;
}

static void gs_field(gs_ctx *c, double t, const double *y, const double *Phi, double *dy, double *dPhi)
{
    int n = c->n;
    double J[GS_MAXN * GS_MAXN];
    rhs_jac_forced(t, y, c->p, c->nm ? c->force : NULL, dy, Phi ? J : NULL);
    c->evals++;
    if (Phi) {
        for (int i = 0; i < n; ++i)
            for (int k = 0; k < n; ++k) {
                double s = 0.0;
                for (int m = 0; m < n; ++m) s += J[i * n + m] * Phi[m * n + k];
                dPhi[i * n + k] = s;
            }
    }
}

/* one RK4 step of size h from (t, y, Phi) into (yo, Phio) */
static void gs_step(gs_ctx *c, double t, double h, const double *y, const double *Phi, double *yo, double *Phio)
{
    int n = c->n, nn = Phi ? n * n : 0;
    double k[4][GS_MAXN], K[4][GS_MAXN * GS_MAXN], ys[GS_MAXN], Ps[GS_MAXN * GS_MAXN];
    const double a[4] = {0.0, 0.5, 0.5, 1.0};
    /* Steps start and end on the time discontinuities: the first and last stages take
     * the one-sided limits inside the step, not the value on the far side of a jump. */
    double nudge = 1e-13 * (1.0 + fabs(t));
    if (nudge > 0.25 * fabs(h)) nudge = 0.0;
    const double ts[4] = {t + nudge, t + 0.5 * h, t + 0.5 * h, t + h - nudge};
    for (int s = 0; s < 4; ++s) {
        for (int i = 0; i < n; ++i) ys[i] = y[i] + (s ? a[s] * h * k[s - 1][i] : 0.0);
        for (int i = 0; i < nn; ++i) Ps[i] = Phi[i] + (s ? a[s] * h * K[s - 1][i] : 0.0);
        gs_field(c, ts[s], ys, Phi ? Ps : NULL, k[s], K[s]);
    }
    for (int i = 0; i < n; ++i) yo[i] = y[i] + h / 6.0 * (k[0][i] + 2 * k[1][i] + 2 * k[2][i] + k[3][i]);
    for (int i = 0; i < nn; ++i) Phio[i] = Phi[i] + h / 6.0 * (K[0][i] + 2 * K[1][i] + 2 * K[2][i] + K[3][i]);
}

typedef void (*gs_stepper)(gs_ctx *, double, double, const double *, const double *, double *, double *);

/* the earliest surface crossed by the step (t, y) -> (t+h, yh): its index and fraction theta, or -1 */
static int gs_locate(gs_ctx *c, gs_stepper step, double t, double h, const double *y, const double *yh, double *theta)
{
    double hv[GS_MAXS], yt[GS_MAXN];
    switching(t + h, yh, c->p, hv);
    int best = -1;
    double best_theta = 2.0;
    for (int i = 0; i < c->ns; ++i) {
        if (!(hv[i] * c->side[i] < 0.0)) continue;
        /* Illinois (regula falsi) on g(th) = side * h_i(step of th*h); g(0) >= 0 > g(1) */
        double a = 0.0, b = 1.0, ga, gb = hv[i] * c->side[i];
        double h0[GS_MAXS];
        switching(t, y, c->p, h0);
        ga = h0[i] * c->side[i];
        if (ga < 0.0) ga = 0.0;
        int keep = 0;
        for (int it = 0; it < 200 && (b - a) * fabs(h) > 1e-12 * fmax(1.0, fabs(t)); ++it) {
            double m = (ga - gb) != 0.0 ? a + (b - a) * ga / (ga - gb) : 0.5 * (a + b);
            if (!(m > a && m < b)) m = 0.5 * (a + b);
            step(c, t, m * h, y, NULL, yt, NULL);
            double hm[GS_MAXS];
            switching(t + m * h, yt, c->p, hm);
            double gm = hm[i] * c->side[i];
            if (gm > 0.0) { a = m; ga = gm; if (keep == -1) gb *= 0.5; keep = -1; }
            else { b = m; gb = gm; if (keep == 1) ga *= 0.5; keep = 1; }
        }
        if (b < best_theta) { best_theta = b; best = i; }
    }
    *theta = best_theta;
    return best;
}

static void gs_saltation(gs_ctx *c, int i, double t, const double *y, double *Phi)
{
    int n = c->n, ns = c->ns;
    double fm[GS_MAXN], fp[GS_MAXN], dh[GS_MAXS * GS_MAXN], dt[GS_MAXS];
    switching_jac(t, y, c->p, dh, dt);
    const double *nv = dh + i * n;
    if (c->nm) {
        rhs_jac_forced(t, y, c->p, c->force, fm, NULL);
        c->side[i] = -c->side[i];
        gs_force_from_sides(c);
        rhs_jac_forced(t, y, c->p, c->force, fp, NULL);
        c->side[i] = -c->side[i];
    } else {  /* no mesh regions to force: one-sided evaluations across the surface */
        double norm = 0.0, yy[GS_MAXN];
        for (int k = 0; k < n; ++k) norm += nv[k] * nv[k];
        norm = sqrt(norm);
        double eps = 1e-9 * (1.0 + fabs(y[0]));
        for (int s = -1; s <= 1; s += 2) {
            for (int k = 0; k < n; ++k) yy[k] = y[k] + s * c->side[i] * eps * nv[k] / (norm > 0 ? norm : 1.0);
            rhs_jac_forced(t, yy, c->p, NULL, s < 0 ? fm : fp, NULL);
        }
    }
    c->evals += 2;
    double denom = dt[i];
    for (int k = 0; k < n; ++k) denom += nv[k] * fm[k];
    if (fabs(denom) < 1e-300) return;  /* grazing: the saltation matrix is unbounded; leave Phi */
    double row[GS_MAXN];
    for (int k = 0; k < n; ++k) {       /* row = n^T Phi */
        double s = 0.0;
        for (int m = 0; m < n; ++m) s += nv[m] * Phi[m * n + k];
        row[k] = s;
    }
    for (int r = 0; r < n; ++r) {
        double coef = (fp[r] - fm[r]) / denom;
        for (int k = 0; k < n; ++k) Phi[r * n + k] += coef * row[k];
    }
    (void)ns;
}

static int gs_cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* known time discontinuities inside (t0, t1), sorted; the caller frees them */
static double *gs_instants(const double *p, double t0, double t1, int *count)
{
    int ne = gearsym_n_time_events(), ni = 0, cap = 64;
    double ev_data[2 * 16 + 2];
    *count = 0;
    if (ne <= 0 || ne > 16) return NULL;
    time_events(p, ev_data);
    double *instants = (double *)malloc(sizeof(double) * cap);
    for (int e = 0; e < ne; ++e) {
        double rate = ev_data[2 * e], off = ev_data[2 * e + 1];
        if (!(rate > 0)) continue;
        double kmin = ceil((rate * t0 - off) / (2 * M_PI));
        for (double kk = kmin;; kk += 1.0) {
            double ti = (off + 2 * M_PI * kk) / rate;
            if (ti >= t1) break;
            if (ti <= t0) continue;
            if (ni == cap) { cap *= 2; instants = (double *)realloc(instants, sizeof(double) * cap); }
            instants[ni++] = ti;
        }
    }
    qsort(instants, ni, sizeof(double), gs_cmp);
    *count = ni;
    return instants;
}

int gs_rk4(double t0, double t1, int nsteps, int mode, double *y, const double *p,
           double *Phi, int saltation, double *rec, double *info)
{
    gs_ctx c;
    if (gs_init(&c, t0, y, p)) { info[0] = 2; return 2; }
    int n = c.n, nn = n * n, events = 0;

    int ni = 0;
    double *instants = gs_instants(p, t0, t1, &ni);

    double H = (t1 - t0) / nsteps, yn[GS_MAXN], Pn[GS_MAXN * GS_MAXN];
    double *Pcur = Phi;
    int next_instant = 0;
    if (rec) memcpy(rec, y, sizeof(double) * n);
    for (int k = 0; k < nsteps; ++k) {
        double t = t0 + k * H, tend = (k == nsteps - 1) ? t1 : t0 + (k + 1) * H;
        int guard = 0;
        while (t < tend && guard++ < 10000) {
            double tb = tend;
            while (next_instant < ni && instants[next_instant] <= t) next_instant++;
            if (next_instant < ni && instants[next_instant] < tb) tb = instants[next_instant];
            double h = tb - t;
            gs_step(&c, t, h, y, Pcur, yn, Pn);
            double theta;
            int i = c.ns ? gs_locate(&c, gs_step, t, h, y, yn, &theta) : -1;
            if (i >= 0 && mode == 1) {   /* the papers' method: ten smaller steps, no location */
                for (int s = 0; s < 10; ++s) {
                    gs_step(&c, t + s * h / 10, h / 10, y, Pcur, yn, Pn);
                    memcpy(y, yn, sizeof(double) * n);
                    if (Pcur) memcpy(Pcur, Pn, sizeof(double) * nn);
                }
                gs_sides(&c, tb, y);
                t = tb;
                continue;
            }
            if (i >= 0) {
                double ts = t + theta * h;
                gs_step(&c, t, theta * h, y, Pcur, yn, Pn);
                memcpy(y, yn, sizeof(double) * n);
                if (Pcur) memcpy(Pcur, Pn, sizeof(double) * nn);
                if (Pcur && saltation) gs_saltation(&c, i, ts, y, Pcur);
                c.side[i] = -c.side[i];
                gs_force_from_sides(&c);
                events++;
                t = ts;
                continue;
            }
            memcpy(y, yn, sizeof(double) * n);
            if (Pcur) memcpy(Pcur, Pn, sizeof(double) * nn);
            t = tb;
        }
        if (rec) memcpy(rec + (size_t)(k + 1) * n, y, sizeof(double) * n);
        for (int i = 0; i < n; ++i)
            if (!isfinite(y[i])) { info[0] = 1; info[1] = events; info[2] = (double)c.evals; free(instants); return 1; }
    }
    free(instants);
    info[0] = 0;
    info[1] = events;
    info[2] = (double)c.evals;
    return 0;
}

/* ---------------------------------------------------------------- Dormand-Prince 5(4) */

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

/* one Dormand-Prince step; err (if not NULL) receives y5 - y4 */
static void gs_dp(gs_ctx *c, double t, double h, const double *y, const double *Phi, double *yo, double *Phio, double *err)
{
    int n = c->n, nn = Phi ? n * n : 0;
    double k[7][GS_MAXN], K[7][GS_MAXN * GS_MAXN], ys[GS_MAXN], Ps[GS_MAXN * GS_MAXN];
    double nudge = 1e-13 * (1.0 + fabs(t));
    if (nudge > 0.25 * fabs(h)) nudge = 0.0;
    for (int s = 0; s < 7; ++s) {
        for (int i = 0; i < n; ++i) {
            double acc = 0.0;
            for (int j = 0; j < s; ++j) acc += DP_A[s][j] * k[j][i];
            ys[i] = y[i] + h * acc;
        }
        for (int i = 0; i < nn; ++i) {
            double acc = 0.0;
            for (int j = 0; j < s; ++j) acc += DP_A[s][j] * K[j][i];
            Ps[i] = Phi[i] + h * acc;
        }
        double ts = t + DP_C[s] * h;
        if (s == 0) ts += nudge;
        if (s >= 5) ts -= nudge;
        gs_field(c, ts, ys, Phi ? Ps : NULL, k[s], K[s]);
    }
    for (int i = 0; i < n; ++i) yo[i] = ys[i];   /* stage 7 state is the 5th-order solution (FSAL) */
    for (int i = 0; i < nn; ++i) Phio[i] = Ps[i];
    if (err)
        for (int i = 0; i < n; ++i) {
            double acc = 0.0;
            for (int j = 0; j < 7; ++j) acc += DP_E[j] * k[j][i];
            err[i] = h * acc;
        }
}

static void gs_dp_plain(gs_ctx *c, double t, double h, const double *y, const double *Phi, double *yo, double *Phio)
{
    gs_dp(c, t, h, y, Phi, yo, Phio, NULL);
}

/*   int gs_dp45(double t0, double t1, double rtol, double atol, double *y, const double *p,
 *               double *Phi, int saltation, double *info)
 * Adaptive Dormand-Prince 5(4) with the same event location, time events and
 * saltation as gs_rk4. info: [0] status (0 ok, 1 not finite, 3 step size
 * underflow), [1] events, [2] evaluations, [3] accepted steps. */
int gs_dp45(double t0, double t1, double rtol, double atol, double *y, const double *p,
            double *Phi, int saltation, double *info)
{
    gs_ctx c;
    if (gs_init(&c, t0, y, p)) { info[0] = 2; return 2; }
    int n = c.n, nn = n * n, events = 0, accepted = 0, status = 0;
    double yn[GS_MAXN], Pn[GS_MAXN * GS_MAXN], err[GS_MAXN];
    int ni = 0, next_instant = 0;
    double *instants = gs_instants(p, t0, t1, &ni);
    double t = t0, h = (t1 - t0) * 1e-3;
    while (t < t1) {
        while (next_instant < ni && instants[next_instant] <= t) next_instant++;
        double limit = (next_instant < ni && instants[next_instant] < t1) ? instants[next_instant] : t1;
        int to_limit = 0;
        if (t + h >= limit) { h = limit - t; to_limit = 1; }
        if (h < 1e-14 * (1.0 + fabs(t))) { status = 3; break; }
        gs_dp(&c, t, h, y, Phi, yn, Pn, err);
        double e2 = 0.0;
        for (int i = 0; i < n; ++i) {
            double sc = atol + rtol * fmax(fabs(y[i]), fabs(yn[i]));
            e2 += (err[i] / sc) * (err[i] / sc);
        }
        double e = sqrt(e2 / n);
        if (!(e <= 1.0)) {
            h *= fmax(0.2, 0.9 * pow(e > 0 && isfinite(e) ? e : 1e10, -0.2));
            continue;
        }
        double theta;
        int i = c.ns ? gs_locate(&c, gs_dp_plain, t, h, y, yn, &theta) : -1;
        if (i >= 0) {
            double ts = t + theta * h;
            gs_dp(&c, t, theta * h, y, Phi, yn, Pn, NULL);
            memcpy(y, yn, sizeof(double) * n);
            if (Phi) memcpy(Phi, Pn, sizeof(double) * nn);
            if (Phi && saltation) gs_saltation(&c, i, ts, y, Phi);
            c.side[i] = -c.side[i];
            gs_force_from_sides(&c);
            events++;
            accepted++;
            t = ts;
            continue;
        }
        memcpy(y, yn, sizeof(double) * n);
        if (Phi) memcpy(Phi, Pn, sizeof(double) * nn);
        accepted++;
        double hnext = h * fmin(5.0, fmax(0.2, 0.9 * pow(e > 1e-300 ? e : 1e-300, -0.2)));
        t = to_limit ? limit : t + h;
        h = hnext;
        for (int k = 0; k < n; ++k)
            if (!isfinite(y[k])) { status = 1; t = t1; }
    }
    free(instants);
    info[0] = status;
    info[1] = events;
    info[2] = (double)c.evals;
    info[3] = accepted;
    return status;
}
