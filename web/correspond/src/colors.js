// Colours of the page, as sRGB components in 0..1 (three.js converts them to
// linear itself). Segment colours are muted and marker colours fully
// saturated, so that a marker never hides among the segments it sits on.

// hsl (h in degrees, s and l in 0..1) to sRGB [r, g, b] in 0..1.
export function hslToRgb(h, s, l) {
  const k = (n) => (n + h / 30) % 12;
  const a = s * Math.min(l, 1 - l);
  const f = (n) => l - a * Math.max(-1, Math.min(k(n) - 3, 9 - k(n), 1));
  return [f(0), f(8), f(4)];
}

export function rgbToHex([r, g, b]) {
  const byte = (c) => Math.round(Math.max(0, Math.min(1, c)) * 255);
  return (byte(r) << 16) | (byte(g) << 8) | byte(b);
}

export function hexToCss(hex) {
  return '#' + hex.toString(16).padStart(6, '0');
}

// Colour of template segment `label`: hues stepped by 7/16 of the circle, so
// that neighbouring labels (pelvis, abdomen, chest...) differ clearly.
export function segmentColor(label) {
  const hue = ((label * 7) % 16) * 22.5;
  return hslToRgb(hue, 0.32, label % 2 === 0 ? 0.62 : 0.7);
}

// Colour of the marker of pair `id` (a stable id, not its index): hues by the
// golden angle, so that pairs made one after another look different.
export function markerColor(id) {
  return rgbToHex(hslToRgb((id * 137.508) % 360, 1.0, 0.5));
}

export const SCAN_COLOR = [0.78, 0.76, 0.72]; // neutral, slightly warm grey
export const FIXED_COLOR = [0.45, 0.52, 0.62]; // a component kept at rest
export const PENDING_COLOR = 0xffffff; // the triangle chosen, waiting for its partner
export const FOCUS_COLOR = 0xff8800; // a triangle a warning points at
export const FOCUS_COMPONENT_COLOR = [0.93, 0.62, 0.3]; // and its component
export const OUTLINE_COLOR = 0x202020;
export const SELECTED_OUTLINE_COLOR = 0xffee00;
