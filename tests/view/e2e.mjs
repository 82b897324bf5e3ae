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
  await page.waitForFunction(() => window.view && view.exact && !view.inflight && !view.pending, null, { timeout: 20000 });
}
async function pixels() {
  return page.evaluate(() => {
    const c = document.getElementById("img");
    const d = c.getContext("2d").getImageData(0, 0, c.width, c.height).data;
    const rgb = new Uint8Array(d.length / 4 * 3);
    for (let i = 0, j = 0; i < d.length; i += 4, j += 3) { rgb[j] = d[i]; rgb[j + 1] = d[i + 1]; rgb[j + 2] = d[i + 2]; }
    let s = "";
    for (let i = 0; i < rgb.length; i += 0x8000) s += String.fromCharCode.apply(null, rgb.subarray(i, i + 0x8000));
    return { width: c.width, height: c.height, b64: btoa(s) };
  });
}
function dump(name, px, params) {
  fs.writeFileSync(path.join(out, `${name}.rgb`), Buffer.from(px.b64, "base64"));
  fs.writeFileSync(path.join(out, `${name}.json`), JSON.stringify({ width: px.width, height: px.height, params }, null, 1));
}

// Input → repaint: set the slider, fire `input` as a drag does, and take (in the page) the
// time until the first frame carrying this value is painted (the preview on a large image,
// else the exact frame) and until the exact full-resolution frame is.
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
        const mine = view.paints.filter((p) => p.input >= t && p.params.aperture === v);
        const exact = mine.find((p) => p.full);
        if (exact && view.exact && !view.inflight) {
          const p = mine[0];
          return { input_to_paint_ms: p.painted - t, first_kind: p.kind, input_to_exact_ms: exact.painted - t,
                   server_ms: p.server_ms, request_ms: p.painted - p.sent, received_ms: p.received - p.sent,
                   tonemap_ms: p.tonemap_ms, encode_ms: p.encode_ms, headers_ms: p.headers_ms, body_ms: p.body_ms,
                   convert_ms: p.convert_ms, put_ms: p.put_ms, to_paint_ms: p.to_paint_ms,
                   exact_server_ms: exact.server_ms };
        }
      }
    }, v);
    samples.push(r);
  }
  const med = (k) => { const a = samples.map((s) => s[k]).sort((x, y) => x - y); return a[Math.floor(a.length / 2)]; };
  const max = (k) => Math.max(...samples.map((s) => s[k]));
  return {
    samples: samples.length, first_kinds: [...new Set(samples.map((s) => s.first_kind))],
    median_input_to_paint_ms: med("input_to_paint_ms"), max_input_to_paint_ms: max("input_to_paint_ms"),
    median_input_to_exact_ms: med("input_to_exact_ms"), max_input_to_exact_ms: max("input_to_exact_ms"),
    median_server_map_ms: med("server_ms"), median_exact_server_map_ms: med("exact_server_ms"),
    median_request_to_paint_ms: med("request_ms"), median_request_to_decoded_ms: med("received_ms"),
    breakdown_median_ms: Object.fromEntries(["tonemap_ms", "encode_ms", "headers_ms", "body_ms",
      "convert_ms", "put_ms", "to_paint_ms"].map((k) => [k, med(k)])),
  };
}

// A drag: `input` events every 16 ms (a 60 Hz pointer) for `ms`, the aperture sweeping by
// 0.1 steps. For each event, the time until a frame of that value or a later one is painted.
async function drag(ms) {
  return page.evaluate(async (ms) => {
    const s = document.getElementById("aperture");
    const inputs = [];
    const t0 = performance.now();
    for (let i = 0; performance.now() - t0 < ms; i++) {
      s.value = String(Math.round(10 * (-2 + (i % 40) * 0.1)) / 10);
      const t = performance.now();
      s.dispatchEvent(new Event("input", { bubbles: true }));
      inputs.push(t);
      await new Promise((res) => setTimeout(res, Math.max(0, 16 - (performance.now() - t))));
    }
    while (!(view.exact && !view.inflight)) await new Promise((res) => setTimeout(res, 5));
    const lat = inputs.map((t) => {
      const p = view.paints.find((p) => p.input >= t);
      return p.painted - t;
    }).sort((a, b) => a - b);
    return { events: lat.length, median_ms: lat[Math.floor(lat.length / 2)], max_ms: lat[lat.length - 1],
             frames: view.paints.filter((p) => p.input >= t0).length };
  }, ms);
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
    const l = await latency(30);
    l.drag = await drag(2000);
    // The exact frame after the moves and the drag, for the caller to compare with the CLI.
    await idle();
    const px = await pixels();
    dump("big_final", px, await page.evaluate(() => view.params));
    l.width = px.width; l.height = px.height;
    l.settle_ms = await page.evaluate(() => view.settleMs);
    fs.writeFileSync(path.join(out, "latency.json"), JSON.stringify(l, null, 1));
    console.log(`view e2e: ${px.width}×${px.height} px, ${l.samples} single moves: input → first repaint (${l.first_kinds}) ` +
      `median ${l.median_input_to_paint_ms.toFixed(1)} ms, max ${l.max_input_to_paint_ms.toFixed(1)} ms; ` +
      `input → exact frame median ${l.median_input_to_exact_ms.toFixed(1)} ms, max ${l.max_input_to_exact_ms.toFixed(1)} ms ` +
      `(includes the ${l.settle_ms} ms settle wait); server mapping median ${l.median_server_map_ms.toFixed(1)} ms (first frame), ` +
      `${l.median_exact_server_map_ms.toFixed(1)} ms (exact frame)`);
    console.log(`view e2e: drag (60 Hz input events for 2 s, ${l.drag.events} events, ${l.drag.frames} frames painted): ` +
      `input → repaint of that value or a later one median ${l.drag.median_ms.toFixed(1)} ms, max ${l.drag.max_ms.toFixed(1)} ms`);
    console.log(`view e2e: breakdown medians (ms): ${JSON.stringify(l.breakdown_median_ms)}`);
  } else {
    if ((await page.inputValue("#op")) !== "interactive") fail("default operator is not interactive");
    dump("frame0", await pixels(), await page.evaluate(() => view.params));
    // Move the aperture slider as a user does: focus it and press → five times (+0.5 steps).
    await page.focus("#aperture");
    for (let i = 0; i < 5; i++) await page.keyboard.press("ArrowRight");
    await page.waitForFunction(() => view.exact && view.params.aperture === 0.5 && !view.inflight && !view.pending, null, { timeout: 20000 });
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
