// Bench processor: the three engines inside the AudioWorklet, on the same samples.
// Commands arrive on the port ('cpu', 'trace', 'construct'); with processorOptions.live the
// processor also runs our engine on its real input, quantum by quantum (the soak).
// The only clock here is Date.now() (1 ms steps): loops are timed as a whole, and the live path
// sums per-call deltas, whose rounding errors average out over many calls.
import './polyfill.js';
import { OurEngine, HeadEngine, WlipEngine, runSteps, trace, initOurs } from './engines.js';

class BenchProcessor extends AudioWorkletProcessor {
  constructor(options) {
    super();
    this.opts = options.processorOptions;
    initOurs(this.opts.ourModule);
    this.port.onmessage = (e) => this.command(e.data);
    if (this.opts.live) {
      this.ours = new OurEngine(this.opts.ourModule, this.opts.modelBytes, sampleRate);
      this.live = { quanta: 0, cpuMs: 0, lastReport: 0, started: currentFrame };
    }
  }

  engines() {
    const o = this.opts;
    return {
      ours: new OurEngine(o.ourModule, o.modelBytes, sampleRate),
      headaudio: new HeadEngine(o.headModel, sampleRate),
      wlipsync: new WlipEngine(o.wlipModule, o.wlipProfile, sampleRate),
    };
  }

  command(msg) {
    try {
      if (msg.cmd === 'cpu') this.port.postMessage({ cmd: 'cpu', result: this.cpu(msg) });
      else if (msg.cmd === 'trace') this.port.postMessage({ cmd: 'trace', result: this.trace(msg) });
      else if (msg.cmd === 'construct') this.port.postMessage({ cmd: 'construct', result: this.construct(msg) });
    } catch (err) {
      this.port.postMessage({ cmd: msg.cmd, error: `${err?.message ?? err}\n${err?.stack ?? ''}` });
    }
  }

  /** Milliseconds per run over the whole recording, engines interleaved run by run. */
  cpu({ samples, runs }) {
    const engines = this.engines();
    const ms = { ours: [], headaudio: [], wlipsync: [] };
    for (let r = 0; r < runs; r++) {
      for (const [name, engine] of Object.entries(engines)) {
        engine.reset();
        const t0 = Date.now();
        runSteps(engine, samples);
        ms[name].push(Date.now() - t0);
      }
    }
    const faces = engines.ours.faceCount;
    engines.ours.free();
    return { ms, faces, typeofPerformance: typeof performance };
  }

  /** Opening after every quantum; `ours_unsmoothed` shows what the smoothing adds to the lag. */
  trace({ samples }) {
    const engines = { ...this.engines(), ours_unsmoothed: new OurEngine(this.opts.ourModule, this.opts.modelBytes, sampleRate, false) };
    const out = {};
    for (const [name, engine] of Object.entries(engines)) {
      out[name] = Array.from(trace(engine, samples, sampleRate));
      if (name.startsWith('ours')) engine.free();
    }
    return out;
  }

  /** LiveSynth construction (model parse and set-up) in the worklet, `reps` times. */
  construct({ reps }) {
    const t0 = Date.now();
    for (let i = 0; i < reps; i++) {
      new OurEngine(this.opts.ourModule, this.opts.modelBytes, sampleRate).free();
    }
    return { msEach: (Date.now() - t0) / reps, reps };
  }

  process(inputs, outputs) {
    const live = this.live;
    const block = inputs[0]?.[0];
    if (!live || !block) return true;
    const t0 = Date.now();
    this.ours.step(block);
    live.cpuMs += Date.now() - t0;
    live.quanta++;
    if (currentFrame - live.lastReport >= sampleRate) {
      live.lastReport = currentFrame;
      this.port.postMessage({
        cmd: 'live',
        frame: currentFrame - live.started,
        quanta: live.quanta,
        faces: this.ours.faceCount,
        decisions: this.ours.decisionCount,
        cpuMs: live.cpuMs,
        memoryBytes: this.ours.memoryBytes(),
        dropped: this.ours.dropped(),
      });
    }
    return true;
  }
}

registerProcessor('bench-engines', BenchProcessor);
