// AudioWorkletProcessor 'lipsync-processor': hands every render quantum to Rust.
//
// The page compiles the wasm module once and passes it in processorOptions.module; the
// constructor instantiates it synchronously. Per quantum nothing is allocated: the samples are
// copied into a Float32Array view of the Rust-owned input buffer and Rust is told the length.
// Levels go to the page in batches through one reused message object (the clone happens inside
// postMessage). process() never throws: the first error is reported through the port and the
// processor goes quiet.

import './polyfill.js';
import { initSync, LevelMeter } from '../pkg/lipsync_hmm.js';

/** Levels per message to the page: 5 x 10 ms keeps the meter smooth at 20 messages/s. */
const LEVELS_PER_MESSAGE = 5;

class LipsyncProcessor extends AudioWorkletProcessor {
  constructor(options) {
    super();
    this.failed = false;
    this.meter = null;
    this.view = null;
    this.nextFrame = 0;
    this.batch = new Float32Array(LEVELS_PER_MESSAGE);
    this.batchCount = 0;
    this.message = { type: 'levels', epoch: 0, first: 0, count: 0, levels: this.batch };
    this.port.onmessage = (event) => this.onMessage(event.data);
    try {
      const module = options?.processorOptions?.module;
      if (!(module instanceof WebAssembly.Module)) {
        throw new TypeError('processorOptions.module must be a compiled WebAssembly.Module');
      }
      const wasm = initSync({ module });
      this.memory = wasm.memory;
      this.meter = new LevelMeter(Math.round(sampleRate));
      this.inputPtr = this.meter.input_ptr();
      this.capacity = this.meter.input_capacity();
      this.refreshView();
      this.port.postMessage({ type: 'ready', sampleRate, inputCapacity: this.capacity });
    } catch (err) {
      this.fail(err, 'constructor');
    }
  }

  /** Memory growth detaches old views; re-create the view only when that happened. */
  refreshView() {
    if (this.view === null || this.view.buffer !== this.memory.buffer) {
      this.view = new Float32Array(this.memory.buffer, this.inputPtr, this.capacity);
    }
  }

  onMessage(data) {
    if (this.failed || data?.type !== 'reset') return;
    try {
      this.meter.reset();
      this.nextFrame = 0;
      this.batchCount = 0;
      this.message.epoch = data.epoch;
    } catch (err) {
      this.fail(err, 'reset');
    }
  }

  process(inputs) {
    if (this.failed) return false;
    try {
      const input = inputs[0];
      // No source connected: the input has no channels; the meter waits.
      if (input !== undefined && input.length > 0) this.consume(input[0]);
    } catch (err) {
      this.fail(err, 'process');
      return false;
    }
    return true;
  }

  consume(samples) {
    if (samples.length <= this.capacity) {
      this.consumeBlock(samples, samples.length);
      return;
    }
    // Larger-than-buffer quanta (a future render size) go through in buffer-sized pieces.
    for (let offset = 0; offset < samples.length; offset += this.capacity) {
      const piece = samples.subarray(offset, Math.min(samples.length, offset + this.capacity));
      this.consumeBlock(piece, piece.length);
    }
  }

  consumeBlock(block, length) {
    this.refreshView();
    this.view.set(block);
    const completed = this.meter.process(length);
    for (let i = 0; i < completed; i++) {
      this.batch[this.batchCount++] = this.meter.level(i);
      this.nextFrame++;
      if (this.batchCount === LEVELS_PER_MESSAGE) this.flush();
    }
  }

  flush() {
    this.message.first = this.nextFrame - this.batchCount;
    this.message.count = this.batchCount;
    this.port.postMessage(this.message);
    this.batchCount = 0;
  }

  fail(err, where) {
    if (this.failed) return;
    this.failed = true;
    const message = err instanceof Error ? `${err.name}: ${err.message}` : String(err);
    this.port.postMessage({ type: 'error', where, message, stack: err?.stack ?? '' });
  }
}

registerProcessor('lipsync-processor', LipsyncProcessor);
