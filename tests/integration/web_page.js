// Drives the front end's web page (web/) in Debian's headless Chromium through puppeteer-core,
// for web_page_test.cpp:
//
//   node web_page.js submit BASE_URL TOKEN SCAN LANDMARKS.json OUT_DIR [SETTINGS_JSON]
//   node web_page.js view BASE_URL TOKEN JOB_ID OUT_DIR
//
// submit: chooses the subject as .obj and .drc (SCAN's folder) in the page, then SCAN (.ply)
// itself, places every joint centre of the vocabulary from LANDMARKS.json (the subject's true
// joints) by a real mouse click at each joint's projection in the page's front view (a ray
// landmark), and for the joints the page asks to see from the side a second click at the
// projection in that view, skips the rest, submits (dropping the upload's first PATCH,
// which the page must resume), follows the job's events to its end; then `view`.
// view: opens the job's view page and checks what it draws: the avatar's silhouette inside its
// projected bounds, the triangle count of each level (renderer.info), two walk frames that
// differ, the heat map; one artifact downloaded through its button (size and SHA-256 reported);
// screenshots into OUT_DIR. Prints one JSON object: what was measured,
// the page's console errors and warnings, failed requests. Exit 0 when it ran (the caller
// judges the figures), 2 when it could not.
'use strict';
const fs = require('fs');
const path = require('path');
const puppeteer = require('puppeteer-core');

const [mode, base, token, ...rest] = process.argv.slice(2);
const kTerminal = ['JOB_STATE_SUCCEEDED', 'JOB_STATE_FAILED', 'JOB_STATE_CANCELLED'];
// Every joint centre of the vocabulary (worker/geometry/model/LANDMARKS.md).
const kClicked = new Set(['l_shoulder', 'l_elbow', 'l_wrist', 'r_shoulder', 'r_elbow', 'r_wrist',
                          'l_hip', 'l_knee', 'l_ankle', 'r_hip', 'r_knee', 'r_ankle',
                          'humanoid_root', 'skullbase', 'vl1', 'l_sternoclavicular',
                          'r_sternoclavicular']);

async function newPage(browser, report) {
  const page = await browser.newPage();
  await page.setViewport({width: 1280, height: 860});
  // What the browser says of a request the test drops on purpose is expected, not an error.
  const dropped = (url) => report.dropped_patch && url === report.dropped_patch;
  page.on('console', (m) => {
    if (!['error', 'warn', 'warning'].includes(m.type())) return;
    (dropped(m.location().url) ? report.expected : report.console).push(`${m.type()}: ${m.text()}`);
  });
  page.on('pageerror', (e) => report.console.push(`uncaught: ${e.message}`));
  page.on('requestfailed', (r) => {
    (dropped(r.url()) ? report.expected : report.console).push(`request failed: ${r.url()}`);
  });
  page.on('response', (r) => {
    if (r.status() >= 400) report.console.push(`HTTP ${r.status()}: ${r.url()}`);
  });
  return page;
}

async function enterToken(page) {
  await page.type('#token', token);
  await page.keyboard.press('Tab');  // the field's change event
}

// The landmark the page offers now: {index, name, required} (index past the list at the end).
const offered = (page) => page.evaluate(() => {
  const s = window.scanrig.submit;
  const lm = document.querySelectorAll('#lm-list li')[s.current];
  return {index: s.current, name: lm ? lm.textContent : null,
          required: lm ? lm.classList.contains('required') : false};
});

// SCAN (a .ply) as an OBJ, written by three.js's OBJExporter, beside OUT_DIR's outputs.
async function objOf(ply, outDir) {
  const three = path.dirname(path.dirname(require.resolve('three')));
  const load = (p) => import(require('url').pathToFileURL(path.join(three, p)).href);
  const THREE = await load('build/three.module.js');
  const {PLYLoader} = await load('examples/jsm/loaders/PLYLoader.js');
  const {OBJExporter} = await load('examples/jsm/exporters/OBJExporter.js');
  const bytes = fs.readFileSync(ply);
  const geometry = new PLYLoader().parse(bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.length));
  const file = path.join(outDir, 'scan.obj');
  fs.writeFileSync(file, new OBJExporter().parse(new THREE.Mesh(geometry)));
  return file;
}

// Chooses `file` in the page; the status line it shows once read.
async function choose(page, file) {
  const input = await page.$('#scan-file');
  await input.uploadFile(file);
  await page.waitForFunction((name) => {
    const text = document.getElementById('scan-status').textContent;
    return text.startsWith(`${name}:`) || text.startsWith('cannot');
  }, {timeout: 60000}, path.basename(file));
  return page.$eval('#scan-status', (e) => e.textContent);
}

async function submit(browser, report, [scan, landmarksFile, outDir, settings = '']) {
  const truth = JSON.parse(fs.readFileSync(landmarksFile, 'utf8')).points;
  const page = await newPage(browser, report);
  await page.goto(`${base}/#submit`);
  await page.waitForFunction(() => window.scanrig && window.scanrig.submit);
  await enterToken(page);
  // The three formats the page reads: the subject as .obj and .drc, then the .ply it submits.
  report.formats = {obj: await choose(page, await objOf(scan, outDir)),
                    drc: await choose(page, path.join(path.dirname(scan), 'scan.drc'))};
  report.scan_status = await choose(page, scan);
  const clicked = [], missed = [], sideViews = [];
  for (let guard = 0; guard < 100; ++guard) {
    const lm = await offered(page);
    if (!lm.name) break;
    const p = truth[lm.name];
    if (p && kClicked.has(lm.name)) {
      // Where the true point is drawn, in page pixels, in the view the page shows: the front,
      // then the side for a joint it asks to see from there.
      let placed = false;
      for (let view = 0; view < 2 && !placed; ++view) {
        const [x, y] = await page.evaluate((q) => {
          const view = window.scanrig.submit.view;
          const v = view.camera.position.clone().set(q[0], q[1], q[2]).project(view.camera);
          const r = view.canvas.getBoundingClientRect();
          return [r.left + (v.x + 1) / 2 * r.width, r.top + (1 - v.y) / 2 * r.height];
        }, p);
        await page.mouse.click(x, y);
        placed = (await offered(page)).index !== lm.index;
        if (!placed && !(await page.evaluate(() => window.scanrig.submit.pending !== null))) break;
        if (!placed && view === 0) {
          if (!sideViews.length) await page.screenshot({path: path.join(outDir, 'submit_side.png')});
          sideViews.push(lm.name);
        }
      }
      if (placed) {
        clicked.push(lm.name);
        continue;
      }
      missed.push(lm.name);
    }
    if (lm.required) throw new Error(`required landmark ${lm.name} could not be placed`);
    await page.click('#lm-skip');
  }
  report.clicked = clicked;
  report.missed = missed;
  report.side_views = sideViews;
  report.landmarks_json = await page.evaluate(() => window.scanrig.submit.landmarksJson());
  if (settings) await page.type('#settings', settings);
  await page.screenshot({path: path.join(outDir, 'submit.png'), fullPage: true});
  report.submit_enabled = await page.$eval('#submit-button', (b) => !b.disabled);
  // The upload's first PATCH is cut as a dropped connection would cut it: the page must ask
  // the server what it holds and resume.
  await page.setRequestInterception(true);
  page.on('request', (r) => {
    if (r.method() === 'PATCH' && !report.dropped_patch) {
      report.dropped_patch = r.url();
      r.abort('connectionreset');
    } else {
      r.continue();
    }
  });
  await page.click('#submit-button');
  const started = Date.now();
  await page.waitForFunction((t) => {
    const status = document.getElementById('job-status');
    return t.includes(status.dataset.state) || status.textContent.startsWith('submit failed');
  }, {timeout: 15 * 60 * 1000, polling: 500}, kTerminal);
  report.job_seconds = (Date.now() - started) / 1000;
  report.state = await page.$eval('#job-status', (e) => e.dataset.state);
  report.job_status = await page.$eval('#job-status', (e) => e.textContent);
  report.upload_status = await page.$eval('#upload-status', (e) => e.textContent);
  report.job_id = (report.job_status.match(/job (j-[0-9a-f]+)/) || [])[1];
  await page.screenshot({path: path.join(outDir, 'submit_done.png'), fullPage: true});
  if (report.state === 'JOB_STATE_SUCCEEDED') {
    await page.click('#view-link');
    await viewChecks(page, report, outDir);
  }
}

// What the view canvas shows, from its pixels: the avatar's silhouette (the pixels that change
// when it is hidden), how much of its projected bounding box that fills, how many silhouette
// pixels lie outside the box, and a sample of the pixels to compare two frames.
const canvasState = (page) => page.evaluate(() => {
  const v = window.scanrig.view.view;
  const object = window.scanrig.view.shown.object;
  const gl = v.renderer.getContext();
  const w = gl.drawingBufferWidth, h = gl.drawingBufferHeight;
  const draw = () => {
    v.renderer.render(v.scene, v.camera);
    const px = new Uint8Array(w * h * 4);
    gl.readPixels(0, 0, w, h, gl.RGBA, gl.UNSIGNED_BYTE, px);
    return px;
  };
  const shown = draw();
  const triangles = v.renderer.info.render.triangles;
  object.visible = false;
  const empty = draw();
  object.visible = true;
  // The box from the drawn (skinned) vertices, projected to pixels.
  object.updateMatrixWorld(true);
  const p = v.camera.position.clone();
  let x0 = w, x1 = 0, y0 = h, y1 = 0;
  object.traverse((o) => {
    if (!o.isMesh) return;
    const n = o.geometry.attributes.position.count, step = Math.max(1, Math.floor(n / 4000));
    for (let i = 0; i < n; i += step) {
      if (o.isSkinnedMesh) o.getVertexPosition(i, p); else p.fromBufferAttribute(o.geometry.attributes.position, i);
      p.applyMatrix4(o.matrixWorld).project(v.camera);
      const x = (p.x + 1) / 2 * w, y = (p.y + 1) / 2 * h;
      x0 = Math.min(x0, x); x1 = Math.max(x1, x); y0 = Math.min(y0, y); y1 = Math.max(y1, y);
    }
  });
  let inside = 0, outside = 0, boxPixels = 0, coloured = 0;
  for (let y = 0; y < h; ++y) {
    for (let x = 0; x < w; ++x) {
      const i = 4 * (y * w + x);
      const covered = Math.abs(shown[i] - empty[i]) + Math.abs(shown[i + 1] - empty[i + 1]) +
                      Math.abs(shown[i + 2] - empty[i + 2]) > 6;
      const inBox = x >= x0 - 2 && x <= x1 + 2 && y >= y0 - 2 && y <= y1 + 2;
      if (inBox) ++boxPixels;
      if (covered && inBox) ++inside;
      if (covered && !inBox) ++outside;
      // A heat map's colours, not the avatar's greys.
      if (covered && Math.max(shown[i], shown[i + 1], shown[i + 2]) -
                     Math.min(shown[i], shown[i + 1], shown[i + 2]) > 60) ++coloured;
    }
  }
  const signature = [];
  for (let i = 0; i < shown.length; i += 4 * 97) signature.push(shown[i] + shown[i + 1] + shown[i + 2]);
  return {box_fill: inside / Math.max(boxPixels, 1), silhouette_pixels: inside + outside,
          outside_pixels: outside, coloured_pixels: coloured, triangles, signature};
});

async function showLevel(page, level) {
  await page.click(`#level-buttons button[data-level="${level}"]`);
  await page.waitForFunction((l) => document.getElementById('view-status').dataset.level === l &&
                                    / in \d+ ms$/.test(document.getElementById('view-status').textContent),
                             {timeout: 120000}, level);
  return page.$eval('#view-status', (e) => e.textContent);
}

async function viewChecks(page, report, outDir, started = Date.now()) {
  await page.waitForFunction(() => document.getElementById('view-status').dataset.level === '0',
                             {timeout: 120000});
  report.view_first_level_ms = Date.now() - started;
  report.levels = {};
  for (const level of ['0', '1', '2', '3']) {
    const t0 = Date.now();
    const status = await showLevel(page, level);
    const s = await canvasState(page);
    report.levels[`L${level}`] = {status, load_ms: Date.now() - t0, triangles: s.triangles,
                                  box_fill: s.box_fill, silhouette_pixels: s.silhouette_pixels,
                                  outside_pixels: s.outside_pixels};
    await page.screenshot({path: path.join(outDir, `view_L${level}.png`)});
  }
  // Two frames of the walk, 0.3 s apart, on level 1.
  await showLevel(page, '1');
  const a = await canvasState(page);
  await new Promise((r) => setTimeout(r, 300));
  const b = await canvasState(page);
  report.walk_changed_samples = a.signature.filter((v, i) => Math.abs(v - b.signature[i]) > 6).length;
  report.walk_samples = a.signature.length;
  await showLevel(page, 'heat');
  const heat = await canvasState(page);
  report.heat_map = {silhouette_pixels: heat.silhouette_pixels, coloured_pixels: heat.coloured_pixels,
                     triangles: heat.triangles};
  report.avatar_coloured_pixels = a.coloured_pixels;
  await page.screenshot({path: path.join(outDir, 'view_heatmap.png'), fullPage: true});
  report.error_rows = await page.$$eval('#error-table tr', (rows) => rows.length - 1);
  report.plot_lines = await page.$$eval('#error-plot polyline', (l) => l.length);
  report.downloads = await page.$$eval('#downloads button', (b) => b.map((x) => x.textContent));
  report.downloaded = await download(page, 'avatar.glb', path.join(outDir, 'downloads'));
  // The jobs page lists the job, linked to its view.
  await page.goto(`${base}/#jobs`);
  await page.waitForFunction(() => document.querySelectorAll('#jobs-table a').length > 0, {timeout: 30000});
  report.jobs_listed = await page.$$eval('#jobs-table a', (l) => l.map((a) => a.textContent));
}

// Clicks the download button of artifact `name` and reads the file the browser saves into
// `dir`: its size and SHA-256, for the caller to compare with the API's.
async function download(page, name, dir) {
  fs.rmSync(dir, {recursive: true, force: true});
  fs.mkdirSync(dir, {recursive: true});
  const cdp = await page.createCDPSession();
  await cdp.send('Browser.setDownloadBehavior', {behavior: 'allow', downloadPath: dir});
  const buttons = await page.$$('#downloads button');
  const names = await Promise.all(buttons.map((b) => b.evaluate((e) => e.textContent)));
  if (!names.includes(name)) return {name, error: 'no such download button'};
  await buttons[names.indexOf(name)].click();
  const file = path.join(dir, name);
  for (const deadline = Date.now() + 60000; Date.now() < deadline;) {
    // Chromium writes NAME.crdownload and renames it when the download is complete.
    if (fs.existsSync(file)) {
      const bytes = fs.readFileSync(file);
      return {name, size: bytes.length,
              sha256: require('crypto').createHash('sha256').update(bytes).digest('hex')};
    }
    await new Promise((r) => setTimeout(r, 100));
  }
  return {name, error: 'the download did not arrive within 60 s'};
}

async function view(browser, report, [jobId, outDir]) {
  const page = await newPage(browser, report);
  // The token as a returning user's tab has it, so the page's first request carries it.
  await page.evaluateOnNewDocument((t) => sessionStorage.setItem('scanrig-token', t), token);
  const t0 = Date.now();
  await page.goto(`${base}/#view/${jobId}`);
  await viewChecks(page, report, outDir, t0);  // view_first_level_ms: from the navigation
}

(async () => {
  const report = {console: [], expected: []};
  const browser = await puppeteer.launch({
    executablePath: process.env.SCANRIG_CHROMIUM || '/usr/bin/chromium',
    headless: true,
    // Root in a container: no sandbox. SwiftShader gives WebGL without a GPU.
    args: ['--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader'],
  });
  try {
    if (mode === 'submit') await submit(browser, report, rest);
    else if (mode === 'view') await view(browser, report, rest);
    else throw new Error(`unknown mode ${mode}`);
  } catch (e) {
    report.error = e.message;
  } finally {
    await browser.close();
  }
  console.log(JSON.stringify(report));
})().catch((e) => {
  console.error(`web_page.js: ${e}`);
  process.exit(2);
});
