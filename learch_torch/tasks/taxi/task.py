"""The taxi turn prediction task (thesis 9.5.2): a road network, trips of drivers with known destinations, which
segment the driver takes at the next intersection.

``task.model=maxent`` trains through ``learch-train`` (``learner.objective_kind=nll``): each trip is an example
over the network's directed segments whose planner is
:class:`~learch_torch.planning.soft_elements.SoftGraphPlanner`, the MaxEnt soft planner from the trip's origin
to its destination, so the objective is T x the trip's NLL under the MaxEnt path distribution.
``task.model=gibbs|iohc`` are the linear Gibbs (Eq. 9.1) and IOHC (Eq. 9.2) models with their own optimiser
(:func:`~learch_torch.iohc.graph_models.fit_graph_model`): the task fits them itself
(:class:`~learch_torch.core.task.SelfFitting`), so ``learch-train task=taxi task.model=iohc`` trains them and
``learch-evaluate`` / ``learch-predict`` use the checkpoints; ``scripts/repro_taxi.py`` compares them all.
``task.features=full`` adds a unique cost per segment (the thesis' Full models) to the 6 basic features.
``task.turn_features=true`` plans every model on the road network's line graph with turn costs (the turn angle
and its left / straight / right / U-turn bin, :mod:`~learch_torch.tasks.taxi.turns`); the decisions scored are
the same.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from learch_torch.core.cost_function import CostFunction
from learch_torch.core.example import Example, ExampleSet
from learch_torch.core.splits import SPLITS
from learch_torch.core.task import FitReport, FitRun, FittedModel, Prediction
from learch_torch.iohc.graph_models import (
    GraphDemos,
    check_trip,
    graph_model_steps,
    log_probs,
    next_turn_log_probs,
    per_step_nll,
    trip_value_features,
)
from learch_torch.iohc.optimize import GibbsModel
from learch_torch.planning.elements import ElementPlan, Visitation
from learch_torch.planning.soft import graph_gibbs_policy, graph_soft_cost_to_go
from learch_torch.planning.soft_elements import SoftGraphPlanner, SoftPlanDivergedError
from learch_torch.tasks.base import CachedRecords, check_query
from learch_torch.tasks.data_config import (
    check_choice,
    check_learner_defaults,
    parse_data_config,
    parse_fields,
)
from learch_torch.tasks.taxi.baselines import decision_scores
from learch_torch.tasks.taxi.data import (
    GeneratedTaxi,
    TaxiData,
    TaxiFolder,
    generate,
    read_directions,
    read_network,
    read_split,
)
from learch_torch.tasks.taxi.map_matching import MatchSettings
from learch_torch.tasks.taxi.network import BASE_FEATURES, RoadNetwork
from learch_torch.tasks.taxi.osm_data import osm_directions, read_osm_folder
from learch_torch.tasks.taxi.render import network_picture
from learch_torch.tasks.taxi.turns import (
    TURN_FEATURES,
    LineDemos,
    LineGraph,
    LineGraphPlanner,
    line_graph,
    line_next_turn_log_probs,
    line_policy,
    segment_directions,
)

MODELS = ("maxent", "gibbs", "iohc")
FEATURES = ("basic", "full")
FORMATS = ("folder", "osm")  # task.data.format: network.json + SPLIT.json | an OSM file + GPS traces


@dataclass(frozen=True)
class FitSettings:
    """Settings of the linear Gibbs / IOHC fit (``task.fit``; iterations: trainer.iterations).

    Args:
        lr: Adam step on the log-weights (:func:`~learch_torch.iohc.graph_models.fit_graph_model`).
        l2: ``l2/2 |w|^2`` on the per-segment weights (``task.features=full``).
        init_segment: starting per-segment weight (full).
    """

    lr: float = 0.1
    l2: float = 0.0
    init_segment: float = 0.01

    def __post_init__(self) -> None:
        for key in ("lr", "init_segment"):
            v = getattr(self, key)
            if not (isinstance(v, (int, float)) and np.isfinite(v) and v > 0):
                raise ValueError(f"task.fit.{key} must be > 0, got {v!r}")
        if not (isinstance(self.l2, (int, float)) and self.l2 >= 0):
            raise ValueError(f"task.fit.l2 must be >= 0, got {self.l2!r}")


class TaxiTask(CachedRecords[tuple[int, np.ndarray]]):
    """Taxi turn prediction on a road network.

    Queries: ``{"trip": [v0, ..., v_t], "destination": v}`` (intersection ids of the trip so far); answers the
    distribution over the out-segments of ``v_t`` (``next_turn``: segment, next intersection, probability).

    Args:
        model: ``maxent`` (a LEARCH cost function through the learner), ``gibbs`` or ``iohc`` (fitted by the
            task with ``fit``).
        data: ``root`` (a taxi data folder, see :mod:`learch_torch.tasks.taxi.data`; null: generate),
            ``generated`` (:class:`~learch_torch.tasks.taxi.data.GeneratedTaxi` fields), ``format`` (``folder``,
            or ``osm``: an OpenStreetMap file and GPS traces, :mod:`learch_torch.tasks.taxi.osm_data`) and
            ``matching`` (:class:`~learch_torch.tasks.taxi.map_matching.MatchSettings` fields, for ``osm``).
        temperature: T of the MaxEnt model (costs of the exp link start at 1 per feature unit).
        device: torch device of the features.
        features: ``basic`` (6 per segment) or ``full`` (plus a unique cost per segment).
        fit: :class:`FitSettings` of the gibbs / iohc models.
        learner_defaults: learner options this task sets by default
            (:data:`~learch_torch.tasks.data_config.LEARNER_DEFAULT_KEYS`, read by ``conf/learner/*.yaml``; a
            command-line ``learner.*`` still wins). ``novelty: 0``: the novelty prior lowered the validation
            turn log-probability of MaxEnt and made ``best.pt`` an early iterate (docs/taxi.md).
        turn_features: plan on the line graph with turn costs (:mod:`~learch_torch.tasks.taxi.turns`): the
            cost features are per turn (the entered segment's features plus ``TURN_FEATURES``).
    """

    Generated = GeneratedTaxi  # the fields of task.data.generated
    name = "taxi"
    headline_metrics = ("turn_accuracy", "turn_log_prob")
    query_keys = ("trip", "destination")
    query_help = {  # for learch-predict --help
        "trip": "the intersections driven so far [i, j, ...]",
        "destination": "the destination intersection",
    }
    data_format = TaxiFolder()

    def __init__(
        self,
        model: str = "maxent",
        data: dict[str, Any] | None = None,
        temperature: float = 0.5,
        device: str = "cpu",
        features: str = "basic",
        fit: dict[str, Any] | None = None,
        learner_defaults: dict[str, Any] | None = None,
        turn_features: bool = False,
    ) -> None:
        check_learner_defaults(learner_defaults)
        self.model = check_choice(model, MODELS, "task.model")
        self.root, self.generated = parse_data_config(data, GeneratedTaxi, extra=("format", "matching"))
        self.format = check_choice(dict(data or {}).get("format") or "folder", FORMATS, "task.data.format")
        self.matching = parse_fields(MatchSettings, dict(data or {}).get("matching"), "task.data.matching")
        if self.format == "osm" and not self.root:
            raise ValueError(
                "task.data.format=osm reads task.data.root: a folder with network.osm (or .graphml) and train/ "
                "val/ [test/] folders of GPS traces (docs/your_data.md)"
            )
        if not (np.isfinite(temperature) and temperature > 0):
            raise ValueError(f"task.temperature must be > 0, got {temperature!r}")
        self.temperature, self.device = float(temperature), device
        self.features = check_choice(features, FEATURES, "task.features")
        self.fit_settings = parse_fields(FitSettings, fit, "task.fit")
        if not isinstance(turn_features, bool):
            raise ValueError(f"task.turn_features must be true or false, got {turn_features!r}")
        self.turn_features = turn_features
        self._data: TaxiData | None = None
        self._line: LineGraph | None = None

    # ------------------------------------------------------------------ data
    @property
    def data(self) -> TaxiData:
        if self._data is None:
            if self.format == "osm" and self.root:
                osm, trips = read_osm_folder(self.root, self.matching)
                self._data = TaxiData(osm.network, trips, directions=osm_directions(osm))
            elif self.root:
                net = read_network(self.root)
                self._data = TaxiData(
                    net,
                    {
                        s: read_split(self.root, s, net)
                        for s in SPLITS
                        if (Path(self.root) / f"{s}.json").is_file()
                    },
                    directions=read_directions(self.root, net),
                )
            else:
                self._data = generate(self.generated)
        return self._data

    @property
    def network(self) -> RoadNetwork:
        return self.data.network

    def segment_features(self) -> np.ndarray:
        """(E, 6) basic or (E, 6 + E) full segment cost features (``task.features``)."""
        return self.network.features(self.features == "full")

    @property
    def line(self) -> LineGraph:
        """The road network's line graph (turn angles from the segments' end bearings)."""
        if self._line is None:
            net = self.network
            dirs = self.data.directions
            if dirs is None:
                dirs = segment_directions(net.xy, net.tail, net.head)
            self._line = line_graph(net.graph, dirs)
        return self._line

    def cost_features(self) -> np.ndarray:
        """The models' cost features: per segment (E, d), or with ``task.turn_features`` per line-graph element
        (M, d + 5) (:meth:`~learch_torch.tasks.taxi.turns.LineGraph.features`)."""
        seg = self.segment_features()
        return self.line.features(seg, len(BASE_FEATURES)) if self.turn_features else seg

    @property
    def first_segment_column(self) -> int:
        """The first per-segment indicator column of :meth:`cost_features` (``task.features=full``)."""
        return len(BASE_FEATURES) + (len(TURN_FEATURES) if self.turn_features else 0)

    def segment_costs(self, costs: np.ndarray) -> np.ndarray:
        """(E,) each segment's own cost from the model's costs (with turns: its start edge, no turn)."""
        if not self.turn_features:
            return costs
        return costs[self.line.num_turns : self.line.num_turns + self.network.num_edges]

    def read_records(self, split: str) -> list[tuple[int, np.ndarray]]:
        """The ``(driver, nodes)`` trips of ``ROOT/split.json`` (read with the network)."""
        if split not in self.data.trips:
            where = (
                f"{self.root}/{split}/ (GPS traces)" if self.format == "osm" else f"{self.root}/{split}.json"
            )
            raise FileNotFoundError(f"{where} does not exist")
        return self.data.trips[split]

    def generate_all(self) -> dict[str, list[tuple[int, np.ndarray]]]:
        """The generated network's trips, split in order."""
        return self.data.trips

    def trips(self, split: str) -> list[np.ndarray]:
        """The node sequences of the trips of ``split``."""
        return [n for _, n in self.records(split)]

    def describe(self, split: str) -> str:
        t = self.trips(split)
        return f"{split}: {len(t)} trips ({sum(len(x) - 1 for x in t)} turns) on {self.network.num_nodes} intersections, {self.network.num_edges} segments"

    def examples(self, split: str) -> ExampleSet:
        """One MaxEnt example per trip; all share the network's (E, d) segment feature block."""
        if self.model != "maxent":
            raise ValueError(
                f"task.model={self.model} is a linear Gibbs / IOHC model the task fits itself (TaxiTask.fit, as "
                "learch-train does): it has no LEARCH examples; task.model=maxent has"
            )
        net = self.network
        feats = torch.from_numpy(self.cost_features().astype(np.float32)).to(self.device)
        out = []
        for j, nodes in enumerate(self.trips(split)):
            e = net.graph.edge_between(nodes[:-1], nodes[1:])
            planner: SoftGraphPlanner | LineGraphPlanner
            if self.turn_features:
                e = self.line.trip_elements(e)
                planner = LineGraphPlanner(self.line, int(nodes[0]), int(nodes[-1]), self.temperature)
            else:
                planner = SoftGraphPlanner(
                    net.indptr, net.head, int(nodes[0]), int(nodes[-1]), self.temperature
                )
            idx, cnt = np.unique(e, return_counts=True)
            out.append(
                Example(
                    feats,
                    Visitation(idx, cnt.astype(np.float64)),
                    np.zeros(planner.num_elements),
                    planner,
                    f"{split}/{j}",
                    {"nodes": nodes},
                )
            )
        return ExampleSet.of(out)

    # ------------------------------------------------------------------ policy
    def turn_log_probs(
        self, costs: np.ndarray, nodes: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """MaxEnt turn log-probabilities of the decisions of one trip: (K, A) log p, (K,) chosen slot, (K, A) out-edges."""
        net = self.network
        acts, valid, _ = trip_value_features(net.graph, nodes)
        pol = self._policy(costs, int(nodes[-1]))
        if self.turn_features:
            prev = np.r_[-1, net.graph.edge_between(nodes[:-2], nodes[1:-1])]
            pol = pol[self.line.action_elements(prev, acts, valid)]
        else:
            pol = pol[acts]
        with np.errstate(divide="ignore"):
            logp = np.where(valid, np.log(pol), -np.inf)
        taken = net.graph.edge_between(nodes[:-1], nodes[1:])
        return logp, np.argmax(acts == taken[:, None], axis=1), acts

    def _policy(self, costs: np.ndarray, destination: int) -> np.ndarray:
        """The MaxEnt policy toward ``destination``: (E,) per segment, or (M,) per line-graph element."""
        if self.turn_features:
            return line_policy(self.line, costs, destination, self.temperature)
        net = self.network
        field = graph_soft_cost_to_go(net.indptr, net.head, costs, destination, temperature=self.temperature)
        if field.diverged:
            raise SoftPlanDivergedError(
                f"the learned costs are too small for task.temperature={self.temperature}"
            )
        return graph_gibbs_policy(field)

    shardable_metrics = True

    def metrics(
        self, examples: ExampleSet, costs: Sequence[np.ndarray], plans: Sequence[ElementPlan]
    ) -> dict[str, float]:
        """``turn_accuracy`` (most likely out-segment is the driver's) and ``turn_log_prob`` (mean log p of the
        driver's turns) of the MaxEnt policy over all decisions."""
        return self.combine_metrics(self.metric_parts(examples, costs, plans))

    def metric_parts(
        self, examples: ExampleSet, costs: Sequence[np.ndarray], plans: Sequence[ElementPlan]
    ) -> list[dict[str, float]]:
        """Per trip: correct most likely turns, the summed log-probability of its turns, and its decisions."""
        parts = []
        for ex, c in zip(examples, costs, strict=True):
            logp, chosen, _ = self.turn_log_probs(np.asarray(c, float), ex.info["nodes"])
            parts.append(
                {
                    "correct": float(decision_scores(logp, chosen)["turn_accuracy"].sum()),
                    "log_prob": float(logp[np.arange(len(chosen)), chosen].sum()),
                    "decisions": float(len(chosen)),
                }
            )
        return parts

    def combine_metrics(self, parts: Sequence[Mapping[str, float]]) -> dict[str, float]:
        """Accuracy and mean log-probability per decision over the trips whose parts are ``parts``."""
        correct, lp, n = 0.0, 0.0, 0.0
        for part in parts:
            correct += part["correct"]
            lp += part["log_prob"]
            n += part["decisions"]
        return _with_aliases({"turn_accuracy": correct / max(n, 1), "turn_log_prob": lp / max(n, 1)})

    def render(
        self, example: Example, costs: np.ndarray, aug_plan: ElementPlan | None, plan: ElementPlan | None
    ) -> np.ndarray:
        """The network (segments shaded by learned cost), the trip (cyan) and the most likely path (green)."""
        return self.picture(
            np.asarray(costs, float), example.info["nodes"], None if plan is None else plan.path
        )

    def picture(
        self, costs: np.ndarray, trip: np.ndarray, path: np.ndarray | None, size: int = 400
    ) -> np.ndarray:
        net = self.network
        seg = self.segment_costs(costs)
        return network_picture(net.xy, net.tail, net.head, net.length, seg, trip, path, size)

    def predict(
        self, model: CostFunction, query: Mapping[str, Any], base_dir: Path | None = None
    ) -> Prediction:
        """Answer ``{"trip": [v0, ..., v_t], "destination": v}`` with the MaxEnt next-turn distribution."""
        net = self.network
        trip, dest = self.parse_query(query)
        feats = torch.from_numpy(self.cost_features().astype(np.float32)).to(model.device)
        costs = model.costs(feats).detach().cpu().numpy().astype(np.float64)
        nodes = np.r_[trip, int(dest)]  # a dummy last node: the decision at trip[-1] is the trip's last one
        logp, _, acts = self.turn_log_probs_for(costs, trip, int(dest))
        p = np.exp(logp)
        order = np.argsort(-p)
        turns = [
            {"segment": int(acts[a]), "to": int(net.head[acts[a]]), "probability": float(p[a])}
            for a in order
            if p[a] > 0
        ]
        pic = self.picture(costs, nodes[:-1] if len(trip) > 1 else np.r_[trip, trip], None)
        return Prediction(
            {"trip": trip.tolist(), "destination": int(dest), "next_turn": turns}, {"network": pic}
        )

    def turn_log_probs_for(
        self, costs: np.ndarray, trip: np.ndarray, dest: int
    ) -> tuple[np.ndarray, None, np.ndarray]:
        """(A,) log p of the out-segments of the trip's last node toward ``dest`` and the (A,) segments."""
        g = self.network.graph
        pol = self._policy(costs, dest)
        acts, valid = g.out_edges(np.array([int(trip[-1])]))
        if self.turn_features:
            prev = g.edge_between(trip[-2:-1], trip[-1:]) if len(trip) > 1 else np.array([-1])
            pol = pol[self.line.action_elements(prev, acts, valid)]
        else:
            pol = pol[acts]
        with np.errstate(divide="ignore"):
            return np.where(valid[0], np.log(pol[0]), -np.inf), None, acts[0]

    def parse_query(self, query: Mapping[str, Any]) -> tuple[np.ndarray, int]:
        """The checked (K,) trip so far and the destination of a query."""
        net = self.network
        check_query(query, self.query_keys, "trip=[v0,...,vt] destination=V", self.query_keys, self.name)
        trip = np.asarray(query["trip"])
        if trip.ndim != 1 or trip.size < 1 or trip.dtype.kind not in "iu":
            raise ValueError(f"trip must be a non-empty list of intersection ids, got {query['trip']!r}")
        if trip.size > 1:
            trip = check_trip(net.graph, trip, "trip")
        dest = query["destination"]
        if isinstance(dest, bool) or not isinstance(dest, (int, np.integer)) or not 0 <= dest < net.num_nodes:
            raise ValueError(f"destination must be an intersection id in [0, {net.num_nodes}), got {dest!r}")
        if not 0 <= int(trip[-1]) < net.num_nodes:
            raise ValueError(f"trip: node {trip[-1]} is not in [0, {net.num_nodes})")
        if int(trip[-1]) == int(dest):
            raise ValueError("the trip already ends at its destination: there is no next turn")
        return trip.astype(np.int64), int(dest)

    # ------------------------------------------------------------------ the linear Gibbs / IOHC models (SelfFitting)
    def fits_itself(self) -> bool:
        """gibbs / iohc are fitted by :meth:`fit`, not by a LEARCH learner."""
        return self.model != "maxent"

    def demos(self, split: str) -> GraphDemos:
        """The trips of ``split`` for the linear models, on ``task.features`` (the line graph's with
        ``task.turn_features``)."""
        g, seg = self.network.graph, self.segment_features()
        if self.turn_features:
            return LineDemos(self.line, g, seg, self.cost_features(), self.trips(split))
        return GraphDemos(g, seg, self.trips(split))

    def initial_model(self) -> GibbsModel:
        d = self.cost_features().shape[1]
        w_c = np.ones(d)
        w_c[self.first_segment_column :] = self.fit_settings.init_segment
        return GibbsModel(self.model if self.model != "maxent" else "gibbs", w_c, np.ones(2), ())

    def fit_steps(self, run: FitRun) -> Iterator[FitReport]:
        """``fit_graph_model`` (log-weights, Adam steps on the per-decision NLL) on the train trips; the validation
        NLL per decision (``val/objective``) and turn accuracy reported after every iteration, with the
        optimiser state (log-weights, Adam moments) that ``run.resume`` continues from."""
        fs = self.fit_settings
        train, val = self.demos("train"), self.demos("val")
        k = self.first_segment_column
        mask = np.zeros(train.dims[1], bool)
        mask[k:] = True
        init = self.initial_model()

        def row(rec: dict[str, float] | None, model: GibbsModel) -> dict[str, float]:
            out: dict[str, float] = {}
            if rec is None:
                out["train/nll_per_step"] = per_step_nll(model, train)
            else:
                out["train/objective"] = rec["objective"]
                out["train/nll_per_step"] = rec["train_nll_per_step"]
                out["time/iteration"] = rec["seconds"]
            if val.num_steps:
                m = _with_aliases(_turns(log_probs(val, model), val.chosen))
                out.update({f"val/{key}": v for key, v in m.items()})
                out["val/objective"] = m["nll_per_step"]
            return out

        if run.resume is None:
            yield FitReport(0, row(None, init), init, {})
        steps = graph_model_steps(
            train,
            model=self.model,
            iterations=run.iterations,
            lr=fs.lr,
            l2=fs.l2,
            l2_mask=mask,
            init_c=init.w_c,
            resume=run.resume.state if run.resume is not None and run.resume.state else None,
            states=True,
        )
        for st in steps:
            yield FitReport(st.iteration, row(st.record, st.model), st.model, dict(st.state or {}))

    def fitted_from_state(self, state: dict[str, Any]) -> GibbsModel:
        model = GibbsModel.from_state_dict(state)
        d = self.cost_features().shape[1]
        if model.w_c.shape != (d,) or model.w_v.shape != (2,):
            raise ValueError(
                f"the saved weights have {model.w_c.size} cost / {model.w_v.size} value entries; this network with "
                f"task.features={self.features}{' task.turn_features=true' if self.turn_features else ''} has {d} "
                "cost features and 2 value features"
            )
        return model

    def evaluate_fitted(self, model: FittedModel, split: str) -> dict[str, Any]:
        """``turn_accuracy`` / ``next_step_accuracy`` and ``turn_log_prob`` / ``nll_per_step`` on ``split`` (the
        baselines come from :meth:`baseline_metrics`)."""
        assert isinstance(model, GibbsModel)
        demos = self.demos(split)
        out: dict[str, Any] = {"trips": len(demos.trips), "turns": demos.num_steps}
        out.update(_with_aliases(_turns(log_probs(demos, model), demos.chosen)))
        return out

    def baseline_metrics(self, split: str) -> dict[str, dict[str, float]]:
        """The turn metrics on ``split`` of the uniform guess (``random``), the shortest path (``shortest_path``)
        and the Markov model (``markov``) of :mod:`~learch_torch.tasks.taxi.baselines`, fitted on train (the
        Markov smoothing on val where there is one): learch-evaluate's ``baseline_NAME``."""
        from learch_torch.tasks.taxi.baselines import baseline_log_probs

        net = self.network
        demos, train = (GraphDemos(net.graph, net.features(False), self.trips(s)) for s in (split, "train"))
        val = (
            GraphDemos(net.graph, net.features(False), self.trips("val"))
            if "val" in self.data.trips
            else None
        )
        return {
            name: _with_aliases(_turns(logp, demos.chosen))
            for name, logp in baseline_log_probs(train, val, demos, net.length).items()
        }

    def predict_fitted(
        self, model: FittedModel, query: Mapping[str, Any], base_dir: Path | None = None
    ) -> Prediction:
        """Answer ``{"trip", "destination"}`` (as :meth:`predict`) with the Gibbs / IOHC next-turn distribution."""
        assert isinstance(model, GibbsModel)
        net = self.network
        trip, dest = self.parse_query(query)
        feats = self.cost_features()
        if self.turn_features:
            acts, logp = line_next_turn_log_probs(self.line, net.graph, feats, model, trip, dest)
        else:
            acts, logp = next_turn_log_probs(net.graph, feats, model, trip, dest)
        p = np.exp(logp)
        turns = [
            {"segment": int(acts[a]), "to": int(net.head[acts[a]]), "probability": float(p[a])}
            for a in np.argsort(-p)
            if p[a] > 0
        ]
        costs = feats @ model.w_c
        pic = self.picture(costs, trip if len(trip) > 1 else np.r_[trip, trip], None)
        return Prediction({"trip": trip.tolist(), "destination": dest, "next_turn": turns}, {"network": pic})


def _turns(logp: np.ndarray, chosen: np.ndarray) -> dict[str, float]:
    """Turn metrics with the baselines' tie rule (a tie among k most likely turns counts 1 / k)."""
    return {k: float(v.mean()) for k, v in decision_scores(logp, chosen).items()}


def _with_aliases(m: dict[str, float]) -> dict[str, float]:
    """Turn metrics with the pedestrian task's names beside them: ``nll_per_step`` = -``turn_log_prob`` (mean
    -log p per decision), ``next_step_accuracy`` = ``turn_accuracy``."""
    return {**m, "nll_per_step": -m["turn_log_prob"], "next_step_accuracy": m["turn_accuracy"]}
