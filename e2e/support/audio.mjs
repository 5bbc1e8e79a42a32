// Test audio for the browser tests: speech with silences made by espeak-ng and sox, a small
// WAV reader, an independent 10 ms RMS track and alignment by correlation.

import { execFileSync } from 'node:child_process';
import { mkdirSync, readFileSync, rmSync } from 'node:fs';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';

export const ARTIFACTS = resolve(dirname(fileURLToPath(import.meta.url)), '..', '.artifacts');
/** The fake microphone's input: 48 kHz mono 16-bit, silence / sentence / silence / sentence. */
export const SPEECH_WAV = join(ARTIFACTS, 'speech.wav');

const SENTENCES = [
  'The quick brown fox jumps over the lazy dog.',
  'Lip sync follows the voice, one frame at a time.',
];

function run(cmd, args) {
  try {
    execFileSync(cmd, args, { stdio: ['ignore', 'ignore', 'pipe'] });
  } catch (err) {
    const stderr = err.stderr?.toString().trim() ?? '';
    throw new Error(`${cmd} ${args.join(' ')} failed: ${stderr || err.message}`);
  }
}

/** Writes SPEECH_WAV (1 s silence, sentence, 1 s silence, sentence, 1 s silence). */
export function makeSpeechWav() {
  mkdirSync(ARTIFACTS, { recursive: true });
  const parts = [];
  const silence = join(ARTIFACTS, 'silence-1s.wav');
  run('sox', ['-n', '-r', '48000', '-c', '1', '-b', '16', silence, 'trim', '0', '1']);
  parts.push(silence);
  SENTENCES.forEach((text, i) => {
    const raw = join(ARTIFACTS, `sentence-${i}-espeak.wav`);
    const resampled = join(ARTIFACTS, `sentence-${i}.wav`);
    run('espeak-ng', ['-v', 'en', '-s', '150', '-w', raw, text]);
    run('sox', [raw, '-r', '48000', '-c', '1', '-b', '16', resampled, 'gain', '-n', '-3']);
    rmSync(raw);
    parts.push(resampled, silence);
  });
  run('sox', [...parts, SPEECH_WAV]);
  return SPEECH_WAV;
}

/** A fake microphone whose first word ("Father", open from its first vowel) starts 0.3 s in. */
export const FIRST_WORD_WAV = join(ARTIFACTS, 'first-word.wav');
/** Where the first word of FIRST_WORD_WAV starts, and its words. */
export const FIRST_WORD = { onset: 0.3, text: 'Father walked home along the harbour.', word: 'Father' };
/** A fake microphone delivering digital silence. */
export const SILENCE_WAV = join(ARTIFACTS, 'digital-silence.wav');

/**
 * Writes FIRST_WORD_WAV: 0.3 s of digital silence, the sentence (espeak-ng's leading silence cut
 * at -50 dB), 1.5 s of silence. Returns the first word's end (s), from the word synthesised
 * alone the same way.
 */
export function makeFirstWordWav() {
  mkdirSync(ARTIFACTS, { recursive: true });
  const trimmed = (text, name, ends) => {
    const raw = join(ARTIFACTS, `${name}-espeak.wav`);
    const out = join(ARTIFACTS, `${name}.wav`);
    const cut = ['silence', '1', '0.005', '-50d'];
    const trailing = ends ? ['reverse', ...cut, 'reverse'] : [];
    run('espeak-ng', ['-v', 'en', '-s', '150', '-w', raw, text]);
    run('sox', [raw, '-r', '48000', '-c', '1', '-b', '16', out, ...cut, ...trailing, 'gain', '-n', '-3']);
    rmSync(raw);
    return out;
  };
  const sentence = trimmed(FIRST_WORD.text, 'first-word-sentence', false);
  trimmed(FIRST_WORD.word, 'first-word-alone', true);
  run('sox', [sentence, FIRST_WORD_WAV, 'pad', String(FIRST_WORD.onset), '1.5']);
  return firstWordEnd();
}

/** The end (s) of FIRST_WORD_WAV's first word, as makeFirstWordWav measured it. */
export function firstWordEnd() {
  const word = readWav(join(ARTIFACTS, 'first-word-alone.wav'));
  return FIRST_WORD.onset + word.samples.length / word.rate;
}

/** Writes SILENCE_WAV: 4 s of zeros at 48 kHz. */
export function makeSilenceWav() {
  mkdirSync(ARTIFACTS, { recursive: true });
  run('sox', ['-n', '-r', '48000', '-c', '1', '-b', '16', SILENCE_WAV, 'trim', '0', '4']);
  return SILENCE_WAV;
}

/** Reads a PCM 16-bit WAV into mono floats (channel 0). */
export function readWav(path) {
  const buf = readFileSync(path);
  if (buf.toString('ascii', 0, 4) !== 'RIFF' || buf.toString('ascii', 8, 12) !== 'WAVE') {
    throw new Error(`${path}: not a RIFF/WAVE file`);
  }
  let offset = 12;
  let format = null;
  while (offset + 8 <= buf.length) {
    const id = buf.toString('ascii', offset, offset + 4);
    const size = buf.readUInt32LE(offset + 4);
    const body = offset + 8;
    if (id === 'fmt ') {
      format = {
        code: buf.readUInt16LE(body),
        channels: buf.readUInt16LE(body + 2),
        rate: buf.readUInt32LE(body + 4),
        bits: buf.readUInt16LE(body + 14),
      };
    } else if (id === 'data') {
      if (!format) throw new Error(`${path}: data chunk before fmt chunk`);
      if (format.code !== 1 || format.bits !== 16) {
        throw new Error(`${path}: expected 16-bit PCM, got format ${format.code} with ${format.bits} bits`);
      }
      const frames = Math.floor(Math.min(size, buf.length - body) / (2 * format.channels));
      const samples = new Float32Array(frames);
      for (let i = 0; i < frames; i++) samples[i] = buf.readInt16LE(body + 2 * i * format.channels) / 32768;
      return { rate: format.rate, samples };
    }
    offset = body + size + (size % 2);
  }
  throw new Error(`${path}: no data chunk`);
}

/** RMS of every 10 ms frame; frame k starts at round(k * rate / 100), as in src/audio/level.rs. */
export function rmsTrack(samples, rate) {
  const out = [];
  for (let k = 0; ; k++) {
    const start = Math.floor((k * rate + 50) / 100);
    const end = Math.floor(((k + 1) * rate + 50) / 100);
    if (end > samples.length) break;
    let sum = 0;
    for (let i = start; i < end; i++) sum += samples[i] * samples[i];
    out.push(Math.sqrt(sum / (end - start)));
  }
  return out;
}

/** Pearson correlation of two equal-length sequences. */
export function pearson(a, b) {
  const n = a.length;
  let ma = 0;
  let mb = 0;
  for (let i = 0; i < n; i++) {
    ma += a[i];
    mb += b[i];
  }
  ma /= n;
  mb /= n;
  let sab = 0;
  let saa = 0;
  let sbb = 0;
  for (let i = 0; i < n; i++) {
    const da = a[i] - ma;
    const db = b[i] - mb;
    sab += da * db;
    saa += da * da;
    sbb += db * db;
  }
  return saa > 0 && sbb > 0 ? sab / Math.sqrt(saa * sbb) : 0;
}

/**
 * Best alignment of `measured` against `reference`, trying every lag in `lags`.
 * `circular` treats the reference as looping (the fake microphone repeats its file).
 * Compares `measured[start .. start + length)` with `reference[start + lag + i]`.
 */
export function bestAlignment(measured, reference, { start, length, lags, circular }) {
  let best = { lag: null, r: -Infinity };
  const window = measured.slice(start, start + length);
  for (const lag of lags) {
    const ref = new Array(length);
    let inRange = true;
    for (let i = 0; i < length; i++) {
      let j = start + lag + i;
      if (circular) j = ((j % reference.length) + reference.length) % reference.length;
      else if (j < 0 || j >= reference.length) {
        inRange = false;
        break;
      }
      ref[i] = reference[j];
    }
    if (!inRange) continue;
    const r = pearson(window, ref);
    if (r > best.r) best = { lag, r };
  }
  return best;
}

export function range(from, to) {
  return Array.from({ length: to - from }, (_, i) => from + i);
}

/**
 * RMS tracks of `samples` delayed by 0, 1, ..., 9 ms: `shifted[o][k]` covers the 10 ms starting
 * at `10 k + o` ms. Comparing against them aligns a measured track to 1 ms, not just 10 ms.
 */
export function shiftedTracks(samples, rate) {
  return range(0, 10).map((o) => {
    // Rotated, not cut: the signal loops, and every track keeps the same length.
    const cut = Math.round((o * rate) / 1000);
    const rotated = new Float32Array(samples.length);
    rotated.set(samples.subarray(cut));
    rotated.set(samples.subarray(0, cut), samples.length - cut);
    return rmsTrack(rotated, rate);
  });
}

function referenceWindow(shifted, shiftMs, from, length) {
  return referenceTrackUnder(shifted, () => shiftMs, from, length);
}

function variance(values) {
  const mean = values.reduce((a, b) => a + b, 0) / values.length;
  return values.reduce((a, b) => a + (b - mean) ** 2, 0) / values.length;
}

/** The reference's 10 ms RMS value for measured frame `frame` under a shift of `shiftMs`. */
function referenceAt(shifted, shiftMs, frame) {
  const ms = Math.round(shiftMs);
  const offset = ((ms % 10) + 10) % 10;
  const lag = (ms - offset) / 10;
  const n = shifted[0].length;
  return shifted[offset][(((frame + lag) % n) + n) % n];
}

function referenceTrackUnder(shifted, shiftOf, from, length) {
  const out = new Array(length);
  for (let i = 0; i < length; i++) out[i] = referenceAt(shifted, shiftOf(from + i), from + i);
  return out;
}

/**
 * Aligns a measured 10 ms track to a looping reference with one global offset plus a constant
 * drift (the capture clock running slightly fast or slow against the file's): the reference for
 * measured frame k is the file's RMS at `offsetMs + driftMsPerSecond * (k - start) / 100` ms.
 * The offset is searched over the whole loop at 1 ms, then offset and drift together around it.
 * Returns the correlation of the whole stretch under that one alignment, the gain between the
 * tracks, the offset and the drift over the stretch.
 */
export function driftAlignment(measured, shifted, { start, length, maxDriftMsPerSecond = 20 }) {
  const loopMs = shifted[0].length * 10;
  const window = measured.slice(start, start + length);
  const score = (offsetMs, drift) =>
    pearson(window, referenceTrackUnder(shifted, (k) => offsetMs + (drift * (k - start)) / 100, start, length));
  let best = { offsetMs: 0, drift: 0, r: -Infinity };
  for (let offsetMs = 0; offsetMs < loopMs; offsetMs++) {
    const r = score(offsetMs, 0);
    if (r > best.r) best = { offsetMs, drift: 0, r };
  }
  const coarse = best.offsetMs;
  for (let offsetMs = coarse - 20; offsetMs <= coarse + 20; offsetMs++) {
    for (let drift = -maxDriftMsPerSecond; drift <= maxDriftMsPerSecond; drift += 0.25) {
      const r = score(offsetMs, drift);
      if (r > best.r) best = { offsetMs, drift, r };
    }
  }
  const reference = referenceTrackUnder(shifted, (k) => best.offsetMs + (best.drift * (k - start)) / 100, start, length);
  const sum = (values) => values.reduce((a, b) => a + b, 0);
  return {
    r: best.r,
    gain: sum(window) / sum(reference),
    offsetMs: best.offsetMs,
    driftMsPerSecond: best.drift,
    driftMs: (best.drift * length) / 100,
    frames: length,
  };
}

/**
 * Aligns a measured 10 ms track to a looping reference window by window (the drawn-mouth bench
 * maps a long capture onto its file with it; the level test uses one alignment, driftAlignment):
 * a real-time input path under load drops or inserts a few milliseconds now and then, which
 * shifts everything after it. The first window searches the whole loop; each later window
 * searches `maxStepMs` around the previous shift (silent windows keep it). Returns the
 * correlation of the whole measured stretch with the reference so aligned, the gain between
 * them, and every window's shift.
 */
export function piecewiseAlignment(measured, shifted, { start, length, windowFrames = 50, maxStepMs = 150 }) {
  const loopMs = shifted[0].length * 10;
  const windows = [];
  const alignedMeasured = [];
  const alignedReference = [];
  let shiftMs = null;
  for (let from = start; from < start + length; from += windowFrames) {
    const n = Math.min(windowFrames, start + length - from);
    const window = measured.slice(from, from + n);
    let best = { shiftMs, r: 0 };
    if (variance(window) > 1e-10) {
      const candidates = shiftMs === null ? range(0, loopMs) : range(shiftMs - maxStepMs, shiftMs + maxStepMs + 1);
      best = { shiftMs: null, r: -Infinity };
      for (const candidate of candidates) {
        const r = pearson(window, referenceWindow(shifted, candidate, from, n));
        if (r > best.r) best = { shiftMs: candidate, r };
      }
      shiftMs = best.shiftMs;
    }
    windows.push({ from, shiftMs, r: best.r });
    if (shiftMs === null) continue;
    alignedMeasured.push(...window);
    alignedReference.push(...referenceWindow(shifted, shiftMs, from, n));
  }
  const sum = (values) => values.reduce((a, b) => a + b, 0);
  const shifts = windows.map((w) => w.shiftMs).filter((s) => s !== null);
  return {
    r: alignedMeasured.length > 0 ? pearson(alignedMeasured, alignedReference) : 0,
    gain: sum(alignedMeasured) / sum(alignedReference),
    driftMs: shifts.length > 0 ? shifts[shifts.length - 1] - shifts[0] : 0,
    frames: alignedMeasured.length,
    windows,
  };
}
