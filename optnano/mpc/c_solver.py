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
the Cholesky factor of N' H^-1 N, extended by one row when a constraint joins (O(q^2)) and
re-factored from the dropped row on when one leaves; the active set is linearly independent by
construction (a constraint is added only along a nonzero primal direction), so that factor
stays definite.  Warm start: the previous step's active rows are taken as equalities, the most
negative multiplier dropped until none is, which gives the dual-feasible start the method
needs; when the bounds stay active from one step to the next (saturation, a slew limit held)
the step then needs few or no iterations.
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

/* lv = L^-1 rhs, r = L^-T lv: the system (N' H^-1 N) r = rhs with its Cholesky factor L */
static void active_solve(qp_ws *w, int q, const double *rhs, double *lv, double *r)
{
    int a, j;
    const double *L = w->L;
    for (a = 0; a < q; ++a) {
        double s = rhs[a];
        for (j = 0; j < a; ++j) s -= L[a * NV + j] * lv[j];
        lv[a] = s / L[a * NV + a];
    }
    for (a = q - 1; a >= 0; --a) {
        double s = lv[a];
        for (j = a + 1; j < q; ++j) s -= L[j * NV + a] * r[j];
        r[a] = s / L[a * NV + a];
    }
}

/* rows from..q-1 of the Cholesky factor of N' H^-1 N; returns 0 if not definite */
static int refactor(qp_ws *w, int q, int from)
{
    int a, b, j;
    double *L = w->L;
    for (a = from; a < q; ++a) {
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
    return 1;
}

/* constraint k joins the active set with multiplier u; hp = H^-1 n_k, lv = L^-1 N' hp and
   d2 = n_k' hp - lv' lv (> 0: independent of the active rows) */
static void add_active(qp_ws *w, int *q, int k, double u, const double *hp, const double *lv,
                       double d2)
{
    int i;
    w->act[*q] = k;
    w->ua[*q] = u;
    for (i = 0; i < NV; ++i) w->V[*q * NV + i] = hp[i];
    for (i = 0; i < *q; ++i) w->L[*q * NV + i] = lv[i];
    w->L[*q * NV + *q] = sqrt(d2);
    w->in[k] = 1;
    ++*q;
}

static int drop_active(qp_ws *w, int *q, int a)
{
    int b, i;
    w->in[w->act[a]] = 0;
    for (b = a + 1; b < *q; ++b) {
        w->act[b - 1] = w->act[b];
        w->ua[b - 1] = w->ua[b];
        for (i = 0; i < NV; ++i) w->V[(b - 1) * NV + i] = w->V[b * NV + i];
    }
    --*q;
    return refactor(w, *q, a);
}

/* Warm start: the previous step's active rows (those still independent) as equalities, the
   most negative multiplier dropped until all are >= 0; then x = x0 + H^-1 N u.  The dual
   method needs exactly this: a dual-feasible start (u >= 0) that is optimal on its set. */
static int warm_start(qp_ws *w, double *x, const double *lo, const double *hi, int *q)
{
    int a, k, i;
    for (a = 0; a < w->nprev; ++a) {
        double d2, nhn;
        k = w->prev[a];
        hinv_n(k, w->hp);
        for (i = 0; i < *q; ++i) w->rhs[i] = n_dot(w->act[i], w->hp);
        active_solve(w, *q, w->rhs, w->lv, w->r);
        nhn = n_dot(k, w->hp);
        d2 = nhn;
        for (i = 0; i < *q; ++i) d2 -= w->lv[i] * w->lv[i];
        if (*q < NV && d2 > 1e-10 * nhn) add_active(w, q, k, 0.0, w->hp, w->lv, d2);
    }
    for (;;) {
        int worst = -1;
        double umin = 0.0;
        for (a = 0; a < *q; ++a) w->rhs[a] = n_rhs(w->act[a], lo, hi) - n_dot(w->act[a], x);
        active_solve(w, *q, w->rhs, w->lv, w->r);
        for (a = 0; a < *q; ++a) if (w->r[a] < umin) { umin = w->r[a]; worst = a; }
        if (worst < 0) break;
        if (!drop_active(w, q, worst)) return 0;
    }
    for (a = 0; a < *q; ++a) {
        w->ua[a] = w->r[a];
        for (i = 0; i < NV; ++i) x[i] += w->r[a] * w->V[a * NV + i];
    }
    return 1;
}

static void keep_active(qp_ws *w, int q)
{
    int a;
    for (a = 0; a < q; ++a) w->prev[a] = w->act[a];
    w->nprev = q;
}

/* min 1/2 x'Hx + f'x s.t. lo <= A x <= hi, from x = x0 = -H^-1 f.
   Returns QP_SOLVED, QP_MAXIT_REACHED (x: the last iterate) or QP_INFEASIBLE. */
static int qp_solve(qp_ws *w, double *x, const double *lo, const double *hi, int *iters)
{
    int q = 0, it = 0, k, a, i;
    for (k = 0; k < NK; ++k) w->in[k] = 0;
    if (!warm_start(w, x, lo, hi, &q)) { w->nprev = 0; *iters = 0; return QP_INFEASIBLE; }
    for (;;) {
        int p = -1;
        double smin = -QP_TOL, up = 0.0;
        for (k = 0; k < NK; ++k) {
            if (!w->in[k]) {
                double s = n_dot(k, x) - n_rhs(k, lo, hi);
                if (s < smin) { smin = s; p = k; }
            }
        }
        if (p < 0) { keep_active(w, q); *iters = it; return QP_SOLVED; }
        hinv_n(p, w->hp);
        for (;;) {
            double t1 = HUGE_VAL, t2 = HUGE_VAL, t, zn, sp, nhn;
            int kb = -1;
            if (++it > QP_MAXIT) { w->nprev = 0; *iters = it - 1; return QP_MAXIT_REACHED; }
            for (a = 0; a < q; ++a) w->rhs[a] = n_dot(w->act[a], w->hp);
            active_solve(w, q, w->rhs, w->lv, w->r);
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
            if (kb < 0 && t2 == HUGE_VAL) { w->nprev = 0; *iters = it; return QP_INFEASIBLE; }
            if (t2 == HUGE_VAL) {  /* n_p depends on the active rows: a dual step only */
                for (a = 0; a < q; ++a) w->ua[a] -= t1 * w->r[a];
                up += t1;
                if (!drop_active(w, &q, kb)) { w->nprev = 0; *iters = it; return QP_INFEASIBLE; }
                continue;
            }
            t = (t1 < t2) ? t1 : t2;
            for (i = 0; i < NV; ++i) x[i] += t * w->z[i];
            for (a = 0; a < q; ++a) w->ua[a] -= t * w->r[a];
            up += t;
            if (t2 <= t1) {  /* full step: p joins the active set */
                add_active(w, &q, p, up, w->hp, w->lv, zn);
                break;
            }
            /* partial step: the blocking constraint leaves */
            if (!drop_active(w, &q, kb)) { w->nprev = 0; *iters = it; return QP_INFEASIBLE; }
        }
    }
}
"""
