// The mouth region of the page's face canvas, measured in the page: the pixels of the mouth
// interior and of the teeth (face.js COLOURS.mouth #3a0f16, teeth #f3efe6), and the lip height
// of the shape drawn last. A small opening shows teeth rather than interior, so the two
// together measure the opening.

/** `{interior, teeth, area, lipHeight}` of the face on the canvas now. */
export async function mouthPixels(page) {
  return page.evaluate(async () => {
    const { faceLayout } = await import('/face.js');
    const canvas = document.getElementById('stage');
    const { width, height } = canvas;
    const { cx, cy, scale } = faceLayout(width, height);
    const copy = document.createElement('canvas');
    copy.width = width;
    copy.height = height;
    const ctx = copy.getContext('2d');
    ctx.drawImage(canvas, 0, 0);
    // Below the nose, above the neck, between the jaw lines.
    const w = Math.round(0.9 * scale);
    const h = Math.round(0.6 * scale);
    const { data } = ctx.getImageData(Math.round(cx - 0.45 * scale), Math.round(cy + 0.5 * scale), w, h);
    const near = (i, [r, g, b]) => Math.abs(data[i] - r) + Math.abs(data[i + 1] - g) + Math.abs(data[i + 2] - b) < 30;
    let interior = 0;
    let teeth = 0;
    for (let i = 0; i < data.length; i += 4) {
      if (near(i, [0x3a, 0x0f, 0x16])) interior++;
      if (near(i, [0xf3, 0xef, 0xe6])) teeth++;
    }
    // Points 62 and 66 are entries 14 and 18 of the shape.
    const shown = window.lipsync.shownShape();
    return { interior, teeth, area: w * h, lipHeight: shown[37] - shown[29] };
  });
}
