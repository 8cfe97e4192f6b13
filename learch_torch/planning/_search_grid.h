/*
 * Grid A* / Dijkstra body, included twice by _core.c with COST_T = float and double.
 *
 * Edge model (skimage.graph.MCP_Geometric): moving from cell u to a neighbour v costs
 *     step_length(u, v) * (costs[u] + costs[v]) / 2,
 * with step length 1 (axial) or sqrt(2) (diagonal); inf marks a blocked cell.
 * Everything is computed in double precision whatever COST_T is.
 *
 * The kernel trusts its inputs: the Python wrapper has validated shapes, dtypes, costs and end points.
 */

static int FN(grid_search)(const SearchArgs *a, const COST_T *costs, Workspace *ws, SearchOut *out)
{
    const int64_t H = a->height, W = a->width, N = H * W;
    const int64_t start = a->start, goal = a->goal;
    const int nnb = a->connectivity;
    const int full = a->full;
    double *g = ws->g;
    int32_t *parent = ws->parent;
    uint8_t *state = ws->state;
    Heap *heap = &ws->heap;

    /* Neighbour offsets: the four axial ones first, then the diagonals. */
    static const int DR[8] = {-1, 1, 0, 0, -1, -1, 1, 1};
    static const int DC[8] = {0, 0, -1, 1, -1, 1, -1, 1};
    static const double LEN[8] = {1.0, 1.0, 1.0, 1.0, SQRT2, SQRT2, SQRT2, SQRT2};
    int64_t OFF[8];
    for (int k = 0; k < 8; ++k) OFF[k] = (int64_t)DR[k] * W + DC[k];

    /* Heuristic scale: the smallest finite cost makes octile/euclidean distance admissible. */
    const int hmode = full ? H_NONE : a->heuristic_mode;
    const double *harr = a->heuristic;
    const double hw = a->weight;
    double cmin = 0.0;
    if (hmode == H_OCTILE || hmode == H_EUCLIDEAN) {
        cmin = INFINITY;
        for (int64_t i = 0; i < N; ++i) {
            double c = (double)costs[i];
            if (c < cmin) cmin = c;
        }
        if (!(cmin < INFINITY)) cmin = 0.0;
    }
    const int64_t gr = goal / W, gc = goal % W;

#define HEUR(idx_, r_, c_) heuristic_value(hmode, harr, cmin, nnb, (idx_), (r_), (c_), gr, gc)

    memset(state, ST_NEW, (size_t)N);
    heap->n = 0;
    g[start] = 0.0;
    parent[start] = -1;
    state[start] = ST_OPEN;
    if (heap_push(heap, hw * HEUR(start, start / W, start % W), start)) return ERR_NOMEM;

    int64_t expanded = 0;
    int found = 0;
    while (heap->n > 0) {
        HeapItem top = heap_pop(heap);
        const int64_t u = top.idx;
        if (state[u] == ST_CLOSED) continue; /* stale duplicate */
        const double gu = g[u];
        state[u] = ST_CLOSED;
        ++expanded;
        if (!full && u == goal) {
            found = 1;
            break;
        }
        const int64_t r = u / W, c = u % W;
        const double cu = (double)costs[u];
        const int interior = (r > 0 && r < H - 1 && c > 0 && c < W - 1);
        for (int k = 0; k < nnb; ++k) {
            if (!interior) {
                const int64_t nr = r + DR[k], nc = c + DC[k];
                if (nr < 0 || nr >= H || nc < 0 || nc >= W) continue;
            }
            const int64_t v = u + OFF[k];
            const double cv = (double)costs[v];
            if (!(cv < INFINITY)) continue; /* blocked */
            const double gv = gu + LEN[k] * 0.5 * (cu + cv);
            const uint8_t sv = state[v];
            if (sv == ST_NEW || gv < g[v]) {
                /* A closed node is reopened only by an inconsistent (array or inflated) heuristic. */
                g[v] = gv;
                parent[v] = (int32_t)u;
                state[v] = ST_OPEN;
                double f = gv;
                if (hmode != H_NONE) f += hw * HEUR(v, r + DR[k], c + DC[k]);
                if (heap_push(heap, f, v)) return ERR_NOMEM;
            }
        }
    }
#undef HEUR

    out->expanded = expanded;
    if (full) {
        for (int64_t i = 0; i < N; ++i)
            if (state[i] == ST_NEW) g[i] = INFINITY;
        return OK;
    }
    if (!found) return ERR_NOPATH;
    out->cost = g[goal];
    return reconstruct_path(parent, W, start, goal, out);
}
