// Lip height over time for a synthesised track, each frame marked by where its shape came from
// (the paper's Figure 3B): + silence, square sub-sequence, circle state; plus a playhead.

const COLOURS = { bg: '#151c25', grid: '#253141', line: '#9aa7b4', silence: '#ffd866', sequence: '#4fc3a1', state: '#ff9e64', head: '#ff7b72' };

function marker(ctx, source, x, y, r) {
  ctx.beginPath();
  if (source === 'silence') {
    ctx.strokeStyle = COLOURS.silence;
    ctx.moveTo(x - r, y);
    ctx.lineTo(x + r, y);
    ctx.moveTo(x, y - r);
    ctx.lineTo(x, y + r);
    ctx.stroke();
  } else if (source === 'sequence') {
    ctx.strokeStyle = COLOURS.sequence;
    ctx.rect(x - r * 0.8, y - r * 0.8, 1.6 * r, 1.6 * r);
    ctx.stroke();
  } else {
    ctx.strokeStyle = COLOURS.state;
    ctx.arc(x, y, r * 0.9, 0, 2 * Math.PI);
    ctx.stroke();
  }
}

/** Draws the static plot into an offscreen canvas of the target's size. */
function renderStatic(canvas, faces, duration) {
  const off = document.createElement('canvas');
  off.width = canvas.width;
  off.height = canvas.height;
  const ctx = off.getContext('2d');
  const { width, height } = off;
  ctx.fillStyle = COLOURS.bg;
  ctx.fillRect(0, 0, width, height);
  const pad = 6 * (window.devicePixelRatio || 1);
  let max = 1e-6;
  for (const f of faces) max = Math.max(max, f.lipHeight);
  const x = (t) => pad + ((width - 2 * pad) * t) / Math.max(duration, 1e-3);
  const y = (h) => height - pad - ((height - 2 * pad) * h) / max;
  ctx.strokeStyle = COLOURS.grid;
  ctx.beginPath();
  ctx.moveTo(pad, y(0));
  ctx.lineTo(width - pad, y(0));
  ctx.stroke();
  ctx.strokeStyle = COLOURS.line;
  ctx.lineWidth = 1;
  ctx.beginPath();
  faces.forEach((f, i) => {
    const px = x(f.time + 0.02);
    if (i === 0) ctx.moveTo(px, y(f.lipHeight));
    else ctx.lineTo(px, y(f.lipHeight));
  });
  ctx.stroke();
  const r = Math.max(1.5, Math.min(4 * (window.devicePixelRatio || 1), (width - 2 * pad) / Math.max(1, faces.length) * 0.45));
  ctx.lineWidth = Math.max(1, r / 3);
  for (const f of faces) marker(ctx, f.source, x(f.time + 0.02), y(f.lipHeight), r);
  return { image: off, x, width: canvas.width, height: canvas.height };
}

/**
 * Draws the plot with a playhead at `position` seconds. Pass back the returned cache on the next
 * call (null after a resize or a new track) so the markers are drawn only once.
 */
export function drawTrackPlot(canvas, faces, duration, position, cache) {
  const current = cache && cache.width === canvas.width && cache.height === canvas.height
    ? cache
    : renderStatic(canvas, faces, duration);
  const ctx = canvas.getContext('2d');
  ctx.drawImage(current.image, 0, 0);
  ctx.strokeStyle = COLOURS.head;
  ctx.lineWidth = 2;
  ctx.beginPath();
  const px = current.x(position);
  ctx.moveTo(px, 0);
  ctx.lineTo(px, canvas.height);
  ctx.stroke();
  return current;
}
