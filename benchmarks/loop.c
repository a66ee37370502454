/* Benchmark harness: call a generated model's field n times inside C (no ctypes per call), through its
 * table as the integrators do when compiled apart from the model. Built by benchmarks/bench_kernels.py
 * together with the generated model.c. */
#include "gearsym_model.h"

double bench_loop(const gs_model *m, int which, long n, double t, const double *y, const double *p, double *out)
{
    double ex[256], acc = 0.0;
    for (long i = 0; i < n; ++i) {
        double ti = t + 1e-9 * (double)(i & 1023);  /* keep the compiler from hoisting the call */
        m->excite(ti, p, ex);
        if (which == 0) m->field(ti, y, p, ex, 0, out, 0); else m->field(ti, y, p, ex, 0, 0, out);
        acc += out[0];
    }
    return acc;
}
