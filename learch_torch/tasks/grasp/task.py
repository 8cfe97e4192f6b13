"""The grasp-prediction task (thesis 6.5.2): objects and approach directions in, a Barrett-hand preshape out.

Each example is one object with one approach direction: its M = 2,496 elements are the cells of the preshape
grid, its features the PCA-projected ray features of each cell's resulting grasp configuration, its planner the
argmin over cells, its demonstration the demonstrated cell and its loss field the permutation fingertip loss of
Eq. 6.3 between every cell's configuration and the demonstrated one.

The PCA (15 directions) is fitted on the training split's raw ray features. It is task state that prediction on
new objects needs: :meth:`GraspTask.state_dict` / :meth:`GraspTask.load_state_dict` hold it (and the ``pca``
config entry accepts the same record), and without either the task refits it from its training split, a
deterministic function of the task config (exact, but it regenerates or rereads that split).
"""

from __future__ import annotations

import hashlib
import inspect
import json
import os
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np
import torch

from learch_torch.core.example import Example, ExampleSet
from learch_torch.planning.elements import ArgminPlanner, ElementPlan, Visitation
from learch_torch.tasks.base import CachedRecords, GeneratedSplits, check_query, query_path
from learch_torch.tasks.data_config import (
    check_counts,
    check_learner_defaults,
    check_trainer_defaults,
    parse_data_config,
    parse_fields,
    plain,
)
from learch_torch.tasks.grasp.controller import GraspSet, PreshapeGrid, simulate_grasps
from learch_torch.tasks.grasp.features import (
    PCAProjection,
    RaySet,
    contact_features,
    ray_features,
    ray_set,
)
from learch_torch.tasks.grasp.folder import Demonstration, GraspFolder, GraspRecord, check_grasp
from learch_torch.tasks.grasp.hand import BarrettHand
from learch_torch.tasks.grasp.loss import fingertip_loss
from learch_torch.tasks.grasp.objects import KINDS, GraspObject, ObjectField, generate_object, load_mesh
from learch_torch.tasks.grasp.quality import EXPERTS, cell_epsilon
from learch_torch.tasks.grasp.render import GREEN, RED, grasp_figure

__all__ = ["GeneratedData", "GraspTask", "random_approach"]

GROUPS = ("palm", "f1", "f2", "f3")
CACHE_VERSION = 2  # bump when the controller or the features change what a cached simulation holds


@dataclass(frozen=True)
class GeneratedData(GeneratedSplits):
    """The default benchmark: generated objects, each with demonstrations from several approach directions.

    Args:
        num_train, num_val, num_test: objects per split (kinds cycle through :data:`KINDS`).
        approaches_per_object: approach directions (examples) per object.
        seed: the generator seed (each split uses its own stream).
    """

    num_train: int = 12
    num_val: int = 3
    num_test: int = 6
    approaches_per_object: int = 2
    seed: int = 0

    def __post_init__(self) -> None:
        check_counts(self, (f.name for f in fields(self)))
        if self.approaches_per_object < 1:
            raise ValueError("task.data.generated.approaches_per_object must be at least 1")


def random_approach(rng: np.random.Generator) -> np.ndarray:
    """A unit approach direction, uniform on the sphere."""
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


@dataclass
class _Simulation:
    field: ObjectField | None  # None when read from the disk cache
    grasps: GraspSet
    raw: torch.Tensor  # (C, R) raw ray features


class GraspTask(CachedRecords[GraspRecord]):
    """Grasp prediction with a Barrett BH8-280 (thesis 6.5.2; docs/grasp.md).

    Args:
        data: ``root`` (a folder in the format of :mod:`learch_torch.tasks.grasp.folder`; null: generate) and
            ``generated`` (:class:`GeneratedData` fields).
        preshapes: :class:`~learch_torch.tasks.grasp.controller.PreshapeGrid` fields (24 x 13 x 8 = 2,496).
        closing_steps: proximal angles of the controller's closing table.
        contact_tolerance: clearance below which a link touches (m).
        voxel, margin: the objects' signed distance grids (m).
        rays: :func:`~learch_torch.tasks.grasp.features.ray_set` arguments.
        ray_scale, max_range: the ray response ``exp(-distance / ray_scale)`` and the ray length (m).
        pca_dim: PCA directions (15).
        contact_features: append the 20 contact features of
            :func:`~learch_torch.tasks.grasp.features.contact_features` (which groups touch, how far each finger
            closed, the cosines between contact normals and the distances between contacts of each pair) to the
            PCA-projected rays (features (C, pca_dim + 20), the default); false: the rays alone, as the thesis.
        pca: a fitted PCA as ``{"mean", "components"}`` (what :meth:`state_dict` returns), or null.
        loss_scale: multiplier of the Eq. 6.3 loss in metres (the margin in cost units; costs start at 1).
        friction: friction coefficient of the quality measure.
        expert: ``kind`` (``ferrari_canny``: :func:`~learch_torch.tasks.grasp.quality.expert_choice`, the
            default; ``teleoperator``: :func:`~learch_torch.tasks.grasp.quality.teleoperator_choice`) and that
            function's weights (``palm_weight``, ``centre_weight``, ``candidates``, ...).
        device: torch device of the fields, the controller and the features.
        cache_dir: a folder where every (object, approach) simulation and expert choice is stored, keyed by a
            hash of the mesh, the approach and every setting that changes them (null: memory only). Reruns
            then skip the controller, the rays and the expert.
        learner_defaults: learner options this task sets by default
            (:data:`~learch_torch.tasks.data_config.LEARNER_DEFAULT_KEYS`, read by ``conf/learner/*.yaml``; a
            command-line ``learner.*`` still wins). ``novelty: 0``: one demonstrated cell per example leaves
            too few rows for the prior's centres (docs/grasp.md).
        trainer_defaults: trainer options this task sets by default
            (:data:`~learch_torch.tasks.data_config.TRAINER_DEFAULT_KEYS`): ``monitor: val/fingertip_loss_cm``,
            the headline metric, picks ``best.pt``.
    """

    Generated = GeneratedData  # the fields of task.data.generated
    name = "grasp"
    query_keys = ("object", "approach", "units")
    query_help = {  # for learch-predict --help
        "object": "the object's mesh file (.obj, .stl, .ply, .off, .glb or .gltf)",
        "approach": "approach direction of the hand [x, y, z], towards the object centre",
        "units": "the mesh file's length unit: m (default), cm or mm; scaled to metres with a note",
    }
    headline_metrics = ("fingertip_loss_cm", "force_closure")

    def __init__(
        self,
        data: dict[str, Any] | None = None,
        preshapes: dict[str, Any] | None = None,
        closing_steps: int = 97,
        contact_tolerance: float = 0.004,
        voxel: float = 0.004,
        margin: float = 0.04,
        rays: dict[str, Any] | None = None,
        ray_scale: float = 0.02,
        max_range: float = 0.15,
        pca_dim: int = 15,
        contact_features: bool = True,
        pca: dict[str, Any] | None = None,
        loss_scale: float = 2.0,
        friction: float = 0.5,
        expert: dict[str, Any] | None = None,
        device: str = "cpu",
        cache_dir: str | None = None,
        learner_defaults: dict[str, Any] | None = None,
        trainer_defaults: dict[str, Any] | None = None,
    ) -> None:
        self.learner_defaults = check_learner_defaults(learner_defaults)
        self.trainer_defaults = check_trainer_defaults(trainer_defaults)
        self.root, self.generated = parse_data_config(data, GeneratedData)
        self.grid = parse_fields(PreshapeGrid, preshapes, "task.preshapes")
        for key, v in (
            ("loss_scale", loss_scale),
            ("ray_scale", ray_scale),
            ("voxel", voxel),
            ("max_range", max_range),
        ):
            if not (isinstance(v, (int, float)) and v > 0):
                raise ValueError(f"task.{key} must be > 0, got {v!r}")
        self.closing_steps = int(closing_steps)
        self.contact_tolerance = float(contact_tolerance)
        self.voxel, self.margin = float(voxel), float(margin)
        self.rays: RaySet = ray_set(**dict(rays or {}))
        self.ray_scale, self.max_range = float(ray_scale), float(max_range)
        self.pca_dim = int(pca_dim)
        if not isinstance(contact_features, bool):
            raise ValueError(f"task.contact_features must be true or false, got {contact_features!r}")
        self.contact_features = contact_features
        self.loss_scale = float(loss_scale)
        self.friction = float(friction)
        self.expert = dict(expert or {})
        self.expert_kind = str(self.expert.pop("kind", "ferrari_canny"))
        if self.expert_kind not in EXPERTS:
            raise ValueError(f"task.expert.kind must be one of {sorted(EXPERTS)}, got {self.expert_kind!r}")
        known = set(inspect.signature(EXPERTS[self.expert_kind]).parameters) - {
            "grasps",
            "center",
            "rho",
            "mu",
        }
        if set(self.expert) - known:
            raise ValueError(
                f"task.expert has keys {sorted(set(self.expert) - known)} that the {self.expert_kind} expert does "
                f"not take (it takes {sorted(known)}); replace the whole entry, e.g. task.expert='{{kind: "
                f"{self.expert_kind}}}'"
            )
        self.device = torch.device(device)
        self.hand = BarrettHand().to(self.device)
        self._pca = PCAProjection.from_state_dict(pca) if pca else None
        self._sims: dict[tuple[str, str, int], _Simulation] = {}
        self._fields: dict[tuple[str, str], ObjectField] = {}
        self.cache_dir = Path(cache_dir) if cache_dir else None

    # ------------------------------------------------------------------ protocol properties
    @property
    def data_format(self) -> GraspFolder:
        return GraspFolder()

    @property
    def num_cells(self) -> int:
        return self.grid.size

    # ------------------------------------------------------------------ state (the PCA)
    def state_dict(self) -> dict[str, Any]:
        """``{"pca": {"mean", "components"}}`` once fitted (JSON-able), else ``{}``."""
        return {} if self._pca is None else {"pca": self._pca.state_dict()}

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        if state.get("pca"):
            self._pca = PCAProjection.from_state_dict(state["pca"])

    def projection(self) -> PCAProjection:
        """The PCA, fitted on the training split's raw features if not given."""
        if self._pca is None:
            raw = [
                self._simulation("train", rec, j).raw
                for rec in self.records("train")
                for j in range(len(rec.grasps))
            ]
            if not raw:
                raise ValueError(
                    "the grasp task needs training examples to fit its PCA (task.data: train/ split)"
                )
            self._pca = PCAProjection.fit(torch.cat(raw), self.pca_dim)
        return self._pca

    # ------------------------------------------------------------------ simulation
    def field(self, obj: GraspObject) -> ObjectField:
        return ObjectField(obj, self.voxel, self.margin, device=self.device)

    def simulate(self, field: ObjectField, approach: np.ndarray) -> tuple[GraspSet, torch.Tensor]:
        """Every cell's configuration and raw ray features for one object field and approach."""
        with torch.no_grad():
            gs = simulate_grasps(
                self.hand, field, approach, self.grid, self.closing_steps, self.contact_tolerance
            )
            raw = ray_features(self.hand, field, gs, self.rays, self.ray_scale, self.max_range)
        return gs, raw

    def _field_of(self, split: str, rec: GraspRecord) -> ObjectField:
        key = (split, rec.name)
        if key not in self._fields:
            self._fields[key] = self.field(rec.obj)
        return self._fields[key]

    def _simulation(self, split: str, rec: GraspRecord, j: int) -> _Simulation:
        key = (split, rec.name, j)
        if key not in self._sims:
            approach = rec.grasps[j].approach
            skey = self._cache_key(rec.obj, approach)
            rkey = self._cache_key(rec.obj, approach, "rays", *self._ray_settings())
            stored, raw = self._load(skey), self._load(rkey)
            f = None
            if stored is not None:
                gs = GraspSet(**{f.name: stored[f.name].to(self.device) for f in fields(GraspSet)})
            else:
                f = self._field_of(split, rec)
                with torch.no_grad():
                    gs = simulate_grasps(
                        self.hand, f, approach, self.grid, self.closing_steps, self.contact_tolerance
                    )
                self._store(skey, asdict(gs))
            if raw is None:
                f = f or self._field_of(split, rec)
                with torch.no_grad():
                    features = ray_features(self.hand, f, gs, self.rays, self.ray_scale, self.max_range)
                self._store(rkey, {"raw": features})
            else:
                features = raw["raw"].to(self.device)
            self._sims[key] = _Simulation(f, gs, features)
        return self._sims[key]

    # ------------------------------------------------------------------ the disk cache
    def _ray_settings(self) -> list[Any]:
        rays = (self.rays.tip_dirs, self.rays.palm_origins, self.rays.palm_dirs)
        return [np.asarray(r, dtype=np.float64).round(12).tolist() for r in rays] + [
            self.ray_scale,
            self.max_range,
        ]

    def _cache_key(self, obj: GraspObject, approach: np.ndarray, *extra: Any) -> str | None:
        """Hash of the mesh, the approach and every controller setting (plus ``extra``: the rays of features,
        the expert's settings of its choice); None without a cache folder."""
        if self.cache_dir is None:
            return None
        h = hashlib.sha1(f"grasp-sim-v{CACHE_VERSION}".encode())
        mesh = obj.mesh
        h.update(np.ascontiguousarray(mesh.vertices, dtype=np.float64).tobytes())
        h.update(np.ascontiguousarray(mesh.faces, dtype=np.int64).tobytes())
        a = np.asarray(approach, dtype=np.float64)
        h.update((a / np.linalg.norm(a)).tobytes())
        settings = [asdict(self.grid), self.closing_steps, self.contact_tolerance, self.voxel, self.margin]
        settings += [str(self.device), *extra]
        h.update(json.dumps(settings, sort_keys=True, default=str).encode())
        return h.hexdigest()

    def _load(self, key: str | None) -> dict[str, Any] | None:
        if key is None or self.cache_dir is None:
            return None
        path = self.cache_dir / f"{key}.pt"
        if not path.is_file():
            return None
        try:
            return torch.load(path, map_location="cpu", weights_only=True)
        except Exception:  # a truncated file from an interrupted run: recompute it
            return None

    def _store(self, key: str | None, record: dict[str, Any]) -> None:
        if key is None or self.cache_dir is None:
            return
        self.cache_dir.mkdir(parents=True, exist_ok=True)
        path = self.cache_dir / f"{key}.pt"
        tmp = path.with_suffix(f".tmp{os.getpid()}")
        torch.save({k: (v.cpu() if isinstance(v, torch.Tensor) else v) for k, v in record.items()}, tmp)
        os.replace(tmp, path)  # atomic: readers never see half a file

    # ------------------------------------------------------------------ data
    def read_records(self, split: str) -> list[GraspRecord]:
        """The records under ``data.root``, each grasp checked against the preshape grid."""
        recs = self.data_format.read_split(self.root, split)
        for rec in recs:
            for i, g in enumerate(rec.grasps):
                self.grid.nearest(g.roll, g.spread, g.standoff, f"{split}/{rec.name}.json grasps[{i}]")
        return recs

    def generate_split(self, split: str) -> list[GraspRecord]:
        """Generated objects with the hidden expert's grasps (deterministic in the seed and the split)."""
        cfg = self.generated
        rng = cfg.rng(split)
        offset = int(rng.integers(len(KINDS)))
        out = []
        for k in range(cfg.count(split)):
            kind = KINDS[(offset + k) % len(KINDS)]
            obj = generate_object(kind, rng, name=f"{split}_{k:03d}_{kind}")
            rec = GraspRecord(obj.name, obj, [], {"epsilon": []})
            for j in range(cfg.approaches_per_object):
                a = random_approach(rng)
                rec.grasps.append(Demonstration(a, 0.0, 0.0, 0.0))  # placeholder until the expert chooses
                sim = self._simulation(split, rec, j)
                ekey = self._cache_key(obj, a, "expert", self.friction, *self._expert_settings())
                stored = self._load(ekey)
                if stored is None:
                    choice = self.choose(sim.grasps, obj)
                    eps = float(choice.epsilon[choice.cell])
                    if not np.isfinite(eps):  # an expert that does not compute epsilon
                        eps = cell_epsilon(sim.grasps, choice.cell, obj.center, obj.radius, self.friction)
                    stored = {"cell": int(choice.cell), "epsilon": eps}
                    self._store(ekey, stored)
                roll, spread, standoff = (float(v) for v in self.grid.values()[int(stored["cell"])])
                rec.grasps[j] = Demonstration(a, roll, spread, standoff)
                rec.expert["epsilon"].append(float(stored["epsilon"]))
            out.append(rec)
        return out

    def choose(self, grasps: GraspSet, obj: GraspObject):
        """The hidden expert's choice (:func:`~learch_torch.tasks.grasp.quality.expert_choice`)."""
        fn = EXPERTS[self.expert_kind]
        return fn(grasps, obj.center, obj.radius, self.friction, **self.expert)

    def _expert_settings(self) -> list[Any]:
        """What the expert's cached choice depends on (the Ferrari-Canny expert's key is as before kinds)."""
        return [self.expert] if self.expert_kind == "ferrari_canny" else [self.expert_kind, self.expert]

    def items(self, split: str) -> list[tuple[_Simulation, dict[str, Any]]]:
        """(simulation, info) of every (object, approach) of a split, the demonstration snapped to its cell."""
        out = []
        for rec in self.records(split):
            for j, g in enumerate(rec.grasps):
                sim = self._simulation(split, rec, j)
                cell = self.grid.nearest(g.roll, g.spread, g.standoff, f"{split}/{rec.name}.json grasps[{j}]")
                info = {
                    "record": rec.name,
                    "grasp": j,
                    "demo_index": cell,
                    "approach": g.approach,
                    "obj": rec.obj,
                }
                out.append((sim, info))
        return out

    def examples(self, split: str) -> ExampleSet:
        """One argmin :class:`Example` per (object, approach); all cells of the split in one feature block."""
        return self.build_examples(self.items(split), self.projection() if self.items(split) else None)

    def build_examples(
        self, items: Sequence[tuple[_Simulation, dict[str, Any]]], pca: PCAProjection | None
    ) -> ExampleSet:
        """Examples of ``items`` (from :meth:`items`) with features projected by ``pca``."""
        if not items:
            return ExampleSet([], [], [], [])
        feats = self.cell_features([s.raw for s, _ in items], [s.grasps for s, _ in items], pca)
        m = self.num_cells

        def make(i: int, f: torch.Tensor) -> Example:
            sim, info = items[i]
            demo_tips = sim.grasps.tips[info["demo_index"]]
            loss = fingertip_loss(demo_tips.double(), sim.grasps.tips.double()).cpu().numpy()
            return Example(
                features=f,
                demo=Visitation(np.array([info["demo_index"]]), np.array([1.0])),
                loss=self.loss_scale * loss,
                planner=ArgminPlanner(m),
                name=f"{info['record']}/{info['grasp']}",
                info={**info, "grasps": sim.grasps, "tip_loss": loss, "epsilon": {}},
            )

        n = len(items)
        return ExampleSet.from_blocks([feats], [0] * n, [m * i for i in range(n)], make, [m] * n)

    def cell_features(
        self, raw: Sequence[torch.Tensor], grasps: Sequence[GraspSet], pca: PCAProjection
    ) -> torch.Tensor:
        """(sum C_i, pca_dim [+ 20]) float32 features: the PCA-projected rays of every cell of every
        (raw (C_i, R), grasps) pair, with the contact features appended when ``contact_features`` is on."""
        feats = pca(torch.cat(list(raw)).double()).float().to(self.device)
        if self.contact_features:
            extra = torch.cat([contact_features(g).float().to(self.device) for g in grasps])
            feats = torch.cat([feats, extra], 1)
        return feats

    # ------------------------------------------------------------------ hooks for the trainer
    def epsilon(self, example: Example, cell: int) -> float:
        """Ferrari-Canny epsilon of one cell of an example (cached in its info)."""
        cache = example.info["epsilon"]
        if cell not in cache:
            obj = example.info["obj"]
            cache[cell] = cell_epsilon(example.info["grasps"], cell, obj.center, obj.radius, self.friction)
        return cache[cell]

    def metrics(
        self, examples: Sequence[Example], costs: Sequence[np.ndarray], plans: Sequence[ElementPlan]
    ) -> dict[str, float]:
        """Mean and median Eq. 6.3 fingertip loss (cm) of the chosen cells against the demonstrations, the
        fraction of chosen grasps that are force-closure, and their mean epsilon relative to the demonstrated
        grasps' (over examples whose demonstration is force-closure)."""
        if not examples:
            return {}
        loss = np.array(
            [100 * ex.info["tip_loss"][int(p.path[0])] for ex, p in zip(examples, plans, strict=True)]
        )
        eps = np.array([self.epsilon(ex, int(p.path[0])) for ex, p in zip(examples, plans, strict=True)])
        ref = np.array([self.epsilon(ex, ex.info["demo_index"]) for ex in examples])
        good = ref > 0
        out = {
            "fingertip_loss_cm": float(loss.mean()),
            "median_fingertip_loss_cm": float(np.median(loss)),
            "force_closure": float(np.mean(eps > 0)),
        }
        if good.any():
            out["quality_ratio"] = float(np.mean(eps[good] / ref[good]))
        return out

    baselines_fit_on_train = True  # fixed offset / cell and nearest neighbour are fitted on train

    def baselines(self, train: ExampleSet, examples: ExampleSet) -> dict[str, list[np.ndarray]]:
        """``fixed_cell`` (:meth:`fixed_cell`), and ``nearest_neighbour`` and ``regressor`` of
        :mod:`~learch_torch.tasks.grasp.baselines`, fitted on ``train``."""
        from learch_torch.tasks.grasp.baselines import baseline_costs

        return {"fixed_cell": self.fixed_cell(train, examples), **baseline_costs(self.grid, train, examples)}

    def fixed_cell(self, train: Sequence[Example], examples: Sequence[Any]) -> list[np.ndarray]:
        """The preshape cell with the least mean Eq. 6.3 loss over ``train``'s demonstrations, the same for every
        object and approach of ``examples`` (costs ``1 + rank / C`` of the C cells ranked by that loss)."""
        mean_loss = np.mean([ex.info["tip_loss"] for ex in train], axis=0)
        rank = np.empty(mean_loss.shape[0])
        rank[np.argsort(mean_loss, kind="stable")] = np.arange(mean_loss.shape[0])
        costs = 1.0 + rank / mean_loss.shape[0]
        return [costs.copy() for _ in examples]

    def hand_points(self, grasps: GraspSet, cell: int) -> tuple[np.ndarray, np.ndarray]:
        return grasps.points[cell].double().cpu().numpy(), self.hand.point_radius.cpu().numpy()

    def picture(
        self,
        obj: GraspObject,
        hands: Sequence[tuple[GraspSet, int, tuple]],
        label: str = "",
        costs: np.ndarray | None = None,
    ) -> np.ndarray:
        """A row of three views per (grasps, cell, colour) hand, with the learned ``costs`` of the cells."""
        mesh = obj.mesh
        drawn = [(*self.hand_points(g, c), col) for g, c, col in hands]
        cells = [c for _, c, _ in hands]
        return grasp_figure(
            np.asarray(mesh.vertices), np.asarray(mesh.faces), obj.center, drawn, cells, label, costs
        )

    def render(
        self, example: Example, costs: np.ndarray, aug_plan: ElementPlan | None, plan: ElementPlan | None
    ) -> np.ndarray:
        """Fig. 6.6: the demonstrated grasp (red, top row) and the learned one (green, bottom row), 3 views each."""
        info = example.info
        hands = [(info["grasps"], info["demo_index"], RED)]
        if plan is not None:
            hands.append((info["grasps"], int(plan.path[0]), GREEN))
        return self.picture(info["obj"], hands, f"{example.name}: demonstrated vs learned grasp", costs)

    # ------------------------------------------------------------------ inference
    def parse_query(
        self, query: Mapping[str, Any], base_dir: Path | None = None
    ) -> tuple[GraspObject, np.ndarray]:
        """The object (a mesh file) and unit approach of a query ``{"object": MESH, "approach": [x, y, z]}``, with
        an optional ``units`` (m, cm or mm: the mesh file's length unit; default m)."""
        check_query(
            query,
            ("object", "approach"),
            "object=MESH.obj|stl|ply|off|glb approach=[x,y,z] (towards the centre), optionally units=mm",
        )
        path = query_path(str(query["object"]), base_dir)
        a = _plain(query["approach"])
        g = check_grasp({"approach": a, "roll": 0.0, "spread": 0.0, "standoff": 0.0}, "query")
        return load_mesh(path, query.get("units")), g.approach

    def predict(self, model: Any, query: Mapping[str, Any], base_dir: Path | None = None):
        """The learned preshape for one object and approach.

        Returns:
            :class:`~learch_torch.core.task.Prediction` with answer ``{"object", "approach", "cell", "cost",
            "preshape": {"roll", "spread", "standoff"}, "joints": {name: rad}, "fingertips": [[x, y, z]] * 3,
            "contacts": [{"link", "point", "normal"}], "force_closure", "epsilon"}`` (object frame, metres,
            radians) and the picture ``grasp`` (three views of the hand on the object).
        """
        from learch_torch.core.task import Prediction

        obj, approach = self.parse_query(query, base_dir)
        f = self.field(obj)
        gs, raw = self.simulate(f, approach)
        feats = self.cell_features([raw], [gs], self.projection())
        with torch.no_grad():
            costs = model.costs(feats).detach().cpu().numpy()
        cell = int(np.argmin(costs))
        roll, spread, standoff = (float(v) for v in self.grid.values()[cell])
        q = self.hand.expand(gs.actuated[cell].double()).cpu().numpy()
        eps = cell_epsilon(gs, cell, obj.center, obj.radius, self.friction)
        contacts = [
            {
                "link": GROUPS[k],
                "point": gs.contact_points[cell, k].double().cpu().numpy().round(6).tolist(),
                "normal": gs.contact_normals[cell, k].double().cpu().numpy().round(6).tolist(),
            }
            for k in range(4)
            if bool(gs.contact[cell, k])
        ]
        answer = {
            "object": str(query["object"]),
            "approach": approach.round(9).tolist(),
            "cell": cell,
            "cost": float(costs[cell]),
            "preshape": {"roll": roll, "spread": spread, "standoff": standoff},
            "joints": {n: float(v) for n, v in zip(self.hand.joint_names, q, strict=True)},
            "fingertips": gs.tips[cell].double().cpu().numpy().round(6).tolist(),
            "contacts": contacts,
            "force_closure": bool(eps > 0),
            "epsilon": float(eps),
        }
        picture = self.picture(obj, [(gs, cell, GREEN)], f"{obj.name}: learned grasp", costs)
        return Prediction(answer, {"grasp": picture})


def _plain(value: Any) -> Any:
    """:func:`plain`, with the numbers of a list as floats."""
    value = plain(value)
    if isinstance(value, (list, tuple)):
        return [float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else v for v in value]
    return value
