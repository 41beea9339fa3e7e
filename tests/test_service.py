"""The HTTP service against a real server process on 127.0.0.1 (shipped models)."""

from __future__ import annotations

import http.client
import json
import subprocess
import sys
import time
from pathlib import Path

import pytest

from dray.datasets.cluster import free_port

from .conftest import EXAMPLES, run_dray

TACOMA = EXAMPLES / "tacoma_port_to_plateau_dc.geojson"



@pytest.fixture(scope="module")
def server():
    pytest.importorskip("fastapi")
    port = free_port()
    exe = Path(sys.executable).with_name("dray")
    proc = subprocess.Popen([str(exe), "serve", "--host", "127.0.0.1", "--port", str(port)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.time() + 60
    while time.time() < deadline:
        try:
            if _get(port, "/healthz")[0] == 200:
                break
        except OSError:
            time.sleep(0.2)
    else:
        proc.kill()
        pytest.fail(f"server did not start: {proc.stderr.read().decode()[-2000:]}")
    yield port
    proc.terminate()
    proc.wait(timeout=30)


def _req(port, method, path, body=None, headers=None):
    c = http.client.HTTPConnection("127.0.0.1", port, timeout=30)
    c.request(method, path, body=body, headers=headers or {})
    r = c.getresponse()
    data = r.read()
    c.close()
    return r.status, data


def _get(port, path):
    return _req(port, "GET", path)


def _post(port, path, obj):
    body = obj if isinstance(obj, (bytes, str)) else json.dumps(obj)
    return _req(port, "POST", path, body, {"Content-Type": "application/json"})


def test_service_predict_equals_cli(server):
    route = json.loads(TACOMA.read_text())
    st, data = _post(server, "/v1/predict", {"trips": [
        {"truck": "electric", "route": route, "payload_kg": 9000, "temp_c": 12.0},
        {"truck": "diesel", "route": route, "payload_kg": 9000, "temp_c": 12.0}]})
    assert st == 200, data
    pred = json.loads(data)["predictions"]
    for p, truck, key in ((pred[0], "electric", "energy_kwh"), (pred[1], "diesel", "fuel_l")):
        cli = run_dray("predict", str(TACOMA), "--truck", truck, "--payload-kg", "9000",
                       "--temp-c", "12", "--json")
        assert cli.returncode == 0, cli.stderr
        ref = json.loads(cli.stdout)
        assert p[key] == pytest.approx(ref[key], rel=1e-12)
        assert p["interval_low"] == pytest.approx(ref["interval_low"], rel=1e-12)
        assert p["model"] == ref["model"]


def test_service_feature_rows_and_models(server):
    st, data = _get(server, "/v1/models")
    assert st == 200
    info = json.loads(data)
    name = info["default"]["diesel"]
    card = info["models"][name]
    row = {f["name"]: 0.5 * (f["train_min"] + f["train_max"]) for f in card["features"]}
    st, data = _post(server, "/v1/predict", {"trips": [{"truck": "diesel", "features": row}]})
    assert st == 200, data
    assert json.loads(data)["predictions"][0]["fuel_l"] > 0


def test_service_energy_as_bare_number(server):
    st, data = _get(server, "/v1/energy?truck=electric&port=houston&distance_km=120&"
                            "payload_kg=12000&month=1&day_type=cold")
    assert st == 200
    value = float(data.decode())
    assert 100 < value < 400  # kWh for 120 km at ~1-3 kWh/km
    st2, data2 = _get(server, "/v1/energy?truck=electric&port=houston&distance_km=120&"
                              "payload_kg=12000&month=1&day_type=cold&per_100km=true")
    assert float(data2.decode()) == pytest.approx(value / 1.2, rel=0.02)


@pytest.mark.parametrize("body, status, match", [
    (b"{not json", 422, b"JSON"),
    ({"trips": [{"truck": "tram", "features": {}}]}, 422, b"truck"),
    ({"trips": [{"truck": "electric", "route": {"type": "LineString", "coordinates": [[0, 0]]}}]},
     422, b"fewer than 2 distinct points"),
    ({"trips": [{"truck": "electric", "payload_kg": "heavy", "route": {}}]}, 422, b"payload_kg"),
    ({"trips": [{"truck": "electric", "features": {"x": 1.0}}]}, 422, b"missing"),
    ({"trips": [{"truck": "electric", "model": "nope", "features": {}}]}, 404, b"unknown model"),
    ({"trips": []}, 422, b"trips"),
    ({"trips": [{"truck": "electric", "route": "/etc/passwd"}]}, 422, b"route"),
])
def test_service_bad_requests_are_4xx_and_server_keeps_serving(server, body, status, match):
    st, data = _post(server, "/v1/predict", body)
    assert st == status, data
    assert match in data
    assert _get(server, "/healthz")[0] == 200


def test_service_huge_body_is_refused(server):
    big = b'{"trips": [' + b" " * 3_000_000 + b"]}"
    st, data = _post(server, "/v1/predict", big)
    assert st == 413 and b"exceeds the limit" in data
    assert _get(server, "/healthz")[0] == 200


def test_service_energy_bad_query(server):
    st, data = _get(server, "/v1/energy?distance_km=900")
    assert st == 422
    st, data = _get(server, "/v1/energy?distance_km=50&port=atlantis")
    assert st == 422
