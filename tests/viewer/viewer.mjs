// The viewer test of issue 13: a fresh imsim log opened with the shipped
// layout in the Lichtblick web build, in a real headless Chromium, checked as
// a person would check it. Run it through tests/viewer/run.sh, which sets:
//
//   IMSIM_BIN         the imsim binary (for `inspect --json` of the log)
//   IMSIM_VIEWER_DIR  the Lichtblick web build (index.html and its assets)
//   IMSIM_VIEWER_LOG  the MCAP log to open
//   IMSIM_VIEWER_OUT  where the screenshots go
//   IMSIM_VIEWER_TIMEOUT_S  how long a page may take to settle (default 300)
//   IMSIM_VIEWER_LAYOUT  the layout to open (default schemas/foxglove-layout.json)
//
// Exit code 0 when every check passed, 1 when one failed (each failure is a
// line starting with "FAIL").

import { execFileSync } from "node:child_process";
import { mkdirSync, mkdtempSync, readFileSync, rmSync, writeFileSync } from "node:fs";
import os from "node:os";
import path from "node:path";
import { fileURLToPath } from "node:url";

import { chromium } from "playwright-core";

import {
  axisChecks,
  CHROMIUM_ARGS,
  countColors,
  envReader,
  readAlerts,
  recordWorkerTexts,
  report,
  saveArtifacts,
  sceneLogChecks,
} from "./page.mjs";
import { serve } from "./server.mjs";

const here = path.dirname(fileURLToPath(import.meta.url));
const repo = path.resolve(here, "../..");
const env = envReader("tests/viewer/run.sh");
const bin = env("IMSIM_BIN");
const viewerDir = env("IMSIM_VIEWER_DIR");
const logFile = env("IMSIM_VIEWER_LOG");
const shots = env("IMSIM_VIEWER_OUT");
const timeoutMs = Number(env("IMSIM_VIEWER_TIMEOUT_S", "300")) * 1000;
const layoutFile = process.env.IMSIM_VIEWER_LAYOUT ?? path.join(repo, "schemas", "foxglove-layout.json");


const failures = [];
const fail = (what) => {
  failures.push(what);
  console.log(`FAIL ${what}`);
};
const ok = (what) => console.log(`ok   ${what}`);
const check = (cond, what, detail = "") => (cond ? ok(what) : fail(detail ? `${what}: ${detail}` : what));

// What the log holds, from imsim itself.
const inspection = JSON.parse(execFileSync(bin, ["inspect", "--json", logFile], { encoding: "utf8" }));
const channel = (topic) => inspection.channels.find((c) => c.topic === topic);
for (const topic of ["/eval", "/eval/trial", "/events", "/arm/scene"]) {
  if (!channel(topic) || channel(topic).messages === 0) {
    throw new Error(`${logFile} has no ${topic} messages: write it with --log steps`);
  }
}
const startNs = BigInt(Math.min(...inspection.channels.filter((c) => c.first_time).map((c) => c.first_time)));
const endNs = BigInt(Math.max(...inspection.channels.map((c) => c.last_time ?? 0)));
// Times are multiples of 50 ms, so ms precision is exact.
const iso = (ns) => new Date(Number(ns / 1_000_000n)).toISOString();
/// What the timeline shows at `ns` in any of its formats: the UTC day and
/// "mm:ss" (Lichtblick opens a file 99 ms after its start).
const shown = (ns) => ({ day: iso(ns).slice(0, 10), clock: iso(ns).slice(14, 19) });
console.log(`log ${logFile}: ${inspection.messages} messages, ${iso(startNs)} to ${iso(endNs)}`);

// The plot layout: series per plot panel, with their colors.
const layout = JSON.parse(readFileSync(layoutFile, "utf8"));
const plots = Object.entries(layout.configById)
  .filter(([id]) => id.startsWith("Plot!"))
  .map(([id, config]) => ({ id, series: config.paths.map((p) => ({ label: p.label, color: p.color })) }));

const server = await serve({
  "/": viewerDir,
  "/data/rep-0.mcap": logFile,
  "/layout/foxglove-layout.json": layoutFile,
});
const base = `http://127.0.0.1:${server.address().port}`;
const pageUrl = (time) => {
  const q = new URLSearchParams({
    ds: "remote-file",
    "ds.url": `${base}/data/rep-0.mcap`,
    layoutUrl: `${base}/layout/foxglove-layout.json`,
  });
  if (time !== undefined) {
    q.set("time", time);
  }
  return `${base}/?${q}`;
};

mkdirSync(shots, { recursive: true });
const profile = mkdtempSync(path.join(os.tmpdir(), "imsim-chromium-"));
// A fresh, empty profile for every run.
const context = await chromium.launchPersistentContext(profile, {
  executablePath: process.env.IMSIM_CHROMIUM ?? "/usr/bin/chromium",
  headless: true,
  args: CHROMIUM_ARGS,
  viewport: { width: 1600, height: 1000 },
  timezoneId: "UTC",
  locale: "en-US",
});
const errors = [];
try {
  const page = context.pages()[0] ?? (await context.newPage());
  recordWorkerTexts(page);
  page.on("pageerror", (e) => errors.push(`page error: ${e.message}`));
  page.on("console", (m) => {
    if (m.type() === "error") {
      errors.push(`console: ${m.text().slice(0, 300)}`);
    }
  });

  // 1. The file as a user opens it: at its start, where the Log panel shows
  // the run-start event and the 3D panel has no scene yet.
  const start = await load(page, pageUrl(), "start", (s) => common(s, startNs) && s.log.includes("run start:"));
  commonChecks(start, startNs, "at the start");
  await axisChecks(page, check, "at the start", { plots: plots.length, hi: inspection.trials, ticks: 6 });
  await sceneLogChecks(page, check, "at the start");
  await csvChecks(page, "at the start");
  check(start.log.includes("run start:"), "at the start: the Log panel shows the run-start event");
  // Issue 25: every log has a scene at its start (the objects, the start
  // posture), so the 3D panel has no frame error even before the first
  // sampled trial, and on a summary log.
  check(start.scene.errors.length === 0, "at the start: the 3D panel has no frame error", start.scene.errors.join(" | "));
  check(start.scene.armPixels >= 40, "at the start: the 3D panel draws the arm at its start posture", `${start.scene.armPixels} arm pixels`);

  // 2. Seeked to the end (the `time=` parameter), where the 3D panel draws the
  // last sampled trial and the Log panel shows the run-end event.
  const seekTo = iso(endNs);
  const end = await load(
    page,
    pageUrl(seekTo),
    "lichtblick",
    (s) => common(s, endNs) && s.log.includes("run end:") && s.scene.armPixels >= 40 && s.scene.errors.length === 0,
  );
  commonChecks(end, endNs, `seeked to ${seekTo}`);
  check(end.scene.found, "3D panel present");
  check(end.scene.armPixels >= 40, "3D panel draws the arm", `${end.scene.armPixels} arm pixels`);
  check(end.scene.errors.length === 0, "3D panel: no frame errors after the seek", end.scene.errors.join(" | "));
  // Issue 25: the selected object is unmistakable: ringed, and in full
  // colour where the others are faint.
  // Issue 25: every task's line can be found, even where several coincide
  // (thin over thick: stripes; anti-aliased, so a looser colour match).
  for (const plot of end.plots) {
    const near = await seriesNear(page, plot);
    const hidden = plot.series.filter((x, i) => near[i] < 5).map((x) => x.label);
    check(hidden.length === 0, `${plot.id}: every series shows`, `hidden: ${hidden.join(", ")} (${near.join(", ")})`);
  }
  check(end.scene.ringPixels >= 40, "3D panel rings the selected object", `${end.scene.ringPixels} ring pixels`);
  check(
    end.scene.selectedPixels >= 100 && end.scene.fainterPixels >= 100,
    "3D panel draws the selected disc in full colour, the others faint",
    `${end.scene.selectedPixels} full-colour pixels, ${end.scene.fainterPixels} faint ones`,
  );
  check(end.log.includes("run end:"), "seeked to the end: the Log panel shows the run-end event");
  // Issue 37: the 3D panel's title is true of a log of any level.
  const scene = page.locator('[data-testid~="3D!arm"]').first();
  const sceneTitle = ((await scene.innerText().catch(() => "")).split("\n")[0] ?? "").trim();
  check(sceneTitle.startsWith("Arm and objects") && !sceneTitle.includes("--log steps"), "the 3D panel's title names no log level", sceneTitle);
  await axisChecks(page, check, `seeked to ${seekTo}`, { plots: plots.length, hi: inspection.trials, ticks: 6 });
  await sceneLogChecks(page, check, `seeked to ${seekTo}`);
  await saveArtifacts(page, shots, end.boxes, [start.text, end.text], failures, errors);
} finally {
  await context.close();
  server.close();
  rmSync(profile, { recursive: true, force: true });
}
report("viewer test", shots, failures, errors);
console.log("viewer test: every check passed");

/// Loads `url`, waits until `ready` holds for what the page shows (or the
/// timeout), saves a screenshot `<name>.png` and returns what it showed.
async function load(page, url, name, ready) {
  console.log(`open ${url}`);
  const t0 = Date.now();
  await page.goto(url);
  let state;
  for (;;) {
    state = await readPage(page, plots);
    if (ready(state) || Date.now() - t0 > timeoutMs) {
      break;
    }
    await page.waitForTimeout(3000);
  }
  console.log(`${name}: page settled after ${((Date.now() - t0) / 1000).toFixed(0)} s (timeout ${timeoutMs / 1000} s)`);
  await page.screenshot({ path: path.join(shots, `${name}.png`) });
  return state;
}



/// What must hold at any time: no alert, the timeline at `ns`, every plot
/// series drawn with no error icon.
function common(s, ns) {
  const t = shown(ns);
  return (
    s.alerts.length === 0 &&
    s.time.includes(t.day) &&
    s.time.includes(t.clock) &&
    s.plots.every((p) => p.found && p.errorIcons === 0 && drawn(p) >= 100)
  );
}

/// Pixels of a plot's chart in the colors of its series (lines may overlap:
/// several tasks' probabilities coincide for long stretches).
function drawn(p) {
  return p.series.reduce((n, x) => n + x.pixels, 0);
}

function commonChecks(s, ns, when) {
  const t = shown(ns);
  check(s.alerts.length === 0, `${when}: no alert`, s.alerts.join(" | "));
  check(
    s.time.includes(t.day) && s.time.includes(t.clock) && !s.time.includes("1970"),
    `${when}: the timeline shows the log's simulated time (${t.day}, ${t.clock})`,
    `it shows ${JSON.stringify(s.time)}`,
  );
  for (const plot of s.plots) {
    check(plot.found, `${when}: ${plot.id} present`);
    check(plot.errorIcons === 0, `${when}: ${plot.id} has no series error icon`, `${plot.errorIcons} icons`);
    const pixels = plot.series.map((x) => `${x.label} ${x.pixels}`).join(", ");
    check(drawn(plot) >= 100, `${when}: ${plot.id} draws lines (pixels per series: ${pixels})`);
  }
}

/// Every series of every plot holds one point per evaluation, at the
/// evaluation's training trials: read from the Plot's own "Download plot
/// data as CSV" (its context menu), which lists the data it draws.
async function csvChecks(page, when) {
  const evals = channel("/eval").messages;
  for (const plot of plots) {
    const p = page.locator(`[data-testid~="${plot.id}"]`).first();
    let csv = "";
    try {
      await p.locator("canvas").first().click({ button: "right", timeout: 5000 });
      const [download] = await Promise.all([
        page.waitForEvent("download", { timeout: 15000 }),
        page.getByText("Download plot data as CSV").first().click({ timeout: 5000 }),
      ]);
      csv = readFileSync(await download.path(), "utf8");
    } catch (e) {
      fail(`${when}: ${plot.id}: no plot data from "Download plot data as CSV" (${e.message.split("\n")[0]})`);
      await page.keyboard.press("Escape");
      continue;
    }
    writeFileSync(path.join(shots, `${plot.id.replace("!", "-")}.csv`), csv);
    // Columns: x value, receive time, header.stamp, topic (the series' path), value.
    const rows = csv.trim().split("\n").slice(1).map((l) => l.split(","));
    for (const [i, series] of plot.series.entries()) {
      const path = layout.configById[plot.id].paths[i].value;
      const mine = rows.filter((r) => r[3] === path);
      const xs = mine.map((r) => Number(r[0]));
      const increasing = xs.every((x, k) => k === 0 || x > xs[k - 1]);
      check(
        mine.length === evals && xs[0] === 0 && xs.at(-1) === inspection.trials && increasing,
        `${when}: ${plot.id} plots ${series.label} at every evaluation against training trials`,
        `${mine.length} points (want ${evals}), x from ${xs[0]} to ${xs.at(-1)} (want 0 to ${inspection.trials})`,
      );
    }
  }
}

/// Reads what a person would look at: alerts, the timeline, each plot's
/// legend and drawn colors, the 3D panel's drawing and errors, the Log panel.
async function readPage(page, plots) {
  const text = await page.evaluate(() => document.body.innerText);
  const panel = (id) => page.locator(`[data-testid~="${id}"]`).first();
  const box = async (id) => ((await panel(id).count()) > 0 ? await panel(id).boundingBox() : null);
  const time = await page
    .locator('[data-testid="PlaybackTime-text"] input')
    .first()
    .inputValue({ timeout: 1000 })
    .catch(() => "");
  const alerts = await readAlerts(page, text);
  const boxes = { "3D!arm": await box("3D!arm"), "RosOut!events": await box("RosOut!events") };
  const out = [];
  for (const plot of plots) {
    const b = await box(plot.id);
    boxes[plot.id] = b;
    if (!b) {
      out.push({ id: plot.id, found: false, title: "", errorIcons: 0, series: plot.series.map((s) => ({ ...s, pixels: 0 })) });
      continue;
    }
    const p = panel(plot.id);
    const errorIcons = await p.locator('[aria-label^="Mismatch in the number"]').count();
    const title = (await p.innerText()).split("\n")[0] ?? "";
    // The chart alone: the floating legend's color squares are masked out.
    const canvas = p.locator("canvas").first();
    const legend = p.locator(".MuiCheckbox-root");
    const png =
      (await canvas.count()) > 0
        ? await canvas.screenshot({ mask: [legend], maskColor: "#ff00ff" }).catch(() => null)
        : null;
    const counts = png ? await countColors(page, png, plot.series.map((s) => s.color)) : plot.series.map(() => 0);
    out.push({
      id: plot.id,
      found: true,
      title,
      errorIcons,
      series: plot.series.map((s, i) => ({ ...s, pixels: counts[i] })),
    });
  }
  const scene = { found: false, armPixels: 0, ringPixels: 0, selectedPixels: 0, fainterPixels: 0, errors: [] };
  if (boxes["3D!arm"]) {
    scene.found = true;
    const p = panel("3D!arm");
    const canvas = p.locator("canvas").first();
    const png = (await canvas.count()) > 0 ? await canvas.screenshot().catch(() => null) : null;
    // The arm's line strip: rgb(0.10, 0.20, 0.55); the ring around the
    // selected object: rgb(0.85, 0.10, 0.40) (src/log/foxglove.rs).
    const [arm, ring] = png ? await countColors(page, png, ["#1a338c", "#d91a66"]) : [0, 0];
    scene.armPixels = arm;
    scene.ringPixels = ring;
    // The selected disc in its class's full colour (easy, difficult,
    // impossible); an unselected disc is faint, far from all three.
    const full = png ? await countColors(page, png, ["#33b34d", "#f28c1a", "#8c8c99"], 24) : [0, 0, 0];
    scene.selectedPixels = full.reduce((a, b) => a + b, 0);
    scene.fainterPixels = png ? (await countColors(page, png, ["#c6e6cc", "#fbdfc3", "#dcdce0"], 24)).reduce((a, b) => a + b, 0) : 0;
    scene.errors = await settingsErrors(page, p);
  }
  const log = boxes["RosOut!events"] ? await panel("RosOut!events").innerText() : "";
  return { text, time, alerts, plots: out, scene, log, boxes };
}

/// Pixels of a plot's chart near each of its series' colours.
async function seriesNear(page, plot) {
  const p = page.locator(`[data-testid~="${plot.id}"]`).first();
  const canvas = p.locator("canvas").first();
  const png = await canvas.screenshot().catch(() => null);
  return png ? await countColors(page, png, plot.series.map((s) => s.color), 30) : plot.series.map(() => 0);
}

/// The errors of the 3D panel's settings tree (e.g. "Frame world not
/// found", "Missing transform …"), each a red error icon whose tooltip says
/// what: the panel's settings are opened with its Settings button.
async function settingsErrors(page, p) {
  await p.locator('button[title="Settings"]').first().click({ timeout: 5000 }).catch(() => {});
  await page.waitForTimeout(500);
  const icons = page.locator(".MuiSvgIcon-colorError");
  const n = await icons.count();
  const out = [];
  for (let i = 0; i < n; i++) {
    await icons.nth(i).hover({ timeout: 2000 }).catch(() => {});
    const tip = await page.locator('[role="tooltip"]').last().innerText({ timeout: 1000 }).catch(() => "");
    out.push(tip.trim() || "an error icon");
  }
  await page.mouse.move(0, 0);
  return out;
}
