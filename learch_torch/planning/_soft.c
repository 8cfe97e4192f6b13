/*
 * learch_torch.planning._soft: compiled soft (MaxEnt / Gibbs) planning kernels.
 *
 * Private module: learch_torch/planning/soft.py validates every input and is the API. Arrays arrive through
 * the buffer protocol (C-contiguous float64 / int64), outputs are written into buffers the wrapper allocated.
 * Every kernel runs with the GIL released; grid_soft_batch solves many problems on a pool of threads.
 *
 * Model (goal-absorbing, undiscounted, deterministic transitions). With step costs q(s, s') and temperature T:
 *     V(goal) = 0,   V(s) = -T log sum_{s'} exp(-(q(s, s') + V(s')) / T)          (soft backup, Alg. 16)
 *     pi(s' | s) = exp(-(q(s, s') + V(s') - V(s)) / T)                            (Gibbs policy, Eq. 9.1)
 *     D = d0 + P^T D  (the goal has no out-flow)                                  (expected visits)
 * so that exp(-V(s) / T) is the sum over all goal-reaching paths from s of exp(-cost / T) and
 * dV(s0) / dq(e) is the expected number of traversals of edge e. Grids use the geometric edge model of the
 * hard planner: q(u, v) = step_length * (costs[u] + costs[v]) / 2, 8- or 4-connected, inf blocks a cell.
 *
 * Solver: Dijkstra from the goal gives the hard cost-to-go J* and the cells in increasing J*. V starts at J*
 * (a sub-solution: the soft-min is below the hard min, so the Gauss-Seidel iterates decrease monotonically
 * to the fixed point when the path sum converges) and is swept in log space (log-sum-exp with the minimum
 * subtracted), alternating increasing and decreasing J* order, until the largest change of a sweep is <= tol.
 * The visit counts are swept the same way (decreasing J* first: flow runs toward the goal).
 * With `linear` set, the value is first solved as the linear system of the scaled partition function
 * exp(-(V - J*) / T) by the same sweeps (multiply-adds instead of log-sum-exp backups; see grid_value_linear),
 * then confirmed by one log-space sweep. Both linear passes sweep arrays stored in J* order (pos_sweep).
 * With `linear` = 2 both linear passes sweep only the blocks of positions whose inputs changed (ActiveBlocks).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <math.h>
#include <pthread.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#define SQRT2 1.4142135623730951
/* Terms with exp(-x), x > CUTOFF, are below 1e-17 of the largest (which is 1): skipped in sums. */
#define CUTOFF 40.0

enum { OK = 0, ERR_NOMEM = 2 };

#include "_batch.h"
#include "_heap.h"

/* ------------------------------------------------------------------ random numbers (splitmix64) */

static inline uint64_t splitmix64(uint64_t *state)
{
    uint64_t z = (*state += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
}

static inline double uniform01(uint64_t *state) { return (double)(splitmix64(state) >> 11) * 0x1.0p-53; }

/* Growable int64 buffer for sampled paths. */
typedef struct {
    int64_t *a;
    size_t n, cap;
} I64Buf;

static int buf_push(I64Buf *b, int64_t x)
{
    if (b->n == b->cap) {
        size_t cap = b->cap ? 2 * b->cap : 4096;
        int64_t *a = (int64_t *)realloc(b->a, cap * sizeof(int64_t));
        if (!a) return 1;
        b->a = a;
        b->cap = cap;
    }
    b->a[b->n++] = x;
    return 0;
}


/* ------------------------------------------------------------------ divergence certificate
 *
 * With Z = exp(-V / T) the sweeps are an affine iteration Z <- H Z + c, where H is the symmetric
 * Gauss-Seidel matrix of the regular splitting of I - M (M = exp(-q / T) over the non-goal states, >= 0).
 * By Varga's theorem rho(H) < 1 exactly when rho(M) < 1, i.e. when the path sum is finite. The two-sweep
 * increments w_k = Z_{k+2} - Z_k >= 0 obey w_{k+2} = H w_k, so w_{k+2} >= (1 + eps) w_k componentwise
 * proves rho(H) > 1 (Collatz-Wielandt): the soft value does not exist and iterating further is pointless.
 * Checked on sweeps k, k + 2, k + 4 of every DIVERGE_PERIOD, in log space, only where every state moved by
 * a resolvable amount (so that rounding cannot fake it).
 */
#define DIVERGE_PERIOD 32

static inline double log_gain(double old, double nv, double T)
{
    return -nv / T + log(-expm1(-(old - nv) / T)); /* log(exp(-nv / T) - exp(-old / T)), nv < old */
}

/* snap, lw: (N,) scratch. Call after sweep `it` (and with it = 0 before the first). 1: divergence proven. */
static int divergence_step(double *snap, double *lw, const double *V, const int64_t *order, int64_t M,
                           int64_t it, double T)
{
    const int64_t ph = it % DIVERGE_PERIOD;
    if (ph == 0) {
        for (int64_t j = 1; j < M; ++j) snap[order[j]] = V[order[j]];
    } else if (ph == 2) {
        for (int64_t j = 1; j < M; ++j) {
            const int64_t s = order[j];
            lw[s] = V[s] < snap[s] ? log_gain(snap[s], V[s], T) : -INFINITY;
            snap[s] = V[s];
        }
    } else if (ph == 4) {
        int any = 0;
        for (int64_t j = 1; j < M; ++j) {
            const int64_t s = order[j];
            const double old = snap[s], nv = V[s];
            if (!(old - nv > 1e-7 * (1.0 + fabs(nv)))) return 0;
            if (lw[s] > -INFINITY) {
                any = 1;
                if (!(log_gain(old, nv, T) >= lw[s] + 1e-9)) return 0;
            }
        }
        return any;
    }
    return 0;
}

/* ------------------------------------------------------------------ shared by the grid and graph solvers */

/* x[0:n] = NaN unless x is NULL: the outputs that do not exist when the path sum diverges. */
static void fill_nan(double *x, int64_t n)
{
    if (x)
        for (int64_t i = 0; i < n; ++i) x[i] = NAN;
}

/* Zeroes the visits D[0:n] and returns the start mass: the sum of d0 (or 1 for the single `start` when d0 is
 * NULL), 1 where that is not positive. */
static double start_mass(const double *d0, int64_t start, int64_t n, double *D)
{
    double mass = 0.0;
    for (int64_t i = 0; i < n; ++i) {
        D[i] = 0.0;
        mass += d0 ? d0[i] : (i == start ? 1.0 : 0.0);
    }
    return mass > 0 ? mass : 1.0;
}

/* ------------------------------------------------------------------ grid kernels */

/* Neighbour offsets: the four axial ones first, then the diagonals; OPP[k] is the reverse step. */
static const int DR[8] = {-1, 1, 0, 0, -1, -1, 1, 1};
static const int DC[8] = {0, 0, -1, 1, -1, 1, -1, 1};
static const int OPP[8] = {1, 0, 3, 2, 7, 6, 5, 4};
static const double LEN[8] = {1.0, 1.0, 1.0, 1.0, SQRT2, SQRT2, SQRT2, SQRT2};

typedef struct {
    /* inputs */
    const double *costs;
    int64_t H, W, goal, start; /* start < 0: use d0 */
    const double *d0;          /* (N,) start distribution or NULL */
    int K;                     /* connectivity: 4 or 8 */
    double T, tol;
    int64_t max_iter;
    int linear; /* 1: solve the scaled linear system first (grid_value_linear), 0: log-space sweeps only;
                 * 2: the same with an active set of blocks (ActiveBlocks) in both linear passes */
    /* outputs (value and hard always; the rest may be NULL) */
    double *value, *hard, *visits, *grad, *policy;
    int64_t iterations, visit_iterations;
    double residual, visit_residual;
    int diverged;
} GridSoft;

static inline int in_grid(int64_t r, int64_t c, int64_t H, int64_t W) { return r >= 0 && r < H && c >= 0 && c < W; }

/* Dijkstra from the goal: hard[] (inf where unreachable) and the reachable cells in settling order. */
static int grid_dijkstra(const GridSoft *p, int64_t *order, int64_t *count)
{
    const int64_t H = p->H, W = p->W, N = H * W;
    double *g = p->hard;
    uint8_t *done = (uint8_t *)calloc((size_t)N, 1);
    Heap heap = {NULL, 0, 0};
    if (!done) return ERR_NOMEM;
    for (int64_t i = 0; i < N; ++i) g[i] = INFINITY;
    g[p->goal] = 0.0;
    int64_t m = 0;
    if (heap_push(&heap, 0.0, p->goal)) goto nomem;
    while (heap.n > 0) {
        HeapItem top = heap_pop(&heap);
        const int64_t u = top.idx;
        if (done[u]) continue;
        done[u] = 1;
        order[m++] = u;
        const int64_t r = u / W, c = u % W;
        const double cu = p->costs[u], gu = g[u];
        for (int k = 0; k < p->K; ++k) {
            const int64_t nr = r + DR[k], nc = c + DC[k];
            if (!in_grid(nr, nc, H, W)) continue;
            const int64_t v = nr * W + nc;
            const double cv = p->costs[v];
            if (!(cv < INFINITY) || done[v]) continue;
            const double gv = gu + LEN[k] * 0.5 * (cu + cv);
            if (gv < g[v]) {
                g[v] = gv;
                if (heap_push(&heap, gv, v)) goto nomem;
            }
        }
    }
    free(heap.a);
    free(done);
    *count = m;
    return OK;
nomem:
    free(heap.a);
    free(done);
    return ERR_NOMEM;
}

/* Bit k of mask[u] is set when the step k from u stays on the map and enters a cell with finite V (not
 * blocked, able to reach the goal): the sweeps then need no bounds checks and no divisions. */
static uint8_t *grid_mask(const double *V, int64_t H, int64_t W, int K)
{
    uint8_t *mask = (uint8_t *)malloc((size_t)(H * W));
    if (!mask) return NULL;
    for (int64_t r = 0; r < H; ++r)
        for (int64_t c = 0; c < W; ++c) {
            uint8_t m = 0;
            for (int k = 0; k < K; ++k) {
                const int64_t nr = r + DR[k], nc = c + DC[k];
                if (in_grid(nr, nc, H, W) && V[nr * W + nc] < INFINITY) m |= (uint8_t)(1u << k);
            }
            mask[r * W + c] = m;
        }
    return mask;
}

static inline void grid_offsets(int64_t W, int64_t *off)
{
    for (int k = 0; k < 8; ++k) off[k] = (int64_t)DR[k] * W + DC[k];
}

/* Soft backup of cell u from its neighbours' current values; q[k] receives the Q-values (inf if invalid). */
static inline double grid_backup(const double *costs, const double *V, int64_t u, unsigned mu, const int64_t *off,
                                 int K, double T, double *q)
{
    const double cu = costs[u];
    double m = INFINITY;
    for (int k = 0; k < K; ++k) {
        q[k] = INFINITY;
        if (!((mu >> k) & 1u)) continue;
        const int64_t v = u + off[k];
        const double qk = LEN[k] * 0.5 * (cu + costs[v]) + V[v];
        q[k] = qk;
        if (qk < m) m = qk;
    }
    double s = 0.0;
    for (int k = 0; k < K; ++k) {
        const double x = (q[k] - m) / T;
        if (x <= CUTOFF) s += exp(-x);
    }
    return m - T * log(s);
}

/* Gibbs policy of every reachable non-goal cell from V: P[u * K + k], normalised per cell (Eq. 9.1). */
static void grid_policy_fill(const double *costs, const double *V, const uint8_t *mask, int64_t H, int64_t W,
                             int K, double T, int64_t goal, double *P)
{
    const int64_t N = H * W;
    int64_t off[8];
    grid_offsets(W, off);
    double q[8];
    for (int64_t u = 0; u < N; ++u) {
        double *pu = P + u * K;
        for (int k = 0; k < K; ++k) pu[k] = 0.0;
        if (u == goal || !(V[u] < INFINITY)) continue;
        const double vu = grid_backup(costs, V, u, mask[u], off, K, T, q);
        double s = 0.0;
        for (int k = 0; k < K; ++k) {
            if (q[k] < INFINITY) {
                pu[k] = exp(-(q[k] - vu) / T);
                s += pu[k];
            }
        }
        if (s > 0)
            for (int k = 0; k < K; ++k) pu[k] /= s;
    }
}

/* ------------------------------------------------------------------ linear sweeps in sweep order
 *
 * Both linear passes (the scaled value system and the visits) sweep x(j) = b(j) + sum_k A[j K + k] x(nb[j K + k])
 * over the positions j of the reachable cells in J* order (order[j]; position 0 is the goal). Storing A, x and
 * the neighbour positions nb in that order makes every sweep read its own arrays sequentially; a step that
 * leaves the map or the reachable set points to position M, where x is 0 (and its coefficient is 0 too).
 */

/* nb[j K + k]: the position of the step k's target from order[j], or M. pos: (N,) scratch. */
static int32_t *position_graph(const int64_t *order, int64_t M, int64_t N, const uint8_t *mask, const int64_t *off,
                               int K)
{
    int32_t *nb = (int32_t *)malloc((size_t)(M * K) * sizeof(int32_t));
    int32_t *pos = (int32_t *)malloc((size_t)N * sizeof(int32_t));
    if (!nb || !pos) {
        free(nb);
        free(pos);
        return NULL;
    }
    for (int64_t j = 0; j < M; ++j) pos[order[j]] = (int32_t)j;
    for (int64_t j = 0; j < M; ++j) {
        const int64_t u = order[j];
        for (int k = 0; k < K; ++k) nb[j * K + k] = ((mask[u] >> k) & 1u) ? pos[u + off[k]] : (int32_t)M;
    }
    free(pos);
    return nb;
}

/* b + a[0] x[n[0]] + a[1] x[n[1]] + ..., added left to right. */
static inline double sequential_sum(double b, const double *a, const int32_t *n, const double *x, int K)
{
    double acc = b;
    for (int k = 0; k < K; ++k) acc += a[k] * x[n[k]];
    return acc;
}

/* sum_k a[k] x[n[k]] added pairwise: a shorter chain of dependent additions than sequential_sum's (the linear
 * solver's sweeps; the log solver's visits keep sequential_sum, bit for bit their original loop). */
static inline double pos_dot(const double *a, const int32_t *n, const double *x, int K)
{
    const double s0 = a[0] * x[n[0]] + a[1] * x[n[1]], s1 = a[2] * x[n[2]] + a[3] * x[n[3]];
    if (K == 4) return s0 + s1;
    const double s2 = a[4] * x[n[4]] + a[5] * x[n[5]], s3 = a[6] * x[n[6]] + a[7] * x[n[7]];
    return (s0 + s1) + (s2 + s3);
}

/* One Gauss-Seidel sweep over positions [j0, M), increasing when fwd, else decreasing; b may be NULL (0).
 * Returns the largest change, divided by the new value when rel; *xmax receives the largest new value. */
static inline double pos_sweep(const double *A, const int32_t *nb, const double *b, double *x, int64_t j0, int64_t M,
                               int K, int tree, int fwd, int rel, double *xmax)
{
    double res = 0.0, mx = 0.0;
    for (int64_t i = j0; i < M; ++i) {
        const int64_t j = fwd ? i : M - 1 - (i - j0);
        const double acc = tree ? (b ? b[j] : 0.0) + pos_dot(A + j * K, nb + j * K, x, K)
                                : sequential_sum(b ? b[j] : 0.0, A + j * K, nb + j * K, x, K);
        const double d = fabs(acc - x[j]);
        if (rel ? d > res * acc : d > res) res = rel ? d / acc : d; /* a division only for a new maximum */
        if (acc > mx) mx = acc;
        x[j] = acc;
    }
    *xmax = mx;
    return res;
}

/* pos_sweep with the connectivity and the summation compile-time constants (unrolled inner loop). */
static double pos_sweep_k(const double *A, const int32_t *nb, const double *b, double *x, int64_t j0, int64_t M,
                          int K, int tree, int fwd, int rel, double *xmax)
{
    if (tree) {
        if (K == 4) return pos_sweep(A, nb, b, x, j0, M, 4, 1, fwd, rel, xmax);
        return pos_sweep(A, nb, b, x, j0, M, 8, 1, fwd, rel, xmax);
    }
    if (K == 4) return pos_sweep(A, nb, b, x, j0, M, 4, 0, fwd, rel, xmax);
    return pos_sweep(A, nb, b, x, j0, M, 8, 0, fwd, rel, xmax);
}

/* ------------------------------------------------------------------ active set of position blocks
 *
 * The positions are cut into blocks of ACTIVE_BLOCK. A block is swept only when something it reads changed
 * since its last sweep: the block itself or a block holding one of its neighbours' positions changed by more
 * than `thr` (the pass's stopping threshold / ACTIVE_SLACK) when that block was last swept. Converged regions
 * (the cells near the goal for the value, the cells off the flow for the visits) stop costing sweeps. Skipped
 * blocks can miss changes below thr, so a pass that meets its stopping threshold on the active blocks is
 * confirmed by one full sweep (every block), whose largest change is the pass's residual.
 */
#define ACTIVE_BLOCK 256
#define ACTIVE_SLACK 100.0

typedef struct {
    int64_t n, *swept, *changed, clock; /* clock: one tick per block swept or changed */
    int32_t *dlo, *dhi;                 /* the blocks each block reads: [dlo, dhi] */
    double thr;
} ActiveBlocks;

static void active_free(ActiveBlocks *ab) /* idempotent: a second call (an error path) frees nothing */
{
    free(ab->swept);
    free(ab->changed);
    free(ab->dlo);
    free(ab->dhi);
    ab->swept = NULL;
    ab->changed = NULL;
    ab->dlo = NULL;
    ab->dhi = NULL;
}

/* Blocks over positions [j0, M); 0, or 1 when out of memory (ab freed). */
static int active_init(ActiveBlocks *ab, const int32_t *nb, int64_t j0, int64_t M, int K, double thr)
{
    const int64_t n = (M - j0 + ACTIVE_BLOCK - 1) / ACTIVE_BLOCK;
    ab->n = n;
    ab->clock = 0;
    ab->thr = thr;
    ab->swept = (int64_t *)malloc((size_t)(n + 1) * sizeof(int64_t));
    ab->changed = (int64_t *)malloc((size_t)(n + 1) * sizeof(int64_t));
    ab->dlo = (int32_t *)malloc((size_t)(n + 1) * sizeof(int32_t));
    ab->dhi = (int32_t *)malloc((size_t)(n + 1) * sizeof(int32_t));
    if (!ab->swept || !ab->changed || !ab->dlo || !ab->dhi) {
        active_free(ab);
        return 1;
    }
    for (int64_t b = 0; b < n; ++b) {
        int64_t lo = b, hi = b;
        for (int64_t j = j0 + b * ACTIVE_BLOCK; j < M && j < j0 + (b + 1) * ACTIVE_BLOCK; ++j)
            for (int k = 0; k < K; ++k) {
                const int64_t i = nb[j * K + k];
                if (i >= M || i < j0) continue;
                const int64_t bi = (i - j0) / ACTIVE_BLOCK;
                if (bi < lo) lo = bi;
                if (bi > hi) hi = bi;
            }
        ab->dlo[b] = (int32_t)lo;
        ab->dhi[b] = (int32_t)hi;
        ab->swept[b] = -1;
        ab->changed[b] = 0;
    }
    return 0;
}

/* pos_sweep_k over the active blocks of positions [j0, M) (all of them when `all`); the same returns. */
static double active_sweep(ActiveBlocks *ab, const double *A, const int32_t *nb, const double *b, double *x,
                           int64_t j0, int64_t M, int K, int fwd, int rel, int all, double *xmax)
{
    double res = 0.0, mx = 0.0;
    for (int64_t i = 0; i < ab->n; ++i) {
        const int64_t blk = fwd ? i : ab->n - 1 - i;
        int act = all;
        for (int64_t d = ab->dlo[blk]; !act && d <= ab->dhi[blk]; ++d) act = ab->changed[d] > ab->swept[blk];
        if (!act) continue;
        const int64_t lo = j0 + blk * ACTIVE_BLOCK, hi = lo + ACTIVE_BLOCK < M ? lo + ACTIVE_BLOCK : M;
        double bm;
        const double r = pos_sweep_k(A, nb, b, x, lo, hi, K, 1, fwd, rel, &bm);
        ab->swept[blk] = ++ab->clock;
        if (r > ab->thr || !(r == r)) ab->changed[blk] = ++ab->clock;
        if (r > res || !(r == r)) res = r;
        if (bm > mx || !(bm == bm)) mx = bm;
    }
    *xmax = mx;
    return res;
}

/* ------------------------------------------------------------------ scaled linear solve of the soft value
 *
 * Z = exp(-V / T) solves the linear system Z(u) = sum_v exp(-q(u, v) / T) Z(v), Z(goal) = 1. Scaled by a centre
 * C (V's current iterate, first J*), y = exp(-(V - C) / T) solves y(u) = sum_v a(u, v) y(v), y(goal) = 1, with
 * a(u, v) = exp(-(q(u, v) + C(v) - C(u)) / T), in (0, 1] for C = J* by the triangle inequality. Its Gauss-Seidel
 * sweeps are the log-space sweeps' exact linear counterpart (same order, same iterates up to rounding) but cost
 * K multiply-adds a cell instead of K exponentials and a logarithm. y starts at 1 (V = C, a sub-solution), so
 * it grows monotonically; once it exceeds RECENTRE the centre moves to the current V and y restarts at 1. A
 * sweep that overflows hands V = J* back to the log-space sweeps, which then do all the work.
 */
#define RECENTRE 1e30

/* A[j K + k] = a(order[j], its step k) from the centre C (0 for steps that leave the map or the reachable set). */
static void grid_coefficients(const GridSoft *p, const double *C, const int64_t *order, int64_t M,
                              const int32_t *nb, const int64_t *off, double *A)
{
    const int K = p->K;
    for (int64_t j = 1; j < M; ++j) {
        const int64_t u = order[j];
        const double cu = p->costs[u];
        for (int k = 0; k < K; ++k) {
            double a = 0.0;
            if (nb[j * K + k] < M) {
                const int64_t v = u + off[k];
                a = exp(-(LEN[k] * 0.5 * (cu + p->costs[v]) + C[v] - C[u]) / p->T);
            }
            A[j * K + k] = a;
        }
    }
}

/* The divergence certificate of divergence_step on the linear iterates y (positions 1..M-1, increments
 * y - snap directly). */
static int divergence_step_linear(double *snap, double *lw, const double *y, int64_t M, int64_t it)
{
    const int64_t ph = it % DIVERGE_PERIOD;
    if (ph == 0 || ph == 2) {
        for (int64_t j = 1; j < M; ++j) {
            if (ph == 2) lw[j] = y[j] - snap[j];
            snap[j] = y[j];
        }
    } else if (ph == 4) {
        int any = 0;
        for (int64_t j = 1; j < M; ++j) {
            const double w = y[j] - snap[j];
            if (!(w > 1e-7 * y[j])) return 0;
            if (lw[j] > 0) {
                any = 1;
                if (!(w >= (1.0 + 1e-9) * lw[j])) return 0;
            }
        }
        return any;
    }
    return 0;
}

/* Linear sweeps from V = C (p->value) until the largest change of a sweep, T |dy| / y (= |dV| to first order),
 * is <= tol / 10, divergence is proven or max_iter sweeps are made; V = C - T log y at the end (V = J* after an
 * overflow). Returns the sweeps made, or -1 when out of memory; sets p->diverged and p->residual. */
static int64_t grid_value_linear(GridSoft *p, const int64_t *order, int64_t M, const int32_t *nb,
                                 const int64_t *off)
{
    const int K = p->K;
    const double T = p->T;
    double *C = p->value;
    double *A = (double *)malloc((size_t)(M * K) * sizeof(double)), *y = (double *)malloc((size_t)(M + 1) * sizeof(double));
    double *snap = (double *)malloc((size_t)M * sizeof(double)), *lw = (double *)malloc((size_t)M * sizeof(double));
    int64_t it = 0;
    double res = INFINITY;
    const int act = p->linear == 2;
    int full = !act; /* a full sweep: always without the active set, else to confirm its convergence */
    ActiveBlocks ab = {0};
    if (!A || !y || !snap || !lw || (act && active_init(&ab, nb, 1, M, K, 0.1 * p->tol / T / ACTIVE_SLACK))) {
        it = -1;
        goto out;
    }
    for (int64_t j = 0; j < M; ++j) y[j] = 1.0;
    y[M] = 0.0;
    grid_coefficients(p, C, order, M, nb, off, A);
    divergence_step_linear(snap, lw, y, M, 0);
    while (it < p->max_iter) {
        ++it;
        double ymax;
        res = T * (act ? active_sweep(&ab, A, nb, NULL, y, 1, M, K, (int)(it & 1), 1, full, &ymax)
                       : pos_sweep_k(A, nb, NULL, y, 1, M, K, 1, (int)(it & 1), 1, &ymax));
        if (!(ymax <= RECENTRE)) { /* past RECENTRE: a new centre; overflow (or NaN): the log-space sweeps */
            if (!(ymax < INFINITY)) {
                /* From a centre that is not J* the log-space certificate may never fire: restart them from J*. */
                memcpy(C, p->hard, (size_t)(p->H * p->W) * sizeof(double));
                res = INFINITY;
                goto out;
            }
            /* New centre: y and the certificate's snapshots scale by 1 / y per cell (a diagonal similarity). */
            for (int64_t j = 1; j < M; ++j) {
                C[order[j]] -= T * log(y[j]);
                snap[j] /= y[j];
                lw[j] /= y[j];
                y[j] = 1.0;
            }
            grid_coefficients(p, C, order, M, nb, off, A); /* the checks below hold in the new scale too */
        }
        if (!(res > 0.1 * p->tol)) {
            if (full) break;
            full = 1; /* converged on the active blocks: the next sweep covers all of them */
            continue;
        }
        full = !act;
        if (divergence_step_linear(snap, lw, y, M, it)) {
            p->diverged = 1;
            break;
        }
    }
    for (int64_t j = 1; j < M; ++j) C[order[j]] -= T * log(y[j]);
out:
    p->residual = res;
    if (act) active_free(&ab);
    free(A);
    free(y);
    free(snap);
    free(lw);
    return it;
}

/* Soft value: from V = J*, the scaled linear solve when p->linear, then Gauss-Seidel sweeps in log space
 * (alternating increasing / decreasing J* order; order[0] is the goal) until a sweep changes nothing by more
 * than tol or divergence is proven. After a converged linear solve one log-space sweep confirms it. */
static int grid_value_sweeps(GridSoft *p, const int64_t *order, int64_t M, const uint8_t *mask, const int32_t *nb,
                             const int64_t *off)
{
    const int64_t N = p->H * p->W;
    const int K = p->K;
    const double T = p->T;
    double *V = p->value, q[8];
    p->diverged = 0;
    int64_t it = 0;
    if (p->linear) {
        it = grid_value_linear(p, order, M, nb, off);
        if (it < 0) return ERR_NOMEM;
        if (p->diverged || it >= p->max_iter) {
            p->iterations = it;
            return OK;
        }
    }
    const int64_t it0 = it;
    double *snap = (double *)malloc((size_t)N * sizeof(double)), *lw = (double *)malloc((size_t)N * sizeof(double));
    if (!snap || !lw) {
        free(snap);
        free(lw);
        return ERR_NOMEM;
    }
    double res = 0.0;
    divergence_step(snap, lw, V, order, M, 0, T);
    while (it < p->max_iter) {
        ++it;
        res = 0.0;
        const int fwd = ((it - it0) & 1);
        for (int64_t j = 1; j < M; ++j) {
            const int64_t u = order[fwd ? j : M - j];
            const double nv = grid_backup(p->costs, V, u, mask[u], off, K, T, q);
            const double d = fabs(nv - V[u]);
            if (d > res) res = d;
            V[u] = nv;
        }
        if (!(res > p->tol)) break; /* also stops on NaN */
        if (divergence_step(snap, lw, V, order, M, it - it0, T)) {
            p->diverged = 1;
            break;
        }
    }
    free(snap);
    free(lw);
    p->iterations = it;
    p->residual = res;
    return OK;
}

/* Expected visits: D(s) = d0(s) + sum_{u -> s, u != goal} D(u) pi(s | u), swept in decreasing J* order first,
 * in position order (see pos_sweep) with Pin[j K + k] = pi(order[j] | its neighbour k). */
static int grid_visits(GridSoft *p, const int64_t *order, int64_t M, const int32_t *nb, const double *P)
{
    const int64_t N = p->H * p->W;
    const int K = p->K;
    double *Pin = (double *)malloc((size_t)(M * K) * sizeof(double)), *b = (double *)malloc((size_t)M * sizeof(double));
    double *x = (double *)malloc((size_t)(M + 1) * sizeof(double));
    if (!Pin || !b || !x) {
        free(Pin);
        free(b);
        free(x);
        return ERR_NOMEM;
    }
    for (int64_t j = 0; j < M; ++j) {
        for (int k = 0; k < K; ++k) {
            const int32_t i = nb[j * K + k];
            Pin[j * K + k] = (i < M && i > 0) ? P[order[i] * K + OPP[k]] : 0.0; /* position 0: the goal */
        }
        const int64_t s = order[j];
        b[j] = p->d0 ? p->d0[s] : (s == p->start ? 1.0 : 0.0);
        x[j] = 0.0;
    }
    x[M] = 0.0;
    double *D = p->visits;
    const double mass = start_mass(p->d0, p->start, N, D);
    const int act = p->linear == 2;
    int full = !act;
    ActiveBlocks ab = {0};
    if (act && active_init(&ab, nb, 0, M, K, p->tol * mass / ACTIVE_SLACK)) {
        free(Pin);
        free(b);
        free(x);
        return ERR_NOMEM;
    }
    int64_t it = 0;
    double res = 0.0, xmax;
    while (it < p->max_iter) {
        ++it;
        res = act ? active_sweep(&ab, Pin, nb, b, x, 0, M, K, !(it & 1), 0, full, &xmax)
                  : pos_sweep_k(Pin, nb, b, x, 0, M, K, p->linear, !(it & 1), 0, &xmax);
        if (!(res > p->tol * mass)) {
            if (full) break;
            full = 1; /* converged on the active blocks: confirmed by a sweep over all of them */
            continue;
        }
        full = !act;
    }
    if (act) active_free(&ab);
    for (int64_t j = 0; j < M; ++j) D[order[j]] = x[j];
    p->visit_iterations = it;
    p->visit_residual = res / mass;
    free(Pin);
    free(b);
    free(x);
    return OK;
}

static int grid_soft_run(GridSoft *p)
{
    const int64_t H = p->H, W = p->W, N = H * W;
    const int K = p->K;
    int status = ERR_NOMEM;
    double *V = p->value, *P = NULL;
    int32_t *nb = NULL;
    uint8_t *mask = NULL;
    int64_t *order = (int64_t *)malloc((size_t)N * sizeof(int64_t));
    int64_t M = 0, off[8];
    if (!order || grid_dijkstra(p, order, &M)) goto out;
    memcpy(V, p->hard, (size_t)N * sizeof(double));
    grid_offsets(W, off);
    mask = grid_mask(p->hard, H, W, K);
    nb = mask ? position_graph(order, M, N, mask, off, K) : NULL;
    if (!nb || grid_value_sweeps(p, order, M, mask, nb, off)) goto out;
    status = OK;
    if (!p->visits || p->diverged) {
        /* No finite visitation exists when the path sum diverges. */
        fill_nan(p->visits, N);
        fill_nan(p->grad, N);
        fill_nan(p->policy, N * K);
        goto out;
    }
    P = p->policy ? p->policy : (double *)malloc((size_t)N * K * sizeof(double));
    if (!P) {
        status = ERR_NOMEM;
        goto out;
    }
    grid_policy_fill(p->costs, V, mask, H, W, K, p->T, p->goal, P);
    if (grid_visits(p, order, M, nb, P)) {
        status = ERR_NOMEM;
        goto out;
    }
    const double *D = p->visits;
    /* dV / dcosts: each expected traversal of (u, v) gives step_length / 2 to both cells. */
    if (p->grad) {
        double *G = p->grad;
        for (int64_t i = 0; i < N; ++i) G[i] = 0.0;
        for (int64_t j = 1; j < M; ++j) {
            const int64_t u = order[j];
            const double du = D[u];
            if (du == 0.0) continue;
            for (int k = 0; k < K; ++k) {
                const double pk = P[u * K + k];
                if (!(pk > 0)) continue;
                const double n = du * pk * LEN[k] * 0.5;
                G[u] += n;
                G[u + off[k]] += n;
            }
        }
    }
out:
    if (P != p->policy) free(P);
    free(nb);
    free(mask);
    free(order);
    return status;
}

/* ------------------------------------------------------------------ buffer helpers */

static int get_buffer(PyObject *obj, Py_buffer *view, int64_t n, int writable, int is_int, const char *what)
{
    int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
    if (PyObject_GetBuffer(obj, view, flags) < 0) return -1;
    const char *fmt = view->format ? view->format : "B";
    if (*fmt == '<' || *fmt == '=' || *fmt == '@') ++fmt;
    int ok = is_int ? (strcmp(fmt, "q") == 0 || strcmp(fmt, "l") == 0) : strcmp(fmt, "d") == 0;
    if (!ok || view->itemsize != 8 || view->len != n * 8) {
        PyBuffer_Release(view);
        PyErr_Format(PyExc_ValueError, "%s must be a C-contiguous %s buffer of %lld items", what,
                     is_int ? "int64" : "float64", (long long)n);
        return -1;
    }
    return 0;
}

/* The buffers of one problem (up to 9); `held` flags which are acquired. */
typedef struct {
    Py_buffer b[9];
    int held[9];
} Buffers;

static void buffers_release(Buffers *bs)
{
    for (int i = 0; i < 9; ++i)
        if (bs->held[i]) PyBuffer_Release(&bs->b[i]);
    memset(bs->held, 0, sizeof(bs->held));
}

/* Acquires `obj` (see get_buffer) into slot `slot`; None gives *ptr = NULL. 0, or -1 with the exception set. */
static int buffers_acquire(Buffers *bs, int slot, PyObject *obj, int64_t n, int writable, int is_int,
                           const char *what, void **ptr)
{
    *ptr = NULL;
    if (obj == Py_None) return 0;
    if (get_buffer(obj, &bs->b[slot], n, writable, is_int, what) < 0) return -1;
    bs->held[slot] = 1;
    *ptr = bs->b[slot].buf;
    return 0;
}

typedef struct {
    Buffers bufs;
    GridSoft args;
} GridProblem;

static void grid_problem_release(GridProblem *gp) { buffers_release(&gp->bufs); }

static int acquire_opt(GridProblem *gp, int slot, PyObject *obj, int64_t n, int writable, const char *what,
                       double **ptr)
{
    void *buf;
    const int r = buffers_acquire(&gp->bufs, slot, obj, n, writable, 0, what, &buf);
    *ptr = (double *)buf;
    return r;
}

/* problem = (costs, H, W, goal, K, T, tol, max_iter, start, d0|None, value, hard, visits|None, grad|None,
 *            policy|None[, linear]) */
static int grid_problem_acquire(PyObject *tuple, GridProblem *gp)
{
    memset(gp, 0, sizeof(*gp));
    PyObject *costs_o, *d0_o, *value_o, *hard_o, *visits_o, *grad_o, *policy_o;
    long long H, W, goal, max_iter, start;
    int K, linear = 0;
    double T, tol;
    if (!PyTuple_Check(tuple)) {
        PyErr_SetString(PyExc_TypeError, "problem must be a tuple");
        return -1;
    }
    if (!PyArg_ParseTuple(tuple, "OLLLiddLLOOOOOO|i", &costs_o, &H, &W, &goal, &K, &T, &tol, &max_iter, &start,
                          &d0_o, &value_o, &hard_o, &visits_o, &grad_o, &policy_o, &linear))
        return -1;
    if (K != 4 && K != 8) {
        PyErr_SetString(PyExc_ValueError, "connectivity must be 4 or 8");
        return -1;
    }
    if (linear < 0 || linear > 2) {
        PyErr_SetString(PyExc_ValueError, "linear must be 0, 1 or 2");
        return -1;
    }
    const int64_t N = (int64_t)H * W;
    GridSoft *a = &gp->args;
    double *costs = NULL, *d0 = NULL;
    if (acquire_opt(gp, 0, costs_o, N, 0, "costs", &costs) < 0 || !costs) goto fail;
    if (acquire_opt(gp, 1, d0_o, N, 0, "start distribution", &d0) < 0) goto fail;
    if (acquire_opt(gp, 2, value_o, N, 1, "value", &a->value) < 0 || !a->value) goto fail;
    if (acquire_opt(gp, 3, hard_o, N, 1, "hard", &a->hard) < 0 || !a->hard) goto fail;
    if (acquire_opt(gp, 4, visits_o, N, 1, "visits", &a->visits) < 0) goto fail;
    if (acquire_opt(gp, 5, grad_o, N, 1, "grad", &a->grad) < 0) goto fail;
    if (acquire_opt(gp, 6, policy_o, N * K, 1, "policy", &a->policy) < 0) goto fail;
    a->costs = costs;
    a->d0 = d0;
    a->H = H;
    a->W = W;
    a->goal = goal;
    a->start = start;
    a->K = K;
    a->T = T;
    a->tol = tol;
    a->max_iter = max_iter;
    a->linear = linear;
    return 0;
fail:
    if (!PyErr_Occurred()) PyErr_SetString(PyExc_TypeError, "costs, value and hard buffers are required");
    grid_problem_release(gp);
    return -1;
}

static PyObject *grid_problem_result(const GridSoft *a)
{
    return Py_BuildValue("(LdLdi)", (long long)a->iterations, a->residual, (long long)a->visit_iterations,
                         a->visit_residual, a->diverged);
}

PyDoc_STRVAR(grid_soft_doc,
             "grid_soft(problem) -> (iterations, residual, visit_iterations, visit_residual, diverged)\n\n"
             "problem = (costs, H, W, goal, K, T, tol, max_iter, start, d0|None, value, hard, visits|None,\n"
             "           grad|None, policy|None[, linear]); outputs are written into the given float64 buffers;\n"
             "linear (default 0) 1 solves the scaled linear system before the log-space sweeps, 2 the same\n"
             "with an active set of blocks.");

static PyObject *py_grid_soft(PyObject *self, PyObject *arg)
{
    (void)self;
    GridProblem gp;
    if (grid_problem_acquire(arg, &gp) < 0) return NULL;
    int status;
    Py_BEGIN_ALLOW_THREADS;
    status = grid_soft_run(&gp.args);
    Py_END_ALLOW_THREADS;
    grid_problem_release(&gp);
    if (status == ERR_NOMEM) return PyErr_NoMemory();
    return grid_problem_result(&gp.args);
}

/* ------------------------------------------------------------------ grid_soft_batch */

typedef struct {
    GridProblem *problems;
    int *status;
    WorkQueue queue;
} BatchQueue;

static void *batch_worker(void *arg)
{
    BatchQueue *q = (BatchQueue *)arg;
    Py_ssize_t i;
    while ((i = queue_take(&q->queue)) >= 0) q->status[i] = grid_soft_run(&q->problems[i].args);
    return NULL;
}

PyDoc_STRVAR(grid_soft_batch_doc,
             "grid_soft_batch(problems, threads) -> list of (iterations, residual, visit_iterations,\n"
             "visit_residual, diverged)\n\nSolves every problem tuple (see grid_soft) on `threads` threads, GIL released.");

static PyObject *py_grid_soft_batch(PyObject *self, PyObject *args)
{
    (void)self;
    int threads;
    Py_ssize_t n;
    PyObject *seq = batch_problems(args, &threads, &n);
    if (!seq) return NULL;
    GridProblem *problems = (GridProblem *)batch_calloc(n, sizeof(GridProblem));
    int *status = (int *)batch_calloc(n, sizeof(int));
    PyObject *result = NULL;
    Py_ssize_t acquired = 0;
    if (!problems || !status) {
        PyErr_NoMemory();
        goto done;
    }
    for (; acquired < n; ++acquired)
        if (grid_problem_acquire(PySequence_Fast_GET_ITEM(seq, acquired), &problems[acquired]) < 0) goto done;

    BatchQueue q = {problems, status, WORK_QUEUE_INIT(n)};
    Py_BEGIN_ALLOW_THREADS;
    run_workers(batch_worker, &q, threads, n);
    Py_END_ALLOW_THREADS;
    pthread_mutex_destroy(&q.queue.lock);

    for (Py_ssize_t i = 0; i < n; ++i)
        if (status[i] == ERR_NOMEM) {
            PyErr_NoMemory();
            goto done;
        }
    result = PyList_New(n);
    if (!result) goto done;
    for (Py_ssize_t i = 0; i < n; ++i) {
        PyObject *item = grid_problem_result(&problems[i].args);
        if (!item) {
            Py_CLEAR(result);
            break;
        }
        PyList_SET_ITEM(result, i, item);
    }
done:
    for (Py_ssize_t i = 0; i < acquired; ++i) grid_problem_release(&problems[i]);
    free(problems);
    free(status);
    Py_DECREF(seq);
    return result;
}

/* ------------------------------------------------------------------ grid_policy, grid_sample */

PyDoc_STRVAR(grid_policy_doc, "grid_policy(costs, value, H, W, K, T, goal, out): writes the (N, K) Gibbs policy.");

static PyObject *py_grid_policy(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *costs_o, *value_o, *out_o;
    long long H, W, goal;
    int K;
    double T;
    if (!PyArg_ParseTuple(args, "OOLLidLO", &costs_o, &value_o, &H, &W, &K, &T, &goal, &out_o)) return NULL;
    if (K != 4 && K != 8) return PyErr_Format(PyExc_ValueError, "connectivity must be 4 or 8");
    const int64_t N = (int64_t)H * W;
    Py_buffer cb, vb, ob;
    if (get_buffer(costs_o, &cb, N, 0, 0, "costs") < 0) return NULL;
    if (get_buffer(value_o, &vb, N, 0, 0, "value") < 0) {
        PyBuffer_Release(&cb);
        return NULL;
    }
    if (get_buffer(out_o, &ob, N * K, 1, 0, "out") < 0) {
        PyBuffer_Release(&cb);
        PyBuffer_Release(&vb);
        return NULL;
    }
    uint8_t *mask;
    Py_BEGIN_ALLOW_THREADS;
    mask = grid_mask((const double *)vb.buf, H, W, K);
    if (mask)
        grid_policy_fill((const double *)cb.buf, (const double *)vb.buf, mask, H, W, K, T, goal, (double *)ob.buf);
    free(mask);
    Py_END_ALLOW_THREADS;
    PyBuffer_Release(&cb);
    PyBuffer_Release(&vb);
    PyBuffer_Release(&ob);
    if (!mask) return PyErr_NoMemory();
    Py_RETURN_NONE;
}

/* Sample n walks of the Gibbs policy from `start` until the goal or max_length cells. Returns the flat cell
 * indices of all walks concatenated and the length of each. */
static int grid_sample_run(const double *costs, const double *V, int64_t H, int64_t W, int K, double T,
                           int64_t goal, int64_t start, int64_t n, int64_t max_length, uint64_t seed,
                           I64Buf *cells, int64_t *lengths)
{
    uint64_t state = seed;
    double q[8], w[8];
    int64_t off[8];
    grid_offsets(W, off);
    uint8_t *mask = grid_mask(V, H, W, K);
    if (!mask) return ERR_NOMEM;
    for (int64_t i = 0; i < n; ++i) {
        int64_t u = start, len = 1;
        if (buf_push(cells, u)) goto nomem;
        while (u != goal && len < max_length) {
            const double vu = grid_backup(costs, V, u, mask[u], off, K, T, q);
            double s = 0.0;
            for (int k = 0; k < K; ++k) {
                w[k] = q[k] < INFINITY ? exp(-(q[k] - vu) / T) : 0.0;
                s += w[k];
            }
            double x = uniform01(&state) * s;
            int pick = -1;
            for (int k = 0; k < K; ++k) {
                if (w[k] <= 0) continue;
                pick = k;
                if (x < w[k]) break;
                x -= w[k];
            }
            if (pick < 0) break; /* no successor (cannot happen for a reachable cell) */
            u += off[pick];
            if (buf_push(cells, u)) goto nomem;
            ++len;
        }
        lengths[i] = len;
    }
    free(mask);
    return OK;
nomem:
    free(mask);
    return ERR_NOMEM;
}

static PyObject *sample_result(int status, I64Buf *cells, int64_t *lengths, int64_t n)
{
    PyObject *res = NULL;
    if (status == ERR_NOMEM) {
        PyErr_NoMemory();
    } else {
        res = Py_BuildValue("(y#y#)", (const char *)cells->a, (Py_ssize_t)(cells->n * sizeof(int64_t)),
                            (const char *)lengths, (Py_ssize_t)(n * (int64_t)sizeof(int64_t)));
    }
    free(cells->a);
    free(lengths);
    return res;
}

PyDoc_STRVAR(grid_sample_doc,
             "grid_sample(costs, value, H, W, K, T, goal, start, n, max_length, seed) -> (cells, lengths)\n\n"
             "Both are bytes of int64: the flat cells of all walks concatenated, and each walk's length.");

static PyObject *py_grid_sample(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *costs_o, *value_o;
    long long H, W, goal, start, n, max_length;
    unsigned long long seed;
    int K;
    double T;
    if (!PyArg_ParseTuple(args, "OOLLidLLLLK", &costs_o, &value_o, &H, &W, &K, &T, &goal, &start, &n,
                          &max_length, &seed))
        return NULL;
    if (K != 4 && K != 8) return PyErr_Format(PyExc_ValueError, "connectivity must be 4 or 8");
    const int64_t N = (int64_t)H * W;
    Py_buffer cb, vb;
    if (get_buffer(costs_o, &cb, N, 0, 0, "costs") < 0) return NULL;
    if (get_buffer(value_o, &vb, N, 0, 0, "value") < 0) {
        PyBuffer_Release(&cb);
        return NULL;
    }
    I64Buf cells = {NULL, 0, 0};
    int64_t *lengths = (int64_t *)malloc((size_t)(n > 0 ? n : 1) * sizeof(int64_t));
    int status = ERR_NOMEM;
    Py_BEGIN_ALLOW_THREADS;
    if (lengths)
        status = grid_sample_run((const double *)cb.buf, (const double *)vb.buf, H, W, K, T, goal, start, n,
                                 max_length, (uint64_t)seed, &cells, lengths);
    Py_END_ALLOW_THREADS;
    PyBuffer_Release(&cb);
    PyBuffer_Release(&vb);
    return sample_result(status, &cells, lengths, n);
}

/* ------------------------------------------------------------------ graph kernels (CSR) */

typedef struct {
    int64_t n, goal, start; /* start < 0: use d0 */
    const int64_t *indptr, *indices;
    const double *w, *d0;
    double T, tol;
    int64_t max_iter;
    double *value, *hard, *visits, *edge_visits, *policy; /* policy: (E,) per edge */
    int64_t iterations, visit_iterations;
    double residual, visit_residual;
    int diverged;
} GraphSoft;

/* Soft backup of node u over its out-edges. */
static inline double graph_backup(const GraphSoft *a, const double *V, int64_t u)
{
    double m = INFINITY;
    for (int64_t e = a->indptr[u]; e < a->indptr[u + 1]; ++e) {
        const double q = a->w[e] + V[a->indices[e]];
        if (q < m) m = q;
    }
    if (!(m < INFINITY)) return INFINITY;
    double s = 0.0;
    for (int64_t e = a->indptr[u]; e < a->indptr[u + 1]; ++e) {
        const double x = (a->w[e] + V[a->indices[e]] - m) / a->T;
        if (x <= CUTOFF) s += exp(-x);
    }
    return m - a->T * log(s);
}

static void graph_policy_fill(const GraphSoft *a, const double *V, double *P)
{
    for (int64_t u = 0; u < a->n; ++u) {
        const int64_t e0 = a->indptr[u], e1 = a->indptr[u + 1];
        for (int64_t e = e0; e < e1; ++e) P[e] = 0.0;
        if (u == a->goal || !(V[u] < INFINITY)) continue;
        const double vu = graph_backup(a, V, u);
        double s = 0.0;
        for (int64_t e = e0; e < e1; ++e) {
            const double vv = V[a->indices[e]];
            if (vv < INFINITY) {
                P[e] = exp(-(a->w[e] + vv - vu) / a->T);
                s += P[e];
            }
        }
        if (s > 0)
            for (int64_t e = e0; e < e1; ++e) P[e] /= s;
    }
}

static int graph_soft_run(GraphSoft *a)
{
    const int64_t n = a->n, E = a->indptr[n];
    int status = ERR_NOMEM;
    int64_t *rptr = (int64_t *)calloc((size_t)(n + 1), sizeof(int64_t));
    int64_t *rsrc = (int64_t *)malloc((size_t)(E > 0 ? E : 1) * sizeof(int64_t));
    int64_t *reid = (int64_t *)malloc((size_t)(E > 0 ? E : 1) * sizeof(int64_t));
    int64_t *order = (int64_t *)malloc((size_t)n * sizeof(int64_t));
    uint8_t *done = (uint8_t *)calloc((size_t)n, 1);
    double *Pown = NULL, *snap = NULL, *lw = NULL;
    Heap heap = {NULL, 0, 0};
    if (!rptr || !rsrc || !reid || !order || !done) goto out;

    /* Reverse CSR: in-edges of every node (source node and edge id). */
    for (int64_t e = 0; e < E; ++e) ++rptr[a->indices[e] + 1];
    for (int64_t v = 0; v < n; ++v) rptr[v + 1] += rptr[v];
    {
        int64_t *fill = order; /* borrowed as a cursor array before the Dijkstra */
        memcpy(fill, rptr, (size_t)n * sizeof(int64_t));
        for (int64_t u = 0; u < n; ++u)
            for (int64_t e = a->indptr[u]; e < a->indptr[u + 1]; ++e) {
                const int64_t k = fill[a->indices[e]]++;
                rsrc[k] = u;
                reid[k] = e;
            }
    }

    /* Dijkstra from the goal over the reversed edges: the hard cost-to-go. */
    double *g = a->hard;
    for (int64_t i = 0; i < n; ++i) g[i] = INFINITY;
    g[a->goal] = 0.0;
    int64_t M = 0;
    if (heap_push(&heap, 0.0, a->goal)) goto out;
    while (heap.n > 0) {
        HeapItem top = heap_pop(&heap);
        const int64_t v = top.idx;
        if (done[v]) continue;
        done[v] = 1;
        order[M++] = v;
        for (int64_t k = rptr[v]; k < rptr[v + 1]; ++k) {
            const int64_t u = rsrc[k];
            if (done[u]) continue;
            const double gu = g[v] + a->w[reid[k]];
            if (gu < g[u]) {
                g[u] = gu;
                if (heap_push(&heap, gu, u)) goto out;
            }
        }
    }

    double *V = a->value;
    memcpy(V, g, (size_t)n * sizeof(double));
    snap = (double *)malloc((size_t)(n > 0 ? n : 1) * sizeof(double));
    lw = (double *)malloc((size_t)(n > 0 ? n : 1) * sizeof(double));
    if (!snap || !lw) goto out;
    double res = 0.0;
    int64_t it = 0;
    a->diverged = 0;
    divergence_step(snap, lw, V, order, M, 0, a->T);
    while (it < a->max_iter) {
        ++it;
        res = 0.0;
        const int fwd = (it & 1);
        for (int64_t j = 1; j < M; ++j) {
            const int64_t u = order[fwd ? j : M - j];
            const double nv = graph_backup(a, V, u);
            const double d = fabs(nv - V[u]);
            if (d > res) res = d;
            V[u] = nv;
        }
        if (!(res > a->tol)) break;
        if (divergence_step(snap, lw, V, order, M, it, a->T)) {
            a->diverged = 1;
            break;
        }
    }
    a->iterations = it;
    a->residual = res;

    if (a->diverged) {
        fill_nan(a->visits, n);
        fill_nan(a->edge_visits, E);
        fill_nan(a->policy, E);
    } else if (a->visits) {
        double *P = a->policy;
        if (!P) P = Pown = (double *)malloc((size_t)(E > 0 ? E : 1) * sizeof(double));
        if (!P) goto out;
        graph_policy_fill(a, V, P);
        double *D = a->visits;
        const double mass = start_mass(a->d0, a->start, n, D);
        it = 0;
        res = 0.0;
        while (it < a->max_iter) {
            ++it;
            res = 0.0;
            const int bwd = (it & 1);
            for (int64_t j = 0; j < M; ++j) {
                const int64_t v = order[bwd ? M - 1 - j : j];
                double acc = a->d0 ? a->d0[v] : (v == a->start ? 1.0 : 0.0);
                for (int64_t k = rptr[v]; k < rptr[v + 1]; ++k) {
                    const int64_t u = rsrc[k];
                    if (u == a->goal) continue;
                    const double pe = P[reid[k]];
                    if (pe > 0) acc += D[u] * pe;
                }
                const double d = fabs(acc - D[v]);
                if (d > res) res = d;
                D[v] = acc;
            }
            if (!(res > a->tol * mass)) break;
        }
        a->visit_iterations = it;
        a->visit_residual = res / mass;
        if (a->edge_visits) {
            for (int64_t u = 0; u < n; ++u)
                for (int64_t e = a->indptr[u]; e < a->indptr[u + 1]; ++e)
                    a->edge_visits[e] = (u == a->goal) ? 0.0 : D[u] * P[e];
        }
    }
    status = OK;
out:
    free(heap.a);
    free(rptr);
    free(rsrc);
    free(reid);
    free(order);
    free(done);
    free(Pown);
    free(snap);
    free(lw);
    return status;
}

typedef struct {
    Buffers bufs;
    GraphSoft args;
} GraphProblem;

static void graph_problem_release(GraphProblem *gp) { buffers_release(&gp->bufs); }

static int graph_acquire(GraphProblem *gp, int slot, PyObject *obj, int64_t n, int writable, int is_int,
                         const char *what, void **ptr)
{
    return buffers_acquire(&gp->bufs, slot, obj, n, writable, is_int, what, ptr);
}

/* graph_policy's and graph_sample's inputs: the CSR graph (slots 0-2, into gp->args) and the value (slot 3,
 * *value); 0, or -1 with the exception set when one is None or not a buffer of its size. */
static int graph_acquire_field(GraphProblem *gp, PyObject *ip_o, PyObject *ix_o, PyObject *w_o, PyObject *value_o,
                               int64_t n, void **value)
{
    GraphSoft *a = &gp->args;
    void *ptr;
    if (graph_acquire(gp, 0, ip_o, n + 1, 0, 1, "indptr", &ptr) < 0 || !ptr) return -1;
    a->indptr = (const int64_t *)ptr;
    const int64_t E = a->indptr[n];
    if (graph_acquire(gp, 1, ix_o, E, 0, 1, "indices", &ptr) < 0 || !ptr) return -1;
    a->indices = (const int64_t *)ptr;
    if (graph_acquire(gp, 2, w_o, E, 0, 0, "weights", &ptr) < 0 || !ptr) return -1;
    a->w = (const double *)ptr;
    if (graph_acquire(gp, 3, value_o, n, 0, 0, "value", value) < 0 || !*value) return -1;
    return 0;
}

PyDoc_STRVAR(graph_soft_doc,
             "graph_soft(indptr, indices, weights, n, goal, T, tol, max_iter, start, d0|None, value, hard,\n"
             "           visits|None, edge_visits|None, policy|None)\n"
             "  -> (iterations, residual, visit_iterations, visit_residual, diverged)");

static PyObject *py_graph_soft(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *ip_o, *ix_o, *w_o, *d0_o, *value_o, *hard_o, *visits_o, *ev_o, *pol_o;
    long long n, goal, max_iter, start;
    double T, tol;
    if (!PyArg_ParseTuple(args, "OOOLLddLLOOOOOO", &ip_o, &ix_o, &w_o, &n, &goal, &T, &tol, &max_iter, &start,
                          &d0_o, &value_o, &hard_o, &visits_o, &ev_o, &pol_o))
        return NULL;
    GraphProblem gp;
    memset(&gp, 0, sizeof(gp));
    GraphSoft *a = &gp.args;
    void *ptr;
    if (graph_acquire(&gp, 0, ip_o, n + 1, 0, 1, "indptr", &ptr) < 0) return NULL;
    a->indptr = (const int64_t *)ptr;
    const int64_t E = a->indptr ? a->indptr[n] : 0;
    if (graph_acquire(&gp, 1, ix_o, E, 0, 1, "indices", &ptr) < 0) goto fail;
    a->indices = (const int64_t *)ptr;
    if (graph_acquire(&gp, 2, w_o, E, 0, 0, "weights", &ptr) < 0) goto fail;
    a->w = (const double *)ptr;
    if (graph_acquire(&gp, 3, d0_o, n, 0, 0, "start distribution", &ptr) < 0) goto fail;
    a->d0 = (const double *)ptr;
    if (graph_acquire(&gp, 4, value_o, n, 1, 0, "value", &ptr) < 0) goto fail;
    a->value = (double *)ptr;
    if (graph_acquire(&gp, 5, hard_o, n, 1, 0, "hard", &ptr) < 0) goto fail;
    a->hard = (double *)ptr;
    if (graph_acquire(&gp, 6, visits_o, n, 1, 0, "visits", &ptr) < 0) goto fail;
    a->visits = (double *)ptr;
    if (graph_acquire(&gp, 7, ev_o, E, 1, 0, "edge_visits", &ptr) < 0) goto fail;
    a->edge_visits = (double *)ptr;
    if (graph_acquire(&gp, 8, pol_o, E, 1, 0, "policy", &ptr) < 0) goto fail;
    a->policy = (double *)ptr;
    if (!a->indptr || !a->indices || !a->w || !a->value || !a->hard) {
        PyErr_SetString(PyExc_TypeError, "indptr, indices, weights, value and hard buffers are required");
        goto fail;
    }
    a->n = n;
    a->goal = goal;
    a->start = start;
    a->T = T;
    a->tol = tol;
    a->max_iter = max_iter;
    int status;
    Py_BEGIN_ALLOW_THREADS;
    status = graph_soft_run(a);
    Py_END_ALLOW_THREADS;
    graph_problem_release(&gp);
    if (status == ERR_NOMEM) return PyErr_NoMemory();
    return Py_BuildValue("(LdLdi)", (long long)a->iterations, a->residual, (long long)a->visit_iterations,
                         a->visit_residual, a->diverged);
fail:
    graph_problem_release(&gp);
    return NULL;
}

PyDoc_STRVAR(graph_policy_doc,
             "graph_policy(indptr, indices, weights, n, goal, T, value, out): writes the (E,) Gibbs policy.");

static PyObject *py_graph_policy(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *ip_o, *ix_o, *w_o, *value_o, *out_o;
    long long n, goal;
    double T;
    if (!PyArg_ParseTuple(args, "OOOLLdOO", &ip_o, &ix_o, &w_o, &n, &goal, &T, &value_o, &out_o)) return NULL;
    GraphProblem gp;
    memset(&gp, 0, sizeof(gp));
    GraphSoft *a = &gp.args;
    void *vptr, *optr;
    PyObject *res = NULL;
    if (graph_acquire_field(&gp, ip_o, ix_o, w_o, value_o, n, &vptr) < 0) goto done;
    if (graph_acquire(&gp, 4, out_o, a->indptr[n], 1, 0, "out", &optr) < 0 || !optr) goto done;
    a->n = n;
    a->goal = goal;
    a->T = T;
    Py_BEGIN_ALLOW_THREADS;
    graph_policy_fill(a, (const double *)vptr, (double *)optr);
    Py_END_ALLOW_THREADS;
    res = Py_None;
    Py_INCREF(res);
done:
    if (!res && !PyErr_Occurred()) PyErr_SetString(PyExc_TypeError, "graph_policy: a required buffer is None");
    graph_problem_release(&gp);
    return res;
}

static int graph_sample_run(const GraphSoft *a, const double *V, int64_t n_walks, int64_t max_length,
                            uint64_t seed, I64Buf *nodes, int64_t *lengths)
{
    uint64_t state = seed;
    for (int64_t i = 0; i < n_walks; ++i) {
        int64_t u = a->start, len = 1;
        if (buf_push(nodes, u)) return ERR_NOMEM;
        while (u != a->goal && len < max_length) {
            const double vu = graph_backup(a, V, u);
            const int64_t e0 = a->indptr[u], e1 = a->indptr[u + 1];
            double s = 0.0;
            for (int64_t e = e0; e < e1; ++e) {
                const double vv = V[a->indices[e]];
                if (vv < INFINITY) s += exp(-(a->w[e] + vv - vu) / a->T);
            }
            double x = uniform01(&state) * s;
            int64_t pick = -1;
            for (int64_t e = e0; e < e1; ++e) {
                const double vv = V[a->indices[e]];
                if (!(vv < INFINITY)) continue;
                const double we = exp(-(a->w[e] + vv - vu) / a->T);
                if (!(we > 0)) continue;
                pick = e;
                if (x < we) break;
                x -= we;
            }
            if (pick < 0) break;
            u = a->indices[pick];
            if (buf_push(nodes, u)) return ERR_NOMEM;
            ++len;
        }
        lengths[i] = len;
    }
    return OK;
}

PyDoc_STRVAR(graph_sample_doc,
             "graph_sample(indptr, indices, weights, n, goal, T, value, start, n_walks, max_length, seed)\n"
             "  -> (nodes, lengths) as bytes of int64");

static PyObject *py_graph_sample(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *ip_o, *ix_o, *w_o, *value_o;
    long long n, goal, start, n_walks, max_length;
    unsigned long long seed;
    double T;
    if (!PyArg_ParseTuple(args, "OOOLLdOLLLK", &ip_o, &ix_o, &w_o, &n, &goal, &T, &value_o, &start, &n_walks,
                          &max_length, &seed))
        return NULL;
    GraphProblem gp;
    memset(&gp, 0, sizeof(gp));
    GraphSoft *a = &gp.args;
    void *vptr;
    PyObject *res = NULL;
    if (graph_acquire_field(&gp, ip_o, ix_o, w_o, value_o, n, &vptr) < 0) goto done;
    a->n = n;
    a->goal = goal;
    a->start = start;
    a->T = T;
    {
        I64Buf nodes = {NULL, 0, 0};
        int64_t *lengths = (int64_t *)malloc((size_t)(n_walks > 0 ? n_walks : 1) * sizeof(int64_t));
        int status = ERR_NOMEM;
        Py_BEGIN_ALLOW_THREADS;
        if (lengths) status = graph_sample_run(a, (const double *)vptr, n_walks, max_length, seed, &nodes, lengths);
        Py_END_ALLOW_THREADS;
        res = sample_result(status, &nodes, lengths, n_walks);
    }
done:
    if (!res && !PyErr_Occurred()) PyErr_SetString(PyExc_TypeError, "graph_sample: a required buffer is None");
    graph_problem_release(&gp);
    return res;
}

/* ------------------------------------------------------------------ module */

static PyMethodDef methods[] = {
    {"grid_soft", py_grid_soft, METH_O, grid_soft_doc},
    {"grid_soft_batch", py_grid_soft_batch, METH_VARARGS, grid_soft_batch_doc},
    {"grid_policy", py_grid_policy, METH_VARARGS, grid_policy_doc},
    {"grid_sample", py_grid_sample, METH_VARARGS, grid_sample_doc},
    {"graph_soft", py_graph_soft, METH_VARARGS, graph_soft_doc},
    {"graph_policy", py_graph_policy, METH_VARARGS, graph_policy_doc},
    {"graph_sample", py_graph_sample, METH_VARARGS, graph_sample_doc},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_soft", "Compiled soft (MaxEnt) planning kernels.",
                                    -1, methods, NULL, NULL, NULL, NULL};

PyMODINIT_FUNC PyInit__soft(void) { return PyModule_Create(&module); }
