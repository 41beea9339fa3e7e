"""Route and drive-cycle readers: formats, geometry, smoothing, and bad input."""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest

from dray.physics import DrayWarning, RouteError, parse_geojson, read_cycle, read_geojson
from dray.physics.geojson import parse_speed
from dray.physics.route import braking_envelope, build_route, geodesic_segments

from .conftest import EXAMPLES, cycle_files


def _line(coords, **props):
    return {"type": "Feature", "properties": props,
            "geometry": {"type": "LineString", "coordinates": coords}}


def _straight(n=50, dlat=0.001, ele=None):
    return [[-81.0, 32.0 + k * dlat] + ([ele(k)] if ele else []) for k in range(n)]


def test_route_geodesic_distance_meridian_degree():
    # one degree of latitude at 45 N on WGS84 is 111,132 m (Bowring / NGA tables)
    d, h = geodesic_segments(np.array([0.0, 0.0]), np.array([44.5, 45.5]))
    assert d[0] == pytest.approx(111_132, rel=2e-4)
    assert h[0] == pytest.approx(0.0, abs=1e-9)
    d, h = geodesic_segments(np.array([0.0, 0.01]), np.array([0.0, 0.0]))
    assert h[0] == pytest.approx(math.pi / 2)  # due east


def test_route_feature_collection_with_limits_stops_and_elevation():
    r = read_geojson(EXAMPLES / "savannah_port_to_i16_warehouse.geojson")
    assert 40_000 < r.length_m < 50_000
    assert r.stop_distance_m.size == 5 and r.stop_dwell_s.max() == 90.0  # gate dwell
    mph = r.speed_limit_mps / 0.44704
    assert mph.min() == pytest.approx(15, abs=0.01) and mph.max() == pytest.approx(70, abs=0.01)
    assert np.all(np.abs(np.tan(r.grade_rad)) < 0.05)  # coastal plain


def test_route_linestring_multilinestring_and_units():
    line = _straight(ele=lambda k: 3.0)
    a = parse_geojson(_line(line, maxspeed="45 mph"))
    b = parse_geojson({"type": "Feature", "properties": {"maxspeed": "45 mph"},
                       "geometry": {"type": "MultiLineString",
                                    "coordinates": [line[:25], line[24:]]}})
    assert a.length_m == pytest.approx(b.length_m, rel=1e-9)
    assert parse_speed("55 mph") == pytest.approx(55 * 0.44704)
    assert parse_speed("80") == pytest.approx(80 / 3.6)
    assert parse_speed("80 km/h") == pytest.approx(80 / 3.6)
    r = parse_geojson({"type": "FeatureCollection",
                       "features": [_line(_straight(ele=lambda k: 5.0), speed_limit_kph=50)]})
    assert r.speed_limit_mps[0] == pytest.approx(50 / 3.6)


def test_route_graphhopper_response():
    coords = _straight(ele=lambda k: 10.0)
    gh = {"paths": [{"points": {"type": "LineString", "coordinates": coords},
                     "details": {"max_speed": [[0, 20, 50], [20, 49, 90]]}}]}
    r = parse_geojson(gh)
    assert r.speed_limit_mps[0] == pytest.approx(50 / 3.6)
    assert r.speed_limit_mps[-1] == pytest.approx(90 / 3.6)


def test_route_missing_elevation_and_limits_warn_and_default():
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        r = parse_geojson(_line(_straight(), highway="residential"))
    msgs = [str(x.message) for x in w if issubclass(x.category, DrayWarning)]
    assert any("no elevation: assuming a flat road" in m for m in msgs)
    assert any("no speed limit on 100 %" in m for m in msgs)
    assert np.allclose(r.elevation_m, 0.0)
    assert r.speed_limit_mps[0] == pytest.approx(25 * 0.44704)


def test_route_smoothing_removes_spikes_with_a_warning():
    def ele(k):  # one GPS outlier of +30 m among vertices 22 m apart
        return 50.0 + (30.0 if k == 50 else 0.0)

    with pytest.warns(DrayWarning, match="removed a .* m spike at km 1.1"):
        r = parse_geojson(_line(_straight(n=100, dlat=0.0002, ele=ele), maxspeed="45 mph"))
    assert np.max(np.abs(np.tan(r.grade_rad))) < 0.2


@pytest.mark.parametrize("text, match", [
    ("{not json", "not valid JSON"),
    ('{"type": "FeatureCollection", "features": []}', "no LineString"),
    ('{"type": "LineString", "coordinates": [[-81.0, 32.0]]}', "fewer than 2 distinct points"),
    ('{"type": "LineString", "coordinates": [[-81.0, NaN], [-81.0, 32.1]]}', "not finite"),
    ('{"type": "LineString", "coordinates": [[-81.0, 95.0], [-81.0, 32.1]]}', "lat outside"),
    ('{"type": "Polygonal", "coordinates": []}', "unsupported GeoJSON type 'Polygonal'"),
    ('[1, 2, 3]', "expected a GeoJSON object"),
    ('{"type": "LineString", "coordinates": [["a", 1], [2, 3]]}', "is not \\[lon, lat\\]"),
])
def test_route_bad_geojson_is_a_clear_error(text, match):
    with pytest.raises(RouteError, match=match):
        parse_geojson(text, name="bad")


def test_route_forty_percent_grade_is_refused():
    # 40 % grade over 2 km: far beyond the 30 % bound even after smoothing
    coords = _straight(n=30, dlat=0.001, ele=lambda k: 0.4 * 111.0 * k)
    with pytest.raises(RouteError, match=r"grade 4\d\.\d % at km .* beyond the physical bound"):
        parse_geojson(_line(coords, maxspeed=50))


def test_route_bad_speed_limit():
    with pytest.raises(RouteError, match="maxspeed = 'fast'"):
        parse_geojson(_line(_straight(ele=lambda k: 0.0), maxspeed="fast"))


def test_route_braking_envelope_slows_before_lower_limits():
    v = np.full(200, 25.0)
    v[150:] = 10.0
    env = braking_envelope(v, 10.0, 0.5)
    # at the start of the slow zone the envelope equals the lower limit ...
    assert env[150] == pytest.approx(10.0)
    # ... and ahead of it, sqrt(v^2 + 2 b d)
    assert env[140] == pytest.approx(math.sqrt(100 + 2 * 0.5 * 100))
    assert env[0] == 25.0


@pytest.mark.parametrize("path", cycle_files(), ids=lambda p: p.stem)
def test_route_reads_reference_cycles(path):
    c = read_cycle(path)
    assert c.dt_s == 1.0 and c.speed_mps.min() >= 0
    r = c.as_route()
    assert r.length_m > c.distance_m


def test_route_cycle_plain_columns_and_errors(tmp_path):
    p = tmp_path / "c.csv"
    p.write_text("time_s,speed_mps,grade\n0,0,0\n1,1,0.01\n2,2,0.01\n")
    c = read_cycle(p)
    assert c.distance_m == pytest.approx(2.0)
    p.write_text("t,v\n0,0\n1,1\n")
    with pytest.raises(RouteError, match="columns"):
        read_cycle(p)
    p.write_text("time_s,speed_mps\n0,0\n1,-3\n")
    with pytest.raises(RouteError, match="speed -3 m/s"):
        read_cycle(p)
    with pytest.raises(RouteError, match="not found"):
        read_cycle(tmp_path / "nope.csv")


def test_route_example_files_are_valid_geojson():
    for f in EXAMPLES.glob("*.geojson"):
        obj = json.loads(f.read_text())
        assert obj["type"] == "FeatureCollection"
        assert obj["properties"]["synthetic"] is True


def test_route_smoothing_equals_scipy_gaussian_filter():
    from scipy.ndimage import gaussian_filter1d

    from dray.physics.route import smooth_elevation

    rng = np.random.default_rng(0)
    z = np.cumsum(rng.normal(0, 1, 3000)) + 40 * np.sin(np.arange(3000) / 50)
    for ds, win in ((10.0, 200.0), (10.0, 300.0), (25.0, 100.0)):
        ref = gaussian_filter1d(z, win / 4 / ds, mode="nearest")
        assert np.allclose(smooth_elevation(z, ds, win), ref, rtol=0, atol=1e-9)


def test_route_far_apart_points_are_refused_before_any_allocation():
    """Issue 10: a zig-zag of 3,000 points 1 deg apart (~270,000 km, a 55 kB body) took
    seconds and gigabytes and gave an absurd answer; now a RouteError naming the limit."""
    import time
    import tracemalloc

    from dray.physics.route import MAX_ROUTE_M

    coords = [[-81.0 + (k % 2), 32.0 + (k % 3) * 0.5, 10.0] for k in range(3000)]
    tracemalloc.start()
    t0 = time.perf_counter()
    with pytest.raises(RouteError, match=r"km long; the valid range is up to 1,500 km"):
        parse_geojson({"type": "LineString", "coordinates": coords})
    elapsed = time.perf_counter() - t0
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 50e6 and elapsed < 5.0
    assert MAX_ROUTE_M == 1_500_000.0


def test_route_grid_step_and_huge_numbers_are_clear_errors():
    line = {"type": "Feature", "properties": {"speed_limit_mph": 35},
            "geometry": {"type": "LineString", "coordinates": [[-81.0, 32.0, 5.0],
                                                               [-81.01, 32.01, 5.0]]}}
    with pytest.raises(RouteError, match=r"route grid step = 0\.001 m is outside the valid range"):
        parse_geojson(line, ds_m=0.001)
    huge = {"type": "LineString", "coordinates": [[10 ** 400, 32.0, 5.0], [-81.01, 32.01, 5.0]]}
    with pytest.raises(RouteError, match="too large for a coordinate"):
        parse_geojson(huge)
    with pytest.raises(RouteError, match="km long"):
        build_route([0.0, 2_000_000.0], [0.0, 0.0], [20.0, 20.0])


def test_route_cycle_with_a_huge_step_or_length_is_a_clear_error(tmp_path):
    """Issue 10: a cycle CSV with a 1e9 s step gave a traceback (MemoryError)."""
    p = tmp_path / "slow.csv"
    p.write_text("time_s,speed_mps\n0,10\n1000000000,10\n2000000000,10\n")
    with pytest.raises(RouteError, match=r"time step = 1e\+09 s is outside the valid range 0\.01\.\.60 s"):
        read_cycle(p)
    q = tmp_path / "far.csv"
    n = 200_000  # 200,000 s at 30 m/s = 6,000 km
    q.write_text("time_s,speed_mps\n" + "".join(f"{k},30\n" for k in range(n)))
    with pytest.raises(RouteError, match="covers 6,000 km; the valid range is up to 1,500 km"):
        read_cycle(q)


@pytest.mark.parametrize("obj, match", [
    ({"type": "GeometryCollection", "geometries": True}, "geometries must be an array"),
    ({"type": "GeometryCollection", "geometries": ["x"]}, "geometries must be an array"),
    ({"paths": [{"points": {"type": "LineString", "coordinates": [[-81, 32, 1], [-81.1, 32, 1]]},
                 "details": {"max_speed": [[0, 7, 50]]}}]}, r"interval \[0, 7\] is not a pair"),
    ({"paths": [{"points": {"type": "LineString", "coordinates": [[-81, 32, 1], [-81.1, 32, 1]]},
                 "details": {"max_speed": [[float("nan"), 1, 50]]}}]}, "is not a pair"),
    ({"paths": [{"points": {"type": "LineString", "coordinates": [[-81, 32, 1], [-81.1, 32, 1]]},
                 "details": "fast"}]}, "details must be an object"),
])
def test_route_malformed_geojson_is_a_route_error(obj, match):
    """Issue 10: these gave tracebacks (TypeError, AttributeError, IndexError)."""
    with pytest.raises(RouteError, match=match):
        parse_geojson(obj)


def test_route_deep_nesting_and_internal_property_names():
    deep = {"type": "LineString", "coordinates": [[-81, 32, 1], [-81.1, 32, 1]]}
    for _ in range(40):
        deep = {"type": "GeometryCollection", "geometries": [deep]}
    with pytest.raises(RouteError, match="nested deeper than 16 levels"):
        parse_geojson(deep)
    with pytest.raises(RouteError, match="nested too deeply"):
        parse_geojson("[" * 100_000 + "]" * 100_000)
    # a user property named like an internal one is just a property
    r = parse_geojson({"type": "Feature", "properties": {"_vertex_limits": "x", "maxspeed": 50},
                       "geometry": {"type": "LineString",
                                    "coordinates": [[-81, 32, 1], [-81.1, 32, 1]]}})
    assert np.allclose(r.speed_limit_mps, 50 / 3.6)
