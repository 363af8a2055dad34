// The live view's inner port in a real browser (issue 38): the Foxglove
// server behind imsim's gate listens on loopback, on a port of the Fetch
// standard's "bad port" list, so a web page cannot connect to it and go
// around the gate's Origin check. From a loopback page (an origin the gate
// allows) headless Chromium opens the gate's port and fails on the inner
// one (net::ERR_UNSAFE_PORT).
//
//   node tests/viewer/inner-port.mjs   # env: IMSIM_LIVE_PID, IMSIM_LIVE_PORT, IMSIM_CHROMIUM

import { mkdtempSync, readdirSync, readFileSync, readlinkSync, rmSync, writeFileSync } from "node:fs";
import os from "node:os";
import path from "node:path";

import { chromium } from "playwright-core";

import { CHROMIUM_ARGS } from "./page.mjs";
import { serve } from "./server.mjs";

const pid = process.env.IMSIM_LIVE_PID;
const gate = Number(process.env.IMSIM_LIVE_PORT);
const fail = (what) => {
  console.log(`FAIL ${what}`);
  process.exit(1);
};

/// The TCP ports process `pid` listens on: its socket inodes among the
/// listening sockets (state 0A) of /proc/net/tcp and tcp6.
function listening(pid) {
  const inodes = new Set();
  for (const fd of readdirSync(`/proc/${pid}/fd`)) {
    const m = /^socket:\[(\d+)\]$/.exec(readlinkSync(`/proc/${pid}/fd/${fd}`, { throwIfNoEntry: false }) ?? "");
    if (m) inodes.add(m[1]);
  }
  const ports = [];
  for (const table of ["/proc/net/tcp", "/proc/net/tcp6"]) {
    for (const line of readFileSync(table, "utf8").split("\n").slice(1)) {
      const f = line.trim().split(/\s+/);
      if (f.length > 9 && f[3] === "0A" && inodes.has(f[9])) ports.push(parseInt(f[1].split(":").pop(), 16));
    }
  }
  return ports;
}

const inner = listening(pid).filter((p) => p !== gate);
if (inner.length !== 1) fail(`imsim (pid ${pid}) listens on ${inner.length} ports besides the gate's ${gate}`);

const pageDir = mkdtempSync(path.join(os.tmpdir(), "imsim-inner-port-"));
writeFileSync(path.join(pageDir, "index.html"), "<!doctype html><title>a local page</title>");
const server = await serve({ "/": pageDir });
const browser = await chromium.launch({ executablePath: process.env.IMSIM_CHROMIUM, args: CHROMIUM_ARGS });
const errors = [];
try {
  const page = await browser.newPage();
  page.on("console", (m) => errors.push(m.text()));
  await page.goto(`http://127.0.0.1:${server.address().port}/index.html`);
  const open = (port) =>
    page.evaluate(
      (port) =>
        new Promise((resolve) => {
          const ws = new WebSocket(`ws://127.0.0.1:${port}`, ["foxglove.sdk.v1"]);
          ws.onopen = () => {
            ws.close();
            resolve("open");
          };
          ws.onerror = () => resolve("refused");
          setTimeout(() => resolve("no answer in 10 s"), 10000);
        }),
      port,
    );
  const [atGate, atInner] = [await open(gate), await open(inner[0])];
  if (atGate !== "open") fail(`the gate's port ${gate} from a loopback page: ${atGate}`);
  console.log(`ok   a loopback page opens the gate's port ${gate}`);
  const unsafe = errors.some((e) => e.includes(`:${inner[0]}/`) && e.includes("ERR_UNSAFE_PORT"));
  if (atInner !== "refused" || !unsafe) fail(`the inner port ${inner[0]}: ${atInner}; console: ${errors.join(" | ")}`);
  console.log(`ok   the browser refuses the inner port ${inner[0]} (net::ERR_UNSAFE_PORT)`);
} finally {
  await browser.close();
  server.close();
  rmSync(pageDir, { recursive: true, force: true });
}
