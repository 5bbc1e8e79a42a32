// The drawn-mouth bench: the demo page itself, in headless Chromium, with test audio as its fake
// microphone (one file per browser launch). The page records, at every animation frame, the lip
// height it actually drew; faces, levels and the worklet's own cost statistics come from its
// debug state. Measured per input:
// - "aah" bursts after a speech lead-in (bench/run.mjs): onset and release of the drawn mouth on
//   the audible clock, and the same onset on the face stream (a face counts from the end of the
//   quantum that completed it, as bench/latency.mjs counts every engine);
// - real speech (GRID test clips): the lag that best aligns the drawn lip height with the
//   decoder's own 25 fps decisions (each at the centre of its 40 ms of audio) and with the real
//   speaker's inner lip height (each video frame at the same place as the face it was trained
//   with);
// - the worklet's time per 40 ms of audio while the page draws, from the page's statistics, and
//   the audio thread's CPU time from /proc (scheduler nanoseconds, a clock that resolves it).
import { spawnSync } from 'node:child_process';
import { copyFileSync, existsSync, mkdirSync, readFileSync } from 'node:fs';
import { loadavg } from 'node:os';
import { basename, join } from 'node:path';
import { startAppServer } from './serve.mjs';
import { piecewiseAlignment, readWav, shiftedTracks } from '../e2e/support/audio.mjs';
import { AUDIO_THREAD, processesWith, threadCpuNs, threadsBelow } from '../e2e/support/threads.mjs';
import {
  bestLag, drawnOnClocks, fileClock, interpolator, median, onsets, quantile, streamOrigin,
} from './drawn-analysis.mjs';

const RATE = 48000;
/** Test clips played back to back as the speech input (about 30 s). */
const GRID_CLIPS = 10;

function sox(args) {
  const r = spawnSync('sox', args, { encoding: 'utf8' });
  if (r.status !== 0) throw new Error(`sox ${args.join(' ')}: ${r.stderr || r.error?.message}`);
}

/** The lip height (y66 - y62) of every frame of a corpus face track (NaN where no face). */
function speakerTrack(csvPath) {
  const [header, ...rows] = readFileSync(csvPath, 'utf8').trim().split('\n');
  const cols = header.split(',');
  const [found, y62, y66] = ['found', 'y62', 'y66'].map((c) => cols.indexOf(c));
  return rows.map((line) => {
    const r = line.split(',');
    return r[found] === '1' ? Number(r[y66]) - Number(r[y62]) : NaN;
  });
}

/** GRID clips of `split` back to back at 48 kHz, and the speaker's lip height on the file's
 * clock. */
export function gridInput(corpus, work, clips, split) {
  const index = readFileSync(join(corpus, 'index.csv'), 'utf8').trim().split('\n').slice(1).map((l) => l.split(','));
  const ids = index.filter((r) => r[r.length - 1] === split).map((r) => r[0]).slice(0, clips);
  if (ids.length < clips) throw new Error(`${corpus}: fewer than ${clips} ${split} clips`);
  const wav = join(work, 'drawn_grid48.wav');
  sox([...ids.map((id) => join(corpus, `${id}.wav`)), '-r', String(RATE), '-b', '16', '-c', '1', wav]);
  const times = [];
  const heights = [];
  let start = 0;
  for (const id of ids) {
    const { rate, samples } = readWav(join(corpus, `${id}.wav`));
    speakerTrack(join(corpus, `${id}.csv`)).forEach((h, k) => {
      times.push(start + 0.04 * k + 0.02);
      heights.push(h);
    });
    start += samples.length / rate;
  }
  return { wav, clips: ids, split, seconds: start, speaker: { times, heights } };
}

/** Headless Chromium with `wav` as its microphone on the demo page (`webDir`, models from
 * `modelDir`); `body(page)` measures. */
async function withPage({ repo, pkgDir, webDir, modelDir, wav, log, browserArgs = [] }, body) {
  const { chromium } = await import('@playwright/test');
  const server = await startAppServer(repo, pkgDir, modelDir, webDir);
  const browser = await chromium.launch({
    executablePath: '/usr/bin/chromium',
    args: [
      '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run', '--disable-background-networking',
      '--disable-component-update', '--disable-sync', '--autoplay-policy=no-user-gesture-required',
      '--use-fake-ui-for-media-stream', '--use-fake-device-for-media-stream', `--use-file-for-fake-audio-capture=${wav}`,
      ...browserArgs,
    ],
  });
  try {
    const page = await browser.newPage();
    page.on('pageerror', (e) => log(`  [page error] ${e.message}`));
    return await body(page, server.url);
  } finally {
    await browser.close();
    server.close();
  }
}

/** The page's audio threads (Chromium's processes carry the fake microphone's path on their
 * command line). */
function audioThreadsOf(wav) {
  return threadsBelow(processesWith(wav), AUDIO_THREAD);
}

/** CPU ms per 40 ms of audio of each thread between two readings. */
function threadCosts(threads, before, after, streamSeconds) {
  return threads.map((t, i) => ({ ...t, cpuMsPer40: ((after[i] - before[i]) / 1e6) / (streamSeconds / 0.04) }));
}

/**
 * One microphone run of `seconds` (audio clock) on the demo page with `wav` as the fake
 * microphone. Returns what the page recorded.
 */
export function pageRun({ work, wav, seconds, query, modelDir = join(work, 'models'), replay = false, ab = false, ...where }) {
  return withPage({ ...where, wav, modelDir }, async (page, url) => {
    await page.goto(`${url}/index.html${query}`);
    await page.waitForFunction(() => /Ready/.test(document.getElementById('status').textContent), null, { timeout: 30_000 });
    await page.evaluate(() => window.lipsync.recordDrawn());
    await page.click('#mic-button');
    await page.waitForFunction(() => window.lipsync.levels().length > 10, null, { timeout: 20_000 });
    const replayed = replay ? replayProcessor(page, wav).catch((err) => ({ error: err.message })) : null;
    const audioThreads = audioThreadsOf(wav);
    const cpuStart = audioThreads.map(threadCpuNs);
    const startAudio = await page.evaluate(() => window.lipsync.levels().length / 100);
    const drawn = [];
    const faces = [];
    const stats = [];
    let audio = startAudio;
    const wallStart = Date.now();
    while (audio - startAudio < seconds && Date.now() - wallStart < 1.5 * seconds * 1000 + 10_000) {
      await page.waitForTimeout(2000);
      const chunk = await page.evaluate(() => ({
        drawn: window.lipsync.takeDrawn(),
        faces: window.lipsync.liveFaces.splice(0),
        stats: window.lipsync.stats,
        audio: window.lipsync.levels().length / 100,
      }));
      drawn.push(...chunk.drawn);
      faces.push(...chunk.faces);
      if (chunk.stats) stats.push(chunk.stats);
      audio = chunk.audio;
    }
    const cpuEnd = audioThreads.map(threadCpuNs);
    // The replay shares the cores: the comparison waits for it.
    const replayResult = await replayed;
    const end = await page.evaluate(() => ({
      levels: window.lipsync.levels(),
      dropped: window.lipsync.track.dropped,
      errors: window.lipsync.errors,
      sampleRate: window.lipsync.sampleRate,
      transport: window.lipsync.transport,
      calibrationTexts: window.lipsync.calibrationTexts,
      latency: document.getElementById('latency').textContent,
      audioLatency: window.lipsync.audioLatency(),
      frames: window.lipsync.frames,
    }));
    // Last: the comparison disconnects the microphone, which would leave gaps in the levels.
    const processorAB = ab ? await connectedVsIdle(page, audioThreads) : null;
    const streamSeconds = audio - startAudio;
    return { drawn, faces, stats, threads: threadCosts(audioThreads, cpuStart, cpuEnd, streamSeconds), streamSeconds, replayed: replayResult, processorAB, ...end };
  });
}

/** Rounds of the connected/idle comparison, and the seconds of each half. */
const AB_ROUNDS = 10;
const AB_SECONDS = 2;
/** The audio thread's CPU time is read every WINDOW_MS for its distribution per 40 ms. */
const WINDOW_MS = 40;

const sleep = (ms) => new Promise((resolve) => setTimeout(resolve, ms));

/**
 * Our processor's share of the real audio thread: the microphone connected to the worklet
 * (meter, engine, faces out) and disconnected (process() finds no input and returns; the
 * microphone still feeds a muted sink, so capture and resampling go on) in turns of
 * AB_SECONDS, the thread's CPU time read from the kernel every WINDOW_MS; the page draws
 * throughout. Means are CPU ms per 40 ms of wall time (the audio clock runs in real time); the
 * windows give the whole thread's 99th percentile per 40 ms, which bounds our processor's.
 */
async function connectedVsIdle(page, threads) {
  const spent = { connected: 0, idle: 0 };
  const wall = { connected: 0, idle: 0 };
  const windows = { connected: [], idle: [] };
  const cpuNow = () => threads.reduce((sum, t) => sum + threadCpuNs(t), 0);
  for (let round = 0; round < AB_ROUNDS; round++) {
    for (const state of round % 2 ? ['idle', 'connected'] : ['connected', 'idle']) {
      await page.evaluate((on) => window.lipsync.connectMicrophone(on), state === 'connected');
      // The first quanta after a switch belong to neither state.
      await sleep(100);
      const t0 = process.hrtime.bigint();
      const cpu0 = cpuNow();
      let t = t0;
      let cpu = cpu0;
      while (Number(t - t0) < AB_SECONDS * 1e9) {
        await sleep(WINDOW_MS);
        const tNext = process.hrtime.bigint();
        const cpuNext = cpuNow();
        windows[state].push(((cpuNext - cpu) / 1e6) * (40e6 / Number(tNext - t)));
        t = tNext;
        cpu = cpuNext;
      }
      wall[state] += Number(t - t0) / 1e9;
      spent[state] += (cpu - cpu0) / 1e6;
    }
  }
  await page.evaluate(() => window.lipsync.connectMicrophone(true));
  const connected = spent.connected / (wall.connected / 0.04);
  const idle = spent.idle / (wall.idle / 0.04);
  return {
    rounds: AB_ROUNDS, seconds: AB_SECONDS, windowMs: WINDOW_MS,
    connectedMsPer40: connected, idleMsPer40: idle, processorMsPer40: connected - idle,
    connectedP99Ms: quantile(windows.connected, 0.99), idleP99Ms: quantile(windows.idle, 0.99),
  };
}

/** Seconds of audio each replay phase runs, in REPLAY_ROUNDS blocks taking turns. */
const REPLAY_SECONDS = 10;
const REPLAY_ROUNDS = 10;

/**
 * Runs bench/web/processor-replay.js in the page while it draws: the page's own worklet
 * processor fed `wav` (served from bench/.work) quantum by quantum, in phases ('shared',
 * 'message', 'silent', 'pacing', 'tight') taking turns in 1 s blocks, with the Worker thread's CPU
 * time read from the kernel around each block.
 */
async function replayProcessor(page, wav) {
  await page.evaluate(async (wavName) => {
    const [module, model, bytes] = await Promise.all([
      WebAssembly.compileStreaming(fetch('/pkg/lipsync_hmm_bg.wasm')),
      fetch('/models/default.lsm').then((r) => r.arrayBuffer()).then((b) => new Uint8Array(b)),
      fetch(`/work/${wavName}`).then((r) => r.arrayBuffer()),
    ]);
    // 16-bit mono PCM as sox writes it: the data chunk after the 44-byte header.
    const view = new DataView(bytes);
    const rate = view.getUint32(24, true);
    const samples = new Float32Array((bytes.byteLength - 44) / 2);
    for (let i = 0; i < samples.length; i++) samples[i] = view.getInt16(44 + 2 * i, true) / 32768;
    const worker = new Worker('/bench/processor-replay.js', { type: 'module' });
    const channel = new MessageChannel();
    const replay = { worker, rate, messages: 0 };
    channel.port2.onmessage = () => replay.messages++;
    // The page's own ring layout; the replayed processor writes into it as the worklet would.
    const { createFaceRing } = await import('/worklet/face-ring.js');
    const { FACE_STRIDE: ringStride } = await import('/lipsync.js');
    const ring = createFaceRing(ringStride);
    replay.ask = (message, transfer = []) => new Promise((resolve, reject) => {
      worker.onmessage = ({ data }) => (data.error ? reject(new Error(data.error)) : resolve(data.result));
      worker.postMessage(message, transfer);
    });
    window.benchReplay = replay;
    await replay.ask({ cmd: 'init', module, model, samples, rate, port: channel.port1, ring, ringStride }, [channel.port1]);
  }, basename(wav));
  const workerThreads = () => threadsBelow(processesWith(wav), /^DedicatedWorker/);
  const names = ['shared', 'message', 'silent', 'pacing', 'tight'];
  const cpuNs = Object.fromEntries(names.map((n) => [n, 0]));
  const messages = Object.fromEntries(names.map((n) => [n, 0]));
  for (let round = 0; round < REPLAY_ROUNDS; round++) {
    // Each round in another order: no phase always follows the same one.
    const order = names.map((_, k) => names[(k + round) % names.length]);
    for (const name of order) {
      const threads = workerThreads();
      const before = threads.map(threadCpuNs);
      const messagesBefore = await page.evaluate(() => window.benchReplay.messages);
      await page.evaluate(({ name, seconds }) => window.benchReplay.ask({ cmd: 'block', name, seconds }), { name, seconds: REPLAY_SECONDS / REPLAY_ROUNDS });
      const after = threads.map(threadCpuNs);
      cpuNs[name] += after.reduce((sum, t, k) => sum + (t - before[k]), 0);
      messages[name] += (await page.evaluate(() => window.benchReplay.messages)) - messagesBefore;
    }
  }
  const timed = await page.evaluate(() => window.benchReplay.ask({ cmd: 'results' }));
  const phases = {};
  for (const name of names) {
    phases[name] = { ...timed[name], cpuMsPer40: cpuNs[name] / 1e6 / (REPLAY_SECONDS / 0.04), messagesPerSecond: messages[name] / REPLAY_SECONDS };
  }
  const rate = await page.evaluate(() => {
    window.benchReplay.worker.terminate();
    return window.benchReplay.rate;
  });
  return { rate, seconds: REPLAY_SECONDS, phases };
}

/**
 * The audio thread's CPU time with Chromium's part alone: the same microphone, AudioContext and
 * output, and an AudioWorkletNode that does nothing, for `seconds` of the audio clock.
 */
function graphOnly({ wav, seconds, ...where }) {
  return withPage({ ...where, wav }, async (page, url) => {
    await page.goto(`${url}/index.html`);
    await page.evaluate(async () => {
      const ctx = new AudioContext({ latencyHint: 'interactive' });
      const source = 'registerProcessor("noop", class extends AudioWorkletProcessor { process() { return true; } });';
      await ctx.audioWorklet.addModule(URL.createObjectURL(new Blob([source], { type: 'text/javascript' })));
      const node = new AudioWorkletNode(ctx, 'noop', { numberOfInputs: 1, numberOfOutputs: 1, outputChannelCount: [1] });
      const audio = { echoCancellation: false, noiseSuppression: false, autoGainControl: false, channelCount: 1 };
      const stream = await navigator.mediaDevices.getUserMedia({ audio });
      ctx.createMediaStreamSource(stream).connect(node);
      node.connect(ctx.destination);
      await ctx.resume();
      window.benchContext = ctx;
    });
    await page.waitForTimeout(500);
    const threads = audioThreadsOf(wav);
    const before = threads.map(threadCpuNs);
    const t0 = await page.evaluate(() => window.benchContext.currentTime);
    let t = t0;
    while (t - t0 < seconds) {
      await page.waitForTimeout(1000);
      t = await page.evaluate(() => window.benchContext.currentTime);
    }
    const sampleRate = await page.evaluate(() => window.benchContext.sampleRate);
    return { sampleRate, seconds: t - t0, threads: threadCosts(threads, before, threads.map(threadCpuNs), t - t0) };
  });
}

function summariseStats(stats) {
  const last = stats.at(-1);
  if (!last) return null;
  return {
    clock: last.clock,
    clockStepMs: last.clockStepMs,
    meanMs: last.meanMs,
    p99Ms: last.p99Ms,
    sessionMs: last.sessionMs ?? null,
    postMs: last.postMs ?? null,
    computeMs: last.sessionMs !== undefined ? last.sessionMs - last.postMs : null,
    frames: last.frames,
    meanOfReportsMs: median(stats.map((s) => s.meanMs)),
  };
}

/** `query` (a URL search string, possibly empty) with `name=value` added. */
function withParam(query, name, value) {
  const params = new URLSearchParams(query);
  params.set(name, value);
  return `?${params}`;
}

/** Levels -> file clock, for an input file that the fake microphone loops. */
function alignToFile(levels, wav) {
  const { rate, samples } = readWav(wav);
  const shifted = shiftedTracks(samples, rate);
  const start = 20;
  const alignment = piecewiseAlignment(levels, shifted, { start, length: levels.length - start - 1 });
  return { toFile: fileClock(alignment, samples.length / rate), r: alignment.r, driftMs: alignment.driftMs, loopSeconds: samples.length / rate };
}

function sumCpu(threads) {
  return threads.length ? threads.reduce((a, t) => a + t.cpuMsPer40, 0) : null;
}

/** Final faces as the decoder's own track: lip height at the centre of each face's audio. */
function decoderTrack(faces) {
  const finals = faces.filter((f) => f.final !== false);
  return interpolator(finals.map((f) => (f.index + 0.5) * 0.04), finals.map((f) => f.lipHeight));
}

function analyseSession(s, kind, input) {
  const { origin, spread } = streamOrigin(s.faces, s.sampleRate);
  const frames = drawnOnClocks(s.drawn, origin);
  const outputLeadMs = median(frames.map((f) => (f.render - f.audible) * 1000));
  const base = {
    sampleRate: s.sampleRate,
    streamSeconds: s.streamSeconds,
    drawnFrames: frames.length,
    drawnFps: frames.length / s.streamSeconds,
    faces: s.faces.length,
    renderAheadOfAudibleMs: outputLeadMs,
    audioLatency: s.audioLatency,
    originSpreadMs: spread * 1000,
    levelsDropped: s.dropped,
    errors: s.errors,
    worklet: summariseStats(s.stats),
    audioThreads: s.threads,
    pageCostLine: s.latency,
    transport: s.transport,
  };
  const aligned = alignToFile(s.levels, input.wav);
  base.levelAlignment = { r: aligned.r, driftMs: aligned.driftMs };
  const drawnOn = (clock) => frames.map((f) => ({ t: f[clock], v: f.lipHeight }));
  if (kind === 'bursts') {
    // Burst times are file times; the stream time of a burst is where the file clock says so.
    const probe = [];
    for (let t = 0; t < s.streamSeconds; t += 0.001) probe.push({ t, f: aligned.toFile(t) });
    const toStream = (fileT) => probe.find((p) => Number.isFinite(p.f) && Math.abs(p.f - fileT) < 0.0015)?.t ?? NaN;
    const bursts = input.bursts.map((b) => ({ onset: toStream(b.onset), offset: toStream(b.offset) })).filter((b) => Number.isFinite(b.onset) && Number.isFinite(b.offset) && b.offset > b.onset);
    const faceTrace = s.faces.map((f) => ({ t: f.streamTime, v: f.lipHeight }));
    return {
      ...base,
      drawn: onsets(drawnOn('audible'), bursts),
      drawnRenderClock: onsets(drawnOn('render'), bursts),
      faceStream: onsets(faceTrace, bursts),
    };
  }
  const decoder = decoderTrack(s.faces);
  const speakerOnFile = interpolator(input.speaker.times, input.speaker.heights);
  const speaker = (t) => speakerOnFile(aligned.toFile(t));
  const faceSamples = s.faces.filter((f) => f.final !== false).map((f) => ({ t: (f.index + 0.5) * 0.04, v: f.lipHeight }));
  return {
    ...base,
    clips: input.clips,
    split: input.split,
    drawnVsDecoder: bestLag(drawnOn('audible'), decoder),
    drawnVsDecoderRenderClock: bestLag(drawnOn('render'), decoder),
    drawnVsSpeaker: bestLag(drawnOn('audible'), speaker),
    drawnVsSpeakerRenderClock: bestLag(drawnOn('render'), speaker),
    decoderVsSpeaker: bestLag(faceSamples, speaker),
  };
}

/**
 * Runs the bench: `inputs.aah` from bench/run.mjs (bursts in `aah_bursts48.wav`), GRID clips of
 * `split` ('test' for the figures, 'train' to tune the drawing) from `corpus`. `query` goes to
 * the page (e.g. '?ahead=0.02'); `webDir` serves another copy of the page (default web/).
 */
export async function drawnBench({ repo, work, pkgDir, model, corpus, inputs, quick = false, query = '', split = 'test', webDir, browserArgs = [], log = console.log }) {
  mkdirSync(join(work, 'models'), { recursive: true });
  copyFileSync(model, join(work, 'models', 'default.lsm'));
  const out = { generatedAt: new Date().toISOString(), loadAverageBefore: loadavg(), query, browserArgs, clockNote: 'audible = getOutputTimestamp(); render = the page\'s drawing clock (audio consumed by the worklet)' };
  const bursts = { wav: join(work, 'aah_bursts48.wav'), bursts: inputs.aah.bursts };
  const burstSeconds = readWav(bursts.wav).samples.length / RATE;
  log(`drawn: "aah" bursts, ${burstSeconds.toFixed(1)} s through the page's microphone`);
  out.aah = analyseSession(await pageRun({ repo, work, pkgDir, webDir, browserArgs, wav: bursts.wav, seconds: burstSeconds + 1, query, log }), 'bursts', bursts);
  if (existsSync(join(corpus, 'index.csv'))) {
    const grid = gridInput(corpus, work, quick ? 4 : GRID_CLIPS, split);
    log(`drawn: ${grid.clips.length} GRID ${split} clips, ${grid.seconds.toFixed(1)} s through the page's microphone (faces through shared memory, then the processor replayed)`);
    const played = await pageRun({ repo, work, pkgDir, webDir, browserArgs, wav: grid.wav, seconds: grid.seconds + 1, query, log, replay: true, ab: true });
    out.grid = analyseSession(played, 'speech', grid);
    out.grid.processorReplay = played.replayed;
    out.grid.processorAB = played.processorAB;
    // The same page as on a host without COOP/COEP: the faces posted in batches.
    log(`drawn: the same clips with ?transport=message (the path of a page without cross-origin isolation)`);
    const posted = await pageRun({ repo, work, pkgDir, webDir, browserArgs, wav: grid.wav, seconds: grid.seconds + 1, query: withParam(query, 'transport', 'message'), log, ab: true });
    out.gridMessages = analyseSession(posted, 'speech', grid);
    out.gridMessages.processorAB = posted.processorAB;
  } else {
    out.grid = { skipped: `no corpus at ${corpus}` };
    log(`drawn: GRID part skipped, no corpus at ${corpus} (pass --corpus DIR)`);
  }
  // What the audio thread spends besides our processor: Chromium's graph alone, and the page
  // with the level meter only (no model: the page says so and draws no live face).
  const control = bursts.wav;
  const seconds = quick ? 8 : 20;
  log(`drawn: audio-thread CPU of the graph alone and of the meter-only page, ${seconds} s each`);
  const emptyModels = join(work, 'no-models');
  mkdirSync(emptyModels, { recursive: true });
  const graph = await graphOnly({ repo, pkgDir, webDir, browserArgs, modelDir: emptyModels, wav: control, seconds, log });
  const meter = await pageRun({ repo, work, pkgDir, webDir, browserArgs, wav: control, seconds, query, log, modelDir: emptyModels });
  out.audioThread = {
    graphOnly: { sampleRate: graph.sampleRate, seconds: graph.seconds, cpuMsPer40: sumCpu(graph.threads) },
    meterOnly: { sampleRate: meter.sampleRate, seconds: meter.streamSeconds, cpuMsPer40: sumCpu(meter.threads), worklet: summariseStats(meter.stats) },
    engineAah: { cpuMsPer40: sumCpu(out.aah.audioThreads) },
    engineGrid: out.grid.audioThreads ? { cpuMsPer40: sumCpu(out.grid.audioThreads) } : null,
    engineGridMessages: out.gridMessages ? { cpuMsPer40: sumCpu(out.gridMessages.audioThreads) } : null,
  };
  out.loadAverageAfter = loadavg();
  return out;
}
