// What the viewer tests (viewer.mjs: a log; live.mjs: a live run) share:
// the environment their shell steps set, Chromium's flags, and reading what a page shows (its alerts, the colours
// of a panel's pixels), and saving and reporting what a test found.

import { writeFileSync } from "node:fs";
import path from "node:path";

/// A reader of the environment variables a script's shell step sets: the
/// value of `name`, else `fallback`, else an error naming the step to run.
export function envReader(step) {
  return (name, fallback) => {
    const v = process.env[name] ?? fallback;
    if (v === undefined) {
      throw new Error(`${name} is not set (run ${step})`);
    }
    return v;
  };
}

/// Chromium's flags on a machine without a network (see
/// /work/.library/env/machines/rust.md): headless, no sandbox as root, no
/// background connections.
export const CHROMIUM_ARGS = [
  "--headless",
  "--no-sandbox",
  "--disable-gpu",
  "--disable-quic",
  "--no-first-run",
  "--disable-background-networking",
  "--disable-component-update",
  "--disable-sync",
];

/// The alerts the page shows: known failure texts anywhere, and the Alerts
/// tab's badge count.
export async function readAlerts(page, text) {
  const found = [];
  for (const bad of ["Time range is too long", "Failed to initialize", "Error loading", "Failed to load", "Unable to"]) {
    if (text.includes(bad)) {
      found.push(text.split("\n").find((l) => l.includes(bad)) ?? bad);
    }
  }
  const badge = page.locator('[data-testid^="alerts"] .MuiBadge-badge:not(.MuiBadge-invisible)');
  const n = await badge.count();
  for (let i = 0; i < n; i++) {
    const count = (await badge.nth(i).innerText().catch(() => "")).trim();
    if (count !== "" && count !== "0") {
      found.push(`Alerts tab shows ${count} alert(s)`);
    }
  }
  return found;
}

/// Pixels of `png` within a small distance of each of `colors` (#rrggbb),
/// counted in the page (a 2D canvas decodes the PNG).
export async function countColors(page, png, colors, tolerance = 6) {
  const dataUrl = `data:image/png;base64,${png.toString("base64")}`;
  return await page.evaluate(
    async ({ dataUrl, colors, tolerance }) => {
      const img = new Image();
      img.src = dataUrl;
      await img.decode();
      const c = document.createElement("canvas");
      c.width = img.width;
      c.height = img.height;
      const ctx = c.getContext("2d");
      ctx.drawImage(img, 0, 0);
      const d = ctx.getImageData(0, 0, c.width, c.height).data;
      const rgb = colors.map((h) => [1, 3, 5].map((i) => parseInt(h.slice(i, i + 2), 16)));
      const counts = colors.map(() => 0);
      for (let p = 0; p < d.length; p += 4) {
        for (let k = 0; k < rgb.length; k++) {
          const [r, g, b] = rgb[k];
          if (Math.abs(d[p] - r) <= tolerance && Math.abs(d[p + 1] - g) <= tolerance && Math.abs(d[p + 2] - b) <= tolerance) {
            counts[k] += 1;
          }
        }
      }
      return counts;
    },
    { dataUrl, colors, tolerance },
  );
}

/** Saves a screenshot of every panel box of `boxes` into `shots`, and, when
 * a check failed, the page texts and browser errors as page.txt. */
export async function saveArtifacts(page, shots, boxes, texts, failures, errors) {
  for (const [id, box] of Object.entries(boxes)) {
    if (box) {
      await page.screenshot({ path: path.join(shots, `${id.replace("!", "-")}.png`), clip: box });
    }
  }
  if (failures.length > 0) {
    writeFileSync(path.join(shots, "page.txt"), `${texts.join("\n\n")}\n\n${errors.join("\n")}\n`);
  }
}

/** Prints where the screenshots are and exits 1 when a check failed. */
export function report(name, shots, failures, errors) {
  console.log(`screenshots in ${shots}`);
  if (failures.length > 0) {
    console.log(`${name}: ${failures.length} check(s) failed; browser errors:`);
    errors.slice(0, 20).forEach((e) => console.log(`  ${e}`));
    process.exit(1);
  }
}

/// What Lichtblick 1.28's 3D panel logs of itself at load, whatever the log
/// and layout: it draws before its first message, and each of the player's
/// opening seeks clears its settings errors, so it logs "No coordinate
/// frames found" again while it knows no frame (docs/logs.md). The layouts
/// name no frame, so nothing else ("Frame world not found", "Missing
/// transform ...") may show (issue 37).
const LOAD_NOTICE = "[general > followTf] No coordinate frames found";

/** What a panel logged (its "Show logs (N)" list): opens the list, reads
 * it, closes it. `problems` are the lines other than the 3D panel's
 * load-time notice, `notices` how many of those there were. */
export async function panelLogs(page, id) {
  const p = page.locator(`[data-testid~="${id}"]`).first();
  const button = p.locator('button[title^="Show logs ("]');
  if ((await button.count()) === 0) {
    return { problems: [], notices: 0 };
  }
  await button.first().evaluate((b) => b.click());
  await page.waitForTimeout(1000);
  const lines = (await p.innerText().catch(() => ""))
    .split("\n")
    .map((l) => l.trim())
    .filter((l) => /^\[(INFO|WARN|ERROR)\]/.test(l));
  await p.locator('button[title="Hide logs"]').first().evaluate((b) => b.click()).catch(() => {});
  const notice = (l) => l.replace(/^\[(INFO|WARN|ERROR)\]\s*/, "") === LOAD_NOTICE;
  return { problems: lines.filter((l) => !notice(l)), notices: lines.filter(notice).length };
}

/** Records the texts the page's workers draw on canvases: a Plot panel
 * draws its axes in a worker, on an OffscreenCanvas, so its tick labels
 * are in no page text. Call before the page loads. */
export function recordWorkerTexts(page) {
  page.on("worker", (worker) => {
    hookWorkerTexts(worker).catch(() => {});
  });
}

/// Wraps the worker's `fillText` to keep what it draws in `self.__imsimTexts`.
async function hookWorkerTexts(worker) {
  await worker.evaluate(() => {
    if (self.__imsimTexts || typeof OffscreenCanvasRenderingContext2D === "undefined") {
      return;
    }
    self.__imsimTexts = [];
    const proto = OffscreenCanvasRenderingContext2D.prototype;
    const fill = proto.fillText;
    proto.fillText = function (text, ...rest) {
      self.__imsimTexts.push(String(text));
      if (self.__imsimTexts.length > 4000) {
        self.__imsimTexts.splice(0, 2000);
      }
      return fill.call(this, text, ...rest);
    };
  });
}

/** The texts each plot's worker draws once the page is redrawn (the
 * viewport nudged and put back): per worker, its distinct texts, e.g.
 * ["-1,000", "5,000", ..., "training trials", "performance"]. Waits up to
 * `timeoutMs` for an axis title ("training trials") to be drawn. */
export async function plotTexts(page, timeoutMs = 30000) {
  const workers = page.workers();
  for (const w of workers) {
    await hookWorkerTexts(w).catch(() => {});
    await w.evaluate(() => self.__imsimTexts && self.__imsimTexts.splice(0)).catch(() => {});
  }
  const size = page.viewportSize();
  await page.setViewportSize({ width: size.width - 10, height: size.height });
  await page.waitForTimeout(1000);
  await page.setViewportSize(size);
  const t0 = Date.now();
  let out = [];
  do {
    await page.waitForTimeout(1000);
    out = [];
    for (const w of workers) {
      const texts = await w.evaluate(() => (self.__imsimTexts ? [...new Set(self.__imsimTexts)] : [])).catch(() => []);
      if (texts.includes("training trials")) {
        out.push(texts);
      }
    }
  } while (out.length === 0 && Date.now() - t0 < timeoutMs);
  return out;
}

/** What is wrong with the numbers a plot drew (its tick labels): a number
 * in exponent notation (issue 37: "5.00000000000000000000E-324" ended the
 * x axis with one evaluation), with more than four decimals, or outside
 * [lo, hi]. Empty when they look as a person expects. */
export function tickProblems(texts, lo, hi) {
  const out = [];
  for (const t of texts) {
    if (/\d[eE][-+]?\d/.test(t)) {
      out.push(`${JSON.stringify(t)} in exponent notation`);
    } else if (/^[-\u2212]?[\d,]*\.?\d+$/.test(t)) {
      const v = Number(t.replace(/,/g, "").replace("\u2212", "-"));
      if (/\.\d{5,}/.test(t) || !(v >= lo && v <= hi)) {
        out.push(`${JSON.stringify(t)} (outside ${lo} to ${hi}, or more than 4 decimals)`);
      }
    }
  }
  return out;
}

/** Issue 37: each of a page's `plots` Plot panels draws tick labels that
 * are plain numbers (no "5.00000000000000000000E-324", at least `ticks` of
 * them), the x axis from -1,000 trials, none beyond `hi` (nor 1.1, the
 * performance axis). `check(cond, what, detail)` reports. */
export async function axisChecks(page, check, when, { plots, hi, ticks = 0 }) {
  const drawn = await plotTexts(page);
  check(drawn.length === plots, `${when}: all ${plots} plots draw their axis labels`, `${drawn.length} of ${plots}`);
  for (const texts of drawn) {
    const bad = tickProblems(texts, -1000, Math.max(hi, 1.1));
    const numbers = texts.filter((t) => /^[-\u2212]?[\d,]*\.?\d+$/.test(t));
    check(
      bad.length === 0 && numbers.includes("-1,000") && numbers.length >= ticks,
      `${when}: the ${texts.find((t) => t !== "training trials" && !numbers.includes(t))} plot's tick labels are plain numbers from -1,000 (${numbers.join(" ")})`,
      bad.join(" | ") || JSON.stringify(texts),
    );
  }
}

/** Issue 37: the 3D panel logged nothing of the log's or the layout's: at
 * most Lichtblick's own load-time notice ([`LOAD_NOTICE`]), no "Frame
 * world not found" nor "Missing transform". */
export async function sceneLogChecks(page, check, when) {
  const logs = await panelLogs(page, "3D!arm");
  check(
    logs.problems.length === 0,
    `${when}: the 3D panel logged nothing but Lichtblick's own load-time notice (${logs.notices}x "No coordinate frames found")`,
    logs.problems.join(" | "),
  );
}
