// What every module of the viewer shares: the scene's constants and the few DOM and number helpers.

export const SCALE = 2; // the 256x256 scene drawn at 2x
export const SIZE = 256;
export const R_MIN = 2,
  R_MAX = 32,
  R_DEFAULT = 12; // a pixel action's radius range (docs/reward.md)
export const SECTIONS = [
  // the breakdown's `details` sections and the components they make
  ["scene", "<scene_answer>", "r_G"],
  ["collision", "<causal_actions_answer>", "r_C"],
  ["placement", "<placement_answer>", "r_P"],
];
export const COMPONENTS = [
  "score",
  "gated",
  "grounding",
  "p_success",
  "r_grounding",
  "collision",
  "placement",
  "success",
  "format_ok",
  "reward",
  "expert",
  "status",
];
export const HIGHLIGHT = "#f5a300",
  EVENT = "#d6336c",
  PROPOSAL = "#f34f46";

export const $ = (root, selector) => root.querySelector(selector);
export const fmt = (v) =>
  typeof v === "number" ? String(Number(v.toFixed(6))) : v === null || v === undefined ? "—" : String(v);
export const el = (tag, props = {}, ...children) => {
  const node = Object.assign(document.createElement(tag), props);
  node.append(...children.filter((c) => c !== null && c !== undefined));
  return node;
};
export const cell = (tag, value, extra = {}) => el(tag, { textContent: fmt(value), ...extra }, null);
export const numberCell = (value) => {
  const td = cell("td", value);
  td.dataset.value = JSON.stringify(value ?? null);
  return td;
};

export const parseNumbers = (text) => (text.match(/-?\d+(?:\.\d+)?/g) || []).map(Number);
export const actionText = (action) => (action ? `[${action.map((v) => fmt(v)).join(", ")}]` : "");
export const clampR = (r) => Math.max(R_MIN, Math.min(R_MAX, Math.round(r)));
export const eventText = (e) =>
  `${e.subject} → ${e.target} at [${e.point.map(fmt).join(", ")}]` +
  `${e.direction ? ` ${e.direction}` : ""}${e.rotation ? ` ${e.rotation}` : ""}${e.step === undefined ? "" : `, step ${e.step}`}`;

export const area = ([x0, y0, x1, y1]) => (x1 - x0) * (y1 - y0);
