// The operator's page in a real browser: Debian's Chromium driven by playwright-core.
//
// It loads the page from a running service (BASE_URL), changes the inputs with the keyboard,
// waits for the limit and the charts, checks that the numbers shown are the API's own, that the
// drawn accident-speed curve follows the API's numbers, that every request stayed on the
// service's origin, that a wind record replayed at a site shows the API's hours, that the
// control-room board shows a site's table, the postings the service keeps, its live stream and
// the audit as the API gives them, that a reload shows the same board, that the
// page fits a phone screen, and saves a screenshot (SCREENSHOT).
// (playwright gives the browser a new, empty profile of its own.)
import assert from "node:assert/strict";
import { chromium } from "playwright-core";

const BASE = process.env.BASE_URL ?? "http://127.0.0.1:18210";
const SCREENSHOT = process.env.SCREENSHOT ?? "operator-page.png";
// A key of role ingest the service was started with (tests/browser/run.sh).
const KEY = process.env.BOARD_KEY ?? "";
assert.ok(KEY.length >= 32, "BOARD_KEY: the service's ingest key");

async function api(path, body) {
  const r = await fetch(BASE + path, {
    method: "POST",
    headers: { "content-type": "application/json" },
    body: JSON.stringify(body),
  });
  assert.equal(r.status, 200, `${path}: ${await r.clone().text()}`);
  return r.json();
}

const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM ?? "/usr/bin/chromium",
  args: [
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
    "--disable-component-update", "--disable-sync", "--no-first-run", "--disable-quic",
  ],
});
let failed = false;
try {
  const page = await browser.newPage({ viewport: { width: 1100, height: 900 } });
  const requests = [];
  page.on("request", (r) => requests.push(r.url()));
  const errors = [];
  page.on("pageerror", (e) => errors.push(e.message));
  page.on("console", (m) => { if (m.type() === "error") errors.push(m.text()); });

  await page.goto(BASE + "/");
  // The first assessment, on the defaults.
  await page.waitForFunction(() => document.body.dataset.assessments === "1", null, { timeout: 30_000 });

  // Change the inputs as a keyboard user would: Tab to each control, type, Enter to submit.
  const order = [];
  await page.keyboard.press("Tab"); // the skip link
  for (let i = 0; i < 8; i++) {
    await page.keyboard.press("Tab");
    order.push(await page.evaluate(() => document.activeElement.id));
  }
  for (const id of ["vehicle", "road", "gust", "unit", "direction", "sign", "assess"]) {
    assert.ok(order.includes(id), `#${id} is reachable with Tab: ${order}`);
  }
  await page.selectOption("#road", "very_good"); // a change submits by itself
  await page.waitForFunction(() => document.body.dataset.assessments === "2", null, { timeout: 30_000 });
  await page.selectOption("#unit", "mph");
  await page.waitForFunction(() => document.body.dataset.assessments === "3", null, { timeout: 30_000 });
  // The gust field's range follows the unit: 80 m/s is 178 mph.
  assert.equal(await page.getAttribute("#gust", "max"), "178");
  await page.focus("#gust");
  await page.keyboard.press("Control+A");
  await page.keyboard.type("50");
  await page.focus("#direction");
  await page.keyboard.press("Control+A");
  await page.keyboard.type("75");
  await page.keyboard.press("Enter");
  await page.waitForFunction(() => document.body.dataset.assessments === "4", null, { timeout: 30_000 });
  await page.waitForSelector("#curve svg polyline", { state: "attached" });
  await page.waitForSelector("#history svg polyline", { state: "attached" });

  // The request the page made carries the inputs.
  const limitsRequest = JSON.parse(await page.getAttribute("#limits", "data-request"));
  assert.deepEqual(limitsRequest, {
    gust_speed: 50, gust_unit: "mph", gust_direction_deg: 75,
    road: { class: "very_good" }, signage: { unit: "km/h" },
  });
  // The numbers shown are the API's.
  const shown = await page.$$eval("#limits tbody tr", (rows) => rows.map((r) => ({
    status: r.dataset.status, limit: r.dataset.limit, accident: r.dataset.accidentSpeedKmh,
    text: r.querySelector("td.limit").textContent,
    probability: r.querySelector("td.probability").textContent,
  })));
  const answer = await api("/speed-limits", limitsRequest);
  const expected = answer.table[0].limits;
  assert.equal(shown.length, expected.length);
  shown.forEach((s, i) => {
    const e = expected[i];
    assert.equal(s.status, e.status);
    assert.equal(s.limit, e.limit === null ? "" : String(e.limit));
    assert.equal(s.accident, e.binding_speed_kmh === null ? "" : String(e.binding_speed_kmh));
    if (e.status === "restricted") assert.equal(s.text, `${e.limit} km/h`);
    // On this rough road the binding speed's P is shown with its interval and sample size.
    const c = e.binding_crossings;
    if (c) {
      assert.ok(!c.deterministic, "the very good road is rough");
      assert.ok(s.probability.includes(`${c.entries} entries`), s.probability);
      assert.ok(s.probability.startsWith((100 * c.probability).toFixed(c.probability < 0.1 ? 2 : 1) + " %"), s.probability);
    }
  });
  assert.ok(expected.some((e) => e.status === "restricted"), "50 mph on a very good road posts a limit");
  // P at the posted limit, beside P at the binding speed: the API's /crossing-probability at
  // the limit, for the same gust, road and binding direction, and acceptable there.
  const atLimit = await page.$$eval("#limits tbody td.at-limit", (tds) => tds.map((td) => ({
    text: td.textContent, request: td.dataset.request,
  })));
  for (const [i, a] of atLimit.entries()) {
    if (expected[i].status !== "restricted") continue;
    const e = (await api("/crossing-probability", JSON.parse(a.request))).probability[0];
    assert.equal(e.vehicle_speed_kmh, expected[i].limit_kmh);
    assert.ok(a.text.startsWith((100 * e.probability).toFixed(e.probability < 0.1 ? 2 : 1) + " %"), a.text);
    assert.ok(e.interval[1] <= answer.margin.acceptable_probability, `P at the limit: ${a.text}`);
  }
  // The time history at the posted limit is drawn beside the one at the binding speed.
  await page.waitForSelector("#history-limit svg polyline", { state: "attached" });
  const limitCaption = await page.textContent("#history-limit-caption");
  assert.ok(limitCaption.includes(`${expected[0].limit_kmh} km/h`), limitCaption);
  assert.ok(answer.table[0].design_gust_ms > 22.3 && answer.table[0].design_gust_ms < 22.4, "50 mph = 22.352 m/s");

  // The drawn curve follows the API's accident speeds: one polyline point per gust with an
  // accident, and the pixel height moves opposite to the accident speed (SVG y grows downward).
  const curveRequest = JSON.parse(await page.getAttribute("#curve", "data-request"));
  assert.equal(curveRequest.road.class, "very_good");
  const sweep = await api("/sweep", curveRequest);
  const speeds = sweep.rows.filter((r) => r.accident_speed_kmh !== null).map((r) => r.accident_speed_kmh);
  const curves = await page.$$eval("#curve svg polyline", (lines) =>
    lines.map((l) => l.getAttribute("points").trim().split(/\s+/).map((p) => p.split(",").map(Number)))
      .filter((pts) => pts.length > 2));
  assert.equal(curves.length, 1, "one curve for one class and road");
  const drawn = curves[0];
  assert.equal(drawn.length, speeds.length);
  for (let k = 1; k < drawn.length; k++) {
    assert.ok(drawn[k][0] > drawn[k - 1][0], "x grows with the gust");
    const dv = speeds[k] - speeds[k - 1];
    const dy = drawn[k][1] - drawn[k - 1][1];
    assert.ok(dv === 0 ? Math.abs(dy) < 0.5 : Math.sign(dy) === -Math.sign(dv), `point ${k}: Δv ${dv}, Δy ${dy}`);
  }
  // The marks: one per accident on the curve, plus the three legend entries.
  const marks = await page.$$eval("#curve svg circle, #curve svg polygon", (m) => m.length);
  assert.equal(marks, speeds.length + 2, "a circle or triangle at each point, two in the legend");
  const history = await page.textContent("#history svg");
  assert.ok(history.includes("gust entry") && history.includes("contact force (kN)"));
  // The history is run at the binding accident speed on the binding road: it shows that accident.
  const binding = expected[0];
  if (binding.binding_accident_type) {
    assert.ok(history.includes(`${binding.binding_accident_type} at `), "the accident is marked on the time history");
    assert.equal(curveRequest.road.seed, binding.binding_crossings.deterministic ? undefined : binding.binding_example.road_seed);
  }

  // The replay view: upload the Sand Point record for the example site; the hours shown are
  // the API's, and the timeline is drawn.
  const recordPath = new URL("../data/tmy3-703165-sand-point-ak-wind.csv", import.meta.url).pathname;
  await page.selectOption("#site", "example-bridge");
  await page.setInputFiles("#record", recordPath);
  await page.click("#replay-run");
  await page.waitForFunction(() => document.body.dataset.replays === "1", null, { timeout: 60_000 });
  await page.waitForSelector("#timeline svg polyline", { state: "attached" });
  const record = await (await import("node:fs/promises")).readFile(recordPath, "utf8");
  const replayed = await (await fetch(BASE + "/sites/example-bridge/replay", {
    method: "POST", headers: { "content-type": "text/csv" }, body: record,
  })).json();
  const cells = await page.$$eval("#hours tbody td", (tds) => tds.map((td) => ({
    posting: td.parentElement.dataset.posting, klass: td.dataset.class, hours: Number(td.textContent),
  })));
  const label = (p) => p.status === "closed" ? "closed" : p.limit_kmh === null ? "open" : `${p.limit_kmh} km/h`;
  let total = 0;
  for (const c of cells) {
    const want = replayed.hours.filter((h) => h.class === c.klass && label(h.posting) === c.posting)
      .reduce((sum, h) => sum + h.hours_per_year, 0);
    assert.equal(c.hours, Math.round(want), `${c.klass} at ${c.posting}`);
    total += c.hours;
  }
  const classes = new Set(replayed.hours.map((h) => h.class)).size;
  assert.equal(total, 8760 * classes, "every hour of every class is in the table");

  // The control-room board, with the keyboard: step the site list to the Severn site; its
  // matrix is the API's table; readings typed in three calls (with a key of role ingest) go
  // into the service's system of record, and the board shows the postings the service keeps,
  // which are those one stateless call of them all gives (a new site starts closed and settles
  // on half an hour of calm readings; then the 6th reading in 10 minutes tightens only with the
  // 5 before it); a reload shows the same board; a reading sent by another client reaches the
  // board by the live stream; the audit of its policy is drawn.
  const sites = (await (await fetch(BASE + "/sites")).json()).sites.map((s) => s.site.name);
  const target = "severn-bridge";
  const chooseTarget = async () => {
    await page.focus("#board-site");
    const from = sites.indexOf(await page.inputValue("#board-site"));
    for (let i = from; i < sites.indexOf(target); i++) await page.keyboard.press("ArrowDown");
    assert.equal(await page.inputValue("#board-site"), target);
    await page.waitForFunction((t) => document.querySelector("#board-audit").dataset.site === t &&
      document.querySelector("#board-matrix table") !== null &&
      document.querySelector("#board-postings").dataset.site === t, target, { timeout: 30_000 });
  };
  await chooseTarget();
  const table = await (await fetch(BASE + `/sites/${target}/table`)).json();
  const matrix = await page.$$eval("#board-matrix table", (ts) => ts.map((t) => ({
    klass: t.dataset.class,
    cells: [...t.querySelectorAll("td[data-sector]")].map((td) => ({
      s: Number(td.dataset.sector), b: Number(td.dataset.band), text: td.textContent,
    })),
  })));
  assert.equal(matrix.length, table.classes.length);
  matrix.forEach((m, c) => {
    assert.equal(m.klass, table.classes[c].class);
    assert.equal(m.cells.length, table.sectors_deg.length * table.band_tops_ms.length);
    for (const x of m.cells) {
      const p = table.classes[c].postings[x.s][x.b];
      assert.equal(x.text, p.status === "closed" ? "closed" : p.limit === null ? "open" : `${p.limit} mph`,
        `${m.klass}, sector ${x.s}, band ${x.b}`);
    }
  });
  // Before any reading the site is closed, and says it is stale.
  assert.ok((await page.textContent("#board-postings tbody")).includes("closed"), "a site without readings is closed");
  await page.focus("#board-key");
  await page.keyboard.type(KEY);
  const line = (m, g) => `2026-01-10T10:${String(m).padStart(2, "0")}:00Z,${g},0`;
  const posted = () => page.evaluate(() => Number(document.body.dataset.postings || 0));
  const typeAndPost = async (lines) => {
    const before = await posted();
    await page.focus("#board-readings");
    await page.keyboard.press("Control+A");
    await page.keyboard.type(lines.join("\n"));
    await page.keyboard.press("Tab");
    assert.equal(await page.evaluate(() => document.activeElement.id), "board-post");
    await page.keyboard.press("Enter");
    await page.waitForFunction((k) => Number(document.body.dataset.postings || 0) > k, before, { timeout: 30_000 });
  };
  // A reading a minute from 09:30 to 10:00 (30 minutes, the relax rule's hold), then the storm
  // a minute apart: each storm reading stands for one minute, one exceedance.
  const calm = [...Array.from({ length: 30 }, (_, i) => `2026-01-10T09:${String(30 + i).padStart(2, "0")}:00Z,8,0`),
    "2026-01-10T10:00:00Z,8,0"];
  await typeAndPost(calm);
  assert.ok((await page.textContent("#board-postings tbody")).includes("closed") === false, "settled on the calm feed");
  const settled = await page.$$eval("#board-changes li", (li) => li.length);
  const first = [1, 2, 3, 4, 5].map((m) => line(m, 18));
  await typeAndPost(first);
  assert.equal(await page.$$eval("#board-changes li", (li) => li.length), settled, "five readings tighten nothing");
  await typeAndPost([line(6, 18)]);
  const all = [...calm, ...first, line(6, 18)].map((l) => {
    const [time, gust, direction] = l.split(",");
    return { time, gust_ms: Number(gust), direction_from_deg: Number(direction) };
  });
  const once = await api(`/sites/${target}/postings`, { readings: all });
  const kept = await (await fetch(BASE + `/sites/${target}/postings`)).json();
  const signOf = (p) => p.status === "closed" ? "closed" : p.limit === null ? "open" : `${p.limit} mph`;
  const boardShown = async () => page.$$eval("#board-postings tbody tr", (rows) => rows.map((r) => ({
    klass: r.dataset.class, text: r.querySelector("td").textContent,
  })));
  const shownPostings = await boardShown();
  assert.deepEqual(shownPostings.map((p) => p.klass), once.postings.map((p) => p.class));
  once.postings.forEach((p, i) => {
    assert.equal(shownPostings[i].text.split(" (")[0], signOf(p.posting), p.class);
    assert.deepEqual(kept.postings[i].posting, p.posting, `the service keeps what one call gives: ${p.class}`);
  });
  const shownChanges = await page.$$eval("#board-changes li", (li) => li.map((x) => x.textContent));
  assert.equal(shownChanges.length, once.changes.length);
  // After the calm feed settled (at 10:00), the storm's changes.
  const tightened = once.changes.filter((c) => c.time > "2026-01-10T10:00:00Z");
  assert.ok(tightened.length > 0 && tightened.every((c) => c.time === "2026-01-10T10:06:00Z"),
    "the sixth reading tightens");
  for (const c of once.changes) assert.ok(shownChanges.some((t) => t.startsWith(c.time + " — " + c.class + ":")), c.class);
  // A reload: nothing lived only in the page.
  await page.reload();
  await chooseTarget();
  assert.deepEqual(await boardShown(), shownPostings, "a reload shows the same board");
  assert.equal(await page.$$eval("#board-changes li", (li) => li.length), shownChanges.length);
  // Another client (a logger) posts a reading after two quiet hours, longer than the site's
  // stale limit: a strict start closes the bridge, and the board follows the live stream, with
  // no reload and no click.
  const sent = Date.now();
  const storm = await fetch(BASE + `/sites/${target}/readings`, {
    method: "POST",
    headers: { "content-type": "application/json", authorization: `Bearer ${KEY}` },
    body: JSON.stringify({ readings: [{ time: "2026-01-10T12:00:00Z", gust_ms: 40, direction_from_deg: 0 }] }),
  });
  assert.equal(storm.status, 200, await storm.clone().text());
  const answered = Date.now();
  await page.waitForFunction(() => [...document.querySelectorAll("#board-postings tbody td")]
    .every((td) => td.textContent.startsWith("closed")), null, { timeout: 10_000 });
  console.log(`the board showed the logger's reading ${Date.now() - answered} ms after its answer (${answered - sent} ms to answer)`);
  const auditSvg = await page.textContent("#board-audit svg");
  assert.ok(auditSvg.includes(target) && auditSvg.includes("unsafe"), "the audit matrix is drawn");

  // Nothing left the service's origin, and the page raised no error.
  assert.ok(requests.length >= 6, requests.join("\n"));
  for (const u of requests) assert.ok(u.startsWith(BASE + "/"), `a request left the origin: ${u}`);
  assert.deepEqual(errors, []);

  await page.screenshot({ path: SCREENSHOT, fullPage: true });

  // On a phone: nothing wider than the screen.
  await page.setViewportSize({ width: 390, height: 844 });
  const overflow = await page.evaluate(() => document.documentElement.scrollWidth - window.innerWidth);
  assert.ok(overflow <= 0, `the page is ${overflow} px wider than a phone screen`);
  console.log(`operator page: ${shown.length} class(es), limit ${shown[0].text}, ${drawn.length}-point curve, ${requests.length} same-origin requests; screenshot ${SCREENSHOT}`);
} catch (e) {
  failed = true;
  console.error(e);
} finally {
  await browser.close();
}
process.exit(failed ? 1 : 0);
