/* The floor: a minimal hand-written RK4 of `neither_shaft` as benchmarked (docs/performance.md),
 * with the forcing tabulated on the step grid. This is what a careful user would write by hand for
 * this one model: no event location, the region read from the state at every stage, the stiffness,
 * error and error rate computed once per period at the 2*steps+1 half-step times and reused.
 *
 * Equations (options mesh_damping=contact, backlash_origin=contact, backlash_eta=total,
 * time_scale=mesh; gearsym derive prints them):
 *   x'' = T + 2 zeta G(d) (e' - x') - kappa(t) f(d),   d = x - e(t)
 *   f(d) = d (d >= 0), 0 (-eta < d < 0), d + eta (d <= -eta);  G = 1 in contact, 0 inside the backlash
 *   kappa = 1 + ka sin(omega t),  e = ea cos(omega t + phi_e),  e' = -ea omega sin(omega t + phi_e)
 * p = [omega, zeta, eta, ka, ea, phi_e, T] as in gearsym.
 */
#include <math.h>
#include <stdlib.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

typedef struct { double kappa, e, de; } forcing;

static inline void field(const double *y, const forcing *f, const double *p, double *dy)
{
    const double d = y[0] - f->e;
    double F, G;
    if (d >= 0.0) { F = d; G = 1.0; }
    else if (d <= -p[2]) { F = d + p[2]; G = 1.0; }
    else { F = 0.0; G = 0.0; }
    dy[0] = y[1];
    dy[1] = p[6] + 2.0 * p[1] * G * (f->de - y[1]) - f->kappa * F;
}

/* Integrate `periods` forcing periods of `steps` RK4 steps each from y (overwritten); 0 if finite. */
int floor_rk4(const double *p, long periods, int steps, double *y)
{
    const double T = 2.0 * M_PI / p[0], h = T / steps;
    forcing *tab = malloc((size_t)(2 * steps + 1) * sizeof *tab);
    if (!tab) return 2;
    for (int i = 0; i <= 2 * steps; ++i) {
        const double t = 0.5 * h * i;
        tab[i].kappa = 1.0 + p[3] * sin(p[0] * t);
        tab[i].e = p[4] * cos(p[0] * t + p[5]);
        tab[i].de = -p[4] * p[0] * sin(p[0] * t + p[5]);
    }
    double k1[2], k2[2], k3[2], k4[2], z[2];
    for (long n = 0; n < periods; ++n) {
        for (int i = 0; i < steps; ++i) {
            const forcing *a = tab + 2 * i, *b = a + 1, *c = a + 2;
            field(y, a, p, k1);
            z[0] = y[0] + 0.5 * h * k1[0]; z[1] = y[1] + 0.5 * h * k1[1];
            field(z, b, p, k2);
            z[0] = y[0] + 0.5 * h * k2[0]; z[1] = y[1] + 0.5 * h * k2[1];
            field(z, b, p, k3);
            z[0] = y[0] + h * k3[0]; z[1] = y[1] + h * k3[1];
            field(z, c, p, k4);
            y[0] += h / 6.0 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]);
            y[1] += h / 6.0 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]);
        }
    }
    free(tab);
    return isfinite(y[0]) && isfinite(y[1]) ? 0 : 1;
}
