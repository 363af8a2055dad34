// The live viewer test of issue 25: a running `imsim run --live` opened
// with schemas/foxglove-live-layout.json in the Lichtblick web build, in a
// real headless Chromium, checked on page text and on playwright's count of
// WebSocket frames (screenshots are artifacts only). Run it through
// tests/viewer/live.sh, which sets:
//
//   IMSIM_LIVE_PORT   the port imsim's live view serves on (127.0.0.1)
//   IMSIM_VIEWER_DIR  the Lichtblick web build (index.html and its assets)
//   IMSIM_VIEWER_OUT  where the screenshots go
//   IMSIM_VIEWER_TIMEOUT_S  how long the page may take to show data (default 90)
//   IMSIM_LIVE_TRIALS  the run's training trials per replication
//   IMSIM_LIVE_ONE    "1": the run has shown one evaluation so far (trial 0)
//                     and shows no other while the page is checked: only
//                     what the page shows then is checked (issue 37)
//
// Exit code 0 when every check passed, 1 when one failed (each failure is a
// line starting with "FAIL").

import { mkdirSync, mkdtempSync, rmSync } from "node:fs";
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
const env = envReader("tests/viewer/live.sh");
const port = env("IMSIM_LIVE_PORT");
const viewerDir = env("IMSIM_VIEWER_DIR");
const shots = env("IMSIM_VIEWER_OUT");
const timeoutMs = Number(env("IMSIM_VIEWER_TIMEOUT_S", "90")) * 1000;
const layoutFile = path.join(repo, "schemas", "foxglove-live-layout.json");
const wsUrl = `ws://127.0.0.1:${port}`;
const trials = Number(env("IMSIM_LIVE_TRIALS"));
const oneEvaluation = process.env.IMSIM_LIVE_ONE === "1";
const screenshot = (name) => path.join(shots, oneEvaluation ? `one-${name}` : name);

const failures = [];
const fail = (what) => {
  failures.push(what);
  console.log(`FAIL ${what}`);
};
const ok = (what) => console.log(`ok   ${what}`);
const check = (cond, what, detail = "") => (cond ? ok(what) : fail(detail ? `${what}: ${detail}` : what));

const server = await serve({ "/": viewerDir, "/layout/foxglove-live-layout.json": layoutFile });
const base = `http://127.0.0.1:${server.address().port}`;
const q = new URLSearchParams({
  ds: "foxglove-websocket",
  "ds.url": wsUrl,
  layoutUrl: `${base}/layout/foxglove-live-layout.json`,
});
const url = `${base}/?${q}`;

mkdirSync(shots, { recursive: true });
const launched = Date.now();
const profile = mkdtempSync(path.join(os.tmpdir(), "imsim-chromium-"));
const context = await chromium.launchPersistentContext(profile, {
  executablePath: process.env.IMSIM_CHROMIUM ?? "/usr/bin/chromium",
  headless: true,
  args: CHROMIUM_ARGS,
  viewport: { width: 1600, height: 1000 },
  timezoneId: "UTC",
  locale: "en-US",
});
const errors = [];
// Frames received on the live view's sockets (the page's and its workers').
const frames = { sockets: 0, received: 0 };
try {
  const page = context.pages()[0] ?? (await context.newPage());
  recordWorkerTexts(page);
  page.on("pageerror", (e) => errors.push(`page error: ${e.message}`));
  page.on("console", (m) => {
    if (m.type() === "error") {
      errors.push(`console: ${m.text().slice(0, 300)}`);
    }
  });
  context.on("page", (p) => watchSockets(p));
  watchSockets(page);
  console.log(`open ${url} (Chromium up after ${((Date.now() - launched) / 1000).toFixed(1)} s)`);
  const t0 = Date.now();
  await page.goto(url);

  // 1. Connected, with data: the app bar names the server, the trial count shows.
  let first;
  for (;;) {
    first = await readPage(page);
    const t = ((Date.now() - t0) / 1000).toFixed(1);
    console.log(`  ${t} s: connected ${first.connected}, trials ${first.trials}, arm pixels ${first.armPixels}, frames ${frames.received}`);
    if ((first.connected && first.trials !== null && first.armPixels >= 40) || Date.now() - t0 > timeoutMs) {
      break;
    }
    await page.waitForTimeout(1000);
  }
  console.log(`the page showed live data after ${((Date.now() - t0) / 1000).toFixed(1)} s`);
  await page.screenshot({ path: screenshot("live-1.png") });
  check(first.connected, `the page is connected to ${wsUrl}`);
  check(first.alerts.length === 0, "no alert", first.alerts.join(" | "));
  check(first.trials !== null, "the trial count of the latest /eval shows", JSON.stringify(first.trialText));
  check(first.armPixels >= 40, "the 3D panel draws the arm", `${first.armPixels} arm pixels`);
  check(frames.received > 0, "WebSocket frames arrive", `${frames.received} frames on ${frames.sockets} sockets`);
  if (oneEvaluation) {
    // Issue 37: with one evaluation so far (trial 0), the x axis ends in a
    // plain number, not "5.00000000000000000000E-324".
    check(first.trials === 0, "one evaluation so far: the trial count of the latest /eval is 0", `${first.trials}`);
    // The board of cells came before the client (its latest is kept).
    let table = first.table;
    for (let t = Date.now(); !table.includes("tp") && Date.now() - t < 10000; ) {
      await page.waitForTimeout(1000);
      table = (await readPage(page)).table;
    }
    check(!table.includes("Waiting for next message") && table.includes("tp"), "one evaluation so far: the Table shows the run's cell", JSON.stringify(table.slice(0, 200)));
    await axisChecks(page, check, "one evaluation so far", { plots: 2, hi: 1000 });
    await sceneLogChecks(page, check, "one evaluation so far");
    await page.screenshot({ path: screenshot("live-axes.png") });
    await saveArtifacts(page, shots, first.boxes, [first.text], failures, errors);
  } else {
    await watch(page, first);
  }
} finally {
  await context.close();
  server.close();
  rmSync(profile, { recursive: true, force: true });
}
report("live viewer test", shots, failures, errors);
console.log("live viewer test: the page checks passed");

/// Some seconds after `first`: more evaluations, more frames, still no
/// alert; the run's Table, the events' stamps, the axes, the 3D panel's logs.
async function watch(page, first) {
  // 2. Some seconds later: more evaluations, more frames, still no alert.
  const before = { trials: first.trials, frames: frames.received };
  let second;
  const t1 = Date.now();
  do {
    await page.waitForTimeout(2000);
    second = await readPage(page);
  } while (!(second.trials > before.trials) && Date.now() - t1 < 20000);
  await page.screenshot({ path: screenshot("live-2.png") });
  check(
    second.trials !== null && before.trials !== null && second.trials > before.trials,
    `the /eval trial count rises (${before.trials} then ${second.trials})`,
  );
  check(frames.received > before.frames, `the frame count rises (${before.frames} then ${frames.received})`);
  check(second.alerts.length === 0, "still no alert", second.alerts.join(" | "));
  check(second.armPixels >= 40, "the 3D panel still draws the arm", `${second.armPixels} arm pixels`);
  // Issue 37: a run's Table shows its one cell, not a red "Waiting for next
  // message"; the events carry the wall clock the app bar shows, not the
  // simulated epoch (2023-11-14); the 3D panel logged no problem of imsim's.
  check(!second.table.includes("Waiting for next message") && second.table.includes("tp"), "the Table shows the run's cell", JSON.stringify(second.table.slice(0, 200)));
  const late = second.eventsTimes.filter((t) => Math.abs(t - Date.now()) > 15 * 60 * 1000);
  check(second.events.includes("run start:") && second.eventsTimes.length > 0 && late.length === 0, "the events are stamped with the wall clock (within 15 minutes of now)", second.events.slice(0, 200));
  await axisChecks(page, check, "later", { plots: 2, hi: trials });
  await sceneLogChecks(page, check, "later");
  await saveArtifacts(page, shots, second.boxes, [first.text, second.text], failures, errors);
}



/// Counts the frames of every WebSocket to the live view that `page` opens.
function watchSockets(page) {
  page.on("websocket", (ws) => {
    if (ws.url().startsWith(wsUrl)) {
      frames.sockets += 1;
      ws.on("framereceived", () => {
        frames.received += 1;
      });
    }
  });
}

/// Reads what a person would look at: the connection in the app bar, the
/// alerts, the trial count of the Raw Messages panel, the 3D panel's arm.
async function readPage(page) {
  const text = await page.evaluate(() => document.body.innerText);
  const panel = (id) => page.locator(`[data-testid~="${id}"]`).first();
  const box = async (id) => ((await panel(id).count()) > 0 ? await panel(id).boundingBox() : null);
  const alerts = await readAlerts(page, text);
  const boxes = {};
  for (const id of ["3D!arm", "RawMessages!trial", "Plot!performance", "Plot!probability", "RosOut!events", "Table!cells"]) {
    boxes[id] = await box(id);
  }
  // The value of /eval.trial: the panel's one line that is a whole number.
  const trialText = boxes["RawMessages!trial"] ? await panel("RawMessages!trial").innerText() : "";
  const numbers = trialText
    .split("\n")
    .map((l) => l.trim())
    .filter((l) => /^\d+$/.test(l))
    .map(Number);
  const trials = numbers.length > 0 ? numbers[numbers.length - 1] : null;
  let armPixels = 0;
  if (boxes["3D!arm"]) {
    const canvas = panel("3D!arm").locator("canvas").first();
    const png = (await canvas.count()) > 0 ? await canvas.screenshot({ timeout: 10000 }).catch(() => null) : null;
    // The arm's line strip: rgb(0.10, 0.20, 0.55) (src/log/foxglove.rs).
    armPixels = png ? (await countColors(page, png, ["#1a338c"]))[0] : 0;
  }
  const table = boxes["Table!cells"] ? await panel("Table!cells").innerText() : "";
  const events = boxes["RosOut!events"] ? await panel("RosOut!events").innerText() : "";
  // The Log panel's stamps, times of day in UTC ("[ INFO][1:40:33.409 PM GMT]"),
  // as instants of today (the simulated epoch would be 10:13 PM).
  const eventsTimes = [...events.matchAll(/\[(\d{1,2}):(\d{2}):(\d{2})\.\d+ (AM|PM) GMT\]/g)].map((m) => {
    const d = new Date();
    d.setUTCHours((Number(m[1]) % 12) + (m[4] === "PM" ? 12 : 0), Number(m[2]), Number(m[3]), 0);
    return d.getTime();
  });
  // The app bar names the server (its address may wrap over two lines).
  const bar = text.replace(/\n/g, "");
  const connected = bar.includes(`127.0.0.1:${port} imsim`) && !text.includes("Connection failed");
  return { text, connected, alerts, trials, trialText, armPixels, boxes, table, events, eventsTimes };
}
