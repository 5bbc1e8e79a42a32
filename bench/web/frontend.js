// Feature extraction speed in wasm, for the Worker (performance.now()) and for Node (process CPU
// time): the batch and the streaming front end (`FeatureExtractor`, src/wasm/features.rs) over
// the same recording as the native bench (benches/pipeline.rs), the median of `runs` with its spread. The samples are
// copied into wasm memory once, before timing; each timed call runs the whole recording inside
// wasm, streaming in 128-sample blocks as the native bench does.

import { summariseRuns } from './runs.js';

/** Block size of the streaming run: the AudioWorklet's render quantum. */
export const FRONT_END_BLOCK = 128;

/** `FeatureExtractor` is the class of an initialised wasm-bindgen glue; `clockMs()` a clock. */
export function measureFrontEnd(FeatureExtractor, { samples, rate, modelBytes, runs, clockMs }) {
  const extractor = new FeatureExtractor(rate, modelBytes ? new Uint8Array(modelBytes) : undefined, undefined);
  try {
    extractor.set_samples(samples);
    const seconds = samples.length / rate;
    const time = (run) => {
      // One untimed run first: V8 compiles wasm lazily and tiers it up in the background, which
      // a process CPU clock would count.
      const frames = run();
      const ms = [];
      for (let r = 0; r < runs; r++) {
        const t0 = clockMs();
        run();
        ms.push(clockMs() - t0);
      }
      const summary = summariseRuns(ms, seconds);
      return { frames, ...summary, audioSecondsPerSecond: summary.timesRealTime };
    };
    return {
      audioSeconds: seconds,
      sampleRate: rate,
      block: FRONT_END_BLOCK,
      modelConfig: Boolean(modelBytes),
      batch: time(() => extractor.batch()),
      streaming: time(() => extractor.streaming(FRONT_END_BLOCK)),
    };
  } finally {
    extractor.free();
  }
}
