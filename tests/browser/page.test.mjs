// The page of `trislide serve` in headless Chromium (Debian's /usr/bin/chromium, driven by
// playwright-core): it loads with no console error, moving a slider shows the leg lengths
// the IK gives, an unreachable pose shows its message, and a screenshot is saved.
//
// Usage: node page.test.mjs URL TRISLIDE_BINARY SCREENSHOT_PNG

import { chromium } from "playwright-core";
import { execFileSync } from "node:child_process";
import { mkdtempSync, rmSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";

const [url, binary, screenshot] = process.argv.slice(2);
if (!url || !binary || !screenshot) {
  console.error("usage: node page.test.mjs URL TRISLIDE_BINARY SCREENSHOT_PNG");
  process.exit(2);
}

function check(condition, message) {
  if (!condition) throw new Error(message);
}

// The expected leg lengths, from the command line's IK (independent of the server).
function ik(pose) {
  const out = execFileSync(binary, ["ik", pose.join(","), "--json"], { encoding: "utf8" });
  return JSON.parse(out);
}

const profile = mkdtempSync(join(tmpdir(), "trislide-chromium-"));
const context = await chromium.launchPersistentContext(profile, {
  executablePath: "/usr/bin/chromium",
  headless: true,
  args: ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
         "--disable-component-update", "--no-first-run"],
});
const errors = [];
let failed = false;
try {
  const page = context.pages()[0] ?? await context.newPage();
  page.on("console", (m) => { if (m.type() === "error") errors.push(m.text()); });
  page.on("pageerror", (e) => errors.push(String(e)));
  await page.setViewportSize({ width: 1200, height: 800 });
  await page.goto(url, { waitUntil: "load" });
  await page.waitForSelector("body[data-ready=true]", { timeout: 15000 });

  // Home: the shown lengths are home's.
  const home = ik([0, 0, 0, 0, 0, 0]);
  const shown = async (id) => Number(await page.textContent(`#${id}`));
  check(Math.abs(await shown("l1") - home.l1_mm) < 1e-3, `home l1 ${await shown("l1")} vs ${home.l1_mm}`);

  // Move the z slider to 30 mm: the lengths follow the IK.
  await page.$eval("#z", (el) => { el.value = "30"; el.dispatchEvent(new Event("input", { bubbles: true })); });
  const want = ik([0, 0, 30, 0, 0, 0]);
  await page.waitForFunction((l1) => Math.abs(Number(document.querySelector("#l1").textContent) - l1) < 1e-3,
    want.l1_mm, { timeout: 10000 });
  for (const k of [1, 2, 3]) {
    check(Math.abs(await shown(`l${k}`) - want[`l${k}_mm`]) < 1e-3, `l${k} after the slider`);
    check(Math.abs(await shown(`d${k}`) - want[`d${k}_mm`]) < 1e-3, `d${k} after the slider`);
  }
  check((await page.getAttribute("#status", "class")) !== "bad", "a reachable pose is not an error");

  // An unreachable pose: its message names the limit, and the page keeps working.
  await page.$eval("#x_num", (el) => { el.value = "400"; el.dispatchEvent(new Event("change", { bubbles: true })); });
  await page.waitForFunction(() => document.querySelector("#status").textContent.includes("unreachable"),
    null, { timeout: 10000 });
  const message = await page.textContent("#status");
  check(/(carriage|leg) \d .*(above its maximum|below its minimum) .* by \d/.test(message), `the message names the joint and by how much: ${message}`);
  await page.screenshot({ path: screenshot });

  // Back home with the button.
  await page.click("#home");
  await page.waitForFunction((l1) => Math.abs(Number(document.querySelector("#l1").textContent) - l1) < 1e-3,
    home.l1_mm, { timeout: 10000 });
  check(errors.length === 0, `console errors: ${errors.join(" | ")}`);
  console.log(`browser test passed; screenshot ${screenshot}`);
} catch (error) {
  failed = true;
  const page = context.pages()[0];
  const state = page ? await page.evaluate(() => ({
    status: document.querySelector("#status")?.textContent,
    l1: document.querySelector("#l1")?.textContent,
    x: document.querySelector("#x_num")?.value,
  })).catch(() => null) : null;
  console.error(`browser test failed: ${error.message}; page state ${JSON.stringify(state)}; console errors ${errors.join(" | ")}`);
} finally {
  await context.close();
  rmSync(profile, { recursive: true, force: true });
}
process.exit(failed ? 1 : 0);
