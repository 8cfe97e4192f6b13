"""Benchmark the grid planner against its peers, all measured in this run.

For 100^2, 300^2 and 1000^2 maps (costs uniform in [1, 10) and a low-contrast [1, 1.5) set), corner to
corner, prints the median time of our A* and Dijkstra, skimage's MCP_Geometric (construction included, as a
user pays it), scipy.sparse.csgraph.dijkstra (graph construction reported apart) and pyastar2d (a different
cost model: diagonal steps cost like straight ones, so its paths are worse under the geometric model), then
the speed-up of ``astar_batch`` on 32 maps of 256^2 from 1 to 2 threads.

    python scripts/bench_planner.py [--sizes 100 300 1000] [--quick]
"""

from __future__ import annotations

import argparse

import numpy as np

from learch_torch.experiments.common import median_time
from learch_torch.planning import astar, astar_batch


def grid_graph(costs: np.ndarray):
    """8-connected geometric-model graph of a grid as a scipy CSR matrix."""
    import scipy.sparse as sp

    h, w = costs.shape
    idx = np.arange(h * w).reshape(h, w)
    rows, cols, vals = [], [], []
    for dr, dc in [(-1, 0), (1, 0), (0, -1), (0, 1), (-1, -1), (-1, 1), (1, -1), (1, 1)]:
        r0, r1 = max(0, -dr), h - max(0, dr)
        c0, c1 = max(0, -dc), w - max(0, dc)
        u = idx[r0:r1, c0:c1]
        v = idx[r0 + dr : r1 + dr, c0 + dc : c1 + dc]
        length = np.hypot(dr, dc)
        rows.append(u.ravel())
        cols.append(v.ravel())
        vals.append(
            (length * 0.5 * (costs[r0:r1, c0:c1] + costs[r0 + dr : r1 + dr, c0 + dc : c1 + dc])).ravel()
        )
    return sp.csr_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(h * w, h * w)
    )


def bench_size(n: int, low: float, high: float, reps: int, rng: np.random.Generator) -> dict[str, float]:
    from scipy.sparse.csgraph import dijkstra
    from skimage.graph import MCP_Geometric

    costs = rng.uniform(low, high, (n, n))
    s, g = (0, 0), (n - 1, n - 1)
    row: dict[str, float] = {}
    row["astar"], ours = median_time(lambda: astar(costs, s, g), reps)
    row["dijkstra"], _ = median_time(lambda: astar(costs, s, g, heuristic=None), reps)

    def mcp():
        m = MCP_Geometric(costs)
        cum, _ = m.find_costs([s], [g])
        return cum[g]

    row["mcp"], mcp_cost = median_time(mcp, reps)
    row["scipy_build"], graph = median_time(lambda: grid_graph(costs), max(1, reps // 2))
    row["scipy"], dist = median_time(lambda: dijkstra(graph, indices=0), max(1, reps // 2))
    row["agree_mcp"] = abs(ours.cost - mcp_cost) / mcp_cost
    row["agree_scipy"] = abs(ours.cost - dist[-1]) / dist[-1]
    row["expanded_frac"] = ours.expanded / costs.size
    try:
        import pyastar2d

        c32 = costs.astype(np.float32)
        row["pyastar2d"], path = median_time(
            lambda: pyastar2d.astar_path(c32, s, g, allow_diagonal=True), reps
        )
        pc = costs[path[:, 0], path[:, 1]]
        their = np.sum(np.hypot(*np.diff(path, axis=0).T) * (pc[:-1] + pc[1:]) / 2)
        row["pyastar2d_excess"] = their / ours.cost - 1.0
    except ImportError:
        row["pyastar2d"] = float("nan")
        row["pyastar2d_excess"] = float("nan")
    return row


def bench_batch(rng: np.random.Generator, reps: int) -> tuple[float, float]:
    maps = [rng.uniform(1, 10, (256, 256)) for _ in range(32)]
    problems = [(m, (0, 0), (255, 255)) for m in maps]
    t1, _ = median_time(lambda: astar_batch(problems, threads=1), reps)
    t2, _ = median_time(lambda: astar_batch(problems, threads=2), reps)
    return t1, t2


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[100, 300, 1000])
    parser.add_argument("--quick", action="store_true", help="fewer repetitions")
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    ms = 1e3
    print("median ms per call, corner to corner, 8-connected; ratio = peer time / our A* time")
    hdr = (
        f"{'costs':<11}{'size':>6} {'A*':>8} {'Dijkstra':>9} {'MCP_Geom':>9} {'scipy':>8} {'(build)':>8} "
        f"{'pyastar2d':>10} | {'MCP/A*':>7} {'pyastar2d/A*':>12} {'A* exp.':>8} {'pya2d excess':>12}"
    )
    print(hdr)
    print("-" * len(hdr))
    for low, high in [(1.0, 10.0), (1.0, 1.5)]:
        for n in args.sizes:
            reps = 3 if args.quick else (21 if n <= 100 else 9 if n <= 300 else 5)
            r = bench_size(n, low, high, reps, rng)
            print(
                f"[{low:g},{high:g}){'':<3}{n:>5}^2 {r['astar'] * ms:8.2f} {r['dijkstra'] * ms:9.2f} "
                f"{r['mcp'] * ms:9.2f} {r['scipy'] * ms:8.2f} {r['scipy_build'] * ms:8.1f} "
                f"{r['pyastar2d'] * ms:10.2f} | {r['mcp'] / r['astar']:7.2f} {r['pyastar2d'] / r['astar']:12.2f} "
                f"{r['expanded_frac']:8.0%} {r['pyastar2d_excess']:12.2%}"
            )
            assert r["agree_mcp"] < 1e-9 and r["agree_scipy"] < 1e-9, "disagreement with the oracles"
    t1, t2 = bench_batch(rng, 3 if args.quick else 5)
    print(
        f"\nastar_batch, 32 maps of 256^2: 1 thread {t1 * ms:.1f} ms, 2 threads {t2 * ms:.1f} ms, "
        f"speed-up {t1 / t2:.2f}x"
    )


if __name__ == "__main__":
    main()
