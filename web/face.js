// Face renderer: draws a 2D face on a canvas from one mouth-and-jaw shape plus an eye state.
//
// A shape is a Float32Array of 54 numbers: 27 iBUG-68 points as interleaved (x, y) in the order
// 48..67 (outer lip 48-59, inner lip 60-67), then jaw 5..11; unit = distance between the outer
// eye corners, y down. Its origin is arbitrary (shapes come from video frames): the renderer
// places the mouth itself, anchoring the top of the upper lip, which the jaw does not move, at a
// fixed spot of the head. Everything is a vector path scaled to the canvas's backing store, so
// the face is sharp at any size and devicePixelRatio as long as the canvas is sized in device
// pixels (see meter.js trackCanvasSize).

/** Number of values in a shape. */
export const SHAPE_LENGTH = 54;

/** iBUG numbers of the shape's points, in storage order. */
export const SHAPE_POINT_IDS = [
  48, 49, 50, 51, 52, 53, 54, 55, 56, 57, 58, 59, 60, 61, 62, 63, 64, 65, 66, 67, 5, 6, 7, 8, 9, 10, 11,
];

const SLOT = new Map(SHAPE_POINT_IDS.map((id, slot) => [id, slot]));

// Face frame: origin between the outer eye corners, unit = their distance, y down.
/** Where the top of the upper lip (mean of 50, 51, 52) sits, below the eye line. */
const UPPER_LIP_Y = 0.62;
/** Vertical extent the fit keeps on canvas: top of the hair to below a wide-open chin. */
const FACE_TOP = -1.12;
const FACE_BOTTOM = 1.5;
const FACE_HALF_WIDTH = 1.0;

const COLOURS = {
  background: '#151c25',
  skin: '#e8b892',
  skinShade: '#d49a73',
  outline: '#7a4a33',
  hair: '#3b2a20',
  neck: '#d9a47f',
  shirt: '#2f5d8a',
  eyeWhite: '#f7f4ef',
  iris: '#4a6b8a',
  pupil: '#121417',
  brow: '#4a3326',
  upperLip: '#b5545a',
  lowerLip: '#c9646a',
  mouth: '#3a0f16',
  tongue: '#b24a55',
  teeth: '#f3efe6',
};

/** The (x, y) of an iBUG point of `shape`. */
export function shapePoint(shape, ibug) {
  const slot = SLOT.get(ibug);
  if (slot === undefined) throw new RangeError(`iBUG point ${ibug} is not part of a shape`);
  return [shape[2 * slot], shape[2 * slot + 1]];
}

/** Inner lip opening at the midline (y66 - y62) in eye-corner units. */
export function innerOpening(shape) {
  return shapePoint(shape, 66)[1] - shapePoint(shape, 62)[1];
}

/**
 * Blinks and small eye movements, independent of speech.
 *
 * Blinks come every 2-6 s and last ~150 ms (faster closing than opening); between them the
 * gaze makes small saccades (~40 ms moves every 0.4-2.5 s) around the centre. Call `update(now)`
 * once per displayed frame with a millisecond clock, then pass the object to drawFace.
 *
 * @param {{random?: () => number, now?: number}} options `random` for reproducible tests
 */
export function createEyes({ random = Math.random, now = 0 } = {}) {
  const BLINK_MS = 150;
  const CLOSING_FRACTION = 0.4;
  const SACCADE_MS = 40;
  const between = (lo, hi) => lo + (hi - lo) * random();
  const eyes = {
    /** 0 = lids open, 1 = closed. */
    closure: 0,
    /** Gaze offset, -1..1 of the travel the iris has in each direction. */
    gazeX: 0,
    gazeY: 0,
    blinks: 0,
    nextBlinkAt: now + between(2000, 6000),
    blinkStart: null,
    saccadeFrom: [0, 0],
    saccadeTo: [0, 0],
    saccadeStart: null,
    nextSaccadeAt: now + between(400, 2500),
    update(t) {
      if (this.blinkStart === null && t >= this.nextBlinkAt) {
        this.blinkStart = t;
        this.blinks++;
      }
      if (this.blinkStart !== null) {
        const phase = (t - this.blinkStart) / BLINK_MS;
        if (phase >= 1) {
          this.closure = 0;
          this.blinkStart = null;
          this.nextBlinkAt = t + between(2000, 6000);
        } else {
          this.closure = phase < CLOSING_FRACTION ? phase / CLOSING_FRACTION : (1 - phase) / (1 - CLOSING_FRACTION);
        }
      }
      if (this.saccadeStart === null && t >= this.nextSaccadeAt) {
        this.saccadeStart = t;
        this.saccadeFrom = [this.gazeX, this.gazeY];
        // Mostly horizontal, small, and biased back toward the centre.
        this.saccadeTo = [between(-0.6, 0.6), between(-0.25, 0.25)];
      }
      if (this.saccadeStart !== null) {
        const p = Math.min(1, (t - this.saccadeStart) / SACCADE_MS);
        const ease = p * p * (3 - 2 * p);
        this.gazeX = this.saccadeFrom[0] + (this.saccadeTo[0] - this.saccadeFrom[0]) * ease;
        this.gazeY = this.saccadeFrom[1] + (this.saccadeTo[1] - this.saccadeFrom[1]) * ease;
        if (p >= 1) {
          this.saccadeStart = null;
          this.nextSaccadeAt = t + between(400, 2500);
        }
      }
      return this;
    },
  };
  return eyes;
}

/** Where the face goes on the canvas: eye-midpoint pixel position and pixels per unit. */
export function faceLayout(width, height) {
  const scale = Math.min(height / (FACE_BOTTOM - FACE_TOP), width / (2 * FACE_HALF_WIDTH)) * 0.94;
  return {
    scale,
    cx: width / 2,
    cy: height / 2 - ((FACE_TOP + FACE_BOTTOM) / 2) * scale,
  };
}

/**
 * Draws the face filling the canvas of `ctx`.
 *
 * @param {CanvasRenderingContext2D} ctx
 * @param {Float32Array | number[]} shape 54 numbers (see the module comment)
 * @param {{closure: number, gazeX: number, gazeY: number}} eyes e.g. from createEyes()
 */
export function drawFace(ctx, shape, eyes = { closure: 0, gazeX: 0, gazeY: 0 }) {
  if (!shape || shape.length !== SHAPE_LENGTH) {
    throw new RangeError(`drawFace: a shape has ${SHAPE_LENGTH} numbers, got ${shape?.length}`);
  }
  const { width, height } = ctx.canvas;
  const layout = faceLayout(width, height);
  const points = placeShape(shape);

  ctx.save();
  ctx.setTransform(1, 0, 0, 1, 0, 0);
  ctx.fillStyle = COLOURS.background;
  ctx.fillRect(0, 0, width, height);
  ctx.setTransform(layout.scale, 0, 0, layout.scale, layout.cx, layout.cy);
  ctx.lineJoin = 'round';
  ctx.lineCap = 'round';

  drawBody(ctx);
  drawEars(ctx);
  drawHead(ctx, points);
  drawHair(ctx);
  drawBrows(ctx);
  drawEye(ctx, -1, eyes);
  drawEye(ctx, 1, eyes);
  drawNose(ctx);
  drawMouth(ctx, points);
  ctx.restore();
}

/** Moves the shape into the face frame; returns a Map iBUG -> [x, y]. */
function placeShape(shape) {
  const corners = [shapePoint(shape, 48), shapePoint(shape, 54)];
  const top = [50, 51, 52].map((id) => shapePoint(shape, id));
  const ax = (corners[0][0] + corners[1][0]) / 2;
  const ay = (top[0][1] + top[1][1] + top[2][1]) / 3;
  const points = new Map();
  for (const id of SHAPE_POINT_IDS) {
    const [x, y] = shapePoint(shape, id);
    points.set(id, [x - ax, y - ay + UPPER_LIP_Y]);
  }
  return points;
}

/** Adds a smooth curve through `pts` (Catmull-Rom as Béziers) to the current path. */
function smoothPath(ctx, pts, { closed = false, moveTo = true } = {}) {
  const n = pts.length;
  const at = (i) => (closed ? pts[(i + n) % n] : pts[Math.max(0, Math.min(n - 1, i))]);
  if (moveTo) ctx.moveTo(pts[0][0], pts[0][1]);
  const segments = closed ? n : n - 1;
  for (let i = 0; i < segments; i++) {
    const p0 = at(i - 1);
    const p1 = at(i);
    const p2 = at(i + 1);
    const p3 = at(i + 2);
    ctx.bezierCurveTo(
      p1[0] + (p2[0] - p0[0]) / 6,
      p1[1] + (p2[1] - p0[1]) / 6,
      p2[0] - (p3[0] - p1[0]) / 6,
      p2[1] - (p3[1] - p1[1]) / 6,
      p2[0],
      p2[1],
    );
  }
  if (closed) ctx.closePath();
}

function mirror(pts) {
  return pts.map(([x, y]) => [-x, y]);
}

function drawBody(ctx) {
  ctx.fillStyle = COLOURS.shirt;
  ctx.beginPath();
  ctx.moveTo(-1.3, 2.2);
  ctx.bezierCurveTo(-1.2, 1.55, -0.75, 1.42, -0.34, 1.38);
  ctx.lineTo(0.34, 1.38);
  ctx.bezierCurveTo(0.75, 1.42, 1.2, 1.55, 1.3, 2.2);
  ctx.closePath();
  ctx.fill();
  ctx.fillStyle = COLOURS.neck;
  ctx.beginPath();
  ctx.moveTo(-0.33, 0.7);
  ctx.lineTo(-0.34, 1.42);
  ctx.quadraticCurveTo(0, 1.56, 0.34, 1.42);
  ctx.lineTo(0.33, 0.7);
  ctx.closePath();
  ctx.fill();
}

function drawEars(ctx) {
  for (const side of [-1, 1]) {
    ctx.fillStyle = COLOURS.skinShade;
    ctx.strokeStyle = COLOURS.outline;
    ctx.lineWidth = 0.012;
    ctx.beginPath();
    ctx.ellipse(side * 0.8, 0.16, 0.1, 0.22, side * 0.15, 0, 2 * Math.PI);
    ctx.fill();
    ctx.stroke();
  }
}

/** The fixed cranium joined to the moving jaw (5-11) in one smooth outline. */
function drawHead(ctx, points) {
  const rightSide = [
    [0.76, 0.42],
    [0.8, 0.1],
    [0.78, -0.38],
    [0.56, -0.82],
    [0.2, -1.0],
  ];
  const outline = [
    ...[5, 6, 7, 8, 9, 10, 11].map((id) => points.get(id)),
    ...rightSide,
    ...mirror(rightSide).reverse(),
  ];
  ctx.fillStyle = COLOURS.skin;
  ctx.strokeStyle = COLOURS.outline;
  ctx.lineWidth = 0.014;
  ctx.beginPath();
  // Start at the left cheek so the jaw points keep their order along the outline.
  smoothPath(ctx, [...outline.slice(-2), ...outline.slice(0, -2)], { closed: true });
  ctx.fill();
  ctx.stroke();

}

function drawHair(ctx) {
  const right = [
    [0.0, -1.07],
    [0.5, -0.96],
    [0.8, -0.55],
    [0.84, -0.12],
    [0.74, -0.22],
    [0.66, -0.52],
    [0.3, -0.62],
  ];
  const outline = [...right, [0, -0.6], ...mirror(right).reverse().slice(0, -1)];
  ctx.fillStyle = COLOURS.hair;
  ctx.beginPath();
  smoothPath(ctx, outline, { closed: true });
  ctx.fill();
}

function drawBrows(ctx) {
  ctx.strokeStyle = COLOURS.brow;
  ctx.lineWidth = 0.045;
  for (const side of [-1, 1]) {
    ctx.beginPath();
    ctx.moveTo(side * 0.14, -0.2);
    ctx.quadraticCurveTo(side * 0.33, -0.29, side * 0.55, -0.2);
    ctx.stroke();
  }
}

/** One eye: white, iris and pupil clipped to the lids, lids closing with `eyes.closure`. */
function drawEye(ctx, side, eyes) {
  const outer = side * 0.5;
  const inner = side * 0.17;
  const mid = (outer + inner) / 2;
  const openUp = 0.085;
  const openDown = 0.05;
  const closure = Math.min(1, Math.max(0, eyes.closure ?? 0));
  // The upper lid does the blinking; the lower lid rises a little.
  const up = openUp - (openUp + openDown * 0.6) * closure;
  const down = openDown * (1 - 0.4 * closure);

  const opening = new Path2D();
  opening.moveTo(outer, 0);
  opening.quadraticCurveTo(mid, -2 * up, inner, 0.005);
  opening.quadraticCurveTo(mid, 2 * down, outer, 0);
  opening.closePath();

  ctx.save();
  ctx.clip(opening);
  ctx.fillStyle = COLOURS.eyeWhite;
  ctx.fillRect(Math.min(outer, inner) - 0.05, -0.2, 0.45, 0.4);
  const travelX = 0.07;
  const travelY = 0.025;
  const ix = mid + Math.max(-1, Math.min(1, eyes.gazeX ?? 0)) * travelX;
  const iy = 0.005 + Math.max(-1, Math.min(1, eyes.gazeY ?? 0)) * travelY;
  ctx.fillStyle = COLOURS.iris;
  ctx.beginPath();
  ctx.arc(ix, iy, 0.065, 0, 2 * Math.PI);
  ctx.fill();
  ctx.fillStyle = COLOURS.pupil;
  ctx.beginPath();
  ctx.arc(ix, iy, 0.03, 0, 2 * Math.PI);
  ctx.fill();
  ctx.fillStyle = 'rgba(255, 255, 255, 0.8)';
  ctx.beginPath();
  ctx.arc(ix + 0.018, iy - 0.02, 0.011, 0, 2 * Math.PI);
  ctx.fill();
  ctx.restore();

  // Upper lid line (heavier: lashes) and a crease above it.
  ctx.strokeStyle = COLOURS.outline;
  ctx.lineWidth = 0.018;
  ctx.beginPath();
  ctx.moveTo(outer, 0);
  ctx.quadraticCurveTo(mid, -2 * up, inner, 0.005);
  ctx.stroke();
  ctx.lineWidth = 0.008;
  ctx.beginPath();
  ctx.moveTo(outer - side * 0.02, -0.02);
  ctx.quadraticCurveTo(mid, -2 * openUp - 0.06, inner + side * 0.02, -0.015);
  ctx.stroke();
  ctx.beginPath();
  ctx.moveTo(outer, 0);
  ctx.quadraticCurveTo(mid, 2 * down, inner, 0.005);
  ctx.stroke();
}

function drawNose(ctx) {
  ctx.strokeStyle = COLOURS.outline;
  ctx.lineWidth = 0.014;
  ctx.beginPath();
  ctx.moveTo(-0.07, 0.04);
  ctx.bezierCurveTo(-0.08, 0.18, -0.12, 0.3, -0.13, 0.38);
  ctx.stroke();
  // Nostril wings and the base of the nose.
  ctx.beginPath();
  ctx.moveTo(-0.13, 0.34);
  ctx.bezierCurveTo(-0.2, 0.38, -0.18, 0.46, -0.1, 0.45);
  ctx.bezierCurveTo(-0.06, 0.48, -0.03, 0.47, 0, 0.47);
  ctx.bezierCurveTo(0.03, 0.47, 0.06, 0.48, 0.1, 0.45);
  ctx.bezierCurveTo(0.18, 0.46, 0.2, 0.38, 0.13, 0.34);
  ctx.stroke();
  ctx.fillStyle = COLOURS.skinShade;
  ctx.beginPath();
  ctx.ellipse(-0.065, 0.445, 0.028, 0.012, 0.3, 0, 2 * Math.PI);
  ctx.ellipse(0.065, 0.445, 0.028, 0.012, -0.3, 0, 2 * Math.PI);
  ctx.fill();
}

/** Outer lips filled, then the mouth interior (dark), teeth and tongue when the lips part. */
function drawMouth(ctx, points) {
  const p = (id) => points.get(id);
  const outerUpper = [48, 49, 50, 51, 52, 53, 54].map(p);
  const outerLower = [54, 55, 56, 57, 58, 59, 48].map(p);
  const innerUpper = [60, 61, 62, 63, 64].map(p);
  // Pressed lips can cross: the lower inner contour never goes above the upper one.
  const innerLower = [
    p(64),
    ...[65, 66, 67].map((id, i) => {
      const upper = p([63, 62, 61][i]);
      const [x, y] = p(id);
      return [x, Math.max(y, upper[1])];
    }),
    p(60),
  ];

  const upperLip = new Path2D();
  smoothPathOn(upperLip, outerUpper);
  upperLip.lineTo(...innerUpper[innerUpper.length - 1]);
  smoothPathOn(upperLip, [...innerUpper].reverse(), { moveTo: false });
  upperLip.closePath();

  const lowerLip = new Path2D();
  smoothPathOn(lowerLip, outerLower);
  lowerLip.lineTo(...innerLower[innerLower.length - 1]);
  smoothPathOn(lowerLip, [...innerLower].reverse(), { moveTo: false });
  lowerLip.closePath();

  const interior = new Path2D();
  smoothPathOn(interior, innerUpper);
  smoothPathOn(interior, innerLower.slice(1), { moveTo: false, from: innerUpper[innerUpper.length - 1] });
  interior.closePath();

  const opening = Math.max(...[1, 2, 3].map((i) => innerLower[i][1] - innerUpper[4 - i][1]));
  const midOpening = innerLower[2][1] - innerUpper[2][1];
  if (opening > 0.012) {
    ctx.save();
    ctx.fillStyle = COLOURS.mouth;
    ctx.fill(interior);
    ctx.clip(interior);
    const left = Math.min(p(60)[0], p(48)[0]) - 0.05;
    const right = Math.max(p(64)[0], p(54)[0]) + 0.05;
    // Tongue: low in the mouth, visible in wide openings.
    const bottom = innerLower[2][1];
    ctx.fillStyle = COLOURS.tongue;
    ctx.beginPath();
    ctx.ellipse((left + right) / 2, bottom + 0.02, (right - left) * 0.3, Math.max(0.02, midOpening * 0.35), 0, 0, 2 * Math.PI);
    ctx.fill();
    // Upper teeth hang from the middle of the upper inner lip; lower teeth show only in wider
    // openings, rising a little from the lower one.
    ctx.fillStyle = COLOURS.teeth;
    const upperTeeth = widen([61, 62, 63].map(p), 0.35);
    ctx.fill(offsetBand(upperTeeth, 0.05));
    if (midOpening > 0.07) ctx.fill(offsetBand(widen([67, 66, 65].map(p), 0.2), -0.025));
    ctx.strokeStyle = 'rgba(58, 15, 22, 0.35)';
    ctx.lineWidth = 0.004;
    const teethTop = innerUpper[2][1];
    for (const dx of [-0.09, -0.03, 0.03, 0.09]) {
      ctx.beginPath();
      ctx.moveTo(innerUpper[2][0] + dx, teethTop - 0.02);
      ctx.lineTo(innerUpper[2][0] + dx, teethTop + 0.05);
      ctx.stroke();
    }
    ctx.restore();
  }

  ctx.fillStyle = COLOURS.upperLip;
  ctx.fill(upperLip);
  ctx.fillStyle = COLOURS.lowerLip;
  ctx.fill(lowerLip);
  ctx.strokeStyle = 'rgba(90, 30, 35, 0.8)';
  ctx.lineWidth = 0.008;
  ctx.stroke(upperLip);
  ctx.stroke(lowerLip);
  // The lip seam reads as a line when the mouth is closed.
  const seam = new Path2D();
  smoothPathOn(seam, innerUpper);
  ctx.strokeStyle = 'rgba(70, 20, 25, 0.9)';
  ctx.lineWidth = 0.012;
  ctx.stroke(seam);
}

/** smoothPath for a Path2D; `from` continues a path from that point. */
function smoothPathOn(path, pts, { moveTo = true, from = null } = {}) {
  const all = from ? [from, ...pts] : pts;
  smoothPath(path, all, { moveTo });
}

/** The contour stretched outward from its middle point by `fraction` of its end-to-end span. */
function widen(contour, fraction) {
  const first = contour[0];
  const last = contour[contour.length - 1];
  const dx = (last[0] - first[0]) * fraction;
  const dy = (last[1] - first[1]) * fraction;
  return [[first[0] - dx, first[1] - dy], ...contour, [last[0] + dx, last[1] + dy]];
}

/** The band between a contour and the same contour moved down by `dy` (up when negative). */
function offsetBand(contour, dy) {
  const band = new Path2D();
  smoothPath(band, contour);
  const shifted = contour.map(([x, y]) => [x, y + dy]).reverse();
  band.lineTo(...shifted[0]);
  smoothPath(band, shifted, { moveTo: false });
  band.closePath();
  return band;
}
