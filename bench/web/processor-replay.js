// The demo's AudioWorklet processor (web/worklet/processor.js, unchanged) driven quantum by quantum
// in a module Worker of the live page, with performance.now() (5 us steps: the page is
// cross-origin isolated). Chromium's AudioWorklet has only Date.now(), whose 1 ms steps cannot
// time a 20 us quantum; here the same code runs on the same recording at the real-time pace, in
// bursts of four quanta as an audio callback delivers them, while the page draws its live face.
// Its port is handed to the page, so every message it posts crosses threads as in the worklet.
//
// In:  {cmd: 'run', module, model, samples, rate, seconds, port}
// Out: {cmd: 'run', result: {quanta, frames, perFrameMs: {mean, p50, p99, max}, tight: {...}}},
// `tight` being the same quanta run back to back afterwards (the tight-loop figure).

const QUANTUM = 128;
const BURST = 4;

let Processor = null;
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

/** Feeds `seconds` of `samples` (looped) to a new processor; `paced`: in real time. */
async function drive({ module, model, samples, rate, seconds }, paced) {
  globalThis.currentFrame = 0;
  globalThis.currentTime = 0;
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
    processor.process(input, output);
    frameMs += performance.now() - t0;
    globalThis.currentFrame += QUANTUM;
    globalThis.currentTime = globalThis.currentFrame / rate;
    frameSamples += QUANTUM;
    if (frameSamples >= perFrameSamples) {
      perFrame.push(frameMs);
      frameMs = 0;
      frameSamples -= perFrameSamples;
    }
    if (paced && q % BURST === BURST - 1) {
      // Wait until the audio clock is due, as a real-time callback would.
      const due = started + ((q + 1) * QUANTUM * 1000) / rate;
      const wait = due - performance.now();
      if (wait > 0) await new Promise((resolve) => setTimeout(resolve, wait));
    }
  }
  return { quanta: total, frames: perFrame.length, perFrameMs: summary(perFrame), wallSeconds: (performance.now() - started) / 1000 };
}

async function run(job) {
  globalThis.sampleRate = job.rate;
  globalThis.replayPort = job.port;
  if (!Processor) await import('/worklet/processor.js');
  const paced = await drive(job, true);
  // The same quanta again back to back: the tight-loop figure of this very code and thread.
  const tight = await drive(job, false);
  return { ...paced, tight: { frames: tight.frames, perFrameMs: tight.perFrameMs } };
}

self.onmessage = async ({ data }) => {
  try {
    self.postMessage({ cmd: data.cmd, result: await run(data) });
  } catch (err) {
    self.postMessage({ cmd: data.cmd, error: `${err?.message ?? err}\n${err?.stack ?? ''}` });
  }
};
