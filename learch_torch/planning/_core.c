/*
 * learch_torch.planning._core: the compiled A* / Dijkstra kernels.
 *
 * Private module: learch_torch/planning/grid.py and graph.py validate every input and are the API.
 * Arrays arrive through the buffer protocol (C-contiguous), so no NumPy headers are needed to build.
 * Every search runs with the GIL released; grid_search_batch plans many problems on a pool of threads.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <math.h>
#include <pthread.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#define SQRT2 1.4142135623730951

enum { OK = 0, ERR_NOPATH = 1, ERR_NOMEM = 2 };
enum { ST_NEW = 0, ST_OPEN = 1, ST_CLOSED = 2 };
enum { H_NONE = 0, H_OCTILE = 1, H_EUCLIDEAN = 2, H_ARRAY = 3 };

#include "_batch.h"
#include "_heap.h"

typedef struct {
    int64_t height, width, start, goal;
    int connectivity;   /* 4 or 8 */
    int heuristic_mode; /* H_* */
    const double *heuristic;
    double weight;
    int full; /* 1: exhaustive Dijkstra (cost-to-go field), no goal */
} SearchArgs;

typedef struct {
    double *g;
    int32_t *parent;
    uint8_t *state;
    Heap heap;
    int64_t capacity;
    int owns_g;
} Workspace;

typedef struct {
    double cost;
    int64_t expanded;
    int64_t *path; /* (path_len, 2) row/col pairs, malloc'd */
    int64_t path_len;
} SearchOut;

static void workspace_free(Workspace *ws)
{
    if (ws->owns_g) free(ws->g);
    free(ws->parent);
    free(ws->state);
    free(ws->heap.a);
    memset(ws, 0, sizeof(*ws));
}

/* Make room for n cells. g_external, when given, is used as the g array (the cost-to-go output). */
static int workspace_reserve(Workspace *ws, int64_t n, double *g_external)
{
    if (n > ws->capacity) {
        if (ws->owns_g) free(ws->g);
        free(ws->parent);
        free(ws->state);
        ws->g = NULL;
        ws->owns_g = 0;
        ws->parent = (int32_t *)malloc((size_t)n * sizeof(int32_t));
        ws->state = (uint8_t *)malloc((size_t)n);
        ws->capacity = n;
        if (!ws->parent || !ws->state) {
            ws->capacity = 0;
            return 1;
        }
    }
    if (g_external) {
        if (ws->owns_g) free(ws->g);
        ws->g = g_external;
        ws->owns_g = 0;
    } else if (!ws->owns_g) {
        ws->g = (double *)malloc((size_t)ws->capacity * sizeof(double));
        if (!ws->g) return 1;
        ws->owns_g = 1;
    }
    return 0;
}

static inline double heuristic_value(int mode, const double *harr, double cmin, int nnb, int64_t idx,
                                     int64_t r, int64_t c, int64_t gr, int64_t gc)
{
    if (mode == H_ARRAY) return harr[idx];
    double dr = (double)(r > gr ? r - gr : gr - r);
    double dc = (double)(c > gc ? c - gc : gc - c);
    if (mode == H_EUCLIDEAN) return cmin * sqrt(dr * dr + dc * dc);
    if (nnb == 4) return cmin * (dr + dc);
    double lo = dr < dc ? dr : dc, hi = dr < dc ? dc : dr;
    return cmin * (hi + (SQRT2 - 1.0) * lo);
}

static int reconstruct_path(const int32_t *parent, int64_t W, int64_t start, int64_t goal, SearchOut *out)
{
    int64_t len = 1;
    for (int64_t v = goal; v != start; v = parent[v]) ++len;
    int64_t *path = (int64_t *)malloc((size_t)(2 * len) * sizeof(int64_t));
    if (!path) return ERR_NOMEM;
    int64_t k = len - 1;
    for (int64_t v = goal;; v = parent[v], --k) {
        path[2 * k] = v / W;
        path[2 * k + 1] = v % W;
        if (v == start) break;
    }
    out->path = path;
    out->path_len = len;
    return OK;
}

#define FN(name) name##_f32
#define COST_T float
#include "_search_grid.h"
#undef FN
#undef COST_T

#define FN(name) name##_f64
#define COST_T double
#include "_search_grid.h"
#undef FN
#undef COST_T

static int run_grid_search(const SearchArgs *a, const void *costs, int is_f32, Workspace *ws, SearchOut *out)
{
    return is_f32 ? grid_search_f32(a, (const float *)costs, ws, out)
                  : grid_search_f64(a, (const double *)costs, ws, out);
}

/* One search with its own workspace, GIL released. g_external: the g array to use (cost-to-go output). */
static int search_once(const SearchArgs *a, const void *costs, int is_f32, double *g_external, SearchOut *out)
{
    Workspace ws;
    memset(&ws, 0, sizeof(ws));
    memset(out, 0, sizeof(*out));
    int status;
    Py_BEGIN_ALLOW_THREADS;
    status = workspace_reserve(&ws, a->height * a->width, g_external) ? ERR_NOMEM
                                                                       : run_grid_search(a, costs, is_f32, &ws, out);
    workspace_free(&ws);
    Py_END_ALLOW_THREADS;
    return status;
}

/* ------------------------------------------------------------------ argument parsing helpers */

static int get_cost_buffer(PyObject *obj, Py_buffer *view, int64_t ncells, int *is_f32)
{
    if (PyObject_GetBuffer(obj, view, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) < 0) return -1;
    const char *fmt = view->format ? view->format : "B";
    if (*fmt == '<' || *fmt == '=' || *fmt == '@') ++fmt;
    if (strcmp(fmt, "f") == 0 && view->itemsize == 4) {
        *is_f32 = 1;
    } else if (strcmp(fmt, "d") == 0 && view->itemsize == 8) {
        *is_f32 = 0;
    } else {
        PyBuffer_Release(view);
        PyErr_SetString(PyExc_TypeError, "costs must be a C-contiguous float32 or float64 buffer");
        return -1;
    }
    if (view->len != ncells * view->itemsize) {
        PyBuffer_Release(view);
        PyErr_SetString(PyExc_ValueError, "costs buffer size does not match height * width");
        return -1;
    }
    return 0;
}

static int get_f64_buffer(PyObject *obj, Py_buffer *view, int64_t n, int writable, const char *what)
{
    int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
    if (PyObject_GetBuffer(obj, view, flags) < 0) return -1;
    const char *fmt = view->format ? view->format : "B";
    if (*fmt == '<' || *fmt == '=' || *fmt == '@') ++fmt;
    if (strcmp(fmt, "d") != 0 || view->itemsize != 8 || view->len != n * 8) {
        PyBuffer_Release(view);
        PyErr_Format(PyExc_ValueError, "%s must be a C-contiguous float64 buffer of %lld items", what,
                     (long long)n);
        return -1;
    }
    return 0;
}

static int get_i64_buffer(PyObject *obj, Py_buffer *view, int64_t n, const char *what)
{
    if (PyObject_GetBuffer(obj, view, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) < 0) return -1;
    const char *fmt = view->format ? view->format : "B";
    if (*fmt == '<' || *fmt == '=' || *fmt == '@') ++fmt;
    if ((strcmp(fmt, "q") != 0 && strcmp(fmt, "l") != 0) || view->itemsize != 8 || view->len != n * 8) {
        PyBuffer_Release(view);
        PyErr_Format(PyExc_ValueError, "%s must be a C-contiguous int64 buffer of %lld items", what,
                     (long long)n);
        return -1;
    }
    return 0;
}

/* (cost, expanded, path_bytes) with path_bytes holding int64 (row, col) pairs; or raises MemoryError. */
static PyObject *build_result(int status, SearchOut *out)
{
    if (status == ERR_NOMEM) {
        free(out->path);
        return PyErr_NoMemory();
    }
    if (status == ERR_NOPATH) return Py_BuildValue("(dLO)", INFINITY, (long long)out->expanded, Py_None);
    PyObject *bytes = PyBytes_FromStringAndSize((const char *)out->path,
                                                (Py_ssize_t)(out->path_len * 2 * (int64_t)sizeof(int64_t)));
    free(out->path);
    out->path = NULL;
    if (!bytes) return NULL;
    PyObject *res = Py_BuildValue("(dLN)", out->cost, (long long)out->expanded, bytes);
    return res;
}

/* ------------------------------------------------------------------ grid_search */

typedef struct {
    PyObject *costs_obj, *heuristic_obj;
    long long height, width, start, goal;
    int connectivity, heuristic_mode;
    double weight;
} ProblemSpec;

static int parse_problem(PyObject *tuple, ProblemSpec *p)
{
    return PyArg_ParseTuple(tuple, "OLLLLiiOd", &p->costs_obj, &p->height, &p->width, &p->start, &p->goal,
                            &p->connectivity, &p->heuristic_mode, &p->heuristic_obj, &p->weight);
}

typedef struct {
    Py_buffer costs, heuristic;
    int is_f32, has_heuristic;
    SearchArgs args;
} Problem;

static void problem_release(Problem *p)
{
    PyBuffer_Release(&p->costs);
    if (p->has_heuristic) PyBuffer_Release(&p->heuristic);
}

static int problem_acquire(PyObject *tuple, Problem *p)
{
    ProblemSpec s;
    memset(p, 0, sizeof(*p));
    if (!PyTuple_Check(tuple)) {
        PyErr_SetString(PyExc_TypeError, "problem must be a tuple");
        return -1;
    }
    if (!parse_problem(tuple, &s)) return -1;
    const int64_t n = (int64_t)s.height * (int64_t)s.width;
    if (get_cost_buffer(s.costs_obj, &p->costs, n, &p->is_f32) < 0) return -1;
    if (s.heuristic_mode == H_ARRAY) {
        if (get_f64_buffer(s.heuristic_obj, &p->heuristic, n, 0, "heuristic") < 0) {
            PyBuffer_Release(&p->costs);
            return -1;
        }
        p->has_heuristic = 1;
    }
    p->args.height = s.height;
    p->args.width = s.width;
    p->args.start = s.start;
    p->args.goal = s.goal;
    p->args.connectivity = s.connectivity;
    p->args.heuristic_mode = s.heuristic_mode;
    p->args.heuristic = p->has_heuristic ? (const double *)p->heuristic.buf : NULL;
    p->args.weight = s.weight;
    p->args.full = 0;
    return 0;
}

PyDoc_STRVAR(grid_search_doc,
             "grid_search(problem) -> (cost, expanded, path_bytes | None)\n\n"
             "problem = (costs, height, width, start, goal, connectivity, heuristic_mode, heuristic, weight)");

static PyObject *py_grid_search(PyObject *self, PyObject *arg)
{
    (void)self;
    Problem p;
    if (problem_acquire(arg, &p) < 0) return NULL;
    SearchOut out;
    int status = search_once(&p.args, p.costs.buf, p.is_f32, NULL, &out);
    problem_release(&p);
    return build_result(status, &out);
}

/* ------------------------------------------------------------------ grid_cost_to_go */

PyDoc_STRVAR(grid_cost_to_go_doc,
             "grid_cost_to_go(costs, height, width, goal, connectivity, out) -> expanded\n\n"
             "Writes the Dijkstra field from goal into out (float64, height * width), inf where unreachable.");

static PyObject *py_grid_cost_to_go(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *costs_obj, *out_obj;
    long long H, W, goal;
    int conn;
    if (!PyArg_ParseTuple(args, "OLLLiO", &costs_obj, &H, &W, &goal, &conn, &out_obj)) return NULL;
    Py_buffer costs, outv;
    int is_f32;
    if (get_cost_buffer(costs_obj, &costs, (int64_t)H * W, &is_f32) < 0) return NULL;
    if (get_f64_buffer(out_obj, &outv, (int64_t)H * W, 1, "out") < 0) {
        PyBuffer_Release(&costs);
        return NULL;
    }
    SearchArgs a = {H, W, goal, -1, conn, H_NONE, NULL, 1.0, 1};
    SearchOut out;
    int status = search_once(&a, costs.buf, is_f32, (double *)outv.buf, &out);
    PyBuffer_Release(&costs);
    PyBuffer_Release(&outv);
    if (status == ERR_NOMEM) return PyErr_NoMemory();
    return PyLong_FromLongLong((long long)out.expanded);
}

/* ------------------------------------------------------------------ grid_search_batch */

typedef struct {
    Problem *problems;
    SearchOut *outs;
    int *status;
    WorkQueue queue;
} BatchQueue;

static void *batch_worker(void *arg)
{
    BatchQueue *q = (BatchQueue *)arg;
    Workspace ws;
    memset(&ws, 0, sizeof(ws));
    Py_ssize_t i;
    while ((i = queue_take(&q->queue)) >= 0) {
        Problem *p = &q->problems[i];
        if (workspace_reserve(&ws, p->args.height * p->args.width, NULL)) {
            q->status[i] = ERR_NOMEM;
            continue;
        }
        q->status[i] = run_grid_search(&p->args, p->costs.buf, p->is_f32, &ws, &q->outs[i]);
    }
    workspace_free(&ws);
    return NULL;
}

PyDoc_STRVAR(grid_search_batch_doc,
             "grid_search_batch(problems, threads) -> list of (cost, expanded, path_bytes | None)\n\n"
             "Plans every problem tuple (see grid_search) on `threads` worker threads, GIL released.");

static PyObject *py_grid_search_batch(PyObject *self, PyObject *args)
{
    (void)self;
    int threads;
    Py_ssize_t n;
    PyObject *seq = batch_problems(args, &threads, &n);
    if (!seq) return NULL;
    Problem *problems = (Problem *)batch_calloc(n, sizeof(Problem));
    SearchOut *outs = (SearchOut *)batch_calloc(n, sizeof(SearchOut));
    int *status = (int *)batch_calloc(n, sizeof(int));
    PyObject *result = NULL;
    Py_ssize_t acquired = 0;
    if (!problems || !outs || !status) {
        PyErr_NoMemory();
        goto done;
    }
    for (; acquired < n; ++acquired)
        if (problem_acquire(PySequence_Fast_GET_ITEM(seq, acquired), &problems[acquired]) < 0) goto done;

    BatchQueue q = {problems, outs, status, WORK_QUEUE_INIT(n)};
    Py_BEGIN_ALLOW_THREADS;
    run_workers(batch_worker, &q, threads, n);
    Py_END_ALLOW_THREADS;
    pthread_mutex_destroy(&q.queue.lock);

    result = PyList_New(n);
    if (!result) goto done;
    for (Py_ssize_t i = 0; i < n; ++i) {
        PyObject *item = build_result(status[i], &outs[i]);
        if (!item) {
            Py_CLEAR(result);
            for (Py_ssize_t j = i + 1; j < n; ++j) free(outs[j].path);
            break;
        }
        PyList_SET_ITEM(result, i, item);
    }
done:
    for (Py_ssize_t i = 0; i < acquired; ++i) problem_release(&problems[i]);
    free(problems);
    free(outs);
    free(status);
    Py_DECREF(seq);
    return result;
}

/* ------------------------------------------------------------------ graph search (CSR) */

typedef struct {
    int64_t n;
    const int64_t *indptr, *indices;
    const double *weights;
    const double *heuristic; /* NULL: Dijkstra */
    double hweight;
    int64_t source, target; /* target < 0: exhaustive */
} GraphArgs;

static int graph_search(const GraphArgs *a, double *dist, int64_t *parent, uint8_t *state, SearchOut *out,
                        int64_t **path_nodes)
{
    Heap heap = {NULL, 0, 0};
    memset(state, ST_NEW, (size_t)a->n);
    dist[a->source] = 0.0;
    parent[a->source] = -1;
    state[a->source] = ST_OPEN;
    int64_t expanded = 0;
    int found = 0;
    if (heap_push(&heap, a->heuristic ? a->hweight * a->heuristic[a->source] : 0.0, a->source)) goto nomem;
    while (heap.n > 0) {
        HeapItem top = heap_pop(&heap);
        const int64_t u = top.idx;
        if (state[u] == ST_CLOSED) continue;
        state[u] = ST_CLOSED;
        ++expanded;
        if (u == a->target) {
            found = 1;
            break;
        }
        const double du = dist[u];
        for (int64_t e = a->indptr[u]; e < a->indptr[u + 1]; ++e) {
            const int64_t v = a->indices[e];
            const double dv = du + a->weights[e];
            if (state[v] == ST_NEW || dv < dist[v]) {
                dist[v] = dv;
                parent[v] = u;
                state[v] = ST_OPEN;
                double f = dv + (a->heuristic ? a->hweight * a->heuristic[v] : 0.0);
                if (heap_push(&heap, f, v)) goto nomem;
            }
        }
    }
    free(heap.a);
    out->expanded = expanded;
    if (a->target < 0) {
        for (int64_t i = 0; i < a->n; ++i)
            if (state[i] == ST_NEW) dist[i] = INFINITY;
        return OK;
    }
    if (!found) return ERR_NOPATH;
    out->cost = dist[a->target];
    int64_t len = 1;
    for (int64_t v = a->target; v != a->source; v = parent[v]) ++len;
    int64_t *path = (int64_t *)malloc((size_t)len * sizeof(int64_t));
    if (!path) return ERR_NOMEM;
    int64_t k = len - 1;
    for (int64_t v = a->target;; v = parent[v], --k) {
        path[k] = v;
        if (v == a->source) break;
    }
    *path_nodes = path;
    out->path_len = len;
    return OK;
nomem:
    free(heap.a);
    return ERR_NOMEM;
}

PyDoc_STRVAR(graph_search_doc,
             "graph_search(indptr, indices, weights, n, source, target, heuristic, weight, dist_out)\n"
             "  -> (cost, expanded, path_bytes | None)\n\n"
             "A* (Dijkstra when heuristic is None) over CSR adjacency. target < 0 fills dist_out with the\n"
             "whole single-source field and returns path None.");

static PyObject *py_graph_search(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *indptr_o, *indices_o, *weights_o, *heur_o, *dist_o;
    long long n, source, target;
    double hweight;
    if (!PyArg_ParseTuple(args, "OOOLLLOdO", &indptr_o, &indices_o, &weights_o, &n, &source, &target, &heur_o,
                          &hweight, &dist_o))
        return NULL;
    Py_buffer indptr, indices, weights, heur, distv;
    PyObject *res = NULL;
    int have_heur = heur_o != Py_None;
    if (get_i64_buffer(indptr_o, &indptr, n + 1, "indptr") < 0) return NULL;
    int64_t nnz = ((const int64_t *)indptr.buf)[n];
    if (get_i64_buffer(indices_o, &indices, nnz, "indices") < 0) goto e1;
    if (get_f64_buffer(weights_o, &weights, nnz, 0, "weights") < 0) goto e2;
    if (have_heur && get_f64_buffer(heur_o, &heur, n, 0, "heuristic") < 0) goto e3;
    if (get_f64_buffer(dist_o, &distv, n, 1, "dist_out") < 0) goto e4;

    GraphArgs a = {n,
                   (const int64_t *)indptr.buf,
                   (const int64_t *)indices.buf,
                   (const double *)weights.buf,
                   have_heur ? (const double *)heur.buf : NULL,
                   hweight,
                   source,
                   target};
    SearchOut out;
    memset(&out, 0, sizeof(out));
    int64_t *path = NULL;
    int status;
    Py_BEGIN_ALLOW_THREADS;
    int64_t *parent = (int64_t *)malloc((size_t)(n > 0 ? n : 1) * sizeof(int64_t));
    uint8_t *state = (uint8_t *)malloc((size_t)(n > 0 ? n : 1));
    status = (parent && state) ? graph_search(&a, (double *)distv.buf, parent, state, &out, &path) : ERR_NOMEM;
    free(parent);
    free(state);
    Py_END_ALLOW_THREADS;
    PyBuffer_Release(&distv);
    if (status == ERR_NOMEM) {
        PyErr_NoMemory();
    } else if (status == ERR_NOPATH || target < 0) {
        res = Py_BuildValue("(dLO)", status == ERR_NOPATH ? INFINITY : 0.0, (long long)out.expanded, Py_None);
    } else {
        PyObject *bytes = PyBytes_FromStringAndSize((const char *)path, (Py_ssize_t)(out.path_len * 8));
        if (bytes) res = Py_BuildValue("(dLN)", out.cost, (long long)out.expanded, bytes);
    }
    free(path);
e4:
    if (have_heur) PyBuffer_Release(&heur);
e3:
    PyBuffer_Release(&weights);
e2:
    PyBuffer_Release(&indices);
e1:
    PyBuffer_Release(&indptr);
    return res;
}

/* ------------------------------------------------------------------ module */

static PyMethodDef methods[] = {
    {"grid_search", py_grid_search, METH_O, grid_search_doc},
    {"grid_search_batch", py_grid_search_batch, METH_VARARGS, grid_search_batch_doc},
    {"grid_cost_to_go", py_grid_cost_to_go, METH_VARARGS, grid_cost_to_go_doc},
    {"graph_search", py_graph_search, METH_VARARGS, graph_search_doc},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_core", "Compiled A*/Dijkstra kernels.", -1, methods,
                                    NULL, NULL, NULL, NULL};

PyMODINIT_FUNC PyInit__core(void) { return PyModule_Create(&module); }
