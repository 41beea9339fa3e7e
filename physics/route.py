"""Routes and drive cycles: readers, resampling, smoothed grade, checks.

A :class:`Route` is sampled on a uniform distance grid: elevation, grade,
speed limit, heading, plus stop points where the truck must come to rest.  A
:class:`DriveCycle` (time, speed, grade) makes the trace speed the driver's
target instead of the speed limit.

Readers follow the pvlib naming: ``read_*`` takes a file, ``parse_*`` text or
objects; each returns the data with its metadata and warnings.
"""

from __future__ import annotations

import json
import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ._jit import jit
from .errors import DrayWarning, RouteError

MPH = 0.44704  # m/s per mph
KPH = 1.0 / 3.6

GRADE_LIMIT = 0.30  # |grade| beyond this after smoothing is not a road (physics.md section 1)
DEFAULT_DS_M = 10.0
DEFAULT_SMOOTH_M = 200.0
SPIKE_WARN_M = 15.0

# Default speed limits by context (OSM ``highway`` tag), typical US posted limits.
DEFAULT_LIMIT_MPH = {
    "motorway": 65.0, "trunk": 55.0, "primary": 45.0, "secondary": 40.0, "tertiary": 35.0,
    "residential": 25.0, "service": 15.0, "unclassified": 35.0, "port": 15.0,
}
DEFAULT_LIMIT_FALLBACK_MPH = 45.0

STOP_DWELL_S = {"signal": 30.0, "stop_sign": 3.0, "gate": 120.0, "stop": 20.0}

# WGS84
_A = 6378137.0
_F = 1.0 / 298.257223563
_E2 = _F * (2.0 - _F)


@dataclass(frozen=True)
class Route:
    """A route on a uniform distance grid (SI units)."""

    distance_m: np.ndarray
    elevation_m: np.ndarray
    grade_rad: np.ndarray
    speed_limit_mps: np.ndarray
    heading_rad: np.ndarray
    stop_distance_m: np.ndarray = field(default_factory=lambda: np.zeros(0))
    stop_dwell_s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    name: str = "route"
    metadata: dict = field(default_factory=dict)

    @property
    def length_m(self) -> float:
        return float(self.distance_m[-1])

    @property
    def ds_m(self) -> float:
        return float(self.distance_m[1] - self.distance_m[0])

    def __post_init__(self) -> None:
        n = self.distance_m.size
        if n < 2:
            raise RouteError(f"route '{self.name}' needs at least 2 grid points, got {n}")
        for nm in ("elevation_m", "grade_rad", "speed_limit_mps", "heading_rad"):
            a = getattr(self, nm)
            if a.shape != (n,):
                raise RouteError(f"route '{self.name}': {nm} has shape {a.shape}, expected ({n},)")
            if not np.all(np.isfinite(a)):
                raise RouteError(f"route '{self.name}': {nm} contains NaN or infinite values")
        if np.any(self.speed_limit_mps <= 0):
            k = int(np.argmax(self.speed_limit_mps <= 0))
            raise RouteError(f"route '{self.name}': speed limit {self.speed_limit_mps[k]:g} m/s "
                             f"at km {self.distance_m[k] / 1e3:.2f} must be positive")


@dataclass(frozen=True)
class DriveCycle:
    """A speed trace (the driver's target) with road grade, at a fixed time step."""

    time_s: np.ndarray
    speed_mps: np.ndarray
    grade: np.ndarray  # rise/run
    name: str = "cycle"
    metadata: dict = field(default_factory=dict)

    @property
    def dt_s(self) -> float:
        return float(self.time_s[1] - self.time_s[0])

    @property
    def distance_m(self) -> float:
        return float(np.trapezoid(self.speed_mps, self.time_s))

    def as_route(self, ds_m: float = 5.0) -> Route:
        """The road under the trace: grade mapped from time to the trace's own distance."""
        s = np.concatenate([[0.0], np.cumsum(0.5 * (self.speed_mps[1:] + self.speed_mps[:-1])
                                             * np.diff(self.time_s))])
        length = max(float(s[-1]), ds_m) + 2000.0  # room for overshoot past the trace's end
        grid = np.arange(0.0, length + ds_m, ds_m)
        # distance is non-decreasing; keep the last grade seen at each distance
        s_u, idx = np.unique(s, return_index=True)
        g = np.interp(grid, s_u, self.grade[idx])
        alpha = np.arctan(g)
        z = np.concatenate([[0.0], np.cumsum(np.sin(0.5 * (alpha[1:] + alpha[:-1])) * ds_m)])
        vmax = max(float(np.max(self.speed_mps)), 1.0) * 1.5
        return Route(grid, z, alpha, np.full(grid.size, vmax), np.zeros(grid.size),
                     name=self.name, metadata={"source": "drive cycle"})


# --------------------------------------------------------------------------- geometry
def geodesic_segments(lon_deg: np.ndarray, lat_deg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Segment lengths [m] and headings [rad, clockwise from north] on the WGS84 ellipsoid.

    Uses the local radii of curvature at each segment's mid-latitude
    (meridional M and prime-vertical N); for the short segments of a route
    polyline (< a few km) this matches Vincenty/Karney to better than 1e-5.
    """
    lat = np.radians(lat_deg)
    lon = np.radians(lon_deg)
    phi = 0.5 * (lat[1:] + lat[:-1])
    s2 = np.sin(phi) ** 2
    m = _A * (1.0 - _E2) / (1.0 - _E2 * s2) ** 1.5
    nn = _A / np.sqrt(1.0 - _E2 * s2)
    dlon = np.angle(np.exp(1j * (lon[1:] - lon[:-1])))
    dn = m * (lat[1:] - lat[:-1])
    de = nn * np.cos(phi) * dlon
    return np.hypot(dn, de), np.mod(np.arctan2(de, dn), 2.0 * math.pi)


def smooth_elevation(z: np.ndarray, ds_m: float, window_m: float = DEFAULT_SMOOTH_M) -> np.ndarray:
    """Gaussian smoothing of an elevation profile (sigma = window/4, edge values extended).

    The same filter as ``scipy.ndimage.gaussian_filter1d(z, sigma, mode="nearest")``
    (kernel truncated at 4 sigma; tested equal), written with numpy so that reading a
    route does not pay scipy's import time on the predict path.
    """
    z = np.asarray(z, float)
    sigma = max(window_m / 4.0 / ds_m, 1e-6)
    radius = int(4.0 * sigma + 0.5)
    if radius == 0:
        return z.copy()
    x = np.arange(-radius, radius + 1, dtype=float)
    w = np.exp(-0.5 * (x / sigma) ** 2)
    w /= w.sum()
    padded = np.concatenate([np.full(radius, z[0]), z, np.full(radius, z[-1])])
    return np.convolve(padded, w, mode="valid")


def build_route(distance_m, elevation_m, speed_limit_mps, heading_rad=None, stops=None, *,
                name: str = "route", ds_m: float = DEFAULT_DS_M,
                smooth_m: float = DEFAULT_SMOOTH_M, metadata: dict | None = None,
                step_limits: bool = True) -> Route:
    """Resample polyline data onto a uniform grid, smooth elevation, derive grade, check it.

    ``distance_m`` must increase; ``speed_limit_mps[i]`` applies from point i to
    point i+1 (piecewise constant) when ``step_limits``; ``stops`` is a
    sequence of ``(distance_m, dwell_s)``.  Warns when smoothing removed
    spikes larger than 15 m; raises :class:`RouteError` naming the place and
    value for grades beyond 30 % that remain after smoothing.
    """
    d = np.asarray(distance_m, float)
    z = np.asarray(elevation_m, float)
    vl = np.asarray(speed_limit_mps, float)
    if d.size < 2:
        raise RouteError(f"route '{name}' needs at least 2 points, got {d.size}")
    if not (np.all(np.isfinite(d)) and np.all(np.isfinite(z)) and np.all(np.isfinite(vl))):
        raise RouteError(f"route '{name}' contains NaN or infinite distance, elevation or limit")
    keep = np.concatenate([[True], np.diff(d) > 1e-6])
    d, z, vl = d[keep], z[keep], vl[keep]
    hd = None if heading_rad is None else np.asarray(heading_rad, float)[keep]
    if d.size < 2 or d[-1] - d[0] < 2 * ds_m:
        raise RouteError(f"route '{name}' is {d[-1] - d[0]:.1f} m long; at least {2 * ds_m:g} m "
                         "needed")
    d = d - d[0]
    grid = np.arange(0.0, d[-1] + 1e-9, ds_m)
    if grid[-1] < d[-1] - 1e-6:
        grid = np.append(grid, d[-1])
        grid = np.linspace(0.0, d[-1], grid.size)
    z_raw = np.interp(grid, d, z)
    zs = smooth_elevation(z_raw, grid[1] - grid[0], smooth_m)
    spike = np.abs(z_raw - zs)
    if spike.max() > SPIKE_WARN_M:
        k = int(np.argmax(spike))
        warnings.warn(f"route '{name}': elevation smoothing removed a {spike[k]:.0f} m spike at "
                      f"km {grid[k] / 1e3:.2f} (raw GPS/DEM noise?)", DrayWarning, stacklevel=2)
    grade = np.gradient(zs, grid)
    bad = np.abs(grade) > GRADE_LIMIT
    if np.any(bad):
        k = int(np.argmax(np.abs(grade)))
        raise RouteError(f"route '{name}': grade {grade[k] * 100:.1f} % at km {grid[k] / 1e3:.2f} "
                         f"is beyond the physical bound of +-{GRADE_LIMIT * 100:.0f} % after "
                         f"{smooth_m:g} m smoothing")
    if step_limits:
        idx = np.clip(np.searchsorted(d, grid, side="right") - 1, 0, d.size - 1)
        vlim = vl[idx]
    else:
        vlim = np.interp(grid, d, vl)
    if hd is None:
        heading = np.zeros(grid.size)
    else:
        idx = np.clip(np.searchsorted(d, grid, side="right") - 1, 0, d.size - 1)
        heading = hd[idx]
    st = sorted((float(a), float(b)) for a, b in (stops or []))
    for sd, dw in st:
        if not (0.0 <= sd <= grid[-1] + 1e-6) or not (0.0 <= dw <= 3600.0):
            raise RouteError(f"route '{name}': stop at {sd:.1f} m with dwell {dw:g} s is outside "
                             f"the route (0..{grid[-1]:.0f} m) or dwell range 0..3600 s")
    return Route(grid, zs, np.arctan(grade), vlim, heading,
                 np.array([a for a, _ in st], float), np.array([b for _, b in st], float),
                 name=name, metadata=dict(metadata or {}))


def flat_route(length_m: float, speed_limit_mps: float, *, grade: float = 0.0,
               ds_m: float = DEFAULT_DS_M, name: str = "flat", heading_rad: float = 0.0) -> Route:
    """A straight route of constant grade and limit (closed-form test cases)."""
    grid = np.arange(0.0, length_m + 1e-9, ds_m)
    alpha = math.atan(grade)
    return Route(grid, grid * math.sin(alpha), np.full(grid.size, alpha),
                 np.full(grid.size, float(speed_limit_mps)), np.full(grid.size, heading_rad),
                 name=name, metadata={"source": "synthetic"})


# --------------------------------------------------------------------------- speed limits
def parse_speed(value: Any, where: str = "maxspeed") -> float | None:
    """An OSM-style ``maxspeed`` ("55 mph", "80", "80 km/h", 88.5) in m/s; None if absent."""
    if value is None:
        return None
    if isinstance(value, bool):
        raise RouteError(f"{where} = {value!r} is not a speed")
    if isinstance(value, (int, float)):
        v = float(value) * KPH
    else:
        txt = str(value).strip().lower()
        if txt in ("", "none", "signals", "walk", "variable"):
            return None
        unit = KPH
        for suffix, u in (("mph", MPH), ("km/h", KPH), ("kmh", KPH), ("kph", KPH)):
            if txt.endswith(suffix):
                txt, unit = txt[: -len(suffix)].strip(), u
                break
        try:
            v = float(txt) * unit
        except ValueError:
            raise RouteError(f"{where} = {value!r} is not a speed (expected e.g. '55 mph' or "
                             "'80' km/h)") from None
    if not (1.0 <= v <= 60.0):
        raise RouteError(f"{where} = {value!r} is outside the valid range 4..216 km/h")
    return v


def _feature_limit(props: dict, where: str) -> tuple[float | None, str]:
    for key, unit in (("speed_limit_kph", KPH), ("speed_limit_mph", MPH), ("speed_limit_mps", 1.0)):
        if key in props and props[key] is not None:
            val = props[key]
            if isinstance(val, bool) or not isinstance(val, (int, float)):
                raise RouteError(f"{where}.{key} = {val!r} is not a number")
            v = float(val) * unit
            if not (1.0 <= v <= 60.0):
                raise RouteError(f"{where}.{key} = {val!r} is outside the valid range 4..216 km/h")
            return v, key
    if "maxspeed" in props:
        v = parse_speed(props["maxspeed"], f"{where}.maxspeed")
        if v is not None:
            return v, "maxspeed"
    return None, ""


# --------------------------------------------------------------------------- GeoJSON
def read_geojson(path: str | Path, **kwargs) -> Route:
    """Read a route from a GeoJSON (RFC 7946) or GraphHopper JSON file; see :func:`parse_geojson`."""
    p = Path(path)
    if not p.exists():
        raise RouteError(f"route file not found: {p}")
    if p.is_dir():
        raise RouteError(f"route path is a directory, expected a .geojson file: {p}")
    try:
        text = p.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise RouteError(f"route file {p} is not UTF-8 text") from None
    return parse_geojson(text, name=kwargs.pop("name", p.stem), **kwargs)


def parse_geojson(text_or_obj: str | dict, *, name: str = "route", ds_m: float = DEFAULT_DS_M,
                  smooth_m: float = DEFAULT_SMOOTH_M) -> Route:
    """Parse GeoJSON text/object into a :class:`Route`.

    Accepts ``LineString``, ``MultiLineString``, a ``Feature`` or a
    ``FeatureCollection`` of them (joined in order), coordinates
    ``[lon, lat]`` or ``[lon, lat, elevation_m]``; per-feature properties
    ``speed_limit_kph`` / ``speed_limit_mph`` / ``maxspeed`` (OSM style) and
    ``highway`` (context for a default limit).  ``Point`` features with a
    ``stop`` property (``signal``, ``stop_sign``, ``gate``, ``stop``) and an
    optional ``dwell_s`` become stop points, projected to the nearest vertex.
    GraphHopper responses (``paths[0].points`` as GeoJSON,
    ``details.max_speed`` as ``[from, to, km/h]``) are accepted too.
    """
    if isinstance(text_or_obj, str):
        try:
            obj = json.loads(text_or_obj)
        except json.JSONDecodeError as exc:
            raise RouteError(f"route '{name}' is not valid JSON: {exc.msg} at line {exc.lineno} "
                             f"column {exc.colno}") from None
    else:
        obj = text_or_obj
    if not isinstance(obj, dict):
        raise RouteError(f"route '{name}': expected a GeoJSON object, got {type(obj).__name__}")
    segments: list[tuple[np.ndarray, dict]] = []
    points: list[tuple[np.ndarray, dict]] = []
    if "paths" in obj:
        segments = _graphhopper(obj, name)
    else:
        _collect(obj, {}, segments, points, name)
    if not segments:
        raise RouteError(f"route '{name}' has no LineString or MultiLineString geometry")
    coords_l, limits, contexts, has_ele = [], [], [], []
    for coords, props in segments:
        where = f"route '{name}' feature {len(coords_l)}"
        lim_per_vertex = props.pop("_vertex_limits", None)
        lim, _ = _feature_limit(props, where) if lim_per_vertex is None else (None, "")
        coords_l.append(coords[:, :2])
        has_ele.append(coords.shape[1] >= 3)
        if lim_per_vertex is not None:
            limits.append(lim_per_vertex)
        else:
            limits.append(np.full(coords.shape[0], np.nan if lim is None else lim))
        ctx = props.get("highway")
        contexts.append(np.full(coords.shape[0], str(ctx) if ctx else "", dtype=object))
    ll = np.vstack(coords_l)
    if ll.shape[0] < 2 or np.all(np.abs(np.diff(ll, axis=0)) < 1e-9):
        raise RouteError(f"route '{name}' has fewer than 2 distinct points")
    if not all(has_ele):
        ele = np.zeros(ll.shape[0])
        if any(has_ele):
            raise RouteError(f"route '{name}': some features have elevation and some do not")
        warnings.warn(f"route '{name}' has no elevation: assuming a flat road", DrayWarning,
                      stacklevel=2)
    else:
        ele = np.concatenate([c[:, 2] for c, _ in segments])
    lim = np.concatenate(limits)
    ctx = np.concatenate(contexts)
    # drop repeated vertices (feature joints)
    seg, head = geodesic_segments(ll[:, 0], ll[:, 1])
    keep = np.concatenate([[True], seg > 1e-3])
    ll, ele, lim, ctx = ll[keep], ele[keep], lim[keep], ctx[keep]
    if ll.shape[0] < 2:
        raise RouteError(f"route '{name}' has fewer than 2 distinct points")
    seg, head = geodesic_segments(ll[:, 0], ll[:, 1])
    dist = np.concatenate([[0.0], np.cumsum(seg)])
    heading = np.append(head, head[-1])
    missing = ~np.isfinite(lim)
    if np.any(missing):
        defaults = np.array([DEFAULT_LIMIT_MPH.get(c, DEFAULT_LIMIT_FALLBACK_MPH) * MPH
                             for c in ctx[missing]])
        lim[missing] = defaults
        frac = float(np.sum(np.diff(dist)[missing[:-1]]) / max(dist[-1], 1e-9))
        warnings.warn(f"route '{name}': no speed limit on {frac * 100:.0f} % of the distance; "
                      f"assumed defaults by road type (motorway 65 mph, primary 45 mph, "
                      f"residential 25 mph, otherwise {DEFAULT_LIMIT_FALLBACK_MPH:g} mph)",
                      DrayWarning, stacklevel=2)
    stops = []
    for pt, props in points:
        kind = str(props.get("stop"))
        if kind not in STOP_DWELL_S:
            raise RouteError(f"route '{name}': stop type '{kind}' unknown; valid: "
                             f"{', '.join(STOP_DWELL_S)}")
        dw = props.get("dwell_s", STOP_DWELL_S[kind])
        if isinstance(dw, bool) or not isinstance(dw, (int, float)) or not 0 <= dw <= 3600:
            raise RouteError(f"route '{name}': stop dwell_s = {dw!r} outside 0..3600 s")
        # nearest vertex by local planar distance
        kx = np.cos(np.radians(pt[1])) * (ll[:, 0] - pt[0])
        ky = ll[:, 1] - pt[1]
        j = int(np.argmin(kx * kx + ky * ky))
        stops.append((float(dist[j]), float(dw)))
    meta = {"source": "geojson", "n_vertices": int(ll.shape[0]),
            "has_elevation": bool(all(has_ele)), "start_lon_lat": ll[0].tolist(),
            "end_lon_lat": ll[-1].tolist()}
    return build_route(dist, ele, lim, heading, stops, name=name, ds_m=ds_m, smooth_m=smooth_m,
                       metadata=meta)


def _coords(raw: Any, where: str) -> np.ndarray:
    if not isinstance(raw, list) or len(raw) == 0:
        raise RouteError(f"{where}: coordinates must be a non-empty array")
    rows = []
    for k, c in enumerate(raw):
        if (not isinstance(c, list) or len(c) < 2 or len(c) > 4
                or any(isinstance(x, bool) or not isinstance(x, (int, float)) for x in c)):
            raise RouteError(f"{where}: position {k} = {c!r} is not [lon, lat] or "
                             "[lon, lat, elevation_m]")
        rows.append([float(x) for x in c[:3]])
    if len({len(r) for r in rows}) != 1:
        raise RouteError(f"{where}: positions mix 2 and 3 coordinates")
    a = np.array(rows)
    if not np.all(np.isfinite(a)):
        k = int(np.argmax(~np.all(np.isfinite(a), axis=1)))
        raise RouteError(f"{where}: position {k} = {raw[k]!r} is not finite")
    bad = (np.abs(a[:, 0]) > 180) | (np.abs(a[:, 1]) > 90)
    if np.any(bad):
        k = int(np.argmax(bad))
        raise RouteError(f"{where}: position {k} = {raw[k]!r} has lon outside -180..180 or lat "
                         "outside -90..90")
    if a.shape[1] == 3 and np.any((a[:, 2] < -500) | (a[:, 2] > 9000)):
        k = int(np.argmax((a[:, 2] < -500) | (a[:, 2] > 9000)))
        raise RouteError(f"{where}: elevation {a[k, 2]:g} m at position {k} outside -500..9000 m")
    return a


def _collect(obj: dict, props: dict, segments: list, points: list, name: str) -> None:
    typ = obj.get("type")
    if typ == "FeatureCollection":
        feats = obj.get("features")
        if not isinstance(feats, list):
            raise RouteError(f"route '{name}': FeatureCollection.features must be an array")
        for f in feats:
            if not isinstance(f, dict):
                raise RouteError(f"route '{name}': a feature is not an object")
            _collect(f, {}, segments, points, name)
    elif typ == "Feature":
        geom = obj.get("geometry")
        pr = obj.get("properties") or {}
        if not isinstance(pr, dict):
            raise RouteError(f"route '{name}': Feature.properties must be an object")
        if geom is None:
            return
        if not isinstance(geom, dict):
            raise RouteError(f"route '{name}': Feature.geometry must be an object")
        _collect(geom, pr, segments, points, name)
    elif typ == "LineString":
        segments.append((_coords(obj.get("coordinates"), f"route '{name}' LineString"),
                         dict(props)))
    elif typ == "MultiLineString":
        parts = obj.get("coordinates")
        if not isinstance(parts, list) or not parts:
            raise RouteError(f"route '{name}': MultiLineString.coordinates must be an array")
        for part in parts:
            segments.append((_coords(part, f"route '{name}' MultiLineString"), dict(props)))
    elif typ == "Point":
        if "stop" in props:
            c = _coords([obj.get("coordinates")], f"route '{name}' Point")[0]
            points.append((c, dict(props)))
    elif typ in ("Polygon", "MultiPolygon", "MultiPoint", "GeometryCollection"):
        if typ == "GeometryCollection":
            for g in obj.get("geometries") or []:
                _collect(g, props, segments, points, name)
    else:
        raise RouteError(f"route '{name}': unsupported GeoJSON type {typ!r}; expected "
                         "LineString, MultiLineString, Feature or FeatureCollection")


def _graphhopper(obj: dict, name: str) -> list:
    paths = obj.get("paths")
    if not isinstance(paths, list) or not paths or not isinstance(paths[0], dict):
        raise RouteError(f"route '{name}': GraphHopper response without paths[0]")
    pts = paths[0].get("points")
    if not isinstance(pts, dict) or pts.get("type") != "LineString":
        raise RouteError(f"route '{name}': GraphHopper paths[0].points must be GeoJSON "
                         "(request with points_encoded=false)")
    coords = _coords(pts.get("coordinates"), f"route '{name}' GraphHopper points")
    lim = np.full(coords.shape[0], np.nan)
    for item in (paths[0].get("details") or {}).get("max_speed", []) or []:
        if not (isinstance(item, list) and len(item) == 3):
            raise RouteError(f"route '{name}': details.max_speed entries must be [from, to, value]")
        a, b, val = item
        if val is None:
            continue
        v = parse_speed(val, f"route '{name}' details.max_speed")
        lim[int(a): int(b) + 1] = v
    return [(coords, {"_vertex_limits": lim})]


# --------------------------------------------------------------------------- drive cycles
def read_cycle(path: str | Path) -> DriveCycle:
    """Read a drive cycle CSV: T3CO columns ``cycSecs,cycMps,cycGrade`` or ``time_s,speed_mps,grade``.

    Grade is rise/run (fraction); a missing grade column means flat.  The
    time step must be uniform.
    """
    import pandas as pd

    p = Path(path)
    if not p.exists():
        raise RouteError(f"drive cycle file not found: {p}")
    try:
        df = pd.read_csv(p)
    except Exception as exc:  # pandas raises many types for malformed CSV
        raise RouteError(f"drive cycle {p} is not a readable CSV: {exc}") from None
    cols = {c.strip(): c for c in df.columns}
    if "cycSecs" in cols and "cycMps" in cols:
        t, v, g = cols["cycSecs"], cols["cycMps"], cols.get("cycGrade")
    elif "time_s" in cols and "speed_mps" in cols:
        t, v, g = cols["time_s"], cols["speed_mps"], cols.get("grade")
    else:
        raise RouteError(f"drive cycle {p}: columns {list(df.columns)} are neither "
                         "cycSecs,cycMps[,cycGrade] nor time_s,speed_mps[,grade]")
    try:
        ts = df[t].to_numpy(float)
        vs = df[v].to_numpy(float)
        gs = df[g].to_numpy(float) if g else np.zeros(ts.size)
    except ValueError:
        raise RouteError(f"drive cycle {p} has non-numeric values") from None
    return make_cycle(ts, vs, gs, name=p.stem, metadata={"source": str(p)})


def make_cycle(time_s, speed_mps, grade=None, *, name: str = "cycle",
               metadata: dict | None = None) -> DriveCycle:
    ts = np.asarray(time_s, float)
    vs = np.asarray(speed_mps, float)
    gs = np.zeros(ts.size) if grade is None else np.asarray(grade, float)
    if ts.size < 2:
        raise RouteError(f"drive cycle '{name}' needs at least 2 samples, got {ts.size}")
    for nm, a in (("time", ts), ("speed", vs), ("grade", gs)):
        if not np.all(np.isfinite(a)):
            k = int(np.argmax(~np.isfinite(a)))
            raise RouteError(f"drive cycle '{name}': {nm} is not finite at row {k}")
    dts = np.diff(ts)
    if np.any(dts <= 0) or np.ptp(dts) > 1e-6 * max(dts.mean(), 1.0):
        raise RouteError(f"drive cycle '{name}': time must increase in uniform steps")
    if np.any(vs < 0) or np.any(vs > 60):
        k = int(np.argmax((vs < 0) | (vs > 60)))
        raise RouteError(f"drive cycle '{name}': speed {vs[k]:g} m/s at row {k} outside 0..60 m/s")
    if np.any(np.abs(gs) > GRADE_LIMIT):
        k = int(np.argmax(np.abs(gs)))
        raise RouteError(f"drive cycle '{name}': grade {gs[k] * 100:.1f} % at row {k} beyond the "
                         f"physical bound of +-{GRADE_LIMIT * 100:.0f} %")
    return DriveCycle(ts - ts[0], vs, gs, name=name, metadata=dict(metadata or {}))


def braking_envelope(limit_mps: np.ndarray, ds_m: float, decel_mps2: float,
                     stops: np.ndarray | None = None) -> np.ndarray:
    """Highest speed at each grid point from which every lower limit ahead is reachable.

    Backward pass ``v[i] = min(v_lim[i], sqrt(v[i+1]^2 + 2 b ds))``: the
    driver's pre-emptive slowing before lower-limit segments.  Stops are
    handled in the kernel (they are released after the dwell), not here.
    """
    return _envelope(np.ascontiguousarray(limit_mps, dtype=np.float64), 2.0 * decel_mps2 * ds_m)


@jit
def _envelope(limit, two_b_ds):
    v = limit.copy()
    for i in range(v.size - 2, -1, -1):
        cap = math.sqrt(v[i + 1] ** 2 + two_b_ds)
        if cap < v[i]:
            v[i] = cap
    return v
