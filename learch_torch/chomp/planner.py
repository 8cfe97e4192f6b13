"""An arm planning setup in one object: robot, scene, distance field, CHOMP, its initialisers and the dense check.

This is what the Hydra config group ``arm`` builds (``conf/arm/wam.yaml``); the planning script and the
benchmark use it.
"""

from __future__ import annotations

import dataclasses
import functools
import time
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager

import torch
from torch import Tensor

from learch_torch.chomp.collision import CollisionReport, DenseCollisionChecker
from learch_torch.chomp.objective import ChompObjective, WorkspaceCost
from learch_torch.chomp.optimize import Chomp, ChompConfig, ChompResult, straight_line
from learch_torch.chomp.prior import SmoothnessPrior
from learch_torch.chomp.robot import ArmRobot
from learch_torch.chomp.rrt import RRTConfig, RRTResult, resample_path, rrt_connect
from learch_torch.chomp.scene import Scene
from learch_torch.chomp.sdf import SignedDistanceField, VoxelGrid
from learch_torch.threads import ThreadGovernor

__all__ = ["ArmPlanner", "INITS", "resolve_device", "torch_threads"]

INITS = ("line", "rrt", "auto")


def resolve_device(device: str) -> torch.device:
    """``"auto"`` is CUDA where present, else CPU; anything else is passed to ``torch.device``."""
    if device == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    return torch.device(device)


@contextmanager
def torch_threads(threads: int) -> Iterator[None]:
    """Run a block with ``threads`` torch CPU threads (0: leave torch's setting), restoring it afterwards."""
    if int(threads) != threads or threads < 0:
        raise ValueError(f"threads must be a non-negative integer, got {threads}")
    if threads == 0 or threads == torch.get_num_threads():
        yield
        return
    before = torch.get_num_threads()
    torch.set_num_threads(int(threads))
    try:
        yield
    finally:
        torch.set_num_threads(before)


class ArmPlanner:
    """Robot, scene, field, optimiser, initialisers and checker, with named end configurations.

    Args:
        robot: the arm.
        scene: the boxes.
        grid: voxel grid of the distance field; None fits one to the scene (the boxes as far as they come
            within the robot's reach plus the potential's width, voxels of ``voxel`` m or finer). An explicit
            grid must hold every box.
        prior: smoothness prior (fixes the number of free waypoints).
        objective: keyword arguments of :class:`ChompObjective` besides robot, field and prior.
        config: optimiser settings.
        configurations: named joint configurations (name -> m angles).
        upsample: interpolation factor of the dense check.
        margin: safety margin (m) of the dense check: success needs a clearance above it.
        init: default initialisation of :meth:`plan` (``line``, ``rrt`` or ``auto``).
        rrt: settings of the RRT-Connect initialiser.
        threads: torch CPU threads while planning (0: torch's setting), or ``auto``: before each plan, the cores
            other processes left free (:class:`~learch_torch.threads.ThreadGovernor`, as the trainer's
            ``torch_threads=auto``). The default 1 is robust and bitwise repeatable: the batch's operations are
            small (about fifty per iteration, thousands to a hundred thousand elements each), so on an idle
            2-core machine a second intra-op thread makes a batch 1.4-1.7x faster, while on a machine whose cores
            are busy it made the same batch 4-12x slower (its threads wait for a descheduled partner at every
            operation; docs/arm.md has the measurements).
        voxel: voxel edge (m) of a fitted grid.
        dtype: ``"float32"`` or ``"float64"``.
        device: ``"auto"``, ``"cpu"``, ``"cuda"``, ...
    """

    def __init__(
        self,
        robot: ArmRobot,
        scene: Scene,
        grid: VoxelGrid | None,
        prior: SmoothnessPrior,
        objective: Mapping | None = None,
        config: ChompConfig | None = None,
        configurations: Mapping[str, Sequence[float]] | None = None,
        upsample: int = 4,
        margin: float = 0.0,
        init: str = "auto",
        rrt: RRTConfig | None = None,
        threads: int | str = 1,
        voxel: float = 0.044,
        dtype: str = "float32",
        device: str = "auto",
    ):
        if dtype not in ("float32", "float64"):
            raise ValueError(f"dtype must be 'float32' or 'float64', got {dtype!r}")
        if init not in INITS:
            raise ValueError(f"init must be one of {INITS}, got {init!r}")
        if threads != "auto" and (
            isinstance(threads, (str, bool)) or int(threads) != threads or int(threads) < 0
        ):
            raise ValueError(f"threads must be a non-negative integer or auto, got {threads!r}")
        self.threads: int | str = threads if threads == "auto" else int(threads)
        self._governor: ThreadGovernor | None = None
        self.dtype = getattr(torch, dtype)
        self.device = resolve_device(device)
        self.robot = robot.to(self.device)
        self.scene = scene
        objective = dict(objective or {})
        if grid is None:
            center, radius = robot.reach()
            reach = radius + float(objective.get("epsilon", 0.2)) + 2 * voxel
            grid = VoxelGrid.fit(scene, voxel, (center - reach, center + reach), pad=2 * voxel)
            clip = True
        else:
            clip = False
        self.grid = grid
        with torch_threads(self.thread_count()):
            self.field = SignedDistanceField.from_scene(scene, grid, clip=clip).to(self.device)
        self.objective = ChompObjective(self.robot, self.field, prior.to(self.device), **objective)
        self.config = ChompConfig() if config is None else config
        self.checker = DenseCollisionChecker(scene, self.robot, upsample=upsample, margin=margin)
        self.init = init
        self.rrt = RRTConfig() if rrt is None else rrt
        self.configurations = {str(k): [float(v) for v in vals] for k, vals in (configurations or {}).items()}
        for name, q in self.configurations.items():
            if len(q) != self.robot.dof:
                raise ValueError(
                    f"configuration {name!r} has {len(q)} values, the robot {self.robot.dof} joints"
                )
        self.last_rrt: RRTResult | None = None

    def configuration(self, spec: str | Sequence[float]) -> Tensor:
        """A named configuration or explicit joint values, as an ``(m,)`` tensor of the planner's dtype.

        Raises:
            ValueError: an unknown name, the wrong number of values, a non-finite value or one outside the
                joint limits.
        """
        if isinstance(spec, str):
            if spec not in self.configurations:
                raise ValueError(f"unknown configuration {spec!r}; known: {sorted(self.configurations)}")
            spec = self.configurations[spec]
        try:
            values = [float(v) for v in spec]
        except (TypeError, ValueError) as err:
            raise ValueError(f"a configuration is a name or {self.robot.dof} numbers, got {spec!r}") from err
        if len(values) != self.robot.dof:
            raise ValueError(f"a configuration needs {self.robot.dof} values, got {len(values)}: {spec!r}")
        q = torch.tensor(values, dtype=self.dtype, device=self.device)
        if not bool(torch.isfinite(q).all()):
            raise ValueError(f"configuration {spec!r} has non-finite values")
        lo, hi = self.robot.limits(q)
        bad = torch.nonzero((q < lo) | (q > hi)).flatten().tolist()
        if bad:
            j = bad[0]
            raise ValueError(
                f"configuration {spec!r}: joint {j} ({self.robot.joint_names[j]}) = {float(q[j]):.4f} is outside "
                f"its limits [{float(lo[j]):.4f}, {float(hi[j]):.4f}]"
            )
        return q

    def optimizer(self, **overrides) -> Chomp:
        """A :class:`Chomp` with this planner's settings, some replaced (e.g. ``method="hmc"``)."""
        return Chomp(self.objective, dataclasses.replace(self.config, **overrides))

    def is_free(self, q: Tensor, margin: float | None = None) -> Tensor:
        """Collision test of the optimiser's model: body spheres against the distance field with clearance
        ``margin`` (m; default the optimiser's ``free_margin``), ``(N, m) -> (N,)`` bool. The RRT initialiser
        uses it."""
        margin = self.config.free_margin if margin is None else margin
        with torch.no_grad():
            x, _ = self.robot.body_points_planar(q)  # (3, N, P)
            d, _ = self.field.sample(x, need_grad=False)
            return (d - self.robot.radii(d)).amin(dim=-1) > margin

    def is_free_exact(self, q: Tensor, margin: float | None = None) -> Tensor:
        """Collision test of the dense check: the body's exact clearance to the boxes (the compiled kernel of
        :meth:`DenseCollisionChecker.clearance <learch_torch.chomp.collision.DenseCollisionChecker.clearance>`,
        float64 on the CPU, one call for the batch) above ``margin`` (m), ``(N, m) -> (N,)`` bool on the device of
        ``q``. The default margin is the larger of the dense check's ``margin`` and the optimiser's ``free_margin``:
        states tested at the RRT's ``resolution`` with a clearance of 0 leave edges that dip below it between the
        tested states (measured: 1 of 89 household RRT paths, by 0.4 mm). The RRT initialiser uses it with
        ``rrt.checker: exact``.
        """
        margin = max(self.checker.margin, self.config.free_margin) if margin is None else margin
        with torch.no_grad():
            clearance = self.checker.clearance(q.detach().cpu(), backend="kernel")
        return (clearance > margin).to(q.device)

    def thread_count(self) -> int:
        """Torch threads for the next operation: ``threads``, or with ``auto`` the cores of this process's CPUs
        that other processes left free since the previous call (at least 1)."""
        if self.threads != "auto":
            return int(self.threads)
        if self._governor is None:
            self._governor = ThreadGovernor()  # budget: every CPU this process may use
        return self._governor.choose()

    def verify(self, trajectory: Tensor) -> Tensor:
        """The dense check's verdict ``(N, T, m) -> (N,)`` bool: collision-free with ``margin``, within limits."""
        return self.checker.check(trajectory).success

    def rrt_path(
        self, start: Tensor, goal: Tensor, seeds: Tensor | None = None, margin: float | None = None
    ) -> RRTResult:
        """RRT-Connect with shortcutting between ``(B, m)`` ends (one batched search), its states and edges tested
        by ``rrt.checker``: :meth:`is_free_exact` (``exact``: the dense check's clearance above the larger of its margin and ``free_margin``) or
        :meth:`is_free` with ``margin`` (``model``: the optimiser's field; ``margin`` is that model's clearance and
        does not apply to ``exact``, whose paths are meant to pass the dense check)."""
        lo, hi = self.robot.limits(start)
        if self.rrt.checker == "exact":
            free = self.is_free_exact
        else:
            free = self.is_free if margin is None else functools.partial(self.is_free, margin=margin)
        with torch_threads(self.thread_count()):
            return rrt_connect(start, goal, free, lo, hi, seeds=seeds, config=self.rrt)

    def sample_init(
        self, start: Tensor, goal: Tensor, seeds: Tensor | None = None, margin: float | None = None
    ) -> tuple[Tensor, Tensor]:
        """RRT-Connect with shortcutting (10.3.3), as CHOMP's initial free waypoints.

        Args:
            start, goal: ``(B, m)``.
            seeds: ``(B,)`` integer seeds.
            margin: the clearance of the ``model`` checker (m, :meth:`is_free`); default the optimiser's
                ``free_margin``. The ``exact`` checker (``rrt.checker``) always uses
                :meth:`is_free_exact`'s default.

        Returns:
            ``((B, n, m) free waypoints, (B,) found)``; the straight line where no path was found. The full
            result is kept in :attr:`last_rrt`.
        """
        n = self.objective.waypoints
        res = self.rrt_path(start, goal, seeds, margin)
        self.last_rrt = res
        lengths = torch.full((start.shape[0],), res.path.shape[1], dtype=torch.int64, device=start.device)
        xi = resample_path(res.path, lengths, n + 2)[:, 1:-1]
        xi = torch.where(res.success.view(-1, 1, 1), xi, straight_line(start, goal, n))
        return xi, res.success

    def plan(
        self,
        start: Tensor,
        goal: Tensor,
        seeds: Tensor | None = None,
        init: str | Tensor | None = None,
        extra: WorkspaceCost | None = None,
        **overrides,
    ) -> tuple[ChompResult, CollisionReport]:
        """Plan B problems at once and check the results densely.

        Args:
            start, goal: ``(B, m)`` or ``(m,)`` configurations.
            seeds: ``(B,)`` integer seeds of the HMC noise, the restart perturbations and the RRT.
            init: ``"line"`` (the straight line), ``"rrt"`` (RRT-Connect plus shortcutting for every problem),
                ``"auto"`` (the straight line, and the RRT path for the restarts of a problem whose first
                attempt stays in collision; an RRT that finds nothing is run again, with a new seed, at the
                problem's next restart), or ``(B, n, m)`` free waypoints. Default: the planner's ``init``.
            extra: an optional extra workspace potential per problem (a cost field added to the objective,
                :class:`~learch_torch.chomp.objective.WorkspaceCost`); None plans exactly as without it.
            **overrides: :class:`ChompConfig` fields to replace.

        Returns:
            The optimiser's result (its ``seconds`` include the RRT's time) and the dense check of its
            trajectories. With restarts on (``restart_every > 0``) the dense check also decides during the run
            which chains still need a restart, so a returned ``success`` is never a trajectory the field alone
            called free.
        """
        start = torch.as_tensor(start, dtype=self.dtype, device=self.device)
        goal = torch.as_tensor(goal, dtype=self.dtype, device=self.device)
        if start.ndim == 1:
            start, goal = start.unsqueeze(0), goal.unsqueeze(0)
        init = self.init if init is None else init
        if isinstance(init, str) and init not in INITS:
            raise ValueError(f"init must be one of {INITS} or a tensor, got {init!r}")
        optimizer = self.optimizer(**overrides)
        optimizer.objective.check_problem(start, goal)
        B = start.shape[0]
        seeds = torch.arange(B, device=self.device) if seeds is None else seeds.to(self.device)
        with torch_threads(self.thread_count()):
            t0, c0 = time.perf_counter(), time.process_time()
            restart_base = None
            xi0 = None
            if isinstance(init, Tensor):
                xi0 = init.to(dtype=self.dtype, device=self.device)
            elif init == "rrt":
                xi0, _ = self.sample_init(start, goal, seeds)
            elif init == "auto":
                tries = torch.zeros(B, dtype=torch.int64, device=self.device)

                def restart_base(idx: Tensor) -> tuple[Tensor, Tensor]:
                    tries[idx] += 1  # a fresh RRT seed for every call on a problem
                    return self.sample_init(start[idx], goal[idx], seeds[idx] + 100_003 * tries[idx])

            verify = self.verify if optimizer.config.restart_every else None
            result = optimizer.plan(
                start, goal, init=xi0, seeds=seeds, verify=verify, restart_base=restart_base, extra=extra
            )
            report = self.checker.check(result.trajectory)
            result.seconds = time.perf_counter() - t0
            result.cpu_seconds = time.process_time() - c0
        return result, report
