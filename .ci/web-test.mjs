// Drives the browser page (crates/web) in headless Chromium through playwright-core and
// checks it against the `pmsm` command. Run by .ci/web.sh (env: NODE_DIR, PMSM, PAGE).
import { createRequire } from "node:module";
import { execFileSync, spawn } from "node:child_process";
import fs from "node:fs";
import os from "node:os";
import path from "node:path";

const require = createRequire(path.join(process.env.NODE_DIR, "/"));
const { chromium } = require("playwright-core");
const PMSM = process.env.PMSM, PAGE = process.env.PAGE;
const tmp = fs.mkdtempSync(path.join(os.tmpdir(), "pmsm-web-"));
let failures = 0;
function check(ok, what, detail = "") {
  console.log(`${ok ? "ok  " : "FAIL"} ${what}${detail ? ": " + detail : ""}`);
  if (!ok) failures += 1;
}
const pmsm = (args, opts = {}) => execFileSync(PMSM, args, { cwd: tmp, encoding: "utf8", ...opts });
// pmsm run → metrics.json's entry for one controller.
function cliMetrics(file, sets, controller) {
  const out = path.join(tmp, `run-${Math.random().toString(36).slice(2)}`);
  pmsm(["run", file, ...sets.flatMap((s) => ["--set", s]), "--out", out], { stdio: ["ignore", "ignore", "inherit"] });
  const j = JSON.parse(fs.readFileSync(path.join(out, "metrics.json"), "utf8"));
  return Object.values(j)[0][controller];
}
// Same metrics: every number within 1e-9 relative (the wasm build's libm may round a
// transcendental function differently in the last bit from the native one); counts exact ones.
function compare(a, b, where = "") {
  const bad = [];
  let exact = 0, total = 0;
  const walk = (x, y, p) => {
    if (typeof x === "number" && typeof y === "number") {
      total += 1;
      if (x === y) exact += 1;
      else if (!(Math.abs(x - y) <= 1e-9 * Math.max(Math.abs(x), Math.abs(y)))) bad.push(`${p}: ${x} vs ${y}`);
    } else if (x && y && typeof x === "object" && typeof y === "object") {
      const keys = new Set([...Object.keys(x), ...Object.keys(y)]);
      for (const k of keys) walk(x[k], y[k], `${p}.${k}`);
    } else if (x !== y) bad.push(`${p}: ${JSON.stringify(x)} vs ${JSON.stringify(y)}`);
  };
  walk(a, b, where);
  return { bad, exact, total };
}

const userDir = fs.mkdtempSync(path.join(os.tmpdir(), "pmsm-web-chromium-"));
const browser = await chromium.launchPersistentContext(userDir, {
  executablePath: "/usr/bin/chromium",
  headless: true,
  args: ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
    "--disable-component-update", "--no-first-run"],
  viewport: { width: 1400, height: 900 },
});
try {
  const page = await browser.newPage();
  const consoleErrors = [];
  page.on("pageerror", (e) => consoleErrors.push(String(e)));
  const url = "file://" + path.join(PAGE, "index.html");
  await page.goto(url);
  await page.waitForFunction(() => document.body.dataset.ready, null, { timeout: 60000 });
  check(await page.evaluate(() => document.body.dataset.ready) === "1", "loads from file://", consoleErrors.join("; "));
  const mode = () => page.evaluate(() => [window.__pmsmPool.workers.length, document.getElementById("mode").textContent]);
  const [nWorkers, modeText] = await mode();
  check(nWorkers > 0, "from file:// the page simulates in Web Workers (a Blob URL worker)", modeText);

  const canvasHash = () => page.evaluate(() => {
    const c = document.getElementById("plot"), d = c.getContext("2d").getImageData(0, 0, c.width, c.height).data;
    let h = 0, ink = 0;
    for (let i = 0; i < d.length; i += 4) {
      h = (h * 31 + d[i] * 7 + d[i + 1] * 3 + d[i + 2]) >>> 0;
      if (d[i] < 200 || d[i + 1] < 200 || d[i + 2] < 200) ink += 1;
    }
    return { h, ink, px: d.length / 4 };
  });
  const metrics = () => page.evaluate(() => window.__pmsm.last.metrics);
  const setField = (p, v) => page.evaluate(([p, v]) => {
    const el = [...document.querySelectorAll("input[data-path]")].find((e) => e.dataset.path === p);
    if (!el) throw new Error(`no field ${p}`);
    el.value = v;
    el.dispatchEvent(new Event("input"));
    return window.__pmsmIdle(); // the page simulates asynchronously (in its workers)
  }, [p, v]);
  const settled = () => page.evaluate(() => window.__pmsmIdle());

  // The first scenario (fig3), adaptive controller (index 3).
  const ctrl = await page.evaluate(() => [window.__pmsm.controller, window.__pmsm.desc.controllers[window.__pmsm.controller].name]);
  check(ctrl[1] === "adaptive", "fig3 opens on the adaptive controller", JSON.stringify(ctrl));
  const m0 = await metrics(), c0 = await canvasHash();
  check(c0.ink > 0.02 * c0.px, "the plot is drawn", `${c0.ink} of ${c0.px} canvas pixels are ink`);

  // A gain change changes the plot and the metrics, and they equal pmsm run's.
  const scenarioFile = path.join(tmp, "fig3.toml");
  fs.writeFileSync(scenarioFile, pmsm(["scenario", "show", "fig3"]));
  await setField("controllers[3].k", "2.5");
  const m1 = await metrics(), c1 = await canvasHash();
  check(m1.iae !== m0.iae && c1.h !== c0.h, "changing K3 changes the metrics and the plot", `IAE ${m0.iae} → ${m1.iae}`);
  const sets = await page.evaluate(() => [...window.__pmsm.sets.entries()].map(([k, v]) => `${k}=${v}`));
  check(JSON.stringify(sets) === JSON.stringify(["controllers[3].k=2.5"]), "the page's overrides", JSON.stringify(sets));
  const cli1 = cliMetrics("fig3.toml", sets, "adaptive");
  const cmp1 = compare(m1, cli1, "metrics");
  check(cmp1.bad.length === 0, "page metrics = pmsm run --set controllers[3].k=2.5",
    `${cmp1.exact}/${cmp1.total} numbers bit-identical${cmp1.bad.length ? "; differ: " + cmp1.bad.slice(0, 5).join(", ") : ""}`);
  const m0cli = cliMetrics("fig3.toml", [], "adaptive");
  check(compare(m0, m0cli).bad.length === 0, "page metrics = pmsm run (no override)");

  // Export → pmsm validate → pmsm run reproduces the same run.
  await page.click("#export-btn");
  const exported = await page.evaluate(() => document.getElementById("export-text").value);
  const exportFile = path.join(tmp, "exported.toml");
  fs.writeFileSync(exportFile, exported);
  let valid = true;
  try { pmsm(["validate", "exported.toml"], { stdio: ["ignore", "ignore", "pipe"] }); } catch (e) { valid = false; console.log(String(e.stderr)); }
  check(valid, "exported TOML passes pmsm validate");
  check(exported.includes("# Paper Fig. 3"), "exported TOML keeps the file's comments");
  const cliExp = cliMetrics("exported.toml", [], "adaptive");
  check(compare(cliExp, cli1).bad.length === 0 && compare(cliExp, cli1).exact === cmp1.total,
    "pmsm run of the exported TOML = pmsm run --set (bit-identical)");

  // An out-of-range value: the CLI's message next to the field, the last good plot kept.
  await setField("motor.j", "-1");
  const fieldMsg = await page.evaluate(() => [...document.querySelectorAll(".field-error")].find((e) => e.dataset.errorFor === "motor.j").textContent);
  let cliMsg = "";
  try { pmsm(["validate", "fig3.toml", "--set", "controllers[3].k=2.5", "--set", "motor.j=-1"], { stdio: ["ignore", "ignore", "pipe"] }); }
  catch (e) { cliMsg = String(e.stderr); }
  const cliBody = cliMsg.replace(/^error: /, "").trim().replace(/^fig3\.toml/, "");
  check(cliMsg !== "" && fieldMsg.replace(/^scenarios\/fig3\.toml/, "").trim() === cliBody,
    "motor.j = -1: the CLI's message next to the field", JSON.stringify(fieldMsg));
  const c2 = await canvasHash();
  check(c2.h === c1.h && (await metrics()).iae === m1.iae, "the last good plot and metrics are kept");
  await setField("motor.j", "1.32e-3");

  // A bad TOML: the located error, the scenario and plot kept.
  const badText = fs.readFileSync(scenarioFile, "utf8").replace("j = 1.32e-3\n", "j = = 1.32e-3\n");
  fs.writeFileSync(path.join(tmp, "bad.toml"), badText);
  let badCli = "";
  try { pmsm(["validate", "bad.toml"], { stdio: ["ignore", "ignore", "pipe"] }); } catch (e) { badCli = String(e.stderr); }
  const opened = await page.evaluate((t) => window.__pmsmImport("bad.toml", t), badText);
  await settled();
  const shown = await page.evaluate(() => document.getElementById("scenario-error").textContent);
  check(!opened && badCli !== "" && shown === badCli.replace(/^error: /, "").trim(), "bad TOML: the CLI's located error", JSON.stringify(shown));
  check(/bad\.toml:\d+:\d+/.test(shown), "the error names line and column");
  check((await page.evaluate(() => window.__pmsm.name)) === "scenarios/fig3.toml", "the previous scenario is kept");
  // Importing a good file works (the exported one), on the same controller by default.
  check(await page.evaluate((t) => window.__pmsmImport("exported.toml", t), exported), "importing the exported TOML");
  await settled();
  check(compare(await metrics(), cli1).bad.length === 0, "the imported scenario runs as pmsm run does");

  // Pin: a ghost trace and a second metrics column.
  await page.click("#pin");
  await setField("controllers[3].switching.gamma", "500");
  const cols = await page.evaluate(() => document.querySelector("#metrics thead tr").children.length);
  check(cols === 4, "pinned run: a second metrics column", `${cols} columns`);

  // Screenshot (looked at by a person; the ink test above is the automatic check).
  await page.screenshot({ path: path.join(PAGE, "screenshot.png") });
  console.log(`screenshot: ${path.join(PAGE, "screenshot.png")}`);

  // Claim verdicts: the page's for Fig. 3 (with and without friction) and Fig. 6, on the
  // built-ins unedited, equal pmsm paper's (summary.md's verdicts table: word and key number).
  const paperOut = path.join(tmp, "paper");
  pmsm(["paper", "--out", paperOut], { stdio: ["ignore", "ignore", "inherit"] });
  const paperRows = {};
  for (const line of fs.readFileSync(path.join(paperOut, "summary.md"), "utf8").split("\n")) {
    const m = line.match(/^\|\s*(\d)\s*\|(.*)\|\s*$/);
    if (!m) continue;
    const cells = m[2].split(" | ").map((c) => c.trim());
    if (cells.length === 5 && /^(holds|does not hold|not evaluated)$/.test(cells[1])) paperRows[m[1]] = cells.slice(1);
  }
  check(Object.keys(paperRows).length === 5, "pmsm paper's summary.md has the five verdicts", JSON.stringify(Object.keys(paperRows)));
  const selectBuiltin = (file) => page.evaluate((f) => {
    const sel = document.getElementById("scenario");
    sel.value = String(window.__pmsm.builtins.findIndex((b) => b.file === f));
    sel.dispatchEvent(new Event("change"));
    return window.__pmsmIdle();
  }, file);
  const verdictsVs = async (figure, numbers, col) => {
    const v = await page.evaluate(() => window.__pmsm.last.verdicts);
    const shown = await page.evaluate(() => document.querySelectorAll("#verdicts tr[data-claim]").length);
    const bad = [];
    if (!v || v.figure !== figure) bad.push(`figure ${v && v.figure}`);
    const near = [];
    for (const n of numbers) {
      const c = v && v.claims.find((x) => x.number === n), want = paperRows[n] || [];
      const same = c && c.verdict === want[col] && c.key === want[col + 1];
      // The key's numbers may differ in the last digits where a chattering run (CVSC's sign
      // switching with stick-slip friction) amplifies the last-bit differences between the
      // wasm and the native libm (exp, tanh): the verdict must be equal, the numbers within 1 %.
      const nums = (k) => (k || "").match(/-?\d+(\.\d+)?(e-?\d+)?/g) || [];
      const [a, b] = [nums(c && c.key), nums(want[col + 1])];
      const close = c && c.verdict === want[col] && a.length === b.length && a.length > 0
        && a.every((x, i) => Math.abs(x - b[i]) <= 0.01 * Math.max(Math.abs(x), Math.abs(b[i])))
        && c.key.replace(/-?\d+(\.\d+)?(e-?\d+)?/g, "#") === want[col + 1].replace(/-?\d+(\.\d+)?(e-?\d+)?/g, "#");
      if (!same && close) near.push(`claim ${n} key "${c.key}" vs pmsm paper "${want[col + 1]}"`);
      if (!same && !close) bad.push(`claim ${n}: page "${c && c.verdict}" / "${c && c.key}" vs pmsm paper "${want[col]}" / "${want[col + 1]}"`);
    }
    check(bad.length === 0 && shown === v.claims.length, `${figure}: the page's verdicts of claims ${numbers.join(", ")} = pmsm paper's`,
      bad.length ? bad.join("; ") : numbers.map((n) => `${n}: ${v.claims.find((x) => x.number === n).verdict}`).join(", ")
        + (near.length ? `; key numbers identical except (within 1 %): ${near.join("; ")}` : "; key numbers identical"));
    return v;
  };
  await selectBuiltin("scenarios/fig3.toml");
  const v3 = await verdictsVs("fig3", [1, 2, 3], 0);
  const c4 = v3 && v3.claims.find((c) => c.number === 4);
  check(c4 && /pmsm paper/.test(c4.verdict), "fig3: claim 4 is stated as evaluated by pmsm paper only", c4 && c4.verdict);
  await page.click("#friction");
  await settled();
  await verdictsVs("fig3-nofriction", [1, 2, 3], 2);
  await page.click("#friction");
  await settled();
  check(compare(await metrics(), m0).bad.length === 0, "friction back on: the first run again (cached runs are exact)");
  await selectBuiltin("scenarios/fig6.toml");
  await verdictsVs("fig6", [5], 0);
  await page.click("#friction");
  await settled();
  await verdictsVs("fig6-nofriction", [5], 2);
  await selectBuiltin("scenarios/fig4.toml");
  check((await page.evaluate(() => [window.__pmsm.last.verdicts, document.querySelectorAll("#verdicts tr").length])).every((x) => !x),
    "fig4 tests no claim: no verdicts shown");

  // Hostile input: each is an error message, never a trap; the page keeps working.
  await selectBuiltin("scenarios/fig3.toml");
  const hostile = await page.evaluate(() => {
    const fig3 = window.__pmsm.text, f = "scenarios/fig3.toml";
    const reqs = [
      { fn: "simulate" }, { fn: 42 }, { fn: "simulate", name: f, text: fig3, controller: -1 },
      { fn: "simulate", name: f, text: fig3, controller: 1e12 }, { fn: "simulate", name: f, text: fig3, controller: 4 },
      { fn: "simulate", name: f, text: fig3, controller: 3, buckets: 0 },
      { fn: "simulate", name: f, text: fig3, sets: ["timing.substeps=4294967295"], controller: 3 },
      { fn: "simulate", name: f, text: fig3, sets: ["timing.ts=1e-300"], controller: 3 },
      { fn: "simulate", name: f, text: fig3, sets: ["timing.duration=1e300"], controller: 3 },
      { fn: "simulate", name: f, text: fig3, sets: ["controllers[3].k=1e308"], controller: 3 },
      { fn: "simulate", name: f, text: fig3, sets: ["controllers[3].k=-inf"], controller: 3 },
      { fn: "simulate", name: f, text: fig3, sets: ["controllers[9].k=1"], controller: 3 },
      { fn: "simulate", name: f, text: fig3, sets: ["motor.j=1e-300"], controller: 3 },
      { fn: "simulate", name: f, text: "\u0000\uffff[[[", controller: 0 },
      { fn: "describe", name: f, text: fig3, sets: ["=", "controllers[3]=1"] },
      { fn: "export_toml", name: f, text: fig3, sets: ["reference={ kind = 1 }"] },
    ];
    return reqs.map((r) => { const a = window.__pmsmCall(r); return { req: JSON.stringify(r).slice(0, 90), ok: a.ok, panic: !!a.panic, msg: a.ok ? "" : a.error.display.split("\n")[0] }; });
  });
  for (const h of hostile) console.log(`     hostile ${h.req.replace(/"text":"(?:[^"\\]|\\.){40,}?"/, '"text":…')} → ${h.ok ? "ran" : h.msg.slice(0, 110)}`);
  check(hostile.every((h) => !h.panic) && (await page.evaluate(() => window.__pmsm.panics)) === 0, `${hostile.length} hostile requests: none traps`);
  check(hostile.filter((h) => !h.ok).length >= 12, "hostile requests are refused with a message", `${hostile.filter((h) => !h.ok).length} refused`);
  // The panic path: the message reaches the page, a fresh instance computes as before.
  const pan = await page.evaluate(() => window.__pmsmCall({ fn: "panic" }));
  check(pan.panic && /the page asked for a panic/.test(pan.error.display), "a panic in the module becomes a message in the page", pan.error.display);
  await page.evaluate(() => window.__pmsmEngine.restarting);
  await setField("controllers[3].k", "5");
  check(compare(await metrics(), m0).bad.length === 0, "after the panic a fresh instance computes as before");

  // A panic in a worker: its message reaches the caller and the worker starts a fresh
  // instance, which computes as before.
  const wpan = await page.evaluate(() => window.__pmsmAsk(0, { fn: "panic" }));
  check(wpan.panic && /the page asked for a panic/.test(wpan.error.display), "a panic in a worker's module becomes a message", wpan.error.display);
  await setField("controllers[3].k", "6");
  await setField("controllers[3].k", "5");
  check(compare(await metrics(), m0).bad.length === 0, "after a worker's panic the workers compute as before");

  // Benchmark: input → redrawn plot, 40 edits per mode (after one warm-up edit each), the
  // two modes interleaved edit by edit (A/B in the same minute): the runs of an edit in
  // the page's Web Workers at once ("workers") and all on the main thread one after another
  // ("main"). The adaptive γ on fig3 (paper mode, 4 s, stick-slip friction; CVSC, run for
  // the verdicts, is cached), the plant's B (both re-run), and γ on fig3 without friction.
  // The native baseline runs the same engine calls (one thread) in the same script.
  const q = (a, p) => a.slice().sort((x, y) => x - y)[Math.min(a.length - 1, Math.floor(p * a.length))];
  const benchRows = [];
  const setMode = (on) => page.evaluate((on) => { window.__pmsm.useWorkers = on; }, on);
  const bench = async (label, key, value, fixed = {}) => {
    await page.evaluate((fixed) => { const s = window.__pmsm; s.sets.clear(); for (const [k, v] of Object.entries(fixed)) s.sets.set(k, v); }, fixed);
    const edit = (v) => page.evaluate(([k, v]) => window.__pmsmEdit(k, v), [key, v]);
    for (const on of [true, false]) { await setMode(on); await edit(value(-1)); await edit(value(-2)); }
    await page.evaluate(() => (window.__pmsm.timings = []));
    for (let i = 0; i < 40; i++) for (const on of [true, false]) { await setMode(on); await edit(value(i)); }
    await setMode(true);
    const all = await page.evaluate(() => window.__pmsm.timings);
    for (const on of [true, false]) {
      const t = all.filter((x) => x.workers === on), col = (k) => t.map((x) => x[k]);
      const tot = col("total");
      const row = { label: `${label} ${on ? "workers" : "main"}`, median: q(tot, 0.5), p90: q(tot, 0.9), max: Math.max(...tot), sim: q(col("sim"), 0.5), draw: q(col("draw"), 0.5), n: t.length };
      // Workers: the plot comes first when other controllers run for the verdicts ("plot"),
      // the verdicts when their runs are in ("verdicts": input → verdicts drawn).
      const m = (k) => { const v = col(k).filter((x) => x !== undefined); return v.length ? q(v, 0.5).toFixed(1) : "–"; };
      const parts = on ? `in workers ${row.sim.toFixed(1)} (plot-first calls ${t.filter((x) => x.plot !== undefined).length}: plot in its worker ${m("plotWorker")}); input → verdicts drawn ${m("verdicts")} (runs in parallel ${m("runs")}, slowest worker's call ${m("slowest")}, answer with the hand-over ${m("answer")}, in its worker ${m("answerWorker")})` : `main-thread wasm ${row.sim.toFixed(1)} (verdicts drawn with the plot)`;
      benchRows.push(row);
      console.log(`BENCH ${row.label}: input → redrawn plot median ${row.median.toFixed(1)} ms, p90 ${row.p90.toFixed(1)} ms, max ${row.max.toFixed(1)} ms; medians ${parts}, draw ${row.draw.toFixed(1)} ms; n = ${row.n}`);
    }
    const [w, m] = benchRows.slice(-2);
    console.log(`BENCH ${label}: main / workers = ${(m.median / w.median).toFixed(2)} (medians)`);
  };
  const buckets = await page.evaluate(() => Math.max(200, Math.floor(document.getElementById("plot").clientWidth)));
  const exact = { friction: '{ kind = "none" }', "timing.integrator": '"exact"' };
  await bench("fixed", "controllers[0].kp_pos", (i) => String(10 + 0.1 * i));
  await bench("gamma", "controllers[3].switching.gamma", (i) => String(1000 + 50 * i));
  await bench("plant_b", "motor.b", (i) => `${(1 + 0.05 * i).toPrecision(3)}e-4`);
  await bench("exact_gamma", "controllers[3].switching.gamma", (i) => String(1000 + 50 * i), exact);
  const native = execFileSync(process.env.NATIVE, [String(buckets)], { encoding: "utf8" });
  for (const line of native.trim().split("\n")) {
    const m = line.match(/^NATIVE (\S+) median (\S+) p90 (\S+)/);
    const row = m && benchRows.find((r) => r.label === `${m[1]} main`);
    if (row) console.log(`BENCH ${m[1]}: native engine (one thread) median ${m[2]} ms, p90 ${m[3]} ms; page main-thread wasm / native = ${(row.sim / Number(m[2])).toFixed(2)}`);
    else if (line.startsWith("NATIVE")) console.log(`BENCH ${line}`);
  }
  console.log(`BENCH labels: fixed = an edit of a controller not shown (P-PI's kp_pos): every shown run cached, the fixed cost of a request; gamma = fig3 (4 s, stick-slip, its default integrator), only adaptive re-simulated; plant_b = fig3, adaptive and CVSC re-simulated; exact_gamma = fig3 without friction, exact integrator, adaptive only; ${buckets} buckets; ${nWorkers} workers`);

  // A worker that fails after starting (its error event): the page says so, and the next
  // edit is simulated on the main thread, as pmsm run computes it.
  await page.evaluate(() => { window.__pmsm.sets.clear(); window.__pmsmPool.workers[0].w.onerror({ message: "the check's simulated failure" }); });
  await setField("controllers[3].k", "2.5");
  const after = await page.evaluate(() => [window.__pmsmPool.workers.length, document.getElementById("mode").textContent]);
  check(after[0] === 0 && /main thread/.test(after[1]) && compare(await metrics(), cli1).bad.length === 0,
    "a failed worker: said in the page, the main thread simulates as pmsm run does", after[1]);

  // Over HTTP (python3 -m http.server) it loads and computes the same.
  const server = spawn("python3", ["-m", "http.server", "--bind", "127.0.0.1", "18765", "--directory", PAGE], { stdio: "ignore" });
  try {
    await new Promise((r) => setTimeout(r, 1000));
    const p2 = await browser.newPage();
    await p2.goto("http://127.0.0.1:18765/index.html");
    await p2.waitForFunction(() => document.body.dataset.ready, null, { timeout: 60000 });
    const mh = await p2.evaluate(() => window.__pmsm.last.metrics);
    check(compare(mh, m0).bad.length === 0, "loads over http:// (python3 -m http.server) and computes the same");
    const wh = await p2.evaluate(() => [window.__pmsmPool.workers.length, document.getElementById("mode").textContent]);
    check(wh[0] > 0, "over http:// the page simulates in Web Workers", wh[1]);
  } finally {
    server.kill();
  }
  // Without Web Workers (here: a page where Worker is missing) the page says so and
  // simulates on the main thread, computing the same.
  const p3 = await browser.newPage();
  await p3.addInitScript(() => { delete window.Worker; });
  await p3.goto(url);
  await p3.waitForFunction(() => document.body.dataset.ready, null, { timeout: 60000 });
  const [n3, mode3] = await p3.evaluate(() => [window.__pmsmPool.workers.length, document.getElementById("mode").textContent]);
  const m3 = await p3.evaluate(() => window.__pmsm.last && window.__pmsm.last.metrics);
  check(n3 === 0 && /main thread/.test(mode3) && m3 && compare(m3, m0).bad.length === 0, "without Web Workers: said in the page, simulated on the main thread, the same metrics", mode3);
  await p3.close();
  check(consoleErrors.length === 0, "no page errors", consoleErrors.join("; "));
} finally {
  await browser.close();
  fs.rmSync(userDir, { recursive: true, force: true });
}
if (failures) { console.log(`${failures} check(s) failed`); process.exit(1); }
console.log("all page checks passed");
