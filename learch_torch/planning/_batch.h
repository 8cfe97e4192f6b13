/*
 * learch_torch.planning: what the compiled kernels' batch entry points share (grid_search_batch in _core.c,
 * grid_soft_batch in _soft.c): the (problems, threads) arguments, the per-problem arrays and a pool of threads
 * that take the problems one at a time from a queue. Header-only (every function is static, so each extension
 * module gets its own copy); include it after Python.h.
 */
#ifndef LEARCH_BATCH_H
#define LEARCH_BATCH_H

#include <pthread.h>
#include <stdlib.h>

/* Problems [0, n) handed out in order to the workers. */
typedef struct {
    Py_ssize_t n;
    Py_ssize_t next; /* guarded by lock */
    pthread_mutex_t lock;
} WorkQueue;

#define WORK_QUEUE_INIT(n) {(n), 0, PTHREAD_MUTEX_INITIALIZER}

/* The index of the next problem to solve, or -1 once every problem is taken. */
static Py_ssize_t queue_take(WorkQueue *q)
{
    pthread_mutex_lock(&q->lock);
    Py_ssize_t i = q->next++;
    pthread_mutex_unlock(&q->lock);
    return i < q->n ? i : -1;
}

/* Runs worker(arg) on `threads` threads (clamped to [1, n]), the calling thread one of them, and returns when
 * all have finished. No Python API is called: run it with the GIL released. */
static void run_workers(void *(*worker)(void *), void *arg, int threads, Py_ssize_t n)
{
    if (threads < 1) threads = 1;
    if (threads > n) threads = (int)(n > 0 ? n : 1);
    pthread_t *tids = (pthread_t *)malloc((size_t)threads * sizeof(pthread_t));
    int started = 0;
    if (tids) {
        for (int t = 1; t < threads; ++t) {
            if (pthread_create(&tids[t], NULL, worker, arg) != 0) break;
            ++started;
        }
    }
    worker(arg); /* the calling thread works too */
    for (int t = 1; t <= started; ++t) pthread_join(tids[t], NULL);
    free(tids);
}

/* Parses a batch call's (problems, threads): the problems as a fast sequence (a new reference) and their
 * number in *n, or NULL with the exception set. */
static PyObject *batch_problems(PyObject *args, int *threads, Py_ssize_t *n)
{
    PyObject *seq_obj;
    if (!PyArg_ParseTuple(args, "Oi", &seq_obj, threads)) return NULL;
    PyObject *seq = PySequence_Fast(seq_obj, "problems must be a sequence");
    if (seq) *n = PySequence_Fast_GET_SIZE(seq);
    return seq;
}

/* Zeroed room for n items of `size` bytes, at least one (so that an empty batch is no allocation failure). */
static void *batch_calloc(Py_ssize_t n, size_t size) { return calloc((size_t)(n > 0 ? n : 1), size); }

#endif /* LEARCH_BATCH_H */
