// What the viewer tests (viewer.mjs: a log; live.mjs: a live run) share:
// Chromium's flags, and reading what a page shows (its alerts, the colours
// of a panel's pixels), and saving and reporting what a test found.

import { writeFileSync } from "node:fs";
import path from "node:path";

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

/// What Lichtblick 1.28's 3D panel logs of itself while it waits for its
/// first message (any 3D panel, before any frame is known): its "Show
/// logs" dot stays red after these (issue 37), nothing of imsim's.
const LOAD_NOTICES = [/Frame world not found/, /No coordinate frames found/, /Missing transform from frame <world> to frame <\(none\)>/];

/** The problems a panel logged (its "Show logs (N)" list) other than the
 * 3D panel's load-time notices: opens the list, reads it, closes it. */
export async function panelProblems(page, id) {
  const p = page.locator(`[data-testid~="${id}"]`).first();
  const button = p.locator('button[title^="Show logs ("]');
  if ((await button.count()) === 0) {
    return [];
  }
  await button.first().evaluate((b) => b.click());
  await page.waitForTimeout(1000);
  const lines = (await p.innerText().catch(() => "")).split("\n").filter((l) => /^\[(INFO|WARN|ERROR)\]/.test(l.trim()));
  await p.locator('button[title="Hide logs"]').first().evaluate((b) => b.click()).catch(() => {});
  return lines.filter((l) => !LOAD_NOTICES.some((n) => n.test(l)));
}
