// AudioWorkletProcessor 'lipsync-processor': hands the microphone's samples to Rust, to the live
// lip-sync engine (LiveSynth, which also computes the 10 ms levels in the same call) or, without
// a model, to the level meter alone (LevelMeter), and hands faces and levels to the page.
//
// The page compiles the wasm module once and passes it in processorOptions.module, with the model
// file's bytes in processorOptions.model (optional: without them only the meter runs). Nothing is
// allocated per quantum on either side: the JS side reuses its records and its views of wasm
// memory.
//
// Calls into wasm: each render quantum (128 samples) is only copied into the engine's input
// buffer, at the end of what is already there; the engine is called when the buffer holds the
// samples its next 10 ms frame needs (samples_needed(): the front end analyses a frame once the
// input reaches the end of its window, and only then can a face come). So the engine runs once
// per 10 ms frame instead of once per quantum, and every face comes at the same quantum, with the
// same bits, as quantum by quantum (src/wasm/engine.rs tests it). Levels come with the frame after
// theirs at worst (under 10 ms later). Entering JS and wasm cold once per quantum, not the
// arithmetic, was half of the processor's cost on the audio thread (bench/README.md).
//
// Transport (processorOptions.ring): in a cross-origin isolated page lipsync.js passes a
// SharedArrayBuffer and faces and levels are written into it (face-ring.js); no message is posted
// per face. Without one (a page without COOP/COEP headers), faces are posted in batches
// (FACES_PER_MESSAGE faces, the levels completed meanwhile riding along), each batch a reused
// object whose typed arrays are cloned by postMessage. Posting is what the audio thread pays
// most for besides the engine (bench/README.md), so the batch halves the message rate; a buffer
// pool with transfers would not help: a buffer the page sends back arrives here as a new
// ArrayBuffer object, moving the allocation into the return message.
//
// Failures: process() never throws. Any error (a JS exception or a Rust panic, whose message the
// panic hook keeps) in the constructor, in reset or in process is reported once through the port
// as {type: 'error', where, message} and the processor goes quiet (process returns false);
// lipsync.js then replaces the node. A sample rate the engine does not take is not a failure:
// 'ready' says so (rateError) and only the meter runs.
//
// Timing: every call's work (engine and meter, faces out) is timed and summed per 40 ms of audio
// (counted in samples, not by a clock); the quanta that are only copied are not timed, which
// spares two clock reads per quantum. The clock is performance.now() where the worklet has it;
// Chromium's worklet has only Date.now() (1 ms steps): a quantum's delta is then 0 or 1 ms, whose
// mean over many frames is the true cost only if quanta start at random points of the
// millisecond. Timer-driven audio devices (headless Chromium's) start each callback just after a
// tick, so there the mean reads low or high; the statistics say which clock they used, and
// bench/README.md measures the cost with the kernel's clock. The page gets them once a second.

import './polyfill.js';
import { FaceRingWriter } from './face-ring.js';
import {
  faceStride, initSync, LevelMeter, LiveSynth, sampleRateRange, takePanicMessage,
} from '../pkg/lipsync_hmm.js';

/** Without the shared ring: levels ride on the next face message (one message instead of two:
 * posting costs the audio thread more than the meter). Without faces (no model) a message
 * carries 5 x 10 ms, 20 a second, which keeps the meter smooth. */
const LEVELS_PER_MESSAGE = 5;
/** Without the shared ring, faces per message on the 10 ms grid: 50 messages a second, about
 * the display's rate; a face waits at most 10 ms for its batch. The 40 ms grid posts each. */
const FACES_PER_MESSAGE = 2;
/** 40 ms frames kept for the statistics (10 s). */
const TIMING_HISTORY = 250;
/** Seconds of audio between statistics messages. */
const STATS_SECONDS = 1;
/** The best clock the worklet has, in ms. */
const clock = typeof globalThis.performance?.now === 'function'
  ? { now: () => globalThis.performance.now(), name: 'performance.now()', stepMs: 0 }
  : { now: Date.now, name: 'Date.now()', stepMs: 1 };

function describe(err) {
  // A Rust panic surfaces as `RuntimeError: unreachable`; the hook kept what really happened.
  const panic = takePanicMessage();
  if (panic) return `Rust panic: ${panic}`;
  return err instanceof Error ? `${err.name}: ${err.message}` : String(err);
}

class LipsyncProcessor extends AudioWorkletProcessor {
  constructor(options) {
    super();
    this.failed = false;
    this.meter = null;
    this.synth = null;
    // What process() feeds: the synth when there is one, else the meter; its input buffer holds
    // `pending` samples not yet handed on, and it is called once `due` samples are there.
    this.engine = null;
    this.pending = 0;
    this.due = 1;
    this.view = null;
    this.viewsOf = null;
    this.nextFrame = 0;
    this.batch = new Float32Array(LEVELS_PER_MESSAGE);
    this.batchCount = 0;
    this.message = { type: 'levels', epoch: 0, first: 0, count: 0, levels: this.batch };
    this.epoch = 0;
    this.modelBytes = null;
    this.streamFrames = 0;
    this.timing = {
      costs: new Float64Array(TIMING_HISTORY),
      sorted: new Float64Array(TIMING_HISTORY),
      count: 0,
      frameMs: 0,
      frameSamples: 0,
      // Session sums: all the work, and the part spent posting messages.
      totalMs: 0,
      postMs: 0,
      totalFrames: 0,
      samplesPerFrame: 0.04 * sampleRate,
      samplesSinceStats: 0,
    };
    this.statsMessage = {
      type: 'stats', meanMs: 0, p99Ms: 0, frames: 0, batches: 0, dropped: 0, calibration: 1, clock: clock.name, clockStepMs: clock.stepMs,
      sessionMs: 0, postMs: 0, transport: 'message', messages: 0,
    };
    this.facesView = null;
    this.ring = null;
    this.faceBatch = null;
    this.messages = 0;
    this.port.onmessage = (event) => this.onMessage(event.data);
    try {
      const opts = options?.processorOptions ?? {};
      const module = opts.module;
      this.testHooks = opts.testHooks === true;
      if (!(module instanceof WebAssembly.Module)) {
        throw new TypeError('processorOptions.module must be a compiled WebAssembly.Module');
      }
      // Every processor of this AudioWorkletGlobalScope shares one wasm instance. A trap leaves
      // the frames it unwound through allocated on the wasm stack (a few KB of its 1 MB) and the
      // panicking object borrowed; a new processor builds new engine objects and goes on.
      const wasm = initSync({ module });
      this.memory = wasm.memory;
      this.meter = new LevelMeter(Math.round(sampleRate));
      this.stride = faceStride();
      // grid 'face': only the 40 ms decisions (kind 0, the record's last number) are handed on.
      this.decisionsOnly = opts.grid === 'face';
      if (opts.ring !== undefined && opts.ring !== null) {
        if (opts.ringStride !== this.stride) {
          throw new RangeError(`the page reads face records of ${opts.ringStride} numbers, the engine writes ${this.stride}: lipsync.js and the wasm build differ`);
        }
        this.ring = new FaceRingWriter(opts.ring, this.stride);
        this.statsMessage.transport = 'shared';
      } else {
        const capacity = this.decisionsOnly ? 1 : FACES_PER_MESSAGE;
        this.faceBatch = {
          type: 'faces', epoch: 0, count: 0, capacity,
          records: new Float32Array(capacity * this.stride),
          // contextTime, streamTime, calibration of each face.
          meta: new Float64Array(capacity * 3),
          levelsFirst: 0, levelsCount: 0, levels: this.batch,
        };
      }
      const [minRate, maxRate] = sampleRateRange();
      const rate = Math.round(sampleRate);
      let rateError = null;
      if (rate < minRate || rate > maxRate) {
        rateError = { sampleRate: rate, min: minRate, max: maxRate };
      } else if (opts.model instanceof Uint8Array) {
        // A bad model leaves the meter running; the page hears about it once.
        try {
          this.modelBytes = opts.model;
          this.configure(opts.calibrateSeconds ?? 0, opts.smooth ?? true, opts.waitForCalibration ?? false);
        } catch (err) {
          this.modelBytes = null;
          this.synth = null;
          this.port.postMessage({ type: 'model-error', message: err instanceof Error ? err.message : String(err) });
        }
      }
      if (!this.synth) this.feed(this.meter);
      this.port.postMessage({
        type: 'ready', sampleRate, inputCapacity: this.capacity, synth: this.synth !== null, rateError,
      });
    } catch (err) {
      this.fail(err, 'constructor');
    }
  }

  /** (Re)creates the live engine; allocation happens here, never in process(). */
  configure(calibrateSeconds, smooth, waitForCalibration) {
    if (this.synth) this.synth.free();
    this.synth = null;
    this.synth = new LiveSynth(this.modelBytes, Math.round(sampleRate), calibrateSeconds, smooth, waitForCalibration);
    // An engine built before the waiting calibration would ignore the switch: say so instead.
    if (waitForCalibration && this.synth.waits_for_calibration?.() !== true) {
      this.synth.free();
      this.synth = null;
      throw new Error('this engine build cannot wait for the calibration (waitForCalibration): rebuild the wasm');
    }
    this.feed(this.synth);
  }

  /** Makes `engine` (the synth or the meter) the one process() feeds, from an empty buffer. Its
   * input, level and face buffers never move (each is allocated once at its full size). */
  feed(engine) {
    if (typeof engine.samples_needed !== 'function') {
      throw new Error('the wasm build is older than this worklet (no samples_needed()): rebuild it (npm run build:wasm)');
    }
    this.engine = engine;
    this.inputPtr = engine.input_ptr();
    this.capacity = engine.input_capacity();
    this.levelsAt = engine.levels_ptr() >> 2;
    this.facesPtr = engine === this.synth ? this.synth.faces_ptr() : 0;
    this.pending = 0;
    this.due = engine.samples_needed();
    this.viewsOf = null;
    this.refreshView();
  }

  /** Memory growth detaches old views; re-create them only when that happened (one read of
   * the memory's buffer: the getter is a call into the engine's runtime, so the hot path calls
   * this only when its whole-memory view has been detached). */
  refreshView() {
    const buffer = this.memory.buffer;
    if (buffer === this.viewsOf) return;
    this.viewsOf = buffer;
    this.memoryF32 = new Float32Array(buffer);
    this.view = new Float32Array(buffer, this.inputPtr, this.capacity);
    // One view of all of wasm memory from the face buffer's address on serves every call.
    if (this.facesPtr) this.facesView = new Float32Array(buffer, this.facesPtr, (buffer.byteLength - this.facesPtr) >> 2);
  }

  onMessage(data) {
    if (this.failed) return;
    try {
      if (data?.type === 'reset') {
        this.meter.reset();
        // Samples short of a frame: the stream they belong to is over.
        this.pending = 0;
        this.nextFrame = 0;
        this.batchCount = 0;
        this.streamFrames = 0;
        this.epoch = data.epoch;
        this.message.epoch = data.epoch;
        if (this.faceBatch) {
          this.faceBatch.epoch = data.epoch;
          this.faceBatch.count = 0;
        }
        if (this.modelBytes && data.calibrateSeconds !== undefined) {
          this.configure(data.calibrateSeconds, data.smooth ?? true, data.waitForCalibration ?? false);
        } else if (this.synth) {
          this.synth.reset();
        }
        this.due = this.engine.samples_needed();
        this.timing.count = 0;
        this.timing.frameMs = 0;
        this.timing.frameSamples = 0;
        this.timing.totalMs = 0;
        this.timing.postMs = 0;
        this.timing.totalFrames = 0;
        this.messages = 0;
      } else if (data?.type === 'test-panic' && this.testHooks) {
        this.engine.panic_on_next_process();
      } else if (data?.type === 'test-overflow' && this.testHooks && this.synth) {
        // The engine clamps the block and counts it; the next statistics show it.
        this.synth.process(this.capacity + 1);
        this.pending = 0;
        this.due = this.synth.samples_needed();
      }
    } catch (err) {
      this.fail(err, 'reset');
    }
  }

  process(inputs) {
    if (this.failed) return false;
    try {
      const input = inputs[0];
      // No source connected: the input has no channels; the engine waits.
      if (input !== undefined && input.length > 0) this.take(input[0]);
    } catch (err) {
      this.fail(err, 'process');
      return false;
    }
    return true;
  }

  /** Appends a quantum to the engine's input buffer; runs the engine once its next frame is
   * due (or the buffer would overflow). */
  take(samples) {
    // Another processor of this scope may have grown the shared wasm memory, which detaches
    // every view of it: a detached view has length 0 (a property read, not a call).
    if (this.memoryF32.length === 0) this.refreshView();
    const length = samples.length;
    // No room left before the frame is due (a block larger than a quantum): what is there first.
    if (this.pending > 0 && this.pending + length > this.capacity) this.run();
    if (length <= this.capacity) {
      this.view.set(samples, this.pending);
      this.pending += length;
      if (this.pending >= this.due) this.run();
      return;
    }
    // A block beyond the whole buffer (never a render quantum): in pieces of its size.
    for (let offset = 0; offset < length; offset += this.capacity) {
      const end = Math.min(length, offset + this.capacity);
      this.view.set(samples.subarray(offset, end), 0);
      this.pending = end - offset;
      this.run();
    }
  }

  /** Hands the buffered samples to the engine (and its level meter); hands on what came. */
  run() {
    const started = clock.now();
    const length = this.pending;
    this.pending = 0;
    this.streamFrames += length;
    const completed = this.engine.process(length);
    // A call may have made wasm memory grow in principle; the views are checked first.
    if (this.memoryF32.length === 0) this.refreshView();
    if (this.synth) {
      this.handLevels(this.synth.level_count());
      if (completed > 0) {
        const posting = clock.now();
        this.handOn(completed);
        this.timing.postMs += clock.now() - posting;
      }
    } else {
      this.handLevels(completed);
    }
    this.due = this.engine.samples_needed();
    this.account(clock.now() - started, length);
  }

  /** Hands on the `count` levels the last call completed (read in bulk from wasm memory: a call
   * per level would box each one as a number). */
  handLevels(count) {
    for (let i = 0; i < count; i++) {
      const level = this.memoryF32[this.levelsAt + i];
      if (this.ring) {
        this.ring.writeLevel(level, this.epoch, this.nextFrame++);
        continue;
      }
      this.batch[this.batchCount++] = level;
      this.nextFrame++;
      if (this.batchCount === LEVELS_PER_MESSAGE) {
        const posting = clock.now();
        this.flush();
        this.timing.postMs += clock.now() - posting;
      }
    }
  }

  /** Writes the `count` new faces into the ring, or adds them to the batch and posts it when full. */
  handOn(count) {
    const all = this.facesView;
    const stride = this.stride;
    const streamTime = this.streamFrames / sampleRate;
    const calibration = this.synth.calibration_progress();
    for (let i = 0; i < count; i++) {
      const base = i * stride;
      if (this.decisionsOnly && all[base + stride - 1] !== 0) continue;
      if (this.ring) {
        this.ring.writeFace(all, base, this.epoch, currentTime, streamTime, calibration);
        continue;
      }
      const batch = this.faceBatch;
      const at = batch.count * stride;
      // An element loop: subarray() would make a view object per face.
      for (let k = 0; k < stride; k++) batch.records[at + k] = all[base + k];
      batch.meta[batch.count * 3] = currentTime;
      batch.meta[batch.count * 3 + 1] = streamTime;
      batch.meta[batch.count * 3 + 2] = calibration;
      batch.count++;
      if (batch.count === batch.capacity) this.postBatch();
    }
  }

  postBatch() {
    const batch = this.faceBatch;
    batch.levelsFirst = this.nextFrame - this.batchCount;
    batch.levelsCount = this.batchCount;
    this.port.postMessage(batch);
    this.messages++;
    batch.count = 0;
    this.batchCount = 0;
  }

  /** Adds one call's cost to the current 40 ms frame; closes frames and sends statistics. */
  account(ms, samples) {
    const t = this.timing;
    t.frameMs += ms;
    t.totalMs += ms;
    t.frameSamples += samples;
    if (t.frameSamples >= t.samplesPerFrame) {
      // The call that crosses a frame boundary counts in the frame it completes.
      t.costs[t.count % TIMING_HISTORY] = t.frameMs;
      t.count++;
      t.totalFrames++;
      t.frameMs = 0;
      t.frameSamples -= t.samplesPerFrame;
    }
    t.samplesSinceStats += samples;
    if (t.samplesSinceStats >= STATS_SECONDS * sampleRate && t.count > 0) {
      t.samplesSinceStats = 0;
      this.sendStats();
    }
  }

  sendStats() {
    const t = this.timing;
    const n = Math.min(t.count, TIMING_HISTORY);
    let sum = 0;
    for (let i = 0; i < n; i++) {
      t.sorted[i] = t.costs[i];
      sum += t.costs[i];
    }
    // The unused tail sorts last; sorting the whole array in place makes no view object.
    t.sorted.fill(Infinity, n);
    t.sorted.sort();
    const m = this.statsMessage;
    m.meanMs = sum / n;
    m.p99Ms = t.sorted[Math.min(n - 1, Math.ceil(0.99 * n) - 1)];
    m.frames = n;
    // Means per 40 ms over the whole session: the 1 ms clock's steps average out over it.
    m.sessionMs = t.totalMs / t.totalFrames;
    m.postMs = t.postMs / t.totalFrames;
    m.batches = t.count;
    // Blocks either buffer clamped, and faces the engine could not hold.
    m.dropped = this.meter.dropped() + (this.synth ? this.synth.dropped() : 0);
    m.calibration = this.synth ? this.synth.calibration_progress() : 1;
    m.messages = this.messages;
    this.port.postMessage(m);
  }

  flush() {
    this.message.first = this.nextFrame - this.batchCount;
    this.message.count = this.batchCount;
    this.port.postMessage(this.message);
    this.messages++;
    this.batchCount = 0;
  }

  fail(err, where) {
    if (this.failed) return;
    this.failed = true;
    // The engine objects are left to their finalizers: free() on the one that panicked would
    // trap again (it stays borrowed), the finalizer path only drops the reference.
    this.port.postMessage({ type: 'error', where, message: describe(err), stack: err?.stack ?? '' });
  }
}

registerProcessor('lipsync-processor', LipsyncProcessor);
