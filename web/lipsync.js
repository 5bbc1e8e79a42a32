// lipsync-hmm for web pages: live lip sync from any audio node, offline synthesis of files and
// the face renderer, as ES modules. See docs/js-api.md.

import { createEyes, drawFace, SHAPE_LENGTH } from './face.js';
import { AvatarMapper, BLENDSHAPES, createAvatarMapper, VISEMES, VRM_EXPRESSIONS } from './avatar.js';

export { createEyes, drawFace, SHAPE_LENGTH };
export { AvatarMapper, BLENDSHAPES, createAvatarMapper, VISEMES, VRM_EXPRESSIONS };

/** Seconds of audio one face covers (25 faces per second). */
export const FACE_SECONDS = 0.04;
/** Names of the `source` numbers of a face record. */
export const SOURCES = ['silence', 'sequence', 'state'];
/** Numbers before the shape in a face record. */
const HEADER = 7;

const DEFAULT_WASM_URL = new URL('./pkg/lipsync_hmm_bg.wasm', import.meta.url);
/** The model shipped with the package (served at /models/ next to the demo page). */
export const DEFAULT_MODEL_URL = new URL('../models/default.lsm', import.meta.url);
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
 * The .lsm bytes of a `model` option: bytes as given (Uint8Array, ArrayBuffer or another view),
 * a URL or string fetched, `undefined` the default model, `null` none.
 */
export async function resolveModel(model) {
  if (model === null) return null;
  if (model === undefined) return loadModel(DEFAULT_MODEL_URL);
  if (typeof model === 'string' || model instanceof URL) return loadModel(model);
  if (model instanceof ArrayBuffer) return new Uint8Array(model);
  if (ArrayBuffer.isView(model)) return new Uint8Array(model.buffer, model.byteOffset, model.byteLength);
  throw new TypeError('model must be the .lsm bytes (Uint8Array or ArrayBuffer), a URL, null or undefined');
}

/** One face record (a Float32Array slice) as an object; `shape` is a copy of its 54 numbers. */
export function faceFromRecord(record, offset = 0) {
  return {
    index: record[offset],
    time: record[offset] * FACE_SECONDS,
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
export function facesFromTrack(flat, stride = HEADER + SHAPE_LENGTH) {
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
    /** Called with each face: {index, time, contextTime, lipHeight, ..., shape, calibration}. */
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
      face.contextTime = data.contextTime;
      face.streamTime = data.streamTime;
      face.calibration = data.calibration;
      this.avatar?.attach([face]);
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
 *
 * @param {BaseAudioContext} audioContext
 * @param {{model: Uint8Array|ArrayBuffer|null, calibrateSeconds?: number, smooth?: boolean,
 *          wasmModule?: WebAssembly.Module}} options
 * @returns {Promise<LipSyncNode>}
 */
export async function createLipSync(audioContext, { model, calibrateSeconds = 0, smooth = true, wasmModule } = {}) {
  const module = wasmModule ?? (await compileEngine());
  await audioContext.audioWorklet.addModule(new URL('./worklet/processor.js', import.meta.url));
  const bytes = await resolveModel(model);
  const node = new AudioWorkletNode(audioContext, 'lipsync-processor', {
    numberOfInputs: 1,
    numberOfOutputs: 1,
    outputChannelCount: [1],
    channelCount: 1,
    channelCountMode: 'explicit',
    channelInterpretation: 'speakers',
    processorOptions: { module, model: bytes ? bytes.slice() : null, calibrateSeconds, smooth },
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
  /** Sets face.visemes, .blendshapes and .vrm (null without a model). */
  lipSync.avatar = bytes ? await createAvatarMapper(bytes, module) : null;
  node.onprocessorerror = () => lipSync.onerror?.('audio worklet stopped with an uncaught error');
  return lipSync;
}

/** Offline synthesis in a module Web Worker, with one parsed model. */
export class OfflineSynthesizer {
  /** Resolves when the model is parsed; rejects with the model's own message if it is bad. */
  static async create(model, wasmUrl = DEFAULT_WASM_URL) {
    const source = await resolveModel(model);
    if (!source) throw new TypeError('OfflineSynthesizer.create: a model is required');
    const worker = new Worker(new URL('./worker.js', import.meta.url), { type: 'module' });
    const bytes = source.slice();
    const ready = new Promise((resolve, reject) => {
      worker.onmessage = ({ data }) => {
        if (data.type === 'ready') resolve(data);
        else if (data.type === 'init-error') reject(new Error(`the model cannot be used: ${data.message}`));
      };
      worker.onerror = (event) => reject(new Error(`the synthesis worker failed to start: ${event.message}`));
      worker.postMessage({ type: 'init', wasmUrl: String(wasmUrl), model: bytes }, [bytes.buffer]);
    });
    try {
      const synthesizer = new OfflineSynthesizer(worker, await ready);
      synthesizer.avatar = await createAvatarMapper(source, await compileEngine(wasmUrl));
      return synthesizer;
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
    this.avatar.attach(faces);
    duration ??= faces.length * FACE_SECONDS;
    return { faces, track: result.faces, stride: result.stride, csv: result.csv, ms: result.ms, duration, decoder };
  }

  terminate() {
    this.worker.terminate();
  }
}

const synthesizers = new WeakMap();

const synthesizersByUrl = new Map();
const defaultModelKey = {};

/**
 * One-call offline synthesis: `options.model` is the .lsm bytes or URL (default: the packaged
 * model); a worker per model object is kept and reused. Other options as
 * OfflineSynthesizer.synthesizeFile.
 */
export async function synthesizeFile(arrayBuffer, options = {}) {
  const { model } = options;
  if (model === null) throw new TypeError('synthesizeFile: options.model is null (omit it for the default model)');
  const key = model ?? defaultModelKey;
  const cache = typeof key === 'string' ? synthesizersByUrl : synthesizers;
  if (!cache.has(key)) {
    const created = OfflineSynthesizer.create(model);
    created.catch(() => cache.delete(key));
    cache.set(key, created);
  }
  const synthesizer = await cache.get(key);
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
