// lipsync-hmm for web pages: live lip sync from any audio node, offline synthesis of files and
// the face renderer, as ES modules. See docs/js-api.md.

import { createEyes, drawFace, SHAPE_LENGTH } from './face.js';
import { LiveTrack, StreamClock } from './live-track.js';
import { AvatarMapper, BLENDSHAPES, createAvatarMapper, VISEMES, VRM_EXPRESSIONS } from './avatar.js';
import { createFaceRing, FaceRingReader } from './worklet/face-ring.js';

export { createEyes, drawFace, LiveTrack, SHAPE_LENGTH, StreamClock };
export { AvatarMapper, BLENDSHAPES, createAvatarMapper, VISEMES, VRM_EXPRESSIONS };

/** Seconds of audio one face covers (25 faces per second). */
export const FACE_SECONDS = 0.04;
/** Names of the `source` numbers of a face record. */
export const SOURCES = ['silence', 'sequence', 'state'];
/** Numbers before the shape in a face record. */
const HEADER = 7;
/** Numbers after the shape in a face record: audio_end_ms, kind. */
const TRAILER = 2;
/** Numbers in a face record. */
export const FACE_STRIDE = HEADER + SHAPE_LENGTH + TRAILER;
/** Values of the `grid` option of createLipSync. */
const GRIDS = ['fine', 'face'];
/** Values of the `transport` option of createLipSync. */
const TRANSPORTS = ['auto', 'shared', 'message'];
/** With the shared ring, how often (ms) faces are also read when no animation frame comes (a
 * hidden tab): the ring holds 2.55 s, more than a throttled tab's 1 s timers. */
const POLL_MS = 100;

/** The shortest and longest calibration the engine takes, in seconds (0 adapts instead). */
export const CALIBRATE_RANGE = Object.freeze([0.1, 600]);

/** Throws unless the calibration options are ones the engine takes (`where` names the caller). */
function checkCalibration(where, calibrateSeconds, waitForCalibration) {
  const [min, max] = CALIBRATE_RANGE;
  if (typeof calibrateSeconds !== 'number' || !Number.isFinite(calibrateSeconds) || calibrateSeconds < 0
      || (calibrateSeconds > 0 && calibrateSeconds < min) || calibrateSeconds > max) {
    throw new RangeError(`${where}: calibrateSeconds must be 0 (adapt continuously) or ${min} to ${max} seconds, not ${String(calibrateSeconds)}`);
  }
  if (typeof waitForCalibration !== 'boolean') {
    throw new TypeError(`${where}: waitForCalibration must be true or false, not ${JSON.stringify(waitForCalibration)}`);
  }
  if (waitForCalibration && calibrateSeconds === 0) {
    throw new RangeError(`${where}: waitForCalibration needs calibrateSeconds > 0 (with 0 the means adapt and there is nothing to wait for)`);
  }
}

/** Whether this page can share memory with its AudioWorklet (it is cross-origin isolated). */
export function canShareMemory() {
  return globalThis.crossOriginIsolated === true && typeof SharedArrayBuffer === 'function';
}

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
    audioEnd: record[offset + HEADER + SHAPE_LENGTH] / 1000,
    final: record[offset + HEADER + SHAPE_LENGTH + 1] === 0,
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
export function facesFromTrack(flat, stride = FACE_STRIDE) {
  const faces = [];
  for (let offset = 0; offset + stride <= flat.length; offset += stride) faces.push(faceFromRecord(flat, offset));
  return faces;
}

/** The rate `createLipSync` callers can recreate their AudioContext at after a SampleRateError. */
export const FALLBACK_SAMPLE_RATE = 48000;
/** Longest file offline synthesis takes (the Rust WAV decoder refuses longer ones too). */
export const MAX_FILE_SECONDS = 4 * 3600;
/** A failed worklet is replaced at most this often within RESTART_WINDOW_MS, then given up. */
const MAX_RESTARTS = 3;
const RESTART_WINDOW_MS = 60_000;

/** The AudioContext runs at a rate the engine does not take; the model itself is fine. */
export class SampleRateError extends Error {
  constructor({ sampleRate, min, max }) {
    super(`the audio runs at ${sampleRate} Hz, outside the ${min}-${max} Hz the engine takes`);
    this.name = 'SampleRateError';
    this.sampleRate = sampleRate;
    this.min = min;
    this.max = max;
  }
}

/** Creates one 'lipsync-processor' node and waits for its 'ready' message. */
async function spawnProcessor(audioContext, processorOptions) {
  const ring = processorOptions.shared ? createFaceRing(FACE_STRIDE) : null;
  const node = new AudioWorkletNode(audioContext, 'lipsync-processor', {
    numberOfInputs: 1,
    numberOfOutputs: 1,
    outputChannelCount: [1],
    channelCount: 1,
    channelCountMode: 'explicit',
    channelInterpretation: 'speakers',
    processorOptions: { ...processorOptions, model: processorOptions.model?.slice() ?? null, ring, ringStride: FACE_STRIDE },
  });
  const info = await new Promise((resolve, reject) => {
    let modelError = null;
    node.port.onmessage = ({ data }) => {
      if (data.type === 'model-error') modelError = data.message;
      else if (data.type === 'ready') {
        if (data.rateError && processorOptions.model) reject(new SampleRateError(data.rateError));
        else if (modelError) reject(new Error(`the model cannot be used: ${modelError}`));
        else resolve(data);
      } else if (data.type === 'error') reject(new Error(`audio worklet (${data.where}): ${data.message}`));
    };
    node.onprocessorerror = () => reject(new Error('audio worklet stopped with an uncaught error'));
  });
  return { node, info, ring };
}

/**
 * Live lip sync: an AudioNode-like wrapper of the 'lipsync-processor' AudioWorkletNode. Connect
 * a source to `node.input` (or call `source.connect(lipSync.input)`), set `onface`.
 *
 * `input` and the output are GainNodes that outlive the worklet node: when the worklet fails
 * (an exception or a Rust panic), a new node with a new engine takes its place between them,
 * so connected sources and destinations keep working; `onrestart` says so.
 */
export class LipSyncNode {
  constructor(audioContext, spawn, first, engine) {
    this.context = audioContext;
    this.spawn = spawn;
    this.engine = { ...engine };
    this.inputNode = new GainNode(audioContext);
    this.outputNode = new GainNode(audioContext);
    this.epoch = 0;
    this.restarts = [];
    this.recovering = false;
    this.failed = false;
    /** Called with each face: {index, time, contextTime, lipHeight, ..., shape, calibration}. */
    this.onface = null;
    /** Called with batches of 10 ms RMS levels: (first, levels, count). */
    this.onlevels = null;
    /** Called about once a second with {meanMs, p99Ms, batches, dropped, calibration}. */
    this.onstats = null;
    /** Called once with {message, restarts} after a failed worklet was replaced. */
    this.onrestart = null;
    /** Called once with a message when the worklet failed and could not be replaced. */
    this.onerror = null;
    this.reader = null;
    this.pollTimer = null;
    this.frameRequest = null;
    this.attach(first);
  }

  attach({ node, info, ring }) {
    this.node = node;
    this.info = info;
    node.port.onmessage = ({ data }) => this.dispatch(data);
    node.onprocessorerror = () => this.recover('audio worklet stopped with an uncaught error');
    this.inputNode.connect(node);
    node.connect(this.outputNode);
    this.reader = ring ? new FaceRingReader(ring, FACE_STRIDE) : null;
    if (this.reader) this.startPolling();
  }

  /**
   * Disconnects the worklet and stops reading it (the shared ring's animation-frame loop and
   * timer); closing the AudioContext does the same. The node cannot be used afterwards.
   */
  close() {
    this.stopPolling();
    this.reader = null;
    this.failed = true;
    this.node.port.onmessage = null;
    this.node.onprocessorerror = null;
    this.inputNode.disconnect();
    this.node.disconnect();
  }

  /** 'shared' (faces come through shared memory) or 'message' (posted in batches). */
  get transport() {
    return this.reader ? 'shared' : 'message';
  }

  /** Reads the shared ring at every animation frame, and on a slow timer when none comes. */
  startPolling() {
    if (this.pollTimer !== null) return;
    this.pollTimer = setInterval(() => this.poll(), POLL_MS);
    if (typeof requestAnimationFrame !== 'function') return;
    const frame = () => {
      this.frameRequest = null;
      if (this.pollTimer === null) return;
      this.poll();
      this.frameRequest = requestAnimationFrame(frame);
    };
    this.frameRequest = requestAnimationFrame(frame);
  }

  stopPolling() {
    clearInterval(this.pollTimer);
    this.pollTimer = null;
    if (this.frameRequest !== null) cancelAnimationFrame(this.frameRequest);
    this.frameRequest = null;
  }

  /**
   * Delivers the faces and levels the worklet has written to shared memory since the last call
   * (`onface`, `onlevels`). It runs at every animation frame by itself; a page that draws calls
   * it first in its own frame callback, so the newest face is drawn in the same frame. Does
   * nothing with the 'message' transport.
   */
  poll() {
    if (!this.reader) return;
    this.reader.drain(
      (record, epoch, contextTime, streamTime, calibration) => {
        if (epoch === this.epoch) this.deliverFace(record, 0, contextTime, streamTime, calibration);
      },
      (epoch, first, levels, count) => {
        if (epoch === this.epoch) this.onlevels?.(first, levels, count);
      },
    );
    if (this.context.state === 'closed') this.stopPolling();
  }

  deliverFace(records, offset, contextTime, streamTime, calibration) {
    if (!this.onface) return;
    const face = faceFromRecord(records, offset);
    face.time = face.audioEnd;
    face.contextTime = contextTime;
    face.streamTime = streamTime;
    face.calibration = calibration;
    this.avatar?.attach([face]);
    this.onface(face);
  }

  dispatch(data) {
    if (data.type === 'faces') {
      if (data.epoch !== this.epoch) return;
      // The levels completed since the last message travel with the faces.
      if (data.levelsCount > 0) this.onlevels?.(data.levelsFirst, data.levels, data.levelsCount);
      for (let i = 0; i < data.count; i++) {
        const m = data.meta;
        this.deliverFace(data.records, i * FACE_STRIDE, m[3 * i], m[3 * i + 1], m[3 * i + 2]);
      }
    } else if (data.type === 'levels') {
      if (data.epoch === this.epoch) this.onlevels?.(data.first, data.levels, data.count);
    } else if (data.type === 'stats') {
      // Faces and levels the page read too late from shared memory (0 with messages).
      data.missed = this.reader?.missed ?? 0;
      this.onstats?.(data);
    } else if (data.type === 'error') {
      this.recover(`audio worklet (${data.where}): ${data.message}`);
    }
  }

  /** Replaces a failed worklet node (and its engine) with a new one, at most MAX_RESTARTS a minute. */
  async recover(message) {
    if (this.recovering || this.failed) return;
    this.recovering = true;
    const old = this.node;
    old.port.onmessage = null;
    old.onprocessorerror = null;
    this.stopPolling();
    this.reader = null;
    this.inputNode.disconnect(old);
    old.disconnect();
    const now = performance.now();
    this.restarts = this.restarts.filter((t) => now - t < RESTART_WINDOW_MS);
    try {
      if (this.restarts.length >= MAX_RESTARTS) {
        throw new Error(`it failed ${MAX_RESTARTS + 1} times within a minute, so it was not restarted again`);
      }
      this.restarts.push(now);
      this.attach(await this.spawn(this.engine));
      this.reset();
      this.onrestart?.({ message, restarts: this.restarts.length });
    } catch (err) {
      this.failed = true;
      this.onerror?.(`${message}; ${err.message}`);
    } finally {
      this.recovering = false;
    }
  }

  /** The node to connect sources to. */
  get input() {
    return this.inputNode;
  }

  /** Whether a model runs (false: level meter only). */
  get hasModel() {
    return this.info.synth;
  }

  connect(...args) {
    return this.outputNode.connect(...args);
  }

  disconnect(...args) {
    return this.outputNode.disconnect(...args);
  }

  /**
   * Starts over: face 0 and level 0 are the next quantum. `calibrateSeconds` > 0 calibrates on
   * that much speech first (the paper); 0 adapts continuously.
   */
  reset({ calibrateSeconds, smooth = true, waitForCalibration = false } = {}) {
    if (calibrateSeconds !== undefined) checkCalibration('reset', calibrateSeconds, waitForCalibration);
    this.epoch++;
    if (calibrateSeconds !== undefined) this.engine = { calibrateSeconds, smooth, waitForCalibration };
    this.node.port.postMessage({ type: 'reset', epoch: this.epoch, calibrateSeconds, smooth, waitForCalibration });
    return this.epoch;
  }

  /**
   * Test hook: the engine panics in its next render quantum. Does nothing unless the node was
   * created with `testHooks: true` (docs/robustness.md).
   */
  testPanic() {
    this.node.port.postMessage({ type: 'test-panic' });
  }

  /** Test hook: the engine is handed one block larger than its input buffer (counted in `dropped`). */
  testOverflow() {
    this.node.port.postMessage({ type: 'test-overflow' });
  }
}

/**
 * Creates live lip sync in `audioContext`. `model`: the .lsm bytes (Uint8Array or ArrayBuffer),
 * or null for the level meter only. Rejects with the model's own message if it is not usable,
 * and with a SampleRateError (the model is fine) if the context runs at a rate the engine does
 * not take: create the context at FALLBACK_SAMPLE_RATE then, the browser resamples.
 *
 * @param {BaseAudioContext} audioContext
 * `grid`: 'fine' (default) delivers a face every 10 ms (provisional faces, `final` false, between
 * the 40 ms decisions), 'face' the 40 ms decisions only.
 * `transport`: 'auto' (default) shares memory with the worklet where the page is cross-origin
 * isolated and posts batches of faces elsewhere; 'shared' insists on shared memory (a TypeError
 * where it is not available); 'message' always posts.
 * `calibrateSeconds`: 0 (default) adapts continuously; 0.1 to 600 calibrates on that much audio,
 * the face moving meanwhile, or with `waitForCalibration: true` the mouth closed until it is over
 * (the paper's calibration). Bad values throw a RangeError or TypeError.
 * @param {{model: Uint8Array|ArrayBuffer|null, calibrateSeconds?: number, waitForCalibration?: boolean, smooth?: boolean,
 *          grid?: 'fine'|'face', transport?: 'auto'|'shared'|'message',
 *          wasmModule?: WebAssembly.Module, testHooks?: boolean}} options
 * @returns {Promise<LipSyncNode>}
 */
export async function createLipSync(audioContext, {
  model, calibrateSeconds = 0, waitForCalibration = false, smooth = true, grid = 'fine', transport = 'auto', wasmModule,
  testHooks = false,
} = {}) {
  checkCalibration('createLipSync', calibrateSeconds, waitForCalibration);
  if (!GRIDS.includes(grid)) throw new TypeError(`createLipSync: grid must be 'fine' or 'face', not ${JSON.stringify(grid)}`);
  if (!TRANSPORTS.includes(transport)) {
    throw new TypeError(`createLipSync: transport must be 'auto', 'shared' or 'message', not ${JSON.stringify(transport)}`);
  }
  if (transport === 'shared' && !canShareMemory()) {
    throw new TypeError("createLipSync: transport 'shared' needs a cross-origin isolated page (headers Cross-Origin-Opener-Policy: same-origin and Cross-Origin-Embedder-Policy: require-corp); use 'auto' to fall back to messages");
  }
  const shared = transport === 'shared' || (transport === 'auto' && canShareMemory());
  const module = wasmModule ?? (await compileEngine());
  await audioContext.audioWorklet.addModule(new URL('./worklet/processor.js', import.meta.url));
  const bytes = await resolveModel(model);
  const spawn = (engine) => spawnProcessor(audioContext, { module, model: bytes, testHooks, grid, shared, ...engine });
  const engine = { calibrateSeconds, smooth, waitForCalibration };
  const lipSync = new LipSyncNode(audioContext, spawn, await spawn(engine), engine);
  /** Sets face.visemes, .blendshapes and .vrm (null without a model). */
  lipSync.avatar = bytes ? await createAvatarMapper(bytes, module) : null;
  return lipSync;
}

function abortError() {
  return new DOMException('the synthesis was cancelled', 'AbortError');
}

/**
 * Offline synthesis in a module Web Worker, with one parsed model. Jobs run one at a time. A
 * worker that dies (an uncaught error, a message that cannot be read, a Rust panic) rejects the
 * job it was running with its error and is replaced; queued jobs go to the new worker. A job
 * cancelled with its AbortSignal while it runs stops the worker too.
 */
export class OfflineSynthesizer {
  /** Resolves when the model is parsed; rejects with the model's own message if it is bad. */
  static async create(model, wasmUrl = DEFAULT_WASM_URL, { testHooks = false } = {}) {
    const source = await resolveModel(model);
    if (!source) throw new TypeError('OfflineSynthesizer.create: a model is required');
    const bytes = source.slice();
    const synthesizer = new OfflineSynthesizer(bytes, String(wasmUrl), testHooks);
    try {
      await synthesizer.started;
      synthesizer.avatar = await createAvatarMapper(bytes, await compileEngine(wasmUrl));
    } catch (err) {
      synthesizer.terminate();
      throw err;
    }
    return synthesizer;
  }

  constructor(modelBytes, wasmUrl, testHooks = false) {
    this.model = modelBytes;
    this.wasmUrl = wasmUrl;
    this.testHooks = testHooks;
    this.info = null;
    this.nextId = 1;
    this.queue = [];
    this.current = null;
    this.broken = null;
    this.restarts = 0;
    this.start();
  }

  /** Starts a worker; `started` settles when it is ready (or failed to load the model). */
  start() {
    const worker = new Worker(new URL('./worker.js', import.meta.url), { type: 'module' });
    this.worker = worker;
    this.ready = false;
    const model = this.model.slice();
    this.started = new Promise((resolve, reject) => {
      worker.onmessage = ({ data }) => {
        if (data.type === 'ready') {
          this.info = data;
          this.ready = true;
          worker.onmessage = (event) => this.onMessage(worker, event.data);
          resolve(data);
          this.pump();
        } else if (data.type === 'init-error') reject(new Error(`the model cannot be used: ${data.message}`));
      };
      worker.onerror = (event) => {
        event.preventDefault();
        if (this.ready) this.onCrash(worker, event.message || 'an uncaught error');
        else reject(new Error(`the synthesis worker failed to start: ${event.message}`));
      };
      worker.onmessageerror = () => this.onCrash(worker, 'a message from it could not be read');
      worker.postMessage({ type: 'init', wasmUrl: this.wasmUrl, model, testHooks: this.testHooks }, [model.buffer]);
    });
    this.started.catch((err) => {
      if (this.worker !== worker) return;
      this.broken = err;
      for (const job of this.queue.splice(0)) job.reject(err);
    });
  }

  /** Replaces the worker (after a crash, a panic or a cancelled job). */
  restart() {
    this.worker.onmessage = null;
    this.worker.onerror = null;
    this.worker.onmessageerror = null;
    this.worker.terminate();
    this.restarts++;
    this.start();
  }

  onMessage(worker, data) {
    const job = this.current;
    if (worker !== this.worker || !job || data.id !== job.id) return;
    if (data.type === 'progress') {
      job.onprogress?.(data.fraction);
      return;
    }
    if (data.type === 'result' || data.type === 'decoded') job.resolve(data);
    else if (data.type === 'error') job.reject(Object.assign(new Error(data.message), { kind: data.kind }));
    else return;
    this.finish(job);
    if (data.fatal) this.restart();
    else this.pump();
  }

  onCrash(worker, reason) {
    if (worker !== this.worker) return;
    const job = this.current;
    if (job) {
      this.finish(job);
      job.reject(new Error(`the synthesis worker failed: ${reason}`));
    }
    this.restart();
  }

  finish(job) {
    job.signal?.removeEventListener('abort', job.onabort);
    if (this.current === job) this.current = null;
  }

  /** Sends the next queued job when the worker is idle and ready. */
  pump() {
    if (this.current || !this.ready || this.queue.length === 0) return;
    const job = this.queue.shift();
    this.current = job;
    const [message, transfer] = job.make();
    this.worker.postMessage({ ...message, id: job.id }, transfer);
  }

  /** The closed-mouth shape of the model (54 numbers). */
  get silenceShape() {
    return this.info.silenceShape;
  }

  /** Queues a job; `make` builds its message and transfer list when it is sent. */
  run(make, { onprogress, signal } = {}) {
    if (this.broken) return Promise.reject(this.broken);
    if (signal?.aborted) return Promise.reject(abortError());
    return new Promise((resolve, reject) => {
      const job = { id: this.nextId++, make, resolve, reject, onprogress, signal };
      job.onabort = () => {
        const queued = this.queue.indexOf(job);
        if (queued >= 0) this.queue.splice(queued, 1);
        else if (this.current === job) {
          this.finish(job);
          this.restart();
        } else return;
        reject(abortError());
      };
      signal?.addEventListener('abort', job.onabort, { once: true });
      this.queue.push(job);
      this.pump();
    });
  }

  /**
   * Face track of a recording. WAV is decoded by Rust (the track equals `lipsync synth`); other
   * formats, and WAV files the Rust decoder declines (A-law, mu-law, 64-bit float, odd headers),
   * by the browser (decodeAudioData, then mixed to mono; `wavError` says why Rust declined).
   * `audioBuffer`, if given, is the browser's decoding of the same bytes (saves decoding twice).
   * `signal` (an AbortSignal) cancels: the promise rejects with an AbortError.
   *
   * @param {ArrayBuffer} arrayBuffer the file's bytes (not detached)
   * @param {{mode?: 'exact'|'paper'|'realtime', smooth?: boolean, onprogress?: (f: number) => void,
   *          audioContext?: BaseAudioContext, audioBuffer?: AudioBuffer, signal?: AbortSignal}} options
   * @returns {Promise<{faces: object[], track: Float32Array, stride: number, csv: string,
   *          duration: number, ms: number, decoder: 'rust-wav'|'browser', wavError?: string}>}
   */
  async synthesizeFile(arrayBuffer, { mode = 'exact', smooth = true, onprogress, audioContext, audioBuffer, signal } = {}) {
    let result = null;
    let decoder;
    let duration;
    let wavError;
    if (isWav(arrayBuffer)) {
      try {
        result = await this.run(() => {
          const bytes = new Uint8Array(arrayBuffer.slice(0));
          return [{ type: 'synth', wav: bytes, mode, smooth }, [bytes.buffer]];
        }, { onprogress, signal });
        decoder = 'rust-wav';
      } catch (err) {
        if (err.kind !== 'decode') throw err;
        wavError = err.message;
      }
    }
    if (!result) {
      const { samples, sampleRate } = audioBuffer ? mixToMono(audioBuffer) : await decodeToMono(arrayBuffer, audioContext);
      if (signal?.aborted) throw abortError();
      result = await this.run(() => [{ type: 'synth', samples, sampleRate, mode, smooth }, [samples.buffer]], { onprogress, signal });
      decoder = 'browser';
      duration = samples.length / sampleRate;
    }
    const faces = facesFromTrack(result.faces, result.stride);
    this.avatar.attach(faces);
    duration ??= faces.length * FACE_SECONDS;
    return { faces, track: result.faces, stride: result.stride, csv: result.csv, ms: result.ms, duration, decoder, wavError };
  }

  /**
   * A WAV file decoded by the Rust decoder (the command line's) as a mono AudioBuffer in
   * `audioContext`: for playing WAV files the browser cannot decode (64-bit float). Rejects with
   * the decoder's message.
   */
  async decodeWav(arrayBuffer, audioContext, { signal } = {}) {
    const { samples, sampleRate } = await this.run(() => {
      const bytes = new Uint8Array(arrayBuffer.slice(0));
      return [{ type: 'decode', wav: bytes }, [bytes.buffer]];
    }, { signal });
    const buffer = audioContext.createBuffer(1, Math.max(1, samples.length), sampleRate);
    buffer.copyToChannel(samples, 0);
    return buffer;
  }

  /**
   * Test hook: the worker's next job dies with an uncaught error, as a crashing worker would.
   * Does nothing unless created with `{testHooks: true}` (docs/robustness.md).
   */
  testCrash() {
    this.worker.postMessage({ type: 'test-crash' });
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
  return { ...mixToMono(buffer), buffer };
}

/**
 * An AudioBuffer mixed to mono by averaging the channels. Refuses audio longer than
 * MAX_FILE_SECONDS (as the Rust WAV decoder does) before allocating anything for it.
 */
export function mixToMono(buffer) {
  const seconds = buffer.length / buffer.sampleRate;
  if (seconds > MAX_FILE_SECONDS) {
    throw new RangeError(`too long: ${(seconds / 3600).toFixed(1)} h of audio exceeds the limit of ${MAX_FILE_SECONDS / 3600} h`);
  }
  const samples = new Float32Array(buffer.length);
  for (let c = 0; c < buffer.numberOfChannels; c++) {
    const channel = buffer.getChannelData(c);
    for (let i = 0; i < samples.length; i++) samples[i] += channel[i] / buffer.numberOfChannels;
  }
  return { samples, sampleRate: buffer.sampleRate };
}
