// Level display: a bar meter in dBFS (fast attack, slow release) and a scrolling history of the
// 10 ms RMS track on a canvas, both redrawn at display rate.

export const FLOOR_DB = -60;

/** Linear RMS to dBFS, floored. */
export function toDb(rms) {
  return rms > 0 ? Math.max(FLOOR_DB, 20 * Math.log10(rms)) : FLOOR_DB;
}

export class LevelTrack {
  /** Keeps the last `capacity` 10 ms levels (default 60 s). */
  constructor(capacity = 6000) {
    this.values = new Float32Array(capacity);
    this.reset();
  }

  reset() {
    this.length = 0;
    this.nextFrame = 0;
    this.dropped = 0;
  }

  /** Appends a batch whose first level is frame `first` of the current stream. */
  push(first, levels, count) {
    if (first !== this.nextFrame) this.dropped += Math.abs(first - this.nextFrame);
    for (let i = 0; i < count; i++) {
      this.values[this.length % this.values.length] = levels[i];
      this.length++;
    }
    this.nextFrame = first + count;
  }

  /** The newest level, or 0 before any. */
  latest() {
    return this.length > 0 ? this.values[(this.length - 1) % this.values.length] : 0;
  }

  /** The last `n` levels, oldest first (fewer if the track is shorter). */
  recent(n) {
    const count = Math.min(n, this.length, this.values.length);
    const out = new Float32Array(count);
    for (let i = 0; i < count; i++) {
      out[i] = this.values[(this.length - count + i) % this.values.length];
    }
    return out;
  }
}

export class LevelMeterView {
  /**
   * @param {HTMLElement} meterEl element with role="meter" holding a `.fill` child
   * @param {HTMLElement} readoutEl text readout
   */
  constructor(meterEl, readoutEl) {
    this.meterEl = meterEl;
    this.fill = meterEl.querySelector('.fill');
    this.readoutEl = readoutEl;
    this.shownDb = FLOOR_DB;
    this.lastTime = null;
    this.lastAria = null;
  }

  /** Moves the bar toward `db`: up at once, down at 30 dB/s, like a VU meter's ballistics. */
  update(db, now) {
    const dt = this.lastTime === null ? 0 : Math.min(0.25, (now - this.lastTime) / 1000);
    this.lastTime = now;
    this.shownDb = db >= this.shownDb ? db : Math.max(db, this.shownDb - 30 * dt);
    const fraction = (this.shownDb - FLOOR_DB) / -FLOOR_DB;
    this.fill.style.clipPath = `inset(0 ${((1 - fraction) * 100).toFixed(2)}% 0 0)`;
    const rounded = Math.round(db);
    if (rounded !== this.lastAria) {
      this.lastAria = rounded;
      this.meterEl.setAttribute('aria-valuenow', String(rounded));
      this.meterEl.setAttribute('aria-valuetext', rounded <= FLOOR_DB ? 'silence' : `${rounded} dBFS`);
      this.readoutEl.textContent = rounded <= FLOOR_DB ? `≤ ${FLOOR_DB} dBFS` : `${rounded} dBFS`;
    }
  }
}

const colourCache = new WeakMap();

/** The canvas's --history-bg/--history-fg colours, read once (getComputedStyle is slow). */
function historyColours(canvas) {
  let colours = colourCache.get(canvas);
  if (!colours) {
    const style = getComputedStyle(canvas);
    colours = {
      bg: style.getPropertyValue('--history-bg').trim() || '#151c25',
      fg: style.getPropertyValue('--history-fg').trim() || '#4fc3a1',
    };
    colourCache.set(canvas, colours);
  }
  return colours;
}

/** Draws the last few seconds of the track as bars, sharp at any devicePixelRatio. */
export function drawHistory(canvas, levels) {
  const ctx = canvas.getContext('2d');
  const { width, height } = canvas;
  const { bg, fg } = historyColours(canvas);
  ctx.fillStyle = bg;
  ctx.fillRect(0, 0, width, height);
  if (levels.length === 0) return;
  const barWidth = width / levels.length;
  ctx.fillStyle = fg;
  for (let i = 0; i < levels.length; i++) {
    const fraction = (toDb(levels[i]) - FLOOR_DB) / -FLOOR_DB;
    const h = fraction * height;
    ctx.fillRect(i * barWidth, height - h, Math.max(1, barWidth), h);
  }
}

/** Keeps a canvas's backing store at its CSS size times devicePixelRatio. */
export function trackCanvasSize(canvas, onResize) {
  const resize = () => {
    const dpr = window.devicePixelRatio || 1;
    const w = Math.max(1, Math.round(canvas.clientWidth * dpr));
    const h = Math.max(1, Math.round(canvas.clientHeight * dpr));
    if (canvas.width !== w || canvas.height !== h) {
      canvas.width = w;
      canvas.height = h;
      onResize?.();
    }
  };
  new ResizeObserver(resize).observe(canvas);
  resize();
}
