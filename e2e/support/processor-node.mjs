// Runs the page's AudioWorklet processor (web/worklet/processor.js, unchanged) in Node, on the
// same V8 as Chromium, with the globals an AudioWorkletGlobalScope gives it (no performance.now(),
// as in Chromium's worklet), and reports what it allocated per render quantum: V8's sampling
// heap profiler, counting objects the garbage collector has already freed, around `quanta`
// quanta of speech after a warm-up (the JIT's and the first calibration's allocations are not
// per quantum).
//
// Usage: node e2e/support/processor-node.mjs shared|message QUANTA > result.json
import { readFileSync } from 'node:fs';
import { Session } from 'node:inspector/promises';
import { join } from 'node:path';
import { REPO_ROOT, MODEL } from './cli.mjs';
import { ARTIFACTS, readWav } from './audio.mjs';

const QUANTUM = 128;
const WARM_UP_QUANTA = 20_000;

const [transport = 'shared', quantaArg = '30000'] = process.argv.slice(2);
const quanta = Number(quantaArg);
let Processor = null;
let posted = 0;
Object.defineProperty(globalThis, 'performance', { value: undefined, configurable: true });
globalThis.sampleRate = 48000;
globalThis.currentTime = 0;
globalThis.AudioWorkletProcessor = class {
  constructor() {
    this.port = { postMessage: () => { posted++; }, onmessage: null };
  }
};
globalThis.registerProcessor = (name, cls) => {
  Processor = cls;
};
await import(join(REPO_ROOT, 'web/worklet/processor.js'));
const { createFaceRing } = await import(join(REPO_ROOT, 'web/worklet/face-ring.js'));
const { FACE_STRIDE } = await import(join(REPO_ROOT, 'web/lipsync.js'));

const module = new WebAssembly.Module(readFileSync(join(REPO_ROOT, 'web/pkg/lipsync_hmm_bg.wasm')));
const model = new Uint8Array(readFileSync(MODEL));
const ring = transport === 'shared' ? createFaceRing(FACE_STRIDE) : null;
const processor = new Processor({ processorOptions: { module, model, calibrateSeconds: 3, smooth: true, ring, ringStride: FACE_STRIDE } });
const { rate, samples } = readWav(join(ARTIFACTS, 'speech.wav'));
if (rate !== globalThis.sampleRate) throw new Error(`speech.wav is at ${rate} Hz, expected ${globalThis.sampleRate}`);
const block = new Float32Array(QUANTUM);
const inputs = [[block]];
const outputs = [[new Float32Array(QUANTUM)]];
let quantum = 0;
function run(count) {
  for (let q = 0; q < count; q++, quantum++) {
    const offset = (quantum * QUANTUM) % (samples.length - QUANTUM);
    for (let i = 0; i < QUANTUM; i++) block[i] = samples[offset + i];
    if (processor.process(inputs, outputs) !== true) throw new Error(`the processor stopped at quantum ${quantum}`);
  }
}

run(WARM_UP_QUANTA);
const session = new Session();
session.connect();
await session.post('HeapProfiler.startSampling', {
  samplingInterval: 64, includeObjectsCollectedByMajorGC: true, includeObjectsCollectedByMinorGC: true,
});
const postedBefore = posted;
run(quanta);
const { profile } = await session.post('HeapProfiler.stopSampling');
// Bytes allocated by each function itself (not its callees), by file.
const byFile = {};
const bySite = {};
(function walk(node) {
  if (node.selfSize > 0) {
    const file = node.callFrame.url.split('/').pop() || '(native)';
    byFile[file] = (byFile[file] ?? 0) + node.selfSize;
    const site = `${file}:${node.callFrame.lineNumber + 1} ${node.callFrame.functionName}`;
    bySite[site] = (bySite[site] ?? 0) + node.selfSize;
  }
  for (const child of node.children) walk(child);
})(profile.head);
const ringCounts = ring ? Array.from(new Int32Array(ring, 0, 2)) : null;
console.log(JSON.stringify({ transport, quanta, posted: posted - postedBefore, byFile, bySite, ringCounts }));
