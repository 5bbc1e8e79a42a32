// The demo's AudioWorklet processor (web/worklet/processor.js, unchanged) driven quantum by quantum
// in a module Worker of the live page. Chromium's AudioWorklet has only Date.now(), whose 1 ms
// steps cannot time a 20 us quantum (and which, with the fake audio devices of headless Chromium,
// are phase-locked to the render callbacks); here the same code runs on the same recording while
// the page draws its live face, and bench/drawn.mjs reads this thread's CPU time from the kernel
// around each phase:
// - 'shared': real-time pace, bursts of four quanta as an audio callback delivers them, faces
//   and levels written to a shared ring (face-ring.js) as in a cross-origin isolated page;
// - 'message': the same with the faces posted in batches (the page without COOP/COEP), its port
//   handed to the page so every message crosses threads as in the worklet;
// - 'silent': the message path with a port that drops messages: the posting's share;
// - 'tight': the shared path's quanta back to back, as the engine benchmarks run;
// - 'pacing': the real-time loop alone, without the processor (what the Worker's own timers cost).
// performance.now() (5 us steps: the page is cross-origin isolated) also times every quantum.
// The phases run in short blocks, taking turns, so that a change of the machine's load falls on
// all of them alike; each phase's processor keeps its stream from block to block.
//
// In:  {cmd: 'init', module, model, samples, rate, port, ring, ringStride}, then
//      {cmd: 'block', name, seconds} as often as wanted, then {cmd: 'results'}
// Out: {cmd: 'init'}, {cmd: 'block', result: {name, quanta}},
//      {cmd: 'results', result: {[name]: {name, quanta, frames, perFrameMs, wallSeconds}}}

const QUANTUM = 128;
const BURST = 4;

let Processor = null;
let job = null;
globalThis.AudioWorkletProcessor = class {
  constructor() {
    this.port = globalThis.replayPort;
  }
};
globalThis.registerProcessor = (name, cls) => {
  Processor = cls;
};

function summary(values) {
  const v = Float64Array.from(values).sort();
  const at = (q) => v[Math.min(v.length - 1, Math.floor(q * v.length))];
  return { mean: v.reduce((a, b) => a + b, 0) / v.length, p50: at(0.5), p99: at(0.99), max: v[v.length - 1], n: v.length };
}

/** One phase's processor and its stream, kept across its blocks. */
const streams = new Map();

function streamFor(name) {
  if (streams.has(name)) return streams.get(name);
  const { module, model, port, ring, ringStride } = job;
  globalThis.replayPort = name === 'silent' ? { postMessage() {}, onmessage: null } : port;
  const shared = name === 'shared' || name === 'tight';
  const stream = {
    processor: new Processor({
      processorOptions: { module, model, calibrateSeconds: 3, smooth: true, ring: shared ? ring : null, ringStride },
    }),
    quantum: 0,
    perFrame: [],
    frameMs: 0,
    frameSamples: 0,
    wallSeconds: 0,
  };
  streams.set(name, stream);
  return stream;
}

/** Feeds the next `seconds` of the recording (looped) to phase `name`'s processor. */
async function block(name, seconds) {
  const { samples, rate } = job;
  const stream = streamFor(name);
  const input = [[new Float32Array(QUANTUM)]];
  const output = [[new Float32Array(QUANTUM)]];
  const perFrameSamples = 0.04 * rate;
  const total = Math.floor((seconds * rate) / QUANTUM);
  const started = performance.now();
  for (let q = 0; q < total; q++) {
    const offset = (stream.quantum * QUANTUM) % (samples.length - QUANTUM);
    input[0][0].set(samples.subarray(offset, offset + QUANTUM));
    globalThis.currentFrame = stream.quantum * QUANTUM;
    globalThis.currentTime = globalThis.currentFrame / rate;
    const t0 = performance.now();
    if (name !== 'pacing') stream.processor.process(input, output);
    stream.frameMs += performance.now() - t0;
    stream.quantum++;
    stream.frameSamples += QUANTUM;
    if (stream.frameSamples >= perFrameSamples) {
      stream.perFrame.push(stream.frameMs);
      stream.frameMs = 0;
      stream.frameSamples -= perFrameSamples;
    }
    if (name !== 'tight' && q % BURST === BURST - 1) {
      // Wait until the audio clock is due, as a real-time callback would.
      const due = started + ((q + 1) * QUANTUM * 1000) / rate;
      const wait = due - performance.now();
      if (wait > 0) await new Promise((resolve) => setTimeout(resolve, wait));
    }
  }
  stream.wallSeconds += (performance.now() - started) / 1000;
  return { name, quanta: total };
}

/** Every phase's per-40 ms times over all its blocks. */
function results() {
  const out = {};
  for (const [name, stream] of streams) {
    out[name] = { name, quanta: stream.quantum, frames: stream.perFrame.length, perFrameMs: summary(stream.perFrame), wallSeconds: stream.wallSeconds };
  }
  return out;
}

self.onmessage = async ({ data }) => {
  try {
    if (data.cmd === 'init') {
      job = data;
      globalThis.sampleRate = data.rate;
      globalThis.replayPort = data.port;
      if (!Processor) await import('/worklet/processor.js');
      self.postMessage({ cmd: 'init' });
    } else if (data.cmd === 'block') {
      self.postMessage({ cmd: 'block', result: await block(data.name, data.seconds) });
    } else if (data.cmd === 'results') {
      self.postMessage({ cmd: 'results', result: results() });
    }
  } catch (err) {
    self.postMessage({ cmd: data.cmd, error: `${err?.message ?? err}\n${err?.stack ?? ''}` });
  }
};
