// The explorer in headless Chromium: open the page, wait for the first full frame, wheel-zoom
// twice, and check that the URL changed, that the canvas is not blank, that the centre the page
// shows is the one the server rendered, that colours change without a render, that the Julia
// preview draws, that a pinch zooms, that "Save PNG" downloads a PNG, and that the page raised
// no error; then save a screenshot. Usage: node explorer.mjs URL SCREENSHOT.png
import { chromium } from "playwright-core";

const [url, shot] = process.argv.slice(2);
const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM || "/usr/bin/chromium",
  args: ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
    "--disable-quic", "--no-first-run", "--disable-component-update", "--disable-sync"],
});
const fail = (why) => { console.error("FAIL: " + why); process.exitCode = 1; };
try {
  const page = await browser.newPage({ viewport: { width: 960, height: 600 } });
  const errors = [];
  page.on("pageerror", (e) => errors.push(String(e)));
  page.on("console", (m) => { if (m.type() === "error") errors.push(m.text()); });
  const settled = () => page.waitForFunction(() => {
    const d = document.body.dataset;
    return d.seq !== undefined && d.done === d.seq;
  }, null, { timeout: 60000 });
  // The classical set about its neck at -0.75, zoomed at the centre: the boundary stays in view.
  await page.goto(url + "#scheme=picard&alpha=1&beta=1&center=-0.75&radius=1.5&max_iter=400");
  await settled();
  const before = await page.evaluate(() => location.hash);
  const box = await page.locator("#canvas").boundingBox();
  await page.mouse.move(box.x + box.width / 2, box.y + box.height / 2);
  for (let i = 0; i < 2; i++) {
    await page.mouse.wheel(0, -120);
    await settled();
  }
  const after = await page.evaluate(() => location.hash);
  if (after === before) fail("the URL did not change: " + after);
  if (!after.includes("radius=0.375")) fail("two zooms in should halve the radius twice: " + after);
  const colours = await page.evaluate(() => {
    const c = document.getElementById("canvas");
    const d = c.getContext("2d").getImageData(0, 0, c.width, c.height).data;
    const seen = new Set();
    for (let i = 0; i < d.length; i += 4 * 97) seen.add((d[i] << 16) | (d[i + 1] << 8) | d[i + 2]);
    return seen.size;
  });
  if (colours < 8) fail("the canvas looks blank: " + colours + " colours");
  const shown = await page.locator("#center").inputValue();
  const served = await page.evaluate(() => document.body.dataset.serverCenter);
  if (shown !== served) fail("the page shows centre " + shown + ", the server rendered " + served);
  // Colours change in the page alone: a custom gradient recolours without a new request.
  const sample = () => page.evaluate(() => {
    const d = document.getElementById("canvas").getContext("2d").getImageData(10, 10, 1, 1).data;
    return [d[0], d[1], d[2]].join(",");
  });
  const seqBefore = await page.evaluate(() => document.body.dataset.seq);
  const colourBefore = await sample();
  await page.selectOption("#palette", "custom");
  await page.fill("#gradient", "#ff0000,#00ff00,#0000ff");
  await page.locator("#gradient").dispatchEvent("change");
  const colourAfter = await sample();
  if (colourAfter === colourBefore) fail("the custom gradient did not recolour: " + colourAfter);
  if (await page.evaluate(() => document.body.dataset.seq) !== seqBefore) fail("changing colours re-rendered");
  // Shading by the streamed distance estimates: the whole canvas changes, still without a request.
  const canvasBytes = () => page.evaluate(() => {
    const c = document.getElementById("canvas");
    const d = c.getContext("2d").getImageData(0, 0, c.width, c.height).data;
    let h = 0;
    for (let i = 0; i < d.length; i += 4) h = (h * 31 + d[i] + 7 * d[i + 1] + 13 * d[i + 2]) >>> 0;
    return h;
  });
  const flat = await canvasBytes();
  await page.selectOption("#colour", "slope");
  if (await canvasBytes() === flat) fail("slope shading did not change the canvas");
  if (await page.evaluate(() => document.body.dataset.seq) !== seqBefore) fail("changing the shading re-rendered");
  if (!(await page.locator("#cli").inputValue()).includes("--colour slope")) fail("the CLI command lacks --colour slope");
  // The Julia preview follows the cursor over the Mandelbrot plane.
  await page.mouse.move(box.x + box.width * 0.4, box.y + box.height * 0.3);
  await page.waitForFunction(() => document.getElementById("jc").textContent.startsWith("c = "), null, { timeout: 30000 });
  await page.waitForFunction(() => {
    const c = document.getElementById("jpreview");
    const d = c.getContext("2d").getImageData(0, 0, c.width, c.height).data;
    const seen = new Set();
    for (let i = 0; i < d.length; i += 4 * 13) seen.add((d[i] << 16) | (d[i + 1] << 8) | d[i + 2]);
    return seen.size >= 8;
  }, null, { timeout: 30000 }).catch(() => fail("the Julia preview stayed blank"));
  // Two fingers pinching apart zoom in about their midpoint: the radius halves.
  await page.evaluate(() => {
    const v = document.getElementById("view"), r = v.getBoundingClientRect();
    const t = (id, x, y) => new Touch({ identifier: id, target: v, clientX: r.left + x, clientY: r.top + y });
    const fire = (type, touches) => v.dispatchEvent(new TouchEvent(type,
      { touches, targetTouches: touches, changedTouches: touches, bubbles: true, cancelable: true }));
    fire("touchstart", [t(1, 300, 250), t(2, 400, 250)]);
    fire("touchmove", [t(1, 250, 250), t(2, 450, 250)]);
    fire("touchend", []);
  });
  await settled();
  const pinched = await page.evaluate(() => location.hash);
  if (!pinched.includes("radius=0.1875")) fail("a pinch to twice the span should halve the radius: " + pinched);
  // "Save PNG" renders on the server, with a progress bar, and downloads a PNG.
  await page.selectOption("#palette", "classic");
  await page.locator("#palette").dispatchEvent("change");
  await page.fill("#savesize", "320x200");
  const download = page.waitForEvent("download", { timeout: 60000 });
  await page.click("#save");
  const file = await (await download).path();
  const { readFileSync } = await import("node:fs");
  const png = readFileSync(file);
  if (png.subarray(1, 4).toString() !== "PNG") fail("the saved file is not a PNG");
  if (errors.length) fail("page errors: " + errors.join("; "));
  await page.screenshot({ path: shot });
  console.log(JSON.stringify({ before, after, colours, centre: shown }));
} finally {
  await browser.close();
}
