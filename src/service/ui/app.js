// The operator's page: every number and chart comes from this service's own endpoints
// (/vehicles, /speed-limits, /sweep?format=svg, /simulate?format=svg, /sites, a site's table,
// live postings, audit and replay); nothing else is loaded.
// On a rough road a limit rests on the accident probability per crossing (the share of gust
// entry points with an accident); the table shows it at the speed that binds.
"use strict";

const $ = (id) => document.getElementById(id);
const CURVE_GUSTS_MS = [10, 12.5, 15, 17.5, 20, 22.5, 25, 27.5, 30];
// m/s in one of each gust unit: the model takes gusts up to 80 m/s.
const MS_PER_UNIT = { "m/s": 1, "km/h": 1 / 3.6, mph: 0.44704, knots: 1852 / 3600 };
let inflight = null;

async function post(path, body, signal) {
  const response = await fetch(path, {
    method: "POST",
    headers: { "content-type": "application/json" },
    body: JSON.stringify(body),
    signal,
  });
  return answerText(path, response);
}

// The body of an answer, or an error naming the problem the service gave (its detail and the
// allowed range).
async function answerText(path, response) {
  const text = await response.text();
  if (!response.ok) {
    let detail = text;
    try { const p = JSON.parse(text); detail = p.detail + (p.allowed ? " (allowed: " + p.allowed + ")" : ""); } catch (_) { /* not JSON */ }
    throw new Error(path + ": " + detail);
  }
  return text;
}

function say(message, isError) {
  const s = $("status");
  s.textContent = message;
  s.classList.toggle("error", Boolean(isError));
}

function limitText(l, sign) {
  if (l.status === "closed") return "closed";
  if (l.limit === null) return "no wind restriction";
  return l.limit + " " + sign;
}

// P per crossing at the binding speed: exact on a smooth road, else with its 95 % interval.
function probabilityText(c) {
  if (!c) return "–";
  const pct = (x) => (100 * x).toFixed(x < 0.1 ? 2 : 1) + " %";
  if (c.deterministic) return pct(c.probability) + " (smooth road: exact)";
  return pct(c.probability) + " (" + pct(c.interval[0]) + "–" + pct(c.interval[1]) + ", " + c.entries + " entries)";
}

function cell(row, text, className) {
  const td = document.createElement("td");
  td.textContent = text;
  if (className) td.className = className;
  row.appendChild(td);
  return td;
}

function showLimits(answer, selected) {
  const body = $("limits").querySelector("tbody");
  body.replaceChildren();
  const band = answer.table[0];
  const sign = answer.signage.unit;
  $("limits-caption").textContent =
    "Gust " + band.gust_up_to + " " + answer.gust_unit + " (design gust " + band.design_gust_ms.toFixed(1) +
    " m/s) at " + answer.gust_direction_deg + "° to the deck, both directions of traffic.";
  answer.classes.forEach((c, i) => {
    const l = band.limits[i];
    const tr = document.createElement("tr");
    tr.dataset.class = c.model.vehicle.preset;
    tr.dataset.status = l.status;
    tr.dataset.limit = l.limit === null ? "" : String(l.limit);
    tr.dataset.accidentSpeedKmh = l.binding_speed_kmh === null ? "" : String(l.binding_speed_kmh);
    tr.classList.toggle("closed", l.status === "closed");
    tr.classList.toggle("selected", c.model.vehicle.preset === selected);
    const th = document.createElement("th");
    th.scope = "row";
    th.textContent = l.class;
    tr.appendChild(th);
    cell(tr, limitText(l, sign), "limit");
    cell(tr, l.binding_accident_type || "none on the grid");
    cell(tr, l.binding_speed_kmh === null ? "–" : l.binding_speed_kmh + " km/h");
    // P at the limit: below the safe speed by construction, so 0 on a smooth road; on a rough
    // one it is estimated by /crossing-probability once the table is shown (atLimit).
    const smooth = !answer.sampling;
    const atLimit = cell(tr, l.status !== "restricted" ? "–" : smooth ? "0 % (smooth road: exact)" : "…", "at-limit");
    atLimit.dataset.limitKmh = l.status === "restricted" ? String(l.limit_kmh) : "";
    cell(tr, probabilityText(l.binding_crossings), "probability");
    body.appendChild(tr);
  });
}

function showSvg(figure, svg, request) {
  figure.dataset.request = JSON.stringify(request);
  figure.innerHTML = svg;
}

async function assess(event) {
  if (event) event.preventDefault();
  const form = $("inputs");
  if (!form.reportValidity()) return;
  if (inflight) inflight.abort();
  inflight = new AbortController();
  const signal = inflight.signal;
  const preset = $("vehicle").value;
  const road = { class: $("road").value };
  const limitsRequest = {
    gust_speed: Number($("gust").value),
    gust_unit: $("unit").value,
    gust_direction_deg: Number($("direction").value),
    road,
    signage: { unit: $("sign").value },
  };
  say("Assessing…");
  $("assess").disabled = true;
  try {
    const answer = JSON.parse(await post("/speed-limits", limitsRequest, signal));
    $("limits").dataset.request = JSON.stringify(limitsRequest);
    showLimits(answer, preset);
    const index = Math.max(0, answer.classes.findIndex((c) => c.model.vehicle.preset === preset));
    const mine = answer.table[0].limits[index];
    const direction = mine.binding_gust_direction_deg;
    // The follow-up runs judge an accident as the advisory did (a decision: the windward side).
    const criteria = { overturning: answer.classes[index].model.criteria.overturning };
    // On a rough road, the road realisation and entry point of an accident at the binding speed.
    const e = mine.binding_example;
    const seeded = !e || (mine.binding_crossings && mine.binding_crossings.deterministic) ? road
      : { ...road, seed: e.road_seed, start_m: e.road_start_m, run_in_m: e.road_run_in_m };
    // The curve's speeds start at 10 km/h, the advisory's lowest sign: below it a run on the
    // binding road, whose run-in reaches that accident's entry point (up to the road's whole
    // usable length), can take more steps than one run may (limits.max_steps_per_run).
    const curveRequest = {
      gust_speeds_ms: CURVE_GUSTS_MS,
      vehicle: { preset },
      road: seeded,
      gust: { direction_deg: direction },
      search: { min_speed_kmh: 10 },
      criteria,
    };
    const speed = mine.binding_speed_kmh ?? mine.limit_kmh ?? 100;
    const historyRequest = {
      vehicle_speed_kmh: speed,
      gust_speed_ms: answer.table[0].design_gust_ms,
      vehicle: { preset },
      road: seeded,
      gust: { direction_deg: direction },
      output: { decimation: 2 },
      criteria,
    };
    // The same gust at the posted limit: a run without an accident there, beside the one at
    // the binding speed (for a closed or open class, none).
    const limitRequest = mine.status === "restricted" ? { ...historyRequest, vehicle_speed_kmh: mine.limit_kmh } : null;
    const [curve, history, atLimit] = await Promise.all([
      post("/sweep?format=svg", curveRequest, signal),
      post("/simulate?format=svg", historyRequest, signal),
      limitRequest ? post("/simulate?format=svg", limitRequest, signal) : Promise.resolve(""),
      answer.sampling ? probabilitiesAtLimits(answer, limitsRequest, signal) : Promise.resolve(),
    ]);
    showSvg($("curve"), curve, curveRequest);
    showSvg($("history"), history, historyRequest);
    showSvg($("history-limit"), atLimit, limitRequest);
    $("history-limit-caption").textContent = limitRequest
      ? "At the posted limit, " + limitRequest.vehicle_speed_kmh + " km/h, in the same gust and on the same road."
      : "No posted limit for this class (" + mine.status + "): no run at a limit.";
    $("history-caption").textContent =
      "At " + speed + " km/h" + (mine.binding_speed_kmh === null ? "" : ", the speed that binds,") +
      " in the design gust of " + historyRequest.gust_speed_ms.toFixed(1) + " m/s" +
      (seeded.seed === undefined ? "" : ", on road realisation " + seeded.seed + " with the gust " +
        e.entry_distance_m.toFixed(0) + " m beyond the paper's entry point: a crossing with an accident") + ".";
    $("curve-help").textContent = "The selected class on the selected road" +
      (seeded.seed === undefined ? "" : " (realisation " + seeded.seed + " at the entry point of the binding accident)") +
      ", wind at " + direction + "° to the traffic that binds; the accident type is marked at each point.";
    say("Done: " + answer.classes.length + " class" + (answer.classes.length === 1 ? "" : "es") + " assessed.");
    document.body.dataset.assessments = String(Number(document.body.dataset.assessments || 0) + 1);
  } catch (e) {
    if (e.name !== "AbortError") say(e.message, true);
  } finally {
    $("assess").disabled = false;
  }
}

// On a rough road, P per crossing at each restricted class's posted limit, from
// /crossing-probability at that one speed with the same gust, road and binding direction.
async function probabilitiesAtLimits(answer, limitsRequest, signal) {
  const rows = $("limits").querySelectorAll("tbody tr");
  await Promise.all(answer.table[0].limits.map(async (l, i) => {
    if (l.status !== "restricted") return;
    const request = {
      gust_speed_ms: answer.table[0].design_gust_ms,
      gust: { direction_deg: l.binding_gust_direction_deg },
      vehicle: { preset: answer.classes[i].model.vehicle.preset },
      road: limitsRequest.road,
      speeds: { min_speed_kmh: l.limit_kmh, count: 1 },
      criteria: { overturning: answer.classes[i].model.criteria.overturning },
    };
    const curve = JSON.parse(await post("/crossing-probability", request, signal));
    const td = rows[i].querySelector("td.at-limit");
    td.textContent = probabilityText(curve.probability[0]);
    td.dataset.request = JSON.stringify(request);
  }));
}

// A posting as the hours table labels it.
function postingText(p) {
  if (p.status === "closed") return "closed";
  if (p.limit_kmh === null) return "open";
  return p.limit_kmh + " km/h";
}

async function postCsv(path, text) {
  const response = await fetch(path, { method: "POST", headers: { "content-type": "text/csv" }, body: text });
  return answerText(path, response);
}

// The hours table: one row per posting (least strict first), one column per class.
function showHours(answer) {
  const classes = [...new Set(answer.hours.map((h) => h.class))];
  const postings = [];
  for (const h of answer.hours) if (!postings.includes(postingText(h.posting))) postings.push(postingText(h.posting));
  const order = (t) => t === "open" ? Infinity : t === "closed" ? -1 : parseFloat(t);
  postings.sort((a, b) => order(b) - order(a));
  const head = document.createElement("tr");
  for (const text of ["Posting", ...classes.map((c) => c + " (h/year)")]) {
    const th = document.createElement("th");
    th.scope = "col";
    th.textContent = text;
    head.appendChild(th);
  }
  $("hours").querySelector("thead").replaceChildren(head);
  const body = $("hours").querySelector("tbody");
  body.replaceChildren();
  for (const posting of postings) {
    const tr = document.createElement("tr");
    tr.dataset.posting = posting;
    const th = document.createElement("th");
    th.scope = "row";
    th.textContent = posting;
    tr.appendChild(th);
    for (const c of classes) {
      const hours = answer.hours.filter((h) => h.class === c && postingText(h.posting) === posting)
        .reduce((sum, h) => sum + h.hours_per_year, 0);
      const td = cell(tr, hours.toFixed(0));
      td.dataset.class = c;
    }
    body.appendChild(tr);
  }
  $("hours-caption").textContent = answer.readings + " readings (" + answer.record_hours.toFixed(0) + " h, " +
    answer.years.toFixed(2) + " years), " + answer.changes.length + " changes of posting; mean speeds × " +
    answer.mean_to_gust_factor + " as gusts.";
}

async function replay(event) {
  event.preventDefault();
  const form = $("replay-inputs");
  if (!form.reportValidity()) return;
  const file = $("record").files[0];
  const path = "/sites/" + encodeURIComponent($("site").value) + "/replay";
  $("replay-status").textContent = "Replaying…";
  $("replay-status").classList.remove("error");
  $("replay-run").disabled = true;
  try {
    const text = await file.text();
    const [json, svg] = await Promise.all([postCsv(path, text), postCsv(path + "?format=svg", text)]);
    showHours(JSON.parse(json));
    $("timeline").innerHTML = svg;
    $("hours").dataset.site = $("site").value;
    $("replay-status").textContent = "Done: " + file.name + " replayed at " + $("site").value + ".";
    document.body.dataset.replays = String(Number(document.body.dataset.replays || 0) + 1);
  } catch (e) {
    $("replay-status").textContent = e.message;
    $("replay-status").classList.add("error");
  } finally {
    $("replay-run").disabled = false;
  }
}

// The control-room board: the site's table as a matrix, the postings in force as the service
// keeps them (GET …/postings), followed live (the …/events stream), the last changes from the
// service's log, readings posted into it with a key, and the audit of the site's policy.
// Nothing of a site's state lives in the page: a reload shows the same board.
const board = { site: null, units: {}, policies: {}, source: null };

// A posting in the site's sign unit.
function signText(p) {
  if (p.status === "closed") return "closed";
  if (p.limit === null) return "open";
  return p.limit + " " + (board.units[board.site] || "km/h");
}

function boardSay(message, isError) {
  $("board-status").textContent = message;
  $("board-status").classList.toggle("error", Boolean(isError));
}

// The matrix of one class: bands down, sectors across.
function matrixTable(table, klass) {
  const t = document.createElement("table");
  t.dataset.class = klass.class;
  const caption = document.createElement("caption");
  caption.textContent = klass.class + ": posting by gust band (m/s) and the wind's acute angle to the deck";
  t.appendChild(caption);
  const head = document.createElement("tr");
  for (const text of ["Gust band", ...table.sectors_deg.map(([a, b]) => a + "°–" + b + "°")]) {
    const th = document.createElement("th");
    th.scope = "col";
    th.textContent = text;
    head.appendChild(th);
  }
  const thead = document.createElement("thead");
  thead.appendChild(head);
  t.appendChild(thead);
  const body = document.createElement("tbody");
  table.band_tops_ms.forEach((top, b) => {
    const tr = document.createElement("tr");
    const th = document.createElement("th");
    th.scope = "row";
    th.textContent = "(" + (b === 0 ? 0 : table.band_tops_ms[b - 1]) + ", " + top + "]";
    tr.appendChild(th);
    table.sectors_deg.forEach((_, s) => {
      const p = klass.postings[s][b];
      const td = cell(tr, signText(p), p.status === "closed" ? "closed" : "");
      td.dataset.sector = String(s);
      td.dataset.band = String(b);
    });
    body.appendChild(tr);
  });
  const above = document.createElement("tr");
  const th = document.createElement("th");
  th.scope = "row";
  th.textContent = "above " + table.band_tops_ms[table.band_tops_ms.length - 1];
  above.appendChild(th);
  table.sectors_deg.forEach(() => cell(above, "closed", "closed"));
  body.appendChild(above);
  t.appendChild(body);
  const wrap = document.createElement("div");
  wrap.className = "scroll";
  wrap.appendChild(t);
  return wrap;
}

// The postings in force, as `GET /sites/{name}/postings` answers them.
function showBoardPostings(inForce) {
  const body = $("board-postings").querySelector("tbody");
  body.replaceChildren();
  const note = inForce.settling ? " (settling: the strictest until readings cover the hold)"
    : inForce.stale ? " (stale: no reading for longer than the site's stale limit; held)" : "";
  for (const p of inForce.postings) {
    const tr = document.createElement("tr");
    tr.dataset.class = p.class;
    const th = document.createElement("th");
    th.scope = "row";
    th.textContent = p.class;
    tr.appendChild(th);
    cell(tr, signText(p.posting) + note, "limit");
    body.appendChild(tr);
  }
  $("board-postings").dataset.site = inForce.site;
  $("board-postings").dataset.stale = String(inForce.stale);
}

// The last changes of the log, newest first.
function showBoardChanges(changes) {
  const list = $("board-changes");
  list.replaceChildren();
  for (const c of changes.slice().reverse()) {
    const li = document.createElement("li");
    li.textContent = c.time + " — " + c.class + ": " + signText(c.from) + " → " + signText(c.to) +
      " (" + c.rule.replace("_", " ") + "; gust " + c.gust_ms + " m/s from " + c.direction_from_deg + "°)";
    list.appendChild(li);
  }
}

// The board of `name` from the service: the postings in force and the ten last changes.
async function refreshBoard(name) {
  const base = "/sites/" + encodeURIComponent(name);
  const [inForce, log] = await Promise.all([
    answerText(base + "/postings", await fetch(base + "/postings")),
    answerText(base + "/changes", await fetch(base + "/changes?last=10")),
  ]);
  if (board.site !== name) return;
  showBoardPostings(JSON.parse(inForce));
  showBoardChanges(JSON.parse(log).changes);
}

// Follows the site's log: each row written (here or by a logger) refreshes the board.
function followBoard(name) {
  if (board.source) board.source.close();
  const source = new EventSource("/sites/" + encodeURIComponent(name) + "/events");
  const changed = () => refreshBoard(name).catch((e) => boardSay(e.message, true));
  source.addEventListener("change", changed);
  source.addEventListener("retraction", changed);
  board.source = source;
}

async function showBoard() {
  const name = $("board-site").value;
  board.site = name;
  $("board-postings").querySelector("tbody").replaceChildren();
  $("board-postings").dataset.site = "";
  $("board-changes").replaceChildren();
  boardSay("Loading " + name + "…");
  try {
    const base = "/sites/" + encodeURIComponent(name);
    const table = JSON.parse(await answerText(base + "/table", await fetch(base + "/table")));
    if (board.site !== name) return;
    $("board-matrix").replaceChildren(...table.classes.map((k) => matrixTable(table, k)));
    followBoard(name);
    await refreshBoard(name);
    // Only a site that states a policy has an audit (another answers 404).
    const svg = board.policies[name]
      ? await answerText(base + "/audit", await fetch(base + "/audit?format=svg")) : "";
    if (board.site !== name) return;
    $("board-audit").innerHTML = svg;
    $("board-audit").dataset.site = svg ? name : "";
    boardSay(name + ": " + table.classes.length + " classes, " + table.band_tops_ms.length + " bands, " +
      table.sectors_deg.length + " sectors" + (svg ? "; its published policy audited below." : "."));
    document.body.dataset.boards = String(Number(document.body.dataset.boards || 0) + 1);
  } catch (e) {
    boardSay(e.message, true);
  }
}

// Readings as typed: `time,gust_ms,direction_from_deg` a line; blank lines are skipped.
function typedReadings(text) {
  return text.split("\n").map((l) => l.trim()).filter((l) => l.length > 0).map((line) => {
    const [time, gust, direction] = line.split(",").map((x) => x.trim());
    return { time, gust_ms: Number(gust), direction_from_deg: Number(direction) };
  });
}

// Posts the typed readings into the service's system of record, with the key typed (kept in
// the page only while it is open).
async function postReadings(event) {
  event.preventDefault();
  if (!$("board-inputs").reportValidity()) return;
  const readings = typedReadings($("board-readings").value);
  const name = board.site;
  const path = "/sites/" + encodeURIComponent(name) + "/readings";
  $("board-post").disabled = true;
  try {
    const response = await fetch(path, {
      method: "POST",
      headers: { "content-type": "application/json", authorization: "Bearer " + $("board-key").value.trim() },
      body: JSON.stringify({ readings }),
    });
    const answer = JSON.parse(await answerText(path, response));
    await refreshBoard(name);
    const changes = answer.logged.filter((r) => r.kind === "change").length;
    const left = (answer.refused || []).map((r) => r.field + " " + r.message);
    boardSay(answer.taken + " reading" + (answer.taken === 1 ? "" : "s") + " kept" +
      (answer.duplicates ? ", " + answer.duplicates + " already kept" : "") + "; " +
      changes + " change" + (changes === 1 ? "" : "s") + "." +
      (left.length ? " Left out: " + left.join("; ") : ""));
    document.body.dataset.postings = String(Number(document.body.dataset.postings || 0) + 1);
  } catch (e) {
    boardSay(e.message, true);
  } finally {
    $("board-post").disabled = false;
  }
}

function startBoard(sites) {
  for (const s of sites) {
    board.units[s.site.name] = (s.site.signage && s.site.signage.unit) || "km/h";
    board.policies[s.site.name] = Boolean(s.site.policy);
    const o = document.createElement("option");
    o.value = s.site.name;
    o.textContent = s.site.name + (s.site.policy ? " (published policy)" : s.site.example ? " (example)" : "");
    o.title = s.site.description;
    $("board-site").appendChild(o);
  }
  // A reading a minute ago, to start from: a crosswind gust of 18 m/s at the example's deck.
  const minuteAgo = new Date(Date.now() - 60_000).toISOString().slice(0, 19) + "Z";
  $("board-readings").value = minuteAgo + ",18,330";
  $("board-site").addEventListener("change", showBoard);
  $("board-inputs").addEventListener("submit", postReadings);
  showBoard();
}

async function startReplay() {
  try {
    const sites = JSON.parse(await (await fetch("/sites")).text());
    for (const s of sites.sites) {
      const o = document.createElement("option");
      o.value = s.site.name;
      // The name in the list (a description would be cut off by the control's width), the
      // description on hover.
      o.textContent = s.site.name + (s.site.example ? " (example)" : "");
      o.title = s.site.description;
      $("site").appendChild(o);
    }
    startBoard(sites.sites);
  } catch (e) {
    $("replay-status").textContent = "Cannot load the sites: " + e.message;
    return;
  }
  $("replay-inputs").addEventListener("submit", replay);
}

async function start() {
  try {
    const fleet = JSON.parse(await (await fetch("/vehicles")).text());
    for (const p of fleet.presets) {
      const o = document.createElement("option");
      o.value = p.name;
      o.textContent = p.name;
      o.title = p.description;
      $("vehicle").appendChild(o);
    }
  } catch (e) {
    say("Cannot load the vehicle classes: " + e.message, true);
    return;
  }
  $("inputs").addEventListener("submit", assess);
  // The gust field's range follows its unit.
  const gustRange = () => { $("gust").max = String(Math.floor(80 / MS_PER_UNIT[$("unit").value])); };
  $("unit").addEventListener("change", gustRange);
  gustRange();
  for (const id of ["vehicle", "road", "unit", "sign"]) $(id).addEventListener("change", () => assess());
  assess();
}

start();
startReplay();
