// Module Web Worker for offline synthesis: parses the model once, then turns whole recordings
// into face tracks with the same Rust code as the command line.
//
// Messages in:  {type:'init', wasmUrl, model: Uint8Array, testHooks?}
//               {type:'synth', id, wav?: Uint8Array, samples?: Float32Array, sampleRate?, mode, smooth}
//               {type:'decode', id, wav: Uint8Array} (the Rust WAV decoder's mono samples)
//               {type:'test-crash'} (only with testHooks: the next synth job throws uncaught, as
//               a worker dying mid-job would; docs/robustness.md)
// Messages out: {type:'ready', sizes, silenceShape, closedLipHeight} | {type:'init-error', message}
//               {type:'progress', id, fraction} | {type:'result', id, faces, stride, csv, ms}
//               {type:'decoded', id, samples, sampleRate}
//               {type:'error', id, message, kind, fatal}
// `kind` is 'decode' when the Rust WAV decoder declined the file (the page may decode it in the
// browser instead), 'synth' otherwise. `fatal` is set after a Rust panic: the engine object that
// panicked stays borrowed, so this worker cannot be used again and must be replaced.

import init, { DecodedWav, faceStride, Synthesizer, takePanicMessage } from './pkg/lipsync_hmm.js';

let synthesizer = null;
let testHooks = false;
let crashNextJob = false;
let poisoned = null;

function describe(err) {
  return err instanceof Error ? err.message : String(err);
}

async function initialise({ wasmUrl, model, testHooks: hooks = false }) {
  testHooks = hooks === true;
  try {
    await init({ module_or_path: wasmUrl });
    synthesizer = new Synthesizer(model);
    self.postMessage({
      type: 'ready',
      stride: faceStride(),
      sizes: Array.from(synthesizer.sizes()),
      silenceShape: synthesizer.silence_shape(),
      closedLipHeight: synthesizer.closed_lip_height(),
    });
  } catch (err) {
    const panic = takePanicMessageSafely();
    self.postMessage({ type: 'init-error', message: panic ? `Rust panic: ${panic}` : describe(err) });
  }
}

function takePanicMessageSafely() {
  try {
    return takePanicMessage();
  } catch {
    return undefined;
  }
}

/** Posts a failed job's error: after a Rust panic the worker is poisoned (see the top). */
function postFailure(id, err) {
  const panic = takePanicMessageSafely();
  if (panic) {
    poisoned = `Rust panic: ${panic}`;
    self.postMessage({ type: 'error', id, kind: 'synth', fatal: true, message: poisoned });
  } else {
    self.postMessage({ type: 'error', id, kind: err?.name === 'AudioDecodeError' ? 'decode' : 'synth', fatal: false, message: describe(err) });
  }
}

function decode({ id, wav }) {
  if (poisoned) {
    self.postMessage({ type: 'error', id, kind: 'synth', fatal: true, message: poisoned });
    return;
  }
  try {
    const decoded = new DecodedWav(wav);
    const samples = decoded.samples();
    const sampleRate = decoded.sample_rate();
    decoded.free();
    self.postMessage({ type: 'decoded', id, samples, sampleRate }, [samples.buffer]);
  } catch (err) {
    postFailure(id, err);
  }
}

function synthesize({ id, wav, samples, sampleRate, mode = 'exact', smooth = true }) {
  if (crashNextJob) {
    crashNextJob = false;
    throw new Error('synthesis worker crashed (test hook)');
  }
  if (poisoned || !synthesizer) {
    self.postMessage({ type: 'error', id, kind: 'synth', fatal: Boolean(poisoned), message: poisoned ?? 'the model is not loaded' });
    return;
  }
  try {
    const started = performance.now();
    const progress = (fraction) => self.postMessage({ type: 'progress', id, fraction });
    const faces = wav
      ? synthesizer.synthesize_wav(wav, mode, smooth, progress)
      : synthesizer.synthesize(samples, sampleRate, mode, smooth, progress);
    const csv = synthesizer.to_csv(faces);
    const ms = performance.now() - started;
    self.postMessage({ type: 'result', id, faces, stride: faceStride(), csv, ms }, [faces.buffer]);
  } catch (err) {
    postFailure(id, err);
  }
}

self.onmessage = ({ data }) => {
  if (data?.type === 'init') initialise(data);
  else if (data?.type === 'synth') synthesize(data);
  else if (data?.type === 'decode') decode(data);
  else if (data?.type === 'test-crash' && testHooks) crashNextJob = true;
};
