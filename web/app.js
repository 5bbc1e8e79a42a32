// Page controller: microphone mode (live lip sync in the AudioWorklet), file mode (offline
// synthesis in a Web Worker, playback locked to the audio clock), the face canvas, the level
// meter, the lip-height plot and the status lines. All engine access goes through lipsync.js.

import {
  compileEngine, supportsEngine, createEyes, createLipSync, decodeToMono, drawFace, FACE_SECONDS, loadModel,
  OfflineSynthesizer, SHAPE_LENGTH,
} from './lipsync.js';
import { NEUTRAL_SHAPE } from './face-shapes.js';
import { LevelMeterView, LevelTrack, drawHistory, toDb, trackCanvasSize } from './meter.js';
import { drawTrackPlot } from './plot.js';
import { createAvatarPanel } from './avatar-panel.js';

const HISTORY_FRAMES = 400; // 4 s of 10 ms levels under the meter
/** The paper calibrates the means on a few seconds of the speaker's voice. */
const CALIBRATE_SECONDS = 3;
const MODEL_URL = new URL('/models/default.lsm', import.meta.url);
const MIC_CONSTRAINTS = {
  audio: { echoCancellation: false, noiseSuppression: false, autoGainControl: false, channelCount: 1 },
};

const $ = (id) => document.getElementById(id);
const el = {
  mic: $('mic-button'), skip: $('skip-calibration'), calProgress: $('calibration-progress'),
  calResult: $('calibration-result'), latency: $('latency'), file: $('file-input'), drop: $('drop-zone'),
  mode: $('mode-select'), synthProgress: $('synth-progress'), play: $('play-button'), seek: $('seek'),
  position: $('position'), exportJson: $('export-json'), exportCsv: $('export-csv'), face: $('stage'),
  history: $('level-history'), plot: $('plot'), status: $('status'), modelStatus: $('model-status'),
};
const faceCtx = el.face.getContext('2d');
const eyes = createEyes({ now: performance.now() });
const track = new LevelTrack();
const meterView = new LevelMeterView($('level-meter'), $('level-readout'));
const avatarPanel = createAvatarPanel($('avatar-panel'));

let shape = NEUTRAL_SHAPE;
let shapeOverride = null;
let wasmModule = null;
let modelBytes = null;
let synthesizer = null;
let context = null;
let lipSync = null;
let graphReady = null;
let mic = null;
/** Live faces: the previous and the current one, for interpolation at display rate. */
const live = { prev: null, cur: null, arrivedAt: 0 };
/** The synthesised file: result, playback state. */
let file = null;
let calibrationSkipped = false;

/** Read-only view of the page state for tests and debugging. */
const debug = {
  state: 'loading',
  sampleRate: null,
  errors: [],
  modelError: null,
  track,
  levels: () => Array.from(track.recent(track.values.length)),
  eyes,
  /** Live faces received: {index, lipHeight, source, at (performance.now())}. */
  liveFaces: [],
  stats: null,
  calibration: 0,
  file: null,
  frames: 0,
  /** Shows `next` (54 numbers, see face.js) until a microphone or file starts. */
  setShape(next) {
    if (!next || next.length !== SHAPE_LENGTH) throw new RangeError(`a shape has ${SHAPE_LENGTH} numbers`);
    shapeOverride = Float32Array.from(next);
  },
  /** The shape drawn last. */
  shownShape: () => Array.from(shape),
};
window.lipsync = debug;

function setStatus(text, kind = 'info') {
  el.status.textContent = text;
  el.status.dataset.kind = kind;
}

function reportError(message) {
  debug.errors.push(message);
  setStatus(message, 'error');
}

async function ensureGraph() {
  if (!context) {
    context = new AudioContext({ latencyHint: 'interactive' });
    graphReady = (async () => {
      try {
        lipSync = await createLipSync(context, { model: modelBytes, wasmModule, calibrateSeconds: 0 });
      } catch (err) {
        // A model the worklet refuses: keep the meter running without it.
        if (!modelBytes) throw err;
        showModelError(err.message);
        modelBytes = null;
        lipSync = await createLipSync(context, { model: null, wasmModule });
      }
      lipSync.onlevels = (first, levels, count) => track.push(first, levels, count);
      lipSync.onface = onLiveFace;
      lipSync.onstats = onStats;
      lipSync.onerror = reportError;
      lipSync.connect(context.destination);
      debug.sampleRate = context.sampleRate;
    })();
  }
  await graphReady;
  if (context.state === 'suspended') await context.resume();
}

function onLiveFace(face) {
  if (debug.state !== 'mic') return;
  live.prev = live.cur ?? face;
  live.cur = face;
  live.arrivedAt = performance.now();
  debug.liveFaces.push({ index: face.index, lipHeight: face.lipHeight, source: face.source, at: live.arrivedAt, contextTime: face.contextTime });
  if (debug.liveFaces.length > 3000) debug.liveFaces.splice(0, 1000);
  showCalibration(face.calibration);
}

function showCalibration(progress) {
  debug.calibration = progress;
  el.calProgress.value = progress;
  const done = calibrationSkipped ? 'Skipped: adapting continuously.' : 'Calibrated.';
  const text = progress >= 1 ? done : `Calibrating… ${Math.round(progress * 100)} %`;
  if (el.calResult.textContent !== text) el.calResult.textContent = text;
  el.skip.disabled = progress >= 1 || debug.state !== 'mic';
}

function onStats(stats) {
  debug.stats = { ...stats };
  el.latency.textContent =
    `Worklet cost: ${stats.meanMs.toFixed(3)} ms per 40 ms frame (p99 ${stats.p99Ms.toFixed(2)} ms).`;
}

async function toggleMic() {
  if (mic) {
    stopMic();
    debug.state = 'idle';
    setStatus('Microphone stopped.');
    return;
  }
  el.mic.disabled = true;
  try {
    setStatus('Asking for the microphone…');
    await ensureGraph();
    stopFile();
    if (!navigator.mediaDevices?.getUserMedia) throw Object.assign(new Error('this browser has no microphone access'), { name: 'NotSupportedError' });
    const stream = await navigator.mediaDevices.getUserMedia(MIC_CONSTRAINTS);
    const source = context.createMediaStreamSource(stream);
    mic = { stream, source };
    track.reset();
    live.prev = live.cur = null;
    shapeOverride = null;
    debug.state = 'mic';
    calibrationSkipped = false;
    lipSync.reset({ calibrateSeconds: lipSync.hasModel ? CALIBRATE_SECONDS : undefined });
    source.connect(lipSync.input);
    el.mic.setAttribute('aria-pressed', 'true');
    el.mic.textContent = 'Stop microphone';
    showCalibration(lipSync.hasModel ? 0 : 1);
    setStatus(`Listening to the microphone at ${context.sampleRate} Hz.${lipSync.hasModel ? ' Speak for about 3 s to calibrate.' : ' No model: level meter only.'}`);
  } catch (err) {
    const messages = {
      NotAllowedError: 'Microphone permission was denied. Allow it in the browser to use the microphone.',
      NotFoundError: 'No microphone was found. Connect one, or drop an audio file instead.',
      NotReadableError: 'The microphone is in use by another program.',
    };
    reportError(messages[err?.name] ?? `Could not start the microphone: ${err.message}`);
  } finally {
    el.mic.disabled = false;
  }
}

function stopMic() {
  if (!mic) return;
  mic.source.disconnect();
  mic.stream.getTracks().forEach((t) => t.stop());
  mic = null;
  el.mic.setAttribute('aria-pressed', 'false');
  el.mic.textContent = 'Start microphone';
  el.skip.disabled = true;
}

function skipCalibration() {
  if (!mic || !lipSync?.hasModel) return;
  lipSync.reset({ calibrateSeconds: 0 });
  live.prev = live.cur = null;
  calibrationSkipped = true;
  showCalibration(1);
  setStatus('Calibration skipped: the means adapt to your voice as you speak.');
}

// ---- File mode ----

async function openFile(picked) {
  if (!picked) return;
  if (!synthesizer) {
    reportError('No usable model: files cannot be synthesised.');
    return;
  }
  try {
    const bytes = await picked.arrayBuffer();
    stopMic();
    stopFile();
    await ensureGraph();
    debug.state = 'synth';
    let playback;
    try {
      playback = (await decodeToMono(bytes, context)).buffer;
    } catch (err) {
      throw new Error(`${picked.name} is ${err.message}`);
    }
    file = { name: picked.name, bytes, buffer: playback, result: null, offset: 0, source: null, startedAt: 0, plot: null };
    await synthesizeCurrent();
    play();
  } catch (err) {
    debug.state = 'idle';
    reportError(`Could not open ${picked.name}: ${err.message}`);
  }
}

async function synthesizeCurrent() {
  const mode = el.mode.value;
  setStatus(`Synthesising ${file.name} (${mode})…`);
  el.synthProgress.value = 0;
  const result = await synthesizer.synthesizeFile(file.bytes, {
    mode,
    smooth: true,
    audioContext: context,
    onprogress: (f) => { el.synthProgress.value = f; },
  });
  el.synthProgress.value = 1;
  file.result = result;
  file.mode = mode;
  file.plot = null;
  const speed = file.buffer.duration / (result.ms / 1000);
  debug.file = {
    name: file.name, mode, decoder: result.decoder, faces: result.faces.length, ms: result.ms,
    duration: file.buffer.duration, speed, csv: result.csv,
  };
  el.play.disabled = false;
  el.seek.disabled = false;
  el.seek.max = String(file.buffer.duration);
  el.exportJson.disabled = false;
  el.exportCsv.disabled = false;
  setStatus(`Synthesised ${file.name}: ${result.faces.length} faces in ${result.ms.toFixed(0)} ms (${speed.toFixed(0)}x real time).`);
}

function filePosition() {
  if (!file) return 0;
  if (!file.source) return file.offset;
  return Math.min(file.buffer.duration, context.currentTime - file.startedAt);
}

function play() {
  if (!file || file.source) return;
  if (file.offset >= file.buffer.duration - 0.01) file.offset = 0;
  const source = context.createBufferSource();
  source.buffer = file.buffer;
  source.connect(context.destination);
  track.reset();
  lipSync.reset();
  source.connect(lipSync.input);
  file.source = source;
  file.startedAt = context.currentTime - file.offset;
  source.onended = () => {
    if (file?.source !== source) return;
    file.source = null;
    file.offset = file.buffer.duration;
    el.play.textContent = 'Play';
    debug.state = 'idle';
    setStatus(`Finished ${file.name}.`);
  };
  source.start(0, file.offset);
  shapeOverride = null;
  debug.state = 'file';
  el.play.textContent = 'Pause';
  setStatus(`Playing ${file.name} (${file.buffer.duration.toFixed(1)} s, ${file.mode}).`);
}

function pause() {
  if (!file?.source) return;
  file.offset = filePosition();
  const source = file.source;
  file.source = null;
  source.onended = null;
  source.stop();
  source.disconnect();
  el.play.textContent = 'Play';
  debug.state = 'paused';
  setStatus(`Paused ${file.name} at ${file.offset.toFixed(2)} s.`);
}

function stopFile() {
  if (file?.source) pause();
}

function seek(seconds) {
  if (!file) return;
  const playing = file.source !== null;
  if (playing) pause();
  file.offset = Math.max(0, Math.min(file.buffer.duration, seconds));
  if (playing) play();
  else setStatus(`Paused ${file.name} at ${file.offset.toFixed(2)} s.`);
}

/** The file's face at `seconds`, interpolated between the centres of neighbouring frames. */
function fileShape(seconds) {
  const faces = file.result.faces;
  if (faces.length === 0) return synthesizer.silenceShape;
  const p = seconds / FACE_SECONDS - 0.5;
  const j = Math.max(0, Math.min(faces.length - 1, Math.floor(p)));
  const k = Math.min(faces.length - 1, j + 1);
  const a = Math.max(0, Math.min(1, p - j));
  return mix(faces[j].shape, faces[k].shape, a);
}

const mixed = new Float32Array(SHAPE_LENGTH);
function mix(from, to, a) {
  for (let i = 0; i < SHAPE_LENGTH; i++) mixed[i] = from[i] + (to[i] - from[i]) * a;
  return mixed;
}

function download(name, type, text) {
  const url = URL.createObjectURL(new Blob([text], { type }));
  const a = document.createElement('a');
  a.href = url;
  a.download = name;
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 10_000);
}

function baseName() {
  return `${file.name.replace(/\.[^.]+$/, '')}.${file.mode}`;
}

function exportJson() {
  if (!file?.result) return;
  const body = {
    file: file.name, mode: file.mode, smooth: true, frameSeconds: FACE_SECONDS,
    faces: file.result.faces.map((f) => ({ ...f, shape: Array.from(f.shape) })),
  };
  download(`${baseName()}.json`, 'application/json', JSON.stringify(body));
}

function exportCsv() {
  if (file?.result) download(`${baseName()}.csv`, 'text/csv', file.result.csv);
}

// ---- Display ----

function currentShape(now) {
  if (shapeOverride) return shapeOverride;
  if ((debug.state === 'file' || debug.state === 'paused' || debug.state === 'idle') && file?.result) {
    return fileShape(filePosition());
  }
  if (debug.state === 'mic' && live.cur) {
    const a = Math.min(1, (now - live.arrivedAt) / (FACE_SECONDS * 1000));
    return mix(live.prev.shape, live.cur.shape, a);
  }
  return synthesizer?.silenceShape ?? NEUTRAL_SHAPE;
}

function frame(now) {
  try {
    eyes.update(now);
    shape = currentShape(now);
    drawFace(faceCtx, shape, eyes);
    // The weights of the very shape drawn, by the same Rust code as face.visemes etc.
    const avatar = synthesizer?.avatar ?? lipSync?.avatar;
    avatarPanel.update(avatar ? avatar.weigh(shape) : null);
    meterView.update(toDb(track.latest()), now);
    drawHistory(el.history, track.recent(HISTORY_FRAMES));
    if (file?.result) {
      const t = filePosition();
      file.plot = drawTrackPlot(el.plot, file.result.faces, file.buffer.duration, t, file.plot);
      el.position.textContent = `${t.toFixed(2)} s`;
      if (document.activeElement !== el.seek) el.seek.value = String(t);
    }
    debug.frames++;
  } catch (err) {
    reportError(`Drawing failed: ${err.message}`);
  }
  requestAnimationFrame(frame);
}

function showModelError(message) {
  debug.modelError = message;
  el.modelStatus.textContent = `Model error: ${message}. Lip sync is off; the level meter still works.`;
}

function wireControls() {
  el.mic.addEventListener('click', toggleMic);
  el.skip.addEventListener('click', skipCalibration);
  el.file.addEventListener('change', () => openFile(el.file.files?.[0]));
  el.play.addEventListener('click', () => (file?.source ? pause() : play()));
  el.seek.addEventListener('input', () => seek(Number(el.seek.value)));
  el.exportJson.addEventListener('click', exportJson);
  el.exportCsv.addEventListener('click', exportCsv);
  el.mode.addEventListener('change', async () => {
    if (!file) return;
    try {
      const playing = file.source !== null;
      pause();
      await synthesizeCurrent();
      if (playing) play();
    } catch (err) {
      reportError(`Could not synthesise ${file.name}: ${err.message}`);
    }
  });
  for (const type of ['dragenter', 'dragover']) {
    el.drop.addEventListener(type, (event) => {
      event.preventDefault();
      el.drop.classList.add('dragging');
    });
  }
  for (const type of ['dragleave', 'drop']) el.drop.addEventListener(type, () => el.drop.classList.remove('dragging'));
  el.drop.addEventListener('drop', (event) => {
    event.preventDefault();
    openFile(event.dataTransfer?.files?.[0]);
  });
}

async function main() {
  wireControls();
  trackCanvasSize(el.face);
  trackCanvasSize(el.history);
  trackCanvasSize(el.plot, () => { if (file) file.plot = null; });
  requestAnimationFrame(frame);
  try {
    wasmModule = await compileEngine();
  } catch (err) {
    const hint = supportsEngine() ? ' Run "npm start" to build it.' : '';
    reportError(`Could not load the WebAssembly module: ${err.message}.${hint}`);
    return;
  }
  el.mic.disabled = false;
  try {
    setStatus('Loading the model…');
    modelBytes = await loadModel(MODEL_URL);
    synthesizer = await OfflineSynthesizer.create(modelBytes);
    el.file.disabled = false;
  } catch (err) {
    modelBytes = null;
    showModelError(err.message);
  }
  debug.state = 'idle';
  setStatus(synthesizer ? 'Ready. Start the microphone or drop an audio file.' : 'Ready (level meter only). Start the microphone.');
}

main();
