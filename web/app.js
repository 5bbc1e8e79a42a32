// Page controller: wires the microphone button, the calibration, the file drop zone, the face
// canvas, the level meter and the status line to the audio engine.

import { AudioEngine, compileWasm } from './audio.js';
import { createEyes, drawFace, SHAPE_LENGTH } from './face.js';
import { NEUTRAL_SHAPE } from './face-shapes.js';
import { LevelMeterView, LevelTrack, drawHistory, toDb, trackCanvasSize } from './meter.js';

const HISTORY_FRAMES = 400; // 4 s of 10 ms levels under the meter
const CALIBRATION_MS = 2000;
/** The noise floor is this quantile of the calibration levels: robust to a cough or a click. */
const NOISE_FLOOR_QUANTILE = 0.5;

const $ = (id) => document.getElementById(id);
const micButton = $('mic-button');
const fileInput = $('file-input');
const dropZone = $('drop-zone');
const faceCanvas = $('stage');
const historyCanvas = $('level-history');
const calibrateButton = $('calibrate-button');
const calibrationResult = $('calibration-result');
const statusEl = $('status');
const faceCtx = faceCanvas.getContext('2d');
const eyes = createEyes({ now: performance.now() });
let shape = NEUTRAL_SHAPE;

const track = new LevelTrack();
const meterView = new LevelMeterView($('level-meter'), $('level-readout'));

/** Read-only view of the page state for tests and debugging. */
const debug = {
  state: 'loading',
  sampleRate: null,
  errors: [],
  track,
  /** The current stream's levels, oldest first (the last 60 s at most). */
  levels: () => Array.from(track.recent(track.values.length)),
  calibration: null,
  eyes,
  /** Shows `next` (54 numbers, see face.js) from the next displayed frame on. */
  setShape(next) {
    if (!next || next.length !== SHAPE_LENGTH) throw new RangeError(`a shape has ${SHAPE_LENGTH} numbers`);
    shape = Float32Array.from(next);
  },
  frames: 0,
};
window.lipsync = debug;

let engine = null;

function setStatus(text, kind = 'info') {
  statusEl.textContent = text;
  statusEl.dataset.kind = kind;
}

function reportError(message) {
  debug.errors.push(message);
  debug.state = 'error';
  setStatus(message, 'error');
}

function setMicButton(active) {
  micButton.setAttribute('aria-pressed', String(active));
  micButton.textContent = active ? 'Stop microphone' : 'Start microphone';
}

async function toggleMic() {
  if (!engine) return;
  if (engine.micActive) {
    engine.stopMic();
    setMicButton(false);
    calibrateButton.disabled = true;
    debug.state = 'idle';
    setStatus('Microphone stopped.');
    return;
  }
  micButton.disabled = true;
  try {
    setStatus('Asking for the microphone…');
    await engine.startMic();
    track.reset();
    debug.sampleRate = engine.sampleRate;
    debug.state = 'mic';
    setMicButton(true);
    calibrateButton.disabled = false;
    setStatus(`Listening to the microphone at ${engine.sampleRate} Hz.`);
  } catch (err) {
    const denied = err?.name === 'NotAllowedError';
    reportError(denied ? 'Microphone permission was denied.' : `Could not start the microphone: ${err.message}`);
  } finally {
    micButton.disabled = false;
  }
}

async function playFile(file) {
  if (!engine || !file) return;
  try {
    setStatus(`Decoding ${file.name}…`);
    const { duration, ended } = await engine.playFile(await file.arrayBuffer());
    track.reset();
    setMicButton(false);
    calibrateButton.disabled = true;
    debug.sampleRate = engine.sampleRate;
    debug.state = 'file';
    setStatus(`Playing ${file.name} (${duration.toFixed(1)} s).`);
    ended.then(() => {
      if (debug.state !== 'file') return;
      debug.state = 'idle';
      setStatus(`Finished ${file.name}.`);
    });
  } catch (err) {
    reportError(`Could not play ${file.name}: ${err.message}`);
  }
}

/** Measures the noise floor: the median 10 ms level over 2 s of the live microphone. */
async function calibrate() {
  if (!engine?.micActive) return;
  calibrateButton.disabled = true;
  calibrationResult.textContent = 'Measuring… stay quiet.';
  const from = track.length;
  await new Promise((resolve) => setTimeout(resolve, CALIBRATION_MS));
  calibrateButton.disabled = !engine.micActive;
  const frames = Math.min(track.length - from, track.values.length);
  if (frames < (CALIBRATION_MS / 10) * 0.5) {
    calibrationResult.textContent = 'Too few levels arrived; try again.';
    return;
  }
  const dbs = Array.from(track.recent(frames), toDb).sort((a, b) => a - b);
  const noiseFloorDb = dbs[Math.floor(NOISE_FLOOR_QUANTILE * (dbs.length - 1))];
  debug.calibration = { noiseFloorDb, frames };
  calibrationResult.textContent = `Noise floor: ${Math.round(noiseFloorDb)} dBFS`;
  setStatus(`Calibrated over ${(frames / 100).toFixed(1)} s.`);
}

function wireControls() {
  micButton.addEventListener('click', toggleMic);
  calibrateButton.addEventListener('click', calibrate);
  fileInput.addEventListener('change', () => playFile(fileInput.files?.[0]));
  for (const type of ['dragenter', 'dragover']) {
    dropZone.addEventListener(type, (event) => {
      event.preventDefault();
      dropZone.classList.add('dragging');
    });
  }
  for (const type of ['dragleave', 'drop']) {
    dropZone.addEventListener(type, () => dropZone.classList.remove('dragging'));
  }
  dropZone.addEventListener('drop', (event) => {
    event.preventDefault();
    playFile(event.dataTransfer?.files?.[0]);
  });
}

function frame(now) {
  try {
    eyes.update(now);
    drawFace(faceCtx, shape, eyes);
    meterView.update(toDb(track.latest()), now);
    drawHistory(historyCanvas, track.recent(HISTORY_FRAMES));
    debug.frames++;
  } catch (err) {
    reportError(`Drawing failed: ${err.message}`);
    return;
  }
  requestAnimationFrame(frame);
}

async function main() {
  wireControls();
  trackCanvasSize(faceCanvas);
  trackCanvasSize(historyCanvas);
  requestAnimationFrame(frame);
  try {
    const module = await compileWasm(new URL('./pkg/lipsync_hmm_bg.wasm', import.meta.url));
    engine = new AudioEngine(module, {
      onLevels: (first, levels, count) => track.push(first, levels, count),
      onError: reportError,
    });
    micButton.disabled = false;
    fileInput.disabled = false;
    debug.state = 'idle';
    setStatus('Ready. Start the microphone or drop an audio file.');
  } catch (err) {
    reportError(`Could not load the WebAssembly module: ${err.message}. Run "npm start" to build it.`);
  }
}

main();
