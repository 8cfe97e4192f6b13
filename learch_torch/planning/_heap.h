/*
 * learch_torch.planning: the 4-ary min-heap with lazy deletion shared by the compiled kernels (_core.c, _soft.c).
 * Header-only: every function is static, so each extension module gets its own copy.
 */
#ifndef LEARCH_HEAP_H
#define LEARCH_HEAP_H

#include <stdint.h>
#include <stdlib.h>

/* ------------------------------------------------------------------ 4-ary min-heap (lazy deletion) */

typedef struct {
    double f;
    int64_t idx;
} HeapItem;

typedef struct {
    HeapItem *a;
    size_t n, cap;
} Heap;

static int heap_push(Heap *h, double f, int64_t idx)
{
    if (h->n == h->cap) {
        size_t cap = h->cap ? 2 * h->cap : 1024;
        HeapItem *a = (HeapItem *)realloc(h->a, cap * sizeof(HeapItem));
        if (!a) return 1;
        h->a = a;
        h->cap = cap;
    }
    size_t i = h->n++;
    HeapItem *a = h->a;
    while (i > 0) {
        size_t p = (i - 1) >> 2;
        if (a[p].f <= f) break;
        a[i] = a[p];
        i = p;
    }
    a[i].f = f;
    a[i].idx = idx;
    return 0;
}

/* 4-ary heap: half the depth of a binary heap and the four children share a cache line pair. */
static HeapItem heap_pop(Heap *h)
{
    HeapItem *a = h->a;
    HeapItem top = a[0];
    HeapItem last = a[--h->n];
    size_t n = h->n, i = 0;
    for (;;) {
        size_t l = 4 * i + 1;
        if (l >= n) break;
        size_t m = l;
        double fm = a[l].f;
        size_t end = l + 4 < n ? l + 4 : n;
        for (size_t j = l + 1; j < end; ++j)
            if (a[j].f < fm) {
                fm = a[j].f;
                m = j;
            }
        if (last.f <= fm) break;
        a[i] = a[m];
        i = m;
    }
    if (n > 0) a[i] = last;
    return top;
}

/* ------------------------------------------------------------------ shared search state */

#endif /* LEARCH_HEAP_H */
