// Bench worker: file mode (offline synthesis), model fetch + parse, feature extraction (batch
// and streaming front end), and the per-40 ms cost distribution of the three live engines. A Worker has performance.now() (5 us steps when the
// page is cross-origin isolated), which the AudioWorklet lacks, so percentiles are taken here
// with the same wasm and the same calls as in the worklet.
import { initSync, Synthesizer, FeatureExtractor } from '../.work/pkg/lipsync_hmm.js';
import { OurEngine, HeadEngine, WlipEngine, QUANTUM } from './engines.js';
import { measureFrontEnd } from './frontend.js';
import { summariseRuns } from './runs.js';

function stats(values) {
  const v = Float64Array.from(values).sort();
  const at = (q) => v[Math.min(v.length - 1, Math.floor(q * v.length))];
  const mean = v.reduce((a, b) => a + b, 0) / v.length;
  return { mean, p50: at(0.5), p99: at(0.99), max: v[v.length - 1], n: v.length };
}

function fileMode({ ourModule, modelBytes, samples, rate, reps }) {
  initSync({ module: ourModule });
  const synth = new Synthesizer(new Uint8Array(modelBytes));
  const seconds = samples.length / rate;
  const out = {};
  for (const mode of ['exact', 'paper', 'realtime']) {
    const times = [];
    let faces = 0;
    for (let r = 0; r < reps; r++) {
      const t0 = performance.now();
      const records = synth.synthesize(samples, rate, mode, true, null);
      times.push(performance.now() - t0);
      faces = records.length;
    }
    out[mode] = { ...summariseRuns(times, seconds), records: faces };
  }
  synth.free();
  return out;
}

async function fetchParse({ ourModule, url, reps }) {
  initSync({ module: ourModule });
  const fetchMs = [];
  const parseMs = [];
  for (let r = 0; r < reps; r++) {
    const t0 = performance.now();
    const bytes = new Uint8Array(await (await fetch(url, { cache: 'no-store' })).arrayBuffer());
    const t1 = performance.now();
    const synth = new Synthesizer(bytes);
    const t2 = performance.now();
    synth.free();
    fetchMs.push(t1 - t0);
    parseMs.push(t2 - t1);
  }
  return { fetch: stats(fetchMs), parse: stats(parseMs), crossOriginIsolated: self.crossOriginIsolated };
}

function frontEnd({ ourModule, modelBytes, samples, rate, runs }) {
  initSync({ module: ourModule });
  const clockMs = () => performance.now();
  return { clock: 'performance.now()', crossOriginIsolated: self.crossOriginIsolated, ...measureFrontEnd(FeatureExtractor, { samples, rate, modelBytes, runs, clockMs }) };
}

/** Cost of each 40 ms of audio (the quanta that make it up, timed together). */
function perFrame({ ourModule, modelBytes, headModel, wlipModule, wlipProfile, samples, rate, runs }) {
  const perForty = Math.round((rate * 0.04) / QUANTUM);
  const engines = {
    ours: new OurEngine(ourModule, modelBytes, rate),
    headaudio: new HeadEngine(headModel, rate),
    wlipsync: new WlipEngine(wlipModule, wlipProfile, rate),
  };
  const out = {};
  for (const [name, engine] of Object.entries(engines)) {
    const costs = [];
    for (let r = 0; r < runs; r++) {
      engine.reset();
      for (let at = 0; at + perForty * QUANTUM <= samples.length; at += perForty * QUANTUM) {
        const t0 = performance.now();
        for (let q = 0; q < perForty; q++) {
          const s = at + q * QUANTUM;
          engine.step(samples.subarray(s, s + QUANTUM));
        }
        costs.push(performance.now() - t0);
      }
    }
    out[name] = stats(costs);
  }
  engines.ours.free();
  return { ...out, crossOriginIsolated: self.crossOriginIsolated, quantaPer40ms: perForty };
}

self.onmessage = async (e) => {
  const msg = e.data;
  try {
    let result;
    if (msg.cmd === 'file') result = fileMode(msg);
    else if (msg.cmd === 'fetchparse') result = await fetchParse(msg);
    else if (msg.cmd === 'perframe') result = perFrame(msg);
    else if (msg.cmd === 'frontend') result = frontEnd(msg);
    self.postMessage({ cmd: msg.cmd, result });
  } catch (err) {
    self.postMessage({ cmd: msg.cmd, error: `${err?.message ?? err}\n${err?.stack ?? ''}` });
  }
};
