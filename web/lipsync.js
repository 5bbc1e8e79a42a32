// lipsync-hmm for web pages: live lip sync from any audio node, offline synthesis of files and
// the face renderer, as ES modules. See docs/js-api.md.

import { createEyes, drawFace, SHAPE_LENGTH } from './face.js';
import { LiveTrack, StreamClock } from './live-track.js';

export { createEyes, drawFace, LiveTrack, SHAPE_LENGTH, StreamClock };

/** Seconds of audio one face covers (25 faces per second). */
export const FACE_SECONDS = 0.04;
/** Names of the `source` numbers of a face record. */
export const SOURCES = ['silence', 'sequence', 'state'];
/** Numbers before the shape in a face record. */
const HEADER = 7;
/** Numbers after the shape in a face record: audio_end_ms, kind. */
const TRAILER = 2;
/** Values of the `grid` option of createLipSync. */
const GRIDS = ['fine', 'face'];

const DEFAULT_WASM_URL = new URL('./pkg/lipsync_hmm_bg.wasm', import.meta.url);
const modules = new Map();

// The smallest module using a SIMD instruction (a function returning i32x4.splat(0)): the
// engine is built with wasm simd128, and a browser without it would otherwise fail with an
// opaque CompileError.
const SIMD_PROBE = new Uint8Array([
  0x00, 0x61, 0x73, 0x6d, 0x01, 0x00, 0x00, 0x00, 0x01, 0x05, 0x01, 0x60, 0x00, 0x01, 0x7b,
  0x03, 0x02, 0x01, 0x00, 0x0a, 0x08, 0x01, 0x06, 0x00, 0x41, 0x00, 0xfd, 0x11, 0x0b,
]);

/** Whether this browser runs WebAssembly SIMD, which the engine needs. */
export function supportsEngine() {
  return typeof WebAssembly === 'object' && WebAssembly.validate(SIMD_PROBE);
}

/** Compiles the engine's wasm module once per URL (streaming when served as application/wasm). */
export function compileEngine(url = DEFAULT_WASM_URL) {
  const key = String(url);
  if (!modules.has(key)) {
    const compiled = (async () => {
      if (!supportsEngine()) {
        throw new Error('this browser lacks WebAssembly SIMD (it needs Chrome 91, Firefox 89, Safari 16.4 or later)');
      }
      const response = await fetch(url);
      if (!response.ok) throw new Error(`could not load ${url}: HTTP ${response.status}`);
      if (response.headers.get('Content-Type') === 'application/wasm') return WebAssembly.compileStreaming(response);
      return WebAssembly.compile(await response.arrayBuffer());
    })();
    compiled.catch(() => modules.delete(key));
    modules.set(key, compiled);
  }
  return modules.get(key);
}

/** Fetches a model file (.lsm) as bytes. */
export async function loadModel(url) {
  const response = await fetch(url);
  if (!response.ok) throw new Error(`could not load the model ${url}: HTTP ${response.status}`);
  return new Uint8Array(await response.arrayBuffer());
}

/**
 * One face record (a Float32Array slice) as an object; `shape` is a copy of its 54 numbers.
 * `time` is the start of the face's 40 ms, `audioEnd` (seconds) the end of the audio it has
 * heard, `final` false for a provisional face between two 40 ms decisions (live only).
 */
export function faceFromRecord(record, offset = 0) {
  const tail = offset + HEADER + SHAPE_LENGTH;
  return {
    index: record[offset],
    time: record[offset] * FACE_SECONDS,
    audioEnd: record[tail] / 1000,
    final: record[tail + 1] === 0,
    lipHeight: record[offset + 1],
    lipWidth: record[offset + 2],
    source: SOURCES[record[offset + 3]] ?? 'silence',
    unit: record[offset + 4],
    position: record[offset + 5],
    logProb: record[offset + 6],
    shape: Float32Array.from(record.subarray(offset + HEADER, offset + HEADER + SHAPE_LENGTH)),
  };
}

/** All faces of a flat track of records. */
export function facesFromTrack(flat, stride = HEADER + SHAPE_LENGTH + TRAILER) {
  const faces = [];
  for (let offset = 0; offset + stride <= flat.length; offset += stride) faces.push(faceFromRecord(flat, offset));
  return faces;
}

/**
 * Live lip sync: an AudioNode-like wrapper of the 'lipsync-processor' AudioWorkletNode. Connect
 * a source to `node.input` (or call `source.connect(lipSync.input)`), set `onface`.
 */
export class LipSyncNode {
  constructor(node, info) {
    this.node = node;
    this.info = info;
    this.epoch = 0;
    /**
     * Called with each face: {index, time, audioEnd, final, contextTime, lipHeight, ..., shape,
     * calibration}. `time` = `audioEnd`: the stream time (seconds) at which the audio the face
     * has heard ends. With the default `grid: 'fine'` a provisional face (`final` false) comes
     * every 10 ms between the 40 ms decisions (`final` true, the 25 fps track).
     */
    this.onface = null;
    /** Called with batches of 10 ms RMS levels: (first, levels, count). */
    this.onlevels = null;
    /** Called about once a second with {meanMs, p99Ms, batches, dropped, calibration}. */
    this.onstats = null;
    /** Called once with a message when the worklet fails. */
    this.onerror = null;
    node.port.onmessage = ({ data }) => this.dispatch(data);
  }

  dispatch(data) {
    if (data.type === 'face') {
      if (data.epoch !== this.epoch) return;
      // The levels completed since the last message travel with the face.
      if (data.levelsCount > 0) this.onlevels?.(data.levelsFirst, data.levels, data.levelsCount);
      if (!this.onface) return;
      const face = faceFromRecord(data.record);
      face.time = face.audioEnd;
      face.contextTime = data.contextTime;
      face.streamTime = data.streamTime;
      face.calibration = data.calibration;
      this.onface(face);
    } else if (data.type === 'levels') {
      if (data.epoch === this.epoch) this.onlevels?.(data.first, data.levels, data.count);
    } else if (data.type === 'stats') {
      this.onstats?.(data);
    } else if (data.type === 'error') {
      this.onerror?.(`audio worklet (${data.where}): ${data.message}`);
    }
  }

  /** The node to connect sources to. */
  get input() {
    return this.node;
  }

  /** Whether a model runs (false: level meter only). */
  get hasModel() {
    return this.info.synth;
  }

  connect(...args) {
    return this.node.connect(...args);
  }

  disconnect(...args) {
    return this.node.disconnect(...args);
  }

  /**
   * Starts over: face 0 and level 0 are the next quantum. `calibrateSeconds` > 0 calibrates on
   * that much speech first (the paper); 0 adapts continuously.
   */
  reset({ calibrateSeconds, smooth = true } = {}) {
    this.epoch++;
    this.node.port.postMessage({ type: 'reset', epoch: this.epoch, calibrateSeconds, smooth });
    return this.epoch;
  }
}

/**
 * Creates live lip sync in `audioContext`. `model`: the .lsm bytes (Uint8Array or ArrayBuffer),
 * or null for the level meter only. Rejects with the model's own message if it is not usable.
 * `grid`: 'fine' (default) delivers a face every 10 ms (provisional faces between the 40 ms
 * decisions), 'face' the 40 ms decisions only.
 *
 * @param {BaseAudioContext} audioContext
 * @param {{model: Uint8Array|ArrayBuffer|null, calibrateSeconds?: number, smooth?: boolean,
 *          grid?: 'fine'|'face', wasmModule?: WebAssembly.Module}} options
 * @returns {Promise<LipSyncNode>}
 */
export async function createLipSync(audioContext, { model, calibrateSeconds = 0, smooth = true, grid = 'fine', wasmModule } = {}) {
  if (!GRIDS.includes(grid)) throw new TypeError(`createLipSync: grid must be 'fine' or 'face', not ${JSON.stringify(grid)}`);
  const module = wasmModule ?? (await compileEngine());
  await audioContext.audioWorklet.addModule(new URL('./worklet/processor.js', import.meta.url));
  const bytes = model ? new Uint8Array(model instanceof ArrayBuffer ? model : model.buffer, model.byteOffset ?? 0, model.byteLength) : null;
  const node = new AudioWorkletNode(audioContext, 'lipsync-processor', {
    numberOfInputs: 1,
    numberOfOutputs: 1,
    outputChannelCount: [1],
    channelCount: 1,
    channelCountMode: 'explicit',
    channelInterpretation: 'speakers',
    processorOptions: { module, model: bytes ? bytes.slice() : null, calibrateSeconds, smooth, grid },
  });
  const info = await new Promise((resolve, reject) => {
    let modelError = null;
    node.port.onmessage = ({ data }) => {
      if (data.type === 'model-error') modelError = data.message;
      else if (data.type === 'ready') {
        if (modelError) reject(new Error(`the model cannot be used: ${modelError}`));
        else resolve(data);
      } else if (data.type === 'error') reject(new Error(`audio worklet (${data.where}): ${data.message}`));
    };
    node.onprocessorerror = () => reject(new Error('audio worklet stopped with an uncaught error'));
  });
  const lipSync = new LipSyncNode(node, info);
  node.onprocessorerror = () => lipSync.onerror?.('audio worklet stopped with an uncaught error');
  return lipSync;
}

/** Offline synthesis in a module Web Worker, with one parsed model. */
export class OfflineSynthesizer {
  /** Resolves when the model is parsed; rejects with the model's own message if it is bad. */
  static async create(model, wasmUrl = DEFAULT_WASM_URL) {
    const worker = new Worker(new URL('./worker.js', import.meta.url), { type: 'module' });
    const bytes = new Uint8Array(model instanceof ArrayBuffer ? model : model.buffer, model.byteOffset ?? 0, model.byteLength).slice();
    const ready = new Promise((resolve, reject) => {
      worker.onmessage = ({ data }) => {
        if (data.type === 'ready') resolve(data);
        else if (data.type === 'init-error') reject(new Error(`the model cannot be used: ${data.message}`));
      };
      worker.onerror = (event) => reject(new Error(`the synthesis worker failed to start: ${event.message}`));
      worker.postMessage({ type: 'init', wasmUrl: String(wasmUrl), model: bytes }, [bytes.buffer]);
    });
    try {
      return new OfflineSynthesizer(worker, await ready);
    } catch (err) {
      worker.terminate();
      throw err;
    }
  }

  constructor(worker, info) {
    this.worker = worker;
    this.info = info;
    this.nextId = 1;
    this.pending = new Map();
    worker.onmessage = ({ data }) => {
      const job = this.pending.get(data.id);
      if (!job) return;
      if (data.type === 'progress') job.onprogress?.(data.fraction);
      else if (data.type === 'result') {
        this.pending.delete(data.id);
        job.resolve(data);
      } else if (data.type === 'error') {
        this.pending.delete(data.id);
        job.reject(new Error(data.message));
      }
    };
  }

  /** The closed-mouth shape of the model (54 numbers). */
  get silenceShape() {
    return this.info.silenceShape;
  }

  run(message, transfer, onprogress) {
    const id = this.nextId++;
    return new Promise((resolve, reject) => {
      this.pending.set(id, { resolve, reject, onprogress });
      this.worker.postMessage({ ...message, type: 'synth', id }, transfer);
    });
  }

  /**
   * Face track of a recording. WAV is decoded by Rust (the track equals `lipsync synth`); other
   * formats by the browser (decodeAudioData, then mixed to mono).
   *
   * @param {ArrayBuffer} arrayBuffer the file's bytes (not detached)
   * @param {{mode?: 'exact'|'paper'|'realtime', smooth?: boolean, onprogress?: (f: number) => void,
   *          audioContext?: BaseAudioContext}} options
   * @returns {Promise<{faces: object[], track: Float32Array, stride: number, csv: string,
   *          duration: number, ms: number, decoder: 'rust-wav'|'browser'}>}
   */
  async synthesizeFile(arrayBuffer, { mode = 'exact', smooth = true, onprogress, audioContext } = {}) {
    let result;
    let decoder;
    let duration;
    if (isWav(arrayBuffer)) {
      const bytes = new Uint8Array(arrayBuffer.slice(0));
      result = await this.run({ wav: bytes, mode, smooth }, [bytes.buffer], onprogress);
      decoder = 'rust-wav';
    } else {
      const { samples, sampleRate } = await decodeToMono(arrayBuffer, audioContext);
      result = await this.run({ samples, sampleRate, mode, smooth }, [samples.buffer], onprogress);
      decoder = 'browser';
      duration = samples.length / sampleRate;
    }
    const faces = facesFromTrack(result.faces, result.stride);
    duration ??= faces.length * FACE_SECONDS;
    return { faces, track: result.faces, stride: result.stride, csv: result.csv, ms: result.ms, duration, decoder };
  }

  terminate() {
    this.worker.terminate();
  }
}

const synthesizers = new WeakMap();

/**
 * One-call offline synthesis: `options.model` is the .lsm bytes (a worker per model object is
 * kept and reused). Other options as OfflineSynthesizer.synthesizeFile.
 */
export async function synthesizeFile(arrayBuffer, options = {}) {
  const { model } = options;
  if (!model) throw new TypeError('synthesizeFile: options.model (the .lsm bytes) is required');
  if (!synthesizers.has(model)) synthesizers.set(model, OfflineSynthesizer.create(model));
  const synthesizer = await synthesizers.get(model);
  return synthesizer.synthesizeFile(arrayBuffer, options);
}

/** Whether the bytes start like a RIFF/WAVE file. */
export function isWav(arrayBuffer) {
  if (arrayBuffer.byteLength < 12) return false;
  const b = new Uint8Array(arrayBuffer, 0, 12);
  const tag = (o) => String.fromCharCode(b[o], b[o + 1], b[o + 2], b[o + 3]);
  return tag(0) === 'RIFF' && tag(8) === 'WAVE';
}

/** Browser decoding of any supported format, mixed to mono by averaging the channels. */
export async function decodeToMono(arrayBuffer, audioContext) {
  const context = audioContext ?? new OfflineAudioContext(1, 1, 48000);
  let buffer;
  try {
    buffer = await context.decodeAudioData(arrayBuffer.slice(0));
  } catch (err) {
    throw new Error(`not an audio file this browser can decode (${err?.message || err?.name || 'unknown error'})`);
  }
  const samples = new Float32Array(buffer.length);
  for (let c = 0; c < buffer.numberOfChannels; c++) {
    const channel = buffer.getChannelData(c);
    for (let i = 0; i < samples.length; i++) samples[i] += channel[i] / buffer.numberOfChannels;
  }
  return { samples, sampleRate: buffer.sampleRate, buffer };
}
