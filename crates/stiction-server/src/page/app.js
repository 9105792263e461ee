// The stiction workbench page: the scenario as form controls, every change sent to the server
// (one request at a time, the changes made meanwhile sent together when it answers), the design
// table, the pole map, the responses and the metrics drawn as SVG. The view's state lives in the
// address's fragment.
"use strict";

const COLORS = ["#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2",
  "#17becf", "#bcbd22", "#7f7f7f"];
const SVGNS = "http://www.w3.org/2000/svg";
// How many update timings `window.stictionTimings` keeps.
const TIMINGS_KEPT = 100;

// The seven structures of MODEL.md, as a scenario lists them (what "none listed" means).
const DEFAULT_STRUCTURES = [
  { name: "A", kind: "standard" },
  { name: "B/ideal", kind: "acceleration-feedback", estimator: "ideal" },
  { name: "B/difference", kind: "acceleration-feedback", estimator: "difference" },
  { name: "B/filtered-difference", kind: "acceleration-feedback", estimator: "filtered" },
  { name: "B/double-derivative", kind: "acceleration-feedback", estimator: "double-derivative" },
  { name: "B/observer", kind: "acceleration-feedback", estimator: "observer" },
  { name: "C", kind: "disturbance-observer" },
];

// Key metadata: label, unit ("t" time, "pos", "speed", "torque", "tps" torque per speed, "-"
// dimensionless, "ref" the reference's unit), default, slider range and scale. Without a range
// a slider spans a decade either side of the value.
const DRIVE = [
  ["tm", "TM", "t", 0.1, 1e-3, 10, "log"],
  ["tb", "TB", "t", 1, 1e-3, 100, "log"],
  ["tei", "Tei", "t", 5e-4, 1e-6, 0.01, "log"],
  ["sample_time", "T", "t", 1e-3, 1e-5, 0.05, "log"],
  ["torque_limit", "torque limit", "torque", null, 0.01, 10, "log"],
  ["encoder_resolution", "encoder quantum", "pos", 0, 0, 1e-3, "log0"],
  ["noise", "position noise", "pos", 0, 0, 1e-3, "log0"],
  ["tm_error", "TM error", "-", 0, -0.9, 2, "lin"],
  ["computation_delay", "computation delay", "-", false, null, null, "bool"],
];
const SI_DRIVE = [
  ["inertia", "inertia J", "kg m^2"], ["mass", "mass m", "kg"], ["rated_torque", "rated torque", "torque"],
  ["rated_force", "rated force", "torque"], ["rated_speed", "rated speed", "speed"],
  ["peak_torque", "peak torque", "torque"], ["force_limit", "force limit", "torque"],
  ["encoder_counts", "encoder counts", "-"],
];
const FRICTION_MODELS = {
  none: [], coulomb: ["coulomb", "viscous"], karnopp: ["static", "coulomb", "viscous"],
  stribeck: ["static", "coulomb", "viscous", "stribeck_speed", "exponent"],
  lugre: ["static", "coulomb", "stribeck_speed", "exponent", "sigma0", "sigma1", "sigma2"],
};
const FRICTION = {
  static: ["mS static", "torque", 0.1, 0, 0.5, "lin"],
  coulomb: ["mC Coulomb", "torque", 0.07, 0, 0.5, "lin"],
  viscous: ["kv viscous", "tps", 0.01, 0, 0.1, "lin"],
  stribeck_speed: ["wS Stribeck speed", "speed", 1e-3, 1e-6, 0.1, "log"],
  exponent: ["Stribeck exponent", "-", 2, 0.1, 10, "lin"],
  sigma0: ["sigma0", "-", 1e5, 1, 1e10, "log"],
  sigma1: ["sigma1", "-", null, 0, 1e4, "lin"],
  sigma2: ["sigma2", "tps", 0.01, 0, 0.1, "lin"],
};
const SHAPES = {
  constant: ["value"], step: ["amplitude", "start"], ramp: ["slope", "start"],
  sine: ["amplitude", "frequency", "phase", "offset"],
  trapezoid: ["distance", "max_speed", "acceleration", "start"],
};
const SIGNAL = {
  value: ["value", "ref"], amplitude: ["amplitude", "ref"], start: ["start", "t"],
  slope: ["slope", "ref/s"], frequency: ["frequency", "Hz"], phase: ["phase", "rad"],
  offset: ["offset", "ref"], distance: ["distance", "pos"], max_speed: ["max speed", "pos/s"],
  acceleration: ["acceleration", "pos/s^2"],
};
const STRUCTURE_KEYS = {
  te: ["Te", "t"], km: ["Km", "-"], tf: ["TF filter", "t"], teo: ["Teo observer", "t"],
  d2: ["D2", "-"], d3: ["D3", "-"], d4: ["D4", "-"],
};
// Explicit gains of a structure (instead of its design): the speed controller's form and the
// gains in the file's units and controller units. Their ranges are relative to the drive, so the
// sliders span a decade either side of the value.
const GAIN_KEYS = { ti: ["TI", "ti"], kw: ["Kw", "kw"], ka: ["Ka", "ka"], km: ["Km", "-"] };
const SPEED_CONTROLLERS = { "i-p": ["ti", "kw"], pi: ["ti", "kw"], p: ["kw"] };
// The compensation methods of a structure (README "Compensation methods"), the keys each takes
// by model or measure, and the tables that may be empty (every key has a default).
const METHODS = {
  friction_feedforward: "friction feedforward", lugre_observer: "LuGre observer",
  reference_feedforward: "reference feedforward", hunting: "hunting measure", dither: "dither",
};
const KEEP_EMPTY = new Set(["friction_feedforward", "lugre_observer", "reference_feedforward"]);
const FF_MODELS = {
  coulomb: ["coulomb", "level", "zero_speed_band"],
  "coulomb-viscous": ["coulomb", "viscous", "level", "zero_speed_band"],
  stribeck: ["static", "coulomb", "viscous", "stribeck_speed", "exponent", "level", "zero_speed_band"],
};
const LUGRE_OBSERVER = ["sigma0", "sigma1", "sigma2", "coulomb", "static", "stribeck_speed", "exponent", "level"];
const HUNTING_MEASURES = {
  freeze: ["band"], "dead-band": ["band"],
  knock: ["band", "zone", "coulomb", "static", "max_amplitude", "max_pulse_samples", "rest_time", "rest_speed"],
};
// Keys of the methods that are not friction keys (those are as FRICTION): label, unit, slider
// range and scale (the README's ranges; a function of the drive's `T` and `TB` for the ranges
// that depend on them).
const COMPENSATION = {
  level: ["level", "-", 0, 10, "lin"],
  zero_speed_band: ["zero-speed band wb", "speed", 0, 10, "log0"],
  speed: ["kvf speed", "-", 0, 2, "lin"],
  acceleration: ["kaf acceleration", "-", 0, 2, "lin"],
  band: ["band ab", "pos", 1e-12, 1000, "log"],
  zone: ["knock zone", "pos", 1e-12, 1000, "log"],
  max_amplitude: ["largest pulse", "torque", 0, 1, "lin"],
  max_pulse_samples: ["longest pulse", "samples", 1, 1000, "logint"],
  rest_time: ["rest time", "t", (d) => d.T, (d) => 1000 * d.T, "log"],
  rest_speed: ["rest speed", "speed", 0, 10, "log0"],
  amplitude: ["amplitude", "torque", 0, 0.5, "lin"],
  frequency: ["frequency", "Hz", (d) => 1e-3 / d.T, (d) => 0.5 / d.T, "log"],
};
// `[cogging]`: label, unit, default, slider range and scale (a function of T and TB).
const COGGING = {
  amplitude: ["amplitude", "torque", undefined, -0.5, 0.5, "lin"],
  periods: ["periods", "per-pos", undefined, 0, (d) => 10 * d.tb / d.T, "log0"],
  phase: ["phase", "rad", 0, -6.28, 6.28, "lin"],
};
const METRIC_COLUMNS = ["iae", "max_abs_error", "steady_state_error", "overshoot_percent",
  "settling_time", "stuck_time", "stick_phases", "limit_cycle_amplitude", "oscillation_amplitude",
  "speed_ripple_rms", "flat_spot_duration", "load_peak_deviation", "torque_noise_rms"];

const state = {
  builtins: [],
  base: null,        // {file} for a built-in scenario, {upload: name} for an uploaded one
  baseScenario: {},  // the scenario as loaded
  current: {},       // the scenario as edited
  units: { position: "p.u.", speed: "p.u.", torque: "p.u.", per_unit: true },
  hidden: new Set(),
  last: null,
  inFlight: false,   // a simulate request is on its way
  queued: false,     // a send is due at the end of this event turn
  changedAt: null,   // performance.now() of the oldest change not yet sent
};

// One entry per drawn answer, newest last, in milliseconds: from the change to the frame that
// shows it (`change_to_paint`), of which the request (`request`, the server's own share
// `server`) and the drawing (`render`).
window.stictionTimings = [];

const $ = (id) => document.getElementById(id);
const clone = (v) => JSON.parse(JSON.stringify(v));

function el(tag, attrs, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) {
    if (v === undefined || v === null || v === false) continue;
    if (k === "class") e.className = v;
    else if (k.startsWith("on")) e.addEventListener(k.slice(2), v);
    else e.setAttribute(k, v === true ? "" : v);
  }
  for (const c of children.flat()) {
    if (c !== null && c !== undefined) e.append(c instanceof Node ? c : String(c));
  }
  return e;
}

function svgEl(tag, attrs) {
  const e = document.createElementNS(SVGNS, tag);
  for (const [k, v] of Object.entries(attrs || {})) e.setAttribute(k, v);
  return e;
}

// Three significant digits, as the command line's tables.
function fmt(v) {
  if (v === null || v === undefined) return "-";
  if (typeof v === "boolean") return v ? "yes" : "no";
  if (typeof v !== "number") return String(v);
  if (v === 0) return "0";
  const a = Math.abs(v);
  if (a >= 1e-3 && a < 1e5) return String(Number(v.toPrecision(3)));
  return v.toExponential(2).replace(/\.?0+e/, "e").replace("e+", "e");
}

function unitName(u) {
  const U = state.units;
  const ref = (state.current.reference || {}).mode === "speed" ? U.speed : U.position;
  const map = { t: "s", pos: U.position, speed: U.speed, torque: U.torque,
    tps: U.per_unit ? "p.u." : `${U.torque}/(${U.speed})`, "-": "", ref,
    "ref/s": `${ref}/s`, "pos/s": `${U.position}/s`, "pos/s^2": `${U.position}/s²`,
    "per-pos": `per ${U.position}`,
    ti: U.per_unit ? "s" : `${U.speed} s/ctl`, kw: U.per_unit ? "p.u." : `ctl/(${U.speed})`,
    ka: U.per_unit ? "p.u." : "1/s" };
  return u in map ? map[u] : u;
}

// ---------------------------------------------------------------------------------------------
// The scenario as a tree of keys: get, set and remove by path ("drive.tm", "structure.2.te").

function getPath(obj, path) {
  let o = obj;
  for (const p of path.split(".")) {
    if (o === undefined || o === null) return undefined;
    o = Array.isArray(o) ? o[Number(p) - 1] : o[p];
  }
  return o;
}

function setPath(obj, path, value) {
  const parts = path.split(".");
  let o = obj;
  for (let i = 0; i < parts.length - 1; i++) {
    const p = parts[i];
    const nextIsIndex = /^\d+$/.test(parts[i + 1]);
    const key = Array.isArray(o) ? Number(p) - 1 : p;
    if (o[key] === undefined || o[key] === null || typeof o[key] !== "object") o[key] = nextIsIndex ? [] : {};
    o = o[key];
  }
  const last = parts[parts.length - 1];
  const key = Array.isArray(o) ? Number(last) - 1 : last;
  if (value === undefined) {
    if (Array.isArray(o)) o[key] = undefined; else delete o[key];
  } else {
    o[key] = value;
  }
}

const isEmptyTable = (x) => !!x && typeof x === "object" && !Array.isArray(x) && Object.keys(x).length === 0;

// Removes empty tables (but not a compensation table whose keys all have defaults: empty, it is
// the method at its defaults) and the holes of arrays left by removed keys.
function tidy(v) {
  if (Array.isArray(v)) return v.map(tidy).filter((x) => x !== undefined && !isEmptyTable(x));
  if (v && typeof v === "object") {
    for (const k of Object.keys(v)) {
      v[k] = tidy(v[k]);
      if (v[k] === undefined || (isEmptyTable(v[k]) && !KEEP_EMPTY.has(k))) delete v[k];
    }
  }
  return v;
}

// Leaves of a scenario: tables by key (an empty table is a leaf `{}`), arrays of tables by
// 1-based index, other arrays whole.
function flatten(v, prefix, out) {
  out = out || new Map();
  if (isEmptyTable(v) && prefix) {
    out.set(prefix, {});
  } else if (v && typeof v === "object" && !Array.isArray(v)) {
    for (const [k, x] of Object.entries(v)) flatten(x, prefix ? `${prefix}.${k}` : k, out);
  } else if (Array.isArray(v) && v.some((x) => x && typeof x === "object")) {
    v.forEach((x, i) => flatten(x, `${prefix}.${i + 1}`, out));
  } else {
    out.set(prefix, v);
  }
  return out;
}

function encodeValue(v) {
  if (typeof v === "string") {
    try { JSON.parse(v); return encodeURIComponent(JSON.stringify(v)); } catch (_) { return encodeURIComponent(v); }
  }
  return encodeURIComponent(JSON.stringify(v));
}

function decodeValue(s) {
  const t = decodeURIComponent(s);
  try { return JSON.parse(t); } catch (_) { return t; }
}

// The fragment: the built-in file and the keys that differ from it (`-key` for a removed one),
// or an uploaded scenario whole; and the structures hidden from the plots.
function writeHash() {
  const parts = [];
  if (state.base && state.base.file) {
    parts.push(`s=${encodeURIComponent(state.base.file)}`);
    const a = flatten(state.baseScenario, ""), b = flatten(state.current, "");
    for (const [k, v] of b) {
      if (!a.has(k) || JSON.stringify(a.get(k)) !== JSON.stringify(v)) parts.push(`${k}=${encodeValue(v)}`);
    }
    for (const k of a.keys()) if (!b.has(k)) parts.push(`-${k}`);
  } else {
    parts.push(`scenario=${encodeURIComponent(JSON.stringify(state.current))}`);
  }
  if (state.hidden.size) parts.push(`hide=${[...state.hidden].map(encodeURIComponent).join(",")}`);
  history.replaceState(null, "", `#${parts.join("&")}`);
}

function readHash() {
  const h = location.hash.replace(/^#/, "");
  if (!h) return null;
  const out = { file: null, scenario: null, sets: [], removes: [], hide: [] };
  for (const part of h.split("&")) {
    if (!part) continue;
    if (part.startsWith("-")) { out.removes.push(decodeURIComponent(part.slice(1))); continue; }
    const i = part.indexOf("=");
    const k = decodeURIComponent(i < 0 ? part : part.slice(0, i));
    const v = i < 0 ? "" : part.slice(i + 1);
    if (k === "s") out.file = decodeURIComponent(v);
    else if (k === "scenario") { try { out.scenario = JSON.parse(decodeURIComponent(v)); } catch (_) { /* a broken link: ignored */ } }
    else if (k === "hide") out.hide = v.split(",").filter(Boolean).map(decodeURIComponent);
    else out.sets.push([k, decodeValue(v)]);
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// Controls

function sliderSpec(value, min, max, scale) {
  if (scale === "logint") return { min, max, log: true, int: true };
  if (scale === "log" || scale === "log0") return { min, max, log: true, zero: scale === "log0" };
  if (scale === "lin") return { min, max, log: false };
  // A decade either side of the value (re-centred when the slider is released).
  const a = Math.abs(value) || 1;
  return { min: a / 10, max: a * 10, log: true, signed: value < 0 };
}

const STEPS = 1000;
function toSlider(v, s) {
  if (s.log) {
    const a = Math.abs(v);
    if (s.zero && a === 0) return 0;
    const lo = Math.log10(Math.max(s.min, s.zero ? s.max * 1e-6 : s.min) || 1e-12), hi = Math.log10(s.max);
    const x = (Math.log10(Math.max(a, 1e-300)) - lo) / (hi - lo);
    return Math.round(Math.min(1, Math.max(0, x)) * STEPS);
  }
  return Math.round(Math.min(1, Math.max(0, (v - s.min) / (s.max - s.min))) * STEPS);
}
function fromSlider(x, s) {
  const f = x / STEPS;
  if (s.log) {
    if (s.zero && x === 0) return 0;
    const lo = Math.log10(Math.max(s.min, s.zero ? s.max * 1e-6 : s.min) || 1e-12), hi = Math.log10(s.max);
    const v = s.int ? Math.round(10 ** (lo + f * (hi - lo))) : Number((10 ** (lo + f * (hi - lo))).toPrecision(3));
    return s.signed ? -v : v;
  }
  return Number((s.min + f * (s.max - s.min)).toPrecision(4));
}

// The value shown at `path`: a scenario without structures shows the seven defaults.
function valueAt(path) {
  const sc = state.current.structure ? state.current : { ...state.current, structure: DEFAULT_STRUCTURES };
  return getPath(sc, path);
}

// A numeric control: a slider and a number field bound to `path` of the scenario.
function numberControl(path, key, label, unit, def, min, max, scale) {
  const value = valueAt(path);
  const shown = value !== undefined ? value : def;
  const spec = sliderSpec(typeof shown === "number" ? shown : (min || 0), min, max, scale);
  const slider = el("input", { type: "range", min: 0, max: STEPS, step: 1, "aria-label": `${key} slider` });
  const num = el("input", { type: "number", step: "any", "aria-label": key, title: key });
  const row = el("div", { class: "ctl" + (value === undefined ? " default" : ""), "data-key": key },
    el("span", { class: "name", title: `${key}${unit ? ` (${unitName(unit)})` : ""}` },
      label, " ", el("small", {}, unit ? unitName(unit) : "")),
    slider, num);
  if (typeof shown === "number") { slider.value = toSlider(shown, spec); num.value = shown; }
  else { slider.value = 0; num.placeholder = "default"; }
  slider.addEventListener("input", () => {
    const v = fromSlider(Number(slider.value), spec);
    num.value = v;
    row.classList.remove("default");
    change(path, v);
  });
  slider.addEventListener("change", () => {
    // A relative slider re-centres on the value it was released at.
    if (!scale) { const v = Number(num.value); Object.assign(spec, sliderSpec(v)); slider.value = toSlider(v, spec); }
  });
  num.addEventListener("change", () => {
    if (num.value === "") { row.classList.add("default"); change(path, undefined); return; }
    const v = scale === "logint" ? Math.round(Number(num.value)) : Number(num.value);
    if (!Number.isFinite(v)) return;
    if (scale === "logint") num.value = v;
    if (!scale) Object.assign(spec, sliderSpec(v));
    slider.value = toSlider(v, spec);
    row.classList.remove("default");
    change(path, v);
  });
  return row;
}

function selectControl(path, key, label, options, def, onChange) {
  const value = valueAt(path);
  return choiceControl(key, label, options, value !== undefined ? value : def,
    (v) => (onChange ? onChange(v) : change(path, v, true)));
}

// A select that is not one key of the scenario (or whose change rewrites more than its key);
// an option is a value or [value, text].
function choiceControl(key, label, options, value, onChange) {
  const sel = el("select", { "aria-label": key, class: "wide" }, options.map((o) => {
    const [v, text] = Array.isArray(o) ? o : [o, o];
    return el("option", { value: v, selected: value === v }, text);
  }));
  sel.addEventListener("change", () => onChange(sel.value));
  return el("div", { class: "ctl", "data-key": key }, el("span", { class: "name" }, label), sel);
}

function boolControl(path, key, label, def) {
  const value = valueAt(path);
  const box = el("input", { type: "checkbox", "aria-label": key, checked: value !== undefined ? value : def });
  box.addEventListener("change", () => change(path, box.checked));
  return el("div", { class: "ctl", "data-key": key }, el("span", { class: "name" }, label), el("span", { class: "wide" }, box));
}

function textControl(path, key, label) {
  const input = el("input", { type: "text", "aria-label": key, class: "wide", value: valueAt(path) || "" });
  input.addEventListener("change", () => change(path, input.value || undefined));
  return el("div", { class: "ctl", "data-key": key }, el("span", { class: "name" }, label), input);
}

function signalControls(table, title, withMode) {
  const sig = state.current[table] || {};
  const shape = sig.shape || "step";
  const fs = el("fieldset", {}, el("legend", {}, title));
  if (withMode) {
    fs.append(selectControl(`${table}.mode`, `${table}.mode`, "mode", ["position", "speed"], "position"));
  }
  fs.append(selectControl(`${table}.shape`, `${table}.shape`, "shape", Object.keys(SHAPES), "step", (v) => {
    // Keys of the old shape do not apply to the new one.
    const s = state.current[table] || {};
    const keep = { shape: v };
    if (s.mode) keep.mode = s.mode;
    for (const k of SHAPES[v]) if (s[k] !== undefined) keep[k] = s[k];
    for (const k of SHAPES[v]) if (keep[k] === undefined && k !== "start" && k !== "phase" && k !== "offset") keep[k] = s.amplitude || s.value || s.distance || 1e-3;
    state.current[table] = keep;
    rebuild();
  }));
  for (const k of SHAPES[shape] || []) {
    const [label, unit] = SIGNAL[k];
    const v = sig[k];
    const range = k === "start" ? [0, state.current.duration || 1, "lin"] : k === "phase" ? [-6.28, 6.28, "lin"] : [null, null, null];
    fs.append(numberControl(`${table}.${k}`, `${table}.${k}`, label, unit, v === undefined && (k === "start" || k === "phase" || k === "offset") ? 0 : undefined, ...range));
  }
  return fs;
}

// The drive's sampling time and TB (the ranges relative to the drive); per-unit form.
function driveTimes() {
  const d = state.current.drive || {};
  return { T: d.sample_time || 1e-3, tb: d.tb || 1 };
}

// A drive given by its data sheet (inertia or mass, rated values) or a file in physical units:
// torques, speeds and positions are not per-unit there, so their sliders span a decade either
// side of the value and the per-unit defaults are not shown.
function dataSheet() {
  const sc = state.current, d = sc.drive || {};
  return !!sc.units || ["inertia", "mass", "rated_torque", "rated_force"].some((k) => d[k] !== undefined);
}

const DIMENSIONAL = new Set(["torque", "speed", "tps", "pos", "per-pos"]);

const refMode = () => ((state.current.reference || {}).mode === "speed" ? "speed" : "position");

// A number control whose range may depend on the drive (a function of T and TB), with relative
// sliders for quantities in physical units.
function keyControl(path, key, label, unit, def, min, max, scale) {
  const d = driveTimes();
  const at = (x) => (typeof x === "function" ? x(d) : x);
  if (dataSheet() && DIMENSIONAL.has(unit)) return numberControl(path, key, label, unit, def, null, null, null);
  return numberControl(path, key, label, unit, def, at(min), at(max), scale);
}

// The encoder quantum in position units, if the drive has an encoder.
function encoderQuantum() {
  const sc = state.current, d = sc.drive || {};
  if (d.encoder_resolution > 0) return d.encoder_resolution;
  if (d.encoder_counts > 0 && !sc.units) return 1 / d.encoder_counts;
  return undefined;
}

// The plant's value of a friction key, as a compensation method takes it by default (the
// coulomb model's breakaway is its Coulomb torque, LuGre's viscous term its sigma2).
function plantFriction(k) {
  const f = state.current.friction || {};
  const model = f.model || "karnopp";
  const keys = FRICTION_MODELS[model] || [];
  const si = dataSheet();
  const val = (key) => {
    if (!keys.includes(key)) return undefined;
    if (f[key] !== undefined) return f[key];
    const def = FRICTION[key][2];
    return si || def === null ? undefined : def;
  };
  switch (k) {
    case "static": return model === "coulomb" ? val("coulomb") : val("static");
    case "viscous": return model === "lugre" ? val("sigma2") : val("viscous");
    case "sigma0": return model === "lugre" ? val("sigma0") : (si ? undefined : 1e5);
    case "sigma1": return model === "lugre" ? f.sigma1 : undefined;
    case "sigma2": return model === "lugre" ? val("sigma2") : val("viscous");
    case "exponent": { const v = val("exponent"); return v === undefined ? 2 : v; }
    default: return val(k);
  }
}

// The default of a method's key as the README gives it, where the page can know it.
function methodDefault(table, k, t) {
  if (k in FRICTION) return plantFriction(k);
  const si = dataSheet(), { T, tb } = driveTimes();
  switch (k) {
    case "level": return 1;
    case "zero_speed_band": {
      const q = encoderQuantum();
      if (t.source !== "measured" || q === undefined) return 0;
      return si ? undefined : Number((tb * q / T).toPrecision(3));
    }
    case "speed": return refMode() === "speed" ? 0 : 1;
    case "acceleration": return 1;
    case "band": return encoderQuantum();
    case "max_amplitude": {
      const ms = t.static !== undefined ? t.static : plantFriction("static");
      const limit = (state.current.drive || {}).torque_limit;
      return si || ms === undefined ? undefined : Math.min(2 * ms, limit === undefined ? Infinity : limit);
    }
    case "max_pulse_samples": return 10;
    case "rest_time": return 0.01;
    case "rest_speed": return 0;
    default: return undefined;
  }
}

const FF_DEFAULT_MODEL = () => (["stribeck", "lugre"].includes((state.current.friction || {}).model) ? "stribeck" : "coulomb-viscous");

// A method's table as it is added: at its defaults, with the keys it requires (or that the
// plant cannot give) set to a starting value.
function newMethod(table) {
  const si = dataSheet();
  const t = {};
  if (table === "friction_feedforward" || table === "lugre_observer") {
    if (plantFriction("coulomb") === undefined && !si) t.coulomb = FRICTION.coulomb[2];
    // LuGre with a breakaway hump needs a Stribeck speed the plant may not have.
    if (table === "lugre_observer" && plantFriction("stribeck_speed") === undefined && !si) t.stribeck_speed = FRICTION.stribeck_speed[2];
  } else if (table === "hunting") {
    t.measure = "freeze";
    if (encoderQuantum() === undefined) t.band = 1e-6;
  } else if (table === "dither") {
    const mc = plantFriction("coulomb");
    t.amplitude = mc ? Number((mc / 2).toPrecision(3)) : 0.05;
    t.frequency = Number((0.1 / driveTimes().T).toPrecision(3));
  }
  return t;
}

// The controls of one compensation method of structure `i`.
function methodControls(i, table) {
  const n = i + 1, p = `structure.${n}.${table}`, key = `structure[${n}].${table}`;
  const t = state.current.structure[i][table] || {};
  const box = el("div", { class: "method", "data-method": key },
    el("div", { class: "head" }, el("span", {}, METHODS[table]),
      el("button", { type: "button", title: `remove the ${METHODS[table]}`, onclick: () => {
        delete state.current.structure[i][table];
        rebuild();
      } }, "×")));
  const number = (k) => {
    const [label, unit, , min, max, scale] = k in FRICTION ? FRICTION[k] : [COMPENSATION[k][0], COMPENSATION[k][1], null, ...COMPENSATION[k].slice(2)];
    box.append(keyControl(`${p}.${k}`, `${key}.${k}`, label, unit, methodDefault(table, k, t), min, max, scale));
  };
  // A new model or measure keeps only the keys that apply to it.
  const choose = (what, models, def, always) => selectControl(`${p}.${what}`, `${key}.${what}`, what, Object.keys(models), def, (v) => {
    const old = state.current.structure[i][table] || {};
    const keep = { [what]: v };
    for (const k of [...always, ...models[v]]) if (old[k] !== undefined) keep[k] = old[k];
    // A Stribeck curve needs a Stribeck speed the plant may not have.
    if (v === "stribeck" && keep.stribeck_speed === undefined && plantFriction("stribeck_speed") === undefined && !dataSheet()) {
      keep.stribeck_speed = FRICTION.stribeck_speed[2];
    }
    state.current.structure[i][table] = keep;
    rebuild();
  });
  if (table === "friction_feedforward") {
    const def = FF_DEFAULT_MODEL();
    box.append(choose("model", FF_MODELS, def, ["source"]));
    box.append(selectControl(`${p}.source`, `${key}.source`, "source", ["reference", "measured"], "reference"));
    for (const k of FF_MODELS[t.model || def] || []) number(k);
  } else if (table === "lugre_observer") {
    box.append(selectControl(`${p}.source`, `${key}.source`, "source", ["reference", "measured"], "measured"));
    for (const k of LUGRE_OBSERVER) number(k);
  } else if (table === "reference_feedforward") {
    number("speed");
    number("acceleration");
  } else if (table === "hunting") {
    box.append(choose("measure", HUNTING_MEASURES, "freeze", []));
    for (const k of HUNTING_MEASURES[t.measure] || []) number(k);
  } else if (table === "dither") {
    number("amplitude");
    number("frequency");
    box.append(selectControl(`${p}.waveform`, `${key}.waveform`, "waveform", ["sine", "square"], "sine"));
  }
  return box;
}

// Explicit gains instead of the design: seeded with the torque gains of the structure's last
// design, converted to controller units with its output gain, so the loop does not jump.
function setGains(i, explicit) {
  materialize();
  const st = state.current.structure[i];
  if (!explicit) {
    for (const k of ["ti", "kw", "ka", "km", "speed_controller"]) delete st[k];
    rebuild();
    return;
  }
  const d = state.last && state.last.design.find((x) => x.name === st.name);
  const g = st.output_gain || 1;
  const r = (v) => Number(v.toPrecision(4));
  for (const k of ["te", "km", "d2", "d3", "d4", "torque_noise_budget"]) delete st[k];
  if (d && Number.isFinite(d.kw)) {
    if (Number.isFinite(d.ti)) st.ti = r(d.ti * g);
    st.kw = r(d.kw / g);
    if (refMode() === "position" && Number.isFinite(d.ka)) st.ka = r(d.ka);
    if (st.kind === "acceleration-feedback" && Number.isFinite(d.km)) st.km = r(d.km);
  } else {
    // No design to start from (the last request failed): the server names what is missing.
    st.kw = 1;
  }
  rebuild();
}

function structureControls() {
  const list = state.current.structure || DEFAULT_STRUCTURES;
  const fs = el("fieldset", {}, el("legend", {}, "Structures"));
  if (!state.current.structure) fs.append(el("p", { class: "hint" }, "None listed: all seven at their default designs. A change lists them."));
  list.forEach((s, i) => {
    const n = i + 1, p = `structure.${n}`, key = `structure[${n}]`;
    const color = COLORS[i % COLORS.length];
    const swatch = el("span", { class: "swatch" });
    swatch.style.background = color;
    const remove = el("button", { type: "button", title: "remove this structure", onclick: () => {
      const l = clone(state.current.structure || DEFAULT_STRUCTURES);
      l.splice(i, 1);
      state.current.structure = l;
      rebuild();
    } }, "×");
    const box = el("div", { class: "structure" }, el("div", { class: "head" }, swatch, el("strong", {}, s.name || `#${n}`), remove));
    box.append(textControl(`${p}.name`, `${key}.name`, "name"));
    box.append(selectControl(`${p}.kind`, `${key}.kind`, "kind", ["standard", "acceleration-feedback", "disturbance-observer"], "standard", (v) => {
      materialize();
      const st = state.current.structure[i];
      st.kind = v;
      for (const k of ["estimator", "te", "km", "tf", "teo", "d4", "torque_noise_budget"]) delete st[k];
      if (v === "acceleration-feedback") st.estimator = "ideal";
      rebuild();
    }));
    const b = s.kind === "acceleration-feedback";
    if (b) {
      box.append(selectControl(`${p}.estimator`, `${key}.estimator`, "estimator", ["ideal", "difference", "filtered", "double-derivative", "observer"], "ideal", (v) => {
        materialize();
        const st = state.current.structure[i];
        st.estimator = v;
        for (const k of ["tf", "teo", "torque_noise_budget"]) delete st[k];
        rebuild();
      }));
    }
    const explicit = ["ti", "kw", "ka"].some((k) => s[k] !== undefined);
    box.append(choiceControl(`${key}.gains`, "gains", ["designed", "explicit"], explicit ? "explicit" : "designed", (v) => setGains(i, v === "explicit")));
    let keys = ["d2", "d3"];
    if (b) {
      keys = ["te", "km", "d2", "d3", "d4"];
      if (s.estimator === "filtered" || s.estimator === "double-derivative") keys.push("tf");
      if (s.estimator === "observer") keys.push("teo");
    } else if (s.kind === "disturbance-observer") {
      keys = ["tf", "d2", "d3"];
    }
    if (explicit) {
      // The gains replace te and the damping-optimum ratios; the filters keep their meaning.
      const form = s.speed_controller || "i-p";
      box.append(selectControl(`${p}.speed_controller`, `${key}.speed_controller`, "speed controller", Object.keys(SPEED_CONTROLLERS), "i-p", (v) => {
        const st = state.current.structure[i];
        st.speed_controller = v;
        if (v === "p") delete st.ti;
        rebuild();
      }));
      const gains = [...(SPEED_CONTROLLERS[form] || SPEED_CONTROLLERS["i-p"])];
      if (refMode() === "position") gains.push("ka");
      if (b) gains.push("km");
      for (const k of gains) {
        const [label, unit] = GAIN_KEYS[k];
        box.append(k === "km" ? numberControl(`${p}.km`, `${key}.km`, label, unit, 0, 0, 5, "lin")
          : numberControl(`${p}.${k}`, `${key}.${k}`, label, unit, undefined));
      }
      keys = keys.filter((k) => k === "tf" || k === "teo");
    }
    for (const k of keys) {
      const [label, unit] = STRUCTURE_KEYS[k];
      const ranges = { te: [1e-4, 0.1, "log"], km: [0, 5, "lin"], tf: [1e-5, 0.1, "log"], teo: [1e-5, 0.1, "log"], d2: [0.1, 1, "lin"], d3: [0.1, 1, "lin"], d4: [0.1, 1, "lin"] }[k];
      box.append(numberControl(`${p}.${k}`, `${key}.${k}`, label, unit, undefined, ...ranges));
    }
    // The noise budget binds the searched defaults of the filtered estimators (9), (10).
    if (b && !explicit && (s.estimator === "filtered" || s.estimator === "double-derivative")) {
      box.append(keyControl(`${p}.torque_noise_budget`, `${key}.torque_noise_budget`, "noise budget", "torque", undefined, 1e-6, 100, "log"));
    }
    for (const m of Object.keys(METHODS)) if (s[m] !== undefined) box.append(methodControls(i, m));
    const absent = Object.keys(METHODS).filter((m) => s[m] === undefined);
    if (absent.length) {
      box.append(choiceControl(`${key}.add`, "add method", [["", "choose…"], ...absent.map((m) => [m, METHODS[m]])], "", (v) => {
        if (!v) return;
        materialize();
        state.current.structure[i][v] = newMethod(v);
        rebuild();
      }));
    }
    fs.append(box);
  });
  fs.append(el("button", { type: "button", onclick: () => {
    materialize();
    const l = state.current.structure;
    let k = l.length + 1;
    while (l.some((s) => s.name === `A${k}`)) k++;
    l.push({ name: `A${k}`, kind: "standard" });
    rebuild();
  } }, "add structure"));
  return fs;
}

// A scenario that lists no structures gets the seven defaults listed before one is edited.
function materialize() {
  if (!state.current.structure) state.current.structure = clone(DEFAULT_STRUCTURES);
}

function buildControls() {
  const form = $("controls");
  form.replaceChildren();
  const sc = state.current;
  const top = el("fieldset", {}, el("legend", {}, "Scenario"));
  top.append(textControl("name", "name", "name"));
  top.append(numberControl("duration", "duration", "duration", "t", undefined, 0.01, 20, "log"));
  form.append(top);

  const drive = el("fieldset", {}, el("legend", {}, "Drive"));
  const d = sc.drive || {};
  // A drive given by its data sheet (inertia or mass, rated values) has no TM, TB keys.
  const si = dataSheet();
  for (const [k, label, unit, def, min, max, scale] of DRIVE) {
    if (si && (k === "tm" || k === "tb" || k === "torque_limit")) continue;
    if (scale === "bool") drive.append(boolControl(`drive.${k}`, `drive.${k}`, label, def));
    else drive.append(numberControl(`drive.${k}`, `drive.${k}`, label, unit, def === null ? undefined : def, min, max, scale));
  }
  for (const [k, label, unit] of SI_DRIVE) {
    // Without [units] the data-sheet form gives the rated speed in rpm.
    const u = k === "rated_speed" && !sc.units ? "rpm" : unit;
    if (d[k] !== undefined) drive.append(numberControl(`drive.${k}`, `drive.${k}`, label, u, undefined));
  }
  form.append(drive);

  const fr = el("fieldset", {}, el("legend", {}, "Friction"));
  const model = (sc.friction || {}).model || "karnopp";
  fr.append(selectControl("friction.model", "friction.model", "model", Object.keys(FRICTION_MODELS), "karnopp", (v) => {
    const old = sc.friction || {};
    const keep = { model: v };
    for (const k of FRICTION_MODELS[v]) if (old[k] !== undefined) keep[k] = old[k];
    state.current.friction = keep;
    rebuild();
  }));
  for (const k of FRICTION_MODELS[model]) {
    const [label, unit, def, min, max, scale] = FRICTION[k];
    fr.append(numberControl(`friction.${k}`, `friction.${k}`, label, unit, si ? undefined : (def === null ? undefined : def), si ? null : min, si ? null : max, si ? null : scale));
  }
  form.append(fr);

  if (sc.cogging) {
    const cg = el("fieldset", {}, el("legend", {}, "Cogging"));
    for (const [k, [label, unit, def, min, max, scale]] of Object.entries(COGGING)) {
      cg.append(keyControl(`cogging.${k}`, `cogging.${k}`, label, unit, def, min, max, scale));
    }
    cg.append(el("button", { type: "button", onclick: () => { delete state.current.cogging; rebuild(); } }, "remove the cogging"));
    form.append(cg);
  } else {
    form.append(el("p", {}, el("button", { type: "button", onclick: () => {
      // The virtual laboratory's cogging: 2 % torque, 36 periods per position unit.
      state.current.cogging = { amplitude: 0.02, periods: 36 };
      rebuild();
    } }, "add cogging")));
  }

  form.append(signalControls("reference", "Reference", true));
  if (sc.load) {
    const lf = signalControls("load", "Load torque", false);
    lf.append(el("button", { type: "button", onclick: () => { delete state.current.load; rebuild(); } }, "remove the load"));
    form.append(lf);
  } else {
    form.append(el("p", {}, el("button", { type: "button", onclick: () => {
      state.current.load = { shape: "step", amplitude: 0.1, start: Number(((state.current.duration || 1) / 2).toPrecision(3)) };
      rebuild();
    } }, "add a load torque step")));
  }
  form.append(structureControls());

  const m = el("fieldset", {}, el("legend", {}, "Metrics"));
  m.append(numberControl("metrics.window_start", "metrics.window_start", "window start", "t", undefined, 0, sc.duration || 1, "lin"));
  form.append(m);
}

function rebuild() {
  buildControls();
  schedule();
}

function change(path, value, rebuildAfter) {
  if (path.startsWith("structure.")) materialize();
  // te and km of B are alternatives: the one moved wins.
  const m = path.match(/^structure\.(\d+)\.(te|km)$/);
  if (m && value !== undefined) {
    const st = state.current.structure[Number(m[1]) - 1];
    const other = m[2] === "te" ? "km" : "te";
    if (st && st[other] !== undefined && st.ti === undefined) {
      delete st[other];
      const row = document.querySelector(`[data-key="structure[${m[1]}].${other}"]`);
      if (row) { row.classList.add("default"); row.querySelector("input[type=number]").value = ""; }
    }
  }
  setPath(state.current, path, value);
  state.current = tidy(state.current);
  if (rebuildAfter) buildControls();
  schedule();
}

// ---------------------------------------------------------------------------------------------
// Requests

function schedule() {
  writeHash();
  if (state.changedAt === null) state.changedAt = performance.now();
  // A request in flight sends the changes made meanwhile when it answers; otherwise they go at
  // the end of this event turn, together with any other change of the same turn.
  if (state.inFlight || state.queued) return;
  state.queued = true;
  setTimeout(send, 0);
}

async function send() {
  state.queued = false;
  state.inFlight = true;
  const changedAt = state.changedAt;
  state.changedAt = null;
  const status = $("status");
  status.classList.add("busy");
  const t0 = performance.now();
  let answered = false;
  try {
    const r = await fetch("api/simulate", {
      method: "POST", headers: { "content-type": "application/json" },
      body: JSON.stringify(state.current),
    });
    const j = await r.json();
    const t1 = performance.now();
    const server = (r.headers.get("server-timing") || "").match(/dur=([\d.]+)/);
    const serverMs = server ? Number(server[1]) : null;
    answered = true;
    // Changes made meanwhile go at once, before this answer is drawn: the drawing and the next
    // request overlap, and a drag shows every answer on its way.
    const stale = state.changedAt !== null;
    finish();
    if (!stale) status.classList.remove("busy");
    if (!r.ok) {
      if (!stale) { showError(j.error); record(changedAt, t0, t1, t1, serverMs); }
      return;
    }
    showError(null);
    state.last = j;
    state.units = j.units;
    render(j);
    record(changedAt, t0, t1, performance.now(), serverMs);
  } catch (e) {
    if (!answered) finish();
    if (state.inFlight) return;
    status.classList.remove("busy");
    showError(answered ? { message: `the page could not draw the answer: ${e.message}`, kind: "internal" }
      : { message: `the server did not answer: ${e.message}`, kind: "network" });
  }
}

// The request is done: the changes made while it was in flight go now.
function finish() {
  state.inFlight = false;
  if (state.changedAt !== null) send();
}

// Times the update once its frame is painted (the callback after the next animation frame).
function record(changedAt, sent, answered, drawn, serverMs) {
  requestAnimationFrame(() => setTimeout(() => {
    const t = {
      change_to_paint: performance.now() - changedAt,
      request: answered - sent,
      server: serverMs,
      render: drawn - answered,
    };
    window.stictionTimings.push(t);
    if (window.stictionTimings.length > TIMINGS_KEPT) window.stictionTimings.shift();
    if (!state.inFlight) {
      $("status").textContent = `shown ${t.change_to_paint.toFixed(0)} ms after the change${serverMs === null ? "" : ` (server ${serverMs.toFixed(1)} ms)`}`;
    }
  }, 0));
}

function showError(err) {
  const box = $("error");
  document.querySelectorAll(".ctl.flagged").forEach((e) => e.classList.remove("flagged"));
  if (!err) { box.hidden = true; box.textContent = ""; return; }
  box.hidden = false;
  box.replaceChildren(el("strong", {}, err.kind === "bad_input" ? "bad input: " : `${err.kind || "error"}: `), err.message,
    err.key ? el("span", {}, " (key ", el("code", {}, err.key), ")") : "");
  if (err.key) {
    const row = document.querySelector(`[data-key="${CSS.escape(err.key)}"]`);
    if (row) row.classList.add("flagged");
  }
}

// ---------------------------------------------------------------------------------------------
// Rendering

function visible(names) {
  return names.map((n, i) => ({ name: n, i, color: COLORS[i % COLORS.length] })).filter((s) => !state.hidden.has(s.name));
}

function render(j) {
  $("title").textContent = `${j.scenario} (${j.mode} mode, ${j.samples} samples per structure)`;
  const b = state.builtins.find((x) => state.base && x.file === state.base.file);
  $("description").textContent = state.current.description || (b && b.description) || "";
  const names = j.design.map((d) => d.name);
  const legend = $("legend");
  legend.replaceChildren(...names.map((n, i) => {
    const box = el("input", { type: "checkbox", checked: !state.hidden.has(n) });
    box.addEventListener("change", () => {
      if (box.checked) state.hidden.delete(n); else state.hidden.add(n);
      writeHash();
      render(state.last);
    });
    const sw = el("span", { class: "swatch" });
    sw.style.background = COLORS[i % COLORS.length];
    return el("label", {}, box, sw, n);
  }));
  renderMetrics(j);
  renderDesign(j);
  renderPoles(j);
  renderResponses(j);
}

function table(head, rows, cls) {
  return el("table", { class: cls || "" }, el("thead", {}, el("tr", {}, head.map((h) => el("th", {}, h)))),
    el("tbody", {}, rows.map((r) => el("tr", {}, r.map((c) => (c instanceof Node ? c : el("td", {}, c)))))));
}

function renderMetrics(j) {
  const ms = j.metrics;
  const cols = [j.headline, ...METRIC_COLUMNS.filter((c) => c !== j.headline)]
    .filter((c) => ms.some((m) => m.metrics[c] !== null && m.metrics[c] !== undefined));
  const best = {};
  for (const c of cols) {
    const vals = ms.map((m) => m.metrics[c]).filter((v) => typeof v === "number").map(Math.abs);
    if (vals.length) best[c] = Math.min(...vals);
  }
  const rows = ms.map((m) => [m.name, ...cols.map((c) => {
    const v = m.metrics[c];
    return el("td", { class: typeof v === "number" && Math.abs(v) === best[c] && ms.length > 1 ? "best" : "" }, fmt(v));
  })]);
  $("metrics").replaceChildren(table(["structure", ...cols.map((c) => (c === j.headline ? `${c} (headline)` : c))], rows, "metrics"));
  const all = Object.keys(ms[0] ? ms[0].metrics : {});
  $("all-metrics").replaceChildren(table(["metric", ...ms.map((m) => m.name)], all.map((k) => [k, ...ms.map((m) => fmt(m.metrics[k]))])));
}

function renderDesign(j) {
  const filt = (f) => Object.entries(f || {}).filter(([, v]) => v !== null).map(([k, v]) => `${k.toUpperCase()} = ${fmt(v)}`).join(", ") || "-";
  const rows = j.design.map((d) => [d.name, fmt(d.te), fmt(d.ti), fmt(d.kw), fmt(d.km), fmt(d.ka), fmt(d.ts), filt(d.filters),
    d.max_pole_magnitude.toFixed(5), fmt(d.least_damping), fmt(d.noise_gain), fmt(d.stiffness_low_frequency),
    el("td", { class: d.accepted ? "" : "no" }, d.accepted ? "yes" : "NO")]);
  $("design").replaceChildren(table(["structure", "Te (s)", "TI (s)", "Kw", "Km", "Ka", "TS (s)", "filter (s)", "max |z|", "damping", "noise gain", "stiffness(0)", "accepted"], rows, "design"));
}

function niceTicks(lo, hi, n) {
  if (!(hi > lo)) { hi = lo + 1; }
  const step0 = (hi - lo) / n, mag = 10 ** Math.floor(Math.log10(step0));
  const step = [1, 2, 5, 10].map((m) => m * mag).find((s) => s >= step0) || step0;
  const out = [];
  for (let v = Math.ceil(lo / step) * step; v <= hi + step * 1e-9; v += step) out.push(Math.abs(v) < step * 1e-9 ? 0 : v);
  return out;
}

// A line plot: curves as polylines over shared x/y ranges, axes with ticks and labels.
function linePlot(svg, { width, height, curves, xlabel, ylabel, title }) {
  svg.replaceChildren();
  svg.setAttribute("viewBox", `0 0 ${width} ${height}`);
  const L = 62, R = 10, T = title ? 18 : 8, B = 30;
  let x0 = Infinity, x1 = -Infinity, y0 = Infinity, y1 = -Infinity;
  for (const c of curves) {
    for (let i = 0; i < c.x.length; i++) {
      const x = c.x[i], y = c.y[i];
      if (!Number.isFinite(x) || !Number.isFinite(y)) continue;
      if (x < x0) x0 = x; if (x > x1) x1 = x; if (y < y0) y0 = y; if (y > y1) y1 = y;
    }
  }
  if (!Number.isFinite(x0)) { x0 = 0; x1 = 1; y0 = 0; y1 = 1; }
  if (y1 - y0 < 1e-300 || y1 - y0 < 1e-12 * Math.max(Math.abs(y0), Math.abs(y1))) { const m = Math.abs(y0) || 1; y0 -= 0.05 * m; y1 += 0.05 * m; }
  const pad = 0.04 * (y1 - y0); y0 -= pad; y1 += pad;
  if (x1 <= x0) x1 = x0 + 1;
  const sx = (x) => L + ((x - x0) / (x1 - x0)) * (width - L - R);
  const sy = (y) => T + (1 - (y - y0) / (y1 - y0)) * (height - T - B);
  if (title) svg.append(Object.assign(svgEl("text", { x: L, y: 12 }), { textContent: title }));
  for (const v of niceTicks(y0, y1, 4)) {
    svg.append(svgEl("line", { class: "grid", x1: L, x2: width - R, y1: sy(v), y2: sy(v) }));
    svg.append(Object.assign(svgEl("text", { x: L - 4, y: sy(v) + 4, "text-anchor": "end" }), { textContent: fmt(v) }));
  }
  for (const v of niceTicks(x0, x1, 6)) {
    svg.append(svgEl("line", { class: "grid", x1: sx(v), x2: sx(v), y1: T, y2: height - B }));
    svg.append(Object.assign(svgEl("text", { x: sx(v), y: height - B + 13, "text-anchor": "middle" }), { textContent: fmt(v) }));
  }
  svg.append(svgEl("rect", { class: "axis", x: L, y: T, width: width - L - R, height: height - T - B }));
  svg.append(Object.assign(svgEl("text", { x: (L + width - R) / 2, y: height - 3, "text-anchor": "middle" }), { textContent: xlabel }));
  svg.append(Object.assign(svgEl("text", { x: 12, y: (T + height - B) / 2, "text-anchor": "middle", transform: `rotate(-90 12 ${(T + height - B) / 2})` }), { textContent: ylabel }));
  for (const c of curves) {
    let pts = "";
    for (let i = 0; i < c.x.length; i++) pts += `${sx(c.x[i]).toFixed(1)},${sy(c.y[i]).toFixed(1)} `;
    const line = svgEl("polyline", { class: c.reference ? "reference" : "curve", points: pts, "data-name": c.name || "" });
    if (!c.reference) line.setAttribute("stroke", c.color);
    svg.append(line);
  }
}

function renderResponses(j) {
  const T = j.sample_time;
  const shown = visible(j.traces.map((t) => t.name));
  const out = j.mode === "speed" ? "speed" : "position";
  const U = j.units;
  const yUnit = j.mode === "speed" ? U.speed : U.position;
  const panels = [
    ["output", `${out} (${yUnit})`, `controlled variable: ${out}, with the reference (dashed)`, true],
    ["error", `error (${yUnit})`, "error: reference − output", false],
    ["torque_ref", `m1R (${U.torque})`, "torque reference m1R", false],
    ["friction", `friction (${U.torque})`, "friction torque", false],
  ];
  const box = $("responses");
  box.replaceChildren();
  for (const [field, ylabel, title, withRef] of panels) {
    const svg = svgEl("svg", { role: "img", "aria-label": title, "data-panel": field });
    const curves = shown.map((s) => {
      const t = j.traces[s.i];
      return { name: s.name, color: s.color, x: t.k.map((k) => k * T), y: t[field] };
    });
    if (withRef && j.traces.length) {
      const t = j.traces[0];
      curves.push({ reference: true, x: t.k.map((k) => k * T), y: t.reference });
    }
    linePlot(svg, { width: 900, height: 210, curves, xlabel: "t (s)", ylabel, title });
    box.append(svg);
  }
  const z = j.zoom;
  $("zoom-title").textContent = `Zoom: ${z.title}`;
  const zc = shown.map((s) => {
    const t = z.traces[s.i];
    return { name: s.name, color: s.color, x: t.k.map((k) => k * T), y: t.speed };
  });
  linePlot($("zoom"), { width: 640, height: 300, curves: zc, xlabel: "t (s)", ylabel: `speed (${U.speed})` });
}

function renderPoles(j) {
  const svg = $("poles");
  svg.replaceChildren();
  const W = 420, M = 34;
  const shown = visible(j.design.map((d) => d.name));
  const all = [];
  for (const s of shown) for (const p of j.design[s.i].discrete_poles) all.push(p);
  let lo = -1.1, hi = 1.1, ylo = -1.1, yhi = 1.1;
  if ($("pole-zoom").checked && all.length) {
    // The dominant poles: the slowest half, nearest to z = 1.
    const mags = all.map(([re, im]) => Math.hypot(re, im)).sort((a, b) => b - a);
    const cut = mags[Math.floor(mags.length / 2)] * 0.999;
    const dom = all.filter(([re, im]) => Math.hypot(re, im) >= cut);
    const xs = dom.map((p) => p[0]).concat([1]), ys = dom.map((p) => p[1]);
    const cx = (Math.min(...xs) + Math.max(...xs)) / 2, cy = 0;
    const half = Math.max(1e-6, (Math.max(...xs) - Math.min(...xs)) / 2, Math.max(...ys.map(Math.abs))) * 1.25;
    lo = cx - half; hi = cx + half; ylo = cy - half; yhi = cy + half;
  }
  const sx = (x) => M + ((x - lo) / (hi - lo)) * (W - 2 * M);
  const sy = (y) => W - M - ((y - ylo) / (yhi - ylo)) * (W - 2 * M);
  const clip = svgEl("clipPath", { id: "pole-clip" });
  clip.append(svgEl("rect", { x: M, y: M, width: W - 2 * M, height: W - 2 * M }));
  svg.append(clip);
  for (const v of niceTicks(lo, hi, 4)) {
    svg.append(svgEl("line", { class: "grid", x1: sx(v), x2: sx(v), y1: M, y2: W - M }));
    svg.append(Object.assign(svgEl("text", { x: sx(v), y: W - M + 13, "text-anchor": "middle" }), { textContent: fmt(v) }));
  }
  for (const v of niceTicks(ylo, yhi, 4)) {
    svg.append(svgEl("line", { class: "grid", x1: M, x2: W - M, y1: sy(v), y2: sy(v) }));
    svg.append(Object.assign(svgEl("text", { x: M - 4, y: sy(v) + 4, "text-anchor": "end" }), { textContent: fmt(v) }));
  }
  svg.append(svgEl("rect", { class: "axis", x: M, y: M, width: W - 2 * M, height: W - 2 * M }));
  const g = svgEl("g", { "clip-path": "url(#pole-clip)" });
  // The unit circle as a polyline (exact at any zoom).
  let pts = "";
  for (let i = 0; i <= 720; i++) { const a = (i / 720) * 2 * Math.PI; pts += `${sx(Math.cos(a)).toFixed(2)},${sy(Math.sin(a)).toFixed(2)} `; }
  g.append(svgEl("polyline", { class: "axis", points: pts, "data-name": "unit circle" }));
  g.append(svgEl("line", { class: "axis", x1: sx(lo), x2: sx(hi), y1: sy(0), y2: sy(0) }));
  for (const s of shown) {
    for (const [re, im] of j.design[s.i].discrete_poles) {
      const x = sx(re), y = sy(im), r = 4;
      const mark = svgEl("path", { d: `M${x - r},${y - r}L${x + r},${y + r}M${x - r},${y + r}L${x + r},${y - r}`, stroke: s.color, "stroke-width": 1.6, class: "pole", "data-name": s.name });
      const tip = svgEl("title", {});
      tip.textContent = `${s.name}: ${fmt(re)} ${im >= 0 ? "+" : "−"} ${fmt(Math.abs(im))}j, |z| = ${Math.hypot(re, im).toFixed(5)}`;
      mark.append(tip);
      g.append(mark);
    }
  }
  svg.append(g);
  svg.append(Object.assign(svgEl("text", { x: W / 2, y: W - 4, "text-anchor": "middle" }), { textContent: "Re z" }));
  svg.append(Object.assign(svgEl("text", { x: 10, y: W / 2, "text-anchor": "middle", transform: `rotate(-90 10 ${W / 2})` }), { textContent: "Im z" }));
}

// ---------------------------------------------------------------------------------------------
// Loading, uploads, downloads, replay

function loadBuiltin(file, hash) {
  const b = state.builtins.find((x) => x.file === file) || state.builtins[0];
  state.base = { file: b.file };
  state.baseScenario = clone(b.scenario);
  state.current = clone(b.scenario);
  if (hash) {
    for (const k of hash.removes) setPath(state.current, k, undefined);
    for (const [k, v] of hash.sets) setPath(state.current, k, v);
    state.current = tidy(state.current);
  }
  $("builtin").value = b.file;
  state.units = { position: "p.u.", speed: "p.u.", torque: "p.u.", per_unit: !b.scenario.units };
  rebuild();
}

function download(name, blob) {
  const a = el("a", { href: URL.createObjectURL(blob), download: name });
  document.body.append(a);
  a.click();
  setTimeout(() => { URL.revokeObjectURL(a.href); a.remove(); }, 1000);
}

const slug = (s) => (s || "scenario").toLowerCase().replace(/[^a-z0-9]+/g, "-").replace(/^-|-$/g, "") || "scenario";

async function postJson(url, body) {
  const r = await fetch(url, { method: "POST", headers: { "content-type": "application/json" }, body: JSON.stringify(body) });
  return r;
}

async function uploadScenario(file) {
  const text = await file.text();
  const json = /\.json$/i.test(file.name);
  const r = await fetch("api/scenario", { method: "POST", headers: { "content-type": json ? "application/json" : "application/toml" }, body: text });
  const j = await r.json();
  if (!r.ok) {
    showError({ ...j.error, message: `${file.name}: ${j.error.message}` });
    return;
  }
  showError(null);
  state.base = { upload: file.name };
  state.baseScenario = clone(j.scenario);
  state.current = clone(j.scenario);
  state.units = j.units;
  state.hidden.clear();
  $("builtin").value = "";
  rebuild();
}

async function runReplay() {
  const pick = (id) => $(id).files[0];
  const [e, r, m] = ["replay-experiment", "replay-record", "replay-model"].map(pick);
  const box = $("replay-error");
  if (!e || !r || !m) { box.hidden = false; box.textContent = "choose the experiment, its record and a model"; return; }
  const res = await postJson("api/replay", { experiment: await e.text(), record: await r.text(), model: await m.text(), points: 2000 });
  const j = await res.json();
  if (!res.ok) { box.hidden = false; box.textContent = j.error.message; return; }
  box.hidden = true;
  const out = $("replay-result");
  out.replaceChildren(el("p", {}, `${j.experiment} with ${j.model}: position error ${fmt(j.errors.position_error_percent)} %, speed error ${fmt(j.errors.speed_error_percent)} %, control error ${fmt(j.errors.control_error_percent)} % (${j.samples} samples)`));
  const t = j.traces, x = t.k.map((k) => k * j.sample_time);
  for (const [a, b, label] of [["position_measured", "position_simulated", `position (${j.units.position})`],
    ["speed_measured", "speed_simulated", `speed (${j.units.speed}, filtered)`], ["control_measured", "control_simulated", "control (controller units)"]]) {
    const svg = svgEl("svg", { role: "img", "aria-label": label });
    linePlot(svg, { width: 900, height: 200, xlabel: "t (s)", ylabel: label, title: `${label}: measured (blue), replayed (red)`,
      curves: [{ name: "measured", color: COLORS[0], x, y: t[a] }, { name: "replayed", color: COLORS[1], x, y: t[b] }] });
    out.append(svg);
  }
}

async function init() {
  $("controls").addEventListener("submit", (e) => e.preventDefault());
  const r = await fetch("api/scenarios");
  const j = await r.json();
  state.builtins = j.scenarios;
  const sel = $("builtin");
  sel.append(el("option", { value: "", disabled: true }, "(uploaded)"));
  for (const b of state.builtins) sel.append(el("option", { value: b.file }, `${b.file}: ${b.name}`));
  sel.addEventListener("change", () => { state.hidden.clear(); loadBuiltin(sel.value); });
  $("upload").addEventListener("change", (e) => { const f = e.target.files[0]; if (f) uploadScenario(f); e.target.value = ""; });
  $("pole-zoom").addEventListener("change", () => state.last && renderPoles(state.last));
  $("download-toml").addEventListener("click", async () => {
    const res = await fetch("api/scenario", { method: "POST", headers: { "content-type": "application/json" }, body: JSON.stringify(state.current) });
    const k = await res.json();
    if (!res.ok) { showError(k.error); return; }
    download(`${slug(state.current.name)}.toml`, new Blob([k.toml], { type: "application/toml" }));
  });
  $("download-csv").addEventListener("click", async () => {
    const res = await fetch("api/simulate/csv", { method: "POST", headers: { "content-type": "application/json" }, body: JSON.stringify(state.current) });
    if (!res.ok) { showError((await res.json()).error); return; }
    download(`${slug(state.current.name)}.csv`, await res.blob());
  });
  $("copy-link").addEventListener("click", () => {
    writeHash();
    if (navigator.clipboard) navigator.clipboard.writeText(location.href).catch(() => {});
    $("status").textContent = "link in the address bar";
  });
  $("replay-run").addEventListener("click", () => runReplay().catch((e) => { $("replay-error").hidden = false; $("replay-error").textContent = String(e); }));
  const hash = readHash();
  if (hash) for (const n of hash.hide) state.hidden.add(n);
  if (hash && hash.scenario) {
    state.base = { upload: "link" };
    state.baseScenario = clone(hash.scenario);
    state.current = clone(hash.scenario);
    sel.value = "";
    rebuild();
  } else {
    loadBuiltin(hash && hash.file ? hash.file : "low-speed.toml", hash);
  }
}

init().catch((e) => showError({ message: `the page could not start: ${e.message}`, kind: "internal" }));
