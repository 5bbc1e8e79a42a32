// Module Web Worker for offline synthesis: parses the model once, then turns whole recordings
// into face tracks with the same Rust code as the command line.
//
// Messages in:  {type:'init', wasmUrl, model: Uint8Array}
//               {type:'synth', id, wav?: Uint8Array, samples?: Float32Array, sampleRate?, mode, smooth}
//               {type:'csv', id, faces: Float32Array}
// Messages out: {type:'ready', sizes, silenceShape, closedLipHeight} | {type:'init-error', message}
//               {type:'progress', id, fraction} | {type:'result', id, faces, stride, csv, ms}
//               {type:'error', id, message}

import init, { faceStride, Synthesizer } from './pkg/lipsync_hmm.js';

let synthesizer = null;

function describe(err) {
  return err instanceof Error ? err.message : String(err);
}

async function initialise({ wasmUrl, model }) {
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
    self.postMessage({ type: 'init-error', message: describe(err) });
  }
}

function synthesize({ id, wav, samples, sampleRate, mode = 'exact', smooth = true }) {
  if (!synthesizer) {
    self.postMessage({ type: 'error', id, message: 'the model is not loaded' });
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
    self.postMessage({ type: 'error', id, message: describe(err) });
  }
}

self.onmessage = ({ data }) => {
  if (data?.type === 'init') initialise(data);
  else if (data?.type === 'synth') synthesize(data);
};
