/* Dense linear algebra for the native FMUs: products, the matrix exponential, linear solves and
 * least squares. Row-major storage; sizes are small (a modal rotor with its inputs: 4 n + 7). */
#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "amb_native.h"

void la_matmul(int n, int m, int p, const double *A, const double *B, double *C) {
    for (int i = 0; i < n; i++) {
        double *c = C + (size_t)i * p;
        for (int j = 0; j < p; j++) c[j] = 0.0;
        for (int k = 0; k < m; k++) {
            double a = A[(size_t)i * m + k];
            const double *b = B + (size_t)k * p;
            if (a != 0.0) for (int j = 0; j < p; j++) c[j] += a * b[j];
        }
    }
}

int la_solve(int n, double *A, double *B, int nrhs) {
    /* Gaussian elimination with partial pivoting; a pivot below 1e-13 of the largest entry is singular */
    double amax = 0.0;
    for (int i = 0; i < n * n; i++) if (fabs(A[i]) > amax) amax = fabs(A[i]);
    for (int k = 0; k < n; k++) {
        int p = k;
        for (int i = k + 1; i < n; i++) if (fabs(A[i * n + k]) > fabs(A[p * n + k])) p = i;
        if (!(fabs(A[p * n + k]) > 1e-13 * amax)) return 0;
        if (p != k) {
            for (int j = 0; j < n; j++) { double t = A[k * n + j]; A[k * n + j] = A[p * n + j]; A[p * n + j] = t; }
            for (int j = 0; j < nrhs; j++) { double t = B[k * nrhs + j]; B[k * nrhs + j] = B[p * nrhs + j]; B[p * nrhs + j] = t; }
        }
        for (int i = k + 1; i < n; i++) {
            double f = A[i * n + k] / A[k * n + k];
            if (f == 0.0) continue;
            for (int j = k; j < n; j++) A[i * n + j] -= f * A[k * n + j];
            for (int j = 0; j < nrhs; j++) B[i * nrhs + j] -= f * B[k * nrhs + j];
        }
    }
    for (int i = n - 1; i >= 0; i--)
        for (int j = 0; j < nrhs; j++) {
            double s = B[i * nrhs + j];
            for (int k = i + 1; k < n; k++) s -= A[i * n + k] * B[k * nrhs + j];
            B[i * nrhs + j] = s / A[i * n + i];
        }
    return 1;
}

static double norm1(int n, const double *A) {
    double m = 0.0;
    for (int j = 0; j < n; j++) {
        double s = 0.0;
        for (int i = 0; i < n; i++) s += fabs(A[i * n + j]);
        if (s > m) m = s;
    }
    return m;
}

/* exp(A) by scaling and squaring with the [13/13] Pade approximant, the scaling chosen as in
 * Al-Mohy and Higham (2009), "A new scaling and squaring algorithm for the matrix exponential":
 * from the norms of powers of A (||A^k||^(1/k), far below ||A|| for the rotor's stiff,
 * strongly non-normal blocks) plus the extra squarings their backward-error bound asks for;
 * squaring more than needed would lose digits (10^3 times more error on the Lantto rotor). */
int la_expm(int n, const double *A, double *E) {
    static const double b[14] = {64764752532480000.0, 32382376266240000.0, 7771770303897600.0,
                                 1187353796428800.0, 129060195264000.0, 10559470521600.0, 670442572800.0,
                                 33522128640.0, 1323241920.0, 40840800.0, 960960.0, 16380.0, 182.0, 1.0};
    const double theta13 = 5.371920351148152, c13 = 1.1325077560602111e35, u = 1.1102230246251565e-16;
    size_t nn = (size_t)n * n;
    double *w = (double *)calloc(8 * nn + 2 * (size_t)n, sizeof(double));
    if (!w) return 0;
    double *As = w, *A2 = w + nn, *A4 = w + 2 * nn, *A6 = w + 3 * nn, *U = w + 4 * nn, *V = w + 5 * nn,
           *T = w + 6 * nn, *T2 = w + 7 * nn, *r = w + 8 * nn, *r2 = r + n;
    la_matmul(n, n, n, A, A, A2);
    la_matmul(n, n, n, A2, A2, A4);
    la_matmul(n, n, n, A4, A2, A6);
    la_matmul(n, n, n, A4, A4, T);                           /* A^8 */
    la_matmul(n, n, n, A4, A6, T2);                          /* A^10 */
    double d6 = pow(norm1(n, A6), 1.0 / 6), d8 = pow(norm1(n, T), 1.0 / 8), d10 = pow(norm1(n, T2), 1.0 / 10);
    double eta = fmin(fmax(d6, d8), fmax(d8, d10));
    int sq = eta > theta13 ? (int)ceil(log2(eta / theta13)) : 0;
    /* extra squarings where ||(|A| 2^-s)^27||_1 / (||A 2^-s||_1 c13) exceeds the unit roundoff */
    double na = norm1(n, A) * ldexp(1.0, -sq);
    if (na > 0.0) {
        for (int j = 0; j < n; j++) r[j] = 1.0;               /* r = 1^T |A 2^-s|^27 (a row vector) */
        for (int k = 0; k < 27; k++) {
            for (int j = 0; j < n; j++) {
                double s = 0.0;
                for (int i = 0; i < n; i++) s += r[i] * fabs(A[i * n + j]);
                r2[j] = s * ldexp(1.0, -sq);
            }
            memcpy(r, r2, sizeof(double) * n);
        }
        double big = 0.0;
        for (int j = 0; j < n; j++) if (r[j] > big) big = r[j];
        if (big > 0.0) {
            int extra = (int)ceil(log2(big / (na * c13) / u) / 26.0);
            if (extra > 0) sq += extra;
        }
    }
    double s1 = ldexp(1.0, -sq), s2 = s1 * s1, s4 = s2 * s2, s6 = s4 * s2;
    for (size_t i = 0; i < nn; i++) { As[i] = A[i] * s1; A2[i] *= s2; A4[i] *= s4; A6[i] *= s6; }
    /* U = As (A6 (b13 A6 + b11 A4 + b9 A2) + b7 A6 + b5 A4 + b3 A2 + b1 I) */
    for (size_t i = 0; i < nn; i++) T[i] = b[13] * A6[i] + b[11] * A4[i] + b[9] * A2[i];
    la_matmul(n, n, n, A6, T, T2);
    for (size_t i = 0; i < nn; i++) T2[i] += b[7] * A6[i] + b[5] * A4[i] + b[3] * A2[i];
    for (int i = 0; i < n; i++) T2[i * n + i] += b[1];
    la_matmul(n, n, n, As, T2, U);
    /* V = A6 (b12 A6 + b10 A4 + b8 A2) + b6 A6 + b4 A4 + b2 A2 + b0 I */
    for (size_t i = 0; i < nn; i++) T[i] = b[12] * A6[i] + b[10] * A4[i] + b[8] * A2[i];
    la_matmul(n, n, n, A6, T, V);
    for (size_t i = 0; i < nn; i++) V[i] += b[6] * A6[i] + b[4] * A4[i] + b[2] * A2[i];
    for (int i = 0; i < n; i++) V[i * n + i] += b[0];
    /* E = (V - U)^-1 (V + U), then squared sq times */
    for (size_t i = 0; i < nn; i++) { T[i] = V[i] - U[i]; E[i] = V[i] + U[i]; }
    if (!la_solve(n, T, E, n)) { free(w); return 0; }
    for (int k = 0; k < sq; k++) {
        la_matmul(n, n, n, E, E, T);
        memcpy(E, T, nn * sizeof(double));
    }
    free(w);
    return 1;
}

/* min ||A x - b|| by Householder QR with column pivoting (A is m x n, m >= n). A rank-deficient
 * A gets the basic solution (the dependent columns' unknowns at 0). */
int la_lstsq(int m, int n, const double *A, const double *b, double *x) {
    double *R = (double *)malloc(((size_t)m * n + m + n) * sizeof(double));
    int *perm = (int *)malloc((size_t)n * sizeof(int));
    if (!R || !perm) { free(R); free(perm); return 0; }
    double *y = R + (size_t)m * n, *z = y + m;
    memcpy(R, A, (size_t)m * n * sizeof(double));
    memcpy(y, b, (size_t)m * sizeof(double));
    for (int j = 0; j < n; j++) perm[j] = j;
    int rank = 0;
    double r00 = 0.0;
    for (int k = 0; k < n && k < m; k++) {
        int p = k;
        double best = -1.0;
        for (int j = k; j < n; j++) {
            double s = 0.0;
            for (int i = k; i < m; i++) s += R[i * n + j] * R[i * n + j];
            if (s > best) { best = s; p = j; }
        }
        if (p != k) {
            for (int i = 0; i < m; i++) { double t = R[i * n + k]; R[i * n + k] = R[i * n + p]; R[i * n + p] = t; }
            int t = perm[k]; perm[k] = perm[p]; perm[p] = t;
        }
        double norm = sqrt(best);
        if (k == 0) r00 = norm;
        if (norm <= (m > n ? m : n) * DBL_EPSILON * r00 || norm == 0.0) break;
        double alpha = R[k * n + k] > 0 ? -norm : norm;
        /* v = x - alpha e1 stored in column k below the diagonal; H = I - 2 v v^T / v^T v */
        R[k * n + k] -= alpha;
        double vv = 0.0;
        for (int i = k; i < m; i++) vv += R[i * n + k] * R[i * n + k];
        for (int j = k + 1; j < n; j++) {
            double s = 0.0;
            for (int i = k; i < m; i++) s += R[i * n + k] * R[i * n + j];
            s *= 2.0 / vv;
            for (int i = k; i < m; i++) R[i * n + j] -= s * R[i * n + k];
        }
        double s = 0.0;
        for (int i = k; i < m; i++) s += R[i * n + k] * y[i];
        s *= 2.0 / vv;
        for (int i = k; i < m; i++) y[i] -= s * R[i * n + k];
        R[k * n + k] = alpha;
        rank = k + 1;
    }
    for (int j = 0; j < n; j++) z[j] = 0.0;
    for (int i = rank - 1; i >= 0; i--) {
        double s = y[i];
        for (int j = i + 1; j < rank; j++) s -= R[i * n + j] * z[j];
        z[i] = s / R[i * n + i];
    }
    for (int j = 0; j < n; j++) x[perm[j]] = z[j];
    free(R);
    free(perm);
    return 1;
}
