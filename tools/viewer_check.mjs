// Drives the flood viewer in Debian's headless Chromium (playwright-core, tools/node) and
// prints one JSON line: console errors, water pixels with the water hidden and on the frames
// asked for (inside and outside the water's projected bounding box), the frame rate of one
// pass over every frame, and the bytes each frame loads. tests/viewer.rs judges it.
// Usage: node viewer_check.mjs URL SCREENSHOT.png FRAME_INDEX...
import { createRequire } from 'node:module';

const require = createRequire(new URL('./node/', import.meta.url));
const { chromium } = require('playwright-core');
const [url, screenshot, ...indices] = process.argv.slice(2);

const browser = await chromium.launch({
  executablePath: '/usr/bin/chromium',
  args: ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
    '--disable-background-networking', '--disable-component-update', '--disable-sync',
    '--use-angle=swiftshader', '--enable-unsafe-swiftshader'],
});
const page = await browser.newPage({ viewport: { width: 960, height: 540 } });
const errors = [];
page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
page.on('pageerror', (e) => errors.push(String(e)));
const sizes = [];
page.on('response', async (r) => {
  if (r.url().endsWith('.glb')) sizes.push((await r.body()).length);
});
// Not until `load`: from disk, the frames' script tags added in the background would hold it.
await page.goto(url, { waitUntil: 'domcontentloaded' });
await page.waitForFunction(() => window.viewer && window.viewer.ready, null, { timeout: 60000 });

// Water-coloured pixels of the canvas (blue well above red and above green), inside `box` and
// outside it.
const count = (box) => page.evaluate((box) => {
  const gl = document.querySelector('canvas');
  const c = document.createElement('canvas');
  c.width = gl.width; c.height = gl.height;
  const ctx = c.getContext('2d');
  ctx.drawImage(gl, 0, 0);
  const data = ctx.getImageData(0, 0, c.width, c.height).data;
  const scale = c.width / window.innerWidth;
  let inside = 0, outside = 0;
  for (let y = 0; y < c.height; y++) for (let x = 0; x < c.width; x++) {
    const k = 4 * (y * c.width + x);
    const [r, g, b] = [data[k], data[k + 1], data[k + 2]];
    if (!(b > r + 40 && b > g + 10)) continue;
    const [sx, sy] = [x / scale, y / scale];
    if (box && sx >= box.x0 - 2 && sx <= box.x1 + 2 && sy >= box.y0 - 2 && sy <= box.y1 + 2) inside++;
    else outside++;
  }
  return { inside, outside };
}, box);

await page.evaluate(() => window.viewer.hideWater());
const hidden = await count(null);
const shown = [];
for (const index of indices.map(Number)) {
  const box = await page.evaluate((k) => window.viewer.show(k), index);
  shown.push({ index, box, pixels: await count(box) });
}
await page.screenshot({ path: screenshot });
const [fpsFirst, fpsCached] = await page.evaluate(() => window.viewer.benchmark());
const frames = await page.evaluate(() => window.viewer.frameCount);
console.log(JSON.stringify({ errors, hidden, shown, fps_first_pass: fpsFirst, fps_cached: fpsCached, frames, bytes: sizes }));
await browser.close();
