/*
 * learch_torch.chomp._clearance: the dense check's clearance compiled (thesis 10.3.2's success test).
 *
 * Private module: learch_torch/chomp/fast_clearance.py builds the model from the robot (its pytorch-kinematics
 * chain's per-frame transforms and joint axes) and the scene's boxes, validates the inputs and is the API.
 * For each configuration q: forward kinematics of the serial chain, T_f = T_{f-1} offset_f Rot(axis_f, q_j);
 * the body's spheres and capsules in world coordinates; the smallest signed clearance of every sphere
 * (box signed distance of its centre minus its radius) and every capsule (the exact minimum of the box's signed
 * distance along its segment, minus its radius) to every box. Capsule-box distances are in closed form, the
 * candidates of segment_box_distance in scene.py. A (capsule, box) pair is solved only where a lower bound of
 * its distance (the distance at the segment's midpoint less half its length, or the gap between the segment's
 * bounding box and the box) could beat the smallest clearance already seen: the skip is exact.
 *
 * Arrays arrive through the buffer protocol (C-contiguous float64 / int64), so no NumPy headers are needed.
 * clearance() releases the GIL and splits a batch over a pool of threads (_batch.h).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#if defined(__GNUC__) /* the batch helpers this module does not call */
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-function"
#endif
#include "../planning/_batch.h"
#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif

#define MODEL_CAPSULE "learch_torch.chomp._clearance.Model"
#define BLOCK 8 /* configurations a worker takes at a time */

/* The body model and the boxes, copied into one allocation. Frames are 3 x 4 (rotation | translation),
 * row-major; `offset` is T_parent_frame at q = 0, `joint` the joint index turning the frame or -1. */
typedef struct {
    int F, m, S, C, K;
    double *offset;                                    /* (F, 12) */
    double *axis;                                      /* (F, 3) unit joint axes in frame coordinates */
    int64_t *joint;                                    /* (F,) */
    int64_t *sphere_frame;                             /* (S,) */
    double *sphere_local, *sphere_radius;              /* (S, 3), (S,) */
    int64_t *capsule_frame;                            /* (C,) */
    double *capsule_a, *capsule_b, *capsule_radius;    /* (C, 3), (C, 3), (C,) */
    double *box_center, *box_half, *box_cos, *box_sin; /* (K, 3), (K, 3), (K,), (K,) */
    double *box_lo, *box_hi;                           /* (K, 3) each: the box's world bounding box */
} Model;

/* ------------------------------------------------------------------ geometry */

/* Signed distance of a point in a box's frame to the box of half sides h. */
static inline double box_sdf(double x, double y, double z, const double *h)
{
    const double qx = fabs(x) - h[0], qy = fabs(y) - h[1], qz = fabs(z) - h[2];
    const double ox = qx > 0 ? qx : 0, oy = qy > 0 ? qy : 0, oz = qz > 0 ? qz : 0;
    double inside = qx > qy ? qx : qy;
    if (qz > inside) inside = qz;
    return sqrt(ox * ox + oy * oy + oz * oz) + (inside < 0 ? inside : 0);
}

static inline double clamp01(double t) { return t < 0 ? 0 : (t > 1 ? 1 : t); }

static inline double sdf_along(const double *p, const double *d, const double *h, double t)
{
    return box_sdf(p[0] + t * d[0], p[1] + t * d[1], p[2] + t * d[2], h);
}

/* The minimum of the piecewise-linear inside distance max_j (alpha_j + t beta_j) over the 6 face planes: at an
 * end or where two planes' lines cross (15 pairs), each candidate scored by the exact signed distance. */
static double segment_box_inside(const double *p, const double *d, const double *h, double best)
{
    double alpha[6], beta[6];
    for (int i = 0; i < 3; ++i) {
        alpha[i] = p[i] - h[i];
        alpha[i + 3] = -p[i] - h[i];
        beta[i] = d[i];
        beta[i + 3] = -d[i];
    }
    for (int i = 0; i < 6; ++i)
        for (int j = i + 1; j < 6; ++j) {
            const double slope = beta[i] - beta[j];
            const double t = slope != 0 ? clamp01((alpha[j] - alpha[i]) / slope) : 0.0;
            const double v = sdf_along(p, d, h, t);
            if (v < best) best = v;
        }
    return best;
}

/* Exact minimum over t in [0, 1] of a box's signed distance at p + t d (box frame), as segment_box_distance in
 * scene.py: outside, the squared distance is a quadratic between the values of t where a coordinate crosses a
 * face plane, minimised on each piece; inside, segment_box_inside. */
static double segment_box(const double *p, const double *d, const double *h)
{
    double knots[8] = {0.0, 1.0, 0, 0, 0, 0, 0, 0};
    for (int i = 0; i < 3; ++i) {
        knots[2 + 2 * i] = d[i] != 0 ? clamp01((h[i] - p[i]) / d[i]) : 0.0;
        knots[3 + 2 * i] = d[i] != 0 ? clamp01((-h[i] - p[i]) / d[i]) : 0.0;
    }
    for (int i = 1; i < 8; ++i) { /* insertion sort */
        const double v = knots[i];
        int j = i - 1;
        for (; j >= 0 && knots[j] > v; --j) knots[j + 1] = knots[j];
        knots[j + 1] = v;
    }
    double best = sdf_along(p, d, h, 0.0), end = sdf_along(p, d, h, 1.0);
    if (end < best) best = end;
    for (int k = 0; k < 7; ++k) {
        const double lo = knots[k], hi = knots[k + 1];
        if (!(hi > lo)) continue; /* an empty piece: its point is an end of a neighbour, minimised there */
        const double mid = 0.5 * (lo + hi);
        double uv = 0, vv = 0;
        for (int i = 0; i < 3; ++i) {
            const double x = p[i] + mid * d[i];
            if (fabs(x) > h[i]) {
                const double sg = x > 0 ? 1.0 : -1.0, u = sg * p[i] - h[i], v = sg * d[i];
                uv += u * v;
                vv += v * v;
            }
        }
        double t = vv > 0 ? -uv / vv : mid;
        t = t < lo ? lo : (t > hi ? hi : t);
        const double v = sdf_along(p, d, h, t);
        if (v < best) best = v;
    }
    return best < 0 ? segment_box_inside(p, d, h, best) : best;
}

/* ------------------------------------------------------------------ kinematics and clearance */

/* World frames (F, 12) of configuration q. */
static void forward_kinematics(const Model *M, const double *q, double *T)
{
    for (int f = 0; f < M->F; ++f) {
        const double *O = M->offset + 12 * f;
        double *A = T + 12 * f;
        if (f == 0) {
            memcpy(A, O, 12 * sizeof(double));
        } else {
            const double *P = T + 12 * (f - 1);
            for (int r = 0; r < 3; ++r)
                for (int c = 0; c < 4; ++c)
                    A[4 * r + c] = P[4 * r] * O[c] + P[4 * r + 1] * O[4 + c] + P[4 * r + 2] * O[8 + c] +
                                   (c == 3 ? P[4 * r + 3] : 0.0);
        }
        const int64_t j = M->joint[f];
        if (j < 0) continue;
        const double c = cos(q[j]), s = sin(q[j]), *k = M->axis + 3 * f;
        if (k[0] == 0 && k[1] == 0 && k[2] == 1) { /* about z: two columns turn */
            for (int r = 0; r < 3; ++r) {
                const double a0 = A[4 * r], a1 = A[4 * r + 1];
                A[4 * r] = c * a0 + s * a1;
                A[4 * r + 1] = c * a1 - s * a0;
            }
            continue;
        }
        const double w = 1.0 - c; /* Rodrigues: R = c I + s [k]x + (1 - c) k k^T */
        const double R[9] = {c + w * k[0] * k[0],        w * k[0] * k[1] - s * k[2], w * k[0] * k[2] + s * k[1],
                             w * k[1] * k[0] + s * k[2], c + w * k[1] * k[1],        w * k[1] * k[2] - s * k[0],
                             w * k[2] * k[0] - s * k[1], w * k[2] * k[1] + s * k[0], c + w * k[2] * k[2]};
        for (int r = 0; r < 3; ++r) {
            const double a0 = A[4 * r], a1 = A[4 * r + 1], a2 = A[4 * r + 2];
            for (int cc = 0; cc < 3; ++cc) A[4 * r + cc] = a0 * R[cc] + a1 * R[3 + cc] + a2 * R[6 + cc];
        }
    }
}

/* x = T local (a point of frame T in world coordinates). */
static inline void transform_point(const double *T, const double *local, double *x)
{
    for (int r = 0; r < 3; ++r)
        x[r] = T[4 * r] * local[0] + T[4 * r + 1] * local[1] + T[4 * r + 2] * local[2] + T[4 * r + 3];
}

/* A world point in box k's frame. */
static inline void to_box(const Model *M, int k, const double *x, double *out)
{
    const double *c = M->box_center + 3 * k, co = M->box_cos[k], si = M->box_sin[k];
    const double r0 = x[0] - c[0], r1 = x[1] - c[1];
    out[0] = co * r0 + si * r1;
    out[1] = -si * r0 + co * r1;
    out[2] = x[2] - c[2];
}

/* Whether the world bounding box [lo, hi] of a body part of radius r is farther from box k's bounding box than
 * max(bound + r, 0), so that the box cannot lower a clearance `bound`: a part outside the box's bounding box
 * is outside the box, its distance at least the gap between the two bounding boxes (an exact skip). */
static inline int box_far(const Model *M, int k, const double *lo, const double *hi, double r, double bound)
{
    const double *blo = M->box_lo + 3 * k, *bhi = M->box_hi + 3 * k;
    double g2 = 0;
    for (int i = 0; i < 3; ++i) {
        const double g = lo[i] - bhi[i] > blo[i] - hi[i] ? lo[i] - bhi[i] : blo[i] - hi[i];
        if (g > 0) g2 += g * g;
    }
    const double room = bound + r > 0 ? bound + r : 0;
    return g2 > room * room;
}

static double spheres_clearance(const Model *M, const double *T, double best)
{
    for (int s = 0; s < M->S; ++s) {
        double x[3], y[3];
        transform_point(T + 12 * M->sphere_frame[s], M->sphere_local + 3 * s, x);
        const double r = M->sphere_radius[s];
        for (int k = 0; k < M->K; ++k) {
            if (box_far(M, k, x, x, r, best)) continue;
            to_box(M, k, x, y);
            const double v = box_sdf(y[0], y[1], y[2], M->box_half + 3 * k) - r;
            if (v < best) best = v;
        }
    }
    return best;
}

/* Capsule c's smallest clearance: first a bound per box near enough (box_far) to matter (scratch: 7 doubles
 * per box, the start and the direction in its frame and a lower bound, +inf for a far box), the midpoint's
 * distance lowering `best`; then the exact distance of every box whose lower bound could beat `best`. */
static double capsule_clearance(const Model *M, const double *T, int c, double *scratch, double best)
{
    double a[3], b[3];
    const double *Tc = T + 12 * M->capsule_frame[c];
    transform_point(Tc, M->capsule_a + 3 * c, a);
    transform_point(Tc, M->capsule_b + 3 * c, b);
    const double r = M->capsule_radius[c];
    const double half = 0.5 * sqrt((b[0] - a[0]) * (b[0] - a[0]) + (b[1] - a[1]) * (b[1] - a[1]) +
                                   (b[2] - a[2]) * (b[2] - a[2]));
    const double lo[3] = {fmin(a[0], b[0]), fmin(a[1], b[1]), fmin(a[2], b[2])};
    const double hi[3] = {fmax(a[0], b[0]), fmax(a[1], b[1]), fmax(a[2], b[2])};
    for (int k = 0; k < M->K; ++k) {
        double *p = scratch + 7 * k, *d = p + 3, pb[3], g2 = 0;
        const double *h = M->box_half + 3 * k;
        if (box_far(M, k, lo, hi, r, best)) {
            p[6] = INFINITY;
            continue;
        }
        to_box(M, k, a, p);
        to_box(M, k, b, pb);
        for (int i = 0; i < 3; ++i) {
            d[i] = pb[i] - p[i];
            const double lo = p[i] < pb[i] ? p[i] : pb[i], hi = p[i] < pb[i] ? pb[i] : p[i];
            double g = lo - h[i];
            if (-h[i] - hi > g) g = -h[i] - hi;
            if (g > 0) g2 += g * g;
        }
        const double at_mid = box_sdf(p[0] + 0.5 * d[0], p[1] + 0.5 * d[1], p[2] + 0.5 * d[2], h);
        if (at_mid - r < best) best = at_mid - r;
        const double apart = sqrt(g2); /* > 0: the bounding box misses the box, the distance is at least this */
        p[6] = (g2 > 0 && apart > at_mid - half ? apart : at_mid - half) - r;
    }
    for (int k = 0; k < M->K; ++k) {
        const double *p = scratch + 7 * k;
        if (p[6] >= best) continue;
        const double v = segment_box(p, p + 3, M->box_half + 3 * k) - r;
        if (v < best) best = v;
    }
    return best;
}

/* The clearance of configuration q; T (F, 12) and scratch (7 K) are work space. */
static double config_clearance(const Model *M, const double *q, double *T, double *scratch)
{
    forward_kinematics(M, q, T);
    double best = spheres_clearance(M, T, INFINITY);
    for (int c = 0; c < M->C; ++c) best = capsule_clearance(M, T, c, scratch, best);
    return best;
}

/* ------------------------------------------------------------------ the model object */

static void model_free(PyObject *capsule) { free(PyCapsule_GetPointer(capsule, MODEL_CAPSULE)); }

/* Acquires a C-contiguous float64 (is_int 0) or int64 (is_int 1) buffer of a multiple of `width` items; its
 * item count in *n. 0, or -1 with the exception set. */
static int get_array(PyObject *obj, Py_buffer *view, int is_int, Py_ssize_t width, int writable, const char *what,
                     Py_ssize_t *n)
{
    if (PyObject_GetBuffer(obj, view, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0)) < 0)
        return -1;
    const char *fmt = view->format ? view->format : "B";
    if (*fmt == '<' || *fmt == '=' || *fmt == '@') ++fmt;
    const int ok = is_int ? (strcmp(fmt, "q") == 0 || strcmp(fmt, "l") == 0) : strcmp(fmt, "d") == 0;
    if (!ok || view->itemsize != 8 || (view->len / 8) % width != 0) {
        PyBuffer_Release(view);
        PyErr_Format(PyExc_ValueError, "%s must be a C-contiguous %s buffer of a multiple of %zd items", what,
                     is_int ? "int64" : "float64", width);
        return -1;
    }
    *n = view->len / 8;
    return 0;
}

enum { A_OFFSET, A_AXIS, A_JOINT, A_SFRAME, A_SLOCAL, A_SRADIUS, A_CFRAME, A_CA, A_CB, A_CRADIUS,
       A_BCENTER, A_BHALF, A_BCOS, A_BSIN, N_ARRAYS };

static const char *const array_names[N_ARRAYS] = {
    "offsets", "axes", "joints", "sphere_frame", "sphere_local", "sphere_radius", "capsule_frame",
    "capsule_start", "capsule_end", "capsule_radius", "box_center", "box_half", "box_cos", "box_sin"};
static const int array_int[N_ARRAYS] = {0, 0, 1, 1, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0};
static const int array_width[N_ARRAYS] = {12, 3, 1, 1, 3, 1, 1, 3, 3, 1, 3, 3, 1, 1};

/* The item counts n[] agree with one another (F, S, C, K), frame indices lie in [0, F) and joints are 0..m-1
 * in order; else the exception is set and -1 returned. */
static int check_model(Py_buffer *v, const Py_ssize_t *n, int *dims)
{
    const Py_ssize_t F = n[A_OFFSET] / 12, S = n[A_SRADIUS], C = n[A_CRADIUS], K = n[A_BCOS];
    if (F < 1 || n[A_AXIS] != 3 * F || n[A_JOINT] != F || n[A_SFRAME] != S || n[A_SLOCAL] != 3 * S ||
        n[A_CFRAME] != C || n[A_CA] != 3 * C || n[A_CB] != 3 * C || K < 1 || n[A_BCENTER] != 3 * K ||
        n[A_BHALF] != 3 * K || n[A_BSIN] != K) {
        PyErr_SetString(PyExc_ValueError, "model arrays disagree in size");
        return -1;
    }
    const int64_t *joint = v[A_JOINT].buf, *sf = v[A_SFRAME].buf, *cf = v[A_CFRAME].buf;
    int64_t m = 0;
    for (Py_ssize_t f = 0; f < F; ++f) {
        if (joint[f] >= 0 && joint[f] != m++) {
            PyErr_SetString(PyExc_ValueError, "joints must be numbered 0..m-1 from the root out");
            return -1;
        }
    }
    if (m < 1) {
        PyErr_SetString(PyExc_ValueError, "the chain needs at least one joint");
        return -1;
    }
    for (Py_ssize_t i = 0; i < S + C; ++i) {
        const int64_t f = i < S ? sf[i] : cf[i - S];
        if (f < 0 || f >= F) {
            PyErr_Format(PyExc_ValueError, "body frame index %lld outside [0, %zd)", (long long)f, F);
            return -1;
        }
    }
    dims[0] = (int)F, dims[1] = (int)m, dims[2] = (int)S, dims[3] = (int)C, dims[4] = (int)K;
    return 0;
}

/* Copies the arrays into one allocation laid out as the Model's fields. */
static Model *model_pack(Py_buffer *v, const Py_ssize_t *n, const int *dims)
{
    size_t total = 0;
    for (int i = 0; i < N_ARRAYS; ++i) total += (size_t)n[i] * 8;
    const int K = dims[4];
    Model *M = (Model *)malloc(sizeof(Model) + total + (size_t)K * 6 * sizeof(double));
    if (!M) return NULL;
    M->F = dims[0], M->m = dims[1], M->S = dims[2], M->C = dims[3], M->K = dims[4];
    char *at = (char *)(M + 1);
    void *fields[N_ARRAYS];
    for (int i = 0; i < N_ARRAYS; ++i) {
        memcpy(at, v[i].buf, (size_t)n[i] * 8);
        fields[i] = at;
        at += (size_t)n[i] * 8;
    }
    M->offset = fields[A_OFFSET], M->axis = fields[A_AXIS], M->joint = fields[A_JOINT];
    M->sphere_frame = fields[A_SFRAME], M->sphere_local = fields[A_SLOCAL], M->sphere_radius = fields[A_SRADIUS];
    M->capsule_frame = fields[A_CFRAME], M->capsule_a = fields[A_CA], M->capsule_b = fields[A_CB];
    M->capsule_radius = fields[A_CRADIUS];
    M->box_center = fields[A_BCENTER], M->box_half = fields[A_BHALF];
    M->box_cos = fields[A_BCOS], M->box_sin = fields[A_BSIN];
    M->box_lo = (double *)at, M->box_hi = M->box_lo + 3 * K;
    for (int k = 0; k < K; ++k) {
        const double *h = M->box_half + 3 * k, *c = M->box_center + 3 * k;
        const double co = fabs(M->box_cos[k]), si = fabs(M->box_sin[k]);
        const double e[3] = {co * h[0] + si * h[1], si * h[0] + co * h[1], h[2]};
        for (int i = 0; i < 3; ++i) { /* widened by a little more than rounding */
            const double w = e[i] * (1 + 1e-12) + 1e-12 * fabs(c[i]) + 1e-300;
            M->box_lo[3 * k + i] = c[i] - w;
            M->box_hi[3 * k + i] = c[i] + w;
        }
    }
    return M;
}

PyDoc_STRVAR(model_doc,
             "model(offsets, axes, joints, sphere_frame, sphere_local, sphere_radius, capsule_frame,\n"
             "      capsule_start, capsule_end, capsule_radius, box_center, box_half, box_cos, box_sin)\n"
             "-> an opaque model (the arrays copied): offsets (F, 3, 4), axes (F, 3), joints (F,) int64 (-1 fixed),\n"
             "spheres and capsules by frame index and link coordinates, boxes by centre, half sides and yaw.");

static PyObject *py_model(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *obj[N_ARRAYS];
    if (!PyArg_UnpackTuple(args, "model", N_ARRAYS, N_ARRAYS, &obj[0], &obj[1], &obj[2], &obj[3], &obj[4],
                           &obj[5], &obj[6], &obj[7], &obj[8], &obj[9], &obj[10], &obj[11], &obj[12], &obj[13]))
        return NULL;
    Py_buffer v[N_ARRAYS];
    Py_ssize_t n[N_ARRAYS];
    int held = 0, dims[5];
    Model *M = NULL;
    for (; held < N_ARRAYS; ++held)
        if (get_array(obj[held], &v[held], array_int[held], array_width[held], 0, array_names[held], &n[held]) < 0)
            break;
    if (held == N_ARRAYS && check_model(v, n, dims) == 0) {
        M = model_pack(v, n, dims);
        if (!M) PyErr_NoMemory();
    }
    for (int i = 0; i < held; ++i) PyBuffer_Release(&v[i]);
    if (!M) return NULL;
    PyObject *capsule = PyCapsule_New(M, MODEL_CAPSULE, model_free);
    if (!capsule) free(M);
    return capsule;
}

/* ------------------------------------------------------------------ batch entry points */

typedef struct {
    const Model *M;
    const double *q;
    double *out;
    WorkQueue queue; /* blocks of BLOCK configurations */
    Py_ssize_t count;
    int failed; /* a worker found no memory */
} ClearanceJob;

/* Work space of this many doubles lives on the stack: a malloc of a few KB right after torch freed many small
 * blocks makes glibc consolidate them first, which cost a one-configuration call 0.2 ms. */
#define STACK_WORK 4096

static void *clearance_worker(void *arg)
{
    ClearanceJob *job = (ClearanceJob *)arg;
    const Model *M = job->M;
    double stack[STACK_WORK];
    const size_t need = (size_t)(12 * M->F + 7 * M->K);
    double *work = need <= STACK_WORK ? stack : (double *)malloc(need * sizeof(double));
    if (!work) {
        job->failed = 1; /* a benign race: every writer writes 1 */
        return NULL;
    }
    for (Py_ssize_t blk; (blk = queue_take(&job->queue)) >= 0;) {
        const Py_ssize_t end = (blk + 1) * BLOCK < job->count ? (blk + 1) * BLOCK : job->count;
        for (Py_ssize_t i = blk * BLOCK; i < end; ++i)
            job->out[i] = config_clearance(M, job->q + i * M->m, work, work + 12 * M->F);
    }
    if (work != stack) free(work);
    return NULL;
}

/* The model of a capsule, the configurations (B, m) as a buffer, and B; or NULL with the exception set (bad
 * model, bad buffer, a non-finite angle). */
static const Model *get_inputs(PyObject *model_o, PyObject *q_o, Py_buffer *qv, Py_ssize_t *B)
{
    const Model *M = (const Model *)PyCapsule_GetPointer(model_o, MODEL_CAPSULE);
    Py_ssize_t n;
    if (!M || get_array(q_o, qv, 0, M->m, 0, "configurations", &n) < 0) return NULL;
    const double *q = qv->buf;
    for (Py_ssize_t i = 0; i < n; ++i)
        if (!isfinite(q[i])) {
            PyErr_Format(PyExc_ValueError, "configuration %zd has a non-finite joint angle (joint %zd)", i / M->m,
                         i % M->m);
            PyBuffer_Release(qv);
            return NULL;
        }
    *B = n / M->m;
    return M;
}

PyDoc_STRVAR(clearance_doc, "clearance(model, q, out, threads): writes the (B,) clearances of the (B, m) float64\n"
                            "configurations q into out, on `threads` threads with the GIL released.");

static PyObject *py_clearance(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *model_o, *q_o, *out_o;
    int threads;
    if (!PyArg_ParseTuple(args, "OOOi", &model_o, &q_o, &out_o, &threads)) return NULL;
    Py_buffer qv, ov;
    Py_ssize_t B, n_out;
    const Model *M = get_inputs(model_o, q_o, &qv, &B);
    if (!M) return NULL;
    if (get_array(out_o, &ov, 0, 1, 1, "out", &n_out) < 0 || n_out != B) {
        if (!PyErr_Occurred()) {
            PyBuffer_Release(&ov);
            PyErr_Format(PyExc_ValueError, "out must hold %zd items, got %zd", B, n_out);
        }
        PyBuffer_Release(&qv);
        return NULL;
    }
    ClearanceJob job = {M, qv.buf, ov.buf, WORK_QUEUE_INIT((B + BLOCK - 1) / BLOCK), B, 0};
    Py_BEGIN_ALLOW_THREADS;
    run_workers(clearance_worker, &job, threads, job.queue.n);
    Py_END_ALLOW_THREADS;
    pthread_mutex_destroy(&job.queue.lock);
    PyBuffer_Release(&qv);
    PyBuffer_Release(&ov);
    if (job.failed) return PyErr_NoMemory();
    Py_RETURN_NONE;
}

PyDoc_STRVAR(frames_doc, "frames(model, q, out): writes the (B, F, 3, 4) world frames of the (B, m) float64\n"
                         "configurations q into out (the kernel's forward kinematics, for tests).");

static PyObject *py_frames(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *model_o, *q_o, *out_o;
    if (!PyArg_ParseTuple(args, "OOO", &model_o, &q_o, &out_o)) return NULL;
    Py_buffer qv, ov;
    Py_ssize_t B, n_out;
    const Model *M = get_inputs(model_o, q_o, &qv, &B);
    if (!M) return NULL;
    if (get_array(out_o, &ov, 0, 1, 1, "out", &n_out) < 0 || n_out != B * 12 * M->F) {
        if (!PyErr_Occurred()) {
            PyBuffer_Release(&ov);
            PyErr_Format(PyExc_ValueError, "out must hold %zd items, got %zd", B * 12 * M->F, n_out);
        }
        PyBuffer_Release(&qv);
        return NULL;
    }
    for (Py_ssize_t i = 0; i < B; ++i)
        forward_kinematics(M, (const double *)qv.buf + i * M->m, (double *)ov.buf + i * 12 * M->F);
    PyBuffer_Release(&qv);
    PyBuffer_Release(&ov);
    Py_RETURN_NONE;
}

PyDoc_STRVAR(segment_box_doc, "segment_box(p, d, h, out): writes the (P,) exact minima of the box signed distance\n"
                              "along the segments p + t d, t in [0, 1], of (P, 3) float64 arrays in the box frame\n"
                              "(half sides h > 0) into out (the kernel's closed form, for tests).");

static PyObject *py_segment_box(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *o[4];
    if (!PyArg_UnpackTuple(args, "segment_box", 4, 4, &o[0], &o[1], &o[2], &o[3])) return NULL;
    static const char *const what[4] = {"p", "d", "h", "out"};
    Py_buffer v[4];
    Py_ssize_t n[4];
    int held = 0;
    for (; held < 4; ++held)
        if (get_array(o[held], &v[held], 0, held < 3 ? 3 : 1, held == 3, what[held], &n[held]) < 0) break;
    const int ok = held == 4 && n[1] == n[0] && n[2] == n[0] && 3 * n[3] == n[0];
    if (held == 4 && !ok) PyErr_SetString(PyExc_ValueError, "p, d, h must be (P, 3) and out (P,)");
    if (ok) {
        const double *p = v[0].buf, *d = v[1].buf, *h = v[2].buf;
        double *out = v[3].buf;
        for (Py_ssize_t i = 0; i < n[3]; ++i) out[i] = segment_box(p + 3 * i, d + 3 * i, h + 3 * i);
    }
    for (int i = 0; i < held; ++i) PyBuffer_Release(&v[i]);
    if (!ok) return NULL;
    Py_RETURN_NONE;
}

static PyMethodDef methods[] = {
    {"segment_box", py_segment_box, METH_VARARGS, segment_box_doc},
    {"model", py_model, METH_VARARGS, model_doc},
    {"clearance", py_clearance, METH_VARARGS, clearance_doc},
    {"frames", py_frames, METH_VARARGS, frames_doc},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_clearance", "The dense check's clearance (forward kinematics, exact box distances).",
    -1, methods, NULL, NULL, NULL, NULL};

PyMODINIT_FUNC PyInit__clearance(void) { return PyModule_Create(&module); }
