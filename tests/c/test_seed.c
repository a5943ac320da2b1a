/* Plain C check of the seed's example (MODEL.md) on the generated rp3, no Python. */
#include <math.h>
#include <stdio.h>

#include "rp3.h"

static int failures = 0;

static void check(const char *what, const double *got, const double *want, int count, double tol)
{
    int k;
    for (k = 0; k < count; ++k) {
        if (!(fabs(got[k] - want[k]) <= tol)) {
            printf("FAIL %s[%d]: got %.12f, want %.12f\n", what, k, got[k], want[k]);
            ++failures;
        }
    }
}

int main(void)
{
    const double pi = 3.14159265358979323846;
    const double theta[6] = {0.0, 0.0, pi / 2, 0.4, 0.25, 0.25};
    const double rest[6] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0};
    const double moving[6] = {0.5, -0.3, 0.8, 0.1, -0.2, 0.3};
    const double u[6] = {1.0, 1.0, 1.0, 1.0, 1.0, 1.0};
    const double a = 2.1298 / 3.0, b = 0.8774 / 3.0; /* 0.709933.., 0.292466.. */
    const double want_I[36] = {
        1.5374, a, b, 0.5, 0.5, 1.3,
        a, a, b, 0.5, 0.5, 0.5,
        b, b, b, 0.5, 0.5, 0.0,
        0.5, 0.5, 0.5, 6.0, 4.0, 0.0,
        0.5, 0.5, 0.5, 4.0, 4.0, 0.0,
        1.3, 0.5, 0.0, 0.0, 0.0, 2.0};
    const double want_rest[6] = {-13.0, 1.0, 1.0, 1.0, 1.0, -19.0};
    const double want_moving[6] = {-12.982, 1.23, 1.355, 2.55, 2.6, -19.54};
    double inertia[36], Re[6], dd[6], back[6];
    int i, j, status;
    rp3_params p;

    rp3_default_params(&p);
    rp3_mass_matrix(&p, theta, inertia);
    check("I", inertia, want_I, 36, 1e-9);
    rp3_rhs(&p, theta, rest, u, Re);
    check("Re(rest)", Re, want_rest, 6, 1e-9);
    rp3_rhs(&p, theta, moving, u, Re);
    check("Re(moving)", Re, want_moving, 6, 1e-9);

    status = rp3_forward_dynamics(&p, theta, moving, u, dd);
    if (status != rp3_OK) {
        printf("FAIL forward dynamics returned %d\n", status);
        ++failures;
    }
    for (i = 0; i < 6; ++i) { /* I * ddtheta must give Re back */
        back[i] = 0.0;
        for (j = 0; j < 6; ++j) back[i] += inertia[i * 6 + j] * dd[j];
    }
    check("I*ddtheta", back, want_moving, 6, 1e-9);

    p.mu[2] = 0.0; /* a massless, inertialess last link: I is singular */
    for (i = 0; i < 3; ++i) p.J[2][i][i] = 0.0;
    dd[0] = 42.0;
    status = rp3_forward_dynamics(&p, theta, moving, u, dd);
    if (status != rp3_ERR_NOT_SPD || fabs(dd[0] - 42.0) > 0.0) {
        printf("FAIL singular I: status %d, ddtheta[0] %g\n", status, dd[0]);
        ++failures;
    }
    printf("%d passed, %d failed\n", failures ? 0 : 1, failures ? 1 : 0);
    return failures ? 1 : 0;
}
