// What the browser tests share: loading puppeteer-core from third_party/node,
// starting headless Chromium with software WebGL, opening a player page and
// collecting its errors, and counting the canvas's bone-coloured pixels.
import path from 'node:path';
import {pathToFileURL} from 'node:url';

export async function launchBrowser(chromium, modules) {
  const {default: puppeteer} = await import(pathToFileURL(path.join(modules, 'puppeteer-core/lib/esm/puppeteer/puppeteer-core.js')).href);
  return puppeteer.launch({executablePath: chromium, headless: true,
    args: ['--no-sandbox', '--enable-unsafe-swiftshader', '--use-angle=swiftshader']});
}

// In the page: bone-coloured pixels of the first canvas (light grey, as the
// bones and joints are drawn; the grid, path, arrow and backgrounds are not).
export function bonePixels() {
  const c = document.querySelector('.stage canvas');
  const ctx = Object.assign(document.createElement('canvas'), {width: c.width, height: c.height}).getContext('2d');
  ctx.drawImage(c, 0, 0);
  const d = ctx.getImageData(0, 0, c.width, c.height).data;
  const mask = new Uint8Array(c.width * c.height);
  let count = 0;
  for (let i = 0; i < mask.length; i++) {
    const r = d[i * 4], g = d[i * 4 + 1], b = d[i * 4 + 2];
    if (r > 170 && g > 170 && b > 170 && Math.abs(r - b) < 30) { mask[i] = 1; count++; }
  }
  return {count, mask};
}

// Opens a page of the player from a file and waits until it has played its
// first clips (or failed); `errors` collects console errors, page errors and
// failed requests from then on.
export async function openPlayer(browser, file) {
  const page = await browser.newPage();
  await page.setViewport({width: 1200, height: 900});
  const errors = [];
  page.on('console', m => { if (m.type() === 'error') errors.push(m.text()); });
  page.on('pageerror', e => errors.push(e.message));
  page.on('requestfailed', r => errors.push(`request failed: ${r.url()}`));
  await page.goto(pathToFileURL(file).href);
  await page.waitForFunction(() => window.trajaugPlayer && (trajaugPlayer.ready || trajaugPlayer.errors.length), {timeout: 20000});
  await page.waitForFunction(() => trajaugPlayer.ready, {timeout: 20000});
  await page.addScriptTag({content: `window.bonePixels = ${bonePixels.toString()};`});
  return {page, errors};
}

export function checker() {
  const c = {failures: 0};
  c.check = (ok, what) => {
    console.log(`${ok ? 'ok  ' : 'FAIL'} ${what}`);
    if (!ok) c.failures++;
  };
  return c;
}
