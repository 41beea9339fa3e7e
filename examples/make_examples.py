"""Write the two example routes shipped in examples/ (deterministic; rerun to regenerate).

Both are synthetic, illustrative drayage routes of this project's own making:
waypoints placed along the real road corridors, straight lines between them,
and an elevation profile shaped like the region's (Savannah: coastal plain a
few metres above sea level; Tacoma: a climb from the tide flats onto the
plateau).  They are not surveyed geometry; replace them with real routes
(e.g. exported from OpenStreetMap tools) for real studies.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

HERE = Path(__file__).parent


def _densify(waypoints, step_m=150.0):
    out = [waypoints[0]]
    for (lo0, la0), (lo1, la1) in zip(waypoints[:-1], waypoints[1:], strict=True):
        dx = (lo1 - lo0) * 111_320 * math.cos(math.radians(la0))
        dy = (la1 - la0) * 110_570
        n = max(1, int(math.hypot(dx, dy) / step_m))
        out += [(lo0 + (lo1 - lo0) * k / n, la0 + (la1 - la0) * k / n) for k in range(1, n + 1)]
    return out


def _dist(points):
    d = [0.0]
    for (lo0, la0), (lo1, la1) in zip(points[:-1], points[1:], strict=True):
        dx = (lo1 - lo0) * 111_320 * math.cos(math.radians(la0))
        dy = (la1 - la0) * 110_570
        d.append(d[-1] + math.hypot(dx, dy))
    return d


def _route(name, segments, elevation, stops, description):
    """segments: list of (waypoints, maxspeed, highway); elevation(s_m) -> m."""
    feats = []
    s0 = 0.0
    last = None
    for wps, maxspeed, highway in segments:
        pts = _densify(([last] if last else []) + wps)
        d = _dist(pts)
        coords = [[round(lo, 6), round(la, 6), round(elevation(s0 + di), 1)]
                  for (lo, la), di in zip(pts, d, strict=True)]
        feats.append({"type": "Feature", "properties": {"maxspeed": maxspeed, "highway": highway},
                      "geometry": {"type": "LineString", "coordinates": coords}})
        s0 += d[-1]
        last = pts[-1]
    for (lo, la), kind, dwell in stops:
        props = {"stop": kind}
        if dwell is not None:
            props["dwell_s"] = dwell
        feats.append({"type": "Feature", "properties": props,
                      "geometry": {"type": "Point", "coordinates": [lo, la]}})
    return {"type": "FeatureCollection", "name": name,
            "properties": {"synthetic": True, "description": description},
            "features": feats}


def savannah():
    segs = [
        ([(-81.1420, 32.1290), (-81.1500, 32.1330)], "15 mph", "port"),
        ([(-81.1620, 32.1350), (-81.1790, 32.1310), (-81.1880, 32.1180)], "45 mph", "primary"),
        ([(-81.1950, 32.1020), (-81.2010, 32.0870)], "45 mph", "primary"),
        ([(-81.2200, 32.0800), (-81.2700, 32.0820), (-81.3300, 32.0900), (-81.4000, 32.1000),
          (-81.4700, 32.1150), (-81.5400, 32.1350)], "70 mph", "motorway"),
        ([(-81.5500, 32.1420), (-81.5600, 32.1500)], "45 mph", "primary"),
        ([(-81.5650, 32.1530)], "25 mph", "service"),
    ]

    def ele(s):  # coastal plain: 3 m at the terminal rising gently to ~30 m inland
        return 3.0 + 27.0 * (1 - math.exp(-s / 25_000.0)) + 2.0 * math.sin(s / 3_000.0)

    stops = [((-81.1500, 32.1330), "gate", 90.0), ((-81.1790, 32.1310), "signal", None),
             ((-81.1880, 32.1180), "signal", None), ((-81.2010, 32.0870), "signal", None),
             ((-81.5600, 32.1500), "stop_sign", None)]
    return _route("savannah_port_to_i16_warehouse", segs, ele, stops,
                  "Garden City terminal gate -> Dean Forest Rd -> I-16 west -> warehouse "
                  "district (synthetic, about 45 km)")


def tacoma():
    segs = [
        ([(-122.4050, 47.2660), (-122.3950, 47.2600)], "20 mph", "port"),
        ([(-122.3700, 47.2560), (-122.3400, 47.2470)], "35 mph", "primary"),
        ([(-122.3100, 47.2550), (-122.2700, 47.2850), (-122.2450, 47.3100)], "60 mph", "motorway"),
        ([(-122.2250, 47.3150), (-122.1900, 47.3230), (-122.1500, 47.3420),
          (-122.1100, 47.3560)], "55 mph", "trunk"),
        ([(-122.0950, 47.3600), (-122.0850, 47.3650)], "35 mph", "secondary"),
        ([(-122.0800, 47.3670)], "25 mph", "service"),
    ]

    def ele(s):  # tide flats (~3 m) -> valley floor -> climb of ~150 m onto the plateau
        base = 3.0 + 20.0 * min(s / 15_000.0, 1.0)
        climb = 145.0 / (1 + math.exp(-(s - 24_000.0) / 1_800.0))
        return base + climb + 6.0 * math.sin(s / 1_700.0)

    stops = [((-122.3950, 47.2600), "gate", 120.0), ((-122.3700, 47.2560), "signal", None),
             ((-122.3400, 47.2470), "signal", None), ((-122.0850, 47.3650), "signal", None)]
    return _route("tacoma_port_to_plateau_dc", segs, ele, stops,
                  "Port of Tacoma gate -> I-5 north -> SR-18 east climbing onto the plateau -> "
                  "distribution centre (synthetic, about 30 km, ~160 m climb)")


if __name__ == "__main__":
    for fn, obj in (("savannah_port_to_i16_warehouse.geojson", savannah()),
                    ("tacoma_port_to_plateau_dc.geojson", tacoma())):
        (HERE / fn).write_text(json.dumps(obj, indent=1) + "\n", encoding="utf-8")
        print("wrote", HERE / fn)
