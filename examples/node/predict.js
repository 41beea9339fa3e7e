#!/usr/bin/env node
// Predict drayage-truck trip energy with a dray surrogate model (ONNX) from Node.js.
//
// A minimal port of dray.surrogate.export.Predictor, meant as a template for
// your own service.  It uses only the files of a model folder (models.json,
// <name>.card.json, <name>.onnx) and onnxruntime-node; no Python is needed.
//
// Install (Node 20+), in this folder:
//     npm ci --ignore-scripts        (or: npm install --ignore-scripts)
// --ignore-scripts matters: the package's postinstall script tries to download
// the CUDA binaries from the NuGet feed (fails without internet access); the
// CPU binaries used here are already in the npm package.
//
// Usage:
//     node predict.js MODEL_DIR TRIPS.json [--model NAME] [--truck electric|diesel]
//
// MODEL_DIR is a dray model folder, e.g. the shipped ../../models.  TRIPS.json
// is a JSON list of trips, each an object mapping feature name -> number (the
// feature names, units and order are in the model card; in Python,
// dray.surrogate.features.trip_features(route, weather, vehicle) computes
// them).  Prints one JSON line per trip:
//     {"trip": 0, "per_100km": ..., "energy": ..., "interval_low": ...,
//      "interval_high": ..., "unit": "kWh", "model": "electric_mlp"}
// Values outside a feature's training range give a warning on stderr (the
// prediction is an extrapolation); a bad model file or input gives a one-line
// error and exit status 1.
"use strict";

const crypto = require("node:crypto");
const fs = require("node:fs");
const path = require("node:path");
const { parseArgs } = require("node:util");
const ort = require("onnxruntime-node");

class InputError extends Error {}

function readJson(file) {
  try {
    return JSON.parse(fs.readFileSync(file, "utf8"));
  } catch (err) {
    throw new InputError(`cannot read ${file}: ${err.message}`);
  }
}

// Pick the model (the truck's default unless --model) and check its file against the card.
function loadCard(modelDir, name, truck) {
  const index = readJson(path.join(modelDir, "models.json"));
  name = name ?? index.default?.[truck ?? "electric"];
  if (!name) throw new InputError(`${modelDir} has no default model for truck '${truck ?? "electric"}'`);
  if (!(index.models ?? []).includes(name)) {
    throw new InputError(`unknown model '${name}'; available: ${(index.models ?? []).join(", ")}`);
  }
  const card = readJson(path.join(modelDir, `${name}.card.json`));
  if (truck && card.truck !== truck) {
    throw new InputError(`model '${name}' is for the ${card.truck} truck, not ${truck}`);
  }
  const onnxFile = path.join(modelDir, card.onnx_file);
  let bytes;
  try {
    bytes = fs.readFileSync(onnxFile);
  } catch (err) {
    throw new InputError(`model file ${onnxFile} is missing: ${err.message}`);
  }
  const sha = crypto.createHash("sha256").update(bytes).digest("hex");
  if (sha !== card.onnx_sha256) {
    throw new InputError(`model file ${onnxFile} does not match the sha256 in its card ` +
                         "(tampered or corrupted); refusing to load it");
  }
  return { card, bytes };
}

// Trips -> one float32 row per trip, in the card's feature order; warn outside the training range.
function featureMatrix(card, trips) {
  const feats = card.features;
  const X = new Float32Array(trips.length * feats.length);
  const warnings = [];
  trips.forEach((trip, i) => {
    feats.forEach((f, j) => {
      const v = trip?.[f.name];
      if (typeof v !== "number") {
        throw new InputError(`trip ${i} has no number for feature '${f.name}' (${f.unit})`);
      }
      if (v < f.train_min - 1e-9 || v > f.train_max + 1e-9) {
        warnings.push(`warning: trip ${i}: ${f.name} = ${v.toPrecision(4)} ${f.unit} is outside ` +
                     `the training range ${f.train_min.toPrecision(4)}..` +
                     `${f.train_max.toPrecision(4)} ${f.unit}`);
      }
      X[i * feats.length + j] = v;
    });
  });
  warnings.forEach((w) => console.warn(w));  // only once all trips are complete
  return new ort.Tensor("float32", X, [trips.length, feats.length]);
}

// The training envelope (card.envelope): the squared Mahalanobis distance of the standardised
// features; beyond the threshold a warning, and the interval widened by distance / threshold.
function envelopeFactor(card, trip) {
  const env = card.envelope;
  if (!env) return 1;
  const z = card.features.map((f, j) => (trip[f.name] - env.mean[j]) / env.scale[j]);
  let d2 = 0;
  z.forEach((zi, j) => { env.precision[j].forEach((p, k) => { d2 += zi * p * z[k]; }); });
  return Math.sqrt(Math.max(d2 / env.threshold_d2, 1));
}

async function main() {
  const usage = "usage: node predict.js MODEL_DIR TRIPS.json [--model NAME] [--truck electric|diesel]";
  let args;
  try {
    args = parseArgs({
      allowPositionals: true,
      options: { model: { type: "string" }, truck: { type: "string" } },
    });
  } catch (err) {
    throw new InputError(`${err.message}\n${usage}`);
  }
  const { values, positionals } = args;
  if (positionals.length !== 2) throw new InputError(usage);
  const [modelDir, tripsFile] = positionals;
  const { card, bytes } = loadCard(modelDir, values.model, values.truck);
  if (card.target_transform !== "log") {
    throw new InputError(`model '${card.name}' has target_transform '${card.target_transform}'; ` +
                         "this example only knows 'log'");
  }
  const trips = readJson(tripsFile);
  if (!Array.isArray(trips)) throw new InputError(`${tripsFile} must hold a JSON list of trips`);
  if (trips.length === 0) return;
  const input = featureMatrix(card, trips);

  // One thread, as the Python loader; raise intraOpNumThreads for large batches.
  const session = await ort.InferenceSession.create(bytes, {
    executionProviders: ["cpu"], intraOpNumThreads: 1,
  });
  const output = (await session.run({ features: input }))[session.outputNames[0]].data;

  // The model predicts log(energy per 100 km); the interval is relative to the trip energy,
  // with its own quantiles per stratum: 2 x (number of strata_km edges at or below the
  // distance), + 1 if the card's strata_stops (true when missing: older cards) and the route
  // has stop points; a stratum not listed takes the pooled ones.
  const iv = card.interval;
  const edges = iv.strata_km ?? [];
  const byStops = iv.strata_stops ?? true;
  const strata = new Map((iv.strata ?? []).map((g) => [g.stratum, g]));
  const unit = card.trip_unit ?? card.target_unit.replace(/\/100 km$/, "");
  trips.forEach((trip, i) => {
    const factor = envelopeFactor(card, trip);
    if (factor > 1) {
      console.warn(`warning: trip ${i}: the trip lies outside the training envelope ` +
                   `(interval widened x${factor.toPrecision(3)})`);
    }
  });
  trips.forEach((trip, i) => {
    const per100km = Math.exp(output[i]);
    const energy = per100km * trip.route_distance_km / 100;
    const band = edges.filter((e) => e <= trip.route_distance_km).length;
    const g = strata.get(2 * band + (byStops && trip.stops_per_km > 0 ? 1 : 0));
    const factor = envelopeFactor(card, trip);
    const relLow = (g ? g.rel_low : iv.rel_low) * factor;
    const relHigh = (g ? g.rel_high : iv.rel_high) * factor;
    console.log(JSON.stringify({
      trip: i, per_100km: per100km, energy, interval_low: energy * (1 + relLow),
      interval_high: energy * (1 + relHigh), unit, model: card.name,
    }));
  });
}

main().catch((err) => {
  console.error(`predict.js: error: ${err instanceof InputError ? err.message : String(err)}`);
  process.exit(1);
});
