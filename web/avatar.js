// Avatar weights of faces: the Oculus/Meta visemes, ARKit blend shapes and VRM 1.0 mouth
// expressions, computed from each face's shape by the engine's own Rust code (AvatarMapper in
// the wasm module, instantiated once on this thread). See docs/avatars.md for the mappings.

import { SHAPE_LENGTH } from './face.js';

/** The 15 Oculus/Meta viseme names (weights in 0..1 summing to 1). */
export const VISEMES = Object.freeze(['sil', 'PP', 'FF', 'TH', 'DD', 'kk', 'CH', 'SS', 'nn', 'RR', 'aa', 'E', 'I', 'O', 'U']);
/** The ARKit blend shapes a 2D mouth and jaw determine (each 0..1; Left equals Right). */
export const BLENDSHAPES = Object.freeze([
  'jawOpen', 'mouthClose', 'mouthFunnel', 'mouthPucker', 'mouthStretchLeft', 'mouthStretchRight',
  'mouthRollLower', 'mouthRollUpper',
]);
/** The five VRM 1.0 mouth expressions (each 0..1, summing to at most 1). */
export const VRM_EXPRESSIONS = Object.freeze(['aa', 'ih', 'ou', 'ee', 'oh']);

const NAMES = [...VISEMES, ...BLENDSHAPES, ...VRM_EXPRESSIONS];

function named(names, flat, offset) {
  const out = {};
  for (let i = 0; i < names.length; i++) out[names[i]] = flat[offset + i];
  return out;
}

/** Turns face shapes into avatar weights for one model. Create with `createAvatarMapper`. */
export class AvatarMapper {
  constructor(mapper) {
    this.mapper = mapper;
  }

  /**
   * `{visemes, blendshapes, vrm}` of one 54-number shape (e.g. one interpolated for display);
   * `silent`: the decoder heard silence (then `sil` = 1 and the VRM mouth rests).
   */
  weigh(shape, silent = false) {
    if (!shape || shape.length !== SHAPE_LENGTH) throw new RangeError(`a shape has ${SHAPE_LENGTH} numbers`);
    return this.split(this.mapper.weights(Float32Array.from(shape), Uint8Array.of(silent ? 1 : 0)), 0);
  }

  /**
   * Sets `visemes`, `blendshapes` and `vrm` on each face (objects with a `shape` and optionally a
   * `source`; `'silence'` faces are `sil`), in one call.
   */
  attach(faces) {
    if (faces.length === 0) return faces;
    const shapes = new Float32Array(faces.length * SHAPE_LENGTH);
    faces.forEach((face, i) => shapes.set(face.shape, i * SHAPE_LENGTH));
    const silent = Uint8Array.from(faces, (face) => (face.source === 'silence' ? 1 : 0));
    const flat = this.mapper.weights(shapes, silent);
    faces.forEach((face, i) => Object.assign(face, this.split(flat, i * NAMES.length)));
    return faces;
  }

  split(flat, offset) {
    return {
      visemes: named(VISEMES, flat, offset),
      blendshapes: named(BLENDSHAPES, flat, offset + VISEMES.length),
      vrm: named(VRM_EXPRESSIONS, flat, offset + VISEMES.length + BLENDSHAPES.length),
    };
  }

  /** Frees the wasm side. */
  free() {
    this.mapper.free();
  }
}

/**
 * The avatar mapper of a model (`Uint8Array` of the .lsm file), with the engine's compiled
 * `WebAssembly.Module` (see compileEngine). Rejects with the model's own message if it is bad.
 */
export async function createAvatarMapper(modelBytes, wasmModule) {
  const engine = await import('./pkg/lipsync_hmm.js');
  // One instance per page: later calls reuse it (the module is the same engine build).
  engine.initSync({ module: wasmModule });
  const names = engine.avatarNames();
  if (names.join() !== NAMES.join()) {
    throw new Error(`the engine's avatar weights (${names.length}) do not match avatar.js: rebuild web/pkg`);
  }
  try {
    return new AvatarMapper(new engine.AvatarMapper(modelBytes));
  } catch (err) {
    throw new Error(`the model cannot be used: ${err instanceof Error ? err.message : String(err)}`);
  }
}
