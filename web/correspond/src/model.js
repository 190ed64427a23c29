// The correspondences being edited, as immutable states: every edit returns a
// new state and leaves the old one intact, so the undo history is a list of
// states (history.js). A state is
//   {pairs: [{id, template, target, name, unsure}], fixed: [{id, triangle, name}]}
// where `id` is the page's own stable key (marker colour, selection, list
// rows) and `unsure` marks a pair the server's suggestion doubted; neither is
// saved.

let lastId = 0;
function newId() {
  return ++lastId;
}

export const emptyState = Object.freeze({ pairs: [], fixed: [] });

// A state from readCorrespondences' output. Ids are 1..n in file order, so a
// reloaded file shows its markers in the colours they had when it was saved.
export function stateFrom({ pairs, fixed }, unsureIndices = []) {
  const unsure = new Set(unsureIndices);
  const state = {
    pairs: pairs.map((pair, k) => ({ ...pair, id: k + 1, unsure: unsure.has(k) })),
    fixed: fixed.map((entry, k) => ({ ...entry, id: pairs.length + k + 1 })),
  };
  lastId = Math.max(lastId, pairs.length + fixed.length);
  return state;
}

// The JSON of the file and of the API's request bodies.
export function toJson(state) {
  return {
    version: 2,
    pairs: state.pairs.map(({ template, target, name }) => (name ? { template, target, name } : { template, target })),
    fixed_components: state.fixed.map(({ triangle, name }) => (name ? { triangle, name } : { triangle })),
  };
}

// "SEGMENT k" with the smallest k >= 1 that no pair is named yet.
export function defaultPairName(state, segment) {
  const names = new Set(state.pairs.map((pair) => pair.name));
  let k = 1;
  while (names.has(`${segment} ${k}`)) ++k;
  return `${segment} ${k}`;
}

export function addPair(state, template, target, name) {
  const pair = { id: newId(), template, target, name, unsure: false };
  return { ...state, pairs: [...state.pairs, pair] };
}

export function deletePair(state, id) {
  return { ...state, pairs: state.pairs.filter((pair) => pair.id !== id) };
}

export function renamePair(state, id, name) {
  return { ...state, pairs: state.pairs.map((pair) => (pair.id === id ? { ...pair, name } : pair)) };
}

export function deleteFixed(state, id) {
  return { ...state, fixed: state.fixed.filter((entry) => entry.id !== id) };
}

// Toggles "fixed" for the component holding scan triangle `triangle`:
// removes the entry that names any triangle of that component, or adds
// {triangle, name: "fixed K"} with K the component's number.
// componentOf  Int32Array(m): scan triangle -> component number
export function toggleFixed(state, triangle, componentOf) {
  const component = componentOf[triangle];
  const existing = state.fixed.filter((entry) => componentOf[entry.triangle] === component);
  if (existing.length > 0) {
    return { ...state, fixed: state.fixed.filter((entry) => !existing.includes(entry)) };
  }
  const entry = { id: newId(), triangle, name: `fixed ${component}` };
  return { ...state, fixed: [...state.fixed, entry] };
}

export function pairUsing(state, side, triangle) {
  return state.pairs.find((pair) => pair[side] === triangle) ?? null;
}
