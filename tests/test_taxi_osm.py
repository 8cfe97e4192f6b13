"""Drivers on an OpenStreetMap network from GPS traces (task=taxi task.data.format=osm): the OSM reader against
the map it was written from, the HMM matcher's Viterbi against brute-force enumeration, matched trips against
the simulated drives the traces were sampled from, the trace readers' refusals, and the CLI end to end."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from cli_runner import one_error, run_tools

pytest.importorskip("osmnx")

from learch_torch.io.notes import DataNote  # noqa: E402
from learch_torch.tasks.taxi import osm_fixture  # noqa: E402
from learch_torch.tasks.taxi.drivers import DriverConfig, make_world, simulate_trips  # noqa: E402
from learch_torch.tasks.taxi.map_matching import Matcher, MatchSettings, viterbi  # noqa: E402
from learch_torch.tasks.taxi.osm import (  # noqa: E402
    lanes_per_direction,
    need_osmnx,
    read_osm_network,
    road_category,
    speed_kmh,
)
from learch_torch.tasks.taxi.osm_data import read_osm_folder  # noqa: E402
from learch_torch.tasks.taxi.traces import Trace, read_csv, read_gpx, read_traces  # noqa: E402


@pytest.fixture(scope="module")
def fixture(tmp_path_factory):
    root = tmp_path_factory.mktemp("osm") / "data"
    osm_fixture.write_fixture(root)
    return root


@pytest.fixture(scope="module")
def osm(fixture):
    return read_osm_network(fixture / "network.osm")


def _haversine(lat1, lon1, lat2, lon2):
    p1, p2, dl = map(math.radians, (lat1, lat2, lon2 - lon1))
    a = math.sin((p2 - p1) / 2) ** 2 + math.cos(p1) * math.cos(p2) * math.sin(dl / 2) ** 2
    return 2 * 6371008.8 * math.asin(math.sqrt(a))


def _node_at(osm, lat, lon):
    """The network's intersection nearest to (lat, lon), projected independently of the reader."""
    _, pyproj = need_osmnx()
    x, y = pyproj.Transformer.from_crs("EPSG:4326", osm.crs, always_xy=True).transform(lon, lat)
    d = np.linalg.norm(osm.network.xy * 1000.0 + osm.origin - [x, y], axis=1)
    assert d.min() < 0.5, d.min()
    return int(d.argmin())


def _edge(osm, u, v):
    return int(osm.network.graph.edge_between(np.array([u]), np.array([v]))[0])


def test_the_osm_reader_gives_the_streets_of_the_map_with_their_tags(osm):
    net = osm.network
    # 5 x 6 intersections; the 4 corners join two streets each and are simplified away: 45 streets, one one-way
    assert (net.num_nodes, net.num_edges) == (26, 89)
    assert len(np.unique(net.road)) == 45
    lat, lon = osm_fixture.LAT0, osm_fixture.LON0
    dlat, dlon = osm_fixture.STEP_LAT, osm_fixture.STEP_LON
    a, b = _node_at(osm, lat + 2 * dlat, lon + dlon), _node_at(osm, lat + 2 * dlat, lon + 2 * dlon)
    e = _edge(osm, a, b)  # the primary avenue: maxspeed 50, 4 lanes (2 per direction)
    assert (net.category[e], net.speed[e], net.lanes[e]) == (2, 50.0, 2)
    assert net.length[e] * 1000 == pytest.approx(
        _haversine(lat + 2 * dlat, lon + dlon, lat + 2 * dlat, lon + 2 * dlon), rel=1e-3
    )
    c, d = _node_at(osm, lat + dlat, lon + 3 * dlon), _node_at(osm, lat + dlat, lon + 4 * dlon)
    assert _edge(osm, c, d) >= 0 and _edge(osm, d, c) < 0  # the one-way street
    s, t = _node_at(osm, lat, lon + dlon), _node_at(osm, lat + dlat, lon + dlon)
    k = _edge(osm, s, t)  # a secondary street, maxspeed "30 mph"
    assert (net.category[k], net.speed[k]) == (1, pytest.approx(30 * 1.609344))
    assert net.road[k] == net.road[_edge(osm, t, s)]  # both directions share one road
    # the curved street is longer than the straight line between its intersections
    u, v = _node_at(osm, lat + 3 * dlat, lon + dlon), _node_at(osm, lat + 3 * dlat, lon + 2 * dlon)
    assert net.length[_edge(osm, u, v)] > 1.05 * np.linalg.norm(net.xy[u] - net.xy[v])
    assert osm.notes == {"segments without a readable maxspeed (the category's speed used)": 51}


def test_tag_parsing():
    assert [
        road_category(h) for h in ("motorway_link", ["trunk", "primary"], "tertiary", "service", None)
    ] == [2, 2, 1, 0, 0]
    assert speed_kmh("50", 0) == (50.0, True) and speed_kmh(["20 mph", "30"], 0)[0] == pytest.approx(32.18688)
    assert speed_kmh("signals", 1) == (50.0, False) and speed_kmh(None, 2) == (80.0, False)
    assert lanes_per_direction("3", False, 0) == 2 and lanes_per_direction("3", True, 0) == 3
    assert lanes_per_direction(None, False, 2) == 3 and lanes_per_direction("0", False, 1) == 2


def test_viterbi_equals_brute_force_enumeration():
    rng = np.random.default_rng(0)
    for trial in range(30):
        sizes = rng.integers(1, 4, rng.integers(2, 6))
        emit = [rng.normal(size=c) for c in sizes]
        trans = [
            np.where(rng.random((a, b)) < 0.2, -np.inf, rng.normal(size=(a, b)))
            for a, b in zip(sizes[:-1], sizes[1:], strict=True)
        ]
        for t in trans:  # keep the chain unbroken: every state has a successor
            t[:, 0] = np.where(np.isfinite(t[:, 0]), t[:, 0], 0.0)

        def score(seq, emit=emit, trans=trans):
            return sum(emit[i][s] for i, s in enumerate(seq)) + sum(
                trans[i][seq[i], seq[i + 1]] for i in range(len(seq) - 1)
            )

        best = max(itertools.product(*(range(c) for c in sizes)), key=score)
        runs = viterbi(emit, trans)
        assert len(runs) == 1 and runs[0][0] == 0
        assert score(runs[0][1]) == pytest.approx(score(best)), trial


def test_viterbi_splits_where_nothing_follows():
    emit = [np.array([0.0, -1.0]), np.array([0.0]), np.array([-2.0, 0.0])]
    trans = [np.array([[0.0], [-1.0]]), np.full((1, 2), -np.inf)]
    assert viterbi(emit, trans) == [(0, [0, 0]), (2, [1])]


def _drives(osm, seed, count):
    """Simulated drives and their GPS traces, sampled from the map's own definition (not the reader's)."""
    rng = np.random.default_rng(seed)
    cfg = DriverConfig(drivers=3, min_hops=3)
    trips = simulate_trips(osm.network, make_world(osm.network, cfg, rng), cfg, count, rng)
    cells = osm_fixture.grid_cells(osm)
    out = []
    for driver, nodes in trips:
        fixes = osm_fixture.sample_fixes(osm_fixture.drive_lonlat(cells, nodes), 10.0, 4.0, rng)
        out.append((nodes, Trace(driver, fixes[:, 0], fixes[:, 1], "t")))
    return out


def test_matched_trips_are_the_drives_the_noisy_traces_were_sampled_from(osm):
    matcher = Matcher(osm, MatchSettings())
    drives = _drives(osm, 11, 25)
    for nodes, trace in drives:
        result = matcher.match(trace)
        assert result.splits == 0 and result.unmatched == 0
        assert [t.tolist() for t in result.trips] == [nodes.tolist()]


def test_a_trace_off_the_map_matches_nothing_and_a_gap_splits_a_trace(osm):
    matcher = Matcher(osm)
    far = Trace(
        0,
        np.full(5, osm_fixture.LAT0 - 0.02),
        np.linspace(osm_fixture.LON0, osm_fixture.LON0 + 0.004, 5),
        "far",
    )
    result = matcher.match(far)
    assert result.trips == [] and result.unmatched == 5
    for seed in range(20):  # two drives whose ends lie more than max_gap apart
        (n1, t1), (n2, t2) = _drives(osm, seed, 2)
        if np.hypot(t1.lat[-1] - t2.lat[0], (t1.lon[-1] - t2.lon[0]) * 0.67) * 111e3 > 250:
            break
    both = Trace(0, np.r_[t1.lat, far.lat, t2.lat], np.r_[t1.lon, far.lon, t2.lon], "two")
    result = Matcher(osm, MatchSettings(max_gap=200.0)).match(both)  # the far fixes dropped, then a gap
    assert result.unmatched == 5 and result.splits == 1
    assert [t.tolist() for t in result.trips] == [n1.tolist(), n2.tolist()]


def test_a_car_waiting_mid_street_is_one_pass_not_a_loop(osm):
    (nodes, trace), *_ = (d for d in _drives(osm, 21, 10) if len(d[0]) >= 3)
    rng = np.random.default_rng(4)
    k = (
        len(trace.lat) // 3
    )  # wait there for 30 fixes scattered by 8 m (a standing car's jitter and GPS noise)
    wait_lat = trace.lat[k] + rng.normal(0, 8 / 111e3, 30)
    wait_lon = trace.lon[k] + rng.normal(0, 8 / 74e3, 30)
    waiting = Trace(
        0, np.r_[trace.lat[:k], wait_lat, trace.lat[k:]], np.r_[trace.lon[:k], wait_lon, trace.lon[k:]], "w"
    )
    (trip,) = Matcher(osm).match(waiting).trips
    assert trip.tolist() == nodes.tolist()


def test_only_public_streets_for_cars_are_read_and_any_crs_becomes_utm(fixture, tmp_path):
    xml = (fixture / "network.osm").read_text()
    extra = (
        '<node id="2001" lat="48.1412" lon="11.5712"/><node id="2002" lat="48.1420" lon="11.5725"/>'
        '<way id="9001"><nd ref="2001"/><nd ref="2002"/><tag k="highway" v="footway"/></way>'
        '<way id="9002"><nd ref="1"/><nd ref="2002"/><tag k="railway" v="rail"/></way>'
        '<way id="9003"><nd ref="2"/><nd ref="2001"/><tag k="highway" v="residential"/><tag k="access" v="private"/></way>'
    )
    (tmp_path / "more.osm").write_text(xml.replace("</osm>", extra + "</osm>"))
    more = read_osm_network(tmp_path / "more.osm")
    assert (more.network.num_nodes, more.network.num_edges) == (26, 89)
    assert more.notes["edges of ways that are not public streets for cars dropped"] >= 3
    ox, _ = need_osmnx()
    graph = ox.project_graph(ox.graph_from_xml(fixture / "network.osm"), to_crs="EPSG:3857")  # Web Mercator
    ox.save_graphml(graph, tmp_path / "mercator.graphml")
    merc = read_osm_network(tmp_path / "mercator.graphml")
    osm = read_osm_network(fixture / "network.osm")
    assert merc.crs == osm.crs == "EPSG:32632"
    np.testing.assert_allclose(np.sort(merc.length_m), np.sort(osm.length_m), rtol=1e-6)


def test_sparse_fixes_are_joined_up_to_max_gap(osm):
    (nodes, trace), *_ = (d for d in _drives(osm, 22, 10) if len(d[0]) >= 5)
    sparse = Trace(0, trace.lat[::30], trace.lon[::30], "sparse")  # a fix every 300 m along the drive
    assert Matcher(osm, MatchSettings(max_gap=200.0)).match(sparse).splits > 0
    (trip,) = Matcher(osm, MatchSettings(max_gap=2000.0)).match(sparse).trips
    # every 300 m the fixes pin the drive down, between them the shortest drive stands in for it
    assert trip[0] == nodes[0] or trip[0] == nodes[1]


def test_trace_readers_and_their_refusals(tmp_path):
    gpx = tmp_path / "a.gpx"
    gpx.write_text(
        '<gpx xmlns="http://www.topografix.com/GPX/1/1"><trk><type>3</type><trkseg>'
        '<trkpt lat="48.1" lon="11.5"><time>2026-01-01T00:00:10Z</time></trkpt>'
        '<trkpt lat="48.2" lon="11.6"><time>2026-01-01T00:00:05Z</time></trkpt></trkseg></trk></gpx>'
    )
    (t,) = read_gpx(gpx)
    assert t.driver == 3 and t.lat.tolist() == [48.2, 48.1]  # sorted by time
    csv = tmp_path / "b.csv"
    csv.write_text(
        "Time,Latitude,Lng,driver,trip\n2026-01-01T00:00:02,48.3,11.7,1,x\n1,48.2,11.6,1,x\n0,48.0,11.5,2,y\n"
    )
    traces = read_csv(csv)
    assert sorted((x.driver, len(x.lat)) for x in traces) == [(1, 2), (2, 1)]
    assert read_traces(tmp_path)[0].source.startswith("a.gpx")
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "c.csv").write_text("time,lat,lon\n0,91,11\n")
    with pytest.raises(ValueError, match=r"c\.csv: line 2: lat 91\.0, lon 11\.0 are not WGS84 degrees"):
        read_traces(bad)
    (bad / "c.csv").write_text("time,lat\n0,48\n")
    with pytest.raises(ValueError, match=r"c\.csv: the header row needs a 'lon' column"):
        read_traces(bad)
    (bad / "c.csv").write_text("time,lat,lon\nnoon,48,11\n")
    with pytest.raises(ValueError, match=r"line 2: time 'noon' is neither seconds nor an ISO 8601"):
        read_traces(bad)
    (bad / "c.csv").unlink()
    (bad / "d.gpx").write_text("<gpx></gpx>")
    with pytest.raises(ValueError, match=r"d\.gpx: no track point"):
        read_traces(bad)
    with pytest.raises(FileNotFoundError, match="holds no .gpx or .csv trace files"):
        read_traces(tmp_path / "none")
    (bad / "d.gpx").unlink()
    (bad / "e.csv").write_text("time,lat,lon\nnan,48,11\n")
    with pytest.raises(ValueError, match=r"e\.csv: line 2: time 'nan' is not a finite number"):
        read_traces(bad)
    (bad / "e.csv").write_bytes("\ufefftime,lat,lon\n0,48,11\n".encode())  # a spreadsheet's byte-order mark
    assert len(read_traces(bad)[0].lat) == 1
    (bad / "e.csv").write_bytes("time,lat,lon,name\n0,48,11,M\xfcnchen\n".encode("latin-1"))
    with pytest.raises(ValueError, match=r"e\.csv: not UTF-8 text"):
        read_traces(bad)


def test_the_folder_reader_notes_what_it_drops_and_refuses_a_split_that_matches_nothing(fixture, tmp_path):
    with pytest.warns(
        DataNote, match=r"test: 13 traces -> 12 trips; 1 matched no street and were dropped \(lost\.gpx"
    ):
        _, trips = read_osm_folder(fixture)
    assert {s: len(t) for s, t in trips.items()} == {"train": 40, "val": 10, "test": 12}
    lost = tmp_path / "lost"
    (lost / "train").mkdir(parents=True)
    (lost / "network.osm").write_text((fixture / "network.osm").read_text())
    (lost / "train" / "lost.gpx").write_text((fixture / "test" / "lost.gpx").read_text())
    with pytest.raises(ValueError, match=r"train: none of its 1 traces matches a street .*radius=50\.0 m"):
        read_osm_folder(lost)


def test_train_evaluate_and_convert_from_the_cli(fixture, tmp_path):
    run = tmp_path / "run"
    common = ["task=taxi", "task.data.format=osm", f"task.data.root={fixture}"]
    jobs = [
        (
            "train",
            [
                *common,
                "learner.objective_kind=nll",
                "trainer.iterations=2",
                "logger=none",
                f"hydra.run.dir={run}",
            ],
            tmp_path,
        ),
        ("evaluate", [f"checkpoint={run / 'checkpoints' / 'best.pt'}", "split=test"], tmp_path),
        ("train", ["task=taxi", "task.data.format=osm", f"hydra.run.dir={tmp_path / 'no_root'}"], tmp_path),
    ]
    train, evaluate, no_root = run_tools(jobs, tmp_path / "jobs.json")
    assert train["rc"] == 0, train["stderr"]
    assert "note: " in train["stderr"] and "train: 40 traces -> 40 trips" in train["stderr"]
    assert evaluate["rc"] == 0 and '"turn_accuracy"' in evaluate["stdout"], evaluate["stderr"]
    assert "task.data.format=osm reads task.data.root" in one_error(no_root)
    assert not (tmp_path / "no_root").exists()
    from learch_torch.tools.make_data import main as make_data

    out = tmp_path / "converted"
    assert make_data(["taxi", "--from-osm", str(fixture), "--out", str(out)]) == 0
    from learch_torch.tasks.taxi.data import read_network, read_split

    net = read_network(out)
    direct = read_osm_folder(fixture)[1]
    assert [n.tolist() for _, n in read_split(out, "val", net)] == [n.tolist() for _, n in direct["val"]]
