// What real-time pacing costs the page's AudioWorklet processor: one or more builds of
// web/worklet/processor.js run in Node (the same V8 as Chromium, the worklet's globals, no
// performance.now()) on GRID speech, quantum by quantum, either paced as an audio callback
// delivers them (bursts of 4 quanta at the audio clock's rate, the thread sleeping between) or
// back to back, the phases taking turns in 1 s blocks; this thread's CPU time from the kernel
// (/proc schedstat). Paced minus the pacing loop alone, against back to back, is what the
// processor pays for running with cold caches between callbacks.
//
//   node bench/drawn-pacing.mjs [--rounds 10] NAME=WEBDIR [NAME=WEBDIR ...]
//
// WEBDIR is a copy of web/ with its wasm build in WEBDIR/pkg. The speech is the drawn-mouth
// bench's GRID input (bench/.work/drawn_grid48.wav: run `npm run bench -- --only drawn` first).
import { existsSync, readFileSync } from 'node:fs';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';
import { readWav } from '../e2e/support/audio.mjs';

const QUANTUM = 128;
const BURST = 4;
const repo = resolve(dirname(fileURLToPath(import.meta.url)), '..');
const wav = join(repo, 'bench/.work/drawn_grid48.wav');

const args = process.argv.slice(2);
let rounds = 10;
const builds = [];
for (let i = 0; i < args.length; i++) {
  if (args[i] === '--rounds') rounds = Number(args[++i]);
  else {
    const [name, dir] = args[i].split(/=(.*)/s);
    if (!dir) throw new Error(`NAME=WEBDIR expected, got ${args[i]}`);
    builds.push({ name, dir: resolve(dir) });
  }
}
if (builds.length === 0) throw new Error('usage: node bench/drawn-pacing.mjs [--rounds N] NAME=WEBDIR ...');
if (!existsSync(wav)) throw new Error(`${wav} is missing: run npm run bench -- --only drawn first`);
const { rate, samples } = readWav(wav);

Object.defineProperty(globalThis, 'performance', { value: undefined, configurable: true });
globalThis.sampleRate = rate;
globalThis.currentTime = 0;
let Processor = null;
const errors = [];
globalThis.AudioWorkletProcessor = class {
  constructor() {
    this.port = { postMessage: (m) => { if (m.type === 'error' || m.type === 'model-error') errors.push(m.message); }, onmessage: null };
  }
};
globalThis.registerProcessor = (name, cls) => {
  Processor = cls;
};

const model = new Uint8Array(readFileSync(join(repo, 'models/default.lsm')));
for (const b of builds) {
  // Each build's own glue and wasm instance (processor.js imports ../pkg/ relative to itself).
  await import(join(b.dir, 'worklet/processor.js'));
  const { createFaceRing } = await import(join(b.dir, 'worklet/face-ring.js'));
  const { FACE_STRIDE } = await import(join(b.dir, 'lipsync.js'));
  const module = new WebAssembly.Module(readFileSync(join(b.dir, 'pkg/lipsync_hmm_bg.wasm')));
  b.processor = new Processor({ processorOptions: { module, model, calibrateSeconds: 3, smooth: true, ring: createFaceRing(FACE_STRIDE), ringStride: FACE_STRIDE } });
  b.quantum = 0;
}
if (errors.length) throw new Error(errors.join('; '));

const cpuNs = () => Number(readFileSync(`/proc/self/task/${process.pid}/schedstat`, 'utf8').split(' ')[0]);
const block = new Float32Array(QUANTUM);
const inputs = [[block]];
const outputs = [[new Float32Array(QUANTUM)]];
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

/** `seconds` of audio through build `b` (null: the loop alone), paced or back to back. */
async function run(b, seconds, paced) {
  const total = Math.floor((seconds * rate) / QUANTUM);
  const t0 = Date.now();
  for (let i = 0; i < total; i++) {
    if (b) {
      const offset = (b.quantum * QUANTUM) % (samples.length - QUANTUM);
      block.set(samples.subarray(offset, offset + QUANTUM));
      b.quantum++;
      if (b.processor.process(inputs, outputs) !== true) throw new Error(`${b.name}: the processor stopped: ${errors.join('; ')}`);
    }
    if (paced && i % BURST === BURST - 1) {
      const wait = t0 + ((i + 1) * QUANTUM * 1000) / rate - Date.now();
      if (wait > 0) await sleep(wait);
    }
  }
}

const phases = [{ name: 'pacing loop', build: null, paced: true }];
for (const b of builds) phases.push({ name: `${b.name} paced`, build: b, paced: true }, { name: `${b.name} back to back`, build: b, paced: false });
for (const p of phases) p.ns = 0;
// Warm-up: the JIT, the wasm tiers and the first calibration are not per quantum.
for (const b of builds) await run(b, 5, false);
for (let r = 0; r < rounds; r++) {
  for (let k = 0; k < phases.length; k++) {
    const p = phases[(k + r) % phases.length];
    const before = cpuNs();
    await run(p.build, 1, p.paced);
    p.ns += cpuNs() - before;
  }
}
const per40 = (p) => p.ns / 1e6 / (rounds / 0.04);
const loop = per40(phases[0]);
console.log(`CPU ms per 40 ms of audio (${rate} Hz, ${rounds} x 1 s per phase): the pacing loop alone ${loop.toFixed(3)}`);
for (const b of builds) {
  const paced = per40(phases.find((p) => p.build === b && p.paced)) - loop;
  const tight = per40(phases.find((p) => p.build === b && !p.paced));
  console.log(`  ${b.name}: paced ${paced.toFixed(3)} (less the loop), back to back ${tight.toFixed(3)}, ratio ${(paced / tight).toFixed(2)}`);
}
