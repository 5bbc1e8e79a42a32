// The demo's AudioWorklet processor (web/worklet/processor.js, unchanged) driven quantum by quantum
// in a module Worker of the live page. Chromium's AudioWorklet has only Date.now(), whose 1 ms
// steps cannot time a 20 us quantum (and which, with the fake audio devices of headless Chromium,
// are phase-locked to the render callbacks); here the same code runs on the same recording while
// the page draws its live face, and bench/drawn.mjs reads this thread's CPU time from the kernel
// around each phase:
// - 'paced': real-time pace, bursts of four quanta as an audio callback delivers them, its port
//   handed to the page so every message crosses threads as in the worklet;
// - 'silent': the same without posting (a port that drops messages): the messages' share;
// - 'tight': the same quanta back to back, as the engine benchmarks run;
// - 'pacing': the real-time loop alone, without the processor (what the Worker's own timers cost).
// performance.now() (5 us steps: the page is cross-origin isolated) also times every quantum.
//
// In:  {cmd: 'init', module, model, samples, rate, port}, then {cmd: 'phase', name, seconds}
// Out: {cmd: 'init'}, {cmd: 'phase', result: {name, quanta, frames, perFrameMs, wallSeconds}}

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

/** Feeds `seconds` of the recording (looped) to a new processor. */
async function phase(name, seconds) {
  const { module, model, samples, rate, port } = job;
  globalThis.currentFrame = 0;
  globalThis.currentTime = 0;
  globalThis.replayPort = name === 'silent' ? { postMessage() {}, onmessage: null } : port;
  const processor = new Processor({ processorOptions: { module, model, calibrateSeconds: 3, smooth: true } });
  const input = [[new Float32Array(QUANTUM)]];
  const output = [[new Float32Array(QUANTUM)]];
  const perFrame = [];
  const perFrameSamples = 0.04 * rate;
  let frameMs = 0;
  let frameSamples = 0;
  const total = Math.floor((seconds * rate) / QUANTUM);
  const started = performance.now();
  for (let q = 0; q < total; q++) {
    const offset = (q * QUANTUM) % (samples.length - QUANTUM);
    input[0][0].set(samples.subarray(offset, offset + QUANTUM));
    const t0 = performance.now();
    if (name !== 'pacing') processor.process(input, output);
    frameMs += performance.now() - t0;
    globalThis.currentFrame += QUANTUM;
    globalThis.currentTime = globalThis.currentFrame / rate;
    frameSamples += QUANTUM;
    if (frameSamples >= perFrameSamples) {
      perFrame.push(frameMs);
      frameMs = 0;
      frameSamples -= perFrameSamples;
    }
    if (name !== 'tight' && q % BURST === BURST - 1) {
      // Wait until the audio clock is due, as a real-time callback would.
      const due = started + ((q + 1) * QUANTUM * 1000) / rate;
      const wait = due - performance.now();
      if (wait > 0) await new Promise((resolve) => setTimeout(resolve, wait));
    }
  }
  return { name, quanta: total, frames: perFrame.length, perFrameMs: summary(perFrame), wallSeconds: (performance.now() - started) / 1000 };
}

self.onmessage = async ({ data }) => {
  try {
    if (data.cmd === 'init') {
      job = data;
      globalThis.sampleRate = data.rate;
      globalThis.replayPort = data.port;
      if (!Processor) await import('/worklet/processor.js');
      self.postMessage({ cmd: 'init' });
    } else if (data.cmd === 'phase') {
      self.postMessage({ cmd: 'phase', result: await phase(data.name, data.seconds) });
    }
  } catch (err) {
    self.postMessage({ cmd: data.cmd, error: `${err?.message ?? err}\n${err?.stack ?? ''}` });
  }
};
