"""Property-based checks (hypothesis): bad input never escapes as anything but dray's errors.

Over ``parse_geojson``, ``read_cycle``, ``dray.predict`` and the service's request model:
whatever the input, the call returns a finite result or raises a ``DrayError`` (or the
service model's ``ValidationError``), never another exception, never NaN or inf.
"""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dray.physics import DrayError, DrayWarning, parse_geojson, read_cycle

NUMBERS = st.one_of(
    st.integers(min_value=-10 ** 30, max_value=10 ** 30), st.sampled_from([10 ** 400, -10 ** 400]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=-200, max_value=200),
)
SCALARS = st.one_of(st.none(), st.booleans(), NUMBERS, st.text(max_size=8))
POSITION = st.lists(NUMBERS, min_size=0, max_size=4)
NEAR = st.lists(st.tuples(st.floats(-81.2, -81.0), st.floats(32.0, 32.2), st.floats(-10, 100)),
                min_size=0, max_size=12).map(lambda ps: [list(p) for p in ps])
COORDS = st.one_of(NEAR, st.lists(POSITION, max_size=6), SCALARS)
PROPS = st.dictionaries(st.sampled_from(["speed_limit_kph", "speed_limit_mph", "maxspeed",
                                         "highway", "stop", "dwell_s", "route",
                                         "_vertex_limits", "name"]),
                        SCALARS, max_size=4)


def geometry(children):
    return st.one_of(
        st.fixed_dictionaries({"type": st.sampled_from(["LineString", "MultiLineString",
                                                        "Point", "Polygon", "Nope"]),
                               "coordinates": st.one_of(COORDS, st.lists(COORDS, max_size=3))}),
        st.fixed_dictionaries({"type": st.just("GeometryCollection"),
                               "geometries": st.one_of(st.lists(children, max_size=3),
                                                       SCALARS)}),
    )


GEOMETRY = st.recursive(geometry(st.just({"type": "Point", "coordinates": [0.0, 0.0]})), geometry,
                        max_leaves=6)
FEATURE = st.fixed_dictionaries({"type": st.just("Feature"), "geometry": GEOMETRY,
                                 "properties": st.one_of(PROPS, SCALARS)})
GEOJSON = st.one_of(
    GEOMETRY, FEATURE,
    st.fixed_dictionaries({"type": st.just("FeatureCollection"),
                           "features": st.one_of(st.lists(FEATURE, max_size=4), SCALARS)}),
    st.fixed_dictionaries({"paths": st.one_of(
        st.lists(st.fixed_dictionaries({"points": st.one_of(GEOMETRY, SCALARS),
                                        "details": st.one_of(
                                            st.dictionaries(st.just("max_speed"),
                                                            st.lists(st.lists(SCALARS,
                                                                              max_size=4),
                                                                     max_size=4)),
                                            SCALARS)}), max_size=2),
        SCALARS)}),
    SCALARS, st.lists(SCALARS, max_size=3),
)

FUZZ = settings(max_examples=400, deadline=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])


def _finite_route(r) -> None:
    for a in (r.distance_m, r.elevation_m, r.grade_rad, r.speed_limit_mps, r.heading_rad,
              r.stop_distance_m, r.stop_dwell_s):
        assert np.all(np.isfinite(a))


@FUZZ
@given(GEOJSON)
def test_parse_geojson_only_raises_dray_errors(obj):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DrayWarning)
        try:
            r = parse_geojson(obj)
        except DrayError:
            return
    _finite_route(r)


@FUZZ
@given(st.recursive(st.one_of(st.just("[]"), st.just("{}"), st.just("1")),
                    lambda s: s.map(lambda x: f"[{x}]") | s.map(lambda x: f'{{"a": {x}}}'),
                    max_leaves=2000))
def test_parse_geojson_text_deeply_nested_is_a_dray_error(text):
    try:
        parse_geojson(text)
    except DrayError:
        return
    pytest.fail("nested non-GeoJSON text was accepted")


CELL = st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr),
                              st.integers(-10 ** 30, 10 ** 30).map(str), st.text(max_size=5))


@FUZZ
@given(st.sampled_from(["cycSecs,cycMps,cycGrade", "time_s,speed_mps,grade", "time_s,speed_mps",
                        "a,b", ""]),
       st.lists(st.lists(CELL, min_size=0, max_size=4), max_size=8))
def test_read_cycle_only_raises_dray_errors(tmp_path_factory, header, rows):
    f = tmp_path_factory.mktemp("cyc") / "c.csv"
    f.write_text(header + "\n" + "\n".join(",".join(r) for r in rows) + "\n")
    try:
        c = read_cycle(f)
    except DrayError:
        return
    assert np.all(np.isfinite(c.time_s)) and np.all(np.isfinite(c.speed_mps))


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.fixed_dictionaries({}, optional={
    "payload_kg": NUMBERS, "temp_c": NUMBERS, "wind_mps": NUMBERS, "wind_from_deg": NUMBERS,
    "battery_kwh": NUMBERS, "soc0": NUMBERS, "config": st.sampled_from(["container", "bobtail",
                                                                        "flatbed", "x"]),
    "truck": st.sampled_from(["electric", "diesel", "tram"])}))
def test_dray_predict_returns_finite_numbers_or_a_dray_error(kwargs):
    import dray

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DrayWarning)
        try:
            rows = dray.predict("examples/savannah_port_to_i16_warehouse.geojson", **kwargs)
        except DrayError:
            return
    for row in rows:
        for k, v in row.items():
            if isinstance(v, float):
                assert math.isfinite(v), (k, v)


@pytest.fixture(scope="module")
def service_app():
    from dray.surrogate.service import create_app

    return create_app()


@settings(max_examples=200, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(st.dictionaries(st.sampled_from(["truck", "payload_kg", "temp_c", "features", "route",
                                        "model", "config", "wind_mps", "soc0", "battery_kwh",
                                        "port", "month"]),
                       st.one_of(SCALARS, GEOJSON, st.dictionaries(st.text(max_size=6), NUMBERS,
                                                                   max_size=3)),
                       max_size=5))
def test_service_answers_4xx_or_finite_json_never_500(service_app, trip):
    """The real app in this process: any trip gives 200 with finite numbers or a 4xx."""
    from .test_service import _asgi

    body = json.dumps({"trips": [trip]}, default=str).encode()
    status, data = _asgi(service_app, "POST", "/v1/predict", body,
                         {"Content-Type": "application/json"})
    assert status in (200, 404, 413, 422), (status, data[:300])
    json.loads(data, parse_constant=lambda c: pytest.fail(f"{c} in the answer"))
