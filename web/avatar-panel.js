// The demo's avatar panel: the visemes, ARKit blend shapes and VRM expressions of the face on
// screen as horizontal bars (see docs/avatars.md for what they mean).

import { BLENDSHAPES, VISEMES, VRM_EXPRESSIONS } from './avatar.js';

/** ARKit Left/Right pairs carry one value: show each pair once. */
const SHOWN_BLENDSHAPES = BLENDSHAPES.filter((name) => !name.endsWith('Right'));

function label(name) {
  return name.endsWith('Left') ? `${name.slice(0, -4)} L/R` : name;
}

function group(container, title, names, key) {
  const section = document.createElement('div');
  section.className = 'avatar-group';
  const heading = document.createElement('h2');
  heading.textContent = title;
  section.append(heading);
  const bars = names.map((name) => {
    const row = document.createElement('div');
    row.className = 'avatar-bar';
    row.dataset.group = key;
    row.dataset.name = name;
    row.setAttribute('role', 'meter');
    row.setAttribute('aria-valuemin', '0');
    row.setAttribute('aria-valuemax', '1');
    row.setAttribute('aria-valuenow', '0');
    row.setAttribute('aria-label', `${title}: ${label(name)}`);
    const text = document.createElement('span');
    text.textContent = label(name);
    const track = document.createElement('span');
    track.className = 'track';
    const fill = document.createElement('span');
    fill.className = 'fill';
    track.append(fill);
    row.append(text, track);
    section.append(row);
    return { name, row, fill, shown: -1 };
  });
  container.append(section);
  return { key, bars };
}

/** Builds the bars inside `container`; `update(weights)` shows `{visemes, blendshapes, vrm}`. */
export function createAvatarPanel(container) {
  const groups = [
    group(container, 'Visemes (Oculus/Meta)', VISEMES, 'visemes'),
    group(container, 'ARKit blend shapes', SHOWN_BLENDSHAPES, 'blendshapes'),
    group(container, 'VRM expressions', VRM_EXPRESSIONS, 'vrm'),
  ];
  return {
    /** Shows the weights (null: all zero). Touches the DOM only where a bar changed visibly. */
    update(weights) {
      for (const { key, bars } of groups) {
        const values = weights?.[key];
        for (const bar of bars) {
          const value = Math.round((values?.[bar.name] ?? 0) * 100) / 100;
          if (value === bar.shown) continue;
          bar.shown = value;
          bar.fill.style.transform = `scaleX(${value})`;
          bar.row.setAttribute('aria-valuenow', String(value));
        }
      }
    },
  };
}
