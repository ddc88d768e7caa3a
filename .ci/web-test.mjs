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
  }, [p, v]);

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
  const shown = await page.evaluate(() => document.getElementById("scenario-error").textContent);
  check(!opened && badCli !== "" && shown === badCli.replace(/^error: /, "").trim(), "bad TOML: the CLI's located error", JSON.stringify(shown));
  check(/bad\.toml:\d+:\d+/.test(shown), "the error names line and column");
  check((await page.evaluate(() => window.__pmsm.name)) === "scenarios/fig3.toml", "the previous scenario is kept");
  // Importing a good file works (the exported one), on the same controller by default.
  check(await page.evaluate((t) => window.__pmsmImport("exported.toml", t), exported), "importing the exported TOML");
  check(compare(await metrics(), cli1).bad.length === 0, "the imported scenario runs as pmsm run does");

  // Pin: a ghost trace and a second metrics column.
  await page.click("#pin");
  await setField("controllers[3].switching.gamma", "500");
  const cols = await page.evaluate(() => document.querySelector("#metrics thead tr").children.length);
  check(cols === 4, "pinned run: a second metrics column", `${cols} columns`);

  // Screenshot (looked at by a person; the ink test above is the automatic check).
  await page.screenshot({ path: path.join(PAGE, "screenshot.png") });
  console.log(`screenshot: ${path.join(PAGE, "screenshot.png")}`);

  // Benchmark: input → redrawn plot, 40 gain changes on fig3 (paper mode, 4 s, RK4 with
  // friction: the exact integrator does not apply) and on fig3 without friction with the
  // exact integrator.
  const bench = async (label) => {
    await page.evaluate(() => (window.__pmsm.timings = []));
    for (let i = 0; i < 40; i++) await setField("controllers[3].switching.gamma", String(1000 + 50 * i));
    const t = await page.evaluate(() => window.__pmsm.timings);
    const q = (a, p) => a.slice().sort((x, y) => x - y)[Math.min(a.length - 1, Math.floor(p * a.length))];
    const tot = t.map((x) => x.total), sim = t.map((x) => x.sim);
    console.log(`BENCH ${label}: input → redrawn plot median ${q(tot, 0.5).toFixed(1)} ms, p90 ${q(tot, 0.9).toFixed(1)} ms, max ${Math.max(...tot).toFixed(1)} ms (simulate median ${q(sim, 0.5).toFixed(1)} ms), n = ${t.length}`);
  };
  await bench("fig3 (4 s, RK4 x10 substeps, stick-slip friction)");
  await page.evaluate(() => {
    const s = window.__pmsm;
    s.sets.set("friction", '{ kind = "none" }');
    s.sets.set("timing.integrator", '"exact"');
  });
  await bench("fig3 without friction, timing.integrator = \"exact\"");

  // Over HTTP (python3 -m http.server) it loads and computes the same.
  const server = spawn("python3", ["-m", "http.server", "--bind", "127.0.0.1", "18765", "--directory", PAGE], { stdio: "ignore" });
  try {
    await new Promise((r) => setTimeout(r, 1000));
    const p2 = await browser.newPage();
    await p2.goto("http://127.0.0.1:18765/index.html");
    await p2.waitForFunction(() => document.body.dataset.ready, null, { timeout: 60000 });
    const mh = await p2.evaluate(() => window.__pmsm.last.metrics);
    check(compare(mh, m0).bad.length === 0, "loads over http:// (python3 -m http.server) and computes the same");
  } finally {
    server.kill();
  }
  check(consoleErrors.length === 0, "no page errors", consoleErrors.join("; "));
} finally {
  await browser.close();
  fs.rmSync(userDir, { recursive: true, force: true });
}
if (failures) { console.log(`${failures} check(s) failed`); process.exit(1); }
console.log("all page checks passed");
