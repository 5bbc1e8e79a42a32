// Page controller: microphone mode (live lip sync in the AudioWorklet), file mode (offline
// synthesis in a Web Worker, playback locked to the audio clock), the face canvas, the level
// meter, the lip-height plot and the status lines. All engine access goes through lipsync.js.

import {
  CALIBRATE_RANGE, canShareMemory, compileEngine, supportsEngine, createEyes, createLipSync, decodeToMono, drawFace, FACE_SECONDS, FALLBACK_SAMPLE_RATE,
  isWav, LiveTrack, loadModel, OfflineSynthesizer, SampleRateError, SHAPE_LENGTH, StreamClock,
} from './lipsync.js';
import { NEUTRAL_SHAPE } from './face-shapes.js';
import { LevelMeterView, LevelTrack, drawHistory, toDb, trackCanvasSize } from './meter.js';
import { drawTrackPlot } from './plot.js';
import { createAvatarPanel } from './avatar-panel.js';

const HISTORY_FRAMES = 400; // 4 s of 10 ms levels under the meter
const PARAMS = new URLSearchParams(location.search);
/** URL parameters that were not understood: shown once the page is up, their defaults used. */
const paramErrors = [];
/** Longest calibration the page offers (s); the engine's shortest is CALIBRATE_RANGE[0]. */
const MAX_CALIBRATE_SECONDS = 30;
/**
 * The microphone's calibration: `seconds` of audio it calibrates on (the paper calibrates the
 * means on a few seconds of the speaker's voice), the face moving meanwhile (`?calibrate=S`,
 * default 3; 0 adapts continuously from the start, as "Skip calibration" does) or, with
 * `?calibrate-wait=S`, the mouth closed until the S seconds are over (the paper's mode, the
 * command line's --calibrate-wait).
 */
const CALIBRATION = calibrationParams();
/** How far (s) the drawn mouth may run ahead of the newest face along its motion (`?ahead=`). */
const DRAW_AHEAD_SECONDS = numberParam('ahead', 0.01, 0, 0.1);
/** How the worklet hands faces over (`?transport=auto|shared|message`, see createLipSync). */
const TRANSPORT = sharedOrAuto(choiceParam('transport', 'auto', ['auto', 'shared', 'message']));
/** Optional AudioContext sample rate (`?sampleRate=`); default: the output device's. */
const SAMPLE_RATE = numberParam('sampleRate', null, 8000, 192000);
const MODEL_URL = new URL('/models/default.lsm', import.meta.url);
const MIC_CONSTRAINTS = {
  audio: { echoCancellation: false, noiseSuppression: false, autoGainControl: false, channelCount: 1 },
};
/** `?test-hooks` in the address enables the engines' failure hooks (docs/robustness.md). */
const TEST_HOOKS = new URLSearchParams(location.search).has('test-hooks');

function numberParam(name, fallback, min, max) {
  if (!PARAMS.has(name)) return fallback;
  const value = Number(PARAMS.get(name));
  if (PARAMS.get(name).trim() === '' || !Number.isFinite(value) || value < min || value > max) {
    paramErrors.push(`URL parameter ${name}=${PARAMS.get(name)} ignored: expected a number from ${min} to ${max}`);
    return fallback;
  }
  return value;
}

/** `?calibrate=` or `?calibrate-wait=` (not both): {seconds, wait}; bad values named, default used. */
function calibrationParams() {
  const fallback = { seconds: 3, wait: false };
  if (PARAMS.has('calibrate') && PARAMS.has('calibrate-wait')) {
    paramErrors.push('URL parameters calibrate and calibrate-wait ignored: give one of them (calibrate-wait=S keeps the mouth closed while it calibrates)');
    return fallback;
  }
  const wait = PARAMS.has('calibrate-wait');
  const name = wait ? 'calibrate-wait' : 'calibrate';
  if (!PARAMS.has(name)) return fallback;
  const raw = PARAMS.get(name);
  const seconds = Number(raw);
  const [min] = CALIBRATE_RANGE;
  const allowsZero = !wait;
  const ok = raw.trim() !== '' && Number.isFinite(seconds)
    && ((allowsZero && seconds === 0) || (seconds >= min && seconds <= MAX_CALIBRATE_SECONDS));
  if (!ok) {
    const expected = `${allowsZero ? '0 (adapt continuously) or ' : ''}a number of seconds from ${min} to ${MAX_CALIBRATE_SECONDS}`;
    paramErrors.push(`URL parameter ${name}=${raw} ignored: expected ${expected}`);
    return fallback;
  }
  return { seconds, wait };
}

function choiceParam(name, fallback, choices) {
  if (!PARAMS.has(name)) return fallback;
  const value = PARAMS.get(name);
  if (!choices.includes(value)) {
    paramErrors.push(`URL parameter ${name}=${value} ignored: expected ${choices.join(', ')}`);
    return fallback;
  }
  return value;
}

/** `?transport=shared` where the page is not cross-origin isolated: named, and 'auto' used. */
function sharedOrAuto(transport) {
  if (transport !== 'shared' || canShareMemory()) return transport;
  paramErrors.push('URL parameter transport=shared ignored: this page is not cross-origin isolated (it needs the COOP/COEP headers), so faces are posted');
  return 'auto';
}

const $ = (id) => document.getElementById(id);
const el = {
  mic: $('mic-button'), skip: $('skip-calibration'), calProgress: $('calibration-progress'),
  calResult: $('calibration-result'), latency: $('latency'), file: $('file-input'), drop: $('drop-zone'),
  mode: $('mode-select'), synthProgress: $('synth-progress'), play: $('play-button'), seek: $('seek'),
  position: $('position'), exportJson: $('export-json'), exportCsv: $('export-csv'), face: $('stage'),
  cancel: $('cancel-synth'),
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
/** The synthesis under way: {controller, generation}; a newer file or mode supersedes it. */
let job = null;
let jobGeneration = 0;
let calibrationSkipped = false;
let contextRate = SAMPLE_RATE;
/** The last face drawn without an error: drawn again while a newer one cannot be. */
const lastGoodShape = Float32Array.from(NEUTRAL_SHAPE);
const reportedOnce = new Set();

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
  /** How the worklet hands faces over: 'shared' (memory, the page is cross-origin isolated) or 'message'. */
  transport: null,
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
  /** Connects (true) or disconnects (false) the microphone from the worklet, which then idles:
   * the bench compares the audio thread's CPU time with and without our processor's work. From
   * the first call on the microphone also feeds a muted sink, so that the browser captures and
   * resamples it in both states and the difference is the worklet's alone. */
  connectMicrophone(on) {
    if (!mic || !lipSync) return false;
    if (!mic.mutedSink) {
      mic.mutedSink = new GainNode(context, { gain: 0 });
      mic.mutedSink.connect(context.destination);
      mic.source.connect(mic.mutedSink);
    }
    if (on === (mic.toWorklet !== false)) return true;
    if (on) mic.source.connect(lipSync.input);
    else mic.source.disconnect(lipSync.input);
    mic.toWorklet = on;
    return true;
  },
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
  /** Messages of worklet failures the page recovered from. */
  restarts: [],
  /** Set when the audio device's rate had to be replaced: {deviceRate, contextRate, message}. */
  resampled: null,
  /** Shows `next` (54 numbers, see face.js) until a microphone or file starts. */
  setShape(next) {
    if (!next || next.length !== SHAPE_LENGTH) throw new RangeError(`a shape has ${SHAPE_LENGTH} numbers`);
    shapeOverride = Float32Array.from(next);
  },
  /** The shape drawn last. */
  shownShape: () => Array.from(shape),
};
if (TEST_HOOKS) {
  /** Makes the live engine panic in its next quantum. */
  debug.panicWorklet = () => lipSync?.testPanic();
  /** Makes the live engine clamp one oversized input block, as an overflow would. */
  debug.overflowWorklet = () => lipSync?.testOverflow();
  /** Makes the synthesis worker die in its next job. */
  debug.crashWorker = () => synthesizer?.testCrash();
}
window.lipsync = debug;

function setStatus(text, kind = 'info') {
  el.status.textContent = text;
  el.status.dataset.kind = kind;
}

function reportError(message) {
  debug.errors.push(message);
  setStatus(message, 'error');
}

/** Reports a message the first time only (errors that would repeat every animation frame). */
function reportErrorOnce(message) {
  if (reportedOnce.has(message)) return;
  reportedOnce.add(message);
  reportError(message);
}

async function startLipSync(ctx, model) {
  return createLipSync(ctx, { model, wasmModule, calibrateSeconds: 0, transport: TRANSPORT, testHooks: TEST_HOOKS });
}

/** The AudioContext and the live engine; a device rate the engine does not take is resampled. */
async function buildGraph() {
  context = new AudioContext({ latencyHint: 'interactive', ...(contextRate ? { sampleRate: contextRate } : {}) });
  try {
    lipSync = await startLipSync(context, modelBytes);
  } catch (err) {
    if (err instanceof SampleRateError) {
      // The browser resamples the device's audio into a context created at a rate we take.
      const deviceRate = context.sampleRate;
      await context.close();
      context = new AudioContext({ latencyHint: 'interactive', sampleRate: FALLBACK_SAMPLE_RATE });
      debug.resampled = {
        deviceRate, contextRate: context.sampleRate,
        message: `The audio device runs at ${deviceRate} Hz, outside the ${err.min}-${err.max} Hz the engine takes: its audio is resampled to ${context.sampleRate} Hz.`,
      };
    } else if (!modelBytes) {
      throw err;
    } else {
      // A model the worklet refuses: keep the meter running without it.
      showModelError(err.message);
      modelBytes = null;
    }
    try {
      lipSync = await startLipSync(context, modelBytes);
    } catch (again) {
      if (!(again instanceof SampleRateError)) throw again;
      // Even the resampled context is refused: the meter runs, the model stays for files.
      reportError(`Live lip sync is off: ${again.message}. Files can still be synthesised.`);
      lipSync = await startLipSync(context, null);
    }
  }
  lipSync.onlevels = (first, levels, count) => track.push(first, levels, count);
  lipSync.onface = onLiveFace;
  lipSync.onstats = onStats;
  lipSync.onrestart = onEngineRestart;
  lipSync.onerror = reportError;
  lipSync.connect(context.destination);
  debug.sampleRate = context.sampleRate;
  debug.transport = lipSync.transport;
}

async function ensureGraph() {
  if (!context) graphReady = buildGraph();
  await graphReady;
  if (context.state === 'suspended') await context.resume();
}

/** The worklet failed and lipsync.js replaced it: say so once, start the stream over. */
function onEngineRestart({ message }) {
  debug.restarts.push(message);
  resetLive();
  track.reset();
  setStatus(`The audio engine failed and was restarted; it keeps listening. (${message})`, 'warning');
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
  else if (progress >= 1) text = 'Calibrated.';
  else if (CALIBRATION.wait) text = `Calibrating… ${Math.round(progress * 100)} % (the mouth stays closed until it is done)`;
  else text = `Calibrating… ${Math.round(progress * 100)} % (the face already follows you)`;
  if (el.calResult.textContent !== text) {
    el.calResult.textContent = text;
    debug.calibrationTexts.push(text);
  }
  el.skip.disabled = adaptive || progress >= 1 || debug.state !== 'mic';
}

function onStats(stats) {
  debug.stats = { ...stats };
  const seconds = stats.batches * 0.04;
  // A 1 ms clock only resolves a mean over many frames, not a single frame's 99th percentile.
  const spread = stats.clockStepMs > 0
    ? `${stats.clock}: 1 ms steps, no per-frame p99`
    : `p99 ${stats.p99Ms.toFixed(2)} ms over the last ${(stats.frames * 0.04).toFixed(0)} s, ${stats.clock}`;
  const transport = stats.transport === 'shared'
    ? 'faces through shared memory'
    : `faces posted, ${(stats.messages / Math.max(seconds, 0.04)).toFixed(0)} messages/s`;
  // Overflows (input clamped, faces dropped or read too late) are 0 in normal use; when not, they must show.
  const dropped = stats.dropped > 0 ? ` Dropped: ${stats.dropped} (input clamped or faces lost).` : '';
  const missed = stats.missed > 0 ? ` Missed: ${stats.missed} faces or levels the page read too late.` : '';
  el.latency.textContent = `Worklet cost: ${stats.sessionMs.toFixed(3)} ms per 40 ms frame (mean over ${seconds.toFixed(0)} s; ${spread}; ${transport}).${dropped}${missed}`;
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
    debug.liveFaces = [];
    shapeOverride = null;
    debug.state = 'mic';
    calibrationSkipped = false;
    debug.calibrating = lipSync.hasModel && CALIBRATION.seconds > 0;
    debug.calibrationTexts = [];
    lipSync.reset(lipSync.hasModel ? { calibrateSeconds: CALIBRATION.seconds, waitForCalibration: CALIBRATION.wait } : {});
    source.connect(lipSync.input);
    el.mic.setAttribute('aria-pressed', 'true');
    el.mic.textContent = 'Stop microphone';
    showCalibration(debug.calibrating ? 0 : 1);
    const hint = debug.calibrating ? ` Speak for about ${CALIBRATION.seconds} s to calibrate.` : '';
    const resampled = debug.resampled ? ` ${debug.resampled.message}` : '';
    setStatus(`Listening to the microphone at ${context.sampleRate} Hz.${lipSync.hasModel ? hint : ' No model: level meter only.'}${resampled}`);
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
  mic.mutedSink?.disconnect();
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

/** Starts a synthesis job, cancelling the one under way: only the newest job may show its result. */
function beginJob() {
  job?.controller.abort();
  const current = { controller: new AbortController(), generation: ++jobGeneration };
  job = current;
  el.cancel.disabled = false;
  return current;
}

function endJob(current) {
  if (job !== current) return;
  job = null;
  el.cancel.disabled = true;
}

const isCurrent = (current) => job === current;

async function openFile(picked) {
  if (!picked) return;
  if (!synthesizer) {
    reportError('No usable model: files cannot be synthesised.');
    return;
  }
  const current = beginJob();
  try {
    const bytes = await picked.arrayBuffer();
    if (!isCurrent(current)) return;
    stopMic();
    stopFile();
    await ensureGraph();
    if (!isCurrent(current)) return;
    debug.state = 'synth';
    setStatus(`Decoding ${picked.name}…`);
    let playback;
    try {
      playback = (await decodeToMono(bytes, context)).buffer;
    } catch (err) {
      if (!isWav(bytes)) throw new Error(`${picked.name} is ${err.message}`);
      // Some WAV encodings (64-bit float) only the Rust decoder reads.
      try {
        playback = await synthesizer.decodeWav(bytes, context, { signal: current.controller.signal });
      } catch (rust) {
        if (rust.name === 'AbortError') throw rust;
        throw new Error(`${picked.name} is ${err.message}; the Rust WAV decoder: ${rust.message}`);
      }
    }
    if (!isCurrent(current)) return;
    const next = { name: picked.name, bytes, buffer: playback, result: null, offset: 0, source: null, startedAt: 0, plot: null };
    await synthesize(next, current);
    if (!isCurrent(current)) return;
    file = next;
    showSynthesised();
    play();
  } catch (err) {
    // A newer file or a cancel took over; that one reports for itself.
    if (!isCurrent(current) && err.name !== 'AbortError') return;
    debug.state = 'idle';
    if (err.name === 'AbortError') setStatus(`Cancelled ${picked.name}.`);
    else reportError(`Could not open ${picked.name}: ${err.message}`);
  } finally {
    endJob(current);
  }
}

/** Synthesises `target` with the selected algorithm; the result lands only if `current` is still the newest job. */
async function synthesize(target, current) {
  const mode = el.mode.value;
  setStatus(`Synthesising ${target.name} (${mode})…`);
  el.synthProgress.value = 0;
  const result = await synthesizer.synthesizeFile(target.bytes, {
    mode,
    smooth: true,
    audioContext: context,
    audioBuffer: target.buffer,
    signal: current.controller.signal,
    onprogress: (f) => { if (isCurrent(current)) el.synthProgress.value = f; },
  });
  if (!isCurrent(current)) return;
  el.synthProgress.value = 1;
  target.result = result;
  target.mode = mode;
  target.plot = null;
}

/** Shows the current file's synthesis: controls, summary, which decoder ran. */
function showSynthesised() {
  const { result, mode } = file;
  const speed = file.buffer.duration / (result.ms / 1000);
  debug.file = {
    name: file.name, mode, decoder: result.decoder, wavError: result.wavError ?? null, faces: result.faces.length,
    ms: result.ms, duration: file.buffer.duration, speed, csv: result.csv,
  };
  el.play.disabled = false;
  el.seek.disabled = false;
  el.seek.max = String(file.buffer.duration);
  el.exportJson.disabled = false;
  el.exportCsv.disabled = false;
  const decoder = result.decoder === 'browser'
    ? result.wavError ? ` Decoded by the browser: the Rust WAV decoder declined it (${result.wavError}).` : ' Decoded by the browser.'
    : ' Decoded by the Rust WAV decoder.';
  setStatus(`Synthesised ${file.name}: ${result.faces.length} faces in ${result.ms.toFixed(0)} ms (${speed.toFixed(0)}x real time).${decoder}`);
}

function cancelSynthesis() {
  job?.controller.abort();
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

/** Throws unless `next` is a drawable face: 54 finite numbers. */
function checkShape(next) {
  if (!next || next.length !== SHAPE_LENGTH) throw new RangeError(`a face has ${SHAPE_LENGTH} numbers, got ${next?.length}`);
  for (let i = 0; i < SHAPE_LENGTH; i++) {
    if (!Number.isFinite(next[i])) throw new RangeError(`coordinate ${i} of the face is ${next[i]}`);
  }
}

/** Draws the current face, or the last good one when it cannot be drawn (reported once). */
function drawCurrentFace(now) {
  try {
    const next = currentShape(now);
    checkShape(next);
    drawFace(faceCtx, next, eyes);
    lastGoodShape.set(next);
    shape = next;
  } catch (err) {
    reportErrorOnce(`Drawing failed: ${err.message}; showing the last good face.`);
    shape = lastGoodShape;
    drawFace(faceCtx, lastGoodShape, eyes);
  }
}

function frame(now) {
  try {
    // Faces in shared memory are read here, so the newest one is drawn in this frame.
    lipSync?.poll();
    eyes.update(now);
    drawCurrentFace(now);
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
    reportErrorOnce(`Drawing failed: ${err.message}`);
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
  el.cancel.addEventListener('click', cancelSynthesis);
  el.mode.addEventListener('change', async () => {
    if (!file) return;
    const target = file;
    const current = beginJob();
    try {
      const playing = target.source !== null;
      pause();
      await synthesize(target, current);
      if (!isCurrent(current) || file !== target) return;
      showSynthesised();
      if (playing) play();
    } catch (err) {
      if (err.name === 'AbortError') setStatus(`Cancelled the new synthesis of ${target.name}.`);
      else if (isCurrent(current)) reportError(`Could not synthesise ${target.name}: ${err.message}`);
    } finally {
      endJob(current);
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
    synthesizer = await OfflineSynthesizer.create(modelBytes, undefined, { testHooks: TEST_HOOKS });
    el.file.disabled = false;
  } catch (err) {
    modelBytes = null;
    showModelError(err.message);
  }
  debug.state = 'idle';
  setStatus(synthesizer ? 'Ready. Start the microphone or drop an audio file.' : 'Ready (level meter only). Start the microphone.');
  // After "Ready": the page works with the defaults, and says what it did not take.
  if (paramErrors.length) reportError(`${paramErrors.join('; ')}.`);
}

main();
