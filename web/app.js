// Page controller: microphone mode (live lip sync in the AudioWorklet), file mode (offline
// synthesis in a Web Worker, playback locked to the audio clock), the face canvas, the level
// meter, the lip-height plot and the status lines. All engine access goes through lipsync.js.

import {
  compileEngine, supportsEngine, createEyes, createLipSync, decodeToMono, drawFace, FACE_SECONDS, loadModel,
  OfflineSynthesizer, SHAPE_LENGTH,
} from './lipsync.js';
import { NEUTRAL_SHAPE } from './face-shapes.js';
import { LiveTrack, StreamClock } from './live-track.js';
import { LevelMeterView, LevelTrack, drawHistory, toDb, trackCanvasSize } from './meter.js';
import { drawTrackPlot } from './plot.js';
import { createAvatarPanel } from './avatar-panel.js';

const HISTORY_FRAMES = 400; // 4 s of 10 ms levels under the meter
const PARAMS = new URLSearchParams(location.search);
/**
 * Seconds of speech the microphone calibrates on (the paper calibrates the means on a few
 * seconds of the speaker's voice; the face moves meanwhile). `?calibrate=0` adapts continuously
 * from the start, as "Skip calibration" does.
 */
const CALIBRATE_SECONDS = numberParam('calibrate', 3, 0, 30);
/** How far (s) the drawn mouth may run ahead of the newest face along its motion (`?ahead=`). */
const DRAW_AHEAD_SECONDS = numberParam('ahead', 0.02, 0, 0.1);
/** Optional AudioContext sample rate (`?sampleRate=`); default: the output device's. */
const SAMPLE_RATE = numberParam('sampleRate', null, 8000, 192000);
const MODEL_URL = new URL('/models/default.lsm', import.meta.url);
const MIC_CONSTRAINTS = {
  audio: { echoCancellation: false, noiseSuppression: false, autoGainControl: false, channelCount: 1 },
};

function numberParam(name, fallback, min, max) {
  if (!PARAMS.has(name)) return fallback;
  const value = Number(PARAMS.get(name));
  if (!Number.isFinite(value) || value < min || value > max) {
    throw new RangeError(`URL parameter ${name}=${PARAMS.get(name)}: expected a number from ${min} to ${max}`);
  }
  return value;
}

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
/** Live faces on the stream clock, drawn for "now" at display rate (see live-track.js). */
const live = { track: new LiveTrack({ horizon: DRAW_AHEAD_SECONDS }), clock: new StreamClock() };
/** When recording, every drawn frame of the live face: {at, streamTime, lipHeight, output}. */
let drawnLog = null;
/** The synthesised file: result, playback state. */
let file = null;
let calibrationSkipped = false;
let contextRate = SAMPLE_RATE;

/** Read-only view of the page state for tests and debugging. */
const debug = {
  state: 'loading',
  sampleRate: null,
  errors: [],
  modelError: null,
  track,
  levels: () => Array.from(track.recent(track.values.length)),
  eyes,
  /** Live faces received: {index, time, final, lipHeight, source, at (performance.now()),
   * contextTime, streamTime, calibration}. */
  liveFaces: [],
  stats: null,
  calibration: 0,
  /** Whether the running microphone session calibrates (false: adaptive means). */
  calibrating: false,
  /** Every text the calibration line showed since the microphone started. */
  calibrationTexts: [],
  /** Starts recording every drawn live frame (for the drawn-mouth benchmark and tests). */
  recordDrawn() {
    drawnLog = [];
  },
  /** The drawn frames recorded so far, emptied. */
  takeDrawn() {
    const out = drawnLog ?? [];
    if (drawnLog) drawnLog = [];
    return out;
  },
  /** Lip height of the model's closed mouth (null without a model). */
  closedLipHeight: () => (synthesizer ? lipHeightOf(synthesizer.silenceShape) : null),
  /** The AudioContext's base and output latency (s), null before it exists. */
  audioLatency: () => (context ? { base: context.baseLatency, output: context.outputLatency ?? null } : null),
  /** Closes the audio graph; the next start makes a new AudioContext at `sampleRate` (default:
   * the device's), as after a change of device. */
  async restartAudio({ sampleRate = null } = {}) {
    stopMic();
    stopFile();
    if (context) await context.close();
    context = null;
    lipSync = null;
    graphReady = null;
    contextRate = sampleRate;
    debug.state = 'idle';
  },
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
    context = new AudioContext({ latencyHint: 'interactive', ...(contextRate ? { sampleRate: contextRate } : {}) });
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
  const at = performance.now();
  live.clock.observe(face.streamTime, at);
  live.track.push(face);
  debug.liveFaces.push({
    index: face.index, time: face.time, final: face.final, lipHeight: face.lipHeight, source: face.source, at,
    contextTime: face.contextTime, streamTime: face.streamTime, calibration: face.calibration,
  });
  if (debug.liveFaces.length > 6000) debug.liveFaces.splice(0, 2000);
  showCalibration(face.calibration);
}

function showCalibration(progress) {
  debug.calibration = progress;
  const adaptive = !debug.calibrating;
  el.calProgress.value = adaptive ? 1 : progress;
  let text;
  if (!lipSync?.hasModel) text = 'No model: nothing to calibrate.';
  else if (calibrationSkipped) text = 'Skipped: adapting continuously.';
  else if (adaptive) text = 'Adapting continuously.';
  else text = progress >= 1 ? 'Calibrated.' : `Calibrating… ${Math.round(progress * 100)} % (the face already follows you)`;
  if (el.calResult.textContent !== text) {
    el.calResult.textContent = text;
    debug.calibrationTexts.push(text);
  }
  el.skip.disabled = adaptive || progress >= 1 || debug.state !== 'mic';
}

function onStats(stats) {
  debug.stats = { ...stats };
  const seconds = (stats.batches * 0.04).toFixed(0);
  // A 1 ms clock only resolves a mean over many frames, not a single frame's 99th percentile.
  const spread = stats.clockStepMs > 0
    ? `${stats.clock}: 1 ms steps, no per-frame p99`
    : `p99 ${stats.p99Ms.toFixed(2)} ms over the last ${(stats.frames * 0.04).toFixed(0)} s, ${stats.clock}`;
  el.latency.textContent = `Worklet cost: ${stats.sessionMs.toFixed(3)} ms per 40 ms frame (mean over ${seconds} s; ${spread}).`;
}

/** The lip height (y66 - y62) of a shape. */
function lipHeightOf(s) {
  return s[37] - s[29];
}

/** The live shape for the frame starting at `now` (performance.now() ms). */
function liveShape(now) {
  const streamTime = live.clock.at(now);
  const drawn = live.track.shapeAt(streamTime);
  if (drawnLog && drawn) {
    const out = context.getOutputTimestamp?.();
    drawnLog.push({
      at: now, streamTime, lipHeight: lipHeightOf(drawn), outputContextTime: out?.contextTime ?? null,
      outputPerformanceTime: out?.performanceTime ?? null, currentTime: context.currentTime,
    });
  }
  return drawn;
}

function resetLive() {
  live.track.reset();
  live.clock.reset();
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
    resetLive();
    shapeOverride = null;
    debug.state = 'mic';
    calibrationSkipped = false;
    debug.calibrating = lipSync.hasModel && CALIBRATE_SECONDS > 0;
    debug.calibrationTexts = [];
    lipSync.reset({ calibrateSeconds: lipSync.hasModel ? CALIBRATE_SECONDS : undefined });
    source.connect(lipSync.input);
    el.mic.setAttribute('aria-pressed', 'true');
    el.mic.textContent = 'Stop microphone';
    showCalibration(debug.calibrating ? 0 : 1);
    const hint = debug.calibrating ? ` Speak for about ${CALIBRATE_SECONDS} s to calibrate.` : '';
    setStatus(`Listening to the microphone at ${context.sampleRate} Hz.${lipSync.hasModel ? hint : ' No model: level meter only.'}`);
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
  if (!mic || !lipSync?.hasModel || !debug.calibrating) return;
  // A new stream with adaptive means: the faces, levels and clock of the old one are dropped.
  lipSync.reset({ calibrateSeconds: 0 });
  track.reset();
  resetLive();
  debug.liveFaces = [];
  calibrationSkipped = true;
  debug.calibrating = false;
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
  if (debug.state === 'mic' && !live.track.empty) return liveShape(now);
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
