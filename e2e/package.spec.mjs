// The npm package as a web developer gets it: `npm pack` at the repository root, the tarball
// installed offline into a scratch app folder, the folder served on its own (tools/serve.mjs
// --root), one module imported by name through an import map, and faces with visemes, blend
// shapes and VRM weights from the fake microphone and from a file, with no console errors. The
// declarations are checked against the installed package with tsc.
import { expect, test } from '@playwright/test';
import { execFileSync, spawn } from 'node:child_process';
import { copyFileSync, mkdtempSync, readdirSync, readFileSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';
import { SPEECH_WAV } from './support/audio.mjs';

const REPO = resolve(dirname(fileURLToPath(import.meta.url)), '..');
const VISEMES = 15;
const BLENDSHAPES = 8;
const VRM = 5;

const INDEX_HTML = `<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>scratch app</title><link rel="icon" href="data:,">
<script type="importmap">{ "imports": { "lipsync-hmm": "./node_modules/lipsync-hmm/web/lipsync.js" } }</script>
<script type="module" src="app.js"></script></head><body><canvas id="face" width="320" height="240"></canvas></body></html>
`;

// The app: the package imported by name, live faces kept in window.live, a file synthesised on
// request. Faces are reduced to what the test checks.
const APP_JS = `import * as lipsync from 'lipsync-hmm';
const keep = (f) => ({ index: f.index, source: f.source, lipHeight: f.lipHeight, visemes: f.visemes, blendshapes: f.blendshapes, vrm: f.vrm });
window.exportNames = Object.keys(lipsync).sort();
window.live = [];
window.startMic = async () => {
  const ctx = new AudioContext();
  const lipSync = await lipsync.createLipSync(ctx);
  const stream = await navigator.mediaDevices.getUserMedia({ audio: { echoCancellation: false, noiseSuppression: false, autoGainControl: false } });
  ctx.createMediaStreamSource(stream).connect(lipSync.input);
  lipSync.connect(ctx.destination);
  const canvas = document.getElementById('face').getContext('2d');
  lipSync.onface = (face) => { window.live.push(keep(face)); lipsync.drawFace(canvas, face.shape); };
  lipSync.onerror = (message) => console.error(message);
  await ctx.resume();
};
window.synthFile = async () => {
  const { faces } = await lipsync.synthesizeFile(await (await fetch('speech.wav')).arrayBuffer());
  return faces.map(keep);
};
window.ready = true;
`;

let app;
let tarball;
let server;
let baseURL;

function startServer(root) {
  return new Promise((resolvePromise, reject) => {
    const child = spawn(process.execPath, [join(REPO, 'tools/serve.mjs'), '--root', root, '--port', '0'], {
      stdio: ['ignore', 'pipe', 'pipe'],
    });
    let output = '';
    const onData = (chunk) => {
      output += chunk;
      const match = output.match(/http:\/\/127\.0\.0\.1:(\d+)\//);
      if (match) resolvePromise({ child, url: match[0] });
    };
    child.stdout.on('data', onData);
    child.stderr.on('data', (chunk) => { output += chunk; });
    child.on('exit', (code) => reject(new Error(`serve.mjs exited with ${code}: ${output}`)));
  });
}

test.beforeAll(async () => {
  test.setTimeout(600_000);
  app = mkdtempSync(join(tmpdir(), 'lipsync-package-'));
  // prepack builds the wasm if a Rust source changed since the last build.
  execFileSync('npm', ['pack', '--pack-destination', app], { cwd: REPO, stdio: ['ignore', 'ignore', 'inherit'] });
  tarball = readdirSync(app).find((f) => /^lipsync-hmm-.*\.tgz$/.test(f));
  if (!tarball) throw new Error(`npm pack left no tarball in ${app}`);
  writeFileSync(join(app, 'package.json'), JSON.stringify({ name: 'scratch-app', private: true, type: 'module' }));
  // --offline: the package has no dependencies, so nothing may come from a registry.
  execFileSync('npm', ['install', `./${tarball}`, '--offline', '--no-audit', '--no-fund'], {
    cwd: app, stdio: ['ignore', 'ignore', 'inherit'],
  });
  writeFileSync(join(app, 'index.html'), INDEX_HTML);
  writeFileSync(join(app, 'app.js'), APP_JS);
  copyFileSync(SPEECH_WAV, join(app, 'speech.wav'));
  server = await startServer(app);
  baseURL = server.url;
});

test.afterAll(() => {
  server?.child.kill();
  if (app) rmSync(app, { recursive: true, force: true });
});

function watchConsole(page) {
  const problems = [];
  page.on('console', (msg) => {
    if (msg.type() === 'error') problems.push(msg.text());
  });
  page.on('pageerror', (err) => problems.push(String(err)));
  return problems;
}

async function openApp(page) {
  await page.goto(baseURL);
  await page.waitForFunction(() => window.ready === true);
}

/** Every face carries the three weight sets, in range, with the documented sums. */
function checkWeights(faces) {
  for (const f of faces) {
    const v = Object.values(f.visemes);
    const b = Object.values(f.blendshapes);
    const r = Object.values(f.vrm);
    expect([v.length, b.length, r.length]).toEqual([VISEMES, BLENDSHAPES, VRM]);
    for (const x of [...v, ...b, ...r]) expect(x >= 0 && x <= 1).toBe(true);
    expect(Math.abs(v.reduce((a, x) => a + x, 0) - 1)).toBeLessThan(1e-4);
    expect(r.reduce((a, x) => a + x, 0)).toBeLessThanOrEqual(1 + 1e-4);
  }
  const voiced = faces.filter((f) => f.source !== 'silence');
  const silent = faces.filter((f) => f.source === 'silence');
  expect(voiced.length).toBeGreaterThan(20);
  // Silence rests the mouth (the faces just before a word already open towards it, so sil is
  // compared on average); speech opens the jaw and leaves sil.
  const meanSil = (list) => list.reduce((a, f) => a + f.visemes.sil, 0) / list.length;
  expect(silent.length).toBeGreaterThan(10);
  expect(meanSil(silent)).toBeGreaterThan(meanSil(voiced) + 0.2);
  expect(Math.max(...voiced.map((f) => f.blendshapes.jawOpen))).toBeGreaterThan(0.5);
  expect(voiced.filter((f) => f.visemes.sil < 0.5).length).toBeGreaterThan(voiced.length / 3);
  return { voiced: voiced.length, silent: silent.length };
}

test('the tarball holds the modules, engine, worklet, worker, model, types and package README only', () => {
  const list = execFileSync('tar', ['-tzf', join(app, tarball)], { encoding: 'utf8' }).trim().split('\n').sort();
  const expected = [
    'README.md', 'package.json', 'docs/avatars.md', 'docs/js-api.md', 'models/default.lsm', 'web/avatar.js',
    'web/face.js', 'web/live-track.js', 'web/lipsync.d.ts', 'web/lipsync.js', 'web/pkg/lipsync_hmm.js', 'web/pkg/lipsync_hmm_bg.wasm',
    'web/worker.js', 'web/worklet/face-ring.js', 'web/worklet/polyfill.js', 'web/worklet/processor.js',
  ].map((f) => `package/${f}`).sort();
  expect(list).toEqual(expected);
  const installed = join(app, 'node_modules/lipsync-hmm');
  expect(readFileSync(join(installed, 'README.md'), 'utf8')).toBe(readFileSync(join(REPO, 'web/README-package.md'), 'utf8'));
  const pkg = JSON.parse(readFileSync(join(installed, 'package.json'), 'utf8'));
  expect(pkg.dependencies ?? {}).toEqual({});
  expect(pkg.private).toBeUndefined();
  // The repository's own README is back in place after packing.
  expect(readFileSync(join(REPO, 'README.md'), 'utf8')).not.toBe(readFileSync(join(REPO, 'web/README-package.md'), 'utf8'));
  console.log(`package: ${tarball}, ${list.length} files`);
});

test('the declarations cover every export and type-check an app against the installed package', async ({ page }) => {
  await openApp(page);
  const exported = await page.evaluate(() => window.exportNames);
  const declarations = readFileSync(join(app, 'node_modules/lipsync-hmm/web/lipsync.d.ts'), 'utf8');
  const declared = [...declarations.matchAll(/^export (?:const|function|class) (\w+)/gm)].map((m) => m[1]);
  expect([...new Set(declared)].sort()).toEqual(exported);
  copyFileSync(join(REPO, 'tests/types/example.ts'), join(app, 'example.ts'));
  writeFileSync(join(app, 'tsconfig.json'), readFileSync(join(REPO, 'tests/types/tsconfig.json')));
  execFileSync(join(REPO, 'node_modules/.bin/tsc'), ['-p', app], { stdio: ['ignore', 'inherit', 'inherit'] });
});

test('an installed app gets faces with avatar weights from a file', async ({ page }) => {
  const problems = watchConsole(page);
  await openApp(page);
  const faces = await page.evaluate(() => window.synthFile());
  expect(faces.length).toBeGreaterThan(100);
  const counts = checkWeights(faces);
  // The file opens with a second of silence: its first face is the closed mouth.
  expect(faces[0].visemes.sil).toBeGreaterThan(0.9);
  console.log(`package file: ${faces.length} faces (${counts.voiced} voiced), max jawOpen ${Math.max(...faces.map((f) => f.blendshapes.jawOpen)).toFixed(2)}`);
  expect(problems).toEqual([]);
});

test('an installed app gets faces with avatar weights from the microphone', async ({ page }) => {
  const problems = watchConsole(page);
  await openApp(page);
  await page.evaluate(() => window.startMic());
  // The fake microphone plays silence, a sentence, silence, a sentence (about 7 s).
  await page.waitForFunction(() => window.live.filter((f) => f.source !== 'silence').length > 60, null, { timeout: 30_000 });
  const faces = await page.evaluate(() => window.live);
  const counts = checkWeights(faces);
  console.log(`package mic: ${faces.length} faces (${counts.voiced} voiced)`);
  expect(problems).toEqual([]);
});
