// Page controller: wires the microphone button, the file drop zone, the level meter, the canvas
// and the status line to the audio engine.

import { AudioEngine, compileWasm } from './audio.js';
import { LevelMeterView, LevelTrack, drawHistory, toDb, trackCanvasSize } from './meter.js';

const HISTORY_FRAMES = 400; // 4 s of 10 ms levels on the canvas

const $ = (id) => document.getElementById(id);
const micButton = $('mic-button');
const fileInput = $('file-input');
const dropZone = $('drop-zone');
const canvas = $('stage');
const statusEl = $('status');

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

function wireControls() {
  micButton.addEventListener('click', toggleMic);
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
  meterView.update(toDb(track.latest()), now);
  drawHistory(canvas, track.recent(HISTORY_FRAMES));
  requestAnimationFrame(frame);
}

async function main() {
  wireControls();
  trackCanvasSize(canvas);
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
