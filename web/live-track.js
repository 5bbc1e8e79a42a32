// Live faces on the stream's audio clock, for drawing at display rate without waiting for the
// next face. Face `index` depicts the mouth at the centre of its 40 ms of audio, whether it is
// the 40 ms decision or a provisional estimate of it made from the first 10, 20 or 30 ms (which
// arrives before that centre has been heard, and is replaced by the next estimate). The page
// draws the face for "now" on that clock: between two faces it interpolates, past the newest it
// extrapolates along the last two for at most `horizon` seconds, then holds. Nothing waits for a
// face that has not arrived, so the newest face is on screen at once.

import { SHAPE_LENGTH } from './face.js';

/** Seconds of audio one face covers; it depicts the middle of them. */
const FACE_SECONDS = 0.04;
/** Faces kept: 16 covers 0.16 s of the 10 ms grid, 0.64 s of the 25 fps one. */
const CAPACITY = 16;

/** Stream time (seconds) of the mouth a face depicts: the centre of its 40 ms of audio. */
export function depictedTime(face) {
  return (face.index + 0.5) * FACE_SECONDS;
}

/**
 * Maps the page's clock (performance.now(), ms) onto the worklet's stream clock (seconds of
 * audio since the last reset). Each face message says how much audio the worklet had consumed
 * (`streamTime`) when it was posted; a message can only be late, so the least delayed of the
 * recent ones gives the mapping. It is re-learnt from scratch every 64 faces, which follows any
 * drift between the audio clock and the page's clock.
 */
export class StreamClock {
  constructor() {
    this.reset();
  }

  reset() {
    this.offset = -Infinity;
    this.next = -Infinity;
    this.seen = 0;
  }

  /** A face message posted when `streamTime` s of audio were consumed, received at `at` ms. */
  observe(streamTime, at) {
    const offset = streamTime - at / 1000;
    if (offset > this.next) this.next = offset;
    if (offset > this.offset) this.offset = offset;
    if (++this.seen % 64 === 0) {
      this.offset = this.next;
      this.next = -Infinity;
    }
  }

  /** Stream time at page time `at` (ms), or NaN before the first message. */
  at(at) {
    return Number.isFinite(this.offset) ? this.offset + at / 1000 : NaN;
  }
}

export class LiveTrack {
  /** `horizon`: seconds the drawn mouth may run ahead of the newest face along its motion. */
  constructor({ horizon = 0.01 } = {}) {
    this.horizon = horizon;
    this.times = new Float64Array(CAPACITY);
    this.shapes = Array.from({ length: CAPACITY }, () => new Float32Array(SHAPE_LENGTH));
    this.out = new Float32Array(SHAPE_LENGTH);
    this.reset();
  }

  reset() {
    this.count = 0;
    this.head = 0;
  }

  get empty() {
    return this.count === 0;
  }

  /** Time the newest face depicts (NaN when empty). */
  get newestTime() {
    return this.count === 0 ? NaN : this.times[(this.head + CAPACITY - 1) % CAPACITY];
  }

  /** Adds a face (`index`, `shape`). A face no later than the newest replaces the newest's
   * shape (a refined estimate of the same moment), so the track stays ordered in time. */
  push(face) {
    const t = depictedTime(face);
    if (this.count > 0 && t <= this.newestTime) {
      this.shapes[this.slot(0)].set(face.shape);
      return;
    }
    this.times[this.head] = t;
    this.shapes[this.head].set(face.shape);
    this.head = (this.head + 1) % CAPACITY;
    this.count = Math.min(CAPACITY, this.count + 1);
  }

  /** The k-th newest entry's slot (0 = newest). */
  slot(k) {
    return (this.head + CAPACITY - 1 - k) % CAPACITY;
  }

  /**
   * The shape to draw for stream time `t` (seconds): interpolated between the faces around it,
   * extrapolated past the newest for at most `horizon`, the oldest kept before the first.
   * Returns a reused Float32Array, or null when no face has arrived.
   */
  shapeAt(t) {
    if (this.count === 0) return null;
    const newest = this.slot(0);
    if (this.count === 1 || Number.isNaN(t)) return this.copy(newest);
    let later = newest;
    let earlier = this.slot(1);
    let a;
    if (t >= this.times[newest]) {
      const ahead = Math.min(t - this.times[newest], this.horizon);
      a = 1 + ahead / (this.times[newest] - this.times[earlier]);
    } else {
      let k = 1;
      while (k < this.count - 1 && this.times[this.slot(k)] > t) k++;
      earlier = this.slot(k);
      later = this.slot(k - 1);
      if (t <= this.times[earlier]) return this.copy(earlier);
      a = (t - this.times[earlier]) / (this.times[later] - this.times[earlier]);
    }
    const from = this.shapes[earlier];
    const to = this.shapes[later];
    for (let i = 0; i < SHAPE_LENGTH; i++) this.out[i] = from[i] + (to[i] - from[i]) * a;
    return this.out;
  }

  copy(slot) {
    this.out.set(this.shapes[slot]);
    return this.out;
  }
}
