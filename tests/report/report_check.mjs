// A reproduce folder's report.html in headless Chromium: it opens from
// file:// with no console error, shows Table 1, and for every test set of
// its selector plays VIEWS clips (every controller x dataset) with skeletons
// on the canvas; a screenshot per test set goes to SHOTS/report_SET.png.
// Used by the tiny reproduce test (tests/cli/test_cli.cpp) and by hand on a
// real run. Usage: node report_check.mjs REPORT.html VIEWS SHOTS CHROMIUM NODE_MODULES
import path from 'node:path';
import {checker, launchBrowser, openPlayer} from './browser_common.mjs';

const [report, views, shots, chromium, modules] = process.argv.slice(2);
const c = checker();
const browser = await launchBrowser(chromium, modules);
try {
  const {page, errors} = await openPlayer(browser, report);
  c.check(await page.evaluate(() => !!document.querySelector('#table1 table')), 'Table 1 is on the page');
  c.check(await page.$('.trajaug-error') === null, 'no visible error');
  const sets = await page.evaluate(() => [...document.querySelectorAll('#trajaug-group option')].map(o => o.value));
  c.check(sets.length > 0, `test sets in the selector (${sets.join(', ')})`);
  for (const set of sets) {
    const shown = await page.evaluate(async set => {
      const select = document.getElementById('trajaug-group');
      select.value = set;
      select.dispatchEvent(new Event('change'));
      const until = performance.now() + 20000;  // decoding the clips is asynchronous
      while (trajaugPlayer.views.length === 0 || trajaugPlayer.views[0].clip.group !== set) {
        if (performance.now() > until) break;
        await new Promise(r => setTimeout(r, 50));
      }
      trajaugPlayer.setFrame(120);
      await new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)));
      return {views: trajaugPlayer.views.length, group: trajaugPlayer.views.length ? trajaugPlayer.views[0].clip.group : '',
              bones: window.bonePixels().count};
    }, set);
    c.check(shown.group === set && shown.views === Number(views), `${set}: ${shown.views} clips play (expected ${views})`);
    c.check(shown.bones > 100, `${set}: the canvas shows skeletons (${shown.bones} bone pixels)`);
    await page.screenshot({path: path.join(shots, `report_${set}.png`), fullPage: true});
  }
  c.check(errors.length === 0, `no console errors (${errors.join(' | ')})`);
} finally {
  await browser.close();
}
console.log(c.failures ? `${c.failures} check(s) failed` : 'all checks passed');
process.exit(c.failures ? 1 : 0);
