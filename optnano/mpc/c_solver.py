"""The C text of the exported MPC's QP solver: Goldfarb-Idnani's dual active-set method.

Why this solver for the exported controller: the condensed QP is small and dense (N nu
variables, box and slew rows with at most two nonzeros each), its Hessian never changes, so
its inverse is computed once, offline.  The dual method starts from the unconstrained minimum
x0 = -H^-1 f (one matrix-vector product, folded into the step's single product) and adds only
the constraints that are violated, so a step where no bound is active costs no QP iteration at
all and a step with a few active bounds a few cheap rank-one updates.  It is exact (an active
set, not a tolerance-driven iteration like ADMM), needs no tuning (no rho, unlike OSQP's
vectors-mode code whose rho adaptation is off), has an iteration bound and returns a status.

D. Goldfarb, A. Idnani, "A numerically stable dual method for solving strictly convex
quadratic programs", Mathematical Programming 27 (1983) 1-33.  This version keeps H^-1 N and
re-solves the small system (N' H^-1 N) r = N' H^-1 n_p by Cholesky at each step instead of
updating a QR factorisation; the active set is linearly independent by construction (a
constraint is added only along a nonzero primal direction), so that system stays definite.
"""

from __future__ import annotations

__all__ = ["C_SOLVER"]

#: C99 text; expects the macros NV, NC, NK, QP_TOL, QP_MAXIT and the arrays HINV, CI1, CI2, CA1,
#: CA2 and the workspace type ``qp_ws`` to be defined before it.
C_SOLVER = r"""
/* n_k' v for one-sided constraint k: k = 2c (lower: a_c' v >= lo_c), 2c+1 (upper: -a_c' v >= -hi_c) */
static double n_dot(int k, const double *v)
{
    int c = k >> 1;
    double d = CA1[c] * v[CI1[c]];
    if (CI2[c] >= 0) d += CA2[c] * v[CI2[c]];
    return (k & 1) ? -d : d;
}

static double n_rhs(int k, const double *lo, const double *hi)
{
    return (k & 1) ? -hi[k >> 1] : lo[k >> 1];
}

/* out = H^-1 n_k (H^-1 is symmetric: its rows are its columns) */
static void hinv_n(int k, double *out)
{
    int c = k >> 1, i;
    double a1 = (k & 1) ? -CA1[c] : CA1[c];
    const double *h1 = &HINV[CI1[c] * NV];
    for (i = 0; i < NV; ++i) out[i] = a1 * h1[i];
    if (CI2[c] >= 0) {
        double a2 = (k & 1) ? -CA2[c] : CA2[c];
        const double *h2 = &HINV[CI2[c] * NV];
        for (i = 0; i < NV; ++i) out[i] += a2 * h2[i];
    }
}

/* r = (N' H^-1 N)^-1 rhs by Cholesky; returns 0 if the system is not definite */
static int active_solve(qp_ws *w, int q, const double *rhs, double *r)
{
    int a, b, j;
    double *L = w->L;
    for (a = 0; a < q; ++a) {
        for (b = 0; b <= a; ++b) {
            double s = n_dot(w->act[a], &w->V[b * NV]);
            for (j = 0; j < b; ++j) s -= L[a * NV + j] * L[b * NV + j];
            if (a == b) {
                if (!(s > 0.0)) return 0;
                L[a * NV + a] = sqrt(s);
            } else {
                L[a * NV + b] = s / L[b * NV + b];
            }
        }
    }
    for (a = 0; a < q; ++a) {
        double s = rhs[a];
        for (j = 0; j < a; ++j) s -= L[a * NV + j] * r[j];
        r[a] = s / L[a * NV + a];
    }
    for (a = q - 1; a >= 0; --a) {
        double s = r[a];
        for (j = a + 1; j < q; ++j) s -= L[j * NV + a] * r[j];
        r[a] = s / L[a * NV + a];
    }
    return 1;
}

static void drop_active(qp_ws *w, int *q, int a)
{
    int b, i;
    w->in[w->act[a]] = 0;
    for (b = a + 1; b < *q; ++b) {
        w->act[b - 1] = w->act[b];
        w->ua[b - 1] = w->ua[b];
        for (i = 0; i < NV; ++i) w->V[(b - 1) * NV + i] = w->V[b * NV + i];
    }
    --*q;
}

/* min 1/2 x'Hx + f'x s.t. lo <= A x <= hi, from x = x0 = -H^-1 f.
   Returns QP_SOLVED, QP_MAXIT_REACHED (x: the last iterate) or QP_INFEASIBLE. */
static int qp_solve(qp_ws *w, double *x, const double *lo, const double *hi, int *iters)
{
    int q = 0, it = 0, k, a, i;
    for (k = 0; k < NK; ++k) w->in[k] = 0;
    for (;;) {
        int p = -1;
        double smin = -QP_TOL, up = 0.0;
        for (k = 0; k < NK; ++k) {
            if (!w->in[k]) {
                double s = n_dot(k, x) - n_rhs(k, lo, hi);
                if (s < smin) { smin = s; p = k; }
            }
        }
        if (p < 0) { *iters = it; return QP_SOLVED; }
        hinv_n(p, w->hp);
        for (;;) {
            double t1 = HUGE_VAL, t2 = HUGE_VAL, t, zn, sp, nhn;
            int kb = -1;
            if (++it > QP_MAXIT) { *iters = it - 1; return QP_MAXIT_REACHED; }
            for (a = 0; a < q; ++a) w->rhs[a] = n_dot(w->act[a], w->hp);
            if (q > 0 && !active_solve(w, q, w->rhs, w->r)) { *iters = it; return QP_INFEASIBLE; }
            for (i = 0; i < NV; ++i) {
                double s = w->hp[i];
                for (a = 0; a < q; ++a) s -= w->V[a * NV + i] * w->r[a];
                w->z[i] = s;
            }
            zn = n_dot(p, w->z);
            nhn = n_dot(p, w->hp);
            for (a = 0; a < q; ++a) {
                if (w->r[a] > 1e-12 && w->ua[a] / w->r[a] < t1) { t1 = w->ua[a] / w->r[a]; kb = a; }
            }
            sp = n_dot(p, x) - n_rhs(p, lo, hi);
            if (q < NV && zn > 1e-10 * nhn) t2 = -sp / zn;
            if (kb < 0 && t2 == HUGE_VAL) { *iters = it; return QP_INFEASIBLE; }
            if (t2 == HUGE_VAL) {  /* n_p depends on the active rows: a dual step only */
                for (a = 0; a < q; ++a) w->ua[a] -= t1 * w->r[a];
                up += t1;
                drop_active(w, &q, kb);
                continue;
            }
            t = (t1 < t2) ? t1 : t2;
            for (i = 0; i < NV; ++i) x[i] += t * w->z[i];
            for (a = 0; a < q; ++a) w->ua[a] -= t * w->r[a];
            up += t;
            if (t2 <= t1) {  /* full step: p joins the active set */
                w->act[q] = p;
                w->ua[q] = up;
                for (i = 0; i < NV; ++i) w->V[q * NV + i] = w->hp[i];
                w->in[p] = 1;
                ++q;
                break;
            }
            drop_active(w, &q, kb);  /* partial step: the blocking constraint leaves */
        }
    }
}
"""
