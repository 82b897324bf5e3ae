// Drives `tonemeter view` in headless Chromium. Checks are done by tests/view_e2e.rs on
// the files this script writes; this script only fails when the page does not behave.
//
//   node e2e.mjs e2e     BIN EXR OUTDIR   frames before/after an aperture move, Save, latency
//   node e2e.mjs latency BIN EXR OUTDIR   input → repaint latency only
//   node e2e.mjs shot    BIN EXR OUT.png  a screenshot of the page
import { chromium } from "playwright-core";
import { spawn } from "node:child_process";
import fs from "node:fs";
import os from "node:os";
import path from "node:path";

const [mode, bin, exr, out] = process.argv.slice(2);
if (!["e2e", "latency", "shot"].includes(mode) || !bin || !exr || !out) {
  console.error("usage: e2e.mjs e2e|latency|shot BIN EXR OUT");
  process.exit(2);
}
const fail = (msg) => { console.error(`view e2e: FAIL: ${msg}`); process.exit(1); };

function startServer() {
  const child = spawn(bin, ["view", exr, "--port", "0", ...(process.env.VIEW_TIMING ? ["--timing"] : [])], { stdio: ["ignore", "pipe", "inherit"] });
  return new Promise((resolve, reject) => {
    let buf = "";
    const timer = setTimeout(() => reject(new Error(`no URL from tonemeter view within 30 s: ${buf}`)), 30000);
    child.stdout.on("data", (d) => {
      buf += d;
      const m = buf.match(/serving (http:\/\/127\.0\.0\.1:\d+\/)/);
      if (m && timer) { clearTimeout(timer); resolve({ child, url: m[1] }); }
    });
    child.on("exit", (code) => reject(new Error(`tonemeter view exited with ${code}: ${buf}`)));
  });
}

const { child, url } = await startServer();
child.removeAllListeners("exit");
const profile = fs.mkdtempSync(path.join(os.tmpdir(), "tonemeter-view-chromium-"));
const ctx = await chromium.launchPersistentContext(profile, {
  executablePath: "/usr/bin/chromium",
  headless: true,
  args: ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync"],
  viewport: { width: 1280, height: 860 },
});
const page = ctx.pages()[0] ?? (await ctx.newPage());
page.on("pageerror", (e) => fail(`page error: ${e}`));
// The page must never reach anything but its own server (checked at the end; a passive
// listener, so it does not slow the requests being timed).
const foreign = [];
page.on("request", (r) => { if (!r.url().startsWith(url)) foreign.push(r.url()); });

async function idle() {
  await page.waitForFunction(() => window.view && view.frame > 0 && !view.inflight && !view.dirty, null, { timeout: 20000 });
}
async function pixels() {
  return page.evaluate(() => {
    const c = document.getElementById("img");
    const d = c.getContext("2d").getImageData(0, 0, c.width, c.height).data;
    const rgb = [];
    for (let i = 0; i < d.length; i += 4) rgb.push(d[i], d[i + 1], d[i + 2]);
    return { width: c.width, height: c.height, rgb };
  });
}
function dump(name, px, params) {
  fs.writeFileSync(path.join(out, `${name}.rgb`), Buffer.from(px.rgb));
  fs.writeFileSync(path.join(out, `${name}.json`), JSON.stringify({ width: px.width, height: px.height, params }, null, 1));
}

// Input → repaint: set the slider, fire `input` as a drag does, wait for the frame that
// carries this value to be painted (timestamps taken in the page).
async function latency(n) {
  const samples = [];
  for (let i = 0; i < n; i++) {
    const v = [-1.5, 0.5, -0.5, 1.5, 2.5, -2.5][i % 6];
    const r = await page.evaluate(async (v) => {
      const s = document.getElementById("aperture");
      s.value = String(v);
      const t = performance.now();
      s.dispatchEvent(new Event("input", { bubbles: true }));
      for (;;) {
        await new Promise((res) => setTimeout(res, 1));
        const p = view.paints[view.paints.length - 1];
        if (p && p.input >= t && p.params.aperture === v && !view.inflight)
          return { input_to_paint_ms: p.painted - t, server_ms: p.server_ms, request_ms: p.painted - p.sent,
                   received_ms: p.received - p.sent };
      }
    }, v);
    samples.push(r);
  }
  const med = (k) => { const a = samples.map((s) => s[k]).sort((x, y) => x - y); return a[Math.floor(a.length / 2)]; };
  const max = (k) => Math.max(...samples.map((s) => s[k]));
  return {
    samples: samples.length,
    median_input_to_paint_ms: med("input_to_paint_ms"), max_input_to_paint_ms: max("input_to_paint_ms"),
    median_server_map_ms: med("server_ms"), median_request_to_paint_ms: med("request_ms"),
    median_request_to_decoded_ms: med("received_ms"),
  };
}

try {
  await page.goto(url);
  await idle();
  if (mode === "shot") {
    await page.selectOption("#op", "interactive");
    await page.focus("#aperture");
    for (let i = 0; i < 5; i++) await page.keyboard.press("ArrowLeft");
    await idle();
    const box = await page.locator("#img").boundingBox();
    await page.mouse.move(box.x + box.width * 0.5, box.y + box.height * 0.4);
    await page.screenshot({ path: out });
    console.log(`view e2e: wrote screenshot ${out}`);
  } else if (mode === "latency") {
    const px = await pixels();
    const l = await latency(30);
    l.width = px.width; l.height = px.height;
    fs.writeFileSync(path.join(out, "latency.json"), JSON.stringify(l, null, 1));
    console.log(`view e2e: ${px.width}×${px.height} px: input → repaint median ${l.median_input_to_paint_ms.toFixed(1)} ms ` +
      `(max ${l.max_input_to_paint_ms.toFixed(1)} ms, ${l.samples} moves); server mapping median ${l.median_server_map_ms.toFixed(1)} ms; ` +
      `request → pixels drawn median ${l.median_request_to_decoded_ms.toFixed(1)} ms`);
  } else {
    if ((await page.inputValue("#op")) !== "interactive") fail("default operator is not interactive");
    dump("frame0", await pixels(), await page.evaluate(() => view.params));
    // Move the aperture slider as a user does: focus it and press → five times (+0.5 steps).
    await page.focus("#aperture");
    for (let i = 0; i < 5; i++) await page.keyboard.press("ArrowRight");
    await page.waitForFunction(() => view.params && view.params.aperture === 0.5 && !view.inflight && !view.dirty, null, { timeout: 20000 });
    dump("frame1", await pixels(), await page.evaluate(() => view.params));
    // The cursor readout.
    const box = await page.locator("#img").boundingBox();
    await page.mouse.move(box.x + 1, box.y + 1);
    const readout = await page.textContent("#readout");
    // Save.
    await page.fill("#save_name", "browser_view");
    await page.click("#save");
    await page.waitForFunction(() => view.saved, null, { timeout: 20000 });
    const saved = await page.evaluate(() => view.saved);
    const hist = await page.evaluate(() => ({ diffusors: view.info.diffusors.length, interval: view.interval }));
    fs.writeFileSync(path.join(out, "page.json"), JSON.stringify({ readout, saved, hist }, null, 1));
    const l = await latency(12);
    fs.writeFileSync(path.join(out, "latency.json"), JSON.stringify(l, null, 1));
    console.log(`view e2e: input → repaint median ${l.median_input_to_paint_ms.toFixed(1)} ms (max ${l.max_input_to_paint_ms.toFixed(1)} ms)`);
  }
  if (foreign.length) fail(`the page requested other URLs: ${foreign.join(", ")}`);
} finally {
  await ctx.close();
  child.kill();
  fs.rmSync(profile, { recursive: true, force: true });
}
