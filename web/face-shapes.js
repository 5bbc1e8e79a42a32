// Reference shapes for the face renderer (see face.js for the layout of a shape).

/**
 * A neutral, closed mouth: the mean of the first five frames of GRID speaker 1, clip bbaf2n
 * (MediaPipe landmarks mapped to iBUG as in tools/import_grid/mp_to_ibug.py), in eye-corner units
 * with the origin between the outer eye corners.
 */
export const NEUTRAL_SHAPE = Float32Array.from([
  -0.238, 0.897, -0.17, 0.858, -0.029, 0.808, 0.056, 0.819, 0.137, 0.799, 0.278, 0.832,
  0.347, 0.865, 0.282, 0.926, 0.154, 0.999, 0.071, 1.01, -0.015, 1.009, -0.159, 0.951,
  -0.205, 0.885, -0.065, 0.884, 0.059, 0.889, 0.178, 0.871, 0.311, 0.857, 0.193, 0.881,
  0.063, 0.897, -0.072, 0.896, -0.482, 1.095, -0.369, 1.198, -0.173, 1.324, 0.082, 1.367,
  0.321, 1.296, 0.481, 1.151, 0.568, 1.039,
]);

/**
 * `shape` with the jaw dropped by `amount` eye-corner units: the lower lip (55-59, 65-67) and
 * the chin move down in full, the jaw sides (5, 11) by a third, and the mouth corners by half,
 * as when the mouth opens for a vowel.
 */
export function openMouth(shape, amount) {
  const out = Float32Array.from(shape);
  const moves = { 55: 1, 56: 1, 57: 1, 58: 1, 59: 1, 65: 1, 66: 1, 67: 1, 48: 0.5, 54: 0.5, 60: 0.5, 64: 0.5, 5: 0.33, 6: 0.66, 7: 0.9, 8: 1, 9: 0.9, 10: 0.66, 11: 0.33 };
  const ids = [48, 49, 50, 51, 52, 53, 54, 55, 56, 57, 58, 59, 60, 61, 62, 63, 64, 65, 66, 67, 5, 6, 7, 8, 9, 10, 11];
  ids.forEach((id, slot) => {
    out[2 * slot + 1] += (moves[id] ?? 0) * amount;
  });
  return out;
}
