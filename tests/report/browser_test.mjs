// The player in headless Chromium (run by tests/report/browser_test.sh):
// the page WORK/page/index.html opens from file:// with no console error, its
// canvas shows skeletons (bone-coloured pixels), the skeletons' pixels differ
// between two frames, the scrubber, the step button and play move the frame;
// a copy whose clip is corrupted shows a visible error naming the CRC while
// the intact clip still plays. Screenshots go to WORK/*.png.
// Usage: node browser_test.mjs WORK CHROMIUM NODE_MODULES
import fs from 'node:fs';
import path from 'node:path';
import {checker, launchBrowser, openPlayer} from './browser_common.mjs';

const [work, chromium, modules] = process.argv.slice(2);
const c = checker();
const check = c.check;
const browser = await launchBrowser(chromium, modules);
try {
  const {page, errors} = await openPlayer(browser, path.join(work, 'page/index.html'));
  check(errors.length === 0, `no console errors (${errors.join(' | ')})`);
  const views = await page.evaluate(() => trajaugPlayer.views.length);
  check(views === 2, `two clips side by side (${views})`);
  check(await page.$('.trajaug-error') === null, 'no visible error');

  const frames = await page.evaluate(() => Number(document.getElementById('trajaug-scrub').max) + 1);
  const target = Math.min(250, frames - 1);
  const result = await page.evaluate(async target => {
    const bones = window.bonePixels;
    trajaugPlayer.setFrame(0);
    const a = bones();
    const scrub = document.getElementById('trajaug-scrub');
    scrub.value = target;
    scrub.dispatchEvent(new Event('input'));
    await new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)));
    const b = bones();
    let diff = 0;
    for (let i = 0; i < a.mask.length; i++) diff += a.mask[i] !== b.mask[i];
    return {a: a.count, b: b.count, diff, frame: trajaugPlayer.frame, label: document.getElementById('trajaug-frame').textContent};
  }, target);
  check(result.a > 100, `the canvas shows skeletons at frame 0 (${result.a} bone pixels)`);
  check(result.b > 100, `and at frame ${target} (${result.b} bone pixels)`);
  check(result.diff > 50, `the skeletons' pixels differ between frames 0 and ${target} (${result.diff} pixels)`);
  check(result.frame === target && result.label.startsWith(`frame ${target} `), `the scrubber moved to frame ${target} (${result.frame}, '${result.label}')`);
  await page.screenshot({path: path.join(work, `player_frame${target}.png`), fullPage: true});

  await page.click('button[title^="next frame"]');
  check(await page.evaluate(() => trajaugPlayer.frame) === target + 1, 'the step button moves one frame on');
  await page.click('#trajaug-play');
  await new Promise(r => setTimeout(r, 700));
  const playing = await page.evaluate(() => [trajaugPlayer.playing, trajaugPlayer.frame]);
  await page.click('#trajaug-play');
  check(playing[0] && playing[1] > target + 1, `play advances the frame (${playing[1]})`);
  check(errors.length === 0, `still no console errors (${errors.join(' | ')})`);
  await page.evaluate(() => trajaugPlayer.setFrame(0));
  await page.screenshot({path: path.join(work, 'player_frame0.png'), fullPage: true});
  await page.close();

  // A corrupted copy: one base64 character of the first clip changed.
  const bad = path.join(work, 'page_corrupt');
  fs.cpSync(path.join(work, 'page'), bad, {recursive: true});
  const clip = path.join(bad, 'clips/00.clip.js');
  const text = fs.readFileSync(clip, 'utf8');
  const at = text.indexOf('push("') + 400;
  fs.writeFileSync(clip, text.slice(0, at) + (text[at] === 'A' ? 'B' : 'A') + text.slice(at + 1));
  const corrupt = await openPlayer(browser, path.join(bad, 'index.html'));
  const shown = await corrupt.page.evaluate(() => [...document.querySelectorAll('.trajaug-error')].map(e => e.textContent).join(' | '));
  check(/clips\/00\.clip\.js refused: CRC-32 mismatch/.test(shown), `the corrupted clip is refused visibly ('${shown}')`);
  check(await corrupt.page.evaluate(() => trajaugPlayer.views.length) === 1, 'the intact clip still plays');
  await corrupt.page.screenshot({path: path.join(work, 'player_corrupt.png'), fullPage: true});
} finally {
  await browser.close();
}
console.log(c.failures ? `${c.failures} check(s) failed` : 'all checks passed');
process.exit(c.failures ? 1 : 0);
