"""HTTP service for the surrogate (FastAPI): ``dray serve``.

Endpoints::

    GET  /healthz            liveness and the loaded models
    GET  /v1/models          model cards (feature contract, metrics, interval)
    POST /v1/predict         {"trips": [...]}: each trip a GeoJSON route plus conditions, or a
                             complete feature row; answers the same objects as dray predict --json
    GET  /v1/energy?...      one trip from query parameters (a port's typical route of the
                             given distance and its weather); answers a bare number as text, so
                             a spreadsheet's WEBSERVICE() can call it
    GET  /docs, /openapi.json

Inputs are validated (4xx with a message), request bodies are limited in
size, and no file paths are accepted from clients.
"""

import json
import warnings
from pathlib import Path
from typing import Literal

import numpy as np
import pandas as pd
from pydantic import BaseModel, ConfigDict, Field

from dray.physics.errors import DrayError, DrayWarning

from .export import ModelError, Predictor, load_model

MAX_BODY_BYTES = 2_000_000
MAX_TRIPS = 1000


class Trip(BaseModel):
    model_config = ConfigDict(extra="forbid")
    truck: Literal["electric", "diesel"] = "electric"
    route: dict | None = Field(None, description="GeoJSON route (LineString, "
                               "MultiLineString, Feature or FeatureCollection)")
    features: dict[str, float] | None = Field(None, description="a complete feature row "
                                              "instead of a route (see /v1/models)")
    payload_kg: float | None = None
    gross_mass_kg: float | None = None
    config: Literal["container", "bobtail", "flatbed"] = "container"
    battery_kwh: float | None = None
    soc0: float | None = None
    temp_c: float | None = None
    port: Literal["savannah", "houston", "seattle_tacoma"] | None = None
    month: int | None = Field(None, ge=1, le=12)
    day_type: Literal["cold", "nominal", "hot"] | None = None
    wind_mps: float = Field(0.0, ge=0.0, le=40.0)
    wind_from_deg: float = Field(0.0, ge=-360.0, le=360.0)
    model: str | None = None
    strict: bool = False

class PredictRequest(BaseModel):
    model_config = ConfigDict(extra="forbid")
    trips: list[Trip] = Field(..., min_length=1, max_length=MAX_TRIPS)



def _load_all(model_dirs: list[Path | None]) -> tuple[dict[str, Predictor], dict[str, str]]:
    models: dict[str, Predictor] = {}
    default: dict[str, str] = {}
    for d in model_dirs:
        from .export import model_dir

        folder = model_dir(d)
        idx_f = folder / "models.json"
        if not idx_f.is_file():
            raise ModelError(f"no surrogate models in {folder} (no models.json)")
        idx = json.loads(idx_f.read_text())
        for name in idx.get("models", []):
            card = json.loads((folder / f"{name}.card.json").read_text())
            models[name] = load_model(d, card["truck"], name)
        for truck, name in idx.get("default", {}).items():
            default.setdefault(truck, name)
    return models, default


def create_app(model_dirs: list[Path | None] | None = None, max_body_bytes: int = MAX_BODY_BYTES):
    from fastapi import FastAPI, HTTPException, Query, Request
    from fastapi.responses import JSONResponse, PlainTextResponse

    models, default = _load_all(model_dirs or [None])
    app = FastAPI(title="dray surrogate service",
                  description="Trip energy of electric and diesel drayage trucks from ONNX "
                              "surrogate models.", version=_version())

    @app.middleware("http")
    async def limit_body(request: Request, call_next):
        length = request.headers.get("content-length")
        if length is not None and length.isdigit() and int(length) > max_body_bytes:
            return JSONResponse({"detail": f"request body of {length} bytes exceeds the limit of "
                                 f"{max_body_bytes} bytes"}, status_code=413)
        return await call_next(request)

    def pick(truck: str, name: str | None) -> Predictor:
        name = name or default.get(truck)
        if name not in models:
            raise HTTPException(404, f"unknown model '{name}'; available: "
                                     f"{', '.join(sorted(models))}")
        m = models[name]
        if m.card["truck"] != truck:
            raise HTTPException(422, f"model '{name}' is for the {m.card['truck']} truck")
        return m

    def predict_trip(t: Trip) -> dict:
        from .predict import UNITS, _weather

        m = pick(t.truck, t.model)
        key, unit = UNITS[t.truck]
        msgs: list[str] = []
        if (t.route is None) == (t.features is None):
            raise HTTPException(422, "give exactly one of 'route' and 'features'")
        if t.features is not None:
            missing = [n for n in m.feature_names if n not in t.features]
            extra = [n for n in t.features if n not in m.feature_names]
            if missing or extra:
                raise HTTPException(422, f"features: missing {missing or '[]'}, unknown "
                                         f"{extra or '[]'}; the contract is in /v1/models")
            X = pd.DataFrame([{n: t.features[n] for n in m.feature_names}])
            name, gross = "features", float(t.features.get("gross_mass_kg", np.nan))
        else:
            from dray.physics import make_vehicle, parse_geojson

            from .features import trip_features

            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always", DrayWarning)
                r = parse_geojson(t.route, name=str(t.route.get("name", "route")))
                veh = make_vehicle(t.truck, config=t.config, payload_kg=t.payload_kg,
                                   gross_mass_kg=t.gross_mass_kg, battery_kwh=t.battery_kwh,
                                   soc0=t.soc0)
                wx = _weather(r, t.temp_c, t.port, t.month, t.day_type, t.wind_mps,
                              t.wind_from_deg, None, None)
                X = trip_features(r, wx, veh)
            msgs += [str(w.message) for w in caught if issubclass(w.category, DrayWarning)]
            name, gross = r.name, veh.gross_mass_kg
        res = m.predict(X, strict=t.strict).iloc[0]
        return {"route": name, "truck": t.truck, key: float(res["energy"]),
                "per_100km": float(res["per_100km"]), "unit": unit,
                "per_100km_unit": f"{unit}/100 km", "interval_low": float(res["interval_low"]),
                "interval_high": float(res["interval_high"]),
                "interval_level": m.card["interval"]["level"],
                "distance_km": float(X.route_distance_km.iloc[0]), "gross_mass_kg": gross,
                "model": m.name, "warnings": msgs + list(res["warnings"])}

    @app.exception_handler(DrayError)
    async def dray_error(request, exc: DrayError):  # bad route, payload, range (--strict) ...
        return JSONResponse({"detail": str(exc)}, status_code=422)

    @app.get("/healthz")
    def healthz():
        return {"status": "ok", "models": sorted(models), "default": default}

    @app.get("/v1/models")
    def list_models():
        return {"default": default, "models": {n: m.card for n, m in models.items()}}

    @app.post("/v1/predict")
    async def predict(req: PredictRequest):  # CPU work of ~1 ms: no thread-pool hop
        return {"predictions": [predict_trip(t) for t in req.trips]}

    @app.get("/v1/energy", response_class=PlainTextResponse)
    def energy(truck: Literal["electric", "diesel"] = "electric",
               port: Literal["savannah", "houston", "seattle_tacoma"] = "savannah",
               distance_km: float = Query(..., ge=5.0, le=400.0),
               direction: Literal["outbound", "inbound"] = "outbound",
               payload_kg: float | None = Query(None, ge=0.0, le=25_000.0),
               config: Literal["container", "bobtail", "flatbed"] = "container",
               battery_kwh: float | None = Query(None, ge=100.0, le=1200.0),
               soc0: float | None = Query(None, ge=0.0, le=1.0),
               temp_c: float | None = Query(None, ge=-50.0, le=60.0),
               month: int | None = Query(None, ge=1, le=12),
               day_type: Literal["cold", "nominal", "hot"] = "nominal",
               per_100km: bool = False, model: str | None = None):
        """Energy of a typical route of the port (the trip's kWh or L) as a bare number."""
        from dray.datasets.ports import load_port
        from dray.datasets.routes import RouteSpec, route_geojson

        obj = route_geojson(load_port(port), RouteSpec(port, 0, 0, float(distance_km)), direction)
        t = Trip(truck=truck, route=obj, payload_kg=payload_kg, config=config,
                 battery_kwh=battery_kwh, soc0=soc0, temp_c=temp_c,
                 port=None if temp_c is not None else port,
                 month=None if temp_c is not None else (month or 1),
                 day_type=None if temp_c is not None else day_type, model=model)
        out = predict_trip(t)
        value = out["per_100km"] if per_100km else out["energy_kwh" if truck == "electric"
                                                        else "fuel_l"]
        return f"{value:.4f}"

    return app


def _version() -> str:
    import dray

    return dray.__version__
