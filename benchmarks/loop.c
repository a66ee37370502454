/* Benchmark harness: call the generated kernel n times inside C (no ctypes per call).
 * Compiled together with a generated model.c by benchmarks/bench_kernels.py. */
void rhs(double t, const double *y, const double *p, double *dy);
void jac(double t, const double *y, const double *p, double *J);

double bench_loop(int which, long n, double t, const double *y, const double *p, double *out)
{
    double acc = 0.0;
    for (long i = 0; i < n; ++i) {
        double ti = t + 1e-9 * (double)(i & 1023);  /* keep the compiler from hoisting the call */
        if (which == 0) rhs(ti, y, p, out); else jac(ti, y, p, out);
        acc += out[0];
    }
    return acc;
}
