// The three live lip-sync engines behind one interface, for the AudioWorklet and the Worker:
//   step(block)  the work their audio-thread processor does for one quantum (what is timed);
//   post(dtMs)   the work their page does to turn that into a mouth (smoothing, animation);
//   opening()    the current mouth opening, in the engine's own units.
// Each is driven exactly as its own processor drives it; only the AudioWorkletNode wrapper is
// left out, so all three run on the same samples in the same thread.

// Relative paths, so the same module loads in the page (bench/serve.mjs maps them) and in Node.
import { initSync, LiveSynth, faceStride } from '../.work/pkg/lipsync_hmm.js';
import { Processor } from '../../node_modules/@met4citizen/headaudio/modules/processor.mjs';

let ourWasm = null;

/** Instantiates our wasm module once per global scope. */
export function initOurs(module) {
  if (!ourWasm) ourWasm = initSync({ module });
  return ourWasm;
}

/**
 * lipsync-hmm: `LiveSynth` in wasm, a decision per 40 ms and provisional faces between them;
 * opening = inner lip height. `decisionCount` counts the 40 ms decisions alone, the clock the
 * soak checks the faces against.
 */
export class OurEngine {
  constructor(module, modelBytes, rate, smooth = true) {
    this.wasm = initOurs(module);
    this.synth = new LiveSynth(new Uint8Array(modelBytes), rate, 0, smooth);
    this.stride = faceStride();
    this.capacity = this.synth.input_capacity();
    this.faceCount = 0;
    this.decisionCount = 0;
    this.lastOpening = 0;
    this.views();
  }

  views() {
    const buffer = this.wasm.memory.buffer;
    this.input = new Float32Array(buffer, this.synth.input_ptr(), this.capacity);
    this.faces = new Float32Array(buffer, this.synth.faces_ptr(), 32 * this.stride);
  }

  reset() {
    this.synth.reset();
    this.faceCount = 0;
    this.decisionCount = 0;
    this.lastOpening = 0;
  }

  step(block) {
    if (this.input.buffer !== this.wasm.memory.buffer) this.views();
    this.input.set(block);
    const n = this.synth.process(block.length);
    if (n > 0) {
      this.faceCount += n;
      // The last number of a record is its kind: 0 a decision, 1 a provisional face.
      for (let i = 0; i < n; i++) if (this.faces[(i + 1) * this.stride - 1] === 0) this.decisionCount++;
      this.lastOpening = this.faces[(n - 1) * this.stride + 1];
    }
    return n;
  }

  post() {}

  opening() {
    return this.lastOpening;
  }

  memoryBytes() {
    return this.wasm.memory.buffer.byteLength;
  }

  dropped() {
    return this.synth.dropped();
  }

  free() {
    this.synth.free();
  }
}

// HeadAudio's parameter defaults (HeadWorklet.parameterDescriptors), which its worklet merges
// into the processor's options.
const HEAD_DEFAULTS = {
  timerReset: -9999,
  vadMode: 1,
  vadGateActiveDb: -40,
  vadGateActiveMs: 10,
  vadGateInactiveDb: -50,
  vadGateInactiveMs: 10,
  silMode: 1,
  silCalibrationWindowSec: 3.0,
  silSensitivity: 1.2,
  speakerMeanHz: 150,
};
const HEAD_SIL = 14;
// HeadAudio node: per-viseme maxima and its easing (HeadAudio.update).
const HEAD_MAXS = [0.65, 0.65, 0.65, 0.65, 0.65, 0.75, 0.65, 0.65, 0.65, 0.75, 0.65, 0.65, 0.65, 0.65, 0.65];
function headEasing() {
  const k = 5;
  const base = (t) => 1 / (1 + Math.exp(-k * t)) - 0.5;
  const corr = 0.5 / base(1);
  return (t) => corr * base(2 * Math.max(Math.min(t, 1), 0) - 1) + 0.5;
}

/** @met4citizen/headaudio: its Processor (MFCC + Gaussian prototypes); opening = the largest
 * non-silent viseme value its node's update() animation gives. */
export class HeadEngine {
  constructor(model, rate) {
    this.model = model;
    this.rate = rate;
    this.easing = headEasing();
    this.reset();
  }

  reset() {
    const port = { postMessage: (m) => this.message(m) };
    this.proc = new Processor(
      { ...HEAD_DEFAULTS, sampleRate: this.rate, processorOptions: {}, parameterData: {} },
      { port },
    );
    this.proc.classifier.import({ model: this.model });
    this.active = -1;
    this.alphas = new Float64Array(15);
    this.events = 0;
  }

  message(m) {
    this.events++;
    if (m.event === 'viseme' && m.viseme !== undefined && m.viseme !== null) {
      this.active = m.viseme === HEAD_SIL ? -1 : m.viseme;
    } else if (m.event === 'ended') {
      this.active = -1;
    }
  }

  step(block) {
    this.proc.process(block);
  }

  post(dtMs) {
    const da = dtMs / 100;
    for (let i = 0; i < 15; i++) {
      let a = this.alphas[i];
      if (i === this.active) {
        if (a < 1) a = a + da > 0.99 ? 1 : a + da;
      } else if (a > 0) {
        a = a - da < 0.01 ? 0 : a - da;
      }
      this.alphas[i] = a;
    }
  }

  opening() {
    let best = 0;
    for (let i = 0; i < 15; i++) {
      if (i !== HEAD_SIL && this.alphas[i] > 0) best = Math.max(best, HEAD_MAXS[i] * this.easing(this.alphas[i]));
    }
    return best;
  }
}

// wlipsync's node smoothing (its SmoothDamp), from dist/wlipsync.js.
function smoothDamp(current, target, velocity, smoothTime, dt) {
  const o = 2 / smoothTime;
  const s = o * dt;
  const c = 1 / (1 + s + 0.48 * s * s + 0.235 * s * s * s);
  const l = current - target;
  const u = (velocity + o * l) * dt;
  return { value: target + (l + u) * c, velocity: (velocity - o * u) * c };
}

/** wlipsync: its C/wasm MFCC matcher, driven as dist/audio-processor.js drives it (block size
 * 512); opening = the node's smoothed volume. */
export class WlipEngine {
  constructor(module, profile, rate) {
    this.module = module;
    this.profile = profile;
    this.rate = rate;
    this.blockSize = 512;
    this.minVolume = -2.5;
    this.maxVolume = -1.5;
    this.smoothness = 0.05;
    this.reset();
  }

  reset() {
    const p = this.profile;
    this.memory = new WebAssembly.Memory({ initial: 4 });
    const z = (this.exports = new WebAssembly.Instance(this.module, { env: { memory: this.memory } }).exports);
    const E = p.mfccs.length;
    const at = z.load_profile(p.targetSampleRate, p.sampleCount, p.melFilterBankChannels, p.compareMethod, E, p.mfccDataCount, p.useStandardization ? 1 : 0);
    if (!p.means) {
      const view = new DataView(this.memory.buffer, at, E * p.mfccDataCount * 12 * 4);
      let off = 0;
      for (const m of p.mfccs) for (const d of m.mfccCalibrationDataList) for (const v of d.array) {
        view.setFloat32(off, v, true);
        off += 4;
      }
      z.precompute_profile();
    }
    z.set_input(this.rate);
    this.size = z.get_input_buffer_size();
    this.views();
    this.index = 0;
    this.lastIndex = 0;
    this.pending = null;
    this.volume = 0;
    this.velocity = 0;
    this.sinceEvent = 0;
    this.events = 0;
  }

  views() {
    this.input = new Float32Array(this.memory.buffer, this.exports.get_input_buffer(), this.size);
    this.volumeView = new DataView(this.memory.buffer, this.exports.get_volume_ptr(), 4);
  }

  step(block) {
    if (this.input.buffer !== this.memory.buffer) this.views();
    const input = this.input;
    for (let i = 0; i < block.length; i++) {
      input[this.index] = block[i];
      this.index = (this.index + 1) % this.size;
    }
    if ((this.index + this.size - this.lastIndex) % this.size === this.blockSize) {
      const viseme = this.exports.execute(this.index);
      this.pending = { viseme, volume: this.volumeView.getFloat32(0, true) };
      this.events++;
      this.lastIndex = this.index;
    }
  }

  post(dtMs) {
    this.sinceEvent += dtMs / 1000;
    if (!this.pending) return;
    const raw = Number.isNaN(this.pending.volume) ? 0 : this.pending.volume;
    let target = (Math.log10(raw) - this.minVolume) / (this.maxVolume - this.minVolume);
    target = Math.max(Math.min(target, 1), 0);
    const r = smoothDamp(this.volume, target, this.velocity, this.smoothness, this.sinceEvent);
    this.volume = r.value;
    this.velocity = r.velocity;
    this.sinceEvent = 0;
    this.pending = null;
  }

  opening() {
    return this.volume;
  }
}

export const QUANTUM = 128;

/** Runs `engine.step` over `samples` in quanta; the caller times it. */
export function runSteps(engine, samples) {
  for (let at = 0; at + QUANTUM <= samples.length; at += QUANTUM) {
    engine.step(samples.subarray(at, at + QUANTUM));
  }
}

/** Mouth opening after every quantum, with the page-side work (smoothing, animation) done as
 * the quantum ends. */
export function trace(engine, samples, rate) {
  const n = Math.floor(samples.length / QUANTUM);
  const out = new Float32Array(n);
  const dt = (QUANTUM * 1000) / rate;
  for (let q = 0; q < n; q++) {
    engine.step(samples.subarray(q * QUANTUM, (q + 1) * QUANTUM));
    engine.post(dt);
    out[q] = engine.opening();
  }
  return out;
}
