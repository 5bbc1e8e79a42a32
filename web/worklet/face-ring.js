// Shared-memory transport of live faces and 10 ms levels from the AudioWorklet to the page: one
// SharedArrayBuffer, written by the processor, read by lipsync.js at each animation frame. No
// message crosses threads per face, so the audio thread pays only for copying 61 floats.
//
// Two rings, faces and levels. Each slot carries its reset epoch and its times as Float64. The
// writer fills slot n % capacity, then publishes n + 1 with Atomics.store; the reader copies slot
// n and keeps it only if the writer has not started on entry n + capacity by the time the copy is
// done (a seqlock without per-slot counters: the writer never blocks, a reader that falls a whole
// ring behind loses the oldest entries and counts them as missed).
//
// Only usable where SharedArrayBuffer exists: a cross-origin isolated page (COOP same-origin and
// COEP require-corp). Elsewhere the processor posts batches of faces instead (processor.js).

/** Face slots: 2.55 s of the 10 ms grid readable (one slot may be being written), more than a
 * throttled background tab's 1 s timers. */
export const RING_FACES = 256;
/** 10 ms level slots (2.55 s readable). */
export const RING_LEVELS = 256;
/** Float64 numbers per face slot: epoch, contextTime, streamTime, calibration. */
const FACE_META = 4;
/** Float64 numbers per level slot: epoch, the level's number in its stream. */
const LEVEL_META = 2;
/** Int32 counters: faces published, levels published (both only grow). */
const FACES_WRITTEN = 0;
const LEVELS_WRITTEN = 1;
const COUNTERS = 2;
/** Bytes before the Float64 sections (the counters, padded to 8). */
const COUNTER_BYTES = 8;

/** Byte offsets of the sections of a ring for face records of `stride` numbers. */
function layout(stride) {
  const faceMetaAt = COUNTER_BYTES;
  const levelMetaAt = faceMetaAt + RING_FACES * FACE_META * 8;
  const facesAt = levelMetaAt + RING_LEVELS * LEVEL_META * 8;
  const levelsAt = facesAt + RING_FACES * stride * 4;
  return { faceMetaAt, levelMetaAt, facesAt, levelsAt, bytes: levelsAt + RING_LEVELS * 4 };
}

/** Typed views of a ring buffer for face records of `stride` numbers. */
function views(buffer, stride) {
  const { faceMetaAt, levelMetaAt, facesAt, levelsAt, bytes } = layout(stride);
  if (typeof SharedArrayBuffer !== 'function' || !(buffer instanceof SharedArrayBuffer) || buffer.byteLength < bytes) {
    throw new RangeError(`the face ring must be a SharedArrayBuffer of ${bytes} bytes for records of ${stride} numbers, got ${buffer?.byteLength} bytes`);
  }
  return {
    counters: new Int32Array(buffer, 0, COUNTERS),
    faceMeta: new Float64Array(buffer, faceMetaAt, RING_FACES * FACE_META),
    levelMeta: new Float64Array(buffer, levelMetaAt, RING_LEVELS * LEVEL_META),
    faces: new Float32Array(buffer, facesAt, RING_FACES * stride),
    levels: new Float32Array(buffer, levelsAt, RING_LEVELS),
  };
}

/** A new, empty ring for face records of `stride` numbers. */
export function createFaceRing(stride) {
  return new SharedArrayBuffer(layout(stride).bytes);
}

/** Either side of a ring: its views and how far it has come (faces, levels). */
class RingEnd {
  constructor(buffer, stride) {
    this.stride = stride;
    this.v = views(buffer, stride);
    this.faceCount = Atomics.load(this.v.counters, FACES_WRITTEN);
    this.levelCount = Atomics.load(this.v.counters, LEVELS_WRITTEN);
  }
}

/** The processor's side: publishes faces and levels; allocates nothing per call. */
export class FaceRingWriter extends RingEnd {

  /** Publishes the record at `source[offset .. offset + stride]`. */
  writeFace(source, offset, epoch, contextTime, streamTime, calibration) {
    const slot = this.faceCount % RING_FACES;
    const { faces, faceMeta } = this.v;
    const base = slot * this.stride;
    for (let k = 0; k < this.stride; k++) faces[base + k] = source[offset + k];
    const meta = slot * FACE_META;
    faceMeta[meta] = epoch;
    faceMeta[meta + 1] = contextTime;
    faceMeta[meta + 2] = streamTime;
    faceMeta[meta + 3] = calibration;
    this.faceCount++;
    Atomics.store(this.v.counters, FACES_WRITTEN, this.faceCount);
  }

  /** Publishes level number `frame` of stream `epoch`. */
  writeLevel(value, epoch, frame) {
    const slot = this.levelCount % RING_LEVELS;
    this.v.levels[slot] = value;
    this.v.levelMeta[slot * LEVEL_META] = epoch;
    this.v.levelMeta[slot * LEVEL_META + 1] = frame;
    this.levelCount++;
    Atomics.store(this.v.counters, LEVELS_WRITTEN, this.levelCount);
  }
}

/** The page's side: takes what was published since the last call. */
export class FaceRingReader extends RingEnd {
  constructor(buffer, stride) {
    super(buffer, stride);
    this.record = new Float32Array(stride);
    this.levelRun = new Float32Array(RING_LEVELS);
    /** Faces and levels overwritten before they were read (the page fell 2.55 s behind). */
    this.missed = 0;
  }

  /**
   * Calls `onFace(record, epoch, contextTime, streamTime, calibration)` for each new face (the
   * record is reused: copy what you keep) and `onLevels(epoch, first, levels, count)` for each
   * run of consecutive new levels.
   */
  drain(onFace, onLevels) {
    const { counters, faces, faceMeta } = this.v;
    const written = Atomics.load(counters, FACES_WRITTEN);
    this.faceCount = this.skipLost(this.faceCount, written, RING_FACES);
    for (; this.faceCount < written; this.faceCount++) {
      const slot = this.faceCount % RING_FACES;
      const base = slot * this.stride;
      for (let k = 0; k < this.stride; k++) this.record[k] = faces[base + k];
      const meta = slot * FACE_META;
      const epoch = faceMeta[meta];
      const contextTime = faceMeta[meta + 1];
      const streamTime = faceMeta[meta + 2];
      const calibration = faceMeta[meta + 3];
      if (Atomics.load(counters, FACES_WRITTEN) >= this.faceCount + RING_FACES) {
        this.missed++;
        continue;
      }
      onFace(this.record, epoch, contextTime, streamTime, calibration);
    }
    this.drainLevels(onLevels);
  }

  /**
   * Where to read from, at `next`, with `written` published in a ring of `capacity`: the writer
   * may be filling the slot of entry `written` (that of `written - capacity`), so the oldest
   * entry still intact is `written - capacity + 1`; what lies before it is counted as missed.
   */
  skipLost(next, written, capacity) {
    const oldest = written - capacity + 1;
    if (next >= oldest) return next;
    this.missed += oldest - next;
    return oldest;
  }

  drainLevels(onLevels) {
    const { counters, levels, levelMeta } = this.v;
    const written = Atomics.load(counters, LEVELS_WRITTEN);
    this.levelCount = this.skipLost(this.levelCount, written, RING_LEVELS);
    let run = 0;
    let runEpoch = NaN;
    let runFirst = 0;
    const flush = () => {
      if (run > 0) onLevels(runEpoch, runFirst, this.levelRun, run);
      run = 0;
    };
    for (; this.levelCount < written; this.levelCount++) {
      const slot = this.levelCount % RING_LEVELS;
      const value = levels[slot];
      const epoch = levelMeta[slot * LEVEL_META];
      const frame = levelMeta[slot * LEVEL_META + 1];
      if (Atomics.load(counters, LEVELS_WRITTEN) >= this.levelCount + RING_LEVELS) {
        this.missed++;
        continue;
      }
      if (run > 0 && (epoch !== runEpoch || frame !== runFirst + run)) flush();
      if (run === 0) {
        runEpoch = epoch;
        runFirst = frame;
      }
      this.levelRun[run++] = value;
    }
    flush();
  }
}
