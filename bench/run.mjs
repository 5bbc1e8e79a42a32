#!/usr/bin/env node
// `npm run bench`: native and browser benchmarks, side by side with the web peers, written to
// bench/results.json and printed as a table.
//
//   npm run bench -- [--model PATH] [--corpus DIR] [--long] [--quick]
//                    [--skip-native] [--skip-training] [--skip-browser] [--only frontend]
//
// --model   model file (default $LIPSYNC_MODEL, else models/default.lsm)
// --corpus  training corpus for the training-time bench (default corpora/grid_s1)
// --long    the full soaks: one hour natively, ten minutes through the worklet
//           (default: ten minutes natively, one minute in the worklet)
// --quick   fewer repetitions (a smoke run)
// --out     where to write the results (default bench/results.json)
// --only frontend
//           feature extraction only (native, wasm in Node, wasm in a Chromium Worker): updates
//           just the `frontEnd` section of the --out file and prints that table (a few minutes)
// --only package
//           the npm package's size only (`npm pack`): updates `sizes.package` of the --out file
// --only drawn
//           the drawn mouth of the demo page (bench/drawn.mjs): updates just the `drawn` section
//           (about four minutes; needs no peers, only the model and, for GRID, --corpus)
// --page-query Q
//           URL query for the demo page in the drawn-mouth bench (e.g. '?ahead=0.04')
// --page-dir DIR
//           the page to serve in the drawn-mouth bench instead of web/ (another checkout's web/)
// --pkg-dir DIR
//           with --only drawn: serve that wasm build (another checkout's web/pkg) instead of
//           building one, to compare two versions of the page and engine under the same load
// --browser-arg ARG
//           an extra Chromium switch for the drawn-mouth bench (repeatable), e.g.
//           '--js-flags=--no-wasm-dynamic-tiering' to see what V8's tiers cost the worklet
// --drawn-split S
//           GRID split the drawn-mouth bench plays (default test; train to tune the drawing)
// Needs: cargo, wasm-pack, espeak-ng, sox, /usr/bin/chromium. Run-time files go to bench/.work
// (git-ignored). wlipsync's example profile ships in bench/peers/ (MIT, LICENSE-wLipSync.txt).
import { spawnSync } from 'node:child_process';
import { copyFileSync, existsSync, mkdirSync, readdirSync, readFileSync, rmSync, statSync, writeFileSync } from 'node:fs';
import { cpus, loadavg } from 'node:os';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';
import { gunzipSync, gzipSync } from 'node:zlib';
import { startServer } from './serve.mjs';
import { analyseLatency } from './latency.mjs';
import { drawnBench } from './drawn.mjs';
import { drawnLines } from './drawn-report.mjs';
import { frontEndSection, frontEndLines, printTable, targetsOf } from './report.mjs';
import { wasmSimdUse } from './wasm-simd.mjs';

const repo = resolve(dirname(fileURLToPath(import.meta.url)), '..');
const work = join(repo, 'bench/.work');
const RATE = 48000;

function parseArgs(argv) {
  const o = { model: process.env.LIPSYNC_MODEL ?? join(repo, 'models/default.lsm'), corpus: join(repo, 'corpora/grid_s1'), long: false, quick: false, skip: new Set(), out: join(repo, 'bench/results.json') };
  for (let i = 0; i < argv.length; i++) {
    const a = argv[i];
    if (a === '--model') o.model = resolve(argv[++i]);
    else if (a === '--corpus') o.corpus = resolve(argv[++i]);
    else if (a === '--long') o.long = true;
    else if (a === '--quick') o.quick = true;
    else if (a === '--out') o.out = resolve(argv[++i]);
    else if (a === '--only') {
      o.only = argv[++i];
      if (!['frontend', 'drawn', 'package'].includes(o.only)) throw new Error(`--only ${o.only}: 'frontend', 'drawn' or 'package'`);
    }
    else if (a === '--page-query') o.pageQuery = argv[++i];
    else if (a === '--drawn-split') o.drawnSplit = argv[++i];
    else if (a === '--page-dir') o.pageDir = resolve(argv[++i]);
    else if (a === '--pkg-dir') o.pkgDir = resolve(argv[++i]);
    else if (a === '--browser-arg') o.browserArgs = [...(o.browserArgs ?? []), argv[++i]];
    else if (a.startsWith('--skip-')) o.skip.add(a.slice(7));
    else throw new Error(`unknown argument ${a} (see the header of bench/run.mjs)`);
  }
  return o;
}

function step(text) {
  console.log(`\n== ${text}`);
}

function run(cmd, args, opts = {}) {
  const started = Date.now();
  const r = spawnSync(cmd, args, { cwd: repo, stdio: opts.capture ? ['ignore', 'pipe', 'inherit'] : 'inherit', encoding: 'utf8', env: { ...process.env, ...opts.env } });
  if (r.error) throw new Error(`${cmd}: ${r.error.message}`);
  if (r.status !== 0 && !opts.allowFail) throw new Error(`${cmd} ${args.join(' ')} exited with ${r.status}`);
  return { ok: r.status === 0, stdout: r.stdout ?? '', seconds: (Date.now() - started) / 1000 };
}

// ---- inputs -------------------------------------------------------------------------------

const SENTENCES = [
  'The quick brown fox jumps over the lazy dog.',
  'Bin blue at F two now. Place green by D seven soon.',
  'She sells sea shells by the sea shore, and the shells she sells are surely sea shells.',
  'Lay white with J four please. A big pot of hot soup was set on the table.',
  'How much wood would a woodchuck chuck if a woodchuck could chuck wood.',
].join(' ');

function readWav16(path) {
  const b = readFileSync(path);
  let pos = 12;
  let rate = 0;
  while (pos + 8 <= b.length) {
    const id = b.toString('latin1', pos, pos + 4);
    const size = b.readUInt32LE(pos + 4);
    if (id === 'fmt ') rate = b.readUInt32LE(pos + 12);
    if (id === 'data') {
      const n = Math.floor(Math.min(size, b.length - pos - 8) / 2);
      const out = new Float32Array(n);
      for (let i = 0; i < n; i++) out[i] = b.readInt16LE(pos + 8 + 2 * i) / 32768;
      return { samples: out, rate };
    }
    pos += 8 + size + (size & 1);
  }
  throw new Error(`${path}: no data chunk`);
}

function writeWav16(path, samples, rate) {
  const b = Buffer.alloc(44 + samples.length * 2);
  b.write('RIFF', 0, 'latin1');
  b.writeUInt32LE(36 + samples.length * 2, 4);
  b.write('WAVEfmt ', 8, 'latin1');
  b.writeUInt32LE(16, 16);
  b.writeUInt16LE(1, 20);
  b.writeUInt16LE(1, 22);
  b.writeUInt32LE(rate, 24);
  b.writeUInt32LE(rate * 2, 28);
  b.writeUInt16LE(2, 32);
  b.writeUInt16LE(16, 34);
  b.write('data', 36, 'latin1');
  b.writeUInt32LE(samples.length * 2, 40);
  for (let i = 0; i < samples.length; i++) b.writeInt16LE(Math.round(Math.max(-1, Math.min(1, samples[i])) * 32767), 44 + 2 * i);
  writeFileSync(path, b);
}

/** Bursts after a 4 s lead-in of speech (every engine's adaptation settles on it), over a
 * -85 dBFS noise floor, so no engine sees digital silence. (At a -65 dBFS floor headaudio's VAD
 * gate, whose levels sit about 20 dB above dBFS, never closes between bursts.) */
function burstTrain(burst, lead, rate, count = 8, gapSeconds = 0.9) {
  const gap = Math.round(gapSeconds * rate);
  const leadLen = Math.min(lead.length, 4 * rate);
  const total = leadLen + gap + count * (burst.length + gap);
  const out = new Float32Array(total);
  let seed = 12345;
  for (let i = 0; i < total; i++) {
    seed = (seed * 1103515245 + 12345) >>> 0;
    out[i] = ((seed / 2 ** 32) - 0.5) * 0.0002;
  }
  for (let i = 0; i < leadLen; i++) out[i] += lead[i];
  const onsets = [];
  let at = leadLen + gap;
  for (let k = 0; k < count; k++) {
    for (let i = 0; i < burst.length; i++) out[at + i] += burst[i];
    onsets.push({ onset: at / rate, offset: (at + burst.length) / rate });
    at += burst.length + gap;
  }
  return { samples: out, bursts: onsets };
}

function prepareInputs() {
  mkdirSync(work, { recursive: true });
  const speechRaw = join(work, 'speech_raw.wav');
  run('espeak-ng', ['-w', speechRaw, SENTENCES]);
  run('sox', [speechRaw, '-r', String(RATE), '-b', '16', join(work, 'speech48.wav')]);
  const aahRaw = join(work, 'aah_raw.wav');
  run('espeak-ng', ['-s', '120', '-w', aahRaw, '[[A:::::::]]']);
  // Trim espeak's leading and trailing silence so the burst starts where the sound starts.
  run('sox', [aahRaw, '-r', String(RATE), '-b', '16', join(work, 'aah48.wav'), 'silence', '1', '0.002', '-45d', 'reverse', 'silence', '1', '0.002', '-45d', 'reverse']);
  run('sox', ['-n', '-r', String(RATE), '-b', '16', join(work, 'tone48.wav'), 'synth', '0.4', 'sawtooth', '150', 'vol', '0.3', 'fade', '0.005', '0.4', '0.005']);
  const lead = readWav16(join(work, 'speech48.wav')).samples;
  const inputs = {};
  for (const [name, file] of [['aah', 'aah48.wav'], ['tone', 'tone48.wav']]) {
    const burst = readWav16(join(work, file)).samples;
    const train = burstTrain(burst, lead, RATE);
    writeWav16(join(work, `${name === 'aah' ? 'aah' : 'tone'}_bursts48.wav`), train.samples, RATE);
    inputs[name] = { bursts: train.bursts, burstSeconds: burst.length / RATE };
  }
  return inputs;
}

// ---- native -------------------------------------------------------------------------------

function nativePipeline(opts, haveModel, stagesEnv = {}) {
  const json = join(work, 'native.json');
  run('cargo', ['bench', '--bench', 'pipeline'], { env: { BENCH_JSON: json, BENCH_AUDIO: join(work, 'speech48.wav'), ...(haveModel ? { LIPSYNC_MODEL: opts.model } : { LIPSYNC_MODEL: join(work, 'no-model.lsm') }), ...stagesEnv } });
  return JSON.parse(readFileSync(json, 'utf8'));
}

function native(opts, haveModel) {
  step('native pipeline (cargo bench --bench pipeline)');
  const out = nativePipeline(opts, haveModel);
  if (haveModel) {
    const seconds = opts.long ? 3600 : opts.quick ? 60 : 600;
    step(`native soak: ${seconds} s of audio through the streaming decoder`);
    const soakJson = join(work, 'soak.json');
    const r = run('cargo', ['test', '--release', '--test', 'soak_streaming', '--', '--ignored', '--nocapture'], { env: { LIPSYNC_MODEL: opts.model, SOAK_SECONDS: String(seconds), SOAK_JSON: soakJson }, allowFail: true });
    out.soak = existsSync(soakJson) ? JSON.parse(readFileSync(soakJson, 'utf8')) : null;
    if (out.soak) out.soak.passed = r.ok;
  }
  return out;
}

function training(opts) {
  if (!existsSync(join(opts.corpus, 'index.csv'))) {
    console.log(`training bench skipped: no corpus at ${opts.corpus} (build it with tools/import_grid/run.sh or pass --corpus DIR)`);
    return { skipped: `no corpus at ${opts.corpus}` };
  }
  step(`training time on ${opts.corpus}`);
  run('cargo', ['build', '--release', '--bin', 'lipsync']);
  const summary = join(work, 'train-summary.json');
  const r = run(join(repo, 'target/release/lipsync'), ['train', '--corpus', opts.corpus, '--out', join(work, 'trained.lsm'), '--summary', summary]);
  const s = JSON.parse(readFileSync(summary, 'utf8'));
  return { corpus: opts.corpus, wallSeconds: r.seconds, trainSeconds: s.seconds, clips: s.clips, faceFrames: s.face_frames, audioSeconds: s.face_frames / 25, cpus: cpus().length };
}

// ---- browser ------------------------------------------------------------------------------

const PKG_DIR = 'bench/.work/pkg';

function sizes(opts) {
  const modelPath = opts.model;
  const wasm = readFileSync(join(repo, PKG_DIR, 'lipsync_hmm_bg.wasm'));
  const out = { wasmBytes: wasm.length, wasmGzipBytes: gzipSync(wasm, { level: 9 }).length, simd: builtSimd() };
  if (modelPath) {
    const model = readFileSync(modelPath);
    out.modelBytes = model.length;
    out.modelGzipBytes = gzipSync(model, { level: 9 }).length;
  }
  out.package = packageSize();
  return out;
}

/** The npm package as `npm pack` makes it (prepack builds web/pkg): the gzipped tarball. */
function packageSize() {
  step('npm package (npm pack)');
  const dir = join(work, 'pack');
  rmSync(dir, { recursive: true, force: true });
  mkdirSync(dir, { recursive: true });
  run('npm', ['pack', '--pack-destination', dir], { capture: true });
  const file = readdirSync(dir).find((f) => f.endsWith('.tgz'));
  const tarball = readFileSync(join(dir, file));
  const model = statSync(join(repo, 'models/default.lsm')).size;
  const out = { file, tarballGzipBytes: tarball.length, tarBytes: gunzipSync(tarball).length, modelBytes: model };
  console.log(`package ${file}: ${(out.tarballGzipBytes / 1000).toFixed(0)} KB gzipped, ${(out.tarBytes / 1000).toFixed(0)} KB unpacked (model ${(model / 1000).toFixed(0)} KB)`);
  rmSync(dir, { recursive: true, force: true });
  return out;
}

/** SIMD use of the module just built, read from its code section (bench/wasm-simd.mjs). */
function builtSimd() {
  return wasmSimdUse(readFileSync(join(repo, PKG_DIR, 'lipsync_hmm_bg.wasm')));
}

function buildWasm(opts) {
  // .cargo/config.toml turns on simd128 for wasm32, as for the app's build.
  step(`wasm build (wasm-pack, into ${PKG_DIR})`);
  run('wasm-pack', ['--log-level', 'warn', 'build', '--target', 'web', '--out-dir', PKG_DIR, '--no-typescript', '--release']);
}

/** Headless Chromium on the bench page; `body(page)` runs the measurements. */
async function withBenchPage(opts, body) {
  const { chromium } = await import('@playwright/test');
  const server = await startServer(repo, PKG_DIR);
  const browserApp = await chromium.launch({
    executablePath: '/usr/bin/chromium',
    args: ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run', '--disable-background-networking', '--disable-component-update', '--disable-sync', '--autoplay-policy=no-user-gesture-required', '--enable-precise-memory-info'],
  });
  try {
    const page = await browserApp.newPage();
    page.on('console', (m) => console.log(`  [page] ${m.text()}`));
    page.on('pageerror', (e) => console.log(`  [page error] ${e.message}`));
    await page.goto(`${server.url}/index.html`);
    await page.waitForFunction(() => window.benchReady === true);
    return await body(page);
  } finally {
    await browserApp.close();
    server.close();
  }
}

async function browser(opts, inputs) {
  buildWasm(opts);
  copyFileSync(join(repo, 'bench/peers/wlipsync-example-profile.json'), join(work, 'wlipsync-profile.json'));
  copyFileSync(opts.model, join(work, 'model.lsm'));

  step('wasm in Node (same V8, process CPU time)');
  const speech = readWav16(join(work, 'speech48.wav'));
  // Imported only now: it loads the wasm glue that the build above has just written.
  const { nodeWasmBench } = await import('./node-wasm.mjs');
  const nodeWasm = nodeWasmBench({ repo, work, samples: speech.samples, rate: speech.rate, runs: opts.quick ? 2 : 5, frontEndRuns: frontEndRuns(opts) });

  step('browser: headless Chromium');
  return withBenchPage(opts, async (page) => {
    const soakSeconds = opts.long ? 600 : opts.quick ? 10 : 60;
    const cfg = opts.quick ? { cpuRuns: 3, perFrameRuns: 1, fileReps: 1, frontEndRuns: frontEndRuns(opts), soakSeconds } : { cpuRuns: 10, perFrameRuns: 3, fileReps: 5, frontEndRuns: frontEndRuns(opts), soakSeconds };
    const result = await page.evaluate((c) => window.runBench(c), cfg);
    result.latency = {};
    for (const kind of ['aah', 'tone']) result.latency[kind] = analyseLatency(result.traces[kind], inputs[kind].bursts, RATE);
    writeFileSync(join(work, 'traces.json'), JSON.stringify({ traces: result.traces, inputs }));
    result.nodeWasm = nodeWasm;
    delete result.traces;
    return result;
  });
}

/** Timed runs of each front-end mode in wasm (about 40 ms each on 19 s of audio). */
const frontEndRuns = (opts) => (opts.quick ? 3 : 10);

/** `--only frontend`: feature extraction natively, in Node and in Chromium, from one run. */
async function frontEndOnly(opts, haveModel) {
  const load = { before: loadavg() };
  step('inputs (espeak-ng, sox)');
  prepareInputs();
  step('native front end (cargo bench --bench pipeline, BENCH_STAGES=frontend)');
  const nativeOut = nativePipeline(opts, haveModel, { BENCH_STAGES: 'frontend' });
  buildWasm(opts);
  if (haveModel) copyFileSync(opts.model, join(work, 'model.lsm'));
  const modelBytes = haveModel ? readFileSync(opts.model) : null;
  const runs = frontEndRuns(opts);
  step('front end in wasm, Node (same V8, process CPU time)');
  const speech = readWav16(join(work, 'speech48.wav'));
  const { nodeFrontEndBench } = await import('./node-wasm.mjs');
  const node = nodeFrontEndBench({ work, samples: speech.samples, rate: speech.rate, modelBytes, runs });
  step('front end in wasm, headless Chromium Worker');
  const chromium = await withBenchPage(opts, (page) => page.evaluate((c) => window.runFrontEndBench(c), { runs, withModel: haveModel }));
  load.after = loadavg();
  const section = frontEndSection({ native: nativeOut, node, chromium, loadAverage: load, simd: builtSimd() });
  const results = existsSync(opts.out) ? JSON.parse(readFileSync(opts.out, 'utf8')) : {};
  results.frontEnd = section;
  writeFileSync(opts.out, `${JSON.stringify(results, null, 2)}\n`);
  console.log(frontEndLines(section).join('\n'));
  console.log(`\nupdated the frontEnd section of ${opts.out} (load average ${load.before[0].toFixed(1)} before, ${load.after[0].toFixed(1)} after, on ${cpus().length} cores)`);
}

/** The demo page's drawn mouth (bench/drawn.mjs) on the run's "aah" bursts and GRID clips. */
function drawn(opts, inputs) {
  step('drawn mouth: the demo page with the bursts and GRID clips as its microphone');
  return drawnBench({ repo, work, pkgDir: opts.pkgDir ?? PKG_DIR, model: opts.model, corpus: opts.corpus, inputs, quick: opts.quick, query: opts.pageQuery ?? '', split: opts.drawnSplit ?? 'test', webDir: opts.pageDir, browserArgs: opts.browserArgs ?? [] });
}

/** `--only drawn`: the drawn-mouth bench alone, into the `drawn` section of the --out file. */
async function drawnOnly(opts) {
  step('inputs (espeak-ng, sox)');
  const inputs = prepareInputs();
  if (!opts.pkgDir) buildWasm(opts);
  const section = await drawn(opts, inputs);
  const results = existsSync(opts.out) ? JSON.parse(readFileSync(opts.out, 'utf8')) : {};
  results.drawn = section;
  writeFileSync(opts.out, `${JSON.stringify(results, null, 2)}\n`);
  console.log(drawnLines(section).join('\n'));
  console.log(`\nupdated the drawn section of ${opts.out}`);
}

// ---- main ---------------------------------------------------------------------------------

async function main() {
  const opts = parseArgs(process.argv.slice(2));
  const haveModel = existsSync(opts.model);
  if (opts.only === 'frontend') {
    if (!haveModel) console.log(`no model at ${opts.model}: the front end runs with its default configuration`);
    return frontEndOnly(opts, haveModel);
  }
  if (opts.only === 'package') {
    const results = existsSync(opts.out) ? JSON.parse(readFileSync(opts.out, 'utf8')) : {};
    results.sizes = { ...results.sizes, package: { ...packageSize(), measuredAt: new Date().toISOString() } };
    writeFileSync(opts.out, `${JSON.stringify(results, null, 2)}\n`);
    return;
  }
  if (opts.only === 'drawn') {
    if (!haveModel) throw new Error(`no model at ${opts.model}: the drawn-mouth bench needs one (--model PATH)`);
    return drawnOnly(opts);
  }
  if (!haveModel) {
    console.log(`no model at ${opts.model}: pass --model PATH or set LIPSYNC_MODEL (a GRID-trained model is made by 'lipsync train'); only the front end and the sizes are measured`);
  }
  const load = { before: loadavg() };
  const results = { generatedAt: new Date().toISOString(), machine: { cpus: cpus().length, cpuModel: cpus()[0]?.model }, model: haveModel ? { path: opts.model, bytes: statSync(opts.model).size } : null };
  step('inputs (espeak-ng, sox)');
  const inputs = prepareInputs();
  results.inputs = inputs;
  if (!opts.skip.has('native')) results.native = native(opts, haveModel);
  if (!opts.skip.has('training')) results.training = training(opts);
  if (!opts.skip.has('browser') && haveModel) {
    results.browser = await browser(opts, inputs);
    results.sizes = sizes(opts);
    if (!opts.skip.has('drawn')) results.drawn = await drawn(opts, inputs);
  }
  load.after = loadavg();
  results.machine.loadAverage = load;
  if (results.native || results.browser) {
    results.frontEnd = frontEndSection({ native: results.native, node: results.browser?.nodeWasm?.frontEnd && { node: results.browser.nodeWasm.node, ...results.browser.nodeWasm.frontEnd }, chromium: results.browser, loadAverage: load, simd: results.sizes?.simd ?? null });
  }
  results.targets = targetsOf(results);
  writeFileSync(opts.out, `${JSON.stringify(results, null, 2)}\n`);
  printTable(results);
  console.log(`\nwrote ${opts.out} (load average ${load.before[0].toFixed(1)} before, ${load.after[0].toFixed(1)} after, on ${cpus().length} cores)`);
}

main().catch((err) => {
  console.error(`bench: ${err.message}`);
  process.exit(1);
});
