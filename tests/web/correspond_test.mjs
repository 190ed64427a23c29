// End-to-end test of the page of `scanimate correspond`, through the real
// server and headless Chromium:
//
//   node tests/web/correspond_test.mjs --scanimate PATH --template DIR --scan FILE
//        --work DIR --web-root DIR --node-modules DIR [--chromium PATH]
//
// starts `PATH correspond ... --listen 127.0.0.1:0`, pairs three triangles by
// real mouse clicks, saves, checks WORK/c.json, reloads, checks the markers,
// the warnings, a screenshot (WORK/correspond.png) and the error banner,
// then serves a scan that does not read: the banner names it, and a reload
// after the file is fixed takes it.
// Exit status: 0 passed, 1 failed (one line says why), 77 skipped (no
// Chromium, no node_modules with playwright-core). Every wait is bounded;
// the whole run is cut at 150 s (CI runs it beside other tests on two
// cores, with Chromium rendering in software).

import { spawn } from 'node:child_process';
import fs from 'node:fs';
import { createRequire } from 'node:module';
import path from 'node:path';
import zlib from 'node:zlib';

const TOTAL_LIMIT_MS = 150_000;
const SKIP = 77;
const started = Date.now();

class Failure extends Error {}
const fail = (message) => {
  throw new Failure(message);
};
const log = (message) => console.log(`[${((Date.now() - started) / 1000).toFixed(1)} s] ${message}`);
let serverChild = null; // killed on every way out, the watchdog's too
const remaining = () => Math.max(1000, TOTAL_LIMIT_MS - (Date.now() - started));

function parseArguments(argv) {
  const options = { chromium: '/usr/bin/chromium' };
  const known = ['scanimate', 'template', 'scan', 'work', 'web-root', 'node-modules', 'chromium'];
  for (let i = 0; i < argv.length; i += 2) {
    const key = argv[i]?.replace(/^--/, '');
    if (!known.includes(key) || i + 1 >= argv.length) {
      console.error(
        `correspond_test: bad argument ${argv[i]}\nusage: node correspond_test.mjs --scanimate PATH --template DIR --scan FILE --work DIR --web-root DIR --node-modules DIR [--chromium PATH]`,
      );
      process.exit(2);
    }
    options[key] = argv[i + 1];
  }
  for (const key of known) {
    if (!options[key]) {
      console.error(`correspond_test: --${key} is missing`);
      process.exit(2);
    }
  }
  return options;
}

// Polls `probe` (async, returns a truthy value when done) every 100 ms until
// `timeoutMs`; fails with `what` when it never does.
async function waitFor(what, probe, timeoutMs = 30_000) {
  const deadline = Date.now() + Math.min(timeoutMs, remaining());
  let last;
  while (Date.now() < deadline) {
    try {
      const value = await probe();
      if (value) return value;
    } catch (error) {
      last = error;
    }
    await new Promise((resolve) => setTimeout(resolve, 100));
  }
  fail(`timed out waiting for ${what}${last ? ` (${last.message.split('\n')[0]})` : ''}`);
}

// Starts the server; resolves with its URL once it prints one.
function startServer(options, correspondences, output) {
  const args = [
    'correspond',
    '--template',
    options.template,
    '--scan',
    options.scan,
    '--correspondences',
    correspondences,
    '--listen',
    '127.0.0.1:0',
    '--web-root',
    options['web-root'],
  ];
  log(`starting ${options.scanimate} ${args.join(' ')}`);
  const child = spawn(options.scanimate, args, { stdio: ['ignore', 'pipe', 'pipe'] });
  serverChild = child;
  const url = new Promise((resolve, reject) => {
    const timer = setTimeout(
      () => reject(new Failure(`the server printed no http://127.0.0.1:PORT/ line in 45 s; it said:\n${output.text}`)),
      Math.min(45_000, remaining()),
    );
    const read = (chunk) => {
      output.text += chunk.toString();
      const match = output.text.match(/http:\/\/127\.0\.0\.1:(\d+)\//);
      if (match) {
        clearTimeout(timer);
        resolve(match[0]);
      }
    };
    child.stdout.on('data', read);
    child.stderr.on('data', read);
    child.on('error', (error) => reject(new Failure(`cannot start ${options.scanimate}: ${error.message}`)));
    child.on('exit', (code, signal) => {
      clearTimeout(timer);
      reject(new Failure(`the server exited (${signal ?? code}) before serving; it said:\n${output.text}`));
    });
  });
  return { child, url };
}

// Minimal PNG reader (8-bit RGB or RGBA, no interlace: what Chromium writes).
// Returns {width, height, channels, pixels: Buffer}.
function readPng(file) {
  const data = fs.readFileSync(file);
  let offset = 8;
  let width, height, colorType;
  const idat = [];
  while (offset < data.length) {
    const length = data.readUInt32BE(offset);
    const type = data.toString('ascii', offset + 4, offset + 8);
    const body = data.subarray(offset + 8, offset + 8 + length);
    if (type === 'IHDR') {
      width = body.readUInt32BE(0);
      height = body.readUInt32BE(4);
      if (body[8] !== 8 || body[12] !== 0) fail(`${file}: unexpected PNG layout`);
      colorType = body[9];
    } else if (type === 'IDAT') idat.push(body);
    offset += 12 + length;
  }
  const channels = colorType === 6 ? 4 : colorType === 2 ? 3 : fail(`${file}: PNG colour type ${colorType}`);
  const raw = zlib.inflateSync(Buffer.concat(idat));
  const stride = width * channels;
  const pixels = Buffer.alloc(height * stride);
  for (let y = 0; y < height; ++y) {
    const filter = raw[y * (stride + 1)];
    const line = raw.subarray(y * (stride + 1) + 1, (y + 1) * (stride + 1));
    for (let x = 0; x < stride; ++x) {
      const a = x >= channels ? pixels[y * stride + x - channels] : 0;
      const b = y > 0 ? pixels[(y - 1) * stride + x] : 0;
      const c = x >= channels && y > 0 ? pixels[(y - 1) * stride + x - channels] : 0;
      let predictor = 0;
      if (filter === 1) predictor = a;
      else if (filter === 2) predictor = b;
      else if (filter === 3) predictor = (a + b) >> 1;
      else if (filter === 4) {
        const p = a + b - c;
        const pa = Math.abs(p - a);
        const pb = Math.abs(p - b);
        const pc = Math.abs(p - c);
        predictor = pa <= pb && pa <= pc ? a : pb <= pc ? b : c;
      }
      pixels[y * stride + x] = (line[x] + predictor) & 0xff;
    }
  }
  return { width, height, channels, pixels };
}

async function run(options) {
  const require = createRequire(path.join(path.resolve(options['node-modules']), 'package.json'));
  const { chromium } = require(path.join(path.resolve(options['node-modules']), 'playwright-core'));
  fs.mkdirSync(options.work, { recursive: true });
  const correspondences = path.join(path.resolve(options.work), 'c.json');
  fs.rmSync(correspondences, { force: true });
  const output = { text: '' };
  const server = startServer(options, correspondences, output);
  let second = null; // the server on a broken scan
  let browser = null;
  const userData = fs.mkdtempSync(path.join(path.resolve(options.work), 'chromium-'));
  try {
    const url = await server.url;
    log(`server at ${url}`);
    browser = await chromium.launchPersistentContext(userData, {
      executablePath: options.chromium,
      headless: true,
      viewport: { width: 1400, height: 860 },
      timeout: Math.min(60_000, remaining()),
      args: [
        '--headless',
        '--no-sandbox',
        '--disable-gpu',
        '--disable-quic',
        '--no-first-run',
        '--disable-background-networking',
        '--disable-component-update',
        '--disable-sync',
        '--use-angle=swiftshader',
        '--enable-unsafe-swiftshader',
      ],
    });
    browser.setDefaultTimeout(30_000);
    const page = browser.pages()[0] ?? (await browser.newPage());
    const pageErrors = [];
    page.on('pageerror', (error) => pageErrors.push(error.message));
    page.on('console', (message) => {
      // The error answers this test provokes are logged by Chromium too.
      if (message.type() === 'error' && !message.text().startsWith('Failed to load resource'))
        pageErrors.push(message.text());
    });

    const openPage = async () => {
      const response = await page.goto(url, { timeout: Math.min(45_000, remaining()) });
      const pageText = async () => (await page.evaluate(() => document.body?.innerText ?? '')).slice(0, 300);
      if (!response.ok()) fail(`GET ${url} answered ${response.status()}: ${await pageText()}`);
      const hooked = await waitFor('window.scanimate', () => page.evaluate(() => !!window.scanimate), 30_000).catch(
        () => false,
      );
      if (!hooked) fail(`the page at ${url} has no window.scanimate (no app.js?); it shows: ${await pageText()}`);
      const ready = await readiness(page);
      if (ready !== 'ready') fail(`the page is not ready: ${ready}; banner: ${await bannerText(page)}`);
    };

    await openPage();
    log('page ready');
    const session = await page.evaluate(() => fetch('/api/session').then((r) => r.json()));
    const labels = await page.evaluate(() => fetch('/api/template/labels').then((r) => r.json()));

    // Three pairs: a template triangle of a segment not used yet and a scan
    // triangle, each found just before its click among those a click would
    // pick now (facing the camera, in view, not under a marker).
    const pickTemplate = (usedSegments) =>
      page.evaluate(
        ([triangleBone, used]) => {
          const stride = Math.max(1, Math.floor(triangleBone.length / 500));
          for (let offset = 0; offset < stride; offset += Math.max(1, Math.floor(stride / 4))) {
            for (let t = offset; t < triangleBone.length; t += stride) {
              if (used.includes(triangleBone[t])) continue;
              const at = window.scanimate.screenOf('template', t);
              if (at) return { triangle: t, ...at };
            }
          }
          return null;
        },
        [labels.triangle_bone, usedSegments],
      );
    const pickScan = (k) =>
      page.evaluate(
        ([count, k]) => {
          // Spread over the scan: each pair starts a third further on.
          const stride = Math.max(1, Math.floor(count / 500));
          for (let step = 0; step < 500; ++step) {
            const t = (Math.floor(((k + 1) * count) / 4) + step * stride) % count;
            const at = window.scanimate.screenOf('scan', t);
            if (at) return { triangle: t, ...at };
          }
          return null;
        },
        [session.scan.triangles, k],
      );
    const clicked = [];
    for (let k = 0; k < 3; ++k) {
      const template = await pickTemplate(clicked.map((pair) => labels.triangle_bone[pair.template]));
      if (!template) fail(`no template triangle of a new segment faces the camera (pair ${k + 1})`);
      await page.mouse.click(template.x, template.y);
      const scan = await pickScan(k);
      if (!scan) fail(`no scan triangle faces the camera (pair ${k + 1})`);
      await page.mouse.click(scan.x, scan.y);
      clicked.push({ template: template.triangle, target: scan.triangle });
      await waitFor(
        `pair ${k + 1} to be added`,
        () => page.evaluate((n) => window.scanimate.pairs().pairs.length === n, k + 1),
        5000,
      );
    }
    const made = await page.evaluate(() => window.scanimate.pairs());
    for (let k = 0; k < 3; ++k) {
      const pair = made.pairs[k];
      if (pair.template !== clicked[k].template || pair.target !== clicked[k].target) {
        fail(`pair ${k} is ${JSON.stringify(pair)}, clicked ${JSON.stringify(clicked[k])}`);
      }
      const segment = labels.bones[labels.triangle_bone[pair.template]];
      if (!pair.name.startsWith(segment)) fail(`pair ${k} is named "${pair.name}", not after its segment ${segment}`);
    }
    log(`paired ${made.pairs.map((p) => `${p.template}↔${p.target} "${p.name}"`).join(', ')}`);

    await page.getByTestId('save').click();
    const saved = await waitFor(`${correspondences} to hold 3 pairs`, () => {
      const json = JSON.parse(fs.readFileSync(correspondences, 'utf8'));
      return json.pairs?.length === 3 ? json : null;
    });
    for (let k = 0; k < 3; ++k) {
      if (saved.pairs[k].template !== made.pairs[k].template || saved.pairs[k].target !== made.pairs[k].target) {
        fail(
          `${correspondences}: pairs[${k}] is ${JSON.stringify(saved.pairs[k])}, expected ${JSON.stringify(made.pairs[k])}`,
        );
      }
    }
    log('saved');

    await openPage();
    await waitFor(
      'three markers listed after the reload',
      async () => (await page.getByTestId('marker-row').count()) === 3,
    );
    const names = await page.getByTestId('marker-name').evaluateAll((inputs) => inputs.map((input) => input.value));
    for (const pair of made.pairs) {
      if (!names.includes(pair.name))
        fail(`after the reload the list has ${JSON.stringify(names)}, not "${pair.name}"`);
    }
    log(`listed again: ${names.join(', ')}`);

    const warnings = await waitFor('warnings from /api/check', async () => {
      const list = await page.evaluate(() => window.scanimate.warnings());
      const shown = await page.getByTestId('warning').count();
      return list.length > 0 && shown === list.length ? list : null;
    });
    if (!warnings.some((warning) => warning.kind === 'few_markers')) {
      fail(`no few_markers warning among ${warnings.map((w) => w.kind).join(', ')}`);
    }
    log(`${warnings.length} warnings shown`);

    // Screenshot: not blank, and the three markers' colours are there.
    const screenshot = path.join(path.resolve(options.work), 'correspond.png');
    await page.screenshot({ path: screenshot });
    const image = readPng(screenshot);
    const colours = new Set();
    const { pixels, channels } = image;
    for (let i = 0; i < pixels.length; i += channels)
      colours.add((pixels[i] << 16) | (pixels[i + 1] << 8) | pixels[i + 2]);
    if (colours.size < 500) fail(`${screenshot} looks blank: ${colours.size} distinct colours`);
    for (let k = 0; k < 3; ++k) {
      const hex = await page.evaluate((i) => window.scanimate.markerColor(i), k);
      const r = parseInt(hex.slice(1, 3), 16);
      const g = parseInt(hex.slice(3, 5), 16);
      const b = parseInt(hex.slice(5, 7), 16);
      let count = 0;
      for (let i = 0; i < pixels.length; i += channels) {
        if (Math.abs(pixels[i] - r) + Math.abs(pixels[i + 1] - g) + Math.abs(pixels[i + 2] - b) <= 24) ++count;
      }
      if (count < 12)
        fail(`${screenshot}: marker ${k} (${hex}) covers ${count} pixels, expected both views to show it`);
    }
    log(`screenshot ${screenshot}: ${colours.size} colours, markers visible`);

    // A malformed body through the page's own client: the banner shows the server's message.
    const malformed = '{"version": 2, "pairs": [';
    const answer = await page.evaluate(
      (body) => window.scanimate.request('POST', '/api/correspondences', body),
      malformed,
    );
    if (answer.ok) fail('POST /api/correspondences accepted a malformed body');
    if (answer.status !== 400) fail(`POST /api/correspondences answered ${answer.status} to a malformed body, not 400`);
    const direct = await page.evaluate(
      (body) => fetch('/api/correspondences', { method: 'POST', body }).then((r) => r.json()),
      malformed,
    );
    if (typeof direct.error !== 'string' || !direct.error)
      fail(`the 400 answer has no "error": ${JSON.stringify(direct)}`);
    await waitFor(
      `the error banner to show "${direct.error}"`,
      async () =>
        (await page.getByTestId('error-banner').isVisible()) && (await bannerText(page)).includes(direct.error),
      5000,
    );
    log(`banner: ${await bannerText(page)}`);
    if (JSON.parse(fs.readFileSync(correspondences, 'utf8')).pairs.length !== 3)
      fail(`${correspondences} changed after the malformed save`);

    // A broken local file: the banner names it.
    await page.getByTestId('error-dismiss').click();
    await page.getByTestId('open-file').setInputFiles({
      name: 'broken.json',
      mimeType: 'application/json',
      buffer: Buffer.from('{"version": 2, "pairs": [{"template": 1,'),
    });
    await waitFor(
      'the error banner to name broken.json',
      async () =>
        (await page.getByTestId('error-banner').isVisible()) && (await bannerText(page)).includes('broken.json'),
      5000,
    );
    if ((await page.getByTestId('marker-row').count()) !== 3) fail('a broken file changed the markers');
    log(`banner: ${await bannerText(page)}`);

    // A scan that does not read: the server stays up, the page's banner
    // names the file and what is wrong, and a reload takes the fixed file.
    const brokenScan = path.join(path.resolve(options.work), 'broken-scan.ply');
    fs.writeFileSync(brokenScan, 'ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nend_header\n0\n');
    second = startServer(
      { ...options, scan: brokenScan },
      path.join(path.resolve(options.work), 'c2.json'),
      { text: '' },
    );
    const brokenUrl = await second.url;
    await page.goto(brokenUrl, { timeout: Math.min(45_000, remaining()) });
    await waitFor('window.scanimate', () => page.evaluate(() => !!window.scanimate), 30_000);
    const brokenReady = await readiness(page);
    if (brokenReady === 'ready') fail(`the page loaded a scan that does not read (${brokenScan})`);
    await waitFor(
      'the error banner to name broken-scan.ply',
      async () =>
        (await page.getByTestId('error-banner').isVisible()) && (await bannerText(page)).includes('broken-scan.ply'),
      5000,
    );
    log(`banner: ${await bannerText(page)}`);
    fs.copyFileSync(options.scan, brokenScan);
    await page.reload({ timeout: Math.min(45_000, remaining()) });
    await waitFor('window.scanimate', () => page.evaluate(() => !!window.scanimate), 30_000);
    const fixedReady = await readiness(page);
    if (fixedReady !== 'ready') fail(`the page did not take the fixed scan on reload: ${fixedReady}`);
    log('the fixed scan was taken on reload');

    if (pageErrors.length > 0) fail(`the page logged errors: ${pageErrors.join(' | ')}`);
  } finally {
    if (browser) await browser.close().catch(() => {});
    server.child.kill('SIGTERM');
    second?.child.kill('SIGTERM');
    fs.rmSync(userData, { recursive: true, force: true });
  }
}

// What became of the page's load: 'ready', 'failed: REASON' or 'timed out'.
function readiness(page) {
  return page.evaluate(
    (ms) =>
      Promise.race([
        window.scanimate.ready.then(
          () => 'ready',
          (error) => `failed: ${error.message}`,
        ),
        new Promise((resolve) => setTimeout(() => resolve('timed out'), ms)),
      ]),
    Math.min(60_000, remaining()),
  );
}

async function bannerText(page) {
  const lines = await page
    .getByTestId('error-message')
    .allTextContents()
    .catch(() => []);
  return lines.join(' | ');
}

const options = parseArguments(process.argv.slice(2));
if (!fs.existsSync(options.chromium)) {
  console.log(`SKIP: no Chromium at ${options.chromium} (apt-get install chromium)`);
  process.exit(SKIP);
}
if (!fs.existsSync(path.join(options['node-modules'], 'playwright-core'))) {
  console.log(`SKIP: no playwright-core in ${options['node-modules']} (npm ci in web/correspond's build folder)`);
  process.exit(SKIP);
}
const watchdog = setTimeout(() => {
  console.log(`FAIL: the test took over ${TOTAL_LIMIT_MS / 1000} s`);
  serverChild?.kill('SIGKILL');
  process.exit(1);
}, TOTAL_LIMIT_MS);
try {
  await run(options);
  clearTimeout(watchdog);
  console.log(
    'PASS: correspond page: paired 3 triangles by clicks, saved, reloaded, warnings, screenshot, error banner, a bad scan named and taken once fixed',
  );
  process.exit(0);
} catch (error) {
  clearTimeout(watchdog);
  console.log(`FAIL: ${error instanceof Failure ? error.message : error.stack}`);
  process.exit(1);
}
