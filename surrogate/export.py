"""ONNX export with the feature contract, model cards, and verified loading.

A model directory holds, per model, ``<name>.onnx`` and ``<name>.card.json``
and an index ``models.json`` naming the default model per truck.  The ONNX
file carries its contract in ``metadata_props`` (feature names, order, units,
training ranges, target, transform, interval, dataset and spec hashes,
metrics, version); the card repeats it for people, with the sha256 of the
ONNX file, which :func:`load_model` checks before it opens a session.
Loading imports onnxruntime only (no torch, no lightgbm).
"""

from __future__ import annotations

import hashlib
import json
import warnings
from dataclasses import dataclass
from functools import cached_property
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # pandas only where a DataFrame is asked for: the predict path runs without it
    import pandas as pd

from dray.physics.errors import DrayWarning, ModelError, OutOfRangeError
from dray.physics.threads import threads as cpu_threads

SHIPPED = resources.files("dray.models")


def _sha256_bytes(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def contract_metadata(card: dict) -> dict[str, str]:
    """The contract a model's ONNX file carries in its metadata, from its card."""
    meta = {
        "dray_model": card["name"], "truck": card["truck"], "family": card["family"],
        "feature_names": json.dumps([f["name"] for f in card["features"]]),
        "feature_units": json.dumps([f["unit"] for f in card["features"]]),
        "feature_ranges": json.dumps([[f["train_min"], f["train_max"]] for f in card["features"]]),
        "target": card["target"], "target_unit": card["target_unit"],
        "target_transform": card["target_transform"],
        "interval": json.dumps(card["interval"]), "dataset_hash": card["dataset"]["hash"],
        "envelope": json.dumps(card.get("envelope")),
        "spec_hash": card["dataset"]["spec_digest"], "metrics": json.dumps(card["metrics"]),
        "version": card["version"],
    }
    return {k: str(v) for k, v in meta.items()}


def check_contract(card: dict, embedded: dict[str, str], where: Path) -> None:
    """Refuse a card that disagrees with the contract embedded in its ONNX file.

    The ONNX file is pinned by the sha256 in the card; the card's feature list, units,
    ranges, target and interval are what the predictor uses, so an edited card (features
    swapped, ranges widened) would silently change answers and warnings.
    """
    try:
        expected = contract_metadata(card)
    except (KeyError, TypeError) as exc:
        raise ModelError(f"model card {where} lacks a contract field: {exc}") from None
    for key, value in expected.items():
        got = embedded.get(key)
        same = got == value
        if not same and got is not None and key in ("feature_ranges", "interval", "metrics",
                                                     "envelope"):
            try:
                same = json.loads(got) == json.loads(value)
            except json.JSONDecodeError:
                same = False
        if not same:
            raise ModelError(f"model card {where} disagrees with the contract in its ONNX file "
                             f"({key}); refusing to load it (rebuild or restore the card)")


def save_model(onnx_model, card: dict, out: Path) -> Path:
    """Embed the contract in the ONNX metadata, write ONNX + card (card has the sha256)."""

    meta = contract_metadata(card)
    del onnx_model.metadata_props[:]
    for k, v in meta.items():
        p = onnx_model.metadata_props.add()
        p.key, p.value = k, str(v)
    onnx_model.producer_name = "dray"
    data = onnx_model.SerializeToString()
    out.mkdir(parents=True, exist_ok=True)
    f = out / f"{card['name']}.onnx"
    f.write_bytes(data)
    card = dict(card, onnx_file=f.name, onnx_sha256=_sha256_bytes(data))
    (out / f"{card['name']}.card.json").write_text(json.dumps(card, indent=1) + "\n")
    return f


def range_message(feature: dict, value: float) -> str:
    """The warning for a value of a card's ``feature`` outside its training range."""
    lo, hi, u = feature["train_min"], feature["train_max"], feature["unit"]
    return (f"{feature['name']} = {value:.4g} {u} is outside the training range "
            f"{lo:.4g}..{hi:.4g} {u}")


def _column(X, name: str) -> np.ndarray:
    """One feature column as float64, from a DataFrame or a dict of arrays."""
    return np.asarray(X[name], dtype=float)


# Interval strata: the calibration error differs between short and long trips, so each
# distance band has its own conformal quantiles (read from the features, known at prediction
# time).  Cards before the per-family calibration also split each band by stop points
# (``interval.strata_stops``): the bands without stops held few calibration trips (a router's
# roads only), and their narrow quantiles did not hold on routes of other makers.
STRATA_KM = (30.0, 120.0)


def interval_stratum(X, edges_km=STRATA_KM, stops: bool = False) -> np.ndarray:
    """Stratum index per trip: 2 x (distance band: the number of ``edges_km`` at or below the
    trip's distance), + 1 if ``stops`` and the route has stop points: 0, 2, 4 with the default
    edges (< 30, 30-120, >= 120 km).  A card records its edges (``interval.strata_km``) and
    whether stops split them (``interval.strata_stops``, true when missing)."""
    km = _column(X, "route_distance_km")
    band = np.searchsorted(np.asarray(edges_km, dtype=float), km, side="right")
    if not stops:
        return band * 2
    return band * 2 + (_column(X, "stops_per_km") > 0.0).astype(int)


def _widest(rel: np.ndarray, groups: np.ndarray, lo_q: float, hi_q: float, min_n: int
            ) -> tuple[float, float, dict[str, list[float]]]:
    """The lowest ``lo_q`` and the highest ``hi_q`` quantile of ``rel`` over the groups with
    ``min_n`` or more trips and over all trips pooled (a thinner group counts in the pool
    only), and each group's pair."""
    per = {str(g): [float(np.quantile(rel[groups == g], lo_q)),
                    float(np.quantile(rel[groups == g], hi_q))]
           for g in sorted(set(groups.tolist())) if np.sum(groups == g) >= min_n}
    pooled = [float(np.quantile(rel, lo_q)), float(np.quantile(rel, hi_q))]
    pairs = [pooled, *per.values()]
    return min(v[0] for v in pairs), max(v[1] for v in pairs), per


def stratified_interval(X, rel: np.ndarray, lo_q: float, hi_q: float, min_n: int = 60,
                        families: np.ndarray | None = None) -> list[dict]:
    """Split-conformal quantiles of the relative error ``rel`` per stratum (``min_n`` or more
    calibration trips; a thinner stratum takes the pooled quantiles).  With ``families`` (the
    route family of each calibration trip) each family is calibrated on its own and the
    stratum takes the widest of them: a trip's family is not known when predicting, and the
    interval holds for the hardest."""
    st = interval_stratum(X)
    fam = np.zeros(st.size, dtype=int) if families is None else np.asarray(families)
    out = []
    for k in range(2 * (len(STRATA_KM) + 1)):
        m = st == k
        if m.sum() >= min_n:
            lo, hi, per = _widest(rel[m], fam[m], lo_q, hi_q, min_n)
            out.append({"stratum": k, "n": int(m.sum()), "rel_low": lo, "rel_high": hi,
                        **({"by_family": per} if families is not None else {})})
    return out


def conformal_interval(X, rel: np.ndarray, families: np.ndarray, lo_q: float, hi_q: float,
                       min_n: int = 60) -> dict:
    """A card's interval from calibration trips: relative-error quantiles per route family,
    the widest of them pooled and per stratum (:func:`stratified_interval`)."""
    lo, hi, per = _widest(rel, np.asarray(families), lo_q, hi_q, min_n)
    return {"level": hi_q - lo_q, "rel_low": lo, "rel_high": hi, "by_family": per,
            "strata_km": list(STRATA_KM), "strata_stops": False,
            "strata": stratified_interval(X, rel, lo_q, hi_q, min_n, np.asarray(families))}


def interval_bounds(interval: dict, X) -> tuple[np.ndarray, np.ndarray]:
    """(rel_low, rel_high) per trip: its stratum's quantiles, else the pooled ones."""
    n = _column(X, "route_distance_km").size
    lo = np.full(n, interval["rel_low"])
    hi = np.full(n, interval["rel_high"])
    groups = interval.get("strata")
    if groups:
        st = interval_stratum(X, interval.get("strata_km", STRATA_KM),
                              bool(interval.get("strata_stops", True)))
        for g in groups:
            m = st == g["stratum"]
            lo[m], hi[m] = g["rel_low"], g["rel_high"]
    return lo, hi


# The training envelope: beyond the per-feature ranges, a trip can combine features in a way
# no training trip did.  Its Mahalanobis distance to the training trips (standardised
# features, Ledoit-Wolf shrunk covariance) against the 99.5th percentile of the distances of
# the calibration trips (held-out routes) says whether it lies inside.
ENVELOPE_QUANTILE = 0.995


@dataclass(frozen=True)
class Envelope:
    """A card's ``envelope`` as arrays, converted once per loaded model (the predict path and
    the service's fast path use it on every trip)."""

    mean: np.ndarray
    scale: np.ndarray
    precision: np.ndarray
    threshold_d2: float
    quantile: float

    @classmethod
    def of(cls, env: dict | None) -> Envelope | None:
        if not env:
            return None
        return cls(np.asarray(env["mean"], float), np.asarray(env["scale"], float),
                   np.asarray(env["precision"], float), float(env["threshold_d2"]),
                   float(env["quantile"]))

    def d2(self, m: np.ndarray) -> np.ndarray:
        """Squared Mahalanobis distance of each row of ``m`` (features in contract order)."""
        z = (np.atleast_2d(m) - self.mean) / self.scale
        return np.einsum("ij,ij->i", z @ self.precision, z)  # the product by BLAS

    def message(self, d2: float) -> str:
        return (f"the trip lies outside the training envelope: its features combine as no "
                f"training trip's did (Mahalanobis distance {np.sqrt(d2):.3g}, beyond the "
                f"{self.quantile * 100:g} % of held-out trips, {np.sqrt(self.threshold_d2):.3g}); "
                "the interval is widened in proportion")


def fit_envelope(X_fit, X_cal, names: list[str]) -> dict:
    """The envelope of the training trips ``X_fit`` (DataFrames in contract order), with its
    threshold from the calibration trips ``X_cal``."""
    from sklearn.covariance import LedoitWolf

    a = X_fit[names].to_numpy(np.float64)
    mu = a.mean(axis=0)
    sd = a.std(axis=0)
    sd = np.where(sd > 1e-9 * (np.abs(mu) + 1.0), sd, 1.0)  # constant features: no scale
    prec = np.linalg.inv(LedoitWolf().fit((a - mu) / sd).covariance_)
    d2 = Envelope(mu, sd, prec, 0.0, ENVELOPE_QUANTILE).d2(X_cal[names].to_numpy(np.float64))
    return {"mean": mu.tolist(), "scale": sd.tolist(), "precision": prec.tolist(),
            "quantile": ENVELOPE_QUANTILE,
            "method": "Mahalanobis distance of the standardised features (Ledoit-Wolf "
                      "covariance of the training trips); threshold: the quantile over the "
                      "calibration trips",
            "threshold_d2": float(np.quantile(d2, ENVELOPE_QUANTILE))}


def envelope_widening(env: Envelope | None, m: np.ndarray,
                      d2: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(factor >= 1 on the interval's relative bounds, squared distance) per row: 1 inside the
    envelope, distance / threshold distance outside (errors grow with the extrapolation);
    ``d2``: the rows' squared distances when computed already."""
    n = np.atleast_2d(m).shape[0]
    if env is None:
        return np.ones(n), np.zeros(n)
    d2 = env.d2(m) if d2 is None else d2
    return np.sqrt(np.maximum(d2 / env.threshold_d2, 1.0)), d2


# rows per thread at least when a batch is predicted in slices on several threads (a fleet
# chunk's 100,000 trips run on two)
THREADED_ROWS = 20_000


@dataclass
class Predictor:
    """A loaded, verified surrogate model: features -> energy per 100 km, trip energy, interval."""

    card: dict
    session: object
    path: Path

    @property
    def name(self) -> str:
        return self.card["name"]

    @cached_property
    def envelope(self) -> Envelope | None:
        return Envelope.of(self.card.get("envelope"))

    @property
    def feature_names(self) -> list[str]:
        return [f["name"] for f in self.card["features"]]

    def check_ranges(self, X: pd.DataFrame | dict) -> list[str]:
        msgs = []
        for f in self.card["features"]:
            col = _column(X, f["name"])
            lo, hi = f["train_min"], f["train_max"]
            bad = (col < lo - 1e-9) | (col > hi + 1e-9) | ~np.isfinite(col)
            if bad.any():
                msgs.append(range_message(f, col[bad][0]))
        return msgs

    def row_range_warnings(self, X: pd.DataFrame | dict) -> list[list[str]]:
        """Per row: a warning for each of its features outside the training range (or not
        finite)."""
        out: list[list[str]] = [[] for _ in range(_column(X, "route_distance_km").size)]
        for f in self.card["features"]:
            col = _column(X, f["name"])
            for i in np.flatnonzero(~_inside(f, col)):
                out[i].append(range_message(f, col[i]))
        return out

    def in_range(self, X: pd.DataFrame | dict) -> np.ndarray:
        """Per row: every feature finite and inside the model's training range."""
        ok = np.ones(_column(X, "route_distance_km").size, dtype=bool)
        for f in self.card["features"]:
            ok &= _inside(f, _column(X, f["name"]))
        return ok

    def _matrix64(self, X: pd.DataFrame | dict) -> np.ndarray:
        """The feature matrix in contract order, float64 (for the envelope distance)."""
        return np.column_stack([_column(X, n) for n in self.feature_names])

    def _matrix(self, X: pd.DataFrame | dict) -> np.ndarray:
        """The feature matrix in contract order, float32 (a DataFrame or a dict of arrays)."""
        if isinstance(X, dict):
            return np.ascontiguousarray(np.column_stack(
                [np.asarray(X[n], np.float64) for n in self.feature_names]).astype(np.float32))
        return np.ascontiguousarray(X[self.feature_names].to_numpy(np.float32))

    def _log_per_100km(self, Xa: np.ndarray) -> np.ndarray:
        return self.session.run(None, {"features": Xa})[0].reshape(-1)

    def predict_per_100km(self, X: pd.DataFrame | dict) -> np.ndarray:
        Xa = self._matrix(X)
        return np.exp(_sliced(self._log_per_100km, Xa).astype(np.float64))

    def predict_per_100km_rowwise(self, X: pd.DataFrame | dict) -> np.ndarray:
        """As :meth:`predict_per_100km`, one session call per row: bit-identical to predicting
        each trip on its own (a batched run may differ in the last float32 bit)."""
        Xa = self._matrix(X)
        out = np.array([self.session.run(None, {"features": Xa[i:i + 1]})[0].item()
                        for i in range(len(Xa))])
        return np.exp(out.astype(np.float64))

    def predict(self, X: pd.DataFrame | dict, strict: bool = False) -> pd.DataFrame:
        import pandas as pd

        return pd.DataFrame(self.predict_arrays(X, strict))

    def predict_arrays(self, X: pd.DataFrame | dict, strict: bool = False) -> dict:
        """As :meth:`predict`, as a dict of columns (no pandas), with each trip's warnings."""
        res = self.predict_energy(X, strict)
        warn = (self.row_range_warnings(X) if not res["in_range"].all()
                else [[] for _ in range(res["in_range"].size)])
        env = self.envelope
        res["warnings"] = [w + [env.message(d2)] if out else w for w, out, d2 in zip(
            warn, ~res["in_envelope"], res["envelope_d2"], strict=True)]
        return res

    def predict_energy(self, X: pd.DataFrame | dict, strict: bool = False) -> dict:
        """Energy per 100 km and per trip with its interval, and per trip whether every
        feature lies in the training range (``in_range``) and the trip inside the training
        envelope (``in_envelope``, squared distance ``envelope_d2``): :meth:`predict_arrays`
        without the warnings' texts, for batches of any size (a fleet year).  ``strict``
        refuses the first trip outside the ranges, then the first outside the envelope."""
        missing = [n for n in self.feature_names if n not in X]
        if missing:
            raise ModelError(f"model '{self.name}' needs feature(s) {', '.join(missing)} that "
                             "this version of dray does not compute; retrain it with "
                             f"'{self.card.get('rebuild', 'dray surrogate train')}'")
        in_range = self.in_range(X)
        if strict and not in_range.all():
            i = int(np.argmin(in_range))
            first = next(range_message(f, _column(X, f["name"])[i]) for f in self.card["features"]
                         if not _inside(f, _column(X, f["name"])[i:i + 1])[0])
            raise OutOfRangeError(first + " (--strict refuses extrapolation)")
        lo, hi, factor, d2 = self._interval(X)
        outside = factor > 1.0
        if strict and outside.any():
            raise OutOfRangeError(self.envelope.message(d2[int(np.argmax(outside))]) +
                                  " (--strict refuses extrapolation)")
        per = self.predict_per_100km(X)
        trip = per * _column(X, "route_distance_km") / 100.0
        return {"per_100km": per, "energy": trip, "interval_low": trip * (1.0 + lo),
                "interval_high": trip * (1.0 + hi), "in_range": in_range,
                "in_envelope": ~outside, "envelope_d2": d2}

    def _interval(self, X) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(relative low, relative high, envelope widening factor, squared envelope distance)
        per trip: the stratum's bounds times the factor."""
        lo, hi = interval_bounds(self.card["interval"], X)
        env, m = self.envelope, self._matrix64(X)
        factor, d2 = envelope_widening(env, m, None if env is None else _sliced(env.d2, m))
        return lo * factor, hi * factor, factor, d2

    def interval_rel(self, X) -> tuple[np.ndarray, np.ndarray, list[str]]:
        """The interval's relative bounds per trip (its stratum's, widened outside the training
        envelope) and the envelope warning of each trip ("" inside)."""
        lo, hi, factor, d2 = self._interval(X)
        msgs = [self.envelope.message(d) if f > 1.0 else "" for f, d in zip(factor, d2,
                                                                              strict=True)]
        return lo, hi, msgs


def _inside(feature: dict, col: np.ndarray) -> np.ndarray:
    """Per value: finite and inside the card ``feature``'s training range."""
    return (col >= feature["train_min"] - 1e-9) & (col <= feature["train_max"] + 1e-9)


def _sliced(fn, m: np.ndarray) -> np.ndarray:
    """``fn`` of the rows of ``m`` (a function of each row on its own), a big batch in slices
    on threads side by side (onnxruntime and numpy release the GIL; a session runs on one
    thread): :data:`THREADED_ROWS` rows per slice at least, ``$DRAY_THREADS`` at most."""
    n = len(m)
    threads = min(cpu_threads(), n // THREADED_ROWS)
    if threads < 2:
        return fn(m)
    from concurrent.futures import ThreadPoolExecutor

    edges = np.linspace(0, n, threads + 1).astype(int)
    with ThreadPoolExecutor(threads) as pool:
        parts = pool.map(lambda ab: fn(m[ab[0]:ab[1]]), zip(edges[:-1], edges[1:], strict=True))
        return np.concatenate(list(parts))


def model_dir(path: str | Path | None) -> Path:
    if path is None:
        return Path(str(SHIPPED))
    p = Path(path)
    if not p.is_dir():
        raise ModelError(f"model folder not found: {p}")
    return p


def load_model(path: str | Path | None = None, truck: str = "electric",
               name: str | None = None) -> Predictor:
    """Load (and verify) the default model for ``truck``, or the model ``name``."""

    d = model_dir(path)
    index = d / "models.json"
    if not index.is_file():
        where = "the shipped models" if path is None else str(d)
        raise ModelError(f"no surrogate models in {where} (no models.json); build them with "
                         "'dray surrogate train'")
    try:
        idx = json.loads(index.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ModelError(f"{index} is not a readable model index (JSON): {exc}") from None
    if not isinstance(idx, dict) or not isinstance(idx.get("models", []), list):
        raise ModelError(f"{index} is not a model index: expected {{\"default\": {{...}}, "
                         "\"models\": [...]}")
    if name is None:
        name = idx.get("default", {}).get(truck)
        if name is None:
            raise ModelError(f"{d} has no model for truck '{truck}'; available: "
                             f"{', '.join(sorted(idx.get('models', [])))}")
    if name not in idx.get("models", []):
        from dray.physics.errors import did_you_mean

        raise ModelError(f"unknown model '{name}'{did_you_mean(name, idx.get('models', []))}; "
                         f"available: {', '.join(idx.get('models', []))}")
    return load_card(d / f"{name}.card.json", truck)


def load_card(card_f: Path, truck: str | None = None) -> Predictor:
    """Open the model of one card file, verifying the ONNX file's sha256."""
    import onnxruntime as ort

    d = card_f.parent
    name = card_f.name.removesuffix(".card.json")
    try:
        card = json.loads(card_f.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise ModelError(f"model card {card_f} is missing or unreadable: {exc}") from None
    if not isinstance(card, dict) or not {"onnx_file", "onnx_sha256", "truck"} <= set(card):
        raise ModelError(f"model card {card_f} lacks onnx_file, onnx_sha256 or truck")
    f = d / str(card["onnx_file"])
    try:
        data = f.read_bytes()
    except OSError:
        raise ModelError(f"model file {f} is missing") from None
    if _sha256_bytes(data) != card["onnx_sha256"]:
        raise ModelError(f"model file {f} does not match the sha256 in its card (tampered or "
                         "corrupted); refusing to load it")
    if truck is not None and card["truck"] != truck:
        raise ModelError(f"model '{name}' is for the {card['truck']} truck, not {truck}")
    so = ort.SessionOptions()
    so.intra_op_num_threads = 1
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            sess = ort.InferenceSession(data, so, providers=["CPUExecutionProvider"])
        except Exception as exc:  # onnxruntime's own error types (InvalidProtobuf, Fail, ...)
            raise ModelError(f"model file {f} is not a model onnxruntime can load: "
                             f"{str(exc).splitlines()[0][:200]}") from None
    check_contract(card, dict(sess.get_modelmeta().custom_metadata_map), card_f)
    return Predictor(card=card, session=sess, path=f)


def warn_all(msgs: list[str]) -> None:
    for m in msgs:
        warnings.warn(m, DrayWarning, stacklevel=3)
