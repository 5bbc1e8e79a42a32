// The browser engines' numbers again, in Node: the same wasm and JS (bench/web/engines.js) on
// the same V8, timed with process CPU time instead of the wall clock. On a machine shared with
// other work the browser's clocks count time spent waiting for a core; this does not.
import { readFileSync } from 'node:fs';
import { join } from 'node:path';
import { OurEngine, HeadEngine, WlipEngine, QUANTUM } from './web/engines.js';
import { measureFrontEnd } from './web/frontend.js';
import { summariseRuns } from './web/runs.js';
import { initSync, Synthesizer, FeatureExtractor } from './.work/pkg/lipsync_hmm.js';
import { Training } from '../node_modules/@met4citizen/headaudio/modules/training.mjs';
import * as HEAD from '../node_modules/@met4citizen/headaudio/modules/parameters.mjs';

const cpuMs = () => {
  const u = process.cpuUsage();
  return (u.user + u.system) / 1000;
};

function stats(values) {
  const v = Float64Array.from(values).sort();
  const at = (q) => v[Math.min(v.length - 1, Math.floor(q * v.length))];
  return { mean: v.reduce((a, b) => a + b, 0) / v.length, p50: at(0.5), p99: at(0.99), max: v[v.length - 1], n: v.length };
}

/** headaudio's model records, decoded as Training.loadModel does after its fetch. */
function headModel(path) {
  const bytes = readFileSync(path);
  const buffer = bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.length);
  const training = new Training();
  const model = [];
  for (let pos = 0; pos + HEAD.RECORD_OFFSET <= buffer.byteLength; pos += HEAD.RECORD_OFFSET) {
    model.push(training.decodeBinaryRecord(new Float32Array(buffer, pos, HEAD.RECORD_LEN)));
  }
  return model;
}

/** Feature extraction (batch, streaming) in wasm on this V8; `modelBytes` may be null. */
export function nodeFrontEndBench({ work, samples, rate, modelBytes, runs = 5 }) {
  initSync({ module: new WebAssembly.Module(readFileSync(join(work, 'pkg/lipsync_hmm_bg.wasm'))) });
  return { node: process.version, clock: 'process CPU time', ...measureFrontEnd(FeatureExtractor, { samples, rate, modelBytes, runs, clockMs: cpuMs }) };
}

export function nodeWasmBench({ repo, work, samples, rate, runs = 5, frontEndRuns = 10 }) {
  const ourModule = new WebAssembly.Module(readFileSync(join(work, 'pkg/lipsync_hmm_bg.wasm')));
  initSync({ module: ourModule });
  const modelBytes = readFileSync(join(work, 'model.lsm'));
  const engines = {
    ours: new OurEngine(ourModule, modelBytes, rate),
    headaudio: new HeadEngine(headModel(join(repo, 'node_modules/@met4citizen/headaudio/dist/model-en-mixed.bin')), rate),
    wlipsync: new WlipEngine(new WebAssembly.Module(readFileSync(join(repo, 'node_modules/wlipsync/dist/wlipsync.wasm'))), JSON.parse(readFileSync(join(work, 'wlipsync-profile.json'), 'utf8')), rate),
  };
  const perForty = Math.round((rate * 0.04) / QUANTUM);
  const live = {};
  for (const [name, engine] of Object.entries(engines)) {
    // One untimed run first: V8 tiers wasm and JS up on background threads, which process CPU
    // time would count.
    engine.reset();
    for (let at = 0; at + QUANTUM <= samples.length; at += QUANTUM) engine.step(samples.subarray(at, at + QUANTUM));
    const costs = [];
    for (let r = 0; r < runs; r++) {
      engine.reset();
      for (let at = 0; at + perForty * QUANTUM <= samples.length; at += perForty * QUANTUM) {
        const t0 = cpuMs();
        for (let q = 0; q < perForty; q++) engine.step(samples.subarray(at + q * QUANTUM, at + (q + 1) * QUANTUM));
        costs.push(cpuMs() - t0);
      }
    }
    live[name] = stats(costs);
  }
  engines.ours.free();

  const seconds = samples.length / rate;
  const file = {};
  const parseMs = [];
  for (let r = 0; r < 10; r++) {
    const t0 = cpuMs();
    new Synthesizer(new Uint8Array(modelBytes)).free();
    parseMs.push(cpuMs() - t0);
  }
  const synth = new Synthesizer(new Uint8Array(modelBytes));
  for (const mode of ['exact', 'paper', 'realtime']) {
    synth.synthesize(samples, rate, mode, true, null);
    const times = [];
    for (let r = 0; r < Math.max(3, runs); r++) {
      const t0 = cpuMs();
      synth.synthesize(samples, rate, mode, true, null);
      times.push(cpuMs() - t0);
    }
    file[mode] = summariseRuns(times, seconds);
  }
  synth.free();
  const frontEnd = measureFrontEnd(FeatureExtractor, { samples, rate, modelBytes, runs: frontEndRuns, clockMs: cpuMs });
  return { node: process.version, clock: 'process CPU time', live, file, parse: stats(parseMs), frontEnd, audioSeconds: seconds };
}
